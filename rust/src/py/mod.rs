//! PyO3 glue for `gzmp._gzmp`: argument conversion, GIL handling and error mapping only; all
//! math lives in the Rust modules it calls.

mod arrays;
mod controller;
mod errors;
mod generator;
mod model;
mod prediction;
mod robot;
mod simulator;
mod trajectory;
mod walk;
mod walker;

use pyo3::prelude::*;

/// The compiled core of gzmp. Use the re-exports in `gzmp` rather than this module.
#[pymodule]
fn _gzmp(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MAX_PREVIEW_STEPS", crate::pattern::MAX_PREVIEW_STEPS)?;
    m.add_class::<generator::PyGenerator>()?;
    m.add_class::<generator::PyGains>()?;
    m.add_class::<trajectory::PyTrajectory>()?;
    m.add_class::<trajectory::PyPatternSample>()?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<robot::PyRobot>()?;
    m.add_function(wrap_pyfunction!(robot::py_resolve_path, m)?)?;
    m.add_class::<simulator::PySimulator>()?;
    m.add_function(wrap_pyfunction!(prediction::py_predict_momentum, m)?)?;
    m.add_class::<controller::PyController>()?;
    m.add_class::<controller::PyTargets>()?;
    m.add_class::<controller::PyFootTarget>()?;
    m.add_class::<controller::PyControlOutput>()?;
    m.add_class::<walker::PyWalker>()?;
    m.add_function(wrap_pyfunction!(walk::py_run_walk, m)?)?;
    m.add_function(wrap_pyfunction!(walk::py_walk_channels, m)?)?;
    m.add_function(wrap_pyfunction!(walk::py_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(walk::py_controller_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(walk::py_support_polygon, m)?)?;
    m.add_function(wrap_pyfunction!(errors::py_panic_for_tests, m)?)?;
    Ok(())
}
