//! Discrete algebraic Riccati equation
//! `P = AᵀPA − AᵀPB (R + BᵀPB)⁻¹ BᵀPA + Q` (paper eq. 7a).
//!
//! Solved by the structure-preserving doubling algorithm (SDA; Chu, Fan & Lin, 2005), which
//! converges quadratically to the stabilizing solution, followed by Newton (Kleinman–Hewer)
//! corrections whose Stein equations are solved by doubling as well. Before iterating, the
//! problem is checked for stabilizability and detectability so that a problem without a
//! stabilizing solution is reported as such instead of returning a non-stabilizing matrix.

use nalgebra::{DMatrix, SMatrix};

use super::error::{DareError, Defect};
use super::modes::{spectral_radius, undetectable_mode, unstabilizable_mode};

/// The result of a Riccati computation.
pub type Result<T> = std::result::Result<T, DareError>;

/// Solver settings.
#[derive(Debug, Clone)]
pub struct DareOptions {
    /// Stop doubling when the relative change of P falls below this.
    pub tolerance: f64,
    /// Doubling steps allowed (each squares the convergence factor).
    pub max_iterations: usize,
    /// Newton corrections applied while the relative residual exceeds `polish_below`.
    pub max_newton_steps: usize,
    /// Target relative residual of the Newton polish.
    pub polish_below: f64,
    /// Largest relative residual accepted as a solution.
    pub max_residual: f64,
    /// Names of the state components, used in error messages.
    pub state_names: Vec<String>,
}

impl Default for DareOptions {
    fn default() -> Self {
        Self {
            tolerance: 1e-15,
            max_iterations: 64,
            max_newton_steps: 10,
            polish_below: 1e-14,
            max_residual: 1e-9,
            state_names: Vec::new(),
        }
    }
}

/// The stabilizing solution and what it implies.
#[derive(Debug, Clone)]
pub struct DareSolution<const N: usize, const M: usize> {
    /// Stabilizing solution P, symmetric positive semidefinite, (N, N).
    pub p: SMatrix<f64, N, N>,
    /// Optimal gain K = (R + BᵀPB)⁻¹ BᵀPA, (M, N); the control is −K x.
    pub k: SMatrix<f64, M, N>,
    /// (R + BᵀPB)⁻¹, (M, M).
    pub gain_inverse: SMatrix<f64, M, M>,
    /// Closed loop A − B K, (N, N).
    pub closed_loop: SMatrix<f64, N, N>,
    /// ‖Riccati residual‖_F / ‖P‖_F.
    pub residual: f64,
    /// Doubling steps plus Newton steps taken.
    pub iterations: usize,
    /// A proven bound ρ(A − B K) ≤ ‖(A − B K)^m‖∞^{1/m} < 1 for the first power of two m at
    /// which the norm fell to ½ or below — the stability check, without an eigensolver.
    pub stability_bound: f64,
}

impl<const N: usize, const M: usize> DareSolution<N, M> {
    /// Spectral radius of the closed loop (< 1), from its Schur form (computed on each call).
    pub fn spectral_radius(&self) -> f64 {
        spectral_radius(&to_dynamic(&self.closed_loop)).unwrap_or(f64::NAN)
    }
}

/// ‖A^m‖∞^{1/m} for the first m = 2^k (k ≤ 60) with ‖A^m‖∞ ≤ ½, an upper bound of ρ(A) that
/// proves stability (ρ(A) ≤ ‖A^m‖^{1/m} for any norm); `None` when no square gets there.
/// The margin ½ dwarfs the round-off of the few 6×6 squarings this takes.
#[inline(always)]
fn stability_bound<const N: usize>(a: &SMatrix<f64, N, N>) -> Option<f64> {
    let mut power = *a;
    let mut m = 1.0_f64;
    for _ in 0..60 {
        let norm = power.abs().column_sum().amax(); // max row sum
        if !norm.is_finite() {
            return None;
        }
        if norm <= 0.5 {
            return Some(norm.powf(1.0 / m));
        }
        power = mul(&power, &power);
        m *= 2.0;
    }
    None
}

fn is_finite<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> bool {
    m.iter().all(|x| x.is_finite())
}

/// `a · b` for the small fixed sizes of the Riccati iteration, as column axpys over contiguous
/// columns (which the compiler vectorizes; nalgebra's generic product does not for 6×6).
#[inline(always)]
fn mul<const R: usize, const K: usize, const C: usize>(
    a: &SMatrix<f64, R, K>,
    b: &SMatrix<f64, K, C>,
) -> SMatrix<f64, R, C> {
    let mut c = SMatrix::<f64, R, C>::zeros();
    let (a, b) = (a.as_slice(), b.as_slice());
    for (j, cj) in c.as_mut_slice().chunks_exact_mut(R).enumerate() {
        for (k, ak) in a.chunks_exact(R).enumerate() {
            let bkj = b[j * K + k];
            for (ci, ai) in cj.iter_mut().zip(ak) {
                *ci += ai * bkj;
            }
        }
    }
    c
}

/// `aᵀ · b`.
#[inline(always)]
fn mul_tn<const K: usize, const R: usize, const C: usize>(
    a: &SMatrix<f64, K, R>,
    b: &SMatrix<f64, K, C>,
) -> SMatrix<f64, R, C> {
    mul(&a.transpose(), b)
}

fn symmetrize<const N: usize>(m: &mut SMatrix<f64, N, N>) {
    let t = m.transpose();
    *m += t;
    *m *= 0.5;
}

fn to_dynamic<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_fn(R, C, |i, j| m[(i, j)])
}

/// Checks that the problem data are admissible: finite, Q symmetric PSD, R symmetric PD.
fn validate<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
) -> Result<()> {
    for (name, ok) in [
        ("A", is_finite(a)),
        ("B", is_finite(b)),
        ("Q", is_finite(q)),
        ("R", is_finite(r)),
    ] {
        if !ok {
            return Err(DareError::InvalidData(format!(
                "Riccati data {name} contains NaN or Inf"
            )));
        }
    }
    let sym_tol = |m: f64| 1e-12 * m.max(f64::MIN_POSITIVE);
    if (q - q.transpose()).amax() > sym_tol(q.amax()) {
        return Err(DareError::InvalidData(
            "state weight Q must be symmetric".into(),
        ));
    }
    if (r - r.transpose()).amax() > sym_tol(r.amax()) {
        return Err(DareError::InvalidData(
            "input weight R must be symmetric".into(),
        ));
    }
    let q_min = nalgebra::SymmetricEigen::new(to_dynamic(q))
        .eigenvalues
        .min();
    if q_min < -1e-12 * q.amax() {
        return Err(DareError::InvalidData(format!(
            "state weight Q must be positive semidefinite (smallest eigenvalue {q_min:.3e})"
        )));
    }
    let r_min = nalgebra::SymmetricEigen::new(to_dynamic(r))
        .eigenvalues
        .min();
    if r_min.is_nan() || r_min <= 0.0 {
        return Err(DareError::InvalidData(format!(
            "input weight R must be positive definite (smallest eigenvalue {r_min:.3e})"
        )));
    }
    Ok(())
}

/// Relative residual ‖F(P) − P‖_F / ‖P‖_F, and the gain pieces at P.
struct Evaluation<const N: usize, const M: usize> {
    residual: SMatrix<f64, N, N>,
    k: SMatrix<f64, M, N>,
    gain_inverse: SMatrix<f64, M, M>,
}

#[inline(always)]
fn evaluate<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
    p: &SMatrix<f64, N, N>,
) -> Result<Evaluation<N, M>> {
    let pb = mul(p, b);
    let gain_inverse = (r + mul_tn(b, &pb)).try_inverse().ok_or_else(|| {
        DareError::NoStabilizingSolution("R + BᵀPB is singular: no optimal gain exists".into())
    })?;
    let k = mul(&gain_inverse, &mul_tn(&pb, a));
    let a_t = a.transpose();
    let mut residual = mul(&mul(&a_t, p), a) - mul(&mul(&a_t, &pb), &k) + q - p;
    symmetrize(&mut residual);
    Ok(Evaluation {
        residual,
        k,
        gain_inverse,
    })
}

/// The relative residual ‖F(P) − P‖_F / ‖P‖_F of a candidate solution `p` (∞ when
/// R + BᵀPB is singular).
pub fn relative_residual<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
    p: &SMatrix<f64, N, N>,
) -> f64 {
    match evaluate(a, b, q, r, p) {
        Ok(eval) => eval.residual.norm() / p.norm().max(f64::MIN_POSITIVE),
        Err(_) => f64::INFINITY,
    }
}

/// Solves the Stein equation X = Aᵀ X A + W by doubling (requires ρ(A) < 1).
#[inline(always)]
fn solve_stein<const N: usize>(
    a: &SMatrix<f64, N, N>,
    w: &SMatrix<f64, N, N>,
    max_iterations: usize,
) -> SMatrix<f64, N, N> {
    let mut x = *w;
    let mut ak = *a;
    for _ in 0..max_iterations {
        let step = mul(&mul_tn(&ak, &x), &ak);
        x += step;
        ak = mul(&ak, &ak);
        if step.norm() <= f64::EPSILON * x.norm() || ak.amax() < f64::EPSILON {
            break;
        }
    }
    x
}

/// Solves the DARE for the stabilizing solution. See the module documentation.
///
/// A stabilizing solution found (closed-loop spectral radius < 1, tiny residual) proves the
/// problem well posed, so the stabilizability / detectability analysis runs only when the
/// iteration fails, to say why.
pub fn solve_dare<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
    options: &DareOptions,
) -> Result<DareSolution<N, M>> {
    validate(a, b, q, r)?;
    match iterate_dispatched(a, b, q, r, options) {
        Ok(solution) => Ok(solution),
        Err(err @ DareError::InvalidData(_)) => Err(err),
        Err(err) => Err(diagnose(a, b, q, &options.state_names).unwrap_or(err)),
    }
}

/// Explains a failed solve: the first unstabilizable or undetectable mode, if there is one.
pub fn diagnose<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    state_names: &[String],
) -> Option<DareError> {
    let (a_dyn, b_dyn, q_dyn) = (to_dynamic(a), to_dynamic(b), to_dynamic(q));
    let (mode, defect) = match unstabilizable_mode(&a_dyn, &b_dyn) {
        Some(mode) => (mode, Defect::Unstabilizable),
        None => (undetectable_mode(&a_dyn, &q_dyn)?, Defect::Undetectable),
    };
    Some(DareError::UnreachableMode {
        mode,
        defect,
        names: state_names.to_vec(),
    })
}

/// [`iterate`] compiled for AVX2 when the CPU has it: the same operations (no fused
/// multiply-add), so the same bits, on wider vectors.
fn iterate_dispatched<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
    options: &DareOptions,
) -> Result<DareSolution<N, M>> {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 is available (checked just above).
        return unsafe { iterate_avx2(a, b, q, r, options) };
    }
    iterate(a, b, q, r, options)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn iterate_avx2<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
    options: &DareOptions,
) -> Result<DareSolution<N, M>> {
    iterate(a, b, q, r, options)
}

/// Doubling plus Newton polish, without the failure analysis.
#[inline(always)]
fn iterate<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
    options: &DareOptions,
) -> Result<DareSolution<N, M>> {
    // SDA: A₀ = A, G₀ = B R⁻¹ Bᵀ, H₀ = Q; Hₖ → P.
    let r_inv = r
        .try_inverse()
        .ok_or_else(|| DareError::InvalidData("R is singular".into()))?;
    let mut ak = *a;
    let mut gk = mul(&mul(b, &r_inv), &b.transpose());
    symmetrize(&mut gk);
    let mut hk = *q;
    let identity = SMatrix::<f64, N, N>::identity();
    let mut iterations = 0;
    let mut change = f64::INFINITY;
    while iterations < options.max_iterations {
        iterations += 1;
        let w_inv = (identity + mul(&gk, &hk)).try_inverse().ok_or_else(|| {
            DareError::NoStabilizingSolution("doubling broke down: I + G H is singular".into())
        })?;
        let w_a = mul(&w_inv, &ak);
        let w_g = mul(&w_inv, &gk);
        let mut h_next = hk + mul(&mul_tn(&ak, &hk), &w_a);
        let mut g_next = gk + mul(&mul(&ak, &w_g), &ak.transpose());
        symmetrize(&mut h_next);
        symmetrize(&mut g_next);
        ak = mul(&ak, &w_a);
        change = (h_next - hk).norm() / h_next.norm().max(f64::MIN_POSITIVE);
        hk = h_next;
        gk = g_next;
        if !change.is_finite() {
            break;
        }
        if change <= options.tolerance {
            break;
        }
    }
    if change.is_nan() || change > options.tolerance.max(1e-12) {
        return Err(DareError::NotConverged {
            what: "Riccati doubling (SDA)",
            iterations,
            change,
        });
    }

    // Newton polish: P ← P + X with X = Acᵀ X Ac + (F(P) − P).
    let mut p = hk;
    let mut eval = evaluate(a, b, q, r, &p)?;
    let p_norm = |p: &SMatrix<f64, N, N>| p.norm().max(f64::MIN_POSITIVE);
    for _ in 0..options.max_newton_steps {
        if eval.residual.norm() / p_norm(&p) <= options.polish_below {
            break;
        }
        let closed = a - mul(b, &eval.k);
        let mut candidate = p + solve_stein(&closed, &eval.residual, 64);
        symmetrize(&mut candidate);
        let next = evaluate(a, b, q, r, &candidate)?;
        iterations += 1;
        if next.residual.norm() / p_norm(&candidate) >= eval.residual.norm() / p_norm(&p) {
            break; // round-off floor reached
        }
        p = candidate;
        eval = next;
    }
    let closed_loop = a - mul(b, &eval.k);
    // Stability by a norm of a power; the eigensolver only when that cannot decide.
    let stability_bound = match stability_bound(&closed_loop) {
        Some(bound) => bound,
        None => {
            let rho =
                spectral_radius(&to_dynamic(&closed_loop)).ok_or(DareError::NotConverged {
                    what: "closed-loop eigenvalues (Schur)",
                    iterations: 10_000,
                    change,
                })?;
            if rho.is_nan() || rho >= 1.0 {
                return Err(DareError::NoStabilizingSolution(format!(
                    "the Riccati solution does not stabilize: closed-loop spectral radius \
                     {rho:.12e}"
                )));
            }
            rho
        }
    };
    let residual = eval.residual.norm() / p_norm(&p);
    if residual.is_nan() || residual > options.max_residual {
        return Err(DareError::NotConverged {
            what: "Riccati equation (relative residual)",
            iterations,
            change: residual,
        });
    }
    Ok(DareSolution {
        p,
        k: eval.k,
        gain_inverse: eval.gain_inverse,
        closed_loop,
        residual,
        iterations,
        stability_bound,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix1, Matrix2, Vector2};

    #[test]
    fn scalar_riccati_matches_closed_form() {
        // p = a²p − a²p²b²/(r + b²p) + q  ⇒  closed form of the quadratic.
        let (a, b, q, r) = (1.2_f64, 0.5_f64, 2.0_f64, 0.3_f64);
        let sol = solve_dare(
            &Matrix1::new(a),
            &Matrix1::new(b),
            &Matrix1::new(q),
            &Matrix1::new(r),
            &DareOptions::default(),
        )
        .unwrap();
        // b²p² + (r − a²r − q b²) p − q r = 0
        let (qa, qb, qc) = (b * b, r - a * a * r - q * b * b, -q * r);
        let exact = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
        assert!((sol.p[(0, 0)] - exact).abs() < 1e-12 * exact);
        assert!(sol.spectral_radius() < 1.0);
        assert!(sol.spectral_radius() <= sol.stability_bound && sol.stability_bound < 1.0);
    }

    #[test]
    fn double_integrator_residual_is_tiny() {
        let dt = 0.01;
        let a = Matrix2::new(1.0, dt, 0.0, 1.0);
        let b = Vector2::new(dt * dt / 2.0, dt);
        let sol = solve_dare(
            &a,
            &b,
            &Matrix2::new(1.0, 0.0, 0.0, 0.0),
            &Matrix1::new(1e-4),
            &DareOptions::default(),
        )
        .unwrap();
        assert!(sol.residual < 1e-12, "residual {}", sol.residual);
    }

    #[test]
    fn unweighted_integrator_is_refused() {
        let a = Matrix2::new(1.0, 0.0, 0.0, 1.0);
        let b = Matrix2::identity();
        let q = Matrix2::new(1.0, 0.0, 0.0, 0.0);
        let options = DareOptions {
            state_names: vec!["x".into(), "h".into()],
            ..Default::default()
        };
        let err = solve_dare(&a, &b, &q, &Matrix2::identity(), &options).unwrap_err();
        let msg = err.to_string();
        match err {
            DareError::UnreachableMode { mode, defect, .. } => {
                assert_eq!(defect, Defect::Undetectable);
                assert_eq!(mode.states, vec![1]);
                assert!(
                    msg.contains("the mode of h") && msg.contains("detectable"),
                    "{msg}"
                );
            }
            other => panic!("unexpected {other:?}"),
        }
    }

    /// The AVX2 build of the iteration gives the portable one's bits (no fused multiply-add).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_iteration_is_bit_identical() {
        if !std::is_x86_feature_detected!("avx2") {
            return;
        }
        // One axis of Kajita's cart with integral action (4 states).
        let (dt, t2) = (0.005, 0.3 / 9.81);
        let a = SMatrix::<f64, 4, 4>::from_row_slice(&[
            1.0,
            1.0,
            dt,
            dt * dt / 2.0 - t2, //
            0.0,
            1.0,
            dt,
            dt * dt / 2.0, //
            0.0,
            0.0,
            1.0,
            dt, //
            0.0,
            0.0,
            0.0,
            1.0,
        ]);
        let b = SMatrix::<f64, 4, 1>::new(
            dt * dt * dt / 6.0 - t2 * dt,
            dt * dt * dt / 6.0,
            dt * dt / 2.0,
            dt,
        );
        let mut q = SMatrix::<f64, 4, 4>::zeros();
        q[(0, 0)] = 1.0;
        let r = Matrix1::new(1e-6);
        let options = DareOptions::default();
        let plain = iterate(&a, &b, &q, &r, &options).unwrap();
        // SAFETY: AVX2 checked above.
        let wide = unsafe { iterate_avx2(&a, &b, &q, &r, &options) }.unwrap();
        assert_eq!(plain.p, wide.p);
        assert_eq!(plain.k, wide.k);
        assert_eq!(plain.closed_loop, wide.closed_loop);
        assert_eq!(plain.stability_bound, wide.stability_bound);
    }

    #[test]
    fn indefinite_r_is_refused() {
        let err = solve_dare(
            &Matrix1::new(1.0),
            &Matrix1::new(1.0),
            &Matrix1::new(1.0),
            &Matrix1::new(-1.0),
            &DareOptions::default(),
        )
        .unwrap_err();
        assert!(matches!(err, DareError::InvalidData(_)));
    }
}
