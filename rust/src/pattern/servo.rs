//! The state update of the servo (paper eq. 6) in fixed sizes, one block per independent
//! part of the problem: two axis halves when it splits (`gains::AxisSplit`), else one block
//! for everything. Per block, with its states X_b, inputs U_b and ZMP axes:
//!
//! ```text
//! e'     = e + (p_fb − p_d)                 p_fb = C X + d, or the measured ZMP
//! X'     = (A − B K_x) X − B K_e e' − B f    f = Σ G(j) p̃(k+j), this block's inputs
//! u      = −f − K_e e' − K_x X               (reported; X' = A X + B u)
//! ```
//!
//! The online `step` and the batch `run` both go through [`Block::update`], so they differ
//! only in how f was summed (direct kernel vs backward recursion).

use std::fmt::Debug;
use std::mem::MaybeUninit;

use nalgebra::{SMatrix, SVector};

use super::layout::{MAX_NU, MAX_NX};

/// One sample's data for [`Servo::advance`].
#[derive(Debug, Clone, Copy)]
pub struct Tick {
    /// Reference p_d(k) [m].
    pub zmp_ref: [f64; 2],
    /// Known offset d(k) [m].
    pub zmp_offset: [f64; 2],
    /// Measured ZMP fed to the integral term instead of C X + d [m].
    pub measured: Option<[f64; 2]>,
    /// Preview sum Σ G(j) p̃(k+j), (nu,) in the first entries.
    pub preview: [f64; MAX_NU],
}

/// What one sample produced.
#[derive(Debug, Clone, Copy)]
pub struct TickOut {
    /// Pattern ZMP C X(k) + d(k) [m].
    pub zmp: [f64; 2],
    /// ZMP used in the integral term [m].
    pub feedback: [f64; 2],
    /// Input u(k), (nu,) in the first entries.
    pub input: [f64; MAX_NU],
}

/// Output buffers of a batch run, row-major, N rows each, not yet initialized: a run writes
/// every entry once (no zero fill first).
#[derive(Debug)]
pub struct RunBuffers<'a> {
    /// X(k), (N, nx).
    pub state: &'a mut [MaybeUninit<f64>],
    /// C X(k) + d(k), (N, 2) [m].
    pub zmp: &'a mut [MaybeUninit<f64>],
    /// Error sum after sample k, (N, 2) [m].
    pub error_sum: &'a mut [MaybeUninit<f64>],
    /// u(k), (N, nu).
    pub input: &'a mut [MaybeUninit<f64>],
}

/// The servo's state update for a model and weights; implemented per block shape.
///
/// # Safety
/// [`Servo::run`] must write every entry of every buffer it is given (the caller then treats
/// them as initialized).
pub unsafe trait Servo: Debug + Send + Sync {
    /// One sample: reads X(k) from `state` (nx entries) and the error sum from `error_sum`,
    /// writes X(k+1) and the new error sum there; returns p(k), the feedback ZMP and u(k).
    fn advance(&self, state: &mut [f64; MAX_NX], error_sum: &mut [f64; 2], tick: &Tick) -> TickOut;

    /// Runs N = `preview.len()` samples from `state`, error sum 0, without measured ZMP;
    /// `zmp_ref` and `zmp_offset` (N, 2) [m]; writes every entry of `out`. Returns whether
    /// every X(k+1) stayed finite.
    fn run(
        &self,
        state: [f64; MAX_NX],
        preview: &[[f64; MAX_NU]],
        zmp_ref: &[[f64; 2]],
        zmp_offset: Option<&[[f64; 2]]>,
        out: RunBuffers<'_>,
    ) -> bool;
}

/// A batch run specialized for some CPUs (`paired`: AVX2 + FMA), with the contract of
/// [`Servo::run`] plus the preview sums (it does the whole run).
///
/// # Safety
/// [`FastRun::run`] must write every entry of every buffer it is given.
pub unsafe trait FastRun: Debug + Send + Sync {
    /// True when this machine can run it.
    fn available(&self) -> bool;

    /// The whole run from `state`, `chunk` samples at a time (the result does not depend on
    /// it; [`RUN_CHUNK`] is the default); see [`Servo::run`]. Only call when
    /// [`Self::available`].
    fn run(
        &self,
        chunk: usize,
        state: [f64; MAX_NX],
        zmp_ref: &[[f64; 2]],
        zmp_offset: Option<&[[f64; 2]]>,
        out: RunBuffers<'_>,
    ) -> bool;
}

/// Samples per chunk of a [`FastRun`]: its preview sums (32 B a sample) stay in L1/L2.
pub const RUN_CHUNK: usize = 2048;

/// One block: NS states, MB inputs, NY ZMP axes.
#[derive(Debug, Clone)]
pub struct Block<const NS: usize, const MB: usize, const NY: usize> {
    /// Entries of X this block holds.
    pub states: [usize; NS],
    /// Entries of U it drives.
    pub inputs: [usize; MB],
    /// ZMP axes (0 = x, 1 = y) it outputs.
    pub axes: [usize; NY],
    /// C restricted to the block, (NY, NS).
    pub c: SMatrix<f64, NY, NS>,
    /// K_e, (MB, NY).
    pub k_e: SMatrix<f64, MB, NY>,
    /// K_x, (MB, NS).
    pub k_x: SMatrix<f64, MB, NS>,
    /// A − B K_x, (NS, NS).
    pub a_cl: SMatrix<f64, NS, NS>,
    /// B, (NS, MB).
    pub b: SMatrix<f64, NS, MB>,
    /// B K_e, (NS, NY).
    pub b_ke: SMatrix<f64, NS, NY>,
}

impl<const NS: usize, const MB: usize, const NY: usize> Block<NS, MB, NY> {
    /// The block of the full system (A, B, C, K_e, K_x), row-major with `nx`, `nu` columns.
    pub fn new(
        (states, inputs, axes): ([usize; NS], [usize; MB], [usize; NY]),
        (a, b, c): (&[f64], &[f64], &[f64]),
        (k_e, k_x): (&[f64], &[f64]),
        (nx, nu): (usize, usize),
    ) -> Self {
        let a = SMatrix::<f64, NS, NS>::from_fn(|i, j| a[states[i] * nx + states[j]]);
        let b = SMatrix::<f64, NS, MB>::from_fn(|i, j| b[states[i] * nu + inputs[j]]);
        let c = SMatrix::<f64, NY, NS>::from_fn(|i, j| c[axes[i] * nx + states[j]]);
        let k_e = SMatrix::<f64, MB, NY>::from_fn(|i, j| k_e[inputs[i] * 2 + axes[j]]);
        let k_x = SMatrix::<f64, MB, NS>::from_fn(|i, j| k_x[inputs[i] * nx + states[j]]);
        Self {
            states,
            inputs,
            axes,
            c,
            k_e,
            k_x,
            a_cl: a - b * k_x,
            b,
            b_ke: b * k_e,
        }
    }

    /// The update of the module documentation for one sample: from X and e' (the error sum
    /// after this sample) and the preview sum f, returns (X', u).
    #[inline(always)]
    pub fn update(
        &self,
        x: &SVector<f64, NS>,
        e_next: &SVector<f64, NY>,
        f: &SVector<f64, MB>,
    ) -> (SVector<f64, NS>, SVector<f64, MB>) {
        let x_next = self.a_cl * x - self.b_ke * e_next - self.b * f;
        let u = -(f + self.k_e * e_next + self.k_x * x);
        (x_next, u)
    }
}

/// B blocks of one shape: the whole servo.
#[derive(Debug, Clone)]
pub struct Blocks<const NS: usize, const MB: usize, const NY: usize, const B: usize> {
    /// The blocks; together they cover every state, input and axis once.
    pub blocks: [Block<NS, MB, NY>; B],
    /// nx and nu of the full system.
    pub dims: (usize, usize),
}

// SAFETY: `run` writes every entry: the blocks partition the states, inputs and ZMP axes
// (the axis split, or one block holding everything), and each sample writes all of its
// block's entries of its four rows.
unsafe impl<const NS: usize, const MB: usize, const NY: usize, const B: usize> Servo
    for Blocks<NS, MB, NY, B>
{
    fn advance(&self, state: &mut [f64; MAX_NX], error_sum: &mut [f64; 2], tick: &Tick) -> TickOut {
        let mut out = TickOut {
            zmp: [0.0; 2],
            feedback: [0.0; 2],
            input: [0.0; MAX_NU],
        };
        let x_full = *state;
        for blk in &self.blocks {
            let x = SVector::<f64, NS>::from_fn(|i, _| x_full[blk.states[i]]);
            let cx = blk.c * x;
            let mut e_next = SVector::<f64, NY>::zeros();
            for (o, &axis) in blk.axes.iter().enumerate() {
                let zmp = cx[o] + tick.zmp_offset[axis];
                let fb = tick.measured.map_or(zmp, |m| m[axis]);
                out.zmp[axis] = zmp;
                out.feedback[axis] = fb;
                e_next[o] = error_sum[axis] + (fb - tick.zmp_ref[axis]);
            }
            let f = SVector::<f64, MB>::from_fn(|i, _| tick.preview[blk.inputs[i]]);
            let (x_next, u) = blk.update(&x, &e_next, &f);
            for (i, &s) in blk.states.iter().enumerate() {
                state[s] = x_next[i];
            }
            for (i, &a) in blk.inputs.iter().enumerate() {
                out.input[a] = u[i];
            }
            for (o, &axis) in blk.axes.iter().enumerate() {
                error_sum[axis] = e_next[o];
            }
        }
        out
    }

    fn run(
        &self,
        state: [f64; MAX_NX],
        preview: &[[f64; MAX_NU]],
        zmp_ref: &[[f64; 2]],
        zmp_offset: Option<&[[f64; 2]]>,
        out: RunBuffers<'_>,
    ) -> bool {
        let (nx, nu) = self.dims;
        let n = preview.len();
        assert!(zmp_ref.len() == n && zmp_offset.is_none_or(|d| d.len() == n));
        assert!(out.state.len() == n * nx && out.input.len() == n * nu);
        assert!(out.zmp.len() == 2 * n && out.error_sum.len() == 2 * n);
        let mut x: [SVector<f64, NS>; B] = std::array::from_fn(|b| {
            SVector::<f64, NS>::from_fn(|i, _| state[self.blocks[b].states[i]])
        });
        let mut e = [SVector::<f64, NY>::zeros(); B];
        // NaN/∞ propagate through a sum: one check at the end instead of one per sample.
        let mut finite_probe = 0.0;
        let rows = out
            .state
            .chunks_exact_mut(nx)
            .zip(out.zmp.chunks_exact_mut(2))
            .zip(out.error_sum.chunks_exact_mut(2))
            .zip(out.input.chunks_exact_mut(nu));
        for (k, (((x_row, zmp_row), e_row), u_row)) in rows.enumerate() {
            let d = zmp_offset.map_or([0.0; 2], |d| d[k]);
            let p_d = zmp_ref[k];
            for (b, blk) in self.blocks.iter().enumerate() {
                let cx = blk.c * x[b];
                let mut e_next = e[b];
                for (o, &axis) in blk.axes.iter().enumerate() {
                    let zmp = cx[o] + d[axis];
                    zmp_row[axis].write(zmp);
                    e_next[o] += zmp - p_d[axis];
                    e_row[axis].write(e_next[o]);
                }
                let f = SVector::<f64, MB>::from_fn(|i, _| preview[k][blk.inputs[i]]);
                let (x_next, u) = blk.update(&x[b], &e_next, &f);
                for (i, &s) in blk.states.iter().enumerate() {
                    x_row[s].write(x[b][i]);
                }
                for (i, &a) in blk.inputs.iter().enumerate() {
                    u_row[a].write(u[i]);
                }
                finite_probe += x_next.sum();
                x[b] = x_next;
                e[b] = e_next;
            }
        }
        finite_probe.is_finite()
    }
}
