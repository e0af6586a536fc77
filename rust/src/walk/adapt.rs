//! Step adaptation in place and time from the measured divergent component of motion (DCM), as
//! Khadiv et al. (2016, 2020) and Shafiee, Romualdi et al. (2019) choose the next footstep.
//!
//! In single support with the ZMP at the stance point p, the linear inverted pendulum's DCM
//! ξ = c + ċ/ω (ω = √(g/z_c)) moves away from p as ξ(t) = p + (ξ₀ − p) e^{ω t}. At the next
//! touchdown, τ from now, it is ξ_T = p + (ξ − p) σ with σ = e^{ω τ}; the offset of the DCM from
//! the new foothold u, b = ξ_T − u, is what the next step starts with. The nominal walk has its
//! own (u₀, σ₀, b₀) — from the pattern's DCM; the adapter chooses u and σ to keep b near b₀:
//!
//! ```text
//! min  α_u ‖u − u₀‖² + α_σ (σ − σ₀)² + α_b ‖p + (ξ − p) σ − u − b₀‖²
//! s.t. u in the step region (a box in the stance foot's frame), σ ∈ [σ_min, σ_max]
//! ```
//!
//! a convex QP in three variables with box constraints, solved exactly by enumerating the
//! 27 active sets (each variable free, at its lower or at its upper bound) and keeping the best
//! point that satisfies its bounds. With ξ on the nominal DCM the solution is the nominal step.

/// Where one step may land, in the stance foot's frame: `dx` forward, `dy` towards the
/// swinging foot's side (the robot's step limits, resolved) [m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepBox {
    /// Largest step forward [m].
    pub forward: f64,
    /// Largest step backward [m].
    pub backward: f64,
    /// Widest stance (sole centres) [m].
    pub outward: f64,
    /// Narrowest stance [m] (keeps the feet from crossing).
    pub inward: f64,
}

/// Weights of the adapter's objective.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptWeights {
    /// On the foothold's change [1/m²].
    pub foothold: f64,
    /// On σ = e^{ω τ}'s change.
    pub timing: f64,
    /// On the DCM offset's change at touchdown [1/m²]: the priority.
    pub offset: f64,
}

impl Default for AdaptWeights {
    fn default() -> Self {
        Self {
            foothold: 1.0,
            timing: 0.1,
            offset: 1e4,
        }
    }
}

/// The nominal step the adapter starts from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NominalStep {
    /// Foothold (sole centre) [m], world.
    pub foothold: [f64; 2],
    /// Time left to touchdown [s].
    pub remaining: f64,
    /// The DCM's offset from the foothold at touchdown [m], world.
    pub offset: [f64; 2],
}

/// What the adapter chose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptedStep {
    /// Foothold [m], world.
    pub foothold: [f64; 2],
    /// Time left to touchdown [s].
    pub remaining: f64,
    /// The DCM's offset from the foothold at touchdown it leads to [m], world.
    pub offset: [f64; 2],
    /// True when a bound is active (the step region or the timing limits the recovery).
    pub saturated: bool,
}

/// The problem in the stance frame: x = (dx, dy, σ).
struct Problem {
    h: [[f64; 3]; 3],
    g: [f64; 3],
    lo: [f64; 3],
    hi: [f64; 3],
}

impl Problem {
    fn value(&self, x: &[f64; 3]) -> f64 {
        let mut v = 0.0;
        for i in 0..3 {
            v += self.g[i] * x[i];
            for j in 0..3 {
                v += 0.5 * x[i] * self.h[i][j] * x[j];
            }
        }
        v
    }

    /// The minimiser with the variables of `fixed` (0 free, 1 lower, 2 upper) at their bounds;
    /// None when the free block is singular.
    fn solve_with(&self, fixed: [u8; 3]) -> Option<[f64; 3]> {
        let mut x = [0.0; 3];
        let free: Vec<usize> = (0..3).filter(|&i| fixed[i] == 0).collect();
        for i in 0..3 {
            x[i] = match fixed[i] {
                1 => self.lo[i],
                2 => self.hi[i],
                _ => 0.0,
            };
        }
        // H_ff x_f = −(g_f + H_fb x_b)
        let n = free.len();
        let mut a = [[0.0; 3]; 3];
        let mut b = [0.0; 3];
        for (r, &i) in free.iter().enumerate() {
            b[r] = -self.g[i];
            for j in 0..3 {
                if fixed[j] != 0 {
                    b[r] -= self.h[i][j] * x[j];
                }
            }
            for (c, &j) in free.iter().enumerate() {
                a[r][c] = self.h[i][j];
            }
        }
        let y = solve_small(&mut a, &mut b, n)?;
        for (r, &i) in free.iter().enumerate() {
            x[i] = y[r];
        }
        Some(x)
    }
}

/// Gaussian elimination with partial pivoting on the leading n × n block.
fn solve_small(a: &mut [[f64; 3]; 3], b: &mut [f64; 3], n: usize) -> Option<[f64; 3]> {
    for k in 0..n {
        let p = (k..n).max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))?;
        if a[p][k].abs() < 1e-14 {
            return None;
        }
        a.swap(k, p);
        b.swap(k, p);
        let pivot = a[k];
        for i in k + 1..n {
            let f = a[i][k] / pivot[k];
            for (x, p) in a[i][k..n].iter_mut().zip(&pivot[k..n]) {
                *x -= f * p;
            }
            b[i] -= f * b[k];
        }
    }
    let mut x = [0.0; 3];
    for i in (0..n).rev() {
        let mut s = b[i];
        for j in i + 1..n {
            s -= a[i][j] * x[j];
        }
        x[i] = s / a[i][i];
    }
    Some(x)
}

/// The next step for the measured DCM `dcm` (world (x, y) [m]) with the ZMP at `stance`
/// (world [m]) on a stance foot heading `stance_yaw` [rad], the swinging foot on `side` (+1
/// left, −1 right), the pendulum's `omega` [1/s]; the step within `region` (from the stance
/// sole centre `sole`), its remaining time within [`min_remaining`, `max_remaining`] [s].
#[allow(clippy::too_many_arguments)]
pub fn adapt_step(
    dcm: [f64; 2],
    stance: [f64; 2],
    sole: [f64; 2],
    stance_yaw: f64,
    side: f64,
    omega: f64,
    nominal: &NominalStep,
    region: &StepBox,
    (min_remaining, max_remaining): (f64, f64),
    weights: &AdaptWeights,
) -> AdaptedStep {
    let (c, s) = (stance_yaw.cos(), stance_yaw.sin());
    // world ↔ stance frame (x forward, y towards the swing side) about the sole centre
    let to_local = |p: [f64; 2]| {
        let (ex, ey) = (p[0] - sole[0], p[1] - sole[1]);
        [c * ex + s * ey, side * (-s * ex + c * ey)]
    };
    let to_world = |l: [f64; 2]| {
        let y = side * l[1];
        [sole[0] + c * l[0] - s * y, sole[1] + s * l[0] + c * y]
    };
    let rot = |v: [f64; 2]| [c * v[0] + s * v[1], side * (-s * v[0] + c * v[1])];
    let p = to_local(stance);
    let e = {
        let d = to_local(dcm);
        [d[0] - p[0], d[1] - p[1]]
    };
    let u0 = to_local(nominal.foothold);
    let b0 = rot(nominal.offset);
    let sigma0 = (omega * nominal.remaining).exp();
    let (sigma_lo, sigma_hi) = (
        (omega * min_remaining).exp(),
        (omega * max_remaining.max(min_remaining)).exp(),
    );
    // residual of the offset: r = p + e σ − u − b0, linear in x = (u, σ)
    let (wu, ws, wb) = (weights.foothold, weights.timing, weights.offset);
    let mut h = [[0.0; 3]; 3];
    let mut g = [0.0; 3];
    for a in 0..2 {
        // α_u (u_a − u0_a)²
        h[a][a] += 2.0 * wu;
        g[a] -= 2.0 * wu * u0[a];
        // α_b (e_a σ − u_a + (p_a − b0_a))²: gradient of the row [−1 on u_a, e_a on σ]
        let k = p[a] - b0[a];
        h[a][a] += 2.0 * wb;
        h[a][2] -= 2.0 * wb * e[a];
        h[2][a] -= 2.0 * wb * e[a];
        h[2][2] += 2.0 * wb * e[a] * e[a];
        g[a] -= 2.0 * wb * k;
        g[2] += 2.0 * wb * e[a] * k;
    }
    h[2][2] += 2.0 * ws;
    g[2] -= 2.0 * ws * sigma0;
    let problem = Problem {
        h,
        g,
        lo: [-region.backward, region.inward, sigma_lo],
        hi: [region.forward, region.outward, sigma_hi],
    };
    let mut best: Option<([f64; 3], f64, bool)> = None;
    for code in 0..27u8 {
        let fixed = [code % 3, (code / 3) % 3, code / 9];
        let Some(x) = problem.solve_with(fixed) else {
            continue;
        };
        let inside = (0..3).all(|i| x[i] >= problem.lo[i] - 1e-12 && x[i] <= problem.hi[i] + 1e-12);
        if !inside {
            continue;
        }
        let v = problem.value(&x);
        if best.is_none_or(|(_, bv, _)| v < bv) {
            best = Some((x, v, fixed != [0, 0, 0]));
        }
    }
    let (x, _, saturated) = best.unwrap_or(([u0[0], u0[1], sigma0], 0.0, true));
    let foothold = to_world([x[0], x[1]]);
    let remaining = x[2].max(1.0).ln() / omega;
    let dcm_td = [p[0] + e[0] * x[2], p[1] + e[1] * x[2]];
    let offset_local = [dcm_td[0] - x[0], dcm_td[1] - x[1]];
    // back to world axes (a direction: rotate only)
    let oy = side * offset_local[1];
    AdaptedStep {
        foothold,
        remaining,
        offset: [c * offset_local[0] - s * oy, s * offset_local[0] + c * oy],
        saturated,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const OMEGA: f64 = 3.8;
    const REGION: StepBox = StepBox {
        forward: 0.3,
        backward: 0.2,
        outward: 0.35,
        inward: 0.16,
    };
    /// The right foot stands at (0, −0.1), the left swings to (0.2, 0.1), 0.4 s left.
    const STANCE: [f64; 2] = [0.0, -0.1];
    const FOOTHOLD: [f64; 2] = [0.2, 0.1];
    const DCM: [f64; 2] = [0.05, -0.06];

    fn nominal(dcm: [f64; 2], stance: [f64; 2], foothold: [f64; 2], remaining: f64) -> NominalStep {
        let sigma = (OMEGA * remaining).exp();
        let td = [
            stance[0] + (dcm[0] - stance[0]) * sigma,
            stance[1] + (dcm[1] - stance[1]) * sigma,
        ];
        NominalStep {
            foothold,
            remaining,
            offset: [td[0] - foothold[0], td[1] - foothold[1]],
        }
    }

    /// The adapted step of a left swing from the right foot at `stance`, heading `yaw`.
    fn adapt(dcm: [f64; 2], stance: [f64; 2], yaw: f64, n: &NominalStep) -> AdaptedStep {
        let w = AdaptWeights::default();
        adapt_step(
            dcm,
            stance,
            stance,
            yaw,
            1.0,
            OMEGA,
            n,
            &REGION,
            (0.1, 0.8),
            &w,
        )
    }

    #[test]
    fn on_the_nominal_dcm_the_step_is_the_nominal_one() {
        let n = nominal(DCM, STANCE, FOOTHOLD, 0.4);
        let a = adapt(DCM, STANCE, 0.0, &n);
        assert!((a.foothold[0] - 0.2).abs() < 1e-12 && (a.foothold[1] - 0.1).abs() < 1e-12);
        assert!((a.remaining - 0.4).abs() < 1e-12 && !a.saturated);
    }

    #[test]
    fn a_forward_push_moves_the_foothold_by_the_grown_error() {
        let n = nominal(DCM, STANCE, FOOTHOLD, 0.4);
        let a = adapt([DCM[0] + 0.02, DCM[1]], STANCE, 0.0, &n);
        // the offset is kept (nearly), the foothold moves by u − u₀ = (ξ − p) σ − (ξ₀ − p) σ₀:
        // the error grown over the time left, and the nominal DCM's growth over the (slightly
        // shorter) remaining time
        assert!((a.offset[0] - n.offset[0]).abs() < 1e-3, "{a:?}");
        let (sigma, sigma0) = ((OMEGA * a.remaining).exp(), (OMEGA * 0.4_f64).exp());
        let moved = 0.07 * sigma - 0.05 * sigma0;
        assert!(
            (a.foothold[0] - 0.2 - moved).abs() < 1e-3,
            "{a:?} vs {moved}"
        );
        assert!(a.remaining <= 0.4 + 1e-9);
    }

    #[test]
    fn the_region_bounds_the_step_and_the_timing_takes_the_rest() {
        let n = nominal(DCM, STANCE, FOOTHOLD, 0.4);
        let a = adapt([DCM[0] + 0.15, DCM[1]], STANCE, 0.0, &n);
        assert!(a.saturated);
        assert!((a.foothold[0] - REGION.forward).abs() < 1e-9, "{a:?}");
        assert!(a.remaining < 0.4, "the step comes sooner: {a:?}");
    }

    #[test]
    fn a_push_towards_the_stance_foot_never_crosses_the_feet() {
        let n = nominal(DCM, STANCE, FOOTHOLD, 0.4);
        let pushed = [DCM[0], DCM[1] - 0.2];
        let a = adapt(pushed, STANCE, 0.0, &n);
        assert!(a.foothold[1] >= STANCE[1] + REGION.inward - 1e-9, "{a:?}");
        // a yawed stance frame gives the same step, rotated
        let yaw: f64 = 0.7;
        let r = |v: [f64; 2]| {
            [
                yaw.cos() * v[0] - yaw.sin() * v[1],
                yaw.sin() * v[0] + yaw.cos() * v[1],
            ]
        };
        let turned = NominalStep {
            foothold: r(n.foothold),
            remaining: n.remaining,
            offset: r(n.offset),
        };
        let b = adapt(r(pushed), r(STANCE), yaw, &turned);
        let expected = r(a.foothold);
        assert!((b.foothold[0] - expected[0]).abs() < 1e-9);
        assert!((b.foothold[1] - expected[1]).abs() < 1e-9);
        assert!((b.remaining - a.remaining).abs() < 1e-9);
    }
}
