//! One simulation step of the paper's biped standing in double support under a joint PD
//! (`cargo bench --bench simulator`), at 1, 2 and 4 solver iterations (4 is the default).

mod common;

use std::hint::black_box;

use common::{biped, standing_pose};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use gzmp::sim::{SimSettings, Simulator};

fn step(c: &mut Criterion) {
    let model = biped();
    let q0 = standing_pose(model.nq);
    let mut group = c.benchmark_group("sim_step_double_support");
    for iterations in [1, 2, 4] {
        let settings = SimSettings {
            iterations,
            feet: vec!["l_foot".into(), "r_foot".into()],
            ..Default::default()
        };
        let mut sim = Simulator::new(&model, settings).expect("simulator");
        sim.reset(&q0, None).expect("reset");
        // Settle first so that the bench measures a steady double support.
        let pd = |sim: &Simulator| -> Vec<f64> {
            let (q, v) = sim.state().expect("state");
            (0..12)
                .map(|j| 200.0 * (q0[7 + j] - q[7 + j]) - 5.0 * v[6 + j])
                .collect()
        };
        for _ in 0..300 {
            let tau = pd(&sim);
            sim.step(&tau).expect("step");
        }
        let tau = pd(&sim);
        group.bench_with_input(
            BenchmarkId::new("iterations", iterations),
            &iterations,
            |b, _| b.iter(|| sim.step(black_box(&tau)).expect("step")),
        );
    }
    group.finish();
}

criterion_group!(benches, step);
criterion_main!(benches);
