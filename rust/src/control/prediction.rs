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
use crate::dynamics::centroidal::centroidal_map;
use crate::dynamics::configuration::{checked_configuration, difference};
use crate::dynamics::Data;
use crate::error::{Error, Result};
use crate::invalid;
use crate::pattern::models::ham_rate_zmp_shift;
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
    let mut q = match q_guess {
        Some(g) => checked_configuration(model, &g[..nq], "q_guess")?,
        None => posture_guess(robot, plan[0].com, 0.0),
    };
    let mut qs = Vec::with_capacity(n * nq);
    let mut refused: Vec<RefusedSample> = Vec::new();
    let mut checked: Vec<CheckedSample> = Vec::new();
    let every = ((CHECKED_PERIOD / dt).round() as usize).max(1);
    let mut last_solved: Option<Vec<f64>> = None;
    let mut iterations = Vec::with_capacity(n);
    let mut max_residual: f64 = 0.0;
    for (k, target) in plan.iter().enumerate() {
        if let Some(g) = per_sample.filter(|_| k > 0) {
            q = checked_configuration(model, &g[k * nq..(k + 1) * nq], "q_guess")?;
        }
        let limit = if k == 0 { 200 } else { 50 };
        let start = q.clone();
        match solver.solve(model, target, &mut q, STANCE_TOLERANCE, limit) {
            Ok(s) => {
                max_residual = max_residual.max(s.residual);
                iterations.push(s.iterations);
                last_solved = Some(q.clone());
                if k % every == 0 {
                    let phase = |i: usize| {
                        if standing_still(plan, k, i) {
                            Phase::Stance
                        } else {
                            Phase::Swing
                        }
                    };
                    checked.push(CheckedSample {
                        pose: *target,
                        phases: [phase(0), phase(1)],
                        start: q.clone(),
                    });
                }
            }
            Err(failure) => {
                // Keep going: the hint must reach every refused sample of the plan.
                let sole = |j: usize, i: usize| if i == 0 { plan[j].left } else { plan[j].right };
                let standing = |j: usize, i: usize| standing_still(plan, j, i);
                let context = SampleContext::of(k, n, dt, &sole, &standing, com_height(plan, k));
                refused.push(RefusedSample {
                    pose: *target,
                    start,
                    failure,
                    context,
                });
                if refused.len() >= MAX_SCANNED {
                    break;
                }
                q = match &last_solved {
                    Some(good) => good.clone(),
                    None => posture_guess(robot, target.com, 0.0),
                };
                continue;
            }
        }
        qs.extend_from_slice(&q);
    }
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
    let mut ag = vec![0.0; 6 * nv];
    for k in 0..n {
        centroidal_map(model, &mut data, &qs[k * nq..(k + 1) * nq], &mut ag);
        for r in 0..6 {
            h[k * 6 + r] = (0..nv).map(|c| ag[r * nv + c] * v[k * nv + c]).sum();
        }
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
