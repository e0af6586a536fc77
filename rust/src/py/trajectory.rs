//! `gzmp.Trajectory` (a batch result) and `gzmp.PatternSample` (one online tick).

use numpy::PyArray1;
use pyo3::prelude::*;

use super::generator::array;
use crate::pattern::{ModelKind, PatternSample, StateLayout, Trajectory};

/// A generated walking pattern: N samples at period dt.
#[pyclass(module = "gzmp._gzmp", name = "Trajectory", frozen)]
pub struct PyTrajectory {
    traj: Trajectory,
    model: ModelKind,
}

impl PyTrajectory {
    pub fn new(traj: Trajectory, model: ModelKind) -> Self {
        Self { traj, model }
    }

    fn layout(&self) -> &'static StateLayout {
        self.traj.layout
    }

    fn block<'py>(&self, py: Python<'py>, block: Option<usize>) -> PyResult<Bound<'py, PyAny>> {
        let n = self.traj.len;
        match block {
            Some(b) => array(py, &self.traj.state_block(b), &[n, 2]),
            None => array(py, &vec![0.0; 2 * n], &[n, 2]),
        }
    }
}

#[pymethods]
impl PyTrajectory {
    /// Sample times k·dt, (N,) [s].
    #[getter]
    fn time<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        let t: Vec<f64> = (0..self.traj.len)
            .map(|k| k as f64 * self.traj.dt)
            .collect();
        PyArray1::from_vec(py, t).into_any()
    }
    /// Pattern state X(k), (N, nx).
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.traj.state, &[self.traj.len, self.traj.nx])
    }
    /// COM position r, (N, 2) [m].
    #[getter]
    fn com<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.block(py, Some(self.layout().com))
    }
    /// COM velocity ṙ, (N, 2) [m/s].
    #[getter]
    fn com_vel<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.block(py, Some(self.layout().com_vel))
    }
    /// COM acceleration r̈, (N, 2) [m/s²].
    #[getter]
    fn com_acc<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.block(py, Some(self.layout().com_acc))
    }
    /// Horizontal angular momentum about the COM H, (N, 2) [kg·m²/s]; zeros for table-cart.
    #[getter]
    fn ham<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.block(py, self.layout().ham)
    }
    /// Its rate Ḣ, (N, 2) [kg·m²/s²]; zeros for table-cart.
    #[getter]
    fn ham_rate<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.block(py, self.layout().ham_rate)
    }
    /// Pattern ZMP p = C X + d, (N, 2) [m].
    #[getter]
    fn zmp<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.traj.zmp, &[self.traj.len, 2])
    }
    /// Reference ZMP p_d, (N, 2) [m].
    #[getter]
    fn zmp_ref<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.traj.zmp_ref, &[self.traj.len, 2])
    }
    /// Known output offset d, (N, 2) [m].
    #[getter]
    fn zmp_offset<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match &self.traj.zmp_offset {
            Some(d) => array(py, d, &[self.traj.len, 2]),
            None => array(py, &vec![0.0; 2 * self.traj.len], &[self.traj.len, 2]),
        }
    }
    /// ZMP error sum after each sample, (N, 2) [m].
    #[getter]
    fn error_sum<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.traj.error_sum, &[self.traj.len, 2])
    }
    /// Input U(k): jerk (and Ḧ for the general model), (N, nu).
    #[getter]
    fn input<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.traj.input, &[self.traj.len, self.traj.nu])
    }
    /// Sampling period [s].
    #[getter]
    fn dt(&self) -> f64 {
        self.traj.dt
    }
    /// "table_cart" or "general".
    #[getter]
    fn model(&self) -> &'static str {
        self.model.name()
    }
    fn __len__(&self) -> usize {
        self.traj.len
    }
    fn __repr__(&self) -> String {
        format!(
            "Trajectory(model={:?}, samples={}, dt={})",
            self.model.name(),
            self.traj.len,
            self.traj.dt
        )
    }
}

/// One online pattern sample: X(k), p(k) and what produced them.
#[pyclass(module = "gzmp._gzmp", name = "PatternSample", frozen)]
pub struct PyPatternSample {
    sample: PatternSample,
    dt: f64,
}

impl PyPatternSample {
    pub fn new(sample: PatternSample, dt: f64) -> Self {
        Self { sample, dt }
    }

    fn layout(&self) -> &'static StateLayout {
        self.sample.layout
    }

    fn block<'py>(&self, py: Python<'py>, block: Option<usize>) -> PyResult<Bound<'py, PyAny>> {
        match block {
            Some(b) => array(
                py,
                &StateLayout::pair(b).map(|i| self.sample.state[i]),
                &[2],
            ),
            None => array(py, &[0.0; 2], &[2]),
        }
    }
}

#[pymethods]
impl PyPatternSample {
    /// Sample index k since the last reset.
    #[getter]
    fn index(&self) -> usize {
        self.sample.index
    }
    /// k·dt [s].
    #[getter]
    fn time(&self) -> f64 {
        self.sample.index as f64 * self.dt
    }
    /// Pattern state X(k), (nx,).
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.sample.state[..self.sample.nx], &[self.sample.nx])
    }
    /// COM position, (2,) [m].
    #[getter]
    fn com<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.block(py, Some(self.layout().com))
    }
    /// COM velocity, (2,) [m/s].
    #[getter]
    fn com_vel<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.block(py, Some(self.layout().com_vel))
    }
    /// COM acceleration, (2,) [m/s²].
    #[getter]
    fn com_acc<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.block(py, Some(self.layout().com_acc))
    }
    /// Horizontal angular momentum H, (2,) [kg·m²/s]; zeros for table-cart.
    #[getter]
    fn ham<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.block(py, self.layout().ham)
    }
    /// Ḣ, (2,) [kg·m²/s²]; zeros for table-cart.
    #[getter]
    fn ham_rate<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.block(py, self.layout().ham_rate)
    }
    /// Pattern ZMP C X(k) + d(k), (2,) [m].
    #[getter]
    fn zmp<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.sample.zmp, &[2])
    }
    /// Reference p_d(k), (2,) [m].
    #[getter]
    fn zmp_ref<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.sample.zmp_ref, &[2])
    }
    /// Known offset d(k), (2,) [m].
    #[getter]
    fn zmp_offset<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.sample.zmp_offset, &[2])
    }
    /// ZMP used in the integral term (measured, when given), (2,) [m].
    #[getter]
    fn zmp_feedback<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.sample.zmp_feedback, &[2])
    }
    /// Error sum after this sample, (2,) [m].
    #[getter]
    fn error_sum<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.sample.error_sum, &[2])
    }
    /// Input U(k), (nu,).
    #[getter]
    fn input<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        array(py, &self.sample.input[..self.sample.nu], &[self.sample.nu])
    }
    fn __repr__(&self) -> String {
        format!(
            "PatternSample(index={}, com=({:.4}, {:.4}), zmp=({:.4}, {:.4}))",
            self.sample.index,
            self.sample.state[0],
            self.sample.state[1],
            self.sample.zmp[0],
            self.sample.zmp[1]
        )
    }
}
