//! The one error type of gzmp. `py/` maps each variant to a Python exception class.

use thiserror::Error;

/// Every fallible gzmp operation returns `Result<T, Error>`.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Error {
    /// A caller-supplied value is wrong: shape, sign, finiteness, size. The message names the
    /// argument, what it was and what was expected.
    #[error("{0}")]
    InvalidArgument(String),
    /// The Riccati equation has no stabilizing solution (a mode is not stabilizable by the input
    /// or not detectable through the weights), or the solution found does not stabilize.
    #[error("{0}")]
    NoStabilizingSolution(String),
    /// An iterative solver stopped before reaching its tolerance.
    #[error(
        "{what} did not converge after {iterations} iterations (relative change {change:.3e})"
    )]
    NotConverged {
        /// Which solver.
        what: &'static str,
        /// Iterations run.
        iterations: usize,
        /// Last relative change.
        change: f64,
    },
    /// A robot model (URDF) is malformed; the message names the link or joint.
    #[error("{0}")]
    InvalidModel(String),
    /// A simulation produced non-finite or runaway state; the message names the step.
    #[error("{0}")]
    SimulationDiverged(String),
    /// A bug in gzmp (e.g. a panic caught in a worker thread).
    #[error("internal error in gzmp (please report): {0}")]
    Internal(String),
    /// The online generator has no reference sample left to consume.
    #[error("{0}")]
    EmptyQueue(String),
    /// A replan a plan cannot take (a time outside the plan, sides that do not alternate from
    /// the next foot to land, a touchdown out of reach); the message says which.
    #[error("{0}")]
    Replan(String),
}

/// Shorthand used throughout the crate.
pub type Result<T> = std::result::Result<T, Error>;

/// Builds an [`Error::InvalidArgument`] from a format string.
#[macro_export]
macro_rules! invalid {
    ($($arg:tt)*) => { $crate::error::Error::InvalidArgument(format!($($arg)*)) };
}
