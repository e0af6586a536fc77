//! `gzmp.predict_momentum`: the legs' angular momentum predicted along a walking plan.

use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::arrays::to_table;
use super::errors::{guarded_detached, invalid};
use super::generator::array;
use super::model::PyModel;
use crate::control::{predict_momentum, PlanPose, StanceTasks};
use crate::dynamics::kinematics::yaw_rotation;
use crate::dynamics::spatial::{Se3, V3};

/// Predicts q, v and the centroidal momentum along a plan: sole positions (N, 3) [m] and
/// yaws (N,) [rad], COM (N, 3) [m], pelvis yaw (N,) (default: the mean of the feet's),
/// period `dt` [s]. Returns a dict with q (N, nq), v (N, nv), h (N, 6), h_rate (N, 6),
/// ham (N, 2), ham_rate (N, 2), zmp_offset (N, 2) = S Ḣ / (M g) [m], iterations (N,),
/// max_residual.
#[pyfunction(name = "predict_momentum")]
#[pyo3(signature = (model, com, left_position, left_yaw, right_position, right_yaw, dt,
                    pelvis_yaw = None, q_guess = None, left_frame = "l_sole", right_frame = "r_sole"))]
#[allow(clippy::too_many_arguments)]
pub fn py_predict_momentum<'py>(
    py: Python<'py>,
    model: &PyModel,
    com: &Bound<'py, PyAny>,
    left_position: &Bound<'py, PyAny>,
    left_yaw: &Bound<'py, PyAny>,
    right_position: &Bound<'py, PyAny>,
    right_yaw: &Bound<'py, PyAny>,
    dt: f64,
    pelvis_yaw: Option<&Bound<'py, PyAny>>,
    q_guess: Option<&Bound<'py, PyAny>>,
    left_frame: &str,
    right_frame: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let m = model.inner().clone();
    let com = to_table(py, com, "com", None, 3)?;
    let n = com.len() / 3;
    let lp = to_table(py, left_position, "left_position", Some(n), 3)?;
    let ly = to_table(py, left_yaw, "left_yaw", Some(n), 1)?;
    let rp = to_table(py, right_position, "right_position", Some(n), 3)?;
    let ry = to_table(py, right_yaw, "right_yaw", Some(n), 1)?;
    let py_yaw = match pelvis_yaw.filter(|o| !o.is_none()) {
        Some(y) => to_table(py, y, "pelvis_yaw", Some(n), 1)?,
        None => ly.iter().zip(&ry).map(|(a, b)| 0.5 * (a + b)).collect(),
    };
    let frame = |name: &str| {
        m.frame_index(name)
            .ok_or_else(|| invalid(py, format!("unknown frame {name:?} for a sole")))
    };
    let tasks = StanceTasks {
        left: frame(left_frame)?,
        right: frame(right_frame)?,
    };
    let guess = match q_guess.filter(|o| !o.is_none()) {
        Some(g) => to_table(py, g, "q_guess", None, 1)?,
        None => crate::control::prediction::bent_knee_guess(
            &m,
            if n > 0 {
                V3::new(com[0], com[1], com[2])
            } else {
                V3::new(0.0, 0.0, 0.3)
            },
        ),
    };
    let plan: Vec<PlanPose> = (0..n)
        .map(|k| PlanPose {
            left: Se3 {
                rot: yaw_rotation(ly[k]),
                trans: V3::new(lp[3 * k], lp[3 * k + 1], lp[3 * k + 2]),
            },
            right: Se3 {
                rot: yaw_rotation(ry[k]),
                trans: V3::new(rp[3 * k], rp[3 * k + 1], rp[3 * k + 2]),
            },
            com: V3::new(com[3 * k], com[3 * k + 1], com[3 * k + 2]),
            pelvis: yaw_rotation(py_yaw[k]),
        })
        .collect();
    let mass = m.mass();
    let gravity = -m.gravity.z;
    if !(mass * gravity > 0.0 && (mass * gravity).is_finite())
        || m.gravity.x != 0.0
        || m.gravity.y != 0.0
    {
        return Err(invalid(
            py,
            format!(
                "the ZMP offset needs a massive model under vertical gravity (mass {mass}, gravity {:?})",
                [m.gravity.x, m.gravity.y, m.gravity.z]
            ),
        ));
    }
    let (nq, nv) = (m.nq, m.nv);
    let prediction = guarded_detached(py, move || predict_momentum(&m, &tasks, &plan, dt, &guess))?;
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
    // d = S Ḣ / (M g) with S = [[0, −1], [1, 0]]: (−Ḣ_y, Ḣ_x) / (M g).
    if prediction
        .h_rate
        .iter()
        .chain(&prediction.v)
        .any(|x| !x.is_finite())
    {
        return Err(invalid(
            py,
            format!("the prediction overflowed (dt = {dt} too small?)"),
        ));
    }
    let offset: Vec<f64> = (0..n)
        .flat_map(|k| {
            let (hx, hy) = (prediction.h_rate[6 * k + 3], prediction.h_rate[6 * k + 4]);
            [-hy / (mass * gravity), hx / (mass * gravity)]
        })
        .collect();
    d.set_item("zmp_offset", array(py, &offset, &[n, 2])?)?;
    let its: Vec<f64> = prediction.iterations.iter().map(|&i| i as f64).collect();
    d.set_item("iterations", array(py, &its, &[n])?)?;
    d.set_item("max_residual", prediction.max_residual)?;
    Ok(d)
}
