//! A fixed number of simulator steps, for profilers (the criterion bench `simulator` times the
//! same set-up): `ROBOT ITERATIONS STEPS [tree|upstream]` (default `biped12 1 1000 tree`), after
//! 300 settling steps, the implicit PD of `benches/simulator.rs`. Instructions per step:
//!
//! ```text
//! cargo bench --bench sim_profile --no-run
//! valgrind --tool=callgrind --toggle-collect='gzmp::sim::simulator::Simulator::step_pd' \
//!     target/release/deps/sim_profile-HASH talos 1 1000
//! ```
//!
//! (the total Ir of the run / (300 + STEPS); `upstream` runs rapier's dense multibody).

mod common;

use std::hint::black_box;

use common::sim_robots;
use gzmp::sim::{Collisions, SimSettings, Simulator};
use rapier3d_f64::dynamics::MultibodyReference;

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let name = args.first().map_or("biped12", String::as_str);
    let iterations: usize = args.get(1).map_or(1, |a| a.parse().expect("ITERATIONS"));
    let steps: usize = args.get(2).map_or(1000, |a| a.parse().expect("STEPS"));
    let reference = match args.get(3).map_or("tree", String::as_str) {
        "tree" => MultibodyReference::Tree,
        "upstream" => MultibodyReference::Unpatched,
        other => panic!("unknown multibody {other:?} (tree or upstream)"),
    };
    let robot = sim_robots()
        .into_iter()
        .find(|r| r.name == name)
        .unwrap_or_else(|| panic!("no robot {name:?} (biped12, g1, talos)"));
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
    for _ in 0..300 {
        sim.step_pd(&zeros, &pd).expect("step");
    }
    let start = std::time::Instant::now();
    for _ in 0..steps {
        sim.step_pd(black_box(&zeros), black_box(&pd))
            .expect("step");
    }
    let per_step = start.elapsed().as_secs_f64() / steps as f64;
    println!(
        "{name}, {iterations} iteration(s), {steps} steps: {:.1} µs per step, Σ F_z = {:.1} N",
        per_step * 1e6,
        sim.contacts().total.force.z
    );
}
