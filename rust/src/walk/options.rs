//! Options of the closed loop, validated where they are defined.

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
}

/// Options of the loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkOptions {
    /// Measured-ZMP feedback.
    pub feedback: ZmpFeedback,
    /// The robot has fallen when the COM drops below this fraction of `com_height`.
    pub fall_height_ratio: f64,
    /// … or when the base tilts by more than this from its nominal orientation [rad].
    pub fall_tilt: f64,
    /// Initial sink of the soles into the ground [m] (so both register contact at once).
    pub initial_penetration: f64,
    /// … or when the measured ZMP stays off the planned support polygon (or contact is lost)
    /// for longer than this [s]; `None`: not checked.
    pub support_limit: Option<f64>,
}

impl Default for WalkOptions {
    fn default() -> Self {
        Self {
            feedback: ZmpFeedback::Off,
            fall_height_ratio: 0.7,
            fall_tilt: 0.7,
            initial_penetration: 1e-4,
            support_limit: None,
        }
    }
}

impl WalkOptions {
    /// Checks the numbers; the message names the option.
    pub fn validate(&self) -> Result<()> {
        for (name, x) in [
            ("fall_height_ratio", self.fall_height_ratio),
            ("fall_tilt", self.fall_tilt),
            ("initial_penetration", self.initial_penetration),
        ] {
            if !x.is_finite() || x < 0.0 {
                return Err(invalid!("{name} must be finite and ≥ 0, got {x}"));
            }
        }
        if let Some(limit) = self.support_limit {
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
        Ok(())
    }
}
