//! Angular momentum predicted from the walking plan.
//!
//! With both sole frames (from the footstep plan, the swing foot along its trajectory), the
//! COM (pattern x, y at the constant height) and the base orientation (upright, heading given)
//! prescribed, the stance solver ([`super::stance`]) gives the configuration at every sample —
//! exactly for a 12-joint legs-only biped, with the rest of a bigger robot held at its nominal
//! posture. [`predict_momentum`] solves along a whole plan (warm-started from the previous
//! sample), takes v by central differences of q, and returns the centroidal momentum h = A_g v,
//! its rate, and the ZMP offset d = S Ḣ / (M g) that the generator previews as the known term of
//! the exact ZMP equation (see `shared/notes/walking.md`).

use super::diagnosis::{
    diagnose_plan, CheckedSample, Phase, RefusedSample, SampleContext, CHECKED_PERIOD, MAX_SCANNED,
};
use super::stance::{posture_guess, PlanPose, StanceSolver, StanceTasks};
use crate::dynamics::centroidal::momentum_at;
use crate::dynamics::configuration::{checked_configuration, difference};
use crate::dynamics::Data;
use crate::error::{Error, Result};
use crate::invalid;
use crate::pattern::models::ham_rate_zmp_shift;
use crate::pattern::Generator;
use crate::robot::Robot;

/// Newton tolerance of the stance solves [m or rad].
pub const STANCE_TOLERANCE: f64 = 1e-10;

/// The prediction along a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct MomentumPrediction {
    /// Samples N.
    pub len: usize,
    /// Configurations, (N, nq).
    pub q: Vec<f64>,
    /// Velocities by central differences, (N, nv).
    pub v: Vec<f64>,
    /// Centroidal momentum h = A_g v, (N, 6).
    pub h: Vec<f64>,
    /// Its rate ḣ by central differences, (N, 6).
    pub h_rate: Vec<f64>,
    /// The ZMP offset S Ḣ / (M g) of the HAM rate, (N, 2) [m].
    pub zmp_offset: Vec<f64>,
    /// Newton iterations taken, per sample.
    pub iterations: Vec<usize>,
    /// Largest task residual after convergence [m or rad].
    pub max_residual: f64,
}

/// Central (one-sided at the ends) difference stencil at sample `k` of `n`: (a, b, span).
fn stencil(k: usize, n: usize, dt: f64) -> (usize, usize, f64) {
    match k {
        0 => (0, 1, dt),
        _ if k == n - 1 => (n - 2, n - 1, dt),
        _ => (k - 1, k + 1, 2.0 * dt),
    }
}

/// Whether sole `i` (0 left) stands still at sample `k` of `plan` (it does not move from the
/// samples before and after: the plan holds a standing foot exactly).
fn standing_still(plan: &[PlanPose], k: usize, i: usize) -> bool {
    let at = |j: usize| if i == 0 { plan[j].left } else { plan[j].right };
    let still = |a: usize, b: usize| {
        (at(a).trans - at(b).trans).amax() < 1e-12 && (at(a).rot - at(b).rot).amax() < 1e-12
    };
    (k == 0 || still(k - 1, k)) && (k + 1 >= plan.len() || still(k, k + 1))
}

/// The COM's height above the standing soles at sample `k` [m].
fn com_height(plan: &[PlanPose], k: usize) -> f64 {
    let p = &plan[k];
    let ground = match (standing_still(plan, k, 0), standing_still(plan, k, 1)) {
        (true, false) => p.left.trans.z,
        (false, true) => p.right.trans.z,
        _ => p.left.trans.z.min(p.right.trans.z),
    };
    p.com.z - ground
}

/// The stance solves of samples `range` of `plan`: their solutions (in order, the refused
/// ones left out), and what the diagnosis needs.
struct Solved {
    qs: Vec<f64>,
    iterations: Vec<usize>,
    max_residual: f64,
    /// With their sample index.
    refused: Vec<(usize, RefusedSample)>,
    checked: Vec<(usize, CheckedSample)>,
}

/// Solves samples `range` of `plan` in order. `q`: the first solve's start; with `per_sample`
/// (N × nq) every sample after the plan's first starts from its own row instead (the solves
/// are then independent of each other), else from the solution before it. Stops scanning
/// after `MAX_SCANNED` refused samples.
fn solve_samples(
    robot: &Robot,
    solver: &mut StanceSolver,
    plan: &[PlanPose],
    dt: f64,
    range: std::ops::Range<usize>,
    mut q: Vec<f64>,
    per_sample: Option<&[f64]>,
) -> Result<Solved> {
    let model = &robot.model;
    let (n, nq) = (plan.len(), model.nq);
    let every = ((CHECKED_PERIOD / dt).round() as usize).max(1);
    let mut out = Solved {
        qs: Vec::with_capacity(range.len() * nq),
        iterations: Vec::with_capacity(range.len()),
        max_residual: 0.0,
        refused: Vec::new(),
        checked: Vec::new(),
    };
    let mut last_solved: Option<Vec<f64>> = None;
    let mut start = vec![0.0; nq];
    for k in range {
        let target = &plan[k];
        if let Some(g) = per_sample.filter(|_| k > 0) {
            q = checked_configuration(model, &g[k * nq..(k + 1) * nq], "q_guess")?;
        }
        let limit = if k == 0 { 200 } else { 50 };
        start.copy_from_slice(&q);
        match solver.solve(model, target, &mut q, STANCE_TOLERANCE, limit) {
            Ok(s) => {
                out.max_residual = out.max_residual.max(s.residual);
                out.iterations.push(s.iterations);
                if per_sample.is_none() {
                    last_solved = Some(q.clone());
                }
                if k % every == 0 {
                    let phase = |i: usize| {
                        if standing_still(plan, k, i) {
                            Phase::Stance
                        } else {
                            Phase::Swing
                        }
                    };
                    out.checked.push((
                        k,
                        CheckedSample {
                            pose: *target,
                            phases: [phase(0), phase(1)],
                            start: q.clone(),
                        },
                    ));
                }
            }
            Err(failure) => {
                // Keep going: the hint must reach every refused sample of the plan.
                let sole = |j: usize, i: usize| if i == 0 { plan[j].left } else { plan[j].right };
                let standing = |j: usize, i: usize| standing_still(plan, j, i);
                let context = SampleContext::of(k, n, dt, &sole, &standing, com_height(plan, k));
                out.refused.push((
                    k,
                    RefusedSample {
                        pose: *target,
                        start: start.clone(),
                        failure,
                        context,
                    },
                ));
                if out.refused.len() >= MAX_SCANNED {
                    break;
                }
                if per_sample.is_none() {
                    q = match &last_solved {
                        Some(good) => good.clone(),
                        None => posture_guess(robot, target.com, 0.0),
                    };
                }
                continue;
            }
        }
        out.qs.extend_from_slice(&q);
    }
    Ok(out)
}

/// Samples below which one thread solves a pass alone.
const MIN_SAMPLES_PER_THREAD: usize = 128;

/// Predicts q, v and the centroidal momentum of `robot` along `plan` (period `dt` [s]).
/// `q_guess`: the first solve's start (nq), or a start for every sample (N × nq, e.g. the
/// previous prediction's q when the plan changed a little); default: the posture over the
/// first COM, then each solution starts the next sample's solve.
pub fn predict_momentum(
    robot: &Robot,
    plan: &[PlanPose],
    dt: f64,
    q_guess: Option<&[f64]>,
) -> Result<MomentumPrediction> {
    predict_momentum_on(robot, plan, dt, q_guess, 1)
}

/// [`predict_momentum`] on up to `threads` threads: with a start for every sample the solves
/// are independent and split into contiguous chunks, one per thread (the same numbers as on
/// one thread, bit for bit); with one start they run in order on the calling thread.
pub fn predict_momentum_on(
    robot: &Robot,
    plan: &[PlanPose],
    dt: f64,
    q_guess: Option<&[f64]>,
    threads: usize,
) -> Result<MomentumPrediction> {
    let model = &robot.model;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(invalid!("dt must be positive, got {dt}"));
    }
    let n = plan.len();
    if n < 3 {
        return Err(invalid!(
            "the plan needs at least 3 samples for central differences, got {n}"
        ));
    }
    let mass = robot.mass();
    let g = robot.gravity();
    let weight = mass * g;
    if model.gravity.x != 0.0 || model.gravity.y != 0.0 || weight.is_nan() || weight <= 0.0 {
        return Err(invalid!(
            "the ZMP offset needs a massive robot under vertical gravity (mass {mass}, gravity {:?})",
            [model.gravity.x, model.gravity.y, model.gravity.z]
        ));
    }
    let (nq, nv) = (model.nq, model.nv);
    let mut solver = StanceSolver::new(model, StanceTasks::of(robot), &robot.posture)?;
    let per_sample = q_guess.filter(|g| g.len() == n * nq && n > 1);
    if let (Some(g), None) = (q_guess, per_sample) {
        if g.len() != nq {
            return Err(invalid!(
                "q_guess must have nq = {nq} or N × nq = {} entries, got {}",
                n * nq,
                g.len()
            ));
        }
    }
    let q = match q_guess {
        Some(g) => checked_configuration(model, &g[..nq], "q_guess")?,
        None => posture_guess(robot, plan[0].com, 0.0),
    };
    let threads = match per_sample {
        Some(_) => threads.clamp(1, (n / MIN_SAMPLES_PER_THREAD).max(1)),
        None => 1,
    };
    let solved = if threads == 1 {
        solve_samples(robot, &mut solver, plan, dt, 0..n, q, per_sample)?
    } else {
        let chunk = n.div_ceil(threads);
        let parts: Vec<Result<Solved>> = std::thread::scope(|scope| {
            let handles: Vec<_> = (0..threads)
                .map(|t| {
                    let range = t * chunk..((t + 1) * chunk).min(n);
                    let (mut solver, q) = (solver.clone(), q.clone());
                    scope.spawn(move || {
                        solve_samples(robot, &mut solver, plan, dt, range, q, per_sample)
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join().unwrap_or_else(|_| {
                        Err(Error::Internal("a prediction thread panicked".into()))
                    })
                })
                .collect()
        });
        let mut all = Solved {
            qs: Vec::with_capacity(n * nq),
            iterations: Vec::with_capacity(n),
            max_residual: 0.0,
            refused: Vec::new(),
            checked: Vec::new(),
        };
        for part in parts {
            let part = part?;
            all.qs.extend(part.qs);
            all.iterations.extend(part.iterations);
            all.max_residual = all.max_residual.max(part.max_residual);
            all.refused.extend(part.refused);
            all.checked.extend(part.checked);
        }
        // As one thread would have: scanning stops at the MAX_SCANNED-th refused sample.
        if all.refused.len() >= MAX_SCANNED {
            let last = all.refused[MAX_SCANNED - 1].0;
            all.refused.truncate(MAX_SCANNED);
            all.checked.retain(|(k, _)| *k < last);
        }
        all
    };
    let Solved {
        qs,
        iterations,
        max_residual,
        refused,
        checked,
    } = solved;
    let refused: Vec<RefusedSample> = refused.into_iter().map(|(_, r)| r).collect();
    let checked: Vec<CheckedSample> = checked.into_iter().map(|(_, c)| c).collect();
    if !refused.is_empty() {
        let why = diagnose_plan(robot, refused, &checked, STANCE_TOLERANCE, 50).map_or_else(
            || "the plan is not reachable".to_string(),
            |u| u.to_string(),
        );
        return Err(Error::InvalidArgument(why));
    }
    // v by central differences on the manifold.
    let mut v = vec![0.0; n * nv];
    let mut dv = vec![0.0; nv];
    for k in 0..n {
        let (a, b, span) = stencil(k, n, dt);
        difference(
            model,
            &qs[a * nq..(a + 1) * nq],
            &qs[b * nq..(b + 1) * nq],
            &mut dv,
        );
        for (dst, x) in v[k * nv..(k + 1) * nv].iter_mut().zip(&dv) {
            *dst = x / span;
        }
    }
    let mut data = Data::new(model);
    let mut h = vec![0.0; n * 6];
    for k in 0..n {
        let hk = momentum_at(
            model,
            &mut data,
            &qs[k * nq..(k + 1) * nq],
            &v[k * nv..(k + 1) * nv],
        );
        h[k * 6..(k + 1) * 6].copy_from_slice(&hk.to_array());
    }
    let mut h_rate = vec![0.0; n * 6];
    for k in 0..n {
        let (a, b, span) = stencil(k, n, dt);
        for r in 0..6 {
            h_rate[k * 6 + r] = (h[b * 6 + r] - h[a * 6 + r]) / span;
        }
    }
    if h_rate.iter().chain(&v).any(|x| !x.is_finite()) {
        return Err(invalid!("the prediction overflowed (dt = {dt} too small?)"));
    }
    let zmp_offset = (0..n)
        .flat_map(|k| ham_rate_zmp_shift([h_rate[6 * k + 3], h_rate[6 * k + 4]], mass, g))
        .collect();
    Ok(MomentumPrediction {
        len: n,
        q: qs,
        v,
        h,
        h_rate,
        zmp_offset,
        iterations,
        max_residual,
    })
}

/// Settings of the prediction ↔ pattern fixed point ([`settle`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PredictionSettings {
    /// The fixed point has settled when the ZMP offset changes by less than this between two
    /// passes [m].
    pub tolerance: f64,
    /// Most predictions made before giving up ([`Error::NotConverged`]).
    pub max_passes: usize,
    /// A replan's prediction starts this long before the replan, on the path already walked,
    /// so that the stance solver of a robot with joints beyond the 18 the plan fixes has
    /// settled its null space by the replan [s].
    pub lead_in: f64,
    /// A replan's predicted momentum replaces the old one over this time, with a min-jerk
    /// weight [s]: the new prediction steps where the pattern's preview changed, and a heavy
    /// robot's general pattern answered a centimetre step of the offset with a 25 cm ZMP
    /// excursion (Talos).
    pub blend: f64,
    /// Threads of a pass after the first (its solves are independent: each sample starts from
    /// its own last solution); 0: one per core the machine has
    /// (`std::thread::available_parallelism`). The result does not depend on it.
    pub threads: usize,
}

impl Default for PredictionSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-4,
            max_passes: 10,
            lead_in: 0.5,
            blend: 0.1,
            threads: 0,
        }
    }
}

impl PredictionSettings {
    /// The threads a pass runs on: `threads`, or one per core for 0.
    pub fn workers(&self) -> usize {
        match self.threads {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            n => n,
        }
    }

    /// Checks the numbers; the message names the setting.
    pub fn validate(&self) -> Result<()> {
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return Err(invalid!(
                "prediction_tolerance must be positive [m], got {}",
                self.tolerance
            ));
        }
        if self.max_passes == 0 {
            return Err(invalid!("prediction_passes must be ≥ 1, got 0"));
        }
        for (name, x) in [
            ("prediction lead_in", self.lead_in),
            ("prediction blend", self.blend),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(invalid!("{name} must be finite and ≥ 0 [s], got {x}"));
            }
        }
        Ok(())
    }
}

/// Where the pattern of a fixed point starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PatternStart<'a> {
    /// At rest over the first reference, error sum 0: the walk's start (the batch run).
    AtRest,
    /// From a generator state: X and the error sum (a replan mid-walk).
    State {
        /// Pattern state X, (nx,).
        state: &'a [f64],
        /// Error sum [m].
        error_sum: [f64; 2],
    },
}

/// The momentum a replanned tail blends from: the known offset, HAM and HAM rate the walk
/// previewed for the same samples, (M, 2) each.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prior<'a> {
    /// Known ZMP offset [m].
    pub zmp_offset: &'a [[f64; 2]],
    /// Known HAM [kg·m²/s].
    pub ham: &'a [[f64; 2]],
    /// Its rate [N·m].
    pub ham_rate: &'a [[f64; 2]],
}

/// The settled fixed point over M generator samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Settled {
    /// Known ZMP offset d = S Ḣ / (M g), (M, 2) [m].
    pub zmp_offset: Vec<[f64; 2]>,
    /// Known HAM of the legs, (M, 2) [kg·m²/s].
    pub ham: Vec<[f64; 2]>,
    /// Its rate, (M, 2) [N·m].
    pub ham_rate: Vec<[f64; 2]>,
    /// The stance configurations, (M, nq).
    pub q: Vec<f64>,
    /// The pattern's COM (x, y) for the final offset, (M, 2) [m].
    pub com: Vec<[f64; 2]>,
    /// Predictions made.
    pub passes: usize,
    /// max |Δd| between consecutive offsets [m], one per pass (the first against the starting
    /// offset: zero at the walk's start, the prior's for a replan).
    pub changes: Vec<f64>,
}

/// The pattern's COM (x, y) over `zmp_ref` with known offset `offset`, from `start`.
fn pattern_com(
    generator: &Generator,
    start: PatternStart<'_>,
    zmp_ref: &[[f64; 2]],
    offset: Option<&[[f64; 2]]>,
) -> Result<Vec<[f64; 2]>> {
    match start {
        PatternStart::AtRest => {
            let traj = generator.run(zmp_ref, offset)?;
            let com = traj.state_block(0);
            Ok(com.chunks_exact(2).map(|c| [c[0], c[1]]).collect())
        }
        PatternStart::State { state, error_sum } => {
            let mut gen = generator.clone();
            let online = gen.online_mut();
            online.reset(Some(state), error_sum, true)?;
            online.push(zmp_ref, offset)?;
            let com_block = gen.gains().layout.com;
            (0..zmp_ref.len())
                .map(|_| {
                    let s = gen.step(None)?;
                    let [a, b] = crate::pattern::layout::StateLayout::pair(com_block);
                    Ok([s.state[a], s.state[b]])
                })
                .collect()
        }
    }
}

/// The min-jerk weight 0 → 1 over `span` samples (1 from `span` on; all 1 for `span` = 0).
fn blend_weight(k: usize, span: f64) -> f64 {
    if span <= 0.0 {
        return 1.0;
    }
    crate::plan::min_jerk(k as f64 / span)[0]
}

fn rows(flat: &[f64], width: usize, col: usize, from: usize) -> Vec<[f64; 2]> {
    flat.chunks_exact(width)
        .skip(from)
        .map(|r| [r[col], r[col + 1]])
        .collect()
}

/// The prediction ↔ pattern fixed point: the pattern of `generator` over `zmp_ref` (M
/// samples, period Δt of the generator) from `start` gives the COM path; the stance
/// kinematics along `poses` with that COM ([`predict_momentum`]) gives the legs' momentum and
/// its ZMP offset; the offset changes the pattern — iterated until the offset moves by less
/// than `settings.tolerance`.
///
/// `poses` has `lead + M` samples: the first `lead` are the path already walked (their COM is
/// used as given; the stance solver settles over them), the last M get the pattern's COM
/// (x, y; their height as given). `prior` (a replan): the momentum previewed so far for these
/// M samples, which the new one replaces over `settings.blend` with a min-jerk weight, and the
/// starting offset of the iteration. `q_guess`: the first solve's start (nq); each pass after
/// the first starts every sample from its previous solution.
///
/// Errors: an unreachable sample ([`Error::InvalidArgument`], from the stance solver); no
/// settling within `settings.max_passes` ([`Error::NotConverged`], worded as a divergence when
/// the offset's changes grow).
#[allow(clippy::too_many_arguments)]
pub fn settle(
    robot: &Robot,
    generator: &Generator,
    start: PatternStart<'_>,
    zmp_ref: &[[f64; 2]],
    poses: &[PlanPose],
    lead: usize,
    prior: Option<Prior<'_>>,
    q_guess: Option<&[f64]>,
    settings: &PredictionSettings,
) -> Result<Settled> {
    settings.validate()?;
    let m = zmp_ref.len();
    if poses.len() != lead + m {
        return Err(invalid!(
            "the prediction needs {} poses (lead {lead} + {m} samples), got {}",
            lead + m,
            poses.len()
        ));
    }
    if let Some(p) = &prior {
        if [p.zmp_offset.len(), p.ham.len(), p.ham_rate.len()] != [m; 3] {
            return Err(invalid!(
                "the prior momentum must have {m} samples (as zmp_ref)"
            ));
        }
    }
    let dt = generator.gains().config.dt;
    let nq = robot.model.nq;
    let blend = settings.blend / dt;
    let mut offset: Option<Vec<[f64; 2]>> = prior.map(|p| p.zmp_offset.to_vec());
    let mut com = pattern_com(generator, start, zmp_ref, offset.as_deref())?;
    let mut path = poses.to_vec();
    let mut guess: Option<Vec<f64>> = q_guess.map(<[f64]>::to_vec);
    let mut changes = Vec::new();
    for pass in 1..=settings.max_passes {
        for (pose, c) in path[lead..].iter_mut().zip(&com) {
            pose.com.x = c[0];
            pose.com.y = c[1];
        }
        let full = predict_momentum_on(robot, &path, dt, guess.as_deref(), settings.workers())?;
        let mut new_offset = rows(&full.zmp_offset, 2, 0, lead);
        let mut ham = rows(&full.h, 6, 3, lead);
        let mut ham_rate = rows(&full.h_rate, 6, 3, lead);
        if let Some(p) = &prior {
            for k in 0..m {
                let w = blend_weight(k, blend);
                for a in 0..2 {
                    new_offset[k][a] =
                        p.zmp_offset[k][a] + w * (new_offset[k][a] - p.zmp_offset[k][a]);
                    ham[k][a] = p.ham[k][a] + w * (ham[k][a] - p.ham[k][a]);
                    ham_rate[k][a] = p.ham_rate[k][a] + w * (ham_rate[k][a] - p.ham_rate[k][a]);
                }
            }
        }
        let change = new_offset
            .iter()
            .zip(offset.iter().flatten().chain(std::iter::repeat(&[0.0; 2])))
            .map(|(a, b)| (a[0] - b[0]).abs().max((a[1] - b[1]).abs()))
            .fold(0.0_f64, f64::max);
        changes.push(change);
        com = pattern_com(generator, start, zmp_ref, Some(&new_offset))?;
        // From rest the first change is against no offset at all: it says nothing yet.
        let judged = pass > 1 || prior.is_some();
        if judged && change < settings.tolerance {
            return Ok(Settled {
                zmp_offset: new_offset,
                ham,
                ham_rate,
                q: full.q[lead * nq..].to_vec(),
                com,
                passes: pass,
                changes,
            });
        }
        offset = Some(new_offset);
        guess = Some(full.q);
    }
    Err(not_settled(&changes, settings))
}

/// The error of a fixed point that did not settle: a divergence when the offset's last
/// changes grew, else too few passes.
fn not_settled(changes: &[f64], settings: &PredictionSettings) -> Error {
    let n = changes.len();
    let growing = n >= 3 && changes[n - 1] > changes[n - 2] && changes[n - 2] > changes[n - 3];
    let list: Vec<String> = changes.iter().map(|c| format!("{c:.1e}")).collect();
    if growing || changes.last().is_some_and(|c| !c.is_finite() || *c > 1.0) {
        invalid!(
            "the momentum prediction diverges: the ZMP offset changed by [{}] m over {n} passes \
             (growing): the pattern and the legs' momentum push each other further each pass; \
             the plan is too fast or too long-stepped for this robot at this COM height \
             (lengthen [plan] single_support, shorten [plan] stride, or lower \
             [generator] com_height)",
            list.join(", ")
        )
    } else {
        Error::NotConverged {
            what: "the momentum prediction (ZMP offset changes per pass; raise [walk] \
                   prediction_passes or prediction_tolerance)",
            iterations: settings.max_passes,
            change: changes.last().copied().unwrap_or(f64::NAN),
        }
    }
}
