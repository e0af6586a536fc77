//! The equality-constrained least-squares solve of the pattern controller, allocation-free:
//!
//! ```text
//! [H  Jcᵀ] [v̇]   [g]
//! [Jc  0 ] [λ] = [b]
//! ```
//!
//! with H (nv × nv) the weighted task Hessian (regularized, so positive definite), Jc the
//! stance constraints (nc × nv) and b their right-hand side. Solved by faer's partial-pivot LU
//! in place in a workspace sized once for the largest system (nv + 12: two stance feet).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::{Mat, Par};

use crate::error::{Error, Result};

/// Most constraint rows: two feet, 6 each.
pub const MAX_CONSTRAINTS: usize = 12;

/// Workspace of the KKT solve.
pub struct Kkt {
    nv: usize,
    /// The Hessian block H (nv × nv), filled by the tasks.
    pub hessian: Mat<f64>,
    /// The gradient g (nv).
    pub gradient: Vec<f64>,
    /// Constraint rows Jc (row-major, up to [`MAX_CONSTRAINTS`] × nv).
    pub constraints: Vec<f64>,
    /// Their right-hand side b.
    pub constraint_rhs: [f64; MAX_CONSTRAINTS],
    matrix: Mat<f64>,
    rhs: Mat<f64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    buffer: MemBuffer,
}

impl Clone for Kkt {
    /// A fresh workspace of the same size (its contents are scratch between ticks).
    fn clone(&self) -> Self {
        Self::new(self.nv)
    }
}

impl Kkt {
    /// A workspace for `nv` unknowns.
    pub fn new(nv: usize) -> Self {
        let n = nv + MAX_CONSTRAINTS;
        let req = factor::lu_in_place_scratch::<usize, f64>(n, n, Par::Seq, Default::default())
            .or(solve::solve_in_place_scratch::<usize, f64>(n, 1, Par::Seq));
        Self {
            nv,
            hessian: Mat::zeros(nv, nv),
            gradient: vec![0.0; nv],
            constraints: vec![0.0; MAX_CONSTRAINTS * nv],
            constraint_rhs: [0.0; MAX_CONSTRAINTS],
            matrix: Mat::zeros(n, n),
            rhs: Mat::zeros(n, 1),
            perm: vec![0; n],
            perm_inv: vec![0; n],
            buffer: MemBuffer::new(req),
        }
    }

    /// Clears H and g for a new tick.
    pub fn clear(&mut self) {
        self.hessian.fill(0.0);
        self.gradient.fill(0.0);
    }

    /// H += w JᵀJ and g += w Jᵀ a for a task of `target.len()` rows (J row-major, nv columns).
    pub fn add_task(&mut self, jac: &[f64], target: &[f64], w: f64) {
        if w == 0.0 {
            return;
        }
        let nv = self.nv;
        for (r, &a) in target.iter().enumerate() {
            let row = &jac[r * nv..(r + 1) * nv];
            for (i, &ji) in row.iter().enumerate() {
                if ji == 0.0 {
                    continue;
                }
                let wji = w * ji;
                self.gradient[i] += wji * a;
                // No test on jk: adding w j_i · 0 leaves an entry's value as it is, and the
                // loop vectorizes.
                let column = self.hessian.col_as_slice_mut(i);
                for (h, &jk) in column.iter_mut().zip(row) {
                    *h += wji * jk;
                }
            }
        }
    }

    /// H_ii += w, g_i += w a (a diagonal task on coordinate i).
    pub fn add_diagonal(&mut self, i: usize, target: f64, w: f64) {
        self.hessian[(i, i)] += w;
        self.gradient[i] += w * target;
    }

    /// Solves with the first `nc` constraint rows; returns v̇ (nv) — the rest of the solution
    /// (the multipliers) is not needed.
    pub fn solve(&mut self, nc: usize) -> Result<&[f64]> {
        let (nv, n) = (self.nv, self.nv + nc);
        debug_assert!(nc <= MAX_CONSTRAINTS);
        let mut m = self.matrix.as_mut().submatrix_mut(0, 0, n, n);
        m.rb_mut()
            .submatrix_mut(0, 0, nv, nv)
            .copy_from(&self.hessian);
        for r in 0..nc {
            for c in 0..nv {
                let x = self.constraints[r * nv + c];
                m[(nv + r, c)] = x;
                m[(c, nv + r)] = x;
            }
            for c in 0..nc {
                m[(nv + r, nv + c)] = 0.0;
            }
        }
        let mut rhs = self.rhs.as_mut().submatrix_mut(0, 0, n, 1);
        for i in 0..nv {
            rhs[(i, 0)] = self.gradient[i];
        }
        for r in 0..nc {
            rhs[(nv + r, 0)] = self.constraint_rhs[r];
        }
        let stack = MemStack::new(&mut self.buffer);
        let (_, perm) = factor::lu_in_place(
            m.rb_mut(),
            &mut self.perm[..n],
            &mut self.perm_inv[..n],
            Par::Seq,
            stack,
            Default::default(),
        );
        let lu = m.rb();
        solve::solve_in_place(lu, lu, perm, rhs.rb_mut(), Par::Seq, stack);
        let out = self.rhs.col_as_slice(0);
        if out[..nv].iter().any(|x| !x.is_finite()) {
            return Err(Error::NotConverged {
                what: "whole-body inverse dynamics (singular KKT system)",
                iterations: 1,
                change: f64::NAN,
            });
        }
        Ok(&out[..nv])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// min ½‖x − a‖² s.t. x₀ + x₁ = 1 has x = a + (1 − a₀ − a₁)/2 (1, 1, 0).
    #[test]
    fn solves_a_constrained_least_squares_problem() {
        let mut kkt = Kkt::new(3);
        for _ in 0..2 {
            kkt.clear();
            let a = [0.2, 0.4, -1.0];
            for (i, ai) in a.iter().enumerate() {
                kkt.add_diagonal(i, *ai, 1.0);
            }
            kkt.constraints[..3].copy_from_slice(&[1.0, 1.0, 0.0]);
            kkt.constraint_rhs[0] = 1.0;
            let x = kkt.solve(1).unwrap().to_vec();
            let shift = (1.0 - a[0] - a[1]) / 2.0;
            for (xi, expected) in x.iter().zip([a[0] + shift, a[1] + shift, a[2]]) {
                assert!((xi - expected).abs() < 1e-12, "{x:?}");
            }
        }
    }

    #[test]
    fn a_task_adds_its_normal_equations() {
        let mut kkt = Kkt::new(2);
        kkt.add_task(&[1.0, 2.0], &[3.0], 2.0);
        assert_eq!(kkt.hessian[(0, 1)], 4.0);
        assert_eq!(kkt.hessian[(1, 1)], 8.0);
        assert_eq!(kkt.gradient, vec![6.0, 12.0]);
        let x = kkt.solve(0);
        // H = 2 [1 2; 2 4] is singular: the solve reports it or returns finite numbers.
        if let Ok(x) = x {
            assert!(x.iter().all(|v| v.is_finite()));
        }
    }
}
