//! Articulated-body algorithm: forward dynamics a = M(q)⁻¹ (τ − C(q, v) v − g(q) + Σ Jᵀ f_ext).

use nalgebra::{Matrix6, Vector6};

use super::data::Data;
use super::kinematics::{joint_motion, local_placement};
use super::model::{JointKind, Model};
use super::spatial::{Force, Motion};
use crate::error::{Error, Result};

/// Fills `data.out` with the generalized acceleration for `q`, `v`, torques `tau` and optional
/// external wrenches per body (body frame). Fails when an articulated inertia is singular
/// (a joint that moves only massless bodies, or point masses on its axis).
pub fn aba(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
    f_ext: Option<&[Force]>,
) -> Result<()> {
    for (i, b) in model.bodies.iter().enumerate() {
        let li = local_placement(b, q);
        data.li_m_i[i] = li;
        let vj = joint_motion(&b.kind, &v[b.idx_v..]);
        let vi = match b.parent {
            Some(p) => li.inv_act_motion(&data.v[p]) + vj,
            None => vj,
        };
        data.v[i] = vi;
        data.c[i] = vi.cross_motion(&vj);
        let y = &b.inertia;
        data.ia[i] = b.inertia_blocks;
        let mut pa = vi.cross_force(&y.mul_motion(&vi));
        if let Some(ext) = f_ext {
            pa -= ext[i];
        }
        data.pa[i] = pa;
    }
    for i in (0..model.bodies.len()).rev() {
        let b = &model.bodies[i];
        let Some(s) = b.kind.subspace() else { continue };
        let ia = data.ia[i];
        // U = I^A S and D = Sᵀ U; for a revolute joint about ±e_k they are a column and an entry.
        let (u, d, s_pa) = match (b.kind, b.canonical) {
            (JointKind::Revolute { .. } | JointKind::RevoluteUnbounded { .. }, Some(axis)) => {
                let k = axis.index;
                let u = Force {
                    lin: ia.b.column(k) * axis.sign,
                    ang: ia.d.column(k) * axis.sign,
                };
                (u, ia.d[(k, k)], data.pa[i].ang[k] * axis.sign)
            }
            _ => {
                let u = ia.mul_motion(&s);
                (u, s.dot(&u), s.dot(&data.pa[i]))
            }
        };
        let d = d + b.armature;
        let scale = 1e-14 * (1.0 + ia.a[(0, 0)] + ia.a[(1, 1)] + ia.a[(2, 2)]);
        if d.is_nan() || d <= scale {
            return Err(Error::InvalidArgument(format!(
                "forward dynamics is undefined: joint {:?} moves no inertia along its axis \
                 (only massless bodies or point masses on the axis: articulated inertia {d:.3e})",
                b.joint_name
            )));
        }
        let inv_d = 1.0 / d;
        let uu = tau[b.idx_v] - s_pa;
        data.u_col[i] = u;
        data.inv_d[i] = inv_d;
        data.u_val[i] = uu;
        if let Some(p) = b.parent {
            let ia_reduced = ia.sub_outer(&u, inv_d);
            let pa = data.pa[i] + ia_reduced.mul_motion(&data.c[i]) + u.scale(uu * inv_d);
            let li = data.li_m_i[i];
            let moved = ia_reduced.transformed(&li);
            data.ia[p].add_assign(&moved);
            let up = li.act_force(&pa);
            data.pa[p] += up;
        }
    }
    let a_world = Motion::new(-model.gravity, Default::default());
    for (i, b) in model.bodies.iter().enumerate() {
        let li = data.li_m_i[i];
        let a_parent = match b.parent {
            Some(p) => li.inv_act_motion(&data.a[p]),
            None => li.inv_act_motion(&a_world),
        } + data.c[i];
        match b.kind.subspace() {
            Some(s) => {
                let qdd = data.inv_d[i] * (data.u_val[i] - a_parent.dot(&data.u_col[i]));
                data.out[b.idx_v] = qdd;
                data.a[i] = a_parent + s.scale(qdd);
            }
            None => {
                // Free-flyer root: S = I₆, so a_i = (I^A)⁻¹ (τ − p^A) and q̈ = a_i − a_parent.
                let blocks = data.ia[i].to_matrix();
                let m = Matrix6::from_fn(|r, c| blocks[r][c]);
                let pa = data.pa[i].to_array();
                let rhs = Vector6::from_fn(|k, _| tau[b.idx_v + k] - pa[k]);
                let Some(chol) = m.cholesky() else {
                    return Err(Error::InvalidArgument(
                        "forward dynamics is undefined: the floating base's articulated inertia is \
                         singular (a massless robot?)"
                            .into(),
                    ));
                };
                let ai = chol.solve(&rhs);
                let ai = Motion::from_slice(ai.as_slice());
                let qdd = (ai - a_parent).to_array();
                data.out[b.idx_v..b.idx_v + 6].copy_from_slice(&qdd);
                data.a[i] = ai;
            }
        }
    }
    Ok(())
}
