//! `gzmp.Walker`: the online walk, one control period per `tick`, in any loop.

use std::sync::{Mutex, MutexGuard};

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use super::arrays::{to_rows, to_vector};
use super::controller::{PyControlOutput, PyTargets};
use super::errors::{guarded, guarded_detached, in_use, raise_internal};
use super::generator::{array, PyGenerator};
use super::plan::PyPlan;
use super::robot::PyRobot;
use super::trajectory::PyPatternSample;
use super::walk::{controller_settings, foot_plan, plan_tail, walk_settings, TailAt};
use crate::pattern::Generator;
use crate::walk::{ReplanEvent, WalkPlan, Walker};

/// The online walk of a robot along a plan; see `gzmp._gzmp.pyi`.
#[pyclass(module = "gzmp._gzmp", name = "Walker", frozen)]
pub struct PyWalker {
    inner: Mutex<Walker>,
    robot: Py<PyRobot>,
    config: Py<PyAny>,
    plan: Mutex<Py<PyAny>>,
}

fn event_dict<'py>(py: Python<'py>, r: &ReplanEvent) -> PyResult<Bound<'py, PyDict>> {
    let e = PyDict::new(py);
    e.set_item("time", r.time)?;
    e.set_item("sample", r.sample)?;
    e.set_item("start", r.start)?;
    e.set_item("rebased", r.rebased)?;
    e.set_item("reason", &r.reason)?;
    Ok(e)
}

impl PyWalker {
    /// The walker, or `ConcurrentUseError` while another thread is inside one of its methods.
    pub(crate) fn lock(&self, py: Python<'_>) -> PyResult<MutexGuard<'_, Walker>> {
        self.inner.try_lock().map_err(|e| match e {
            std::sync::TryLockError::Poisoned(_) => raise_internal(
                py,
                "the walker was poisoned by a panic in another thread".into(),
            ),
            std::sync::TryLockError::WouldBlock => in_use(py, "Walker"),
        })
    }

    /// Records the plan object now walked (after a replan from Python).
    pub(crate) fn set_plan(&self, py: Python<'_>, plan: Py<PyAny>) {
        let mut slot = self.plan.lock().unwrap_or_else(|e| e.into_inner());
        *slot = plan.clone_ref(py);
    }

    #[allow(clippy::too_many_arguments)]
    fn build(
        py: Python<'_>,
        robot: &Bound<'_, PyRobot>,
        generator: &PyGenerator,
        zmp_ref: &Bound<'_, PyAny>,
        left: &Bound<'_, PyAny>,
        right: &Bound<'_, PyAny>,
        com_height: f64,
        dt: f64,
        controller: Option<&Bound<'_, PyDict>>,
        settings: Option<&Bound<'_, PyDict>>,
        config: Py<PyAny>,
        plan: Py<PyAny>,
    ) -> PyResult<Self> {
        let zmp_ref = to_rows::<2>(py, zmp_ref, "zmp_ref", None)?;
        let plan_arrays = WalkPlan {
            feet: [foot_plan(py, left, "left")?, foot_plan(py, right, "right")?],
            com_height,
            zmp_ref,
            ..Default::default()
        };
        let controller = controller_settings(py, controller, dt)?;
        let settings = walk_settings(py, settings)?;
        let shared = robot.borrow().shared();
        let gains = generator.shared_gains();
        let footsteps = plan
            .bind(py)
            .cast::<PyPlan>()
            .ok()
            .map(|p| p.get().shared());
        let walker = guarded_detached(py, move || {
            let walker = Walker::new(
                shared,
                Generator::from_gains(gains),
                controller,
                plan_arrays,
                settings,
                dt,
            )?;
            match footsteps {
                Some(f) => walker.with_footsteps(f),
                None => Ok(walker),
            }
        })?;
        Ok(Self {
            inner: Mutex::new(walker),
            robot: robot.clone().unbind(),
            config,
            plan: Mutex::new(plan),
        })
    }
}

#[pymethods]
impl PyWalker {
    /// The walk of a configuration (a `gzmp.config.Config`): its robot, its plan (the footsteps
    /// to `[plan] target` when set), its generator, controller and `[walk]` settings.
    #[new]
    fn new(py: Python<'_>, config: &Bound<'_, PyAny>) -> PyResult<Self> {
        let parts = py
            .import("gzmp.walking")?
            .call_method1("walker_parts", (config,))?;
        let parts = parts.cast::<PyDict>()?;
        let get = |k: &str| -> PyResult<Bound<'_, PyAny>> {
            parts
                .get_item(k)?
                .ok_or_else(|| raise_internal(py, format!("walker_parts gave no {k:?}")))
        };
        let robot = get("robot")?;
        let robot = robot.cast::<PyRobot>()?;
        let generator = get("generator")?;
        let generator = generator.cast::<PyGenerator>()?.borrow();
        let controller = get("controller")?;
        let settings = get("settings")?;
        Self::build(
            py,
            robot,
            &generator,
            &get("zmp_ref")?,
            &get("left")?,
            &get("right")?,
            get("com_height")?.extract()?,
            get("dt")?.extract()?,
            Some(controller.cast::<PyDict>()?),
            Some(settings.cast::<PyDict>()?),
            config.clone().unbind(),
            get("plan")?.unbind(),
        )
    }

    /// A walk from sampled arrays (no configuration): the ZMP reference (N_g, 2) [m] at the
    /// generator's period, both soles' trajectories (`gzmp.footsteps.FootTrajectory`, N_g ·
    /// ratio samples at the control period `dt` [s]), the COM height [m].
    #[staticmethod]
    #[pyo3(signature = (robot, generator, zmp_ref, left, right, com_height, *, dt = 1e-3,
                        controller = None, settings = None, plan = None))]
    #[allow(clippy::too_many_arguments)]
    fn from_arrays(
        py: Python<'_>,
        robot: &Bound<'_, PyRobot>,
        generator: &PyGenerator,
        zmp_ref: &Bound<'_, PyAny>,
        left: &Bound<'_, PyAny>,
        right: &Bound<'_, PyAny>,
        com_height: f64,
        dt: f64,
        controller: Option<&Bound<'_, PyDict>>,
        settings: Option<&Bound<'_, PyDict>>,
        plan: Option<Py<PyAny>>,
    ) -> PyResult<Self> {
        Self::build(
            py,
            robot,
            generator,
            zmp_ref,
            left,
            right,
            com_height,
            dt,
            controller,
            settings,
            py.None(),
            plan.unwrap_or_else(|| py.None()),
        )
    }

    /// The standing configuration (nq,) at the plan's start: soles on the ground, COM over the
    /// first ZMP reference, base upright.
    fn initial_configuration<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let q = {
            let w = self.lock(py)?;
            guarded(py, || w.initial_configuration())?
        };
        array(py, &q, &[q.len()])
    }

    /// Starts (or restarts) the walk at the measured state: every state reset (the
    /// generator's queue and state, the controller's integrals and posture, time 0).
    #[pyo3(signature = (q, v = None))]
    fn start(
        &self,
        py: Python<'_>,
        q: &Bound<'_, PyAny>,
        v: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let mut w = self.lock(py)?;
        let (nq, nv) = (w.robot().model.nq, w.robot().model.nv);
        let q = to_vector(py, q, "q", nq)?;
        let v = match v.filter(|o| !o.is_none()) {
            Some(v) => to_vector(py, v, "v", nv)?,
            None => vec![0.0; nv],
        };
        guarded(py, || w.start(&q, &v))
    }

    /// One control period: the joint torques (n_joints,) [N·m] for the measured state; see
    /// `gzmp._gzmp.pyi`.
    #[pyo3(signature = (q, v, *, measured_zmp = None, contact = None))]
    fn tick<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        measured_zmp: Option<&Bound<'py, PyAny>>,
        contact: Option<(bool, bool)>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let mut w = self.lock(py)?;
        let (nq, nv) = (w.robot().model.nq, w.robot().model.nv);
        let q = to_vector(py, q, "q", nq)?;
        let v = to_vector(py, v, "v", nv)?;
        let zmp = match measured_zmp.filter(|o| !o.is_none()) {
            Some(z) => {
                let z = to_vector(py, z, "measured_zmp", 2)?;
                Some([z[0], z[1]])
            }
            None => None,
        };
        let contact = contact.map(|(l, r)| [l, r]);
        let walker = &mut *w;
        let tau = guarded_detached(py, move || {
            walker.tick(&q, &v, zmp, contact).map(|o| o.tau.clone())
        })?;
        array(py, &tau, &[tau.len()])
    }

    /// Replaces the plan from the next generator sample on; see `gzmp._gzmp.pyi`.
    #[pyo3(signature = (plan, *, reason = None, rebase = None))]
    fn replan<'py>(
        &self,
        py: Python<'py>,
        plan: &Bound<'py, PyAny>,
        reason: Option<String>,
        rebase: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mut w = self.lock(py)?;
        let request = if plan.is_instance_of::<PyDict>() {
            plan.clone()
        } else {
            let d = PyDict::new(py);
            d.set_item("plan", plan)?;
            d.into_any()
        };
        if let Ok(d) = request.cast::<PyDict>() {
            if let Some(r) = &reason {
                d.set_item("reason", r)?;
            }
            if let Some(x) = rebase.filter(|o| !o.is_none()) {
                d.set_item("rebase", x)?;
            }
        }
        let tail = plan_tail(py, &request, TailAt::of_walker(&w))?;
        let time = w.time();
        let walker = &mut *w;
        let event = guarded_detached(py, move || walker.replan(tail, time))?;
        drop(w);
        if !plan.is_instance_of::<PyDict>() {
            self.set_plan(py, plan.clone().unbind());
        }
        event_dict(py, &event)
    }

    /// True once every control step of the plan has been ticked; `tick` then holds the final
    /// stance (the torques tracking the plan's last targets).
    #[getter]
    fn done(&self, py: Python<'_>) -> PyResult<bool> {
        Ok(self.lock(py)?.done())
    }

    /// Time since `start` [s]: ticks × dt.
    #[getter]
    fn time(&self, py: Python<'_>) -> PyResult<f64> {
        Ok(self.lock(py)?.time())
    }

    /// The control period [s] (one tick).
    #[getter]
    fn dt(&self, py: Python<'_>) -> PyResult<f64> {
        Ok(self.lock(py)?.dt())
    }

    /// The generator's period [s].
    #[getter]
    fn generator_dt(&self, py: Python<'_>) -> PyResult<f64> {
        Ok(self.lock(py)?.generator().gains().config.dt)
    }

    /// Control steps of the plan in force.
    #[getter]
    fn n_steps(&self, py: Python<'_>) -> PyResult<usize> {
        Ok(self.lock(py)?.len())
    }

    /// The control step the next tick takes.
    #[getter]
    fn step_index(&self, py: Python<'_>) -> PyResult<usize> {
        Ok(self.lock(py)?.step_index())
    }

    /// The generator sample in force (before the first tick: the one it will consume).
    #[getter]
    fn pattern(&self, py: Python<'_>) -> PyResult<PyPatternSample> {
        let w = self.lock(py)?;
        let dt = w.generator().gains().config.dt;
        let sample = guarded(py, || w.pattern())?;
        Ok(PyPatternSample::new(sample, dt))
    }

    /// The targets of the last tick (None before the first).
    #[getter]
    fn targets(&self, py: Python<'_>) -> PyResult<Option<PyTargets>> {
        Ok(self.lock(py)?.targets().map(|t| PyTargets::wrap(*t)))
    }

    /// The controller's output of the last tick.
    #[getter]
    fn output(&self, py: Python<'_>) -> PyResult<PyControlOutput> {
        Ok(PyControlOutput::wrap(self.lock(py)?.output().clone()))
    }

    /// The robot walked.
    #[getter]
    fn robot(&self, py: Python<'_>) -> Py<PyRobot> {
        self.robot.clone_ref(py)
    }

    /// The configuration (None for `from_arrays`).
    #[getter]
    fn config(&self, py: Python<'_>) -> Py<PyAny> {
        self.config.clone_ref(py)
    }

    /// The plan walked (a plan object of `gzmp`, the last one replanned; None for
    /// `from_arrays` without one).
    #[getter]
    fn plan(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let slot = self.plan.lock().unwrap_or_else(|e| e.into_inner());
        // a step adaptation replans in Rust: the Plan in force is the walker's
        let adapted = self.lock(py)?.footsteps().cloned();
        if let (Some(plan), Ok(held)) = (adapted, slot.bind(py).cast::<PyPlan>()) {
            if !std::sync::Arc::ptr_eq(&plan, &held.get().shared()) {
                return Ok(Py::new(py, PyPlan::from_shared(plan))?.into_any());
            }
        }
        Ok(slot.clone_ref(py))
    }

    /// The ZMP reference in force, (N_g, 2) [m].
    #[getter]
    fn zmp_reference<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let w = self.lock(py)?;
        let rows = &w.plan().zmp_ref;
        array(py, rows.as_flattened(), &[rows.len(), 2])
    }

    /// The known (predicted) momentum in force: {zmp_offset, ham, ham_rate}, (N_g, 2) each,
    /// or None without.
    #[getter]
    fn known_momentum<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let w = self.lock(py)?;
        let p = w.plan();
        let (Some(d), Some(h), Some(hr)) = (&p.zmp_offset, &p.ham_known, &p.ham_known_rate) else {
            return Ok(None);
        };
        let out = PyDict::new(py);
        for (name, rows) in [("zmp_offset", d), ("ham", h), ("ham_rate", hr)] {
            out.set_item(name, array(py, rows.as_flattened(), &[rows.len(), 2])?)?;
        }
        Ok(Some(out))
    }

    /// How the plan's prediction settled: {passes, changes (m)}.
    #[getter]
    fn prediction<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let w = self.lock(py)?;
        let p = w.prediction();
        let d = PyDict::new(py);
        d.set_item("passes", p.passes)?;
        d.set_item("changes", p.changes.clone())?;
        Ok(d)
    }

    /// The replans taken: [{time, sample, start, rebased, reason}].
    #[getter]
    fn replans<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let w = self.lock(py)?;
        let out = PyList::empty(py);
        for r in w.replans() {
            out.append(event_dict(py, r)?)?;
        }
        Ok(out)
    }

    /// Where the walker's wall time went [s]: {setup_s, prediction_s, reach_s, generator_s,
    /// controller_s, replan_s}.
    #[getter]
    fn timing<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let w = self.lock(py)?;
        let t = w.timing();
        let d = PyDict::new(py);
        for (name, value) in [
            ("setup_s", t.setup),
            ("prediction_s", t.prediction),
            ("reach_s", t.reach),
            ("generator_s", t.generator),
            ("controller_s", t.controller),
            ("replan_s", t.replan),
        ] {
            d.set_item(name, value)?;
        }
        Ok(d)
    }

    /// An independent copy (its own state; the same robot, configuration and plan).
    fn copy(&self, py: Python<'_>) -> PyResult<Self> {
        let w = self.lock(py)?.clone();
        Ok(Self {
            inner: Mutex::new(w),
            robot: self.robot.clone_ref(py),
            config: self.config.clone_ref(py),
            plan: Mutex::new(self.plan(py)?),
        })
    }

    fn __copy__(&self, py: Python<'_>) -> PyResult<Self> {
        self.copy(py)
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let w = self.lock(py)?;
        Ok(format!(
            "Walker(robot={:?}, steps={}, at step {}, done={})",
            w.robot().name,
            w.len(),
            w.step_index(),
            if w.done() { "True" } else { "False" }
        ))
    }
}
