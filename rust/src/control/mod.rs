//! Whole-body machinery around the pattern.
//!
//! * [`prediction`]: the legs' angular momentum predicted from the plan (kinematics along the
//!   planned feet, COM and upright pelvis), the known term of the exact ZMP equation.
//! * [`controller`]: the pattern controller, task-space inverse dynamics with contact.
//! * [`support`]: the planned support polygon and a point's distance to its edge.
//! * [`walk`]: the closed loop generator → controller → simulator, with its log.

pub mod controller;
pub mod prediction;
pub mod support;
pub mod walk;

pub use controller::{
    ControlOutput, Controller, ControllerSettings, FootTarget, Targets, TaskGains,
};
pub use prediction::{predict_momentum, solve_stance, MomentumPrediction, PlanPose, StanceTasks};
pub use walk::{
    initial_configuration, walk, FootPlan, WalkLog, WalkOptions, WalkPlan, ZmpFeedback,
};
