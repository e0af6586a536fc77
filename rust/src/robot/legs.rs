//! The legs of a robot, found from its kinematics, not its names: each leg is the chain of
//! one-DoF joints from where it leaves the base's branch down to its sole, and each joint gets
//! a role from its axis in the walking frame at the nominal posture (yaw ∥ z, roll ∥ x,
//! pitch ∥ y) and its place along the chain (the first pitch joint is the hip's, the last the
//! ankle's, those between are the knee). The roles let a refusal say "ankle pitch" for
//! Talos' `leg_left_5_joint` and pick the plan setting that relieves it.

use crate::dynamics::kinematics::placements;
use crate::dynamics::spatial::{M3, V3};
use crate::dynamics::{Data, JointKind, Model};

/// What a leg joint does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum JointRole {
    /// Hip rotation about the vertical.
    HipYaw,
    /// Hip rotation about the walking direction (abduction).
    HipRoll,
    /// Hip flexion.
    HipPitch,
    /// Knee flexion.
    Knee,
    /// Ankle flexion (dorsi/plantar).
    AnklePitch,
    /// Ankle rotation about the walking direction (inversion).
    AnkleRoll,
    /// A leg joint of none of these kinds (a toe, a yaw below the knee, a prismatic joint).
    Other,
}

impl JointRole {
    /// "ankle pitch", "knee", … for messages.
    pub fn label(self) -> &'static str {
        match self {
            Self::HipYaw => "hip yaw",
            Self::HipRoll => "hip roll",
            Self::HipPitch => "hip pitch",
            Self::Knee => "knee",
            Self::AnklePitch => "ankle pitch",
            Self::AnkleRoll => "ankle roll",
            Self::Other => "leg joint",
        }
    }
}

/// One joint of a leg.
#[derive(Debug, Clone, PartialEq)]
pub struct LegJoint {
    /// Its body (index in the model's bodies).
    pub body: usize,
    /// The joint's name.
    pub name: String,
    /// What it does.
    pub role: JointRole,
}

/// One leg, hip first.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Leg {
    /// Its joints from the hip down.
    pub joints: Vec<LegJoint>,
}

impl Leg {
    /// The joint of `body`, if it is in this leg.
    pub fn joint(&self, body: usize) -> Option<&LegJoint> {
        self.joints.iter().find(|j| j.body == body)
    }

    /// The knee's "straight" limit side: true when the knee straightens towards its upper
    /// limit (its range reaches farther below 0 than above).
    pub fn knee_straightens_up(model: &Model, body: usize) -> bool {
        let b = &model.bodies[body];
        b.upper.abs() < b.lower.abs()
    }
}

/// The bodies from the sole's body up to the first one whose parent supports `base` (the
/// base's branch), sole body first.
pub fn chain(model: &Model, sole_body: usize, base: usize) -> Vec<usize> {
    let mut out = vec![sole_body];
    let mut b = sole_body;
    while let Some(p) = model.bodies[b].parent {
        if model.supports(p, base) {
            break;
        }
        out.push(p);
        b = p;
    }
    out
}

/// The leg from `sole_body` up to the base's branch, with roles from the axes at `q`
/// (`walking`: the walking frame's axes in the world, columns x forward, y left, z up).
pub fn leg(model: &Model, q: &[f64], sole_body: usize, base: usize, walking: &M3) -> Leg {
    let mut data = Data::new(model);
    placements(model, &mut data, q);
    let mut bodies = chain(model, sole_body, base);
    bodies.reverse(); // hip first
    let axes: Vec<Option<usize>> = bodies
        .iter()
        .map(|&b| match model.bodies[b].kind {
            JointKind::Revolute { axis } | JointKind::RevoluteUnbounded { axis } => {
                let a: V3 = walking.transpose() * (data.o_m_i[b].rot * axis);
                let k = (0..3)
                    .max_by(|&i, &j| a[i].abs().total_cmp(&a[j].abs()))
                    .unwrap_or(0);
                Some(k)
            }
            _ => None,
        })
        .collect();
    let of = |axis: usize| -> Vec<usize> {
        (0..bodies.len())
            .filter(|&i| axes[i] == Some(axis))
            .collect()
    };
    let (pitch, roll, yaw) = (of(1), of(0), of(2));
    let mut roles = vec![JointRole::Other; bodies.len()];
    if let (Some(&first), Some(&last)) = (pitch.first(), pitch.last()) {
        roles[first] = JointRole::HipPitch;
        if last != first {
            roles[last] = JointRole::AnklePitch;
        }
        for &i in &pitch[1..pitch.len().saturating_sub(1).max(1)] {
            if i != last {
                roles[i] = JointRole::Knee;
            }
        }
    }
    let knee = roles.iter().position(|r| *r == JointRole::Knee);
    for &i in &roll {
        let above = knee.map_or(i <= bodies.len() / 2, |k| i < k);
        roles[i] = if above {
            JointRole::HipRoll
        } else {
            JointRole::AnkleRoll
        };
    }
    for &i in &yaw {
        if knee.map_or(i <= bodies.len() / 2, |k| i < k) {
            roles[i] = JointRole::HipYaw;
        }
    }
    Leg {
        joints: bodies
            .iter()
            .zip(roles)
            .filter(|(&b, _)| model.bodies[b].kind.nv() == 1)
            .map(|(&b, role)| LegJoint {
                body: b,
                name: model.bodies[b].joint_name.clone(),
                role,
            })
            .collect(),
    }
}
