//! The preview sums of a whole reference, f(k) = Σ_{j=1..N_L} G(j) p̃(k+j) for k = 0 … N−1,
//! by the backward recursion of [`crate::lqr::preview`]:
//!
//! ```text
//! h(N−1) = H p̃(N−1)
//! h(k)   = M h(k+1) + X(1) p̃(k+2) − M^{N_L−1} X(1) p̃(k+N_L+1)      (p̃ held past N−1)
//! f(k)   = G(1) p̃(k+1) + L h(k)
//! ```
//!
//! O(n_h²) per sample for a recursion state of n_h entries, whatever N_L (also N_L = ∞, where
//! the leaving term is absent), instead of the direct kernel's O(N_L · nu). When the problem
//! splits per axis (`gains::AxisSplit`), each axis runs its own recursion of the half size
//! (n_h = 4 table-cart, 6 general) on its own reference channel; both run in the same loop,
//! two independent dependency chains. The direct kernel ([`super::kernel`]) stays for the
//! online `step` and as this module's test oracle.

use std::fmt::Debug;

use nalgebra::{DMatrix, SMatrix, SVector};

use super::layout::MAX_NU;
use crate::lqr::modes::spectral_radius;
use crate::lqr::GeometricPreview;

/// The preview gains in geometric form for each recursion shape: the sums of a whole
/// reference, and the explicit gains of the direct kernel.
pub trait WindowSums: Debug + Send + Sync {
    /// Writes f(k), (nu,) into `out[k][..nu]` for k = 0 … N−1, where N = `out.len()` and
    /// `reference[o]` is channel o of p̃ = p_d − d, (N,) [m], held past its end.
    fn sums(&self, reference: [&[f64]; 2], out: &mut [[f64; MAX_NU]]);

    /// G(1..=n), (n, nu, 2) row-major, for the direct kernel; for an infinite preview G(n)
    /// also carries Σ_{j>n} G(j) ([`GeometricPreview::gains`]).
    fn gains(&self, n: usize, nu: usize) -> Vec<f64>;

    /// The infinite preview's decay horizon, the longest of the blocks'
    /// ([`GeometricPreview::decay_horizon`]).
    fn decay_horizon(&self, rho: f64, max_n: usize) -> usize;

    /// ρ(M) = ρ(Ãc), the largest of the blocks' (Schur form; NaN if it fails).
    fn spectral_radius(&self) -> f64;
}

/// One recursion: N states, M inputs, NY reference channels.
#[derive(Debug, Clone)]
pub struct Block<const N: usize, const M: usize, const NY: usize> {
    /// The gains in geometric form.
    pub geo: GeometricPreview<N, M, NY>,
    /// Which entries of U the M outputs are.
    pub inputs: [usize; M],
    /// Which reference channels (0 = x, 1 = y) the NY inputs read.
    pub channels: [usize; NY],
}

/// B independent recursions of the same shape, run side by side.
#[derive(Debug, Clone)]
pub struct Blocks<const N: usize, const M: usize, const NY: usize, const B: usize> {
    /// The recursions.
    pub blocks: [Block<N, M, NY>; B],
    /// N_L; `None` for an infinite preview (no leaving term).
    pub horizon: Option<usize>,
}

impl<const N: usize, const M: usize, const NY: usize, const B: usize> WindowSums
    for Blocks<N, M, NY, B>
{
    fn sums(&self, reference: [&[f64]; 2], out: &mut [[f64; MAX_NU]]) {
        match self.horizon {
            Some(n_l) => self.run::<true>(reference, n_l, out),
            None => self.run::<false>(reference, 0, out),
        }
    }

    fn gains(&self, n: usize, nu: usize) -> Vec<f64> {
        let mut out = vec![0.0; n * nu * 2];
        for block in &self.blocks {
            let gains = block.geo.gains(n, self.horizon.is_none());
            for (j, g) in gains.iter().enumerate() {
                for (i, &u) in block.inputs.iter().enumerate() {
                    for (o, &channel) in block.channels.iter().enumerate() {
                        out[(j * nu + u) * 2 + channel] = g[(i, o)];
                    }
                }
            }
        }
        out
    }

    fn decay_horizon(&self, rho: f64, max_n: usize) -> usize {
        self.blocks
            .iter()
            .map(|b| b.geo.decay_horizon(rho, max_n))
            .max()
            .unwrap_or(1)
    }

    fn spectral_radius(&self) -> f64 {
        self.blocks.iter().fold(0.0, |rho: f64, b| {
            let m = DMatrix::from_fn(N, N, |i, j| b.geo.m[(i, j)]);
            let r = spectral_radius(&m).unwrap_or(f64::NAN);
            if r.is_nan() || rho.is_nan() {
                f64::NAN
            } else {
                rho.max(r)
            }
        })
    }
}

impl<const N: usize, const M: usize, const NY: usize, const B: usize> Blocks<N, M, NY, B> {
    /// The recursion; `LEAVE` = finite window (the leaving sample is subtracted).
    #[inline(never)]
    fn run<const LEAVE: bool>(
        &self,
        reference: [&[f64]; 2],
        n_l: usize,
        out: &mut [[f64; MAX_NU]],
    ) {
        let n = out.len();
        if n == 0 {
            return;
        }
        assert!(reference[0].len() == n && reference[1].len() == n);
        let last = n - 1;
        // p̃ of block b at sample i, held past the end.
        let at = |b: &Block<N, M, NY>, i: usize| -> SVector<f64, NY> {
            let i = i.min(last);
            SVector::<f64, NY>::from_fn(|o, _| reference[b.channels[o]][i])
        };
        let mut h: [SVector<f64, N>; B] =
            std::array::from_fn(|b| self.blocks[b].geo.hold * at(&self.blocks[b], last));
        for k in (0..n).rev() {
            for (b, block) in self.blocks.iter().enumerate() {
                let g = &block.geo;
                if k < last {
                    let mut next = g.m * h[b] + g.x1 * at(block, k + 2);
                    if LEAVE {
                        next -= g.leaving * at(block, k + n_l + 1);
                    }
                    h[b] = next;
                }
                let f: SMatrix<f64, M, 1> = g.g1 * at(block, k + 1) + g.l * h[b];
                for (i, &u) in block.inputs.iter().enumerate() {
                    out[k][u] = f[i];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::{offset, rel_sums, walk};
    use super::super::{
        preview_sums, preview_sums_direct, GeneratorConfig, ModelKind, PreviewGains,
    };

    fn gains(model: ModelKind, n_l: Option<usize>) -> PreviewGains {
        let mut config = GeneratorConfig::paper(model, crate::pattern::testing::paper_mass());
        config.preview_steps = n_l;
        PreviewGains::compute(&config).unwrap()
    }

    /// The recursion against the direct window sums of `step`, both models, N_L = 100, 400,
    /// 1600, with and without known offsets: ≤ 1e-12 relative (seen: ≤ 2e-14).
    #[test]
    fn recursion_equals_the_direct_sum() {
        let reference = walk(0.005);
        let d = offset(reference.len());
        for model in [ModelKind::TableCart, ModelKind::General] {
            for n_l in [100, 400, 1600] {
                let g = gains(model, Some(n_l));
                for d in [None, Some(&d[..])] {
                    let fast = preview_sums(&g, &reference, d).unwrap();
                    let direct = preview_sums_direct(&g, &reference, d).unwrap();
                    let e = rel_sums(&fast, &direct);
                    assert!(e <= 1e-12, "{model:?} N_L = {n_l}: {e:e}");
                }
            }
        }
    }

    /// Weights that couple x and y: one recursion over the whole augmented state.
    #[test]
    fn coupled_weights_use_the_full_recursion() {
        let reference = walk(0.005);
        let mut config =
            GeneratorConfig::paper(ModelKind::General, crate::pattern::testing::paper_mass());
        config.q_e = [1.0, 0.2, 0.2, 1.5];
        let g = PreviewGains::compute(&config).unwrap();
        assert!(g.fast_run.is_none(), "no axis split");
        let fast = preview_sums(&g, &reference, None).unwrap();
        let direct = preview_sums_direct(&g, &reference, None).unwrap();
        assert!(rel_sums(&fast, &direct) <= 1e-12);
    }

    /// N_L = ∞ against 20 s of preview (4000 samples): the sums agree to ≤ 1e-12.
    #[test]
    fn infinite_preview_equals_twenty_seconds() {
        let reference = walk(0.005);
        for model in [ModelKind::TableCart, ModelKind::General] {
            let inf = preview_sums(&gains(model, None), &reference, None).unwrap();
            let long = preview_sums(&gains(model, Some(4000)), &reference, None).unwrap();
            let direct = preview_sums_direct(&gains(model, None), &reference, None).unwrap();
            assert!(rel_sums(&inf, &long) <= 1e-12, "{model:?}");
            assert!(rel_sums(&direct, &inf) <= 1e-12, "{model:?} online kernel");
        }
    }

    /// Short references and windows longer than the reference.
    #[test]
    fn short_references_and_long_windows() {
        let reference = walk(0.005);
        for n in [1, 2, 3, 17] {
            for n_l in [Some(1), Some(2), Some(50), None] {
                let g = gains(ModelKind::General, n_l);
                let r = &reference[1000..1000 + n];
                let fast = preview_sums(&g, r, None).unwrap();
                let direct = preview_sums_direct(&g, r, None).unwrap();
                assert!(rel_sums(&fast, &direct) <= 1e-12, "n = {n}, N_L = {n_l:?}");
            }
        }
    }
}
