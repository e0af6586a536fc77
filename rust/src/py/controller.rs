//! `gzmp.Controller`, its typed targets (`gzmp.Targets`, `gzmp.FootTarget`) and its output
//! (`gzmp.ControlOutput`): the pattern controller on its own, for any loop.

use std::sync::{Arc, Mutex, MutexGuard};

use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::arrays::{shape_str, to_array, to_vector};
use super::errors::{guarded, guarded_detached, invalid};
use super::generator::array;
use super::robot::PyRobot;
use super::walk::controller_settings;
use crate::control::{ControlOutput, Controller, FootTarget, Targets};
use crate::dynamics::spatial::{Motion, Se3, M3, V3};
use crate::robot::Robot;

fn vec3(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<V3> {
    match obj.filter(|o| !o.is_none()) {
        Some(o) => {
            let v = to_vector(py, o, name, 3)?;
            Ok(V3::new(v[0], v[1], v[2]))
        }
        None => Ok(V3::zeros()),
    }
}

fn vec2(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<[f64; 2]> {
    match obj.filter(|o| !o.is_none()) {
        Some(o) => {
            let v = to_vector(py, o, name, 2)?;
            Ok([v[0], v[1]])
        }
        None => Ok([0.0; 2]),
    }
}

/// A rotation matrix (3, 3), checked orthonormal with determinant 1 (within 1e-6).
fn rotation(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<M3> {
    let Some(o) = obj.filter(|o| !o.is_none()) else {
        return Ok(M3::identity());
    };
    let a = to_array(py, o, name)?;
    if a.shape != [3, 3] {
        return Err(invalid(
            py,
            format!(
                "{name} must be a (3, 3) rotation matrix, got shape {}",
                shape_str(&a.shape)
            ),
        ));
    }
    let m = M3::from_row_slice(&a.data);
    let defect = (m.transpose() * m - M3::identity()).abs().max();
    if defect > 1e-6 || m.determinant() < 0.0 {
        return Err(invalid(
            py,
            format!(
                "{name} is not a rotation matrix (‖RᵀR − I‖ = {defect:.2e}, det {:.3})",
                m.determinant()
            ),
        ));
    }
    Ok(m)
}

fn motion(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Motion> {
    match obj.filter(|o| !o.is_none()) {
        Some(o) => {
            let v = to_vector(py, o, name, 6)?;
            Ok(Motion::new(
                V3::new(v[0], v[1], v[2]),
                V3::new(v[3], v[4], v[5]),
            ))
        }
        None => Ok(Motion::zero()),
    }
}

fn rows_of(m: &M3) -> Vec<f64> {
    (0..3)
        .flat_map(|r| (0..3).map(move |c| m[(r, c)]))
        .collect()
}

/// Where one sole must be: its frame's world placement, twist and classical acceleration
/// ([linear; angular], world-aligned axes at the sole centre), and whether it stands.
#[pyclass(module = "gzmp._gzmp", name = "FootTarget", frozen)]
#[derive(Clone)]
pub struct PyFootTarget {
    pub(crate) inner: FootTarget,
}

#[pymethods]
impl PyFootTarget {
    #[new]
    #[pyo3(signature = (position, rotation = None, velocity = None, acceleration = None, *,
                        contact))]
    fn new(
        py: Python<'_>,
        position: &Bound<'_, PyAny>,
        rotation: Option<&Bound<'_, PyAny>>,
        velocity: Option<&Bound<'_, PyAny>>,
        acceleration: Option<&Bound<'_, PyAny>>,
        contact: bool,
    ) -> PyResult<Self> {
        Ok(Self {
            inner: FootTarget {
                placement: Se3 {
                    rot: self::rotation(py, rotation, "rotation")?,
                    trans: vec3(py, Some(position), "position")?,
                },
                velocity: motion(py, velocity, "velocity")?,
                acceleration: motion(py, acceleration, "acceleration")?,
                contact,
            },
        })
    }

    /// Sole-centre position, world [m], (3,).
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, self.inner.placement.trans.as_slice(), &[3])
    }
    /// Sole orientation, world, (3, 3).
    #[getter]
    fn rotation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &rows_of(&self.inner.placement.rot), &[3, 3])
    }
    /// [linear; angular] velocity [m/s, rad/s], (6,).
    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.inner.velocity.to_array(), &[6])
    }
    /// [linear; angular] classical acceleration [m/s², rad/s²], (6,).
    #[getter]
    fn acceleration<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.inner.acceleration.to_array(), &[6])
    }
    /// True while the foot stands (a contact constraint); False: a swing task.
    #[getter]
    fn contact(&self) -> bool {
        self.inner.contact
    }
    fn __repr__(&self) -> String {
        let p = self.inner.placement.trans;
        format!(
            "FootTarget(position=[{:.4}, {:.4}, {:.4}], contact={})",
            p.x,
            p.y,
            p.z,
            if self.inner.contact { "True" } else { "False" }
        )
    }
}

/// The targets of one controller tick: the pattern sample (COM and HAM with their rates), the
/// base orientation, angular velocity and acceleration (world), and both soles.
#[pyclass(module = "gzmp._gzmp", name = "Targets", frozen)]
#[derive(Clone)]
pub struct PyTargets {
    pub(crate) inner: Targets,
}

impl PyTargets {
    pub(crate) fn wrap(inner: Targets) -> Self {
        Self { inner }
    }
}

#[pymethods]
impl PyTargets {
    #[new]
    #[pyo3(signature = (*, com, left, right, com_velocity = None, com_acceleration = None,
                        ham = None, ham_rate = None, base_rotation = None,
                        base_angular_velocity = None, base_angular_acceleration = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        com: &Bound<'_, PyAny>,
        left: &PyFootTarget,
        right: &PyFootTarget,
        com_velocity: Option<&Bound<'_, PyAny>>,
        com_acceleration: Option<&Bound<'_, PyAny>>,
        ham: Option<&Bound<'_, PyAny>>,
        ham_rate: Option<&Bound<'_, PyAny>>,
        base_rotation: Option<&Bound<'_, PyAny>>,
        base_angular_velocity: Option<&Bound<'_, PyAny>>,
        base_angular_acceleration: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        Ok(Self {
            inner: Targets {
                com: [
                    vec3(py, Some(com), "com")?,
                    vec3(py, com_velocity, "com_velocity")?,
                    vec3(py, com_acceleration, "com_acceleration")?,
                ],
                ham: [vec2(py, ham, "ham")?, vec2(py, ham_rate, "ham_rate")?],
                base: (
                    rotation(py, base_rotation, "base_rotation")?,
                    vec3(py, base_angular_velocity, "base_angular_velocity")?,
                    vec3(py, base_angular_acceleration, "base_angular_acceleration")?,
                ),
                feet: [left.inner, right.inner],
            },
        })
    }

    /// COM position [m], (3,).
    #[getter]
    fn com<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, self.inner.com[0].as_slice(), &[3])
    }
    /// COM velocity [m/s], (3,).
    #[getter]
    fn com_velocity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, self.inner.com[1].as_slice(), &[3])
    }
    /// COM acceleration [m/s²], (3,).
    #[getter]
    fn com_acceleration<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, self.inner.com[2].as_slice(), &[3])
    }
    /// HAM about the COM (x, y) [kg·m²/s], (2,).
    #[getter]
    fn ham<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.inner.ham[0], &[2])
    }
    /// Its rate [N·m], (2,).
    #[getter]
    fn ham_rate<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.inner.ham[1], &[2])
    }
    /// Base orientation, world, (3, 3).
    #[getter]
    fn base_rotation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &rows_of(&self.inner.base.0), &[3, 3])
    }
    /// Base angular velocity, world [rad/s], (3,).
    #[getter]
    fn base_angular_velocity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, self.inner.base.1.as_slice(), &[3])
    }
    /// Base angular acceleration, world [rad/s²], (3,).
    #[getter]
    fn base_angular_acceleration<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, self.inner.base.2.as_slice(), &[3])
    }
    /// The left sole.
    #[getter]
    fn left(&self) -> PyFootTarget {
        PyFootTarget {
            inner: self.inner.feet[0],
        }
    }
    /// The right sole.
    #[getter]
    fn right(&self) -> PyFootTarget {
        PyFootTarget {
            inner: self.inner.feet[1],
        }
    }
    fn __repr__(&self) -> String {
        let c = self.inner.com[0];
        format!(
            "Targets(com=[{:.4}, {:.4}, {:.4}], left contact={}, right contact={})",
            c.x, c.y, c.z, self.inner.feet[0].contact, self.inner.feet[1].contact
        )
    }
}

/// What one controller tick computed.
#[pyclass(module = "gzmp._gzmp", name = "ControlOutput", frozen)]
pub struct PyControlOutput {
    inner: ControlOutput,
}

impl PyControlOutput {
    pub(crate) fn wrap(inner: ControlOutput) -> Self {
        Self { inner }
    }
}

#[pymethods]
impl PyControlOutput {
    /// Joint torques in `Model.joint_names` order [N·m], (n_joints,).
    #[getter]
    fn tau<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.inner.tau, &[self.inner.tau.len()])
    }
    /// The accelerations v̇ the torques realise, (nv,).
    #[getter]
    fn acceleration<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(
            py,
            &self.inner.acceleration,
            &[self.inner.acceleration.len()],
        )
    }
    /// Each foot's planned reaction (left, right): force, moment about the sole centre, world
    /// axes [N, N·m], (2, 6); zero for a swing foot.
    #[getter]
    fn wrenches<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let w: Vec<f64> = self
            .inner
            .wrenches
            .iter()
            .flat_map(|f| f.to_array())
            .collect();
        array(py, &w, &[2, 6])
    }
    /// The planned ZMP of the total reaction [m], (2,).
    #[getter]
    fn zmp<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.inner.zmp, &[2])
    }
    /// Measured COM [m], (3,).
    #[getter]
    fn com<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, self.inner.com.as_slice(), &[3])
    }
    /// Measured COM velocity [m/s], (3,).
    #[getter]
    fn com_velocity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, self.inner.com_velocity.as_slice(), &[3])
    }
    /// Measured HAM (x, y) [kg·m²/s], (2,).
    #[getter]
    fn ham<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.inner.ham, &[2])
    }
    /// COM tracking error, target − measured [m], (3,).
    #[getter]
    fn com_error<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, self.inner.errors.com.as_slice(), &[3])
    }
    /// HAM tracking error [kg·m²/s], (2,).
    #[getter]
    fn ham_error<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.inner.errors.ham, &[2])
    }
    /// Base orientation error log(R_d Rᵀ) [rad], (3,).
    #[getter]
    fn base_error<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, self.inner.errors.base.as_slice(), &[3])
    }
    /// Each sole's pose error (left, right): position [m], rotation vector [rad], (2, 6); zero
    /// for a stance foot.
    #[getter]
    fn foot_errors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let e: Vec<f64> = self.inner.errors.feet.iter().flatten().copied().collect();
        array(py, &e, &[2, 6])
    }
    /// Largest |base row| of the inverse dynamics with the planned wrenches [N, N·m].
    #[getter]
    fn base_residual(&self) -> f64 {
        self.inner.base_residual
    }
}

/// The pattern controller of `robot` (task-space inverse dynamics with contact); see
/// `gzmp._gzmp.pyi`.
#[pyclass(module = "gzmp._gzmp", name = "Controller", frozen)]
pub struct PyController {
    inner: Mutex<Controller>,
    robot: Arc<Robot>,
}

impl PyController {
    fn lock(&self, py: Python<'_>) -> PyResult<MutexGuard<'_, Controller>> {
        self.inner.try_lock().map_err(|e| match e {
            std::sync::TryLockError::Poisoned(_) => super::errors::raise_internal(
                py,
                "the controller was poisoned by a panic in another thread".into(),
            ),
            std::sync::TryLockError::WouldBlock => super::errors::in_use(py, "Controller"),
        })
    }
}

#[pymethods]
impl PyController {
    #[new]
    #[pyo3(signature = (robot, settings = None, *, dt = 1e-3))]
    fn new(
        py: Python<'_>,
        robot: &PyRobot,
        settings: Option<&Bound<'_, PyDict>>,
        dt: f64,
    ) -> PyResult<Self> {
        let settings = controller_settings(py, settings, dt)?;
        let robot = robot.shared();
        let controller = guarded(py, || Controller::new(&robot, settings))?;
        Ok(Self {
            inner: Mutex::new(controller),
            robot,
        })
    }

    /// Clears the integrals and takes `q` (nq) as the posture target.
    fn reset(&self, py: Python<'_>, q: &Bound<'_, PyAny>) -> PyResult<()> {
        let q = to_vector(py, q, "q", self.robot.model.nq)?;
        let mut c = self.lock(py)?;
        guarded(py, || c.reset(&q))
    }

    /// One tick: the joint torques (n_joints,) [N·m] realising `targets` at state (q, v).
    fn torques<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        targets: &PyTargets,
    ) -> PyResult<Bound<'py, PyAny>> {
        let model = &self.robot.model;
        let q = to_vector(py, q, "q", model.nq)?;
        let v = to_vector(py, v, "v", model.nv)?;
        let t = targets.inner;
        let mut c = self.lock(py)?;
        let controller = &mut *c;
        let tau = guarded_detached(py, move || {
            crate::dynamics::configuration::validate_configuration(controller.model(), &q, "q")?;
            controller.compute(&q, &v, &t).map(|o| o.tau.clone())
        })?;
        array(py, &tau, &[tau.len()])
    }

    /// The last tick's output.
    #[getter]
    fn output(&self, py: Python<'_>) -> PyResult<PyControlOutput> {
        Ok(PyControlOutput::wrap(self.lock(py)?.output().clone()))
    }

    /// The settings (as `gzmp.controller_defaults()`, with the period `dt`).
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.lock(py)?.settings().clone();
        let d = super::walk::settings_dict(py, &s)?;
        d.set_item("dt", s.dt)?;
        Ok(d)
    }

    /// Actuated joints, the order of `torques` (the model's `joint_names`).
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.robot.model.joint_names()
    }
}
