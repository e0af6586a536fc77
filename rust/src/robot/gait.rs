//! The default walk of a robot that brings none — the stride, step width and swing height,
//! checked against its legs before anything is planned — and the check itself, which also
//! vets the hints of [`crate::control::diagnosis`].
//!
//! The starting values follow from the leg length ([`STRIDE_PER_LEG`],
//! [`SWING_HEIGHT_PER_LEG`]) and the posture's step width. A walk's settings are checked on
//! the key poses of a straight walk, each solved by the stance kinematics
//! ([`crate::control::stance`]) standing on either foot, the swinging foot where the plan's
//! swing puts it (a min-jerk advance over 2 strides, a 64 τ³(1 − τ)³ lift) at τ = 0 (lift-off,
//! a stride behind, flat: the trailing ankle), 0.1, 0.25, 0.5 (the apex beside the standing
//! foot), 0.75, 0.9 (reaching forward just above the ground: the leading ankle) and 1
//! (touchdown); the COM behind, beside or ahead of the standing foot as the linear inverted
//! pendulum of a periodic walk puts it (`com_at`, T_c = √(z_c/g)). The stride and the swing
//! height are checked [`MARGIN`] larger than given; the defaults also inside the joint limits
//! by the controller's limit margin, clear of the band where its joint-limit task acts.
//! For the defaults, a pose that fails is diagnosed and its hint followed — a shorter stride,
//! another step width, a lower swing — until every pose solves; a hint of another kind (the COM
//! height, the timing), or none, refuses the robot with that diagnosis, which names the setting
//! to give.

use crate::control::diagnosis::{
    diagnose, HintKey, Phase, RefusedSample, SampleContext, Unreachable,
};
use crate::control::stance::{posture_guess, PlanPose, StanceFailure, StanceSolver, StanceTasks};
use crate::dynamics::kinematics::{frame_placement, placements};
use crate::dynamics::spatial::{Se3, M3, V3};
use crate::dynamics::Data;

use super::Robot;

/// Default stride (advance per step) per leg length.
pub const STRIDE_PER_LEG: f64 = 0.25;
/// Default swing apex per leg length.
pub const SWING_HEIGHT_PER_LEG: f64 = 0.08;
/// The stride and swing height are checked this much larger than given.
pub const MARGIN: f64 = 1.15;
/// The smallest stride proposed, per leg length.
const MIN_STRIDE_PER_LEG: f64 = 0.08;
/// The smallest swing height proposed, per leg length (below it the stride shrinks instead).
const MIN_SWING_PER_LEG: f64 = 0.02;
/// The stride's shrink when the hint's own setting is at its least.
const SHRINK: f64 = 0.85;
/// Hints followed at most before the derivation gives up.
const MAX_HINTS: usize = 12;
/// Newton tolerance and iterations of the key-pose solves.
const TOLERANCE: f64 = 1e-8;
const ITERATIONS: usize = 200;

/// A default walk: what a plan of this robot takes when its configuration leaves it unset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gait {
    /// Advance per step [m].
    pub stride: f64,
    /// Lateral distance between the sole centres [m].
    pub step_width: f64,
    /// Swing apex above the ground [m].
    pub swing_height: f64,
}

/// The settings of a straight walk the key poses are built from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaitSettings {
    /// Advance per step [m].
    pub stride: f64,
    /// Lateral distance between the sole centres [m].
    pub step_width: f64,
    /// Swing apex [m].
    pub swing_height: f64,
    /// COM height above the ground [m].
    pub com_height: f64,
    /// Swing time [s].
    pub single_support: f64,
    /// Both-feet time [s].
    pub double_support: f64,
}

/// A key pose that does not solve.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyPoseFailure {
    /// The pose.
    pub pose: PlanPose,
    /// The solve's start (nq).
    pub start: Vec<f64>,
    /// Why it stopped.
    pub failure: StanceFailure,
    /// The feet's phases in it.
    pub phases: [Phase; 2],
    /// Its swing phase τ.
    pub tau: f64,
}

/// The phases of the swing the key poses are taken at (τ from lift-off 0 to touchdown 1):
/// dense where the swinging leg is stretched behind or ahead, near the ground.
const KEY_PHASES: [f64; 13] = [
    0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5, 0.7, 0.8, 0.85, 0.9, 0.95, 1.0,
];

/// The key pose at swing phase `tau`: the swinging foot's offset from the standing one along
/// the walk in strides (a min-jerk advance 10τ³ − 15τ⁴ + 6τ⁵ over 2 strides from one behind)
/// and up in swing heights (64 τ³(1 − τ)³).
fn swing_at(tau: f64) -> (f64, f64) {
    let advance = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
    (2.0 * advance - 1.0, 64.0 * (tau * (1.0 - tau)).powi(3))
}

/// The COM's offset from the standing foot at swing phase `tau` of a periodic walk: along it
/// in strides and across it in half step widths (towards the walk's centre line), the linear
/// inverted pendulum over the foot whose double support carries the COM on at the speed it had
/// (h = T_ss/(2 T_c)):
///
/// ```text
/// along  x = −d sinh((1/2 − τ) T_ss/T_c) / sinh h,   d = 1 / (2 + T_ds / (T_c tanh h))
/// across y = B cosh((τ − 1/2) T_ss/T_c),            B = 2 / (T_ds sinh h / T_c + 2 cosh h)
/// ```
pub fn com_at(tau: f64, single: f64, double: f64, tc: f64) -> (f64, f64) {
    let h = single / (2.0 * tc);
    let d = 1.0 / (2.0 + double / (tc * h.tanh()));
    let b = 2.0 / (double * h.sinh() / tc + 2.0 * h.cosh());
    let phase = (tau - 0.5) * single / tc;
    (d * phase.sinh() / h.sinh(), b * phase.cosh())
}

impl Robot {
    /// This robot with its joints' position limits moved `margin` [rad or m] inwards (those
    /// whose range is wider than twice the margin), the posture clamped into them.
    pub fn inside_limits(&self, margin: f64) -> Robot {
        let mut robot = self.clone();
        for b in &mut robot.model.bodies {
            if b.kind.nq() == 1 && b.upper - b.lower > 2.0 * margin {
                b.lower += margin;
                b.upper -= margin;
                let x = &mut robot.posture[b.idx_q];
                *x = x.clamp(b.lower, b.upper);
            }
        }
        robot
    }

    /// The base frame's orientation at the nominal posture.
    fn nominal_base_rotation(&self) -> M3 {
        let mut data = Data::new(&self.model);
        placements(&self.model, &mut data, &self.posture);
        frame_placement(&self.model, &data, self.base).rot
    }

    /// The first key pose of the walk `settings` (stride and swing height taken [`MARGIN`]
    /// larger) that `solver` (of this robot) cannot solve, or `None` when every one solves.
    pub fn key_pose_failure(
        &self,
        solver: &mut StanceSolver,
        settings: &GaitSettings,
    ) -> Option<KeyPoseFailure> {
        let base = self.nominal_base_rotation();
        let s = settings;
        let tc = (s.com_height / self.gravity()).sqrt();
        let (stride, swing) = (MARGIN * s.stride, MARGIN * s.swing_height);
        for tau in KEY_PHASES {
            let (along, lift) = swing_at(tau);
            let (along_com, inward) = com_at(tau, s.single_support, s.double_support, tc);
            for standing in 0..2 {
                let side = if standing == 0 { 1.0 } else { -1.0 };
                let flat = |trans: V3| Se3 {
                    rot: M3::identity(),
                    trans,
                };
                let stand = flat(V3::new(0.0, side * 0.5 * s.step_width, 0.0));
                let moving = flat(V3::new(
                    along * stride,
                    -side * 0.5 * s.step_width,
                    lift * swing,
                ));
                let (left, right) = if standing == 0 {
                    (stand, moving)
                } else {
                    (moving, stand)
                };
                let pose = PlanPose {
                    left,
                    right,
                    com: V3::new(
                        along_com * stride,
                        side * 0.5 * s.step_width * (1.0 - inward),
                        s.com_height,
                    ),
                    base,
                };
                let mut q = posture_guess(self, pose.com, 0.0);
                let start = q.clone();
                if let Err(failure) =
                    solver.solve(&self.model, &pose, &mut q, TOLERANCE, ITERATIONS)
                {
                    let mut phases = [Phase::Stance; 2];
                    if lift > 0.0 {
                        phases[1 - standing] = Phase::Swing;
                    }
                    return Some(KeyPoseFailure {
                        pose,
                        start,
                        failure,
                        phases,
                        tau,
                    });
                }
            }
        }
        None
    }

    /// The default walk for steps of `single_support` + `double_support` [s] (see the module
    /// doc); refused (the diagnosis of the pose that fails) when the stride, step width and
    /// swing height alone cannot make every key pose reachable.
    pub fn default_gait(
        &self,
        single_support: f64,
        double_support: f64,
    ) -> Result<Gait, Box<Unreachable>> {
        // Checked inside the limits by the controller's joint-limit margin: a default walk
        // keeps every joint clear of the band where the limit task acts.
        let margin = crate::control::ControllerSettings::default().limit_margin;
        let inside = self.inside_limits(margin);
        let this = &inside;
        let leg = self.leg_length;
        let mut s = GaitSettings {
            stride: STRIDE_PER_LEG * leg,
            step_width: self.step_width,
            swing_height: SWING_HEIGHT_PER_LEG * leg,
            com_height: self.com_height,
            single_support,
            double_support,
        };
        let gait = |s: &GaitSettings| Gait {
            stride: floor(s.stride, 0.01),
            step_width: (s.step_width * 1e3).round() / 1e3,
            swing_height: floor(s.swing_height, 0.005),
        };
        let Ok(mut solver) = StanceSolver::new(&this.model, StanceTasks::of(this), &this.posture)
        else {
            return Ok(gait(&s)); // no stance kinematics to check with (a prismatic joint)
        };
        let min_width = 1.1 * self.soles[0].size[1];
        let mut hints = 0;
        loop {
            let Some(failed) = this.key_pose_failure(&mut solver, &s) else {
                return Ok(gait(&s));
            };
            let context = SampleContext {
                time: 0.0,
                sample: 0,
                step: 1,
                phases: failed.phases,
                stride: s.stride,
                step_width: s.step_width,
                swing_height: Some(s.swing_height),
                com_height: s.com_height,
                single_support,
                double_support,
                key_pose: Some(failed.tau),
            };
            let refused = RefusedSample {
                pose: failed.pose,
                start: failed.start,
                failure: failed.failure,
                context,
            };
            let gait_keys = [HintKey::Stride, HintKey::StepWidth, HintKey::SwingHeight];
            let why = diagnose(this, refused, TOLERANCE, ITERATIONS, Some(&gait_keys));
            if hints == MAX_HINTS {
                return Err(Box::new(why));
            }
            hints += 1;
            let before = s;
            match &why.hint {
                Some(h) if h.key == HintKey::Stride => {
                    s.stride = h.value.max(MIN_STRIDE_PER_LEG * leg)
                }
                Some(h) if h.key == HintKey::StepWidth => s.step_width = h.value.max(min_width),
                Some(h) if h.key == HintKey::SwingHeight => {
                    s.swing_height = h.value.max(MIN_SWING_PER_LEG * leg)
                }
                _ => return Err(Box::new(why)),
            }
            if s == before {
                // The hint's setting is at its least: shorten the stride instead.
                if s.stride * SHRINK < MIN_STRIDE_PER_LEG * leg {
                    return Err(Box::new(why));
                }
                s.stride *= SHRINK;
            }
        }
    }
}

fn floor(value: f64, step: f64) -> f64 {
    ((value / step).floor() * step * 1e6).round() / 1e6
}
