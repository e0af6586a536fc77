//! The plan's curves checked against their definitions: knots of the ZMP reference, the
//! reference inside the support polygon, swings whose velocity and acceleration are the
//! derivatives of their position (retargeted ones too, continuous at the retarget), sampling
//! equal to pointwise evaluation, and the errors of bad plans and replans.

use super::*;
use crate::error::Error;

/// The paper's walk: 9 steps of 0.15 m, 0.85 + 0.15 s, 1 s standing at either end.
fn params() -> PlanParams {
    PlanParams {
        single_support: 0.85,
        double_support: 0.15,
        start_duration: 1.0,
        end_duration: 1.0,
        swing_height: 0.04,
        foot_length: 0.14,
        foot_width: 0.08,
        step_width: 0.12,
        stride: 0.15,
    }
}

fn paper() -> Plan {
    let footholds: Vec<[f64; 3]> = (1..=9)
        .map(|i| {
            let side = if i % 2 == 1 { -1.0 } else { 1.0 };
            [0.15 * i as f64, 0.06 * side, 0.0]
        })
        .collect();
    Plan::from_footholds(
        [0.0, 0.06, 0.0],
        [0.0, -0.06, 0.0],
        Side::Right,
        &footholds,
        None,
        params(),
    )
    .expect("the paper's walk")
}

/// The paper's walk retargeted at 2.4 s (footstep 3 in the air), its touchdown brought to
/// 2.7 s, then again at 2.55 s.
fn retargeted() -> Plan {
    let plan = paper();
    let once = plan
        .replanned(
            2.4,
            &[[0.35, 0.1, 0.3], [0.5, -0.02, 0.3]],
            None,
            Some(2.7),
            0.0,
        )
        .expect("a retarget");
    once.replanned(
        2.55,
        &[[0.32, 0.12, 0.4], [0.5, 0.0, 0.4]],
        None,
        Some(2.75),
        0.0,
    )
    .expect("a second retarget")
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn the_paper_walk_has_its_timing() {
    let plan = paper();
    assert_eq!(plan.n_steps(), 9);
    assert!(close(plan.duration(), 11.0, 1e-12));
    assert_eq!(plan.samples(0.005).unwrap(), 2200);
    assert_eq!(plan.samples(0.001).unwrap(), 11_000);
    let s = plan.footsteps();
    assert_eq!(s[2].side, Side::Right);
    assert!(close(s[2].liftoff.unwrap(), 1.0, 0.0));
    assert!(close(s[10].touchdown, 9.85, 1e-12));
    assert_eq!(
        plan.phase_at(1.5),
        Phase {
            newest: 1,
            swinging: Some(2)
        }
    );
    assert_eq!(
        plan.phase_at(1.9),
        Phase {
            newest: 2,
            swinging: None
        }
    );
    assert_eq!(plan.support_at(1.5), Support::Single(Side::Left));
    assert_eq!(plan.phase_at(-1.0).newest, 1);
    assert_eq!(plan.phase_at(100.0).newest, 10);
}

#[test]
fn the_zmp_reference_has_kajitas_knots_and_stays_in_the_support() {
    let plan = paper();
    let s = plan.footsteps();
    assert_eq!(plan.zmp_at(0.0), [0.0, 0.0]);
    assert_eq!(plan.zmp_at(0.5), [0.0, 0.0]); // resting before the shift
    assert_eq!(plan.zmp_at(1.0), s[1].position); // on the first support foot at lift-off
    assert_eq!(plan.zmp_at(1.5), s[1].position);
    let mid = plan.zmp_at(1.85 + 0.075); // half-way through the transfer
    assert!(
        close(mid[0], 0.075, 1e-12) && close(mid[1], 0.0, 1e-12),
        "{mid:?}"
    );
    let end = plan.zmp_at(10.5);
    assert!(close(
        end[0],
        0.5 * (s[9].position[0] + s[10].position[0]),
        1e-15
    ));
    let dt = 0.005;
    let zmp = plan.zmp_reference(dt, 0).unwrap();
    for (k, p) in zmp.iter().enumerate() {
        let t = k as f64 * dt;
        let margin = plan.support_polygon(t).edge_distance(*p);
        assert!(
            margin >= -1e-12,
            "ZMP {p:?} outside the support at {t} s ({margin})"
        );
    }
    let hop = 0.15_f64.hypot(0.12);
    for w in zmp.windows(2) {
        let jump = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        assert!(jump <= hop * dt / 0.15 * (1.0 + 1e-9), "{jump}");
    }
    for (k, p) in zmp.iter().enumerate() {
        assert_eq!(*p, plan.zmp_at(k as f64 * dt), "sampled as evaluated, {k}");
    }
    let tail = plan.zmp_reference(dt, 2000).unwrap();
    assert_eq!(&zmp[2000..], &tail[..]);
    assert!(plan.zmp_reference(dt, 2200).unwrap().is_empty());
}

#[test]
fn a_long_double_support_is_a_stop() {
    let plan = paper();
    let mut steps = plan.footsteps().to_vec();
    for f in steps.iter_mut().skip(5) {
        f.touchdown += 1.2;
        f.liftoff = f.liftoff.map(|lo| lo + 1.2);
    }
    let stop = Plan::new(steps, Vec::new(), params()).unwrap();
    let s = stop.footsteps();
    let mid = [0.5 * (s[3].position[0] + s[4].position[0]), 0.0];
    for t in [4.0, 4.5, 5.05] {
        let p = stop.zmp_at(t);
        assert!(
            close(p[0], mid[0], 1e-15) && close(p[1], mid[1], 1e-15),
            "{t}: {p:?}"
        );
    }
    assert_eq!(stop.zmp_at(5.2), s[4].position); // back on the support foot at lift-off
    assert!(close(stop.duration(), 12.2, 1e-12));
}

/// Central differences of the sole of `side` about `t`: (velocity, acceleration) of x, y, z
/// and yaw.
fn differences(plan: &Plan, side: Side, t: f64) -> ([f64; 4], [f64; 4]) {
    let h = 1e-5;
    let get = |t: f64| {
        let f = plan.foot_at(side, t);
        [f.position[0], f.position[1], f.position[2], f.yaw]
    };
    let (a, b, c) = (get(t - h), get(t), get(t + h));
    (
        [0, 1, 2, 3].map(|i| (c[i] - a[i]) / (2.0 * h)),
        [0, 1, 2, 3].map(|i| (c[i] - 2.0 * b[i] + a[i]) / (h * h)),
    )
}

#[test]
fn swings_have_the_derivatives_of_their_position() {
    for plan in [paper(), retargeted()] {
        for side in [Side::Left, Side::Right] {
            let mut t = 1.003;
            while t < 4.0 {
                let f = plan.foot_at(side, t);
                let near_edge = [1.0, 1.85, 2.0, 2.4, 2.55, 2.75, 2.85, 2.9, 3.0, 3.75, 3.85]
                    .iter()
                    .any(|e| (t - e).abs() < 1e-3);
                if !f.contact && !near_edge {
                    let (v, a) = differences(&plan, side, t);
                    let got_v = [f.velocity[0], f.velocity[1], f.velocity[2], f.yaw_rate];
                    let got_a = [
                        f.acceleration[0],
                        f.acceleration[1],
                        f.acceleration[2],
                        f.yaw_acc,
                    ];
                    for i in 0..4 {
                        assert!(close(got_v[i], v[i], 1e-6), "{t} {i}: {got_v:?} vs {v:?}");
                        assert!(close(got_a[i], a[i], 2e-3), "{t} {i}: {got_a:?} vs {a:?}");
                    }
                }
                t += 0.0101;
            }
        }
    }
}

#[test]
fn a_retargeted_swing_is_continuous_and_lands_at_rest_on_its_new_foothold() {
    let old = paper();
    let new = retargeted();
    assert_eq!(new.retargets().len(), 2);
    for t_r in [2.4, 2.55] {
        let (a, b) = (
            new.foot_at(Side::Left, t_r - 1e-9),
            new.foot_at(Side::Left, t_r + 1e-9),
        );
        for i in 0..3 {
            assert!(close(a.position[i], b.position[i], 1e-8));
            assert!(close(a.velocity[i], b.velocity[i], 1e-6));
            assert!(close(a.acceleration[i], b.acceleration[i], 1e-5));
        }
        assert!(close(a.yaw_rate, b.yaw_rate, 1e-6));
    }
    // before the first retarget: the old swing
    assert_eq!(old.foot_at(Side::Left, 2.3), new.foot_at(Side::Left, 2.3));
    // lands at 2.75 s on the second retarget's foothold, at rest
    let before = new.foot_at(Side::Left, 2.75 - 2e-9);
    assert!(!before.contact);
    assert!(before.velocity.iter().all(|v| v.abs() < 1e-6), "{before:?}");
    let landed = new.foot_at(Side::Left, 2.75);
    assert!(landed.contact);
    assert_eq!(landed.position, [0.32, 0.12, 0.0]);
    assert_eq!(landed.yaw, 0.4);
    let end = new.foot_at(Side::Left, 2.75 - 1e-6);
    assert!(close(end.position[0], 0.32, 1e-9) && close(end.position[2], 0.0, 1e-9));
}

#[test]
fn sampling_is_pointwise_evaluation() {
    let plan = retargeted();
    let dt = 0.001;
    let feet = plan.feet(dt, 0).unwrap();
    let from = plan.feet(dt, 2345).unwrap();
    for (i, side) in [Side::Left, Side::Right].into_iter().enumerate() {
        assert_eq!(feet[i].len(), plan.samples(dt).unwrap());
        for k in (0..feet[i].len()).step_by(7) {
            assert_eq!(feet[i].state(k), plan.foot_at(side, k as f64 * dt), "{k}");
        }
        assert_eq!(from[i].position[..], feet[i].position[2345..]);
        feet[i].check(side.name(), feet[i].len()).unwrap();
    }
    let phases = plan.phases(dt, 0).unwrap();
    for (k, phase) in phases.iter().enumerate() {
        let single = feet[0].contact[k] != feet[1].contact[k];
        assert_eq!(*phase != Support::Double, single, "{k}");
    }
}

#[test]
fn support_polygons_at_once_are_those_one_at_a_time() {
    let plan = retargeted();
    let t: Vec<f64> = (0..4000).map(|k| -0.5 + k as f64 * 0.003).collect();
    let (table, index) = plan.support_polygons(&t);
    assert!(table.len() <= 2 * plan.n_steps() + 3, "{}", table.len());
    for (k, &time) in t.iter().enumerate() {
        assert_eq!(
            table[index[k]].vertices(),
            plan.support_polygon(time).vertices()
        );
    }
    let single = plan.support_polygon(1.5);
    assert_eq!(single.vertices().len(), 4);
    assert!(close(single.edge_distance([0.0, 0.06]), 0.04, 1e-15)); // the left sole
}

#[test]
fn a_replan_keeps_what_stands_and_names_what_it_cannot_take() {
    let plan = paper();
    // standing between steps: the next step lifts off as planned
    let stance = plan.stance_at(1.9, 0.0);
    assert_eq!((stance.keep, stance.swinging, stance.support), (3, None, 2));
    assert_eq!(stance.next_side, Side::Left);
    assert!(close(stance.liftoff, 2.0, 1e-12));
    // a swing with too little left lands as planned
    let late = plan.stance_at(2.8, 0.1);
    assert_eq!(
        (late.keep, late.swinging, late.next_side),
        (4, None, Side::Right)
    );
    let new = plan
        .replanned(1.9, &[[0.4, 0.06, 0.0]], None, None, 0.0)
        .unwrap();
    assert_eq!(new.n_steps(), 2);
    assert_eq!(&new.footsteps()[..3], &plan.footsteps()[..3]);
    assert!(close(new.duration(), 2.85 + 0.15 + 1.0, 1e-12));
    // at rest at the end: a new start phase first
    let end = plan.stance_at(10.5, 0.0);
    assert!(close(end.liftoff, 11.5, 1e-12));
    let replan = |t: f64, poses: &[[f64; 3]], sides: Option<&[Side]>, touchdown| match plan
        .replanned(t, poses, sides, touchdown, 0.0)
    {
        Err(Error::Replan(m)) => m,
        other => panic!("expected a replan error, got {other:?}"),
    };
    assert!(replan(-0.1, &[], None, None).contains("outside the plan"));
    assert!(replan(1.2, &[[0.1, f64::NAN, 0.0]], None, None).contains("must be finite"));
    assert!(replan(1.2, &[[0.1, 0.0, 0.0]], Some(&[Side::Left]), None).contains("alternate"));
    assert!(replan(2.4, &[[0.3, 0.06, 0.0]], None, Some(5.0)).contains("can move to"));
    assert!(replan(2.4, &[], None, None).contains("needs a foothold"));
    assert!(replan(1.9, &[[0.3, 0.06, 0.0]], None, Some(2.5)).contains("no swing"));
    let moved = retargeted();
    assert!(matches!(
        moved.replanned(2.5, &[[0.3, 0.1, 0.0]], None, None, 0.0),
        Err(Error::Replan(m)) if m.contains("forward in time")
    ));
}

#[test]
fn bad_plans_and_periods_are_refused_with_their_reason() {
    let plan = paper();
    let message = |r: Result<usize>| match r {
        Err(Error::InvalidArgument(m)) => m,
        other => panic!("expected an invalid argument, got {other:?}"),
    };
    assert!(message(plan.samples(0.2)).contains("shortest phase (double_support = 0.15 s)"));
    assert!(message(plan.samples(0.0)).contains("dt must be positive"));
    assert!(message(plan.samples(f64::NAN)).contains("dt must be positive"));
    assert!(message(plan.samples(1e-7)).contains("at most 50000000 samples"));
    assert!(plan.zmp_reference(0.005, 2201).is_err());
    let steps = plan.footsteps().to_vec();
    let refused = |steps: Vec<Footstep>, params: PlanParams| match Plan::new(steps, vec![], params)
    {
        Err(Error::InvalidArgument(m)) => m,
        other => panic!("expected an invalid argument, got {other:?}"),
    };
    let mut same_side = steps.clone();
    same_side[3].side = same_side[2].side;
    assert!(refused(same_side, params()).contains("alternate"));
    let mut backwards = steps.clone();
    backwards[4].liftoff = Some(backwards[4].touchdown + 0.1);
    assert!(refused(backwards, params()).contains("lift off before it touches down"));
    let mut nan = steps.clone();
    nan[5].yaw = f64::NAN;
    assert!(refused(nan, params()).contains("footstep 5"));
    assert!(refused(steps[..1].to_vec(), params()).contains("two initial feet"));
    let mut p = params();
    p.swing_height = 0.0;
    assert!(refused(steps.clone(), p).contains("swing_height must be positive"));
    let r = Retarget {
        footstep: 3,
        at: 0.5,
        position: [0.0; 2],
        yaw: 0.0,
        touchdown: 2.85,
    };
    assert!(matches!(
        Plan::new(steps, vec![r], params()),
        Err(Error::InvalidArgument(m)) if m.contains("in the air")
    ));
}
