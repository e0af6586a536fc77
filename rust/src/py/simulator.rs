//! `gzmp.Simulator`: the rapier simulation of a floating-base model, stepped from Python.

use std::sync::{Mutex, MutexGuard};

use numpy::PyArrayMethods;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};

use super::arrays::{shape_str, to_array, to_vector};
use super::errors::{guarded, guarded_detached, invalid};
use super::generator::array;
use super::model::PyModel;
use crate::dynamics::spatial::V3;
use crate::sim::{
    Collisions, ContactWrench, EffortLimit, Foot, JointPd, JointValues, Push, RandomDisturbance,
    SimSettings, Simulator, Sole,
};

/// A physics simulation (rapier3d-f64, reduced-coordinate multibody, contacts with friction)
/// of a floating-base model on flat ground, read and written in gzmp's q / v convention.
#[pyclass(module = "gzmp._gzmp", name = "Simulator", frozen)]
pub struct PySimulator {
    sim: Mutex<Simulator>,
    feet: Vec<String>,
    joint_names: Vec<String>,
    body_links: Vec<String>,
}

fn vec3(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<V3> {
    let v = to_vector(py, obj, name, 3)?;
    Ok(V3::new(v[0], v[1], v[2]))
}

/// One foot of the `feet` argument: a link name (its URDF collision shapes) or a sole box
/// `{"frame": str, "size": (3,) or (2,), "offset": (3,)}`.
fn to_foot(py: Python<'_>, item: &Bound<'_, PyAny>, k: usize) -> PyResult<Foot> {
    if let Ok(link) = item.cast::<PyString>() {
        return Ok(Foot::Link(link.to_string()));
    }
    let Ok(d) = item.cast::<PyDict>() else {
        return Err(invalid(
            py,
            format!(
                "feet[{k}] must be a link name or a sole {{\"frame\", \"size\", \"offset\"}}, \
                 got {}",
                item.get_type().name()?
            ),
        ));
    };
    for key in d.keys() {
        let key: String = key.extract().unwrap_or_default();
        if !matches!(key.as_str(), "frame" | "size" | "offset") {
            return Err(invalid(
                py,
                format!("feet[{k}]: unknown sole key {key:?} (frame, size, offset)"),
            ));
        }
    }
    let frame: String = d
        .get_item("frame")?
        .ok_or_else(|| invalid(py, format!("feet[{k}]: a sole needs a \"frame\"")))?
        .extract()
        .map_err(|_| invalid(py, format!("feet[{k}]: \"frame\" must be a string")))?;
    let size = d
        .get_item("size")?
        .ok_or_else(|| invalid(py, format!("feet[{k}]: a sole needs a \"size\"")))?;
    let size = to_array(py, &size, &format!("feet[{k}] size"))?;
    let size = match size.data.as_slice() {
        [l, w] if size.shape == [2] => [*l, *w, DEFAULT_SOLE_HEIGHT],
        [l, w, h] if size.shape == [3] => [*l, *w, *h],
        _ => {
            return Err(invalid(
                py,
                format!(
                    "feet[{k}] size must be [length, width] or [length, width, height] [m], \
                     got shape {}",
                    shape_str(&size.shape)
                ),
            ))
        }
    };
    let offset = match d.get_item("offset")?.filter(|o| !o.is_none()) {
        Some(o) => {
            let v = to_vector(py, &o, &format!("feet[{k}] offset"), 3)?;
            [v[0], v[1], v[2]]
        }
        None => [0.0; 3],
    };
    Ok(Foot::Sole(Sole {
        frame,
        offset,
        size,
    }))
}

/// Height of a sole box given as [length, width] [m].
const DEFAULT_SOLE_HEIGHT: f64 = 0.02;

/// A per-joint gain or setting: a scalar or (n_joints,).
fn to_joint_values(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    name: &str,
    nj: usize,
) -> PyResult<Vec<f64>> {
    let a = to_array(py, obj, name)?;
    if !(a.shape.is_empty() || a.shape == [nj]) {
        return Err(invalid(
            py,
            format!(
                "{name} must be a number or have shape ({nj},), got {}",
                shape_str(&a.shape)
            ),
        ));
    }
    Ok(a.data)
}

/// An optional argument, `None` also when it is Python's None.
fn given<'py>(o: Option<&Bound<'py, PyAny>>) -> Option<Bound<'py, PyAny>> {
    o.filter(|o| !o.is_none()).cloned()
}

/// The arguments of one step, converted.
struct StepInput {
    tau: Vec<f64>,
    q_target: Option<Vec<f64>>,
    v_target: Option<Vec<f64>>,
    kp: Vec<f64>,
    kd: Vec<f64>,
}

impl StepInput {
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        tau: Option<&Bound<'_, PyAny>>,
        q_target: Option<&Bound<'_, PyAny>>,
        v_target: Option<&Bound<'_, PyAny>>,
        kp: Option<&Bound<'_, PyAny>>,
        kd: Option<&Bound<'_, PyAny>>,
        nj: usize,
        who: &str,
    ) -> PyResult<Self> {
        let tau = match given(tau) {
            Some(t) => {
                let name = format!("{who}tau");
                let a = to_array(py, &t, &name)?;
                if a.shape != [nj] {
                    return Err(invalid(
                        py,
                        format!(
                            "{name} must have shape ({nj},), got {}",
                            shape_str(&a.shape)
                        ),
                    ));
                }
                a.data
            }
            None => vec![0.0; nj],
        };
        let target = |o: Option<&Bound<'_, PyAny>>, name: &str| -> PyResult<Option<Vec<f64>>> {
            given(o)
                .map(|t| to_vector(py, &t, &format!("{who}{name}"), nj))
                .transpose()
        };
        let gain = |o: Option<&Bound<'_, PyAny>>, name: &str| -> PyResult<Vec<f64>> {
            Ok(match given(o) {
                Some(k) => to_joint_values(py, &k, &format!("{who}{name}"), nj)?,
                None => Vec::new(),
            })
        };
        Ok(Self {
            tau,
            q_target: target(q_target, "q_target")?,
            v_target: target(v_target, "v_target")?,
            kp: gain(kp, "kp")?,
            kd: gain(kd, "kd")?,
        })
    }

    /// From a controller's dict of `step` arguments.
    fn from_dict(py: Python<'_>, d: &Bound<'_, PyDict>, nj: usize) -> PyResult<Self> {
        for key in d.keys() {
            let key: String = key.extract().unwrap_or_default();
            if !matches!(key.as_str(), "tau" | "q_target" | "v_target" | "kp" | "kd") {
                return Err(invalid(
                    py,
                    format!(
                        "the controller returned an unknown key {key:?} (tau, q_target, \
                         v_target, kp, kd)"
                    ),
                ));
            }
        }
        let get = |k: &str| d.get_item(k);
        Self::new(
            py,
            get("tau")?.as_ref(),
            get("q_target")?.as_ref(),
            get("v_target")?.as_ref(),
            get("kp")?.as_ref(),
            get("kd")?.as_ref(),
            nj,
            "the controller's ",
        )
    }

    fn pd(&self) -> JointPd<'_> {
        JointPd {
            q_target: self.q_target.as_deref(),
            v_target: self.v_target.as_deref(),
            kp: &self.kp,
            kd: &self.kd,
        }
    }
}

fn wrench_dict<'py>(py: Python<'py>, w: &ContactWrench) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("force", array(py, w.force.as_slice(), &[3])?)?;
    d.set_item("moment", array(py, w.moment.as_slice(), &[3])?)?;
    let cop = if w.in_contact() {
        w.cop
    } else {
        V3::from_element(f64::NAN)
    };
    d.set_item("cop", array(py, cop.as_slice(), &[3])?)?;
    d.set_item("in_contact", w.in_contact())?;
    d.set_item("points", w.points)?;
    Ok(d)
}

impl PySimulator {
    /// Locks the simulation. A step holds the lock with the GIL released, so a thread that
    /// finds it taken waits without holding the GIL (else the stepping thread could never
    /// take the GIL back).
    pub(crate) fn lock(&self, py: Python<'_>) -> MutexGuard<'_, Simulator> {
        loop {
            match self.sim.try_lock() {
                Ok(guard) => return guard,
                Err(std::sync::TryLockError::Poisoned(e)) => return e.into_inner(),
                Err(std::sync::TryLockError::WouldBlock) => {
                    py.detach(|| std::thread::sleep(std::time::Duration::from_micros(50)))
                }
            }
        }
    }

    fn body_index(&self, py: Python<'_>, link: &str) -> PyResult<usize> {
        self.body_links
            .iter()
            .position(|l| l == link)
            .ok_or_else(|| {
                invalid(
                    py,
                    format!(
                        "unknown body link {link:?}; bodies are {:?}",
                        self.body_links
                    ),
                )
            })
    }
}

#[pymethods]
impl PySimulator {
    /// Builds the simulation of `model` (floating base). `feet`: the feet reported per foot,
    /// in this order, each a link name (its URDF collision shapes) or a sole box
    /// `{"frame", "size", "offset"}` (default: none, only the total contact is measured).
    /// `collisions`: "all" (every other URDF shape collides with the ground) or "none".
    /// `armature`: rotor inertia per joint (scalar or (n_joints,)). `effort_limit`: "clamp",
    /// "error" or "ignore" (torques beyond the URDF effort limits).
    #[new]
    #[pyo3(signature = (model, *, dt = None, iterations = None, friction = None,
                        restitution = None, contact_frequency = None,
                        contact_damping_ratio = None, gravity = None, feet = None,
                        collisions = None, armature = None, effort_limit = None, ground = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        model: &PyModel,
        dt: Option<f64>,
        iterations: Option<usize>,
        friction: Option<f64>,
        restitution: Option<f64>,
        contact_frequency: Option<f64>,
        contact_damping_ratio: Option<f64>,
        gravity: Option<&Bound<'_, PyAny>>,
        feet: Option<&Bound<'_, PyAny>>,
        collisions: Option<&str>,
        armature: Option<&Bound<'_, PyAny>>,
        effort_limit: Option<&str>,
        ground: Option<bool>,
    ) -> PyResult<Self> {
        // Unset settings: `SimSettings::default()` (gzmp.defaults()["simulator"]).
        let defaults = SimSettings::default();
        let dt = dt.unwrap_or(defaults.dt);
        let iterations = iterations.unwrap_or(defaults.iterations);
        let friction = friction.unwrap_or(defaults.friction);
        let restitution = restitution.unwrap_or(defaults.restitution);
        let contact_frequency = contact_frequency.unwrap_or(defaults.contact_frequency);
        let contact_damping_ratio = contact_damping_ratio.unwrap_or(defaults.contact_damping_ratio);
        let ground = ground.unwrap_or(defaults.ground);
        let m = model.inner().clone();
        let nj = m.bodies.len() - 1;
        let gravity = match gravity.filter(|g| !g.is_none()) {
            Some(g) => vec3(py, g, "gravity")?,
            None => m.gravity,
        };
        let feet = match feet.filter(|f| !f.is_none()) {
            None => Vec::new(),
            Some(f) => {
                if f.is_instance_of::<PyString>() || f.is_instance_of::<PyDict>() {
                    return Err(invalid(
                        py,
                        "feet must be a list (of link names or soles), not one foot".into(),
                    ));
                }
                let items = f
                    .try_iter()
                    .map_err(|_| invalid(py, "feet must be a list".into()))?;
                let mut out = Vec::new();
                for (k, item) in items.enumerate() {
                    out.push(to_foot(py, &item?, k)?);
                }
                out
            }
        };
        let collisions = match collisions {
            None => defaults.collisions,
            Some("all") => Collisions::All,
            Some("none") => Collisions::None,
            Some(other) => {
                return Err(invalid(
                    py,
                    format!("collisions must be \"all\" or \"none\", got {other:?}"),
                ))
            }
        };
        let effort_limit = match effort_limit {
            None => defaults.effort_limit,
            Some("clamp") => EffortLimit::Clamp,
            Some("error") => EffortLimit::Error,
            Some("ignore") => EffortLimit::Ignore,
            Some(other) => {
                return Err(invalid(
                    py,
                    format!(
                        "effort_limit must be \"clamp\", \"error\" or \"ignore\", got {other:?}"
                    ),
                ))
            }
        };
        let armature = match armature.filter(|a| !a.is_none()) {
            None => defaults.armature,
            Some(a) => {
                let values = to_joint_values(py, a, "armature", nj)?;
                match values.as_slice() {
                    [v] if values.len() == 1 && nj != 1 => JointValues::Uniform(*v),
                    _ => JointValues::PerJoint(values),
                }
            }
        };
        let names: Vec<String> = feet.iter().map(|f| f.name().to_string()).collect();
        let settings = SimSettings {
            dt,
            iterations,
            friction,
            restitution,
            contact_frequency,
            contact_damping_ratio,
            gravity,
            feet,
            collisions,
            armature,
            effort_limit,
            ground,
        };
        let joint_names = m.joint_names();
        let body_links = m.bodies.iter().map(|b| b.link_name.clone()).collect();
        let sim = guarded_detached(py, move || Simulator::new(&m, settings))?;
        Ok(Self {
            sim: Mutex::new(sim),
            feet: names,
            joint_names,
            body_links,
        })
    }

    /// Sets the state q (nq) and v (nv, default 0); time restarts at 0.
    #[pyo3(signature = (q, v = None))]
    fn reset(
        &self,
        py: Python<'_>,
        q: &Bound<'_, PyAny>,
        v: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let q = to_array(py, q, "q")?;
        let v = v
            .filter(|o| !o.is_none())
            .map(|v| to_array(py, v, "v"))
            .transpose()?;
        for (name, a) in [("q", Some(&q)), ("v", v.as_ref())] {
            if let Some(a) = a {
                if a.shape.len() != 1 {
                    return Err(invalid(
                        py,
                        format!("{name} must be 1-D, got shape {}", shape_str(&a.shape)),
                    ));
                }
            }
        }
        guarded(py, || {
            self.lock(py)
                .reset(&q.data, v.as_ref().map(|a| a.data.as_slice()))
        })
    }

    /// One step with joint torques `tau` (n_joints,) in `joint_names` order (default 0) plus,
    /// when given, the joint PD kp (q_target − q) + kd (v_target − v) solved implicitly inside
    /// the step (gains: scalars or (n_joints,)); the GIL is released while rapier steps.
    #[pyo3(signature = (tau = None, q_target = None, v_target = None, kp = None, kd = None))]
    fn step(
        &self,
        py: Python<'_>,
        tau: Option<&Bound<'_, PyAny>>,
        q_target: Option<&Bound<'_, PyAny>>,
        v_target: Option<&Bound<'_, PyAny>>,
        kp: Option<&Bound<'_, PyAny>>,
        kd: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let nj = self.joint_names.len();
        if let Some(t) = tau.filter(|t| !t.is_none()) {
            let a = to_array(py, t, "tau")?;
            if a.shape.len() != 1 {
                return Err(invalid(
                    py,
                    format!("tau must be 1-D, got shape {}", shape_str(&a.shape)),
                ));
            }
            if a.shape != [nj] {
                return Err(invalid(
                    py,
                    format!(
                        "tau must have one entry per joint ({nj}), got {}",
                        a.shape[0]
                    ),
                ));
            }
        }
        let input = StepInput::new(py, tau, q_target, v_target, kp, kd, nj, "")?;
        let mut sim = self.lock(py);
        let sim: &mut Simulator = &mut sim;
        guarded_detached(py, || sim.step_pd(&input.tau, &input.pd()))
    }

    /// Configuration q (nq,) in gzmp's convention.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let (q, _) = guarded(py, || self.lock(py).state())?;
        array(py, &q, &[q.len()])
    }
    /// Velocity v (nv,) in gzmp's convention (base linear and angular in the base frame).
    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let (_, v) = guarded(py, || self.lock(py).state())?;
        array(py, &v, &[v.len()])
    }
    /// Simulated time [s].
    #[getter]
    fn time(&self, py: Python<'_>) -> f64 {
        self.lock(py).time()
    }
    /// Steps since the last reset.
    #[getter]
    fn steps(&self, py: Python<'_>) -> u64 {
        self.lock(py).steps()
    }
    /// Time step [s].
    #[getter]
    fn dt(&self, py: Python<'_>) -> f64 {
        self.lock(py).settings().dt
    }
    /// The feet's names (a link's, or a sole's frame), in the order of `contacts`.
    #[getter]
    fn feet<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(py, &self.feet)
    }
    /// Actuated joints, the order of `tau`.
    #[getter]
    fn joint_names<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(py, &self.joint_names)
    }
    /// The joint torques that acted during the last step, PD and effort clamping included,
    /// (n_joints,) [N·m or N]; zeros before the first step.
    #[getter]
    fn applied_torque<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let sim = self.lock(py);
        let tau = sim.applied_torque();
        array(py, tau, &[tau.len()])
    }
    /// Which joints were clamped to their URDF effort limit in the last step, (n_joints,) bool.
    #[getter]
    fn clamped<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let sim = self.lock(py);
        Ok(numpy::PyArray1::from_slice(py, sim.clamped()).into_any())
    }
    /// Steps in which each joint was clamped to its effort limit since the last reset,
    /// (n_joints,) int.
    #[getter]
    fn clamp_counts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let sim = self.lock(py);
        Ok(numpy::PyArray1::from_slice(py, sim.clamp_counts()).into_any())
    }
    /// Contacts of the last step: {foot: {"force", "moment", "cop", "in_contact", "points"}}
    /// in the world frame (force on the robot [N], moment about the CoP [N·m], CoP [m],
    /// NaN when not in contact).
    #[getter]
    fn contacts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let sim = self.lock(py);
        let d = PyDict::new(py);
        for (name, w) in self.feet.iter().zip(&sim.contacts().feet) {
            d.set_item(name, wrench_dict(py, w)?)?;
        }
        Ok(d)
    }
    /// Every robot–ground contact together: {"force", "moment", "cop", …}.
    #[getter]
    fn total_contact<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        wrench_dict(py, &self.lock(py).contacts().total)
    }
    /// The measured ZMP: the CoP of all ground contacts, (3,) [m] (NaN when airborne).
    #[getter]
    fn zmp<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let total = self.lock(py).contacts().total;
        let p = if total.in_contact() {
            total.cop
        } else {
            V3::from_element(f64::NAN)
        };
        array(py, p.as_slice(), &[3])
    }
    /// Total external force applied during the last step (pushes, disturbance), (3,) [N].
    #[getter]
    fn external_force<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, self.lock(py).external_force().as_slice(), &[3])
    }

    /// Applies `force` (3,) [N, world frame] at `point` (3,) [m, in the body frame of
    /// `link`] from `start` for `duration` seconds (simulation time; default: from now).
    #[pyo3(signature = (link, force, point = None, *, start = None, duration = f64::INFINITY))]
    fn apply_force(
        &self,
        py: Python<'_>,
        link: &str,
        force: &Bound<'_, PyAny>,
        point: Option<&Bound<'_, PyAny>>,
        start: Option<f64>,
        duration: f64,
    ) -> PyResult<()> {
        let body = self.body_index(py, link)?;
        let force = vec3(py, force, "force")?;
        let point = match point.filter(|p| !p.is_none()) {
            Some(p) => vec3(py, p, "point")?,
            None => V3::zeros(),
        };
        let mut sim = self.lock(py);
        let start = start.unwrap_or_else(|| sim.time());
        if duration.is_nan() || duration < 0.0 {
            return Err(invalid(py, format!("duration must be ≥ 0, got {duration}")));
        }
        guarded(py, || {
            sim.add_push(Push {
                body,
                point,
                force,
                start,
                end: start + duration,
            })
        })
    }

    /// The paper's random disturbance on `link` at `point`: every `period` seconds, with
    /// `probability`, a new force amplitude·(U[−1,1], U[−1,1], 0) N, else the last holds.
    #[pyo3(signature = (amplitude = 8.0, period = 0.005, probability = 0.5, seed = 0, link = None, point = None))]
    #[allow(clippy::too_many_arguments)]
    fn set_random_disturbance(
        &self,
        py: Python<'_>,
        amplitude: f64,
        period: f64,
        probability: f64,
        seed: u64,
        link: Option<&str>,
        point: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let body = match link {
            Some(l) => self.body_index(py, l)?,
            None => 0,
        };
        let point = match point.filter(|p| !p.is_none()) {
            Some(p) => vec3(py, p, "point")?,
            None => V3::zeros(),
        };
        let d = RandomDisturbance::new(body, point, amplitude, period, probability, seed);
        guarded(py, || self.lock(py).set_random_disturbance(Some(d)))
    }

    /// Removes every push and the random disturbance.
    fn clear_disturbances(&self, py: Python<'_>) {
        self.lock(py).clear_disturbances();
    }

    /// Runs `controller(t, q, v)` for `duration` seconds (one call per step) and returns the
    /// log as numpy arrays: time (N,), q (N, nq), v (N, nv), tau (N, nj: the torque that acted,
    /// `applied_torque`), clamped (N, nj), zmp (N, 3), total_force (N, 3), foot_force
    /// (N, nf, 3), foot_cop (N, nf, 3), in_contact (N, nf), external_force (N, 3). Rows are the
    /// state *after* each step. The controller returns tau (nj,), or a dict of `step`'s
    /// arguments (`tau`, `q_target`, `v_target`, `kp`, `kd`).
    fn run<'py>(
        &self,
        py: Python<'py>,
        controller: &Bound<'py, PyAny>,
        duration: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        if !(duration.is_finite() && duration >= 0.0) {
            return Err(invalid(
                py,
                format!("duration must be finite and ≥ 0, got {duration}"),
            ));
        }
        const MAX_STEPS: f64 = 1e7;
        let dt = self.lock(py).settings().dt;
        let steps = (duration / dt).round();
        if steps.is_nan() || steps > MAX_STEPS {
            return Err(invalid(
                py,
                format!("duration = {duration} s is {steps:e} steps of {dt} s; run at most {MAX_STEPS:e} per call"),
            ));
        }
        let n = steps as usize;
        let (nq, nv, nj, nf) = {
            let sim = self.lock(py);
            (
                sim.model().nq,
                sim.model().nv,
                sim.n_joints(),
                self.feet.len(),
            )
        };
        let mut log = RunLog::new(n, nq, nv, nj, nf);
        for _ in 0..n {
            let (t, q, v) = {
                let sim = self.lock(py);
                let (q, v) = guarded(py, || sim.state())?;
                (sim.time(), q, v)
            };
            let out = controller.call1((t, array(py, &q, &[nq])?, array(py, &v, &[nv])?))?;
            let input = match out.cast::<PyDict>() {
                Ok(d) => StepInput::from_dict(py, d, nj)?,
                Err(_) => StepInput::new(
                    py,
                    Some(&out),
                    None,
                    None,
                    None,
                    None,
                    nj,
                    "the controller's ",
                )?,
            };
            {
                let mut guard = self.lock(py);
                let sim: &mut Simulator = &mut guard;
                guarded_detached(py, || sim.step_pd(&input.tau, &input.pd()))?;
            }
            let sim = self.lock(py);
            let (q, v) = guarded(py, || sim.state())?;
            log.push(&sim, &q, &v);
        }
        log.into_dict(py, n, nq, nv, nj, nf)
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let sim = self.lock(py);
        format!(
            "Simulator(model={:?}, dt={}, iterations={}, feet={:?}, time={:.4})",
            sim.model().name,
            sim.settings().dt,
            sim.settings().iterations,
            self.feet,
            sim.time()
        )
    }
}

/// Row-major buffers of a run.
struct RunLog {
    time: Vec<f64>,
    q: Vec<f64>,
    v: Vec<f64>,
    tau: Vec<f64>,
    clamped: Vec<bool>,
    zmp: Vec<f64>,
    total_force: Vec<f64>,
    foot_force: Vec<f64>,
    foot_cop: Vec<f64>,
    in_contact: Vec<bool>,
    external: Vec<f64>,
}

impl RunLog {
    fn new(n: usize, nq: usize, nv: usize, nj: usize, nf: usize) -> Self {
        // Reserve for at most 10⁵ rows up front; longer logs grow as the run goes.
        let n = n.min(100_000);
        Self {
            time: Vec::with_capacity(n),
            q: Vec::with_capacity(n * nq),
            v: Vec::with_capacity(n * nv),
            tau: Vec::with_capacity(n * nj),
            clamped: Vec::with_capacity(n * nj),
            zmp: Vec::with_capacity(n * 3),
            total_force: Vec::with_capacity(n * 3),
            foot_force: Vec::with_capacity(n * nf * 3),
            foot_cop: Vec::with_capacity(n * nf * 3),
            in_contact: Vec::with_capacity(n * nf),
            external: Vec::with_capacity(n * 3),
        }
    }

    fn push(&mut self, sim: &Simulator, q: &[f64], v: &[f64]) {
        let c = sim.contacts();
        self.time.push(sim.time());
        self.q.extend_from_slice(q);
        self.v.extend_from_slice(v);
        self.tau.extend_from_slice(sim.applied_torque());
        self.clamped.extend_from_slice(sim.clamped());
        let nan = V3::from_element(f64::NAN);
        self.zmp.extend_from_slice(
            (if c.total.in_contact() {
                c.total.cop
            } else {
                nan
            })
            .as_slice(),
        );
        self.total_force.extend_from_slice(c.total.force.as_slice());
        for f in &c.feet {
            self.foot_force.extend_from_slice(f.force.as_slice());
            self.foot_cop
                .extend_from_slice((if f.in_contact() { f.cop } else { nan }).as_slice());
            self.in_contact.push(f.in_contact());
        }
        self.external
            .extend_from_slice(sim.external_force().as_slice());
    }

    fn into_dict(
        self,
        py: Python<'_>,
        n: usize,
        nq: usize,
        nv: usize,
        nj: usize,
        nf: usize,
    ) -> PyResult<Bound<'_, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("time", array(py, &self.time, &[n])?)?;
        d.set_item("q", array(py, &self.q, &[n, nq])?)?;
        d.set_item("v", array(py, &self.v, &[n, nv])?)?;
        d.set_item("tau", array(py, &self.tau, &[n, nj])?)?;
        let clamped = numpy::PyArray1::from_slice(py, &self.clamped).reshape([n, nj])?;
        d.set_item("clamped", clamped)?;
        d.set_item("zmp", array(py, &self.zmp, &[n, 3])?)?;
        d.set_item("total_force", array(py, &self.total_force, &[n, 3])?)?;
        d.set_item("foot_force", array(py, &self.foot_force, &[n, nf, 3])?)?;
        d.set_item("foot_cop", array(py, &self.foot_cop, &[n, nf, 3])?)?;
        let contact = numpy::PyArray1::from_slice(py, &self.in_contact).reshape([n, nf])?;
        d.set_item("in_contact", contact)?;
        d.set_item("external_force", array(py, &self.external, &[n, 3])?)?;
        Ok(d)
    }
}
