//! The kinematic tree: bodies connected by joints, in depth-first order (parents first).
//!
//! Configuration convention (Pinocchio's): a free-flyer root has q = [x, y, z, qx, qy, qz, qw]
//! (position in the world, orientation quaternion) and v = [linear, angular] velocity of the
//! base expressed in the base frame; a revolute or prismatic joint has one q and one v; a
//! continuous (unbounded revolute) joint has q = [cos θ, sin θ] and one v. Body i's frame is its
//! joint frame (the URDF child link frame); fixed joints are merged into their parent body.

use super::geometry::Collision;
use super::spatial::{ArticulatedInertia, Inertia, Motion, OriginInertia, Se3, V3};

/// How a body moves relative to its parent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointKind {
    /// Rotation about a unit axis of the joint frame; q = θ.
    Revolute { axis: V3 },
    /// Rotation about a unit axis without limits; q = [cos θ, sin θ].
    RevoluteUnbounded { axis: V3 },
    /// Translation along a unit axis of the joint frame; q = d.
    Prismatic { axis: V3 },
    /// Free motion of the root body (6 DoF); q = [position, quaternion xyzw].
    FreeFlyer,
}

/// A coordinate axis ±e_k, recognized so that joint transforms skip the general rotation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CanonicalAxis {
    /// Which coordinate axis (0 = x, 1 = y, 2 = z).
    pub index: usize,
    /// +1 or −1.
    pub sign: f64,
}

impl CanonicalAxis {
    /// `Some` when `axis` is exactly ±e_k.
    pub fn detect(axis: &V3) -> Option<Self> {
        (0..3).find_map(|k| {
            let others_zero = (0..3).all(|j| j == k || axis[j] == 0.0);
            (others_zero && axis[k].abs() == 1.0).then_some(Self {
                index: k,
                sign: axis[k],
            })
        })
    }
}

impl JointKind {
    /// Configuration size.
    pub fn nq(&self) -> usize {
        match self {
            Self::Revolute { .. } | Self::Prismatic { .. } => 1,
            Self::RevoluteUnbounded { .. } => 2,
            Self::FreeFlyer => 7,
        }
    }

    /// Velocity size.
    pub fn nv(&self) -> usize {
        match self {
            Self::FreeFlyer => 6,
            _ => 1,
        }
    }

    /// Column `k` of the motion subspace S (k < nv): the joint axis of a one-DoF joint, the
    /// k-th unit motion of the free flyer (S = I₆).
    #[inline]
    pub fn subspace_column(&self, k: usize) -> Motion {
        match self.subspace() {
            Some(s) => s,
            None => {
                let mut e = [0.0; 6];
                e[k] = 1.0;
                Motion::from_slice(&e)
            }
        }
    }

    /// The motion subspace of a one-DoF joint (None for the free flyer, whose S = I₆).
    #[inline]
    pub fn subspace(&self) -> Option<Motion> {
        match self {
            Self::Revolute { axis } | Self::RevoluteUnbounded { axis } => {
                Some(Motion::new(V3::zeros(), *axis))
            }
            Self::Prismatic { axis } => Some(Motion::new(*axis, V3::zeros())),
            Self::FreeFlyer => None,
        }
    }
}

/// One moving body and the joint that carries it.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Name of the joint ("root_joint" for the free flyer).
    pub joint_name: String,
    /// Name of the URDF link this body starts at.
    pub link_name: String,
    /// Parent body, `None` for the world.
    pub parent: Option<usize>,
    /// Joint frame in the parent body frame at q = neutral.
    pub placement: Se3,
    /// Joint type.
    pub kind: JointKind,
    /// Spatial inertia in the body frame (fixed children merged in).
    pub inertia: Inertia,
    /// Offset of this joint in q.
    pub idx_q: usize,
    /// Offset of this joint in v.
    pub idx_v: usize,
    /// Position limits (revolute, prismatic), ±∞ when absent.
    pub lower: f64,
    /// Upper position limit.
    pub upper: f64,
    /// Effort limit [N·m or N], ∞ when absent.
    pub effort: f64,
    /// Velocity limit, ∞ when absent.
    pub velocity: f64,
    /// Reflected rotor inertia of a one-DoF joint [kg·m² or kg] (Pinocchio's `armature`): it
    /// adds to M's diagonal (CRBA, RNEA, ABA), not to the centroidal momentum.
    pub armature: f64,
    /// The joint axis when it is a coordinate axis (fast joint transforms).
    pub canonical: Option<CanonicalAxis>,
    /// `inertia` about the body origin (derived, for CRBA).
    pub inertia_origin: OriginInertia,
    /// `inertia` as 6×6 blocks (derived, for ABA).
    pub inertia_blocks: ArticulatedInertia,
}

/// A named frame rigidly attached to a body (or to the world).
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Name (the URDF link name).
    pub name: String,
    /// Body it moves with, `None` for the world.
    pub body: Option<usize>,
    /// Placement in that body's frame.
    pub placement: Se3,
}

/// A kinematic tree with its inertias.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// Robot name.
    pub name: String,
    /// Bodies in depth-first order (parents before children).
    pub bodies: Vec<Body>,
    /// Named frames: every URDF link.
    pub frames: Vec<Frame>,
    /// Configuration size.
    pub nq: usize,
    /// Velocity size.
    pub nv: usize,
    /// Gravity in the world frame [m/s²].
    pub gravity: V3,
    /// Body children lists.
    pub children: Vec<Vec<usize>>,
    /// For each v index, the body whose joint owns it.
    pub body_of_v: Vec<usize>,
    /// Collision shapes from the URDF.
    pub collisions: Vec<Collision>,
    /// What the loader tolerated (questionable inertias, meshes not loaded, repeated
    /// elements), one message each naming the link or joint.
    pub warnings: Vec<String>,
}

impl Model {
    /// Builds the derived fields (sizes, offsets, children) from bodies and frames.
    pub fn new(name: String, mut bodies: Vec<Body>, frames: Vec<Frame>, gravity: V3) -> Self {
        let (mut nq, mut nv) = (0, 0);
        let mut body_of_v = Vec::new();
        for (i, b) in bodies.iter_mut().enumerate() {
            b.canonical = match b.kind {
                JointKind::Revolute { axis }
                | JointKind::RevoluteUnbounded { axis }
                | JointKind::Prismatic { axis } => CanonicalAxis::detect(&axis),
                JointKind::FreeFlyer => None,
            };
            b.inertia_origin = OriginInertia::from(&b.inertia);
            b.inertia_blocks = b.inertia.to_articulated();
            b.idx_q = nq;
            b.idx_v = nv;
            nq += b.kind.nq();
            nv += b.kind.nv();
            body_of_v.extend(std::iter::repeat_n(i, b.kind.nv()));
        }
        let mut children = vec![Vec::new(); bodies.len()];
        for (i, b) in bodies.iter().enumerate() {
            if let Some(p) = b.parent {
                children[p].push(i);
            }
        }
        Self {
            name,
            bodies,
            frames,
            nq,
            nv,
            gravity,
            children,
            body_of_v,
            collisions: Vec::new(),
            warnings: Vec::new(),
        }
    }

    /// Total mass [kg].
    pub fn mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.inertia.mass).sum()
    }

    /// True when the root is a free flyer.
    pub fn floating_base(&self) -> bool {
        matches!(
            self.bodies.first().map(|b| b.kind),
            Some(JointKind::FreeFlyer)
        )
    }

    /// Index of a frame by name.
    pub fn frame_index(&self, name: &str) -> Option<usize> {
        self.frames.iter().position(|f| f.name == name)
    }

    /// Names of the moving joints, in order, without the free-flyer root.
    pub fn joint_names(&self) -> Vec<String> {
        self.bodies
            .iter()
            .filter(|b| b.kind != JointKind::FreeFlyer)
            .map(|b| b.joint_name.clone())
            .collect()
    }

    /// Sets the armature of the one-DoF joints named in `values` [kg·m² or kg]; unknown
    /// names, the free flyer, negative or non-finite values are refused.
    pub fn set_armature(&mut self, values: &[(String, f64)]) -> crate::error::Result<()> {
        for (name, a) in values {
            if !(a.is_finite() && *a >= 0.0) {
                return Err(crate::invalid!(
                    "armature of {name:?} must be finite and ≥ 0, got {a}"
                ));
            }
            let body = self
                .bodies
                .iter_mut()
                .find(|b| &b.joint_name == name && b.kind != JointKind::FreeFlyer)
                .ok_or_else(|| crate::invalid!("armature: no joint {name:?}"))?;
            body.armature = *a;
        }
        Ok(())
    }

    /// True when body `ancestor` is `body` or one of its ancestors.
    pub fn supports(&self, ancestor: usize, body: usize) -> bool {
        let mut b = Some(body);
        while let Some(i) = b {
            if i == ancestor {
                return true;
            }
            b = self.bodies[i].parent;
        }
        false
    }
}
