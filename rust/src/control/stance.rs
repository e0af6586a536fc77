//! Whole-body stance kinematics: the configuration that puts both soles, the COM and the base
//! orientation where a plan sample says, for a robot of any size.
//!
//! The 18 task equations (two sole placements, 6 each; the COM, 3; the base orientation, 3)
//! fix a 12-joint legs-only biped completely; a robot with arms and a torso has freedom left,
//! which is held at the nominal posture: each Newton step is the damped least-squares task step
//! plus the posture error projected on the tasks' null space,
//!
//! ```text
//! Δq = Jᵀ (J Jᵀ + μ I)⁻¹ (−r)  +  (I − Q Qᵀ) (q_posture ⊖ q),      Q R = Jᵀ
//! ```
//!
//! so that the solution meets the tasks and is, among the configurations that do, the one
//! nearest the posture (to first order). μ = 10⁻¹⁰ + 10⁻⁶ ‖r‖² (Levenberg–Marquardt); the
//! projector uses an orthonormal basis Q of the task rows, not the damped inverse, so the
//! posture never pulls on the tasks; for a square J (a legs-only biped) it vanishes and this is
//! the damped Gauss–Newton step.
//! Joints are clamped into their limits after every step; a target that needs a joint beyond
//! its limit leaves a residual, reported with the joints at their limits.

use nalgebra::{DMatrix, DVector};

use crate::dynamics::centroidal::centroidal_map;
use crate::dynamics::configuration::{checked_configuration, difference, integrate};
use crate::dynamics::kinematics::{frame_jacobian, frame_placement, placements, Reference};
use crate::dynamics::spatial::{log3, Se3, M3, V3};
use crate::dynamics::{Data, JointKind, Model};
use crate::error::{Error, Result};
use crate::invalid;
use crate::robot::Robot;

/// Number of task equations.
pub const TASK_ROWS: usize = 18;

/// One sample of a plan: where the two soles, the COM and the base must be.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanPose {
    /// World placement of the left sole frame.
    pub left: Se3,
    /// World placement of the right sole frame.
    pub right: Se3,
    /// COM position [m].
    pub com: V3,
    /// Base orientation.
    pub base: M3,
}

/// Which frames carry the tasks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StanceTasks {
    /// Frame index of the left sole.
    pub left: usize,
    /// Frame index of the right sole.
    pub right: usize,
    /// Frame index of the base (orientation task).
    pub base: usize,
}

impl StanceTasks {
    /// The soles and the base of `robot`.
    pub fn of(robot: &Robot) -> Self {
        Self {
            left: robot.soles[0].frame,
            right: robot.soles[1].frame,
            base: robot.base,
        }
    }
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StanceSolution {
    /// Newton iterations taken.
    pub iterations: usize,
    /// Largest task residual [m or rad].
    pub residual: f64,
}

/// Why a solve failed: the residual left and the joints that ended at a limit (typed, so that
/// callers add their context — the sample, the time — to the message).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}", self.describe())]
pub struct StanceFailure {
    /// Largest task residual [m or rad].
    pub residual: f64,
    /// Names of the joints at a position limit in the last iterate.
    pub at_limits: Vec<String>,
    /// Iterations run.
    pub iterations: usize,
}

impl StanceFailure {
    /// "residual 3.1e-2; joints at their limits: [..]" for error messages.
    pub fn describe(&self) -> String {
        if self.at_limits.is_empty() {
            format!("residual {:.2e}", self.residual)
        } else {
            format!(
                "residual {:.2e}; joints at their limits: {:?}",
                self.residual, self.at_limits
            )
        }
    }
}

/// The workspace of the stance solver for one model (allocation-free after construction).
#[derive(Debug, Clone)]
pub struct StanceSolver {
    tasks: StanceTasks,
    posture: Vec<f64>,
    data: Data,
    r: DVector<f64>,
    jac: DMatrix<f64>,
    normal: DMatrix<f64>,
    block: Vec<f64>,
    ag: Vec<f64>,
    step: DVector<f64>,
    posture_error: DVector<f64>,
    projected: DVector<f64>,
    rhs: DVector<f64>,
    next: Vec<f64>,
    /// Cholesky factors (lower) of J Jᵀ + μ I (the task step) and of J Jᵀ (the projector).
    damped: DMatrix<f64>,
    undamped: DMatrix<f64>,
    /// J with the columns of the joints at a limit zeroed (the posture's projector), and its
    /// J Jᵀ.
    free_jac: DMatrix<f64>,
    free_normal: DMatrix<f64>,
}

/// The lower Cholesky factor of `a + shift I` (symmetric positive definite, n × n) into `l`,
/// in place and without allocating; false when it is not positive definite.
fn cholesky_into(a: &DMatrix<f64>, shift: f64, l: &mut DMatrix<f64>) -> bool {
    let n = a.nrows();
    for j in 0..n {
        let mut d = a[(j, j)] + shift;
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        l[(j, j)] = d;
        for i in j + 1..n {
            let mut x = a[(i, j)];
            for k in 0..j {
                x -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = x / d;
        }
    }
    true
}

/// Solves L Lᵀ x = b in place (`l` from [`cholesky_into`]).
fn cholesky_solve(l: &DMatrix<f64>, b: &mut DVector<f64>) {
    let n = l.nrows();
    for i in 0..n {
        let mut x = b[i];
        for k in 0..i {
            x -= l[(i, k)] * b[k];
        }
        b[i] = x / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut x = b[i];
        for k in i + 1..n {
            x -= l[(k, i)] * b[k];
        }
        b[i] = x / l[(i, i)];
    }
}

/// Largest change of one coordinate in a Newton step [rad or m] (a trust region).
const MAX_STEP: f64 = 0.2;
/// The posture term has settled when its null-space step is below this [rad] (a micro-radian:
/// far below anything the momentum feels).
const POSTURE_TOLERANCE: f64 = 1e-6;

impl StanceSolver {
    /// A solver of `tasks` on `model` holding the free joints at `posture` (nq).
    pub fn new(model: &Model, tasks: StanceTasks, posture: &[f64]) -> Result<Self> {
        if !model.floating_base() {
            return Err(invalid!("the stance tasks need a floating-base model"));
        }
        if model
            .bodies
            .iter()
            .any(|b| matches!(b.kind, JointKind::Prismatic { .. }))
        {
            return Err(invalid!(
                "the stance solver handles revolute joints only (the model has a prismatic joint)"
            ));
        }
        for f in [tasks.left, tasks.right, tasks.base] {
            if f >= model.frames.len() {
                return Err(invalid!("frame index {f} out of range"));
            }
        }
        let posture = checked_configuration(model, posture, "posture")?;
        let nv = model.nv;
        Ok(Self {
            tasks,
            posture,
            data: Data::new(model),
            r: DVector::zeros(TASK_ROWS),
            jac: DMatrix::zeros(TASK_ROWS, nv),
            normal: DMatrix::zeros(TASK_ROWS, TASK_ROWS),
            block: vec![0.0; 6 * nv],
            ag: vec![0.0; 6 * nv],
            step: DVector::zeros(nv),
            posture_error: DVector::zeros(nv),
            projected: DVector::zeros(TASK_ROWS),
            rhs: DVector::zeros(TASK_ROWS),
            next: vec![0.0; model.nq],
            damped: DMatrix::zeros(TASK_ROWS, TASK_ROWS),
            undamped: DMatrix::zeros(TASK_ROWS, TASK_ROWS),
            free_jac: DMatrix::zeros(TASK_ROWS, nv),
            free_normal: DMatrix::zeros(TASK_ROWS, TASK_ROWS),
        })
    }

    /// The task residuals at the current placements: left sole (position, orientation), right
    /// sole, COM, base orientation; world frame.
    fn residual(&mut self, model: &Model, target: &PlanPose) {
        let t = self.tasks;
        let data = &self.data;
        let mut k = 0;
        for (frame, goal) in [(t.left, &target.left), (t.right, &target.right)] {
            let x = frame_placement(model, data, frame);
            let dp = x.trans - goal.trans;
            let dr = log3(&(x.rot * goal.rot.transpose()));
            for i in 0..3 {
                self.r[k + i] = dp[i];
                self.r[k + 3 + i] = dr[i];
            }
            k += 6;
        }
        let c = crate::dynamics::centroidal::center_of_mass(model, data) - target.com;
        let base = frame_placement(model, data, t.base).rot;
        let dr = log3(&(base * target.base.transpose()));
        for i in 0..3 {
            self.r[12 + i] = c[i];
            self.r[15 + i] = dr[i];
        }
    }

    /// The task Jacobian (18 × nv) at `q`: world-aligned sole Jacobians, the COM Jacobian
    /// (A_g's linear rows / M), the base's angular velocity in the world frame.
    fn jacobian(&mut self, model: &Model, q: &[f64]) {
        let nv = model.nv;
        let t = self.tasks;
        for (row, frame) in [(0, t.left), (6, t.right)] {
            frame_jacobian(
                model,
                &self.data,
                frame,
                Reference::LocalWorldAligned,
                &mut self.block,
            );
            for r in 0..6 {
                for c in 0..nv {
                    self.jac[(row + r, c)] = self.block[r * nv + c];
                }
            }
        }
        frame_jacobian(
            model,
            &self.data,
            t.base,
            Reference::LocalWorldAligned,
            &mut self.block,
        );
        for r in 0..3 {
            for c in 0..nv {
                self.jac[(15 + r, c)] = self.block[(3 + r) * nv + c];
            }
        }
        centroidal_map(model, &mut self.data, q, &mut self.ag);
        let mass = model.mass();
        for r in 0..3 {
            for c in 0..nv {
                self.jac[(12 + r, c)] = self.ag[r * nv + c] / mass;
            }
        }
    }

    /// Clamps the joints of `q` into their limits; true when one was at or beyond a limit.
    fn clamp(model: &Model, q: &mut [f64]) {
        for b in &model.bodies {
            if let JointKind::Revolute { .. } = b.kind {
                q[b.idx_q] = q[b.idx_q].clamp(b.lower, b.upper);
            }
        }
    }

    /// The joints the solve pushed to a limit (at a limit and away from their posture).
    fn at_limits(&self, model: &Model, q: &[f64]) -> Vec<String> {
        model
            .bodies
            .iter()
            .filter(|b| {
                let x = q[b.idx_q];
                matches!(b.kind, JointKind::Revolute { .. })
                    && (x <= b.lower + 1e-9 || x >= b.upper - 1e-9)
                    && (x - self.posture[b.idx_q]).abs() > 1e-9
            })
            .map(|b| b.joint_name.clone())
            .collect()
    }

    /// Solves for `q` (nq; in: the starting guess, checked; out: the solution). The posture
    /// term runs for the first half of `max_iterations`; then plain task steps finish the
    /// solve, so that it converges (quadratically) whenever the tasks can be met.
    pub fn solve(
        &mut self,
        model: &Model,
        target: &PlanPose,
        q: &mut [f64],
        tolerance: f64,
        max_iterations: usize,
    ) -> std::result::Result<StanceSolution, StanceFailure> {
        let nv = model.nv;
        let posture_budget = if nv > TASK_ROWS {
            max_iterations / 2
        } else {
            0
        };
        Self::clamp(model, q);
        let mut norm = f64::INFINITY;
        for it in 0..=max_iterations {
            placements(model, &mut self.data, q);
            self.residual(model, target);
            norm = self.r.amax();
            if !norm.is_finite() {
                return Err(StanceFailure {
                    residual: norm,
                    at_limits: Vec::new(),
                    iterations: it,
                });
            }
            let with_posture = it < posture_budget;
            if norm <= tolerance && !with_posture {
                return Ok(StanceSolution {
                    iterations: it,
                    residual: norm,
                });
            }
            if it == max_iterations {
                break;
            }
            self.jacobian(model, q);
            // (J Jᵀ + μ I) = L Lᵀ
            let mu = 1e-10 + 1e-6 * norm * norm;
            self.normal.gemm(1.0, &self.jac, &self.jac.transpose(), 0.0);
            if !cholesky_into(&self.normal, mu, &mut self.damped) {
                return Err(StanceFailure {
                    residual: norm,
                    at_limits: self.at_limits(model, q),
                    iterations: it,
                });
            }
            // Task step Jᵀ y with (J Jᵀ + μ) y = −r.
            self.rhs.copy_from(&self.r);
            self.rhs.neg_mut();
            cholesky_solve(&self.damped, &mut self.rhs);
            self.step.gemv(1.0, &self.jac.transpose(), &self.rhs, 0.0);
            if with_posture {
                // Posture error on the joints, projected on the tasks' null space:
                // e − Jᵀ (J Jᵀ)⁻¹ J e, so that the posture never pulls on the tasks (J of the
                // projected error is zero to round-off: the factor is of J Jᵀ itself, undamped;
                // an orthonormal basis of the rows — QR of Jᵀ — where J Jᵀ is singular). A joint
                // at a limit is left where it is by the posture (its column out of the
                // projector): pushed on through the null space, it would be clamped back every
                // iteration, the tasks perturbed by the clamp, and the solve never settle.
                difference(model, q, &self.posture, self.posture_error.as_mut_slice());
                self.posture_error.rows_mut(0, 6).fill(0.0);
                let mut limited = false;
                self.free_jac.copy_from(&self.jac);
                for b in &model.bodies {
                    if let JointKind::Revolute { .. } = b.kind {
                        let x = q[b.idx_q];
                        if x <= b.lower || x >= b.upper {
                            limited = true;
                            self.posture_error[b.idx_v] = 0.0;
                            self.free_jac.column_mut(b.idx_v).fill(0.0);
                        }
                    }
                }
                let (jac, normal) = if limited {
                    self.free_normal
                        .gemm(1.0, &self.free_jac, &self.free_jac.transpose(), 0.0);
                    (&self.free_jac, &self.free_normal)
                } else {
                    (&self.jac, &self.normal)
                };
                if cholesky_into(normal, 0.0, &mut self.undamped) {
                    self.projected.gemv(1.0, jac, &self.posture_error, 0.0);
                    cholesky_solve(&self.undamped, &mut self.projected);
                    self.posture_error
                        .gemv(-1.0, &jac.transpose(), &self.projected, 1.0);
                } else {
                    let basis = jac.transpose().qr().q();
                    self.projected
                        .gemv(1.0, &basis.transpose(), &self.posture_error, 0.0);
                    self.posture_error.gemv(-1.0, &basis, &self.projected, 1.0);
                }
                if norm <= tolerance && self.posture_error.amax() <= POSTURE_TOLERANCE {
                    return Ok(StanceSolution {
                        iterations: it,
                        residual: norm,
                    });
                }
                self.step += &self.posture_error;
            }
            let largest = self.step.amax();
            if largest > MAX_STEP {
                self.step *= MAX_STEP / largest;
            }
            integrate(model, q, self.step.as_slice(), 1.0, &mut self.next);
            q.copy_from_slice(&self.next);
            Self::clamp(model, q);
        }
        Err(StanceFailure {
            residual: norm,
            at_limits: self.at_limits(model, q),
            iterations: max_iterations,
        })
    }
}

/// A starting guess for the stance solver: the posture with the base above `com` by the
/// posture's own base-to-COM offset.
pub fn posture_guess(robot: &Robot, com: V3, yaw: f64) -> Vec<f64> {
    let model = &robot.model;
    let mut q = robot.posture.clone();
    let mut data = Data::new(model);
    let c0 = crate::dynamics::centroidal::com_at(model, &mut data, &q);
    let rot = crate::dynamics::kinematics::yaw_rotation(yaw);
    let base = com - rot * c0;
    q[..3].copy_from_slice(base.as_slice());
    let quat = nalgebra::UnitQuaternion::from_matrix(&rot);
    q[3..7].copy_from_slice(&[quat.i, quat.j, quat.k, quat.w]);
    q
}

/// Maps a failure to the error the caller reports.
pub fn unreachable_error(what: String, failure: &StanceFailure) -> Error {
    invalid!("{what} ({})", failure.describe())
}
