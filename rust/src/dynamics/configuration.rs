//! The configuration manifold: checking, neutral, random, integrate and difference.
//!
//! Free flyer: SE(3) with q = [p, quaternion xyzw]; integrate is q ⊕ v = M(q) · exp6(v) and
//! difference is log6(M(q0)⁻¹ M(q1)), as in Pinocchio. Continuous joints: q = (cos θ, sin θ).
//! Unit-norm rule: a quaternion or (cos, sin) pair whose norm is within 1e-6 of 1 is used as
//! given after normalization; anything farther is refused (it is almost surely a bug).

use nalgebra::{Quaternion, UnitQuaternion};

use super::model::{JointKind, Model};
use super::spatial::{exp3, skew, M3, V3};
use crate::error::Result;
use crate::invalid;

/// Tolerance of the unit-norm rule.
pub const UNIT_NORM_TOLERANCE: f64 = 1e-6;

/// Checks `q` (finite, unit quaternions and cos/sin pairs) without allocating.
pub fn validate_configuration(model: &Model, q: &[f64], name: &str) -> Result<()> {
    if q.len() != model.nq {
        return Err(invalid!(
            "{name} must have nq = {} entries, got {}",
            model.nq,
            q.len()
        ));
    }
    if let Some(i) = q.iter().position(|x| !x.is_finite()) {
        return Err(invalid!("{name}[{i}] = {} is not finite", q[i]));
    }
    for b in &model.bodies {
        let (range, what) = match b.kind {
            JointKind::FreeFlyer => (b.idx_q + 3..b.idx_q + 7, "quaternion"),
            JointKind::RevoluteUnbounded { .. } => (b.idx_q..b.idx_q + 2, "(cos, sin) pair"),
            _ => continue,
        };
        let norm = q[range.clone()].iter().map(|x| x * x).sum::<f64>().sqrt();
        if (norm - 1.0).abs() > UNIT_NORM_TOLERANCE {
            return Err(invalid!(
                "{name}: the {what} of joint {:?} (q[{}..{}]) has norm {norm:.9}, not 1 (within {UNIT_NORM_TOLERANCE:e})",
                b.joint_name,
                range.start,
                range.end
            ));
        }
    }
    Ok(())
}

/// Checks `q` (finite, unit quaternions and cos/sin pairs) and returns it normalized.
pub fn checked_configuration(model: &Model, q: &[f64], name: &str) -> Result<Vec<f64>> {
    validate_configuration(model, q, name)?;
    let mut out = q.to_vec();
    for b in &model.bodies {
        let range = match b.kind {
            JointKind::FreeFlyer => b.idx_q + 3..b.idx_q + 7,
            JointKind::RevoluteUnbounded { .. } => b.idx_q..b.idx_q + 2,
            _ => continue,
        };
        let norm = out[range.clone()].iter().map(|x| x * x).sum::<f64>().sqrt();
        for x in &mut out[range] {
            *x /= norm;
        }
    }
    Ok(out)
}

/// The neutral configuration: zeros, identity quaternion, (cos, sin) = (1, 0).
pub fn neutral(model: &Model) -> Vec<f64> {
    let mut q = vec![0.0; model.nq];
    for b in &model.bodies {
        match b.kind {
            JointKind::FreeFlyer => q[b.idx_q + 6] = 1.0,
            JointKind::RevoluteUnbounded { .. } => q[b.idx_q] = 1.0,
            _ => {}
        }
    }
    q
}

/// A small deterministic generator (SplitMix64) for `random_configuration`.
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// Seeded generator.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(f64::MIN_POSITIVE);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// A random configuration: joints uniform within their limits (±π when unlimited), the free
/// flyer at a position uniform in [−1, 1]³ with a uniformly random orientation.
pub fn random_configuration(model: &Model, rng: &mut SplitMix64) -> Vec<f64> {
    let mut q = neutral(model);
    for b in &model.bodies {
        let i = b.idx_q;
        match b.kind {
            JointKind::FreeFlyer => {
                for k in 0..3 {
                    q[i + k] = 2.0 * rng.uniform() - 1.0;
                }
                let quat: Vec<f64> = (0..4).map(|_| rng.normal()).collect();
                let norm = quat.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-300);
                for k in 0..4 {
                    q[i + 3 + k] = quat[k] / norm;
                }
            }
            JointKind::RevoluteUnbounded { .. } => {
                let theta = std::f64::consts::PI * (2.0 * rng.uniform() - 1.0);
                q[i] = theta.cos();
                q[i + 1] = theta.sin();
            }
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => {
                let (lo, hi) = if b.lower.is_finite()
                    && b.upper.is_finite()
                    && (b.upper - b.lower).is_finite()
                {
                    (b.lower, b.upper)
                } else {
                    (-std::f64::consts::PI, std::f64::consts::PI)
                };
                q[i] = lo + (hi - lo) * rng.uniform();
            }
        }
    }
    q
}

/// The left Jacobian V(ω) of SE(3): exp6([v; ω]) = (exp3(ω), V(ω) v).
fn se3_v(w: &V3) -> M3 {
    let theta2 = w.norm_squared();
    let k = skew(w);
    let (a, b) = if theta2 < 1e-8 {
        (0.5 - theta2 / 24.0, 1.0 / 6.0 - theta2 / 120.0)
    } else {
        let theta = theta2.sqrt();
        (
            (1.0 - theta.cos()) / theta2,
            (theta - theta.sin()) / (theta2 * theta),
        )
    };
    M3::identity() + k * a + k * k * b
}

/// V(ω)⁻¹.
fn se3_v_inv(w: &V3) -> M3 {
    let theta2 = w.norm_squared();
    let k = skew(w);
    let c = if theta2 < 1e-8 {
        1.0 / 12.0 + theta2 / 720.0
    } else {
        let theta = theta2.sqrt();
        (1.0 - theta * theta.sin() / (2.0 * (1.0 - theta.cos()))) / theta2
    };
    M3::identity() - k * 0.5 + k * k * c
}

/// q ⊕ (v · dt), written into `out` (nq). `q` must be checked.
pub fn integrate(model: &Model, q: &[f64], v: &[f64], dt: f64, out: &mut [f64]) {
    out.copy_from_slice(q);
    for b in &model.bodies {
        let (iq, iv) = (b.idx_q, b.idx_v);
        match b.kind {
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => {
                out[iq] = q[iq] + v[iv] * dt
            }
            JointKind::RevoluteUnbounded { .. } => {
                let (s, c) = (v[iv] * dt).sin_cos();
                let (c0, s0) = (q[iq], q[iq + 1]);
                let (c1, s1) = (c0 * c - s0 * s, s0 * c + c0 * s);
                let n = (c1 * c1 + s1 * s1).sqrt();
                out[iq] = c1 / n;
                out[iq + 1] = s1 / n;
            }
            JointKind::FreeFlyer => {
                let lin = V3::new(v[iv], v[iv + 1], v[iv + 2]) * dt;
                let ang = V3::new(v[iv + 3], v[iv + 4], v[iv + 5]) * dt;
                let quat = UnitQuaternion::new_normalize(Quaternion::new(
                    q[iq + 6],
                    q[iq + 3],
                    q[iq + 4],
                    q[iq + 5],
                ));
                let p = V3::new(q[iq], q[iq + 1], q[iq + 2]) + quat * (se3_v(&ang) * lin);
                let quat1 = quat * exp3(&ang);
                let c = quat1.quaternion().coords; // (x, y, z, w)
                out[iq..iq + 3].copy_from_slice(p.as_slice());
                out[iq + 3..iq + 7].copy_from_slice(&[c.x, c.y, c.z, c.w]);
            }
        }
    }
}

/// The tangent vector v (nv) with q0 ⊕ v = q1, into `out`. Both must be checked.
pub fn difference(model: &Model, q0: &[f64], q1: &[f64], out: &mut [f64]) {
    for b in &model.bodies {
        let (iq, iv) = (b.idx_q, b.idx_v);
        match b.kind {
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => out[iv] = q1[iq] - q0[iq],
            JointKind::RevoluteUnbounded { .. } => {
                let (c0, s0, c1, s1) = (q0[iq], q0[iq + 1], q1[iq], q1[iq + 1]);
                out[iv] = (c0 * s1 - s0 * c1).atan2(c0 * c1 + s0 * s1);
            }
            JointKind::FreeFlyer => {
                let r0 = UnitQuaternion::new_normalize(Quaternion::new(
                    q0[iq + 6],
                    q0[iq + 3],
                    q0[iq + 4],
                    q0[iq + 5],
                ));
                let r1 = UnitQuaternion::new_normalize(Quaternion::new(
                    q1[iq + 6],
                    q1[iq + 3],
                    q1[iq + 4],
                    q1[iq + 5],
                ));
                let rel = r0.inverse() * r1;
                let dp = r0.inverse()
                    * (V3::new(q1[iq], q1[iq + 1], q1[iq + 2])
                        - V3::new(q0[iq], q0[iq + 1], q0[iq + 2]));
                let w = rel.scaled_axis();
                let lin = se3_v_inv(&w) * dp;
                out[iv..iv + 3].copy_from_slice(lin.as_slice());
                out[iv + 3..iv + 6].copy_from_slice(w.as_slice());
            }
        }
    }
}
