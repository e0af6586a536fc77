//! Composite rigid-body algorithm: the joint-space mass matrix M(q).

use super::data::Data;
use super::kinematics::local_placement;
use super::model::Model;
use super::spatial::{Force, Motion, OriginInertia};

/// Writes Sᵀ f for the joint of body `j` into column `col` (and row `col`) of `out`.
#[inline]
fn project(model: &Model, j: usize, f: &Force, col: usize, out: &mut [f64], both: bool) {
    let nv = model.nv;
    let b = &model.bodies[j];
    match b.kind.subspace() {
        Some(s) => {
            let value = s.dot(f);
            out[b.idx_v * nv + col] = value;
            if both {
                out[col * nv + b.idx_v] = value;
            }
        }
        None => {
            for (k, value) in f.to_array().into_iter().enumerate() {
                out[(b.idx_v + k) * nv + col] = value;
                if both {
                    out[col * nv + b.idx_v + k] = value;
                }
            }
        }
    }
}

/// Writes M(q) (nv × nv, row-major, symmetric, both triangles; the joints' armature on the
/// diagonal) into `out`. Leaves `li_m_i` valid.
pub fn crba(model: &Model, data: &mut Data, q: &[f64], out: &mut [f64]) {
    let nv = model.nv;
    out[..nv * nv].fill(0.0);
    let n = model.bodies.len();
    let mut composite: Vec<OriginInertia> = Vec::with_capacity(0);
    std::mem::swap(&mut composite, &mut data.origin_composite);
    composite.clear();
    for (i, b) in model.bodies.iter().enumerate() {
        data.li_m_i[i] = local_placement(b, q);
        composite.push(b.inertia_origin);
    }
    for i in (0..n).rev() {
        if let Some(p) = model.bodies[i].parent {
            let moved = composite[i].transformed(&data.li_m_i[i]);
            composite[p].add_assign(&moved);
        }
    }
    for i in (0..n).rev() {
        let bi = &model.bodies[i];
        for k in 0..bi.kind.nv() {
            let col = bi.idx_v + k;
            let s = bi.kind.subspace_column(k);
            let mut f = composite[i].mul_motion(&s);
            project(model, i, &f, col, out, false);
            let mut j = i;
            while let Some(p) = model.bodies[j].parent {
                f = data.li_m_i[j].act_force(&f);
                j = p;
                project(model, j, &f, col, out, true);
            }
        }
    }
    for b in &model.bodies {
        if b.armature != 0.0 {
            out[b.idx_v * nv + b.idx_v] += b.armature;
        }
    }
    data.origin_composite = composite;
}

/// M(q) as [`crba`] writes it, from the world-frame quantities that
/// [`centroidal_map`](super::centroidal::centroidal_map) leaves at the same q: `o_m_i` and the
/// subtree inertias about the world origin in `origin_composite`. In the world frame no force
/// is carried up the tree: with S_j the world motion subspace of column j (body b_j) and
/// F_j = I^c_{b_j} S_j, M[i, j] = S_iᵀ F_j for every column i of b_j and of its ancestors.
/// `subspace` (nv motions) is scratch for the S_j.
pub fn crba_world(model: &Model, data: &Data, subspace: &mut [Motion], out: &mut [f64]) {
    let nv = model.nv;
    out[..nv * nv].fill(0.0);
    for (i, b) in model.bodies.iter().enumerate() {
        for k in 0..b.kind.nv() {
            subspace[b.idx_v + k] = data.o_m_i[i].act_motion(&b.kind.subspace_column(k));
        }
    }
    for (i, bi) in model.bodies.iter().enumerate() {
        for k in 0..bi.kind.nv() {
            let col = bi.idx_v + k;
            let f = data.origin_composite[i].mul_motion(&subspace[col]);
            // The body's own columns (the diagonal block), then its ancestors'.
            for r in bi.idx_v..bi.idx_v + bi.kind.nv() {
                out[r * nv + col] = subspace[r].dot(&f);
            }
            let mut j = i;
            while let Some(p) = model.bodies[j].parent {
                j = p;
                let bj = &model.bodies[j];
                for r in bj.idx_v..bj.idx_v + bj.kind.nv() {
                    let value = subspace[r].dot(&f);
                    out[r * nv + col] = value;
                    out[col * nv + r] = value;
                }
            }
        }
    }
    for b in &model.bodies {
        if b.armature != 0.0 {
            out[b.idx_v * nv + b.idx_v] += b.armature;
        }
    }
}
