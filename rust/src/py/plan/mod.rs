//! `gzmp.Plan` (the one plan type: footholds, timing, and the curves of `crate::plan`) and
//! `gzmp._gzmp.min_jerk`. Conversions only: the dataclasses it returns live in
//! `gzmp.footsteps`.

use std::sync::Arc;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

mod args;

use args::{floats, params_from, pose, poses, real, side_of, sides, start_index, PARAMS};

use super::arrays::{shape_str, to_array};
use super::errors::{guarded, guarded_detached, invalid};
use super::generator::array;
use crate::plan::{min_jerk, FootPlan, Footstep, Plan, PlanParams, Side, Support};
use crate::walk::support::MAX_VERTICES;

fn footsteps_module(py: Python<'_>) -> PyResult<Bound<'_, PyModule>> {
    py.import("gzmp.footsteps")
}

/// A walk as footholds and times — the one plan type of gzmp — and everything computed from
/// them, once, in Rust: the ZMP reference (Kajita's piecewise-linear one, stops included),
/// both soles' trajectories (minimum-jerk x, y, yaw and a 64 τ³(1 − τ)³ height bump; swings
/// retargeted in the air re-timed and corrected, continuous up to the acceleration), the
/// support polygons and replans.
///
/// Footsteps k = 0..K-1: the two initial feet (k = 0 lifts first; touchdown 0, lift-off NaN),
/// then one per step, sides alternating (+1 left, -1 right). Build it with
/// `gzmp.FootstepPlan(...).plan()`, `gzmp.planning.plan_to_target`, `Plan.from_footholds` or
/// `Plan(position, yaw, side, time, liftoff, *, single_support, double_support, start_duration,
/// end_duration, swing_height, foot_length, foot_width, step_width, stride, retargets=())`.
/// Immutable (`replanned` and `replace` return new plans); picklable; `to_dict`/`from_dict`.
#[pyclass(module = "gzmp._gzmp", name = "Plan", frozen, eq)]
#[derive(PartialEq)]
pub struct PyPlan {
    plan: Arc<Plan>,
}

impl PyPlan {
    /// The plan (for the walk's glue).
    pub fn shared(&self) -> Arc<Plan> {
        self.plan.clone()
    }

    /// Wraps a shared plan.
    pub fn from_shared(plan: Arc<Plan>) -> Self {
        Self { plan }
    }

    /// Wraps a plan.
    pub fn wrap(plan: Plan) -> Self {
        Self {
            plan: Arc::new(plan),
        }
    }

    fn params(&self) -> &PlanParams {
        self.plan.params()
    }

    /// A `gzmp.footsteps.FootTrajectory` owning the samples of `foot` (moved, not copied).
    fn foot_trajectory<'py>(
        py: Python<'py>,
        module: &Bound<'py, PyModule>,
        foot: FootPlan,
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = foot.len();
        let rows = |r: Vec<[f64; 3]>| PyArray1::from_vec(py, r.into_flattened()).reshape([n, 3]);
        let kwargs = PyDict::new(py);
        kwargs.set_item("position", rows(foot.position)?)?;
        kwargs.set_item("velocity", rows(foot.velocity)?)?;
        kwargs.set_item("acceleration", rows(foot.acceleration)?)?;
        kwargs.set_item("yaw", PyArray1::from_vec(py, foot.yaw))?;
        kwargs.set_item("yaw_rate", PyArray1::from_vec(py, foot.yaw_rate))?;
        kwargs.set_item("yaw_acc", PyArray1::from_vec(py, foot.yaw_acc))?;
        kwargs.set_item("contact", PyArray1::from_vec(py, foot.contact))?;
        module.getattr("FootTrajectory")?.call((), Some(&kwargs))
    }
}

#[pymethods]
impl PyPlan {
    /// Most samples a plan is cut into.
    #[classattr]
    const MAX_SAMPLES: usize = crate::plan::MAX_SAMPLES;

    #[new]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (position, yaw, side, time, liftoff, *, retargets = None, **params))]
    fn new(
        py: Python<'_>,
        position: &Bound<'_, PyAny>,
        yaw: &Bound<'_, PyAny>,
        side: &Bound<'_, PyAny>,
        time: &Bound<'_, PyAny>,
        liftoff: &Bound<'_, PyAny>,
        retargets: Option<&Bound<'_, PyAny>>,
        params: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let params = params_from(py, params, None, &[])?;
        let position = to_array(py, position, "position")?;
        let k = position.shape.first().copied().unwrap_or(0);
        if position.shape != [k, 2] {
            return Err(invalid(
                py,
                format!(
                    "position must have shape (K, 2) [m], got {}",
                    shape_str(&position.shape)
                ),
            ));
        }
        let vector = |obj: &Bound<'_, PyAny>, name: &str| -> PyResult<Vec<f64>> {
            let (shape, data) = floats(py, obj, name)?;
            if shape != [k] {
                return Err(invalid(
                    py,
                    format!("{name} must have shape ({k},), got {}", shape_str(&shape)),
                ));
            }
            Ok(data)
        };
        let yaw = vector(yaw, "yaw")?;
        let time = vector(time, "time")?;
        let liftoff = vector(liftoff, "liftoff")?;
        let side = sides(py, side, "side", Some(k))?;
        let footsteps = (0..k)
            .map(|i| Footstep {
                position: [position.data[2 * i], position.data[2 * i + 1]],
                yaw: yaw[i],
                side: side[i],
                touchdown: time[i],
                liftoff: (!liftoff[i].is_nan()).then_some(liftoff[i]),
            })
            .collect();
        let retargets = args::retargets(py, retargets)?;
        guarded(py, || Plan::new(footsteps, retargets, params)).map(Self::wrap)
    }

    /// A walk from the initial feet through footholds at the nominal timing.
    #[staticmethod]
    #[pyo3(signature = (left, right, footholds, *, first_swing, first_liftoff = None, **params))]
    fn from_footholds(
        py: Python<'_>,
        left: &Bound<'_, PyAny>,
        right: &Bound<'_, PyAny>,
        footholds: &Bound<'_, PyAny>,
        first_swing: &str,
        first_liftoff: Option<f64>,
        params: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let params = params_from(py, params, None, &[])?;
        let left = pose(py, left, "left")?;
        let right = pose(py, right, "right")?;
        let first_swing = side_of(py, "first_swing", first_swing)?;
        let footholds = poses(py, footholds, "footholds")?;
        if let Some(i) = footholds
            .iter()
            .position(|p| !p.iter().all(|x| x.is_finite()))
        {
            return Err(invalid(
                py,
                format!(
                    "footholds must be finite, got {:?} in row {i}",
                    footholds[i]
                ),
            ));
        }
        guarded(py, || {
            Plan::from_footholds(left, right, first_swing, &footholds, first_liftoff, params)
        })
        .map(Self::wrap)
    }

    /// This plan with some of its timing or geometry changed.
    #[pyo3(signature = (**changes))]
    fn replace(&self, py: Python<'_>, changes: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let params = params_from(py, changes, Some(self.params()), &[])?;
        guarded(py, || self.plan.with_params(params)).map(Self::wrap)
    }

    // ------------------------------------------------------------------ timing and geometry

    /// [s] nominal swing time (of the steps a replan adds).
    #[getter]
    fn single_support(&self) -> f64 {
        self.params().single_support
    }
    /// [s] the ZMP's transfer time; a longer double support is a stop.
    #[getter]
    fn double_support(&self) -> f64 {
        self.params().double_support
    }
    /// [s] standing before a walk (re)starts from rest.
    #[getter]
    fn start_duration(&self) -> f64 {
        self.params().start_duration
    }
    /// [s] standing after the last touchdown's double support.
    #[getter]
    fn end_duration(&self) -> f64 {
        self.params().end_duration
    }
    /// [m] swing apex.
    #[getter]
    fn swing_height(&self) -> f64 {
        self.params().swing_height
    }
    /// [m] sole box length.
    #[getter]
    fn foot_length(&self) -> f64 {
        self.params().foot_length
    }
    /// [m] sole box width.
    #[getter]
    fn foot_width(&self) -> f64 {
        self.params().foot_width
    }
    /// [m] nominal stance width (of footstep planners).
    #[getter]
    fn step_width(&self) -> f64 {
        self.params().step_width
    }
    /// [m] cruise step length (of footstep planners), >= 0.
    #[getter]
    fn stride(&self) -> f64 {
        self.params().stride
    }
    /// Steps: footsteps after the two initial feet.
    #[getter]
    fn n_steps(&self) -> usize {
        self.plan.n_steps()
    }
    /// [s] last touchdown + double_support + end_duration.
    #[getter]
    fn duration(&self) -> f64 {
        self.plan.duration()
    }

    /// The footholds as `gzmp.footsteps.Footsteps` (fresh arrays).
    fn footsteps<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let s = self.plan.footsteps();
        let k = s.len();
        let position: Vec<f64> = s.iter().flat_map(|f| f.position).collect();
        let kwargs = PyDict::new(py);
        kwargs.set_item("position", array(py, &position, &[k, 2])?)?;
        let column = |f: fn(&Footstep) -> f64| s.iter().map(f).collect::<Vec<f64>>();
        kwargs.set_item("yaw", PyArray1::from_vec(py, column(|f| f.yaw)))?;
        let side: Vec<i64> = s.iter().map(|f| f.side.sign()).collect();
        kwargs.set_item("side", PyArray1::from_vec(py, side))?;
        kwargs.set_item("time", PyArray1::from_vec(py, column(|f| f.touchdown)))?;
        kwargs.set_item(
            "liftoff",
            PyArray1::from_vec(py, column(Footstep::liftoff_or_nan)),
        )?;
        footsteps_module(py)?
            .getattr("Footsteps")?
            .call((), Some(&kwargs))
    }

    /// The footholds (as :meth:`footsteps`).
    #[getter]
    fn steps<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.footsteps(py)
    }

    /// The swings retargeted in the air, as `gzmp.footsteps.Retarget`s.
    #[getter]
    fn retargets<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let class = footsteps_module(py)?.getattr("Retarget")?;
        let items = self
            .plan
            .retargets()
            .iter()
            .map(|r| {
                class.call1((
                    r.footstep,
                    r.at,
                    (r.position[0], r.position[1]),
                    r.yaw,
                    r.touchdown,
                ))
            })
            .collect::<PyResult<Vec<_>>>()?;
        PyTuple::new(py, items)
    }

    // ------------------------------------------------------------------ sampling

    /// N = round(duration / dt) at period `dt` [s] (at most the shortest nominal phase).
    fn samples(&self, py: Python<'_>, dt: f64) -> PyResult<usize> {
        guarded(py, || self.plan.samples(dt))
    }

    /// (N,) [s] t_k = k dt.
    fn sample_times<'py>(&self, py: Python<'py>, dt: f64) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = guarded(py, || self.plan.samples(dt))?;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
        Ok(PyArray1::from_vec(py, t))
    }

    /// (N - start, 2) [m] ZMP reference at t_k = k dt, k = start..N-1.
    #[pyo3(signature = (dt, start = 0))]
    fn zmp_reference<'py>(
        &self,
        py: Python<'py>,
        dt: f64,
        start: i64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let start = start_index(py, start)?;
        let rows = guarded_detached(py, || self.plan.zmp_reference(dt, start))?;
        let n = rows.len();
        Ok(PyArray1::from_vec(py, rows.into_flattened())
            .reshape([n, 2])?
            .into_any())
    }

    /// Both soles at t_k = k dt, k = start..N-1 (`gzmp.footsteps.FootTrajectories`).
    #[pyo3(signature = (dt, start = 0))]
    fn swing_trajectories<'py>(
        &self,
        py: Python<'py>,
        dt: f64,
        start: i64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let start = start_index(py, start)?;
        let [left, right] = guarded_detached(py, || self.plan.feet(dt, start))?;
        let time: Vec<f64> = (start..start + left.len()).map(|k| k as f64 * dt).collect();
        let module = footsteps_module(py)?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("time", PyArray1::from_vec(py, time))?;
        kwargs.set_item("left", Self::foot_trajectory(py, &module, left)?)?;
        kwargs.set_item("right", Self::foot_trajectory(py, &module, right)?)?;
        module.getattr("FootTrajectories")?.call((), Some(&kwargs))
    }

    /// (N,) "left" / "right" (the foot standing alone) or "double" per sample.
    fn phases<'py>(&self, py: Python<'py>, dt: f64) -> PyResult<Bound<'py, PyAny>> {
        let phases = guarded(py, || self.plan.phases(dt, 0))?;
        let codes: Vec<i64> = phases
            .iter()
            .map(|p| match p {
                Support::Double => 0,
                Support::Single(Side::Left) => 1,
                Support::Single(Side::Right) => 2,
            })
            .collect();
        let np = py.import("numpy")?;
        let labels = np.call_method1("array", (vec!["double", "left", "right"],))?;
        labels.get_item(PyArray1::from_vec(py, codes))
    }

    /// (newest, swinging) at `t` [s]: the newest footstep landed, the one in the air (-1: none).
    fn phase_at(&self, py: Python<'_>, t: f64) -> PyResult<(usize, i64)> {
        let phase = self.plan.phase_at(real(py, "t", t)?);
        Ok((phase.newest, phase.swinging.map_or(-1, |k| k as i64)))
    }

    /// What a replan at `t` [s] keeps: keep, swinging, support, next_side, liftoff.
    #[pyo3(signature = (t, min_swing_left = 0.0))]
    fn stance_at<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        min_swing_left: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let t = real(py, "t", t)?;
        if !(min_swing_left.is_finite() && min_swing_left >= 0.0) {
            return Err(invalid(
                py,
                format!("min_swing_left must be >= 0 s, got {min_swing_left:?}"),
            ));
        }
        let s = self.plan.stance_at(t, min_swing_left);
        let d = PyDict::new(py);
        d.set_item("keep", s.keep)?;
        d.set_item("swinging", s.swinging.map_or(-1, |k| k as i64))?;
        d.set_item("support", s.support)?;
        d.set_item("next_side", s.next_side.sign())?;
        d.set_item("liftoff", s.liftoff)?;
        Ok(d)
    }

    /// (V, 2) [m] counter-clockwise support polygon at `t` [s].
    fn support_polygon<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyAny>> {
        let polygon = self.plan.support_polygon(real(py, "t", t)?);
        let v = polygon.vertices();
        array(py, v.as_flattened(), &[v.len(), 2])
    }

    /// The polygons at many times (N,) at once: a table (P, 8, 2) and (N,) indices into it.
    fn support_polygons<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let times = to_array(py, t, "t")?;
        if times.shape.len() != 1 {
            return Err(invalid(
                py,
                format!(
                    "t must be a finite (N,) array of times, got shape {}",
                    shape_str(&times.shape)
                ),
            ));
        }
        let (table, index) = py.detach(|| self.plan.support_polygons(&times.data));
        let flat: Vec<f64> = table
            .iter()
            .flat_map(|p| p.padded().as_flattened().to_vec())
            .collect();
        let index: Vec<i64> = index.into_iter().map(|i| i as i64).collect();
        Ok((
            array(py, &flat, &[table.len(), MAX_VERTICES, 2])?,
            PyArray1::from_vec(py, index).into_any(),
        ))
    }

    // ------------------------------------------------------------------ replanning

    /// This plan up to `t` [s], then the footholds `poses` (M, 3); see the stubs.
    #[pyo3(signature = (t, poses, sides = None, *, touchdown = None, min_swing_left = 0.0))]
    fn replanned(
        &self,
        py: Python<'_>,
        t: f64,
        poses: &Bound<'_, PyAny>,
        sides: Option<&Bound<'_, PyAny>>,
        touchdown: Option<f64>,
        min_swing_left: f64,
    ) -> PyResult<Self> {
        let poses = args::poses(py, poses, "poses")?;
        let sides = match sides.filter(|s| !s.is_none()) {
            Some(s) => Some(args::sides(py, s, "sides", None)?),
            None => None,
        };
        guarded(py, || {
            self.plan
                .replanned(t, &poses, sides.as_deref(), touchdown, min_swing_left)
        })
        .map(Self::wrap)
    }

    // ------------------------------------------------------------------ persistence

    /// The plan as plain Python data (JSON-ready: lists, floats, None for the initial feet's
    /// lift-off); :meth:`from_dict` inverts it exactly.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.plan.footsteps();
        let steps = PyDict::new(py);
        steps.set_item(
            "position",
            s.iter().map(|f| f.position.to_vec()).collect::<Vec<_>>(),
        )?;
        steps.set_item("yaw", s.iter().map(|f| f.yaw).collect::<Vec<_>>())?;
        steps.set_item("side", s.iter().map(|f| f.side.sign()).collect::<Vec<_>>())?;
        steps.set_item("time", s.iter().map(|f| f.touchdown).collect::<Vec<_>>())?;
        steps.set_item("liftoff", s.iter().map(|f| f.liftoff).collect::<Vec<_>>())?;
        let d = PyDict::new(py);
        d.set_item("footsteps", steps)?;
        let retargets = PyList::empty(py);
        for r in self.plan.retargets() {
            let e = PyDict::new(py);
            e.set_item("footstep", r.footstep)?;
            e.set_item("at", r.at)?;
            e.set_item("position", r.position.to_vec())?;
            e.set_item("yaw", r.yaw)?;
            e.set_item("touchdown", r.touchdown)?;
            retargets.append(e)?;
        }
        d.set_item("retargets", retargets)?;
        for (name, value) in self.params().named() {
            d.set_item(name, value)?;
        }
        Ok(d)
    }

    /// The plan of :meth:`to_dict`'s data.
    #[staticmethod]
    fn from_dict(py: Python<'_>, data: &Bound<'_, PyAny>) -> PyResult<Self> {
        let data = data
            .cast::<PyDict>()
            .map_err(|_| invalid(py, "a plan's data must be a dict (Plan.to_dict())".into()))?;
        let known = ["footsteps", "retargets"];
        for key in data.keys() {
            let key: String = key.extract()?;
            if !known.contains(&key.as_str()) && !PARAMS.contains(&key.as_str()) {
                return Err(invalid(
                    py,
                    format!(
                        "unknown key '{key}' in a plan's data; the keys are footsteps, \
                         retargets, {}",
                        PARAMS.join(", ")
                    ),
                ));
            }
        }
        let steps = data
            .get_item("footsteps")?
            .ok_or_else(|| invalid(py, "a plan's data needs footsteps".into()))?;
        let steps = steps
            .cast::<PyDict>()
            .map_err(|_| invalid(py, "footsteps must be a dict of lists".into()))?;
        let column = |name: &str| -> PyResult<Bound<'_, PyAny>> {
            steps
                .get_item(name)?
                .ok_or_else(|| invalid(py, format!("footsteps needs {name:?}")))
        };
        let liftoff: Vec<Option<f64>> = column("liftoff")?
            .extract()
            .map_err(|_| invalid(py, "footsteps.liftoff must be numbers or None".into()))?;
        let liftoff: Vec<f64> = liftoff.iter().map(|x| x.unwrap_or(f64::NAN)).collect();
        let params = PyDict::new(py);
        for name in PARAMS {
            if let Some(v) = data.get_item(name)? {
                params.set_item(name, v)?;
            }
        }
        Self::new(
            py,
            &column("position")?,
            &column("yaw")?,
            &column("side")?,
            &column("time")?,
            &PyList::new(py, liftoff)?.into_any(),
            data.get_item("retargets")?.as_ref(),
            Some(&params),
        )
    }

    /// Pickles through :meth:`to_dict`.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyDict>,))> {
        let from_dict = slf.get_type().getattr("from_dict")?;
        Ok((from_dict, (slf.get().to_dict(slf.py())?,)))
    }

    fn __copy__(&self) -> Self {
        Self {
            plan: self.plan.clone(),
        }
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.__copy__()
    }

    fn __repr__(&self) -> String {
        format!(
            "Plan(n_steps={}, duration={:?} s, retargets={})",
            self.plan.n_steps(),
            self.plan.duration(),
            self.plan.retargets().len()
        )
    }
}

/// The minimum-jerk quintic at `tau` (clamped to [0, 1]): `(s, ds/dτ, d²s/dτ²)`, each of
/// `tau`'s shape.
#[pyfunction(name = "min_jerk")]
pub fn py_min_jerk<'py>(
    py: Python<'py>,
    tau: &Bound<'py, PyAny>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let tau = to_array(py, tau, "tau")?;
    let values: Vec<[f64; 3]> = tau.data.iter().map(|&t| min_jerk(t)).collect();
    let column = |i: usize| {
        let v: Vec<f64> = values.iter().map(|r| r[i]).collect();
        array(py, &v, &tau.shape)
    };
    Ok((column(0)?, column(1)?, column(2)?))
}
