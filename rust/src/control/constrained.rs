//! The controller's problem with its inequalities: when the equality-constrained solution
//! (v̇*, f*) — the tasks' least squares with the stance soles fixed, and the split of its
//! reaction over the feet — breaks a contact wrench cone or an effort limit, the controller
//! solves
//!
//! ```text
//! min_{v̇, f}  Σ_t w_t ‖J_t v̇ + J̇_t v − a_t‖² + ε‖v̇‖² + w_f ‖f − f*‖²_W
//! s.t.  J_c v̇ = −J̇_c v − k_c J_c v                    (stance soles fixed)
//!       A_g v̇ + Ȧ_g v = Σ_i X_iᵀ f_i + M g              (centroidal Newton–Euler: the base rows)
//!       C_i f_i ≤ 0                                      (each sole's contact wrench cone)
//!       −τ_max ≤ M_a v̇ + b_a − J_aᵀ f ≤ τ_max          (the effort limits)
//! ```
//!
//! over the stance wrenches f_i ([force; moment about the sole centre], world axes) as well.
//! (v̇*, f*) satisfies the equalities and minimises the cost on them (the f term vanishes
//! there), so with x = x* + Z y, Z a basis of the equalities' null space, the problem is
//! `min ½ yᵀ (Zᵀ H Z) y` under the inequalities moved by x*: y = 0 when none binds, and the
//! solution is today's to the solver's tolerance by construction. Z comes from Gauss–Jordan
//! elimination (each row pivoting on its largest free entry) of the (6k + 6) equality rows
//! (k stance feet), so y has
//! nv − 6 entries — as many as the robot has joints; the QP is solved by [`super::qp`]
//! (Goldfarb–Idnani, warm-started from the previous tick's active set). W scales forces by
//! 1/(M g) and moments by 1/(M g ℓ), ℓ the sole's half-length.
//!
//! Matrices are row-major slices for the solver and faer matrices for the products; the
//! workspace is sized once, so a tick allocates nothing.

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};

use crate::dynamics::spatial::{Force, M3, V3};

use super::qp::{Problem, Qp, QpError};
use super::wrench::{wrench_cone, CONE_ROWS};

/// One stance sole in the problem.
#[derive(Debug, Clone, Copy)]
pub struct StanceSole<'a> {
    /// Its frame Jacobian (6 × nv, row-major, world-aligned at the sole centre).
    pub jacobian: &'a [f64],
    /// Sole centre [m].
    pub position: V3,
    /// Sole orientation.
    pub rotation: M3,
    /// (half-length, half-width) [m].
    pub half: [f64; 2],
    /// The wrench of the equality-constrained solution f*_i.
    pub wrench: Force,
}

/// What the equality-constrained solution left to be corrected.
#[derive(Debug, Clone, Copy)]
pub struct Linearisation<'a> {
    /// The task Hessian H (nv × nv, with ε).
    pub hessian: faer::MatRef<'a, f64>,
    /// The centroidal map A_g (6 × nv, row-major).
    pub ag: &'a [f64],
    /// COM [m].
    pub com: V3,
    /// The joint-space inertia M (nv × nv, row-major).
    pub mass_matrix: &'a [f64],
    /// v̇* (nv).
    pub acceleration: &'a [f64],
    /// τ* (nv − 6) [N·m].
    pub torque: &'a [f64],
}

/// Settings of the problem.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits<'a> {
    /// Friction pyramid half-width μ per tangent axis.
    pub friction: f64,
    /// Effort limits (nv − 6), ∞ for none [N·m or N].
    pub effort: &'a [f64],
    /// w_f.
    pub force_weight: f64,
    /// M g [N].
    pub weight: f64,
    /// Keep the effort limits (else the cones only).
    pub torques: bool,
}

/// The result: v̇ (in the workspace) and the stance wrenches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corrected {
    /// Active inequality rows.
    pub active: usize,
    /// Solver iterations.
    pub iterations: usize,
    /// The wrenches, in the order of the stance soles given.
    pub wrenches: [Force; 2],
}

/// Most stance soles.
const MAX_FEET: usize = 2;

/// The workspace.
#[derive(Clone)]
pub struct ConstrainedSolve {
    nv: usize,
    /// Equality rows E ((6k + 6) × n, row-major, n = nv + 6k), reduced in place.
    eq: Vec<f64>,
    pivots: Vec<usize>,
    free: Vec<usize>,
    is_pivot: Vec<bool>,
    /// Z (n × m, row-major).
    z: Vec<f64>,
    /// H Z over the v̇ rows (nv × m).
    hz: Mat<f64>,
    /// Zᵀ H Z (m × m).
    hr: Mat<f64>,
    /// M_a Z_v (na × m, row-major).
    maz: Vec<f64>,
    /// The pivot columns among the v̇ ones (p of them, ascending): Z_v's only rows that are
    /// not rows of the identity.
    v_pivots: Vec<usize>,
    /// Those rows of Z, D (p × m, row-major).
    d: Vec<f64>,
    /// The columns of H at the v̇ pivots (nv × p).
    h_p: Mat<f64>,
    /// The columns of M_a at the v̇ pivots (na × p, row-major).
    ma_p: Vec<f64>,
    /// (H Z)'s rows at the v̇ pivots (p × m, row-major).
    hz_p: Vec<f64>,
    /// The weighted wrench rows of Z that are not identity rows (≤ 6k × m, row-major).
    zf: Vec<f64>,
    hessian: Vec<f64>,
    gradient: Vec<f64>,
    rows: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// The solution v̇ (nv).
    pub acceleration: Vec<f64>,
    qp: Qp,
    /// Rows of the last problem solved (0: none yet).
    last_rows: usize,
}

impl ConstrainedSolve {
    /// A workspace for a model of `nv` velocities.
    pub fn new(nv: usize) -> Self {
        let na = nv - 6;
        let n_max = nv + 6 * MAX_FEET;
        let ne_max = 6 * MAX_FEET + 6;
        let mi_max = CONE_ROWS * MAX_FEET + na;
        Self {
            nv,
            eq: vec![0.0; ne_max * n_max],
            pivots: vec![0; ne_max],
            free: vec![0; n_max],
            is_pivot: vec![false; n_max],
            z: vec![0.0; n_max * na],
            hz: Mat::zeros(nv, na),
            hr: Mat::zeros(na, na),
            maz: vec![0.0; na * na],
            v_pivots: Vec::with_capacity(ne_max),
            d: vec![0.0; ne_max * na],
            h_p: Mat::zeros(nv, ne_max),
            ma_p: vec![0.0; na * ne_max],
            hz_p: vec![0.0; ne_max * na],
            zf: vec![0.0; 6 * MAX_FEET * na],
            hessian: vec![0.0; na * na],
            gradient: vec![0.0; na],
            rows: vec![0.0; mi_max * na],
            lower: vec![0.0; mi_max],
            upper: vec![0.0; mi_max],
            acceleration: vec![0.0; nv],
            qp: Qp::new(na, mi_max),
            last_rows: 0,
        }
    }

    /// The reduced QP of the last solve (min ½ yᵀ H y s.t. l ≤ A y ≤ u, y of nv − 6 entries),
    /// for inspection and benchmarks; `None` before the first.
    pub fn last_problem(&self) -> Option<Problem<'_>> {
        let (na, mi) = (self.nv - 6, self.last_rows);
        (mi > 0).then(|| {
            Problem::inequalities(
                na,
                &self.hessian,
                &self.gradient,
                &self.rows[..mi * na],
                &self.lower[..mi],
                &self.upper[..mi],
            )
        })
    }

    /// Forgets the previous active set.
    pub fn forget(&mut self) {
        self.qp.forget();
    }

    /// Solves the problem for the stance `soles` (one or two) around `lin`; v̇ into
    /// [`Self::acceleration`].
    pub fn solve(
        &mut self,
        soles: &[StanceSole<'_>],
        lin: &Linearisation<'_>,
        limits: &Limits<'_>,
    ) -> Result<Corrected, QpError> {
        let nv = self.nv;
        let na = nv - 6;
        let k = soles.len();
        if k == 0 || k > MAX_FEET {
            return Err(QpError::Shape("one or two stance soles"));
        }
        let n = nv + 6 * k;
        let ne = 6 * k + 6;
        self.equalities(soles, lin, n);
        self.null_space(n, ne)?;
        self.reduced_hessian(soles, lin, limits, n, k);
        let mi = self.inequality_rows(soles, lin, limits, k);
        self.last_rows = mi;
        let problem = Problem::inequalities(
            na,
            &self.hessian,
            &self.gradient,
            &self.rows[..mi * na],
            &self.lower[..mi],
            &self.upper[..mi],
        );
        let stats = self.qp.solve(&problem, true)?;
        let y = self.qp.solution(na);
        // x = x* + Z y.
        for (i, a) in self.acceleration.iter_mut().enumerate() {
            *a = lin.acceleration[i] + dot(&self.z[i * na..(i + 1) * na], y);
        }
        let mut wrenches = [Force::zero(); 2];
        for (i, s) in soles.iter().enumerate() {
            let mut w = s.wrench.to_array();
            for (r, wr) in w.iter_mut().enumerate() {
                let row = nv + 6 * i + r;
                *wr += dot(&self.z[row * na..(row + 1) * na], y);
            }
            wrenches[i] = Force::from_slice(&w);
        }
        Ok(Corrected {
            active: stats.active,
            iterations: stats.iterations,
            wrenches,
        })
    }

    /// E: the stance rows [J_i 0] and the centroidal rows [A_g  −X_1ᵀ … −X_kᵀ].
    fn equalities(&mut self, soles: &[StanceSole<'_>], lin: &Linearisation<'_>, n: usize) {
        let nv = self.nv;
        let k = soles.len();
        let e = &mut self.eq;
        e[..(6 * k + 6) * n].fill(0.0);
        for (i, s) in soles.iter().enumerate() {
            for r in 0..6 {
                e[(6 * i + r) * n..(6 * i + r) * n + nv]
                    .copy_from_slice(&s.jacobian[r * nv..(r + 1) * nv]);
            }
        }
        let base = 6 * k;
        for r in 0..6 {
            e[(base + r) * n..(base + r) * n + nv].copy_from_slice(&lin.ag[r * nv..(r + 1) * nv]);
        }
        for (i, s) in soles.iter().enumerate() {
            let c = nv + 6 * i;
            let d = s.position - lin.com;
            // Linear rows: −f; angular rows: −(τ + d × f).
            for a in 0..3 {
                e[(base + a) * n + c + a] = -1.0;
                e[(base + 3 + a) * n + c + 3 + a] = -1.0;
            }
            let cross = [[0.0, -d.z, d.y], [d.z, 0.0, -d.x], [-d.y, d.x, 0.0]];
            for a in 0..3 {
                for b in 0..3 {
                    e[(base + 3 + a) * n + c + b] = -cross[a][b];
                }
            }
        }
    }

    /// Gauss–Jordan elimination of E, pivoting on each row's largest free entry: pivot
    /// columns (dependent variables) and Z with an identity on the free ones.
    fn null_space(&mut self, n: usize, ne: usize) -> Result<(), QpError> {
        let e = &mut self.eq;
        self.is_pivot[..n].fill(false);
        let scale = e[..ne * n].iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        for step in 0..ne {
            // The pivot: the largest free entry of this row (the rows are independent, so
            // no row exchange is needed; searching one row keeps a step O(n)).
            let (mut best, mut bc) = (0.0, 0);
            for c in 0..n {
                if !self.is_pivot[c] && e[step * n + c].abs() > best {
                    (best, bc) = (e[step * n + c].abs(), c);
                }
            }
            if best <= 1e-12 * scale {
                // The stance rows and the base rows are independent for any floating-base
                // tree; a rank drop is a singular sole Jacobian.
                return Err(QpError::DependentEqualities { row: step });
            }
            let inv = 1.0 / e[step * n + bc];
            for x in &mut e[step * n..(step + 1) * n] {
                *x *= inv;
            }
            let (before, rest) = e[..ne * n].split_at_mut(step * n);
            let (pivot_row, after) = rest.split_at_mut(n);
            for row in before.chunks_exact_mut(n).chain(after.chunks_exact_mut(n)) {
                let f = row[bc];
                if f != 0.0 {
                    for (x, p) in row.iter_mut().zip(pivot_row.iter()) {
                        *x -= f * p;
                    }
                }
            }
            self.pivots[step] = bc;
            self.is_pivot[bc] = true;
        }
        let mut m = 0;
        for c in 0..n {
            if !self.is_pivot[c] {
                self.free[m] = c;
                m += 1;
            }
        }
        debug_assert_eq!(m, self.nv - 6);
        let z = &mut self.z[..n * m];
        z.fill(0.0);
        for (j, &c) in self.free[..m].iter().enumerate() {
            z[c * m + j] = 1.0;
            for step in 0..ne {
                z[self.pivots[step] * m + j] = -e[step * n + c];
            }
        }
        // Z_v = the identity's rows at the free v̇ columns and D at the pivot ones.
        self.v_pivots.clear();
        for c in 0..self.nv {
            if self.is_pivot[c] {
                self.v_pivots.push(c);
            }
        }
        for (s, &c) in self.v_pivots.iter().enumerate() {
            self.d[s * m..(s + 1) * m].copy_from_slice(&z[c * m..(c + 1) * m]);
        }
        Ok(())
    }

    /// Zᵀ H Z with H = diag(H_task, w_f W) (into the solver's row-major Hessian). Z_v's rows
    /// at the free v̇ columns are the identity's, so H Z_v = H[:, free] + H[:, pivots] D and
    /// Zᵀ H Z_v = (H Z_v)[free, :] + Dᵀ (H Z_v)[pivots, :]: products with the p ≤ 6k + 6
    /// pivot rows only.
    fn reduced_hessian(
        &mut self,
        soles: &[StanceSole<'_>],
        lin: &Linearisation<'_>,
        limits: &Limits<'_>,
        n: usize,
        k: usize,
    ) {
        let nv = self.nv;
        let m = nv - 6;
        let p = self.v_pivots.len();
        let h = lin.hessian;
        // The free columns are ascending: the first mv are v̇ ones.
        let mv = nv - p;
        for j in 0..m {
            let mut col = self.hz.col_mut(j);
            if j < mv {
                col.copy_from(h.col(self.free[j]));
            } else {
                col.fill(0.0);
            }
        }
        for (s, &c) in self.v_pivots.iter().enumerate() {
            self.h_p.col_mut(s).copy_from(h.col(c));
        }
        let d = MatRef::from_row_major_slice(&self.d[..p * m], p, m);
        matmul(
            self.hz.as_mut(),
            Accum::Add,
            self.h_p.as_ref().submatrix(0, 0, nv, p),
            d,
            1.0,
            Par::Seq,
        );
        for j in 0..m {
            let src = self.hz.col_as_slice(j);
            let dst = self.hr.col_as_slice_mut(j);
            for (x, &f) in dst[..mv].iter_mut().zip(&self.free[..mv]) {
                *x = src[f];
            }
            dst[mv..m].fill(0.0);
            for (s, &c) in self.v_pivots.iter().enumerate() {
                self.hz_p[s * m + j] = src[c];
            }
        }
        matmul(
            self.hr.as_mut(),
            Accum::Add,
            d.transpose(),
            MatRef::from_row_major_slice(&self.hz_p[..p * m], p, m),
            1.0,
            Par::Seq,
        );
        // The wrench term Σ_r w_r z_rᵀ z_r: a free wrench row of Z is the identity's (w_r on
        // the diagonal), the others are stacked, scaled by √w_r, into one product.
        let mut rows = 0;
        for (i, s) in soles.iter().enumerate().take(k) {
            let lever = s.half[0].max(1e-3);
            for r in 0..6 {
                let scale = if r < 3 {
                    limits.weight
                } else {
                    limits.weight * lever
                };
                let w = limits.force_weight / (scale * scale);
                let c = nv + 6 * i + r;
                if self.is_pivot[c] {
                    let sw = w.sqrt();
                    for (x, z) in self.zf[rows * m..(rows + 1) * m]
                        .iter_mut()
                        .zip(&self.z[c * m..(c + 1) * m])
                    {
                        *x = sw * z;
                    }
                    rows += 1;
                } else {
                    // Free columns before c: c minus the pivots before it.
                    let j = c - self.is_pivot[..c].iter().filter(|p| **p).count();
                    self.hr[(j, j)] += w;
                }
            }
        }
        if rows > 0 {
            let zf = MatRef::from_row_major_slice(&self.zf[..rows * m], rows, m);
            matmul(
                self.hr.as_mut(),
                Accum::Add,
                zf.transpose(),
                zf,
                1.0,
                Par::Seq,
            );
        }
        let _ = n;
        // Row-major, symmetrised against round-off.
        let hs = &mut self.hessian[..m * m];
        for j in 0..m {
            for (i, x) in self.hr.col_as_slice(j)[..m].iter().enumerate() {
                hs[i * m + j] = *x;
            }
        }
        for i in 0..m {
            for j in 0..i {
                let a = 0.5 * (hs[i * m + j] + hs[j * m + i]);
                hs[i * m + j] = a;
                hs[j * m + i] = a;
            }
        }
        self.gradient[..m].fill(0.0);
    }

    /// The inequality rows in y: each sole's cone C_i (f*_i + Z_{f_i} y) ≤ 0, then the effort
    /// limits −τ_max ≤ τ* + T y ≤ τ_max with T = M_a Z_v − Σ J_{i,a}ᵀ Z_{f_i}. Returns their
    /// count.
    fn inequality_rows(
        &mut self,
        soles: &[StanceSole<'_>],
        lin: &Linearisation<'_>,
        limits: &Limits<'_>,
        k: usize,
    ) -> usize {
        let nv = self.nv;
        let m = nv - 6;
        let mut row = 0;
        for (i, s) in soles.iter().enumerate().take(k) {
            let cone = wrench_cone(s.half, limits.friction, &s.rotation);
            let w = s.wrench.to_array();
            for c in &cone {
                let dst = &mut self.rows[row * m..(row + 1) * m];
                dst.fill(0.0);
                for (r, &cr) in c.iter().enumerate() {
                    if cr != 0.0 {
                        let at = (nv + 6 * i + r) * m;
                        for (d, z) in dst.iter_mut().zip(&self.z[at..at + m]) {
                            *d += cr * z;
                        }
                    }
                }
                self.lower[row] = f64::NEG_INFINITY;
                self.upper[row] = -c.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>();
                row += 1;
            }
        }
        if !limits.torques {
            return row;
        }
        // M_a Z_v = M_a[:, free] + M_a[:, pivots] D (as in the reduced Hessian).
        let p = self.v_pivots.len();
        let mv = nv - p;
        for r in 0..m {
            let row = &lin.mass_matrix[(6 + r) * nv..(7 + r) * nv];
            let dst = &mut self.maz[r * m..(r + 1) * m];
            for (x, &f) in dst[..mv].iter_mut().zip(&self.free[..mv]) {
                *x = row[f];
            }
            dst[mv..].fill(0.0);
            for (s, &c) in self.v_pivots.iter().enumerate() {
                self.ma_p[r * p + s] = row[c];
            }
        }
        matmul(
            MatMut::from_row_major_slice_mut(&mut self.maz[..m * m], m, m),
            Accum::Add,
            MatRef::from_row_major_slice(&self.ma_p[..m * p], m, p),
            MatRef::from_row_major_slice(&self.d[..p * m], p, m),
            1.0,
            Par::Seq,
        );
        for j in 0..m {
            let effort = limits.effort[j];
            if !effort.is_finite() {
                continue;
            }
            let dst = &mut self.rows[row * m..(row + 1) * m];
            dst.copy_from_slice(&self.maz[j * m..(j + 1) * m]);
            for (i, s) in soles.iter().enumerate().take(k) {
                for r in 0..6 {
                    let jac = s.jacobian[r * nv + 6 + j];
                    if jac != 0.0 {
                        let at = (nv + 6 * i + r) * m;
                        for (d, z) in dst.iter_mut().zip(&self.z[at..at + m]) {
                            *d -= jac * z;
                        }
                    }
                }
            }
            self.lower[row] = -effort - lin.torque[j];
            self.upper[row] = effort - lin.torque[j];
            row += 1;
        }
        row
    }
}

#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
