//! Tests of the pattern controller.
use super::*;
use crate::dynamics::crba::crba;
use crate::dynamics::kinematics::placements;
use crate::dynamics::spatial::M3;
use crate::robot::testing::{bent_knee_pose, biped12};

/// M v̇ + b − Σ J_iᵀ f_i = [0; τ] (CRBA and RNEA, independently), the stance constraint
/// holds, and a swing task is met exactly when it is the only one left.
#[test]
fn torques_accelerations_and_wrenches_satisfy_the_dynamics() {
    let robot = biped12();
    let model = &robot.model;
    let nv = model.nv;
    let q = bent_knee_pose(model);
    let v: Vec<f64> = (0..nv).map(|i| 0.05 * ((i as f64) * 0.7).sin()).collect();
    let mut data = Data::new(model);
    placements(model, &mut data, &q);
    let soles = robot
        .sole_frames()
        .map(|f| frame_placement(model, &data, f));
    let com0 = crate::dynamics::centroidal::center_of_mass(model, &data);
    let foot = |f: usize, contact: bool| FootTarget {
        placement: soles[f],
        velocity: Motion::zero(),
        acceleration: Motion::new(V3::new(0.1, 0.0, 0.2), V3::zeros()),
        contact,
    };
    for swing_left in [false, true] {
        let targets = Targets {
            com: [
                com0 + V3::new(0.01, 0.0, 0.0),
                V3::zeros(),
                V3::new(0.2, -0.1, 0.0),
            ],
            ham: [[0.01, -0.02], [0.0, 0.0]],
            base: (M3::identity(), V3::zeros(), V3::zeros()),
            feet: [foot(0, !swing_left), foot(1, true)],
        };
        let mut ctrl = Controller::new(&robot, ControllerSettings::default()).unwrap();
        ctrl.reset(&q).unwrap();
        let out = ctrl.compute(&q, &v, &targets).unwrap().clone();
        assert!(
            out.base_residual < 1e-9,
            "base residual {}",
            out.base_residual
        );
        // M v̇ + b − Σ Jᵀ f with CRBA and the bias from RNEA at a = 0.
        let mut m = vec![0.0; nv * nv];
        crba(model, &mut data, &q, &mut m);
        rnea(
            model,
            &mut data,
            &q,
            &v,
            &vec![0.0; nv],
            None,
            Gravity::Included,
        );
        let bias = data.out.clone();
        placements(model, &mut data, &q);
        let mut gen_force: Vec<f64> = (0..nv)
            .map(|r| {
                (0..nv)
                    .map(|c| m[r * nv + c] * out.acceleration[c])
                    .sum::<f64>()
                    + bias[r]
            })
            .collect();
        let mut jac = vec![0.0; 6 * nv];
        for (i, frame) in robot.sole_frames().into_iter().enumerate() {
            frame_jacobian(model, &data, frame, Reference::LocalWorldAligned, &mut jac);
            let w = out.wrenches[i].to_array();
            for (c, g) in gen_force.iter_mut().enumerate() {
                *g -= (0..6).map(|r| jac[r * nv + c] * w[r]).sum::<f64>();
            }
            if targets.feet[i].contact {
                assert!(out.wrenches[i].lin.z >= 0.0, "normal force must not pull");
            }
        }
        for (r, g) in gen_force.iter().enumerate() {
            let expected = if r < 6 { 0.0 } else { out.tau[r - 6] };
            assert!((g - expected).abs() < 1e-8, "row {r}: {g} vs {expected}");
        }
        if swing_left {
            assert_eq!(out.wrenches[0], Force::zero());
        }
    }
}

#[test]
fn bad_settings_and_states_are_refused() {
    let robot = biped12();
    let bad = ControllerSettings {
        base_weight: f64::NAN,
        ..Default::default()
    };
    assert!(matches!(
        Controller::new(&robot, bad),
        Err(Error::InvalidArgument(m)) if m.contains("base_weight")
    ));
    let mut ctrl = Controller::new(&robot, ControllerSettings::default()).unwrap();
    let q = bent_knee_pose(&robot.model);
    let targets = Targets {
        com: [V3::zeros(); 3],
        ham: [[0.0; 2]; 2],
        base: (M3::identity(), V3::zeros(), V3::zeros()),
        feet: [FootTarget {
            placement: Se3::identity(),
            velocity: Motion::zero(),
            acceleration: Motion::zero(),
            contact: false,
        }; 2],
    };
    let nv = robot.model.nv;
    let err = ctrl.compute(&q, &vec![0.0; nv], &targets).unwrap_err();
    assert!(err.to_string().contains("no foot is in contact"));
    let err = ctrl.compute(&q[..5], &vec![0.0; nv], &targets).unwrap_err();
    assert!(err.to_string().contains("nq"));
}

#[test]
fn a_legs_only_biped_has_no_upper_body() {
    let robot = biped12();
    let ctrl = Controller::new(&robot, ControllerSettings::default()).unwrap();
    assert!(ctrl.upper_body().is_empty());
}

/// The full problem of one tick over x = (v̇, f) written independently of the controller's
/// reduction — the base rows of M v̇ + b = Jᵀ f from CRBA and RNEA (not A_g), the effort
/// limits on M_a v̇ + b_a − J_aᵀ f — and solved by an interior-point solver (clarabel).
struct FullProblem {
    n: usize,
    nv: usize,
    k: usize,
    p: Vec<f64>,
    c: Vec<f64>,
    eq: Vec<f64>,
    eq_rhs: Vec<f64>,
    ineq: Vec<f64>,
    ineq_rhs: Vec<f64>,
    /// The equality-constrained solution v̇* and its split f*.
    least_squares: (Vec<f64>, [Force; 2]),
}

impl FullProblem {
    /// Rebuilds the tick's tasks after `ctrl.compute(q, v, targets)`.
    fn of(ctrl: &mut Controller, q: &[f64], v: &[f64], targets: &Targets) -> Self {
        let model = ctrl.model.clone();
        let nv = model.nv;
        let now = ctrl.measure(q, v);
        let stance = [targets.feet[0].contact, targets.feet[1].contact];
        ctrl.add_tasks(q, v, targets, &now, stance);
        let nc = ctrl.add_contacts(stance, &now);
        let h = ctrl.kkt.hessian.clone();
        let g = ctrl.kkt.gradient.clone();
        let rows = ctrl.kkt.constraints[..nc * nv].to_vec();
        let rhs = ctrl.kkt.constraint_rhs[..nc].to_vec();
        let vdot = ctrl.kkt.solve(nc).unwrap().to_vec();
        ctrl.output.acceleration.copy_from_slice(&vdot);
        let split = ctrl.reaction(stance, &now);
        let mut data = Data::new(&model);
        let mut m = vec![0.0; nv * nv];
        crba(&model, &mut data, q, &mut m);
        rnea(
            &model,
            &mut data,
            q,
            v,
            &vec![0.0; nv],
            None,
            Gravity::Included,
        );
        let b = data.out.clone();
        let feet: Vec<usize> = (0..2).filter(|&i| stance[i]).collect();
        let k = feet.len();
        let n = nv + 6 * k;
        let weight = model.mass() * model.gravity.norm();
        // Cost ½ xᵀ P x + cᵀ x: the tasks' ½ v̇ᵀ H v̇ − gᵀ v̇ and w_f ½ ‖f − f*‖²_W.
        let mut p = vec![0.0; n * n];
        let mut c = vec![0.0; n];
        for i in 0..nv {
            for j in 0..nv {
                p[i * n + j] = h[(i, j)];
            }
            c[i] = -g[i];
        }
        for (j, &foot) in feet.iter().enumerate() {
            let w = split.wrenches[foot].to_array();
            let lever = ctrl.sole_half[foot][0];
            for (r, wr) in w.iter().enumerate() {
                let scale = if r < 3 { weight } else { weight * lever };
                let wf = ctrl.settings.force_weight / (scale * scale);
                let at = nv + 6 * j + r;
                p[at * n + at] = wf;
                c[at] = -wf * wr;
            }
        }
        // E x = e: the soles, then the base rows of the dynamics.
        let ne = 6 * k + 6;
        let mut eq = vec![0.0; ne * n];
        let mut eq_rhs = vec![0.0; ne];
        for r in 0..6 * k {
            eq[r * n..r * n + nv].copy_from_slice(&rows[r * nv..(r + 1) * nv]);
            eq_rhs[r] = rhs[r];
        }
        let dyn_row = |r: usize, eq: &mut [f64]| {
            let mut row = vec![0.0; n];
            row[..nv].copy_from_slice(&m[r * nv..(r + 1) * nv]);
            for (j, &foot) in feet.iter().enumerate() {
                for s in 0..6 {
                    row[nv + 6 * j + s] = -ctrl.foot_jacobians[foot][s * nv + r];
                }
            }
            eq[..n].copy_from_slice(&row);
        };
        for r in 0..6 {
            dyn_row(r, &mut eq[(6 * k + r) * n..]);
            eq_rhs[6 * k + r] = -b[r];
        }
        // A x ≤ d: the cones, then ±τ ≤ τ_max.
        let mut ineq = Vec::new();
        let mut ineq_rhs = Vec::new();
        for (j, &foot) in feet.iter().enumerate() {
            let cone = wrench_cone(ctrl.sole_half[foot], ctrl.pyramid(), &now.feet[foot].0.rot);
            for row in &cone {
                let mut a = vec![0.0; n];
                a[nv + 6 * j..nv + 6 * j + 6].copy_from_slice(row);
                ineq.extend(a);
                ineq_rhs.push(0.0);
            }
        }
        let mut tau_row = vec![0.0; n];
        for (r, (e, br)) in ctrl.effort.iter().zip(&b[6..]).enumerate() {
            if !e.is_finite() {
                continue;
            }
            dyn_row(6 + r, &mut tau_row);
            ineq.extend(tau_row.iter().copied());
            ineq_rhs.push(e - br);
            ineq.extend(tau_row.iter().map(|x| -x));
            ineq_rhs.push(e + br);
        }
        Self {
            n,
            nv,
            k,
            p,
            c,
            eq,
            eq_rhs,
            ineq,
            ineq_rhs,
            least_squares: (vdot, split.wrenches),
        }
    }

    fn cost(&self, x: &[f64]) -> f64 {
        let n = self.n;
        (0..n)
            .map(|i| {
                x[i] * (0.5 * (0..n).map(|j| self.p[i * n + j] * x[j]).sum::<f64>() + self.c[i])
            })
            .sum()
    }

    /// Largest equality residual and inequality excess of x (each row scaled by its norm).
    fn violation(&self, x: &[f64]) -> (f64, f64) {
        let n = self.n;
        let row = |a: &[f64]| -> (f64, f64) {
            let norm = a.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-12);
            (a.iter().zip(x).map(|(a, b)| a * b).sum::<f64>(), norm)
        };
        let mut eq: f64 = 0.0;
        for (i, e) in self.eq_rhs.iter().enumerate() {
            let (ax, norm) = row(&self.eq[i * n..(i + 1) * n]);
            eq = eq.max((ax - e).abs() / norm);
        }
        let mut ineq: f64 = 0.0;
        for (i, d) in self.ineq_rhs.iter().enumerate() {
            let (ax, norm) = row(&self.ineq[i * n..(i + 1) * n]);
            ineq = ineq.max((ax - d) / norm);
        }
        (eq, ineq)
    }

    /// The optimum by clarabel, on the problem scaled by `scale` (x = D x̃, D = diag(scale)),
    /// so that forces and accelerations are of one order.
    fn solve(&self, scale: &[f64]) -> Vec<f64> {
        use clarabel::algebra::CscMatrix;
        use clarabel::solver::{
            DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
            ZeroConeT,
        };
        let n = self.n;
        let csc = |rows: usize, dense: &[f64], upper: bool| {
            let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
            for c in 0..n {
                for r in 0..rows {
                    let x = dense[r * n + c];
                    if x != 0.0 && !(upper && r > c) {
                        rowval.push(r);
                        nzval.push(x);
                    }
                }
                colptr.push(rowval.len());
            }
            CscMatrix::new(rows, n, colptr, rowval, nzval)
        };
        let (ne, mi) = (self.eq_rhs.len(), self.ineq_rhs.len());
        let mut p_scaled = self.p.clone();
        for i in 0..n {
            for j in 0..n {
                p_scaled[i * n + j] *= scale[i] * scale[j];
            }
        }
        let p = csc(n, &p_scaled, true);
        let c: Vec<f64> = self.c.iter().zip(scale).map(|(c, d)| c * d).collect();
        let mut a_dense = self.eq.clone();
        a_dense.extend_from_slice(&self.ineq);
        for (k, x) in a_dense.iter_mut().enumerate() {
            *x *= scale[k % n];
        }
        let a = csc(ne + mi, &a_dense, false);
        let mut b = self.eq_rhs.clone();
        b.extend_from_slice(&self.ineq_rhs);
        let cones = [ZeroConeT(ne), NonnegativeConeT(mi)];
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .tol_gap_abs(1e-12)
            .tol_gap_rel(1e-12)
            .tol_feas(1e-12)
            .max_iter(300)
            .build()
            .unwrap();
        let mut solver = DefaultSolver::new(&p, &c, &a, &b, &cones, settings).unwrap();
        solver.solve();
        assert!(
            matches!(
                solver.solution.status,
                SolverStatus::Solved | SolverStatus::AlmostSolved
            ),
            "clarabel: {:?}",
            solver.solution.status
        );
        solver
            .solution
            .x
            .iter()
            .zip(scale)
            .map(|(x, d)| x * d)
            .collect()
    }
}

/// Targets around the pose with a base pitch acceleration `pitch` [rad/s²] and a COM
/// acceleration `com_acc` [m/s²] to ask for (large ones do not fit the soles).
fn demanding_targets(
    robot: &Robot,
    q: &[f64],
    swing_left: bool,
    pitch: f64,
    com_acc: V3,
) -> Targets {
    let model = &robot.model;
    let mut data = Data::new(model);
    placements(model, &mut data, q);
    let soles = robot
        .sole_frames()
        .map(|f| frame_placement(model, &data, f));
    let com = crate::dynamics::centroidal::center_of_mass(model, &data);
    let foot = |f: usize, contact: bool| FootTarget {
        placement: soles[f],
        velocity: Motion::zero(),
        acceleration: Motion::zero(),
        contact,
    };
    Targets {
        com: [com, V3::zeros(), com_acc],
        ham: [[0.0; 2], [0.0; 2]],
        base: (M3::identity(), V3::zeros(), V3::new(0.0, pitch, 0.0)),
        feet: [foot(0, !swing_left), foot(1, true)],
    }
}

/// The controller's solution is the optimum of the full QP (v̇, f) as clarabel solves it,
/// with the cones and effort limits binding or not: feasible, no costlier, the same torques
/// and wrenches; and when nothing binds it is the equality-constrained solution and its split.
#[test]
fn the_qp_is_the_full_problem_an_independent_solver_solves() {
    let mut robot = biped12();
    // Weaker motors too, so that the effort limits bind.
    let mut weak = biped12();
    for b in weak.model.bodies.iter_mut().skip(1) {
        b.effort *= 0.4;
    }
    let (mut active, mut inactive, mut effort_bound) = (0, 0, 0);
    for (r, robot) in [&mut robot, &mut weak].into_iter().enumerate() {
        let model = robot.model.clone();
        let nv = model.nv;
        let q = bent_knee_pose(&model);
        for trial in 0..24 {
            let swing_left = trial % 2 == 1;
            let s = trial as f64;
            let v: Vec<f64> = (0..nv)
                .map(|i| 0.1 * ((i as f64) * 0.9 + s).sin())
                .collect();
            let pitch = 40.0 * (0.7 * s).sin();
            let com_acc = V3::new(3.0 * (1.3 * s).cos(), 1.5 * (0.4 * s).sin(), 0.0);
            let targets = demanding_targets(robot, &q, swing_left, pitch, com_acc);
            let mut ctrl = Controller::new(robot, ControllerSettings::default()).unwrap();
            ctrl.reset(&q).unwrap();
            let out = ctrl.compute(&q, &v, &targets).unwrap().clone();
            let problem = FullProblem::of(&mut ctrl, &q, &v, &targets);
            let stance: Vec<usize> = (0..2).filter(|&i| targets.feet[i].contact).collect();
            let mut x = out.acceleration.clone();
            for &i in &stance {
                x.extend(out.wrenches[i].to_array());
            }
            let weight = model.mass() * 9.81;
            let mut scale = vec![1.0; nv];
            for _ in &stance {
                scale.extend([
                    weight,
                    weight,
                    weight,
                    0.1 * weight,
                    0.1 * weight,
                    0.1 * weight,
                ]);
            }
            let reference = problem.solve(&scale);
            let (eq, ineq) = problem.violation(&x);
            assert!(
                eq < 1e-8 && ineq < 1e-7,
                "robot {r} trial {trial}: violation {eq:e} / {ineq:e}"
            );
            let (cost, best) = (problem.cost(&x), problem.cost(&reference));
            assert!(
                cost <= best + 1e-7 * (1.0 + best.abs()),
                "robot {r} trial {trial}: cost {cost} > clarabel's {best}"
            );
            for (j, &i) in stance.iter().enumerate() {
                let w = out.wrenches[i].to_array();
                for c in 0..6 {
                    let d = (w[c] - reference[problem.nv + 6 * j + c]).abs();
                    assert!(d < 1e-3 * weight, "robot {r} trial {trial}: wrench {i}.{c} off by {d} (cost {cost} vs {best}, active {})", out.active_constraints);
                }
            }
            if out.active_constraints == 0 {
                inactive += 1;
                // Nothing binds: the least-squares solution and the split, untouched.
                assert_eq!(problem.least_squares.0, out.acceleration);
                assert_eq!(problem.least_squares.1, out.wrenches);
            } else {
                active += 1;
                if !ctrl
                    .effort
                    .iter()
                    .zip(&out.tau)
                    .all(|(e, t)| t.abs() < e - 1e-6)
                {
                    effort_bound += 1;
                }
            }
            assert!(out.effort_limits_held);
            assert!(out
                .tau
                .iter()
                .zip(&ctrl.effort)
                .all(|(t, e)| t.abs() <= e + 1e-6));
            assert!(
                out.base_residual < 1e-8,
                "base residual {}",
                out.base_residual
            );
            let _ = problem.k;
        }
    }
    assert!(
        active >= 8 && inactive >= 8,
        "{active} active, {inactive} inactive"
    );
    assert!(
        effort_bound >= 2,
        "the effort limits bound in {effort_bound} ticks"
    );
}

/// The joint-limit damper: a joint in the band at rest is left alone (the solution is the one
/// without the task), one approaching its limit faster than √kp · d is braked.
#[test]
fn the_joint_limit_damper_brakes_an_approach_and_leaves_the_band_free() {
    let robot = biped12();
    let model = &robot.model;
    let nv = model.nv;
    let joint = model
        .bodies
        .iter()
        .position(|b| b.joint_name == "l_hip_roll")
        .unwrap();
    let (iq, iv, lower) = (
        model.bodies[joint].idx_q,
        model.bodies[joint].idx_v,
        model.bodies[joint].lower,
    );
    let mut q = bent_knee_pose(model);
    q[iq] = lower + 0.01; // 1 cm of the 5 cm band
    let targets = demanding_targets(&robot, &q, true, 0.0, V3::zeros());
    let solve = |speed: f64, limit_weight: f64| {
        let mut v = vec![0.0; nv];
        v[iv] = speed;
        // The swing leg free of its task: only the posture's weak damping and the damper.
        let settings = ControllerSettings {
            limit_weight,
            swing_weight: 0.0,
            ..Default::default()
        };
        let mut ctrl = Controller::new(&robot, settings).unwrap();
        ctrl.reset(&bent_knee_pose(model)).unwrap();
        ctrl.compute(&q, &v, &targets).unwrap().acceleration[iv]
    };
    // At rest in the band, and moving away from the limit: no task.
    assert_eq!(solve(0.0, 100.0), solve(0.0, 0.0));
    assert_eq!(solve(0.5, 100.0), solve(0.5, 0.0));
    // Approaching at 0.1 rad/s, below √400 · 0.01 = 0.2 rad/s: allowed.
    assert_eq!(solve(-0.1, 100.0), solve(-0.1, 0.0));
    // At 1 rad/s: braked at −kv (v − ω d) − ω v = 52 rad/s² (the weight at its full value).
    let (damped, free) = (solve(-1.0, 100.0), solve(-1.0, 0.0));
    assert!(
        (damped - 52.0).abs() < 3.0 && damped > free + 20.0,
        "q̈ {damped} with the damper, {free} without"
    );
}
