//! The curves of a plan (`cargo bench --bench plan`): the paper's 11 s walk (9 steps) sampled
//! at 1 ms — what a walk samples once at its start, and a replan for its tail.
//!
//! * `feet/11s_1ms`: both soles (position, velocity, acceleration, yaw, rates, contact), 11,000
//!   samples each.
//! * `feet_into/11s_1ms_reused`: the same into buffers kept from the last call (no allocation:
//!   what a walker re-sampling its plan at a replan pays; the fresh allocation above page-faults
//!   ~3.7 MB on every call).
//! * `feet/5s_1ms_retargeted`: a walk replanned at 2.4 s and 2.55 s to two more steps (4.9 s),
//!   its second swing retargeted twice mid-air (the re-timed, corrected swing evaluated through
//!   both retargets).
//! * `zmp_reference/11s_1ms`: the ZMP reference, 11,000 samples.
//! * `foot_at/one_tick`: one sole at one time (what a per-tick evaluation costs).
//!
//! The numpy implementation these replaced (tests/reference_plans.py) is timed beside them by
//! `python benches/compare_plan.py`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use gzmp::plan::{Plan, PlanParams, Side};

fn paper() -> Plan {
    let params = PlanParams {
        single_support: 0.85,
        double_support: 0.15,
        start_duration: 1.0,
        end_duration: 1.0,
        swing_height: 0.04,
        foot_length: 0.14,
        foot_width: 0.08,
        step_width: 0.12,
        stride: 0.15,
    };
    let footholds: Vec<[f64; 3]> = (1..=9)
        .map(|i| [0.15 * i as f64, if i % 2 == 1 { -0.06 } else { 0.06 }, 0.0])
        .collect();
    Plan::from_footholds(
        [0.0, 0.06, 0.0],
        [0.0, -0.06, 0.0],
        Side::Right,
        &footholds,
        None,
        params,
    )
    .expect("the paper's walk")
}

fn curves(c: &mut Criterion) {
    let plan = paper();
    let retargeted = plan
        .replanned(
            2.4,
            &[[0.35, 0.1, 0.3], [0.5, -0.02, 0.3]],
            None,
            Some(2.7),
            0.0,
        )
        .and_then(|p| {
            p.replanned(
                2.55,
                &[[0.32, 0.12, 0.4], [0.5, 0.0, 0.4]],
                None,
                Some(2.75),
                0.0,
            )
        })
        .expect("retargets");
    let mut group = c.benchmark_group("plan");
    group.bench_function("feet/11s_1ms", |b| {
        b.iter(|| black_box(plan.feet(black_box(0.001), 0).expect("feet")))
    });
    let mut buffers = plan.feet(0.001, 0).expect("feet");
    group.bench_function("feet_into/11s_1ms_reused", |b| {
        b.iter(|| {
            plan.feet_into(black_box(0.001), 0, &mut buffers)
                .expect("feet");
            black_box(&buffers);
        })
    });
    group.bench_function("feet/5s_1ms_retargeted", |b| {
        b.iter(|| black_box(retargeted.feet(black_box(0.001), 0).expect("feet")))
    });
    group.bench_function("zmp_reference/11s_1ms", |b| {
        b.iter(|| black_box(plan.zmp_reference(black_box(0.001), 0).expect("zmp")))
    });
    group.bench_function("foot_at/one_tick", |b| {
        b.iter(|| black_box(retargeted.foot_at(Side::Left, black_box(2.6))))
    });
    group.finish();
}

criterion_group!(benches, curves);
criterion_main!(benches);
