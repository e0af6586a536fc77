//! Composite rigid-body algorithm: the joint-space mass matrix M(q).

use super::data::Data;
use super::kinematics::local_placement;
use super::model::Model;
use super::spatial::{Force, OriginInertia};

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
