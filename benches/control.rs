//! The pattern controller and the closed loop (`cargo bench --bench control`):
//! one controller tick (tasks + inverse dynamics with contact) of biped12, and of G1 and Talos
//! when `example-robot-data` is installed (`common::example_robot_data`), in double and single
//! support holding the pose (no wrench cone or effort limit binds: the least-squares solution
//! stands) and in single support pushed (the base moving at 0.3 m/s and asked to pitch, so
//! that the QP with the cones and effort limits is solved); the contact QP of that pushed tick
//! alone, by the controller's Goldfarb–Idnani solver (cold and warm-started) and by clarabel's
//! interior point on the same problem; the momentum prediction along an 11 s walk-like plan
//! (2,200 samples) and one stance solve of each robot (the prediction's step: the COM moved by
//! 0.1 mm, started from the solution before it, as every pass after a prediction's first), and
//! one closed-loop tick (generator + controller + simulator at 1
//! iteration) standing.

mod common;
#[path = "common/tick_cases.rs"]
mod tick_cases;

use std::hint::black_box;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use common::{biped_robot, control_robots};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use gzmp::control::qp::{Problem, Qp};
use gzmp::control::{
    predict_momentum, Controller, ControllerSettings, PlanPose, StanceSolver, StanceTasks,
};
use gzmp::dynamics::centroidal::com_at;
use gzmp::dynamics::kinematics::{frame_placement, placements};
use gzmp::dynamics::spatial::{Se3, M3, V3};
use gzmp::dynamics::Data;
use gzmp::pattern::{Generator, GeneratorConfig, ModelKind};
use gzmp::plan::{bump, min_jerk};
use gzmp::sim::{SimSettings, Simulator};
use gzmp::walk::{run, FootPlan, WalkPlan, WalkSettings, Walker};
use tick_cases::ticks;

fn controller_tick(c: &mut Criterion) {
    let mut group = c.benchmark_group("controller_tick");
    for r in control_robots() {
        for (name, v, targets) in ticks(&r.robot, &r.q0) {
            let mut ctrl =
                Controller::new(&r.robot, ControllerSettings::default()).expect("controller");
            ctrl.reset(&r.q0).expect("reset");
            let out = ctrl.compute(&r.q0, &v, &targets).expect("tick");
            eprintln!(
                "{}/{name}: {} active inequality rows, {} QP iterations",
                r.name, out.active_constraints, out.qp_iterations
            );
            group.bench_function(BenchmarkId::new(r.name, name), |b| {
                b.iter(|| {
                    let out = ctrl
                        .compute(black_box(&r.q0), black_box(&v), black_box(&targets))
                        .expect("tick");
                    black_box(out.tau[0]);
                })
            });
        }
    }
    group.finish();
}

/// An owned copy of a QP (min ½ yᵀ H y + gᵀ y s.t. l ≤ A y ≤ u).
struct OwnedQp {
    n: usize,
    h: Vec<f64>,
    g: Vec<f64>,
    a: Vec<f64>,
    l: Vec<f64>,
    u: Vec<f64>,
}

impl OwnedQp {
    fn of(p: &Problem<'_>) -> Self {
        Self {
            n: p.n,
            h: p.hessian[..p.n * p.n].to_vec(),
            g: p.gradient[..p.n].to_vec(),
            a: p.ineq.to_vec(),
            l: p.lower.to_vec(),
            u: p.upper.to_vec(),
        }
    }

    fn problem(&self) -> Problem<'_> {
        Problem::inequalities(self.n, &self.h, &self.g, &self.a, &self.l, &self.u)
    }

    /// clarabel's form: P (upper triangle), q, A y + s = b with s ≥ 0 (each finite bound a row).
    fn clarabel(&self) -> (CscMatrix<f64>, Vec<f64>, CscMatrix<f64>, Vec<f64>, usize) {
        let n = self.n;
        let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
        for (i, (l, u)) in self.l.iter().zip(&self.u).enumerate() {
            let a = &self.a[i * n..(i + 1) * n];
            if u.is_finite() {
                rows.push((a.to_vec(), *u));
            }
            if l.is_finite() {
                rows.push((a.iter().map(|x| -x).collect(), -l));
            }
        }
        let csc = |m: usize, at: &dyn Fn(usize, usize) -> f64, upper: bool| {
            let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
            for c in 0..n {
                for r in 0..m {
                    let x = at(r, c);
                    if x != 0.0 && !(upper && r > c) {
                        rowval.push(r);
                        nzval.push(x);
                    }
                }
                colptr.push(rowval.len());
            }
            CscMatrix::new(m, n, colptr, rowval, nzval)
        };
        let p = csc(n, &|r, c| self.h[r * n + c], true);
        let a = csc(rows.len(), &|r, c| rows[r].0[c], false);
        let b = rows.iter().map(|(_, b)| *b).collect();
        (p, self.g.clone(), a, b, rows.len())
    }
}

/// The contact QP of the pushed single-support tick (G1 when available, else biped12).
fn contact_qp(c: &mut Criterion) {
    let robots = control_robots();
    let r = robots.iter().find(|r| r.name == "g1").unwrap_or(&robots[0]);
    let (_, v, targets) = ticks(&r.robot, &r.q0).pop().expect("the pushed tick");
    let mut ctrl = Controller::new(&r.robot, ControllerSettings::default()).expect("controller");
    ctrl.reset(&r.q0).expect("reset");
    ctrl.compute(&r.q0, &v, &targets).expect("tick");
    let qp = OwnedQp::of(
        &ctrl
            .constrained()
            .last_problem()
            .expect("the QP was solved"),
    );
    let mut solver = Qp::new(qp.n, qp.l.len());
    let stats = solver.solve(&qp.problem(), false).expect("solved");
    eprintln!(
        "{} contact QP: {} variables, {} rows, {} active, {} iterations cold",
        r.name,
        qp.n,
        qp.l.len(),
        stats.active,
        stats.iterations
    );
    let mut group = c.benchmark_group("contact_qp");
    group.bench_function(BenchmarkId::new("goldfarb_idnani_cold", r.name), |b| {
        b.iter(|| {
            black_box(
                solver
                    .solve(black_box(&qp.problem()), false)
                    .expect("solved"),
            )
        })
    });
    group.bench_function(BenchmarkId::new("goldfarb_idnani_warm", r.name), |b| {
        b.iter(|| {
            black_box(
                solver
                    .solve(black_box(&qp.problem()), true)
                    .expect("solved"),
            )
        })
    });
    let (p, q, a, b, m) = qp.clarabel();
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .expect("settings");
    let cones = [NonnegativeConeT(m)];
    group.bench_function(BenchmarkId::new("clarabel", r.name), |bench| {
        bench.iter(|| {
            let mut s =
                DefaultSolver::new(&p, &q, &a, &b, &cones, settings.clone()).expect("clarabel");
            s.solve();
            assert!(matches!(s.solution.status, SolverStatus::Solved));
            black_box(s.solution.x[0]);
        })
    });
    group.finish();
}

/// An 11 s walk-like plan at 5 ms: 9 steps after 1 s standing, the right foot swinging on even
/// steps and the left on odd ones, each swing a 0.15 m min-jerk move (3 cm high) of 0.85 s per
/// 1 s step; the COM advancing 0.075 m/s and swaying ±4 cm at 0.27 m.
fn walk_like_plan() -> Vec<PlanPose> {
    let (dt, n) = (0.005, 2200);
    (0..n)
        .map(|k| {
            let t = k as f64 * dt;
            let walk_t = (t - 1.0).clamp(0.0, 9.0);
            let step = (walk_t.floor() as usize).min(8);
            let phase = ((walk_t - step as f64) / 0.85).min(1.0);
            let foot = |left: bool| {
                let swings_done = if left { step / 2 } else { step.div_ceil(2) };
                let moving = walk_t < 9.0 && (step % 2 == 1) == left;
                let (dx, z) = if moving {
                    (0.15 * min_jerk(phase)[0], 0.03 * bump(phase)[0])
                } else {
                    (0.0, 0.0)
                };
                let y = if left { 0.06 } else { -0.06 };
                Se3 {
                    rot: M3::identity(),
                    trans: V3::new(0.15 * swings_done as f64 + dx, y, z),
                }
            };
            PlanPose {
                left: foot(true),
                right: foot(false),
                com: V3::new(
                    0.075 * walk_t,
                    0.04 * (std::f64::consts::PI * walk_t).sin(),
                    0.27,
                ),
                base: M3::identity(),
            }
        })
        .collect()
}

fn prediction(c: &mut Criterion) {
    let robot = biped_robot();
    let plan = walk_like_plan();
    let mut group = c.benchmark_group("momentum_prediction");
    group.sample_size(10);
    group.bench_function("walk_11s_2200_samples", |b| {
        b.iter(|| {
            let p = predict_momentum(&robot, black_box(&plan), 0.005, None).expect("prediction");
            black_box(p.h[0]);
        })
    });
    group.finish();
}

/// One warm-started stance solve per robot: the pose of its standing q0, the COM moved 0.1 mm
/// forward, solved from q0 (the prediction's pass after the first, per sample).
fn stance_solve(c: &mut Criterion) {
    let mut group = c.benchmark_group("stance_solve");
    for r in control_robots() {
        let model = &r.robot.model;
        let mut data = Data::new(model);
        let com = com_at(model, &mut data, &r.q0);
        placements(model, &mut data, &r.q0);
        let [left, right] = r.robot.sole_frames();
        let target = PlanPose {
            left: frame_placement(model, &data, left),
            right: frame_placement(model, &data, right),
            com: com + V3::new(1e-4, 0.0, 0.0),
            base: frame_placement(model, &data, r.robot.base).rot,
        };
        let mut solver =
            StanceSolver::new(model, StanceTasks::of(&r.robot), &r.robot.posture).expect("solver");
        let mut q = r.q0.clone();
        // From the posture's own solution of the unmoved COM, as a settled pass leaves it.
        let mut settled_target = target;
        settled_target.com = com;
        solver
            .solve(model, &settled_target, &mut q, 1e-10, 50)
            .expect("settles");
        let start = q.clone();
        group.bench_function(BenchmarkId::new("com_moved_0.1mm", r.name), |b| {
            b.iter(|| {
                q.copy_from_slice(&start);
                let s = solver
                    .solve(model, black_box(&target), &mut q, 1e-10, 50)
                    .expect("solves");
                black_box(s.iterations);
            })
        });
    }
    group.finish();
}

fn closed_loop(c: &mut Criterion) {
    let robot = biped_robot();
    let model = &robot.model;
    let ratio = 5;
    let n_g = 200; // 1 s
    let n_s = n_g * ratio;
    let foot = |y: f64| FootPlan {
        position: vec![[0.0, y, 0.0]; n_s],
        velocity: vec![[0.0; 3]; n_s],
        acceleration: vec![[0.0; 3]; n_s],
        yaw: vec![0.0; n_s],
        yaw_rate: vec![0.0; n_s],
        yaw_acc: vec![0.0; n_s],
        contact: vec![true; n_s],
    };
    let plan = WalkPlan {
        zmp_ref: vec![[0.0, 0.0]; n_g],
        zmp_offset: None,
        ham_known: None,
        ham_known_rate: None,
        feet: [foot(0.06), foot(-0.06)],
        com_height: 0.27,
    };
    let mut config = GeneratorConfig::paper(ModelKind::General, robot.mass());
    config.com_height = 0.27;
    let gen = Generator::new(&config).expect("generator");
    let settings = SimSettings {
        iterations: 1,
        feet: vec!["l_foot".into(), "r_foot".into()],
        ..Default::default()
    };
    let mut sim = Simulator::new(model, settings).expect("simulator");
    let walk_settings = WalkSettings {
        predicted: false,
        ..Default::default()
    };
    let mut walker = Walker::new(
        std::sync::Arc::new(robot.clone()),
        gen,
        ControllerSettings::default(),
        plan,
        walk_settings,
        1e-3,
    )
    .expect("walker");
    let mut group = c.benchmark_group("closed_loop");
    group.sample_size(10);
    group.bench_function("standing_1s_1000_ticks", |b| {
        b.iter(|| {
            let log = run(&mut walker, &mut sim, &mut |_, _| true, None).expect("walk");
            black_box(log.len);
        })
    });
    group.finish();
}

criterion_group!(
    benches,
    controller_tick,
    contact_qp,
    prediction,
    stance_solve,
    closed_loop
);
criterion_main!(benches);
