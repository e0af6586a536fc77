//! Preview gains of the optimal servo with previewable reference (Katayama et al. 1985;
//! Kajita et al. 2003; paper eq. 7c–7d).
//!
//! With Λ = (R + B̃ᵀP̃B̃)⁻¹, Ãc = Ã − B̃K̃ and E = [I; 0] picking the output block of X̃:
//! `G(1) = −K_e`, `X(1) = −Ãcᵀ P̃ E`, and for i ≥ 2 `G(i) = Λ B̃ᵀ X(i−1)`, `X(i) = Ãcᵀ X(i−1)`.
//!
//! Unrolled, the gains are a geometric sequence of the transposed closed loop M = Ãcᵀ:
//! `G(j) = L M^{j−2} X(1)` for j ≥ 2, with L = Λ B̃ᵀ. So the preview sum over a window of
//! N_L samples, `f(k) = Σ_{j=1..N_L} G(j) p(k+j)`, is `G(1) p(k+1) + L h(k)` with
//! `h(k) = Σ_{j=2..N_L} M^{j−2} X(1) p(k+j)`, which obeys the backward recursion
//!
//! ```text
//! h(k) = M h(k+1) + X(1) p(k+2) − M^{N_L−1} X(1) p(k+N_L+1)
//! ```
//!
//! (the sample entering the window and the one leaving it), and when p is constant from
//! k+2 on, `h(k) = H p` with `H = Σ_{i=0..N_L−2} M^i X(1)`. For N_L → ∞ the leaving term
//! vanishes and `H = (I − M)⁻¹ X(1)`. [`GeometricPreview`] holds these matrices; the
//! recursion itself runs in `pattern::recursion`. Both are exact: the recursion is the sum
//! rearranged, and it is stable because ρ(M) = ρ(Ãc) < 1.

use nalgebra::SMatrix;

use super::dare::DareSolution;

/// Preview gains G(1..=n) for an augmented system whose first `NY` states are the output.
/// Returns n matrices of shape (M, NY).
pub fn preview_gains<const N: usize, const M: usize, const NY: usize>(
    b: &SMatrix<f64, N, M>,
    solution: &DareSolution<N, M>,
    n: usize,
) -> Vec<SMatrix<f64, M, NY>> {
    GeometricPreview::<N, M, NY>::start(b, solution).gains(n, false)
}

/// Relative weight below which the rest of an infinite preview is round-off: 2⁻⁵⁶.
pub const DECAY_TOLERANCE: f64 = 1.0 / (1u64 << 56) as f64;

/// The preview gains in geometric form, `G(1)` and `G(j) = L M^{j−2} X(1)` (j ≥ 2), plus the
/// leaving and hold terms of the window recursion (module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct GeometricPreview<const N: usize, const M: usize, const NY: usize> {
    /// G(1) = −K_e, (M, NY).
    pub g1: SMatrix<f64, M, NY>,
    /// L = Λ B̃ᵀ, (M, N).
    pub l: SMatrix<f64, M, N>,
    /// M = Ãcᵀ, (N, N).
    pub m: SMatrix<f64, N, N>,
    /// X(1) = −Ãcᵀ P̃ E, (N, NY).
    pub x1: SMatrix<f64, N, NY>,
    /// M^{N_L−1} X(1), the weight of the sample leaving the window; zero for N_L = ∞.
    pub leaving: SMatrix<f64, N, NY>,
    /// H = Σ_{i=0..N_L−2} M^i X(1) ((I − M)⁻¹ X(1) for N_L = ∞): h(k) = H p for a
    /// reference constant from k+2 on.
    pub hold: SMatrix<f64, N, NY>,
    /// Whether this is the infinite preview.
    pub infinite: bool,
}

impl<const N: usize, const M: usize, const NY: usize> GeometricPreview<N, M, NY> {
    /// G(1), L, M and X(1) from the Riccati solution; leaving and hold left at zero.
    fn start(b: &SMatrix<f64, N, M>, solution: &DareSolution<N, M>) -> Self {
        let g1: SMatrix<f64, M, NY> = -solution.k.fixed_columns::<NY>(0).into_owned();
        let m = solution.closed_loop.transpose();
        let l = solution.gain_inverse * b.transpose();
        let p_e: SMatrix<f64, N, NY> = solution.p.fixed_columns::<NY>(0).into_owned();
        let x1 = -(m * p_e);
        Self {
            g1,
            l,
            m,
            x1,
            leaving: SMatrix::zeros(),
            hold: SMatrix::zeros(),
            infinite: false,
        }
    }

    /// The geometric form for a window of `n_l` samples (`None`: infinite preview).
    ///
    /// A finite window gets H = S(N_L − 1) and M^{N_L−1} X(1) by doubling, with
    /// S(m) = Σ_{i<m} M^i X(1): S(a + b) = S(a) + M^a S(b) — O(log N_L) products of M, so
    /// the gains cost the same for any N_L. The infinite one solves (I − M) H = X(1), regular
    /// because ρ(M) < 1; `None` is returned if that fails.
    pub fn new(
        b: &SMatrix<f64, N, M>,
        solution: &DareSolution<N, M>,
        n_l: Option<usize>,
    ) -> Option<Self> {
        let mut g = Self::start(b, solution);
        match n_l {
            Some(n_l) => {
                let (mut sum, mut power) = (SMatrix::<f64, N, NY>::zeros(), SMatrix::identity());
                let (mut sum_2b, mut power_2b) = (g.x1, g.m); // S(2^b), M^(2^b)
                let mut m = n_l.saturating_sub(1);
                while m > 0 {
                    if m & 1 == 1 {
                        sum += power * sum_2b;
                        power *= power_2b;
                    }
                    m >>= 1;
                    if m > 0 {
                        sum_2b += power_2b * sum_2b;
                        power_2b = power_2b * power_2b;
                    }
                }
                g.hold = sum;
                g.leaving = power * g.x1;
            }
            None => {
                g.hold = (SMatrix::<f64, N, N>::identity() - g.m).try_inverse()? * g.x1;
                g.infinite = true;
            }
        }
        Some(g)
    }

    /// G(1..=n) by the recursion of eq. 7d (G(j+1) = L X(j), X(j+1) = M X(j)). For the
    /// infinite preview G(n) also carries the rest of the sequence,
    /// Σ_{j>n} G(j) = L M^{n−1} H, so that the n-sample sum of a reference held from k+n on
    /// equals the infinite one.
    pub fn gains(&self, n: usize, fold_tail: bool) -> Vec<SMatrix<f64, M, NY>> {
        let mut gains = Vec::with_capacity(n);
        if n == 0 {
            return gains;
        }
        gains.push(self.g1);
        let (mut x, mut tail) = (self.x1, self.hold);
        for _ in 1..n {
            gains.push(self.l * x);
            x = self.m * x;
            if fold_tail {
                tail = self.m * tail;
            }
        }
        if fold_tail {
            if let Some(last) = gains.last_mut() {
                *last += self.l * tail;
            }
        }
        gains
    }

    /// The number of gains n (≤ `max_n`) after which the rest of the infinite sequence weighs
    /// less than [`DECAY_TOLERANCE`] of the whole: Σ_{j>n} |G(j)| ≤ ‖L‖ ‖X(n)‖ / (1 − ρ) (the
    /// asymptotic geometric bound, ρ = ρ(Ãc)) against Σ_{j≤n} |G(j)|, in max norms. Returns
    /// `max_n` when the sequence decays too slowly to get there.
    pub fn decay_horizon(&self, rho: f64, max_n: usize) -> usize {
        let rate = (1.0 - rho).max(f64::MIN_POSITIVE);
        let l_norm = self.l.abs().column_sum().amax(); // |L x| ≤ this · max|x|
        let mut total = self.g1.amax();
        let mut x = self.x1;
        for n in 1..max_n {
            if l_norm * x.amax() / rate <= DECAY_TOLERANCE * total {
                return n;
            }
            total += (self.l * x).amax();
            x = self.m * x;
        }
        max_n
    }
}

/// The shortest horizon any decaying sequence of spectral radius `rho` can have: ρ^n must
/// reach [`DECAY_TOLERANCE`] (a lower bound of [`GeometricPreview::decay_horizon`]).
pub fn decay_horizon_bound(rho: f64) -> f64 {
    DECAY_TOLERANCE.ln() / rho.ln()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lqr::{augment, solve_dare, DareOptions};
    use nalgebra::{Matrix1, Matrix3, RowVector3, Vector3};

    /// Kajita's cart, one axis, augmented: (Ã, B̃) of size 4.
    fn solved() -> (SMatrix<f64, 4, 1>, DareSolution<4, 1>) {
        let (dt, t2) = (0.01, 0.3 / 9.81);
        let a = Matrix3::new(1.0, dt, dt * dt / 2.0, 0.0, 1.0, dt, 0.0, 0.0, 1.0);
        let b = Vector3::new(dt * dt * dt / 6.0, dt * dt / 2.0, dt);
        let c = RowVector3::new(1.0, 0.0, -t2);
        let (aa, bb) = augment::<3, 1, 1, 4>(&a, &b, &c);
        let mut q = SMatrix::<f64, 4, 4>::zeros();
        q[(0, 0)] = 1.0;
        let sol = solve_dare(&aa, &bb, &q, &Matrix1::new(1e-6), &DareOptions::default()).unwrap();
        (bb, sol)
    }

    #[test]
    fn geometric_form_reproduces_the_gains_and_sums() {
        let (b, sol) = solved();
        let n_l = 60;
        let gains = preview_gains::<4, 1, 1>(&b, &sol, n_l);
        let g = GeometricPreview::<4, 1, 1>::new(&b, &sol, Some(n_l)).unwrap();
        assert_eq!(gains[0], g.g1);
        assert_eq!(gains[0], -sol.k.fixed_columns::<1>(0).into_owned());
        let mut power = SMatrix::<f64, 4, 4>::identity();
        let mut hold = SMatrix::<f64, 4, 1>::zeros();
        for (j, gain) in gains.iter().enumerate().skip(1) {
            // G(j+1) = L M^{j−1} X(1)
            let direct = g.l * power * g.x1;
            assert!(
                (direct - gain).amax() <= 1e-12 * gain.amax().max(1e-300),
                "G({})",
                j + 1
            );
            hold += power * g.x1;
            power *= g.m;
        }
        assert!((hold - g.hold).amax() <= 1e-12 * hold.amax());
        assert!((power * g.x1 - g.leaving).amax() <= 1e-12 * g.x1.amax());
        assert_eq!(g.gains(n_l, false), gains);
        for n_l in [2, 3, 17, 64, 65] {
            let d = GeometricPreview::<4, 1, 1>::new(&b, &sol, Some(n_l)).unwrap();
            let direct: SMatrix<f64, 4, 1> =
                (0..n_l - 1).fold(SMatrix::zeros(), |s, i| s + g.m.pow(i as u32) * g.x1);
            assert!(
                (d.hold - direct).amax() <= 1e-12 * direct.amax(),
                "N_L = {n_l}"
            );
        }
        // Infinite: (I − M) H = X(1), and H is the limit of the finite sums.
        let inf = GeometricPreview::<4, 1, 1>::new(&b, &sol, None).unwrap();
        // The infinite gains' tail, folded into G(n): their sum is the infinite sum.
        let rho = sol.spectral_radius();
        let n = inf.decay_horizon(rho, 100_000);
        assert!(n > 100 && n < 5_000, "horizon {n}");
        assert!(n as f64 >= decay_horizon_bound(rho));
        let folded = inf.gains(n, true);
        let total: SMatrix<f64, 1, 1> = folded.iter().sum();
        let exact = inf.g1 + inf.l * inf.hold;
        assert!(
            (total - exact).amax() <= 1e-12 * exact.amax(),
            "{total} vs {exact}"
        );
        assert_eq!(inf.leaving, SMatrix::<f64, 4, 1>::zeros());
        let long = GeometricPreview::<4, 1, 1>::new(&b, &sol, Some(20_000)).unwrap();
        assert!((inf.hold - long.hold).amax() <= 1e-12 * inf.hold.amax());
    }

    #[test]
    fn one_sample_window_has_no_hold() {
        let (b, sol) = solved();
        let g = GeometricPreview::<4, 1, 1>::new(&b, &sol, Some(1)).unwrap();
        assert_eq!(g.hold, SMatrix::<f64, 4, 1>::zeros());
        assert_eq!(g.leaving, g.x1);
    }
}
