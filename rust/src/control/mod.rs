//! Whole-body machinery around the pattern.
//!
//! * [`stance`]: whole-body stance kinematics — soles, COM and base orientation as tasks, the
//!   rest of the robot held at its posture.
//! * [`prediction`]: the momentum predicted from the plan (stance kinematics along the planned
//!   feet and COM), the known term of the exact ZMP equation.
//! * [`controller`]: the pattern controller, task-space inverse dynamics with contact as a QP,
//!   built from [`kkt`] (the equality-constrained least-squares solve), [`wrench`] (the ground
//!   reaction, its split over the feet, the soles' contact wrench cones), [`constrained`] (the
//!   QP with the cones and the effort limits around the least-squares solution, solved by
//!   [`qp`]) and [`balance`] (the COM reference: capture-point feedback with its ZMP saturated);
//!   its gains and weights are [`settings`].

pub mod balance;
pub mod constrained;
pub mod controller;
pub mod diagnosis;
pub mod kkt;
pub mod prediction;
pub mod qp;
pub mod settings;
pub mod stance;
pub mod targets;
pub mod wrench;

pub use controller::{
    ControlOutput, Controller, ControllerSettings, FootTarget, Targets, TaskErrors, TaskGains,
};
pub use prediction::{predict_momentum, settle, MomentumPrediction, PredictionSettings};
pub use stance::{PlanPose, StanceSolver, StanceTasks};
