//! The online walk (`cargo bench --bench walker`): one `Walker::tick` (generator sample,
//! targets, pattern controller) on biped12 and, when `example-robot-data` is installed, on
//! Unitree G1 full body (29 joints, nv 35), standing in double support at the plan's start;
//! the same tick from Python is `python benches/walker_tick.py` (budget: ≤ 60 µs on G1).

mod common;

use std::hint::black_box;
use std::sync::Arc;

use common::{biped_robot, example_robot_data};
use criterion::{criterion_group, criterion_main, Criterion};
use gzmp::control::ControllerSettings;
use gzmp::dynamics::spatial::V3;
use gzmp::dynamics::{model_from_urdf_str, UrdfOptions};
use gzmp::pattern::{Generator, GeneratorConfig, ModelKind};
use gzmp::robot::{Robot, RobotDescription};
use gzmp::walk::{initial_configuration, FootPlan, WalkPlan, WalkSettings, Walker};

/// G1 as `examples/g1.toml` describes it (a bench input).
fn g1() -> Option<Robot> {
    let dir = example_robot_data()?;
    let path = dir.join("g1_description/urdf/g1_29dof_rev_1_0.urdf");
    let text = std::fs::read_to_string(path).ok()?;
    let model = model_from_urdf_str(&text, &UrdfOptions::default()).expect("G1 loads");
    let posture = [
        ("left_hip_pitch_joint", -0.3),
        ("left_knee_joint", 0.6),
        ("left_ankle_pitch_joint", -0.3),
        ("right_hip_pitch_joint", -0.3),
        ("right_knee_joint", 0.6),
        ("right_ankle_pitch_joint", -0.3),
        ("left_shoulder_roll_joint", 0.25),
        ("right_shoulder_roll_joint", -0.25),
        ("left_elbow_joint", 0.9),
        ("right_elbow_joint", 0.9),
    ]
    .iter()
    .map(|(j, x)| (j.to_string(), *x))
    .collect();
    let offset = V3::new(0.035, 0.0, -0.035);
    let d = RobotDescription {
        left_foot: "left_ankle_roll_link".into(),
        right_foot: "right_ankle_roll_link".into(),
        sole_offset: [offset, offset],
        sole_size: [0.17, 0.06],
        base: Some("pelvis".into()),
        posture,
        armature: 0.01,
        ..Default::default()
    };
    Some(Robot::new(&model, &d).expect("G1 robot"))
}

/// A 2 s standing plan over the robot's nominal stance: soles where the posture puts them.
fn standing(robot: &Robot) -> WalkPlan {
    let (ratio, n_g) = (5, 400);
    let n_s = n_g * ratio;
    let mut data = gzmp::dynamics::Data::new(&robot.model);
    gzmp::dynamics::kinematics::placements(&robot.model, &mut data, &robot.posture);
    let soles = robot
        .sole_frames()
        .map(|f| gzmp::dynamics::kinematics::frame_placement(&robot.model, &data, f).trans);
    let foot = |p: V3| FootPlan {
        position: vec![[p.x, p.y, 0.0]; n_s],
        velocity: vec![[0.0; 3]; n_s],
        acceleration: vec![[0.0; 3]; n_s],
        yaw: vec![0.0; n_s],
        yaw_rate: vec![0.0; n_s],
        yaw_acc: vec![0.0; n_s],
        contact: vec![true; n_s],
    };
    let mid = 0.5 * (soles[0] + soles[1]);
    WalkPlan {
        zmp_ref: vec![[mid.x, mid.y]; n_g],
        feet: [foot(soles[0]), foot(soles[1])],
        com_height: robot.com_height,
        ..Default::default()
    }
}

fn walker_tick(c: &mut Criterion) {
    let mut robots = vec![("biped12", biped_robot())];
    if let Some(g1) = g1() {
        robots.push(("g1", g1));
    } else {
        eprintln!("example-robot-data not found (EXAMPLE_ROBOT_DATA): G1 skipped");
    }
    let mut group = c.benchmark_group("walker_tick");
    for (name, robot) in robots {
        let plan = standing(&robot);
        let mut config = GeneratorConfig::paper(ModelKind::General, robot.mass());
        config.com_height = robot.com_height;
        let generator = Generator::new(&config).expect("generator");
        let q0 = initial_configuration(&robot, &plan, 1e-4).expect("stance");
        let v0 = vec![0.0; robot.model.nv];
        let settings = WalkSettings {
            predicted: false,
            ..Default::default()
        };
        let mut walker = Walker::new(
            Arc::new(robot),
            generator,
            ControllerSettings::default(),
            plan,
            settings,
            1e-3,
        )
        .expect("walker");
        walker.start(&q0, &v0).expect("start");
        group.bench_function(format!("{name}_double_support"), |b| {
            b.iter(|| {
                let out = walker
                    .tick(black_box(&q0), black_box(&v0), None, None)
                    .expect("tick");
                black_box(out.tau[0]);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, walker_tick);
criterion_main!(benches);
