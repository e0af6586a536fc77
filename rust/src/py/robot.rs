//! `gzmp.Robot`: a model plus what a walk needs (soles, base, posture, locked joints).

use std::sync::Arc;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::arrays::{to_array, to_vector};
use super::errors::{guarded, invalid};
use super::generator::array;
use super::model::PyModel;
use crate::dynamics::spatial::V3;
use crate::robot::{PostureSource, Robot, RobotDescription};

/// A robot ready to walk: its model (reduced by the locked joints, with a frame at each sole
/// centre) and its soles, base, posture and stance geometry.
#[pyclass(module = "gzmp._gzmp", name = "Robot", frozen)]
pub struct PyRobot {
    robot: Arc<Robot>,
    model: Py<PyModel>,
}

impl PyRobot {
    /// The Rust robot.
    pub fn inner(&self) -> &Robot {
        &self.robot
    }

    /// A shared handle on it.
    pub fn shared(&self) -> Arc<Robot> {
        self.robot.clone()
    }
}

/// A leg's joints and their roles, hip first.
type LegRoles = Vec<(String, &'static str)>;

/// `sole_offset`: None, one (3,) offset for both soles, or (2, 3) for (left, right).
fn sole_offsets(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<[V3; 2]>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let a = to_array(py, obj, "sole_offset")?;
    match a.shape.as_slice() {
        [3] => Ok(Some([V3::from_column_slice(&a.data); 2])),
        [2, 3] => Ok(Some([
            V3::from_column_slice(&a.data[..3]),
            V3::from_column_slice(&a.data[3..]),
        ])),
        _ => Err(invalid(
            py,
            format!(
                "sole_offset must be a (3,) offset [m] for both soles or (2, 3) for (left, \
                 right), got shape {:?}",
                a.shape
            ),
        )),
    }
}

/// Resolves a file name as the URDF loader resolves meshes: `package://NAME/…` through
/// `package_dirs`, then `ROS_PACKAGE_PATH`; `file://` and plain paths as they are. Raises
/// `InvalidArgumentError` saying where it looked.
#[pyfunction(name = "resolve_path")]
#[pyo3(signature = (filename, package_dirs = None))]
pub fn py_resolve_path(
    py: Python<'_>,
    filename: &str,
    package_dirs: Option<Vec<std::path::PathBuf>>,
) -> PyResult<std::path::PathBuf> {
    let dirs = crate::dynamics::urdf::mesh::package_dirs(&package_dirs.unwrap_or_default());
    crate::dynamics::urdf::mesh::resolve(filename, None, &dirs)
        .map_err(|why| invalid(py, format!("{filename}: {why}")))
}

#[pymethods]
impl PyRobot {
    /// Resolves the names on `model` (a floating-base gzmp.Model); see `gzmp._gzmp.pyi`.
    #[new]
    #[pyo3(signature = (model, *, left_foot, right_foot, sole_size = None, sole_offset = None,
                        base = None, posture = None, locked_joints = None, com_height = None,
                        armature = 0.0, joint_armature = None, name = None, reference = None,
                        sole_forward = 0.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        model: &PyModel,
        left_foot: String,
        right_foot: String,
        sole_size: Option<&Bound<'_, PyAny>>,
        sole_offset: Option<&Bound<'_, PyAny>>,
        base: Option<String>,
        posture: Option<&Bound<'_, PyDict>>,
        locked_joints: Option<Vec<String>>,
        com_height: Option<f64>,
        armature: f64,
        joint_armature: Option<&Bound<'_, PyDict>>,
        name: Option<String>,
        reference: Option<&Bound<'_, PyAny>>,
        sole_forward: f64,
    ) -> PyResult<Self> {
        let size = match sole_size.filter(|s| !s.is_none()) {
            Some(s) => {
                let v = to_vector(py, s, "sole_size", 2)?;
                Some([v[0], v[1]])
            }
            None => None,
        };
        let reference = match reference.filter(|r| !r.is_none()) {
            Some(r) => Some(to_vector(py, r, "reference", model.inner().nq)?),
            None => None,
        };
        let by_joint =
            |table: Option<&Bound<'_, PyDict>>, what: &str| -> PyResult<Vec<(String, f64)>> {
                let mut out = Vec::new();
                for (k, v) in table.into_iter().flat_map(|t| t.iter()) {
                    let k: String = k
                        .extract()
                        .map_err(|_| invalid(py, format!("{what} keys must be joint names")))?;
                    let v: f64 = v
                        .extract()
                        .map_err(|_| invalid(py, format!("{what}[{k:?}] must be a number")))?;
                    out.push((k, v));
                }
                Ok(out)
            };
        let joints = by_joint(posture, "posture")?;
        let description = RobotDescription {
            name,
            left_foot,
            right_foot,
            sole_offset: sole_offsets(py, sole_offset)?,
            sole_size: size,
            sole_forward,
            base,
            reference,
            posture: joints,
            locked_joints: locked_joints.unwrap_or_default(),
            com_height,
            armature,
            joint_armature: by_joint(joint_armature, "joint_armature")?,
        };
        let robot = guarded(py, || Ok(Robot::new(model.inner(), &description)?))?;
        let model = Py::new(py, PyModel::wrap(robot.model.clone()))?;
        Ok(Self {
            robot: Arc::new(robot),
            model,
        })
    }

    /// Label.
    #[getter]
    fn name(&self) -> String {
        self.robot.name.clone()
    }

    /// The model walked: reduced by the locked joints, with the sole-centre frames.
    #[getter]
    fn model(&self, py: Python<'_>) -> Py<PyModel> {
        self.model.clone_ref(py)
    }

    /// Total mass [kg].
    #[getter]
    fn mass(&self) -> f64 {
        self.robot.mass()
    }

    /// Gravity's magnitude [m/s²].
    #[getter]
    fn gravity(&self) -> f64 {
        self.robot.gravity()
    }

    /// Names of the left and right sole-centre frames (in `model`).
    #[getter]
    fn sole_frames(&self) -> (String, String) {
        let f = |i: usize| {
            self.robot.model.frames[self.robot.soles[i].frame]
                .name
                .clone()
        };
        (f(0), f(1))
    }

    /// The links (or frames) the description named as feet, (left, right).
    #[getter]
    fn feet(&self) -> (String, String) {
        (
            self.robot.soles[0].link.clone(),
            self.robot.soles[1].link.clone(),
        )
    }

    /// The links of the bodies the feet move with (their URDF collision shapes are the feet's),
    /// (left, right).
    #[getter]
    fn foot_links(&self) -> (String, String) {
        let m = &self.robot.model;
        let l = |i: usize| m.bodies[self.robot.soles[i].body].link_name.clone();
        (l(0), l(1))
    }

    /// Sole box (length, width) [m] (given, or derived from the feet's collision geometry).
    #[getter]
    fn sole_size(&self) -> (f64, f64) {
        let s = self.robot.soles[0].size;
        (s[0], s[1])
    }

    /// The sole centres in the named foot frames, ((3,), (3,)) for (left, right) [m].
    #[getter]
    fn sole_offset(&self) -> ([f64; 3], [f64; 3]) {
        let r = &self.robot;
        let offset = |i: usize| {
            let named = r
                .model
                .frame_index(&r.soles[i].link)
                .unwrap_or(r.soles[i].frame);
            let (a, b) = (&r.model.frames[named], &r.model.frames[r.soles[i].frame]);
            let t = a.placement.inverse().compose(&b.placement).trans;
            [t.x, t.y, t.z]
        };
        (offset(0), offset(1))
    }

    /// The base frame's name.
    #[getter]
    fn base(&self) -> String {
        self.robot.model.frames[self.robot.base].name.clone()
    }

    /// The link of the base frame's body (pushes and the disturbance act on it).
    #[getter]
    fn base_link(&self) -> String {
        self.robot.model.bodies[self.robot.base_body]
            .link_name
            .clone()
    }

    /// Nominal configuration (nq): base at the origin, upright; joints at the posture.
    #[getter]
    fn posture<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.robot.posture, &[self.robot.model.nq])
    }

    /// The locked joints and their values, {name: value}.
    #[getter]
    fn locked_joints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in &self.robot.locked {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// COM height above the soles for walking [m] (given, or that of the nominal stance).
    #[getter]
    fn com_height(&self) -> f64 {
        self.robot.com_height
    }

    /// COM height above the soles at the nominal posture [m].
    #[getter]
    fn nominal_com_height(&self) -> f64 {
        self.robot.nominal_com_height
    }

    /// Lateral distance between the sole centres at the nominal posture [m].
    #[getter]
    fn step_width(&self) -> f64 {
        self.robot.step_width
    }

    /// Height of the hip above the sole with straight legs [m].
    #[getter]
    fn leg_length(&self) -> f64 {
        self.robot.leg_length
    }

    /// COM height above the soles with straight legs [m].
    #[getter]
    fn straight_com_height(&self) -> f64 {
        self.robot.straight_com_height
    }

    /// Where the posture came from: "given" (joint values of the description), "reference"
    /// (a reference configuration, e.g. the SRDF's) or "crouch" (solved: none was given).
    #[getter]
    fn posture_source(&self) -> &'static str {
        match self.robot.posture_source {
            PostureSource::Given => "given",
            PostureSource::Reference => "reference",
            PostureSource::Crouch => "crouch",
        }
    }

    /// The legs, (left, right): each a list of (joint name, role), hip first; roles are
    /// "hip yaw", "hip roll", "hip pitch", "knee", "ankle pitch", "ankle roll", "leg joint".
    #[getter]
    fn legs(&self) -> (LegRoles, LegRoles) {
        let leg = |i: usize| {
            self.robot.legs[i]
                .joints
                .iter()
                .map(|j| (j.name.clone(), j.role.label()))
                .collect()
        };
        (leg(0), leg(1))
    }

    /// What was derived or tolerated building the robot (the crouch, clamped values).
    #[getter]
    fn notes(&self) -> Vec<String> {
        self.robot.notes.clone()
    }

    /// The default walk for steps of `single_support` + `double_support` [s]: a dict with
    /// `stride`, `step_width` and `swing_height` [m], checked on the key poses of a walk
    /// (`gzmp.robots` docs); raises `InvalidArgumentError` naming the setting to change when
    /// no stride reaches.
    #[pyo3(signature = (single_support = 0.85, double_support = 0.15))]
    fn default_gait<'py>(
        &self,
        py: Python<'py>,
        single_support: f64,
        double_support: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let valid = single_support.is_finite()
            && single_support > 0.0
            && double_support.is_finite()
            && double_support >= 0.0;
        if !valid {
            return Err(invalid(
                py,
                format!(
                    "single_support must be > 0 and double_support >= 0 [s], got \
                     {single_support} and {double_support}"
                ),
            ));
        }
        let robot = self.robot.clone();
        let gait = super::errors::guarded_detached(py, move || {
            robot
                .default_gait(single_support, double_support)
                .map_err(|e| crate::error::Error::InvalidArgument(e.to_string()))
        })?;
        let d = PyDict::new(py);
        d.set_item("stride", gait.stride)?;
        d.set_item("step_width", gait.step_width)?;
        d.set_item("swing_height", gait.swing_height)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let r = &self.robot;
        format!(
            "Robot({:?}, nv={}, mass={:.3} kg, soles={:?}, base={:?}, com_height={:.3} m)",
            r.name,
            r.model.nv,
            r.mass(),
            self.sole_frames(),
            self.base(),
            r.com_height
        )
    }
}
