//! One simulation step of a robot standing in double support (`cargo bench --bench simulator`):
//! biped12, and G1 and Talos when `example-robot-data` is installed (see
//! `common::example_robot_data`), at 1 and 4 solver iterations (1 is the walks' setting, 4 the
//! default), held by the implicit joint PD with kp = 10 rad⁻¹ × effort limit, kd = 0.025 s × kp,
//! only the feet colliding — the set-up of `benches/compare_simulators.py`, which times MuJoCo
//! beside it. Plus biped12 under the explicit PD kp 200, kd 5 of the tests (the earlier bench).
//!
//! `sim_step_implicit_pd` runs the vendored rapier's multibody on the kinematic tree (the
//! simulator as shipped); `sim_step_implicit_pd_upstream` the same steps with upstream rapier's
//! dense multibody (the vendored crate's `dense-reference`, kept for the tests): before / after.

mod common;

use std::hint::black_box;

use common::{biped, sim_robots, standing_pose};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use gzmp::sim::{Collisions, SimSettings, Simulator};
use rapier3d_f64::dynamics::MultibodyReference;

fn implicit(c: &mut Criterion) {
    implicit_with(c, "sim_step_implicit_pd", MultibodyReference::Tree);
    implicit_with(
        c,
        "sim_step_implicit_pd_upstream",
        MultibodyReference::Unpatched,
    );
}

fn implicit_with(c: &mut Criterion, name: &str, reference: MultibodyReference) {
    let mut group = c.benchmark_group(name);
    for robot in sim_robots() {
        for iterations in [1, 4] {
            let settings = SimSettings {
                iterations,
                feet: robot.feet.clone(),
                collisions: Collisions::None,
                ..Default::default()
            };
            let mut sim = Simulator::new(&robot.model, settings).expect("simulator");
            sim.reset(&robot.q0, None).expect("reset");
            let world = sim.rapier_mut();
            world
                .world
                .multibody_joints
                .get_multibody_mut(world.multibody)
                .expect("multibody")
                .set_reference(reference);
            let zeros = robot.no_torques();
            let pd = robot.holding_pd();
            // Settle first so that the bench measures a steady double support.
            for _ in 0..300 {
                sim.step_pd(&zeros, &pd).expect("step");
            }
            group.bench_with_input(
                BenchmarkId::new(robot.name, iterations),
                &iterations,
                |b, _| {
                    b.iter(|| {
                        sim.step_pd(black_box(&zeros), black_box(&pd))
                            .expect("step")
                    })
                },
            );
        }
    }
    group.finish();
}

fn explicit(c: &mut Criterion) {
    let model = biped();
    let q0 = standing_pose(model.nq);
    let mut group = c.benchmark_group("sim_step_explicit_pd_biped12");
    for iterations in [1, 4] {
        let settings = SimSettings {
            iterations,
            feet: vec!["l_foot".into(), "r_foot".into()],
            collisions: Collisions::None,
            ..Default::default()
        };
        let mut sim = Simulator::new(&model, settings).expect("simulator");
        sim.reset(&q0, None).expect("reset");
        let (mut q, mut v, mut tau) = (vec![0.0; model.nq], vec![0.0; model.nv], vec![0.0; 12]);
        let mut step = |sim: &mut Simulator| {
            sim.state_into(&mut q, &mut v).expect("state");
            for j in 0..12 {
                tau[j] = 200.0 * (q0[7 + j] - q[7 + j]) - 5.0 * v[6 + j];
            }
            sim.step(black_box(&tau)).expect("step");
        };
        for _ in 0..300 {
            step(&mut sim);
        }
        group.bench_with_input(
            BenchmarkId::new("iterations", iterations),
            &iterations,
            |b, _| b.iter(|| step(&mut sim)),
        );
    }
    group.finish();
}

criterion_group!(benches, implicit, explicit);
criterion_main!(benches);
