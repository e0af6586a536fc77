//! Contact wrenches from the solver's impulses, and the measured ZMP.
//!
//! Each contact point between the ground and the robot carries the normal impulse and the
//! friction impulse the solver applied over the step; force = impulse / dt. rapier stores the
//! friction impulse in a per-step tangent basis (t₁, t₂ = d × t₁, d the force direction on the
//! first collider) that it does not keep, but it keeps the last substep's impulse both in that
//! basis and in world coordinates, from which t₁ is recovered exactly. The centre of pressure
//! of a set of points is Σ pᵢ λᵢ / Σ λᵢ over their normal impulses λᵢ > 0 (points on the robot
//! side); on flat ground the ZMP is the CoP of every robot–ground contact.

use rapier3d_f64::math::Vector;
use rapier3d_f64::prelude::*;

use super::convert::to_na;
use super::world::RobotWorld;
use crate::dynamics::spatial::V3;

/// The contact of one foot (or of all contacts together).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactWrench {
    /// Ground reaction force on the robot, world frame [N].
    pub force: V3,
    /// Moment of the reaction about `cop`, world frame [N·m] (only its z part is non-zero on
    /// flat ground).
    pub moment: V3,
    /// Centre of pressure, world frame [m] (zero when not in contact).
    pub cop: V3,
    /// Contact points with positive normal impulse.
    pub points: usize,
}

impl ContactWrench {
    /// True when some point pushes.
    pub fn in_contact(&self) -> bool {
        self.points > 0
    }
}

/// Every contact quantity after one step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ContactReport {
    /// Per foot, in the order of the settings' `feet`.
    pub feet: Vec<ContactWrench>,
    /// All robot–ground contacts together; its `cop` is the measured ZMP.
    pub total: ContactWrench,
}

/// Running sums of one set of contact points.
#[derive(Clone, Copy, Default)]
struct Accumulator {
    force: V3,
    /// Σ pᵢ × fᵢ (moment about the world origin).
    moment: V3,
    weighted_points: V3,
    lambda: f64,
    points: usize,
}

impl Accumulator {
    fn add(&mut self, point: V3, force: V3, lambda: f64) {
        self.force += force;
        self.moment += point.cross(&force);
        self.weighted_points += point * lambda;
        self.lambda += lambda;
        self.points += 1;
    }

    fn finish(&self) -> ContactWrench {
        if self.lambda <= 0.0 {
            return ContactWrench {
                force: self.force,
                ..Default::default()
            };
        }
        let cop = self.weighted_points / self.lambda;
        // Σ (pᵢ − c) × fᵢ = Σ pᵢ × fᵢ − c × Σ fᵢ
        ContactWrench {
            force: self.force,
            moment: self.moment - cop.cross(&self.force),
            cop,
            points: self.points,
        }
    }
}

/// Friction impulse on the first collider, world frame, of one contact point.
fn friction_world(d: Vector, data: &ContactData) -> Vector {
    let wi = data.warmstart_tangent_impulse;
    let (wx, wy) = (wi.x, wi.y);
    let norm2 = wx * wx + wy * wy;
    if norm2 <= 1e-300 {
        return Vector::ZERO;
    }
    let w = data.warmstart_tangent_world;
    let t1 = (w * wx - d.cross(w) * wy) / norm2;
    let t1 = (t1 - d * t1.dot(d)).normalize_or_zero();
    let t2 = d.cross(t1);
    let ti = data.tangent_impulse;
    t1 * ti.x + t2 * ti.y
}

/// Measures the contacts of the last step into `report` (its `feet` resized to the robot's feet,
/// no allocation once sized). A collider's foot is its `user_data` − 1 (0: no foot).
pub fn measure(robot: &RobotWorld, report: &mut ContactReport) {
    let w = &robot.world;
    let dt = w.integration_parameters.dt;
    const MAX_FEET: usize = 16;
    let n_feet = robot.feet.len();
    let mut small = [Accumulator::default(); MAX_FEET];
    let mut large = Vec::new();
    let feet: &mut [Accumulator] = if n_feet <= MAX_FEET {
        &mut small[..n_feet]
    } else {
        large.resize(n_feet, Accumulator::default());
        &mut large
    };
    let mut total = Accumulator::default();
    if let Some(ground) = robot.ground {
        for pair in w.narrow_phase.contact_pairs_with(ground) {
            let robot_is_1 = pair.collider1 != ground;
            let robot_collider = if robot_is_1 {
                pair.collider1
            } else {
                pair.collider2
            };
            let Some(collider) = w.colliders.get(robot_collider) else {
                continue;
            };
            let pose = *collider.position();
            let foot = (collider.user_data as usize).checked_sub(1);
            for m in pair.solver_manifolds() {
                let d = -m.data.normal; // force direction on collider 1
                for p in &m.points {
                    let lambda = p.data.impulse;
                    if lambda <= 0.0 {
                        continue;
                    }
                    let on_first = d * lambda + friction_world(d, &p.data);
                    let on_robot = if robot_is_1 { on_first } else { -on_first };
                    let local = if robot_is_1 { p.local_p1 } else { p.local_p2 };
                    let point = to_na(pose * local);
                    let force = to_na(on_robot) / dt;
                    total.add(point, force, lambda);
                    if let Some(acc) = foot.and_then(|k| feet.get_mut(k)) {
                        acc.add(point, force, lambda);
                    }
                }
            }
        }
    }
    report.feet.clear();
    report.feet.extend(feet.iter().map(Accumulator::finish));
    report.total = total.finish();
}
