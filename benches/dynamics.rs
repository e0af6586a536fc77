//! Latency of the dynamics on the paper's biped (nv = 18) and scaling on chains
//! (`cargo bench --bench dynamics`).

mod common;

use std::hint::black_box;

use common::biped;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use gzmp::dynamics::aba::aba;
use gzmp::dynamics::centroidal::{centroidal_map, centroidal_momentum};
use gzmp::dynamics::configuration::{random_configuration, SplitMix64};
use gzmp::dynamics::crba::crba;
use gzmp::dynamics::kinematics::{chain_placements, frame_jacobian, velocities, Reference};
use gzmp::dynamics::rnea::{rnea, Gravity};
use gzmp::dynamics::{model_from_urdf_str, Data, Model, UrdfOptions};

/// A serial chain of `n` revolute links with alternating axes.
fn chain(n: usize) -> Model {
    let mut xml = String::from("<robot name=\"chain\">");
    for i in 0..=n {
        xml += &format!(
            "<link name=\"l{i}\"><inertial><origin xyz=\"0 0 0.05\"/><mass value=\"1\"/>\
             <inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.005\"/></inertial></link>"
        );
    }
    for i in 0..n {
        let axis = ["1 0 0", "0 1 0", "0 0 1"][i % 3];
        xml += &format!(
            "<joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{i}\"/><child link=\"l{}\"/>\
             <origin xyz=\"0 0 0.1\"/><axis xyz=\"{axis}\"/><limit lower=\"-3\" upper=\"3\" effort=\"1\" velocity=\"1\"/></joint>",
            i + 1
        );
    }
    xml += "</robot>";
    model_from_urdf_str(
        &xml,
        &UrdfOptions {
            floating_base: true,
            ..Default::default()
        },
    )
    .expect("chain")
}

fn state(model: &Model, seed: u64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut rng = SplitMix64::new(seed);
    let q = random_configuration(model, &mut rng);
    let v: Vec<f64> = (0..model.nv).map(|_| rng.uniform() - 0.5).collect();
    let a: Vec<f64> = (0..model.nv).map(|_| rng.uniform() - 0.5).collect();
    (q, v, a)
}

fn biped_benches(c: &mut Criterion) {
    let m = biped();
    let mut d = Data::new(&m);
    let (q, v, a) = state(&m, 1);
    let mut tau = vec![0.0; m.nv];
    rnea(&m, &mut d, &q, &v, &a, None, Gravity::Included);
    tau.copy_from_slice(&d.out);
    let mut mass = vec![0.0; m.nv * m.nv];
    let mut ag = vec![0.0; 6 * m.nv];
    let mut jac = vec![0.0; 6 * m.nv];
    let sole = m.frame_index("l_sole").expect("l_sole frame");
    c.bench_function("biped/rnea", |b| {
        b.iter(|| rnea(&m, &mut d, black_box(&q), &v, &a, None, Gravity::Included))
    });
    c.bench_function("biped/aba", |b| {
        b.iter(|| aba(&m, &mut d, black_box(&q), &v, &tau, None).expect("aba"))
    });
    c.bench_function("biped/crba", |b| {
        b.iter(|| crba(&m, &mut d, black_box(&q), &mut mass))
    });
    c.bench_function("biped/centroidal_map", |b| {
        b.iter(|| centroidal_map(&m, &mut d, black_box(&q), &mut ag))
    });
    c.bench_function("biped/centroidal_momentum", |b| {
        b.iter(|| {
            velocities(&m, &mut d, black_box(&q), &v);
            black_box(centroidal_momentum(&m, &d))
        })
    });
    c.bench_function("biped/frame_jacobian", |b| {
        b.iter(|| {
            chain_placements(
                &m,
                &mut d,
                black_box(&q),
                m.frames[sole].body.expect("sole on a body"),
            );
            frame_jacobian(&m, &d, sole, Reference::LocalWorldAligned, &mut jac)
        })
    });
}

fn scaling(c: &mut Criterion) {
    let mut group = c.benchmark_group("chain");
    for n in [6, 12, 25, 50, 100] {
        let m = chain(n);
        let mut d = Data::new(&m);
        let (q, v, a) = state(&m, 2);
        rnea(&m, &mut d, &q, &v, &a, None, Gravity::Included);
        let tau = d.out.clone();
        group.bench_with_input(BenchmarkId::new("rnea", n), &n, |b, _| {
            b.iter(|| rnea(&m, &mut d, black_box(&q), &v, &a, None, Gravity::Included))
        });
        group.bench_with_input(BenchmarkId::new("aba", n), &n, |b, _| {
            b.iter(|| aba(&m, &mut d, black_box(&q), &v, &tau, None).expect("aba"))
        });
    }
    group.finish();
}

criterion_group!(benches, biped_benches, scaling);
criterion_main!(benches);
