//! Tests of [`super::Qp`] against a brute-force enumeration of the KKT conditions on small
//! random problems: every choice of active sides is solved as an equality-constrained
//! problem, and the one that is primal feasible with multipliers ≥ 0 is the optimum.

use super::*;

/// A small deterministic generator (xorshift64*), uniform in [−1, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d);
        (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// A problem held by value.
struct Owned {
    n: usize,
    h: Vec<f64>,
    g: Vec<f64>,
    eq: Vec<f64>,
    e: Vec<f64>,
    a: Vec<f64>,
    l: Vec<f64>,
    u: Vec<f64>,
}

impl Owned {
    fn problem(&self) -> Problem<'_> {
        Problem {
            n: self.n,
            hessian: &self.h,
            gradient: &self.g,
            eq: &self.eq,
            eq_rhs: &self.e,
            ineq: &self.a,
            lower: &self.l,
            upper: &self.u,
        }
    }

    fn cost(&self, x: &[f64]) -> f64 {
        let n = self.n;
        (0..n)
            .map(|i| {
                let hx: f64 = (0..n).map(|k| self.h[i * n + k] * x[k]).sum();
                x[i] * (0.5 * hx + self.g[i])
            })
            .sum()
    }

    fn violation(&self, x: &[f64]) -> f64 {
        let n = self.n;
        let mut worst = 0.0_f64;
        for (i, e) in self.e.iter().enumerate() {
            worst = worst.max((dot(&self.eq[i * n..(i + 1) * n], x) - e).abs());
        }
        for i in 0..self.l.len() {
            let ax = dot(&self.a[i * n..(i + 1) * n], x);
            worst = worst.max(self.l[i] - ax).max(ax - self.u[i]);
        }
        worst
    }
}

/// A random problem: H = BᵀB + 0.1 I, bounds around a random point (so some are violated
/// at the unconstrained minimum), some rows one-sided.
fn random(rng: &mut Rng, n: usize, ne: usize, mi: usize, feasible: bool) -> Owned {
    let b: Vec<f64> = (0..n * n).map(|_| rng.next()).collect();
    let mut h = vec![0.0; n * n];
    for i in 0..n {
        for k in 0..n {
            h[i * n + k] = (0..n).map(|m| b[m * n + i] * b[m * n + k]).sum::<f64>();
        }
        h[i * n + i] += 0.1;
    }
    let g: Vec<f64> = (0..n).map(|_| 3.0 * rng.next()).collect();
    let centre: Vec<f64> = (0..n).map(|_| rng.next()).collect();
    let eq: Vec<f64> = (0..ne * n).map(|_| rng.next()).collect();
    let e = (0..ne)
        .map(|i| dot(&eq[i * n..(i + 1) * n], &centre))
        .collect();
    let a: Vec<f64> = (0..mi * n).map(|_| rng.next()).collect();
    let mut l = Vec::new();
    let mut u = Vec::new();
    for i in 0..mi {
        let ax = dot(&a[i * n..(i + 1) * n], &centre);
        let (w1, w2) = (0.5 * rng.next().abs(), 0.5 * rng.next().abs());
        let kind = rng.next();
        let (lo, hi) = if kind < -0.5 {
            (f64::NEG_INFINITY, ax + w2)
        } else if kind < 0.0 {
            (ax - w1, f64::INFINITY)
        } else {
            (ax - w1, ax + w2)
        };
        if feasible {
            l.push(lo);
            u.push(hi);
        } else {
            // Shift the box away from the common point: most such problems are infeasible.
            let shift = 2.0 * rng.next();
            l.push(lo + shift);
            u.push(hi + shift);
        }
    }
    Owned {
        n,
        h,
        g,
        eq,
        e,
        a,
        l,
        u,
    }
}

/// Solves the square system in place by Gaussian elimination with partial pivoting; false
/// when singular.
fn gauss(m: &mut [f64], rhs: &mut [f64], size: usize) -> bool {
    for c in 0..size {
        let p = (c..size)
            .max_by(|&a, &b| m[a * size + c].abs().total_cmp(&m[b * size + c].abs()))
            .unwrap();
        if m[p * size + c].abs() < 1e-10 {
            return false;
        }
        for k in 0..size {
            m.swap(c * size + k, p * size + k);
        }
        rhs.swap(c, p);
        for r in c + 1..size {
            let f = m[r * size + c] / m[c * size + c];
            for k in c..size {
                m[r * size + k] -= f * m[c * size + k];
            }
            rhs[r] -= f * rhs[c];
        }
    }
    for c in (0..size).rev() {
        let s: f64 = (c + 1..size).map(|k| m[c * size + k] * rhs[k]).sum();
        rhs[c] = (rhs[c] - s) / m[c * size + c];
    }
    true
}

/// The optimum by enumeration: each inequality row inactive, at its lower or at its upper
/// bound; `None` when no choice satisfies the KKT conditions (infeasible).
fn brute_force(p: &Owned) -> Option<(Vec<f64>, f64)> {
    let (n, ne, mi) = (p.n, p.e.len(), p.l.len());
    let mut best: Option<(Vec<f64>, f64)> = None;
    let total = 3usize.pow(mi as u32);
    for code in 0..total {
        let mut rows: Vec<(Vec<f64>, f64, bool)> = (0..ne)
            .map(|i| (p.eq[i * n..(i + 1) * n].to_vec(), p.e[i], false))
            .collect();
        let mut c = code;
        let mut skip = false;
        for i in 0..mi {
            let a = &p.a[i * n..(i + 1) * n];
            match c % 3 {
                1 if p.l[i].is_finite() => rows.push((a.to_vec(), p.l[i], true)),
                2 if p.u[i].is_finite() => {
                    rows.push((a.iter().map(|x| -x).collect(), -p.u[i], true))
                }
                1 | 2 => skip = true,
                _ => {}
            }
            c /= 3;
        }
        if skip || rows.len() > n {
            continue;
        }
        let size = n + rows.len();
        let mut m = vec![0.0; size * size];
        let mut rhs = vec![0.0; size];
        for i in 0..n {
            for k in 0..n {
                m[i * size + k] = p.h[i * n + k];
            }
            rhs[i] = -p.g[i];
        }
        for (r, (normal, bound, _)) in rows.iter().enumerate() {
            for k in 0..n {
                m[(n + r) * size + k] = normal[k];
                m[k * size + n + r] = -normal[k];
            }
            rhs[n + r] = *bound;
        }
        if !gauss(&mut m, &mut rhs, size) {
            continue;
        }
        let x = rhs[..n].to_vec();
        let multipliers_ok = rows
            .iter()
            .enumerate()
            .all(|(r, (_, _, ineq))| !ineq || rhs[n + r] >= -1e-9);
        if multipliers_ok && p.violation(&x) < 1e-9 {
            let cost = p.cost(&x);
            if best.as_ref().is_none_or(|(_, c)| cost < *c) {
                best = Some((x, cost));
            }
        }
    }
    best
}

#[test]
fn random_feasible_problems_match_the_enumeration() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut qp = Qp::new(6, 8);
    let mut active_seen = 0;
    for trial in 0..400 {
        let n = 1 + trial % 6;
        let ne = (trial / 6) % 3 % (n + 1).min(3);
        let mi = trial % 8;
        let p = random(&mut rng, n, ne.min(n - 1), mi, true);
        let expected = brute_force(&p).expect("a feasible problem has an optimum");
        let stats = qp
            .solve(&p.problem(), trial % 2 == 0)
            .unwrap_or_else(|e| panic!("trial {trial}: {e}"));
        let x = qp.solution(n);
        let dx = x
            .iter()
            .zip(&expected.0)
            .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(dx < 1e-7, "trial {trial}: x {x:?} vs {:?}", expected.0);
        assert!((stats.cost - expected.1).abs() < 1e-8 * (1.0 + expected.1.abs()));
        assert!(p.violation(x) < 1e-8);
        active_seen += stats.active;
        // Multipliers: ≥ 0 on inequalities, and stationarity H x + g = Σ u_k n_k.
        let mut residual: Vec<f64> = (0..n)
            .map(|i| dot(&p.h[i * n..(i + 1) * n], x) + p.g[i])
            .collect();
        for (a, u) in qp.active() {
            let (normal, sign) = match a {
                Active::Equality(i) => (&p.eq[i * n..(i + 1) * n], 1.0),
                Active::Lower(i) => (&p.a[i * n..(i + 1) * n], 1.0),
                Active::Upper(i) => (&p.a[i * n..(i + 1) * n], -1.0),
            };
            if !matches!(a, Active::Equality(_)) {
                assert!(u >= -1e-9, "trial {trial}: multiplier {u} of {a:?}");
            }
            for k in 0..n {
                residual[k] -= u * sign * normal[k];
            }
        }
        assert!(
            residual.iter().all(|r| r.abs() < 1e-7),
            "trial {trial}: stationarity {residual:?}"
        );
    }
    assert!(
        active_seen > 200,
        "the problems must exercise the active set"
    );
}

#[test]
fn infeasible_problems_are_reported() {
    let mut qp = Qp::new(3, 8);
    // x ≥ 1 and x ≤ 0.
    let p = Owned {
        n: 1,
        h: vec![1.0],
        g: vec![0.0],
        eq: vec![],
        e: vec![],
        a: vec![1.0, 1.0],
        l: vec![1.0, f64::NEG_INFINITY],
        u: vec![f64::INFINITY, 0.0],
    };
    let err = qp.solve(&p.problem(), false).unwrap_err();
    assert!(matches!(err, QpError::Infeasible { .. }), "{err}");
    assert!(err.to_string().contains("infeasible"));
    // Random shifted boxes: the solver and the enumeration agree on which have an optimum.
    let mut rng = Rng(7);
    let (mut infeasible, mut feasible) = (0, 0);
    for trial in 0..300 {
        let n = 1 + trial % 3;
        let p = random(&mut rng, n, 0, 2 + trial % 5, false);
        match (brute_force(&p), qp.solve(&p.problem(), false)) {
            (None, Err(QpError::Infeasible { .. })) => infeasible += 1,
            (Some((x, _)), Ok(_)) => {
                feasible += 1;
                let got = qp.solution(n);
                assert!(x.iter().zip(got).all(|(a, b)| (a - b).abs() < 1e-7));
            }
            (expected, got) => panic!("trial {trial}: enumeration {expected:?}, solver {got:?}"),
        }
    }
    assert!(
        infeasible > 50 && feasible > 20,
        "{infeasible} / {feasible}"
    );
}

#[test]
fn degenerate_constraints_are_handled() {
    let mut qp = Qp::new(2, 6);
    // min ½‖x − (2, 2)‖² with x₀ ≤ 1 twice, x₁ ≤ 1, x₀ + x₁ ≤ 2 (three rows through the
    // optimum (1, 1) in 2-D), and a zero row with bounds around 0.
    let p = Owned {
        n: 2,
        h: vec![1.0, 0.0, 0.0, 1.0],
        g: vec![-2.0, -2.0],
        eq: vec![],
        e: vec![],
        a: vec![1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 0.0],
        l: vec![
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
            -5.0,
            f64::NEG_INFINITY,
            -1.0,
        ],
        u: vec![1.0, 1.0, 1.0, 2.0, 1.0],
    };
    let stats = qp.solve(&p.problem(), false).unwrap();
    let x = qp.solution(2);
    assert!(
        (x[0] - 1.0).abs() < 1e-12 && (x[1] - 1.0).abs() < 1e-12,
        "{x:?}"
    );
    assert!(stats.active <= 2);
    // A zero row whose bounds exclude 0 cannot hold.
    let mut bad = p;
    bad.l[4] = 0.5;
    assert!(matches!(
        qp.solve(&bad.problem(), false),
        Err(QpError::Infeasible { row: 4, .. })
    ));
    // Dependent equalities and a Hessian that is not positive definite.
    let dependent = Owned {
        n: 2,
        h: vec![1.0, 0.0, 0.0, 1.0],
        g: vec![0.0, 0.0],
        eq: vec![1.0, 1.0, 2.0, 2.0],
        e: vec![1.0, 2.0],
        a: vec![],
        l: vec![],
        u: vec![],
    };
    assert!(matches!(
        qp.solve(&dependent.problem(), false),
        Err(QpError::DependentEqualities { row: 1 })
    ));
    let indefinite = Owned {
        h: vec![1.0, 2.0, 2.0, 1.0],
        eq: vec![],
        e: vec![],
        ..dependent
    };
    assert!(matches!(
        qp.solve(&indefinite.problem(), false),
        Err(QpError::NotPositiveDefinite { column: 1 })
    ));
}

#[test]
fn a_warm_start_gives_the_same_optimum_in_no_more_iterations() {
    let mut rng = Rng(42);
    let (mut warm_qp, mut cold_qp) = (Qp::new(6, 10), Qp::new(6, 10));
    let mut p = random(&mut rng, 6, 1, 10, true);
    let (mut warm_iterations, mut cold_iterations) = (0, 0);
    for _ in 0..50 {
        // A slowly drifting problem, as from one control tick to the next.
        for gi in p.g.iter_mut() {
            *gi += 0.05 * rng.next();
        }
        let warm = warm_qp.solve(&p.problem(), true).unwrap();
        let cold = cold_qp.solve(&p.problem(), false).unwrap();
        let (a, b) = (warm_qp.solution(6), cold_qp.solution(6));
        assert!(a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9));
        warm_iterations += warm.iterations;
        cold_iterations += cold.iterations;
    }
    assert!(
        warm_iterations <= cold_iterations,
        "{warm_iterations} > {cold_iterations}"
    );
}

#[test]
fn shapes_are_checked() {
    let mut qp = Qp::new(2, 2);
    let p = Owned {
        n: 3,
        h: vec![1.0; 9],
        g: vec![0.0; 3],
        eq: vec![],
        e: vec![],
        a: vec![],
        l: vec![],
        u: vec![],
    };
    assert!(matches!(
        qp.solve(&p.problem(), false),
        Err(QpError::Shape(_))
    ));
}
