//! The online walk and gzmp's closed loop around it.
//!
//! * [`walker`]: the [`Walker`] — plan, generator, predicted momentum, stance references,
//!   feedback and pattern controller; one control period per [`Walker::tick`], in any loop.
//! * [`run`](mod@run): the walker in gzmp's rapier simulator, logged ([`log`]), with the fall
//!   criteria ([`fall`]).
//! * [`plan`]: what the walk follows (ZMP reference, known momentum, sole trajectories).
//! * [`options`]: the walk's settings and their defaults.
//! * [`feedback`]: the measured-ZMP feedback into the generator.
//! * [`support`]: the support polygon and the distance to its edge.
//! * [`reach`]: a plan checked against the robot's kinematics.
//! * [`replan`]: new footsteps mid-walk (plan tails, the replanner hook).
//! * [`adapt`], [`stepping`]: the next step adapted in place and time from the measured DCM.

pub mod adapt;
pub mod fall;
pub mod feedback;
pub mod log;
pub mod options;
pub mod plan;
pub mod reach;
pub mod replan;
pub mod run;
pub mod stepping;
pub mod support;
pub mod walker;

pub use log::{ChannelInfo, WalkLog, CHANNELS};
pub use options::{FallSettings, WalkSettings, ZmpFeedback};
pub use plan::{FootPlan, WalkPlan};
pub use replan::{PlanTail, ReplanEvent, Replanner, WalkState};
pub use run::run;
pub use support::Polygon;
pub use walker::{initial_configuration, nominal_base, Walker};
