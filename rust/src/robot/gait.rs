//! The default walk of a robot that brings none — the stride, step width and swing height,
//! checked against its legs before anything is planned — and the check itself, which also
//! vets the hints of [`crate::control::diagnosis`].
//!
//! The starting values follow from the leg length ([`STRIDE_PER_LEG`],
//! [`SWING_HEIGHT_PER_LEG`]) and the posture's step width. A walk's settings are checked on
//! the key poses of a straight walk, each solved by the stance kinematics
//! ([`crate::control::stance`]) standing on either foot, the swinging foot where the plan's
//! swing puts it (a min-jerk advance over 2 strides, a 64 τ³(1 − τ)³ lift): at lift-off (a
//! stride behind, flat: the trailing ankle), at τ = 1/4 (0.79 strides behind, 0.42 of the
//! apex), at the apex beside the standing foot, at τ = 3/4 and at touchdown; the COM ahead of
//! or behind the standing foot as a walk at constant speed puts it, and out to its side by the
//! sway of the linear inverted pendulum, (w/2)(1 − sech(T/(2 T_c))) for steps of T and
//! T_c = √(z_c/g). The stride and the swing height are checked [`MARGIN`] larger than given.
//! For the defaults, a pose that fails is diagnosed and its hint followed — a shorter stride,
//! another step width, a lower swing — until every pose solves; a hint of another kind (the COM
//! height, the timing), or none, refuses the robot with that diagnosis, which names the setting
//! to give.

use crate::control::diagnosis::{diagnose, HintKey, Phase, SampleContext, Unreachable};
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
const MIN_SWING_PER_LEG: f64 = 0.04;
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
}

/// One key pose: the swinging foot's offset (along, height) from the standing one in strides
/// and swing heights, and the COM's offset along the walk in strides (`com` × `ahead`).
struct KeyPose {
    along: f64,
    lift: f64,
    com: f64,
}

/// The swing at τ = 1/4: the min-jerk advance (10τ³ − 15τ⁴ + 6τ⁵ of 2 strides, from one
/// behind) and the lift 64τ³(1 − τ)³.
const QUARTER_ALONG: f64 = 2.0 * (10.0 / 64.0 - 15.0 / 256.0 + 6.0 / 1024.0) - 1.0;
const QUARTER_LIFT: f64 = 27.0 / 64.0;

const KEY_POSES: [KeyPose; 5] = [
    KeyPose {
        along: -1.0,
        lift: 0.0,
        com: -1.0,
    },
    KeyPose {
        along: QUARTER_ALONG,
        lift: QUARTER_LIFT,
        com: -0.5,
    },
    KeyPose {
        along: 0.0,
        lift: 1.0,
        com: 0.0,
    },
    KeyPose {
        along: -QUARTER_ALONG,
        lift: QUARTER_LIFT,
        com: 0.5,
    },
    KeyPose {
        along: 1.0,
        lift: 0.0,
        com: 1.0,
    },
];

impl Robot {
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
        let step = s.single_support + s.double_support;
        let tc = (s.com_height / self.gravity()).sqrt();
        let sway = 0.5 * s.step_width * (1.0 - 1.0 / (step / (2.0 * tc)).cosh());
        let ahead = s.single_support / (2.0 * step); // COM at lift-off, in strides
        let (stride, swing) = (MARGIN * s.stride, MARGIN * s.swing_height);
        for key in &KEY_POSES {
            for standing in 0..2 {
                let side = if standing == 0 { 1.0 } else { -1.0 };
                let flat = |trans: V3| Se3 {
                    rot: M3::identity(),
                    trans,
                };
                let stand = flat(V3::new(0.0, side * 0.5 * s.step_width, 0.0));
                let moving = flat(V3::new(
                    key.along * stride,
                    -side * 0.5 * s.step_width,
                    key.lift * swing,
                ));
                let (left, right) = if standing == 0 {
                    (stand, moving)
                } else {
                    (moving, stand)
                };
                let pose = PlanPose {
                    left,
                    right,
                    com: V3::new(key.com * ahead * stride, side * sway, s.com_height),
                    base,
                };
                let mut q = posture_guess(self, pose.com, 0.0);
                let start = q.clone();
                if let Err(failure) =
                    solver.solve(&self.model, &pose, &mut q, TOLERANCE, ITERATIONS)
                {
                    let mut phases = [Phase::Stance; 2];
                    if key.lift > 0.0 {
                        phases[1 - standing] = Phase::Swing;
                    }
                    return Some(KeyPoseFailure {
                        pose,
                        start,
                        failure,
                        phases,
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
        let Ok(mut solver) = StanceSolver::new(&self.model, StanceTasks::of(self), &self.posture)
        else {
            return Ok(gait(&s)); // no stance kinematics to check with (a prismatic joint)
        };
        let min_width = 1.1 * self.soles[0].size[1];
        let mut hints = 0;
        loop {
            let Some(failed) = self.key_pose_failure(&mut solver, &s) else {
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
            };
            let why = diagnose(
                self,
                &failed.pose,
                &failed.start,
                failed.failure,
                context,
                TOLERANCE,
                ITERATIONS,
            );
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
