//! Angular momentum predicted from the walking plan.
//!
//! With both sole frames (from the footstep plan, the swing foot along its trajectory), the
//! COM (pattern x, y at the constant height) and the pelvis orientation (upright, heading
//! given) prescribed, the 18 coordinates of the legs-only biped are fixed: 6 + 6 + 3 + 3 task
//! equations for nv = 18 unknowns. [`solve_stance`] solves them by Newton's method on the
//! configuration manifold; [`predict_momentum`] does so along a whole plan (warm-started from the
//! previous sample), takes v by central differences of q, and returns the centroidal momentum
//! h = A_g v and its rate — the H_known(t), Ḣ_known(t) that the generator previews as the known
//! ZMP offset d = S Ḣ_known / (M g) (see `shared/notes/walking.md`).

use nalgebra::{DMatrix, DVector};

use super::controller::log3;
use crate::dynamics::centroidal::{center_of_mass, centroidal_map};
use crate::dynamics::configuration::{checked_configuration, difference, integrate};
use crate::dynamics::kinematics::{frame_jacobian, frame_placement, placements, Reference};
use crate::dynamics::spatial::{Se3, M3, V3};
use crate::dynamics::{Data, JointKind, Model};
use crate::error::{Error, Result};
use crate::invalid;

/// One sample of the plan: where the two soles, the COM and the pelvis must be.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanPose {
    /// World placement of the left sole frame.
    pub left: Se3,
    /// World placement of the right sole frame.
    pub right: Se3,
    /// COM position [m].
    pub com: V3,
    /// Pelvis (root body) orientation.
    pub pelvis: M3,
}

/// Which frames carry the foot tasks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StanceTasks {
    /// Frame index of the left sole.
    pub left: usize,
    /// Frame index of the right sole.
    pub right: usize,
}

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
    /// Newton iterations taken, per sample.
    pub iterations: Vec<usize>,
    /// Largest task residual after convergence [m or rad].
    pub max_residual: f64,
}

/// The 18 task residuals at `data` (after placements): left sole (position, orientation),
/// right sole, COM, pelvis orientation; world frame.
fn residual(
    model: &Model,
    data: &Data,
    tasks: &StanceTasks,
    target: &PlanPose,
    out: &mut DVector<f64>,
) {
    let mut k = 0;
    for (frame, goal) in [(tasks.left, &target.left), (tasks.right, &target.right)] {
        let x = frame_placement(model, data, frame);
        let dp = x.trans - goal.trans;
        let dr = log3(&(x.rot * goal.rot.transpose()));
        for i in 0..3 {
            out[k + i] = dp[i];
            out[k + 3 + i] = dr[i];
        }
        k += 6;
    }
    let c = center_of_mass(model, data) - target.com;
    let pelvis = log3(&(data.o_m_i[0].rot * target.pelvis.transpose()));
    for i in 0..3 {
        out[12 + i] = c[i];
        out[15 + i] = pelvis[i];
    }
}

/// The task Jacobian (18 × nv) at `q` (after placements): LWA sole Jacobians, COM Jacobian,
/// pelvis angular velocity in the world frame.
fn jacobian(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    tasks: &StanceTasks,
    out: &mut DMatrix<f64>,
) {
    let nv = model.nv;
    let mut block = vec![0.0; 6 * nv];
    for (row, frame) in [(0, tasks.left), (6, tasks.right)] {
        frame_jacobian(model, data, frame, Reference::LocalWorldAligned, &mut block);
        for r in 0..6 {
            for c in 0..nv {
                out[(row + r, c)] = block[r * nv + c];
            }
        }
    }
    centroidal_map(model, data, q, &mut block);
    let mass = model.mass();
    for r in 0..3 {
        for c in 0..nv {
            out[(12 + r, c)] = block[r * nv + c] / mass;
        }
    }
    // Pelvis: ω_world = R ω_local, the base's angular velocity coordinates v[3..6].
    let rot = data.o_m_i[0].rot;
    for r in 0..3 {
        for c in 0..nv {
            out[(15 + r, c)] = 0.0;
        }
        for j in 0..3 {
            out[(15 + r, 3 + j)] = rot[(r, j)];
        }
    }
}

/// Solves the stance tasks for q by damped Newton steps from `q_guess`. Returns q and the
/// iterations taken.
pub fn solve_stance(
    model: &Model,
    data: &mut Data,
    tasks: &StanceTasks,
    target: &PlanPose,
    q_guess: &[f64],
    tolerance: f64,
    max_iterations: usize,
) -> Result<(Vec<f64>, usize, f64)> {
    check_model(model)?;
    let mut q = checked_configuration(model, q_guess, "q_guess")?;
    let mut r = DVector::zeros(18);
    let mut jac = DMatrix::zeros(18, model.nv);
    let mut next = vec![0.0; model.nq];
    for it in 0..=max_iterations {
        placements(model, data, &q);
        residual(model, data, tasks, target, &mut r);
        let norm = r.amax();
        if r.iter().any(|x| !x.is_finite()) {
            return Err(Error::NotConverged {
                what: "stance kinematics (non-finite residual)",
                iterations: it,
                change: norm,
            });
        }
        if norm <= tolerance {
            return Ok((q, it, norm));
        }
        if it == max_iterations {
            return Err(Error::NotConverged {
                what: "stance kinematics (Newton)",
                iterations: it,
                change: norm,
            });
        }
        jacobian(model, data, &q, tasks, &mut jac);
        // Levenberg–Marquardt-damped Gauss–Newton step: (JᵀJ + μ I) Δ = −Jᵀ r.
        let jt = jac.transpose();
        let mu = 1e-10 + 1e-6 * norm * norm;
        let mut normal = &jt * &jac;
        for i in 0..model.nv {
            normal[(i, i)] += mu;
        }
        let rhs = -(&jt * &r);
        let step = normal.cholesky().ok_or(Error::NotConverged {
            what: "stance kinematics (singular Jacobian)",
            iterations: it,
            change: norm,
        })?;
        let mut dv = step.solve(&rhs);
        // Trust region: at most 0.2 rad (or m) per coordinate and step.
        let largest = dv.amax();
        if largest > 0.2 {
            dv *= 0.2 / largest;
        }
        integrate(model, &q, dv.as_slice(), 1.0, &mut next);
        q.copy_from_slice(&next);
    }
    unreachable!("the loop returns")
}

/// A starting guess for [`solve_stance`]: the base 0.1 m above `com`, knees bent (joints whose
/// name contains "knee" at 0.6 rad, hip and ankle pitch at −0.3): a straight knee is a singular
/// configuration for the Newton iteration.
pub fn bent_knee_guess(model: &Model, com: V3) -> Vec<f64> {
    let mut q = crate::dynamics::configuration::neutral(model);
    if model.floating_base() {
        q[0] = com.x;
        q[1] = com.y;
        q[2] = com.z + 0.1;
    }
    for b in &model.bodies {
        let name = b.joint_name.as_str();
        let value = if name.contains("knee") {
            0.6
        } else if name.contains("hip_pitch") || name.contains("ankle_pitch") {
            -0.3
        } else {
            continue;
        };
        if b.kind.nq() == 1 {
            q[b.idx_q] = value;
        }
    }
    q
}

fn check_model(model: &Model) -> Result<()> {
    if !model.floating_base() {
        return Err(invalid!("the prediction needs a floating-base model"));
    }
    if model.nv != 18
        || model
            .bodies
            .iter()
            .any(|b| matches!(b.kind, JointKind::Prismatic { .. }))
    {
        return Err(invalid!(
            "the stance tasks (two soles, COM, pelvis orientation: 18 equations) determine q only for \
             a 12-joint legs-only biped (nv = 18); this model has nv = {}",
            model.nv
        ));
    }
    Ok(())
}

/// Predicts q, v and the centroidal momentum along `plan` (period `dt`), starting the first
/// Newton solve from `q_guess`.
pub fn predict_momentum(
    model: &Model,
    tasks: &StanceTasks,
    plan: &[PlanPose],
    dt: f64,
    q_guess: &[f64],
) -> Result<MomentumPrediction> {
    check_model(model)?;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(invalid!("dt must be positive, got {dt}"));
    }
    let n = plan.len();
    if n < 3 {
        return Err(invalid!(
            "the plan needs at least 3 samples for central differences, got {n}"
        ));
    }
    let (nq, nv) = (model.nq, model.nv);
    let mut data = Data::new(model);
    let mut qs = Vec::with_capacity(n * nq);
    let mut iterations = Vec::with_capacity(n);
    let mut guess = q_guess.to_vec();
    let mut max_residual: f64 = 0.0;
    for (k, target) in plan.iter().enumerate() {
        let solved = solve_stance(
            model,
            &mut data,
            tasks,
            target,
            &guess,
            1e-10,
            if k == 0 { 200 } else { 50 },
        );
        let (q, it, res) = match solved {
            Ok(s) => s,
            Err(Error::NotConverged { change, .. }) => {
                return Err(invalid!(
                    "the plan is not reachable at sample {k} (t = {:.3} s): the stance tasks (soles, \
                     COM {:?}, upright pelvis) leave a residual of {change:.2e}; the legs are too short \
                     for this COM height and stride (lower com_height or shorten the step)",
                    k as f64 * dt,
                    [target.com.x, target.com.y, target.com.z]
                ))
            }
            Err(other) => return Err(other),
        };
        max_residual = max_residual.max(res);
        iterations.push(it);
        qs.extend_from_slice(&q);
        guess = q;
    }
    // v by central differences on the manifold (one-sided at the ends).
    let mut v = vec![0.0; n * nv];
    let mut dv = vec![0.0; nv];
    for k in 0..n {
        let (a, b, span) = match k {
            0 => (0, 1, dt),
            _ if k == n - 1 => (n - 2, n - 1, dt),
            _ => (k - 1, k + 1, 2.0 * dt),
        };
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
        let (a, b, span) = match k {
            0 => (0, 1, dt),
            _ if k == n - 1 => (n - 2, n - 1, dt),
            _ => (k - 1, k + 1, 2.0 * dt),
        };
        for r in 0..6 {
            h_rate[k * 6 + r] = (h[b * 6 + r] - h[a * 6 + r]) / span;
        }
    }
    Ok(MomentumPrediction {
        len: n,
        q: qs,
        v,
        h,
        h_rate,
        iterations,
        max_residual,
    })
}
