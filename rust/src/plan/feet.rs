//! The sole trajectories of a plan: standing feet, swings (minimum-jerk x, y, yaw and the
//! height bump) and swings retargeted in the air (the re-timing φ plus a minimum-jerk
//! correction), at one time ([`Plan::foot_at`]) or sampled ([`FootPlan`]).

use super::curves::{bump, min_jerk};
use super::{Plan, Retarget, Side, EPS_T};
use crate::control::FootTarget;
use crate::dynamics::kinematics::yaw_rotation;
use crate::dynamics::spatial::{Motion, Se3, V3};
use crate::error::Result;
use crate::invalid;

/// One sole at one time.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FootState {
    /// Sole-centre position [m]; z = 0 on the ground.
    pub position: [f64; 3],
    /// Its velocity [m/s].
    pub velocity: [f64; 3],
    /// Its acceleration [m/s²].
    pub acceleration: [f64; 3],
    /// Heading [rad].
    pub yaw: f64,
    /// Heading rate [rad/s].
    pub yaw_rate: f64,
    /// Heading acceleration [rad/s²].
    pub yaw_acc: f64,
    /// True while the foot stands.
    pub contact: bool,
}

impl FootState {
    /// The controller's target.
    pub fn target(&self) -> FootTarget {
        FootTarget {
            placement: Se3 {
                rot: yaw_rotation(self.yaw),
                trans: V3::from(self.position),
            },
            velocity: Motion::new(V3::from(self.velocity), V3::new(0.0, 0.0, self.yaw_rate)),
            acceleration: Motion::new(V3::from(self.acceleration), V3::new(0.0, 0.0, self.yaw_acc)),
            contact: self.contact,
        }
    }
}

/// A sole trajectory sampled at a fixed period (N samples): what the closed loop follows.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FootPlan {
    /// Sole-centre position, (N, 3) [m].
    pub position: Vec<[f64; 3]>,
    /// Its velocity [m/s].
    pub velocity: Vec<[f64; 3]>,
    /// Its acceleration [m/s²].
    pub acceleration: Vec<[f64; 3]>,
    /// Heading (rotation about z) [rad].
    pub yaw: Vec<f64>,
    /// Heading rate [rad/s].
    pub yaw_rate: Vec<f64>,
    /// Heading acceleration [rad/s²].
    pub yaw_acc: Vec<f64>,
    /// True while the foot stands.
    pub contact: Vec<bool>,
}

impl FootPlan {
    /// Empty, with room for `n` samples.
    pub fn with_capacity(n: usize) -> Self {
        Self {
            position: Vec::with_capacity(n),
            velocity: Vec::with_capacity(n),
            acceleration: Vec::with_capacity(n),
            yaw: Vec::with_capacity(n),
            yaw_rate: Vec::with_capacity(n),
            yaw_acc: Vec::with_capacity(n),
            contact: Vec::with_capacity(n),
        }
    }

    /// Removes every sample (keeping the allocations).
    pub fn clear(&mut self) {
        self.position.clear();
        self.velocity.clear();
        self.acceleration.clear();
        self.yaw.clear();
        self.yaw_rate.clear();
        self.yaw_acc.clear();
        self.contact.clear();
    }

    /// Room for `n` more samples.
    pub fn reserve(&mut self, n: usize) {
        self.position.reserve(n);
        self.velocity.reserve(n);
        self.acceleration.reserve(n);
        self.yaw.reserve(n);
        self.yaw_rate.reserve(n);
        self.yaw_acc.reserve(n);
        self.contact.reserve(n);
    }

    /// Samples.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// True without samples.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Appends one sample.
    pub fn push(&mut self, s: &FootState) {
        self.position.push(s.position);
        self.velocity.push(s.velocity);
        self.acceleration.push(s.acceleration);
        self.yaw.push(s.yaw);
        self.yaw_rate.push(s.yaw_rate);
        self.yaw_acc.push(s.yaw_acc);
        self.contact.push(s.contact);
    }

    /// Sample `k`.
    pub fn state(&self, k: usize) -> FootState {
        FootState {
            position: self.position[k],
            velocity: self.velocity[k],
            acceleration: self.acceleration[k],
            yaw: self.yaw[k],
            yaw_rate: self.yaw_rate[k],
            yaw_acc: self.yaw_acc[k],
            contact: self.contact[k],
        }
    }

    /// Checks lengths (`n` samples) and finiteness; `name` labels the messages.
    pub fn check(&self, name: &str, n: usize) -> Result<()> {
        let lens = [
            self.position.len(),
            self.velocity.len(),
            self.acceleration.len(),
            self.yaw.len(),
            self.yaw_rate.len(),
            self.yaw_acc.len(),
            self.contact.len(),
        ];
        if lens.iter().any(|&l| l != n) {
            return Err(invalid!(
                "every array of the {name} foot plan must have {n} samples (one per simulator \
                 step), got lengths {lens:?}"
            ));
        }
        let finite = self
            .position
            .iter()
            .chain(&self.velocity)
            .chain(&self.acceleration)
            .flatten()
            .chain(&self.yaw)
            .chain(&self.yaw_rate)
            .chain(&self.yaw_acc)
            .all(|x| x.is_finite());
        if !finite {
            return Err(invalid!("the {name} foot plan contains NaN or Inf"));
        }
        Ok(())
    }

    /// The controller's target at sample `k`.
    pub fn target(&self, k: usize) -> FootTarget {
        self.state(k).target()
    }

    /// Samples `from..to` of this plan followed by the whole of `tail`.
    pub fn joined(&self, from: usize, to: usize, tail: &FootPlan) -> FootPlan {
        fn cat<T: Clone>(head: &[T], tail: &[T]) -> Vec<T> {
            head.iter().chain(tail).cloned().collect()
        }
        FootPlan {
            position: cat(&self.position[from..to], &tail.position),
            velocity: cat(&self.velocity[from..to], &tail.velocity),
            acceleration: cat(&self.acceleration[from..to], &tail.acceleration),
            yaw: cat(&self.yaw[from..to], &tail.yaw),
            yaw_rate: cat(&self.yaw_rate[from..to], &tail.yaw_rate),
            yaw_acc: cat(&self.yaw_acc[from..to], &tail.yaw_acc),
            contact: cat(&self.contact[from..to], &tail.contact),
        }
    }
}

/// A swing at one time: `p` = (x, y, yaw) with its first and second derivatives, `z` = (z, ż,
/// z̈).
#[derive(Debug, Clone, Copy)]
struct Swing {
    p: [f64; 3],
    v: [f64; 3],
    a: [f64; 3],
    z: [f64; 3],
}

/// One foot's footsteps: `first`, `first + 2`, … (`count` of them); their lift-offs increase.
struct FootSteps {
    first: usize,
    count: usize,
}

impl FootSteps {
    fn of(plan: &Plan, side: Side) -> Self {
        let first = usize::from(plan.footsteps[0].side != side);
        Self {
            first,
            count: (plan.footsteps.len() - first).div_ceil(2),
        }
    }

    /// The footstep index of this foot's `j`-th.
    fn footstep(&self, j: usize) -> usize {
        self.first + 2 * j
    }

    /// True when this foot's `j`-th (j >= 1, a step) has lifted off by `t`.
    fn lifted(&self, plan: &Plan, j: usize, t: f64) -> bool {
        plan.footsteps[self.footstep(j)].liftoff_or_nan() - EPS_T <= t
    }
}

impl Plan {
    /// The sole of `side` at time `t` [s]: standing at its newest foothold, or in the swing
    /// that runs over [lift-off − ε, touchdown − ε) (ε = [`EPS_T`]), retargets included.
    pub fn foot_at(&self, side: Side, t: f64) -> FootState {
        let steps = FootSteps::of(self, side);
        // binary search for the last step j >= 1 of this foot that has lifted off (0: none)
        let (mut lo, mut hi) = (1, steps.count);
        while lo < hi {
            let mid = (lo + hi) / 2;
            if steps.lifted(self, mid, t) {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        self.foot_on(steps.footstep(lo - 1), lo > 1, t)
    }

    /// The sole of `side` at increasing times `t`, appended to `out` (the step found by walking
    /// on from the last one; equal to [`Plan::foot_at`]).
    pub(super) fn sample_foot(&self, side: Side, t: impl Iterator<Item = f64>, out: &mut FootPlan) {
        let steps = FootSteps::of(self, side);
        let mut j = 0;
        for t in t {
            if j > 0 && !steps.lifted(self, j, t) {
                j = 0; // not increasing (or NaN): start over
            }
            while j + 1 < steps.count && steps.lifted(self, j + 1, t) {
                j += 1;
            }
            out.push(&self.foot_on(steps.footstep(j), j > 0, t));
        }
    }

    /// The sole at `t` on or over footstep `k` (its newest lifted; `swung`: k is a step, not
    /// an initial foot).
    fn foot_on(&self, k: usize, swung: bool, t: f64) -> FootState {
        let f = &self.footsteps[k];
        if !swung || t >= f.touchdown - EPS_T {
            return FootState {
                position: [f.position[0], f.position[1], 0.0],
                yaw: f.yaw,
                contact: true,
                ..FootState::default()
            };
        }
        let s = self.swing(k, self.chain(k), t);
        FootState {
            position: [s.p[0], s.p[1], s.z[0]],
            velocity: [s.v[0], s.v[1], s.z[1]],
            acceleration: [s.a[0], s.a[1], s.z[2]],
            yaw: s.p[2],
            yaw_rate: s.v[2],
            yaw_acc: s.a[2],
            contact: false,
        }
    }

    /// The retargets of footstep `k`, in time order (contiguous: retargets are ordered by
    /// footstep, then time).
    fn chain(&self, k: usize) -> &[Retarget] {
        let lo = self.retargets.partition_point(|r| r.footstep < k);
        let hi = self.retargets.partition_point(|r| r.footstep <= k);
        &self.retargets[lo..hi]
    }

    /// Footstep `k`'s swing at `t` through all its retargets.
    fn swing(&self, k: usize, chain: &[Retarget], t: f64) -> Swing {
        self.swing_level(k, chain, chain.len(), t)
    }

    /// Footstep `k`'s swing at `t` as it was after `level` retargets of `chain`: level 0 the
    /// planned swing, level l the swing of level l − 1 re-timed from retarget l − 1 on plus the
    /// correction to goal l.
    fn swing_level(&self, k: usize, chain: &[Retarget], level: usize, t: f64) -> Swing {
        let step = &self.footsteps[k];
        let goal = |l: usize| match chain.get(l) {
            Some(r) => [r.position[0], r.position[1], r.yaw],
            None => step.pose(),
        };
        let touchdown = |l: usize| chain.get(l).map_or(step.touchdown, |r| r.touchdown);
        if level == 0 {
            let lo = step.liftoff_or_nan();
            let span = touchdown(0) - lo;
            let tau = (t - lo) / span;
            let [m, dm, ddm] = min_jerk(tau);
            let [h, dh, ddh] = bump(tau);
            let start = self.footsteps[k - 2].pose();
            let end = goal(0);
            let delta = [0, 1, 2].map(|i| end[i] - start[i]);
            let height = self.params.swing_height;
            return Swing {
                p: [0, 1, 2].map(|i| start[i] + delta[i] * m),
                v: delta.map(|d| d * (dm / span)),
                a: delta.map(|d| d * (ddm / (span * span))),
                z: [height * h, height * dh / span, height * ddh / (span * span)],
            };
        }
        let r = &chain[level - 1];
        let new_span = touchdown(level) - r.at;
        let old_span = touchdown(level - 1) - r.at;
        let before = t < r.at;
        let s = (t - r.at).clamp(0.0, new_span);
        let c = (old_span - new_span) / (new_span * new_span * new_span);
        let (phi, dphi, ddphi) = if before {
            (t, 1.0, 0.0)
        } else {
            (
                r.at + s + c * (s * s * s),
                1.0 + 3.0 * c * (s * s),
                6.0 * c * s,
            )
        };
        let old = self.swing_level(k, chain, level - 1, phi);
        let [m, dm, ddm] = min_jerk(if before { 0.0 } else { s / new_span });
        let (to, from) = (goal(level), goal(level - 1));
        let delta = [0, 1, 2].map(|i| to[i] - from[i]);
        Swing {
            p: [0, 1, 2].map(|i| old.p[i] + delta[i] * m),
            v: [0, 1, 2].map(|i| old.v[i] * dphi + delta[i] * (dm / new_span)),
            a: [0, 1, 2].map(|i| {
                old.a[i] * (dphi * dphi)
                    + old.v[i] * ddphi
                    + delta[i] * (ddm / (new_span * new_span))
            }),
            z: [
                old.z[0],
                old.z[1] * dphi,
                old.z[2] * (dphi * dphi) + old.z[1] * ddphi,
            ],
        }
    }
}
