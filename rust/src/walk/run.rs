//! gzmp's closed loop: a [`Walker`] ticking in gzmp's rapier [`Simulator`], logged.
//!
//! Each control step: the simulator's state → (at a generator sample, the replanner) →
//! [`Walker::tick`] with the ZMP measured in the previous step → the simulator steps with the
//! commanded torques → the step is logged ([`WalkLog::record`]) and the fall criteria checked
//! ([`super::fall`]). The walk ends with the plan, at a fall, or when `progress` says so.

use std::time::Instant;

use crate::error::{Error, Result};
use crate::invalid;
use crate::sim::Simulator;

use super::fall::{tilt, Clearance, FallDetector, CLEARANCE_PERIOD};
use super::log::{StepRecord, WalkLog};
use super::replan::Replanner;
use super::support::Polygon;
use super::walker::Walker;
use crate::dynamics::kinematics::{frame_placement, placements};
use crate::dynamics::Data;

/// Runs `walker` in `sim` from the plan's standing start to its end (or a fall).
/// `progress(done, total)` is called every simulated second; returning false stops the walk
/// (recorded in `stop_reason`). `replanner`, when given, is asked at every generator sample
/// before the walker consumes it; a tail it returns is handed to [`Walker::replan`].
pub fn run(
    walker: &mut Walker,
    sim: &mut Simulator,
    progress: &mut dyn FnMut(usize, usize) -> bool,
    mut replanner: Option<&mut dyn Replanner>,
) -> Result<WalkLog> {
    let started = Instant::now();
    let robot = walker.robot().clone();
    let model = &robot.model;
    let (nq, nv) = (model.nq, model.nv);
    if sim.model().nv != nv || sim.model().nq != nq {
        return Err(invalid!(
            "the simulator and the walker hold different models (nq {} / {}, nv {} / {})",
            sim.model().nq,
            nq,
            sim.model().nv,
            nv
        ));
    }
    let dt = sim.settings().dt;
    if (walker.dt() - dt).abs() > 1e-12 {
        return Err(invalid!(
            "the walker ticks every {} s but the simulator steps {dt} s",
            walker.dt()
        ));
    }
    let q0 = walker.initial_configuration()?;
    sim.reset(&q0, None)?;
    walker.start(&q0, &vec![0.0; nv])?;
    let base_nominal = *walker.base_nominal();
    let com_height = walker.plan().com_height;
    let fall = walker.settings().fall;
    let mut log = WalkLog::with_capacity(dt, walker.len(), nq, nv);
    let mut falls = FallDetector::new(
        fall.height_ratio * com_height,
        fall.tilt,
        fall.support_limit,
        dt,
    );
    let clearance = fall.links.then(|| Clearance::of(&robot));
    let mut data = Data::new(model);
    let second = (1.0 / dt).round().max(1.0) as usize;
    let size = robot.soles[0].size;
    let mut polygon = Polygon::default();
    let mut polygon_key = None;
    let (mut q, mut v) = (vec![0.0; nq], vec![0.0; nv]);
    let mut measured: Option<[f64; 2]> = None;
    let mut simulator_time = 0.0;
    while !walker.done() {
        let n = walker.step_index();
        sim.state_into(&mut q, &mut v)?;
        if walker.at_sample() {
            if let Some(r) = replanner.as_deref_mut() {
                let zmp = measured.unwrap_or([f64::NAN; 2]);
                let time = sim.time();
                let tails = {
                    let state = walker.state(&q, &v, zmp, time)?;
                    r.replan(&state)?
                };
                let alternatives = tails.len();
                for (i, tail) in tails.into_iter().enumerate() {
                    match walker.replan(tail, time) {
                        Ok(_) => {
                            r.accepted(i);
                            break;
                        }
                        Err(Error::InvalidArgument(_)) if alternatives > 1 => continue,
                        Err(e) => return Err(e),
                    }
                }
            }
        }
        walker.tick(&q, &v, measured, None)?;
        let t = sim.time();
        let t0 = Instant::now();
        let stepped = sim.step(&walker.output().tau);
        simulator_time += t0.elapsed().as_secs_f64();
        if let Err(e) = stepped {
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
        measured = zmp[0].is_finite().then_some(zmp);

        // The planned support polygon: rebuilt only when the stance changes.
        let plan = walker.plan();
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
        let out = walker.output();
        log.max_base_residual = log.max_base_residual.max(out.base_residual);
        let pattern = walker.pattern()?;
        let targets = walker
            .targets()
            .ok_or_else(|| Error::Internal("a tick without targets".into()))?;
        log.record(&StepRecord {
            t,
            q: &q,
            v: &v,
            tau: sim.applied_torque(),
            out,
            targets,
            foot_yaw: [plan.feet[0].yaw[n], plan.feet[1].yaw[n]],
            pattern: &pattern,
            zmp,
            contacts: sim.contacts(),
            external_force: sim.external_force(),
            polygon: &polygon,
            support_distance: distance,
            tilt: base_tilt,
        });
        let ground = plan.ground(n);
        if let Some((at, why)) = falls.check(n, t, out.com.z - ground, base_tilt, distance) {
            log.fell_at = Some(at);
            log.stop_reason = Some(why);
            break;
        }
        if let Some(c) = clearance
            .as_ref()
            .filter(|_| n.is_multiple_of(CLEARANCE_PERIOD))
        {
            if let Some((link, z)) = c.touching(model, &data) {
                log.fell_at = Some(t);
                log.stop_reason = Some(format!(
                    "fell at t = {t:.3} s: link {link:?} touched the ground ({:.1} mm below it)",
                    -1e3 * z
                ));
                break;
            }
        }
        if (n + 1).is_multiple_of(second) && !progress(n + 1, walker.len()) {
            log.stop_reason = Some(format!("stopped at t = {:.3} s by the caller", t + dt));
            break;
        }
    }
    log.effort_clamped = sim.clamp_counts().to_vec();
    let w = walker.timing();
    log.timing.setup = w.setup;
    log.timing.total = w.setup + started.elapsed().as_secs_f64();
    log.timing.prediction = w.prediction;
    log.timing.reach = w.reach;
    log.timing.generator = w.generator;
    log.timing.controller = w.controller;
    log.timing.replan = w.replan;
    log.timing.simulator = simulator_time;
    log.replans = walker.replans().to_vec();
    Ok(log)
}
