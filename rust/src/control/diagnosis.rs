//! Why a plan sample is out of the robot's reach, and what to change — one wording for the
//! walk's reach check ([`crate::walk::reach`]) and the momentum prediction
//! ([`super::prediction`]).
//!
//! A refused sample is named by its time, the step and each foot's phase (standing,
//! swinging); the cause is the joint limit that binds the stance solve ([`StanceFailure`]:
//! the joint, lower or upper, the value), with the joint's role in its leg
//! ([`crate::robot::JointRole`]), or none (the soles and the COM are beyond the legs' length).
//! The hint names one configuration key and a value to try, chosen for the binding constraint
//! (ankle pitch → stride or swing height, then COM height; hip roll → step width, then the
//! timing; ankle roll → step width; knee → COM height; leg length → COM height or stride,
//! whichever changes less) and found by re-solving this very sample with the plan's geometry
//! changed as that key would change it — the other foot's offset from the standing foot (and
//! the COM's) scaled along the heading (stride) or across it (step width), the swinging foot's
//! height scaled (swing height), the COM raised or lowered (COM height), the COM's sway from
//! the feet's midline scaled as the linear inverted pendulum's sway scales with the step time
//! (single support) — and by the key poses of a straight walk with that value
//! ([`crate::robot::gait`]), so that the value holds for the rest of the walk too. Of the keys
//! that fit, the smallest change that passes both wins (one that reaches the samples alone
//! when none does), pushed half as far again (by at most a tenth of the value) when that passes
//! too. The samples are every one the plan's check refused (up to [`MAX_REFUSED`] of them,
//! spread over the plan), so the value holds for all of them.

use crate::dynamics::kinematics::yaw_rotation;
use crate::dynamics::spatial::{Se3, M3, V3};
use crate::robot::gait::GaitSettings;
use crate::robot::{JointRole, Leg, Robot};

use super::stance::{LimitSide, PlanPose, StanceFailure, StanceSolver, StanceTasks};

/// A foot's phase at a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// On the ground.
    Stance,
    /// In the air.
    Swing,
}

/// Where in the plan a sample is, and the plan's geometry there.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleContext {
    /// The sample's time [s].
    pub time: f64,
    /// Its index.
    pub sample: usize,
    /// Steps begun up to it (0: standing before the first).
    pub step: usize,
    /// Left and right foot phases.
    pub phases: [Phase; 2],
    /// Distance between the soles along the heading at the current step's touchdown (now,
    /// in double support) [m].
    pub stride: f64,
    /// Their distance across the heading then [m].
    pub step_width: f64,
    /// Apex of the current (or the last) swing above the standing sole [m], if any.
    pub swing_height: Option<f64>,
    /// The COM height above the ground the plan holds [m].
    pub com_height: f64,
    /// Swing time of the current (or last) step [s].
    pub single_support: f64,
    /// Both-feet time between steps [s] (the shortest seen).
    pub double_support: f64,
    /// The swing phase τ of a key pose of a straight walk ([`crate::robot::gait`]), when the
    /// sample is one rather than a plan's.
    pub key_pose: Option<f64>,
}

/// The paper's timing, for a plan whose own cannot be read off (no complete step).
const DEFAULT_TIMING: (f64, f64) = (0.85, 0.15);

fn heading_of(rot: &M3) -> f64 {
    rot[(1, 0)].atan2(rot[(0, 0)])
}

/// The mean heading of two soles [rad].
fn mean_heading(a: &M3, b: &M3) -> f64 {
    let (ha, hb) = (heading_of(a), heading_of(b));
    let d = (hb - ha + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
        - std::f64::consts::PI;
    ha + 0.5 * d
}

impl SampleContext {
    /// The context of sample `k` of a plan of `len` samples at period `dt` [s]:
    /// `sole(j, i)` is sole `i`'s placement (0 left, 1 right) at sample `j`, `standing(j, i)`
    /// whether it stands.
    pub fn of(
        k: usize,
        len: usize,
        dt: f64,
        sole: &dyn Fn(usize, usize) -> Se3,
        standing: &dyn Fn(usize, usize) -> bool,
        com_height: f64,
    ) -> Self {
        let phase = |j: usize, i: usize| {
            if standing(j, i) {
                Phase::Stance
            } else {
                Phase::Swing
            }
        };
        let phases = [phase(k, 0), phase(k, 1)];
        let step = (1..=k.min(len.saturating_sub(1)))
            .map(|j| {
                (0..2)
                    .filter(|&i| standing(j - 1, i) && !standing(j, i))
                    .count()
            })
            .sum();
        // The swing in progress, else the last one before k.
        let swinging = (0..2).find(|&i| phases[i] == Phase::Swing);
        let (touchdown, swing) = match swinging {
            Some(i) => {
                let td = (k..len).find(|&j| standing(j, i)).unwrap_or(len - 1);
                (td, Some((i, k)))
            }
            None => {
                let last = (0..k)
                    .rev()
                    .find_map(|j| (0..2).find(|&i| !standing(j, i)).map(|i| (i, j)));
                (k, last)
            }
        };
        let [l, r] = [sole(touchdown, 0), sole(touchdown, 1)];
        let along = yaw_rotation(mean_heading(&l.rot, &r.rot)).transpose() * (l.trans - r.trans);
        let interval = swing.map(|(i, at)| {
            let lift = (0..=at).rev().find(|&j| standing(j, i)).unwrap_or(0);
            let land = (at..len).find(|&j| standing(j, i)).unwrap_or(len - 1);
            (i, lift, land)
        });
        let swing_height = interval.map(|(i, lift, land)| {
            (lift..=land)
                .map(|j| sole(j, i).trans.z - sole(j, 1 - i).trans.z)
                .fold(0.0, f64::max)
        });
        // Timing: the swing's length, and the shortest both-feet stretch between two swings.
        let both = |j: usize| standing(j, 0) && standing(j, 1);
        let single_support = interval
            .filter(|(_, lift, land)| land > lift)
            .map_or(DEFAULT_TIMING.0, |(_, lift, land)| {
                (land - lift) as f64 * dt
            });
        let mut double_support = f64::INFINITY;
        let (mut run, mut after_swing) = (0usize, false);
        for j in 0..len {
            if both(j) {
                run += 1;
            } else {
                if after_swing && run > 0 {
                    double_support = double_support.min(run as f64 * dt);
                }
                after_swing = true;
                run = 0;
            }
        }
        if !double_support.is_finite() {
            double_support = DEFAULT_TIMING.1;
        }
        Self {
            time: k as f64 * dt,
            sample: k,
            step,
            phases,
            stride: along.x.abs(),
            step_width: along.y.abs(),
            swing_height,
            com_height,
            single_support,
            double_support,
            key_pose: None,
        }
    }

    /// "step 3: left foot standing, right foot swinging" for messages.
    pub fn describe(&self) -> String {
        let foot = |i: usize| {
            let side = ["left", "right"][i];
            match self.phases[i] {
                Phase::Stance => format!("{side} foot standing"),
                Phase::Swing => format!("{side} foot swinging"),
            }
        };
        let feet = if self.phases == [Phase::Stance; 2] {
            "both feet standing".to_string()
        } else {
            format!("{}, {}", foot(0), foot(1))
        };
        match self.step {
            0 if self.phases == [Phase::Stance; 2] => format!("before the first step, {feet}"),
            n => format!("step {n}, {feet}"),
        }
    }
}

/// A plan setting a hint can change.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HintKey {
    /// `[plan] stride`.
    Stride,
    /// `[plan] step_width`.
    StepWidth,
    /// `[plan] swing_height`.
    SwingHeight,
    /// `[generator] com_height`.
    ComHeight,
    /// `[plan] single_support`.
    SingleSupport,
}

impl HintKey {
    /// The configuration table.
    pub fn table(self) -> &'static str {
        match self {
            Self::ComHeight => "generator",
            _ => "plan",
        }
    }

    /// The key in its table.
    pub fn key(self) -> &'static str {
        match self {
            Self::Stride => "stride",
            Self::StepWidth => "step_width",
            Self::SwingHeight => "swing_height",
            Self::ComHeight => "com_height",
            Self::SingleSupport => "single_support",
        }
    }

    /// The value's unit.
    pub fn unit(self) -> &'static str {
        match self {
            Self::SingleSupport => "s",
            _ => "m",
        }
    }
}

/// A setting to try.
#[derive(Debug, Clone, PartialEq)]
pub struct Hint {
    /// Which setting.
    pub key: HintKey,
    /// The value to try [m or s].
    pub value: f64,
    /// Its value at the refused sample [m or s].
    pub now: f64,
    /// A second remedy in words (e.g. a faster gait for a hip roll).
    pub also: Option<&'static str>,
}

/// A refused sample: where, why, and what to try.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}", self.describe())]
pub struct Unreachable {
    /// Where in the plan.
    pub context: SampleContext,
    /// The stance solver's account.
    pub failure: StanceFailure,
    /// The binding joint's leg (0 left, 1 right) and role, when it is a leg joint.
    pub leg: Option<(usize, JointRole)>,
    /// What to try, when a change of one setting reaches the sample.
    pub hint: Option<Hint>,
    /// How many samples were refused (of those checked, at most [`MAX_REFUSED`] kept), and the
    /// times of the first and last kept [s].
    pub refused: (usize, f64, f64),
}

impl Unreachable {
    /// The message (the one wording of the reach check and the prediction).
    pub fn describe(&self) -> String {
        let c = &self.context;
        let f = &self.failure;
        let cause = match (&f.binding, self.leg) {
            (Some(b), Some((leg, role))) => {
                let side = ["left", "right"][leg];
                let phase = match c.phases[leg] {
                    Phase::Stance => "standing",
                    Phase::Swing => "swinging",
                };
                format!(
                    "the {side} {} joint {:?} ({phase} leg) is at its {} limit {:.3}",
                    role.label(),
                    b.joint,
                    b.side.label(),
                    b.limit
                )
            }
            (Some(b), None) => format!(
                "joint {:?} is at its {} limit {:.3}",
                b.joint,
                b.side.label(),
                b.limit
            ),
            (None, _) => "no joint limit binds: the soles and the COM are beyond the legs' \
                          length"
                .to_string(),
        };
        let place = match c.key_pose {
            None => format!(
                "the plan is not reachable at t = {:.3} s (sample {}, {})",
                c.time,
                c.sample,
                c.describe()
            ),
            Some(tau) => format!(
                "the default walk (stride {:.3} m, step width {:.3} m, swing height {:.3} m) is \
                 not reachable at swing phase {tau:.2} of its steps ({})",
                c.stride,
                c.step_width,
                c.swing_height.unwrap_or(0.0),
                c.describe()
            ),
        };
        let mut out = format!(
            "{place}: {cause}; the stance tasks (soles where the plan puts them, the COM at \
             {:.3} m, the base upright) leave a residual of {:.1e} {} on {}",
            c.com_height,
            f.residual,
            f.task.unit(),
            f.task.label()
        );
        let (n, _, last) = self.refused;
        if n > 1 {
            out += &format!(" (and {} more samples up to t = {last:.3} s)", n - 1);
        }
        match &self.hint {
            Some(h) => {
                out += &format!(
                    "; try [{}] {} = {:.3} (now {:.3} {})",
                    h.key.table(),
                    h.key.key(),
                    h.value,
                    h.now,
                    h.key.unit()
                );
                if let Some(also) = h.also {
                    out += &format!(", or {also}");
                }
            }
            None => {
                out += "; no change of the stride, step width, swing height, COM height or \
                            step time alone reaches this sample: widen the joint limits or give \
                            another posture"
            }
        }
        out
    }
}

/// How a hint's key changes the refused pose.
struct Geometry {
    /// The point scalings are about: the standing sole, or the soles' midpoint.
    anchor: V3,
    /// The soles' midpoint.
    middle: V3,
    /// The heading's rotation.
    heading: M3,
    /// The ground height (the standing soles').
    ground: f64,
    /// The swinging foot, if one is.
    swing: Option<usize>,
    /// The LIPM time constant √(z_c/g) [s].
    tc: f64,
}

/// The COM's sway at mid-stance, as a fraction of the half step width, of the linear inverted
/// pendulum walking with `single` + `double` support [s] and time constant `tc` [s]
/// ([`crate::robot::gait::com_at`]).
fn sway(single: f64, double: f64, tc: f64) -> f64 {
    1.0 - crate::robot::gait::com_at(0.5, single, double, tc).1
}

impl Geometry {
    fn of(pose: &PlanPose, context: &SampleContext, gravity: f64) -> Self {
        let feet = [pose.left.trans, pose.right.trans];
        let standing: Vec<usize> = (0..2)
            .filter(|&i| context.phases[i] == Phase::Stance)
            .collect();
        let middle = 0.5 * (feet[0] + feet[1]);
        let (anchor, ground) = match standing.as_slice() {
            [i] => (feet[*i], feet[*i].z),
            _ => (middle, middle.z),
        };
        Self {
            anchor,
            middle,
            heading: yaw_rotation(mean_heading(&pose.left.rot, &pose.right.rot)),
            ground,
            swing: (0..2).find(|&i| context.phases[i] == Phase::Swing),
            tc: (context.com_height.max(1e-3) / gravity).sqrt(),
        }
    }

    /// `p` with its horizontal offset from `about` scaled by `sx` along the heading and `sy`
    /// across.
    fn scaled(&self, p: V3, about: V3, sx: f64, sy: f64) -> V3 {
        let mut local = self.heading.transpose() * (p - about);
        local.x *= sx;
        local.y *= sy;
        let mut out = about + self.heading * local;
        out.z = p.z;
        out
    }

    /// The pose with `key` at `factor` times its value now (`context`'s).
    fn changed(
        &self,
        pose: &PlanPose,
        key: HintKey,
        factor: f64,
        context: &SampleContext,
    ) -> PlanPose {
        let mut p = *pose;
        match key {
            HintKey::Stride | HintKey::StepWidth => {
                let (sx, sy) = if key == HintKey::Stride {
                    (factor, 1.0)
                } else {
                    (1.0, factor)
                };
                p.left.trans = self.scaled(pose.left.trans, self.anchor, sx, sy);
                p.right.trans = self.scaled(pose.right.trans, self.anchor, sx, sy);
                p.com = self.scaled(pose.com, self.anchor, sx, sy);
            }
            HintKey::SwingHeight => {
                if let Some(i) = self.swing {
                    let foot = if i == 0 { &mut p.left } else { &mut p.right };
                    foot.trans.z = self.ground + factor * (foot.trans.z - self.ground);
                }
            }
            HintKey::ComHeight => p.com.z += (factor - 1.0) * context.com_height,
            HintKey::SingleSupport => {
                let (ss, ds) = (context.single_support, context.double_support);
                let ratio = sway(factor * ss, ds, self.tc) / sway(ss, ds, self.tc);
                p.com = self.scaled(pose.com, self.middle, 1.0, ratio);
            }
        }
        p
    }
}

/// The walk's settings at a sample, with `key` at `value`.
fn settings(context: &SampleContext, key: Option<(HintKey, f64)>) -> GaitSettings {
    let mut s = GaitSettings {
        stride: context.stride,
        step_width: context.step_width,
        swing_height: context.swing_height.unwrap_or(0.0),
        com_height: context.com_height,
        single_support: context.single_support,
        double_support: context.double_support,
    };
    match key {
        Some((HintKey::Stride, v)) => s.stride = v,
        Some((HintKey::StepWidth, v)) => s.step_width = v,
        Some((HintKey::SwingHeight, v)) => s.swing_height = v,
        Some((HintKey::ComHeight, v)) => s.com_height = v,
        Some((HintKey::SingleSupport, v)) => s.single_support = v,
        None => {}
    }
    s
}

/// The keys that fit a binding constraint (the first wins a tie), and a remedy in words.
fn remedies(
    robot: &Robot,
    failure: &StanceFailure,
    leg: Option<(usize, JointRole)>,
    context: &SampleContext,
) -> (Vec<HintKey>, Option<&'static str>) {
    use HintKey::*;
    let swinging = leg.is_some_and(|(i, _)| context.phases[i] == Phase::Swing);
    match leg.map(|(_, role)| role) {
        Some(JointRole::AnklePitch) if swinging => (vec![SwingHeight, Stride, ComHeight], None),
        Some(JointRole::AnklePitch) => (vec![Stride, SwingHeight, ComHeight], None),
        Some(JointRole::HipRoll) => (
            vec![StepWidth, SingleSupport, Stride],
            Some("a faster gait ([plan] single_support shorter: less sway of the COM)"),
        ),
        Some(JointRole::AnkleRoll) => (vec![StepWidth, SingleSupport, ComHeight], None),
        Some(JointRole::HipYaw) => (vec![StepWidth, Stride], Some("less turn per step")),
        Some(JointRole::HipPitch) => (vec![Stride, ComHeight], None),
        Some(JointRole::Knee) => {
            let b = failure.binding.as_ref().map(|b| (b.body, b.side));
            let straight = b.is_some_and(|(body, side)| {
                Leg::knee_straightens_up(&robot.model, body) == (side == LimitSide::Upper)
            });
            if straight {
                (vec![ComHeight, Stride], None)
            } else {
                (vec![ComHeight, SwingHeight], None)
            }
        }
        Some(JointRole::Other) | None => (vec![ComHeight, Stride, StepWidth], None),
    }
}

/// The factors a search tries for `key`, nearest first.
fn factors(key: HintKey) -> &'static [f64] {
    match key {
        HintKey::Stride => &[0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3],
        HintKey::StepWidth => &[1.1, 0.9, 1.2, 0.8, 1.35, 0.7, 1.5, 0.6, 1.75],
        HintKey::SwingHeight => &[0.75, 0.5, 0.3],
        HintKey::ComHeight => &[
            0.98, 1.02, 0.96, 1.04, 0.93, 1.07, 0.9, 1.1, 0.85, 1.15, 0.8, 0.75,
        ],
        HintKey::SingleSupport => &[0.8, 0.65, 0.5, 0.4],
    }
}

/// Rounds a hint's value to what a user would type, away from the value now.
fn rounded(value: f64, now: f64, step: f64) -> f64 {
    let v = if value < now {
        (value / step).floor() * step
    } else {
        (value / step).ceil() * step
    };
    (v * 1e6).round() / 1e6
}

/// A sample the stance solve refused: the pose, the solve's start (nq), why it stopped, and
/// where in the plan it is.
#[derive(Debug, Clone, PartialEq)]
pub struct RefusedSample {
    /// The plan's pose there.
    pub pose: PlanPose,
    /// The solve's start (nq).
    pub start: Vec<f64>,
    /// Why it stopped.
    pub failure: StanceFailure,
    /// Where in the plan.
    pub context: SampleContext,
}

/// A sample the plan's check solved, kept to vet hints: the pose, the feet's phases, the
/// solution there (nq, the start of a re-solve).
#[derive(Debug, Clone, PartialEq)]
pub struct CheckedSample {
    /// The plan's pose there.
    pub pose: PlanPose,
    /// The feet's phases.
    pub phases: [Phase; 2],
    /// The solution found (nq).
    pub start: Vec<f64>,
}

/// Time between two samples kept to vet hints [s].
pub const CHECKED_PERIOD: f64 = 0.04;

/// Refused samples kept for the hint search at most (spread over the plan).
pub const MAX_REFUSED: usize = 24;
/// A plan's check stops collecting refused samples after this many.
pub const MAX_SCANNED: usize = 400;

/// Keeps at most [`MAX_REFUSED`] of `refused` (the first, the last and evenly between).
pub fn spread(refused: Vec<RefusedSample>) -> Vec<RefusedSample> {
    let n = refused.len();
    if n <= MAX_REFUSED {
        return refused;
    }
    let keep: std::collections::BTreeSet<usize> = (0..MAX_REFUSED)
        .map(|i| i * (n - 1) / (MAX_REFUSED - 1))
        .collect();
    refused
        .into_iter()
        .enumerate()
        .filter(|(i, _)| keep.contains(i))
        .map(|(_, r)| r)
        .collect()
}

/// Diagnoses a plan's refused samples (in time order; `refused[0]`, the first, is the one
/// reported): the binding limit of the first, and a setting that makes every one of them
/// reachable, and with them the `checked` samples of the plan (the key poses of a straight walk
/// when there are none); solves with `tolerance` [m or rad] and `max_iterations`. An empty
/// `refused` is a caller's bug: it gives `None`.
pub fn diagnose_plan(
    robot: &Robot,
    refused: Vec<RefusedSample>,
    checked: &[CheckedSample],
    tolerance: f64,
    max_iterations: usize,
) -> Option<Unreachable> {
    diagnose_with(robot, refused, checked, tolerance, max_iterations, None)
}

/// [`diagnose_plan`] with the hints limited to the keys `only` (all: `None`).
pub fn diagnose_with(
    robot: &Robot,
    refused: Vec<RefusedSample>,
    checked: &[CheckedSample],
    tolerance: f64,
    max_iterations: usize,
    only: Option<&[HintKey]>,
) -> Option<Unreachable> {
    let total = refused.len();
    let refused = spread(refused);
    let first = refused.first()?;
    let (failure, context) = (first.failure.clone(), first.context.clone());
    let leg = failure
        .binding
        .as_ref()
        .and_then(|b| robot.leg_joint(b.body))
        .map(|(i, j)| (i, j.role));
    let (mut keys, also) = remedies(robot, &failure, leg, &context);
    if let Some(only) = only {
        keys.retain(|k| only.contains(k));
    }
    let geometries: Vec<Geometry> = refused
        .iter()
        .map(|r| Geometry::of(&r.pose, &r.context, robot.gravity()))
        .collect();
    // The checked samples, each in the plan's context with its own phases.
    let checked: Vec<(&CheckedSample, SampleContext, Geometry)> = checked
        .iter()
        .map(|c| {
            let mut at = context.clone();
            at.phases = c.phases;
            let g = Geometry::of(&c.pose, &at, robot.gravity());
            (c, at, g)
        })
        .collect();
    let model = &robot.model;
    let mut hint = None;
    if let Ok(mut solver) = StanceSolver::new(model, StanceTasks::of(robot), &robot.posture) {
        let sole_width = robot.soles[0].size[1];
        // Does the walk at this value reach: every refused sample, and (`walk`) the key poses
        // of a straight walk?
        let mut reaches = |key: HintKey, f: f64, now: f64, walk: bool| {
            if key == HintKey::StepWidth && f * now < 1.05 * sole_width {
                return false;
            }
            let every = refused.iter().zip(&geometries).all(|(r, g)| {
                let mut q = r.start.clone();
                let changed = g.changed(&r.pose, key, f, &r.context);
                solver
                    .solve(model, &changed, &mut q, tolerance, max_iterations)
                    .is_ok()
            });
            if !every || !walk {
                return every;
            }
            if checked.is_empty() {
                return robot
                    .key_pose_failure(&mut solver, &settings(&context, Some((key, f * now))))
                    .is_none();
            }
            checked.iter().all(|(c, at, g)| {
                let mut q = c.start.clone();
                let changed = g.changed(&c.pose, key, f, at);
                solver
                    .solve(model, &changed, &mut q, tolerance, max_iterations)
                    .is_ok()
            })
        };
        let mut found: Vec<(HintKey, f64, f64, bool)> = Vec::new(); // key, factor, now, walks
        for key in keys {
            let now = match key {
                HintKey::Stride => context.stride,
                HintKey::StepWidth => context.step_width,
                HintKey::SwingHeight => match context.swing_height {
                    Some(h)
                        if refused
                            .iter()
                            .any(|r| r.context.phases.contains(&Phase::Swing)) =>
                    {
                        h
                    }
                    _ => continue,
                },
                HintKey::ComHeight => context.com_height,
                HintKey::SingleSupport => context.single_support,
            };
            if !(now.is_finite() && now > 1e-6) {
                continue;
            }
            // The first factor that reaches with the walk; failing that, the samples alone.
            for walk in [true, false] {
                if let Some(&f) = factors(key).iter().find(|&&f| reaches(key, f, now, walk)) {
                    // Half as far again, by at most a tenth of the value.
                    let further = f + (0.5 * (f - 1.0)).clamp(-0.1, 0.1);
                    let factor = if further > 0.0 && reaches(key, further, now, walk) {
                        further
                    } else {
                        f
                    };
                    found.push((key, factor, now, walk));
                    break;
                }
            }
        }
        // Values the walk reaches too first, then the smallest change.
        let best = found.into_iter().min_by(|a, b| {
            (!a.3, (a.1 - 1.0).abs())
                .partial_cmp(&(!b.3, (b.1 - 1.0).abs()))
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        if let Some((key, factor, now, _)) = best {
            let step = match key {
                HintKey::SwingHeight | HintKey::ComHeight => 0.005,
                _ => 0.01,
            };
            hint = Some(Hint {
                key,
                value: rounded(factor * now, now, step),
                now,
                also,
            });
        }
    }
    let (first, last) = (
        refused.first().map_or(0.0, |r| r.context.time),
        refused.last().map_or(0.0, |r| r.context.time),
    );
    Some(Unreachable {
        context,
        failure,
        leg,
        hint,
        refused: (total, first, last),
    })
}

/// Diagnoses one refused sample ([`diagnose_with`] of it alone), vetting the hints (of the
/// keys `only`) with the key poses of a straight walk.
pub fn diagnose(
    robot: &Robot,
    refused: RefusedSample,
    tolerance: f64,
    max_iterations: usize,
    only: Option<&[HintKey]>,
) -> Unreachable {
    let (failure, context) = (refused.failure.clone(), refused.context.clone());
    diagnose_with(robot, vec![refused], &[], tolerance, max_iterations, only).unwrap_or(
        Unreachable {
            context,
            failure,
            leg: None,
            hint: None,
            refused: (1, 0.0, 0.0),
        },
    )
}
