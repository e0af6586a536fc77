//! One controller tick timed as the minimum over 400 batches of 20 ticks
//! (`cargo bench --bench tick_min`): the cases of `benches/control.rs`'s `controller_tick`,
//! robust to a machine shared with other jobs, where criterion's means are not.
#[path = "common/mod.rs"]
mod common;
#[path = "common/tick_cases.rs"]
mod tick_cases;
use common::control_robots;
use gzmp::control::{Controller, ControllerSettings};
use std::hint::black_box;
use std::time::Instant;
use tick_cases::ticks;

fn main() {
    for r in control_robots() {
        for (name, v, targets) in ticks(&r.robot, &r.q0) {
            let mut ctrl = Controller::new(&r.robot, ControllerSettings::default()).unwrap();
            ctrl.reset(&r.q0).unwrap();
            ctrl.compute(&r.q0, &v, &targets).unwrap();
            let mut best = f64::INFINITY;
            let mut all = Vec::new();
            for _ in 0..400 {
                let t0 = Instant::now();
                for _ in 0..20 {
                    let out = ctrl
                        .compute(black_box(&r.q0), black_box(&v), black_box(&targets))
                        .unwrap();
                    black_box(out.tau[0]);
                }
                let dt = t0.elapsed().as_secs_f64() / 20.0;
                best = best.min(dt);
                all.push(dt);
            }
            all.sort_by(f64::total_cmp);
            println!(
                "{}/{name}: min {:.2} us, p10 {:.2} us",
                r.name,
                best * 1e6,
                all[40] * 1e6
            );
        }
    }
}
