//! Centre of mass and centroidal momentum h = [linear; angular about the COM] with world-aligned
//! axes (Pinocchio's `hg`), the centroidal momentum matrix A_g (h = A_g v) and Ȧ_g v.

use super::data::Data;
use super::kinematics::{bias_accelerations, placements, velocities};
use super::model::Model;
use super::spatial::{Force, OriginInertia, V3};

/// Centre of mass in the world frame (after placements) [m].
pub fn center_of_mass(model: &Model, data: &Data) -> V3 {
    let mut weighted = V3::zeros();
    let mut mass = 0.0;
    for (i, b) in model.bodies.iter().enumerate() {
        weighted += data.o_m_i[i].act_point(&b.inertia.com) * b.inertia.mass;
        mass += b.inertia.mass;
    }
    if mass > 0.0 {
        weighted / mass
    } else {
        V3::zeros()
    }
}

/// Moves a world-frame momentum (about the world origin) to the point `c` (world axes).
#[inline]
fn about(f: &Force, c: &V3) -> Force {
    Force {
        lin: f.lin,
        ang: f.ang - c.cross(&f.lin),
    }
}

/// Centroidal momentum h (after velocities), and the COM.
pub fn centroidal_momentum(model: &Model, data: &Data) -> (Force, V3) {
    let com = center_of_mass(model, data);
    let mut h = Force::zero();
    for (i, b) in model.bodies.iter().enumerate() {
        h += data.o_m_i[i].act_force(&b.inertia.mul_motion(&data.v[i]));
    }
    (about(&h, &com), com)
}

/// The time derivative of h for the velocity v and zero acceleration: Ȧ_g v. Uses
/// `accelerations` with a = 0 (no gravity), so it overwrites the kinematic fields of `data`.
pub fn centroidal_map_dot_v(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) -> Force {
    bias_accelerations(model, data, q, v);
    let com = center_of_mass(model, data);
    let mut rate = Force::zero();
    for (i, b) in model.bodies.iter().enumerate() {
        let y = &b.inertia;
        let f = y.mul_motion(&data.a[i]) + data.v[i].cross_force(&y.mul_motion(&data.v[i]));
        rate += data.o_m_i[i].act_force(&f);
    }
    // K̇_c = K̇_o − ċ × L − c × L̇, and ċ × L = 0 since L = M ċ.
    about(&rate, &com)
}

/// The centroidal momentum matrix A_g (6 × nv, row-major into `out`) and the COM. Leaves
/// `o_m_i` valid and `origin_composite` holding world-frame subtree inertias.
pub fn centroidal_map(model: &Model, data: &mut Data, q: &[f64], out: &mut [f64]) -> V3 {
    let nv = model.nv;
    placements(model, data, q);
    // World-frame composite inertias about the world origin: plain sums.
    for (i, b) in model.bodies.iter().enumerate() {
        data.origin_composite[i] = b.inertia_origin.transformed(&data.o_m_i[i]);
    }
    for i in (0..model.bodies.len()).rev() {
        if let Some(p) = model.bodies[i].parent {
            let child = data.origin_composite[i];
            data.origin_composite[p].add_assign(&child);
        }
    }
    let mut total = OriginInertia::default();
    for (i, b) in model.bodies.iter().enumerate() {
        if b.parent.is_none() {
            total.add_assign(&data.origin_composite[i]);
        }
    }
    let com = total.com();
    for (i, b) in model.bodies.iter().enumerate() {
        for k in 0..b.kind.nv() {
            let s = b.kind.subspace_column(k);
            let world = data.o_m_i[i].act_motion(&s);
            let h = about(&data.origin_composite[i].mul_motion(&world), &com).to_array();
            for (r, value) in h.iter().enumerate() {
                out[r * nv + b.idx_v + k] = *value;
            }
        }
    }
    com
}

/// The COM Jacobian (3 × nv, row-major into `out`, world frame) after [`placements`]: the
/// linear rows of A_g over the total mass, from each subtree's mass and first moment only
/// (the same arithmetic as [`centroidal_map`]'s linear rows, without the rotational
/// inertias). `moments`: workspace of one (mass [kg], first moment about the world origin
/// [kg·m]) per body.
pub fn com_jacobian(model: &Model, data: &Data, moments: &mut [(f64, V3)], out: &mut [f64]) {
    let nv = model.nv;
    let n = model.bodies.len();
    assert!(
        moments.len() >= n && out.len() >= 3 * nv,
        "com_jacobian workspace"
    );
    for (i, b) in model.bodies.iter().enumerate() {
        let x = &data.o_m_i[i];
        let m = b.inertia_origin.mass;
        moments[i] = (m, x.rot * b.inertia_origin.h + x.trans * m);
    }
    for i in (0..n).rev() {
        if let Some(p) = model.bodies[i].parent {
            let (m, h) = moments[i];
            moments[p].0 += m;
            moments[p].1 += h;
        }
    }
    let total = model.mass();
    for (i, b) in model.bodies.iter().enumerate() {
        let (m, h) = moments[i];
        for k in 0..b.kind.nv() {
            let s = b.kind.subspace_column(k);
            let world = data.o_m_i[i].act_motion(&s);
            let lin = world.lin * m - h.cross(&world.ang);
            for r in 0..3 {
                out[r * nv + b.idx_v + k] = lin[r] / total;
            }
        }
    }
}

/// COM velocity (after velocities) [m/s].
pub fn com_velocity(model: &Model, data: &Data) -> V3 {
    let mass = model.mass();
    if mass <= 0.0 {
        return V3::zeros();
    }
    centroidal_momentum(model, data).0.lin / mass
}

/// Convenience: placements then the COM.
pub fn com_at(model: &Model, data: &mut Data, q: &[f64]) -> V3 {
    placements(model, data, q);
    center_of_mass(model, data)
}

/// Convenience: velocities then h.
pub fn momentum_at(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) -> Force {
    velocities(model, data, q, v);
    centroidal_momentum(model, data).0
}
