//! A rapier-based physics simulator for floating-base robots built from a gzmp `Model`:
//! torque input and an implicit joint PD (position actuators) with effort limits and armature,
//! state in gzmp's convention, contact wrenches and the measured ZMP, pushes and the paper's
//! random disturbance. The feet are data ([`Foot`]: a link's URDF shapes or a [`Sole`] box);
//! the other URDF shapes collide or not ([`Collisions`]).
//!
//! * [`world`]: building the rapier world (bodies, multibody joints, colliders, ground).
//! * [`simulator`]: stepping, reading and writing the state.
//! * [`contacts`]: contact wrenches and centres of pressure from the solver's impulses.
//! * [`disturbance`]: pushes and the random disturbance.
//! * [`ground`]: the ground's contact manifolds without allocation (a query dispatcher).
//! * [`convert`]: nalgebra ↔ glam.

pub mod contacts;
pub mod convert;
pub mod disturbance;
pub mod ground;
pub mod simulator;
pub mod world;

pub use contacts::{ContactReport, ContactWrench};
pub use disturbance::{Push, RandomDisturbance};
pub use simulator::{JointPd, Simulator};
pub use world::{Collisions, EffortLimit, Foot, JointValues, SimSettings, Sole};
