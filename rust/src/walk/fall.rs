//! When a walk counts as a fall: the COM too low, the base tilted too far, or — for a walk that
//! follows its plan — the measured ZMP off the planned support polygon (or no contact) for too
//! long; for a walk that adapts its steps, whose support is not the planned one, a link other
//! than the feet on the ground ([`Clearance`]). A diverged simulation is a fall too (the loop
//! records it where the simulator reports it).

use crate::dynamics::geometry::Shape;
use crate::dynamics::spatial::{Se3, M3};
use crate::dynamics::{Data, Model};
use crate::robot::Robot;

/// The lowest point of `shape` placed at `x` (world) [m]: its height above z = 0 when positive.
pub fn lowest_point(shape: &Shape, x: &Se3) -> f64 {
    let c = x.trans.z;
    let r = &x.rot;
    match shape {
        Shape::Box { size } => c - (0..3).map(|i| 0.5 * size[i] * r[(2, i)].abs()).sum::<f64>(),
        Shape::Sphere { radius } => c - radius,
        Shape::Cylinder { radius, length } => {
            let az = r[(2, 2)];
            c - 0.5 * length * az.abs() - radius * (1.0 - az * az).max(0.0).sqrt()
        }
        Shape::Capsule { radius, length } => c - 0.5 * length * r[(2, 2)].abs() - radius,
        Shape::ConvexHull { vertices } => vertices
            .iter()
            .map(|v| c + r[(2, 0)] * v[0] + r[(2, 1)] * v[1] + r[(2, 2)] * v[2])
            .fold(f64::INFINITY, f64::min),
    }
}

/// Control steps between two checks of the links' clearance.
pub const CLEARANCE_PERIOD: usize = 10;

/// The collision shapes of a robot's links other than its feet, watched for touching the
/// ground (their lowest point below z = 0).
#[derive(Debug, Clone, PartialEq)]
pub struct Clearance {
    shapes: Vec<(usize, Se3, Shape, String)>,
}

impl Clearance {
    /// The shapes of every link of `robot` but the feet (the bodies carrying the soles and the
    /// bodies below them).
    pub fn of(robot: &Robot) -> Self {
        let model = &robot.model;
        let foot = |b: usize| robot.soles.iter().any(|s| model.supports(s.body, b));
        let shapes = model
            .collisions
            .iter()
            .filter_map(|c| {
                let body = c.body?;
                (!foot(body)).then(|| (body, c.placement, c.shape.clone(), c.link.clone()))
            })
            .collect();
        Self { shapes }
    }

    /// Shapes watched.
    pub fn len(&self) -> usize {
        self.shapes.len()
    }

    /// True when none is watched.
    pub fn is_empty(&self) -> bool {
        self.shapes.is_empty()
    }

    /// The first link whose lowest point is below the ground, and that point's height [m],
    /// at the placements of `data` (of `model`).
    pub fn touching(&self, _model: &Model, data: &Data) -> Option<(&str, f64)> {
        self.shapes
            .iter()
            .find_map(|(body, placement, shape, link)| {
                let z = lowest_point(shape, &data.o_m_i[*body].compose(placement));
                (z < 0.0).then_some((link.as_str(), z))
            })
    }
}

/// The angle [rad] between the z axes of the base orientation `rot` and of its nominal
/// orientation `nominal` (both world): how far the base leans, whatever its heading.
pub fn tilt(rot: &M3, nominal: &M3) -> f64 {
    let relative = rot * nominal.transpose();
    relative[(2, 2)].clamp(-1.0, 1.0).acos()
}

/// Watches the fall criteria over a walk.
#[derive(Debug, Clone, PartialEq)]
pub struct FallDetector {
    min_height: f64,
    max_tilt: f64,
    support_limit: Option<f64>,
    dt: f64,
    outside_since: Option<(usize, f64)>,
}

impl FallDetector {
    /// Falls below `min_height` [m] of COM above the ground, beyond `max_tilt` [rad], or with
    /// the ZMP outside the support for longer than `support_limit` [s] (steps of `dt` [s]).
    pub fn new(min_height: f64, max_tilt: f64, support_limit: Option<f64>, dt: f64) -> Self {
        Self {
            min_height,
            max_tilt,
            support_limit,
            dt,
            outside_since: None,
        }
    }

    /// Checks step `n` at time `t` [s]: COM height above the ground [m], base tilt [rad] and
    /// the measured ZMP's distance to the support edge [m] (NaN: no contact). Returns the fall
    /// time and the reason when the robot fell.
    pub fn check(
        &mut self,
        n: usize,
        t: f64,
        com_height: f64,
        tilt: f64,
        support_distance: f64,
    ) -> Option<(f64, String)> {
        if com_height < self.min_height || tilt > self.max_tilt {
            return Some((
                t,
                format!(
                    "fell at t = {t:.3} s (COM height {com_height:.3} m, base tilt {:.1}°)",
                    tilt.to_degrees()
                ),
            ));
        }
        let limit = self.support_limit?;
        if support_distance > 0.0 {
            self.outside_since = None;
            return None;
        }
        let (first, since) = *self.outside_since.get_or_insert((n, t));
        if (n + 1 - first) as f64 * self.dt > limit {
            return Some((
                since + limit,
                format!(
                    "the measured ZMP left the support polygon (or contact was lost) at \
                     t = {since:.3} s for more than {limit} s"
                ),
            ));
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::kinematics::yaw_rotation;

    #[test]
    fn a_heading_is_no_tilt() {
        assert!(tilt(&yaw_rotation(1.2), &M3::identity()) < 1e-12);
        let leaning = nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::x_axis(), 0.3);
        assert!((tilt(leaning.matrix(), &M3::identity()) - 0.3).abs() < 1e-12);
    }

    #[test]
    fn lowest_points_of_rotated_shapes() {
        use crate::dynamics::spatial::V3;
        let at = |z: f64, rot: M3| Se3 {
            rot,
            trans: V3::new(0.3, -0.2, z),
        };
        let tipped =
            *nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::x_axis(), 0.5).matrix();
        let b = Shape::Box {
            size: [0.2, 0.1, 0.04],
        };
        let expected = 1.0 - 0.05 * 0.5_f64.sin() - 0.02 * 0.5_f64.cos();
        assert!((lowest_point(&b, &at(1.0, tipped)) - expected).abs() < 1e-12);
        let corners: Vec<[f64; 3]> = (0..8)
            .map(|i| {
                let s = |k: usize| if i >> k & 1 == 1 { 1.0 } else { -1.0 };
                [0.1 * s(0), 0.05 * s(1), 0.02 * s(2)]
            })
            .collect();
        let hull = Shape::ConvexHull {
            vertices: corners.into(),
        };
        assert!((lowest_point(&hull, &at(1.0, tipped)) - expected).abs() < 1e-12);
        let cyl = Shape::Cylinder {
            radius: 0.05,
            length: 0.4,
        };
        // lying on its side: the radius below the axis
        let lying = *nalgebra::Rotation3::from_axis_angle(
            &nalgebra::Vector3::y_axis(),
            std::f64::consts::FRAC_PI_2,
        )
        .matrix();
        assert!((lowest_point(&cyl, &at(1.0, lying)) - 0.95).abs() < 1e-9);
        assert!((lowest_point(&cyl, &at(1.0, M3::identity())) - 0.8).abs() < 1e-12);
        assert_eq!(
            lowest_point(&Shape::Sphere { radius: 0.1 }, &at(1.0, tipped)),
            0.9
        );
    }

    #[test]
    fn a_fallen_robot_has_a_link_on_the_ground() {
        use crate::dynamics::kinematics::placements;
        use crate::robot::testing::{bent_knee_pose, biped12};
        let robot = biped12();
        let model = &robot.model;
        let clearance = Clearance::of(&robot);
        assert!(!clearance.is_empty());
        let mut data = Data::new(model);
        let mut q = bent_knee_pose(model);
        placements(model, &mut data, &q);
        assert_eq!(clearance.touching(model, &data), None, "standing");
        q[2] = 0.05; // the pelvis on the ground
        placements(model, &mut data, &q);
        let (link, z) = clearance.touching(model, &data).expect("lying");
        assert!(z < 0.0 && !link.contains("foot"), "{link} {z}");
    }

    #[test]
    fn the_support_criterion_waits_for_its_limit() {
        let mut d = FallDetector::new(0.1, 0.7, Some(0.003), 1e-3);
        assert!(d.check(0, 0.0, 0.3, 0.0, -0.01).is_none());
        assert!(d.check(1, 0.001, 0.3, 0.0, f64::NAN).is_none());
        assert!(d.check(2, 0.002, 0.3, 0.0, -0.01).is_none());
        let (at, why) = d.check(3, 0.003, 0.3, 0.0, -0.01).unwrap();
        assert!((at - 0.003).abs() < 1e-12 && why.contains("support polygon"));
        let mut d = FallDetector::new(0.1, 0.7, None, 1e-3);
        assert!(d.check(0, 0.0, 0.3, 0.0, -1.0).is_none());
        assert!(d
            .check(1, 0.001, 0.05, 0.0, 1.0)
            .unwrap()
            .1
            .contains("COM height"));
    }
}
