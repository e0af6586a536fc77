//! The preview servo of paper eq. 6, online and batch.
//!
//! For each sample k (`shared/design.md`, "Generator semantics"):
//! ```text
//! p(k)   = C X(k) + d(k)            (or the measured ZMP, when one is fed back)
//! e_sum += p(k) − p_d(k)
//! u(k)   = −K_e e_sum − K_x X(k) − Σ_{j=1..N_L} G(j) (p_d(k+j) − d(k+j))
//! X(k+1) = A X(k) + B u(k)
//! ```
//! with p_d and d held at their last values past the end of what is queued. [`run`] is the
//! online [`OnlineState::step`] applied to a whole reference, so both agree exactly.

use std::sync::Arc;

use super::config::GeneratorConfig;
use super::gains::PreviewGains;
use super::kernel::preview_sum;
use super::queue::PreviewQueue;
use crate::error::{Error, Result};
use crate::invalid;

/// Largest state and input dimensions of the built-in models.
const MAX_NX: usize = 10;
const MAX_NU: usize = 4;

/// One pattern sample, reported by `step` for the sample it consumed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatternSample {
    /// Sample index k since the last reset.
    pub index: usize,
    /// Pattern state X(k); the first `nx` entries are used.
    pub state: [f64; MAX_NX],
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

/// The mutable part of a generator: pattern state, error sum and preview queue.
#[derive(Debug, Clone)]
pub struct OnlineState {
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
        let window = self.queue.window(gains.preview_steps())?;
        preview_sum(
            &gains.preview_rows,
            &gains.preview_active,
            window,
            &mut preview[..nu],
        );
        let sample = self.advance(gains, zmp_ref, zmp_offset, measured_zmp, &preview)?;
        self.queue.pop();
        Ok(sample)
    }

    /// The servo update for one sample given its preview sum Σ G(j) p̃(k+j) (`preview`, nu):
    /// the arithmetic shared by `step` and the batch `run`, so that both give the same bits.
    fn advance(
        &mut self,
        gains: &PreviewGains,
        zmp_ref: [f64; 2],
        zmp_offset: [f64; 2],
        measured_zmp: Option<[f64; 2]>,
        preview: &[f64; MAX_NU],
    ) -> Result<PatternSample> {
        let (nx, nu) = (self.nx, self.nu);
        let sys = &gains.sparse;
        let x = &self.state[..nx];
        let mut zmp = zmp_offset;
        sys.c.mul_add(x, &mut zmp);
        let feedback = measured_zmp.unwrap_or(zmp);
        let error_sum = [
            self.error_sum[0] + feedback[0] - zmp_ref[0],
            self.error_sum[1] + feedback[1] - zmp_ref[1],
        ];
        // u = −(Σ G(j) p̃(k+j) + K_e e_sum + K_x X)
        let mut input = *preview;
        sys.k_e.mul_add(&error_sum, &mut input);
        sys.k_x.mul_add(x, &mut input);
        for u in &mut input[..nu] {
            *u = -*u;
        }
        let mut next = [0.0; MAX_NX];
        sys.a.mul_add(x, &mut next);
        sys.b.mul_add(&input, &mut next);
        if next[..nx].iter().any(|v| !v.is_finite()) {
            return Err(invalid!(
                "the pattern diverged to a non-finite state at sample {}; inputs too large?",
                self.index
            ));
        }
        let sample = PatternSample {
            index: self.index,
            state: self.state,
            nx,
            zmp,
            zmp_ref,
            zmp_offset,
            zmp_feedback: feedback,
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

/// A generated pattern: N samples, row-major arrays.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Samples N.
    pub len: usize,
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
    /// Known offset d(k), (N, 2) [m].
    pub zmp_offset: Vec<f64>,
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

/// Runs the servo over a whole reference from rest at X(0) = [p_d(0), 0, …], error sum 0.
/// `zmp_ref` and `zmp_offset` are (N, 2) [m]; `zmp_offset` is the known d(k) (0 if `None`).
///
/// The preview sums do not depend on the state, so they are computed first for every sample
/// (split across the CPU's cores for long runs) with the same kernel as `step`, then the state
/// recursion runs through the same update: the result equals stepping, bit for bit.
pub fn run(
    gains: &PreviewGains,
    zmp_ref: &[[f64; 2]],
    zmp_offset: Option<&[[f64; 2]]>,
) -> Result<Trajectory> {
    let n = zmp_ref.len();
    if n == 0 {
        return Err(invalid!("zmp_ref must have at least one sample"));
    }
    let (nx, nu) = (gains.nx, gains.nu);
    // Validates the inputs exactly as the online queue does.
    PreviewQueue::new().write(0, zmp_ref, zmp_offset)?;
    let n_l = gains.preview_steps();
    // p̃ = p_d − d per axis, held at the last sample past the end.
    let mut effective = [vec![0.0; n + n_l + 1], vec![0.0; n + n_l + 1]];
    for (axis, e) in effective.iter_mut().enumerate() {
        for (i, slot) in e.iter_mut().enumerate() {
            let k = i.min(n - 1);
            let d = zmp_offset.map_or(0.0, |d| d[k][axis]);
            *slot = zmp_ref[k][axis] - d;
        }
    }
    let mut previews = vec![[0.0; MAX_NU]; n];
    let fill = |first: usize, chunk: &mut [[f64; MAX_NU]]| {
        for (i, out) in chunk.iter_mut().enumerate() {
            let k = first + i;
            let window = (
                &effective[0][k + 1..k + 1 + n_l],
                &effective[1][k + 1..k + 1 + n_l],
            );
            preview_sum(
                &gains.preview_rows,
                &gains.preview_active,
                window,
                &mut out[..nu],
            );
        }
    };
    // Only long runs (≳ 5 ms of work) are split: a spawned thread can wait a whole time slice
    // for a core (e.g. behind BLAS threads spinning in the same process).
    let threads = if n * n_l * nu >= 1 << 24 {
        std::thread::available_parallelism()
            .map_or(1, |t| t.get())
            .min(8)
    } else {
        1
    };
    if threads > 1 {
        let per = n.div_ceil(threads);
        std::thread::scope(|scope| {
            for (t, chunk) in previews.chunks_mut(per).enumerate() {
                let fill = &fill;
                scope.spawn(move || fill(t * per, chunk));
            }
        });
    } else {
        fill(0, &mut previews);
    }
    let mut online = OnlineState::new(gains);
    let mut x0 = vec![0.0; nx];
    x0[..2].copy_from_slice(&zmp_ref[0]);
    online.reset(Some(&x0), [0.0; 2], true)?;
    let mut traj = Trajectory {
        len: n,
        nx,
        nu,
        dt: gains.config.dt,
        state: Vec::with_capacity(n * nx),
        zmp: Vec::with_capacity(2 * n),
        zmp_ref: Vec::with_capacity(2 * n),
        zmp_offset: Vec::with_capacity(2 * n),
        error_sum: Vec::with_capacity(2 * n),
        input: Vec::with_capacity(n * nu),
    };
    for (k, preview) in previews.iter().enumerate() {
        let d = zmp_offset.map_or([0.0; 2], |d| d[k]);
        let s = online.advance(gains, zmp_ref[k], d, None, preview)?;
        traj.state.extend_from_slice(&s.state[..nx]);
        traj.zmp.extend_from_slice(&s.zmp);
        traj.zmp_ref.extend_from_slice(&s.zmp_ref);
        traj.zmp_offset.extend_from_slice(&s.zmp_offset);
        traj.error_sum.extend_from_slice(&s.error_sum);
        traj.input.extend_from_slice(&s.input[..nu]);
    }
    Ok(traj)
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
