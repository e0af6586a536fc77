//! Why a robot description does not fit its model.

use crate::error::Error;

/// Why a description does not fit its model. Typed by the key of the description it is about
/// (`key`: "left_foot", "posture", …, as in the `[robot]` table); converted into
/// [`Error::InvalidArgument`] (a `ValueError` in Python) at the module boundary.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RobotError {
    /// The model has no free-flyer root.
    #[error("a walking robot needs a floating-base model (load it with floating_base=True)")]
    NotFloating,
    /// A number out of its range.
    #[error("{key} {message}")]
    BadValue {
        /// The description's key.
        key: &'static str,
        /// What is wrong, with the value.
        message: String,
    },
    /// A link or frame the model does not have.
    #[error(
        "{key}: the model {model:?} has no link or frame {name:?} (some of its frames: {close:?})"
    )]
    UnknownFrame {
        /// The description's key.
        key: &'static str,
        /// The name given.
        name: String,
        /// The model's name.
        model: String,
        /// Frames with similar names (or the first ones).
        close: Vec<String>,
    },
    /// A joint the model does not have.
    #[error("{key}: the model {model:?} has no joint {name:?} (its joints: {joints:?})")]
    UnknownJoint {
        /// The description's key.
        key: &'static str,
        /// The name given.
        name: String,
        /// The model's name.
        model: String,
        /// Its joints.
        joints: Vec<String>,
    },
    /// A joint given twice.
    #[error("{key}: joint {name:?} is given twice")]
    Repeated {
        /// The description's key.
        key: &'static str,
        /// The joint.
        name: String,
    },
    /// A posture value outside the joint's limits.
    #[error("posture: joint {joint:?} = {value} is outside its limits [{lower}, {upper}]")]
    OutOfLimits {
        /// The joint.
        joint: String,
        /// The value given [rad or m].
        value: f64,
        /// Its lower limit.
        lower: f64,
        /// Its upper limit.
        upper: f64,
    },
    /// A foot or base frame fixed to the world.
    #[error("{key}: frame {name:?} is fixed to the world, not to the robot")]
    WorldFrame {
        /// The description's key.
        key: &'static str,
        /// The frame.
        name: String,
    },
    /// Both feet on one body.
    #[error("left_foot {left:?} and right_foot {right:?} move with the same body")]
    SameBody {
        /// The left foot.
        left: String,
        /// The right foot.
        right: String,
    },
    /// The base below a foot.
    #[error("base {base:?} hangs below the foot {foot:?}: the base must be above both feet")]
    BaseBelowFoot {
        /// The base frame.
        base: String,
        /// The foot.
        foot: String,
    },
    /// A massless model.
    #[error("the model {0:?} has no mass")]
    NoMass(String),
    /// A sole frame whose z axis is not along the leg (hip above sole) with straight legs, or
    /// the two soles not on one plane at the nominal posture.
    #[error(
        "{key}: the z axis of sole frame {frame:?} is {degrees:.1}° from {against}; a sole \
         frame must have z up (and x forward) when its foot stands flat — name another frame, \
         set sole_forward or set the posture"
    )]
    TiltedSole {
        /// "left_foot" or "right_foot".
        key: &'static str,
        /// The frame.
        frame: String,
        /// Its tilt [°].
        degrees: f64,
        /// What it is compared with.
        against: &'static str,
    },
    /// The two sole frames' x axes pointing different ways.
    #[error(
        "the x axes of the sole frames {left:?} and {right:?} differ by {degrees:.0}° in \
         heading at the nominal posture; both must point forward (set sole_forward when the \
         soles' forward axis is not x)"
    )]
    SoleHeadings {
        /// The left sole frame.
        left: String,
        /// The right sole frame.
        right: String,
        /// Their heading difference [°].
        degrees: f64,
    },
    /// The COM not above the soles at the nominal posture.
    #[error("the COM is not above the soles at the nominal posture (height {0:.3} m)")]
    ComBelowSoles(f64),
    /// The feet crossed at the nominal posture.
    #[error(
        "left_foot {left:?} is not to the left of right_foot {right:?} at the nominal posture \
         (lateral distance {lateral:.3} m in the walking frame of the soles, x along their x \
         axes); swap the feet, or set sole_forward if the soles' x axes do not point forward"
    )]
    FeetCrossed {
        /// The left foot.
        left: String,
        /// The right foot.
        right: String,
        /// Their lateral distance [m].
        lateral: f64,
    },
    /// The automatic crouch (no posture given) found no stance.
    #[error(
        "posture: no posture was given (and no SRDF reference configuration found), and the \
         automatic crouch to a COM height of {com_height:.3} m failed ({failure}); give \
         [robot] posture (bent knees) or com_height"
    )]
    Crouch {
        /// The COM height aimed at [m].
        com_height: f64,
        /// Why the stance solver stopped.
        failure: String,
    },
    /// An error of the model's own operations (locking joints, setting armature).
    #[error(transparent)]
    Model(#[from] Error),
}

impl RobotError {
    /// The key of the description the error is about, when there is one.
    pub fn key(&self) -> Option<&'static str> {
        match self {
            Self::BadValue { key, .. }
            | Self::UnknownFrame { key, .. }
            | Self::UnknownJoint { key, .. }
            | Self::Repeated { key, .. }
            | Self::WorldFrame { key, .. }
            | Self::TiltedSole { key, .. } => Some(key),
            Self::OutOfLimits { .. } | Self::Crouch { .. } => Some("posture"),
            Self::SameBody { .. } | Self::FeetCrossed { .. } | Self::SoleHeadings { .. } => {
                Some("left_foot")
            }
            Self::BaseBelowFoot { .. } => Some("base"),
            _ => None,
        }
    }
}

impl From<RobotError> for Error {
    fn from(e: RobotError) -> Self {
        match e {
            RobotError::Model(e) => e,
            e => Error::InvalidArgument(e.to_string()),
        }
    }
}

pub(crate) fn bad(key: &'static str, message: String) -> RobotError {
    RobotError::BadValue { key, message }
}
