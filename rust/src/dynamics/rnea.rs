//! Recursive Newton–Euler inverse dynamics τ = M(q) a + C(q, v) v + g(q) − Σ Jᵀ f_ext (M with
//! the joints' armature on its diagonal).

use super::data::Data;
use super::kinematics::{joint_motion, local_placement};
use super::model::Model;
use super::spatial::{Force, Motion};

/// Whether inverse dynamics includes the gravity term g(q).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Gravity {
    /// τ = M a + C v + g − Σ Jᵀ f_ext.
    Included,
    /// τ = M a + C v − Σ Jᵀ f_ext.
    Excluded,
}

/// Fills `data.out` with τ (nv) for configuration `q`, velocity `v`, acceleration `a` and
/// optional external wrenches `f_ext` per body ([force; torque] in the body frame).
/// With [`Gravity::Excluded`] the gravity term is left out. Leaves `li_m_i`, `v`, `a`, `f`
/// valid.
pub fn rnea(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    a: &[f64],
    f_ext: Option<&[Force]>,
    gravity: Gravity,
) {
    let g = if gravity == Gravity::Included {
        model.gravity
    } else {
        Default::default()
    };
    let a_world = Motion::new(-g, Default::default());
    for (i, b) in model.bodies.iter().enumerate() {
        let li = local_placement(b, q);
        data.li_m_i[i] = li;
        let vj = joint_motion(&b.kind, &v[b.idx_v..]);
        let aj = joint_motion(&b.kind, &a[b.idx_v..]);
        let (v_parent, a_parent) = match b.parent {
            Some(p) => (li.inv_act_motion(&data.v[p]), li.inv_act_motion(&data.a[p])),
            None => (Motion::zero(), li.inv_act_motion(&a_world)),
        };
        let vi = v_parent + vj;
        let ai = a_parent + aj + vi.cross_motion(&vj);
        data.v[i] = vi;
        data.a[i] = ai;
        let y = &b.inertia;
        let mut f = y.mul_motion(&ai) + vi.cross_force(&y.mul_motion(&vi));
        if let Some(ext) = f_ext {
            f -= ext[i];
        }
        data.f[i] = f;
    }
    for i in (0..model.bodies.len()).rev() {
        let b = &model.bodies[i];
        let f = data.f[i];
        match b.kind.subspace() {
            Some(s) => data.out[b.idx_v] = s.dot(&f) + b.armature * a[b.idx_v],
            None => data.out[b.idx_v..b.idx_v + 6].copy_from_slice(&f.to_array()),
        }
        if let Some(p) = b.parent {
            let up = data.li_m_i[i].act_force(&f);
            data.f[p] += up;
        }
    }
}
