//! The ZMP reference: its knots from the footholds, and linear interpolation between them
//! (numpy's `interp`, operation for operation).

use super::{Footstep, PlanParams, EPS_T};

fn midpoint(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])]
}

/// Knots being laid, times strictly increasing (by more than [`EPS_T`]).
struct Knots(Vec<(f64, [f64; 2])>);

impl Knots {
    fn last_time(&self) -> f64 {
        self.0[self.0.len() - 1].0
    }

    /// A knot at `t`; at the same instant as the last one (within [`EPS_T`]) the later value
    /// holds from there on.
    fn add(&mut self, t: f64, p: [f64; 2]) {
        if t > self.last_time() + EPS_T {
            self.0.push((t, p));
        } else {
            let last = self.0.len() - 1;
            self.0[last].1 = p;
        }
    }
}

/// Knots (time [s], ZMP [m]) of the reference, times strictly increasing; the plan's module
/// docs give the shape.
pub(super) fn knots(footsteps: &[Footstep], params: &PlanParams) -> Vec<(f64, [f64; 2])> {
    let ds = params.double_support;
    let pos = |k: usize| footsteps[k].position;
    let mut knots = Knots(vec![(0.0, midpoint(pos(0), pos(1)))]);
    let last = footsteps.len() - 1;
    for k in 2..=last {
        let landed = if k > 2 {
            footsteps[k - 1].touchdown
        } else {
            0.0
        };
        let lift = footsteps[k].liftoff_or_nan();
        let stop = k == 2 || lift - landed > 2.0 * ds + EPS_T;
        if stop {
            // at the stance centre, then to the support foot over the last double support
            let mid = midpoint(pos(k - 2), pos(k - 1));
            if k > 2 {
                knots.add(landed + ds, mid);
            }
            knots.add((lift - ds.min(lift)).max(knots.last_time()), mid);
        }
        knots.add(lift, pos(k - 1));
        knots.add(footsteps[k].touchdown, pos(k - 1));
    }
    if last >= 2 {
        knots.add(
            footsteps[last].touchdown + ds,
            midpoint(pos(last - 1), pos(last)),
        );
    }
    knots.0
}

/// The piecewise-linear curve through `knots` at `t`, held before the first and after the last
/// knot: numpy's `interp` (same cases, same operations, so the same bits).
pub(super) fn interpolate(knots: &[(f64, [f64; 2])], t: f64) -> [f64; 2] {
    if t.is_nan() {
        return [t; 2];
    }
    if t < knots[0].0 {
        return knots[0].1;
    }
    // the last knot at or before t
    between(knots, knots.partition_point(|k| k.0 <= t) - 1, t)
}

/// [`interpolate`] at increasing times `t`, the knot found by walking on from the last one.
pub(super) fn sample(
    knots: &[(f64, [f64; 2])],
    t: impl Iterator<Item = f64>,
    out: &mut Vec<[f64; 2]>,
) {
    let mut j = 0;
    for t in t {
        if t.is_nan() || t < knots[0].0 {
            out.push(interpolate(knots, t));
            continue;
        }
        if knots[j].0 > t {
            j = 0; // not increasing: start over
        }
        while j + 1 < knots.len() && knots[j + 1].0 <= t {
            j += 1;
        }
        out.push(between(knots, j, t));
    }
}

/// The curve at `t` from knot `j`, the last at or before `t`.
fn between(knots: &[(f64, [f64; 2])], j: usize, t: f64) -> [f64; 2] {
    let n = knots.len();
    if j == n - 1 || knots[j].0 == t {
        return knots[j].1;
    }
    let (t0, p0) = knots[j];
    let (t1, p1) = knots[j + 1];
    [0, 1].map(|a| {
        let slope = (p1[a] - p0[a]) / (t1 - t0);
        slope * (t - t0) + p0[a]
    })
}
