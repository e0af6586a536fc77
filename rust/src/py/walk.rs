//! `gzmp.walk`: the closed loop generator → pattern controller → simulator, and the
//! controller's settings as a dict.

use numpy::PyArrayMethods;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::arrays::{shape_str, to_array, to_rows, to_table};
use super::errors::{guarded_detached, invalid};
use super::generator::{array, PyGenerator};
use super::model::PyModel;
use super::simulator::PySimulator;
use crate::control::{
    walk, Controller, ControllerSettings, FootPlan, TaskGains, WalkOptions, WalkPlan, ZmpFeedback,
};
use crate::pattern::Generator;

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
        let number = |v: &Bound<'_, PyAny>| -> PyResult<f64> {
            v.extract::<f64>()
                .map_err(|_| invalid(py, format!("controller[{key:?}] must be a number")))
        };
        match key.as_str() {
            "left_foot" => s.left_foot = value.extract()?,
            "right_foot" => s.right_foot = value.extract()?,
            "com" => s.com = gains_from(py, &key, &value)?,
            "ham" => s.ham = gains_from(py, &key, &value)?,
            "swing" => s.swing = gains_from(py, &key, &value)?,
            "pelvis" => s.pelvis = gains_from(py, &key, &value)?,
            "posture" => s.posture = gains_from(py, &key, &value)?,
            "com_weight" => s.com_weight = number(&value)?,
            "ham_weight" => s.ham_weight = number(&value)?,
            "swing_weight" => s.swing_weight = number(&value)?,
            "pelvis_weight" => s.pelvis_weight = number(&value)?,
            "posture_weight" => s.posture_weight = number(&value)?,
            "contact_damping" => s.contact_damping = number(&value)?,
            "regularization" => s.regularization = number(&value)?,
            other => {
                return Err(invalid(
                    py,
                    format!(
                        "unknown controller setting {other:?}; known: left_foot, right_foot, com, \
                         ham, swing, pelvis, posture (each (kp, kv, ki)), com_weight, ham_weight, \
                         swing_weight, pelvis_weight, posture_weight, contact_damping, \
                         regularization"
                    ),
                ))
            }
        }
    }
    Ok(s)
}

/// The controller's default settings as a dict (the keys `walk(controller=...)` accepts).
#[pyfunction(name = "controller_defaults")]
pub fn py_controller_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let s = ControllerSettings::default();
    let d = PyDict::new(py);
    d.set_item("left_foot", &s.left_foot)?;
    d.set_item("right_foot", &s.right_foot)?;
    for (name, g) in [
        ("com", s.com),
        ("ham", s.ham),
        ("swing", s.swing),
        ("pelvis", s.pelvis),
        ("posture", s.posture),
    ] {
        d.set_item(name, (g.kp, g.kv, g.ki))?;
    }
    d.set_item("com_weight", s.com_weight)?;
    d.set_item("ham_weight", s.ham_weight)?;
    d.set_item("swing_weight", s.swing_weight)?;
    d.set_item("pelvis_weight", s.pelvis_weight)?;
    d.set_item("posture_weight", s.posture_weight)?;
    d.set_item("contact_damping", s.contact_damping)?;
    d.set_item("regularization", s.regularization)?;
    Ok(d)
}

/// Walks the plan in closed loop; see `gzmp._gzmp.pyi` for the arguments and the log.
#[pyfunction(name = "walk")]
#[pyo3(signature = (model, generator, simulator, zmp_ref, left, right, com_height, *,
                    zmp_offset = None, ham_known = None, ham_known_rate = None,
                    feedback = "off", cutoff = 20.0, single_support_only = true,
                    controller = None, fall_height_ratio = 0.7, fall_tilt = 0.7,
                    initial_penetration = 1e-4, support_limit = None, sole_size = (0.14, 0.08),
                    progress = None))]
#[allow(clippy::too_many_arguments)]
pub fn py_walk<'py>(
    py: Python<'py>,
    model: &PyModel,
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
    sole_size: (f64, f64),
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
    let feedback = match feedback {
        "off" => ZmpFeedback::Off,
        "raw" => ZmpFeedback::Raw,
        "filtered" => ZmpFeedback::Filtered {
            cutoff,
            single_support_only,
        },
        other => {
            return Err(invalid(
                py,
                format!("feedback must be 'off', 'raw' or 'filtered', got {other:?}"),
            ))
        }
    };
    for (name, x) in [
        ("fall_height_ratio", fall_height_ratio),
        ("fall_tilt", fall_tilt),
        ("initial_penetration", initial_penetration),
    ] {
        if !x.is_finite() || x < 0.0 {
            return Err(invalid(
                py,
                format!("{name} must be finite and ≥ 0, got {x}"),
            ));
        }
    }
    if let Some(limit) = support_limit {
        if !(limit.is_finite() && limit > 0.0) {
            return Err(invalid(
                py,
                format!("support_limit must be a positive time [s] or None, got {limit}"),
            ));
        }
    }
    if !(sole_size.0.is_finite()
        && sole_size.0 > 0.0
        && sole_size.1.is_finite()
        && sole_size.1 > 0.0)
    {
        return Err(invalid(
            py,
            format!("sole_size must be a positive (length, width) [m], got {sole_size:?}"),
        ));
    }
    let options = WalkOptions {
        feedback,
        fall_height_ratio,
        fall_tilt,
        initial_penetration,
        support_limit,
        sole_size: [sole_size.0, sole_size.1],
    };
    let mut sim = simulator.lock(py);
    let settings = controller_settings(py, controller, sim.settings().dt)?;
    let gains = generator.shared_gains();
    let m = model.inner().clone();
    let mut callback_error: Option<PyErr> = None;
    let log = {
        let sim = &mut *sim;
        let callback_error = &mut callback_error;
        guarded_detached(py, move || {
            let mut controller = Controller::new(&m, settings)?;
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
            walk(&mut gen, &mut controller, sim, &plan, &options, &mut report)
        })?
    };
    drop(sim);
    if let Some(e) = callback_error {
        return Err(e);
    }
    let (nq, nv, n) = (model.inner().nq, model.inner().nv, log.len);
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
    d.set_item("max_base_residual", log.max_base_residual)?;
    d.set_item("fell_at", log.fell_at)?;
    d.set_item("stop_reason", log.stop_reason)?;
    d.set_item("wall_seconds", log.wall_seconds)?;
    Ok(d)
}
