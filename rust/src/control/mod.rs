//! Whole-body machinery around the pattern.
//!
//! * [`stance`]: whole-body stance kinematics — soles, COM and base orientation as tasks, the
//!   rest of the robot held at its posture.
//! * [`prediction`]: the momentum predicted from the plan (stance kinematics along the planned
//!   feet and COM), the known term of the exact ZMP equation.
//! * [`controller`]: the pattern controller, task-space inverse dynamics with contact, built
//!   from [`kkt`] (the constrained least-squares solve) and [`wrench`] (the ground reaction and
//!   its split over the feet).

pub mod controller;
pub mod kkt;
pub mod prediction;
pub mod stance;
pub mod wrench;

pub use controller::{
    ControlOutput, Controller, ControllerSettings, FootTarget, Targets, TaskErrors, TaskGains,
};
pub use prediction::{predict_momentum, settle, MomentumPrediction, PredictionSettings};
pub use stance::{PlanPose, StanceSolver, StanceTasks};
