//! A 1 kHz loop must not allocate: after its first tick, `Controller::compute` allocates
//! nothing — also when its QP has to enforce the wrench cones and effort limits — (counted per thread by a global allocator that wraps the system one, so tests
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
    /// Print a backtrace for every allocation counted (`GZMP_ALLOC_BACKTRACE=1`, see
    /// [`simulator_allocations`]); `IN_TRACE` keeps the backtrace's own allocations out.
    static TRACE: Cell<bool> = const { Cell::new(false) };
    static IN_TRACE: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    // `try_with`: the thread-local may be gone while a thread shuts down.
    if IN_TRACE.try_with(Cell::get).unwrap_or(true) {
        return;
    }
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
    if TRACE.try_with(Cell::get).unwrap_or(false) {
        IN_TRACE.with(|t| t.set(true));
        eprintln!(
            "allocation at\n{}",
            std::backtrace::Backtrace::force_capture()
        );
        IN_TRACE.with(|t| t.set(false));
    }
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
    // Motors too weak to hold the pose (0.5 N·m): the effort limits bind in double support.
    let mut weak_robot = robot.clone();
    for b in weak_robot.model.bodies.iter_mut().skip(1) {
        b.effort = 0.5;
    }
    let mut weak = Controller::new(&weak_robot, ControllerSettings::default()).expect("controller");
    weak.reset(&q).expect("reset");
    // Holding the pose (nothing binds), then a base pitch acceleration the sole cannot give
    // (the QP's cones bind), then the weak motors.
    for (swing_left, pitch, weak_motors) in [
        (false, 0.0, false),
        (true, 0.0, false),
        (true, 100.0, false),
        (false, 0.0, true),
    ] {
        let binds = pitch > 0.0 || weak_motors;
        let ctrl = if weak_motors { &mut weak } else { &mut ctrl };
        let targets = Targets {
            com: [com, V3::zeros(), V3::new(0.03 * pitch, 0.0, 0.0)],
            ham: [[0.01, 0.0], [0.0, 0.0]],
            base: (M3::identity(), V3::zeros(), V3::new(0.0, pitch, 0.0)),
            feet: [foot(left, !swing_left), foot(right, true)],
        };
        let first = ctrl.compute(&q, &v, &targets).expect("first tick");
        assert_eq!(first.active_constraints > 0, binds, "pitch {pitch}");
        let before = allocations();
        for _ in 0..100 {
            let out = ctrl.compute(&q, &v, &targets).expect("tick");
            assert!(out.tau.iter().all(|t| t.is_finite()));
        }
        let after = allocations();
        assert_eq!(
            after - before,
            0,
            "{} allocations in 100 ticks ({} support, pitch {pitch}, weak {weak_motors})",
            after - before,
            if swing_left { "single" } else { "double" }
        );
    }
}

/// What a simulator does in each counted window.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Scenario {
    /// Standing under the implicit PD.
    Standing,
    /// A foot pulled up (an upward force on its link of 0.9 m g for 60 ms; the left one in the
    /// first window, the right one in the second) and put down again: its contact pairs lose
    /// every point and find new ones.
    FootLift,
    /// A sideways push on the base (0.6 m g for 80 ms, to the left in the first window, to the
    /// right in the second): the robot rocks on its feet's edges (the feet's contact points
    /// change).
    Push,
}

/// Steps before the first counted window, and in each window.
const WARM_UP: usize = 50;
const COUNTED: usize = 200;

/// Allocations in two windows of `COUNTED` steps of the simulator after `WARM_UP` settling
/// steps (the robot standing under the implicit PD), `scenario` happening in each window (the
/// second sees it a second time); panics when the scenario did not do what it says (the foot
/// did not leave the ground and come back, the contact points did not change).
/// `GZMP_ALLOC_BACKTRACE=1` prints a backtrace for each allocation counted.
fn simulator_allocations(
    robot: &common::SimRobot,
    iterations: usize,
    collisions: gzmp::sim::Collisions,
    scenario: Scenario,
    reference: rapier3d_f64::dynamics::MultibodyReference,
) -> [usize; 2] {
    use gzmp::dynamics::spatial::V3;
    use gzmp::sim::{Push, SimSettings, Simulator};
    let trace = std::env::var("GZMP_ALLOC_BACKTRACE").as_deref() == Ok("1");
    let settings = SimSettings {
        iterations,
        feet: robot.feet.clone(),
        collisions,
        ..Default::default()
    };
    let dt = settings.dt;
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
    let weight = robot.model.mass() * gzmp::dynamics::STANDARD_GRAVITY;
    let foot_body = |k: usize| {
        let f = robot
            .model
            .frame_index(robot.feet[k].name())
            .expect("foot frame");
        robot.model.frames[f].body.expect("foot body")
    };
    for window in 0..2 {
        let t0 = (WARM_UP + window * COUNTED) as f64 * dt;
        let push = match scenario {
            Scenario::Standing => None,
            Scenario::FootLift => Some(Push {
                body: foot_body(window),
                point: V3::zeros(),
                force: V3::new(0.0, 0.0, 0.9 * weight),
                start: t0 + 0.02,
                end: t0 + 0.08,
            }),
            Scenario::Push => Some(Push {
                body: 0,
                point: V3::zeros(),
                // the other way in the second window (back onto both feet)
                force: V3::new(0.0, if window == 0 { 0.6 } else { -0.6 } * weight, 0.0),
                start: t0 + 0.02,
                end: t0 + 0.1,
            }),
        };
        if let Some(push) = push {
            sim.add_push(push).expect("push");
        }
    }
    for _ in 0..WARM_UP {
        sim.step_pd(&zeros, &pd).expect("step");
    }
    let mut counted = [0; 2];
    for (window, counted) in counted.iter_mut().enumerate() {
        let on_both = sim.contacts().feet.iter().all(|f| f.in_contact());
        assert!(window > 0 || on_both, "{} stands on both feet", robot.name);
        let (mut lifted, mut points) = (false, [[usize::MAX, 0]; 2]);
        let before = allocations();
        TRACE.with(|t| t.set(trace));
        for _ in 0..COUNTED {
            sim.step_pd(&zeros, &pd).expect("step");
            for (k, range) in points.iter_mut().enumerate() {
                let n = sim.contacts().feet[k].points;
                lifted |= k == window && n == 0;
                *range = [range[0].min(n), range[1].max(n)];
            }
        }
        TRACE.with(|t| t.set(false));
        *counted = allocations() - before;
        let down = sim.contacts().feet[window].in_contact();
        match scenario {
            Scenario::FootLift => assert!(
                lifted && down,
                "{} (window {window}): the foot lifted {lifted}, down again {down}",
                robot.name
            ),
            Scenario::Push => assert!(
                points.iter().any(|[low, high]| low < high),
                "{} (window {window}): the feet's contact points stayed {points:?}",
                robot.name
            ),
            Scenario::Standing => {}
        }
    }
    counted
}

/// No allocation in a simulator step once warmed up (issue 26): biped12, and G1 and Talos
/// from example-robot-data (required unless `GZMP_ALLOW_MISSING_ROBOTS=1`), standing, a foot
/// lifted and put down, a push; 1 and 4 solver iterations; the feet only and every URDF
/// shape colliding with the ground.
///
/// One exception, counted and bounded: with every URDF shape colliding, a push moves
/// colliders out of their broad-phase margins into places they had not been, broad-phase
/// pairs appear and vanish, and the buffers that hold them grow to a new high-water mark (a
/// `Vec` doubling, so a few times in a simulation's life): parry's BVH (the free-node list in
/// `Bvh::remove`, the incremental optimizer's `optimization_roots`, `rebuild_leaves` and
/// pseudo-leaf queue) and rapier's broad and narrow phases (the `stale_pairs` workspace of
/// `BroadPhaseBvh::update`, the retired-pairs pool of `NarrowPhase::remove_pair`). Measured:
/// 0 to 3 allocations per 200-step window with a push, at most `PUSH_WITH_ALL_SHAPES`.
#[test]
fn a_simulator_step_allocates_nothing() {
    use gzmp::sim::Collisions;
    use rapier3d_f64::dynamics::MultibodyReference;
    const PUSH_WITH_ALL_SHAPES: usize = 8;
    let mut failures = Vec::new();
    for robot in common::sim_robots_required() {
        for collisions in [Collisions::None, Collisions::All] {
            for iterations in [1, 4] {
                for scenario in [Scenario::Standing, Scenario::FootLift, Scenario::Push] {
                    let [first, second] = simulator_allocations(
                        &robot,
                        iterations,
                        collisions,
                        scenario,
                        MultibodyReference::Tree,
                    );
                    eprintln!(
                        "{} {collisions:?} {iterations} iteration(s) {scenario:?}: {first} \
                         then {second} allocations in 2 x {COUNTED} steps",
                        robot.name
                    );
                    let allowed = if collisions == Collisions::All && scenario == Scenario::Push {
                        PUSH_WITH_ALL_SHAPES
                    } else {
                        0
                    };
                    if first > allowed || second > allowed {
                        failures.push(format!(
                            "{} {collisions:?} {iterations} it. {scenario:?}: {first}, {second}",
                            robot.name
                        ));
                    }
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "allocations in 2 x {COUNTED} steps: {failures:?}"
    );
}

/// Upstream's multibody allocates every substep (copies of its matrices for two LUs, their
/// permutations, the energy guard's vectors): the counter sees them, the patched one does not.
#[test]
fn upstreams_multibody_allocates_per_step() {
    use gzmp::sim::Collisions;
    use rapier3d_f64::dynamics::MultibodyReference;
    let robot = common::sim_robots().remove(0);
    for iterations in [1, 4] {
        let run = |reference| {
            simulator_allocations(
                &robot,
                iterations,
                Collisions::None,
                Scenario::Standing,
                reference,
            )
        };
        let (tree, upstream) = (
            run(MultibodyReference::Tree)[0],
            run(MultibodyReference::Unpatched)[0],
        );
        eprintln!(
            "{iterations} iteration(s): {tree} allocations in {COUNTED} steps, upstream {upstream}"
        );
        assert!(
            upstream >= COUNTED * iterations && tree == 0,
            "{tree} allocations, upstream's multibody {upstream} in {COUNTED} steps"
        );
    }
}

/// gzmp's ground dispatcher (`gzmp::sim::ground`, parry's half-space manifold without its
/// allocation) changes no number: the same q, v and contact forces, bit for bit, as parry's
/// default dispatcher over 450 steps with pushes and a foot lifted, every URDF shape colliding.
#[test]
fn the_ground_dispatcher_changes_no_number() {
    use gzmp::dynamics::spatial::V3;
    use gzmp::sim::{Collisions, Push, SimSettings, Simulator};
    use rapier3d_f64::geometry::NarrowPhase;
    for robot in common::sim_robots_required() {
        for iterations in [1, 4] {
            let run = |parrys: bool| {
                let settings = SimSettings {
                    iterations,
                    feet: robot.feet.clone(),
                    collisions: Collisions::All,
                    ..Default::default()
                };
                let mut sim = Simulator::new(&robot.model, settings).expect("simulator");
                // (`reset` builds the world anew: swap the narrow phase after it, before the
                // first step has found a pair)
                sim.reset(&robot.q0, None).expect("reset");
                if parrys {
                    sim.rapier_mut().world.narrow_phase = NarrowPhase::new();
                }
                let weight = robot.model.mass() * gzmp::dynamics::STANDARD_GRAVITY;
                for (body, force, start) in [
                    (0, V3::new(0.0, 0.6 * weight, 0.0), 0.07),
                    (0, V3::new(0.0, -0.6 * weight, 0.0), 0.27),
                ] {
                    let push = Push {
                        body,
                        point: V3::zeros(),
                        force,
                        start,
                        end: start + 0.08,
                    };
                    sim.add_push(push).expect("push");
                }
                let zeros = robot.no_torques();
                let pd = robot.holding_pd();
                let mut trace = Vec::new();
                for _ in 0..450 {
                    sim.step_pd(&zeros, &pd).expect("step");
                    let (q, v) = sim.state().expect("state");
                    let f = sim.contacts().total.force;
                    trace.extend(q.iter().chain(&v).chain(f.iter()).map(|x| x.to_bits()));
                }
                trace
            };
            assert!(
                run(false) == run(true),
                "{} at {iterations} iteration(s): the ground dispatcher changed the numbers",
                robot.name
            );
        }
    }
}
