//! The pattern controller and the closed loop (`cargo bench --bench control`):
//! one controller tick (tasks + inverse dynamics with contact) in double and single support,
//! the momentum prediction along an 11 s walk-like plan (2,200 samples), and one closed-loop
//! tick (generator + controller + simulator at 1 iteration) standing.

mod common;

use std::hint::black_box;

use common::{biped_robot, standing_pose};
use criterion::{criterion_group, criterion_main, Criterion};
use gzmp::control::{
    predict_momentum, Controller, ControllerSettings, FootTarget, PlanPose, Targets,
};
use gzmp::dynamics::centroidal::com_at;
use gzmp::dynamics::kinematics::{frame_placement, placements};
use gzmp::dynamics::spatial::{Motion, Se3, M3, V3};
use gzmp::dynamics::Data;
use gzmp::pattern::{Generator, GeneratorConfig, ModelKind};
use gzmp::robot::Robot;
use gzmp::sim::{SimSettings, Simulator};
use gzmp::walk::{run, FootPlan, WalkPlan, WalkSettings, Walker};

/// Targets that hold the current pose; `swing_left` makes the left foot a task.
fn holding_targets(robot: &Robot, q: &[f64], swing_left: bool) -> Targets {
    let model = &robot.model;
    let mut data = Data::new(model);
    let com = com_at(model, &mut data, q);
    placements(model, &mut data, q);
    let [left, right] = robot.sole_frames();
    let foot = |frame: usize, contact: bool| FootTarget {
        placement: frame_placement(model, &data, frame),
        velocity: Motion::zero(),
        acceleration: Motion::zero(),
        contact,
    };
    Targets {
        com: [com, V3::zeros(), V3::zeros()],
        ham: [[0.0; 2]; 2],
        base: (M3::identity(), V3::zeros(), V3::zeros()),
        feet: [foot(left, !swing_left), foot(right, true)],
    }
}

fn controller_tick(c: &mut Criterion) {
    let robot = biped_robot();
    let q = standing_pose(robot.model.nq);
    let v = vec![0.01; robot.model.nv];
    let mut group = c.benchmark_group("controller_tick");
    for (name, swing) in [("double_support", false), ("single_support", true)] {
        let targets = holding_targets(&robot, &q, swing);
        let mut ctrl = Controller::new(&robot, ControllerSettings::default()).expect("controller");
        ctrl.reset(&q).expect("reset");
        group.bench_function(name, |b| {
            b.iter(|| {
                let out = ctrl
                    .compute(black_box(&q), black_box(&v), black_box(&targets))
                    .expect("tick");
                black_box(out.tau[0]);
            })
        });
    }
    group.finish();
}

/// An 11 s walk-like plan at 5 ms: 9 steps after 1 s standing, the right foot swinging on even
/// steps and the left on odd ones, each swing a 0.15 m min-jerk move (3 cm high) of 0.85 s per
/// 1 s step; the COM advancing 0.075 m/s and swaying ±4 cm at 0.27 m.
fn walk_like_plan() -> Vec<PlanPose> {
    let (dt, n) = (0.005, 2200);
    let min_jerk = |s: f64| s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
    (0..n)
        .map(|k| {
            let t = k as f64 * dt;
            let walk_t = (t - 1.0).clamp(0.0, 9.0);
            let step = (walk_t.floor() as usize).min(8);
            let phase = ((walk_t - step as f64) / 0.85).min(1.0);
            let foot = |left: bool| {
                let swings_done = if left { step / 2 } else { step.div_ceil(2) };
                let moving = walk_t < 9.0 && (step % 2 == 1) == left;
                let (dx, z) = if moving {
                    let a = phase * (1.0 - phase);
                    (0.15 * min_jerk(phase), 0.03 * 64.0 * a * a * a)
                } else {
                    (0.0, 0.0)
                };
                let y = if left { 0.06 } else { -0.06 };
                Se3 {
                    rot: M3::identity(),
                    trans: V3::new(0.15 * swings_done as f64 + dx, y, z),
                }
            };
            PlanPose {
                left: foot(true),
                right: foot(false),
                com: V3::new(
                    0.075 * walk_t,
                    0.04 * (std::f64::consts::PI * walk_t).sin(),
                    0.27,
                ),
                base: M3::identity(),
            }
        })
        .collect()
}

fn prediction(c: &mut Criterion) {
    let robot = biped_robot();
    let plan = walk_like_plan();
    let mut group = c.benchmark_group("momentum_prediction");
    group.sample_size(10);
    group.bench_function("walk_11s_2200_samples", |b| {
        b.iter(|| {
            let p = predict_momentum(&robot, black_box(&plan), 0.005, None).expect("prediction");
            black_box(p.h[0]);
        })
    });
    group.finish();
}

fn closed_loop(c: &mut Criterion) {
    let robot = biped_robot();
    let model = &robot.model;
    let ratio = 5;
    let n_g = 200; // 1 s
    let n_s = n_g * ratio;
    let foot = |y: f64| FootPlan {
        position: vec![[0.0, y, 0.0]; n_s],
        velocity: vec![[0.0; 3]; n_s],
        acceleration: vec![[0.0; 3]; n_s],
        yaw: vec![0.0; n_s],
        yaw_rate: vec![0.0; n_s],
        yaw_acc: vec![0.0; n_s],
        contact: vec![true; n_s],
    };
    let plan = WalkPlan {
        zmp_ref: vec![[0.0, 0.0]; n_g],
        zmp_offset: None,
        ham_known: None,
        ham_known_rate: None,
        feet: [foot(0.06), foot(-0.06)],
        com_height: 0.27,
    };
    let mut config = GeneratorConfig::paper(ModelKind::General, robot.mass());
    config.com_height = 0.27;
    let gen = Generator::new(&config).expect("generator");
    let settings = SimSettings {
        iterations: 1,
        feet: vec!["l_foot".into(), "r_foot".into()],
        ..Default::default()
    };
    let mut sim = Simulator::new(model, settings).expect("simulator");
    let walk_settings = WalkSettings {
        predicted: false,
        ..Default::default()
    };
    let mut walker = Walker::new(
        std::sync::Arc::new(robot.clone()),
        gen,
        ControllerSettings::default(),
        plan,
        walk_settings,
        1e-3,
    )
    .expect("walker");
    let mut group = c.benchmark_group("closed_loop");
    group.sample_size(10);
    group.bench_function("standing_1s_1000_ticks", |b| {
        b.iter(|| {
            let log = run(&mut walker, &mut sim, &mut |_, _| true, None).expect("walk");
            black_box(log.len);
        })
    });
    group.finish();
}

criterion_group!(benches, controller_tick, prediction, closed_loop);
criterion_main!(benches);
