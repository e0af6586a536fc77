//! rapier's multibody on the kinematic tree (the vendored rapier3d-f64, see
//! `vendor/rapier3d-f64/PATCHES.md`) against upstream's dense multibody, kept in the vendored
//! crate as a run-time reference (feature `dense-reference`, tests only):
//!
//! * `TreeProducts` (every per-link product restricted to the link's ancestor DoFs, upstream's
//!   dense LUs) reproduces `Unpatched` bit for bit over whole simulations: q, v, contact forces,
//!   applied torques, on biped12, G1 and Talos at 1 and 4 iterations, 5 s of standing with a
//!   push and the random disturbance;
//! * `Tree` (the factorizations on the tree pattern and the sparse solves) agrees with it at the
//!   matrix level on random trees (M, the acceleration matrix, their solves, the constraint rows
//!   J and M⁻¹Jᵀ, to 1e-12 relative) and step by step from 1,000 states of a disturbed stepping motion
//!   (Δv⁺ and contact forces to 1e-9 relative).
//!
//! G1 and Talos come from `example-robot-data`: missing, these tests fail (see
//! `common::sim_robots_required`).

#[path = "../../benches/common/mod.rs"]
mod common;

use common::{sim_robots_required, SimRobot};
use gzmp::dynamics::configuration::SplitMix64;
use gzmp::dynamics::spatial::V3;
use gzmp::sim::{Collisions, JointPd, Push, RandomDisturbance, SimSettings, Simulator};
use rapier3d_f64::dynamics::MultibodyReference;
use rapier3d_f64::math::{AngVector, Vector};
use rapier3d_f64::prelude::*;

/// Sets the linear algebra of the simulator's multibody (after every reset: it rebuilds it).
fn set_reference(sim: &mut Simulator, reference: MultibodyReference) {
    let robot = sim.rapier_mut();
    let mb = robot
        .world
        .multibody_joints
        .get_multibody_mut(robot.multibody)
        .expect("multibody");
    mb.set_reference(reference);
}

fn simulator(robot: &SimRobot, iterations: usize) -> Simulator {
    let settings = SimSettings {
        iterations,
        feet: robot.feet.clone(),
        collisions: Collisions::None,
        ..Default::default()
    };
    Simulator::new(&robot.model, settings).expect("simulator")
}

/// Everything a step produces that the walks read.
#[derive(Debug, PartialEq)]
struct Record {
    q: Vec<f64>,
    v: Vec<f64>,
    applied: Vec<f64>,
    forces: Vec<[f64; 3]>,
}

fn record(sim: &Simulator) -> Record {
    let (q, v) = sim.state().expect("state");
    let c = sim.contacts();
    let mut forces: Vec<[f64; 3]> = c.feet.iter().map(|f| f.force.into()).collect();
    forces.push(c.total.force.into());
    Record {
        q,
        v,
        applied: sim.applied_torque().to_vec(),
        forces,
    }
}

/// 5 s standing under the benches' implicit PD, a 0.3 s push on the base at 1 s (20 % of the
/// weight) and the paper's random disturbance (5 % of the weight, every 0.2 s).
fn standing_run(robot: &SimRobot, iterations: usize, reference: MultibodyReference) -> Vec<Record> {
    let mut sim = simulator(robot, iterations);
    let weight = robot.model.mass() * 9.81;
    sim.add_push(Push {
        body: 0,
        point: V3::zeros(),
        force: V3::new(0.2 * weight, 0.05 * weight, 0.0),
        start: 1.0,
        end: 1.3,
    })
    .expect("push");
    sim.set_random_disturbance(Some(RandomDisturbance::new(
        0,
        V3::zeros(),
        0.05 * weight,
        0.2,
        1.0,
        7,
    )))
    .expect("disturbance");
    sim.reset(&robot.q0, None).expect("reset");
    set_reference(&mut sim, reference);
    let zeros = robot.no_torques();
    let pd = robot.holding_pd();
    (0..5000)
        .map(|_| {
            sim.step_pd(&zeros, &pd).expect("step");
            record(&sim)
        })
        .collect()
}

#[test]
fn tree_products_reproduce_upstream_bit_for_bit() {
    for robot in sim_robots_required() {
        for iterations in [1, 4] {
            let reference = standing_run(&robot, iterations, MultibodyReference::Unpatched);
            let patched = standing_run(&robot, iterations, MultibodyReference::TreeProducts);
            for (k, (a, b)) in reference.iter().zip(&patched).enumerate() {
                assert_eq!(
                    a,
                    b,
                    "{} at {iterations} iterations, step {}",
                    robot.name,
                    k + 1
                );
            }
            // the run moved: the push and the disturbance were felt
            let x: Vec<f64> = reference.iter().map(|r| r.q[0]).collect();
            let span = x.iter().cloned().fold(f64::MIN, f64::max)
                - x.iter().cloned().fold(f64::MAX, f64::min);
            assert!(span > 1e-3, "{}: the base moved only {span} m", robot.name);
        }
    }
}

fn relative(a: &[f64], b: &[f64]) -> f64 {
    let d: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt();
    let n: f64 = b.iter().map(|y| y * y).sum::<f64>().sqrt();
    d / n.max(f64::MIN_POSITIVE)
}

/// States of a disturbed stepping motion: the PD targets lift each foot in turn (hip, knee and
/// ankle pitch of one leg), under the random disturbance.
fn stepping_states(robot: &SimRobot, n: usize) -> Vec<(Vec<f64>, Vec<f64>)> {
    let mut sim = simulator(robot, 1);
    let weight = robot.model.mass() * 9.81;
    sim.set_random_disturbance(Some(RandomDisturbance::new(
        0,
        V3::zeros(),
        0.05 * weight,
        0.05,
        1.0,
        3,
    )))
    .expect("disturbance");
    sim.reset(&robot.q0, None).expect("reset");
    let names = robot.model.joint_names();
    let find = |side: &str, part: &str| {
        names
            .iter()
            .position(|j| j.to_lowercase().contains(side) && j.contains(part))
    };
    let legs: Vec<[Option<usize>; 3]> = [("l", "left"), ("r", "right")]
        .iter()
        .map(|(short, long)| {
            let side = |part| find(&format!("{long}_"), part).or(find(&format!("{short}_"), part));
            // biped12 and G1 name them; Talos' legs are leg_SIDE_1..6 (3: hip pitch, 4: knee,
            // 5: ankle pitch)
            let talos = |k: usize| find(&format!("leg_{long}_{k}"), "joint");
            [
                side("hip_pitch").or(talos(3)),
                side("knee").or(talos(4)),
                side("ankle_pitch").or(talos(5)),
            ]
        })
        .collect();
    let zeros = vec![0.0; robot.kp.len()];
    let mut target = robot.q0[7..].to_vec();
    let mut states = Vec::with_capacity(n);
    let every = 3;
    for step in 0..n * every {
        let t = step as f64 * 1e-3;
        let phase = (2.0 * std::f64::consts::PI * 1.5 * t).sin();
        for (side, leg) in legs.iter().enumerate() {
            let lift = if (side == 0) == (phase > 0.0) {
                0.25 * phase.abs()
            } else {
                0.0
            };
            for (joint, sign) in leg.iter().zip([-1.0, 2.0, -1.0]) {
                if let Some(j) = joint {
                    target[*j] = robot.q0[7 + j] + sign * lift;
                }
            }
        }
        let pd = JointPd {
            q_target: Some(&target),
            v_target: None,
            kp: &robot.kp,
            kd: &robot.kd,
        };
        sim.step_pd(&zeros, &pd).expect("stepping");
        if step % every == every - 1 {
            states.push(sim.state().expect("state"));
        }
    }
    states
}

#[test]
fn tree_factorizations_agree_with_upstream_step_by_step() {
    for robot in sim_robots_required() {
        let states = stepping_states(&robot, 1000);
        let zeros = robot.no_torques();
        let pd = robot.holding_pd();
        let mut sims = [simulator(&robot, 1), simulator(&robot, 1)];
        let (mut worst_dv, mut worst_f, mut in_contact, mut moving) = (0.0f64, 0.0f64, 0, 0);
        for (q, v) in &states {
            let mut out = Vec::new();
            for (sim, reference) in sims
                .iter_mut()
                .zip([MultibodyReference::Unpatched, MultibodyReference::Tree])
            {
                sim.reset(q, Some(v)).expect("reset");
                set_reference(sim, reference);
                sim.step_pd(&zeros, &pd).expect("step");
                let (_, v1) = sim.state().expect("state");
                let dv: Vec<f64> = v1.iter().zip(v).map(|(a, b)| a - b).collect();
                let c = sim.contacts();
                let f: Vec<f64> = c
                    .feet
                    .iter()
                    .flat_map(|f| f.force.iter().copied())
                    .collect();
                out.push((dv, f));
            }
            let (dense, tree) = (&out[0], &out[1]);
            worst_dv = worst_dv.max(relative(&tree.0, &dense.0));
            if dense.1.iter().any(|x| *x != 0.0) {
                in_contact += 1;
                worst_f = worst_f.max(relative(&tree.1, &dense.1));
            }
            moving += (v.iter().map(|x| x.abs()).fold(0.0, f64::max) * 1e-3 >= 1e-3) as usize;
        }
        eprintln!(
            "{}: {} states ({in_contact} in contact, {moving} with the energy guard on): \
             Δv⁺ {worst_dv:.2e}, contact forces {worst_f:.2e} relative",
            robot.name,
            states.len()
        );
        assert!(
            in_contact > states.len() / 2,
            "{}: few contacts",
            robot.name
        );
        assert!(
            worst_dv <= 1e-9,
            "{}: Δv⁺ differs by {worst_dv:e}",
            robot.name
        );
        assert!(
            worst_f <= 1e-9,
            "{}: contact forces differ by {worst_f:e}",
            robot.name
        );
    }
}

/// A random multibody: `n` links, parents drawn by `shape`, revolute / prismatic / spherical
/// joints, random masses, inertias, anchors, coordinates, velocities, damping, armature,
/// springs and body forces; `kinematic` marks one link kinematic.
fn random_tree(
    seed: u64,
    n: usize,
    shape: &str,
    fixed_root: bool,
    kinematic: bool,
) -> (RigidBodySet, MultibodyJointSet, MultibodyIndex) {
    let mut rng = SplitMix64::new(seed);
    let mut u = move || rng.uniform() * 2.0 - 1.0; // U[-1, 1]
    let mut bodies = RigidBodySet::new();
    let mut joints = MultibodyJointSet::new();
    let mut handles = Vec::new();
    for i in 0..n {
        let builder = if i == 0 && fixed_root {
            RigidBodyBuilder::fixed()
        } else {
            RigidBodyBuilder::dynamic()
        };
        let mass = 1.0 + 0.9 * u();
        let principal = Vector::new(0.02 + 0.01 * u(), 0.02 + 0.01 * u(), 0.02 + 0.01 * u());
        let frame = Rotation::from_scaled_axis(Vector::new(u(), u(), u()));
        let props = MassProperties::with_principal_inertia_frame(
            Vector::new(0.05 * u(), 0.05 * u(), 0.05 * u()),
            mass,
            principal * mass,
            frame,
        );
        let body = builder
            .additional_mass_properties(props)
            .translation(Vector::new(0.1 * i as f64, 0.0, 0.0))
            .linvel(Vector::new(u(), u(), u()))
            .angvel(Vector::new(u(), u(), u()))
            .can_sleep(false)
            .build();
        let h = bodies.insert(body);
        // (the mass properties are computed by the pipeline; do it here)
        bodies[h].recompute_mass_properties_from_colliders(&ColliderSet::new());
        handles.push(h);
    }
    for i in 1..n {
        let parent = match shape {
            "chain" => i - 1,
            _ => ((u() * 0.5 + 0.5) * i as f64).floor().min((i - 1) as f64) as usize,
        };
        let axis = Vector::new(u(), u(), u()).normalize();
        let anchor1 = Vector::new(0.2 * u(), 0.2 * u(), 0.2 * u());
        let anchor2 = Vector::new(0.1 * u(), 0.1 * u(), 0.1 * u());
        let kind = (u() * 1.5 + 1.5) as usize; // 0, 1, 2
        let joint: GenericJoint = match kind {
            0 => PrismaticJointBuilder::new(axis)
                .local_anchor1(anchor1)
                .local_anchor2(anchor2)
                .build()
                .into(),
            1 => SphericalJointBuilder::new()
                .local_anchor1(anchor1)
                .local_anchor2(anchor2)
                .build()
                .into(),
            _ => RevoluteJointBuilder::new(axis)
                .local_anchor1(anchor1)
                .local_anchor2(anchor2)
                .build()
                .into(),
        };
        joints
            .insert(handles[parent], handles[i], joint, true)
            .expect("a tree");
    }
    let index = joints
        .rigid_body_link(handles[n - 1])
        .expect("link")
        .multibody;
    let mb = joints.get_multibody_mut(index).expect("multibody");
    mb.forward_kinematics(&bodies, true);
    let nd = mb.ndofs();
    let disp: Vec<f64> = (0..nd).map(|_| 0.5 * u()).collect();
    mb.apply_displacements(&disp);
    for k in 0..nd {
        mb.generalized_velocity_mut()[k] = 2.0 * u();
        mb.damping_mut()[k] = 0.5 + 0.5 * u();
        mb.armature_mut()[k] = 0.01 * (1.0 + u());
    }
    for l in 1..mb.num_links() {
        let link = mb.link_mut(l).expect("link");
        let ndofs = link.joint.ndofs();
        if ndofs == 1 {
            let locked = link.joint.data.locked_axes.bits();
            let axis = (0..6)
                .find(|a| (locked >> a) & 1 == 0)
                .expect("a free axis");
            link.joint.set_spring(axis, 50.0 * (1.0 + u()), 0.1 * u());
        }
    }
    if kinematic {
        let l = 1 + ((u() * 0.5 + 0.5) * (mb.num_links() - 1) as f64) as usize;
        mb.link_mut(l.min(mb.num_links() - 1))
            .expect("link")
            .joint
            .kinematic = true;
    }
    for h in &handles {
        let rb = &mut bodies[*h];
        rb.add_force(Vector::new(10.0 * u(), 10.0 * u(), 10.0 * u()), true);
        rb.add_torque(AngVector::new(u(), u(), u()), true);
    }
    (bodies, joints, index)
}

#[test]
fn tree_matrices_and_solves_agree_with_upstream_on_random_trees() {
    let mut cases = 0;
    for seed in 0..40u64 {
        let shape = ["chain", "branches"][(seed % 2) as usize];
        let fixed_root = seed % 4 >= 2;
        let kinematic = seed % 8 >= 6;
        let n = 2 + (seed as usize * 7) % 30;
        let dt = 1e-3 * (1 + seed % 4) as f64;
        let mut results = Vec::new();
        let mut removed: Vec<usize> = Vec::new();
        for reference in [MultibodyReference::Unpatched, MultibodyReference::Tree] {
            let (mut bodies, mut joints, index) =
                random_tree(seed, n, shape, fixed_root, kinematic);
            let mb = joints.get_multibody_mut(index).expect("multibody");
            mb.set_reference(reference);
            mb.reference_update_dynamics(dt, &mut bodies);
            let nd = mb.ndofs();
            let (m, a) = mb.reference_matrices();
            let (m, a) = (m.clone(), a.clone());
            let b: Vec<f64> = (0..nd).map(|k| ((k * 37 + 11) % 17) as f64 - 8.0).collect();
            let mut xm = b.clone();
            mb.solve_augmented_mass(&mut xm);
            let mut xa = b.clone();
            mb.reference_solve_acceleration_matrix(&mut xa);
            let acc = mb
                .generalized_acceleration()
                .iter()
                .copied()
                .collect::<Vec<_>>();
            let rows: Vec<_> = (0..mb.num_links())
                .map(|l| {
                    mb.reference_constraint_row(
                        l,
                        Vector::new(0.3, -0.5, 0.8),
                        AngVector::new(0.1, 0.2, -0.3),
                    )
                })
                .collect();
            removed = (0..mb.num_links())
                .map(|l| mb.link(l).expect("link"))
                .filter(|l| l.joint.kinematic)
                .flat_map(|l| l.assembly_id()..l.assembly_id() + l.joint.ndofs())
                .collect();
            results.push((m, a, xm, xa, acc, rows));
        }
        let (d, t) = (&results[0], &results[1]);
        // the matrices are full ones (a random tree couples its DoFs)
        let off: f64 = (0..d.0.nrows())
            .flat_map(|i| (0..i).map(move |j| (i, j)))
            .map(|(i, j)| d.0[(i, j)].abs())
            .fold(0.0, f64::max);
        assert!(
            off > 1e-3 || d.0.nrows() < 2,
            "seed {seed}: M is diagonal ({off:e})"
        );
        let label = format!(
            "seed {seed}: {n} links, {shape}, fixed root {fixed_root}, kinematic {kinematic}"
        );
        // upstream moves the kinematic DoFs to the end of its matrices (and clears them)
        let kept: Vec<usize> = (0..t.0.nrows()).filter(|k| !removed.contains(k)).collect();
        assert_eq!(kinematic, !removed.is_empty(), "{label}: kinematic DoFs");
        for (m, what) in [(0, "augmented mass"), (1, "acceleration matrix")] {
            let (dm, tm) = if m == 0 { (&d.0, &t.0) } else { (&d.1, &t.1) };
            let scale = dm.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            for (a, &i) in kept.iter().enumerate() {
                for (b, &j) in kept.iter().enumerate() {
                    let e = (dm[(a, b)] - tm[(i, j)]).abs();
                    assert!(
                        e <= 1e-12 * scale,
                        "{label}: {what} ({i}, {j}) differs by {e:e}"
                    );
                }
            }
        }
        for (what, x, y) in [
            ("M⁻¹b", &t.2, &d.2),
            ("A⁻¹b", &t.3, &d.3),
            ("free acceleration", &t.4, &d.4),
        ] {
            let r = relative(x, y);
            assert!(r <= 1e-12, "{label}: {what} differs by {r:e}");
        }
        for (l, (rt, rd)) in t.5.iter().zip(&d.5).enumerate() {
            // (the tree's body Jacobians shift each column by one cross product: round-off)
            let pattern = |j: &[f64]| j.iter().map(|x| *x != 0.0).collect::<Vec<_>>();
            let (jt, jd) = (rt.0.as_slice(), rd.0.as_slice());
            assert_eq!(pattern(jt), pattern(jd), "{label}: J's pattern of link {l}");
            let r = relative(jt, jd);
            assert!(r <= 1e-12, "{label}: J of link {l} differs by {r:e}");
            let r = relative(rt.1.as_slice(), rd.1.as_slice());
            assert!(r <= 1e-12, "{label}: M⁻¹J of link {l} differs by {r:e}");
            assert!(
                (rt.2 - rd.2).abs() <= 1e-12 * rd.2.abs().max(1e-300),
                "{label}: JᵀM⁻¹J"
            );
            assert!(
                (rt.3 - rd.3).abs() <= 1e-12 * (rd.3.abs() + 1.0),
                "{label}: Jv"
            );
        }
        cases += 1;
    }
    assert_eq!(cases, 40);
}
