//! `gzmp._gzmp.run_walk` (a Walker in gzmp's simulator, logged), the settings and defaults as
//! dicts (`gzmp.defaults()`, `gzmp.controller_defaults()`), plan tails from Python, and the
//! support polygon of sole boxes.

use numpy::PyArrayMethods;
use pyo3::prelude::*;
use pyo3::types::{IntoPyDict, PyDict, PyList};

use super::arrays::{shape_str, to_array, to_rows, to_table};
use super::errors::{guarded, guarded_detached, invalid};
use super::generator::array;
use super::plan::PyPlan;
use super::simulator::PySimulator;
use super::walker::PyWalker;
use crate::control::{ControllerSettings, TaskGains};
use crate::dynamics::STANDARD_GRAVITY;
use crate::pattern::{GeneratorConfig, ModelKind, DEFAULT_PREVIEW_TIME};
use crate::sim::{Collisions, EffortLimit, SimSettings};
use crate::walk::options::{WalkSimulation, DEFAULT_CUTOFF};
use crate::walk::stepping::Stepping;
use crate::walk::support::MAX_VERTICES;
use crate::walk::{
    FootPlan, PlanTail, Polygon, Replanner, WalkLog, WalkSettings, WalkState, Walker, ZmpFeedback,
    CHANNELS,
};

/// A foot plan from an object with the attributes of `gzmp.footsteps.FootTrajectory`.
pub fn foot_plan(py: Python<'_>, obj: &Bound<'_, PyAny>, side: &str) -> PyResult<FootPlan> {
    let attr = |name: &str| {
        obj.getattr(name).map_err(|_| {
            invalid(
                py,
                format!("{side} must be a gzmp.footsteps.FootTrajectory (no attribute {name:?})"),
            )
        })
    };
    let position = to_rows::<3>(py, &attr("position")?, &format!("{side}.position"), None)?;
    let n = position.len();
    let contact_obj = attr("contact")?;
    let contact = to_array(py, &contact_obj, &format!("{side}.contact"))?;
    if contact.shape != [n] {
        return Err(invalid(
            py,
            format!(
                "{side}.contact must have shape ({n},), got {}",
                shape_str(&contact.shape)
            ),
        ));
    }
    Ok(FootPlan {
        velocity: to_rows::<3>(py, &attr("velocity")?, &format!("{side}.velocity"), Some(n))?,
        acceleration: to_rows::<3>(
            py,
            &attr("acceleration")?,
            &format!("{side}.acceleration"),
            Some(n),
        )?,
        yaw: to_table(py, &attr("yaw")?, &format!("{side}.yaw"), Some(n), 1)?,
        yaw_rate: to_table(
            py,
            &attr("yaw_rate")?,
            &format!("{side}.yaw_rate"),
            Some(n),
            1,
        )?,
        yaw_acc: to_table(
            py,
            &attr("yaw_acc")?,
            &format!("{side}.yaw_acc"),
            Some(n),
            1,
        )?,
        contact: contact.data.iter().map(|&c| c != 0.0).collect(),
        position,
    })
}

/// The state a replan callback gets, as a dict (arrays as numpy).
fn state_dict<'py>(py: Python<'py>, s: &WalkState<'_>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("sample", s.sample)?;
    d.set_item("time", s.time)?;
    d.set_item("com", array(py, &s.com, &[3])?)?;
    d.set_item("com_velocity", array(py, &s.com_velocity, &[3])?)?;
    d.set_item("zmp", array(py, &s.zmp, &[2])?)?;
    d.set_item("pattern", array(py, s.pattern, &[s.pattern.len()])?)?;
    d.set_item("error_sum", array(py, &s.error_sum, &[2])?)?;
    d.set_item("ratio", s.ratio)?;
    d.set_item("dt", s.dt)?;
    Ok(d)
}

/// Where a replan takes effect: the walker's next generator sample, its periods.
#[derive(Debug, Clone, Copy)]
pub struct TailAt {
    /// The next generator sample not yet consumed.
    pub sample: usize,
    /// Control steps per generator sample.
    pub ratio: usize,
    /// Control period [s].
    pub dt: f64,
    /// Generator period [s].
    pub gen_dt: f64,
}

impl TailAt {
    /// Of a walker now.
    pub fn of_walker(w: &Walker) -> Self {
        Self {
            sample: w.next_sample(),
            ratio: w.ratio(),
            dt: w.dt(),
            gen_dt: w.generator().gains().config.dt,
        }
    }

    /// Of the state a replanner sees.
    pub fn of(s: &WalkState<'_>) -> Self {
        Self {
            sample: s.sample,
            ratio: s.ratio,
            dt: s.dt,
            gen_dt: s.gen_dt,
        }
    }
}

/// The rows (K, 2) of an optional argument matching `m` samples.
fn optional_rows(
    py: Python<'_>,
    d: &Bound<'_, PyDict>,
    name: &str,
    m: usize,
) -> PyResult<Option<Vec<[f64; 2]>>> {
    match d.get_item(name)?.filter(|o| !o.is_none()) {
        Some(o) => Ok(Some(to_rows::<2>(
            py,
            &o,
            &format!("replan {name}"),
            Some(m),
        )?)),
        None => Ok(None),
    }
}

/// A plan tail for `walker` from a replan (a dict): either `{"plan": P, "reason": str,
/// "rebase": X or None}` with P a plan that samples itself (`zmp_reference(dt, start=k)`,
/// `swing_trajectories(dt, start=k·ratio)`: a `gzmp.Plan`, sampled in Rust, or any object with
/// those methods),
/// taken from the walker's next generator sample on; or the sampled form `{"start", "zmp_ref",
/// "left", "right", "zmp_offset", "ham_known", "ham_known_rate", "state", "reason"}`.
pub fn plan_tail(py: Python<'_>, obj: &Bound<'_, PyAny>, at: TailAt) -> PyResult<PlanTail> {
    let d = obj.cast::<PyDict>().map_err(|_| {
        invalid(
            py,
            "a replan is a dict {plan, reason, rebase} (or {start, zmp_ref, left, right, ...})"
                .into(),
        )
    })?;
    let reason = match d.get_item("reason")?.filter(|o| !o.is_none()) {
        Some(o) => o.str()?.to_string(),
        None => "replan".into(),
    };
    let rebase = match d
        .get_item("rebase")?
        .or(d.get_item("state")?)
        .filter(|o| !o.is_none())
    {
        Some(o) => Some(to_table(py, &o, "replan rebase", None, 1)?),
        None => None,
    };
    if let Some(plan) = d.get_item("plan")?.filter(|o| !o.is_none()) {
        let (k, gen_dt) = (at.sample, at.gen_dt);
        if let Ok(plan) = plan.cast::<PyPlan>() {
            let plan = plan.get().shared();
            let (zmp_ref, feet) = guarded_detached(py, || {
                Ok((
                    plan.zmp_reference(gen_dt, k)?,
                    plan.feet(at.dt, k * at.ratio)?,
                ))
            })?;
            return Ok(PlanTail {
                start: k,
                zmp_offset: None,
                ham_known: None,
                ham_known_rate: None,
                feet,
                state: rebase,
                reason,
                zmp_ref,
                footsteps: Some(plan),
            });
        }
        let zmp = plan
            .call_method(
                "zmp_reference",
                (gen_dt,),
                Some(&[("start", k)].into_py_dict(py)?),
            )
            .map_err(|e| invalid(py, format!("replan plan.zmp_reference: {e}")))?;
        let zmp_ref = to_rows::<2>(py, &zmp, "replan plan's ZMP reference", None)?;
        let feet = plan
            .call_method(
                "swing_trajectories",
                (at.dt,),
                Some(&[("start", k * at.ratio)].into_py_dict(py)?),
            )
            .map_err(|e| invalid(py, format!("replan plan.swing_trajectories: {e}")))?;
        return Ok(PlanTail {
            start: k,
            zmp_offset: None,
            ham_known: None,
            ham_known_rate: None,
            feet: [
                foot_plan(py, &feet.getattr("left")?, "replan left")?,
                foot_plan(py, &feet.getattr("right")?, "replan right")?,
            ],
            state: rebase,
            reason,
            zmp_ref,
            footsteps: None,
        });
    }
    let item = |name: &str| -> PyResult<Bound<'_, PyAny>> {
        d.get_item(name)?
            .filter(|o| !o.is_none())
            .ok_or_else(|| invalid(py, format!("the replan has no {name:?}")))
    };
    let zmp_ref = to_rows::<2>(py, &item("zmp_ref")?, "replan zmp_ref", None)?;
    let m = zmp_ref.len();
    let start = item("start")?
        .extract::<usize>()
        .map_err(|_| invalid(py, "the replan's start must be a sample index >= 0".into()))?;
    Ok(PlanTail {
        start,
        zmp_offset: optional_rows(py, d, "zmp_offset", m)?,
        ham_known: optional_rows(py, d, "ham_known", m)?,
        ham_known_rate: optional_rows(py, d, "ham_known_rate", m)?,
        feet: [
            foot_plan(py, &item("left")?, "replan left")?,
            foot_plan(py, &item("right")?, "replan right")?,
        ],
        state: rebase,
        reason,
        zmp_ref,
        footsteps: None,
    })
}

/// Step adaptation settings from a dict with `defaults()["stepping"]`'s keys and the step
/// region (`forward`, `backward`, `outward`, `inward` [m]); unknown keys are refused.
fn stepping_settings(py: Python<'_>, d: &Bound<'_, PyDict>) -> PyResult<Stepping> {
    let mut s = Stepping::default();
    for (key, value) in d.iter() {
        let key: String = key
            .extract()
            .map_err(|_| invalid(py, "stepping setting keys must be strings".into()))?;
        if key == "rebase" || key == "preview_footholds" {
            let flag = value.extract().map_err(|_| {
                invalid(
                    py,
                    format!("stepping setting {key:?} must be True or False"),
                )
            })?;
            if key == "rebase" {
                s.rebase = flag;
            } else {
                s.preview_footholds = flag;
            }
            continue;
        }
        let x: f64 = value
            .extract()
            .map_err(|_| invalid(py, format!("stepping setting {key:?} must be a number")))?;
        match key.as_str() {
            "forward" => s.region.forward = x,
            "backward" => s.region.backward = x,
            "outward" => s.region.outward = x,
            "inward" => s.region.inward = x,
            "dead_band" => s.dead_band = x,
            "threshold" => s.threshold = x,
            "min_swing" => s.min_swing = x,
            "max_delay" => s.max_delay = x,
            "ankle_share" => s.ankle_share = x,
            "max_speed" => s.max_speed = x,
            "weight_foothold" => s.weights.foothold = x,
            "weight_timing" => s.weights.timing = x,
            "weight_offset" => s.weights.offset = x,
            other => {
                return Err(invalid(
                    py,
                    format!(
                        "unknown stepping setting {other:?}; known: forward, backward, outward, \
                         inward, dead_band, threshold, min_swing, max_delay, preview_footholds, rebase, ankle_share, max_speed, \
                         weight_foothold, weight_timing, weight_offset"
                    ),
                ))
            }
        }
    }
    Ok(s)
}

/// `defaults()["stepping"]`: the step adaptation's own settings (the region is the robot's).
fn stepping_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let s = Stepping::default();
    let d = PyDict::new(py);
    d.set_item("dead_band", s.dead_band)?;
    d.set_item("threshold", s.threshold)?;
    d.set_item("min_swing", s.min_swing)?;
    d.set_item("max_delay", s.max_delay)?;
    d.set_item("preview_footholds", s.preview_footholds)?;
    d.set_item("rebase", s.rebase)?;
    d.set_item("ankle_share", s.ankle_share)?;
    d.set_item("max_speed", s.max_speed)?;
    d.set_item("weight_foothold", s.weights.foothold)?;
    d.set_item("weight_timing", s.weights.timing)?;
    d.set_item("weight_offset", s.weights.offset)?;
    Ok(d)
}

fn gains_from(py: Python<'_>, name: &str, obj: &Bound<'_, PyAny>) -> PyResult<TaskGains> {
    let v: Vec<f64> = obj.extract().map_err(|_| {
        invalid(
            py,
            format!("controller[{name:?}] must be a sequence (kp, kv, ki) of numbers"),
        )
    })?;
    if v.len() != 3 {
        return Err(invalid(
            py,
            format!(
                "controller[{name:?}] must have 3 entries (kp, kv, ki), got {}",
                v.len()
            ),
        ));
    }
    Ok(TaskGains {
        kp: v[0],
        kv: v[1],
        ki: v[2],
    })
}

/// Controller settings from a dict (keys as in [`controller_defaults`]); unknown keys refused.
pub fn controller_settings(
    py: Python<'_>,
    obj: Option<&Bound<'_, PyDict>>,
    dt: f64,
) -> PyResult<ControllerSettings> {
    let mut s = ControllerSettings {
        dt,
        ..Default::default()
    };
    let Some(d) = obj else { return Ok(s) };
    for (key, value) in d.iter() {
        let key: String = key
            .extract()
            .map_err(|_| invalid(py, "controller keys must be strings".into()))?;
        if s.is_gains(&key) {
            let gains = gains_from(py, &key, &value)?;
            guarded(py, || s.set_gains(&key, gains))?;
        } else {
            let number = value.extract::<f64>().ok();
            guarded(py, || match number {
                Some(x) => s.set_number(&key, x),
                // Name the key first if it is unknown, its type otherwise.
                None => s
                    .set_number(&key, 0.0)
                    .and(Err(crate::invalid!("controller[{key:?}] must be a number"))),
            })?;
        }
    }
    Ok(s)
}

/// Controller settings as a dict: each task's (kp, kv, ki), the weights, `regularization`.
pub fn settings_dict<'py>(py: Python<'py>, s: &ControllerSettings) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, g) in s.gains() {
        d.set_item(name, (g.kp, g.kv, g.ki))?;
    }
    for (name, w) in s.weights() {
        d.set_item(name, w)?;
    }
    d.set_item("regularization", s.regularization)?;
    Ok(d)
}

/// The controller's default settings as a dict (the keys `[controller]` and
/// `Controller(settings=...)` accept).
#[pyfunction(name = "controller_defaults")]
pub fn py_controller_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    settings_dict(py, &ControllerSettings::default())
}

fn collisions_name(c: Collisions) -> &'static str {
    match c {
        Collisions::All => "all",
        Collisions::None => "none",
    }
}

fn effort_name(e: EffortLimit) -> &'static str {
    match e {
        EffortLimit::Clamp => "clamp",
        EffortLimit::Error => "error",
        EffortLimit::Ignore => "ignore",
    }
}

/// Every default of gzmp, owned once in Rust, as a dict of tables: `generator`
/// (`gzmp.Generator`'s), `simulator` (`gzmp.Simulator`'s), `walk` (the online walk's and its
/// closed loop's, the fall criteria included) and `controller` (`controller_defaults()`).
#[pyfunction(name = "defaults")]
pub fn py_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let out = PyDict::new(py);
    let g = GeneratorConfig::paper(ModelKind::General, f64::NAN);
    let gen = PyDict::new(py);
    gen.set_item("model", g.model.name())?;
    gen.set_item("dt", g.dt)?;
    gen.set_item("com_height", g.com_height)?;
    gen.set_item("gravity", g.gravity)?;
    gen.set_item("q_e", g.q_e[0])?;
    gen.set_item("r", g.r[0])?;
    gen.set_item("lambda_h", g.lambda_h)?;
    gen.set_item("preview_time", DEFAULT_PREVIEW_TIME)?;
    out.set_item("generator", gen)?;
    let s = SimSettings::default();
    let sim = PyDict::new(py);
    sim.set_item("dt", s.dt)?;
    sim.set_item("iterations", s.iterations)?;
    sim.set_item("friction", s.friction)?;
    sim.set_item("restitution", s.restitution)?;
    sim.set_item("contact_frequency", s.contact_frequency)?;
    sim.set_item("contact_damping_ratio", s.contact_damping_ratio)?;
    sim.set_item("gravity", STANDARD_GRAVITY)?;
    sim.set_item("collisions", collisions_name(s.collisions))?;
    sim.set_item("effort_limit", effort_name(s.effort_limit))?;
    out.set_item("simulator", sim)?;
    let w = WalkSettings::default();
    let ws = WalkSimulation::default();
    let walk = PyDict::new(py);
    walk.set_item("predicted", w.predicted)?;
    walk.set_item("feedback", w.feedback.name())?;
    walk.set_item("cutoff", DEFAULT_CUTOFF)?;
    walk.set_item("single_support_only", true)?;
    walk.set_item("prediction_tolerance", w.prediction.tolerance)?;
    walk.set_item("prediction_passes", w.prediction.max_passes)?;
    walk.set_item("prediction_lead_in", w.prediction.lead_in)?;
    walk.set_item("prediction_blend", w.prediction.blend)?;
    walk.set_item("prediction_threads", w.prediction.threads)?;
    walk.set_item("initial_penetration", w.initial_penetration)?;
    walk.set_item("fall_height_ratio", w.fall.height_ratio)?;
    walk.set_item("fall_tilt", w.fall.tilt)?;
    walk.set_item("outside_support_limit", w.fall.support_limit)?;
    walk.set_item("sim_dt", ws.dt)?;
    walk.set_item("sim_iterations", ws.iterations)?;
    walk.set_item("collisions", collisions_name(ws.collisions))?;
    walk.set_item("effort_limit", effort_name(ws.effort_limit))?;
    out.set_item("walk", walk)?;
    out.set_item("stepping", stepping_defaults(py)?)?;
    out.set_item("controller", py_controller_defaults(py)?)?;
    Ok(out)
}

/// Walk settings from a dict with the keys of `defaults()["walk"]` that concern the walker
/// (the simulator's are ignored here); unknown keys are refused.
pub fn walk_settings(py: Python<'_>, obj: Option<&Bound<'_, PyDict>>) -> PyResult<WalkSettings> {
    let mut w = WalkSettings::default();
    let Some(d) = obj else { return Ok(w) };
    let mut feedback = w.feedback.name().to_string();
    let mut cutoff = DEFAULT_CUTOFF;
    let mut single_support_only = true;
    let number = |key: &str, v: &Bound<'_, PyAny>| -> PyResult<f64> {
        v.extract::<f64>()
            .map_err(|_| invalid(py, format!("walk setting {key:?} must be a number")))
    };
    let flag = |key: &str, v: &Bound<'_, PyAny>| -> PyResult<bool> {
        v.extract::<bool>()
            .map_err(|_| invalid(py, format!("walk setting {key:?} must be True or False")))
    };
    for (key, value) in d.iter() {
        let key: String = key
            .extract()
            .map_err(|_| invalid(py, "walk setting keys must be strings".into()))?;
        match key.as_str() {
            "predicted" => w.predicted = flag(&key, &value)?,
            "feedback" => {
                feedback = value
                    .extract()
                    .map_err(|_| invalid(py, "walk setting \"feedback\" must be a string".into()))?
            }
            "cutoff" => cutoff = number(&key, &value)?,
            "single_support_only" => single_support_only = flag(&key, &value)?,
            "prediction_tolerance" => w.prediction.tolerance = number(&key, &value)?,
            "prediction_passes" => {
                w.prediction.max_passes = value.extract().map_err(|_| {
                    invalid(
                        py,
                        "walk setting \"prediction_passes\" must be an integer >= 1".into(),
                    )
                })?
            }
            "prediction_lead_in" => w.prediction.lead_in = number(&key, &value)?,
            "prediction_blend" => w.prediction.blend = number(&key, &value)?,
            "prediction_threads" => {
                w.prediction.threads = value.extract().map_err(|_| {
                    invalid(
                        py,
                        "walk setting \"prediction_threads\" must be an integer >= 0 (0: one \
                         per core)"
                            .into(),
                    )
                })?
            }
            "initial_penetration" => w.initial_penetration = number(&key, &value)?,
            "fall_height_ratio" => w.fall.height_ratio = number(&key, &value)?,
            "fall_tilt" => w.fall.tilt = number(&key, &value)?,
            "fall_links" => w.fall.links = flag(&key, &value)?,
            "stepping" => {
                w.stepping = if value.is_none() {
                    None
                } else {
                    let d = value.cast::<PyDict>().map_err(|_| {
                        invalid(
                            py,
                            "walk setting \"stepping\" must be None or a dict of stepping \
                             settings"
                                .into(),
                        )
                    })?;
                    Some(stepping_settings(py, d)?)
                }
            }
            "outside_support_limit" => {
                w.fall.support_limit = if value.is_none() {
                    None
                } else {
                    Some(number(&key, &value)?)
                }
            }
            other => {
                return Err(invalid(
                    py,
                    format!(
                        "unknown walk setting {other:?}; known: predicted, feedback, cutoff, \
                         single_support_only, prediction_tolerance, prediction_passes, \
                         prediction_lead_in, prediction_blend, prediction_threads, \
                         initial_penetration, \
                         fall_height_ratio, fall_tilt, fall_links, outside_support_limit, stepping"
                    ),
                ))
            }
        }
    }
    w.feedback = guarded(py, || {
        ZmpFeedback::parse(&feedback, cutoff, single_support_only)
    })?;
    guarded(py, || w.validate())?;
    Ok(w)
}

/// The support polygon of sole boxes: `soles` (K, 3) [x, y, yaw] (K ≤ 2), `sole_size`
/// (length, width) [m]; returns the convex hull (V, 2) [m], counter-clockwise.
#[pyfunction(name = "support_polygon")]
pub fn py_support_polygon<'py>(
    py: Python<'py>,
    soles: &Bound<'py, PyAny>,
    sole_size: (f64, f64),
) -> PyResult<Bound<'py, PyAny>> {
    let rows = to_rows::<3>(py, soles, "soles", None)?;
    if rows.len() > MAX_VERTICES / 4 {
        return Err(invalid(
            py,
            format!(
                "soles must have at most {} rows, got {}",
                MAX_VERTICES / 4,
                rows.len()
            ),
        ));
    }
    let (l, w) = sole_size;
    if !(l.is_finite() && l > 0.0 && w.is_finite() && w > 0.0) {
        return Err(invalid(
            py,
            format!("sole_size must be a positive (length, width) [m], got {sole_size:?}"),
        ));
    }
    let soles: Vec<([f64; 2], f64)> = rows.iter().map(|r| ([r[0], r[1]], r[2])).collect();
    let polygon = Polygon::of_soles(&soles, [l, w]);
    let flat: Vec<f64> = polygon.vertices().iter().flatten().copied().collect();
    array(py, &flat, &[polygon.vertices().len(), 2])
}

/// A Python replan callback in the Rust loop: `callback(state)` returns None, a replan (dict)
/// or a list of alternatives ([`plan_tail`]); the one the walker takes is told to
/// `callback.accepted(index)` when the callback has that method. A Python error (raised in the
/// callback or in what it returned) stops the walk and is raised as it is.
struct PyReplanner<'a> {
    callback: Option<Py<PyAny>>,
    error: &'a mut Option<PyErr>,
    plans: Vec<Option<Py<PyAny>>>,
    plan: &'a mut Option<Py<PyAny>>,
}

impl Replanner for PyReplanner<'_> {
    fn replan(&mut self, state: &WalkState<'_>) -> crate::Result<Vec<PlanTail>> {
        let Some(cb) = &self.callback else {
            return Ok(Vec::new());
        };
        let plans = &mut self.plans;
        plans.clear();
        Python::attach(|py| {
            let result = state_dict(py, state)
                .and_then(|d| cb.call1(py, (d,)))
                .and_then(|r| {
                    let r = r.into_bound(py);
                    if r.is_none() {
                        return Ok(Vec::new());
                    }
                    let items: Vec<Bound<'_, PyAny>> = if r.is_instance_of::<PyList>() {
                        r.try_iter()?.collect::<PyResult<_>>()?
                    } else {
                        vec![r]
                    };
                    let mut tails = Vec::with_capacity(items.len());
                    for item in &items {
                        tails.push(plan_tail(py, item, TailAt::of(state))?);
                        let plan = item
                            .cast::<PyDict>()
                            .ok()
                            .and_then(|d| d.get_item("plan").ok().flatten())
                            .filter(|p| !p.is_none());
                        plans.push(plan.map(Bound::unbind));
                    }
                    Ok(tails)
                });
            result.map_err(|e| {
                *self.error = Some(e);
                crate::Error::Internal("the replan callback failed".into())
            })
        })
    }

    fn accepted(&mut self, index: usize) {
        let Some(cb) = &self.callback else { return };
        let taken = self.plans.get_mut(index).and_then(Option::take);
        Python::attach(|py| {
            if let Some(p) = taken {
                *self.plan = Some(p);
            }
            let cb = cb.bind(py);
            if cb.hasattr("accepted").unwrap_or(false) {
                if let Err(e) = cb.call_method1("accepted", (index,)) {
                    self.error.get_or_insert(e);
                }
            }
        });
    }
}

/// Name, shape, unit and meaning of every channel of a walk's log (`gzmp.Walk`), in order.
#[pyfunction(name = "walk_channels")]
pub fn py_walk_channels(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let out = PyList::empty(py);
    for c in CHANNELS {
        let d = PyDict::new(py);
        d.set_item("name", c.name)?;
        let shape: Vec<String> = c.shape.iter().map(|d| d.label()).collect();
        d.set_item("shape", shape)?;
        d.set_item("unit", c.unit)?;
        d.set_item("doc", c.doc)?;
        d.set_item("dtype", if c.boolean { "bool" } else { "float64" })?;
        out.append(d)?;
    }
    Ok(out)
}

/// A walk's log as a dict: `channels` {name: (N, *shape) array} and the summary.
fn log_dict<'py>(
    py: Python<'py>,
    log: &WalkLog,
    nq: usize,
    nv: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let n = log.len;
    let channels = PyDict::new(py);
    for (info, data) in CHANNELS.iter().zip(log.channels.data()) {
        let mut shape = vec![n];
        shape.extend(info.shape.iter().map(|d| d.size(nq, nv)));
        if info.boolean {
            let flags: Vec<bool> = data.iter().map(|&x| x != 0.0).collect();
            channels.set_item(
                info.name,
                numpy::PyArray1::from_slice(py, &flags).reshape(shape)?,
            )?;
        } else {
            channels.set_item(info.name, array(py, data, &shape)?)?;
        }
    }
    let d = PyDict::new(py);
    d.set_item("channels", channels)?;
    d.set_item("dt", log.dt)?;
    let clamped: Vec<f64> = log.effort_clamped.iter().map(|&c| c as f64).collect();
    d.set_item("effort_clamped", array(py, &clamped, &[clamped.len()])?)?;
    d.set_item(
        "limit_excess",
        array(py, &log.limit_excess, &[log.limit_excess.len()])?,
    )?;
    d.set_item("max_base_residual", log.max_base_residual)?;
    d.set_item("fell_at", log.fell_at)?;
    d.set_item("stop_reason", log.stop_reason.clone())?;
    let t = &log.timing;
    let timing = PyDict::new(py);
    for (name, value) in [
        ("total_s", t.total),
        ("setup_s", t.setup),
        ("prediction_s", t.prediction),
        ("reach_s", t.reach),
        ("generator_s", t.generator),
        ("controller_s", t.controller),
        ("simulator_s", t.simulator),
        ("replan_s", t.replan),
    ] {
        timing.set_item(name, value)?;
    }
    d.set_item("timing", timing)?;
    let replans = PyList::empty(py);
    for r in &log.replans {
        let e = PyDict::new(py);
        e.set_item("time", r.time)?;
        e.set_item("sample", r.sample)?;
        e.set_item("start", r.start)?;
        e.set_item("rebased", r.rebased)?;
        e.set_item("reason", &r.reason)?;
        replans.append(e)?;
    }
    d.set_item("replans", replans)?;
    Ok(d)
}

/// Runs `walker` in `simulator` from the plan's standing start to its end or a fall; see
/// `gzmp._gzmp.pyi`. `replan(state)` is called at every generator sample and returns None or a
/// replan (see [`plan_tail`]); a Python error in it stops the walk and is raised as it is.
#[pyfunction(name = "run_walk")]
#[pyo3(signature = (walker, simulator, *, progress = None, replan = None))]
pub fn py_run_walk<'py>(
    py: Python<'py>,
    walker: &PyWalker,
    simulator: &PySimulator,
    progress: Option<Py<PyAny>>,
    replan: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut guard = walker.lock(py)?;
    let mut sim = simulator.lock(py);
    let (nq, nv) = {
        let m = &guard.robot().model;
        (m.nq, m.nv)
    };
    let mut callback_error: Option<PyErr> = None;
    let mut replan_error: Option<PyErr> = None;
    let mut replanned_plan: Option<Py<PyAny>> = None;
    let outcome = {
        let w = &mut *guard;
        let sim = &mut *sim;
        let callback_error = &mut callback_error;
        let replan_slot = &mut replan_error;
        let plan_slot = &mut replanned_plan;
        guarded_detached(py, move || {
            let mut report = |done: usize, total: usize| -> bool {
                let Some(cb) = &progress else { return true };
                Python::attach(|py| match cb.call1(py, (done, total)) {
                    Ok(r) => r.extract::<bool>(py).unwrap_or(true) || r.is_none(py),
                    Err(e) => {
                        *callback_error = Some(e);
                        false
                    }
                })
            };
            let mut replanner = PyReplanner {
                callback: replan,
                error: replan_slot,
                plans: Vec::new(),
                plan: plan_slot,
            };
            let replanner_ref: Option<&mut dyn Replanner> = if replanner.callback.is_some() {
                Some(&mut replanner)
            } else {
                None
            };
            crate::walk::run(w, sim, &mut report, replanner_ref)
        })
    };
    if let Some(e) = replan_error {
        return Err(e);
    }
    let log = outcome?;
    drop(sim);
    drop(guard);
    if let Some(p) = replanned_plan {
        walker.set_plan(py, p);
    }
    if let Some(e) = callback_error {
        return Err(e);
    }
    log_dict(py, &log, nq, nv)
}
