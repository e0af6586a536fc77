//! A dense, strictly convex quadratic program solved by Goldfarb and Idnani's dual active-set
//! method (Math. Programming 27, 1983; the algorithm of TSID's eiquadprog and QuadProg++):
//!
//! ```text
//! min_x  ½ xᵀ H x + gᵀ x     s.t.   E x = e,    l ≤ A x ≤ u
//! ```
//!
//! H (n × n) symmetric positive definite, E (ne × n) and A (mi × n) row-major, l and u may hold
//! ∓∞ for a one-sided row. The dual method starts at the unconstrained minimum −H⁻¹ g, adds
//! the equalities, then repeatedly adds a violated inequality, keeping the multipliers of the
//! active ones ≥ 0 (dropping one whose multiplier would turn negative): every iterate is
//! optimal for the constraints it holds, so the cost grows monotonically, and the first
//! primal-feasible iterate is the optimum. The factor J = L⁻ᵀ of H = L Lᵀ is updated by
//! Givens rotations as constraints come and go, R (upper triangular) being the active
//! normals in J's basis: N_A = H L⁻ᵀ [R; 0], so one step costs O(n²).
//!
//! *Warm start*: the rows that were active at the previous solve are tried first when
//! several are violated (any violated row may enter, so the result is the same optimum;
//! what the order saves is adding rows that would later leave). The workspace is sized once
//! ([`Qp::new`]); a solve allocates nothing.

use std::fmt;
use std::mem::MaybeUninit;

use faer::dyn_stack::MemStack;
use faer::linalg::cholesky::llt::factor::{
    cholesky_in_place, cholesky_in_place_scratch, LltError, LltRegularization,
};
use faer::linalg::triangular_inverse::invert_lower_triangular;
use faer::{Mat, Par};

/// Why a QP has no solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum QpError {
    /// H is not positive definite (pivot `column` of its Cholesky factor ≤ 0).
    NotPositiveDefinite {
        /// The failing column.
        column: usize,
    },
    /// The equality rows are linearly dependent (`row` depends on the earlier ones).
    DependentEqualities {
        /// The dependent row.
        row: usize,
    },
    /// No point satisfies the constraints: inequality `row` (its `upper` or lower side)
    /// cannot hold together with the rows active when it was reached.
    Infeasible {
        /// The inequality row.
        row: usize,
        /// Its upper side (else its lower one).
        upper: bool,
    },
    /// More iterations than `max_iterations` (cycling on a degenerate problem).
    IterationLimit {
        /// The limit.
        iterations: usize,
    },
    /// Sizes that do not fit the problem or the workspace (a caller's bug).
    Shape(&'static str),
}

impl fmt::Display for QpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotPositiveDefinite { column } => write!(
                f,
                "the QP's Hessian is not positive definite (Cholesky pivot {column})"
            ),
            Self::DependentEqualities { row } => {
                write!(f, "the QP's equality row {row} depends on the earlier ones")
            }
            Self::Infeasible { row, upper } => write!(
                f,
                "the QP is infeasible: the {} bound of inequality row {row} cannot hold with the \
                 active constraints",
                if *upper { "upper" } else { "lower" }
            ),
            Self::IterationLimit { iterations } => {
                write!(f, "the QP did not converge in {iterations} iterations")
            }
            Self::Shape(what) => write!(f, "QP shapes: {what}"),
        }
    }
}

impl std::error::Error for QpError {}

/// One problem, borrowed from the caller's storage (row-major matrices).
#[derive(Debug, Clone, Copy)]
pub struct Problem<'a> {
    /// Number of variables n.
    pub n: usize,
    /// H (n × n, symmetric positive definite; the lower triangle is read).
    pub hessian: &'a [f64],
    /// g (n).
    pub gradient: &'a [f64],
    /// E (ne × n).
    pub eq: &'a [f64],
    /// e (ne).
    pub eq_rhs: &'a [f64],
    /// A (mi × n).
    pub ineq: &'a [f64],
    /// l (mi), −∞ for no lower bound.
    pub lower: &'a [f64],
    /// u (mi), +∞ for no upper bound.
    pub upper: &'a [f64],
}

impl<'a> Problem<'a> {
    /// A problem with inequalities only: min ½ xᵀHx + gᵀx s.t. l ≤ A x ≤ u.
    pub fn inequalities(
        n: usize,
        hessian: &'a [f64],
        gradient: &'a [f64],
        ineq: &'a [f64],
        lower: &'a [f64],
        upper: &'a [f64],
    ) -> Self {
        Self {
            n,
            hessian,
            gradient,
            eq: &[],
            eq_rhs: &[],
            ineq,
            lower,
            upper,
        }
    }

    fn ne(&self) -> usize {
        self.eq_rhs.len()
    }

    fn mi(&self) -> usize {
        self.lower.len()
    }

    fn check(&self) -> Result<(), QpError> {
        let n = self.n;
        if self.hessian.len() < n * n || self.gradient.len() < n {
            return Err(QpError::Shape("H must be n × n and g n long"));
        }
        if self.eq.len() < self.ne() * n {
            return Err(QpError::Shape("E must have ne × n entries"));
        }
        if self.upper.len() != self.mi() || self.ineq.len() < self.mi() * n {
            return Err(QpError::Shape("A must be mi × n with l and u mi long"));
        }
        Ok(())
    }
}

/// An active constraint: an equality row, or an inequality row at one of its bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Active {
    /// Equality row i.
    Equality(usize),
    /// Inequality row i at its lower bound.
    Lower(usize),
    /// Inequality row i at its upper bound.
    Upper(usize),
}

/// Settings of the solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpSettings {
    /// A row is violated when it exceeds its bound by more than `tolerance` × (1 + |bound|)
    /// once divided by its norm.
    pub tolerance: f64,
    /// Most constraint additions and removals of one solve.
    pub max_iterations: usize,
}

impl Default for QpSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-9,
            max_iterations: 500,
        }
    }
}

/// What one solve did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpStats {
    /// Inequality additions and removals.
    pub iterations: usize,
    /// Active inequality rows at the optimum.
    pub active: usize,
    /// The cost ½ xᵀHx + gᵀx at the optimum.
    pub cost: f64,
}

/// The workspace of the solver.
#[derive(Clone)]
pub struct Qp {
    n_max: usize,
    mi_max: usize,
    /// Settings.
    pub settings: QpSettings,
    /// J = L⁻ᵀ Q (n × n, column-major: column j at j·n).
    j: Vec<f64>,
    /// H's Cholesky factor L (column-major, lower triangle) and L⁻¹.
    chol: Mat<f64>,
    chol_inv: Mat<f64>,
    /// Scratch of the factorisation.
    scratch: Vec<MaybeUninit<u8>>,
    /// R (upper triangular, column-major n × n, the first q columns in use).
    r: Vec<f64>,
    x: Vec<f64>,
    d: Vec<f64>,
    z: Vec<f64>,
    step_r: Vec<f64>,
    /// Multipliers of the active constraints, in the order of `active`.
    u: Vec<f64>,
    active: Vec<Active>,
    /// Whether inequality row i was active at the previous solve (the warm start's order).
    was_active: Vec<bool>,
    norms: Vec<f64>,
    r_norm: f64,
}

impl Qp {
    /// A workspace for up to `n_max` variables (and so at most `n_max` equality rows) and
    /// `mi_max` inequality rows.
    pub fn new(n_max: usize, mi_max: usize) -> Self {
        Self {
            n_max,
            mi_max,
            settings: QpSettings::default(),
            j: vec![0.0; n_max * n_max],
            chol: Mat::zeros(n_max, n_max),
            chol_inv: Mat::zeros(n_max, n_max),
            scratch: {
                let req = cholesky_in_place_scratch::<f64>(n_max, Par::Seq, Default::default());
                vec![MaybeUninit::new(0); req.size_bytes() + req.align_bytes()]
            },
            r: vec![0.0; n_max * n_max],
            x: vec![0.0; n_max],
            d: vec![0.0; n_max],
            z: vec![0.0; n_max],
            step_r: vec![0.0; n_max],
            u: Vec::with_capacity(n_max + 1),
            active: Vec::with_capacity(n_max + 1),
            was_active: vec![false; mi_max],
            norms: vec![0.0; mi_max],
            r_norm: 1.0,
        }
    }

    /// Forgets the previous active set (the next solve starts cold).
    pub fn forget(&mut self) {
        self.was_active.fill(false);
    }

    /// The solution of the last successful solve (n).
    pub fn solution(&self, n: usize) -> &[f64] {
        &self.x[..n]
    }

    /// The active constraints of the last solve and their multipliers (≥ 0 for inequalities:
    /// the gradient of the cost is −Σ u_k (±normal_k)).
    pub fn active(&self) -> impl Iterator<Item = (Active, f64)> + '_ {
        self.active.iter().copied().zip(self.u.iter().copied())
    }

    /// Solves `p`; the solution is [`Self::solution`]. With `warm`, the rows active at the
    /// previous solve are tried first.
    pub fn solve(&mut self, p: &Problem<'_>, warm: bool) -> Result<QpStats, QpError> {
        p.check()?;
        let (n, ne, mi) = (p.n, p.ne(), p.mi());
        if n > self.n_max || mi > self.mi_max || ne > n {
            return Err(QpError::Shape("the problem is larger than the workspace"));
        }
        if !warm {
            self.was_active[..mi].fill(false);
        }
        self.factor(p)?;
        self.active.clear();
        self.u.clear();
        self.r_norm = 1.0;
        // x = −H⁻¹ g = −J Jᵀ g (0 for g = 0).
        let zero_gradient = p.gradient[..n].iter().all(|g| *g == 0.0);
        self.x[..n].fill(0.0);
        if zero_gradient {
            self.d[..n].fill(0.0);
        } else {
            for c in 0..n {
                self.d[c] = -dot(self.col(c, n), &p.gradient[..n]);
            }
            for c in 0..n {
                let dc = self.d[c];
                for (xi, ji) in self.x[..=c].iter_mut().zip(&self.j[c * n..c * n + c + 1]) {
                    *xi += ji * dc;
                }
            }
        }
        for i in 0..mi {
            self.norms[i] = norm(&p.ineq[i * n..(i + 1) * n]).max(f64::MIN_POSITIVE);
        }
        for row in 0..ne {
            self.add_equality(p, row)?;
        }
        let mut iterations = 0;
        while let Some(entering) = self.most_violated(p) {
            // Add `entering`, dropping rows whose multipliers reach 0 on the way.
            let mut u_plus = 0.0;
            loop {
                iterations += 1;
                if iterations > self.settings.max_iterations {
                    return Err(QpError::IterationLimit {
                        iterations: self.settings.max_iterations,
                    });
                }
                let (row, sign, bound) = side(p, entering);
                let normal = &p.ineq[row * n..(row + 1) * n];
                self.directions(normal, sign, n);
                let q = self.active.len();
                // Partial step: the first active inequality whose multiplier reaches 0.
                let mut t1 = f64::INFINITY;
                let mut leaving = None;
                for k in ne..q {
                    if self.step_r[k] > 0.0 {
                        let t = self.u[k] / self.step_r[k];
                        if t < t1 {
                            t1 = t;
                            leaving = Some(k);
                        }
                    }
                }
                // Full step: the entering row becomes active.
                let zn = sign * dot(&self.z[..n], normal);
                let d_norm = norm(&self.d[..n]);
                let z_zero = zn <= 1e-20 * d_norm * d_norm;
                let t2 = if z_zero {
                    f64::INFINITY
                } else {
                    let slack = sign * dot(normal, &self.x[..n]) - bound;
                    (-slack / zn).max(0.0)
                };
                let t = t1.min(t2);
                if t.is_infinite() {
                    return Err(QpError::Infeasible {
                        row,
                        upper: sign < 0.0,
                    });
                }
                for k in 0..q {
                    self.u[k] -= t * self.step_r[k];
                }
                u_plus += t;
                if !z_zero {
                    for i in 0..n {
                        self.x[i] += t * self.z[i];
                    }
                }
                if t2 <= t1 {
                    if !self.add_column(n) {
                        // Numerically dependent on the active rows although it was violated.
                        return Err(QpError::Infeasible {
                            row,
                            upper: sign < 0.0,
                        });
                    }
                    self.active.push(entering);
                    self.u.push(u_plus);
                    break;
                }
                let k = leaving.expect("a finite partial step has a leaving row");
                self.drop_column(k, n);
            }
        }
        let cost = {
            // ½ xᵀHx + gᵀx from the lower triangle: Σ_i x_i (½ H_ii x_i + Σ_{k<i} H_ik x_k + g_i).
            let x = &self.x[..n];
            let mut c = 0.0;
            for i in 0..n {
                let row = &p.hessian[i * n..i * n + i];
                let off = dot(row, &x[..i]);
                c += x[i] * (0.5 * p.hessian[i * n + i] * x[i] + off + p.gradient[i]);
            }
            c
        };
        self.was_active[..mi].fill(false);
        let mut active = 0;
        for a in &self.active {
            if let Active::Lower(i) | Active::Upper(i) = *a {
                self.was_active[i] = true;
                active += 1;
            }
        }
        Ok(QpStats {
            iterations,
            active,
            cost,
        })
    }

    fn col(&self, c: usize, n: usize) -> &[f64] {
        &self.j[c * n..(c + 1) * n]
    }

    /// H = L Lᵀ (lower triangle of H), then J = L⁻ᵀ (upper triangular, column-major): faer's
    /// blocked Cholesky factorisation and triangular inverse.
    fn factor(&mut self, p: &Problem<'_>) -> Result<(), QpError> {
        let n = p.n;
        for c in 0..n {
            let col = self.chol.col_as_slice_mut(c);
            for (i, x) in col[c..n].iter_mut().enumerate() {
                *x = p.hessian[(c + i) * n + c];
            }
        }
        let stack = MemStack::new(&mut self.scratch);
        let none = LltRegularization {
            dynamic_regularization_delta: 0.0,
            dynamic_regularization_epsilon: 0.0,
        };
        let l = self.chol.as_mut().submatrix_mut(0, 0, n, n);
        if let Err(LltError::NonPositivePivot { index }) =
            cholesky_in_place(l, none, Par::Seq, stack, Default::default())
        {
            return Err(QpError::NotPositiveDefinite { column: index });
        }
        for c in 0..n {
            let d = self.chol[(c, c)];
            if !(d > 0.0 && d.is_finite()) {
                return Err(QpError::NotPositiveDefinite { column: c });
            }
        }
        invert_lower_triangular(
            self.chol_inv.as_mut().submatrix_mut(0, 0, n, n),
            self.chol.as_ref().submatrix(0, 0, n, n),
            Par::Seq,
        );
        // J's column c is L⁻¹'s row c.
        let j = &mut self.j;
        for i in 0..n {
            let col = self.chol_inv.col_as_slice(i);
            for c in 0..n {
                j[c * n + i] = if c >= i { col[c] } else { 0.0 };
            }
        }
        self.r[..n * n].fill(0.0);
        Ok(())
    }

    /// d = Jᵀ (sign·normal), z = J₂ d₂ (the primal step), step_r = R⁻¹ d₁ (the multipliers'
    /// rate), for the current active set of q rows.
    fn directions(&mut self, normal: &[f64], sign: f64, n: usize) {
        let q = self.active.len();
        for c in 0..n {
            self.d[c] = sign * dot(&self.j[c * n..(c + 1) * n], normal);
        }
        self.z[..n].fill(0.0);
        for c in q..n {
            let dc = self.d[c];
            if dc != 0.0 {
                for (zi, ji) in self.z[..n].iter_mut().zip(&self.j[c * n..(c + 1) * n]) {
                    *zi += ji * dc;
                }
            }
        }
        for i in (0..q).rev() {
            let mut s = self.d[i];
            for k in i + 1..q {
                s -= self.r[k * n + i] * self.step_r[k];
            }
            self.step_r[i] = s / self.r[i * n + i];
        }
    }

    /// Adds equality `row` (a full step, its multiplier free in sign).
    fn add_equality(&mut self, p: &Problem<'_>, row: usize) -> Result<(), QpError> {
        let n = p.n;
        let normal = &p.eq[row * n..(row + 1) * n];
        self.directions(normal, 1.0, n);
        let zn = dot(&self.z[..n], normal);
        let d_norm = norm(&self.d[..n]);
        if zn <= 1e-20 * d_norm * d_norm {
            return Err(QpError::DependentEqualities { row });
        }
        let t = (p.eq_rhs[row] - dot(normal, &self.x[..n])) / zn;
        for i in 0..n {
            self.x[i] += t * self.z[i];
        }
        for k in 0..self.active.len() {
            self.u[k] -= t * self.step_r[k];
        }
        if !self.add_column(n) {
            return Err(QpError::DependentEqualities { row });
        }
        self.active.push(Active::Equality(row));
        self.u.push(t);
        Ok(())
    }

    /// Rotates d = Jᵀ n so that d_{q+1..n} = 0 (applying the rotations to J), and appends d₁
    /// as R's next column. False when the new row is numerically dependent.
    fn add_column(&mut self, n: usize) -> bool {
        let q = self.active.len();
        for c in (q + 1..n).rev() {
            let (a, b) = (self.d[c - 1], self.d[c]);
            if b == 0.0 {
                continue;
            }
            let h = a.hypot(b);
            let (mut cc, mut ss) = (a / h, b / h);
            self.d[c] = 0.0;
            if cc < 0.0 {
                cc = -cc;
                ss = -ss;
                self.d[c - 1] = -h;
            } else {
                self.d[c - 1] = h;
            }
            let xny = ss / (1.0 + cc);
            let (left, right) = self.j.split_at_mut(c * n);
            let (a_col, b_col) = (&mut left[(c - 1) * n..], &mut right[..n]);
            for (t1, t2) in a_col.iter_mut().zip(b_col.iter_mut()) {
                let (x1, x2) = (*t1, *t2);
                *t1 = x1 * cc + x2 * ss;
                *t2 = xny * (x1 + *t1) - x2;
            }
        }
        for i in 0..=q {
            self.r[q * n + i] = self.d[i];
        }
        let diag = self.d[q].abs();
        if diag <= f64::EPSILON * self.r_norm {
            for i in 0..=q {
                self.r[q * n + i] = 0.0;
            }
            return false;
        }
        self.r_norm = self.r_norm.max(diag);
        true
    }

    /// Removes active constraint k: shifts R's columns and restores its triangle by rotating
    /// its rows (and J's columns) pairwise.
    fn drop_column(&mut self, k: usize, n: usize) {
        let q = self.active.len();
        self.active.remove(k);
        self.u.remove(k);
        for c in k..q - 1 {
            for i in 0..=(c + 1) {
                self.r[c * n + i] = self.r[(c + 1) * n + i];
            }
        }
        for i in 0..q {
            self.r[(q - 1) * n + i] = 0.0;
        }
        let q = q - 1;
        for c in k..q {
            let (a, b) = (self.r[c * n + c], self.r[c * n + c + 1]);
            if b == 0.0 {
                continue;
            }
            let h = a.hypot(b);
            let (mut cc, mut ss) = (a / h, b / h);
            self.r[c * n + c + 1] = 0.0;
            if cc < 0.0 {
                cc = -cc;
                ss = -ss;
                self.r[c * n + c] = -h;
            } else {
                self.r[c * n + c] = h;
            }
            let xny = ss / (1.0 + cc);
            for col in c + 1..q {
                let (t1, t2) = (self.r[col * n + c], self.r[col * n + c + 1]);
                let n1 = t1 * cc + t2 * ss;
                self.r[col * n + c] = n1;
                self.r[col * n + c + 1] = xny * (t1 + n1) - t2;
            }
            let (left, right) = self.j.split_at_mut((c + 1) * n);
            let (a_col, b_col) = (&mut left[c * n..], &mut right[..n]);
            for (t1, t2) in a_col.iter_mut().zip(b_col.iter_mut()) {
                let (x1, x2) = (*t1, *t2);
                *t1 = x1 * cc + x2 * ss;
                *t2 = xny * (x1 + *t1) - x2;
            }
        }
    }

    /// The violated inequality side to add: the most violated of the rows active at the
    /// previous solve if one is, else the most violated of all; `None` when x is feasible.
    fn most_violated(&self, p: &Problem<'_>) -> Option<Active> {
        let n = p.n;
        let tol = self.settings.tolerance;
        let mut best: Option<(bool, f64, Active)> = None;
        for i in 0..p.mi() {
            if self
                .active
                .iter()
                .any(|a| matches!(a, Active::Lower(r) | Active::Upper(r) if *r == i))
            {
                continue;
            }
            let ax = dot(&p.ineq[i * n..(i + 1) * n], &self.x[..n]);
            let (lo, hi) = (p.lower[i], p.upper[i]);
            let scale = self.norms[i];
            let (violation, side, bound) = if ax > hi {
                ((ax - hi) / scale, Active::Upper(i), hi)
            } else if ax < lo {
                ((lo - ax) / scale, Active::Lower(i), lo)
            } else {
                continue;
            };
            if violation <= tol * (1.0 + bound.abs() / scale) {
                continue;
            }
            let warm = self.was_active[i];
            let better = match best {
                None => true,
                Some((w, v, _)) => (warm && !w) || (warm == w && violation > v),
            };
            if better {
                best = Some((warm, violation, side));
            }
        }
        best.map(|(_, _, a)| a)
    }
}

/// The row, the sign of its normal (the GI form sign·aᵀx ≥ bound) and the bound of a side.
fn side(p: &Problem<'_>, a: Active) -> (usize, f64, f64) {
    match a {
        Active::Lower(i) => (i, 1.0, p.lower[i]),
        Active::Upper(i) => (i, -1.0, -p.upper[i]),
        Active::Equality(i) => (i, 1.0, p.eq_rhs[i]),
    }
}

/// aᵀb over the shorter length, in four interleaved partial sums (which the compiler keeps in
/// vector registers).
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    let mut s = [0.0; 4];
    for (x, y) in ca.zip(cb) {
        s[0] += x[0] * y[0];
        s[1] += x[1] * y[1];
        s[2] += x[2] * y[2];
        s[3] += x[3] * y[3];
    }
    let mut t = (s[0] + s[2]) + (s[1] + s[3]);
    for (x, y) in ra.iter().zip(rb) {
        t += x * y;
    }
    t
}

#[inline]
fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

#[cfg(test)]
#[path = "qp_tests.rs"]
mod tests;
