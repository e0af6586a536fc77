//! Rigid-body dynamics of floating-base trees (Featherstone's algorithms, Pinocchio's
//! conventions — see `model` for the configuration layout).
//!
//! * [`spatial`]: placements, motions, forces, rigid and articulated inertias.
//! * [`model`], [`urdf`], [`geometry`]: the kinematic tree, loaded from URDF (tolerant reader,
//!   inertia policy with warnings, collision meshes as convex hulls).
//! * [`reduce`]: locking joints at given values (Pinocchio's `buildReducedModel`).
//! * [`data`]: the preallocated workspace.
//! * [`kinematics`]: placements, velocities, accelerations, frames, Jacobians.
//! * [`rnea`], [`aba`], [`crba`]: inverse dynamics, forward dynamics, mass matrix.
//! * [`centroidal`]: COM, centroidal momentum, A_g and Ȧ_g v.
//! * [`configuration`]: neutral, random, integrate, difference on the configuration manifold.

pub mod aba;
pub mod batch;
pub mod centroidal;
pub mod configuration;
pub mod crba;
pub mod data;
pub mod geometry;
pub mod kinematics;
pub mod model;
pub mod reduce;
pub mod rnea;
pub mod spatial;
pub mod urdf;

/// Standard gravity [m/s²]: every default gravity of gzmp (models, generators, simulators).
pub const STANDARD_GRAVITY: f64 = 9.81;

pub use data::Data;
pub use kinematics::Reference;
pub use model::{Body, Frame, JointKind, Model};
pub use reduce::reduced;
pub use urdf::{model_from_urdf_file, model_from_urdf_str, UrdfOptions};

#[cfg(test)]
mod tests;
