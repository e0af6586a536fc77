//! The robot as data: a kinematic tree ([`Model`]) plus what a walk needs to know about it —
//! the two sole frames and their size, the base link, a nominal posture and the joints held
//! fixed. Nothing else in gzmp knows a robot's link names, sizes or masses.
//!
//! A [`RobotDescription`] names things (links, joints); [`Robot::new`] resolves the names on a
//! model, checks them, adds a frame at each sole centre when an offset is given, locks the
//! joints listed in `locked_joints` (a reduced model, as Pinocchio's `buildReducedModel`) and
//! derives the walking geometry of the nominal stance: COM height above the soles, lateral
//! distance between the soles, leg length.

use crate::dynamics::centroidal::center_of_mass;
use crate::dynamics::configuration::neutral;
use crate::dynamics::kinematics::{frame_placement, placements};
use crate::dynamics::spatial::{Se3, V3};
use crate::dynamics::{Data, Frame, JointKind, Model};
use crate::error::Error;

/// Largest tilt [rad] of a sole frame's z axis from the base's z axis at the nominal posture:
/// a sole frame must point up when its foot is flat.
pub const MAX_SOLE_TILT: f64 = 0.087; // 5°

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
    /// A sole frame whose z axis does not point up at the nominal posture.
    #[error(
        "{key}: the z axis of sole frame {frame:?} is tilted by {degrees:.1}° from the base's at \
         the nominal posture; a sole frame must have z up (and x forward) when its foot stands \
         flat — name another frame or set the posture"
    )]
    TiltedSole {
        /// "left_foot" or "right_foot".
        key: &'static str,
        /// The frame.
        frame: String,
        /// Its tilt [°].
        degrees: f64,
    },
    /// The COM not above the soles at the nominal posture.
    #[error("the COM is not above the soles at the nominal posture (height {0:.3} m)")]
    ComBelowSoles(f64),
    /// The feet crossed at the nominal posture.
    #[error(
        "left_foot {left:?} is not to the left of right_foot {right:?} at the nominal posture \
         (lateral distance {lateral:.3} m along the base's y axis)"
    )]
    FeetCrossed {
        /// The left foot.
        left: String,
        /// The right foot.
        right: String,
        /// Their lateral distance [m].
        lateral: f64,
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
            Self::OutOfLimits { .. } => Some("posture"),
            Self::SameBody { .. } | Self::FeetCrossed { .. } => Some("left_foot"),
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

fn bad(key: &'static str, message: String) -> RobotError {
    RobotError::BadValue { key, message }
}

/// What a walk needs beyond the URDF, by name.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RobotDescription {
    /// A label (default: the model's name).
    pub name: Option<String>,
    /// Link or frame of the left sole.
    pub left_foot: String,
    /// Link or frame of the right sole.
    pub right_foot: String,
    /// Sole centre in the left and right foot frames [m].
    pub sole_offset: [V3; 2],
    /// Sole box (length along the foot's x, width along its y) [m].
    pub sole_size: [f64; 2],
    /// The floating-base link (orientation task, pushes); `None`: the model's root link.
    pub base: Option<String>,
    /// Nominal joint values [rad or m] by joint name; joints not named are at 0 (clamped into
    /// their limits).
    pub posture: Vec<(String, f64)>,
    /// Joints fixed at their posture value (a reduced model).
    pub locked_joints: Vec<String>,
    /// The COM height above the ground for walking [m]; `None`: that of the nominal stance.
    pub com_height: Option<f64>,
    /// Reflected rotor inertia of every one-DoF joint [kg·m²] (`joint_armature` overrides it).
    pub armature: f64,
    /// Rotor inertia of named joints [kg·m²].
    pub joint_armature: Vec<(String, f64)>,
}

/// One sole: the frame at its centre and the size of its box.
#[derive(Debug, Clone, PartialEq)]
pub struct Sole {
    /// Frame index (in [`Robot::model`]) at the sole centre, z up when the foot is flat.
    pub frame: usize,
    /// The body the foot moves with.
    pub body: usize,
    /// The link or frame the description named.
    pub link: String,
    /// (length, width) [m].
    pub size: [f64; 2],
}

/// A robot ready to walk.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// Label.
    pub name: String,
    /// The kinematic tree (reduced by the locked joints), with the sole-centre frames.
    pub model: Model,
    /// Left and right soles.
    pub soles: [Sole; 2],
    /// Frame index of the base link.
    pub base: usize,
    /// The body of the base frame.
    pub base_body: usize,
    /// Nominal configuration (nq): the base at the origin, upright; the joints at the posture.
    pub posture: Vec<f64>,
    /// The locked joints and the values they are held at.
    pub locked: Vec<(String, f64)>,
    /// COM height above the soles for walking [m].
    pub com_height: f64,
    /// COM height above the soles at the nominal posture [m].
    pub nominal_com_height: f64,
    /// Lateral distance between the sole centres at the nominal posture [m].
    pub step_width: f64,
    /// Length of the shorter leg: the height of its hip joint above its sole at the zero
    /// configuration (straight legs) [m].
    pub leg_length: f64,
}

fn frame_of(
    model: &Model,
    name: &str,
    key: &'static str,
) -> std::result::Result<usize, RobotError> {
    model.frame_index(name).ok_or_else(|| {
        let lower = name.to_lowercase();
        let mut close: Vec<String> = model
            .frames
            .iter()
            .map(|f| f.name.as_str())
            .filter(|n| {
                let n = n.to_lowercase();
                ["foot", "sole", "ankle", "base", "pelvis", "torso"]
                    .iter()
                    .any(|k| n.contains(k) && lower.contains(k))
                    || n.contains(&lower)
                    || lower.contains(&n)
            })
            .take(8)
            .map(String::from)
            .collect();
        if close.is_empty() {
            close = model
                .frames
                .iter()
                .take(8)
                .map(|f| f.name.clone())
                .collect();
        }
        RobotError::UnknownFrame {
            key,
            name: name.to_string(),
            model: model.name.clone(),
            close,
        }
    })
}

impl Robot {
    /// Resolves `description` on `model` (a floating-base tree; see the module doc).
    pub fn new(
        model: &Model,
        description: &RobotDescription,
    ) -> std::result::Result<Self, RobotError> {
        let d = description;
        if !model.floating_base() {
            return Err(RobotError::NotFloating);
        }
        for (i, s) in d.sole_size.iter().enumerate() {
            if !(s.is_finite() && *s > 0.0) {
                return Err(bad(
                    "sole_size",
                    format!("[{i}] must be a positive length [m], got {s}"),
                ));
            }
        }
        if d.sole_offset.iter().flatten().any(|x| !x.is_finite()) {
            return Err(bad("sole_offset", "must be finite".into()));
        }
        if let Some(h) = d.com_height {
            if !(h.is_finite() && h > 0.0) {
                return Err(bad("com_height", format!("must be positive [m], got {h}")));
            }
        }
        // Posture and locked joints by name.
        let joint = |name: &str, key: &'static str| {
            model
                .bodies
                .iter()
                .position(|b| b.joint_name == name && b.kind != JointKind::FreeFlyer)
                .ok_or_else(|| RobotError::UnknownJoint {
                    key,
                    name: name.to_string(),
                    model: model.name.clone(),
                    joints: model.joint_names(),
                })
        };
        let mut q = neutral(model);
        let mut seen = std::collections::HashSet::new();
        for (name, value) in &d.posture {
            let b = &model.bodies[joint(name, "posture")?];
            if !seen.insert(name.as_str()) {
                return Err(RobotError::Repeated {
                    key: "posture",
                    name: name.clone(),
                });
            }
            if !value.is_finite() {
                return Err(bad(
                    "posture",
                    format!("joint {name:?} = {value} is not finite"),
                ));
            }
            if *value < b.lower - 1e-9 || *value > b.upper + 1e-9 {
                return Err(RobotError::OutOfLimits {
                    joint: name.clone(),
                    value: *value,
                    lower: b.lower,
                    upper: b.upper,
                });
            }
            set_joint(&mut q, b.kind, b.idx_q, *value);
        }
        // Joints not named: 0, clamped into their limits.
        for b in &model.bodies {
            if b.kind.nq() == 1 && !seen.contains(b.joint_name.as_str()) {
                q[b.idx_q] = 0.0_f64.clamp(b.lower, b.upper);
            }
        }
        let mut locked = Vec::new();
        for name in &d.locked_joints {
            let b = &model.bodies[joint(name, "locked_joints")?];
            if locked.iter().any(|(n, _): &(String, f64)| n == name) {
                return Err(RobotError::Repeated {
                    key: "locked_joints",
                    name: name.clone(),
                });
            }
            locked.push((name.clone(), joint_value(&q, b.kind, b.idx_q)));
        }
        // Armature: on every one-DoF joint, then the named ones (locked joints' goes with them).
        let mut model = model.clone();
        if !(d.armature.is_finite() && d.armature >= 0.0) {
            return Err(bad(
                "armature",
                format!("must be finite and ≥ 0 [kg·m²], got {}", d.armature),
            ));
        }
        let every: Vec<(String, f64)> = model
            .bodies
            .iter()
            .filter(|b| b.kind.nv() == 1)
            .map(|b| (b.joint_name.clone(), d.armature))
            .collect();
        model.set_armature(&every)?;
        for (name, _) in &d.joint_armature {
            joint(name, "joint_armature")?;
        }
        model.set_armature(&d.joint_armature)?;
        let model = &model;
        // Lock: the reduced model, and the posture of the joints left.
        let (mut model, posture) = if locked.is_empty() {
            (model.clone(), q)
        } else {
            let names: Vec<&str> = locked.iter().map(|(n, _)| n.as_str()).collect();
            let reduced = crate::dynamics::reduce::reduced(model, &names, &q)?;
            let mut q_reduced = neutral(&reduced);
            for b in reduced
                .bodies
                .iter()
                .filter(|b| b.kind != JointKind::FreeFlyer)
            {
                let full = &model.bodies[joint(&b.joint_name, "posture")?];
                let value = joint_value(&q, full.kind, full.idx_q);
                set_joint(&mut q_reduced, b.kind, b.idx_q, value);
            }
            (reduced, q_reduced)
        };

        // Soles: the named frames, or new frames at their centres.
        let names = [&d.left_foot, &d.right_foot];
        let roles = ["left_foot", "right_foot"];
        let mut soles = Vec::with_capacity(2);
        for side in 0..2 {
            let f = frame_of(&model, names[side], roles[side])?;
            let body = model.frames[f].body.ok_or_else(|| RobotError::WorldFrame {
                key: roles[side],
                name: names[side].clone(),
            })?;
            let offset = d.sole_offset[side];
            let frame = if offset == V3::zeros() {
                f
            } else {
                let placement = model.frames[f].placement.compose(&Se3 {
                    rot: nalgebra::Matrix3::identity(),
                    trans: offset,
                });
                let name = unique_frame_name(&model, &format!("{}_sole_centre", names[side]));
                model.frames.push(Frame {
                    name,
                    body: Some(body),
                    placement,
                });
                model.frames.len() - 1
            };
            soles.push(Sole {
                frame,
                body,
                link: names[side].clone(),
                size: d.sole_size,
            });
        }
        let soles: [Sole; 2] = [soles[0].clone(), soles[1].clone()];
        if soles[0].body == soles[1].body {
            return Err(RobotError::SameBody {
                left: d.left_foot.clone(),
                right: d.right_foot.clone(),
            });
        }
        let base = match &d.base {
            Some(name) => frame_of(&model, name, "base")?,
            None => model
                .frames
                .iter()
                .position(|f| f.body == Some(0) && f.name == model.bodies[0].link_name)
                .ok_or_else(|| Error::Internal("the root link has no frame".into()))?,
        };
        let base_body = model.frames[base]
            .body
            .ok_or_else(|| RobotError::WorldFrame {
                key: "base",
                name: model.frames[base].name.clone(),
            })?;
        for s in &soles {
            if model.supports(s.body, base_body) {
                return Err(RobotError::BaseBelowFoot {
                    base: model.frames[base].name.clone(),
                    foot: s.link.clone(),
                });
            }
        }
        if model.mass() <= 0.0 {
            return Err(RobotError::NoMass(model.name.clone()));
        }

        // Geometry of the nominal stance (base upright at the origin).
        let mut data = Data::new(&model);
        placements(&model, &mut data, &posture);
        let base_rot = frame_placement(&model, &data, base).rot;
        let x = [
            frame_placement(&model, &data, soles[0].frame),
            frame_placement(&model, &data, soles[1].frame),
        ];
        for (side, s) in soles.iter().enumerate() {
            let up = base_rot.transpose() * x[side].rot.column(2);
            let tilt = up.z.clamp(-1.0, 1.0).acos();
            if tilt > MAX_SOLE_TILT {
                return Err(RobotError::TiltedSole {
                    key: roles[side],
                    frame: s.link.clone(),
                    degrees: tilt.to_degrees(),
                });
            }
        }
        let com = center_of_mass(&model, &data);
        let ground = 0.5 * (x[0].trans.z + x[1].trans.z);
        let nominal_com_height = com.z - ground;
        if nominal_com_height <= 0.0 {
            return Err(RobotError::ComBelowSoles(nominal_com_height));
        }
        let lateral = base_rot.transpose() * (x[0].trans - x[1].trans);
        let step_width = lateral.y;
        if step_width <= 0.0 {
            return Err(RobotError::FeetCrossed {
                left: d.left_foot.clone(),
                right: d.right_foot.clone(),
                lateral: step_width,
            });
        }
        placements(&model, &mut data, &neutral(&model));
        let leg_length = soles
            .iter()
            .map(|s| leg_height(&model, &data, base_body, s))
            .fold(f64::INFINITY, f64::min);
        Ok(Self {
            name: d.name.clone().unwrap_or_else(|| model.name.clone()),
            com_height: d.com_height.unwrap_or(nominal_com_height),
            model,
            soles,
            base,
            base_body,
            posture,
            locked,
            nominal_com_height,
            step_width,
            leg_length,
        })
    }

    /// Total mass [kg].
    pub fn mass(&self) -> f64 {
        self.model.mass()
    }

    /// Gravity's magnitude [m/s²] (the model's gravity must be vertical for walking).
    pub fn gravity(&self) -> f64 {
        -self.model.gravity.z
    }

    /// Frame indices of the left and right soles.
    pub fn sole_frames(&self) -> [usize; 2] {
        [self.soles[0].frame, self.soles[1].frame]
    }
}

/// The height of the leg's first joint (the hip) above the sole at the zero configuration
/// (straight legs) [m]; `placed` holds that configuration's placements.
fn leg_height(model: &Model, placed: &Data, base: usize, sole: &Sole) -> f64 {
    let mut hip = sole.body;
    while let Some(p) = model.bodies[hip].parent {
        if model.supports(p, base) {
            break;
        }
        hip = p;
    }
    let sole_z = frame_placement(model, placed, sole.frame).trans.z;
    placed.o_m_i[hip].trans.z - sole_z
}

fn unique_frame_name(model: &Model, base: &str) -> String {
    let mut name = base.to_string();
    let mut k = 1;
    while model.frame_index(&name).is_some() {
        k += 1;
        name = format!("{base}_{k}");
    }
    name
}

fn set_joint(q: &mut [f64], kind: JointKind, idx: usize, value: f64) {
    match kind {
        JointKind::RevoluteUnbounded { .. } => {
            q[idx] = value.cos();
            q[idx + 1] = value.sin();
        }
        JointKind::FreeFlyer => {}
        _ => q[idx] = value,
    }
}

fn joint_value(q: &[f64], kind: JointKind, idx: usize) -> f64 {
    match kind {
        JointKind::RevoluteUnbounded { .. } => q[idx + 1].atan2(q[idx]),
        JointKind::FreeFlyer => 0.0,
        _ => q[idx],
    }
}

/// Test inputs of the crate's unit tests: the benches' (`benches/common`).
#[cfg(test)]
pub(crate) mod testing {
    pub use crate::bench_inputs::{biped as biped12_model, biped_robot as biped12};
    use crate::dynamics::Model;

    /// The bent-knee posture with the base 0.43 m up.
    pub fn bent_knee_pose(model: &Model) -> Vec<f64> {
        let mut q = biped12().posture;
        assert_eq!(q.len(), model.nq);
        q[2] = 0.43;
        q
    }
}

#[cfg(test)]
mod tests {
    use super::testing::biped12_model as biped;
    use super::*;

    fn description() -> RobotDescription {
        RobotDescription {
            left_foot: "l_sole".into(),
            right_foot: "r_sole".into(),
            sole_size: [0.14, 0.08],
            ..Default::default()
        }
    }

    #[test]
    fn the_stance_geometry_follows_from_the_model() {
        let model = biped();
        let robot = Robot::new(&model, &description()).unwrap();
        assert_eq!(robot.model.frames[robot.base].name, "pelvis");
        assert!(
            (robot.step_width - 0.12).abs() < 1e-9,
            "{}",
            robot.step_width
        );
        assert!(robot.nominal_com_height > 0.3 && robot.nominal_com_height < 0.5);
        assert_eq!(robot.com_height, robot.nominal_com_height);
        assert!(robot.leg_length > 0.3 && robot.leg_length < 0.45);
        assert!((robot.mass() - model.mass()).abs() < 1e-12);
    }

    #[test]
    fn an_offset_adds_a_sole_centre_frame() {
        let model = biped();
        let d = RobotDescription {
            sole_offset: [V3::new(0.01, 0.0, 0.0); 2],
            ..description()
        };
        let robot = Robot::new(&model, &d).unwrap();
        assert_eq!(robot.model.frames.len(), model.frames.len() + 2);
        let f = &robot.model.frames[robot.soles[0].frame];
        assert_eq!(f.name, "l_sole_sole_centre");
        let base = &model.frames[model.frame_index("l_sole").unwrap()];
        assert!(
            (f.placement.trans - base.placement.trans - V3::new(0.01, 0.0, 0.0)).norm() < 1e-12
        );
    }

    #[test]
    fn locked_joints_leave_a_smaller_model_at_the_posture() {
        let model = biped();
        let d = RobotDescription {
            posture: vec![
                ("l_hip_pitch".into(), -0.25),
                ("l_knee".into(), 0.5),
                ("l_ankle_pitch".into(), -0.25),
                ("r_hip_pitch".into(), -0.2),
                ("r_knee".into(), 0.4),
                ("r_ankle_pitch".into(), -0.2),
            ],
            locked_joints: vec!["l_hip_yaw".into(), "r_hip_yaw".into(), "l_knee".into()],
            ..description()
        };
        let robot = Robot::new(&model, &d).unwrap();
        assert_eq!(robot.model.nv, model.nv - 3);
        assert_eq!(robot.locked.len(), 3);
        assert_eq!(robot.locked[2], ("l_knee".to_string(), 0.5));
        assert!(robot.model.bodies.iter().all(|b| b.joint_name != "l_knee"));
        assert!((robot.mass() - model.mass()).abs() < 1e-12);
        let r_knee = robot
            .model
            .bodies
            .iter()
            .find(|b| b.joint_name == "r_knee")
            .unwrap();
        assert_eq!(robot.posture[r_knee.idx_q], 0.4);
        // The locked knee bends the left leg: the COM moves back relative to unlocked.
        assert!(
            robot.nominal_com_height
                < Robot::new(&model, &description())
                    .unwrap()
                    .nominal_com_height
        );
    }

    #[test]
    fn mistakes_are_typed_by_the_key_they_are_about() {
        let model = biped();
        let e = Robot::new(
            &model,
            &RobotDescription {
                right_foot: "toe".into(),
                ..description()
            },
        )
        .unwrap_err();
        assert!(
            matches!(&e, RobotError::UnknownFrame { key: "right_foot", name, .. } if name == "toe")
        );
        assert_eq!(e.key(), Some("right_foot"));
        let e = Robot::new(
            &model,
            &RobotDescription {
                posture: vec![("l_knee".into(), 9.0)],
                ..description()
            },
        )
        .unwrap_err();
        assert!(matches!(e, RobotError::OutOfLimits { value, .. } if value == 9.0));
    }

    #[test]
    fn mistakes_name_the_frame_or_joint() {
        let model = biped();
        let err = |d: RobotDescription| Robot::new(&model, &d).unwrap_err().to_string();
        let e = err(RobotDescription {
            left_foot: "left_sole_link".into(),
            ..description()
        });
        assert!(
            e.contains("left_foot") && e.contains("left_sole_link"),
            "{e}"
        );
        assert!(e.contains("l_sole"), "suggests the close frames: {e}");
        let e = err(RobotDescription {
            posture: vec![("elbow".into(), 0.3)],
            ..description()
        });
        assert!(e.contains("posture") && e.contains("elbow"), "{e}");
        let e = err(RobotDescription {
            left_foot: "r_sole".into(),
            right_foot: "l_sole".into(),
            ..description()
        });
        assert!(e.contains("not to the left"), "{e}");
        let e = err(RobotDescription {
            sole_size: [0.0, 0.08],
            ..description()
        });
        assert!(e.contains("sole_size"), "{e}");
        let e = err(RobotDescription {
            base: Some("l_foot".into()),
            ..description()
        });
        assert!(e.contains("below the foot"), "{e}");
    }
}
