//! When the walk counts as a fall: the COM too low, the base tilted too far, or the measured
//! ZMP off the planned support polygon (or no contact) for too long. A diverged simulation is
//! a fall too (the loop records it where the simulator reports it).

use crate::dynamics::spatial::M3;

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
