//! Settings of the online walk and of its closed loop, each default owned here (the Python
//! configuration and the docs read them through `gzmp.defaults()`).

use crate::control::prediction::PredictionSettings;
use crate::error::Result;
use crate::invalid;

/// Measured-ZMP feedback into the generator's integral term.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ZmpFeedback {
    /// The generator uses its own model ZMP.
    Off,
    /// The measured CoP of the last simulator step (the paper).
    Raw,
    /// The measured CoP through a first-order low-pass at `cutoff` [Hz]; with
    /// `single_support_only`, fed back in single support only.
    Filtered {
        /// Cut-off frequency [Hz].
        cutoff: f64,
        /// Feed back only while one foot stands.
        single_support_only: bool,
    },
}

/// Default cut-off of the filtered feedback [Hz].
pub const DEFAULT_CUTOFF: f64 = 20.0;

impl ZmpFeedback {
    /// From the names of the Python API and the configuration: "off", "raw", "filtered".
    pub fn parse(name: &str, cutoff: f64, single_support_only: bool) -> Result<Self> {
        match name {
            "off" => Ok(Self::Off),
            "raw" => Ok(Self::Raw),
            "filtered" => Ok(Self::Filtered {
                cutoff,
                single_support_only,
            }),
            other => Err(invalid!(
                "feedback must be 'off', 'raw' or 'filtered', got {other:?}"
            )),
        }
    }

    /// The configuration's name of the mode.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Off => "off",
            Self::Raw => "raw",
            Self::Filtered { .. } => "filtered",
        }
    }
}

/// When a walk counts as a fall (checked by the closed loop, [`super::fall`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FallSettings {
    /// The robot has fallen when the COM drops below this fraction of `com_height`.
    pub height_ratio: f64,
    /// … or when the base tilts by more than this from its nominal orientation [rad].
    pub tilt: f64,
    /// … or when the measured ZMP stays off the planned support polygon (or contact is lost)
    /// for longer than this [s]; `None`: not checked (right for a walk that adapts its steps,
    /// whose support is not the planned one).
    pub support_limit: Option<f64>,
    /// … or when a link other than the feet touches the ground (its collision shapes' lowest
    /// point below z = 0, checked every [`super::fall::CLEARANCE_PERIOD`] steps): the physical
    /// criterion of a walk that adapts its steps.
    pub links: bool,
}

impl Default for FallSettings {
    fn default() -> Self {
        Self {
            height_ratio: 0.7,
            tilt: 0.7,
            support_limit: Some(0.1),
            links: false,
        }
    }
}

/// Settings of the online walk ([`super::Walker`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkSettings {
    /// Measured-ZMP feedback.
    pub feedback: ZmpFeedback,
    /// Preview the legs' momentum predicted along the plan as the known ZMP offset, and add
    /// it to the HAM target.
    pub predicted: bool,
    /// The prediction ↔ pattern fixed point.
    pub prediction: PredictionSettings,
    /// Initial sink of the soles into the ground [m] (so both register contact at once).
    pub initial_penetration: f64,
    /// Fall criteria of the closed loop.
    pub fall: FallSettings,
    /// Step adaptation from the measured DCM ([`super::stepping`]); none: the plan's steps.
    pub stepping: Option<super::stepping::Stepping>,
}

impl Default for WalkSettings {
    fn default() -> Self {
        Self {
            feedback: ZmpFeedback::Off,
            predicted: true,
            prediction: PredictionSettings::default(),
            initial_penetration: 1e-4,
            fall: FallSettings::default(),
            stepping: None,
        }
    }
}

impl WalkSettings {
    /// Checks the numbers; the message names the setting.
    pub fn validate(&self) -> Result<()> {
        for (name, x) in [
            ("fall_height_ratio", self.fall.height_ratio),
            ("fall_tilt", self.fall.tilt),
            ("initial_penetration", self.initial_penetration),
        ] {
            if !x.is_finite() || x < 0.0 {
                return Err(invalid!("{name} must be finite and ≥ 0, got {x}"));
            }
        }
        if let Some(limit) = self.fall.support_limit {
            if !(limit.is_finite() && limit > 0.0) {
                return Err(invalid!(
                    "support_limit must be a positive time [s] or None, got {limit}"
                ));
            }
        }
        if let ZmpFeedback::Filtered { cutoff, .. } = self.feedback {
            if !(cutoff.is_finite() && cutoff > 0.0) {
                return Err(invalid!(
                    "the feedback cut-off must be positive, got {cutoff}"
                ));
            }
        }
        if let Some(stepping) = &self.stepping {
            stepping.validate()?;
        }
        self.prediction.validate()
    }
}

/// How a walk's simulator is set up (its other settings are [`crate::sim::SimSettings`]'s
/// defaults): the walk's choices, owned here.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkSimulation {
    /// Simulator and controller period [s].
    pub dt: f64,
    /// rapier solver iterations: 1 (the measured ZMP agrees with 4 iterations to 0.1 mm on the
    /// paper's walks, at a quarter of the cost).
    pub iterations: usize,
    /// Only the feet collide: a walk's other links cannot reach the ground before it counts
    /// as a fall.
    pub collisions: crate::sim::Collisions,
    /// A torque beyond a joint's URDF effort limit is clamped.
    pub effort_limit: crate::sim::EffortLimit,
}

impl Default for WalkSimulation {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            iterations: 1,
            collisions: crate::sim::Collisions::None,
            effort_limit: crate::sim::EffortLimit::Clamp,
        }
    }
}
