//! The closed loop: generator → pattern controller → simulator, for any [`Robot`].
//!
//! The simulator and the controller tick at the simulator's period; the generator ticks every
//! `ratio = generator dt / simulator dt` simulator steps, and between two of its samples the
//! pattern is evaluated exactly (the jerk u and the HAM's second derivative w are constant over a
//! period, so r, ṙ, r̈ and H, Ḣ are polynomials in the time since the sample). The measured ZMP
//! (CoP of the simulated contact forces) can be fed back into the generator's integral term
//! ([`feedback`]). The walk stops at a fall ([`fall`]); every step is logged ([`log`]).
//!
//! * [`plan`]: what the loop follows (ZMP reference, known momentum, sole trajectories).
//! * [`options`]: feedback and fall settings.
//! * [`support`]: the support polygon and the distance to its edge.
//! * [`reach`]: the plan checked against the robot's kinematics before the walk starts.

pub mod fall;
pub mod feedback;
pub mod log;
pub mod options;
pub mod plan;
pub mod reach;
pub mod support;

pub use log::WalkLog;
pub use options::{WalkOptions, ZmpFeedback};
pub use plan::{FootPlan, WalkPlan};
pub use support::Polygon;

use crate::control::stance::{posture_guess, PlanPose, StanceSolver, StanceTasks};
use crate::control::{Controller, Targets};
use crate::dynamics::kinematics::{frame_placement, placements, yaw_rotation};
use crate::dynamics::spatial::{M3, V3};
use crate::dynamics::Data;
use crate::error::{Error, Result};
use crate::invalid;
use crate::pattern::Generator;
use crate::robot::Robot;
use crate::sim::Simulator;

use fall::{tilt, FallDetector};
use feedback::Feedback;

/// The standing configuration at the start of `plan`: soles at their first placements, the COM
/// over the first ZMP reference at `com_height`, the base upright; then sunk by
/// `penetration` [m].
pub fn initial_configuration(robot: &Robot, plan: &WalkPlan, penetration: f64) -> Result<Vec<f64>> {
    let [l, r] = [plan.feet[0].target(0), plan.feet[1].target(0)];
    let ground = 0.5 * (l.placement.trans.z + r.placement.trans.z);
    let [yaw, _, _] = plan.heading(0);
    let pose = PlanPose {
        left: l.placement,
        right: r.placement,
        com: V3::new(
            plan.zmp_ref[0][0],
            plan.zmp_ref[0][1],
            ground + plan.com_height,
        ),
        base: yaw_rotation(yaw) * nominal_base(robot),
    };
    let model = &robot.model;
    let mut solver = StanceSolver::new(model, StanceTasks::of(robot), &robot.posture)?;
    let mut q = posture_guess(robot, pose.com, yaw);
    solver
        .solve(model, &pose, &mut q, 1e-10, 200)
        .map_err(|f| {
            invalid!(
                "the initial stance is not reachable: COM height {} m with the first footholds ({})",
                plan.com_height,
                f.describe()
            )
        })?;
    q[2] -= penetration;
    Ok(q)
}

/// The base frame's world orientation at the nominal posture (upright root): the orientation
/// the base keeps, turned by the walk's heading.
pub fn nominal_base(robot: &Robot) -> M3 {
    let mut data = Data::new(&robot.model);
    placements(&robot.model, &mut data, &robot.posture);
    frame_placement(&robot.model, &data, robot.base).rot
}

/// The loop's periods: simulator steps per generator sample, checked.
fn steps_per_sample(
    generator: &Generator,
    controller: &Controller,
    sim: &Simulator,
) -> Result<usize> {
    let gen_dt = generator.gains().config.dt;
    let sim_dt = sim.settings().dt;
    let ratio_f = gen_dt / sim_dt;
    let ratio = ratio_f.round() as usize;
    if ratio == 0 || (ratio_f - ratio as f64).abs() > 1e-6 {
        return Err(invalid!(
            "the generator period ({gen_dt} s) must be a whole multiple of the simulator's ({sim_dt} s)"
        ));
    }
    if (controller.settings().dt - sim_dt).abs() > 1e-12 {
        return Err(invalid!(
            "the controller period ({} s) must equal the simulator's ({sim_dt} s)",
            controller.settings().dt,
        ));
    }
    Ok(ratio)
}

/// Runs the loop over the whole plan (or until a fall). `progress(done, total)` is called every
/// simulated second; returning false stops the walk (recorded in `stop_reason`).
pub fn walk(
    robot: &Robot,
    generator: &mut Generator,
    controller: &mut Controller,
    sim: &mut Simulator,
    plan: &WalkPlan,
    options: &WalkOptions,
    progress: &mut dyn FnMut(usize, usize) -> bool,
) -> Result<WalkLog> {
    let started = std::time::Instant::now();
    options.validate()?;
    let model = &robot.model;
    let (nq, nv) = (model.nq, model.nv);
    if controller.model() != model {
        return Err(invalid!("the controller was made for another robot"));
    }
    if sim.model().nv != nv || sim.model().nq != nq {
        return Err(invalid!(
            "the simulator and the robot hold different models (nq {} / {}, nv {} / {})",
            sim.model().nq,
            nq,
            sim.model().nv,
            nv
        ));
    }
    let ratio = steps_per_sample(generator, controller, sim)?;
    plan.check(ratio)?;
    let sim_dt = sim.settings().dt;
    let gen_dt = generator.gains().config.dt;
    let n_g = plan.len();
    let n_s = n_g * ratio;

    // Reachable? Then start: standing, generator at rest over p_d(0).
    let base_nominal = nominal_base(robot);
    reach::check_reachable(robot, generator, plan, ratio, sim_dt, &base_nominal)?;
    let q0 = initial_configuration(robot, plan, options.initial_penetration)?;
    sim.reset(&q0, None)?;
    controller.reset(&q0)?;
    let nx = generator.gains().nx;
    let mut x0 = vec![0.0; nx];
    x0[..2].copy_from_slice(&plan.zmp_ref[0]);
    let online = generator.online_mut();
    online.reset(Some(&x0), [0.0; 2], true)?;
    online.push(&plan.zmp_ref, plan.zmp_offset.as_deref())?;

    let mut data = Data::new(model);
    let mut log = WalkLog::with_capacity(sim_dt, n_s, nq, nv);
    let mut feedback = Feedback::new(options.feedback, sim_dt);
    let mut falls = FallDetector::new(
        options.fall_height_ratio * plan.com_height,
        options.fall_tilt,
        options.support_limit,
        sim_dt,
    );
    let mut sample = None;
    let second = (1.0 / sim_dt).round().max(1.0) as usize;
    let mut polygon = Polygon::default();
    let mut polygon_key = None;
    let size = robot.soles[0].size;
    let (mut q, mut v) = (vec![0.0; nq], vec![0.0; nv]);
    log.limit_excess = vec![0.0; model.bodies.len() - 1];

    for n in 0..n_s {
        let k = n / ratio;
        if n % ratio == 0 {
            sample = Some(generator.step(feedback.value(plan.single_support(n)))?);
        }
        let pat = sample
            .as_ref()
            .ok_or_else(|| Error::Internal("no generator sample".into()))?;
        let tau = (n % ratio) as f64 * sim_dt;
        let point = pat.at(tau);
        let mut com_t = point.com.map(|[x, y]| V3::new(x, y, 0.0));
        let mut ham_t = point.ham;
        let known = plan.known_ham(k, tau / gen_dt);
        for a in 0..2 {
            ham_t[0][a] += known[0][a];
            ham_t[1][a] += known[1][a];
        }
        let feet = [plan.feet[0].target(n), plan.feet[1].target(n)];
        let ground = plan.ground(n);
        com_t[0].z = ground + plan.com_height;
        let [yaw, yaw_rate, yaw_acc] = plan.heading(n);
        let targets = Targets {
            com: com_t,
            ham: ham_t,
            base: (
                yaw_rotation(yaw) * base_nominal,
                V3::new(0.0, 0.0, yaw_rate),
                V3::new(0.0, 0.0, yaw_acc),
            ),
            feet,
        };
        sim.state_into(&mut q, &mut v)?;
        let out = controller.compute(&q, &v, &targets)?;
        let (com, ham, zmp_planned) = (out.com, out.ham, out.zmp);
        log.max_base_residual = log.max_base_residual.max(out.base_residual);
        let t = sim.time();
        if let Err(e) = sim.step(&controller.output().tau) {
            match e {
                Error::SimulationDiverged(why) => {
                    log.fell_at = Some(t);
                    log.stop_reason = Some(format!("the simulation diverged: {why}"));
                    break;
                }
                other => return Err(other),
            }
        }
        let total = &sim.contacts().total;
        let zmp = if total.in_contact() && total.force.z > 1e-6 {
            [total.cop.x, total.cop.y]
        } else {
            [f64::NAN; 2]
        };
        feedback.update(zmp);

        // The planned support polygon: rebuilt only when the stance changes.
        let key = [0, 1].map(|i| {
            let f = &plan.feet[i];
            f.contact[n].then(|| (f.position[n][0], f.position[n][1], f.yaw[n]))
        });
        if polygon_key != Some(key) {
            let mut soles = [([0.0; 2], 0.0); 2];
            let mut m = 0;
            for (x, y, yaw) in key.iter().flatten() {
                soles[m] = ([*x, *y], *yaw);
                m += 1;
            }
            polygon = Polygon::of_soles(&soles[..m], size);
            polygon_key = Some(key);
        }
        let distance = if zmp[0].is_finite() {
            polygon.edge_distance(zmp)
        } else {
            f64::NAN
        };
        for (b, excess) in model.bodies.iter().skip(1).zip(log.limit_excess.iter_mut()) {
            if b.kind.nq() == 1 {
                let x = q[b.idx_q];
                *excess = excess.max(b.lower - x).max(x - b.upper);
            }
        }
        placements(model, &mut data, &q);
        let base_tilt = tilt(
            &frame_placement(model, &data, robot.base).rot,
            &base_nominal,
        );

        // Log: the torque that acted (effort limits applied).
        log.tau.extend_from_slice(sim.applied_torque());
        log.t.push(t);
        log.q.extend_from_slice(&q);
        log.v.extend_from_slice(&v);
        log.zmp.extend_from_slice(&zmp);
        log.zmp_ref.extend_from_slice(&pat.zmp_ref);
        log.zmp_pattern.extend_from_slice(&pat.zmp);
        log.zmp_planned.extend_from_slice(&zmp_planned);
        log.com.extend_from_slice(com.as_slice());
        log.com_ref.extend_from_slice(com_t[0].as_slice());
        log.ham.extend_from_slice(&ham);
        log.ham_ref.extend_from_slice(&ham_t[0]);
        let contacts = sim.contacts();
        for i in 0..2 {
            let w = contacts.feet.get(i).copied().unwrap_or_default();
            log.foot_wrench.extend_from_slice(w.force.as_slice());
            log.foot_wrench.extend_from_slice(w.moment.as_slice());
            log.foot_cop.extend_from_slice(w.cop.as_slice());
            log.contact.push(targets.feet[i].contact);
        }
        log.external_force
            .extend_from_slice(sim.external_force().as_slice());
        log.support_polygon
            .extend(polygon.padded().iter().flatten().copied());
        log.support_distance.push(distance);
        log.tilt.push(base_tilt);
        log.len += 1;
        if let Some((at, why)) = falls.check(n, t, com.z - ground, base_tilt, distance) {
            log.fell_at = Some(at);
            log.stop_reason = Some(why);
            break;
        }
        if (n + 1) % second == 0 && !progress(n + 1, n_s) {
            log.stop_reason = Some(format!("stopped at t = {:.3} s by the caller", t + sim_dt));
            break;
        }
    }
    log.effort_clamped = sim.clamp_counts().to_vec();
    log.wall_seconds = started.elapsed().as_secs_f64();
    Ok(log)
}
