//! Why a Riccati solve failed, with the offending mode as data (not only as text), so that a
//! caller can decide on it — e.g. the pattern generator explains an undetectable ΔH mode by
//! the model's λ_H weight. Converted into [`crate::Error`] (the Python classes) at the
//! module boundary; the messages are the user-facing ones.

use thiserror::Error;

use super::modes::BadMode;

/// What is wrong with a mode that has no stabilizing solution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Defect {
    /// The input cannot reach it.
    Unstabilizable,
    /// Neither weighted nor seen through the weighted states.
    Undetectable,
}

/// A failed Riccati solve.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DareError {
    /// The problem data are not admissible (NaN, Q not PSD, R not PD, …).
    #[error("{0}")]
    InvalidData(String),
    /// A mode with |λ| ≥ 1 that no feedback or no weight reaches.
    #[error("{}", describe_unreachable(.mode, *.defect, .names))]
    UnreachableMode {
        /// The mode: its magnitude and the state indices (of the solved problem) carrying it.
        mode: BadMode,
        /// Unstabilizable or undetectable.
        defect: Defect,
        /// Names of the solved problem's states (indexing `mode.states`).
        names: Vec<String>,
    },
    /// No stabilizing solution for another reason (singular R + BᵀPB, doubling breakdown,
    /// a solution that does not stabilize).
    #[error("{0}")]
    NoStabilizingSolution(String),
    /// The iteration stopped before reaching its tolerance.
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
}

impl DareError {
    /// The bad mode with its state indices mapped through `to_outer` (index in the solved
    /// problem → index in an enclosing one, e.g. one axis of a split problem → the full
    /// augmented state) and the enclosing problem's names.
    pub fn remap(self, to_outer: &[usize], outer_names: &[String]) -> Self {
        match self {
            Self::UnreachableMode { mode, defect, .. } => Self::UnreachableMode {
                mode: BadMode {
                    states: mode.states.iter().map(|&i| to_outer[i]).collect(),
                    ..mode
                },
                defect,
                names: outer_names.to_vec(),
            },
            other => other,
        }
    }
}

/// "ΔH_y (|λ| = 1.000000)" for the states carrying `mode`.
fn describe_mode(mode: &BadMode, names: &[String]) -> String {
    let parts: Vec<String> = mode
        .states
        .iter()
        .map(|&i| names.get(i).cloned().unwrap_or_else(|| format!("x[{i}]")))
        .collect();
    format!(
        "{} (|λ| = {:.6})",
        parts.join(", "),
        mode.eigenvalue_magnitude
    )
}

fn describe_unreachable(mode: &BadMode, defect: Defect, names: &[String]) -> String {
    let what = describe_mode(mode, names);
    match defect {
        Defect::Unstabilizable => format!(
            "no stabilizing Riccati solution: the mode of {what} is not stabilizable (the input \
             cannot reach it)"
        ),
        Defect::Undetectable => format!(
            "no stabilizing Riccati solution: the mode of {what} is not detectable (neither \
             weighted nor seen through the weighted states); give it a positive weight"
        ),
    }
}

impl From<DareError> for crate::Error {
    fn from(e: DareError) -> Self {
        match e {
            DareError::InvalidData(msg) => Self::InvalidArgument(msg),
            DareError::NotConverged {
                what,
                iterations,
                change,
            } => Self::NotConverged {
                what,
                iterations,
                change,
            },
            e @ (DareError::UnreachableMode { .. } | DareError::NoStabilizingSolution(_)) => {
                Self::NoStabilizingSolution(e.to_string())
            }
        }
    }
}
