//! A walk as footholds and times, and the curves it implies, computed once and only here.
//!
//! World frame: x forward, y left, z up; SI units; yaw counter-clockwise about z, unwrapped.
//! A [`Plan`] holds
//!
//! * its footsteps k = 0..K ([`Footstep`]): k = 0 and 1 are the initial feet (k = 0 the first
//!   to lift, touchdown 0, no lift-off), every later one a step that swings the foot of
//!   footstep k − 2 while footstep k − 1 supports; sides alternate;
//! * the swings changed in the air by a replan ([`Retarget`]);
//! * its timing and geometry ([`PlanParams`]).
//!
//! From these it computes:
//!
//! * the **ZMP reference** ([`Plan::zmp_at`], [`Plan::zmp_reference`]), Kajita's piecewise
//!   linear one: at the stance centre at the start; over the last `double_support` seconds
//!   before the first lift-off it moves to the first support foot; in single support it sits at
//!   the support foot; in a double support of the nominal length it moves linearly from the old
//!   to the new support foot; a longer double support is a stop (to the midpoint of the feet
//!   within `double_support`, rest, and back to the next support foot in the last
//!   `double_support` seconds); after the last touchdown it moves to the midpoint of the final
//!   feet and rests for `end_duration`. Every move happens with both feet down, so the
//!   reference stays in the support polygon;
//! * the **sole trajectories** ([`Plan::foot_at`], [`Plan::feet`]): a swing moves x, y and yaw
//!   along the minimum-jerk quintic and lifts z along `swing_height · 64 τ³ (1 − τ)³`
//!   ([`curves`]); a swing retargeted at time t_r follows the old one re-timed by
//!   φ(t) = t_r + s + c s³ (s = t − t_r, c such that φ reaches the old touchdown at the new
//!   one) plus a minimum-jerk correction from 0 to the new foothold: position, velocity and
//!   acceleration stay continuous at t_r and vanish at touchdown;
//! * the **support polygon** ([`Plan::support_polygon`], with the walk's [`Polygon`]);
//! * a **replan** ([`Plan::replanned`]): what the robot stands on stays, the rest is replaced.
//!
//! Sampling is at t_k = k · dt, k = 0..N with N = round(duration / dt) ([`Plan::samples`]),
//! from any sample on. Phase boundaries carry a tolerance of [`EPS_T`] against the round-off of
//! k · dt.

pub mod curves;
mod feet;
mod replan;
#[cfg(test)]
mod tests;
mod zmp;

pub use curves::{bump, min_jerk};
pub use feet::{FootPlan, FootState};
pub use replan::Stance;

use crate::error::Result;
use crate::invalid;
use crate::walk::support::Polygon;

/// [s] tolerance on phase boundaries against the round-off of k · dt.
pub const EPS_T: f64 = 1e-9;

/// Most samples a plan is cut into (400 MB per (N, 2) float64 array; about 69 h at 5 ms).
pub const MAX_SAMPLES: usize = 50_000_000;

/// A foot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    /// The left foot (+1 in Python's side codes), `feet[0]`.
    Left,
    /// The right foot (−1), `feet[1]`.
    Right,
}

impl Side {
    /// +1 left, −1 right (the side codes of `gzmp.footsteps.Footsteps.side`).
    pub fn sign(self) -> i64 {
        match self {
            Side::Left => 1,
            Side::Right => -1,
        }
    }

    /// The side of a code +1 / −1.
    pub fn from_sign(code: i64) -> Option<Side> {
        match code {
            1 => Some(Side::Left),
            -1 => Some(Side::Right),
            _ => None,
        }
    }

    /// The other foot.
    pub fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }

    /// 0 left, 1 right: the index into `[FootPlan; 2]` and the robot's soles.
    pub fn index(self) -> usize {
        match self {
            Side::Left => 0,
            Side::Right => 1,
        }
    }

    /// `"left"` or `"right"`.
    pub fn name(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }
}

/// One foothold of a plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footstep {
    /// Sole centre on the ground [m].
    pub position: [f64; 2],
    /// Heading [rad], unwrapped.
    pub yaw: f64,
    /// Which foot.
    pub side: Side,
    /// Touchdown time [s]; 0 for the two initial feet.
    pub touchdown: f64,
    /// Lift-off time [s] of the swing that lands it; none for the two initial feet.
    pub liftoff: Option<f64>,
}

impl Footstep {
    /// An initial foot (standing at t = 0).
    pub fn initial(pose: [f64; 3], side: Side) -> Self {
        Self {
            position: [pose[0], pose[1]],
            yaw: pose[2],
            side,
            touchdown: 0.0,
            liftoff: None,
        }
    }

    /// `[x, y, yaw]`.
    pub fn pose(&self) -> [f64; 3] {
        [self.position[0], self.position[1], self.yaw]
    }

    /// The lift-off time, NaN for an initial foot.
    pub fn liftoff_or_nan(&self) -> f64 {
        self.liftoff.unwrap_or(f64::NAN)
    }
}

/// A swing changed in the air: footstep `footstep` was heading for `position`, `yaw` with its
/// touchdown at `touchdown` until time `at`; from `at` on it heads for the plan's (or the next
/// retarget's) foothold and touchdown.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Retarget {
    /// The footstep (index k ≥ 2) retargeted.
    pub footstep: usize,
    /// When [s].
    pub at: f64,
    /// The foothold it was heading for [m].
    pub position: [f64; 2],
    /// Its heading [rad].
    pub yaw: f64,
    /// Its touchdown time [s].
    pub touchdown: f64,
}

/// A plan's timing and geometry: what new steps take and what the curves need.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanParams {
    /// [s] nominal swing time (of the steps a replan adds).
    pub single_support: f64,
    /// [s] the ZMP's transfer time between feet; a longer double support is a stop.
    pub double_support: f64,
    /// [s] standing before a walk (re)starts from rest.
    pub start_duration: f64,
    /// [s] standing after the last touchdown's double support.
    pub end_duration: f64,
    /// [m] swing apex above the ground.
    pub swing_height: f64,
    /// [m] sole box length (along the foot's x).
    pub foot_length: f64,
    /// [m] sole box width.
    pub foot_width: f64,
    /// [m] nominal stance width (for footstep planners).
    pub step_width: f64,
    /// [m] cruise step length (for footstep planners), ≥ 0.
    pub stride: f64,
}

impl PlanParams {
    /// The fields by name (for messages and conversions), in declaration order.
    pub fn named(&self) -> [(&'static str, f64); 9] {
        [
            ("single_support", self.single_support),
            ("double_support", self.double_support),
            ("start_duration", self.start_duration),
            ("end_duration", self.end_duration),
            ("swing_height", self.swing_height),
            ("foot_length", self.foot_length),
            ("foot_width", self.foot_width),
            ("step_width", self.step_width),
            ("stride", self.stride),
        ]
    }

    /// (length, width) of the sole box [m].
    pub fn sole_size(&self) -> [f64; 2] {
        [self.foot_length, self.foot_width]
    }

    /// [s] one nominal step: single + double support.
    pub fn step_duration(&self) -> f64 {
        self.single_support + self.double_support
    }

    fn check(&self) -> Result<()> {
        for (name, value) in self.named() {
            let ok = if name == "stride" {
                value.is_finite() && value >= 0.0
            } else {
                value.is_finite() && value > 0.0
            };
            if !ok {
                let what = if name == "stride" {
                    "finite and >= 0"
                } else {
                    "positive"
                };
                return Err(invalid!("{name} must be {what}, got {value:?}"));
            }
        }
        Ok(())
    }
}

/// Where a plan is at one time: the newest footstep on the ground and the one in the air.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Phase {
    /// The newest footstep that has landed (1 before the first step).
    pub newest: usize,
    /// The footstep in the air, if any (then `newest` = `swinging − 1` supports alone).
    pub swinging: Option<usize>,
}

/// Who supports the robot at one sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Support {
    /// Both feet stand.
    Double,
    /// This foot stands alone.
    Single(Side),
}

/// A walk as footholds, retargeted swings, timing and geometry (module docs). Immutable: every
/// change ([`Plan::replanned`], [`Plan::with_params`]) makes a new, checked plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    footsteps: Vec<Footstep>,
    retargets: Vec<Retarget>,
    params: PlanParams,
    /// Knots (time [s], ZMP [m]) of the piecewise-linear ZMP reference, times increasing.
    knots: Vec<(f64, [f64; 2])>,
}

impl Plan {
    /// A plan of `footsteps` (the two initial feet first), the swings `retargets` changed in the
    /// air (in time order) and `params`, checked: finite poses, sides alternating, every step
    /// lifting off after the previous touchdown (and at t ≥ 0) and landing after it lifts off,
    /// retargets of swings that were in the air.
    pub fn new(
        footsteps: Vec<Footstep>,
        retargets: Vec<Retarget>,
        params: PlanParams,
    ) -> Result<Self> {
        params.check()?;
        check_footsteps(&footsteps)?;
        check_retargets(&footsteps, &retargets)?;
        let knots = zmp::knots(&footsteps, &params);
        Ok(Self {
            footsteps,
            retargets,
            params,
            knots,
        })
    }

    /// A walk from the initial feet `left`, `right` (`[x, y, yaw]`) through `footholds`
    /// `(M, 3)` `[x, y, yaw]`, the first of the foot `first_swing` and sides alternating, at the
    /// nominal timing of `params`: step i lifts off at `first_liftoff + i · (single_support +
    /// double_support)` (default `first_liftoff`: `start_duration`) and lands `single_support`
    /// later.
    pub fn from_footholds(
        left: [f64; 3],
        right: [f64; 3],
        first_swing: Side,
        footholds: &[[f64; 3]],
        first_liftoff: Option<f64>,
        params: PlanParams,
    ) -> Result<Self> {
        let pose = |side: Side| match side {
            Side::Left => left,
            Side::Right => right,
        };
        let mut footsteps = vec![
            Footstep::initial(pose(first_swing), first_swing),
            Footstep::initial(pose(first_swing.other()), first_swing.other()),
        ];
        let first = first_liftoff.unwrap_or(params.start_duration);
        if !first.is_finite() {
            return Err(invalid!("first_liftoff must be finite, got {first:?}"));
        }
        append(&mut footsteps, footholds, first_swing, first, &params);
        Self::new(footsteps, Vec::new(), params)
    }

    /// This plan with other timing and geometry (the footholds and their times kept).
    pub fn with_params(&self, params: PlanParams) -> Result<Self> {
        Self::new(self.footsteps.clone(), self.retargets.clone(), params)
    }

    /// The footsteps, initial feet first.
    pub fn footsteps(&self) -> &[Footstep] {
        &self.footsteps
    }

    /// The swings retargeted in the air, in time order.
    pub fn retargets(&self) -> &[Retarget] {
        &self.retargets
    }

    /// Timing and geometry.
    pub fn params(&self) -> &PlanParams {
        &self.params
    }

    /// Steps: footsteps after the two initial feet.
    pub fn n_steps(&self) -> usize {
        self.footsteps.len() - 2
    }

    /// [s] to the end of the standing after the last touchdown: last touchdown +
    /// `double_support` + `end_duration`.
    pub fn duration(&self) -> f64 {
        let last = if self.footsteps.len() > 2 {
            self.footsteps[self.footsteps.len() - 1].touchdown
        } else {
            0.0
        };
        last + self.params.double_support + self.params.end_duration
    }

    /// `dt` checked: positive, finite, no longer than the shortest nominal phase.
    pub fn check_dt(&self, dt: f64) -> Result<f64> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(invalid!("dt must be positive, got {dt:?}"));
        }
        let p = &self.params;
        let (name, value) = [
            ("single_support", p.single_support),
            ("double_support", p.double_support),
            ("start_duration", p.start_duration),
            ("end_duration", p.end_duration),
        ]
        .into_iter()
        .fold(("", f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
        if dt > value {
            return Err(invalid!(
                "dt must not exceed the shortest phase ({name} = {value:?} s), got {dt:?}"
            ));
        }
        Ok(dt)
    }

    /// Samples N = round(duration / dt) at period `dt` [s] (ties to even; at most
    /// [`MAX_SAMPLES`]).
    pub fn samples(&self, dt: f64) -> Result<usize> {
        let dt = self.check_dt(dt)?;
        let duration = self.duration();
        let n = (duration / dt).round_ties_even();
        if n > MAX_SAMPLES as f64 {
            return Err(invalid!(
                "dt = {dt:?} s samples the {duration:?} s plan {n:.3e} times; at most \
                 {MAX_SAMPLES} samples (use a larger dt or a shorter plan)"
            ));
        }
        Ok(n as usize)
    }

    /// The sample range `start..N` at `dt`, checked.
    fn range(&self, dt: f64, start: usize) -> Result<std::ops::Range<usize>> {
        let n = self.samples(dt)?;
        if start > n {
            return Err(invalid!(
                "start must be a sample index in [0, {n}], got {start}"
            ));
        }
        Ok(start..n)
    }

    /// The footstep in the air at `t` [s] and the newest on the ground. Boundaries: a swing
    /// runs over [lift-off − ε, touchdown − ε) with ε = [`EPS_T`]. Before 0 (and for NaN) the
    /// initial stance, after the end the final one.
    pub fn phase_at(&self, t: f64) -> Phase {
        let steps = &self.footsteps[2..];
        // the first footstep not landed yet: touchdowns increase
        let next = 2 + steps.partition_point(|f| f.touchdown - EPS_T <= t);
        let swinging = self
            .footsteps
            .get(next)
            .filter(|f| f.liftoff.is_some_and(|lo| lo - EPS_T <= t))
            .map(|_| next);
        Phase {
            newest: next - 1,
            swinging,
        }
    }

    /// Who supports at `t` [s] ([`Plan::phase_at`]).
    pub fn support_at(&self, t: f64) -> Support {
        match self.phase_at(t).swinging {
            Some(k) => Support::Single(self.footsteps[k - 1].side),
            None => Support::Double,
        }
    }

    /// Who supports at each sample t_k = k · dt, k = `start`..N.
    pub fn phases(&self, dt: f64, start: usize) -> Result<Vec<Support>> {
        Ok(self
            .range(dt, start)?
            .map(|k| self.support_at(k as f64 * dt))
            .collect())
    }

    /// The support polygon at `t` [s]: the sole box of the support foot in single support, the
    /// convex hull of both in double support (counter-clockwise). Before 0 the initial stance,
    /// after the end the final one.
    pub fn support_polygon(&self, t: f64) -> Polygon {
        let phase = self.phase_at(t);
        let sole = |k: usize| (self.footsteps[k].position, self.footsteps[k].yaw);
        let size = self.params.sole_size();
        match phase.swinging {
            Some(k) => Polygon::of_soles(&[sole(k - 1)], size),
            None => Polygon::of_soles(&[sole(phase.newest), sole(phase.newest - 1)], size),
        }
    }

    /// The support polygons at many times at once: the distinct polygons (in order of first
    /// appearance) and, per time in `t`, the index of its polygon in that table.
    pub fn support_polygons(&self, t: &[f64]) -> (Vec<Polygon>, Vec<usize>) {
        let mut keys: Vec<Phase> = Vec::new();
        let mut table = Vec::new();
        let mut index = Vec::with_capacity(t.len());
        let mut last: Option<(Phase, usize)> = None;
        for &time in t {
            let phase = self.phase_at(time);
            let i = match last {
                Some((p, i)) if p == phase => i,
                _ => match keys.iter().position(|p| *p == phase) {
                    Some(i) => i,
                    None => {
                        keys.push(phase);
                        table.push(self.support_polygon(time));
                        keys.len() - 1
                    }
                },
            };
            last = Some((phase, i));
            index.push(i);
        }
        (table, index)
    }

    /// The ZMP reference at `t` [s] (module docs), held before the first and after the last
    /// knot.
    pub fn zmp_at(&self, t: f64) -> [f64; 2] {
        zmp::interpolate(&self.knots, t)
    }

    /// The ZMP reference `(N − start, 2)` [m] at t_k = k · dt, k = `start`..N: what the
    /// generator previews.
    pub fn zmp_reference(&self, dt: f64, start: usize) -> Result<Vec<[f64; 2]>> {
        let mut out = Vec::new();
        self.zmp_reference_into(dt, start, &mut out)?;
        Ok(out)
    }

    /// [`Plan::zmp_reference`] into `out` (cleared first; its allocation reused).
    pub fn zmp_reference_into(&self, dt: f64, start: usize, out: &mut Vec<[f64; 2]>) -> Result<()> {
        let range = self.range(dt, start)?;
        out.clear();
        out.reserve(range.len());
        zmp::sample(&self.knots, range.map(|k| k as f64 * dt), out);
        Ok(())
    }

    /// Both soles (left, right) sampled at t_k = k · dt, k = `start`..N: what the controller
    /// follows.
    pub fn feet(&self, dt: f64, start: usize) -> Result<[FootPlan; 2]> {
        let mut out = <[FootPlan; 2]>::default();
        self.feet_into(dt, start, &mut out)?;
        Ok(out)
    }

    /// [`Plan::feet`] into `out` (cleared first; its allocations reused).
    pub fn feet_into(&self, dt: f64, start: usize, out: &mut [FootPlan; 2]) -> Result<()> {
        let range = self.range(dt, start)?;
        for (foot, side) in out.iter_mut().zip([Side::Left, Side::Right]) {
            foot.clear();
            foot.reserve(range.len());
            self.sample_foot(side, range.clone().map(|k| k as f64 * dt), foot);
        }
        Ok(())
    }
}

/// Appends `footholds` of alternating sides from `side`, lifting off from `liftoff` at the
/// nominal timing of `params`.
fn append(
    footsteps: &mut Vec<Footstep>,
    footholds: &[[f64; 3]],
    side: Side,
    liftoff: f64,
    params: &PlanParams,
) {
    let period = params.step_duration();
    let mut side = side;
    for (i, pose) in footholds.iter().enumerate() {
        let lo = liftoff + i as f64 * period;
        footsteps.push(Footstep {
            position: [pose[0], pose[1]],
            yaw: pose[2],
            side,
            touchdown: lo + params.single_support,
            liftoff: Some(lo),
        });
        side = side.other();
    }
}

fn check_footsteps(footsteps: &[Footstep]) -> Result<()> {
    let k = footsteps.len();
    if k < 2 {
        return Err(invalid!(
            "a plan needs the two initial feet, got {k} footsteps"
        ));
    }
    for (i, f) in footsteps.iter().enumerate() {
        if !(f.position.iter().all(|x| x.is_finite()) && f.yaw.is_finite()) {
            return Err(invalid!(
                "footstep {i}: position and yaw must be finite, got {:?}",
                f.pose()
            ));
        }
        if i > 0 && f.side == footsteps[i - 1].side {
            return Err(invalid!(
                "footstep sides must alternate, footsteps {} and {i} are both {}",
                i - 1,
                f.side.name()
            ));
        }
        if i < 2 {
            if f.liftoff.is_some() || f.touchdown != 0.0 {
                return Err(invalid!(
                    "footstep {i} is an initial foot: touchdown 0 and no lift-off (NaN), got \
                     touchdown {:?} and lift-off {:?}",
                    f.touchdown,
                    f.liftoff_or_nan()
                ));
            }
            continue;
        }
        let Some(lo) = f.liftoff.filter(|lo| lo.is_finite()) else {
            return Err(invalid!(
                "footstep {i}: every step needs a finite lift-off time, got {:?}",
                f.liftoff_or_nan()
            ));
        };
        if !(f.touchdown.is_finite() && f.touchdown > lo + EPS_T) {
            return Err(invalid!(
                "footstep {i} must lift off before it touches down, got lift-off {lo:?} s and \
                 touchdown {:?} s",
                f.touchdown
            ));
        }
        let previous = if i > 2 {
            footsteps[i - 1].touchdown
        } else {
            0.0
        };
        if lo < previous - EPS_T {
            return Err(invalid!(
                "footstep {i} must lift off after the previous touchdown (and at t >= 0): lift-off \
                 {lo:?} s, previous touchdown {previous:?} s"
            ));
        }
    }
    Ok(())
}

fn check_retargets(footsteps: &[Footstep], retargets: &[Retarget]) -> Result<()> {
    for (i, r) in retargets.iter().enumerate() {
        let Some(step) = footsteps.get(r.footstep).filter(|_| r.footstep >= 2) else {
            return Err(invalid!(
                "retarget {i}: footstep must be a step of the plan (2..{}), got {}",
                footsteps.len(),
                r.footstep
            ));
        };
        let finite = r.at.is_finite()
            && r.position.iter().all(|x| x.is_finite())
            && r.yaw.is_finite()
            && r.touchdown.is_finite();
        if !finite {
            return Err(invalid!(
                "retarget {i}: every value must be finite, got {r:?}"
            ));
        }
        if let Some(prev) = i.checked_sub(1).map(|j| &retargets[j]) {
            if (prev.footstep, prev.at) > (r.footstep, r.at) {
                return Err(invalid!(
                    "retargets must be in time order (footstep and time non-decreasing), \
                     retarget {i} ({}, {:?} s) follows ({}, {:?} s)",
                    r.footstep,
                    r.at,
                    prev.footstep,
                    prev.at
                ));
            }
        }
        // the touchdown it heads for from `at` on: the next retarget's of the same swing, or
        // the footstep's
        let next_touchdown = retargets
            .get(i + 1)
            .filter(|n| n.footstep == r.footstep)
            .map_or(step.touchdown, |n| n.touchdown);
        let lo = step.liftoff_or_nan();
        if !(r.at >= lo - EPS_T && r.touchdown > r.at && next_touchdown > r.at) {
            return Err(invalid!(
                "retarget {i} of footstep {} at {:?} s must happen in the air (lift-off {lo:?} s) \
                 before both the old touchdown ({:?} s) and the new one ({next_touchdown:?} s)",
                r.footstep,
                r.at,
                r.touchdown
            ));
        }
    }
    Ok(())
}
