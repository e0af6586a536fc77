//! `gzmp.Generator` and `gzmp.Gains`.

use std::sync::{Arc, Mutex, MutexGuard};

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyList;
use pyo3::Borrowed;

use super::arrays::{to_point, to_points, to_vector, to_weight};
use super::errors::{guarded, guarded_detached, invalid};
use super::trajectory::{PyPatternSample, PyTrajectory};
use crate::pattern::{run, GeneratorConfig, ModelKind, OnlineState, PreviewGains};

/// A row-major buffer as a numpy array of `shape`.
pub fn array<'py>(py: Python<'py>, data: &[f64], shape: &[usize]) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyArray1::from_slice(py, data).reshape(shape)?.into_any())
}

/// Reads an integer argument into `usize`, naming it when it is negative or not an integer.
fn to_count(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<usize> {
    if obj.is_instance_of::<pyo3::types::PyBool>() {
        return Err(invalid(
            py,
            format!("{name} must be an integer, got a bool"),
        ));
    }
    let value: i128 = obj.extract().map_err(|_| {
        invalid(
            py,
            format!("{name} must be an integer, got {}", describe(obj)),
        )
    })?;
    usize::try_from(value).map_err(|_| {
        if value < 0 {
            invalid(py, format!("{name} must be ≥ 0, got {value}"))
        } else {
            invalid(py, format!("{name} = {value} is too large"))
        }
    })
}

/// The `preview_steps` argument: omitted (two 1 s steps), `None` (infinite preview) or a
/// value to check as a count.
enum PreviewArg<'py> {
    Omitted,
    Infinite,
    Value(Bound<'py, PyAny>),
}

impl<'a, 'py> FromPyObject<'a, 'py> for PreviewArg<'py> {
    type Error = std::convert::Infallible;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> Result<Self, Self::Error> {
        Ok(if obj.is_none() {
            Self::Infinite
        } else {
            Self::Value(obj.to_owned())
        })
    }
}

fn describe(obj: &Bound<'_, PyAny>) -> String {
    obj.repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "an unprintable object".into())
}

/// `N_L` as Python prints it: the count, or None for an infinite preview.
fn steps_repr(steps: Option<usize>) -> String {
    steps.map_or_else(|| "None".into(), |n| n.to_string())
}

/// Solved gains of a generator: Riccati solution, feedback and preview gains.
#[pyclass(module = "gzmp._gzmp", name = "Gains", frozen)]
pub struct PyGains {
    gains: Arc<PreviewGains>,
}

#[pymethods]
impl PyGains {
    /// Riccati solution P̃ of the augmented system, (2 + nx, 2 + nx).
    #[getter]
    fn riccati<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let n = 2 + self.gains.nx;
        array(py, &self.gains.riccati, &[n, n])
    }
    /// Integral gain K_e on the ZMP error sum, (nu, 2).
    #[getter]
    fn k_e<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.gains.k_e, &[self.gains.nu, 2])
    }
    /// State feedback gain K_x, (nu, nx).
    #[getter]
    fn k_x<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.gains.k_x, &[self.gains.nu, self.gains.nx])
    }
    /// Preview gains G(1..n), (n, nu, 2); G(1) = −K_e. n = N_L; for an infinite preview n is
    /// where the rest of the sequence falls below 2⁻⁵⁶ of the whole, and G(n) carries that rest.
    #[getter]
    fn preview<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let kernel = self.gains.kernel();
        array(py, &kernel.preview, &[kernel.steps, self.gains.nu, 2])
    }
    /// Pattern system matrix A, (nx, nx).
    #[getter]
    fn a<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.gains.a, &[self.gains.nx, self.gains.nx])
    }
    /// Pattern input matrix B, (nx, nu).
    #[getter]
    fn b<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.gains.b, &[self.gains.nx, self.gains.nu])
    }
    /// Output (ZMP) matrix C, (2, nx).
    #[getter]
    fn c<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.gains.c, &[2, self.gains.nx])
    }
    /// Relative Riccati residual ‖F(P̃) − P̃‖_F / ‖P̃‖_F.
    #[getter]
    fn residual(&self) -> f64 {
        self.gains.residual
    }
    /// Spectral radius of the augmented closed loop Ã − B̃K̃ (< 1).
    #[getter]
    fn spectral_radius(&self) -> f64 {
        self.gains.spectral_radius()
    }
    /// Riccati iterations taken (doubling plus Newton steps).
    #[getter]
    fn iterations(&self) -> usize {
        self.gains.iterations
    }
    fn __repr__(&self) -> String {
        format!(
            "Gains(model={:?}, preview_steps={}, residual={:.2e}, spectral_radius={:.6})",
            self.gains.config.model.name(),
            steps_repr(self.gains.preview_steps()),
            self.gains.residual,
            self.gains.spectral_radius()
        )
    }
}

/// ZMP preview-control pattern generator (Kajita's table-cart or Park & Youm's general model).
///
/// `model="table_cart"`: Kajita's cart model, state X = (r, ṙ, r̈), input jerk.
/// `model="general"`: Park & Youm's model, X = (r, ṙ, H, r̈, Ḣ), input (jerk, Ḧ), output
/// p = r − (z_c/g) r̈ + S Ḣ/(M g). Every block is 2-D (x, y); SI units.
///
/// Arguments: `dt` [s] sampling period, `com_height` z_c [m], `mass` M [kg] (the robot's;
/// required by the general model), `gravity` g
/// [m/s²], `preview_steps` N_L (default round(2 s / dt), two 1 s walking steps; `None`: infinite
/// preview, the reference held at its last value).
/// Weights: `q_e` on the ZMP error (scalar or (2, 2), default I), `r` on the input increment
/// (scalar or (nu, nu), default 1e-6 I), `lambda_h` for the paper's Q_x = diag{0, 0, λ_H I, 0, 0}
/// or a full `q_x` (nx, nx). Gains are solved once per configuration and cached.
///
/// Batch: `run(zmp_ref (N, 2))` → `Trajectory`. Online (1 kHz loops): `reset`, `push`,
/// `replace`, `truncate`, then `step(measured_zmp=None)` → `PatternSample` per tick.
/// Errors: `InvalidArgumentError` naming the argument, `NoStabilizingSolutionError` (e.g.
/// λ_H = 0), both `ValueError`s.
#[pyclass(module = "gzmp._gzmp", name = "Generator", frozen)]
pub struct PyGenerator {
    gains: Arc<PreviewGains>,
    online: Mutex<OnlineState>,
}

impl PyGenerator {
    /// The shared gains (for the closed loop, which steps its own online state).
    pub(crate) fn shared_gains(&self) -> Arc<PreviewGains> {
        self.gains.clone()
    }

    fn online(&self) -> MutexGuard<'_, OnlineState> {
        self.online.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Optional (N, 2) offsets matching `n` references.
    fn offsets(
        py: Python<'_>,
        obj: Option<&Bound<'_, PyAny>>,
        single: bool,
    ) -> PyResult<Option<Vec<[f64; 2]>>> {
        obj.filter(|o| !o.is_none())
            .map(|o| to_points(py, o, "zmp_offset", single))
            .transpose()
    }
}

#[pymethods]
impl PyGenerator {
    #[new]
    #[pyo3(signature = (model = "general", *, dt = None, com_height = None,
                        preview_steps = PreviewArg::Omitted,
                        q_e = None, r = None, gravity = None, mass = None, lambda_h = None,
                        q_x = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        model: &str,
        dt: Option<f64>,
        com_height: Option<f64>,
        preview_steps: PreviewArg<'_>,
        q_e: Option<&Bound<'_, PyAny>>,
        r: Option<&Bound<'_, PyAny>>,
        gravity: Option<f64>,
        mass: Option<f64>,
        lambda_h: Option<f64>,
        q_x: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let kind = guarded(py, || ModelKind::parse(model))?;
        let mass = match (mass, kind) {
            (Some(m), _) => m,
            (None, ModelKind::TableCart) => f64::NAN, // unused by the table-cart model
            (None, ModelKind::General) => {
                return Err(invalid(
                    py,
                    "mass: the general model needs the robot's mass M [kg] (its ZMP shift is S Ḣ / (M g)); \
                     pass mass=robot.mass"
                        .into(),
                ))
            }
        };
        // Unset settings: the defaults of `GeneratorConfig::paper` (gzmp.defaults()["generator"]).
        let mut config = GeneratorConfig::paper(kind, mass);
        config.dt = dt.unwrap_or(config.dt);
        config.com_height = com_height.unwrap_or(config.com_height);
        config.gravity = gravity.unwrap_or(config.gravity);
        config.lambda_h = lambda_h.unwrap_or(config.lambda_h);
        let dt = config.dt;
        config.preview_steps = match preview_steps {
            PreviewArg::Value(n) => Some(to_count(py, &n, "preview_steps")?),
            PreviewArg::Infinite => None,
            // The default horizon, two 1 s walking steps (the paper's choice).
            PreviewArg::Omitted if dt.is_finite() && dt > 0.0 => {
                let steps = (crate::pattern::DEFAULT_PREVIEW_TIME / dt).round().max(1.0);
                if steps > crate::pattern::MAX_PREVIEW_STEPS as f64 {
                    return Err(invalid(
                        py,
                        format!(
                            "the default preview_steps = round(2 s / dt) = {steps:e} is too long for \
                             dt = {dt}; pass preview_steps (≤ {})",
                            crate::pattern::MAX_PREVIEW_STEPS
                        ),
                    ));
                }
                Some(steps as usize)
            }
            PreviewArg::Omitted => Some(1),
        };
        if let Some(q) = q_e.filter(|o| !o.is_none()) {
            let m = to_weight(py, q, "q_e", 2)?;
            config.q_e = [m[0], m[1], m[2], m[3]];
        }
        if let Some(rr) = r.filter(|o| !o.is_none()) {
            config.r = to_weight(py, rr, "r", kind.nu())?;
        }
        if let Some(q) = q_x.filter(|o| !o.is_none()) {
            config.q_x = Some(to_weight(py, q, "q_x", kind.nx())?);
        }
        let gains = guarded_detached(py, move || PreviewGains::cached(&config))?;
        let online = Mutex::new(OnlineState::new(&gains));
        Ok(Self { gains, online })
    }

    /// The solved gains (shared by every generator with the same settings).
    #[getter]
    fn gains(&self) -> PyGains {
        PyGains {
            gains: self.gains.clone(),
        }
    }
    /// "table_cart" or "general".
    #[getter]
    fn model(&self) -> &'static str {
        self.gains.config.model.name()
    }
    /// Sampling period Δt [s].
    #[getter]
    fn dt(&self) -> f64 {
        self.gains.config.dt
    }
    /// COM height z_c [m].
    #[getter]
    fn com_height(&self) -> f64 {
        self.gains.config.com_height
    }
    /// Gravity g [m/s²].
    #[getter]
    fn gravity(&self) -> f64 {
        self.gains.config.gravity
    }
    /// Total mass M [kg] (used by the general model; None for a table-cart generator made
    /// without one).
    #[getter]
    fn mass(&self) -> Option<f64> {
        Some(self.gains.config.mass).filter(|m| !m.is_nan())
    }
    /// λ_H of the general model's shorthand Q_x (ignored when q_x is given).
    #[getter]
    fn lambda_h(&self) -> f64 {
        self.gains.config.lambda_h
    }
    /// Preview horizon N_L [samples]; None for an infinite preview.
    #[getter]
    fn preview_steps(&self) -> Option<usize> {
        self.gains.preview_steps()
    }
    /// ZMP-error weight Q_e, (2, 2).
    #[getter]
    fn q_e<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.gains.config.q_e, &[2, 2])
    }
    /// Weight on ΔX actually used, (nx, nx).
    #[getter]
    fn q_x<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(
            py,
            &self.gains.config.effective_q_x(),
            &[self.nx(), self.nx()],
        )
    }
    /// Input weight R, (nu, nu).
    #[getter]
    fn r<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.gains.config.r, &[self.gains.nu, self.gains.nu])
    }
    /// State dimension nx (6 table-cart, 10 general).
    #[getter]
    fn nx(&self) -> usize {
        self.gains.nx
    }
    /// Input dimension nu (2 table-cart, 4 general).
    #[getter]
    fn nu(&self) -> usize {
        self.gains.nu
    }
    /// Names of the state components, in order.
    #[getter]
    fn state_names<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(py, self.gains.layout.state_names)
    }

    /// Runs the generator over a whole reference, from rest at X(0) = [zmp_ref[0], 0, …].
    #[pyo3(signature = (zmp_ref, zmp_offset = None))]
    fn run(
        &self,
        py: Python<'_>,
        zmp_ref: &Bound<'_, PyAny>,
        zmp_offset: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyTrajectory> {
        let reference = to_points(py, zmp_ref, "zmp_ref", false)?;
        let offset = Self::offsets(py, zmp_offset, false)?;
        let gains = self.gains.clone();
        let traj = guarded_detached(py, move || run(&gains, &reference, offset.as_deref()))?;
        Ok(PyTrajectory::new(traj, self.gains.config.model))
    }

    /// Resets the online state: pattern state (default: at rest at `com`, or at the origin),
    /// error sum (default 0), sample index 0; drops the queue unless `clear_queue=False`.
    #[pyo3(signature = (state = None, *, com = None, error_sum = None, clear_queue = true))]
    fn reset(
        &self,
        py: Python<'_>,
        state: Option<&Bound<'_, PyAny>>,
        com: Option<&Bound<'_, PyAny>>,
        error_sum: Option<&Bound<'_, PyAny>>,
        clear_queue: bool,
    ) -> PyResult<()> {
        let state = state.filter(|o| !o.is_none());
        let com = com.filter(|o| !o.is_none());
        let x = match (state, com) {
            (Some(_), Some(_)) => return Err(invalid(py, "give state or com, not both".into())),
            (Some(s), None) => Some(to_vector(py, s, "state", self.nx())?),
            (None, Some(c)) => {
                let c = to_point(py, c, "com")?;
                let mut x = vec![0.0; self.nx()];
                x[..2].copy_from_slice(&c);
                Some(x)
            }
            (None, None) => None,
        };
        let e = match error_sum.filter(|o| !o.is_none()) {
            Some(e) => to_point(py, e, "error_sum")?,
            None => [0.0; 2],
        };
        guarded(py, || self.online().reset(x.as_deref(), e, clear_queue))
    }

    /// Appends references `zmp_ref` ((N, 2) or (2,) [m]) and optional known offsets d.
    #[pyo3(signature = (zmp_ref, zmp_offset = None))]
    fn push(
        &self,
        py: Python<'_>,
        zmp_ref: &Bound<'_, PyAny>,
        zmp_offset: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let reference = to_points(py, zmp_ref, "zmp_ref", true)?;
        let offset = Self::offsets(py, zmp_offset, true)?;
        guarded(py, || self.online().push(&reference, offset.as_deref()))
    }

    /// Overwrites the queue from `ahead` samples on (0 = the sample the next step uses),
    /// appending past its end: replanning the future without touching the past.
    #[pyo3(signature = (ahead, zmp_ref, zmp_offset = None))]
    fn replace(
        &self,
        py: Python<'_>,
        ahead: &Bound<'_, PyAny>,
        zmp_ref: &Bound<'_, PyAny>,
        zmp_offset: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let ahead = to_count(py, ahead, "ahead")?;
        let reference = to_points(py, zmp_ref, "zmp_ref", true)?;
        let offset = Self::offsets(py, zmp_offset, true)?;
        guarded(py, || {
            self.online().replace(ahead, &reference, offset.as_deref())
        })
    }

    /// Drops queued samples beyond the first `keep`.
    fn truncate(&self, py: Python<'_>, keep: &Bound<'_, PyAny>) -> PyResult<()> {
        let keep = to_count(py, keep, "keep")?;
        self.online().truncate(keep);
        Ok(())
    }

    /// One tick: consumes the next queued reference, returns the pattern sample X(k), p(k)
    /// and advances. `measured_zmp` ((2,) [m]) replaces C X(k) + d(k) in the integral term.
    #[pyo3(signature = (measured_zmp = None))]
    fn step(
        &self,
        py: Python<'_>,
        measured_zmp: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyPatternSample> {
        let measured = measured_zmp
            .filter(|o| !o.is_none())
            .map(|m| to_point(py, m, "measured_zmp"))
            .transpose()?;
        let sample = guarded(py, || self.online().step(&self.gains, measured))?;
        Ok(PyPatternSample::new(sample, self.gains.config.dt))
    }

    /// Samples queued, including the one the next step consumes.
    #[getter]
    fn pending(&self) -> usize {
        self.online().pending()
    }
    /// Samples stepped since the last reset.
    #[getter]
    fn index(&self) -> usize {
        self.online().index()
    }
    /// Current pattern state X(k), (nx,).
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let x = self.online().state().to_vec();
        array(py, &x, &[x.len()])
    }
    /// Current ZMP error sum Σ (p − p_d), (2,) [m].
    #[getter]
    fn error_sum<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.online().error_sum(), &[2])
    }
    /// Queued references from the next sample on, (pending, 2) [m].
    #[getter]
    fn queued_zmp_ref<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let online = self.online();
        let n = online.pending();
        let flat: Vec<f64> = (0..n)
            .flat_map(|i| online.queue().get(i).map_or([0.0; 2], |s| s.0))
            .collect();
        array(py, &flat, &[n, 2])
    }

    /// A generator with the same gains and a copy of the online state.
    fn copy(&self) -> Self {
        Self {
            gains: self.gains.clone(),
            online: Mutex::new(self.online().clone()),
        }
    }
    fn __copy__(&self) -> Self {
        self.copy()
    }

    fn __repr__(&self) -> String {
        let c = &self.gains.config;
        format!(
            "Generator(model={:?}, dt={}, com_height={}, preview_steps={}, lambda_h={}, mass={})",
            c.model.name(),
            c.dt,
            c.com_height,
            steps_repr(c.preview_steps),
            c.lambda_h,
            c.mass
        )
    }
}
