//! A fixed number of controller ticks of one case, for instruction counts
//! (`valgrind --tool=callgrind --toggle-collect='*Controller*compute*'`): the cases of
//! `benches/tick_min.rs`. Arguments: robot (biped12, g1, talos), case (double_support,
//! single_support, single_support_pushed), ticks (default 100). The first tick (cold) is run
//! outside a call to `compute` that callgrind would count only if it toggles on every call,
//! so the count divided by `ticks + 1` is the instructions per tick, warm start included.
#[path = "common/mod.rs"]
mod common;
#[path = "common/tick_cases.rs"]
mod tick_cases;
use common::control_robots;
use gzmp::control::{Controller, ControllerSettings};
use std::hint::black_box;

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let robot = args.first().map(String::as_str).unwrap_or("g1");
    let case = args
        .get(1)
        .map(String::as_str)
        .unwrap_or("single_support_pushed");
    let ticks: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(100);
    let r = control_robots()
        .into_iter()
        .find(|r| r.name.eq_ignore_ascii_case(robot))
        .unwrap_or_else(|| panic!("no robot {robot} (is EXAMPLE_ROBOT_DATA set?)"));
    let (_, v, targets) = tick_cases::ticks(&r.robot, &r.q0)
        .into_iter()
        .find(|(name, _, _)| *name == case)
        .unwrap_or_else(|| panic!("no case {case}"));
    let mut ctrl = Controller::new(&r.robot, ControllerSettings::default()).unwrap();
    ctrl.reset(&r.q0).unwrap();
    let mut checksum = 0.0;
    for _ in 0..=ticks {
        let out = ctrl
            .compute(black_box(&r.q0), black_box(&v), black_box(&targets))
            .unwrap();
        checksum += out.tau.iter().sum::<f64>();
    }
    let out = ctrl.output();
    println!(
        "{}/{case}: {} ticks (+1), active {}, iterations {}, tau sum {:.12e}",
        r.name,
        ticks,
        out.active_constraints,
        out.qp_iterations,
        checksum / (ticks + 1) as f64
    );
}
