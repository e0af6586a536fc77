//! The closed loop: generator → pattern controller → simulator.
//!
//! The simulator and the controller tick at the simulator's period; the generator ticks every
//! `ratio = generator dt / simulator dt` simulator steps, and between two of its samples the
//! pattern is evaluated exactly (the jerk u and the HAM's second derivative w are constant over a
//! period, so r, ṙ, r̈ and H, Ḣ are polynomials in the time since the sample). The measured ZMP
//! (CoP of the simulated contact forces) can be fed back into the generator's integral term:
//! not at all, raw (the paper) or low-pass filtered and in single support only.

use crate::control::controller::{Controller, FootTarget, Targets};
use crate::control::prediction::{bent_knee_guess, solve_stance, PlanPose, StanceTasks};
use crate::control::support::{convex_hull, edge_distance, sole_corners};
use crate::dynamics::kinematics::yaw_rotation;
use crate::dynamics::spatial::{Motion, Se3, V3};
use crate::dynamics::{Data, Model};
use crate::error::{Error, Result};
use crate::invalid;
use crate::pattern::{Generator, ModelKind};
use crate::sim::Simulator;

/// A sole trajectory sampled at the simulator's period (N_s samples).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FootPlan {
    /// Sole-centre position, (N_s, 3) [m].
    pub position: Vec<[f64; 3]>,
    /// Its velocity [m/s].
    pub velocity: Vec<[f64; 3]>,
    /// Its acceleration [m/s²].
    pub acceleration: Vec<[f64; 3]>,
    /// Heading (rotation about z) [rad].
    pub yaw: Vec<f64>,
    /// Heading rate [rad/s].
    pub yaw_rate: Vec<f64>,
    /// Heading acceleration [rad/s²].
    pub yaw_acc: Vec<f64>,
    /// True while the foot stands.
    pub contact: Vec<bool>,
}

impl FootPlan {
    fn check(&self, name: &str, n: usize) -> Result<()> {
        let lens = [
            self.position.len(),
            self.velocity.len(),
            self.acceleration.len(),
            self.yaw.len(),
            self.yaw_rate.len(),
            self.yaw_acc.len(),
            self.contact.len(),
        ];
        if lens.iter().any(|&l| l != n) {
            return Err(invalid!(
                "every array of the {name} foot plan must have {n} samples (one per simulator \
                 step), got lengths {lens:?}"
            ));
        }
        let finite = self
            .position
            .iter()
            .chain(&self.velocity)
            .chain(&self.acceleration)
            .flatten()
            .chain(&self.yaw)
            .chain(&self.yaw_rate)
            .chain(&self.yaw_acc)
            .all(|x| x.is_finite());
        if !finite {
            return Err(invalid!("the {name} foot plan contains NaN or Inf"));
        }
        Ok(())
    }

    fn target(&self, k: usize) -> FootTarget {
        FootTarget {
            placement: Se3 {
                rot: yaw_rotation(self.yaw[k]),
                trans: V3::from(self.position[k]),
            },
            velocity: Motion::new(
                V3::from(self.velocity[k]),
                V3::new(0.0, 0.0, self.yaw_rate[k]),
            ),
            acceleration: Motion::new(
                V3::from(self.acceleration[k]),
                V3::new(0.0, 0.0, self.yaw_acc[k]),
            ),
            contact: self.contact[k],
        }
    }
}

/// What the loop follows.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WalkPlan {
    /// ZMP reference at the generator's period, (N_g, 2) [m].
    pub zmp_ref: Vec<[f64; 2]>,
    /// Known ZMP offset d (the predicted legs' momentum), (N_g, 2) [m], or none.
    pub zmp_offset: Option<Vec<[f64; 2]>>,
    /// Known HAM added to the generated one in the HAM target, (N_g, 2) [kg·m²/s], or none.
    pub ham_known: Option<Vec<[f64; 2]>>,
    /// Its rate, (N_g, 2) [N·m].
    pub ham_known_rate: Option<Vec<[f64; 2]>>,
    /// Left and right soles at the simulator's period, N_s = ratio · N_g samples.
    pub feet: [FootPlan; 2],
    /// COM height above the ground the controller holds [m].
    pub com_height: f64,
}

/// Measured-ZMP feedback into the generator's integral term.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ZmpFeedback {
    /// The generator uses its own model ZMP.
    Off,
    /// The measured CoP of the last simulator step (the paper).
    Raw,
    /// The measured CoP through a first-order low-pass at `cutoff` [Hz]; with
    /// `single_support_only`, fed back in single support only.
    Filtered {
        /// Cut-off frequency [Hz].
        cutoff: f64,
        /// Feed back only while one foot stands.
        single_support_only: bool,
    },
}

/// Options of the loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkOptions {
    /// Measured-ZMP feedback.
    pub feedback: ZmpFeedback,
    /// The robot has fallen when the COM drops below this fraction of `com_height`.
    pub fall_height_ratio: f64,
    /// … or when the pelvis tilts by more than this [rad].
    pub fall_tilt: f64,
    /// Initial sink of the soles into the ground [m] (so both register contact at once).
    pub initial_penetration: f64,
    /// … or when the measured ZMP stays off the planned support polygon (or contact is lost)
    /// for longer than this [s]; `None`: not checked.
    pub support_limit: Option<f64>,
    /// Sole box (length, width) [m] of the planned support polygon.
    pub sole_size: [f64; 2],
}

impl Default for WalkOptions {
    fn default() -> Self {
        Self {
            feedback: ZmpFeedback::Off,
            fall_height_ratio: 0.7,
            fall_tilt: 0.7,
            initial_penetration: 1e-4,
            support_limit: None,
            sole_size: [0.14, 0.08],
        }
    }
}

/// The log of a walk at the simulator's period (N ≤ N_s samples, row-major arrays).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WalkLog {
    /// Samples logged N.
    pub len: usize,
    /// Simulator period [s].
    pub dt: f64,
    /// Time of each sample (the start of its step) [s], (N,).
    pub t: Vec<f64>,
    /// Configuration (Model convention), (N, nq).
    pub q: Vec<f64>,
    /// Velocity, (N, nv).
    pub v: Vec<f64>,
    /// Joint torques applied during the step, (N, nv − 6).
    pub tau: Vec<f64>,
    /// Measured ZMP (CoP of all contacts) of the step, (N, 2); NaN without contact.
    pub zmp: Vec<f64>,
    /// ZMP reference of the generator sample in force, (N, 2).
    pub zmp_ref: Vec<f64>,
    /// The generator's model ZMP C X + d of that sample, (N, 2).
    pub zmp_pattern: Vec<f64>,
    /// The ZMP the controller planned (of its total reaction), (N, 2).
    pub zmp_planned: Vec<f64>,
    /// COM measured at the start of the step, (N, 3).
    pub com: Vec<f64>,
    /// COM target, (N, 3).
    pub com_ref: Vec<f64>,
    /// HAM measured, (N, 2).
    pub ham: Vec<f64>,
    /// HAM target (generated + known), (N, 2).
    pub ham_ref: Vec<f64>,
    /// Measured per-foot reaction [force; moment about the foot's CoP], (N, 2, 6).
    pub foot_wrench: Vec<f64>,
    /// Measured per-foot CoP, (N, 2, 3).
    pub foot_cop: Vec<f64>,
    /// Planned per-foot contact flags (left, right), (N, 2).
    pub contact: Vec<bool>,
    /// External (disturbance) force of the step, (N, 3) [N].
    pub external_force: Vec<f64>,
    /// Largest base-row residual of the controller's inverse dynamics over the walk [N, N·m].
    pub max_base_residual: f64,
    /// Time of the fall, if the robot fell [s].
    pub fell_at: Option<f64>,
    /// Why the walk stopped early, if it did.
    pub stop_reason: Option<String>,
    /// Wall time of the loop [s].
    pub wall_seconds: f64,
}

fn check_rows<const W: usize>(name: &str, rows: &[[f64; W]], n: usize) -> Result<()> {
    if rows.len() != n {
        return Err(invalid!("{name} must have {n} samples, got {}", rows.len()));
    }
    if rows.iter().flatten().any(|x| !x.is_finite()) {
        return Err(invalid!("{name} contains NaN or Inf"));
    }
    Ok(())
}

/// The planned support polygon at sample `n`: the convex hull of the soles in contact.
fn planned_support(plan: &WalkPlan, n: usize, sole_size: [f64; 2]) -> Vec<[f64; 2]> {
    let mut corners = Vec::with_capacity(8);
    for foot in &plan.feet {
        if foot.contact[n] {
            let p = foot.position[n];
            corners.extend(sole_corners([p[0], p[1]], foot.yaw[n], sole_size));
        }
    }
    convex_hull(&corners)
}

/// The standing configuration at the start of `plan`: soles at their first placements, the COM
/// over the first ZMP reference at `com_height`, the pelvis upright; then sunk by
/// `penetration` [m].
pub fn initial_configuration(
    model: &Model,
    controller: &Controller,
    plan: &WalkPlan,
    penetration: f64,
) -> Result<Vec<f64>> {
    let s = controller.settings();
    let frame = |name: &str| {
        model
            .frame_index(name)
            .ok_or_else(|| invalid!("no frame {name:?}"))
    };
    let tasks = StanceTasks {
        left: frame(&s.left_foot)?,
        right: frame(&s.right_foot)?,
    };
    let [l, r] = [plan.feet[0].target(0), plan.feet[1].target(0)];
    let ground = 0.5 * (l.placement.trans.z + r.placement.trans.z);
    let pose = PlanPose {
        left: l.placement,
        right: r.placement,
        com: V3::new(
            plan.zmp_ref[0][0],
            plan.zmp_ref[0][1],
            ground + plan.com_height,
        ),
        pelvis: yaw_rotation(0.5 * (plan.feet[0].yaw[0] + plan.feet[1].yaw[0])),
    };
    let mut data = Data::new(model);
    let guess = bent_knee_guess(model, pose.com);
    let (q, _, _) =
        solve_stance(model, &mut data, &tasks, &pose, &guess, 1e-10, 200).map_err(|e| match e {
            Error::NotConverged { change, .. } => invalid!(
                "the initial stance is not reachable (residual {change:.2e}): COM height {} m \
                 with the first footholds",
                plan.com_height
            ),
            other => other,
        })?;
    let mut q = q;
    q[2] -= penetration;
    Ok(q)
}

/// Runs the loop over the whole plan (or until a fall). `progress(done, total)` is called every
/// simulated second; returning false stops the walk (recorded in `stop_reason`).
pub fn walk(
    generator: &mut Generator,
    controller: &mut Controller,
    sim: &mut Simulator,
    plan: &WalkPlan,
    options: &WalkOptions,
    progress: &mut dyn FnMut(usize, usize) -> bool,
) -> Result<WalkLog> {
    let started = std::time::Instant::now();
    let model = controller.model().clone();
    let (nq, nv) = (model.nq, model.nv);
    let gains = generator.gains().clone();
    let config = &gains.config;
    let sim_dt = sim.settings().dt;
    let ratio_f = config.dt / sim_dt;
    let ratio = ratio_f.round() as usize;
    if ratio == 0 || (ratio_f - ratio as f64).abs() > 1e-6 {
        return Err(invalid!(
            "the generator period ({} s) must be a whole multiple of the simulator's ({} s)",
            config.dt,
            sim_dt
        ));
    }
    if (controller.settings().dt - sim_dt).abs() > 1e-12 {
        return Err(invalid!(
            "the controller period ({} s) must equal the simulator's ({} s)",
            controller.settings().dt,
            sim_dt
        ));
    }
    if sim.model().nv != nv || sim.model().nq != nq {
        return Err(invalid!(
            "the simulator and the controller hold different models"
        ));
    }
    let n_g = plan.zmp_ref.len();
    if n_g < 2 {
        return Err(invalid!("the plan needs at least 2 generator samples"));
    }
    check_rows("zmp_ref", &plan.zmp_ref, n_g)?;
    for (name, rows) in [
        ("zmp_offset", &plan.zmp_offset),
        ("ham_known", &plan.ham_known),
        ("ham_known_rate", &plan.ham_known_rate),
    ] {
        if let Some(rows) = rows {
            check_rows(name, rows, n_g)?;
        }
    }
    let n_s = n_g * ratio;
    plan.feet[0].check("left", n_s)?;
    plan.feet[1].check("right", n_s)?;
    if !(plan.com_height.is_finite() && plan.com_height > 0.0) {
        return Err(invalid!(
            "com_height must be positive, got {}",
            plan.com_height
        ));
    }
    if let ZmpFeedback::Filtered { cutoff, .. } = options.feedback {
        if !(cutoff.is_finite() && cutoff > 0.0) {
            return Err(invalid!(
                "the feedback cut-off must be positive, got {cutoff}"
            ));
        }
    }
    let general = config.model == ModelKind::General;

    // Start: standing, generator at rest over p_d(0).
    let q0 = initial_configuration(&model, controller, plan, options.initial_penetration)?;
    sim.reset(&q0, None)?;
    controller.reset(&q0)?;
    let nx = gains.nx;
    let mut x0 = vec![0.0; nx];
    x0[0] = plan.zmp_ref[0][0];
    x0[1] = plan.zmp_ref[0][1];
    let online = generator.online_mut();
    online.reset(Some(&x0), [0.0; 2], true)?;
    online.push(&plan.zmp_ref, plan.zmp_offset.as_deref())?;

    let mut log = WalkLog {
        dt: sim_dt,
        ..Default::default()
    };
    let reserve = |v: &mut Vec<f64>, w: usize| v.reserve(n_s * w);
    reserve(&mut log.t, 1);
    reserve(&mut log.q, nq);
    reserve(&mut log.v, nv);
    reserve(&mut log.tau, nv - 6);
    let alpha = match options.feedback {
        ZmpFeedback::Filtered { cutoff, .. } => {
            1.0 - (-2.0 * std::f64::consts::PI * cutoff * sim_dt).exp()
        }
        _ => 1.0,
    };
    let mut measured: Option<[f64; 2]> = None;
    let mut filtered: Option<[f64; 2]> = None;
    let mut sample = None;
    let fall_height = options.fall_height_ratio * plan.com_height;
    let second = (1.0 / sim_dt).round().max(1.0) as usize;
    let mut outside_since: Option<(usize, f64)> = None; // first sample off the support

    for n in 0..n_s {
        let k = n / ratio;
        if n % ratio == 0 {
            let single = plan.feet[0].contact[n] != plan.feet[1].contact[n];
            let feed = match options.feedback {
                ZmpFeedback::Off => None,
                ZmpFeedback::Raw => measured,
                ZmpFeedback::Filtered {
                    single_support_only,
                    ..
                } => {
                    if single_support_only && !single {
                        None
                    } else {
                        filtered
                    }
                }
            };
            sample = Some(generator.step(feed)?);
        }
        let pat = sample
            .as_ref()
            .ok_or_else(|| Error::Internal("no sample".into()))?;
        let tau = (n % ratio) as f64 * sim_dt;
        let x = &pat.state;
        let u = &pat.input;
        let (acc0, ham0, hamd0) = if general { (6, 4, 8) } else { (4, 0, 0) };
        let mut com_t = [V3::zeros(); 3];
        let mut ham_t = [[0.0; 2]; 2];
        for a in 0..2 {
            let (r, rd, rdd, j) = (x[a], x[2 + a], x[acc0 + a], u[a]);
            com_t[0][a] = r + rd * tau + rdd * tau * tau / 2.0 + j * tau * tau * tau / 6.0;
            com_t[1][a] = rd + rdd * tau + j * tau * tau / 2.0;
            com_t[2][a] = rdd + j * tau;
            if general {
                let (h, hd, w) = (x[ham0 + a], x[hamd0 + a], u[2 + a]);
                ham_t[0][a] = h + hd * tau + w * tau * tau / 2.0;
                ham_t[1][a] = hd + w * tau;
            }
        }
        // Known HAM, linear between generator samples (held past the end).
        let k1 = (k + 1).min(n_g - 1);
        let frac = tau / config.dt;
        if let Some(hk) = &plan.ham_known {
            for a in 0..2 {
                ham_t[0][a] += hk[k][a] + (hk[k1][a] - hk[k][a]) * frac;
            }
        }
        if let Some(hr) = &plan.ham_known_rate {
            for a in 0..2 {
                ham_t[1][a] += hr[k][a] + (hr[k1][a] - hr[k][a]) * frac;
            }
        }
        let feet = [plan.feet[0].target(n), plan.feet[1].target(n)];
        let ground = {
            let stance: Vec<f64> = feet
                .iter()
                .filter(|f| f.contact)
                .map(|f| f.placement.trans.z)
                .collect();
            if stance.is_empty() {
                0.0
            } else {
                stance.iter().sum::<f64>() / stance.len() as f64
            }
        };
        com_t[0].z = ground + plan.com_height;
        let yaw = 0.5 * (plan.feet[0].yaw[n] + plan.feet[1].yaw[n]);
        let yaw_rate = 0.5 * (plan.feet[0].yaw_rate[n] + plan.feet[1].yaw_rate[n]);
        let yaw_acc = 0.5 * (plan.feet[0].yaw_acc[n] + plan.feet[1].yaw_acc[n]);
        let targets = Targets {
            com: com_t,
            ham: ham_t,
            pelvis: (
                yaw_rotation(yaw),
                V3::new(0.0, 0.0, yaw_rate),
                V3::new(0.0, 0.0, yaw_acc),
            ),
            feet,
        };
        let (q, v) = sim.state()?;
        let out = controller.compute(&q, &v, &targets)?;
        let tau_cmd = out.tau.clone();
        let (com, ham, zmp_planned) = (out.com, out.ham, out.zmp);
        log.max_base_residual = log.max_base_residual.max(out.base_residual);
        let t = sim.time();
        if let Err(e) = sim.step(&tau_cmd) {
            match e {
                Error::SimulationDiverged(why) => {
                    log.fell_at = Some(t);
                    log.stop_reason = Some(format!("the simulation diverged: {why}"));
                    break;
                }
                other => return Err(other),
            }
        }
        let contacts = sim.contacts();
        let total = &contacts.total;
        let zmp = if total.in_contact() && total.force.z > 1e-6 {
            [total.cop.x, total.cop.y]
        } else {
            [f64::NAN; 2]
        };
        if zmp[0].is_finite() {
            measured = Some(zmp);
            filtered = Some(match filtered {
                None => zmp,
                Some(f) => [
                    f[0] + alpha * (zmp[0] - f[0]),
                    f[1] + alpha * (zmp[1] - f[1]),
                ],
            });
        }
        // Log.
        log.t.push(t);
        log.q.extend_from_slice(&q);
        log.v.extend_from_slice(&v);
        log.tau.extend_from_slice(&tau_cmd);
        log.zmp.extend_from_slice(&zmp);
        log.zmp_ref.extend_from_slice(&pat.zmp_ref);
        log.zmp_pattern.extend_from_slice(&pat.zmp);
        log.zmp_planned.extend_from_slice(&zmp_planned);
        log.com.extend_from_slice(com.as_slice());
        log.com_ref.extend_from_slice(com_t[0].as_slice());
        log.ham.extend_from_slice(&ham);
        log.ham_ref.extend_from_slice(&ham_t[0]);
        for i in 0..2 {
            let w = contacts.feet.get(i).copied().unwrap_or_default();
            log.foot_wrench.extend_from_slice(w.force.as_slice());
            log.foot_wrench.extend_from_slice(w.moment.as_slice());
            log.foot_cop.extend_from_slice(w.cop.as_slice());
            log.contact.push(targets.feet[i].contact);
        }
        log.external_force
            .extend_from_slice(sim.external_force().as_slice());
        log.len += 1;
        // Fall: COM too low or pelvis tilted.
        let tilt = {
            let (qx, qy, qz, qw) = (q[3], q[4], q[5], q[6]);
            let zz = 1.0 - 2.0 * (qx * qx + qy * qy);
            let _ = (qz, qw);
            zz.clamp(-1.0, 1.0).acos()
        };
        if com.z - ground < fall_height || tilt > options.fall_tilt {
            log.fell_at = Some(t);
            log.stop_reason = Some(format!(
                "fell at t = {t:.3} s (COM height {:.3} m, pelvis tilt {:.1}°)",
                com.z - ground,
                tilt.to_degrees()
            ));
            break;
        }
        if let Some(limit) = options.support_limit {
            let inside = zmp[0].is_finite()
                && edge_distance(&planned_support(plan, n, options.sole_size), zmp) > 0.0;
            if inside {
                outside_since = None;
            } else {
                let (first, since) = *outside_since.get_or_insert((n, t));
                if (n + 1 - first) as f64 * sim_dt > limit {
                    log.fell_at = Some(since + limit);
                    log.stop_reason = Some(format!(
                        "the measured ZMP left the support polygon (or contact was lost) at \
                         t = {since:.3} s for more than {limit} s"
                    ));
                    break;
                }
            }
        }
        if (n + 1) % second == 0 && !progress(n + 1, n_s) {
            log.stop_reason = Some(format!("stopped at t = {:.3} s by the caller", t + sim_dt));
            break;
        }
    }
    log.wall_seconds = started.elapsed().as_secs_f64();
    Ok(log)
}
