//! gzmp — walking pattern generation by ZMP preview control.
//!
//! * [`lqr`]: discrete algebraic Riccati equation (structure-preserving doubling), preview-gain
//!   recursion (Katayama / Kajita, paper eq. 7), the augmented incremental system (eq. 4).
//! * [`pattern`]: the table-cart model (eq. 3), the general model with horizontal angular
//!   momentum (eq. 11), and [`pattern::Generator`] (batch `run` and online `step`, eq. 6).
//! * [`dynamics`]: rigid-body dynamics of floating-base trees (URDF, RNEA, ABA, CRBA,
//!   centroidal momentum), Pinocchio's conventions.
//! * [`robot`]: the robot as data — a model plus its soles, base, posture and locked joints.
//! * [`plan`]: a walk as footholds and times, and the curves it implies (ZMP reference, sole
//!   trajectories, support polygons, replans), computed once.
//! * [`control`]: whole-body stance kinematics, the momentum predicted along a plan, the pattern
//!   controller.
//! * [`sim`]: the rapier-based simulator.
//! * [`walk`]: the closed loop generator → controller → simulator.
//! * `py` (feature `python`): the PyO3 glue behind `gzmp._gzmp`; no math lives there.

pub mod control;
pub mod dynamics;
pub mod error;
pub mod lqr;
pub mod pattern;
pub mod plan;
pub mod robot;
pub mod sim;
pub mod walk;

#[cfg(feature = "python")]
mod py;

/// The benches' inputs (the packaged biped as a model and a robot), shared by the unit tests:
/// one source of test robots for `cargo test`, `cargo bench` and `rust/tests/`.
#[cfg(test)]
#[path = "../../benches/common/mod.rs"]
pub(crate) mod bench_inputs;
#[cfg(test)]
extern crate self as gzmp;

pub use error::{Error, Result};
pub use pattern::{Generator, GeneratorConfig, ModelKind, PatternSample, PreviewGains, Trajectory};
pub use robot::{Robot, RobotDescription};
