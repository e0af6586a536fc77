//! Argument conversion of `gzmp.Plan`: poses, side codes, timing keywords, retargets, with
//! errors naming the argument.

use numpy::{PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::super::arrays::{shape_str, to_array};
use super::super::errors::invalid;
use crate::plan::{PlanParams, Retarget, Side};

pub(super) const PARAMS: [&str; 9] = [
    "single_support",
    "double_support",
    "start_duration",
    "end_duration",
    "swing_height",
    "foot_length",
    "foot_width",
    "step_width",
    "stride",
];

/// float64 values of an array-like, NaN allowed (the caller checks), with its shape.
pub(super) fn floats(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    name: &str,
) -> PyResult<(Vec<usize>, Vec<f64>)> {
    let np = py.import("numpy")?;
    let raw = np
        .call_method1("asarray", (obj,))
        .map_err(|e| invalid(py, format!("{name} must be an array of numbers: {e}")))?;
    let kind: String = raw.getattr("dtype")?.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "f" | "i" | "u" | "b") {
        let dtype = raw.getattr("dtype")?.str()?.to_string();
        return Err(invalid(
            py,
            format!("{name} must be real numbers, got dtype {dtype}"),
        ));
    }
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    let converted = np
        .call_method("ascontiguousarray", (raw,), Some(&kwargs))
        .map_err(|e| invalid(py, format!("{name} must be an array of real numbers: {e}")))?;
    let array = converted
        .cast_into::<numpy::PyArrayDyn<f64>>()
        .map_err(|_| invalid(py, format!("{name} could not be read as float64")))?;
    let shape = array.shape().to_vec();
    let data = array
        .to_vec()
        .map_err(|e| invalid(py, format!("{name} could not be read: {e}")))?;
    Ok((shape, data))
}

/// Rows `[x, y, yaw]` of an array-like of shape (M, 3), (3,) (one pose) or empty.
pub(super) fn poses(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<[f64; 3]>> {
    let (shape, data) = floats(py, obj, name)?;
    match shape.as_slice() {
        [_, 3] | [3] => Ok(data.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()),
        _ if data.is_empty() => Ok(Vec::new()),
        _ => Err(invalid(
            py,
            format!(
                "{name} must be footholds (M, 3) [x, y, yaw], got shape {}",
                shape_str(&shape)
            ),
        )),
    }
}

/// One pose `[x, y, yaw]`, finite.
pub(super) fn pose(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; 3]> {
    let a = to_array(py, obj, name)?;
    match a.data.as_slice() {
        [x, y, yaw] if a.shape == [3] => Ok([*x, *y, *yaw]),
        _ => Err(invalid(
            py,
            format!(
                "{name} must be a pose [x, y, yaw], got shape {}",
                shape_str(&a.shape)
            ),
        )),
    }
}

/// Side codes +1 / −1 of an array-like of `n` values (any `n` when None).
pub(super) fn sides(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    name: &str,
    n: Option<usize>,
) -> PyResult<Vec<Side>> {
    let a = to_array(py, obj, name)?;
    if a.shape.len() > 1 || n.is_some_and(|n| a.data.len() != n) {
        return Err(invalid(
            py,
            format!(
                "{name} must have shape ({},), got {}",
                n.map_or("M".into(), |n| n.to_string()),
                shape_str(&a.shape)
            ),
        ));
    }
    a.data
        .iter()
        .map(|&c| {
            Side::from_sign(c as i64)
                .filter(|_| c.fract() == 0.0)
                .ok_or_else(|| {
                    invalid(
                        py,
                        format!("{name} must be +1 (left) or -1 (right), got {c}"),
                    )
                })
        })
        .collect()
}

pub(super) fn side_of(py: Python<'_>, name: &str, value: &str) -> PyResult<Side> {
    match value {
        "left" => Ok(Side::Left),
        "right" => Ok(Side::Right),
        _ => Err(invalid(
            py,
            format!("{name} must be 'left' or 'right', got '{value}'"),
        )),
    }
}

/// A real argument `name`, finite.
pub(super) fn real(py: Python<'_>, name: &str, value: f64) -> PyResult<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(invalid(py, format!("{name} must be finite, got {value:?}")))
    }
}

/// A sample index `start` ≥ 0 (its upper bound is checked by the plan).
pub(super) fn start_index(py: Python<'_>, start: i64) -> PyResult<usize> {
    usize::try_from(start).map_err(|_| {
        invalid(
            py,
            format!("start must be a sample index >= 0, got {start}"),
        )
    })
}

/// Timing and geometry from keyword arguments (every one of [`PARAMS`] required, or taken
/// from `base`).
pub(super) fn params_from(
    py: Python<'_>,
    kwargs: Option<&Bound<'_, PyDict>>,
    base: Option<&PlanParams>,
    ignore: &[&str],
) -> PyResult<PlanParams> {
    let mut values: Vec<Option<f64>> = match base {
        Some(p) => p.named().iter().map(|(_, v)| Some(*v)).collect(),
        None => vec![None; PARAMS.len()],
    };
    if let Some(kwargs) = kwargs {
        for (key, value) in kwargs.iter() {
            let key: String = key.extract()?;
            if ignore.contains(&key.as_str()) {
                continue;
            }
            let Some(i) = PARAMS.iter().position(|p| *p == key) else {
                return Err(invalid(
                    py,
                    format!(
                        "unknown plan parameter '{key}'; the parameters are {}",
                        PARAMS.join(", ")
                    ),
                ));
            };
            if value.is_instance_of::<pyo3::types::PyBool>() {
                return Err(invalid(
                    py,
                    format!("{key} must be a real number, got a bool"),
                ));
            }
            let x: f64 = value
                .extract()
                .map_err(|_| invalid(py, format!("{key} must be a real number, got {value}")))?;
            values[i] = Some(x);
        }
    }
    let missing: Vec<&str> = PARAMS
        .iter()
        .zip(&values)
        .filter(|(_, v)| v.is_none())
        .map(|(n, _)| *n)
        .collect();
    if !missing.is_empty() {
        return Err(invalid(
            py,
            format!("a plan needs {} (missing)", missing.join(", ")),
        ));
    }
    let v: Vec<f64> = values.into_iter().flatten().collect();
    Ok(PlanParams {
        single_support: v[0],
        double_support: v[1],
        start_duration: v[2],
        end_duration: v[3],
        swing_height: v[4],
        foot_length: v[5],
        foot_width: v[6],
        step_width: v[7],
        stride: v[8],
    })
}

/// A retarget from an object with the attributes of `gzmp.footsteps.Retarget`, or a mapping
/// with its keys.
pub(super) fn retarget(py: Python<'_>, obj: &Bound<'_, PyAny>, i: usize) -> PyResult<Retarget> {
    let field = |name: &str| -> PyResult<Bound<'_, PyAny>> {
        let got = match obj.cast::<PyDict>() {
            Ok(d) => d.get_item(name)?,
            Err(_) => obj.getattr(name).ok(),
        };
        got.ok_or_else(|| {
            invalid(
                py,
                format!(
                    "retargets[{i}] must be a gzmp.footsteps.Retarget or a mapping with footstep, \
                     at, position, yaw and touchdown (no {name:?})"
                ),
            )
        })
    };
    let number = |name: &str| -> PyResult<f64> {
        field(name)?
            .extract()
            .map_err(|_| invalid(py, format!("retargets[{i}].{name} must be a real number")))
    };
    let position: Vec<f64> = field("position")?
        .extract()
        .map_err(|_| invalid(py, format!("retargets[{i}].position must be [x, y] [m]")))?;
    let [x, y] = position[..] else {
        return Err(invalid(
            py,
            format!("retargets[{i}].position must be [x, y] [m]"),
        ));
    };
    let footstep: i64 = field("footstep")?
        .extract()
        .map_err(|_| invalid(py, format!("retargets[{i}].footstep must be an integer")))?;
    Ok(Retarget {
        footstep: usize::try_from(footstep).unwrap_or(usize::MAX),
        at: number("at")?,
        position: [x, y],
        yaw: number("yaw")?,
        touchdown: number("touchdown")?,
    })
}

pub(super) fn retargets(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<Retarget>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(Vec::new());
    };
    obj.try_iter()
        .map_err(|_| invalid(py, "retargets must be a sequence of retargets".into()))?
        .enumerate()
        .map(|(i, r)| retarget(py, &r?, i))
        .collect()
}
