//! The inertia policy: what a link's `<inertial>` may say, what is computed with a warning, what
//! is refused.
//!
//! As Pinocchio and MuJoCo, gzmp computes with what the file says wherever the algorithms are
//! defined. Refused: a non-finite value, a negative mass, and a rotational inertia *clearly*
//! indefinite — a principal moment below −tol (see [`round_off`]) — on a body that ends up
//! indefinite after its fixed children are merged (checked by the builder). Kept, with a
//! warning naming the link:
//! * a point mass (mass > 0, zero rotational inertia, e.g. sensor frames);
//! * a semi-definite inertia (one principal moment within tol of 0: a rod, a plate);
//! * a principal moment negative by round-off (≥ −tol): clamped to 0;
//! * moments violating the triangle inequality I₁ + I₂ ≥ I₃ (no mass distribution has them);
//! * a massless link with a non-zero rotational inertia (it adds rotational inertia only);
//! * a link whose inertia alone is indefinite but which is merged into a body whose total
//!   inertia is not (the builder's check).
//!
//! `strict` refuses every one of these instead, with the messages gzmp always gave.

use nalgebra::SymmetricEigen;

use super::xml::InertialDesc;
use crate::dynamics::spatial::{Inertia, Se3, M3};

/// Relative round-off tolerance of a principal moment: |λ| ≤ `ROUND_OFF_RELATIVE` · λ_max.
pub const ROUND_OFF_RELATIVE: f64 = 1e-6;
/// Absolute round-off tolerance as a radius of gyration [m]: |λ| ≤ m · `ROUND_OFF_GYRATION`².
/// A moment that small would put the body's mass within a micrometre of its axis.
pub const ROUND_OFF_GYRATION: f64 = 1e-6;

/// The round-off tolerance [kg·m²] of principal moments of a body of mass `mass` whose largest
/// moment is `largest`.
pub fn round_off(mass: f64, largest: f64) -> f64 {
    (ROUND_OFF_RELATIVE * largest.abs()).max(mass.max(0.0) * ROUND_OFF_GYRATION.powi(2))
}

/// Principal moments in increasing order, and the principal axes (columns).
pub fn principal(tensor: &M3) -> ([f64; 3], M3) {
    let eig = SymmetricEigen::new(*tensor);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let values = order.map(|k| eig.eigenvalues[k]);
    let axes = M3::from_columns(&order.map(|k| eig.eigenvectors.column(k).into_owned()));
    (values, axes)
}

/// What the policy made of one link's inertial.
#[derive(Debug, Clone)]
pub struct Checked {
    /// The inertia to compute with, in the link frame.
    pub inertia: Inertia,
    /// Warnings (reasons, without the link's name).
    pub warnings: Vec<String>,
    /// The rotational inertia is clearly indefinite: allowed only if the body it is merged into
    /// is not (eigenvalues, for the message).
    pub indefinite: Option<[f64; 3]>,
}

fn finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}

fn moments(l: &[f64; 3]) -> String {
    format!("{:.3e}, {:.3e}, {:.3e}", l[0], l[1], l[2])
}

/// Applies the policy to a link's `<inertial>` (`None`: a massless link). `Err` is the reason
/// for refusing (the caller names the link).
pub fn check(inertial: Option<&InertialDesc>, strict: bool) -> Result<Checked, String> {
    let Some(inertial) = inertial else {
        return Ok(Checked {
            inertia: Inertia::zero(),
            warnings: Vec::new(),
            indefinite: None,
        });
    };
    let m = inertial.mass;
    let [ixx, ixy, ixz, iyy, iyz, izz] = inertial.inertia;
    let origin = inertial.origin;
    if !finite(&[m]) || !finite(&inertial.inertia) || !finite(&origin.xyz) || !finite(&origin.rpy) {
        return Err("inertial values must be finite".into());
    }
    if m < 0.0 {
        return Err(format!("mass must be ≥ 0, got {m}"));
    }
    let tensor = M3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz);
    let frame = Se3::from_xyz_rpy(origin.xyz, origin.rpy);
    let placed = |tensor: M3| Inertia {
        mass: m,
        com: frame.trans,
        inertia_com: frame.rot * tensor * frame.rot.transpose(),
    };
    let mut warnings = Vec::new();
    if m == 0.0 && tensor.amax() == 0.0 {
        return Ok(Checked {
            inertia: Inertia::zero(),
            warnings,
            indefinite: None,
        });
    }
    let (l, axes) = principal(&tensor);
    if strict {
        if m == 0.0 {
            return Err("a massless link must have zero inertia".into());
        }
        if l[0] <= 0.0 {
            return Err(format!(
                "rotational inertia must be positive definite (eigenvalues {})",
                moments(&l)
            ));
        }
        if l[0] + l[1] < l[2] * (1.0 - 1e-9) {
            return Err(format!(
                "rotational inertia violates the triangle inequality ({:.3e} + {:.3e} < {:.3e})",
                l[0], l[1], l[2]
            ));
        }
        return Ok(Checked {
            inertia: placed(tensor),
            warnings,
            indefinite: None,
        });
    }
    let tol = round_off(m, l[2]);
    if l[0] < -tol {
        // Clearly indefinite: whether it can be used depends on the body it ends up in.
        return Ok(Checked {
            inertia: placed(tensor),
            warnings,
            indefinite: Some(l),
        });
    }
    let mut used = tensor;
    let mut clamped = l;
    if l[0] < 0.0 {
        for v in clamped.iter_mut() {
            *v = v.max(0.0);
        }
        used = axes * M3::from_diagonal(&clamped.into()) * axes.transpose();
        warnings.push(format!(
            "principal moments {} are negative by round-off (within the tolerance {tol:.1e} \
             kg·m²); the negative ones are clamped to 0",
            moments(&l)
        ));
    }
    if m == 0.0 {
        warnings.push(format!(
            "massless link with a non-zero rotational inertia (principal moments {}); it is kept \
             as given (it adds rotational inertia only)",
            moments(&clamped)
        ));
    } else if clamped[2] == 0.0 {
        warnings.push(format!("point mass: {m} kg with zero rotational inertia"));
    } else if clamped[2] <= tol {
        warnings.push(format!(
            "point mass: {m} kg with a rotational inertia of round-off size (principal \
             moments {})",
            moments(&clamped)
        ));
    } else if clamped[0] <= tol {
        warnings.push(format!(
            "rotational inertia is only semi-definite (principal moments {}: a moment of zero, \
             as of a rod or a plate)",
            moments(&clamped)
        ));
    }
    let slack = (1e-9 * clamped[2]).max(tol);
    if clamped[2] > tol && clamped[0] + clamped[1] < clamped[2] - slack {
        warnings.push(format!(
            "principal moments violate the triangle inequality ({:.3e} + {:.3e} < {:.3e}): no \
             mass distribution has them; they are kept as given",
            clamped[0], clamped[1], clamped[2]
        ));
    }
    Ok(Checked {
        inertia: placed(used),
        warnings,
        indefinite: None,
    })
}

/// `Some(eigenvalues)` when a (merged) body inertia is clearly indefinite.
pub fn clearly_indefinite(inertia: &Inertia) -> Option<[f64; 3]> {
    let (l, _) = principal(&inertia.inertia_com);
    (l[0] < -round_off(inertia.mass, l[2])).then_some(l)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::urdf::xml::Pose;

    fn desc(mass: f64, inertia: [f64; 6]) -> InertialDesc {
        InertialDesc {
            origin: Pose::default(),
            mass,
            inertia,
        }
    }

    #[test]
    fn classification() {
        let ok = check(Some(&desc(1.0, [1.0, 0.0, 0.0, 1.0, 0.0, 1.5])), false).unwrap();
        assert!(ok.warnings.is_empty() && ok.indefinite.is_none());
        let point = check(Some(&desc(0.01, [0.0; 6])), false).unwrap();
        assert!(
            point.warnings[0].starts_with("point mass"),
            "{:?}",
            point.warnings
        );
        let rod = check(Some(&desc(1.0, [0.0, 0.0, 0.0, 1.0, 0.0, 1.0])), false).unwrap();
        assert!(
            rod.warnings[0].contains("semi-definite"),
            "{:?}",
            rod.warnings
        );
        let round = check(Some(&desc(1.0, [1.0, 0.0, 0.0, 1.0, 0.0, -2.2e-22])), false).unwrap();
        assert!(
            round.warnings[0].contains("clamped"),
            "{:?}",
            round.warnings
        );
        assert_eq!(round.inertia.inertia_com[(2, 2)], 0.0);
        let triangle = check(Some(&desc(1.0, [0.01, 0.0, 0.0, 0.01, 0.0, 0.03])), false).unwrap();
        assert!(
            triangle.warnings[0].contains("triangle"),
            "{:?}",
            triangle.warnings
        );
        let massless = check(Some(&desc(0.0, [1e-7, 0.0, 0.0, 1e-7, 0.0, 1e-7])), false).unwrap();
        assert!(
            massless.warnings[0].contains("massless"),
            "{:?}",
            massless.warnings
        );
        assert_eq!(massless.inertia.mass, 0.0);
        assert_eq!(massless.inertia.inertia_com[(0, 0)], 1e-7);
        let bad = check(Some(&desc(1.0, [1.0, 2.0, 0.0, 1.0, 0.0, 1.0])), false).unwrap();
        assert!(bad.indefinite.is_some());
        assert!(check(Some(&desc(-1.0, [1.0, 0.0, 0.0, 1.0, 0.0, 1.0])), false).is_err());
        assert!(check(Some(&desc(f64::NAN, [0.0; 6])), false).is_err());
        // iCub-like: a tensor of 1e-35 noise on a 1.3 kg link is a point mass
        let noise = check(Some(&desc(1.3, [0.0, 0.0, 2.4e-35, 0.0, 0.0, 0.0])), false).unwrap();
        assert!(noise.warnings.iter().any(|w| w.starts_with("point mass")));
    }

    #[test]
    fn strict_refuses_every_questionable_inertia() {
        for (m, i) in [
            (0.01, [0.0; 6]),
            (1.0, [0.0, 0.0, 0.0, 1.0, 0.0, 1.0]),
            (1.0, [0.01, 0.0, 0.0, 0.01, 0.0, 0.03]),
            (0.0, [1e-7, 0.0, 0.0, 1e-7, 0.0, 1e-7]),
            (1.0, [1.0, 0.0, 0.0, 1.0, 0.0, -2.2e-22]),
        ] {
            assert!(check(Some(&desc(m, i)), true).is_err(), "{m} {i:?}");
            assert!(check(Some(&desc(m, i)), false).is_ok(), "{m} {i:?}");
        }
    }
}
