//! Builds a rapier world from a gzmp [`Model`]: one reduced-coordinate multibody with a free
//! root, the feet's colliders (sole boxes or URDF collision shapes, see [`Foot`]), the rest of
//! the URDF collision shapes when [`Collisions::All`] asks for them, and a flat ground.
//!
//! Conventions (checked against rapier 0.36.1; see `shared/notes/rapier.md`):
//! * rapier integrates a free root's linear velocity as that of the root body's *origin* while
//!   its mass matrix treats it as the COM's, so the root's rapier frame is put at the root
//!   link's COM (same axes) and everything attached to the root is offset accordingly.
//! * A revolute joint is `child = parent · frame1 · Rx(θ) · frame2⁻¹`; with frame1 = placement ·
//!   A and frame2 = A, where A rotates x onto the joint axis, this is our
//!   `child = parent · placement · Rot(axis, θ)`.
//! * Colliders have zero density: masses and inertias come from the model only.
//! * The default joint damping (0.1 on every angular DoF, the root's included) is cleared and
//!   self-contacts are disabled. A collider's `user_data` is its foot index + 1 (0: not a
//!   foot), so that the contact measurement needs no lookup table.

use rapier3d_f64::math::{Pose, Rotation, Vector};
use rapier3d_f64::prelude::*;

use super::convert::{pose, rotation, to_glam};
use crate::dynamics::geometry::{Collision, Shape};
use crate::dynamics::spatial::{Se3, V3};
use crate::dynamics::{JointKind, Model};
use crate::error::{Error, Result};

/// A box sole: the contact geometry of one foot given as data (no URDF shape needed).
///
/// The box's axes are those of `frame`; its *bottom face centre* sits at `offset` in `frame`
/// and it extends `size[2]` upwards (+z of the frame) from there: with the usual sole frame
/// (origin at the centre of the sole's bottom face, z up) and `offset` = 0, the box's bottom
/// face is the sole.
#[derive(Debug, Clone, PartialEq)]
pub struct Sole {
    /// The link or frame (`Model::frames`) the sole is attached to; it names the foot.
    pub frame: String,
    /// Bottom-face centre of the box in `frame` [m].
    pub offset: [f64; 3],
    /// [length along x, width along y, height along z] of the box [m].
    pub size: [f64; 3],
}

/// One foot: the colliders whose ground contacts are reported as that foot's.
#[derive(Debug, Clone, PartialEq)]
pub enum Foot {
    /// The URDF collision shapes of a link (the foot is named after the link).
    Link(String),
    /// A box sole under a frame (the foot is named after the frame). It replaces every URDF
    /// collision shape of the rigid body the frame is on.
    Sole(Sole),
}

impl Foot {
    /// The name the contact report uses: the link's or the sole frame's.
    pub fn name(&self) -> &str {
        match self {
            Foot::Link(link) => link,
            Foot::Sole(sole) => &sole.frame,
        }
    }
}

impl From<&str> for Foot {
    /// The URDF collision shapes of link `link`.
    fn from(link: &str) -> Self {
        Foot::Link(link.to_string())
    }
}

/// Which URDF collision shapes other than the feet's take part.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Collisions {
    /// Every URDF collision shape collides with the ground (self-contacts stay off).
    #[default]
    All,
    /// Only the feet collide: the fast choice for a walk, whose other links cannot reach the
    /// ground before it counts as a fall.
    None,
}

/// What a step does with a joint torque beyond the joint's URDF effort limit
/// (`Body::effort`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EffortLimit {
    /// Clamp it to ± the limit (and count the clamp, per joint).
    #[default]
    Clamp,
    /// Refuse the step with an error naming the joint.
    Error,
    /// Apply it as given.
    Ignore,
}

/// A per-joint value: one for every joint, or one per joint (`Model::joint_names` order).
#[derive(Debug, Clone, PartialEq)]
pub enum JointValues {
    /// The same value for every joint.
    Uniform(f64),
    /// One value per joint.
    PerJoint(Vec<f64>),
}

impl Default for JointValues {
    fn default() -> Self {
        JointValues::Uniform(0.0)
    }
}

impl From<f64> for JointValues {
    fn from(value: f64) -> Self {
        JointValues::Uniform(value)
    }
}

impl JointValues {
    /// The value of joint `j`.
    pub fn get(&self, j: usize) -> f64 {
        match self {
            JointValues::Uniform(v) => *v,
            JointValues::PerJoint(v) => v[j],
        }
    }

    /// Checks the length (`n_joints`) and that every value is finite and ≥ 0.
    pub fn validate(&self, name: &str, n_joints: usize) -> Result<()> {
        let values: &[f64] = match self {
            JointValues::Uniform(v) => std::slice::from_ref(v),
            JointValues::PerJoint(v) => {
                if v.len() != n_joints {
                    return Err(crate::invalid!(
                        "{name} must have one value per joint ({n_joints}), got {}",
                        v.len()
                    ));
                }
                v
            }
        };
        if let Some(i) = values.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(crate::invalid!(
                "{name} must be finite and ≥ 0, got {} (entry {i})",
                values[i]
            ));
        }
        Ok(())
    }
}

/// Settings of the simulated world.
#[derive(Debug, Clone, PartialEq)]
pub struct SimSettings {
    /// Time step [s].
    pub dt: f64,
    /// Solver iterations (substeps) per step.
    pub iterations: usize,
    /// Coulomb friction coefficient of the ground and the robot's colliders.
    pub friction: f64,
    /// Restitution of the contacts.
    pub restitution: f64,
    /// Contact softness: natural frequency [Hz] of the contact constraint.
    pub contact_frequency: f64,
    /// Contact softness: damping ratio.
    pub contact_damping_ratio: f64,
    /// Gravity [m/s²], world frame.
    pub gravity: V3,
    /// The feet, in the order of the per-foot contact report. None: only the total contact
    /// (and the measured ZMP) is reported.
    pub feet: Vec<Foot>,
    /// The URDF collision shapes other than the feet's.
    pub collisions: Collisions,
    /// Rotor inertia reflected on each joint [kg·m² or kg] (the controller's model should
    /// carry the same).
    pub armature: JointValues,
    /// What a step does with a torque beyond a joint's URDF effort limit.
    pub effort_limit: EffortLimit,
    /// Whether the ground exists.
    pub ground: bool,
}

impl Default for SimSettings {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            iterations: 4,
            friction: 1.0,
            restitution: 0.0,
            contact_frequency: 30.0,
            contact_damping_ratio: 10.0,
            gravity: V3::new(0.0, 0.0, -crate::dynamics::STANDARD_GRAVITY),
            feet: Vec::new(),
            collisions: Collisions::All,
            armature: JointValues::Uniform(0.0),
            effort_limit: EffortLimit::Clamp,
            ground: true,
        }
    }
}

impl SimSettings {
    /// Checks the numbers; the message names the setting.
    pub fn validate(&self) -> Result<()> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(crate::invalid!(
                    "{name} must be positive and finite, got {v}"
                ))
            }
        };
        positive("dt", self.dt)?;
        if self.dt > 0.05 {
            return Err(crate::invalid!(
                "dt = {} s is far too coarse for contact; use ≤ 0.05 s",
                self.dt
            ));
        }
        if self.iterations == 0 || self.iterations > 1000 {
            return Err(crate::invalid!(
                "iterations must be in 1..=1000, got {}",
                self.iterations
            ));
        }
        positive("contact_frequency", self.contact_frequency)?;
        positive("contact_damping_ratio", self.contact_damping_ratio)?;
        for (name, v) in [
            ("friction", self.friction),
            ("restitution", self.restitution),
        ] {
            if !v.is_finite() || v < 0.0 {
                return Err(crate::invalid!("{name} must be finite and ≥ 0, got {v}"));
            }
        }
        if !self.gravity.iter().all(|g| g.is_finite()) {
            return Err(crate::invalid!("gravity must be finite"));
        }
        let mut names = std::collections::HashSet::new();
        for foot in &self.feet {
            if !names.insert(foot.name()) {
                return Err(crate::invalid!("feet lists {:?} twice", foot.name()));
            }
            if let Foot::Sole(sole) = foot {
                if !sole.offset.iter().all(|x| x.is_finite()) {
                    return Err(crate::invalid!(
                        "sole {:?}: offset must be finite, got {:?}",
                        sole.frame,
                        sole.offset
                    ));
                }
                if !sole.size.iter().all(|x| x.is_finite() && *x > 0.0) {
                    return Err(crate::invalid!(
                        "sole {:?}: size [length, width, height] must be positive and \
                         finite, got {:?}",
                        sole.frame,
                        sole.size
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The rapier side of one robot.
pub struct RobotWorld {
    /// The rapier world.
    pub world: PhysicsWorld,
    /// Rigid body of each model body.
    pub bodies: Vec<RigidBodyHandle>,
    /// Multibody link id of each model body.
    pub links: Vec<usize>,
    /// The multibody.
    pub multibody: MultibodyIndex,
    /// Colliders of each foot (index into `settings.feet`).
    pub feet: Vec<Vec<ColliderHandle>>,
    /// Colliders that belong to no foot.
    pub others: Vec<ColliderHandle>,
    /// The ground collider, if any.
    pub ground: Option<ColliderHandle>,
    /// The root link's COM in the root body frame (the rapier root frame sits there).
    pub root_com: V3,
}

/// Rotation taking the x axis onto `axis` (unit).
fn align_x(axis: &V3) -> Rotation {
    Rotation::from_rotation_arc(Vector::X, to_glam(axis))
}

/// The shape of a collision primitive.
fn shared_shape(shape: &Shape) -> Option<SharedShape> {
    match *shape {
        Shape::Box { size } => Some(SharedShape::cuboid(
            size[0] / 2.0,
            size[1] / 2.0,
            size[2] / 2.0,
        )),
        Shape::Sphere { radius } => Some(SharedShape::ball(radius)),
        Shape::Cylinder { radius, length } => {
            // rapier cylinders are along y; URDF's along z.
            Some(SharedShape::cylinder(length / 2.0, radius))
        }
        Shape::Capsule { radius, length } => Some(SharedShape::capsule_z(length / 2.0, radius)),
        Shape::ConvexHull { ref vertices } => SharedShape::convex_hull(
            &vertices
                .iter()
                .map(|v| Vector::new(v[0], v[1], v[2]))
                .collect::<Vec<_>>(),
        ),
    }
}

/// Builds the world. The robot starts at the model's neutral configuration.
pub fn build(model: &Model, settings: &SimSettings) -> Result<RobotWorld> {
    settings.validate()?;
    if !model.floating_base() {
        return Err(crate::invalid!(
            "the simulator needs a floating-base model (load it with floating_base=True)"
        ));
    }
    if model.bodies.len() < 2 {
        return Err(crate::invalid!(
            "the simulator needs a model with at least one joint (rapier's multibody): {:?} is \
             a single rigid body (every joint locked?)",
            model.name
        ));
    }
    let mut world = PhysicsWorld::new();
    // The ground–foot manifolds without parry's per-step reallocation (see `ground`).
    {
        use rapier3d_f64::parry::query::{DefaultQueryDispatcher, QueryDispatcher};
        world.narrow_phase = NarrowPhase::with_query_dispatcher(
            super::ground::GroundDispatcher.chain(DefaultQueryDispatcher),
        );
    }
    world.gravity = to_glam(&settings.gravity);
    let params = &mut world.integration_parameters;
    params.dt = settings.dt;
    params.num_solver_iterations = settings.iterations;
    params.contact_recycling = false;
    params.contact_softness.natural_frequency = settings.contact_frequency;
    params.contact_softness.damping_ratio = settings.contact_damping_ratio;

    let root_com = model.bodies[0].inertia.com;
    let mut handles = Vec::with_capacity(model.bodies.len());
    for (i, b) in model.bodies.iter().enumerate() {
        let y = &b.inertia;
        // Massless bodies would make the multibody's mass matrix singular: give them a trace.
        let (mass, inertia) = if y.mass > 0.0 {
            (y.mass, y.inertia_com)
        } else {
            (1e-6, nalgebra::Matrix3::identity() * 1e-9)
        };
        let com = if i == 0 { V3::zeros() } else { y.com };
        let cols = [inertia.column(0), inertia.column(1), inertia.column(2)];
        let tensor = rapier3d_f64::math::Matrix::from_cols(
            Vector::new(cols[0][0], cols[0][1], cols[0][2]),
            Vector::new(cols[1][0], cols[1][1], cols[1][2]),
            Vector::new(cols[2][0], cols[2][1], cols[2][2]),
        );
        let props = MassProperties::with_inertia_matrix(to_glam(&com), mass, tensor);
        let body = RigidBodyBuilder::dynamic()
            .additional_mass_properties(props)
            .can_sleep(false)
            .build();
        handles.push(world.bodies.insert(body));
    }
    // Joints: parents come first in the model, so every parent handle exists.
    for (i, b) in model.bodies.iter().enumerate().skip(1) {
        let parent = b
            .parent
            .ok_or_else(|| crate::invalid!("body {:?} has no parent", b.link_name))?;
        let mut placement = b.placement;
        if parent == 0 {
            placement.trans -= root_com;
        }
        let (mask, axis) = match b.kind {
            JointKind::Revolute { axis } | JointKind::RevoluteUnbounded { axis } => {
                (JointAxesMask::LOCKED_REVOLUTE_AXES, axis)
            }
            JointKind::Prismatic { axis } => (JointAxesMask::LOCKED_PRISMATIC_AXES, axis),
            JointKind::FreeFlyer => {
                return Err(crate::invalid!(
                    "a free flyer below the root is not supported"
                ))
            }
        };
        let a = align_x(&axis);
        let frame1 = Pose::from_parts(to_glam(&placement.trans), rotation(&placement.rot) * a);
        let frame2 = Pose::from_parts(Vector::ZERO, a);
        let joint = GenericJointBuilder::new(mask)
            .local_frame1(frame1)
            .local_frame2(frame2)
            .build();
        world
            .multibody_joints
            .insert(handles[parent], handles[i], joint, true)
            .ok_or_else(|| {
                Error::InvalidModel(format!(
                    "rapier refused the joint {:?} (a loop?)",
                    b.joint_name
                ))
            })?;
    }
    let link_of = |w: &PhysicsWorld, h: RigidBodyHandle| {
        w.multibody_joints
            .rigid_body_link(h)
            .map(|l| (l.multibody, l.id))
    };
    let (multibody, _) = link_of(&world, handles[0])
        .ok_or_else(|| Error::Internal("root not in a multibody".into()))?;
    let links = handles
        .iter()
        .map(|h| {
            link_of(&world, *h)
                .map(|l| l.1)
                .ok_or_else(|| Error::Internal("body not in the multibody".into()))
        })
        .collect::<Result<Vec<_>>>()?;

    // Colliders.
    settings
        .armature
        .validate("armature", model.bodies.len() - 1)?;
    let mut feet = vec![Vec::new(); settings.feet.len()];
    let mut others = Vec::new();
    for c in colliders(model, settings)? {
        let mut local = c.placement;
        if c.body == 0 {
            local.trans -= root_com;
        }
        let collider = ColliderBuilder::new(c.shape)
            .position(pose(&local))
            .density(0.0)
            .friction(settings.friction)
            .restitution(settings.restitution)
            .user_data(c.foot.map_or(0, |k| k as u128 + 1))
            .build();
        let handle =
            world
                .colliders
                .insert_with_parent(collider, handles[c.body], &mut world.bodies);
        match c.foot {
            Some(k) => feet[k].push(handle),
            None => others.push(handle),
        }
    }
    let ground = settings.ground.then(|| {
        let g = world.bodies.insert(RigidBodyBuilder::fixed());
        let collider = ColliderBuilder::halfspace(nalgebra::Unit::new_unchecked(Vector::Z))
            .friction(settings.friction)
            .restitution(settings.restitution)
            .build();
        world
            .colliders
            .insert_with_parent(collider, g, &mut world.bodies)
    });
    {
        let (bodies, mbs) = (&mut world.bodies, &mut world.multibody_joints);
        let mb = mbs
            .get_multibody_mut(multibody)
            .ok_or_else(|| Error::Internal("multibody vanished".into()))?;
        mb.forward_kinematics(bodies, true);
        mb.set_self_contacts_enabled(false);
        mb.damping_mut().fill(0.0);
        for (i, &link) in links.iter().enumerate().skip(1) {
            let aid = mb
                .link(link)
                .ok_or_else(|| Error::Internal("link vanished".into()))?
                .assembly_id();
            mb.armature_mut()[aid] = settings.armature.get(i - 1);
        }
        mb.update_rigid_bodies(bodies, true);
    }
    Ok(RobotWorld {
        world,
        bodies: handles,
        links,
        multibody,
        feet,
        others,
        ground,
        root_com,
    })
}

/// One collider to build: shape, placement in gzmp's body frame, body, foot index.
struct ColliderSpec {
    shape: SharedShape,
    placement: Se3,
    body: usize,
    foot: Option<usize>,
}

/// A URDF collision shape as a rapier shape and its placement in the body frame.
fn urdf_collider(c: &Collision) -> Option<(SharedShape, Se3)> {
    let shape = shared_shape(&c.shape)?;
    let mut local: Se3 = c.placement;
    if let Shape::Cylinder { .. } = c.shape {
        // rapier's cylinder axis is y: turn it onto z.
        local.rot *= *nalgebra::Rotation3::from_axis_angle(
            &nalgebra::Vector3::x_axis(),
            std::f64::consts::FRAC_PI_2,
        )
        .matrix();
    }
    Some((shape, local))
}

/// The colliders `settings` asks for: each foot's (a sole box, or its link's URDF shapes),
/// then, with [`Collisions::All`], every other URDF shape not on a body that carries a sole.
fn colliders(model: &Model, settings: &SimSettings) -> Result<Vec<ColliderSpec>> {
    let mut out = Vec::new();
    let mut sole_bodies = Vec::new();
    for (k, foot) in settings.feet.iter().enumerate() {
        match foot {
            Foot::Link(link) => {
                let before = out.len();
                for c in model.collisions.iter().filter(|c| c.link == *link) {
                    let (Some(body), Some((shape, placement))) = (c.body, urdf_collider(c)) else {
                        continue;
                    };
                    out.push(ColliderSpec {
                        shape,
                        placement,
                        body,
                        foot: Some(k),
                    });
                }
                if out.len() == before {
                    let mut with_shapes: Vec<&str> =
                        model.collisions.iter().map(|c| c.link.as_str()).collect();
                    with_shapes.dedup();
                    return Err(crate::invalid!(
                        "foot {link:?} has no collision shape the simulator can use (links \
                         with shapes: {with_shapes:?}); give it a sole box instead"
                    ));
                }
            }
            Foot::Sole(sole) => {
                let frame = model
                    .frame_index(&sole.frame)
                    .map(|f| &model.frames[f])
                    .ok_or_else(|| {
                        crate::invalid!(
                            "sole frame {:?} is not a link or frame of the model",
                            sole.frame
                        )
                    })?;
                let body = frame.body.ok_or_else(|| {
                    crate::invalid!("sole frame {:?} is fixed to the world", sole.frame)
                })?;
                let [l, w, h] = sole.size;
                let centre = V3::new(sole.offset[0], sole.offset[1], sole.offset[2] + h / 2.0);
                let placement = frame.placement.compose(&Se3 {
                    rot: nalgebra::Matrix3::identity(),
                    trans: centre,
                });
                out.push(ColliderSpec {
                    shape: SharedShape::cuboid(l / 2.0, w / 2.0, h / 2.0),
                    placement,
                    body,
                    foot: Some(k),
                });
                sole_bodies.push(body);
            }
        }
    }
    if settings.collisions == Collisions::All {
        let is_foot_link = |link: &str| {
            settings
                .feet
                .iter()
                .any(|f| matches!(f, Foot::Link(l) if l == link))
        };
        for c in &model.collisions {
            let Some(body) = c.body else { continue };
            if is_foot_link(&c.link) || sole_bodies.contains(&body) {
                continue;
            }
            if let Some((shape, placement)) = urdf_collider(c) {
                out.push(ColliderSpec {
                    shape,
                    placement,
                    body,
                    foot: None,
                });
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::testing::biped12_model as biped;

    fn sole(frame: &str) -> Foot {
        Foot::Sole(Sole {
            frame: frame.into(),
            offset: [0.0; 3],
            size: [0.14, 0.08, 0.02],
        })
    }

    #[test]
    fn colliders_follow_the_feet_and_the_collision_setting() {
        let model = biped();
        let n_shapes = model.collisions.len();
        let count = |feet: Vec<Foot>, collisions| {
            let settings = SimSettings {
                feet,
                collisions,
                ..Default::default()
            };
            let robot = build(&model, &settings).expect("builds");
            let per_foot: Vec<usize> = robot.feet.iter().map(Vec::len).collect();
            // user_data is the foot index + 1, 0 elsewhere
            for (k, colliders) in robot.feet.iter().enumerate() {
                for c in colliders {
                    assert_eq!(robot.world.colliders[*c].user_data, k as u128 + 1);
                }
            }
            for c in &robot.others {
                assert_eq!(robot.world.colliders[*c].user_data, 0);
            }
            (per_foot, robot.others.len())
        };
        let feet = || vec![Foot::from("l_foot"), Foot::from("r_foot")];
        assert_eq!(count(feet(), Collisions::All), (vec![1, 1], n_shapes - 2));
        assert_eq!(count(feet(), Collisions::None), (vec![1, 1], 0));
        assert_eq!(count(Vec::new(), Collisions::All), (vec![], n_shapes));
        // a sole replaces the URDF shapes of its body (l_sole is on the l_foot body)
        let soles = vec![sole("l_sole"), Foot::from("r_foot")];
        assert_eq!(count(soles, Collisions::All), (vec![1, 1], n_shapes - 2));
    }

    #[test]
    fn bad_feet_are_refused_by_name() {
        let model = biped();
        let refuse = |feet: Vec<Foot>, needle: &str| {
            let settings = SimSettings {
                feet,
                ..Default::default()
            };
            let err = build(&model, &settings).err().expect("refused").to_string();
            assert!(err.contains(needle), "{err:?} should name {needle:?}");
        };
        refuse(vec![Foot::from("l_sole")], "l_sole"); // a frame without shapes
        refuse(vec![sole("nose")], "nose");
        refuse(vec![Foot::from("l_foot"), Foot::from("l_foot")], "twice");
        let mut bad = sole("l_sole");
        if let Foot::Sole(s) = &mut bad {
            s.size[1] = 0.0;
        }
        refuse(vec![bad], "size");
        let settings = SimSettings {
            armature: JointValues::PerJoint(vec![0.1; 3]),
            ..Default::default()
        };
        let err = build(&model, &settings).err().expect("refused").to_string();
        assert!(err.contains("armature"), "{err}");
    }
}
