//! Replanning inside the closed loop: at each generator sample a [`Replanner`] sees the walk's
//! state ([`WalkState`]: the measured COM and its velocity, the pattern state) and may hand back
//! a new tail of the plan ([`PlanTail`]): the ZMP reference (and known momentum) from a
//! generator sample on, the sole trajectories from the matching simulator step on. The loop
//! splices it into its plan ([`WalkPlan::splice`]) and the generator takes it through
//! `replace` (then `truncate`), so its state — the COM, the HAM and the error sum — goes on
//! unchanged: the pattern stays continuous, only what it previews changes. A tail may also
//! re-base the pattern state (capture-point stepping: the pattern restarts from where the robot
//! is). Every replan is logged ([`ReplanEvent`]).

use std::sync::Arc;

use super::plan::{FootPlan, WalkPlan};
use crate::error::Result;
use crate::invalid;

/// What a replanner sees, at generator sample `sample` before the generator consumes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkState<'a> {
    /// The generator sample about to be consumed, k.
    pub sample: usize,
    /// Its time k · Δt [s] (the simulator's time: the start of step k · ratio).
    pub time: f64,
    /// Measured COM [m].
    pub com: [f64; 3],
    /// Measured COM velocity [m/s].
    pub com_velocity: [f64; 3],
    /// The ZMP measured in the last simulator step [m] (NaN without contact).
    pub zmp: [f64; 2],
    /// The pattern state X(k), (nx,).
    pub pattern: &'a [f64],
    /// The generator's error sum [m].
    pub error_sum: [f64; 2],
    /// Control (simulator) steps per generator sample.
    pub ratio: usize,
    /// Control period [s].
    pub dt: f64,
    /// Generator period [s].
    pub gen_dt: f64,
}

/// A new tail of the plan from generator sample `start` on (M samples).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlanTail {
    /// First generator sample replaced: at least the sample about to be consumed (earlier is
    /// the past), at most the plan's length (no gap).
    pub start: usize,
    /// ZMP reference, (M, 2) [m].
    pub zmp_ref: Vec<[f64; 2]>,
    /// Known ZMP offset, (M, 2) [m]; required when the plan has one.
    pub zmp_offset: Option<Vec<[f64; 2]>>,
    /// Known HAM, (M, 2); required when the plan has one.
    pub ham_known: Option<Vec<[f64; 2]>>,
    /// Its rate, (M, 2); required when the plan has one.
    pub ham_known_rate: Option<Vec<[f64; 2]>>,
    /// Left and right soles from simulator step `start · ratio` on, M · ratio samples.
    pub feet: [FootPlan; 2],
    /// A new pattern state X for sample `start` (which must then be the sample about to be
    /// consumed), or none to keep the generator's.
    pub state: Option<Vec<f64>>,
    /// Why (logged).
    pub reason: String,
    /// The footstep plan the tail was sampled from (from its `start`), if any: the walk's
    /// step adaptation adapts it.
    pub footsteps: Option<Arc<crate::plan::Plan>>,
}

/// One replan taken by the loop.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplanEvent {
    /// Time of the generator sample it took effect at [s].
    pub time: f64,
    /// That sample.
    pub sample: usize,
    /// First sample replaced.
    pub start: usize,
    /// Whether the pattern state was re-based.
    pub rebased: bool,
    /// Why.
    pub reason: String,
}

/// Called by the loop at every generator sample.
pub trait Replanner {
    /// Replans for the walk in `state`, best first; none keeps the plan. The loop hands them
    /// to [`super::Walker::replan`] in turn and takes the first it accepts: a single one that
    /// it refuses is an error of the walk, several that it all refuses leave the plan as it is.
    fn replan(&mut self, state: &WalkState<'_>) -> Result<Vec<PlanTail>>;

    /// Told which of the replans of the last call the walker took.
    fn accepted(&mut self, _index: usize) {}
}

impl<F> Replanner for F
where
    F: FnMut(&WalkState<'_>) -> Result<Option<PlanTail>>,
{
    fn replan(&mut self, state: &WalkState<'_>) -> Result<Vec<PlanTail>> {
        Ok(self(state)?.into_iter().collect())
    }
}

fn rows_ok(name: &str, rows: &[[f64; 2]], m: usize) -> Result<()> {
    if rows.len() != m {
        return Err(invalid!(
            "the replan's {name} must have {m} samples (as zmp_ref), got {}",
            rows.len()
        ));
    }
    if rows.iter().flatten().any(|x| !x.is_finite()) {
        return Err(invalid!("the replan's {name} contains NaN or Inf"));
    }
    Ok(())
}

fn splice_rows(
    name: &str,
    plan: &mut Option<Vec<[f64; 2]>>,
    tail: Option<Vec<[f64; 2]>>,
    start: usize,
    m: usize,
) -> Result<()> {
    match (plan.as_mut(), tail) {
        (Some(rows), Some(new)) => {
            rows_ok(name, &new, m)?;
            rows.truncate(start);
            rows.extend(new);
        }
        (None, Some(new)) => {
            rows_ok(name, &new, m)?;
            let mut rows = vec![[0.0; 2]; start];
            rows.extend(new);
            *plan = Some(rows);
        }
        (Some(_), None) => {
            return Err(invalid!(
                "the plan has a known {name}: the replan must give it too (the known momentum \
                 of the new footsteps)"
            ))
        }
        (None, None) => {}
    }
    Ok(())
}

impl WalkPlan {
    /// Replaces everything from generator sample `tail.start` on with `tail`, checked against
    /// the sample about to be consumed (`current`) and `ratio` simulator steps per sample.
    pub fn splice(
        &mut self,
        tail: PlanTail,
        current: usize,
        ratio: usize,
        nx: usize,
    ) -> Result<()> {
        let start = tail.start;
        if start < current {
            return Err(invalid!(
                "a replan into the past: it starts at generator sample {start} but the walk is at \
                 sample {current} (a replan takes effect from the sample about to be consumed on)"
            ));
        }
        if start > self.len() {
            return Err(invalid!(
                "a replan from sample {start} would leave a gap after the plan's {} samples",
                self.len()
            ));
        }
        let m = tail.zmp_ref.len();
        if start + m < 2 || m == 0 {
            return Err(invalid!("a replan needs at least one ZMP reference sample"));
        }
        rows_ok("zmp_ref", &tail.zmp_ref, m)?;
        for (i, name) in [(0, "left"), (1, "right")] {
            tail.feet[i].check(&format!("replan's {name}"), m * ratio)?;
        }
        if let Some(x) = &tail.state {
            if start != current {
                return Err(invalid!(
                    "a replan that re-bases the pattern must start at the sample about to be \
                     consumed ({current}), got {start}"
                ));
            }
            if x.len() != nx || x.iter().any(|v| !v.is_finite()) {
                return Err(invalid!(
                    "the replan's pattern state must have {nx} finite entries, got {}",
                    x.len()
                ));
            }
        }
        for (name, has, given) in [
            (
                "zmp_offset",
                self.zmp_offset.is_some(),
                tail.zmp_offset.is_some(),
            ),
            (
                "ham_known",
                self.ham_known.is_some(),
                tail.ham_known.is_some(),
            ),
            (
                "ham_known_rate",
                self.ham_known_rate.is_some(),
                tail.ham_known_rate.is_some(),
            ),
        ] {
            if has && !given {
                return Err(invalid!(
                    "the plan has a known {name}: the replan must give it too (the known \
                     momentum of the new footsteps)"
                ));
            }
        }
        for rows in [&tail.zmp_offset, &tail.ham_known, &tail.ham_known_rate]
            .into_iter()
            .flatten()
        {
            rows_ok("known momentum", rows, m)?;
        }
        splice_rows(
            "zmp_offset",
            &mut self.zmp_offset,
            tail.zmp_offset,
            start,
            m,
        )?;
        splice_rows("ham_known", &mut self.ham_known, tail.ham_known, start, m)?;
        splice_rows(
            "ham_known_rate",
            &mut self.ham_known_rate,
            tail.ham_known_rate,
            start,
            m,
        )?;
        self.zmp_ref.truncate(start);
        self.zmp_ref.extend(tail.zmp_ref);
        let [left, right] = tail.feet;
        for (foot, new) in self.feet.iter_mut().zip([left, right]) {
            let s = start * ratio;
            foot.position.truncate(s);
            foot.position.extend(new.position);
            foot.velocity.truncate(s);
            foot.velocity.extend(new.velocity);
            foot.acceleration.truncate(s);
            foot.acceleration.extend(new.acceleration);
            foot.yaw.truncate(s);
            foot.yaw.extend(new.yaw);
            foot.yaw_rate.truncate(s);
            foot.yaw_rate.extend(new.yaw_rate);
            foot.yaw_acc.truncate(s);
            foot.yaw_acc.extend(new.yaw_acc);
            foot.contact.truncate(s);
            foot.contact.extend(new.contact);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn foot(n: usize, x: f64) -> FootPlan {
        FootPlan {
            position: vec![[x, 0.0, 0.0]; n],
            velocity: vec![[0.0; 3]; n],
            acceleration: vec![[0.0; 3]; n],
            yaw: vec![0.0; n],
            yaw_rate: vec![0.0; n],
            yaw_acc: vec![0.0; n],
            contact: vec![true; n],
        }
    }

    fn plan(n: usize, ratio: usize) -> WalkPlan {
        WalkPlan {
            zmp_ref: vec![[0.0; 2]; n],
            feet: [foot(n * ratio, 0.0), foot(n * ratio, 0.0)],
            com_height: 0.3,
            ..Default::default()
        }
    }

    fn tail(start: usize, m: usize, ratio: usize) -> PlanTail {
        PlanTail {
            start,
            zmp_ref: vec![[1.0, 0.0]; m],
            feet: [foot(m * ratio, 1.0), foot(m * ratio, 1.0)],
            reason: "test".into(),
            ..Default::default()
        }
    }

    #[test]
    fn a_tail_replaces_the_future_and_keeps_the_past() {
        let mut p = plan(10, 2);
        p.splice(tail(4, 8, 2), 3, 2, 6).unwrap();
        assert_eq!(p.len(), 12);
        assert_eq!(p.zmp_ref[3], [0.0, 0.0]);
        assert_eq!(p.zmp_ref[4], [1.0, 0.0]);
        assert_eq!(p.feet[0].position.len(), 24);
        assert_eq!(p.feet[0].position[7][0], 0.0);
        assert_eq!(p.feet[0].position[8][0], 1.0);
        p.check(2).unwrap();
    }

    #[test]
    fn the_past_a_gap_and_missing_momentum_are_refused() {
        let mut p = plan(10, 2);
        let e = p.splice(tail(2, 4, 2), 3, 2, 6).unwrap_err().to_string();
        assert!(e.contains("into the past"), "{e}");
        let e = p.splice(tail(11, 4, 2), 3, 2, 6).unwrap_err().to_string();
        assert!(e.contains("gap"), "{e}");
        p.zmp_offset = Some(vec![[0.0; 2]; 10]);
        let e = p.splice(tail(4, 4, 2), 3, 2, 6).unwrap_err().to_string();
        assert!(e.contains("zmp_offset"), "{e}");
        let mut t = tail(4, 4, 2);
        t.feet[1].yaw.pop();
        let e = plan(10, 2).splice(t, 3, 2, 6).unwrap_err().to_string();
        assert!(e.contains("right"), "{e}");
        let mut t = tail(4, 4, 2);
        t.state = Some(vec![0.0; 6]);
        let e = plan(10, 2).splice(t, 3, 2, 6).unwrap_err().to_string();
        assert!(e.contains("re-bases"), "{e}");
    }
}
