//! Real-time latency of the generator's hot paths (`cargo bench --bench generator`).
//!
//! * `step/general/N_L=400`: one online tick of the general generator (target ≤ 1 µs).
//! * `step/table_cart/N_L=320`: one tick of Kajita's classic setting.
//! * `step/general/N_L=inf`: a tick of the infinite preview (the direct sum runs over the
//!   decay horizon, ~1,660 samples here).
//! * `gains/general/N_L=400`: Riccati + the gains' geometric form, what `run` needs
//!   (target ≤ 100 µs); `gains+kernel/…` adds the direct kernel's G(1..N_L), built on the
//!   first `step`.
//! * `run/general/11s`: the batch run over an 11 s walk at 5 ms (2,200 samples), N_L = 400
//!   (target ≤ 60 µs); `run/general/11s/N_L=…` the same for N_L = 100, 400, 1600 and ∞
//!   (flat in N_L: the preview sums are a backward recursion); `run/table_cart/11s`.
//! * `run/general/10min`: a 10-minute walk (120,000 samples at 5 ms; target ≤ 5 ms).
//! * `run_portable/general/11s`: the same run without the AVX2 + FMA path (what other CPUs
//!   get), and `preview_sums_portable/general/11s` its preview recursion alone.

mod common;

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use gzmp::pattern::{
    preview_sums, run, run_portable, GeneratorConfig, ModelKind, OnlineState, PreviewGains,
};

/// The packaged biped's mass [kg] (the paper's M).
fn paper_mass() -> f64 {
    common::biped().mass()
}

/// A square-wave ZMP reference like a walk: 0.1 m side to side, 0.15 m per second forward.
fn walk_reference(n: usize, dt: f64) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let t = k as f64 * dt;
            let step = t.floor();
            let side = if (step as i64) % 2 == 0 { 0.05 } else { -0.05 };
            [0.15 * step, side]
        })
        .collect()
}

fn bench_step(c: &mut Criterion, model: ModelKind, n_l: Option<usize>, name: &str) {
    let mut config = GeneratorConfig::paper(model, paper_mass());
    config.preview_steps = n_l;
    let gains = PreviewGains::compute(&config).expect("paper gains");
    let reference = walk_reference(1 << 16, config.dt);
    let mut online = OnlineState::new(&gains);
    online.push(&reference, None).expect("finite reference");
    c.bench_function(name, |b| {
        b.iter(|| {
            if online.pending() <= gains.kernel_steps() + 1 {
                online.reset(None, [0.0; 2], true).expect("reset");
                online.push(&reference, None).expect("finite reference");
            }
            black_box(online.step(&gains, black_box(None)).expect("step"))
        })
    });
}

fn step(c: &mut Criterion) {
    bench_step(c, ModelKind::General, Some(400), "step/general/N_L=400");
    bench_step(
        c,
        ModelKind::TableCart,
        Some(320),
        "step/table_cart/N_L=320",
    );
    bench_step(c, ModelKind::General, None, "step/general/N_L=inf");
}

fn gains(c: &mut Criterion) {
    let config = GeneratorConfig::paper(ModelKind::General, paper_mass());
    c.bench_function("gains/general/N_L=400", |b| {
        b.iter(|| black_box(PreviewGains::compute(black_box(&config)).expect("gains")))
    });
    c.bench_function("gains+kernel/general/N_L=400", |b| {
        b.iter(|| {
            let gains = PreviewGains::compute(black_box(&config)).expect("gains");
            black_box(gains.kernel().steps);
            gains
        })
    });
    let config = GeneratorConfig::paper(ModelKind::TableCart, paper_mass());
    c.bench_function("gains/table_cart/N_L=400", |b| {
        b.iter(|| black_box(PreviewGains::compute(black_box(&config)).expect("gains")))
    });
}

fn batch(c: &mut Criterion) {
    let gains_for = |model: ModelKind, n_l: Option<usize>| {
        let mut config = GeneratorConfig::paper(model, paper_mass());
        config.preview_steps = n_l;
        PreviewGains::compute(&config).expect("gains")
    };
    let dt = GeneratorConfig::paper(ModelKind::General, paper_mass()).dt;
    let reference = walk_reference(2200, dt);
    let gains = gains_for(ModelKind::General, Some(400));
    c.bench_function("run/general/11s", |b| {
        b.iter(|| black_box(run(&gains, black_box(&reference), None).expect("run")))
    });
    c.bench_function("run_portable/general/11s", |b| {
        b.iter(|| black_box(run_portable(&gains, black_box(&reference), None).expect("run")))
    });
    c.bench_function("preview_sums_portable/general/11s", |b| {
        b.iter(|| black_box(preview_sums(&gains, black_box(&reference), None).expect("sums")))
    });
    for (n_l, name) in [
        (Some(100), "run/general/11s/N_L=100"),
        (Some(400), "run/general/11s/N_L=400"),
        (Some(1600), "run/general/11s/N_L=1600"),
        (None, "run/general/11s/N_L=inf"),
    ] {
        let gains = gains_for(ModelKind::General, n_l);
        c.bench_function(name, |b| {
            b.iter(|| black_box(run(&gains, black_box(&reference), None).expect("run")))
        });
    }
    let gains = gains_for(ModelKind::TableCart, Some(400));
    c.bench_function("run/table_cart/11s", |b| {
        b.iter(|| black_box(run(&gains, black_box(&reference), None).expect("run")))
    });
    let long = walk_reference(120_000, dt);
    let gains = gains_for(ModelKind::General, Some(400));
    c.bench_function("run/general/10min", |b| {
        b.iter(|| black_box(run(&gains, black_box(&long), None).expect("run")))
    });
}

criterion_group!(benches, step, gains, batch);
criterion_main!(benches);
