//! The pattern controller: task-space inverse dynamics with contact constraints.
//!
//! Each tick, from the measured state (q, v) and the pattern's targets, it solves
//!
//! ```text
//! min_v̇  Σ_t w_t ‖J_t v̇ + J̇_t v − a_t‖² + ε ‖v̇‖²      s.t.  J_c v̇ + J̇_c v = −k_c J_c v
//! ```
//!
//! (a weighted least-squares problem with the stance soles as hard equality constraints, solved
//! through its KKT system with faer's LU), then takes the total contact wrench from the
//! centroidal Newton–Euler equations ḣ = A_g v̇ + Ȧ_g v = Σ f_c + M g, distributes it over the
//! stance feet and returns τ from the RNEA with those wrenches as external forces.
//!
//! Tasks (world frame): COM (3), horizontal angular momentum about the COM (2, soft), swing
//! sole pose (6 each), pelvis orientation (3), joint posture (a weak regularisation). Their
//! references follow the paper's tracking law ξ̇_ref = ξ̇_des + k_v (ξ_des − ξ) + k_p ∫(ξ_des − ξ)
//! applied to each task's rate ξ (linear momentum / M, angular momentum, sole twist): for a
//! position-like task this is a PD law on the position with an optional integral term
//! (`ki`), for the HAM it is the paper's law on H itself.
//!
//! Double support is a closed chain: the total wrench is split between the feet by where its
//! ZMP lies on the segment joining the soles (α to the left foot, 1 − α to the right, α ∈ [0, 1]),
//! each foot getting its share of the force and of the moment that is left once the shares of
//! force act at the sole centres. Normal forces stay ≥ 0 whenever the total one is.

use faer::linalg::solvers::Solve;
use faer::Mat;

use crate::dynamics::centroidal::{centroidal_map, centroidal_map_dot_v, centroidal_momentum};
use crate::dynamics::kinematics::{
    frame_classical_acceleration, frame_jacobian, frame_placement, frame_velocity, Reference,
};
use crate::dynamics::rnea::rnea;
use crate::dynamics::spatial::{Force, Motion, Se3, M3, V3};
use crate::dynamics::{Data, Model};
use crate::error::{Error, Result};
use crate::invalid;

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

/// Gains, weights and frames of the controller.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerSettings {
    /// Left sole frame (contact frame of the left foot).
    pub left_foot: String,
    /// Right sole frame.
    pub right_foot: String,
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
    /// Pelvis-orientation task gains.
    pub pelvis: TaskGains,
    /// Pelvis-orientation task weight.
    pub pelvis_weight: f64,
    /// Joint-posture task gains (towards the configuration at reset).
    pub posture: TaskGains,
    /// Joint-posture task weight (a regularisation: keep it small).
    pub posture_weight: f64,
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
            left_foot: "l_sole".into(),
            right_foot: "r_sole".into(),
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
            pelvis: TaskGains::critical(20.0),
            pelvis_weight: 1.0,
            posture: TaskGains::critical(5.0),
            posture_weight: 1e-4,
            contact_damping: 10.0,
            regularization: 1e-8,
            dt: 1e-3,
        }
    }
}

impl ControllerSettings {
    /// Checks the numbers; the message names the setting.
    pub fn validate(&self) -> Result<()> {
        let gains = [
            ("com", self.com),
            ("ham", self.ham),
            ("swing", self.swing),
            ("pelvis", self.pelvis),
            ("posture", self.posture),
        ];
        for (name, g) in gains {
            for (part, x) in [("kp", g.kp), ("kv", g.kv), ("ki", g.ki)] {
                if !(x.is_finite() && x >= 0.0) {
                    return Err(invalid!("{name}.{part} must be finite and ≥ 0, got {x}"));
                }
            }
        }
        for (name, w) in [
            ("com_weight", self.com_weight),
            ("ham_weight", self.ham_weight),
            ("swing_weight", self.swing_weight),
            ("pelvis_weight", self.pelvis_weight),
            ("posture_weight", self.posture_weight),
            ("contact_damping", self.contact_damping),
        ] {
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
    /// Pelvis orientation, angular velocity and acceleration (world).
    pub pelvis: (M3, V3, V3),
    /// Left and right sole.
    pub feet: [FootTarget; 2],
}

/// What one tick computed.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlOutput {
    /// Joint torques (nv − 6) [N·m].
    pub tau: Vec<f64>,
    /// The accelerations v̇ (nv) the torques realise.
    pub acceleration: Vec<f64>,
    /// Planned ground reaction per foot (left, right): [force; moment about the sole origin],
    /// world axes [N, N·m]; zero for a swing foot.
    pub wrenches: [Force; 2],
    /// The planned ZMP of the total reaction, on the stance soles' mean height [m].
    pub zmp: [f64; 2],
    /// Measured COM, its velocity, and the HAM (H_x, H_y) at this tick.
    pub com: V3,
    /// COM velocity [m/s].
    pub com_velocity: V3,
    /// Measured HAM [kg·m²/s].
    pub ham: [f64; 2],
    /// Largest |base row| of RNEA with the planned wrenches (0 up to round-off when the
    /// wrenches balance the motion).
    pub base_residual: f64,
}

/// The controller: settings, its own dynamics workspace and the integral states.
pub struct Controller {
    model: Model,
    settings: ControllerSettings,
    feet: [usize; 2],
    data: Data,
    posture: Vec<f64>,
    com_integral: V3,
    ham_integral: [f64; 2],
    ag: Vec<f64>,
    foot_jacobians: [Vec<f64>; 2],
    hessian: Vec<f64>,
    gradient: Vec<f64>,
    rows: Vec<f64>,
    posture_error: Vec<f64>,
    output: ControlOutput,
}

/// log of a rotation matrix as a rotation vector: θ = atan2(|w|, (tr R − 1)/2) with
/// w = vee(R − Rᵀ)/2 = sin θ · axis, robust near the identity (where acos is not); the
/// errors met here are far from θ = π.
pub fn log3(r: &M3) -> V3 {
    let w = V3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    ) * 0.5;
    let s = w.norm();
    let c = ((r.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    let theta = s.atan2(c);
    if s < 1e-12 {
        w * (1.0 + theta * theta / 6.0)
    } else {
        w * (theta / s)
    }
}

impl Controller {
    /// A controller of `model` (a floating-base biped with the two sole frames named in
    /// `settings`).
    pub fn new(model: &Model, settings: ControllerSettings) -> Result<Self> {
        settings.validate()?;
        if !model.floating_base() {
            return Err(invalid!(
                "the pattern controller needs a floating-base model"
            ));
        }
        let frame = |name: &str| {
            model
                .frame_index(name)
                .ok_or_else(|| invalid!("the model has no frame named {name:?} (a sole frame)"))
        };
        let feet = [frame(&settings.left_foot)?, frame(&settings.right_foot)?];
        if feet[0] == feet[1] {
            return Err(invalid!("left_foot and right_foot name the same frame"));
        }
        if model.mass() <= 0.0 {
            return Err(invalid!("the model has no mass"));
        }
        let nv = model.nv;
        let output = ControlOutput {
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
            feet,
            data: Data::new(model),
            posture: crate::dynamics::configuration::neutral(model),
            com_integral: V3::zeros(),
            ham_integral: [0.0; 2],
            ag: vec![0.0; 6 * nv],
            foot_jacobians: [vec![0.0; 6 * nv], vec![0.0; 6 * nv]],
            hessian: vec![0.0; nv * nv],
            gradient: vec![0.0; nv],
            rows: vec![0.0; nv * nv],
            posture_error: vec![0.0; nv],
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

    /// Clears the integral terms and takes `q` as the posture target.
    pub fn reset(&mut self, q: &[f64]) -> Result<()> {
        let q = crate::dynamics::configuration::checked_configuration(&self.model, q, "q")?;
        self.posture = q;
        self.com_integral = V3::zeros();
        self.ham_integral = [0.0; 2];
        Ok(())
    }

    /// The last output.
    pub fn output(&self) -> &ControlOutput {
        &self.output
    }

    /// One tick: joint torques that realise the targets at state (q, v).
    pub fn compute(&mut self, q: &[f64], v: &[f64], targets: &Targets) -> Result<&ControlOutput> {
        let model = &self.model;
        let nv = model.nv;
        if q.len() != model.nq || v.len() != nv {
            return Err(invalid!(
                "q and v must have nq = {} and nv = {} entries, got {} and {}",
                model.nq,
                nv,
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
        let s = &self.settings;
        let data = &mut self.data;
        let mass = model.mass();

        // Velocity-product terms (a = 0): Ȧ_g v and the soles' J̇ v, then the state itself.
        let h_bias = centroidal_map_dot_v(model, data, q, v);
        let mut foot_now = [(Se3::identity(), Motion::zero(), Motion::zero()); 2];
        for (i, &f) in self.feet.iter().enumerate() {
            foot_now[i] = (
                frame_placement(model, data, f),
                frame_velocity(model, data, f, Reference::LocalWorldAligned),
                frame_classical_acceleration(model, data, f, Reference::LocalWorldAligned),
            );
        }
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
        let com_vel = h.lin / mass;
        let ham = [h.ang.x, h.ang.y];
        let pelvis_rot = data.o_m_i[0].rot;
        let omega = pelvis_rot * V3::new(v[3], v[4], v[5]);

        self.hessian.fill(0.0);
        self.gradient.fill(0.0);
        let hess = &mut self.hessian;
        let grad = &mut self.gradient;
        let rows = &mut self.rows;

        // COM: J = A_g[0:3] / M, bias Ȧ_g v / M.
        let [r_d, rd_d, rdd_d] = targets.com;
        let e = r_d - com;
        let com_acc =
            rdd_d + (rd_d - com_vel) * s.com.kv + e * s.com.kp + self.com_integral * s.com.ki;
        for r in 0..3 {
            for c in 0..nv {
                rows[r * nv + c] = self.ag[r * nv + c] / mass;
            }
        }
        let target = [
            com_acc.x - h_bias.lin.x / mass,
            com_acc.y - h_bias.lin.y / mass,
            com_acc.z - h_bias.lin.z / mass,
        ];
        accumulate(hess, grad, &rows[..3 * nv], &target, s.com_weight, nv);

        // HAM (soft): J = A_g[3:5], bias (Ȧ_g v)_xy.
        let mut ham_error = [0.0; 2];
        if s.ham_weight > 0.0 {
            let [h_d, hd_d] = targets.ham;
            let mut target = [0.0; 2];
            for a in 0..2 {
                ham_error[a] = h_d[a] - ham[a];
                let bias = if a == 0 { h_bias.ang.x } else { h_bias.ang.y };
                target[a] =
                    hd_d[a] + s.ham.kv * ham_error[a] + s.ham.kp * self.ham_integral[a] - bias;
            }
            rows[..2 * nv].copy_from_slice(&self.ag[3 * nv..5 * nv]);
            accumulate(hess, grad, &rows[..2 * nv], &target, s.ham_weight, nv);
        }

        // Pelvis orientation: ω_world = R v[3..6], bias 0.
        let (rot_d, omega_d, omega_dot_d) = targets.pelvis;
        let pelvis_acc = omega_dot_d
            + (omega_d - omega) * s.pelvis.kv
            + log3(&(rot_d * pelvis_rot.transpose())) * s.pelvis.kp;
        rows[..3 * nv].fill(0.0);
        for r in 0..3 {
            for j in 0..3 {
                rows[r * nv + 3 + j] = pelvis_rot[(r, j)];
            }
        }
        accumulate(
            hess,
            grad,
            &rows[..3 * nv],
            &[pelvis_acc.x, pelvis_acc.y, pelvis_acc.z],
            s.pelvis_weight,
            nv,
        );

        // Swing soles.
        for (i, foot) in targets.feet.iter().enumerate() {
            if foot.contact {
                continue;
            }
            let (x, vel, bias) = &foot_now[i];
            let dp = foot.placement.trans - x.trans;
            let dr = log3(&(foot.placement.rot * x.rot.transpose()));
            let lin = foot.acceleration.lin
                + (foot.velocity.lin - vel.lin) * s.swing.kv
                + dp * s.swing.kp
                - bias.lin;
            let ang = foot.acceleration.ang
                + (foot.velocity.ang - vel.ang) * s.swing.kv
                + dr * s.swing.kp
                - bias.ang;
            let target = [lin.x, lin.y, lin.z, ang.x, ang.y, ang.z];
            accumulate(
                hess,
                grad,
                &self.foot_jacobians[i],
                &target,
                s.swing_weight,
                nv,
            );
        }

        // Posture (joints only, towards the configuration at reset) and the ε regularisation.
        crate::dynamics::configuration::difference(
            model,
            q,
            &self.posture,
            &mut self.posture_error,
        );
        for c in 6..nv {
            let acc = s.posture.kp * self.posture_error[c] - s.posture.kv * v[c];
            hess[c * nv + c] += s.posture_weight;
            grad[c] += s.posture_weight * acc;
        }
        for c in 0..nv {
            hess[c * nv + c] += s.regularization;
        }

        // KKT with the stance soles: [H Jcᵀ; Jc 0] [v̇; λ] = [g; −J̇c v − k_c Jc v].
        let stance: Vec<usize> = (0..2).filter(|&i| targets.feet[i].contact).collect();
        let nc = 6 * stance.len();
        let n = nv + nc;
        let mut kkt = Mat::<f64>::zeros(n, n);
        let mut rhs = Mat::<f64>::zeros(n, 1);
        for r in 0..nv {
            for c in 0..nv {
                kkt[(r, c)] = hess[r * nv + c];
            }
            rhs[(r, 0)] = grad[r];
        }
        for (k, &i) in stance.iter().enumerate() {
            let jac = &self.foot_jacobians[i];
            let (_, vel, bias) = &foot_now[i];
            let b = bias.to_array();
            let w = vel.to_array();
            for r in 0..6 {
                let row = nv + 6 * k + r;
                for c in 0..nv {
                    kkt[(row, c)] = jac[r * nv + c];
                    kkt[(c, row)] = jac[r * nv + c];
                }
                rhs[(row, 0)] = -b[r] - s.contact_damping * w[r];
            }
        }
        let solution = kkt.partial_piv_lu().solve(&rhs);
        let vdot: Vec<f64> = (0..nv).map(|r| solution[(r, 0)]).collect();
        if vdot.iter().any(|x| !x.is_finite()) {
            return Err(Error::NotConverged {
                what: "whole-body inverse dynamics (singular KKT system)",
                iterations: 1,
                change: f64::NAN,
            });
        }

        // Total reaction from the centroidal equations: ḣ = A_g v̇ + Ȧ_g v = f_c + M g.
        let mut hdot = h_bias.to_array();
        for (r, x) in hdot.iter_mut().enumerate() {
            *x += (0..nv).map(|c| self.ag[r * nv + c] * vdot[c]).sum::<f64>();
        }
        let force = V3::new(hdot[0], hdot[1], hdot[2]) - model.gravity * mass;
        let moment_com = V3::new(hdot[3], hdot[4], hdot[5]);
        let soles: Vec<V3> = (0..2).map(|i| foot_now[i].0.trans).collect();
        let ground = stance.iter().map(|&i| soles[i].z).sum::<f64>() / stance.len() as f64;
        let height = com.z - ground;
        let zmp = if force.z > 1e-9 {
            [
                com.x - (moment_com.y + height * force.x) / force.z,
                com.y + (moment_com.x - height * force.y) / force.z,
            ]
        } else {
            [com.x, com.y]
        };
        let p = V3::new(zmp[0], zmp[1], ground);
        let moment_p = moment_com + (com - p).cross(&force);
        let mut share = [0.0; 2];
        if stance.len() == 2 {
            let d = soles[0] - soles[1];
            let d2 = d.x * d.x + d.y * d.y;
            let alpha = if d2 > 1e-12 {
                (((p.x - soles[1].x) * d.x + (p.y - soles[1].y) * d.y) / d2).clamp(0.0, 1.0)
            } else {
                0.5
            };
            share = [alpha, 1.0 - alpha];
        } else {
            share[stance[0]] = 1.0;
        }
        let mut remaining = moment_p;
        for i in 0..2 {
            remaining -= (soles[i] - p).cross(&(force * share[i]));
        }
        let mut f_ext = vec![Force::zero(); model.bodies.len()];
        let mut wrenches = [Force::zero(); 2];
        for i in 0..2 {
            if share[i] == 0.0 && !targets.feet[i].contact {
                continue;
            }
            let fi = force * share[i];
            let ni = remaining * share[i];
            wrenches[i] = Force { lin: fi, ang: ni };
            let body = model.frames[self.feet[i]]
                .body
                .ok_or_else(|| Error::Internal("a sole frame is not attached to a body".into()))?;
            // World wrench about the world origin, then in the body frame.
            let world = Force {
                lin: fi,
                ang: ni + soles[i].cross(&fi),
            };
            f_ext[body] += data.o_m_i[body].inv_act_force(&world);
        }

        rnea(model, data, q, v, &vdot, Some(&f_ext), true);
        let base_residual = data.out[..6].iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        let out = &mut self.output;
        out.tau.copy_from_slice(&data.out[6..nv]);
        out.acceleration.copy_from_slice(&vdot);
        out.wrenches = wrenches;
        out.zmp = zmp;
        out.com = com;
        out.com_velocity = com_vel;
        out.ham = ham;
        out.base_residual = base_residual;

        // Integral states.
        self.com_integral += e * s.dt;
        for (integral, error) in self.ham_integral.iter_mut().zip(ham_error) {
            *integral += error * s.dt;
        }
        Ok(&self.output)
    }
}

/// H += w JᵀJ, g += w Jᵀ a for a task of `target.len()` rows (J row-major, nv columns).
fn accumulate(hess: &mut [f64], grad: &mut [f64], jac: &[f64], target: &[f64], w: f64, nv: usize) {
    if w == 0.0 {
        return;
    }
    for (r, &a) in target.iter().enumerate() {
        let row = &jac[r * nv..(r + 1) * nv];
        for (i, &ji) in row.iter().enumerate() {
            if ji == 0.0 {
                continue;
            }
            let wji = w * ji;
            grad[i] += wji * a;
            let line = &mut hess[i * nv..(i + 1) * nv];
            for (h, &jk) in line.iter_mut().zip(row) {
                *h += wji * jk;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::crba::crba;
    use crate::dynamics::kinematics::placements;
    use crate::dynamics::urdf::{model_from_urdf_file, UrdfOptions};

    fn biped() -> Model {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("python/gzmp/models/biped12.urdf");
        model_from_urdf_file(&path, &UrdfOptions::default()).expect("biped12.urdf")
    }

    fn pose(model: &Model) -> Vec<f64> {
        let mut q = crate::dynamics::configuration::neutral(model);
        q[2] = 0.43;
        for (k, value) in [
            (9, -0.35),
            (10, 0.7),
            (11, -0.35),
            (15, -0.3),
            (16, 0.6),
            (17, -0.3),
        ] {
            q[k] = value;
        }
        q
    }

    /// M v̇ + b − Σ J_iᵀ f_i = [0; τ] (CRBA and RNEA, independently), the stance constraint
    /// holds, and a swing task is met exactly when it is the only one left.
    #[test]
    fn torques_accelerations_and_wrenches_satisfy_the_dynamics() {
        let model = biped();
        let nv = model.nv;
        let q = pose(&model);
        let v: Vec<f64> = (0..nv).map(|i| 0.05 * ((i as f64) * 0.7).sin()).collect();
        let mut data = Data::new(&model);
        placements(&model, &mut data, &q);
        let sole = |name: &str| model.frame_index(name).unwrap();
        let soles = [
            frame_placement(&model, &data, sole("l_sole")),
            frame_placement(&model, &data, sole("r_sole")),
        ];
        let com0 = crate::dynamics::centroidal::center_of_mass(&model, &data);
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
                pelvis: (M3::identity(), V3::zeros(), V3::zeros()),
                feet: [foot(0, !swing_left), foot(1, true)],
            };
            let mut ctrl = Controller::new(&model, ControllerSettings::default()).unwrap();
            ctrl.reset(&q).unwrap();
            let out = ctrl.compute(&q, &v, &targets).unwrap().clone();
            assert!(
                out.base_residual < 1e-9,
                "base residual {}",
                out.base_residual
            );
            // M v̇ + b − Σ Jᵀ f with CRBA and the bias from RNEA at a = 0.
            let mut m = vec![0.0; nv * nv];
            crba(&model, &mut data, &q, &mut m);
            rnea(&model, &mut data, &q, &v, &vec![0.0; nv], None, true);
            let bias = data.out.clone();
            placements(&model, &mut data, &q);
            let mut gen_force: Vec<f64> = (0..nv)
                .map(|r| {
                    (0..nv)
                        .map(|c| m[r * nv + c] * out.acceleration[c])
                        .sum::<f64>()
                        + bias[r]
                })
                .collect();
            let mut jac = vec![0.0; 6 * nv];
            for (i, name) in ["l_sole", "r_sole"].iter().enumerate() {
                frame_jacobian(
                    &model,
                    &data,
                    sole(name),
                    Reference::LocalWorldAligned,
                    &mut jac,
                );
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
        let model = biped();
        let bad = ControllerSettings {
            pelvis_weight: f64::NAN,
            ..Default::default()
        };
        assert!(matches!(
            Controller::new(&model, bad),
            Err(Error::InvalidArgument(m)) if m.contains("pelvis_weight")
        ));
        let nameless = ControllerSettings {
            left_foot: "nose".into(),
            ..Default::default()
        };
        assert!(Controller::new(&model, nameless).is_err());
        let mut ctrl = Controller::new(&model, ControllerSettings::default()).unwrap();
        let q = pose(&model);
        let targets = Targets {
            com: [V3::zeros(); 3],
            ham: [[0.0; 2]; 2],
            pelvis: (M3::identity(), V3::zeros(), V3::zeros()),
            feet: [FootTarget {
                placement: Se3::identity(),
                velocity: Motion::zero(),
                acceleration: Motion::zero(),
                contact: false,
            }; 2],
        };
        let err = ctrl
            .compute(&q, &vec![0.0; model.nv], &targets)
            .unwrap_err();
        assert!(err.to_string().contains("no foot is in contact"));
        let err = ctrl
            .compute(&q[..5], &vec![0.0; model.nv], &targets)
            .unwrap_err();
        assert!(err.to_string().contains("nq"));
    }
}
