//! Locking joints (Pinocchio's `buildReducedModel`): the model in which some joints are fixed at
//! given values.
//!
//! A locked joint's body is merged into its parent body, its inertia moved there with the
//! joint's placement at its locked value (children of the locked body — bodies, frames,
//! collision shapes — are re-attached to the parent with the composed placement). Locking the
//! free-flyer root welds the root body to the world: like Pinocchio's universe, its inertia
//! then no longer counts (the model becomes fixed-base). The remaining joints keep their order,
//! limits and names.

use super::configuration::checked_configuration;
use super::geometry::Collision;
use super::kinematics::local_placement;
use super::model::{Body, Frame, JointKind, Model};
use super::spatial::Se3;
use crate::error::Result;

/// The model with the joints named in `locked` fixed at their values in `q_reference`
/// (nq of the full model; a free-flyer root is locked as "root_joint"). Unknown or repeated
/// names and a `q_reference` of the wrong length or with a non-unit quaternion are errors.
pub fn reduced(model: &Model, locked: &[&str], q_reference: &[f64]) -> Result<Model> {
    let q = checked_configuration(model, q_reference, "q_reference")?;
    let mut lock = vec![false; model.bodies.len()];
    for name in locked {
        let Some(i) = model.bodies.iter().position(|b| b.joint_name == *name) else {
            let names: Vec<&str> = model
                .bodies
                .iter()
                .map(|b| b.joint_name.as_str())
                .take(60)
                .collect();
            return Err(crate::invalid!(
                "cannot lock joint {name:?}: the model has no such joint (joints: {names:?})"
            ));
        };
        if std::mem::replace(&mut lock[i], true) {
            return Err(crate::invalid!(
                "joint {name:?} is listed twice to be locked"
            ));
        }
    }
    // Where each old body ends up: the new body (None: the world) and its frame in that body.
    let mut target: Vec<(Option<usize>, Se3)> = Vec::with_capacity(model.bodies.len());
    let mut bodies: Vec<Body> = Vec::new();
    for (i, b) in model.bodies.iter().enumerate() {
        let (parent, offset) = match b.parent {
            Some(p) => target[p],
            None => (None, Se3::identity()),
        };
        if lock[i] {
            let at = offset.compose(&local_placement(b, &q));
            if let Some(p) = parent {
                let moved = at.act_inertia(&b.inertia);
                bodies[p].inertia = bodies[p].inertia.add(&moved);
            }
            target.push((parent, at));
        } else {
            let mut nb = b.clone();
            nb.parent = parent;
            nb.placement = offset.compose(&b.placement);
            bodies.push(nb);
            target.push((Some(bodies.len() - 1), Se3::identity()));
        }
    }
    let moved = |body: Option<usize>, placement: &Se3| match body {
        Some(b) => {
            let (to, at) = target[b];
            (to, at.compose(placement))
        }
        None => (None, *placement),
    };
    let frames = model
        .frames
        .iter()
        .map(|f| {
            let (body, placement) = moved(f.body, &f.placement);
            Frame {
                name: f.name.clone(),
                body,
                placement,
            }
        })
        .collect();
    let mut out = Model::new(model.name.clone(), bodies, frames, model.gravity);
    out.collisions = model
        .collisions
        .iter()
        .map(|c| {
            let (body, placement) = moved(c.body, &c.placement);
            Collision {
                link: c.link.clone(),
                body,
                placement,
                shape: c.shape.clone(),
            }
        })
        .collect();
    out.warnings = model.warnings.clone();
    Ok(out)
}

/// Writes joint positions by name into a configuration `q` of `model`: the angle [rad] of a
/// revolute or continuous joint (stored as (cos θ, sin θ) for the latter), the offset [m] of
/// a prismatic one. The free-flyer root has no single value and is refused here.
pub fn set_joint_values(model: &Model, q: &mut [f64], values: &[(String, f64)]) -> Result<()> {
    if q.len() != model.nq {
        return Err(crate::invalid!(
            "the configuration must have nq = {} entries, got {}",
            model.nq,
            q.len()
        ));
    }
    for (name, value) in values {
        let Some(b) = model.bodies.iter().find(|b| b.joint_name == *name) else {
            return Err(crate::invalid!(
                "no joint {name:?} in the model (joints: {:?})",
                model.joint_names()
            ));
        };
        if !value.is_finite() {
            return Err(crate::invalid!(
                "the value of joint {name:?} must be finite, got {value}"
            ));
        }
        match b.kind {
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => q[b.idx_q] = *value,
            JointKind::RevoluteUnbounded { .. } => {
                q[b.idx_q] = value.cos();
                q[b.idx_q + 1] = value.sin();
            }
            JointKind::FreeFlyer => {
                return Err(crate::invalid!(
                    "joint {name:?} is the free flyer: give its 7 values in the reference \
                     configuration instead"
                ))
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::centroidal::center_of_mass;
    use crate::dynamics::configuration::{random_configuration, SplitMix64};
    use crate::dynamics::crba::crba;
    use crate::dynamics::kinematics::{frame_placement, placements};
    use crate::dynamics::rnea::{rnea, Gravity};
    use crate::dynamics::tests::TREE;
    use crate::dynamics::urdf::{model_from_urdf_str, UrdfOptions};
    use crate::dynamics::Data;

    fn tree(floating: bool) -> Model {
        let options = UrdfOptions {
            floating_base: floating,
            ..Default::default()
        };
        model_from_urdf_str(TREE, &options).unwrap()
    }

    /// The full model's q with the reduced model's joints taken from `qr`.
    fn expand(full: &Model, red: &Model, q_ref: &[f64], qr: &[f64]) -> Vec<f64> {
        let mut q = q_ref.to_vec();
        for rb in &red.bodies {
            let fb = full
                .bodies
                .iter()
                .find(|b| b.joint_name == rb.joint_name)
                .unwrap();
            let n = rb.kind.nq();
            q[fb.idx_q..fb.idx_q + n].copy_from_slice(&qr[rb.idx_q..rb.idx_q + n]);
        }
        q
    }

    #[test]
    fn locked_joints_agree_with_the_full_model_at_rest() {
        for floating in [true, false] {
            let full = tree(floating);
            let mut rng = SplitMix64::new(5);
            let q_ref = random_configuration(&full, &mut rng);
            for locked in [vec!["j_a2"], vec!["j_a1", "j_b2"], vec!["j_b1"]] {
                let red = reduced(&full, &locked, &q_ref).unwrap();
                assert_eq!(red.nv, full.nv - locked.len());
                // A body locked to a welded root joins the world, which has no mass (as in
                // Pinocchio): mass and COM then count the moving bodies only.
                let to_world = locked.iter().any(|name| {
                    let b = full.bodies.iter().find(|b| b.joint_name == *name).unwrap();
                    b.parent.is_none()
                });
                assert_eq!((red.mass() - full.mass()).abs() < 1e-12, !to_world);
                let qr = random_configuration(&red, &mut rng);
                let q = expand(&full, &red, &q_ref, &qr);
                let (mut df, mut dr) = (Data::new(&full), Data::new(&red));
                placements(&full, &mut df, &q);
                placements(&red, &mut dr, &qr);
                let (cf, cr) = (center_of_mass(&full, &df), center_of_mass(&red, &dr));
                assert!(to_world || (cf - cr).norm() < 1e-12, "{cf} vs {cr}");
                for (k, f) in full.frames.iter().enumerate() {
                    let j = red.frame_index(&f.name).unwrap();
                    let (a, b) = (
                        frame_placement(&full, &df, k),
                        frame_placement(&red, &dr, j),
                    );
                    assert!((a.trans - b.trans).norm() < 1e-12 && (a.rot - b.rot).norm() < 1e-12);
                }
                // Gravity torques of the remaining joints are those of the full model.
                let (zf, zr) = (vec![0.0; full.nv], vec![0.0; red.nv]);
                rnea(&full, &mut df, &q, &zf, &zf, None, Gravity::Included);
                rnea(&red, &mut dr, &qr, &zr, &zr, None, Gravity::Included);
                for rb in &red.bodies {
                    let fb = full
                        .bodies
                        .iter()
                        .find(|b| b.joint_name == rb.joint_name)
                        .unwrap();
                    for k in 0..rb.kind.nv() {
                        let (a, b) = (df.out[fb.idx_v + k], dr.out[rb.idx_v + k]);
                        assert!((a - b).abs() < 1e-10, "{} {a} vs {b}", rb.joint_name);
                    }
                }
                // The mass matrix is the full one's sub-block of the remaining joints.
                let (mut mf, mut mr) = (vec![0.0; full.nv * full.nv], vec![0.0; red.nv * red.nv]);
                crba(&full, &mut df, &q, &mut mf);
                crba(&red, &mut dr, &qr, &mut mr);
                let cols: Vec<usize> = red
                    .bodies
                    .iter()
                    .flat_map(|rb| {
                        let fb = full
                            .bodies
                            .iter()
                            .find(|b| b.joint_name == rb.joint_name)
                            .unwrap();
                        fb.idx_v..fb.idx_v + rb.kind.nv()
                    })
                    .collect();
                for (r, &fr) in cols.iter().enumerate() {
                    for (c, &fc) in cols.iter().enumerate() {
                        let (a, b) = (mf[fr * full.nv + fc], mr[r * red.nv + c]);
                        assert!((a - b).abs() < 1e-12, "M[{r},{c}] {a} vs {b}");
                    }
                }
            }
        }
    }

    #[test]
    fn locking_everything_and_bad_requests() {
        let full = tree(true);
        let q = crate::dynamics::configuration::neutral(&full);
        let all: Vec<&str> = full
            .bodies
            .iter()
            .skip(1)
            .map(|b| b.joint_name.as_str())
            .collect();
        let rigid = reduced(&full, &all, &q).unwrap();
        assert_eq!((rigid.nq, rigid.nv, rigid.bodies.len()), (7, 6, 1));
        assert!((rigid.mass() - full.mass()).abs() < 1e-12);
        assert_eq!(rigid.frames.len(), full.frames.len());
        let welded = reduced(&full, &["root_joint"], &q).unwrap();
        assert!(!welded.floating_base() && welded.nv == full.nv - 6);
        let err = reduced(&full, &["nope"], &q).unwrap_err().to_string();
        assert!(err.contains("nope"), "{err}");
        let err = reduced(&full, &["j_a1", "j_a1"], &q)
            .unwrap_err()
            .to_string();
        assert!(err.contains("twice"), "{err}");
        assert!(reduced(&full, &["j_a1"], &q[1..]).is_err());
    }
}
