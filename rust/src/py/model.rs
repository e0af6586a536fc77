//! `gzmp.Model`: a rigid-body model with Pinocchio-style dynamics, per state or batched.

use std::sync::Arc;

use numpy::{PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};

use super::arrays::{shape_str, to_array, to_vector};
use super::errors::{guarded, guarded_detached, invalid, to_py};
use super::generator::array;
use crate::dynamics::aba::aba;
use crate::dynamics::batch::{batch_size, evaluate, BatchArg, DataPool};
use crate::dynamics::centroidal::{
    center_of_mass, centroidal_map, centroidal_map_dot_v, centroidal_momentum, com_velocity,
};
use crate::dynamics::configuration::{
    checked_configuration, difference, integrate, neutral, random_configuration, SplitMix64,
};
use crate::dynamics::crba::crba;
use crate::dynamics::kinematics::{
    accelerations, chain_placements, frame_classical_acceleration, frame_jacobian, frame_placement,
    frame_velocity, placements, velocities, Reference,
};
use crate::dynamics::reduce::{reduced, set_joint_values};
use crate::dynamics::rnea::{rnea, Gravity};
use crate::dynamics::spatial::{Force, V3};
use crate::dynamics::{
    model_from_urdf_file, model_from_urdf_str, Data, JointKind, Model, UrdfOptions,
};
use crate::error::{Error, Result};

/// Reads an argument of shape (len,) or (B, len).
fn state_arg(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str, len: usize) -> PyResult<BatchArg> {
    let a = to_array(py, obj, name)?;
    let batch = match a.shape.as_slice() {
        [n] if *n == len => None,
        [b, n] if *n == len => Some(*b),
        _ => {
            return Err(invalid(
                py,
                format!(
                    "{name} must have shape ({len},) or (B, {len}), got {}",
                    shape_str(&a.shape)
                ),
            ))
        }
    };
    Ok(BatchArg {
        data: a.data,
        batch,
        len,
    })
}

/// A rigid-body tree loaded from URDF (Pinocchio conventions: q = [pos, quat xyzw, joints],
/// v = [base linear, base angular in the base frame, joint rates]).
#[pyclass(module = "gzmp._gzmp", name = "Model", frozen)]
pub struct PyModel {
    model: Arc<Model>,
    pool: DataPool,
}

impl PyModel {
    /// The Rust model.
    pub fn inner(&self) -> &Model {
        &self.model
    }

    /// Wraps a model (e.g. a robot's reduced model) for Python.
    pub fn wrap(model: Model) -> Self {
        Self {
            model: Arc::new(model),
            pool: DataPool::default(),
        }
    }

    fn frame(&self, py: Python<'_>, name: &str) -> PyResult<usize> {
        self.model.frame_index(name).ok_or_else(|| {
            let names: Vec<&str> = self
                .model
                .frames
                .iter()
                .map(|f| f.name.as_str())
                .take(40)
                .collect();
            invalid(py, format!("unknown frame {name:?}; frames are {names:?}"))
        })
    }

    /// Runs `f` on every item of the batch and returns an array of shape `item_shape` or
    /// (B, *item_shape), written into `out` when given (else a new array). Batches of 8 or
    /// more items run with the GIL released; large ones are split across the CPU's cores
    /// (each item is computed alone, so results do not depend on the split).
    fn run<'py, F>(
        &self,
        py: Python<'py>,
        args: &[(&str, &BatchArg)],
        item_shape: &[usize],
        out: Option<&Bound<'py, PyAny>>,
        f: F,
    ) -> PyResult<Bound<'py, PyAny>>
    where
        F: Fn(&Model, &mut Data, &[&[f64]], &mut [f64]) -> Result<()> + Send + Sync,
    {
        let batch = guarded(py, || batch_size(args))?;
        let item_len: usize = item_shape.iter().product();
        let mut shape = Vec::with_capacity(item_shape.len() + 1);
        if let Some(b) = batch {
            shape.push(b);
        }
        shape.extend_from_slice(item_shape);
        match out.filter(|o| !o.is_none()) {
            Some(given) => {
                let given = given
                    .cast::<PyArrayDyn<f64>>()
                    .map_err(|_| invalid(py, "out must be a float64 numpy array".to_string()))?;
                if !given.is_c_contiguous() {
                    return Err(invalid(py, "out must be C-contiguous".to_string()));
                }
                if given.shape() != shape.as_slice() {
                    return Err(invalid(
                        py,
                        format!(
                            "out must have shape {}, got {}",
                            shape_str(&shape),
                            shape_str(given.shape())
                        ),
                    ));
                }
                let writeable: bool = given.getattr("flags")?.getattr("writeable")?.extract()?;
                if !writeable {
                    return Err(invalid(py, "out must be writeable".to_string()));
                }
                let mut view = given
                    .try_readwrite()
                    .map_err(|_| invalid(py, "out is already borrowed elsewhere".to_string()))?;
                let buffer = view.as_slice_mut().map_err(|_| {
                    invalid(py, "out must be C-contiguous and writeable".to_string())
                })?;
                self.fill(py, args, batch, item_len, buffer, &f)?;
                drop(view);
                Ok(given.clone().into_any())
            }
            None => {
                // A fresh C-contiguous array filled in place: one allocation, no copy.
                // SAFETY: the array is zeroed before anything reads it, and until it is
                // returned it is referenced only here, so the mutable slice cannot alias.
                let target = unsafe { PyArrayDyn::<f64>::new(py, numpy::IxDyn(&shape), false) };
                let buffer = unsafe { target.as_slice_mut() }.map_err(|_| {
                    invalid(py, "internal error: new array not contiguous".to_string())
                })?;
                buffer.fill(0.0);
                self.fill(py, args, batch, item_len, buffer, &f)?;
                Ok(target.into_any())
            }
        }
    }

    /// Computes every item into `buffer` (items × item_len) with [`evaluate`], the GIL
    /// released for batches of 8 items or more.
    fn fill<F>(
        &self,
        py: Python<'_>,
        args: &[(&str, &BatchArg)],
        batch: Option<usize>,
        item_len: usize,
        buffer: &mut [f64],
        f: &F,
    ) -> PyResult<()>
    where
        F: Fn(&Model, &mut Data, &[&[f64]], &mut [f64]) -> Result<()> + Send + Sync,
    {
        let model = &*self.model;
        let pool = &self.pool;
        let outcome = if batch.unwrap_or(1) < 8 {
            evaluate(model, pool, args, batch, item_len, buffer, f)
        } else {
            py.detach(|| evaluate(model, pool, args, batch, item_len, buffer, f))
        };
        outcome.map_err(|e| to_py(py, e))
    }

    fn f_ext(&self, py: Python<'_>, obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<BatchArg>> {
        let Some(obj) = obj.filter(|o| !o.is_none()) else {
            return Ok(None);
        };
        let n = self.model.bodies.len();
        let a = to_array(py, obj, "f_ext")?;
        let batch = match a.shape.as_slice() {
            [r, 6] if *r == n => None,
            [b, r, 6] if *r == n => Some(*b),
            _ => {
                return Err(invalid(
                    py,
                    format!(
                        "f_ext must have shape ({n}, 6) or (B, {n}, 6), got {}",
                        shape_str(&a.shape)
                    ),
                ))
            }
        };
        Ok(Some(BatchArg {
            data: a.data,
            batch,
            len: n * 6,
        }))
    }
}

fn forces(flat: &[f64]) -> Vec<Force> {
    flat.chunks_exact(6).map(Force::from_slice).collect()
}

fn reference(py: Python<'_>, name: &str) -> PyResult<Reference> {
    guarded(py, || Reference::parse(name))
}

fn gravity_vector(py: Python<'_>, g: Option<&Bound<'_, PyAny>>) -> PyResult<V3> {
    match g.filter(|o| !o.is_none()) {
        None => Ok(V3::new(0.0, 0.0, -crate::dynamics::STANDARD_GRAVITY)),
        Some(obj) => {
            let g = to_vector(py, obj, "gravity", 3)?;
            Ok(V3::new(g[0], g[1], g[2]))
        }
    }
}

/// `model` with `locked` joints fixed at `reference` (see `Model.reduced`); `model` itself
/// when nothing is locked.
fn lock(
    py: Python<'_>,
    model: Model,
    locked: Option<&Bound<'_, PyAny>>,
    reference: Option<&Bound<'_, PyAny>>,
) -> PyResult<Model> {
    let reference = reference.filter(|r| !r.is_none());
    let Some(locked) = locked.filter(|l| !l.is_none()) else {
        if reference.is_some() {
            return Err(invalid(
                py,
                "a reference configuration was given but no locked_joints".to_string(),
            ));
        }
        return Ok(model);
    };
    let (names, values): (Vec<String>, Vec<(String, f64)>) = if let Ok(map) =
        locked.cast::<PyDict>()
    {
        let mut values = Vec::new();
        for (k, v) in map.iter() {
            let name: String = k
                .extract()
                .map_err(|_| invalid(py, "locked_joints keys must be joint names".to_string()))?;
            let value: f64 = v
                .extract()
                .map_err(|_| invalid(py, format!("locked_joints[{name:?}] must be a number")))?;
            values.push((name, value));
        }
        (values.iter().map(|(n, _)| n.clone()).collect(), values)
    } else if locked.is_instance_of::<PyString>() {
        return Err(invalid(
            py,
            "locked_joints must be a list of joint names (or a dict name -> value), not a \
                 string"
                .to_string(),
        ));
    } else {
        let names: Vec<String> = locked.extract().map_err(|_| {
            invalid(
                py,
                "locked_joints must be a list of joint names or a dict name -> value".to_string(),
            )
        })?;
        (names, Vec::new())
    };
    let q = match reference {
        Some(r) => to_vector(py, r, "q_reference", model.nq)?,
        None => neutral(&model),
    };
    guarded_detached(py, move || {
        let mut q = q;
        set_joint_values(&model, &mut q, &values)?;
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        reduced(&model, &names, &q)
    })
}

/// Issues the loader's warnings as one `gzmp.ModelWarning` (a `UserWarning` when the Python
/// package is not importable), listing the first dozen.
fn warn_loaded(py: Python<'_>, source: &str, model: &Model) -> PyResult<()> {
    const SHOWN: usize = 12;
    let all = &model.warnings;
    if all.is_empty() {
        return Ok(());
    }
    let mut message = format!(
        "{source}: loaded with {} warning{} (Model.warnings lists them):",
        all.len(),
        if all.len() == 1 { "" } else { "s" }
    );
    for w in all.iter().take(SHOWN) {
        message.push_str("\n  ");
        message.push_str(w);
    }
    if all.len() > SHOWN {
        message.push_str(&format!("\n  … and {} more", all.len() - SHOWN));
    }
    let category = py
        .import("gzmp.errors")
        .and_then(|m| m.getattr("ModelWarning"))
        .unwrap_or_else(|_| py.get_type::<pyo3::exceptions::PyUserWarning>().into_any());
    let text = std::ffi::CString::new(message.replace('\0', " "))
        .map_err(|e| invalid(py, e.to_string()))?;
    PyErr::warn(py, &category, &text, 1)
}

#[pymethods]
impl PyModel {
    /// Loads a URDF file. `floating_base` gives the root link a free-flyer joint;
    /// `package_dirs` are searched for `package://` and relative mesh filenames (then
    /// `ROS_PACKAGE_PATH`, then the folders above the file); `strict` refuses questionable
    /// inertias instead of warning; `locked_joints` (names, or names → values) are fixed at
    /// their values in `reference` (full model's q, default neutral), as `reduced` does.
    #[staticmethod]
    #[pyo3(signature = (path, floating_base = true, gravity = None, *, package_dirs = None,
                        strict = false, locked_joints = None, reference = None))]
    #[allow(clippy::too_many_arguments)]
    fn from_urdf(
        py: Python<'_>,
        path: std::path::PathBuf,
        floating_base: bool,
        gravity: Option<&Bound<'_, PyAny>>,
        package_dirs: Option<Vec<std::path::PathBuf>>,
        strict: bool,
        locked_joints: Option<&Bound<'_, PyAny>>,
        reference: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let options = UrdfOptions {
            floating_base,
            gravity: gravity_vector(py, gravity)?,
            strict,
            package_dirs: package_dirs.unwrap_or_default(),
        };
        if !path.exists() {
            return Err(pyo3::exceptions::PyFileNotFoundError::new_err(format!(
                "URDF file not found: {}",
                path.display()
            )));
        }
        let source = path.display().to_string();
        let model = guarded_detached(py, move || model_from_urdf_file(&path, &options))?;
        let model = lock(py, model, locked_joints, reference)?;
        warn_loaded(py, &source, &model)?;
        Ok(Self::wrap(model))
    }

    /// Parses a URDF document given as text (options as `from_urdf`; relative mesh filenames
    /// are looked up in `package_dirs` only).
    #[staticmethod]
    #[pyo3(signature = (xml, floating_base = true, gravity = None, *, package_dirs = None,
                        strict = false, locked_joints = None, reference = None))]
    #[allow(clippy::too_many_arguments)]
    fn from_urdf_string(
        py: Python<'_>,
        xml: String,
        floating_base: bool,
        gravity: Option<&Bound<'_, PyAny>>,
        package_dirs: Option<Vec<std::path::PathBuf>>,
        strict: bool,
        locked_joints: Option<&Bound<'_, PyAny>>,
        reference: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let options = UrdfOptions {
            floating_base,
            gravity: gravity_vector(py, gravity)?,
            strict,
            package_dirs: package_dirs.unwrap_or_default(),
        };
        let model = guarded_detached(py, move || model_from_urdf_str(&xml, &options))?;
        let model = lock(py, model, locked_joints, reference)?;
        let source = format!("URDF {:?}", model.name);
        warn_loaded(py, &source, &model)?;
        Ok(Self::wrap(model))
    }

    /// The model with `locked_joints` fixed (Pinocchio's `buildReducedModel`): a list of joint
    /// names locked at their values in `q_reference` (the full model's q, (nq,); default
    /// neutral), or a mapping name → value (angle [rad] or offset [m]) written over it.
    /// Locked bodies are merged into their parents; frames and collision shapes are kept.
    #[pyo3(signature = (locked_joints, q_reference = None))]
    fn reduced(
        &self,
        py: Python<'_>,
        locked_joints: &Bound<'_, PyAny>,
        q_reference: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let model = lock(py, (*self.model).clone(), Some(locked_joints), q_reference)?;
        Ok(Self::wrap(model))
    }

    /// What the loader tolerated, one message each naming the link or joint: questionable
    /// inertias (point masses, semi-definite or round-off tensors — clamped —, triangle
    /// inequality, massless links with inertia), collision meshes not loaded, repeated
    /// elements. Also issued as one `gzmp.ModelWarning` when the model is loaded.
    #[getter]
    fn warnings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(py, &self.model.warnings)
    }

    /// Robot name from the URDF.
    #[getter]
    fn name(&self) -> String {
        self.model.name.clone()
    }
    /// Configuration size.
    #[getter]
    fn nq(&self) -> usize {
        self.model.nq
    }
    /// Velocity size.
    #[getter]
    fn nv(&self) -> usize {
        self.model.nv
    }
    /// Total mass [kg].
    #[getter]
    fn mass(&self) -> f64 {
        self.model.mass()
    }
    /// True when the root is a free flyer.
    #[getter]
    fn floating_base(&self) -> bool {
        self.model.floating_base()
    }
    /// Gravity in the world frame, (3,) [m/s²].
    #[getter]
    fn gravity_vector<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, self.model.gravity.as_slice(), &[3])
    }
    /// Moving joints in order, without the free-flyer root.
    #[getter]
    fn joint_names<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(py, self.model.joint_names())
    }
    /// Bodies in order (the rows of `f_ext`), named by their first URDF link.
    #[getter]
    fn body_names<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(py, self.model.bodies.iter().map(|b| b.link_name.clone()))
    }
    /// Parent of each body as an index into `body_names` (−1 for the root): the kinematic
    /// tree, e.g. for drawing the links between body origins.
    #[getter]
    fn body_parents<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(
            py,
            self.model
                .bodies
                .iter()
                .map(|b| b.parent.map_or(-1, |p| p as i64)),
        )
    }
    /// Body each frame is attached to, as an index into `body_names` (−1: the world, for a
    /// fixed-base model's root link).
    #[getter]
    fn frame_bodies<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(
            py,
            self.model
                .frames
                .iter()
                .map(|f| f.body.map_or(-1, |b| b as i64)),
        )
    }
    /// Every URDF link, usable as a frame name.
    #[getter]
    fn frame_names<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(py, self.model.frames.iter().map(|f| f.name.clone()))
    }
    /// Lower position limits of the moving joints, (n_joints,) (−inf when absent).
    #[getter]
    fn lower_limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v: Vec<f64> = self
            .model
            .bodies
            .iter()
            .filter(|b| b.kind != JointKind::FreeFlyer)
            .map(|b| b.lower)
            .collect();
        array(py, &v, &[v.len()])
    }
    /// Upper position limits of the moving joints, (n_joints,) (inf when absent).
    #[getter]
    fn upper_limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v: Vec<f64> = self
            .model
            .bodies
            .iter()
            .filter(|b| b.kind != JointKind::FreeFlyer)
            .map(|b| b.upper)
            .collect();
        array(py, &v, &[v.len()])
    }
    /// Effort limits of the moving joints, (n_joints,) [N·m or N] (inf when absent).
    #[getter]
    /// Reflected rotor inertia of each joint, (n_joints,) [kg·m² or kg] (0: none).
    fn armature<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let a: Vec<f64> = self
            .model
            .bodies
            .iter()
            .filter(|b| b.kind != JointKind::FreeFlyer)
            .map(|b| b.armature)
            .collect();
        array(py, &a, &[a.len()])
    }
    #[getter]
    fn effort_limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v: Vec<f64> = self
            .model
            .bodies
            .iter()
            .filter(|b| b.kind != JointKind::FreeFlyer)
            .map(|b| b.effort)
            .collect();
        array(py, &v, &[v.len()])
    }

    /// The neutral configuration, (nq,).
    fn neutral<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let q = neutral(&self.model);
        array(py, &q, &[q.len()])
    }

    /// A random configuration within the joint limits (seeded when `seed` is given), (nq,).
    #[pyo3(signature = (seed = None))]
    fn random_configuration<'py>(
        &self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let seed = seed.unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos() as u64)
        });
        let q = random_configuration(&self.model, &mut SplitMix64::new(seed));
        array(py, &q, &[q.len()])
    }

    /// q ⊕ v·dt on the configuration manifold, (nq,) or (B, nq).
    #[pyo3(signature = (q, v, dt = 1.0, *, out = None))]
    fn integrate<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        dt: f64,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if !dt.is_finite() {
            return Err(invalid(py, format!("dt must be finite, got {dt}")));
        }
        let (m, n) = (self.model.nq, self.model.nv);
        let (q, v) = (state_arg(py, q, "q", m)?, state_arg(py, v, "v", n)?);
        self.run(
            py,
            &[("q", &q), ("v", &v)],
            &[m],
            out,
            move |model, _, x, o| {
                let q = checked_configuration(model, x[0], "q")?;
                integrate(model, &q, x[1], dt, o);
                Ok(())
            },
        )
    }

    /// The tangent v with q0 ⊕ v = q1, (nv,) or (B, nv).
    #[pyo3(signature = (q0, q1, *, out = None))]
    fn difference<'py>(
        &self,
        py: Python<'py>,
        q0: &Bound<'py, PyAny>,
        q1: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let m = self.model.nq;
        let (a, b) = (state_arg(py, q0, "q0", m)?, state_arg(py, q1, "q1", m)?);
        self.run(
            py,
            &[("q0", &a), ("q1", &b)],
            &[self.model.nv],
            out,
            |model, _, x, o| {
                let q0 = checked_configuration(model, x[0], "q0")?;
                let q1 = checked_configuration(model, x[1], "q1")?;
                difference(model, &q0, &q1, o);
                Ok(())
            },
        )
    }

    /// Inverse dynamics τ = M a + C v + g − Σ Jᵀ f_ext, (nv,) or (B, nv). `f_ext`: wrenches
    /// [force; torque] per body in the body frame, (n_bodies, 6).
    #[pyo3(signature = (q, v, a, f_ext = None, *, out = None))]
    fn rnea<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        a: &Bound<'py, PyAny>,
        f_ext: Option<&Bound<'py, PyAny>>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (m, n) = (self.model.nq, self.model.nv);
        let (q, v, a) = (
            state_arg(py, q, "q", m)?,
            state_arg(py, v, "v", n)?,
            state_arg(py, a, "a", n)?,
        );
        let fe = self.f_ext(py, f_ext)?;
        let empty = BatchArg {
            data: Vec::new(),
            batch: None,
            len: 0,
        };
        let fe_arg = fe.as_ref().unwrap_or(&empty);
        let has_ext = fe.is_some();
        self.run(
            py,
            &[("q", &q), ("v", &v), ("a", &a), ("f_ext", fe_arg)],
            &[n],
            out,
            move |model, d, x, o| {
                let q = checked_configuration(model, x[0], "q")?;
                let ext = has_ext.then(|| forces(x[3]));
                rnea(model, d, &q, x[1], x[2], ext.as_deref(), Gravity::Included);
                o.copy_from_slice(&d.out);
                Ok(())
            },
        )
    }

    /// Forward dynamics q̈ = M⁻¹ (τ − C v − g + Σ Jᵀ f_ext), (nv,) or (B, nv).
    #[pyo3(signature = (q, v, tau, f_ext = None, *, out = None))]
    fn aba<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        f_ext: Option<&Bound<'py, PyAny>>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (m, n) = (self.model.nq, self.model.nv);
        let (q, v, t) = (
            state_arg(py, q, "q", m)?,
            state_arg(py, v, "v", n)?,
            state_arg(py, tau, "tau", n)?,
        );
        let fe = self.f_ext(py, f_ext)?;
        let empty = BatchArg {
            data: Vec::new(),
            batch: None,
            len: 0,
        };
        let fe_arg = fe.as_ref().unwrap_or(&empty);
        let has_ext = fe.is_some();
        self.run(
            py,
            &[("q", &q), ("v", &v), ("tau", &t), ("f_ext", fe_arg)],
            &[n],
            out,
            move |model, d, x, o| {
                let q = checked_configuration(model, x[0], "q")?;
                let ext = has_ext.then(|| forces(x[3]));
                aba(model, d, &q, x[1], x[2], ext.as_deref())?;
                o.copy_from_slice(&d.out);
                Ok(())
            },
        )
    }

    /// Joint-space mass matrix M(q), (nv, nv) or (B, nv, nv).
    #[pyo3(signature = (q, *, out = None))]
    fn crba<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.model.nv;
        let q = state_arg(py, q, "q", self.model.nq)?;
        self.run(py, &[("q", &q)], &[n, n], out, |model, d, x, o| {
            let q = checked_configuration(model, x[0], "q")?;
            crba(model, d, &q, o);
            Ok(())
        })
    }

    /// Nonlinear effects C(q, v) v + g(q), (nv,) or (B, nv).
    #[pyo3(signature = (q, v, *, out = None))]
    fn nonlinear_effects<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (m, n) = (self.model.nq, self.model.nv);
        let (q, v) = (state_arg(py, q, "q", m)?, state_arg(py, v, "v", n)?);
        self.run(
            py,
            &[("q", &q), ("v", &v)],
            &[n],
            out,
            move |model, d, x, o| {
                let q = checked_configuration(model, x[0], "q")?;
                let zero = vec![0.0; model.nv];
                rnea(model, d, &q, x[1], &zero, None, Gravity::Included);
                o.copy_from_slice(&d.out);
                Ok(())
            },
        )
    }

    /// Generalized gravity g(q), (nv,) or (B, nv).
    #[pyo3(signature = (q, *, out = None))]
    fn gravity<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let q = state_arg(py, q, "q", self.model.nq)?;
        self.run(py, &[("q", &q)], &[self.model.nv], out, |model, d, x, o| {
            let q = checked_configuration(model, x[0], "q")?;
            let zero = vec![0.0; model.nv];
            rnea(model, d, &q, &zero, &zero, None, Gravity::Included);
            o.copy_from_slice(&d.out);
            Ok(())
        })
    }

    /// Centre of mass in the world frame, (3,) or (B, 3) [m].
    #[pyo3(signature = (q, *, out = None))]
    fn center_of_mass<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let q = state_arg(py, q, "q", self.model.nq)?;
        self.run(py, &[("q", &q)], &[3], out, |model, d, x, o| {
            let q = checked_configuration(model, x[0], "q")?;
            placements(model, d, &q);
            o.copy_from_slice(center_of_mass(model, d).as_slice());
            Ok(())
        })
    }

    /// COM velocity, (3,) or (B, 3) [m/s].
    #[pyo3(signature = (q, v, *, out = None))]
    fn com_velocity<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (q, v) = (
            state_arg(py, q, "q", self.model.nq)?,
            state_arg(py, v, "v", self.model.nv)?,
        );
        self.run(py, &[("q", &q), ("v", &v)], &[3], out, |model, d, x, o| {
            let q = checked_configuration(model, x[0], "q")?;
            velocities(model, d, &q, x[1]);
            o.copy_from_slice(com_velocity(model, d).as_slice());
            Ok(())
        })
    }

    /// COM Jacobian J_c (ċ = J_c v), (3, nv) or (B, 3, nv).
    #[pyo3(signature = (q, *, out = None))]
    fn com_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.model.nv;
        let q = state_arg(py, q, "q", self.model.nq)?;
        self.run(py, &[("q", &q)], &[3, n], out, move |model, d, x, o| {
            let q = checked_configuration(model, x[0], "q")?;
            let mut ag = vec![0.0; 6 * n];
            centroidal_map(model, d, &q, &mut ag);
            let mass = model.mass();
            if mass.is_nan() || mass <= 0.0 {
                return Err(Error::InvalidArgument(
                    "the COM Jacobian of a massless model is undefined".into(),
                ));
            }
            for (dst, src) in o.iter_mut().zip(&ag[..3 * n]) {
                *dst = src / mass;
            }
            Ok(())
        })
    }

    /// Centroidal momentum h = [linear; angular about the COM], world axes, (6,) or (B, 6).
    #[pyo3(signature = (q, v, *, out = None))]
    fn centroidal_momentum<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (q, v) = (
            state_arg(py, q, "q", self.model.nq)?,
            state_arg(py, v, "v", self.model.nv)?,
        );
        self.run(py, &[("q", &q), ("v", &v)], &[6], out, |model, d, x, o| {
            let q = checked_configuration(model, x[0], "q")?;
            velocities(model, d, &q, x[1]);
            o.copy_from_slice(&centroidal_momentum(model, d).0.to_array());
            Ok(())
        })
    }

    /// Centroidal momentum matrix A_g (h = A_g v), (6, nv) or (B, 6, nv).
    #[pyo3(signature = (q, *, out = None))]
    fn centroidal_map<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let q = state_arg(py, q, "q", self.model.nq)?;
        self.run(
            py,
            &[("q", &q)],
            &[6, self.model.nv],
            out,
            |model, d, x, o| {
                let q = checked_configuration(model, x[0], "q")?;
                centroidal_map(model, d, &q, o);
                Ok(())
            },
        )
    }

    /// Ȧ_g v: the rate of h at velocity v and zero acceleration, (6,) or (B, 6).
    #[pyo3(signature = (q, v, *, out = None))]
    fn centroidal_map_dot_v<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (q, v) = (
            state_arg(py, q, "q", self.model.nq)?,
            state_arg(py, v, "v", self.model.nv)?,
        );
        self.run(py, &[("q", &q), ("v", &v)], &[6], out, |model, d, x, o| {
            let q = checked_configuration(model, x[0], "q")?;
            o.copy_from_slice(&centroidal_map_dot_v(model, d, &q, x[1]).to_array());
            Ok(())
        })
    }

    /// Placement of frame `name` in the world, 4×4 homogeneous, (4, 4) or (B, 4, 4).
    #[pyo3(signature = (q, name, *, out = None))]
    fn frame_placement<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        name: &str,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let fid = self.frame(py, name)?;
        let q = state_arg(py, q, "q", self.model.nq)?;
        self.run(py, &[("q", &q)], &[4, 4], out, move |model, d, x, o| {
            let q = checked_configuration(model, x[0], "q")?;
            match model.frames[fid].body {
                Some(b) => chain_placements(model, d, &q, b),
                None => placements(model, d, &q),
            }
            o.copy_from_slice(&frame_placement(model, d, fid).to_homogeneous());
            Ok(())
        })
    }

    /// Spatial velocity [linear; angular] of frame `name` in `reference`, (6,) or (B, 6).
    #[pyo3(signature = (q, v, name, reference = "local_world_aligned", *, out = None))]
    fn frame_velocity<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        name: &str,
        reference: &str,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (fid, rf) = (self.frame(py, name)?, self::reference(py, reference)?);
        let (q, v) = (
            state_arg(py, q, "q", self.model.nq)?,
            state_arg(py, v, "v", self.model.nv)?,
        );
        self.run(
            py,
            &[("q", &q), ("v", &v)],
            &[6],
            out,
            move |model, d, x, o| {
                let q = checked_configuration(model, x[0], "q")?;
                velocities(model, d, &q, x[1]);
                o.copy_from_slice(&frame_velocity(model, d, fid, rf).to_array());
                Ok(())
            },
        )
    }

    /// Frame Jacobian (6, nv) or (B, 6, nv) in `reference` ("local", "local_world_aligned",
    /// "world").
    #[pyo3(signature = (q, name, reference = "local_world_aligned", *, out = None))]
    fn frame_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        name: &str,
        reference: &str,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (fid, rf) = (self.frame(py, name)?, self::reference(py, reference)?);
        let q = state_arg(py, q, "q", self.model.nq)?;
        self.run(
            py,
            &[("q", &q)],
            &[6, self.model.nv],
            out,
            move |model, d, x, o| {
                let q = checked_configuration(model, x[0], "q")?;
                placements(model, d, &q);
                frame_jacobian(model, d, fid, rf, o);
                Ok(())
            },
        )
    }

    /// Classical acceleration of frame `name` for (q, v, a) in `reference` — with a = 0 this
    /// is J̇ v (linear part classical: ω × v added), (6,) or (B, 6).
    #[pyo3(signature = (q, v, a, name, reference = "local_world_aligned", *, out = None))]
    #[allow(clippy::too_many_arguments)]
    fn frame_classical_acceleration<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        a: &Bound<'py, PyAny>,
        name: &str,
        reference: &str,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (fid, rf) = (self.frame(py, name)?, self::reference(py, reference)?);
        let (m, n) = (self.model.nq, self.model.nv);
        let (q, v, a) = (
            state_arg(py, q, "q", m)?,
            state_arg(py, v, "v", n)?,
            state_arg(py, a, "a", n)?,
        );
        self.run(
            py,
            &[("q", &q), ("v", &v), ("a", &a)],
            &[6],
            out,
            move |model, d, x, o| {
                let q = checked_configuration(model, x[0], "q")?;
                accelerations(model, d, &q, x[1], x[2]);
                o.copy_from_slice(&frame_classical_acceleration(model, d, fid, rf).to_array());
                Ok(())
            },
        )
    }

    fn __repr__(&self) -> String {
        format!(
            "Model(name={:?}, nq={}, nv={}, bodies={}, mass={:.4}, floating_base={})",
            self.model.name,
            self.model.nq,
            self.model.nv,
            self.model.bodies.len(),
            self.model.mass(),
            self.model.floating_base()
        )
    }
}
