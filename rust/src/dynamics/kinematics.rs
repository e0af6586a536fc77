//! Forward kinematics: joint transforms, body placements, velocities and accelerations, frame
//! placements, velocities, Jacobians and classical accelerations.
//!
//! Reference frames follow Pinocchio's `ReferenceFrame`: `Local` (the frame's own axes and
//! origin), `LocalWorldAligned` (the frame's origin, world axes) and `World` (the spatial
//! velocity at the world origin, world axes).

use nalgebra::{Quaternion, UnitQuaternion};

use super::data::Data;
use super::model::{Body, JointKind, Model};
use super::spatial::{skew, Force, Motion, Se3, M3, V3};
use crate::error::Result;
use crate::invalid;

/// Where a frame quantity is expressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reference {
    /// Frame origin, frame axes.
    Local,
    /// Frame origin, world axes.
    LocalWorldAligned,
    /// World origin, world axes.
    World,
}

impl Reference {
    /// Parses "local", "local_world_aligned" (or "world_aligned") and "world".
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "local" => Ok(Self::Local),
            "local_world_aligned" | "world_aligned" => Ok(Self::LocalWorldAligned),
            "world" => Ok(Self::World),
            other => Err(invalid!(
                "reference must be \"local\", \"local_world_aligned\" or \"world\", got {other:?}"
            )),
        }
    }
}

/// Rotation about unit `axis` with cos / sin of the angle (Rodrigues).
#[inline]
pub fn axis_rotation(axis: &V3, cos: f64, sin: f64) -> M3 {
    let k = skew(axis);
    M3::identity() + k * sin + k * k * (1.0 - cos)
}

/// Rotation by `yaw` [rad] about the world z axis (a heading on flat ground).
#[inline]
pub fn yaw_rotation(yaw: f64) -> M3 {
    let (s, c) = yaw.sin_cos();
    axis_rotation(&V3::z(), c, s)
}

/// The quaternion (x, y, z, w) of a free-flyer configuration as a rotation matrix.
#[inline]
pub fn quaternion_rotation(x: f64, y: f64, z: f64, w: f64) -> M3 {
    *UnitQuaternion::new_unchecked(Quaternion::new(w, x, y, z))
        .to_rotation_matrix()
        .matrix()
}

/// The joint transform M_J(q) of one joint from its slice of q.
#[inline]
pub fn joint_transform(kind: &JointKind, q: &[f64]) -> Se3 {
    match kind {
        JointKind::Revolute { axis } => {
            let (s, c) = q[0].sin_cos();
            Se3 {
                rot: axis_rotation(axis, c, s),
                trans: V3::zeros(),
            }
        }
        JointKind::RevoluteUnbounded { axis } => Se3 {
            rot: axis_rotation(axis, q[0], q[1]),
            trans: V3::zeros(),
        },
        JointKind::Prismatic { axis } => Se3 {
            rot: M3::identity(),
            trans: axis * q[0],
        },
        JointKind::FreeFlyer => Se3 {
            rot: quaternion_rotation(q[3], q[4], q[5], q[6]),
            trans: V3::new(q[0], q[1], q[2]),
        },
    }
}

/// The parent ← body placement `placement · M_J(q)` of body `b`, with the coordinate-axis
/// revolute joints done by mixing two columns instead of a full rotation product.
#[inline]
pub fn local_placement(b: &Body, q: &[f64]) -> Se3 {
    let qj = &q[b.idx_q..b.idx_q + b.kind.nq()];
    let p = &b.placement;
    let (cos, sin) = match (b.kind, b.canonical) {
        (JointKind::Revolute { .. }, Some(_)) => {
            let (s, c) = qj[0].sin_cos();
            (c, s)
        }
        (JointKind::RevoluteUnbounded { .. }, Some(_)) => (qj[0], qj[1]),
        _ => return p.compose(&joint_transform(&b.kind, qj)),
    };
    let Some(axis) = b.canonical else {
        return p.compose(&joint_transform(&b.kind, qj));
    };
    let s = sin * axis.sign;
    let (i, j) = match axis.index {
        0 => (1, 2),
        1 => (2, 0),
        _ => (0, 1),
    };
    // Rotation about e_k maps e_i → c e_i + s e_j and e_j → −s e_i + c e_j.
    let mut rot = p.rot;
    let (ci, cj) = (p.rot.column(i).into_owned(), p.rot.column(j).into_owned());
    rot.set_column(i, &(ci * cos + cj * s));
    rot.set_column(j, &(cj * cos - ci * s));
    Se3 {
        rot,
        trans: p.trans,
    }
}

/// The joint velocity S q̇ of one joint from its slice of v.
#[inline]
pub fn joint_motion(kind: &JointKind, v: &[f64]) -> Motion {
    match kind.subspace() {
        Some(s) => s.scale(v[0]),
        None => Motion::from_slice(&v[..6]),
    }
}

/// Placements: fills `li_m_i` and `o_m_i`.
pub fn placements(model: &Model, data: &mut Data, q: &[f64]) {
    for (i, b) in model.bodies.iter().enumerate() {
        let li = local_placement(b, q);
        data.li_m_i[i] = li;
        data.o_m_i[i] = match b.parent {
            Some(p) => data.o_m_i[p].compose(&li),
            None => li,
        };
    }
}

/// Placements of body `body` and its ancestors only (enough for that body's frames and
/// Jacobians): fills `li_m_i` and `o_m_i` along the chain.
pub fn chain_placements(model: &Model, data: &mut Data, q: &[f64], body: usize) {
    // Collect the chain leaf → root in a small stack buffer, then walk it root → leaf.
    let mut chain = [0usize; 64];
    let mut len = 0;
    let mut b = Some(body);
    while let Some(i) = b {
        if len == chain.len() {
            // Deeper than the buffer: fall back to all bodies.
            placements(model, data, q);
            return;
        }
        chain[len] = i;
        len += 1;
        b = model.bodies[i].parent;
    }
    for &i in chain[..len].iter().rev() {
        let bi = &model.bodies[i];
        let li = local_placement(bi, q);
        data.li_m_i[i] = li;
        data.o_m_i[i] = match bi.parent {
            Some(p) => data.o_m_i[p].compose(&li),
            None => li,
        };
    }
}

/// Placements and velocities: fills `li_m_i`, `o_m_i`, `v` and `c` (= v ×ₘ v_J).
pub fn velocities(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) {
    placements(model, data, q);
    for (i, b) in model.bodies.iter().enumerate() {
        let vj = joint_motion(&b.kind, &v[b.idx_v..]);
        let vi = match b.parent {
            Some(p) => data.li_m_i[i].inv_act_motion(&data.v[p]) + vj,
            None => vj,
        };
        data.v[i] = vi;
        data.c[i] = vi.cross_motion(&vj);
    }
}

/// Placements, velocities and accelerations (gravity excluded): fills `a` too.
pub fn accelerations(model: &Model, data: &mut Data, q: &[f64], v: &[f64], a: &[f64]) {
    accelerations_with(model, data, q, v, Some(a));
}

/// [`accelerations`] at zero joint acceleration: the velocity-product accelerations (J̇ v
/// terms), without a slice of zeros.
pub fn bias_accelerations(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) {
    accelerations_with(model, data, q, v, None);
}

fn accelerations_with(model: &Model, data: &mut Data, q: &[f64], v: &[f64], a: Option<&[f64]>) {
    velocities(model, data, q, v);
    for (i, b) in model.bodies.iter().enumerate() {
        let aj = match a {
            Some(a) => joint_motion(&b.kind, &a[b.idx_v..]),
            None => Motion::zero(),
        };
        let parent = match b.parent {
            Some(p) => data.li_m_i[i].inv_act_motion(&data.a[p]),
            None => Motion::zero(),
        };
        data.a[i] = parent + aj + data.c[i];
    }
}

/// World placement of frame `f` (after [`placements`]).
pub fn frame_placement(model: &Model, data: &Data, f: usize) -> Se3 {
    let frame = &model.frames[f];
    match frame.body {
        Some(b) => data.o_m_i[b].compose(&frame.placement),
        None => frame.placement,
    }
}

/// Re-expresses a spatial motion `m` given in frame `f`'s local coordinates.
fn express_motion(local: &Motion, o_m_f: &Se3, reference: Reference) -> Motion {
    match reference {
        Reference::Local => *local,
        Reference::LocalWorldAligned => Motion::new(o_m_f.rot * local.lin, o_m_f.rot * local.ang),
        Reference::World => o_m_f.act_motion(local),
    }
}

/// Velocity of frame `f` in `reference` (after [`velocities`]).
pub fn frame_velocity(model: &Model, data: &Data, f: usize, reference: Reference) -> Motion {
    let frame = &model.frames[f];
    let Some(b) = frame.body else {
        return Motion::zero();
    };
    let local = frame.placement.inv_act_motion(&data.v[b]);
    express_motion(&local, &frame_placement(model, data, f), reference)
}

/// Spatial acceleration of frame `f` in `reference` (after [`accelerations`]).
pub fn frame_acceleration(model: &Model, data: &Data, f: usize, reference: Reference) -> Motion {
    let frame = &model.frames[f];
    let Some(b) = frame.body else {
        return Motion::zero();
    };
    let local = frame.placement.inv_act_motion(&data.a[b]);
    express_motion(&local, &frame_placement(model, data, f), reference)
}

/// Classical acceleration of frame `f`: the spatial acceleration with ω × v added to its
/// linear part, both in `reference` (Pinocchio's `getFrameClassicalAcceleration`).
pub fn frame_classical_acceleration(
    model: &Model,
    data: &Data,
    f: usize,
    reference: Reference,
) -> Motion {
    let acc = frame_acceleration(model, data, f, reference);
    let vel = frame_velocity(model, data, f, reference);
    Motion::new(acc.lin + vel.ang.cross(&vel.lin), acc.ang)
}

/// Frame Jacobian (6, nv), row-major into `out` (after [`placements`]).
pub fn frame_jacobian(model: &Model, data: &Data, f: usize, reference: Reference, out: &mut [f64]) {
    let nv = model.nv;
    out[..6 * nv].fill(0.0);
    let frame = &model.frames[f];
    let o_m_f = frame_placement(model, data, f);
    let mut body = frame.body;
    while let Some(b) = body {
        let jb = &model.bodies[b];
        let o_m_b = &data.o_m_i[b];
        for k in 0..jb.kind.nv() {
            let s_local = jb.kind.subspace_column(k);
            let world = o_m_b.act_motion(&s_local);
            let col = match reference {
                Reference::World => world,
                Reference::LocalWorldAligned => {
                    Motion::new(world.lin + world.ang.cross(&o_m_f.trans), world.ang)
                }
                Reference::Local => o_m_f.inv_act_motion(&world),
            };
            let c = col.to_array();
            for (r, value) in c.iter().enumerate() {
                out[r * nv + jb.idx_v + k] = *value;
            }
        }
        body = jb.parent;
    }
}

/// The world-frame force of a body-frame force of body `i` (after [`placements`]).
#[inline]
pub fn to_world(data: &Data, i: usize, f: &Force) -> Force {
    data.o_m_i[i].act_force(f)
}
