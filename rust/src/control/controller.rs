//! The pattern controller: task-space inverse dynamics with contact, as a QP.
//!
//! Each tick, from the measured state (q, v) and the pattern's targets, it solves
//!
//! ```text
//! min_{v̇, f}  Σ_t w_t ‖J_t v̇ + J̇_t v − a_t‖² + ε ‖v̇‖² + w_f ‖f − f*‖²
//! s.t.  J_c v̇ + J̇_c v = −k_c J_c v          (the stance soles hold: hard)
//!       base rows of M v̇ + b = Jᵀ f          (Newton–Euler)
//!       f_i in its sole's contact wrench cone, |τ| ≤ τ_max   (hard)
//! ```
//!
//! in two stages. First the equality-constrained least squares over v̇ (the soles fixed),
//! solved through its KKT system ([`super::kkt`]); the total contact wrench follows from the
//! centroidal Newton–Euler equations and is split over the stance feet ([`super::wrench`]:
//! f*), and τ from the RNEA with those wrenches. When every wrench lies in its cone and every
//! torque within its effort limit, that is the QP's solution (nothing binds). Otherwise the
//! QP is solved around it ([`super::constrained`], by Goldfarb–Idnani's dual active-set method,
//! [`super::qp`]): the soles still hold, the wrenches stay transmittable and the torques
//! within their limits, and the soft tasks give way by their weights.
//!
//! Tasks (world frame): COM (3), horizontal angular momentum about the COM (2, soft, the whole
//! body may produce it), swing sole pose (6 each), base orientation (3), joint posture: a weak
//! regularisation on every joint, and a posture task on the joints no other task needs (those
//! not on a leg, e.g. arms and torso). Their references follow the paper's tracking law
//! ξ̇_ref = ξ̇_des + k_v (ξ_des − ξ) + k_p ∫(ξ_des − ξ) applied to each task's rate ξ (linear
//! momentum / M, angular momentum, sole twist): for a position-like task this is a PD law on the
//! position with an optional integral term (`ki`), for the HAM it is the paper's law on H itself.
//! The COM's horizontal law is written as capture-point feedback ([`super::balance`]) whose
//! commanded ZMP is clamped into the support polygon: the same law while it stays inside.
//!
//! Matrices: the dynamics algorithms write row-major slices (Jacobians, A_g); the least-squares
//! problem and its solve live in faer ([`super::kkt::Kkt`]); 3-vectors are nalgebra. A tick
//! allocates nothing.

use crate::dynamics::centroidal::{centroidal_map, centroidal_map_dot_v, centroidal_momentum};
use crate::dynamics::configuration::{checked_configuration, difference};
use crate::dynamics::crba::crba_world;
use crate::dynamics::kinematics::{
    frame_classical_acceleration, frame_jacobian, frame_placement, frame_velocity, Reference,
};
use crate::dynamics::rnea::{rnea, Gravity};
use crate::dynamics::spatial::{log3, Force, Motion, Se3, V3};
use crate::dynamics::{Data, Model};
use crate::error::{Error, Result};
use crate::invalid;
use crate::robot::Robot;
use crate::walk::support::Polygon;

use super::balance::{com_command, ComState};
use super::constrained::{ConstrainedSolve, Limits, Linearisation, StanceSole};
use super::kkt::Kkt;
use super::qp::QpError;
pub use super::settings::{ControllerSettings, TaskGains};
pub use super::targets::{ControlOutput, FootTarget, Targets, TaskErrors};
use super::wrench::{cone_excess, split_reaction, wrench_cone, zmp_of};

/// A sole's state at the current tick: placement, velocity and J̇ v (world-aligned).
type SoleState = (Se3, Motion, Motion);

/// A one-DoF joint with finite position limits, and the band near them where the joint-limit
/// task acts.
#[derive(Debug, Clone, Copy, PartialEq)]
struct JointLimit {
    idx_q: usize,
    idx_v: usize,
    lower: f64,
    upper: f64,
    /// Width of the band [rad or m]: `limit_margin`, at most a quarter of the range.
    margin: f64,
}

/// 3s² − 2s³ on [0, 1], 0 below and 1 above: a C¹ ramp.
fn smoothstep(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// The controller: settings, its own dynamics workspace and the integral states.
#[derive(Clone)]
pub struct Controller {
    model: Model,
    settings: ControllerSettings,
    feet: [usize; 2],
    foot_bodies: [usize; 2],
    base: usize,
    upper_body: Vec<usize>,
    limits: Vec<JointLimit>,
    data: Data,
    posture: Vec<f64>,
    com_integral: V3,
    ham_integral: [f64; 2],
    ag: Vec<f64>,
    foot_jacobians: [Vec<f64>; 2],
    base_jacobian: Vec<f64>,
    rows: Vec<f64>,
    posture_error: Vec<f64>,
    external: Vec<Force>,
    kkt: Kkt,
    /// Effort limits (nv − 6), ∞ where the model has none.
    effort: Vec<f64>,
    /// (half-length, half-width) of the soles [m].
    sole_half: [[f64; 2]; 2],
    mass_matrix: Vec<f64>,
    /// The joints' world motion subspaces (nv), scratch of [`crba_world`].
    subspace: Vec<Motion>,
    constrained: ConstrainedSolve,
    output: ControlOutput,
}

impl Controller {
    /// A controller of `robot`.
    pub fn new(robot: &Robot, settings: ControllerSettings) -> Result<Self> {
        settings.validate()?;
        let model = &robot.model;
        let nv = model.nv;
        // Joints off the legs: not on the chain from the base to either sole.
        let mut leg = vec![false; model.bodies.len()];
        for s in &robot.soles {
            let mut b = Some(s.body);
            while let Some(i) = b {
                if model.supports(i, robot.base_body) {
                    break;
                }
                leg[i] = true;
                b = model.bodies[i].parent;
            }
        }
        let upper_body = model
            .bodies
            .iter()
            .enumerate()
            .skip(1)
            .filter(|(i, b)| !leg[*i] && !model.supports(*i, robot.base_body) && b.kind.nv() == 1)
            .map(|(_, b)| b.idx_v)
            .collect();
        let limits = model
            .bodies
            .iter()
            .filter(|b| {
                matches!(
                    b.kind,
                    crate::dynamics::JointKind::Revolute { .. }
                        | crate::dynamics::JointKind::Prismatic { .. }
                ) && b.lower.is_finite()
                    && b.upper.is_finite()
                    && b.upper > b.lower
            })
            .map(|b| {
                let margin = settings.limit_margin.min(0.25 * (b.upper - b.lower));
                JointLimit {
                    idx_q: b.idx_q,
                    idx_v: b.idx_v,
                    lower: b.lower,
                    upper: b.upper,
                    margin,
                }
            })
            // A joint whose posture lies in the band (a gripper resting on its stop) keeps
            // its posture task only.
            .filter(|l| (l.lower + l.margin..=l.upper - l.margin).contains(&robot.posture[l.idx_q]))
            .collect();
        let output = ControlOutput {
            errors: TaskErrors::default(),
            tau: vec![0.0; nv - 6],
            acceleration: vec![0.0; nv],
            wrenches: [Force::zero(); 2],
            zmp: [0.0; 2],
            com: V3::zeros(),
            com_velocity: V3::zeros(),
            ham: [0.0; 2],
            base_residual: 0.0,
            zmp_commanded: [f64::NAN; 2],
            zmp_saturated: false,
            active_constraints: 0,
            qp_iterations: 0,
            effort_limits_held: true,
        };
        let mut effort = vec![f64::INFINITY; nv - 6];
        for b in model.bodies.iter().skip(1) {
            for k in 0..b.kind.nv() {
                if b.idx_v + k >= 6 && b.effort.is_finite() && b.effort > 0.0 {
                    effort[b.idx_v + k - 6] = b.effort;
                }
            }
        }
        let sole_half = [0, 1].map(|i| robot.soles[i].size.map(|x| 0.5 * x));
        Ok(Self {
            model: model.clone(),
            settings,
            feet: robot.sole_frames(),
            foot_bodies: [robot.soles[0].body, robot.soles[1].body],
            base: robot.base,
            upper_body,
            limits,
            data: Data::new(model),
            posture: robot.posture.clone(),
            com_integral: V3::zeros(),
            ham_integral: [0.0; 2],
            ag: vec![0.0; 6 * nv],
            foot_jacobians: [vec![0.0; 6 * nv], vec![0.0; 6 * nv]],
            base_jacobian: vec![0.0; 6 * nv],
            rows: vec![0.0; 6 * nv],
            posture_error: vec![0.0; nv],
            external: vec![Force::zero(); model.bodies.len()],
            kkt: Kkt::new(nv),
            effort,
            sole_half,
            mass_matrix: vec![0.0; nv * nv],
            subspace: vec![Motion::zero(); nv],
            constrained: ConstrainedSolve::new(nv),
            output,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &ControllerSettings {
        &self.settings
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Velocity indices of the joints off the legs (their posture task is stronger).
    pub fn upper_body(&self) -> &[usize] {
        &self.upper_body
    }

    /// Clears the integral terms and takes `q` as the posture target.
    pub fn reset(&mut self, q: &[f64]) -> Result<()> {
        self.posture = checked_configuration(&self.model, q, "q")?;
        self.com_integral = V3::zeros();
        self.ham_integral = [0.0; 2];
        self.constrained.forget();
        Ok(())
    }

    /// The QP workspace: the reduced problem of the last tick that needed it
    /// ([`ConstrainedSolve::last_problem`]).
    pub fn constrained(&self) -> &ConstrainedSolve {
        &self.constrained
    }

    /// Effort limits (nv − 6) [N·m or N], ∞ where the model has none.
    pub fn effort_limits(&self) -> &[f64] {
        &self.effort
    }

    /// The last output.
    pub fn output(&self) -> &ControlOutput {
        &self.output
    }

    fn check(&self, q: &[f64], v: &[f64], targets: &Targets) -> Result<()> {
        let model = &self.model;
        if q.len() != model.nq || v.len() != model.nv {
            return Err(invalid!(
                "q and v must have nq = {} and nv = {} entries, got {} and {}",
                model.nq,
                model.nv,
                q.len(),
                v.len()
            ));
        }
        if let Some(i) = q.iter().chain(v).position(|x| !x.is_finite()) {
            return Err(invalid!("state entry {i} of (q, v) is not finite"));
        }
        if !targets.feet.iter().any(|f| f.contact) {
            return Err(invalid!(
                "no foot is in contact: the controller needs a stance foot (flight phases are not \
                 supported)"
            ));
        }
        Ok(())
    }

    /// One tick: joint torques that realise the targets at state (q, v). The steps: measure
    /// the state's kinematics, assemble the tasks, add the stance constraints, solve for v̇,
    /// then split the reaction over the feet and take τ from the RNEA.
    pub fn compute(&mut self, q: &[f64], v: &[f64], targets: &Targets) -> Result<&ControlOutput> {
        self.check(q, v, targets)?;
        let now = self.measure(q, v);
        let stance = [targets.feet[0].contact, targets.feet[1].contact];
        let (com_error, ham_error) = self.add_tasks(q, v, targets, &now, stance);
        let nc = self.add_contacts(stance, &now);
        let vdot = self.kkt.solve(nc)?;
        self.output.acceleration.copy_from_slice(vdot);
        let split = self.reaction(stance, &now);
        self.output.wrenches = split.wrenches;
        self.output.zmp = split.zmp;
        self.inverse_dynamics(q, v, stance, &now)?;
        self.output.active_constraints = 0;
        self.output.qp_iterations = 0;
        self.output.effort_limits_held = true;
        if !self.within_limits(stance, &now) {
            self.constrain(q, v, stance, &now)?;
        }
        // Integral states (the COM's horizontal ones held while its ZMP is saturated).
        let dt = self.settings.dt;
        let mut com_error = com_error;
        if self.output.zmp_saturated {
            com_error.x = 0.0;
            com_error.y = 0.0;
        }
        self.com_integral += com_error * dt;
        for (integral, error) in self.ham_integral.iter_mut().zip(ham_error) {
            *integral += error * dt;
        }
        Ok(&self.output)
    }

    /// Whether the split wrenches lie in their soles' cones and the torques within their
    /// effort limits.
    fn within_limits(&self, stance: [bool; 2], now: &Measured) -> bool {
        let out = &self.output;
        let tol = 1e-9 * self.model.mass() * self.gravity();
        for (i, _) in stance.iter().enumerate().filter(|(_, s)| **s) {
            let cone = wrench_cone(self.sole_half[i], self.pyramid(), &now.feet[i].0.rot);
            if cone_excess(&cone, &out.wrenches[i]) > tol {
                return false;
            }
        }
        out.tau
            .iter()
            .zip(&self.effort)
            .all(|(t, e)| t.abs() <= e * (1.0 + 1e-12))
    }

    /// The friction pyramid's half-width per tangent axis: the pyramid inscribed in the
    /// friction cone.
    fn pyramid(&self) -> f64 {
        self.settings.friction * std::f64::consts::FRAC_1_SQRT_2
    }

    fn gravity(&self) -> f64 {
        self.model.gravity.norm()
    }

    /// The QP with the wrench cones and effort limits around the equality-constrained
    /// solution in `output` (its v̇, wrenches and τ), then τ again from the RNEA.
    fn constrain(&mut self, q: &[f64], v: &[f64], stance: [bool; 2], now: &Measured) -> Result<()> {
        // M from the world-frame placements and subtree inertias that `measure`'s
        // centroidal map left in `data` at this q (the RNEA since then rewrote the same
        // placements and no subtree inertia).
        crba_world(
            &self.model,
            &self.data,
            &mut self.subspace,
            &mut self.mass_matrix,
        );
        let mut which = [0usize; 2];
        let mut k = 0;
        for (i, standing) in stance.iter().enumerate() {
            if *standing {
                which[k] = i;
                k += 1;
            }
        }
        let sole = |i: usize| StanceSole {
            jacobian: &self.foot_jacobians[i],
            position: now.feet[i].0.trans,
            rotation: now.feet[i].0.rot,
            half: self.sole_half[i],
            wrench: self.output.wrenches[i],
        };
        let list = [sole(which[0]), sole(which[k.max(1) - 1])];
        let lin = Linearisation {
            hessian: self.kkt.hessian.as_ref(),
            ag: &self.ag,
            com: now.com,
            mass_matrix: &self.mass_matrix,
            acceleration: &self.output.acceleration,
            torque: &self.output.tau,
        };
        let mut limits = Limits {
            friction: self.pyramid(),
            effort: &self.effort,
            force_weight: self.settings.force_weight,
            weight: self.model.mass() * self.model.gravity.norm(),
            torques: true,
        };
        let solved = match self.constrained.solve(&list[..k], &lin, &limits) {
            Err(QpError::Infeasible { .. }) => {
                limits.torques = false;
                self.output.effort_limits_held = false;
                self.constrained.solve(&list[..k], &lin, &limits)
            }
            other => other,
        };
        let solved = solved.map_err(|e| Error::NotConverged {
            what: qp_failure(&e),
            iterations: 1,
            change: f64::NAN,
        })?;
        self.output
            .acceleration
            .copy_from_slice(&self.constrained.acceleration);
        self.output.wrenches = [Force::zero(); 2];
        for (j, &i) in which[..k].iter().enumerate() {
            self.output.wrenches[i] = solved.wrenches[j];
        }
        let soles_at = [now.feet[0].0.trans, now.feet[1].0.trans];
        self.output.zmp = zmp_of(&self.output.wrenches, soles_at, now.com, stance);
        self.output.active_constraints = solved.active;
        self.output.qp_iterations = solved.iterations;
        self.inverse_dynamics(q, v, stance, now)
    }

    /// The kinematics of (q, v) the tasks need: velocity-product terms (a = 0: Ȧ_g v, the
    /// soles' and the base's J̇ v), their placements and velocities, the COM and the centroidal
    /// momentum; A_g and the Jacobians into the workspace.
    fn measure(&mut self, q: &[f64], v: &[f64]) -> Measured {
        let model = &self.model;
        let data = &mut self.data;
        let h_bias = centroidal_map_dot_v(model, data, q, v);
        let sole = |f: usize| -> SoleState {
            (
                frame_placement(model, data, f),
                frame_velocity(model, data, f, Reference::LocalWorldAligned),
                frame_classical_acceleration(model, data, f, Reference::LocalWorldAligned),
            )
        };
        let feet = [sole(self.feet[0]), sole(self.feet[1])];
        let base = sole(self.base);
        let (h, _) = centroidal_momentum(model, data);
        let com = centroidal_map(model, data, q, &mut self.ag);
        for (i, &f) in self.feet.iter().enumerate() {
            frame_jacobian(
                model,
                data,
                f,
                Reference::LocalWorldAligned,
                &mut self.foot_jacobians[i],
            );
        }
        frame_jacobian(
            model,
            data,
            self.base,
            Reference::LocalWorldAligned,
            &mut self.base_jacobian,
        );
        Measured {
            h_bias,
            feet,
            base,
            com,
            com_velocity: h.lin / model.mass(),
            ham: [h.ang.x, h.ang.y],
        }
    }

    /// The weighted least-squares tasks: COM, HAM, base orientation, swing soles, posture,
    /// joint limits and the ε regularisation. Returns the COM and HAM errors (for the
    /// integral terms).
    fn add_tasks(
        &mut self,
        q: &[f64],
        v: &[f64],
        targets: &Targets,
        now: &Measured,
        stance: [bool; 2],
    ) -> (V3, [f64; 2]) {
        let nv = self.model.nv;
        let mass = self.model.mass();
        let gravity = self.gravity();
        let s = &self.settings;
        let kkt = &mut self.kkt;
        kkt.clear();
        let rows = &mut self.rows;
        let h_bias = &now.h_bias;

        // COM: J = A_g[0:3] / M, bias Ȧ_g v / M; the reference from capture-point feedback
        // with its ZMP clamped into the polygon of the stance soles where they are.
        let mut soles = [([0.0; 2], 0.0); 2];
        let (mut k, mut ground) = (0, 0.0);
        for (i, (placement, _, _)) in now.feet.iter().enumerate() {
            if stance[i] {
                let r = &placement.rot;
                soles[k] = (
                    [placement.trans.x, placement.trans.y],
                    r[(1, 0)].atan2(r[(0, 0)]),
                );
                ground += placement.trans.z;
                k += 1;
            }
        }
        // One sole size: the robot's soles are alike (one `sole_size`).
        let size = self.sole_half[0].map(|h| 2.0 * h);
        let support = Polygon::of_soles(&soles[..k], size);
        let command = com_command(
            &s.com,
            &ComState {
                target: targets.com,
                com: now.com,
                velocity: now.com_velocity,
                integral: self.com_integral,
                ham_rate: targets.ham[1],
                ground: ground / k.max(1) as f64,
                gravity,
                mass,
            },
            &support,
            s.zmp_margin,
        );
        self.output.zmp_commanded = command.zmp;
        self.output.zmp_saturated = command.saturated;
        let e = targets.com[0] - now.com;
        let com_acc = command.acceleration;
        for (dst, a) in rows[..3 * nv].iter_mut().zip(&self.ag[..3 * nv]) {
            *dst = a / mass;
        }
        let target = [
            com_acc.x - h_bias.lin.x / mass,
            com_acc.y - h_bias.lin.y / mass,
            com_acc.z - h_bias.lin.z / mass,
        ];
        kkt.add_task(&rows[..3 * nv], &target, s.com_weight);

        // HAM (soft): J = A_g[3:5], bias (Ȧ_g v)_xy.
        let mut ham_error = [0.0; 2];
        if s.ham_weight > 0.0 {
            let [h_d, hd_d] = targets.ham;
            let mut target = [0.0; 2];
            for a in 0..2 {
                ham_error[a] = h_d[a] - now.ham[a];
                let bias = if a == 0 { h_bias.ang.x } else { h_bias.ang.y };
                target[a] =
                    hd_d[a] + s.ham.kv * ham_error[a] + s.ham.kp * self.ham_integral[a] - bias;
            }
            kkt.add_task(&self.ag[3 * nv..5 * nv], &target, s.ham_weight);
        }

        // Base orientation: the angular rows of its frame Jacobian.
        let (rot_d, omega_d, omega_dot_d) = targets.base;
        let (base_now, base_velocity, base_bias) = &now.base;
        let base_error = log3(&(rot_d * base_now.rot.transpose()));
        let base_acc =
            omega_dot_d + (omega_d - base_velocity.ang) * s.base.kv + base_error * s.base.kp
                - base_bias.ang;
        let mut foot_errors = [[0.0; 6]; 2];
        kkt.add_task(
            &self.base_jacobian[3 * nv..6 * nv],
            &[base_acc.x, base_acc.y, base_acc.z],
            s.base_weight,
        );

        // Swing soles.
        for (i, foot) in targets.feet.iter().enumerate() {
            if foot.contact {
                continue;
            }
            let (x, vel, bias) = &now.feet[i];
            let dp = foot.placement.trans - x.trans;
            let dr = log3(&(foot.placement.rot * x.rot.transpose()));
            foot_errors[i] = [dp.x, dp.y, dp.z, dr.x, dr.y, dr.z];
            let lin = foot.acceleration.lin
                + (foot.velocity.lin - vel.lin) * s.swing.kv
                + dp * s.swing.kp
                - bias.lin;
            let ang = foot.acceleration.ang
                + (foot.velocity.ang - vel.ang) * s.swing.kv
                + dr * s.swing.kp
                - bias.ang;
            let target = [lin.x, lin.y, lin.z, ang.x, ang.y, ang.z];
            kkt.add_task(&self.foot_jacobians[i], &target, s.swing_weight);
        }

        // Posture (joints only, towards the configuration at reset), stronger off the legs.
        difference(&self.model, q, &self.posture, &mut self.posture_error);
        for (c, (e, vc)) in self.posture_error.iter().zip(v).enumerate().skip(6) {
            kkt.add_diagonal(c, s.posture.kp * e - s.posture.kv * vc, s.posture_weight);
        }
        if s.upper_body_weight > 0.0 {
            for &c in &self.upper_body {
                let acc = s.posture.kp * self.posture_error[c] - s.posture.kv * v[c];
                kkt.add_diagonal(c, acc, s.upper_body_weight);
            }
        }
        // Joint limits, a velocity damper: at a distance d < margin from a limit a joint may
        // approach it at up to ω d, ω = √kp (the approach of a critically damped joint, which
        // never crosses); a faster one is braked, the excess e = v_toward − ω d decaying at kv
        // (q̈_toward = −kv e − ω v_toward), with a weight growing C¹ from 0 with the excess and
        // with the depth in the band. Nothing pulls a joint out of the band: the plan may use
        // the range up to the limit.
        if s.limit_weight > 0.0 && s.limit_margin > 0.0 {
            let omega = s.limit.kp.sqrt();
            for l in &self.limits {
                let (x, vj) = (q[l.idx_q], v[l.idx_v]);
                let (d, toward_upper) = if x - l.lower < l.upper - x {
                    (x - l.lower, -1.0)
                } else {
                    (l.upper - x, 1.0)
                };
                if d >= l.margin {
                    continue;
                }
                let toward = toward_upper * vj;
                let excess = toward - omega * d;
                if excess <= 0.0 {
                    continue;
                }
                let scale = omega.max(1.0) * l.margin;
                let w = s.limit_weight
                    * smoothstep(excess / scale)
                    * smoothstep((l.margin - d) / l.margin);
                let acc = toward_upper * (-s.limit.kv * excess - omega * toward);
                kkt.add_diagonal(l.idx_v, acc, w);
            }
        }
        for c in 0..nv {
            kkt.add_diagonal(c, 0.0, s.regularization);
        }
        let [h_d, _] = targets.ham;
        self.output.errors = TaskErrors {
            com: e,
            ham: [h_d[0] - now.ham[0], h_d[1] - now.ham[1]],
            base: base_error,
            feet: foot_errors,
        };
        (e, ham_error)
    }

    /// The stance soles as hard constraints, Jc v̇ = −J̇c v − k_c Jc v; returns their rows.
    fn add_contacts(&mut self, stance: [bool; 2], now: &Measured) -> usize {
        let nv = self.model.nv;
        let damping = self.settings.contact_damping;
        let kkt = &mut self.kkt;
        let mut nc = 0;
        for ((standing, (_, vel, bias)), jacobian) in
            stance.iter().zip(&now.feet).zip(&self.foot_jacobians)
        {
            if !standing {
                continue;
            }
            let (b, w) = (bias.to_array(), vel.to_array());
            kkt.constraints[nc * nv..(nc + 6) * nv].copy_from_slice(jacobian);
            for r in 0..6 {
                kkt.constraint_rhs[nc + r] = -b[r] - damping * w[r];
            }
            nc += 6;
        }
        nc
    }

    /// From the solved v̇ (in `output.acceleration`): the total reaction (ḣ = A_g v̇ + Ȧ_g v =
    /// f_c + M g) and its split over the stance feet.
    fn reaction(&self, stance: [bool; 2], now: &Measured) -> super::wrench::ReactionSplit {
        let model = &self.model;
        let nv = model.nv;
        let mass = model.mass();
        let vdot = &self.output.acceleration;
        let mut hdot = now.h_bias.to_array();
        for (r, x) in hdot.iter_mut().enumerate() {
            *x += self.ag[r * nv..(r + 1) * nv]
                .iter()
                .zip(vdot)
                .map(|(a, b)| a * b)
                .sum::<f64>();
        }
        let force = V3::new(hdot[0], hdot[1], hdot[2]) - model.gravity * mass;
        let moment_com = V3::new(hdot[3], hdot[4], hdot[5]);
        let soles = [now.feet[0].0.trans, now.feet[1].0.trans];
        split_reaction(force, moment_com, now.com, soles, stance)
    }

    /// τ from the RNEA with v̇ and the stance wrenches of `output`.
    fn inverse_dynamics(
        &mut self,
        q: &[f64],
        v: &[f64],
        stance: [bool; 2],
        now: &Measured,
    ) -> Result<()> {
        let model = &self.model;
        let nv = model.nv;
        let soles = [now.feet[0].0.trans, now.feet[1].0.trans];
        let data = &mut self.data;
        self.external.fill(Force::zero());
        for i in 0..2 {
            let w = self.output.wrenches[i];
            if w == Force::zero() && !stance[i] {
                continue;
            }
            let body = self.foot_bodies[i];
            // World wrench about the world origin, then in the body frame.
            let world = Force {
                lin: w.lin,
                ang: w.ang + soles[i].cross(&w.lin),
            };
            self.external[body] += data.o_m_i[body].inv_act_force(&world);
        }
        rnea(
            model,
            data,
            q,
            v,
            &self.output.acceleration,
            Some(&self.external),
            Gravity::Included,
        );
        let out = &mut self.output;
        out.base_residual = data.out[..6].iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        out.tau.copy_from_slice(&data.out[6..nv]);
        out.com = now.com;
        out.com_velocity = now.com_velocity;
        out.ham = now.ham;
        if out.tau.iter().any(|x| !x.is_finite()) {
            return Err(Error::NotConverged {
                what: "whole-body inverse dynamics (non-finite torques)",
                iterations: 1,
                change: f64::NAN,
            });
        }
        Ok(())
    }
}

/// The message of a QP failure (a static string for [`Error::NotConverged`]).
fn qp_failure(e: &QpError) -> &'static str {
    match e {
        QpError::NotPositiveDefinite { .. } => {
            "whole-body QP (the reduced Hessian is not positive definite)"
        }
        QpError::DependentEqualities { .. } => {
            "whole-body QP (singular stance: the sole Jacobians are rank deficient)"
        }
        QpError::Infeasible { .. } => "whole-body QP (the contact wrench cones cannot hold)",
        QpError::IterationLimit { .. } => "whole-body QP (iteration limit)",
        QpError::Shape(_) => "whole-body QP (shapes)",
    }
}

/// What [`Controller::measure`] gives the tasks.
struct Measured {
    h_bias: Force,
    feet: [SoleState; 2],
    base: SoleState,
    com: V3,
    com_velocity: V3,
    ham: [f64; 2],
}

#[cfg(test)]
#[path = "controller_tests.rs"]
mod tests;
