//! Builds a rapier world from a gzmp [`Model`]: one reduced-coordinate multibody with a free
//! root, colliders from the URDF collision shapes, and a flat ground.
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
//!   self-contacts are disabled.

use rapier3d_f64::math::{Pose, Rotation, Vector};
use rapier3d_f64::prelude::*;

use super::convert::{pose, rotation, to_glam};
use crate::dynamics::geometry::Shape;
use crate::dynamics::spatial::{Se3, V3};
use crate::dynamics::{JointKind, Model};
use crate::error::{Error, Result};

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
    /// Links whose collision shapes are feet (contact reported per foot).
    pub feet: Vec<String>,
    /// Rotor inertia added to every joint (same value the controller's model should carry).
    pub armature: f64,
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
            gravity: V3::new(0.0, 0.0, -9.81),
            feet: Vec::new(),
            armature: 0.0,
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
            ("armature", self.armature),
        ] {
            if !v.is_finite() || v < 0.0 {
                return Err(crate::invalid!("{name} must be finite and ≥ 0, got {v}"));
            }
        }
        if !self.gravity.iter().all(|g| g.is_finite()) {
            return Err(crate::invalid!("gravity must be finite"));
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
    let mut world = PhysicsWorld::new();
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
    let mut feet = vec![Vec::new(); settings.feet.len()];
    for c in &model.collisions {
        let Some(body) = c.body else { continue };
        let Some(shape) = shared_shape(&c.shape) else {
            continue;
        };
        let mut local: Se3 = c.placement;
        if body == 0 {
            local.trans -= root_com;
        }
        if let Shape::Cylinder { .. } = c.shape {
            // rapier's cylinder axis is y: turn it onto z.
            local.rot *= *nalgebra::Rotation3::from_axis_angle(
                &nalgebra::Vector3::x_axis(),
                std::f64::consts::FRAC_PI_2,
            )
            .matrix();
        }
        let collider = ColliderBuilder::new(shape)
            .position(pose(&local))
            .density(0.0)
            .friction(settings.friction)
            .restitution(settings.restitution)
            .build();
        let handle = world
            .colliders
            .insert_with_parent(collider, handles[body], &mut world.bodies);
        if let Some(k) = settings.feet.iter().position(|f| *f == c.link) {
            feet[k].push(handle);
        }
    }
    for (k, name) in settings.feet.iter().enumerate() {
        if feet[k].is_empty() {
            return Err(crate::invalid!(
                "foot {name:?} has no collision shape (links with shapes: {:?})",
                model
                    .collisions
                    .iter()
                    .map(|c| c.link.as_str())
                    .collect::<Vec<_>>()
            ));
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
        if settings.armature > 0.0 {
            let n = mb.ndofs();
            mb.armature_mut().rows_mut(6, n - 6).fill(settings.armature);
        }
        mb.update_rigid_bodies(bodies, true);
    }
    Ok(RobotWorld {
        world,
        bodies: handles,
        links,
        multibody,
        feet,
        ground,
        root_com,
    })
}
