//! Step adaptation inside the online walk: at each generator sample of single support the
//! walker measures the divergent component of motion (DCM) ξ = c + ċ/ω of the robot, compares
//! it with the pattern's, and lets [`adapt_step`] choose the swing's foothold and remaining
//! time within the robot's step region; when that moves the foothold or the touchdown enough
//! ([`Stepping::threshold`], one generator period) the [`Plan`] is replanned
//! ([`Plan::replanned`]: the swing retargeted in the air from where it is, the later footholds
//! kept, their times shifted), the generator previews the new ZMP reference and — by default —
//! the pattern is re-based on the measured COM, so the preview controller plans from where the
//! robot is to where it will step. The legs' predicted momentum of the steps after the adapted
//! one is the nominal one, shifted in time with them: an adaptation costs one sampling of the
//! plan's tail, not a new prediction.

use super::adapt::{adapt_step, AdaptWeights, AdaptedStep, NominalStep, StepBox};
use crate::error::Result;
use crate::invalid;
use crate::plan::{Plan, Side};

/// Settings of the step adaptation (all lengths in metres, times in seconds).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stepping {
    /// Where a step may land from the stance foot (the robot's step limits).
    pub region: StepBox,
    /// The adapter's weights.
    pub weights: AdaptWeights,
    /// Below this DCM error |ξ − ξ_pattern| [m] nothing is adapted (the ankle's share).
    pub dead_band: f64,
    /// A foothold moves only when the adapter moves it by more than this [m] (hysteresis).
    pub threshold: f64,
    /// The shortest swing left after an adaptation [s]; a swing with less left lands as planned.
    pub min_swing: f64,
    /// The longest a swing may be lengthened, as a share of what is left of it (≤ 0.5: the
    /// plan's retarget bound).
    pub max_delay: f64,
    /// The generator previews the adapted footholds (else the nominal ones, retimed: the
    /// pattern stays the nominal walk and the controller's capture-point feedback, its ZMP
    /// clamped in the adapted support, brings the robot back to it).
    pub preview_footholds: bool,
    /// With `preview_footholds`, re-base the pattern on the measured COM position and velocity
    /// (its ZMP kept) when a step is adapted.
    pub rebase: bool,
    /// The share of the stance sole's half length (half width) the ankle may use to absorb
    /// the DCM error before touchdown: a step is adapted only for an error that the centre of
    /// pressure this far from the sole centre cannot absorb (0: every error beyond the dead
    /// band).
    pub ankle_share: f64,
    /// The swing foot's fastest average speed to its new foothold [m/s]: a foothold lies
    /// within `max_speed` × the swing's time left of where the swing foot is.
    pub max_speed: f64,
}

impl Default for Stepping {
    fn default() -> Self {
        Self {
            region: StepBox {
                forward: 0.3,
                backward: 0.2,
                outward: 0.4,
                inward: 0.1,
            },
            weights: AdaptWeights::default(),
            dead_band: 0.01,
            threshold: 0.01,
            min_swing: 0.1,
            max_delay: 0.25,
            preview_footholds: true,
            rebase: true,
            ankle_share: 1.0,
            max_speed: 1.0,
        }
    }
}

impl Stepping {
    /// Checks the numbers; the message names the setting.
    pub fn validate(&self) -> Result<()> {
        let r = &self.region;
        for (name, x) in [
            ("stepping forward", r.forward),
            ("stepping backward", r.backward),
            ("stepping outward", r.outward),
            ("stepping inward", r.inward),
            ("stepping threshold", self.threshold),
            ("stepping min_swing", self.min_swing),
            ("stepping max_speed", self.max_speed),
            ("stepping weights foothold", self.weights.foothold),
            ("stepping weights offset", self.weights.offset),
        ] {
            if !(x.is_finite() && x > 0.0) {
                return Err(invalid!("{name} must be positive, got {x}"));
            }
        }
        for (name, x) in [
            ("stepping dead_band", self.dead_band),
            ("stepping weights timing", self.weights.timing),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(invalid!("{name} must be finite and ≥ 0, got {x}"));
            }
        }
        if !(self.ankle_share.is_finite() && (0.0..=1.0).contains(&self.ankle_share)) {
            return Err(invalid!(
                "stepping ankle_share must lie in [0, 1], got {}",
                self.ankle_share
            ));
        }
        if !(self.max_delay.is_finite() && (0.0..=0.5).contains(&self.max_delay)) {
            return Err(invalid!(
                "stepping max_delay must lie in [0, 0.5] (a share of the swing left), got {}",
                self.max_delay
            ));
        }
        if r.inward >= r.outward {
            return Err(invalid!(
                "stepping inward ({}) must be below outward ({}) [m]",
                r.inward,
                r.outward
            ));
        }
        Ok(())
    }
}

/// What the adaptation decided at one generator sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Adaptation {
    /// The footstep adapted (its index in the plan).
    pub footstep: usize,
    /// The adapter's choice.
    pub step: AdaptedStep,
    /// The touchdown [s] on the generator's grid.
    pub touchdown: f64,
    /// The replanned plan.
    pub plan: Plan,
    /// Why (logged as the replan's reason).
    pub reason: String,
}

/// The measured and the pattern's COM (x, y) [m] and velocities [m/s] at one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dcms {
    /// ξ of the robot [m].
    pub measured: [f64; 2],
    /// ξ of the pattern [m].
    pub pattern: [f64; 2],
}

/// The adaptation at time `t` [s] (a generator sample, period `gen_dt`) of `plan` for the DCMs
/// `dcm` with the pendulum's `omega` [1/s], the swing foot now at `swing_at` (x, y) [m]; none
/// when nothing is to change (double support, too little swing left, an error the ankle
/// absorbs or inside the dead band, a change under the threshold).
pub fn adaptation(
    settings: &Stepping,
    plan: &Plan,
    t: f64,
    gen_dt: f64,
    omega: f64,
    dcm: &Dcms,
    swing_at: [f64; 2],
) -> Result<Option<Adaptation>> {
    let phase = plan.phase_at(t);
    let Some(k) = phase.swinging else {
        return Ok(None);
    };
    let steps = plan.footsteps();
    let (swing, stance) = (&steps[k], &steps[k - 1]);
    let left = swing.touchdown - t;
    let error = [
        dcm.measured[0] - dcm.pattern[0],
        dcm.measured[1] - dcm.pattern[1],
    ];
    if left < settings.min_swing || error[0].hypot(error[1]) <= settings.dead_band {
        return Ok(None);
    }
    // the nominal step: the pattern's DCM run on to the touchdown about the stance ZMP
    let p = stance.position;
    let sigma = (omega * left).exp();
    // what the ankle absorbs: with the CoP d off the sole centre until touchdown the error
    // there shrinks by d (σ − 1), i.e. the error now by d (1 − 1/σ), per axis of the sole;
    // a step is adapted (to the whole error) only when the error is beyond that
    let (c, s) = (stance.yaw.cos(), stance.yaw.sin());
    let local = [c * error[0] + s * error[1], -s * error[0] + c * error[1]];
    let [length, width] = plan.params().sole_size();
    let reach = [0.5 * length, 0.5 * width].map(|h| settings.ankle_share * h * (1.0 - 1.0 / sigma));
    if local[0].abs() <= reach[0] && local[1].abs() <= reach[1] {
        return Ok(None);
    }
    let nominal = NominalStep {
        foothold: swing.position,
        remaining: left,
        offset: [0, 1].map(|a| p[a] + (dcm.pattern[a] - p[a]) * sigma - swing.position[a]),
    };
    let side = match swing.side {
        Side::Left => 1.0,
        Side::Right => -1.0,
    };
    // the step region, cut to what the swing foot reaches in the time left
    let reachable = {
        let r = settings.max_speed * left;
        let (ex, ey) = (swing_at[0] - p[0], swing_at[1] - p[1]);
        let (x, y) = (c * ex + s * ey, side * (-s * ex + c * ey));
        let cut = |lo: f64, hi: f64, at: f64| {
            let (a, b) = ((at - r).max(lo), (at + r).min(hi));
            if a <= b {
                (a, b)
            } else {
                let m = at.clamp(lo, hi);
                (m, m)
            }
        };
        let g = &settings.region;
        let (bx, fx) = cut(-g.backward, g.forward, x);
        let (iy, oy) = cut(g.inward, g.outward, y);
        StepBox {
            forward: fx,
            backward: -bx,
            outward: oy,
            inward: iy,
        }
    };
    let step = adapt_step(
        dcm.measured,
        p,
        p,
        stance.yaw,
        side,
        omega,
        &nominal,
        &reachable,
        (settings.min_swing, left * (1.0 + settings.max_delay)),
        &settings.weights,
    );
    // moved by whole generator periods within the bounds: the plan's length stays a whole
    // number of generator periods (its samples at both periods agree)
    let periods = |x: f64| (x - swing.touchdown) / gen_dt;
    let lo = (periods(t + settings.min_swing.min(left)) - 1e-9)
        .ceil()
        .min(0.0);
    let hi = (periods(t + 1.5 * left) + 1e-9).floor().max(0.0);
    let touchdown = swing.touchdown + periods(t + step.remaining).round().clamp(lo, hi) * gen_dt;
    let moved = [
        step.foothold[0] - swing.position[0],
        step.foothold[1] - swing.position[1],
    ];
    let retimed = touchdown - swing.touchdown;
    if moved[0].hypot(moved[1]) <= settings.threshold && retimed.abs() < 0.5 * gen_dt {
        return Ok(None);
    }
    let mut poses = vec![[step.foothold[0], step.foothold[1], swing.yaw]];
    poses.extend(steps[k + 1..].iter().map(|f| f.pose()));
    let new = plan.replanned(t, &poses, None, Some(touchdown), 0.0)?;
    let reason = format!(
        "step adaptation: {} foot by ({:+.0}, {:+.0}) mm, touchdown {:+.3} s (DCM error \
         ({:+.0}, {:+.0}) mm{})",
        swing.side.name(),
        1e3 * moved[0],
        1e3 * moved[1],
        retimed,
        1e3 * error[0],
        1e3 * error[1],
        if step.saturated { ", saturated" } else { "" }
    );
    Ok(Some(Adaptation {
        footstep: k,
        step,
        touchdown,
        plan: new,
        reason,
    }))
}

/// `rows` of a plan's known momentum (per generator sample) carried over to a plan whose
/// samples from `touchdown` (the old touchdown sample) on moved by `shift` samples, from sample
/// `start` on, `m` rows (the last held): before the earlier of the two touchdowns the old
/// rows, from the new one on the old rows `shift` back, and in between (a later touchdown) the
/// old swing's last row.
pub fn shifted_rows(
    rows: &[[f64; 2]],
    start: usize,
    touchdown: usize,
    shift: isize,
    m: usize,
) -> Vec<[f64; 2]> {
    let last = rows.last().copied().unwrap_or([0.0; 2]);
    let new_touchdown = touchdown as isize + shift;
    (start..start + m)
        .map(|j| {
            let j = j as isize;
            let old = if j < new_touchdown.min(touchdown as isize) {
                j
            } else if j >= new_touchdown {
                j - shift
            } else {
                touchdown as isize - 1
            };
            usize::try_from(old)
                .ok()
                .and_then(|i| rows.get(i).copied())
                .unwrap_or(last)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::PlanParams;

    fn plan() -> Plan {
        let params = PlanParams {
            single_support: 0.4,
            double_support: 0.1,
            start_duration: 1.0,
            end_duration: 1.0,
            swing_height: 0.05,
            foot_length: 0.2,
            foot_width: 0.1,
            step_width: 0.2,
            stride: 0.1,
        };
        let footholds: Vec<[f64; 3]> = (1..=4)
            .map(|i| {
                let y = if i % 2 == 1 { -0.1 } else { 0.1 };
                [0.1 * i as f64, y, 0.0]
            })
            .collect();
        Plan::from_footholds(
            [0.0, 0.1, 0.0],
            [0.0, -0.1, 0.0],
            Side::Right,
            &footholds,
            None,
            params,
        )
        .unwrap()
    }

    fn mid_swing(plan: &Plan) -> f64 {
        let s = &plan.footsteps()[2];
        0.5 * (s.liftoff.unwrap() + s.touchdown)
    }

    /// Where footstep 2's swing is half way.
    fn swing_at(plan: &Plan) -> [f64; 2] {
        let (from, to) = (plan.footsteps()[0].position, plan.footsteps()[2].position);
        [0.5 * (from[0] + to[0]), 0.5 * (from[1] + to[1])]
    }

    #[test]
    fn nothing_changes_on_the_pattern() {
        let (plan, settings) = (plan(), Stepping::default());
        let t = mid_swing(&plan);
        let dcm = Dcms {
            measured: [0.05, -0.02],
            pattern: [0.05, -0.02],
        };
        assert!(
            adaptation(&settings, &plan, t, 0.005, 3.5, &dcm, swing_at(&plan))
                .unwrap()
                .is_none()
        );
        // in double support neither
        let ds = plan.footsteps()[2].touchdown + 0.01;
        let pushed = Dcms {
            measured: [0.2, 0.0],
            pattern: [0.05, 0.0],
        };
        assert!(
            adaptation(&settings, &plan, ds, 0.005, 3.5, &pushed, swing_at(&plan))
                .unwrap()
                .is_none()
        );
    }

    #[test]
    fn a_forward_push_moves_the_foothold_forward_and_keeps_later_steps() {
        let (plan, settings) = (plan(), Stepping::default());
        let t = (mid_swing(&plan) / 0.005).round() * 0.005;
        // the sole's half length absorbs 100 mm × (1 − 1/σ) ≈ 50 mm of it: 40 mm is the ankle's
        let ankle = Dcms {
            measured: [0.09, 0.05],
            pattern: [0.05, 0.05],
        };
        assert!(
            adaptation(&settings, &plan, t, 0.005, 3.5, &ankle, swing_at(&plan))
                .unwrap()
                .is_none()
        );
        let dcm = Dcms {
            measured: [0.13, 0.05],
            pattern: [0.05, 0.05],
        };
        let a = adaptation(&settings, &plan, t, 0.005, 3.5, &dcm, swing_at(&plan))
            .unwrap()
            .expect("an 80 mm DCM error is adapted");
        let old = &plan.footsteps()[a.footstep];
        let new = &a.plan.footsteps()[a.footstep];
        assert!(new.position[0] > old.position[0] + 0.02, "{new:?}");
        assert!((a.touchdown / 0.005 - (a.touchdown / 0.005).round()).abs() < 1e-9);
        // later footholds kept, their times shifted with the touchdown
        let shift = new.touchdown - old.touchdown;
        for (o, n) in plan.footsteps()[a.footstep + 1..]
            .iter()
            .zip(&a.plan.footsteps()[a.footstep + 1..])
        {
            assert_eq!(o.position, n.position);
            assert!((n.touchdown - o.touchdown - shift).abs() < 1e-9);
        }
        assert!(
            a.reason.starts_with("step adaptation: right foot"),
            "{}",
            a.reason
        );
    }

    #[test]
    fn a_push_towards_the_stance_foot_stops_at_the_inward_limit() {
        let (plan, settings) = (plan(), Stepping::default());
        let t = (mid_swing(&plan) / 0.005).round() * 0.005;
        // footstep 2 is the right foot (the left stands at y = 0.1): pushed towards +y
        let dcm = Dcms {
            measured: [0.05, 0.25],
            pattern: [0.05, 0.05],
        };
        let a = adaptation(&settings, &plan, t, 0.005, 3.5, &dcm, swing_at(&plan))
            .unwrap()
            .unwrap();
        let stance = plan.footsteps()[a.footstep - 1].position;
        let y = stance[1] - a.plan.footsteps()[a.footstep].position[1];
        assert!((y - settings.region.inward).abs() < 1e-9, "{y}");
        assert!(a.step.saturated);
    }

    #[test]
    fn adapted_plans_stay_whole_generator_periods_long() {
        let (plan, settings) = (plan(), Stepping::default());
        let swing = &plan.footsteps()[2];
        let (lift, land) = (swing.liftoff.unwrap(), swing.touchdown);
        let mut adapted = 0;
        for i in 0..40 {
            // times through the swing, errors in every direction and size
            let t = ((lift + (land - lift) * (0.05 + 0.02 * i as f64)) / 0.005).round() * 0.005;
            let angle = 0.7 * i as f64;
            let size = 0.05 + 0.01 * (i % 7) as f64;
            let dcm = Dcms {
                measured: [0.05 + size * angle.cos(), 0.05 + size * angle.sin()],
                pattern: [0.05, 0.05],
            };
            if let Some(a) =
                adaptation(&settings, &plan, t, 0.005, 3.5, &dcm, swing_at(&plan)).unwrap()
            {
                adapted += 1;
                let (coarse, fine) = (
                    a.plan.samples(0.005).unwrap(),
                    a.plan.samples(0.001).unwrap(),
                );
                assert_eq!(5 * coarse, fine, "t = {t}, touchdown {}", a.touchdown);
                let shift = (a.touchdown - land) / 0.005;
                assert!((shift - shift.round()).abs() < 1e-9, "{shift}");
            }
        }
        assert!(adapted > 10, "{adapted}");
    }

    #[test]
    fn shifted_rows_follow_the_touchdown() {
        let rows: Vec<[f64; 2]> = (0..10).map(|i| [i as f64, 0.0]).collect();
        // touchdown at 6 moved 2 earlier: samples from 4 on are the old ones from 6 on
        let r = shifted_rows(&rows, 2, 6, -2, 6);
        assert_eq!(
            r.iter().map(|x| x[0]).collect::<Vec<_>>(),
            [2.0, 3.0, 6.0, 7.0, 8.0, 9.0]
        );
        // moved 2 later: samples 6, 7 hold the swing's last (5), then 8… are the old 6…
        let r = shifted_rows(&rows, 5, 6, 2, 5);
        assert_eq!(
            r.iter().map(|x| x[0]).collect::<Vec<_>>(),
            [5.0, 5.0, 5.0, 6.0, 7.0]
        );
    }

    #[test]
    fn bad_settings_are_named() {
        let mut s = Stepping::default();
        s.region.inward = 0.5;
        assert!(s.validate().unwrap_err().to_string().contains("inward"));
        let s = Stepping {
            max_delay: 0.7,
            ..Default::default()
        };
        assert!(s.validate().unwrap_err().to_string().contains("max_delay"));
    }
}
