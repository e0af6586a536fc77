//! Linear-quadratic machinery of preview control.
//!
//! * [`augmented`]: the incremental system X̃ = [y; ΔX] with integral action (paper eq. 4).
//! * [`dare`]: the discrete algebraic Riccati equation, solved by the structure-preserving
//!   doubling algorithm with a Newton polish, checked by residual and closed-loop spectrum.
//! * [`modes`]: stabilizability / detectability tests that name the offending state.
//! * [`error`]: why a solve failed, the offending mode as typed data.
//! * [`preview`]: the preview-gain recursion G(i) (paper eq. 7c–7d) and its geometric form,
//!   which turns a window sum of gains into a backward recursion.

pub mod augmented;
pub mod dare;
pub mod error;
pub mod modes;
pub mod preview;

pub use augmented::augment;
pub use dare::{relative_residual, solve_dare, DareOptions, DareSolution};
pub use error::{DareError, Defect};
pub use modes::BadMode;
pub use preview::{decay_horizon_bound, preview_gains, GeometricPreview, DECAY_TOLERANCE};
