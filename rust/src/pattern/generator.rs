//! The preview servo of paper eq. 6, online and batch.
//!
//! For each sample k (`shared/design.md`, "Generator semantics"):
//! ```text
//! p(k)   = C X(k) + d(k)            (or the measured ZMP, when one is fed back)
//! e_sum += p(k) − p_d(k)
//! u(k)   = −K_e e_sum − K_x X(k) − Σ_{j=1..N_L} G(j) (p_d(k+j) − d(k+j))
//! X(k+1) = A X(k) + B u(k)
//! ```
//! with p_d and d held at their last values past the end of what is queued; N_L = ∞
//! (`preview_steps = None`) previews the whole queue and the held value beyond.
//!
//! The online [`OnlineState::step`] sums the window directly ([`super::kernel`]; for N_L = ∞
//! over the gains' decay horizon, the rest of the sequence, below 2⁻⁵⁶ of the whole, folded
//! into the last gain). The batch [`run`] gets every sample's sum from the backward recursion
//! ([`super::recursion`]), O(N) whatever N_L, then runs the state update of [`super::servo`]
//! (in closed-loop form on the AVX2 path, `paired`). Both agree to round-off: the
//! same equations, the terms added in another order.

use std::sync::Arc;

use super::config::GeneratorConfig;
use super::gains::PreviewGains;
use super::kernel::preview_sum;
use super::layout::{StateLayout, MAX_NU, MAX_NX};
use super::queue::PreviewQueue;
use super::servo::{RunBuffers, Tick, RUN_CHUNK};
use crate::error::{Error, Result};
use crate::invalid;

/// One pattern sample, reported by `step` for the sample it consumed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatternSample {
    /// Sample index k since the last reset.
    pub index: usize,
    /// Pattern state X(k); the first `nx` entries are used.
    pub state: [f64; MAX_NX],
    /// Where r, ṙ, r̈, H, Ḣ sit in `state` and u, w in `input`.
    pub layout: &'static StateLayout,
    /// State dimension.
    pub nx: usize,
    /// Pattern ZMP p(k) = C X(k) + d(k) [m].
    pub zmp: [f64; 2],
    /// Reference p_d(k) [m].
    pub zmp_ref: [f64; 2],
    /// Known offset d(k) [m].
    pub zmp_offset: [f64; 2],
    /// ZMP fed to the integral term: the measured one when given, else `zmp` [m].
    pub zmp_feedback: [f64; 2],
    /// Error sum after this sample [m].
    pub error_sum: [f64; 2],
    /// Input u(k); the first `nu` entries are used.
    pub input: [f64; MAX_NU],
    /// Input dimension.
    pub nu: usize,
}

/// The pattern at one instant between two samples: COM and HAM with their derivatives.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PatternPoint {
    /// [r, ṙ, r̈] of the COM, each (x, y): [m], [m/s], [m/s²].
    pub com: [[f64; 2]; 3],
    /// [H, Ḣ] of the horizontal angular momentum about the COM, each (x, y): [kg·m²/s],
    /// [kg·m²/s²]; zeros for the table-cart model.
    pub ham: [[f64; 2]; 2],
}

impl PatternSample {
    /// The pattern `tau` seconds after this sample's instant k·Δt, exactly as the model
    /// evolves (jerk u(k) and Ḧ = w(k) constant over the period), for 0 ≤ τ ≤ Δt; at τ = Δt it
    /// is the next sample's state. Per axis a:
    ///
    /// ```text
    /// com[0][a] = r + ṙ τ + r̈ τ²/2 + u τ³/6      ham[0][a] = H + Ḣ τ + w τ²/2
    /// com[1][a] = ṙ + r̈ τ + u τ²/2               ham[1][a] = Ḣ + w τ
    /// com[2][a] = r̈ + u τ
    /// ```
    ///
    /// with r, ṙ, r̈, H, Ḣ read from `state` and u, w from `input` at the blocks of `layout`;
    /// `ham` is zero for the table-cart model. τ outside [0, Δt] extrapolates the same
    /// polynomials.
    pub fn at(&self, tau: f64) -> PatternPoint {
        let l = self.layout;
        let (x, u) = (&self.state, &self.input);
        let pair = |block: usize| StateLayout::pair(block).map(|i| x[i]);
        let (r, rd, rdd) = (pair(l.com), pair(l.com_vel), pair(l.com_acc));
        let jerk = StateLayout::pair(l.jerk).map(|i| u[i]);
        let (t2, t3) = (tau * tau / 2.0, tau * tau * tau / 6.0);
        let mut point = PatternPoint::default();
        for a in 0..2 {
            point.com[0][a] = r[a] + rd[a] * tau + rdd[a] * t2 + jerk[a] * t3;
            point.com[1][a] = rd[a] + rdd[a] * tau + jerk[a] * t2;
            point.com[2][a] = rdd[a] + jerk[a] * tau;
        }
        if let (Some(h), Some(hd), Some(w)) = (l.ham, l.ham_rate, l.ham_acc) {
            let (h, hd) = (pair(h), pair(hd));
            let w = StateLayout::pair(w).map(|i| u[i]);
            for a in 0..2 {
                point.ham[0][a] = h[a] + hd[a] * tau + w[a] * t2;
                point.ham[1][a] = hd[a] + w[a] * tau;
            }
        }
        point
    }
}

/// The mutable part of a generator: pattern state, error sum and preview queue.
#[derive(Debug, Clone)]
pub struct OnlineState {
    layout: &'static StateLayout,
    nx: usize,
    nu: usize,
    state: [f64; MAX_NX],
    error_sum: [f64; 2],
    index: usize,
    queue: PreviewQueue,
}

impl OnlineState {
    /// At rest at the origin, empty queue.
    pub fn new(gains: &PreviewGains) -> Self {
        Self {
            layout: gains.layout,
            nx: gains.nx,
            nu: gains.nu,
            state: [0.0; MAX_NX],
            error_sum: [0.0; 2],
            index: 0,
            queue: PreviewQueue::new(),
        }
    }

    /// Current pattern state X(k), (nx,).
    pub fn state(&self) -> &[f64] {
        &self.state[..self.nx]
    }

    /// Current error sum Σ (p − p_d), (2,) [m].
    pub fn error_sum(&self) -> [f64; 2] {
        self.error_sum
    }

    /// Samples consumed since the last reset.
    pub fn index(&self) -> usize {
        self.index
    }

    /// The preview queue (read access).
    pub fn queue(&self) -> &PreviewQueue {
        &self.queue
    }

    /// Samples queued, including the one the next step consumes.
    pub fn pending(&self) -> usize {
        self.queue.len()
    }

    /// Sets the state (all zeros when `None`) and the error sum, restarts the index and, if
    /// `clear_queue`, drops the queued references.
    pub fn reset(
        &mut self,
        state: Option<&[f64]>,
        error_sum: [f64; 2],
        clear_queue: bool,
    ) -> Result<()> {
        let mut new_state = [0.0; MAX_NX];
        if let Some(s) = state {
            if s.len() != self.nx {
                return Err(invalid!(
                    "state must have {} entries, got {}",
                    self.nx,
                    s.len()
                ));
            }
            if let Some(i) = s.iter().position(|x| !x.is_finite()) {
                return Err(invalid!("state[{i}] = {} is not finite", s[i]));
            }
            new_state[..self.nx].copy_from_slice(s);
        }
        if !(error_sum[0].is_finite() && error_sum[1].is_finite()) {
            return Err(invalid!("error_sum must be finite, got {error_sum:?}"));
        }
        self.state = new_state;
        self.error_sum = error_sum;
        self.index = 0;
        if clear_queue {
            self.queue.clear();
        }
        Ok(())
    }

    /// Appends references (and known offsets) at the end of the queue.
    pub fn push(&mut self, reference: &[[f64; 2]], offset: Option<&[[f64; 2]]>) -> Result<()> {
        let len = self.queue.len();
        self.queue.write(len, reference, offset)
    }

    /// Overwrites the queue from `ahead` samples on (0 = the sample the next step consumes),
    /// appending past its end. Use to replan the future without touching the past.
    pub fn replace(
        &mut self,
        ahead: usize,
        reference: &[[f64; 2]],
        offset: Option<&[[f64; 2]]>,
    ) -> Result<()> {
        self.queue.write(ahead, reference, offset)
    }

    /// Drops queued samples beyond the first `keep`.
    pub fn truncate(&mut self, keep: usize) {
        self.queue.truncate(keep);
    }

    /// Consumes one reference sample: reports X(k), p(k) and advances to X(k+1).
    ///
    /// `measured_zmp` [m], when given, replaces C X(k) + d(k) in the integral term (the paper's
    /// walking-stabilizer mode). A non-finite measurement, or an empty queue, is refused
    /// without changing anything.
    pub fn step(
        &mut self,
        gains: &PreviewGains,
        measured_zmp: Option<[f64; 2]>,
    ) -> Result<PatternSample> {
        let (nx, nu) = (self.nx, self.nu);
        if nx != gains.nx || nu != gains.nu {
            return Err(invalid!(
                "these gains belong to another model (nx = {}, not {nx})",
                gains.nx
            ));
        }
        if let Some(m) = measured_zmp {
            if !(m[0].is_finite() && m[1].is_finite()) {
                return Err(invalid!(
                    "measured_zmp = ({}, {}) is not finite",
                    m[0],
                    m[1]
                ));
            }
        }
        let Some((zmp_ref, zmp_offset)) = self.queue.get(0) else {
            return Err(Error::EmptyQueue(format!(
                "no reference queued for sample {}: push zmp_ref before stepping",
                self.index
            )));
        };
        let mut preview = [0.0; MAX_NU];
        let kernel = gains.kernel();
        let window = self.queue.window(kernel.steps)?;
        preview_sum(&kernel.rows, &kernel.active, window, &mut preview[..nu]);
        let sample = self.advance(gains, zmp_ref, zmp_offset, measured_zmp, &preview)?;
        self.queue.pop();
        Ok(sample)
    }

    /// The servo update for one sample given its preview sum Σ G(j) p̃(k+j) (`preview`, nu):
    /// [`super::servo`], shared with the batch `run`. Nothing changes when it fails.
    fn advance(
        &mut self,
        gains: &PreviewGains,
        zmp_ref: [f64; 2],
        zmp_offset: [f64; 2],
        measured_zmp: Option<[f64; 2]>,
        preview: &[f64; MAX_NU],
    ) -> Result<PatternSample> {
        let (nx, nu) = (self.nx, self.nu);
        let mut next = self.state;
        let mut error_sum = self.error_sum;
        let tick = Tick {
            zmp_ref,
            zmp_offset,
            measured: measured_zmp,
            preview: *preview,
        };
        let out = gains.servo.advance(&mut next, &mut error_sum, &tick);
        if next[..nx].iter().any(|v| !v.is_finite()) {
            return Err(diverged(self.index));
        }
        let mut input = [0.0; MAX_NU];
        input[..nu].copy_from_slice(&out.input[..nu]);
        let sample = PatternSample {
            index: self.index,
            state: self.state,
            layout: self.layout,
            nx,
            zmp: out.zmp,
            zmp_ref,
            zmp_offset,
            zmp_feedback: out.feedback,
            error_sum,
            input,
            nu,
        };
        self.state = next;
        self.error_sum = error_sum;
        self.index += 1;
        Ok(sample)
    }
}

/// The error of a pattern that left the floating-point range at sample `k`.
fn diverged(k: usize) -> Error {
    invalid!("the pattern diverged to a non-finite state at sample {k}; inputs too large?")
}

/// A generated pattern: N samples, row-major arrays.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Samples N.
    pub len: usize,
    /// Where r, ṙ, r̈, H, Ḣ sit in `state` and u, w in `input`.
    pub layout: &'static StateLayout,
    /// State dimension nx.
    pub nx: usize,
    /// Input dimension nu.
    pub nu: usize,
    /// Period Δt [s].
    pub dt: f64,
    /// X(k), (N, nx).
    pub state: Vec<f64>,
    /// Pattern ZMP p(k) = C X(k) + d(k), (N, 2) [m].
    pub zmp: Vec<f64>,
    /// Reference p_d(k), (N, 2) [m].
    pub zmp_ref: Vec<f64>,
    /// Known offset d(k), (N, 2) [m]; `None` when none was given (d = 0).
    pub zmp_offset: Option<Vec<f64>>,
    /// Error sum after sample k, (N, 2) [m].
    pub error_sum: Vec<f64>,
    /// Input u(k), (N, nu).
    pub input: Vec<f64>,
}

impl Trajectory {
    /// Columns `block*2 .. block*2+2` of the state, (N, 2); zeros when the model lacks them.
    pub fn state_block(&self, block: usize) -> Vec<f64> {
        let mut out = vec![0.0; 2 * self.len];
        if 2 * block + 2 > self.nx {
            return out;
        }
        for k in 0..self.len {
            out[2 * k] = self.state[k * self.nx + 2 * block];
            out[2 * k + 1] = self.state[k * self.nx + 2 * block + 1];
        }
        out
    }
}

/// p̃ = p_d − d per axis, (N,) each [m].
fn effective_reference(zmp_ref: &[[f64; 2]], zmp_offset: Option<&[[f64; 2]]>) -> [Vec<f64>; 2] {
    std::array::from_fn(|axis| match zmp_offset {
        Some(d) => zmp_ref
            .iter()
            .zip(d)
            .map(|(p, d)| p[axis] - d[axis])
            .collect(),
        None => zmp_ref.iter().map(|p| p[axis]).collect(),
    })
}

/// The preview sums Σ_{j=1..N_L} G(j) p̃(k+j), (N, nu) in `[f64; MAX_NU]` rows, of a whole
/// reference by the direct kernel of `step` (O(N · N_L)): the test oracle of the recursion
/// [`run`] uses. `zmp_ref`, `zmp_offset` (N, 2) [m], held past the end.
pub fn preview_sums_direct(
    gains: &PreviewGains,
    zmp_ref: &[[f64; 2]],
    zmp_offset: Option<&[[f64; 2]]>,
) -> Result<Vec<[f64; MAX_NU]>> {
    let mut online = OnlineState::new(gains);
    online.push(zmp_ref, zmp_offset)?;
    let kernel = gains.kernel();
    let mut out = vec![[0.0; MAX_NU]; zmp_ref.len()];
    for sums in &mut out {
        let window = online.queue.window(kernel.steps)?;
        preview_sum(&kernel.rows, &kernel.active, window, &mut sums[..gains.nu]);
        online.queue.pop();
    }
    Ok(out)
}

/// The preview sums of a whole reference by the backward recursion ([`super::recursion`]):
/// O(N), whatever N_L.
pub fn preview_sums(
    gains: &PreviewGains,
    zmp_ref: &[[f64; 2]],
    zmp_offset: Option<&[[f64; 2]]>,
) -> Result<Vec<[f64; MAX_NU]>> {
    PreviewQueue::check(zmp_ref, zmp_offset)?;
    let [px, py] = effective_reference(zmp_ref, zmp_offset);
    let mut out = vec![[0.0; MAX_NU]; zmp_ref.len()];
    gains.window_sums.sums([&px, &py], &mut out);
    Ok(out)
}

/// Runs the servo over a whole reference from rest at X(0) = [p_d(0), 0, …], error sum 0.
/// `zmp_ref` and `zmp_offset` are (N, 2) [m]; `zmp_offset` is the known d(k) (0 if `None`).
///
/// The preview sums do not depend on the state, so they are computed first for every sample
/// by the backward recursion ([`preview_sums`], O(N) whatever N_L, also N_L = ∞); then the
/// state recursion runs through the update of `step`. When the problem splits per axis and
/// the CPU has AVX2 + FMA, both passes run with the two axes in SIMD lanes (`paired`), the
/// servo in closed-loop form. The result equals stepping to round-off: the same equations,
/// with the preview sums' terms (and, on the fast path, the update's) added in another order.
pub fn run(
    gains: &PreviewGains,
    zmp_ref: &[[f64; 2]],
    zmp_offset: Option<&[[f64; 2]]>,
) -> Result<Trajectory> {
    run_with(gains, zmp_ref, zmp_offset, Some(RUN_CHUNK))
}

/// [`run`] in portable code only (no AVX2 path): the oracle of the fast path's tests, and
/// what `run` does on other CPUs.
pub fn run_portable(
    gains: &PreviewGains,
    zmp_ref: &[[f64; 2]],
    zmp_offset: Option<&[[f64; 2]]>,
) -> Result<Trajectory> {
    run_with(gains, zmp_ref, zmp_offset, None)
}

/// [`run`] on the fast path in chunks of `fast_chunk` samples when the CPU has it
/// (`None`: portable).
fn run_with(
    gains: &PreviewGains,
    zmp_ref: &[[f64; 2]],
    zmp_offset: Option<&[[f64; 2]]>,
    fast_chunk: Option<usize>,
) -> Result<Trajectory> {
    let n = zmp_ref.len();
    if n == 0 {
        return Err(invalid!("zmp_ref must have at least one sample"));
    }
    PreviewQueue::check(zmp_ref, zmp_offset)?;
    let (nx, nu) = (gains.nx, gains.nu);
    let mut x0 = [0.0; MAX_NX];
    x0[..2].copy_from_slice(&zmp_ref[0]);
    let (mut state, mut zmp, mut error_sum, mut input) = (
        Vec::with_capacity(n * nx),
        Vec::with_capacity(2 * n),
        Vec::with_capacity(2 * n),
        Vec::with_capacity(n * nu),
    );
    let buffers = RunBuffers {
        state: &mut state.spare_capacity_mut()[..n * nx],
        zmp: &mut zmp.spare_capacity_mut()[..2 * n],
        error_sum: &mut error_sum.spare_capacity_mut()[..2 * n],
        input: &mut input.spare_capacity_mut()[..n * nu],
    };
    let fast = gains.fast_run.as_ref().filter(|f| f.available());
    let finite = match (fast, fast_chunk) {
        (Some(fast), Some(chunk)) => fast.run(chunk, x0, zmp_ref, zmp_offset, buffers),
        _ => {
            let previews = preview_sums(gains, zmp_ref, zmp_offset)?;
            gains.servo.run(x0, &previews, zmp_ref, zmp_offset, buffers)
        }
    };
    // SAFETY: both runs wrote every entry of the four buffers (the contract of the unsafe
    // traits `Servo` and `FastRun`), which are the first n · width entries of the capacity.
    unsafe {
        state.set_len(n * nx);
        zmp.set_len(2 * n);
        error_sum.set_len(2 * n);
        input.set_len(n * nu);
    }
    if !finite {
        // The first non-finite X(k+1): row k + 1 of the states, or the state after the end.
        let first = state
            .chunks_exact(nx)
            .skip(1)
            .position(|r| r.iter().any(|v| !v.is_finite()));
        return Err(diverged(first.unwrap_or(n - 1)));
    }
    Ok(Trajectory {
        len: n,
        layout: gains.layout,
        nx,
        nu,
        dt: gains.config.dt,
        state,
        zmp,
        zmp_ref: zmp_ref.as_flattened().to_vec(),
        zmp_offset: zmp_offset.map(|d| d.as_flattened().to_vec()),
        error_sum,
        input,
    })
}

/// A configured generator for Rust callers: shared gains plus one online state.
#[derive(Debug, Clone)]
pub struct Generator {
    gains: Arc<PreviewGains>,
    online: OnlineState,
}

impl Generator {
    /// Validates `config` and computes (or reuses cached) gains.
    pub fn new(config: &GeneratorConfig) -> Result<Self> {
        let gains = PreviewGains::cached(config)?;
        let online = OnlineState::new(&gains);
        Ok(Self { gains, online })
    }

    /// A generator on already computed gains, its online state at rest.
    pub fn from_gains(gains: Arc<PreviewGains>) -> Self {
        let online = OnlineState::new(&gains);
        Self { gains, online }
    }

    /// The gains.
    pub fn gains(&self) -> &Arc<PreviewGains> {
        &self.gains
    }

    /// The online state.
    pub fn online(&self) -> &OnlineState {
        &self.online
    }

    /// The online state, mutable (reset, push, replace, truncate).
    pub fn online_mut(&mut self) -> &mut OnlineState {
        &mut self.online
    }

    /// One online tick; see [`OnlineState::step`].
    pub fn step(&mut self, measured_zmp: Option<[f64; 2]>) -> Result<PatternSample> {
        self.online.step(&self.gains, measured_zmp)
    }

    /// Batch run; see [`run`]. Leaves the online state untouched.
    pub fn run(&self, zmp_ref: &[[f64; 2]], zmp_offset: Option<&[[f64; 2]]>) -> Result<Trajectory> {
        run(&self.gains, zmp_ref, zmp_offset)
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::{offset, rel, rel_columns, walk};
    use super::super::{models, ModelKind};
    use super::*;
    use nalgebra::{SMatrix, SVector};

    fn gains(model: ModelKind, n_l: Option<usize>) -> PreviewGains {
        let mut config = GeneratorConfig::paper(model, crate::pattern::testing::paper_mass());
        config.preview_steps = n_l;
        PreviewGains::compute(&config).unwrap()
    }

    /// Steps a whole reference from rest at p_d(0), as `run` starts.
    fn stepped(
        g: &PreviewGains,
        reference: &[[f64; 2]],
        d: Option<&[[f64; 2]]>,
    ) -> Vec<PatternSample> {
        let mut online = OnlineState::new(g);
        let mut x0 = vec![0.0; g.nx];
        x0[..2].copy_from_slice(&reference[0]);
        online.reset(Some(&x0), [0.0; 2], true).unwrap();
        online.push(reference, d).unwrap();
        (0..reference.len())
            .map(|_| online.step(g, None).unwrap())
            .collect()
    }

    /// Tolerances of step vs run (see tests/test_generator.py): each state component within
    /// 1e-9 of its peak, the COM position and the ZMP within 1e-12.
    fn assert_round_off(a: &Trajectory, b: &Trajectory, what: &str) {
        let (nx, layout) = (a.nx, a.layout);
        assert!(rel_columns(&a.state, &b.state, nx) <= 1e-9, "{what}: state");
        let com = |t: &Trajectory| t.state_block(layout.com);
        assert!(rel_columns(&com(a), &com(b), 2) <= 1e-12, "{what}: COM");
        assert!(rel_columns(&a.zmp, &b.zmp, 2) <= 1e-12, "{what}: ZMP");
        assert!(
            rel_columns(&a.input, &b.input, a.nu) <= 1e-9,
            "{what}: input"
        );
    }

    /// The samples of `step` as a trajectory.
    fn as_trajectory(g: &PreviewGains, samples: &[PatternSample]) -> Trajectory {
        let mut t = run(g, &[[0.0; 2]], None).unwrap();
        t.len = samples.len();
        t.state = samples
            .iter()
            .flat_map(|s| s.state[..g.nx].to_vec())
            .collect();
        t.zmp = samples.iter().flat_map(|s| s.zmp).collect();
        t.input = samples
            .iter()
            .flat_map(|s| s.input[..g.nu].to_vec())
            .collect();
        t
    }

    #[test]
    fn online_step_equals_run_to_round_off() {
        let reference = walk(0.005);
        let d = offset(reference.len());
        for model in [ModelKind::TableCart, ModelKind::General] {
            for n_l in [Some(400), None] {
                let g = gains(model, n_l);
                let what = format!("{model:?} N_L = {n_l:?}");
                let online = as_trajectory(&g, &stepped(&g, &reference, Some(&d)));
                for batch in [
                    run(&g, &reference, Some(&d)),
                    run_portable(&g, &reference, Some(&d)),
                ] {
                    assert_round_off(&online, &batch.unwrap(), &what);
                }
            }
        }
    }

    /// The AVX2 path against the portable one, over several chunks, and chunking that does
    /// not change a bit.
    #[test]
    fn fast_run_equals_the_portable_run_and_ignores_chunking() {
        let reference: Vec<[f64; 2]> = walk(0.005).into_iter().cycle().take(5000).collect();
        let d = offset(reference.len());
        for model in [ModelKind::TableCart, ModelKind::General] {
            for n_l in [Some(400), None] {
                let g = gains(model, n_l);
                if !g.fast_run.as_ref().is_some_and(|f| f.available()) {
                    eprintln!("no AVX2 + FMA here: the portable path is the only one");
                    return;
                };
                for d in [None, Some(&d[..])] {
                    let what = format!("{model:?} N_L = {n_l:?}, offset {}", d.is_some());
                    let a = run(&g, &reference, d).unwrap();
                    assert_round_off(&a, &run_portable(&g, &reference, d).unwrap(), &what);
                    for chunk in [1, 7, 5000, 9999] {
                        let b = run_with(&g, &reference, d, Some(chunk)).unwrap();
                        assert_eq!(a, b, "{what}: chunk {chunk}");
                    }
                }
            }
        }
    }

    /// `at(τ)` is the model's own motion: A(τ) X + B(τ) U with the model matrices built for
    /// a period τ, the current sample at τ = 0 and the next one at τ = Δt.
    #[test]
    fn sample_at_is_the_exact_motion_between_samples() {
        fn check<const NX: usize, const NU: usize>(
            model: ModelKind,
            system: impl Fn(f64) -> (SMatrix<f64, NX, NX>, SMatrix<f64, NX, NU>),
        ) {
            let g = gains(model, Some(400));
            let samples = stepped(&g, &walk(g.config.dt), None);
            let l = g.layout;
            let dt = g.config.dt;
            // Errors relative to the peak of the entry over the walk.
            let peak: Vec<f64> = (0..NX)
                .map(|i| samples.iter().fold(0.0_f64, |m, s| m.max(s.state[i].abs())))
                .collect();
            let mut worst: f64 = 0.0;
            for pair in samples[1000..1400].windows(2) {
                let (s, next) = (&pair[0], &pair[1]);
                let x = SVector::<f64, NX>::from_fn(|i, _| s.state[i]);
                let u = SVector::<f64, NU>::from_fn(|i, _| s.input[i]);
                for tau in [0.0, 0.3 * dt, 0.77 * dt, dt] {
                    let (a, b) = system(tau);
                    let exact = a * x + b * u;
                    let p = s.at(tau);
                    let mut blocks = vec![
                        (l.com, p.com[0]),
                        (l.com_vel, p.com[1]),
                        (l.com_acc, p.com[2]),
                    ];
                    blocks.extend(l.ham.map(|h| (h, p.ham[0])));
                    blocks.extend(l.ham_rate.map(|h| (h, p.ham[1])));
                    for (block, value) in blocks {
                        for (a, i) in StateLayout::pair(block).into_iter().enumerate() {
                            let scale = peak[i];
                            worst = worst.max((value[a] - exact[i]).abs() / scale);
                            if tau == dt {
                                let e = (value[a] - next.state[i]).abs() / scale;
                                // X(k+1) comes from the closed-loop update, not from the
                                // reported u: the servo's cancellation, as in step vs run.
                                assert!(e <= 1e-10, "{model:?}: at(Δt) vs X(k+1) [{i}]: {e:e}");
                            }
                            if tau == 0.0 {
                                assert_eq!(value[a], s.state[i]);
                            }
                        }
                    }
                    if l.ham.is_none() {
                        assert_eq!(p.ham, [[0.0; 2]; 2]);
                    }
                }
            }
            assert!(worst <= 1e-13, "{model:?}: {worst:e}");
        }
        let (z, grav, m) = (0.3, 9.81, 16.424);
        check::<6, 2>(ModelKind::TableCart, |t| {
            let (a, b, _) = models::table_cart(t, z, grav);
            (a, b)
        });
        check::<10, 4>(ModelKind::General, |t| {
            let (a, b, _) = models::general(t, z, grav, m);
            (a, b)
        });
    }

    #[test]
    fn a_diverging_pattern_is_an_error_naming_the_sample() {
        let g = gains(ModelKind::General, Some(50));
        let mut reference = walk(0.005)[..300].to_vec();
        for p in &mut reference[200..] {
            *p = [1e306, -1e306];
        }
        for result in [
            run(&g, &reference, None),
            run_portable(&g, &reference, None),
        ] {
            let msg = result.unwrap_err().to_string();
            assert!(msg.contains("diverged") && msg.contains("sample"), "{msg}");
        }
        let ok = run(&g, &reference[..150], None).unwrap();
        assert!(
            rel(
                &ok.state,
                &run_portable(&g, &reference[..150], None).unwrap().state
            ) < 1e-9
        );
    }
}
