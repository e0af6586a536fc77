//! The pattern controller: task-space inverse dynamics with contact constraints.
//!
//! Each tick, from the measured state (q, v) and the pattern's targets, it solves
//!
//! ```text
//! min_v̇  Σ_t w_t ‖J_t v̇ + J̇_t v − a_t‖² + ε ‖v̇‖²      s.t.  J_c v̇ + J̇_c v = −k_c J_c v
//! ```
//!
//! (a weighted least-squares problem with the stance soles as hard equality constraints, solved
//! through its KKT system, [`super::kkt`]), then takes the total contact wrench from the
//! centroidal Newton–Euler equations and distributes it over the stance feet
//! ([`super::wrench`]), and returns τ from the RNEA with those wrenches as external forces.
//!
//! Tasks (world frame): COM (3), horizontal angular momentum about the COM (2, soft, the whole
//! body may produce it), swing sole pose (6 each), base orientation (3), joint posture: a weak
//! regularisation on every joint, and a posture task on the joints no other task needs (those
//! not on a leg, e.g. arms and torso). Their references follow the paper's tracking law
//! ξ̇_ref = ξ̇_des + k_v (ξ_des − ξ) + k_p ∫(ξ_des − ξ) applied to each task's rate ξ (linear
//! momentum / M, angular momentum, sole twist): for a position-like task this is a PD law on the
//! position with an optional integral term (`ki`), for the HAM it is the paper's law on H itself.
//!
//! Matrices: the dynamics algorithms write row-major slices (Jacobians, A_g); the least-squares
//! problem and its solve live in faer ([`super::kkt::Kkt`]); 3-vectors are nalgebra. A tick
//! allocates nothing.

use crate::dynamics::centroidal::{centroidal_map, centroidal_map_dot_v, centroidal_momentum};
use crate::dynamics::configuration::{checked_configuration, difference};
use crate::dynamics::kinematics::{
    frame_classical_acceleration, frame_jacobian, frame_placement, frame_velocity, Reference,
};
use crate::dynamics::rnea::{rnea, Gravity};
use crate::dynamics::spatial::{log3, Force, Motion, Se3, M3, V3};
use crate::dynamics::{Data, Model};
use crate::error::{Error, Result};
use crate::invalid;
use crate::robot::Robot;

use super::kkt::Kkt;
use super::wrench::split_reaction;

/// Stiffness, damping and integral gain of one task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskGains {
    /// Position (or, for the HAM, integral) gain [1/s²].
    pub kp: f64,
    /// Rate gain [1/s].
    pub kv: f64,
    /// Integral gain on the position error [1/s³] (COM only).
    pub ki: f64,
}

impl TaskGains {
    /// PD gains with critical damping for natural frequency `omega` [rad/s].
    pub const fn critical(omega: f64) -> Self {
        Self {
            kp: omega * omega,
            kv: 2.0 * omega,
            ki: 0.0,
        }
    }
}

/// Gains and weights of the controller (nothing robot-specific: the frames come from the
/// [`Robot`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerSettings {
    /// COM task gains.
    pub com: TaskGains,
    /// COM task weight.
    pub com_weight: f64,
    /// HAM task: `kv` multiplies H_des − H, `kp` its integral (the paper's k_v, k_p).
    pub ham: TaskGains,
    /// HAM task weight (0 leaves the HAM free, as for the table-cart pattern).
    pub ham_weight: f64,
    /// Swing-sole task gains.
    pub swing: TaskGains,
    /// Swing-sole task weight.
    pub swing_weight: f64,
    /// Base-orientation task gains.
    pub base: TaskGains,
    /// Base-orientation task weight.
    pub base_weight: f64,
    /// Joint-posture task gains (towards the configuration at reset).
    pub posture: TaskGains,
    /// Joint-posture weight on every joint (a regularisation: keep it small).
    pub posture_weight: f64,
    /// Posture weight added on the joints off the legs (arms, torso, head): they hold their
    /// posture unless the HAM task needs them.
    pub upper_body_weight: f64,
    /// Joint-limit task gains: a joint within `limit_margin` of a position limit is driven
    /// back to the margin's edge.
    pub limit: TaskGains,
    /// Joint-limit task weight.
    pub limit_weight: f64,
    /// Distance from a position limit where the joint-limit task starts [rad or m] (at most a
    /// quarter of the joint's range).
    pub limit_margin: f64,
    /// Damping of the stance soles' velocity in the contact constraint [1/s].
    pub contact_damping: f64,
    /// ε of the ‖v̇‖² regularisation.
    pub regularization: f64,
    /// Controller period [s] (for the integral terms).
    pub dt: f64,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        Self {
            com: TaskGains::critical(20.0),
            com_weight: 10.0,
            ham: TaskGains {
                kp: 0.0,
                kv: 20.0,
                ki: 0.0,
            },
            ham_weight: 1.0,
            swing: TaskGains::critical(30.0),
            swing_weight: 10.0,
            base: TaskGains::critical(20.0),
            base_weight: 1.0,
            posture: TaskGains::critical(5.0),
            posture_weight: 1e-4,
            upper_body_weight: 0.0,
            limit: TaskGains::critical(20.0),
            limit_weight: 100.0,
            limit_margin: 0.05,
            contact_damping: 10.0,
            regularization: 1e-8,
            dt: 1e-3,
        }
    }
}

impl ControllerSettings {
    /// The gains by task name.
    pub fn gains(&self) -> [(&'static str, TaskGains); 6] {
        [
            ("com", self.com),
            ("ham", self.ham),
            ("swing", self.swing),
            ("base", self.base),
            ("posture", self.posture),
            ("limit", self.limit),
        ]
    }

    /// The weights by name.
    pub fn weights(&self) -> [(&'static str, f64); 9] {
        [
            ("com_weight", self.com_weight),
            ("ham_weight", self.ham_weight),
            ("swing_weight", self.swing_weight),
            ("base_weight", self.base_weight),
            ("posture_weight", self.posture_weight),
            ("upper_body_weight", self.upper_body_weight),
            ("limit_weight", self.limit_weight),
            ("limit_margin", self.limit_margin),
            ("contact_damping", self.contact_damping),
        ]
    }

    /// Sets the gains of task `name` (a name of [`Self::gains`]).
    pub fn set_gains(&mut self, name: &str, gains: TaskGains) -> Result<()> {
        let slot = match name {
            "com" => &mut self.com,
            "ham" => &mut self.ham,
            "swing" => &mut self.swing,
            "base" => &mut self.base,
            "posture" => &mut self.posture,
            "limit" => &mut self.limit,
            other => return Err(self.unknown(other)),
        };
        *slot = gains;
        Ok(())
    }

    /// Sets a number: a weight of [`Self::weights`] or `regularization`.
    pub fn set_number(&mut self, name: &str, value: f64) -> Result<()> {
        let slot = match name {
            "com_weight" => &mut self.com_weight,
            "ham_weight" => &mut self.ham_weight,
            "swing_weight" => &mut self.swing_weight,
            "base_weight" => &mut self.base_weight,
            "posture_weight" => &mut self.posture_weight,
            "upper_body_weight" => &mut self.upper_body_weight,
            "limit_weight" => &mut self.limit_weight,
            "limit_margin" => &mut self.limit_margin,
            "contact_damping" => &mut self.contact_damping,
            "regularization" => &mut self.regularization,
            other => return Err(self.unknown(other)),
        };
        *slot = value;
        Ok(())
    }

    /// True when `name` is a task whose setting is (kp, kv, ki) gains.
    pub fn is_gains(&self, name: &str) -> bool {
        self.gains().iter().any(|(n, _)| *n == name)
    }

    fn unknown(&self, name: &str) -> Error {
        let gains: Vec<&str> = self.gains().iter().map(|(n, _)| *n).collect();
        let numbers: Vec<&str> = self.weights().iter().map(|(n, _)| *n).collect();
        invalid!(
            "unknown controller setting {name:?}; known: {} (each (kp, kv, ki)), {}, regularization",
            gains.join(", "),
            numbers.join(", ")
        )
    }

    /// Checks the numbers; the message names the setting.
    pub fn validate(&self) -> Result<()> {
        for (name, g) in self.gains() {
            for (part, x) in [("kp", g.kp), ("kv", g.kv), ("ki", g.ki)] {
                if !(x.is_finite() && x >= 0.0) {
                    return Err(invalid!("{name}.{part} must be finite and ≥ 0, got {x}"));
                }
            }
        }
        for (name, w) in self.weights() {
            if !(w.is_finite() && w >= 0.0) {
                return Err(invalid!("{name} must be finite and ≥ 0, got {w}"));
            }
        }
        if !(self.regularization.is_finite() && self.regularization > 0.0) {
            return Err(invalid!(
                "regularization must be positive (it keeps the KKT system regular), got {}",
                self.regularization
            ));
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(invalid!("dt must be positive, got {}", self.dt));
        }
        Ok(())
    }
}

/// Where one sole must be: placement, twist and classical acceleration, world-aligned axes at
/// the sole origin, and whether it is a contact constraint (stance) or a task (swing).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootTarget {
    /// World placement of the sole frame.
    pub placement: Se3,
    /// [linear; angular] velocity [m/s, rad/s].
    pub velocity: Motion,
    /// [linear; angular] acceleration [m/s², rad/s²].
    pub acceleration: Motion,
    /// True while the foot stands on the ground.
    pub contact: bool,
}

/// The targets of one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Targets {
    /// COM position, velocity, acceleration [m, m/s, m/s²].
    pub com: [V3; 3],
    /// Horizontal angular momentum about the COM and its rate [kg·m²/s, N·m].
    pub ham: [[f64; 2]; 2],
    /// Base orientation, angular velocity and acceleration (world).
    pub base: (M3, V3, V3),
    /// Left and right sole.
    pub feet: [FootTarget; 2],
}

/// The tracking errors of one tick, target − measured, world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TaskErrors {
    /// COM position [m].
    pub com: V3,
    /// HAM about the COM (x, y) [kg·m²/s].
    pub ham: [f64; 2],
    /// Base orientation, as a rotation vector log(R_d Rᵀ) [rad].
    pub base: V3,
    /// Each sole's pose (left, right): position [m], rotation vector [rad]; zero in stance.
    pub feet: [[f64; 6]; 2],
}

/// What one tick computed.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlOutput {
    /// The tracking errors.
    pub errors: TaskErrors,
    /// Joint torques (nv − 6) [N·m].
    pub tau: Vec<f64>,
    /// The accelerations v̇ (nv) the torques realise.
    pub acceleration: Vec<f64>,
    /// Planned ground reaction per foot (left, right): [force; moment about the sole origin],
    /// world axes [N, N·m]; zero for a swing foot.
    pub wrenches: [Force; 2],
    /// The planned ZMP of the total reaction, on the stance soles' mean height [m].
    pub zmp: [f64; 2],
    /// Measured COM at this tick [m].
    pub com: V3,
    /// COM velocity [m/s].
    pub com_velocity: V3,
    /// Measured HAM (H_x, H_y) [kg·m²/s].
    pub ham: [f64; 2],
    /// Largest |base row| of RNEA with the planned wrenches (0 up to round-off when the
    /// wrenches balance the motion).
    pub base_residual: f64,
}

/// A sole's state at the current tick: placement, velocity and J̇ v (world-aligned).
type SoleState = (Se3, Motion, Motion);

/// A one-DoF joint with finite position limits, and the band near them where the joint-limit
/// task acts.
#[derive(Debug, Clone, Copy, PartialEq)]
struct JointLimit {
    idx_q: usize,
    idx_v: usize,
    /// Lower limit plus the margin.
    low: f64,
    /// Upper limit minus the margin.
    high: f64,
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
                    low: b.lower + margin,
                    high: b.upper - margin,
                }
            })
            // A joint whose posture lies in the band (a gripper resting on its stop) keeps
            // its posture task only.
            .filter(|l| (l.low..=l.high).contains(&robot.posture[l.idx_q]))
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
        };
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
        Ok(())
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
        let (com_error, ham_error) = self.add_tasks(q, v, targets, &now);
        let stance = [targets.feet[0].contact, targets.feet[1].contact];
        let nc = self.add_contacts(stance, &now);
        let vdot = self.kkt.solve(nc)?;
        self.output.acceleration.copy_from_slice(vdot);
        self.torques(q, v, stance, &now)?;
        // Integral states.
        let dt = self.settings.dt;
        self.com_integral += com_error * dt;
        for (integral, error) in self.ham_integral.iter_mut().zip(ham_error) {
            *integral += error * dt;
        }
        Ok(&self.output)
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
    ) -> (V3, [f64; 2]) {
        let nv = self.model.nv;
        let mass = self.model.mass();
        let s = &self.settings;
        let kkt = &mut self.kkt;
        kkt.clear();
        let rows = &mut self.rows;
        let h_bias = &now.h_bias;

        // COM: J = A_g[0:3] / M, bias Ȧ_g v / M.
        let [r_d, rd_d, rdd_d] = targets.com;
        let e = r_d - now.com;
        let com_acc = rdd_d
            + (rd_d - now.com_velocity) * s.com.kv
            + e * s.com.kp
            + self.com_integral * s.com.ki;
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
        // Joint limits: a joint inside the margin band is driven back to its edge, with a
        // weight growing from 0 at the edge (no jump when it enters) to `limit_weight` at the
        // limit itself.
        if s.limit_weight > 0.0 && s.limit_margin > 0.0 {
            for l in &self.limits {
                let x = q[l.idx_q];
                let edge = if x > l.high {
                    l.high
                } else if x < l.low {
                    l.low
                } else {
                    continue;
                };
                let depth = ((x - edge).abs() / s.limit_margin).min(1.0);
                let acc = s.limit.kp * (edge - x) - s.limit.kv * v[l.idx_v];
                kkt.add_diagonal(l.idx_v, acc, s.limit_weight * depth * depth);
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
    /// f_c + M g), its split over the stance feet, and τ from the RNEA with those wrenches.
    fn torques(&mut self, q: &[f64], v: &[f64], stance: [bool; 2], now: &Measured) -> Result<()> {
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
        let split = split_reaction(force, moment_com, now.com, soles, stance);
        let data = &mut self.data;
        self.external.fill(Force::zero());
        for i in 0..2 {
            let w = split.wrenches[i];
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
            vdot,
            Some(&self.external),
            Gravity::Included,
        );
        let out = &mut self.output;
        out.base_residual = data.out[..6].iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        out.tau.copy_from_slice(&data.out[6..nv]);
        out.wrenches = split.wrenches;
        out.zmp = split.zmp;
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
mod tests {
    use super::*;
    use crate::dynamics::crba::crba;
    use crate::dynamics::kinematics::placements;
    use crate::robot::testing::{bent_knee_pose, biped12};

    /// M v̇ + b − Σ J_iᵀ f_i = [0; τ] (CRBA and RNEA, independently), the stance constraint
    /// holds, and a swing task is met exactly when it is the only one left.
    #[test]
    fn torques_accelerations_and_wrenches_satisfy_the_dynamics() {
        let robot = biped12();
        let model = &robot.model;
        let nv = model.nv;
        let q = bent_knee_pose(model);
        let v: Vec<f64> = (0..nv).map(|i| 0.05 * ((i as f64) * 0.7).sin()).collect();
        let mut data = Data::new(model);
        placements(model, &mut data, &q);
        let soles = robot
            .sole_frames()
            .map(|f| frame_placement(model, &data, f));
        let com0 = crate::dynamics::centroidal::center_of_mass(model, &data);
        let foot = |f: usize, contact: bool| FootTarget {
            placement: soles[f],
            velocity: Motion::zero(),
            acceleration: Motion::new(V3::new(0.1, 0.0, 0.2), V3::zeros()),
            contact,
        };
        for swing_left in [false, true] {
            let targets = Targets {
                com: [
                    com0 + V3::new(0.01, 0.0, 0.0),
                    V3::zeros(),
                    V3::new(0.2, -0.1, 0.0),
                ],
                ham: [[0.01, -0.02], [0.0, 0.0]],
                base: (M3::identity(), V3::zeros(), V3::zeros()),
                feet: [foot(0, !swing_left), foot(1, true)],
            };
            let mut ctrl = Controller::new(&robot, ControllerSettings::default()).unwrap();
            ctrl.reset(&q).unwrap();
            let out = ctrl.compute(&q, &v, &targets).unwrap().clone();
            assert!(
                out.base_residual < 1e-9,
                "base residual {}",
                out.base_residual
            );
            // M v̇ + b − Σ Jᵀ f with CRBA and the bias from RNEA at a = 0.
            let mut m = vec![0.0; nv * nv];
            crba(model, &mut data, &q, &mut m);
            rnea(
                model,
                &mut data,
                &q,
                &v,
                &vec![0.0; nv],
                None,
                Gravity::Included,
            );
            let bias = data.out.clone();
            placements(model, &mut data, &q);
            let mut gen_force: Vec<f64> = (0..nv)
                .map(|r| {
                    (0..nv)
                        .map(|c| m[r * nv + c] * out.acceleration[c])
                        .sum::<f64>()
                        + bias[r]
                })
                .collect();
            let mut jac = vec![0.0; 6 * nv];
            for (i, frame) in robot.sole_frames().into_iter().enumerate() {
                frame_jacobian(model, &data, frame, Reference::LocalWorldAligned, &mut jac);
                let w = out.wrenches[i].to_array();
                for (c, g) in gen_force.iter_mut().enumerate() {
                    *g -= (0..6).map(|r| jac[r * nv + c] * w[r]).sum::<f64>();
                }
                if targets.feet[i].contact {
                    assert!(out.wrenches[i].lin.z >= 0.0, "normal force must not pull");
                }
            }
            for (r, g) in gen_force.iter().enumerate() {
                let expected = if r < 6 { 0.0 } else { out.tau[r - 6] };
                assert!((g - expected).abs() < 1e-8, "row {r}: {g} vs {expected}");
            }
            if swing_left {
                assert_eq!(out.wrenches[0], Force::zero());
            }
        }
    }

    #[test]
    fn bad_settings_and_states_are_refused() {
        let robot = biped12();
        let bad = ControllerSettings {
            base_weight: f64::NAN,
            ..Default::default()
        };
        assert!(matches!(
            Controller::new(&robot, bad),
            Err(Error::InvalidArgument(m)) if m.contains("base_weight")
        ));
        let mut ctrl = Controller::new(&robot, ControllerSettings::default()).unwrap();
        let q = bent_knee_pose(&robot.model);
        let targets = Targets {
            com: [V3::zeros(); 3],
            ham: [[0.0; 2]; 2],
            base: (M3::identity(), V3::zeros(), V3::zeros()),
            feet: [FootTarget {
                placement: Se3::identity(),
                velocity: Motion::zero(),
                acceleration: Motion::zero(),
                contact: false,
            }; 2],
        };
        let nv = robot.model.nv;
        let err = ctrl.compute(&q, &vec![0.0; nv], &targets).unwrap_err();
        assert!(err.to_string().contains("no foot is in contact"));
        let err = ctrl.compute(&q[..5], &vec![0.0; nv], &targets).unwrap_err();
        assert!(err.to_string().contains("nq"));
    }

    #[test]
    fn a_legs_only_biped_has_no_upper_body() {
        let robot = biped12();
        let ctrl = Controller::new(&robot, ControllerSettings::default()).unwrap();
        assert!(ctrl.upper_body().is_empty());
    }
}
