//! Replanning a plan at a time t: what the robot stands on stays, a swing in the air may be
//! retargeted (its foothold and touchdown changed), and new footholds follow at the nominal
//! timing.

use super::{append, Plan, Retarget, Side, EPS_T};
use crate::error::{Error, Result};

/// What a replan at one time keeps and where it goes on from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stance {
    /// Footsteps 0..keep stay.
    pub keep: usize,
    /// The footstep in the air that the replan retargets, if any.
    pub swinging: Option<usize>,
    /// The footstep the planner steps from (it stands).
    pub support: usize,
    /// The next foot to land on a new foothold.
    pub next_side: Side,
    /// [s] lift-off of the first new step (when no swing is retargeted).
    pub liftoff: f64,
}

/// A [`Error::Replan`] from a format string.
macro_rules! replan_error {
    ($($arg:tt)*) => { Error::Replan(format!($($arg)*)) };
}

impl Plan {
    /// What a replan at `t` [s] keeps ([`Stance`]). A swing with less than
    /// `max(min_swing_left, 1 ms)` to go lands as planned and the new footholds follow it; at
    /// rest mid-walk the next step lifts off no sooner than a start phase from `t`, at rest at
    /// the end a new start follows.
    pub fn stance_at(&self, t: f64, min_swing_left: f64) -> Stance {
        let s = &self.footsteps;
        let p = &self.params;
        let phase = self.phase_at(t);
        if let Some(k) = phase.swinging {
            if s[k].touchdown - t >= min_swing_left.max(1e-3) {
                return Stance {
                    keep: k,
                    swinging: Some(k),
                    support: k - 1,
                    next_side: s[k].side,
                    liftoff: s[k].liftoff_or_nan(),
                };
            }
            return Stance {
                keep: k + 1,
                swinging: None,
                support: k,
                next_side: s[k].side.other(),
                liftoff: s[k].touchdown + p.double_support,
            };
        }
        let newest = phase.newest;
        let liftoff = match s.get(newest + 1).and_then(|f| f.liftoff) {
            Some(next) if next > t + EPS_T => {
                let resting =
                    newest >= 2 && next - s[newest].touchdown > 2.0 * p.double_support + EPS_T;
                if resting {
                    next.max(t + p.start_duration)
                } else {
                    next
                }
            }
            _ => (t + p.start_duration).max(s[newest].touchdown + p.double_support),
        };
        Stance {
            keep: newest + 1,
            swinging: None,
            support: newest,
            next_side: s[newest].side.other(),
            liftoff,
        }
    }

    /// This plan up to time `t` [s], then the footholds `poses` `[x, y, yaw]`, alternating from
    /// the next foot to land ([`Plan::stance_at`]; `sides`, when given, must say the same).
    ///
    /// Footholds already landed stay. A swing in the air at `t` with at least `min_swing_left`
    /// [s] to go is retargeted to `poses[0]` (a [`Retarget`] records the old goal), its
    /// touchdown moved to `touchdown` when given (after `t`, within 1.5 times what was left of
    /// it); otherwise it lands as planned and `poses` follow it. New steps take the nominal
    /// timing from the next lift-off. [`Error::Replan`] for a time outside the plan or before one
    /// of its retargets (a plan is replanned forward in time), non-finite poses, sides that do
    /// not alternate from the next foot, a touchdown out of reach or a swing left without a
    /// foothold.
    pub fn replanned(
        &self,
        t: f64,
        poses: &[[f64; 3]],
        sides: Option<&[Side]>,
        touchdown: Option<f64>,
        min_swing_left: f64,
    ) -> Result<Plan> {
        let duration = self.duration();
        if !(t.is_finite() && 0.0 <= t && t <= duration + EPS_T) {
            return Err(replan_error!(
                "a replan at t = {t:?} s lies outside the plan [0, {duration:?}] s"
            ));
        }
        if let Some(i) = poses.iter().position(|p| !p.iter().all(|x| x.is_finite())) {
            return Err(replan_error!(
                "poses (the replanned footholds) must be finite, got {:?} in row {i}",
                poses[i]
            ));
        }
        if let Some(r) = self.retargets.iter().find(|r| r.at > t + EPS_T) {
            return Err(replan_error!(
                "a replan at t = {t:?} s lies before this plan's retarget of footstep {} at \
                 {:?} s: a plan is replanned forward in time",
                r.footstep,
                r.at
            ));
        }
        if !(min_swing_left.is_finite() && min_swing_left >= 0.0) {
            return Err(replan_error!(
                "min_swing_left must be >= 0 s, got {min_swing_left:?}"
            ));
        }
        let at = self.stance_at(t, min_swing_left);
        if let Some(sides) = sides {
            let expected = (0..poses.len()).map(|i| {
                if i % 2 == 0 {
                    at.next_side
                } else {
                    at.next_side.other()
                }
            });
            if sides.len() != poses.len() || !sides.iter().copied().eq(expected) {
                let codes: Vec<i64> = sides.iter().map(|s| s.sign()).collect();
                return Err(replan_error!(
                    "the replanned footholds must alternate from the {} foot (the next to land \
                     at t = {t:.3} s), got sides {codes:?}",
                    at.next_side.name()
                ));
            }
        }
        let s = &self.footsteps;
        let p = &self.params;
        let Some(k) = at.swinging else {
            if touchdown.is_some() {
                return Err(replan_error!(
                    "no swing to move the touchdown of at t = {t:.3} s"
                ));
            }
            let mut footsteps = s[..at.keep].to_vec();
            append(&mut footsteps, poses, at.next_side, at.liftoff, p);
            let retargets = self.retargets_before(at.keep);
            return Plan::new(footsteps, retargets, *p);
        };
        if poses.is_empty() {
            return Err(replan_error!(
                "footstep {k} is in the air at t = {t:.3} s: it needs a foothold"
            ));
        }
        let old = s[k].touchdown;
        let new = touchdown.unwrap_or(old);
        let left = old - t;
        if !(t + 1e-3 <= new && new <= t + 1.5 * left + EPS_T) {
            return Err(replan_error!(
                "the touchdown of footstep {k} can move to ({t:.3}, {:.3}] s at t = {t:.3} s, \
                 got {new:?}",
                t + 1.5 * left
            ));
        }
        let mut retargets = self.retargets_before(k + 1);
        retargets.push(Retarget {
            footstep: k,
            at: t,
            position: s[k].position,
            yaw: s[k].yaw,
            touchdown: old,
        });
        let mut footsteps = s[..k].to_vec();
        append(
            &mut footsteps,
            &poses[..1],
            s[k].side,
            s[k].liftoff_or_nan(),
            p,
        );
        footsteps[k].touchdown = new;
        append(
            &mut footsteps,
            &poses[1..],
            s[k].side.other(),
            new + p.double_support,
            p,
        );
        Plan::new(footsteps, retargets, *p)
    }

    /// The retargets of footsteps before `keep`.
    fn retargets_before(&self, keep: usize) -> Vec<Retarget> {
        self.retargets
            .iter()
            .filter(|r| r.footstep < keep)
            .copied()
            .collect()
    }
}
