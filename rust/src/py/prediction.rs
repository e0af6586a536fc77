//! `gzmp.predict_momentum`: the momentum predicted along a walking plan.

use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::arrays::to_table;
use super::errors::guarded_detached;
use super::generator::array;
use super::robot::PyRobot;
use crate::control::{predict_momentum, PlanPose};
use crate::dynamics::kinematics::yaw_rotation;
use crate::dynamics::spatial::{Se3, V3};
use crate::walk::nominal_base;

/// Predicts q, v and the centroidal momentum of `robot` along a plan: sole positions (N, 3)
/// [m] and yaws (N,) [rad], COM (N, 3) [m], base yaw (N,) (default: the mean of the feet's),
/// period `dt` [s]. Returns a dict with q (N, nq), v (N, nv), h (N, 6), h_rate (N, 6),
/// ham (N, 2), ham_rate (N, 2), zmp_offset (N, 2) = S Ḣ / (M g) [m], iterations (N,),
/// max_residual.
#[pyfunction(name = "predict_momentum")]
#[pyo3(signature = (robot, com, left_position, left_yaw, right_position, right_yaw, dt,
                    base_yaw = None, q_guess = None))]
#[allow(clippy::too_many_arguments)]
pub fn py_predict_momentum<'py>(
    py: Python<'py>,
    robot: &PyRobot,
    com: &Bound<'py, PyAny>,
    left_position: &Bound<'py, PyAny>,
    left_yaw: &Bound<'py, PyAny>,
    right_position: &Bound<'py, PyAny>,
    right_yaw: &Bound<'py, PyAny>,
    dt: f64,
    base_yaw: Option<&Bound<'py, PyAny>>,
    q_guess: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let robot = robot.shared();
    let com = to_table(py, com, "com", None, 3)?;
    let n = com.len() / 3;
    let lp = to_table(py, left_position, "left_position", Some(n), 3)?;
    let ly = to_table(py, left_yaw, "left_yaw", Some(n), 1)?;
    let rp = to_table(py, right_position, "right_position", Some(n), 3)?;
    let ry = to_table(py, right_yaw, "right_yaw", Some(n), 1)?;
    let yaw = match base_yaw.filter(|o| !o.is_none()) {
        Some(y) => to_table(py, y, "base_yaw", Some(n), 1)?,
        None => ly.iter().zip(&ry).map(|(a, b)| 0.5 * (a + b)).collect(),
    };
    let guess = match q_guess.filter(|o| !o.is_none()) {
        Some(g) => Some(super::arrays::to_array(py, g, "q_guess")?.data),
        None => None,
    };
    let point = |v: &[f64], k: usize| V3::new(v[3 * k], v[3 * k + 1], v[3 * k + 2]);
    let (nq, nv) = (robot.model.nq, robot.model.nv);
    let prediction = guarded_detached(py, move || {
        let base = nominal_base(&robot);
        let plan: Vec<PlanPose> = (0..n)
            .map(|k| PlanPose {
                left: Se3 {
                    rot: yaw_rotation(ly[k]),
                    trans: point(&lp, k),
                },
                right: Se3 {
                    rot: yaw_rotation(ry[k]),
                    trans: point(&rp, k),
                },
                com: point(&com, k),
                base: yaw_rotation(yaw[k]) * base,
            })
            .collect();
        predict_momentum(&robot, &plan, dt, guess.as_deref())
    })?;
    let d = PyDict::new(py);
    d.set_item("q", array(py, &prediction.q, &[n, nq])?)?;
    d.set_item("v", array(py, &prediction.v, &[n, nv])?)?;
    d.set_item("h", array(py, &prediction.h, &[n, 6])?)?;
    d.set_item("h_rate", array(py, &prediction.h_rate, &[n, 6])?)?;
    let pick = |src: &[f64]| -> Vec<f64> {
        (0..n)
            .flat_map(|k| [src[6 * k + 3], src[6 * k + 4]])
            .collect()
    };
    d.set_item("ham", array(py, &pick(&prediction.h), &[n, 2])?)?;
    d.set_item("ham_rate", array(py, &pick(&prediction.h_rate), &[n, 2])?)?;
    d.set_item("zmp_offset", array(py, &prediction.zmp_offset, &[n, 2])?)?;
    let its: Vec<f64> = prediction.iterations.iter().map(|&i| i as f64).collect();
    d.set_item("iterations", array(py, &its, &[n])?)?;
    d.set_item("max_residual", prediction.max_residual)?;
    Ok(d)
}
