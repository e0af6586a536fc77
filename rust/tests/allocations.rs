//! A 1 kHz loop must not allocate: after its first tick, `Controller::compute` allocates
//! nothing (counted per thread by a global allocator that wraps the system one, so tests
//! running in parallel do not see each other's allocations).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

#[path = "../../benches/common/mod.rs"]
mod common;

use gzmp::control::{Controller, ControllerSettings, FootTarget, Targets};
use gzmp::dynamics::centroidal::com_at;
use gzmp::dynamics::kinematics::{frame_placement, placements};
use gzmp::dynamics::spatial::{Motion, M3, V3};
use gzmp::dynamics::Data;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    // `try_with`: the thread-local may be gone while a thread shuts down.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn the_counter_sees_an_allocation() {
    let before = allocations();
    let v = std::hint::black_box(vec![1u8; 64]);
    assert!(allocations() > before && v.len() == 64);
}

#[test]
fn a_controller_tick_allocates_nothing() {
    let robot = common::biped_robot();
    let model = &robot.model;
    let mut q = robot.posture.clone();
    q[2] = 0.43;
    let v: Vec<f64> = (0..model.nv).map(|i| 0.01 * (i as f64).sin()).collect();
    let mut data = Data::new(model);
    let com = com_at(model, &mut data, &q);
    placements(model, &mut data, &q);
    let [left, right] = robot.sole_frames();
    let foot = |f: usize, contact: bool| FootTarget {
        placement: frame_placement(model, &data, f),
        velocity: Motion::zero(),
        acceleration: Motion::zero(),
        contact,
    };
    let mut ctrl = Controller::new(&robot, ControllerSettings::default()).expect("controller");
    ctrl.reset(&q).expect("reset");
    for swing_left in [false, true] {
        let targets = Targets {
            com: [com, V3::zeros(), V3::zeros()],
            ham: [[0.01, 0.0], [0.0, 0.0]],
            base: (M3::identity(), V3::zeros(), V3::zeros()),
            feet: [foot(left, !swing_left), foot(right, true)],
        };
        ctrl.compute(&q, &v, &targets).expect("first tick");
        let before = allocations();
        for _ in 0..100 {
            let out = ctrl.compute(&q, &v, &targets).expect("tick");
            assert!(out.tau.iter().all(|t| t.is_finite()));
        }
        let after = allocations();
        assert_eq!(
            after - before,
            0,
            "{} allocations in 100 ticks ({} support)",
            after - before,
            if swing_left { "single" } else { "double" }
        );
    }
}

/// Allocations of 100 steps of the simulator after 100 settling steps (biped12 standing under
/// the implicit PD at 1 solver iteration, the walks' setting).
fn simulator_allocations(
    iterations: usize,
    reference: rapier3d_f64::dynamics::MultibodyReference,
) -> usize {
    use gzmp::sim::{Collisions, JointPd, SimSettings, Simulator};
    let robot = common::sim_robots().remove(0);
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
    let target = robot.q0[7..].to_vec();
    let zeros = vec![0.0; target.len()];
    let pd = JointPd {
        q_target: Some(&target),
        v_target: None,
        kp: &robot.kp,
        kd: &robot.kd,
    };
    for _ in 0..100 {
        sim.step_pd(&zeros, &pd).expect("step");
    }
    let before = allocations();
    for _ in 0..100 {
        sim.step_pd(&zeros, &pd).expect("step");
    }
    allocations() - before
}

/// The multibody allocates nothing per step (upstream's copies its matrices for two LUs, their
/// permutations and the energy guard's vectors every substep). What is left is rapier's pipeline
/// outside the multibody (open, issue 26): 6 allocations a step at 1 and at 4 iterations in a
/// release build, 9 in a debug one.
#[test]
fn a_simulator_step_allocates_nothing_in_the_multibody() {
    use rapier3d_f64::dynamics::MultibodyReference;
    for iterations in [1, 4] {
        let tree = simulator_allocations(iterations, MultibodyReference::Tree);
        let upstream = simulator_allocations(iterations, MultibodyReference::Unpatched);
        eprintln!(
            "{iterations} iteration(s): {tree} allocations in 100 steps, upstream {upstream}"
        );
        assert!(
            tree <= 900,
            "{tree} allocations in 100 steps at {iterations} iteration(s)"
        );
        assert!(
            tree < upstream,
            "{tree} allocations, upstream's multibody {upstream}"
        );
    }
}
