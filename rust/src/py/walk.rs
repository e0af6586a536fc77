//! `gzmp.walk`: the closed loop generator → pattern controller → simulator, and the
//! controller's settings as a dict.

use numpy::PyArrayMethods;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::arrays::{shape_str, to_array, to_rows, to_table};
use super::errors::{guarded, guarded_detached, invalid};
use super::generator::{array, PyGenerator};
use super::robot::PyRobot;
use super::simulator::PySimulator;
use crate::control::{Controller, ControllerSettings, TaskGains};
use crate::pattern::Generator;
use crate::walk::support::MAX_VERTICES;
use crate::walk::{walk, FootPlan, Polygon, WalkOptions, WalkPlan, ZmpFeedback};

/// A foot plan from an object with the attributes of `gzmp.footsteps.FootTrajectory`.
fn foot_plan(py: Python<'_>, obj: &Bound<'_, PyAny>, side: &str) -> PyResult<FootPlan> {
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

/// The controller's default settings as a dict (the keys `walk(controller=...)` accepts).
#[pyfunction(name = "controller_defaults")]
pub fn py_controller_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let s = ControllerSettings::default();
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

/// Walks the plan in closed loop; see `gzmp._gzmp.pyi` for the arguments and the log.
#[pyfunction(name = "walk")]
#[pyo3(signature = (robot, generator, simulator, zmp_ref, left, right, com_height, *,
                    zmp_offset = None, ham_known = None, ham_known_rate = None,
                    feedback = "off", cutoff = 20.0, single_support_only = true,
                    controller = None, fall_height_ratio = 0.7, fall_tilt = 0.7,
                    initial_penetration = 1e-4, support_limit = None, progress = None))]
#[allow(clippy::too_many_arguments)]
pub fn py_walk<'py>(
    py: Python<'py>,
    robot: &PyRobot,
    generator: &PyGenerator,
    simulator: &PySimulator,
    zmp_ref: &Bound<'py, PyAny>,
    left: &Bound<'py, PyAny>,
    right: &Bound<'py, PyAny>,
    com_height: f64,
    zmp_offset: Option<&Bound<'py, PyAny>>,
    ham_known: Option<&Bound<'py, PyAny>>,
    ham_known_rate: Option<&Bound<'py, PyAny>>,
    feedback: &str,
    cutoff: f64,
    single_support_only: bool,
    controller: Option<&Bound<'py, PyDict>>,
    fall_height_ratio: f64,
    fall_tilt: f64,
    initial_penetration: f64,
    support_limit: Option<f64>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let zmp_ref = to_rows::<2>(py, zmp_ref, "zmp_ref", None)?;
    let n_g = zmp_ref.len();
    let optional =
        |obj: Option<&Bound<'py, PyAny>>, name: &str| -> PyResult<Option<Vec<[f64; 2]>>> {
            match obj.filter(|o| !o.is_none()) {
                Some(o) => Ok(Some(to_rows::<2>(py, o, name, Some(n_g))?)),
                None => Ok(None),
            }
        };
    let plan = WalkPlan {
        zmp_offset: optional(zmp_offset, "zmp_offset")?,
        ham_known: optional(ham_known, "ham_known")?,
        ham_known_rate: optional(ham_known_rate, "ham_known_rate")?,
        feet: [foot_plan(py, left, "left")?, foot_plan(py, right, "right")?],
        com_height,
        zmp_ref,
    };
    let options = WalkOptions {
        feedback: guarded(py, || {
            ZmpFeedback::parse(feedback, cutoff, single_support_only)
        })?,
        fall_height_ratio,
        fall_tilt,
        initial_penetration,
        support_limit,
    };
    guarded(py, || options.validate())?;
    let mut sim = simulator.lock(py);
    let settings = controller_settings(py, controller, sim.settings().dt)?;
    let gains = generator.shared_gains();
    let robot = robot.shared();
    let mut callback_error: Option<PyErr> = None;
    let log = {
        let sim = &mut *sim;
        let callback_error = &mut callback_error;
        let robot = robot.clone();
        guarded_detached(py, move || {
            let mut controller = Controller::new(&robot, settings)?;
            let mut gen = Generator::from_gains(gains);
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
            walk(
                &robot,
                &mut gen,
                &mut controller,
                sim,
                &plan,
                &options,
                &mut report,
            )
        })?
    };
    drop(sim);
    if let Some(e) = callback_error {
        return Err(e);
    }
    let (nq, nv, n) = (robot.model.nq, robot.model.nv, log.len);
    let d = PyDict::new(py);
    d.set_item("dt", log.dt)?;
    d.set_item("t", array(py, &log.t, &[n])?)?;
    d.set_item("q", array(py, &log.q, &[n, nq])?)?;
    d.set_item("v", array(py, &log.v, &[n, nv])?)?;
    d.set_item("tau", array(py, &log.tau, &[n, nv - 6])?)?;
    for (name, data, width) in [
        ("zmp", &log.zmp, 2),
        ("zmp_ref", &log.zmp_ref, 2),
        ("zmp_pattern", &log.zmp_pattern, 2),
        ("zmp_planned", &log.zmp_planned, 2),
        ("com", &log.com, 3),
        ("com_ref", &log.com_ref, 3),
        ("ham", &log.ham, 2),
        ("ham_ref", &log.ham_ref, 2),
        ("external_force", &log.external_force, 3),
    ] {
        d.set_item(name, array(py, data, &[n, width])?)?;
    }
    d.set_item("foot_wrench", array(py, &log.foot_wrench, &[n, 2, 6])?)?;
    d.set_item("foot_cop", array(py, &log.foot_cop, &[n, 2, 3])?)?;
    d.set_item(
        "contact",
        numpy::PyArray1::from_slice(py, &log.contact).reshape([n, 2])?,
    )?;
    d.set_item(
        "support_polygon",
        array(py, &log.support_polygon, &[n, MAX_VERTICES, 2])?,
    )?;
    d.set_item(
        "support_polygon_distance",
        array(py, &log.support_distance, &[n])?,
    )?;
    d.set_item("tilt", array(py, &log.tilt, &[n])?)?;
    let clamped: Vec<f64> = log.effort_clamped.iter().map(|&c| c as f64).collect();
    d.set_item("effort_clamped", array(py, &clamped, &[clamped.len()])?)?;
    d.set_item(
        "limit_excess",
        array(py, &log.limit_excess, &[log.limit_excess.len()])?,
    )?;
    d.set_item("max_base_residual", log.max_base_residual)?;
    d.set_item("fell_at", log.fell_at)?;
    d.set_item("stop_reason", log.stop_reason)?;
    d.set_item("wall_seconds", log.wall_seconds)?;
    Ok(d)
}
