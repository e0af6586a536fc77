//! The simulator: a [`RobotWorld`] stepped with joint torques and an optional joint PD solved
//! implicitly inside the step, read and written in gzmp's (Pinocchio's) q / v convention, with
//! effort limits, contact measurement and external disturbances.
//!
//! **Implicit PD.** [`Simulator::step_pd`] hands the spring and the damper to rapier's
//! multibody, which solves them with the dynamics (backward Euler in each substep of length
//! h = dt / iterations): the mass matrix gains h² kp + h kd on the joint's diagonal, so the
//! force is kp (q* − q − h v⁺) + kd (v* − v⁺) with v⁺ the velocity at the end of the substep,
//! contact impulses included. That is stable for every kp, kd ≥ 0, the property MuJoCo's
//! implicit integrators give their position actuators (MuJoCo makes the damping implicit,
//! rapier the stiffness too).
//!
//! **Applied torque.** [`Simulator::applied_torque`] is the torque that acted over the last
//! step (its mean over the substeps): the explicit part as given, the PD part from the state
//! before and after the step. With 1 solver iteration it is exact; with n > 1 the states inside
//! the step are interpolated linearly between the two (an O(dt²) approximation).
//!
//! **Effort limits.** A joint whose torque estimate τ + kp (q* − q) + kd (v* − v) at the start
//! of the step exceeds its URDF effort limit is clamped for that step ([`EffortLimit::Clamp`]:
//! it gets the constant torque ± limit and no spring or damper, as MuJoCo clamps an actuator to
//! its force range) or refused ([`EffortLimit::Error`]). The decision uses the start of the step:
//! an unclamped implicit joint's acted torque can end the step beyond its limit (the next step
//! then clamps it).

use rapier3d_f64::math::Vector;

use super::contacts::{measure, ContactReport, ContactWrench};
use super::convert::{matrix, to_glam, to_na};
use super::disturbance::{Push, RandomDisturbance};
use super::world::{build, EffortLimit, RobotWorld, SimSettings};
use crate::dynamics::configuration::checked_configuration;
use crate::dynamics::spatial::{Se3, V3};
use crate::dynamics::{JointKind, Model};
use crate::error::{Error, Result};
use crate::invalid;

/// Farthest the robot may go from the origin before the run counts as diverged [m].
pub const DIVERGENCE_DISTANCE: f64 = 1e3;

/// A joint PD for one step, solved implicitly (see the module doc). Gains are one value for
/// every joint or one per joint; empty means 0.
#[derive(Debug, Clone, Copy, Default)]
pub struct JointPd<'a> {
    /// Position targets q* (n_joints) [rad or m]; needed when some kp > 0. A continuous joint's
    /// target is an angle, reached the short way round.
    pub q_target: Option<&'a [f64]>,
    /// Velocity targets v* (n_joints) [rad/s or m/s]; default 0.
    pub v_target: Option<&'a [f64]>,
    /// Stiffness kp [N·m/rad or N/m], ≥ 0.
    pub kp: &'a [f64],
    /// Damping kd [N·m·s/rad or N·s/m], ≥ 0.
    pub kd: &'a [f64],
}

/// One actuated joint, as the step needs it.
#[derive(Debug, Clone, Copy)]
struct Joint {
    /// Model body of the child and of the parent.
    body: usize,
    parent: usize,
    /// Index of the joint's DoF in rapier's generalized coordinates.
    dof: usize,
    /// The joint's coordinate in rapier's `coords` (3: AngX, 0: LinX).
    axis: usize,
    prismatic: bool,
    unbounded: bool,
    /// URDF effort limit [N·m or N] (∞ when absent).
    effort: f64,
}

/// What the step decided for one joint.
#[derive(Debug, Clone, Copy, Default)]
struct JointStep {
    /// Coordinate and velocity at the start of the step (rapier's coordinate).
    q0: f64,
    v0: f64,
    /// Target in rapier's coordinate, gains (0 when clamped).
    rest: f64,
    kp: f64,
    kd: f64,
    /// The constant torque applied as a force pair (τ + kd v*, or ± the limit).
    explicit: f64,
}

/// A physics simulation of one floating-base robot on flat ground.
pub struct Simulator {
    model: Model,
    settings: SimSettings,
    robot: RobotWorld,
    joints: Vec<Joint>,
    time: f64,
    steps: u64,
    pushes: Vec<Push>,
    random: Option<RandomDisturbance>,
    contacts: ContactReport,
    external: V3,
    diverged: Option<String>,
    plan: Vec<JointStep>,
    applied: Vec<f64>,
    clamped: Vec<bool>,
    clamp_counts: Vec<u64>,
    forces: Vec<(usize, V3, V3)>,
}

/// The value of joint `j` of a gain given for every joint or per joint (empty: 0).
fn gain(values: &[f64], j: usize) -> f64 {
    match values.len() {
        0 => 0.0,
        1 => values[0],
        _ => values[j],
    }
}

/// Checks a per-joint array: `n` entries (or 1 when `scalar_ok`), finite, ≥ 0 when asked.
fn check_values(
    name: &str,
    values: &[f64],
    n: usize,
    scalar_ok: bool,
    non_negative: bool,
) -> Result<()> {
    if !(values.len() == n || (scalar_ok && values.len() <= 1)) {
        return Err(invalid!(
            "{name} must have one entry per joint ({n}){}, got {}",
            if scalar_ok { " or be one value" } else { "" },
            values.len()
        ));
    }
    if let Some(i) = values
        .iter()
        .position(|x| !x.is_finite() || (non_negative && *x < 0.0))
    {
        return Err(invalid!(
            "{name}[{i}] = {} must be finite{}",
            values[i],
            if non_negative { " and ≥ 0" } else { "" }
        ));
    }
    Ok(())
}

impl Simulator {
    /// Builds the world for `model` (floating base) with `settings`, at the neutral
    /// configuration.
    pub fn new(model: &Model, settings: SimSettings) -> Result<Self> {
        let robot = build(model, &settings)?;
        let mut joints = Vec::with_capacity(model.bodies.len() - 1);
        {
            let mb = &robot.world.multibody_joints[robot.multibody];
            for (i, b) in model.bodies.iter().enumerate().skip(1) {
                let parent = b
                    .parent
                    .ok_or_else(|| invalid!("body {:?} has no parent", b.link_name))?;
                let link = mb
                    .link(robot.links[i])
                    .ok_or_else(|| Error::Internal("link vanished".into()))?;
                let prismatic = matches!(b.kind, JointKind::Prismatic { .. });
                joints.push(Joint {
                    body: i,
                    parent,
                    dof: link.assembly_id(),
                    axis: if prismatic { 0 } else { 3 },
                    prismatic,
                    unbounded: matches!(b.kind, JointKind::RevoluteUnbounded { .. }),
                    effort: b.effort,
                });
            }
        }
        let nj = joints.len();
        let contacts = ContactReport {
            feet: vec![ContactWrench::default(); settings.feet.len()],
            ..Default::default()
        };
        Ok(Self {
            model: model.clone(),
            settings,
            robot,
            joints,
            time: 0.0,
            steps: 0,
            pushes: Vec::new(),
            random: None,
            contacts,
            external: V3::zeros(),
            diverged: None,
            plan: vec![JointStep::default(); nj],
            applied: vec![0.0; nj],
            clamped: vec![false; nj],
            clamp_counts: vec![0; nj],
            forces: Vec::new(),
        })
    }

    /// The rapier side (world, multibody, colliders), for tests and benches that look inside
    /// the physics (e.g. to run rapier's dense multibody reference); not a stable API.
    #[doc(hidden)]
    pub fn rapier_mut(&mut self) -> &mut RobotWorld {
        &mut self.robot
    }

    /// The model simulated.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The settings.
    pub fn settings(&self) -> &SimSettings {
        &self.settings
    }

    /// Simulated time [s].
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps taken since the last reset.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Contacts of the last step.
    pub fn contacts(&self) -> &ContactReport {
        &self.contacts
    }

    /// Total external force applied during the last step (pushes and disturbance) [N].
    pub fn external_force(&self) -> V3 {
        self.external
    }

    /// Number of actuated joints (the length of τ).
    pub fn n_joints(&self) -> usize {
        self.model.bodies.len() - 1
    }

    /// Sets the state (q normalized by the unit-norm rule; v = 0 when `None`), time 0, and
    /// restarts the random disturbance. The rapier world is rebuilt, so that no contact,
    /// warm-start impulse or collider pose of the previous run survives: a reset simulator
    /// behaves exactly like a new one. Pushes and the disturbance settings are kept (their
    /// times are simulation times, which restart at 0).
    pub fn reset(&mut self, q: &[f64], v: Option<&[f64]>) -> Result<()> {
        let q = checked_configuration(&self.model, q, "q")?;
        let zeros = vec![0.0; self.model.nv];
        let v = v.unwrap_or(&zeros);
        if v.len() != self.model.nv {
            return Err(invalid!(
                "v must have nv = {} entries, got {}",
                self.model.nv,
                v.len()
            ));
        }
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(invalid!("v[{i}] = {} is not finite", v[i]));
        }
        self.robot = build(&self.model, &self.settings)?;
        let c = self.robot.root_com;
        let rot = crate::dynamics::kinematics::quaternion_rotation(q[3], q[4], q[5], q[6]);
        let origin = V3::new(q[0], q[1], q[2]);
        let w = &mut self.robot.world;
        let root = self.robot.bodies[0];
        // The quaternion goes in as given (not through a matrix), so its sign is kept.
        let quat = rapier3d_f64::math::Rotation::from_xyzw(q[3], q[4], q[5], q[6]).normalize();
        let pose = rapier3d_f64::math::Pose::from_parts(to_glam(&(origin + rot * c)), quat);
        w.bodies[root].set_position(pose, true);
        let mb = w
            .multibody_joints
            .get_multibody_mut(self.robot.multibody)
            .ok_or_else(|| Error::Internal("multibody vanished".into()))?;
        mb.forward_kinematics(&w.bodies, true);
        let n = mb.ndofs();
        let mut displacement = vec![0.0; n];
        let mut velocity = vec![0.0; n];
        for (i, b) in self.model.bodies.iter().enumerate().skip(1) {
            let link = mb
                .link(self.robot.links[i])
                .ok_or_else(|| Error::Internal("link vanished".into()))?;
            let aid = link.assembly_id();
            let coords = link.joint().coords();
            let target = match b.kind {
                JointKind::Revolute { .. } => q[b.idx_q],
                JointKind::RevoluteUnbounded { .. } => q[b.idx_q + 1].atan2(q[b.idx_q]),
                JointKind::Prismatic { .. } => q[b.idx_q],
                JointKind::FreeFlyer => continue,
            };
            let current = match b.kind {
                JointKind::Prismatic { .. } => coords[0],
                _ => coords[3],
            };
            displacement[aid] = target - current;
            velocity[aid] = v[b.idx_v];
        }
        // Root: rapier wants the world velocity of its frame origin (our root COM) and ω_world.
        let omega = rot * V3::new(v[3], v[4], v[5]);
        let v_origin = rot * V3::new(v[0], v[1], v[2]);
        let v_com = v_origin + omega.cross(&(rot * c));
        velocity[..3].copy_from_slice(v_com.as_slice());
        velocity[3..6].copy_from_slice(omega.as_slice());
        mb.apply_displacements(&displacement);
        mb.generalized_velocity_mut().copy_from_slice(&velocity);
        mb.forward_kinematics(&w.bodies, false);
        mb.update_rigid_bodies(&mut w.bodies, true);
        for h in &self.robot.bodies {
            let rb = &mut w.bodies[*h];
            rb.reset_forces(false);
            rb.reset_torques(false);
        }
        self.time = 0.0;
        self.steps = 0;
        self.contacts = ContactReport {
            feet: vec![ContactWrench::default(); self.settings.feet.len()],
            ..Default::default()
        };
        self.external = V3::zeros();
        self.diverged = None;
        self.applied.fill(0.0);
        self.clamped.fill(false);
        self.clamp_counts.fill(0);
        if let Some(r) = &mut self.random {
            r.restart();
        }
        Ok(())
    }

    /// The state (q (nq), v (nv)) in gzmp's convention.
    pub fn state(&self) -> Result<(Vec<f64>, Vec<f64>)> {
        let mut q = vec![0.0; self.model.nq];
        let mut v = vec![0.0; self.model.nv];
        self.state_into(&mut q, &mut v)?;
        Ok((q, v))
    }

    /// Writes the state into `q` (nq) and `v` (nv) without allocating.
    pub fn state_into(&self, q: &mut [f64], v: &mut [f64]) -> Result<()> {
        if q.len() != self.model.nq || v.len() != self.model.nv {
            return Err(invalid!(
                "state_into needs q ({}) and v ({}), got {} and {}",
                self.model.nq,
                self.model.nv,
                q.len(),
                v.len()
            ));
        }
        let w = &self.robot.world;
        let mb = &w.multibody_joints[self.robot.multibody];
        let rb = &w.bodies[self.robot.bodies[0]];
        let rot = matrix(*rb.rotation());
        let c = self.robot.root_com;
        let origin = to_na(rb.translation()) - rot * c;
        let r = rb.rotation();
        let norm = (r.x * r.x + r.y * r.y + r.z * r.z + r.w * r.w).sqrt();
        q[..3].copy_from_slice(origin.as_slice());
        q[3..7].copy_from_slice(&[r.x / norm, r.y / norm, r.z / norm, r.w / norm]);
        let gv = mb.generalized_velocity();
        let omega = V3::new(gv[3], gv[4], gv[5]);
        let v_com = V3::new(gv[0], gv[1], gv[2]);
        let v_origin = v_com - omega.cross(&(rot * c));
        let rt = rot.transpose();
        v[..3].copy_from_slice((rt * v_origin).as_slice());
        v[3..6].copy_from_slice((rt * omega).as_slice());
        for joint in &self.joints {
            let b = &self.model.bodies[joint.body];
            let link = mb
                .link(self.robot.links[joint.body])
                .ok_or_else(|| Error::Internal("link vanished".into()))?;
            let x = link.joint().coords()[joint.axis];
            if joint.unbounded {
                q[b.idx_q] = x.cos();
                q[b.idx_q + 1] = x.sin();
            } else {
                q[b.idx_q] = x;
            }
            v[b.idx_v] = gv[joint.dof];
        }
        Ok(())
    }

    /// The joint torques that acted during the last step (n_joints) [N·m or N]: the explicit
    /// torque plus the implicit PD's, after effort clamping (see the module doc). Zero before
    /// the first step.
    pub fn applied_torque(&self) -> &[f64] {
        &self.applied
    }

    /// Which joints were clamped to their effort limit in the last step (n_joints).
    pub fn clamped(&self) -> &[bool] {
        &self.clamped
    }

    /// Steps in which each joint was clamped since the last reset (n_joints).
    pub fn clamp_counts(&self) -> &[u64] {
        &self.clamp_counts
    }

    /// World placement of body `i`'s frame (gzmp's body frame, not rapier's).
    fn body_placement(&self, i: usize) -> Se3 {
        let rb = &self.robot.world.bodies[self.robot.bodies[i]];
        let rot = matrix(*rb.rotation());
        let mut trans = to_na(rb.translation());
        if i == 0 {
            trans -= rot * self.robot.root_com;
        }
        Se3 { rot, trans }
    }

    /// Adds a push.
    pub fn add_push(&mut self, push: Push) -> Result<()> {
        if push.body >= self.model.bodies.len() {
            return Err(invalid!("push body index {} out of range", push.body));
        }
        if !(push
            .force
            .iter()
            .chain(push.point.iter())
            .all(|x| x.is_finite())
            && push.start.is_finite())
        {
            return Err(invalid!("push force, point and start time must be finite"));
        }
        if push.end.is_nan() {
            return Err(invalid!("push end time must not be NaN"));
        }
        if push.end < push.start {
            return Err(invalid!(
                "push must end after it starts ({} < {})",
                push.end,
                push.start
            ));
        }
        self.pushes.push(push);
        self.reserve_forces();
        Ok(())
    }

    /// Sets (or clears) the random disturbance.
    pub fn set_random_disturbance(&mut self, d: Option<RandomDisturbance>) -> Result<()> {
        if let Some(d) = &d {
            if d.body >= self.model.bodies.len() {
                return Err(invalid!("disturbance body index {} out of range", d.body));
            }
            if !(d.amplitude.is_finite() && d.amplitude >= 0.0) {
                return Err(invalid!(
                    "amplitude must be finite and ≥ 0, got {}",
                    d.amplitude
                ));
            }
            if !(d.period.is_finite() && d.period >= 1e-6) {
                return Err(invalid!("period must be at least 1 µs, got {}", d.period));
            }
            if !(0.0..=1.0).contains(&d.probability) {
                return Err(invalid!(
                    "probability must be in [0, 1], got {}",
                    d.probability
                ));
            }
        }
        self.random = d;
        self.reserve_forces();
        Ok(())
    }

    /// Room in `self.forces` for every push and the random disturbance at once, so that a
    /// step never grows it (no allocation per step).
    fn reserve_forces(&mut self) {
        let most = self.pushes.len() + usize::from(self.random.is_some());
        self.forces.reserve(most.saturating_sub(self.forces.len()));
    }

    /// Removes every push and the random disturbance.
    pub fn clear_disturbances(&mut self) {
        self.pushes.clear();
        self.random = None;
    }

    /// One step with joint torques `tau` (n_joints, in `Model.joint_names` order) [N·m or N].
    pub fn step(&mut self, tau: &[f64]) -> Result<()> {
        self.step_pd(tau, &JointPd::default())
    }

    /// One step with joint torques `tau` (n_joints) [N·m or N] plus the joint PD `pd`, whose
    /// spring and damper are solved inside the step (see the module doc): the joint torque is
    /// τ + kp (q* − q) + kd (v* − v), stable at any kp, kd ≥ 0. A refused call changes nothing.
    pub fn step_pd(&mut self, tau: &[f64], pd: &JointPd) -> Result<()> {
        if let Some(why) = &self.diverged {
            return Err(Error::SimulationDiverged(format!(
                "the simulation diverged earlier ({why}); reset it first"
            )));
        }
        let nj = self.n_joints();
        if tau.len() != nj {
            return Err(invalid!(
                "tau must have one entry per joint ({nj}), got {}",
                tau.len()
            ));
        }
        if let Some(i) = tau.iter().position(|x| !x.is_finite()) {
            return Err(invalid!("tau[{i}] = {} is not finite", tau[i]));
        }
        check_values("kp", pd.kp, nj, true, true)?;
        check_values("kd", pd.kd, nj, true, true)?;
        if let Some(t) = pd.q_target {
            check_values("q_target", t, nj, false, false)?;
        } else if pd.kp.iter().any(|k| *k > 0.0) {
            return Err(invalid!("kp > 0 needs q_target"));
        }
        if let Some(t) = pd.v_target {
            check_values("v_target", t, nj, false, false)?;
        }
        self.plan_joints(tau, pd)?;

        let t = self.time;
        // External forces at world points, computed before borrowing the world mutably.
        let mut forces = std::mem::take(&mut self.forces);
        forces.clear();
        for p in &self.pushes {
            let f = p.at(t);
            if f != V3::zeros() {
                forces.push((p.body, self.body_placement(p.body).act_point(&p.point), f));
            }
        }
        if let Some(r) = &mut self.random {
            let f = r.at(t);
            let (body, point) = (r.body, r.point);
            if f != V3::zeros() {
                let rb = &self.robot.world.bodies[self.robot.bodies[body]];
                let rot = matrix(*rb.rotation());
                let mut trans = to_na(rb.translation());
                if body == 0 {
                    trans -= rot * self.robot.root_com;
                }
                forces.push((body, Se3 { rot, trans }.act_point(&point), f));
            }
        }
        let robot = &mut self.robot;
        let w = &mut robot.world;
        for h in &robot.bodies {
            // Mutable access marks the body as modified by the user (rapier's pipeline then
            // re-examines it, ~200 instructions a body and step): only when there is something
            // to clear (the pushes and the explicit torques of the last step).
            let rb = &w.bodies[*h];
            if rb.user_force() != Vector::ZERO || rb.user_torque() != Vector::ZERO {
                let rb = &mut w.bodies[*h];
                rb.reset_forces(false);
                rb.reset_torques(false);
            }
        }
        {
            let (bodies, mbs) = (&mut w.bodies, &mut w.multibody_joints);
            let mb = mbs
                .get_multibody_mut(robot.multibody)
                .ok_or_else(|| Error::Internal("multibody vanished".into()))?;
            for (joint, plan) in self.joints.iter().zip(&self.plan) {
                // Spring and damper, solved by rapier with the dynamics.
                mb.damping_mut()[joint.dof] = plan.kd;
                let link = mb
                    .link_mut(robot.links[joint.body])
                    .ok_or_else(|| Error::Internal("link vanished".into()))?;
                link.joint.set_spring(joint.axis, plan.kp, plan.rest);
            }
            // The explicit part: an equal and opposite torque (force) pair along the joint axis.
            for (joint, plan) in self.joints.iter().zip(&self.plan) {
                if plan.explicit == 0.0 {
                    continue;
                }
                let link = mb
                    .link(robot.links[joint.body])
                    .ok_or_else(|| Error::Internal("link vanished".into()))?;
                let parent_link = mb
                    .link(robot.links[joint.parent])
                    .ok_or_else(|| Error::Internal("link vanished".into()))?;
                let frame1 = link.joint().data.local_frame1;
                let parent_pose = parent_link.local_to_world();
                let value = parent_pose.rotation * frame1.rotation * Vector::X * plan.explicit;
                let (c, p) = (robot.bodies[joint.body], robot.bodies[joint.parent]);
                if joint.prismatic {
                    let anchor = *parent_pose * frame1.translation;
                    bodies[c].add_force_at_point(value, anchor, true);
                    bodies[p].add_force_at_point(-value, anchor, true);
                } else {
                    bodies[c].add_torque(value, true);
                    bodies[p].add_torque(-value, true);
                }
            }
        }
        let mut total_external = V3::zeros();
        for (body, point, force) in &forces {
            w.bodies[robot.bodies[*body]].add_force_at_point(to_glam(force), to_glam(point), true);
            total_external += force;
        }
        self.forces = forces;
        w.step();
        self.time += self.settings.dt;
        self.steps += 1;
        self.external = total_external;
        let step = self.steps;
        let w = &self.robot.world;
        let bad = !w.quarantine().is_empty()
            || self.robot.bodies.iter().any(|h| {
                let p = w.bodies[*h].translation();
                !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite())
                    || p.length() > DIVERGENCE_DISTANCE
            });
        if bad {
            let why = format!(
                "step {step}, t = {:.4} s: a body became non-finite or left the scene",
                self.time
            );
            self.diverged = Some(why.clone());
            return Err(Error::SimulationDiverged(format!(
                "simulation diverged at {why}"
            )));
        }
        self.measure_applied()?;
        measure(&self.robot, &mut self.contacts);
        Ok(())
    }

    /// Fills `self.plan` for a step (start state, targets, gains, effort clamping) and
    /// `self.clamped`; refuses, changing nothing, when a torque breaks an effort limit under
    /// [`EffortLimit::Error`].
    fn plan_joints(&mut self, tau: &[f64], pd: &JointPd) -> Result<()> {
        let w = &self.robot.world;
        let mb = &w.multibody_joints[self.robot.multibody];
        let gv = mb.generalized_velocity();
        let mode = self.settings.effort_limit;
        for (j, joint) in self.joints.iter().enumerate() {
            let link = mb
                .link(self.robot.links[joint.body])
                .ok_or_else(|| Error::Internal("link vanished".into()))?;
            let q0 = link.joint().coords()[joint.axis];
            let v0 = gv[joint.dof];
            let (kp, kd) = (gain(pd.kp, j), gain(pd.kd, j));
            let v_target = pd.v_target.map_or(0.0, |t| t[j]);
            let rest = match pd.q_target {
                None => q0,
                Some(t) if joint.unbounded => {
                    // the short way round
                    let d = t[j] - q0;
                    q0 + (d.sin()).atan2(d.cos())
                }
                Some(t) => t[j],
            };
            let estimate = tau[j] + kp * (rest - q0) + kd * (v_target - v0);
            let over = mode != EffortLimit::Ignore && estimate.abs() > joint.effort;
            if over && mode == EffortLimit::Error {
                return Err(invalid!(
                    "joint {:?}: torque {estimate:.6e} exceeds its effort limit {} at step {} \
                     (t = {:.4} s)",
                    self.model.bodies[joint.body].joint_name,
                    joint.effort,
                    self.steps + 1,
                    self.time
                ));
            }
            self.plan[j] = if over {
                JointStep {
                    q0,
                    v0,
                    rest: q0,
                    kp: 0.0,
                    kd: 0.0,
                    explicit: joint.effort.copysign(estimate),
                }
            } else {
                JointStep {
                    q0,
                    v0,
                    rest,
                    kp,
                    kd,
                    explicit: tau[j] + kd * v_target,
                }
            };
            self.clamped[j] = over;
        }
        for (count, &c) in self.clamp_counts.iter_mut().zip(&self.clamped) {
            *count += c as u64;
        }
        Ok(())
    }

    /// The torque that acted in the step just taken (see the module doc), into `self.applied`.
    fn measure_applied(&mut self) -> Result<()> {
        let w = &self.robot.world;
        let mb = &w.multibody_joints[self.robot.multibody];
        let gv = mb.generalized_velocity();
        let n = self.settings.iterations as f64;
        let h = self.settings.dt / n;
        for (j, (joint, plan)) in self.joints.iter().zip(&self.plan).enumerate() {
            let mut tau = plan.explicit;
            if plan.kp != 0.0 || plan.kd != 0.0 {
                let link = mb
                    .link(self.robot.links[joint.body])
                    .ok_or_else(|| Error::Internal("link vanished".into()))?;
                let (q1, v1) = (link.joint().coords()[joint.axis], gv[joint.dof]);
                // Mean over the substeps s = 1..n of kp (q* − q_{s−1} − h v_s) − kd v_s, with
                // q and v linear in s between the step's ends (exact for n = 1).
                let q_mean = plan.q0 + (n - 1.0) / (2.0 * n) * (q1 - plan.q0);
                let v_mean = plan.v0 + (n + 1.0) / (2.0 * n) * (v1 - plan.v0);
                tau += plan.kp * (plan.rest - q_mean - h * v_mean) - plan.kd * v_mean;
            }
            self.applied[j] = tau;
        }
        Ok(())
    }
}
