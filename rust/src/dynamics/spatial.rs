//! Spatial algebra (Featherstone), Pinocchio's conventions: spatial vectors are
//! [linear; angular], motions are expressed at the frame origin, a placement `Se3 { rot, trans }`
//! maps coordinates of the child frame to the parent frame (x_parent = R x_child + p).

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// 3-vector.
pub type V3 = Vector3<f64>;
/// 3×3 matrix.
pub type M3 = Matrix3<f64>;

/// The skew matrix [v]× with [v]× w = v × w.
#[inline]
pub fn skew(v: &V3) -> M3 {
    M3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// exp of SO(3): the rotation of the rotation vector `w` [rad] (axis · angle).
#[inline]
pub fn exp3(w: &V3) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(*w)
}

/// log of SO(3): the rotation vector of `r`. θ = atan2(|w|, (tr R − 1)/2) with
/// w = vee(R − Rᵀ)/2 = sin θ · axis, robust near the identity (where acos is not); exact up to
/// θ → π, where the axis is ill-defined (the errors met in control are far from it).
pub fn log3(r: &M3) -> V3 {
    let w = V3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    ) * 0.5;
    let s = w.norm();
    let c = ((r.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    let theta = s.atan2(c);
    if s < 1e-12 {
        w * (1.0 + theta * theta / 6.0)
    } else {
        w * (theta / s)
    }
}

/// A rigid placement: rotation and translation of a child frame in its parent frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Se3 {
    /// Rotation R (child axes in parent coordinates).
    pub rot: M3,
    /// Translation p of the child origin in parent coordinates [m].
    pub trans: V3,
}

impl Default for Se3 {
    fn default() -> Self {
        Self::identity()
    }
}

impl Se3 {
    /// The identity placement.
    pub fn identity() -> Self {
        Self {
            rot: M3::identity(),
            trans: V3::zeros(),
        }
    }

    /// From a URDF origin: translation and roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)).
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        let rot = *UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2])
            .to_rotation_matrix()
            .matrix();
        Self {
            rot,
            trans: V3::new(xyz[0], xyz[1], xyz[2]),
        }
    }

    /// `self * other`: the placement of other's child frame in self's parent frame.
    #[inline]
    pub fn compose(&self, other: &Se3) -> Se3 {
        Se3 {
            rot: self.rot * other.rot,
            trans: self.trans + self.rot * other.trans,
        }
    }

    /// The inverse placement.
    #[inline]
    pub fn inverse(&self) -> Se3 {
        let rt = self.rot.transpose();
        Se3 {
            rot: rt,
            trans: -(rt * self.trans),
        }
    }

    /// `self⁻¹ * other`.
    #[inline]
    pub fn inv_compose(&self, other: &Se3) -> Se3 {
        let rt = self.rot.transpose();
        Se3 {
            rot: rt * other.rot,
            trans: rt * (other.trans - self.trans),
        }
    }

    /// A point of the child frame in parent coordinates.
    #[inline]
    pub fn act_point(&self, p: &V3) -> V3 {
        self.rot * p + self.trans
    }

    /// A motion expressed in the child frame, expressed in the parent frame.
    #[inline]
    pub fn act_motion(&self, m: &Motion) -> Motion {
        let ang = self.rot * m.ang;
        Motion {
            lin: self.rot * m.lin + self.trans.cross(&ang),
            ang,
        }
    }

    /// A motion expressed in the parent frame, expressed in the child frame.
    #[inline]
    pub fn inv_act_motion(&self, m: &Motion) -> Motion {
        let rt = self.rot.transpose();
        Motion {
            lin: rt * (m.lin - self.trans.cross(&m.ang)),
            ang: rt * m.ang,
        }
    }

    /// A force expressed in the child frame, expressed in the parent frame.
    #[inline]
    pub fn act_force(&self, f: &Force) -> Force {
        let lin = self.rot * f.lin;
        Force {
            lin,
            ang: self.rot * f.ang + self.trans.cross(&lin),
        }
    }

    /// A force expressed in the parent frame, expressed in the child frame.
    #[inline]
    pub fn inv_act_force(&self, f: &Force) -> Force {
        let rt = self.rot.transpose();
        Force {
            lin: rt * f.lin,
            ang: rt * (f.ang - self.trans.cross(&f.lin)),
        }
    }

    /// A rigid-body inertia expressed in the child frame, expressed in the parent frame.
    #[inline]
    pub fn act_inertia(&self, y: &Inertia) -> Inertia {
        Inertia {
            mass: y.mass,
            com: self.act_point(&y.com),
            inertia_com: self.rot * y.inertia_com * self.rot.transpose(),
        }
    }

    /// Row-major 4×4 homogeneous matrix.
    pub fn to_homogeneous(&self) -> [f64; 16] {
        let (r, p) = (&self.rot, &self.trans);
        [
            r[(0, 0)],
            r[(0, 1)],
            r[(0, 2)],
            p.x,
            r[(1, 0)],
            r[(1, 1)],
            r[(1, 2)],
            p.y,
            r[(2, 0)],
            r[(2, 1)],
            r[(2, 2)],
            p.z,
            0.0,
            0.0,
            0.0,
            1.0,
        ] // fmt: skip
    }
}

/// A spatial motion (twist or spatial acceleration) [linear; angular].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motion {
    /// Linear part (velocity of the point at the frame origin) [m/s].
    pub lin: V3,
    /// Angular part [rad/s].
    pub ang: V3,
}

impl Motion {
    /// The zero motion.
    pub fn zero() -> Self {
        Self::default()
    }

    /// From [linear; angular] components.
    pub fn new(lin: V3, ang: V3) -> Self {
        Self { lin, ang }
    }

    /// Motion cross product `self ×ₘ m`.
    #[inline]
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            lin: self.ang.cross(&m.lin) + self.lin.cross(&m.ang),
            ang: self.ang.cross(&m.ang),
        }
    }

    /// Force cross product `self ×* f`.
    #[inline]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            lin: self.ang.cross(&f.lin),
            ang: self.ang.cross(&f.ang) + self.lin.cross(&f.lin),
        }
    }

    /// Power pairing ⟨self, f⟩.
    #[inline]
    pub fn dot(&self, f: &Force) -> f64 {
        self.lin.dot(&f.lin) + self.ang.dot(&f.ang)
    }

    /// `self · s`.
    #[inline]
    pub fn scale(&self, s: f64) -> Motion {
        Motion {
            lin: self.lin * s,
            ang: self.ang * s,
        }
    }

    /// Components as [lin; ang].
    pub fn to_array(&self) -> [f64; 6] {
        [
            self.lin.x, self.lin.y, self.lin.z, self.ang.x, self.ang.y, self.ang.z,
        ]
    }

    /// From [lin; ang] components.
    pub fn from_slice(v: &[f64]) -> Motion {
        Motion {
            lin: V3::new(v[0], v[1], v[2]),
            ang: V3::new(v[3], v[4], v[5]),
        }
    }
}

impl std::ops::Add for Motion {
    type Output = Motion;
    #[inline]
    fn add(self, o: Motion) -> Motion {
        Motion {
            lin: self.lin + o.lin,
            ang: self.ang + o.ang,
        }
    }
}

impl std::ops::Sub for Motion {
    type Output = Motion;
    #[inline]
    fn sub(self, o: Motion) -> Motion {
        Motion {
            lin: self.lin - o.lin,
            ang: self.ang - o.ang,
        }
    }
}

/// A spatial force (wrench or momentum) [force; torque].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Force {
    /// Linear part: force [N] (or linear momentum).
    pub lin: V3,
    /// Angular part: torque about the frame origin [N·m] (or angular momentum).
    pub ang: V3,
}

impl Force {
    /// The zero force.
    pub fn zero() -> Self {
        Self::default()
    }

    /// Components as [lin; ang].
    pub fn to_array(&self) -> [f64; 6] {
        [
            self.lin.x, self.lin.y, self.lin.z, self.ang.x, self.ang.y, self.ang.z,
        ]
    }

    /// From [lin; ang] components.
    pub fn from_slice(v: &[f64]) -> Force {
        Force {
            lin: V3::new(v[0], v[1], v[2]),
            ang: V3::new(v[3], v[4], v[5]),
        }
    }

    /// `self · s`.
    #[inline]
    pub fn scale(&self, s: f64) -> Force {
        Force {
            lin: self.lin * s,
            ang: self.ang * s,
        }
    }
}

impl std::ops::Add for Force {
    type Output = Force;
    #[inline]
    fn add(self, o: Force) -> Force {
        Force {
            lin: self.lin + o.lin,
            ang: self.ang + o.ang,
        }
    }
}

impl std::ops::Sub for Force {
    type Output = Force;
    #[inline]
    fn sub(self, o: Force) -> Force {
        Force {
            lin: self.lin - o.lin,
            ang: self.ang - o.ang,
        }
    }
}

impl std::ops::AddAssign for Force {
    #[inline]
    fn add_assign(&mut self, o: Force) {
        self.lin += o.lin;
        self.ang += o.ang;
    }
}

impl std::ops::SubAssign for Force {
    #[inline]
    fn sub_assign(&mut self, o: Force) {
        self.lin -= o.lin;
        self.ang -= o.ang;
    }
}

/// A rigid-body inertia: mass, centre of mass and rotational inertia about the COM.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia {
    /// Mass [kg].
    pub mass: f64,
    /// Centre of mass in the body frame [m].
    pub com: V3,
    /// Rotational inertia about the COM, body axes [kg·m²].
    pub inertia_com: M3,
}

impl Default for Inertia {
    fn default() -> Self {
        Self::zero()
    }
}

impl Inertia {
    /// No mass.
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            com: V3::zeros(),
            inertia_com: M3::zeros(),
        }
    }

    /// The momentum `I m` of a body moving with `m`.
    #[inline]
    pub fn mul_motion(&self, m: &Motion) -> Force {
        let lin = (m.lin - self.com.cross(&m.ang)) * self.mass;
        Force {
            lin,
            ang: self.inertia_com * m.ang + self.com.cross(&lin),
        }
    }

    /// The inertia of two bodies rigidly joined (same frame).
    pub fn add(&self, o: &Inertia) -> Inertia {
        let mass = self.mass + o.mass;
        if mass <= 0.0 {
            return Inertia {
                mass: 0.0,
                com: V3::zeros(),
                inertia_com: self.inertia_com + o.inertia_com,
            };
        }
        let com = (self.com * self.mass + o.com * o.mass) / mass;
        let shift = |m: f64, d: V3| {
            if m == 0.0 {
                // A massless part adds no parallel-axis term, however far away it sits.
                return M3::zeros();
            }
            let s = skew(&d);
            -(s * s) * m
        };
        Inertia {
            mass,
            com,
            inertia_com: self.inertia_com
                + shift(self.mass, self.com - com)
                + o.inertia_com
                + shift(o.mass, o.com - com),
        }
    }

    /// As an articulated-body inertia (6×6 blocks).
    pub fn to_articulated(&self) -> ArticulatedInertia {
        let c = skew(&self.com);
        let m = self.mass;
        ArticulatedInertia {
            a: M3::identity() * m,
            b: -c * m,
            d: self.inertia_com - c * c * m,
        }
    }
}

/// A rigid-body inertia about the frame origin: mass m, first moment h = m c and rotational
/// inertia I_o about the origin. Sums are plain additions, which makes it the representation
/// of composite (subtree) inertias.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OriginInertia {
    /// Mass [kg].
    pub mass: f64,
    /// First moment of mass m c [kg·m].
    pub h: V3,
    /// Rotational inertia about the frame origin [kg·m²].
    pub io: M3,
}

impl Default for OriginInertia {
    fn default() -> Self {
        Self {
            mass: 0.0,
            h: V3::zeros(),
            io: M3::zeros(),
        }
    }
}

/// `[a]×[b]× + [b]×[a]× = a bᵀ + b aᵀ − 2 (a·b) I`.
#[inline]
fn sym_cross(a: &V3, b: &V3) -> M3 {
    a * b.transpose() + b * a.transpose() - M3::identity() * (2.0 * a.dot(b))
}

impl From<&Inertia> for OriginInertia {
    fn from(y: &Inertia) -> Self {
        let c = &y.com;
        // I_o = I_c − m [c]×² = I_c + m (|c|² I − c cᵀ)
        let io = y.inertia_com + (M3::identity() * c.norm_squared() - c * c.transpose()) * y.mass;
        Self {
            mass: y.mass,
            h: c * y.mass,
            io,
        }
    }
}

impl OriginInertia {
    /// The momentum of a body moving with `m`: f = m v − h × ω, n = I_o ω + h × v.
    #[inline]
    pub fn mul_motion(&self, m: &Motion) -> Force {
        Force {
            lin: m.lin * self.mass - self.h.cross(&m.ang),
            ang: self.io * m.ang + self.h.cross(&m.lin),
        }
    }

    /// `self += other` (same frame).
    #[inline]
    pub fn add_assign(&mut self, o: &OriginInertia) {
        self.mass += o.mass;
        self.h += o.h;
        self.io += o.io;
    }

    /// Expressed in the parent frame of `x` (child → parent).
    #[inline]
    pub fn transformed(&self, x: &Se3) -> OriginInertia {
        let r = &x.rot;
        let p = &x.trans;
        let hr = r * self.h;
        let rio = r * self.io * r.transpose();
        // I_o' = R I_o Rᵀ − ([h_r]×[p]× + [p]×[h_r]×) − m [p]×²
        let pp = M3::identity() * p.norm_squared() - p * p.transpose();
        OriginInertia {
            mass: self.mass,
            h: hr + p * self.mass,
            io: rio - sym_cross(&hr, p) + pp * self.mass,
        }
    }

    /// Centre of mass [m] (origin when massless).
    pub fn com(&self) -> V3 {
        if self.mass > 0.0 {
            self.h / self.mass
        } else {
            V3::zeros()
        }
    }
}

/// R S Rᵀ for a symmetric S, computing one triangle.
#[inline]
fn sym_rotate(r: &M3, s: &M3) -> M3 {
    let t = r * s;
    let mut out = M3::zeros();
    for i in 0..3 {
        for j in i..3 {
            let v = t[(i, 0)] * r[(j, 0)] + t[(i, 1)] * r[(j, 1)] + t[(i, 2)] * r[(j, 2)];
            out[(i, j)] = v;
            out[(j, i)] = v;
        }
    }
    out
}

/// M [p]×: row i is (row_i(M) × p)ᵀ.
#[inline]
fn times_skew(m: &M3, p: &V3) -> M3 {
    let mut out = M3::zeros();
    for i in 0..3 {
        let row = V3::new(m[(i, 0)], m[(i, 1)], m[(i, 2)]);
        let c = row.cross(p);
        out[(i, 0)] = c.x;
        out[(i, 1)] = c.y;
        out[(i, 2)] = c.z;
    }
    out
}

/// [p]× M: column j is p × column_j(M).
#[inline]
fn skew_times(p: &V3, m: &M3) -> M3 {
    let mut out = M3::zeros();
    for j in 0..3 {
        let col = V3::new(m[(0, j)], m[(1, j)], m[(2, j)]);
        let c = p.cross(&col);
        out[(0, j)] = c.x;
        out[(1, j)] = c.y;
        out[(2, j)] = c.z;
    }
    out
}

/// A general symmetric 6×6 spatial inertia in blocks [[A, B], [Bᵀ, D]] acting on
/// [linear; angular] motions: f = A v + B ω, n = Bᵀ v + D ω.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArticulatedInertia {
    /// Linear–linear block (symmetric).
    pub a: M3,
    /// Linear–angular block.
    pub b: M3,
    /// Angular–angular block (symmetric).
    pub d: M3,
}

impl Default for ArticulatedInertia {
    fn default() -> Self {
        Self {
            a: M3::zeros(),
            b: M3::zeros(),
            d: M3::zeros(),
        }
    }
}

impl ArticulatedInertia {
    /// `I m`.
    #[inline]
    pub fn mul_motion(&self, m: &Motion) -> Force {
        Force {
            lin: self.a * m.lin + self.b * m.ang,
            ang: self.b.transpose() * m.lin + self.d * m.ang,
        }
    }

    /// `self − u uᵀ / d` for a spatial force column u (rank-one update of ABA).
    #[inline]
    pub fn sub_outer(&self, u: &Force, inv_d: f64) -> ArticulatedInertia {
        let (ul, ua) = (u.lin * inv_d, u.ang * inv_d);
        ArticulatedInertia {
            a: self.a - ul * u.lin.transpose(),
            b: self.b - ul * u.ang.transpose(),
            d: self.d - ua * u.ang.transpose(),
        }
    }

    /// `self += other`.
    #[inline]
    pub fn add_assign(&mut self, o: &ArticulatedInertia) {
        self.a += o.a;
        self.b += o.b;
        self.d += o.d;
    }

    /// Expressed in the parent frame of `x` (child → parent): X* I X⁻¹.
    ///
    /// With A', B', D' the rotated blocks and P = [p]×: A = A', B = B' − A'P,
    /// D = D' + P B' + (P B')ᵀ − P A' P. Products with P are taken row by row as cross products.
    #[inline]
    pub fn transformed(&self, x: &Se3) -> ArticulatedInertia {
        let r = &x.rot;
        let rt = r.transpose();
        let a = sym_rotate(r, &self.a);
        let b = r * self.b * rt;
        let d = sym_rotate(r, &self.d);
        let p = &x.trans;
        let ap = times_skew(&a, p); // A'P
        let pb = skew_times(p, &b); // P B'
        let pap = skew_times(p, &ap); // P A' P
        let mut d_new = d + pb + pb.transpose() - pap;
        // Keep the blocks exactly symmetric.
        d_new = (d_new + d_new.transpose()) * 0.5;
        ArticulatedInertia {
            a,
            b: b - ap,
            d: d_new,
        }
    }

    /// As a row-major 6×6 matrix.
    pub fn to_matrix(&self) -> [[f64; 6]; 6] {
        let mut m = [[0.0; 6]; 6];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] = self.a[(i, j)];
                m[i][j + 3] = self.b[(i, j)];
                m[i + 3][j] = self.b[(j, i)];
                m[i + 3][j + 3] = self.d[(i, j)];
            }
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn placement() -> Se3 {
        Se3::from_xyz_rpy([0.3, -0.2, 0.5], [0.4, -0.7, 1.1])
    }

    #[test]
    fn motion_and_force_transforms_preserve_power() {
        let x = placement();
        let m = Motion::new(V3::new(1.0, 2.0, -0.5), V3::new(0.3, -0.1, 0.7));
        let f = Force {
            lin: V3::new(-2.0, 0.5, 1.0),
            ang: V3::new(0.2, 0.4, -0.3),
        };
        assert!((x.act_motion(&m).dot(&x.act_force(&f)) - m.dot(&f)).abs() < 1e-12);
        let back = x.inv_act_motion(&x.act_motion(&m));
        assert!((back.lin - m.lin).norm() < 1e-12 && (back.ang - m.ang).norm() < 1e-12);
        let fb = x.inv_act_force(&x.act_force(&f));
        assert!((fb.lin - f.lin).norm() < 1e-12 && (fb.ang - f.ang).norm() < 1e-12);
    }

    #[test]
    fn inertia_transform_commutes_with_momentum() {
        let x = placement();
        let y = Inertia {
            mass: 2.0,
            com: V3::new(0.1, 0.0, -0.2),
            inertia_com: M3::new(0.3, 0.01, 0.0, 0.01, 0.2, 0.02, 0.0, 0.02, 0.25),
        };
        let m = Motion::new(V3::new(1.0, 2.0, -0.5), V3::new(0.3, -0.1, 0.7));
        let direct = x.act_force(&y.mul_motion(&m));
        let moved = x.act_inertia(&y).mul_motion(&x.act_motion(&m));
        assert!((direct.lin - moved.lin).norm() < 1e-12 && (direct.ang - moved.ang).norm() < 1e-12);
        let art = y
            .to_articulated()
            .transformed(&x)
            .mul_motion(&x.act_motion(&m));
        assert!((direct.lin - art.lin).norm() < 1e-12 && (direct.ang - art.ang).norm() < 1e-12);
    }

    #[test]
    fn origin_inertia_transforms_like_the_rigid_inertia() {
        let x = placement();
        let y = Inertia {
            mass: 2.0,
            com: V3::new(0.1, 0.0, -0.2),
            inertia_com: M3::new(0.3, 0.01, 0.0, 0.01, 0.2, 0.02, 0.0, 0.02, 0.25),
        };
        let m = Motion::new(V3::new(1.0, 2.0, -0.5), V3::new(0.3, -0.1, 0.7));
        let direct = x.act_inertia(&y).mul_motion(&m);
        let origin = OriginInertia::from(&y).transformed(&x).mul_motion(&m);
        assert!(
            (direct.lin - origin.lin).norm() < 1e-12 && (direct.ang - origin.ang).norm() < 1e-12
        );
    }

    #[test]
    fn joined_inertias_give_the_summed_momentum() {
        let y1 = Inertia {
            mass: 1.0,
            com: V3::new(0.1, 0.2, 0.0),
            inertia_com: M3::identity() * 0.1,
        };
        let y2 = Inertia {
            mass: 3.0,
            com: V3::new(-0.3, 0.0, 0.4),
            inertia_com: M3::identity() * 0.2,
        };
        let m = Motion::new(V3::new(0.5, -1.0, 0.2), V3::new(1.0, 0.3, -0.6));
        let sum = y1.mul_motion(&m) + y2.mul_motion(&m);
        let joined = y1.add(&y2).mul_motion(&m);
        assert!((sum.lin - joined.lin).norm() < 1e-12 && (sum.ang - joined.ang).norm() < 1e-12);
    }
}
