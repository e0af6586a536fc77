//! The robot as data: a kinematic tree ([`Model`]) plus what a walk needs to know about it —
//! the two sole frames and their size, the base link, a nominal posture and the joints held
//! fixed. Nothing else in gzmp knows a robot's link names, sizes or masses.
//!
//! A [`RobotDescription`] names things (links, joints); [`Robot::new`] resolves the names on a
//! model, checks them, adds a frame at each sole centre when an offset (or a turn, for soles
//! whose forward axis is not x) is given, locks the joints listed in `locked_joints` (a
//! reduced model, as Pinocchio's `buildReducedModel`) and derives what follows from the robot:
//!
//! * the **posture**: the given joint values over a reference configuration (an SRDF's
//!   `half_sitting`), the rest at 0 clamped into their limits; when neither names a leg joint,
//!   the legs are crouched ([`crouch`]) to the walking COM height, so that the stance
//!   kinematics never starts from straight (singular) knees;
//! * the **walking frame** from the soles: the root is turned so that the soles' mean frame is
//!   the world's (x forward along their x axes, z up), whatever the base link's axes — iCub's
//!   `root_link` has x backward; "left" is then the walking frame's y;
//! * the **legs** and their joints' roles ([`legs`]), for diagnostics;
//! * the stance geometry: COM height above the soles (posture's, straight legs'), the walking
//!   COM height (given, or the posture's capped at [`CROUCH_PER_LEG`] leg lengths below the
//!   straight legs' — "with margin"), the lateral distance between the soles, the leg length.

pub mod crouch;
mod error;
pub mod gait;
pub mod legs;
pub mod sole;

pub use error::RobotError;
pub use gait::Gait;
pub use legs::{JointRole, Leg, LegJoint};

use nalgebra::UnitQuaternion;

use crate::dynamics::centroidal::center_of_mass;
use crate::dynamics::configuration::neutral;
use crate::dynamics::kinematics::{frame_placement, placements, quaternion_rotation};
use crate::dynamics::spatial::{Se3, M3, V3};
use crate::dynamics::{Data, Frame, JointKind, Model};
use crate::error::Error;
use error::bad;

/// Largest angle [rad] between the two soles' z axes at the nominal posture (both feet flat
/// on one ground).
pub const MAX_SOLE_TILT: f64 = 0.087; // 5°
/// Largest angle [rad] between a sole's z axis and its leg's direction (sole to hip) at the
/// posture: a sole frame whose z is not "up the leg" is the wrong frame.
pub const MAX_LEG_TILT: f64 = 0.5; // ~29°
/// Largest heading difference [rad] between the two soles' x axes at the nominal posture.
pub const MAX_SOLE_HEADING: f64 = 0.8; // ~46°
/// The default walking COM height is at most this many leg lengths below the straight legs'
/// COM height: the knees stay bent enough for the stance solver to reach a stride. The
/// half-sitting postures of Talos' and Romeo's SRDFs sit 0.063 and 0.062 leg lengths below.
pub const CROUCH_PER_LEG: f64 = 0.06;

/// What a walk needs beyond the URDF, by name.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RobotDescription {
    /// A label (default: the model's name).
    pub name: Option<String>,
    /// Link or frame of the left sole.
    pub left_foot: String,
    /// Link or frame of the right sole.
    pub right_foot: String,
    /// Sole centre in the left and right foot frames [m]; `None`: derived with the size from
    /// the foot's collision geometry when the size is too ([`sole`]), else at the frame.
    pub sole_offset: Option<[V3; 2]>,
    /// Sole box (length along the foot's forward axis, width across) [m]; `None`: the bottom
    /// face of the foot's collision geometry ([`sole`]).
    pub sole_size: Option<[f64; 2]>,
    /// The forward direction of both feet in their sole frames: the angle [rad] about the
    /// frame's z from its x axis (0: x forward, π: x backward, π/2: y forward).
    pub sole_forward: f64,
    /// The floating-base link (orientation task, pushes); `None`: the model's root link.
    pub base: Option<String>,
    /// A reference configuration of the model (nq, e.g. an SRDF's `half_sitting`): its joint
    /// values are the posture's defaults (clamped into the limits, noted); its root is not used.
    pub reference: Option<Vec<f64>>,
    /// Nominal joint values [rad or m] by joint name (over the reference); joints named by
    /// neither are at 0 (clamped into their limits).
    pub posture: Vec<(String, f64)>,
    /// Joints fixed at their posture value (a reduced model).
    pub locked_joints: Vec<String>,
    /// The COM height above the ground for walking [m]; `None`: the posture's, at most
    /// [`CROUCH_PER_LEG`] leg lengths below the straight legs'.
    pub com_height: Option<f64>,
    /// Reflected rotor inertia of every one-DoF joint [kg·m²] (`joint_armature` overrides it).
    pub armature: f64,
    /// Rotor inertia of named joints [kg·m²].
    pub joint_armature: Vec<(String, f64)>,
}

/// One sole: the frame at its centre and the size of its box.
#[derive(Debug, Clone, PartialEq)]
pub struct Sole {
    /// Frame index (in [`Robot::model`]) at the sole centre, z up and x forward when the foot
    /// is flat.
    pub frame: usize,
    /// The body the foot moves with.
    pub body: usize,
    /// The link or frame the description named.
    pub link: String,
    /// (length, width) [m].
    pub size: [f64; 2],
}

/// Where the nominal posture came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PostureSource {
    /// The description's joint values (and a reference configuration under them).
    Given,
    /// A reference configuration alone.
    Reference,
    /// The automatic crouch ([`crouch`]).
    Crouch,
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
    /// Nominal configuration (nq): the root at the origin, turned so that the soles are flat
    /// and point along x (the walking frame); the joints at the posture.
    pub posture: Vec<f64>,
    /// Where the posture's joint values came from.
    pub posture_source: PostureSource,
    /// The locked joints and the values they are held at.
    pub locked: Vec<(String, f64)>,
    /// COM height above the soles for walking [m].
    pub com_height: f64,
    /// COM height above the soles at the nominal posture [m].
    pub nominal_com_height: f64,
    /// COM height above the soles with straight legs (every joint at 0, clamped) [m].
    pub straight_com_height: f64,
    /// Lateral distance between the sole centres at the nominal posture [m].
    pub step_width: f64,
    /// Length of the shorter leg: the height of its hip joint above its sole at the zero
    /// configuration (straight legs) [m].
    pub leg_length: f64,
    /// The legs (left, right), hip first, with their joints' roles.
    pub legs: [Leg; 2],
    /// What was derived or tolerated (a clamped reference value, the crouch), for warnings.
    pub notes: Vec<String>,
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

/// The mean of two frames' orientations (x and z axes averaged, re-orthonormalized).
fn mean_rotation(a: &M3, b: &M3) -> M3 {
    let z = (a.column(2) + b.column(2)).normalize();
    let x = a.column(0) + b.column(0);
    let x = (x - z * z.dot(&x)).normalize();
    let y = z.cross(&x);
    M3::from_columns(&[x, y, z])
}

/// The angle between two unit vectors [rad].
fn angle(a: &V3, b: &V3) -> f64 {
    a.dot(b).clamp(-1.0, 1.0).acos()
}

/// The heading (rotation about z) of a frame's x axis [rad].
fn heading(rot: &M3) -> f64 {
    rot[(1, 0)].atan2(rot[(0, 0)])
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
        for (i, s) in d.sole_size.iter().flatten().enumerate() {
            if !(s.is_finite() && *s > 0.0) {
                return Err(bad(
                    "sole_size",
                    format!("[{i}] must be a positive length [m], got {s}"),
                ));
            }
        }
        if d.sole_offset
            .iter()
            .flatten()
            .flatten()
            .any(|x| !x.is_finite())
        {
            return Err(bad("sole_offset", "must be finite".into()));
        }
        if !d.sole_forward.is_finite() {
            return Err(bad(
                "sole_forward",
                format!("must be a finite angle [rad], got {}", d.sole_forward),
            ));
        }
        if let Some(h) = d.com_height {
            if !(h.is_finite() && h > 0.0) {
                return Err(bad("com_height", format!("must be positive [m], got {h}")));
            }
        }
        let mut notes = Vec::new();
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
        if let Some(reference) = &d.reference {
            if reference.len() != model.nq {
                return Err(bad(
                    "reference",
                    format!(
                        "must be a configuration of the model (nq = {}), got {} values",
                        model.nq,
                        reference.len()
                    ),
                ));
            }
            let mut clamped = Vec::new();
            for b in model
                .bodies
                .iter()
                .filter(|b| b.kind != JointKind::FreeFlyer)
            {
                let value = joint_value(reference, b.kind, b.idx_q);
                if !value.is_finite() {
                    return Err(bad(
                        "reference",
                        format!("joint {:?} = {value} is not finite", b.joint_name),
                    ));
                }
                let inside = value.clamp(b.lower, b.upper);
                if inside != value {
                    clamped.push(format!("{} = {value} → {inside}", b.joint_name));
                }
                set_joint(&mut q, b.kind, b.idx_q, inside);
                seen.insert(b.joint_name.as_str());
            }
            if !clamped.is_empty() {
                notes.push(format!(
                    "posture: reference values outside their joint limits, clamped: {}",
                    clamped.join(", ")
                ));
            }
        }
        let mut named = std::collections::HashSet::new();
        for (name, value) in &d.posture {
            let b = &model.bodies[joint(name, "posture")?];
            if !named.insert(name.as_str()) {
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
            let name = b.joint_name.as_str();
            if b.kind.nq() == 1 && !seen.contains(name) && !named.contains(name) {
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
        let (mut model, mut posture) = if locked.is_empty() {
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

        // Soles: the named frames, or new frames at their centres (turned to x forward); their
        // size (and then their centre) from the feet's collision geometry when not given.
        let names = [&d.left_foot, &d.right_foot];
        let roles = ["left_foot", "right_foot"];
        let turn = crate::dynamics::kinematics::yaw_rotation(d.sole_forward);
        let mut soles = Vec::with_capacity(2);
        let mut derived = Vec::new();
        for side in 0..2 {
            let f = frame_of(&model, names[side], roles[side])?;
            let body = model.frames[f].body.ok_or_else(|| RobotError::WorldFrame {
                key: roles[side],
                name: names[side].clone(),
            })?;
            let turned = model.frames[f].placement.compose(&Se3 {
                rot: turn,
                trans: V3::zeros(),
            });
            let (size, offset) = match (d.sole_size, d.sole_offset) {
                (Some(size), offset) => (size, offset.map_or(V3::zeros(), |o| o[side])),
                (None, offset) => {
                    let (size, centre) =
                        sole::from_collisions(&model, body, &turned).ok_or_else(|| {
                            bad(
                                "sole_size",
                                format!(
                                    "is not given and the body of {:?} has no collision \
                                     geometry with a flat bottom to derive it from; give \
                                     sole_size = [length, width] [m]",
                                    names[side]
                                ),
                            )
                        })?;
                    // The centre in the turned frame, back in the named frame's axes (a
                    // round-off centre is the frame itself).
                    let centre = if centre.norm() < 1e-9 {
                        V3::zeros()
                    } else {
                        centre
                    };
                    let centre = offset.map_or(turn * centre, |o| o[side]);
                    derived.push((size, centre));
                    (size, centre)
                }
            };
            let frame = if offset == V3::zeros() && d.sole_forward == 0.0 {
                f
            } else {
                let placement = model.frames[f].placement.compose(&Se3 {
                    rot: turn,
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
                size,
            });
        }
        if let [(l, lc), (r, rc)] = derived.as_slice() {
            // One size for both (the simulator's and the planner's boxes): the mean.
            let size = [0.5 * (l[0] + r[0]), 0.5 * (l[1] + r[1])];
            for s in &mut soles {
                s.size = size;
            }
            notes.push(format!(
                "sole_size {:.3} × {:.3} m and sole_offset ({:.3}, {:.3}, {:.3}) / ({:.3}, {:.3}, \
                 {:.3}) m derived from the feet's collision geometry",
                size[0], size[1], lc.x, lc.y, lc.z, rc.x, rc.y, rc.z
            ));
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

        // Each sole's z must run up its leg at the posture (the right frame was named).
        let mut data = Data::new(&model);
        placements(&model, &mut data, &posture);
        for (side, s) in soles.iter().enumerate() {
            let x = frame_placement(&model, &data, s.frame);
            let hip = *legs::chain(&model, s.body, base_body)
                .last()
                .unwrap_or(&s.body);
            let up = data.o_m_i[hip].trans - x.trans;
            if up.norm() > 1e-6 {
                let tilt = angle(&x.rot.column(2).into(), &up.normalize());
                if tilt > MAX_LEG_TILT {
                    return Err(RobotError::TiltedSole {
                        key: roles[side],
                        frame: s.link.clone(),
                        degrees: tilt.to_degrees(),
                        against: "its leg's direction (sole to hip) at the posture",
                    });
                }
            }
        }
        // Straight legs (every joint at 0, clamped): the leg length and the COM height.
        let zero = {
            let mut z = neutral(&model);
            for b in &model.bodies {
                if b.kind.nq() == 1 {
                    z[b.idx_q] = 0.0_f64.clamp(b.lower, b.upper);
                }
            }
            z
        };

        // The walking frame: turn the root so that the soles' mean frame is the world's.
        let align = |model: &Model,
                     data: &mut Data,
                     q: &mut [f64]|
         -> std::result::Result<(), RobotError> {
            q[3..7].copy_from_slice(&[0.0, 0.0, 0.0, 1.0]);
            placements(model, data, q);
            let [l, r] = [0, 1].map(|i| frame_placement(model, data, soles[i].frame).rot);
            let tilt = angle(&l.column(2).into(), &r.column(2).into());
            if tilt > MAX_SOLE_TILT {
                return Err(RobotError::TiltedSole {
                    key: "right_foot",
                    frame: soles[1].link.clone(),
                    degrees: tilt.to_degrees(),
                    against: "the left sole's z axis at the nominal posture",
                });
            }
            let turn = (heading(&l) - heading(&r) + std::f64::consts::PI)
                .rem_euclid(2.0 * std::f64::consts::PI)
                - std::f64::consts::PI;
            if turn.abs() > MAX_SOLE_HEADING {
                return Err(RobotError::SoleHeadings {
                    left: soles[0].link.clone(),
                    right: soles[1].link.clone(),
                    degrees: turn.abs().to_degrees(),
                });
            }
            let root = mean_rotation(&l, &r).transpose();
            let quat = UnitQuaternion::from_matrix(&root);
            q[3..7].copy_from_slice(&[quat.i, quat.j, quat.k, quat.w]);
            Ok(())
        };
        // The posture decides the walking frame (checked); straight legs share its root.
        align(&model, &mut data, &mut posture)?;
        let mut zero = zero;
        zero[3..7].copy_from_slice(&posture[3..7]);
        placements(&model, &mut data, &zero);
        let leg_length = soles
            .iter()
            .map(|s| leg_height(&model, &data, base_body, s))
            .fold(f64::INFINITY, f64::min);
        let straight_com_height = {
            let com = center_of_mass(&model, &data);
            let ground = soles
                .iter()
                .map(|s| frame_placement(&model, &data, s.frame).trans.z)
                .sum::<f64>()
                / 2.0;
            com.z - ground
        };
        let legs =
            [0, 1].map(|i| legs::leg(&model, &posture, soles[i].body, base_body, &M3::identity()));

        // No posture of the legs anywhere: crouch them (straight knees are singular).
        let leg_named = legs
            .iter()
            .flat_map(|l| &l.joints)
            .any(|j| named.contains(j.name.as_str()));
        let posture_source = if d.reference.is_none() && !leg_named {
            let height = d
                .com_height
                .unwrap_or(straight_com_height - CROUCH_PER_LEG * leg_length);
            posture = crouch::crouch(&model, &soles, base, &legs, &posture, height).map_err(
                |failure| RobotError::Crouch {
                    com_height: height,
                    failure,
                },
            )?;
            notes.push(format!(
                "posture: none given (no SRDF reference configuration either): the legs are \
                 crouched to a COM height of {height:.3} m"
            ));
            PostureSource::Crouch
        } else if d.posture.is_empty() {
            PostureSource::Reference
        } else {
            PostureSource::Given
        };

        // Geometry of the nominal stance (root at the origin, in the walking frame).
        placements(&model, &mut data, &posture);
        let x = [
            frame_placement(&model, &data, soles[0].frame),
            frame_placement(&model, &data, soles[1].frame),
        ];
        let com = center_of_mass(&model, &data);
        let ground = 0.5 * (x[0].trans.z + x[1].trans.z);
        let nominal_com_height = com.z - ground;
        if nominal_com_height <= 0.0 {
            return Err(RobotError::ComBelowSoles(nominal_com_height));
        }
        let step_width = (x[0].trans - x[1].trans).y;
        if step_width <= 0.0 {
            return Err(RobotError::FeetCrossed {
                left: d.left_foot.clone(),
                right: d.right_foot.clone(),
                lateral: step_width,
            });
        }
        let com_height = d.com_height.unwrap_or_else(|| {
            nominal_com_height.min(straight_com_height - CROUCH_PER_LEG * leg_length)
        });
        Ok(Self {
            name: d.name.clone().unwrap_or_else(|| model.name.clone()),
            com_height,
            model,
            soles,
            base,
            base_body,
            posture,
            posture_source,
            locked,
            nominal_com_height,
            straight_com_height,
            step_width,
            leg_length,
            legs,
            notes,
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

    /// The root's orientation at the nominal posture (the walking frame's turn of the root).
    pub fn root_rotation(&self) -> M3 {
        let q = &self.posture;
        quaternion_rotation(q[3], q[4], q[5], q[6])
    }

    /// The leg (0 left, 1 right) and joint of `body`, if it is a leg joint.
    pub fn leg_joint(&self, body: usize) -> Option<(usize, &LegJoint)> {
        (0..2).find_map(|i| self.legs[i].joint(body).map(|j| (i, j)))
    }
}

/// The height of the leg's first joint (the hip) above the sole at the zero configuration
/// (straight legs) [m]; `placed` holds that configuration's placements.
fn leg_height(model: &Model, placed: &Data, base: usize, sole: &Sole) -> f64 {
    let hip = *legs::chain(model, sole.body, base)
        .last()
        .unwrap_or(&sole.body);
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
mod tests;
