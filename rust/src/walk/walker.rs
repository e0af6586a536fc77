//! The online walk: one control period at a time, in any loop.
//!
//! A [`Walker`] owns everything a walk decides: the plan it follows ([`WalkPlan`]: the ZMP
//! reference at the generator's period, the sole trajectories at the control period), the
//! pattern generator and its preview queue, the legs' momentum predicted along the plan (the
//! known term of the exact ZMP equation, settled with the pattern by
//! [`crate::control::prediction::settle`], for the plan and for each replanned tail), the
//! stance references, the measured-ZMP feedback and the pattern controller. Each
//! [`Walker::tick`] takes the robot's measured state and returns the joint torques of one
//! control period; gzmp's own closed loop ([`super::run`]) is one caller, a MuJoCo loop or a
//! robot's another.
//!
//! State (what [`Walker::start`] resets): the control step n (the generator ticks every
//! `ratio` control steps, and between two of its samples the pattern is evaluated exactly),
//! the generator's state and queue, the controller's integrals and posture, the feedback
//! filter. After the plan's last step the walker holds the final stance: `tick` keeps
//! returning the torques that track the plan's last targets ([`Walker::done`] is true).

use std::sync::Arc;
use std::time::Instant;

use crate::control::prediction::{settle, PatternStart, Prior, Settled};
use crate::control::stance::{posture_guess, PlanPose, StanceSolver, StanceTasks};
use crate::control::{ControlOutput, Controller, ControllerSettings, FootTarget, Targets};
use crate::dynamics::centroidal::centroidal_momentum;
use crate::dynamics::configuration::validate_configuration;
use crate::dynamics::kinematics::{frame_placement, placements, velocities, yaw_rotation};
use crate::dynamics::spatial::{Motion, Se3, M3, V3};
use crate::dynamics::Data;
use crate::error::{Error, Result};
use crate::invalid;
use crate::pattern::{Generator, PatternSample};
use crate::robot::Robot;

use super::feedback::Feedback;
use super::options::WalkSettings;
use super::plan::WalkPlan;
use super::reach;
use super::replan::{PlanTail, ReplanEvent, WalkState};
use super::stepping::{adaptation, shifted_rows, Dcms};
use crate::pattern::layout::StateLayout;
use crate::plan::Plan;

/// Where the walk's time went [s] (wall clock, accumulated since the walker was made).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Timing {
    /// Making the walker: the plan's prediction and reach check.
    pub setup: f64,
    /// The momentum prediction: the plan's and every replan's fixed point.
    pub prediction: f64,
    /// The reachability checks of the plan and of replanned tails.
    pub reach: f64,
    /// The pattern generator's online steps.
    pub generator: f64,
    /// The pattern controller's ticks.
    pub controller: f64,
    /// Replans, the prediction of their tails excluded.
    pub replan: f64,
}

/// How the walk's prediction settled.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PredictionReport {
    /// Predictions made for the plan.
    pub passes: usize,
    /// max |Δd| per pass [m].
    pub changes: Vec<f64>,
}

/// The prediction's state that a replan starts from: per generator sample of the plan.
#[derive(Debug, Clone, PartialEq)]
struct Known {
    /// Stance configurations, (N_g, nq).
    q: Vec<f64>,
    /// The pattern's COM the momentum was predicted along, (N_g, 2) [m].
    com: Vec<[f64; 2]>,
}

/// The online walk of one robot along one plan (module doc).
#[derive(Clone)]
pub struct Walker {
    robot: Arc<Robot>,
    generator: Generator,
    controller: Controller,
    plan: WalkPlan,
    footsteps: Option<Arc<Plan>>,
    known: Option<Known>,
    settings: WalkSettings,
    ratio: usize,
    dt: f64,
    base_nominal: M3,
    feedback: Feedback,
    data: Data,
    n: usize,
    ticks: u64,
    started: bool,
    sample: Option<PatternSample>,
    targets: Option<Targets>,
    replans: Vec<ReplanEvent>,
    timing: Timing,
    prediction: PredictionReport,
}

/// Generator samples between two control steps, checked.
fn steps_per_sample(gen_dt: f64, dt: f64) -> Result<usize> {
    let ratio_f = gen_dt / dt;
    let ratio = ratio_f.round() as usize;
    if !(dt.is_finite() && dt > 0.0) || ratio == 0 || (ratio_f - ratio as f64).abs() > 1e-6 {
        return Err(invalid!(
            "the generator period ({gen_dt} s) must be a whole multiple of the control period \
             ({dt} s)"
        ));
    }
    Ok(ratio)
}

/// The base frame's world orientation at the nominal posture (upright root): the orientation
/// the base keeps, turned by the walk's heading.
pub fn nominal_base(robot: &Robot) -> M3 {
    let mut data = Data::new(&robot.model);
    placements(&robot.model, &mut data, &robot.posture);
    frame_placement(&robot.model, &data, robot.base).rot
}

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

/// The stance poses the prediction follows, one per generator sample `k` in `range` of
/// `plan` (soles at control step k · ratio, the base upright at the feet's heading, the COM at
/// `com` (x, y) and the plan's height above the ground).
fn course(
    plan: &WalkPlan,
    range: std::ops::Range<usize>,
    ratio: usize,
    base: &M3,
    com: impl Fn(usize) -> [f64; 2],
) -> Vec<PlanPose> {
    range
        .map(|k| {
            let n = k * ratio;
            let [yaw, _, _] = plan.heading(n);
            let c = com(k);
            PlanPose {
                left: plan.feet[0].target(n).placement,
                right: plan.feet[1].target(n).placement,
                com: V3::new(c[0], c[1], plan.ground(n) + plan.com_height),
                base: yaw_rotation(yaw) * base,
            }
        })
        .collect()
}

/// Checks a (q, v) pair without allocating: sizes, finiteness, unit quaternions.
fn check_state(robot: &Robot, q: &[f64], v: &[f64]) -> Result<()> {
    validate_configuration(&robot.model, q, "q")?;
    let nv = robot.model.nv;
    if v.len() != nv {
        return Err(invalid!("v must have nv = {nv} entries, got {}", v.len()));
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(invalid!("v[{i}] = {} is not finite", v[i]));
    }
    Ok(())
}

impl Walker {
    /// A walk of `robot` along `plan` with `generator` (its gains; the online state is reset
    /// by [`Self::start`]) and a controller of `controller` settings ticking every `dt` [s]
    /// (the controller's own `dt` is set to it). With `settings.predicted` the legs' momentum
    /// is predicted along the plan and settled with the pattern (the plan must then carry no
    /// known momentum of its own). The plan is checked against the robot's kinematics.
    pub fn new(
        robot: Arc<Robot>,
        generator: Generator,
        mut controller: ControllerSettings,
        mut plan: WalkPlan,
        settings: WalkSettings,
        dt: f64,
    ) -> Result<Self> {
        let made = Instant::now();
        settings.validate()?;
        let gen_dt = generator.gains().config.dt;
        let ratio = steps_per_sample(gen_dt, dt)?;
        controller.dt = dt;
        let controller = Controller::new(&robot, controller)?;
        plan.check(ratio)?;
        let base_nominal = nominal_base(&robot);
        let mut timing = Timing::default();
        let mut known = None;
        let mut prediction = PredictionReport::default();
        if settings.predicted {
            if plan.zmp_offset.is_some() || plan.ham_known.is_some() {
                return Err(invalid!(
                    "a predicted walk computes its own known momentum: give a plan without \
                     zmp_offset / ham_known, or set predicted = false"
                ));
            }
            let started = Instant::now();
            let poses = course(&plan, 0..plan.len(), ratio, &base_nominal, |k| {
                plan.zmp_ref[k]
            });
            let s = settle(
                &robot,
                &generator,
                PatternStart::AtRest,
                &plan.zmp_ref,
                &poses,
                0,
                None,
                None,
                &settings.prediction,
            )?;
            prediction = PredictionReport {
                passes: s.passes,
                changes: s.changes.clone(),
            };
            known = Some(Known { q: s.q, com: s.com });
            plan.zmp_offset = Some(s.zmp_offset);
            plan.ham_known = Some(s.ham);
            plan.ham_known_rate = Some(s.ham_rate);
            timing.prediction += started.elapsed().as_secs_f64();
        }
        let started = Instant::now();
        reach::check_reachable(&robot, &generator, &plan, ratio, dt, &base_nominal)?;
        timing.reach += started.elapsed().as_secs_f64();
        timing.setup = made.elapsed().as_secs_f64();
        let data = Data::new(&robot.model);
        Ok(Self {
            feedback: Feedback::new(settings.feedback, dt),
            robot,
            generator,
            controller,
            plan,
            footsteps: None,
            known,
            settings,
            ratio,
            dt,
            base_nominal,
            data,
            n: 0,
            ticks: 0,
            started: false,
            sample: None,
            targets: None,
            replans: Vec::new(),
            timing,
            prediction,
        })
    }

    /// This walk with the footstep plan its [`WalkPlan`] was sampled from (at the walker's
    /// periods, from t = 0): what the step adaptation adapts. Checked against the samples.
    pub fn with_footsteps(mut self, footsteps: Arc<Plan>) -> Result<Self> {
        let gen_dt = self.generator.gains().config.dt;
        let n = footsteps.samples(gen_dt)?;
        if n != self.plan.len() {
            return Err(invalid!(
                "the footstep plan has {n} samples of {gen_dt} s, the walk's plan {}: give the \
                 plan the walk was sampled from",
                self.plan.len()
            ));
        }
        self.footsteps = Some(footsteps);
        Ok(self)
    }

    /// The footstep plan in force (adapted and replanned), if the walk was given one.
    pub fn footsteps(&self) -> Option<&Arc<Plan>> {
        self.footsteps.as_ref()
    }

    /// The robot walked.
    pub fn robot(&self) -> &Arc<Robot> {
        &self.robot
    }

    /// The plan in force (with the predicted momentum when the walk predicts it).
    pub fn plan(&self) -> &WalkPlan {
        &self.plan
    }

    /// The settings.
    pub fn settings(&self) -> &WalkSettings {
        &self.settings
    }

    /// The controller (its settings, its last output).
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// The generator (gains and online state).
    pub fn generator(&self) -> &Generator {
        &self.generator
    }

    /// The control period [s].
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Control steps per generator sample.
    pub fn ratio(&self) -> usize {
        self.ratio
    }

    /// Control steps of the plan N_s.
    pub fn len(&self) -> usize {
        self.plan.len() * self.ratio
    }

    /// True when the plan has no step (never: a plan has at least two generator samples).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The control step the next tick takes, n (N_s once the plan is walked).
    pub fn step_index(&self) -> usize {
        self.n
    }

    /// Time of the next tick since `start` [s] (ticks after the end included).
    pub fn time(&self) -> f64 {
        self.ticks as f64 * self.dt
    }

    /// True once every control step of the plan has been ticked: `tick` now holds the final
    /// stance.
    pub fn done(&self) -> bool {
        self.n >= self.len()
    }

    /// True after [`Self::start`].
    pub fn started(&self) -> bool {
        self.started
    }

    /// The base's nominal orientation (upright, heading 0).
    pub fn base_nominal(&self) -> &M3 {
        &self.base_nominal
    }

    /// The replans taken, in time order.
    pub fn replans(&self) -> &[ReplanEvent] {
        &self.replans
    }

    /// Where the walker's time went.
    pub fn timing(&self) -> &Timing {
        &self.timing
    }

    /// How the plan's prediction settled (passes 0 without prediction).
    pub fn prediction(&self) -> &PredictionReport {
        &self.prediction
    }

    /// The targets of the last tick (none before the first).
    pub fn targets(&self) -> Option<&Targets> {
        self.targets.as_ref()
    }

    /// The controller's output of the last tick.
    pub fn output(&self) -> &ControlOutput {
        self.controller.output()
    }

    /// The standing configuration at the plan's start (soles on the ground, sunk by the
    /// settings' initial penetration).
    pub fn initial_configuration(&self) -> Result<Vec<f64>> {
        initial_configuration(&self.robot, &self.plan, self.settings.initial_penetration)
    }

    /// Starts (or restarts) the walk from the measured state (q, v): the generator at rest over
    /// the first ZMP reference with the plan queued, the controller's integrals cleared and its
    /// posture set to q, the feedback filter emptied, time 0. Bad input changes nothing.
    pub fn start(&mut self, q: &[f64], v: &[f64]) -> Result<()> {
        if self.settings.stepping.is_some() && self.footsteps.is_none() {
            return Err(invalid!(
                "a walk that adapts its steps needs its footstep plan (a gzmp.Plan; \
                 Walker::with_footsteps)"
            ));
        }
        check_state(&self.robot, q, v)?;
        let mut generator = self.generator.clone();
        let nx = generator.gains().nx;
        let mut x0 = vec![0.0; nx];
        x0[..2].copy_from_slice(&self.plan.zmp_ref[0]);
        let online = generator.online_mut();
        online.reset(Some(&x0), [0.0; 2], true)?;
        online.push(&self.plan.zmp_ref, self.plan.zmp_offset.as_deref())?;
        self.controller.reset(q)?;
        self.generator = generator;
        self.feedback = Feedback::new(self.settings.feedback, self.dt);
        self.n = 0;
        self.ticks = 0;
        self.sample = None;
        self.targets = None;
        self.started = true;
        Ok(())
    }

    /// The generator sample in force: the last one consumed, or before the first tick the one
    /// the first tick will consume (from a copy of the generator).
    pub fn pattern(&self) -> Result<PatternSample> {
        if let Some(s) = self.sample {
            return Ok(s);
        }
        let mut generator = self.generator.clone();
        if !self.started {
            let nx = generator.gains().nx;
            let mut x0 = vec![0.0; nx];
            x0[..2].copy_from_slice(&self.plan.zmp_ref[0]);
            let online = generator.online_mut();
            online.reset(Some(&x0), [0.0; 2], true)?;
            online.push(
                &self.plan.zmp_ref[..1],
                self.plan.zmp_offset.as_ref().map(|d| &d[..1]),
            )?;
        }
        generator.step(None)
    }

    /// The targets at control step `n` from the generator sample `pattern` in force.
    fn targets_at(&self, n: usize, pattern: &PatternSample) -> Targets {
        let plan = &self.plan;
        let gen_dt = self.generator.gains().config.dt;
        let k = n / self.ratio;
        let tau = (n % self.ratio) as f64 * self.dt;
        let point = pattern.at(tau);
        let mut com = point.com.map(|[x, y]| V3::new(x, y, 0.0));
        let mut ham = point.ham;
        let known = plan.known_ham(k, tau / gen_dt);
        for a in 0..2 {
            ham[0][a] += known[0][a];
            ham[1][a] += known[1][a];
        }
        com[0].z = plan.ground(n) + plan.com_height;
        let [yaw, yaw_rate, yaw_acc] = plan.heading(n);
        Targets {
            com,
            ham,
            base: (
                yaw_rotation(yaw) * self.base_nominal,
                V3::new(0.0, 0.0, yaw_rate),
                V3::new(0.0, 0.0, yaw_acc),
            ),
            feet: [plan.feet[0].target(n), plan.feet[1].target(n)],
        }
    }

    /// One control period: from the measured state (q, v) [Pinocchio's convention: base
    /// position, quaternion (x, y, z, w), joints; base linear and angular velocity in the base
    /// frame, joint rates], the ZMP measured since the last tick (`measured_zmp`, world (x, y)
    /// [m]; used only when the walk's feedback is on) and optionally the feet's contact
    /// (`contact`, left and right: overrides the plan's for early or late touchdowns), the
    /// controller's output — its `tau` are the joint torques (nv − 6) to apply until the next
    /// tick. Bad input is refused and changes nothing.
    pub fn tick(
        &mut self,
        q: &[f64],
        v: &[f64],
        measured_zmp: Option<[f64; 2]>,
        contact: Option<[bool; 2]>,
    ) -> Result<&ControlOutput> {
        if !self.started {
            return Err(invalid!(
                "the walk has not started: call start(q, v) (e.g. with \
                 initial_configuration()) before tick"
            ));
        }
        check_state(&self.robot, q, v)?;
        if let Some(z) = measured_zmp {
            if !(z[0].is_finite() && z[1].is_finite()) {
                return Err(invalid!(
                    "measured_zmp = ({}, {}) is not finite (pass None without contact)",
                    z[0],
                    z[1]
                ));
            }
        }
        if contact == Some([false, false]) {
            return Err(invalid!(
                "contact = (False, False): the controller needs a stance foot (flight phases \
                 are not supported)"
            ));
        }
        let mut feedback = self.feedback;
        if let Some(z) = measured_zmp {
            feedback.update(z);
        }
        let done = self.done();
        let n = if done { self.len() - 1 } else { self.n };
        if !done && n.is_multiple_of(self.ratio) {
            if self.settings.stepping.is_some() && self.plan.single_support(n) {
                self.adapt(q, v)?;
            }
            let started = Instant::now();
            let single = self.plan.single_support(n);
            self.sample = Some(self.generator.step(feedback.value(single))?);
            self.timing.generator += started.elapsed().as_secs_f64();
        }
        let pattern = self
            .sample
            .ok_or_else(|| Error::Internal("no generator sample in force".into()))?;
        let mut targets = self.targets_at(n, &pattern);
        if let Some(c) = contact {
            for (foot, touching) in targets.feet.iter_mut().zip(c) {
                if touching != foot.contact {
                    *foot = Self::override_contact(foot, touching);
                }
            }
        }
        let started = Instant::now();
        self.controller.compute(q, v, &targets)?;
        self.timing.controller += started.elapsed().as_secs_f64();
        self.feedback = feedback;
        self.targets = Some(targets);
        if !done {
            self.n += 1;
        }
        self.ticks += 1;
        Ok(self.controller.output())
    }

    /// A foot whose measured contact differs from the plan's: touching early, it becomes a
    /// stance constraint where it is; planned down but not touching (late), it is driven to its
    /// planned placement at rest.
    fn override_contact(planned: &FootTarget, touching: bool) -> FootTarget {
        FootTarget {
            placement: planned.placement,
            velocity: if touching {
                planned.velocity
            } else {
                Motion::zero()
            },
            acceleration: if touching {
                planned.acceleration
            } else {
                Motion::zero()
            },
            contact: touching,
        }
    }

    /// The first generator sample a replan may start at: the next one not yet consumed.
    pub fn next_sample(&self) -> usize {
        self.n.div_ceil(self.ratio)
    }

    /// True when the next tick consumes a generator sample (a replan there takes effect at once).
    pub fn at_sample(&self) -> bool {
        !self.done() && self.n.is_multiple_of(self.ratio)
    }

    /// What a replanner sees before the next tick, from the measured state (q, v) and the ZMP
    /// measured in the last step (NaN without contact).
    pub fn state<'a>(
        &'a mut self,
        q: &[f64],
        v: &[f64],
        zmp: [f64; 2],
        time: f64,
    ) -> Result<WalkState<'a>> {
        check_state(&self.robot, q, v)?;
        let model = &self.robot.model;
        velocities(model, &mut self.data, q, v);
        let (h, com) = centroidal_momentum(model, &self.data);
        let vel = h.lin / model.mass();
        let online = self.generator.online();
        Ok(WalkState {
            sample: self.next_sample(),
            time,
            com: [com.x, com.y, com.z],
            com_velocity: [vel.x, vel.y, vel.z],
            zmp,
            pattern: online.state(),
            error_sum: online.error_sum(),
            ratio: self.ratio,
            dt: self.dt,
            gen_dt: self.generator.gains().config.dt,
        })
    }

    /// Replaces the plan from generator sample `tail.start` on (at least [`Self::next_sample`]:
    /// a replan into the past is refused) with `tail`; the generator keeps its state (or takes
    /// `tail.state`, re-based at the next sample) and previews the new references. When the walk
    /// predicts the legs' momentum, the tail's is predicted here (the tail must not carry one)
    /// from the generator's state, starting `lead_in` earlier on the path walked and blended in
    /// over `blend`; otherwise the tail's given known momentum (if the plan has one) is used. A
    /// tail out of the legs' reach, or any bad input, is refused and changes nothing. Returns
    /// the replan's record (also kept in [`Self::replans`]).
    pub fn replan(&mut self, mut tail: PlanTail, time: f64) -> Result<ReplanEvent> {
        let started = Instant::now();
        let current = self.next_sample();
        if tail.start < current {
            return Err(invalid!(
                "a replan into the past: it starts at generator sample {} but the walk is at \
                 sample {current} (a replan takes effect from the next sample not yet consumed)",
                tail.start
            ));
        }
        if tail.start > self.plan.len() {
            return Err(invalid!(
                "a replan from sample {} would leave a gap after the plan's {} samples",
                tail.start,
                self.plan.len()
            ));
        }
        let ratio = self.ratio;
        if tail.start > current {
            tail = self.extended_back(tail, current);
        }
        let start = tail.start;
        let reason = tail.reason.clone();
        let rebase = tail.state.clone();
        let mut plan = self.plan.clone();
        let mut known = self.known.clone();
        let mut prediction_time = 0.0;
        if self.settings.predicted {
            if tail.zmp_offset.is_some() || tail.ham_known.is_some() {
                return Err(invalid!(
                    "this walk predicts the legs' momentum itself: a replan must not carry \
                     zmp_offset / ham_known"
                ));
            }
            let t0 = Instant::now();
            let settled = self.predict_tail(&tail, rebase.as_deref())?;
            prediction_time = t0.elapsed().as_secs_f64();
            let old = known
                .take()
                .ok_or_else(|| Error::Internal("a predicted walk without its prediction".into()))?;
            let nq = self.robot.model.nq;
            let mut q = old.q[..start * nq].to_vec();
            q.extend_from_slice(&settled.q);
            let mut com = old.com[..start].to_vec();
            com.extend_from_slice(&settled.com);
            known = Some(Known { q, com });
            tail.zmp_offset = Some(settled.zmp_offset);
            tail.ham_known = Some(settled.ham);
            tail.ham_known_rate = Some(settled.ham_rate);
        }
        if tail.footsteps.is_none() && self.settings.stepping.is_some() {
            return Err(invalid!(
                "a walk that adapts its steps replans with a footstep plan (a gzmp.Plan), not \
                 with sampled arrays"
            ));
        }
        let footsteps = tail.footsteps.clone();
        let nx = self.generator.gains().nx;
        plan.splice(tail, current, ratio, nx)?;
        if !self.settings.predicted {
            self.check_tail(&plan, start, rebase.as_deref())?;
        }
        let event = ReplanEvent {
            time,
            sample: current,
            start,
            rebased: rebase.is_some(),
            reason,
        };
        self.commit(plan, footsteps, known, rebase.as_deref(), event.clone())?;
        self.timing.prediction += prediction_time;
        self.timing.replan += started.elapsed().as_secs_f64() - prediction_time;
        Ok(event)
    }

    /// Makes `plan` (spliced from `event.start` on) the walk's: the generator previews its ZMP
    /// reference and known offset from there (re-based on `rebase` first), and the replan is
    /// recorded. Nothing changes on error.
    fn commit(
        &mut self,
        plan: WalkPlan,
        footsteps: Option<Arc<Plan>>,
        known: Option<Known>,
        rebase: Option<&[f64]>,
        event: ReplanEvent,
    ) -> Result<()> {
        let (current, start) = (self.next_sample(), event.start);
        let mut generator = self.generator.clone();
        let online = generator.online_mut();
        if let Some(x) = rebase {
            let error_sum = online.error_sum();
            online.reset(Some(x), error_sum, false)?;
        }
        let offset = plan.zmp_offset.as_ref().map(|d| &d[start..]);
        online.replace(start - current, &plan.zmp_ref[start..], offset)?;
        online.truncate(plan.len() - current);
        self.plan = plan;
        self.footsteps = footsteps;
        self.known = known;
        self.generator = generator;
        self.replans.push(event);
        Ok(())
    }

    /// The step adaptation at the generator sample about to be consumed, from the measured
    /// state (q, v) ([`super::stepping`]): the footstep plan replanned, its tail from this
    /// sample on sampled and spliced in, the known momentum shifted with the touchdown, the
    /// pattern re-based on the measured COM when the settings say so.
    fn adapt(&mut self, q: &[f64], v: &[f64]) -> Result<()> {
        let (Some(settings), Some(footsteps)) = (self.settings.stepping, self.footsteps.clone())
        else {
            return Ok(());
        };
        let started = Instant::now();
        let config = &self.generator.gains().config;
        let (gen_dt, z_c, g) = (config.dt, config.com_height, config.gravity);
        let omega = (g / z_c).sqrt();
        let layout = self.generator.gains().layout;
        let [r, rd, rdd] = [layout.com, layout.com_vel, layout.com_acc].map(StateLayout::pair);
        let model = &self.robot.model;
        velocities(model, &mut self.data, q, v);
        let (h, c) = centroidal_momentum(model, &self.data);
        let cd = h.lin / model.mass();
        let x = self.generator.online().state();
        let dcm = Dcms {
            measured: [c.x + cd.x / omega, c.y + cd.y / omega],
            pattern: [0, 1].map(|a| x[r[a]] + x[rd[a]] / omega),
        };
        let k = self.next_sample();
        let t = k as f64 * gen_dt;
        let swinging = footsteps.phase_at(t).swinging;
        let swing_at = swinging.map_or([0.0; 2], |j| {
            let p = &self.plan.feet[footsteps.footsteps()[j].side.index()].position[self.n];
            [p[0], p[1]]
        });
        let Some(a) = adaptation(&settings, &footsteps, t, gen_dt, omega, &dcm, swing_at)? else {
            self.timing.replan += started.elapsed().as_secs_f64();
            return Ok(());
        };
        let new = Arc::new(a.plan);
        let old_touchdown = (footsteps.footsteps()[a.footstep].touchdown / gen_dt).round() as usize;
        let shift = (a.touchdown / gen_dt).round() as isize - old_touchdown as isize;
        let mut zmp_ref = new.zmp_reference(gen_dt, k)?;
        let feet = new.feet(self.dt, k * self.ratio)?;
        let m = zmp_ref.len();
        if !settings.preview_footholds {
            // the pattern keeps the nominal footholds (retimed): the controller's capture-point
            // feedback, its ZMP clamped in the adapted support, brings the robot back to it
            zmp_ref = shifted_rows(&self.plan.zmp_ref, k, old_touchdown, shift, m);
        }
        let carry = |rows: &Option<Vec<[f64; 2]>>| {
            rows.as_ref()
                .map(|rows| shifted_rows(rows, k, old_touchdown, shift, m))
        };
        let tail = PlanTail {
            start: k,
            zmp_offset: carry(&self.plan.zmp_offset),
            ham_known: carry(&self.plan.ham_known),
            ham_known_rate: carry(&self.plan.ham_known_rate),
            zmp_ref,
            feet,
            state: None,
            reason: a.reason.clone(),
            footsteps: Some(new.clone()),
        };
        let known = self.known.as_ref().map(|old| {
            let com = shifted_rows(&old.com, 0, old_touchdown, shift, k + m);
            let nq = self.robot.model.nq;
            let rows = old.q.len() / nq;
            let mut q = Vec::with_capacity((k + m) * nq);
            for j in 0..k + m {
                let i = j.min(rows - 1);
                q.extend_from_slice(&old.q[i * nq..(i + 1) * nq]);
            }
            Known { q, com }
        });
        let rebase = (settings.rebase && settings.preview_footholds).then(|| {
            let mut state = x.to_vec();
            for a in 0..2 {
                let pos = [c.x, c.y][a];
                state[rdd[a]] += g / z_c * (pos - state[r[a]]);
                state[r[a]] = pos;
                state[rd[a]] = [cd.x, cd.y][a];
            }
            state
        });
        let mut plan = self.plan.clone();
        plan.splice(tail, k, self.ratio, layout.nx)?;
        let event = ReplanEvent {
            time: t,
            sample: k,
            start: k,
            rebased: rebase.is_some(),
            reason: a.reason,
        };
        self.commit(plan, Some(new), known, rebase.as_deref(), event)?;
        self.timing.replan += started.elapsed().as_secs_f64();
        Ok(())
    }

    /// `tail` (starting after `current`) with the plan's samples from `current` to its start
    /// put in front, so that it starts at `current`.
    fn extended_back(&self, tail: PlanTail, current: usize) -> PlanTail {
        let (p, s, ratio) = (&self.plan, tail.start, self.ratio);
        let front = |rows: &Option<Vec<[f64; 2]>>, new: Option<Vec<[f64; 2]>>| {
            new.map(|new| {
                let mut out = rows
                    .as_ref()
                    .map_or_else(|| vec![[0.0; 2]; s - current], |r| r[current..s].to_vec());
                out.extend(new);
                out
            })
        };
        let mut zmp_ref = p.zmp_ref[current..s].to_vec();
        zmp_ref.extend_from_slice(&tail.zmp_ref);
        let feet = [0, 1].map(|i| p.feet[i].joined(current * ratio, s * ratio, &tail.feet[i]));
        PlanTail {
            start: current,
            zmp_offset: front(&p.zmp_offset, tail.zmp_offset),
            ham_known: front(&p.ham_known, tail.ham_known),
            ham_known_rate: front(&p.ham_known_rate, tail.ham_known_rate),
            zmp_ref,
            feet,
            state: tail.state,
            reason: tail.reason,
            footsteps: tail.footsteps,
        }
    }

    /// The legs' momentum along `tail` (starting at the next sample), settled with the pattern
    /// run on from the generator's state (or `rebase`).
    fn predict_tail(&self, tail: &PlanTail, rebase: Option<&[f64]>) -> Result<Settled> {
        let known = self
            .known
            .as_ref()
            .ok_or_else(|| Error::Internal("a predicted walk without its prediction".into()))?;
        let (k, m, ratio) = (tail.start, tail.zmp_ref.len(), self.ratio);
        let gen_dt = self.generator.gains().config.dt;
        let lead = k.min((self.settings.prediction.lead_in / gen_dt).round() as usize);
        let first = k - lead;
        // The path walked (this plan) up to k, then the tail.
        let mut poses = course(&self.plan, first..k, ratio, &self.base_nominal, |j| {
            known.com[j]
        });
        let ahead = WalkPlan {
            zmp_ref: tail.zmp_ref.clone(),
            feet: tail.feet.clone(),
            com_height: self.plan.com_height,
            ..Default::default()
        };
        poses.extend(course(&ahead, 0..m, ratio, &self.base_nominal, |j| {
            ahead.zmp_ref[j]
        }));
        let old = |rows: &Option<Vec<[f64; 2]>>| -> Vec<[f64; 2]> {
            let rows = rows.as_deref().unwrap_or(&[]);
            let last = rows.last().copied().unwrap_or([0.0; 2]);
            (k..k + m)
                .map(|j| rows.get(j).copied().unwrap_or(last))
                .collect()
        };
        let (offset, ham, ham_rate) = (
            old(&self.plan.zmp_offset),
            old(&self.plan.ham_known),
            old(&self.plan.ham_known_rate),
        );
        let online = self.generator.online();
        let start = PatternStart::State {
            state: rebase.unwrap_or(online.state()),
            error_sum: online.error_sum(),
        };
        let nq = self.robot.model.nq;
        let guess_row = first.min(known.q.len() / nq - 1);
        settle(
            &self.robot,
            &self.generator,
            start,
            &tail.zmp_ref,
            &poses,
            lead,
            Some(Prior {
                zmp_offset: &offset,
                ham: &ham,
                ham_rate: &ham_rate,
            }),
            Some(&known.q[guess_row * nq..(guess_row + 1) * nq]),
            &self.settings.prediction,
        )
        .map_err(|e| match e {
            Error::InvalidArgument(m) => invalid!("the replanned walk is out of reach: {m}"),
            other => other,
        })
    }

    /// The reach check of a replanned `plan` from sample `start` on, along the pattern run on
    /// from the generator's state (or `rebase`).
    fn check_tail(&mut self, plan: &WalkPlan, start: usize, rebase: Option<&[f64]>) -> Result<()> {
        let t0 = Instant::now();
        let mut generator = self.generator.clone();
        let online = generator.online_mut();
        let error_sum = online.error_sum();
        let state = rebase.map_or_else(|| online.state().to_vec(), <[f64]>::to_vec);
        online.reset(Some(&state), error_sum, true)?;
        online.push(
            &plan.zmp_ref[start..],
            plan.zmp_offset.as_ref().map(|d| &d[start..]),
        )?;
        let com_block = generator.gains().layout.com;
        let [a, b] = crate::pattern::layout::StateLayout::pair(com_block);
        let mut com = Vec::with_capacity(plan.len() - start);
        for _ in start..plan.len() {
            let s = generator.step(None)?;
            com.push([s.state[a], s.state[b]]);
        }
        let result = reach::check_course(
            &self.robot,
            plan,
            start,
            &com,
            self.ratio,
            self.dt,
            &self.base_nominal,
        )
        .map_err(|e| match e {
            Error::InvalidArgument(m) => invalid!("the replanned walk is out of reach: {m}"),
            other => other,
        });
        self.timing.reach += t0.elapsed().as_secs_f64();
        result
    }

    /// The stance at control step `n` of the plan: (left, right) sole placements.
    pub fn soles_at(&self, n: usize) -> [Se3; 2] {
        let n = n.min(self.len().saturating_sub(1));
        [0, 1].map(|i| self.plan.feet[i].target(n).placement)
    }
}
