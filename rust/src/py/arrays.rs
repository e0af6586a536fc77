//! Conversion of Python array-likes to plain Rust buffers, with errors naming the argument.
//!
//! Anything numpy can turn into float64 is accepted (lists, int or float32 arrays,
//! non-contiguous or Fortran-ordered views — copied); complex, object arrays of non-numbers,
//! wrong shapes and non-finite values are refused with an `InvalidArgumentError`.

use numpy::{PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;

use super::errors::invalid;

/// A float64 copy of an array-like argument.
pub struct Array {
    /// Shape.
    pub shape: Vec<usize>,
    /// Row-major data.
    pub data: Vec<f64>,
}

/// Converts `obj` to float64, refusing complex input; checks finiteness.
pub fn to_array(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Array> {
    // Fast path: already a C-contiguous float64 array (the common case in control loops).
    if let Some(array) = obj
        .cast::<PyArrayDyn<f64>>()
        .ok()
        .filter(|a| a.is_c_contiguous())
    {
        // SAFETY: the data is copied at once while this thread holds the GIL, so no Python
        // code can touch it meanwhile. Native code writing the same array concurrently (e.g.
        // passing it as another call's `out=`) would be the caller's data race, exactly as
        // with any numpy C extension; gzmp's own `out=` writes take numpy's borrow lock.
        if let Ok(slice) = unsafe { array.as_slice() } {
            let data = slice.to_vec();
            if let Some(i) = data.iter().position(|x| !x.is_finite()) {
                return Err(invalid(
                    py,
                    format!(
                        "{name} contains a non-finite value ({}) at flat index {i}",
                        data[i]
                    ),
                ));
            }
            return Ok(Array {
                shape: array.shape().to_vec(),
                data,
            });
        }
    }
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
    let kwargs = pyo3::types::PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    kwargs.set_item("order", "C")?;
    let converted = np
        .call_method("asarray", (raw,), Some(&kwargs))
        .map_err(|e| invalid(py, format!("{name} could not be converted to float64: {e}")))?;
    let array = converted.cast_into::<PyArrayDyn<f64>>().map_err(|_| {
        invalid(
            py,
            format!("{name} could not be converted to a float64 array"),
        )
    })?;
    let shape = array.shape().to_vec();
    let data = array
        .to_vec()
        .map_err(|e| invalid(py, format!("{name} could not be read: {e}")))?;
    if let Some(i) = data.iter().position(|x| !x.is_finite()) {
        return Err(invalid(
            py,
            format!(
                "{name} contains a non-finite value ({}) at flat index {i}",
                data[i]
            ),
        ));
    }
    Ok(Array { shape, data })
}

/// A shape as Python prints it: `(3, 2)`, `(2,)`, `()`.
pub fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A sequence of 2-D points: (N, 2), or (2,) as one point when `allow_single`.
pub fn to_points(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    name: &str,
    allow_single: bool,
) -> PyResult<Vec<[f64; 2]>> {
    let a = to_array(py, obj, name)?;
    let ok = match a.shape.as_slice() {
        [_, 2] => true,
        [2] => allow_single,
        _ => false,
    };
    if !ok {
        let expected = if allow_single {
            "(N, 2) or (2,)"
        } else {
            "(N, 2)"
        };
        return Err(invalid(
            py,
            format!(
                "{name} must have shape {expected} [m], got {}",
                shape_str(&a.shape)
            ),
        ));
    }
    Ok(a.data.chunks_exact(2).map(|p| [p[0], p[1]]).collect())
}

/// One 2-D point, shape (2,).
pub fn to_point(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; 2]> {
    let v = to_vector(py, obj, name, 2)?;
    Ok([v[0], v[1]])
}

/// A vector of length `n`, shape (n,).
pub fn to_vector(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    name: &str,
    n: usize,
) -> PyResult<Vec<f64>> {
    let a = to_array(py, obj, name)?;
    if a.shape != [n] {
        return Err(invalid(
            py,
            format!("{name} must have shape ({n},), got {}", shape_str(&a.shape)),
        ));
    }
    Ok(a.data)
}

/// A square weight: a scalar s (meaning s·I) or an (n, n) matrix; row-major.
pub fn to_weight(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    name: &str,
    n: usize,
) -> PyResult<Vec<f64>> {
    let a = to_array(py, obj, name)?;
    match a.shape.as_slice() {
        [] => {
            let mut m = vec![0.0; n * n];
            for i in 0..n {
                m[i * n + i] = a.data[0];
            }
            Ok(m)
        }
        [r, c] if *r == n && *c == n => Ok(a.data),
        _ => Err(invalid(
            py,
            format!(
                "{name} must be a scalar or ({n}, {n}), got shape {:?}",
                a.shape
            ),
        )),
    }
}

/// A float table argument, row-major: shape (N, `width`), or (N,) when `width` is 1; N must be
/// `n` when given. The error names the argument and the expected shape.
pub fn to_table(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    name: &str,
    n: Option<usize>,
    width: usize,
) -> PyResult<Vec<f64>> {
    let a = to_array(py, obj, name)?;
    let ok = match (a.shape.as_slice(), width) {
        ([rows], 1) => n.is_none_or(|n| *rows == n),
        ([rows, w], _) => *w == width && n.is_none_or(|n| *rows == n),
        _ => false,
    };
    if !ok {
        let rows = n.map_or("N".to_string(), |n| n.to_string());
        let expected = if width == 1 {
            format!("({rows},)")
        } else {
            format!("({rows}, {width})")
        };
        return Err(invalid(
            py,
            format!(
                "{name} must have shape {expected}, got {}",
                shape_str(&a.shape)
            ),
        ));
    }
    Ok(a.data)
}

/// [`to_table`] as fixed-width rows.
pub fn to_rows<const W: usize>(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    name: &str,
    n: Option<usize>,
) -> PyResult<Vec<[f64; W]>> {
    Ok(to_table(py, obj, name, n, W)?
        .chunks_exact(W)
        .map(|c| std::array::from_fn(|i| c[i]))
        .collect())
}
