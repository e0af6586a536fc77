//! The ground reaction the planned motion needs, its ZMP, and its split over the stance feet.
//!
//! The total reaction follows from the centroidal Newton–Euler equations
//! ḣ = A_g v̇ + Ȧ_g v = Σ f_c + M g. Double support is a closed chain: the total wrench is split
//! between the feet by where its ZMP lies on the segment joining the soles (α to the left foot,
//! 1 − α to the right, α ∈ [0, 1]), each foot getting its share of the force and of the moment
//! that is left once the shares of force act at the sole centres. Normal forces stay ≥ 0
//! whenever the total one is.
//!
//! What one sole can transmit is its contact wrench cone ([`wrench_cone`]): the wrenches of
//! forces at its four corners, each inside its friction pyramid — unilateral, the centre of
//! pressure inside the rectangle, friction, and the yaw moment those allow (Caron, Pham and
//! Nakamura, *Stability of surface contacts for humanoid robots*, ICRA 2015).

use crate::dynamics::spatial::{Force, M3, V3};

/// Rows of a contact wrench cone.
pub const CONE_ROWS: usize = 16;

/// The contact wrench cone of a rectangular sole of `half` = (half-length, half-width) [m]
/// with friction pyramid half-width `mu` per tangent axis, in the sole's frame: a wrench
/// w = [f; τ] (τ about the sole centre) can be transmitted iff C w ≤ 0 for the rows C (16 × 6).
pub fn wrench_cone_local(half: [f64; 2], mu: f64) -> [[f64; 6]; CONE_ROWS] {
    let [x, y] = half;
    let s = -(x + y) * mu;
    [
        // friction: |f_x| ≤ μ f_z, |f_y| ≤ μ f_z
        [-1.0, 0.0, -mu, 0.0, 0.0, 0.0],
        [1.0, 0.0, -mu, 0.0, 0.0, 0.0],
        [0.0, -1.0, -mu, 0.0, 0.0, 0.0],
        [0.0, 1.0, -mu, 0.0, 0.0, 0.0],
        // centre of pressure: |τ_x| ≤ Y f_z, |τ_y| ≤ X f_z
        [0.0, 0.0, -y, -1.0, 0.0, 0.0],
        [0.0, 0.0, -y, 1.0, 0.0, 0.0],
        [0.0, 0.0, -x, 0.0, -1.0, 0.0],
        [0.0, 0.0, -x, 0.0, 1.0, 0.0],
        // yaw: τ_min ≤ τ_z ≤ τ_max
        [-y, -x, s, mu, mu, -1.0],
        [-y, x, s, mu, -mu, -1.0],
        [y, -x, s, -mu, mu, -1.0],
        [y, x, s, -mu, -mu, -1.0],
        [y, x, s, mu, mu, 1.0],
        [y, -x, s, mu, -mu, 1.0],
        [-y, x, s, -mu, mu, 1.0],
        [-y, -x, s, -mu, -mu, 1.0],
    ]
}

/// [`wrench_cone_local`] for a sole whose frame has world orientation `rot`, on wrenches in
/// world axes: C_world = C_local · diag(Rᵀ, Rᵀ).
pub fn wrench_cone(half: [f64; 2], mu: f64, rot: &M3) -> [[f64; 6]; CONE_ROWS] {
    let local = wrench_cone_local(half, mu);
    local.map(|row| {
        let f = rot * V3::new(row[0], row[1], row[2]);
        let t = rot * V3::new(row[3], row[4], row[5]);
        [f.x, f.y, f.z, t.x, t.y, t.z]
    })
}

/// The largest C w of a cone's rows (≤ 0: inside), w = [force; moment] in the rows' axes.
pub fn cone_excess(cone: &[[f64; 6]; CONE_ROWS], w: &Force) -> f64 {
    let w = w.to_array();
    cone.iter()
        .map(|row| row.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>())
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The total reaction and its split.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReactionSplit {
    /// ZMP of the total reaction on the stance soles' mean height [m].
    pub zmp: [f64; 2],
    /// Per-foot wrenches (left, right): [force; moment about the sole centre], world axes
    /// [N, N·m]; zero for a swing foot.
    pub wrenches: [Force; 2],
}

/// Mean height of the stance soles [m].
fn stance_height(soles: [V3; 2], stance: [bool; 2]) -> f64 {
    let n_stance = stance.iter().filter(|s| **s).count().max(1) as f64;
    (0..2)
        .filter(|&i| stance[i])
        .map(|i| soles[i].z)
        .sum::<f64>()
        / n_stance
}

/// The ZMP [m] on the plane z = `ground` of a reaction `force` [N] with `moment_com` [N·m]
/// about the COM `com` [m] (the COM's ground projection when the force does not push up).
fn zmp_at(force: V3, moment_com: V3, com: V3, ground: f64) -> [f64; 2] {
    let height = com.z - ground;
    if force.z > 1e-9 {
        [
            com.x - (moment_com.y + height * force.x) / force.z,
            com.y + (moment_com.x - height * force.y) / force.z,
        ]
    } else {
        [com.x, com.y]
    }
}

/// The ZMP [m] of the per-foot `wrenches` ([force; moment about the sole centre], world axes)
/// at `soles` [m], on the stance soles' mean height.
pub fn zmp_of(wrenches: &[Force; 2], soles: [V3; 2], com: V3, stance: [bool; 2]) -> [f64; 2] {
    let force: V3 = wrenches.iter().map(|w| w.lin).sum();
    let moment: V3 = (0..2)
        .map(|i| wrenches[i].ang + (soles[i] - com).cross(&wrenches[i].lin))
        .sum();
    zmp_at(force, moment, com, stance_height(soles, stance))
}

/// Splits the reaction `force` [N] with `moment_com` [N·m] about the COM `com` [m] over the
/// soles at `soles` (world positions) of which `stance` stand.
pub fn split_reaction(
    force: V3,
    moment_com: V3,
    com: V3,
    soles: [V3; 2],
    stance: [bool; 2],
) -> ReactionSplit {
    let ground = stance_height(soles, stance);
    let zmp = zmp_at(force, moment_com, com, ground);
    let p = V3::new(zmp[0], zmp[1], ground);
    let moment_p = moment_com + (com - p).cross(&force);
    let share = if stance[0] && stance[1] {
        let d = soles[0] - soles[1];
        let d2 = d.x * d.x + d.y * d.y;
        let alpha = if d2 > 1e-12 {
            (((p.x - soles[1].x) * d.x + (p.y - soles[1].y) * d.y) / d2).clamp(0.0, 1.0)
        } else {
            0.5
        };
        [alpha, 1.0 - alpha]
    } else if stance[0] {
        [1.0, 0.0]
    } else {
        [0.0, 1.0]
    };
    let mut remaining = moment_p;
    for i in 0..2 {
        remaining -= (soles[i] - p).cross(&(force * share[i]));
    }
    let mut wrenches = [Force::zero(); 2];
    for i in 0..2 {
        if share[i] == 0.0 && !stance[i] {
            continue;
        }
        wrenches[i] = Force {
            lin: force * share[i],
            ang: remaining * share[i],
        };
    }
    ReactionSplit { zmp, wrenches }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::qp::{Problem, Qp};

    /// The 16 generators of the cone: the four edges of the friction pyramid at each corner,
    /// as wrenches about the centre.
    fn generators(half: [f64; 2], mu: f64) -> Vec<[f64; 6]> {
        let mut out = Vec::new();
        for (cx, cy) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
            let p = V3::new(cx * half[0], cy * half[1], 0.0);
            for (gx, gy) in [(mu, mu), (mu, -mu), (-mu, mu), (-mu, -mu)] {
                let f = V3::new(gx, gy, 1.0);
                let t = p.cross(&f);
                out.push([f.x, f.y, f.z, t.x, t.y, t.z]);
            }
        }
        out
    }

    /// Whether w is a nonnegative combination of the generators: min ½‖G λ − w‖² over λ ≥ 0
    /// (by the QP solver), inside when the residual vanishes.
    fn in_cone_by_generators(gens: &[[f64; 6]], w: &[f64; 6]) -> bool {
        let m = gens.len();
        let mut h = vec![0.0; m * m];
        let mut g = vec![0.0; m];
        for i in 0..m {
            for k in 0..m {
                h[i * m + k] = (0..6).map(|r| gens[i][r] * gens[k][r]).sum::<f64>();
            }
            h[i * m + i] += 1e-12;
            g[i] = -(0..6).map(|r| gens[i][r] * w[r]).sum::<f64>();
        }
        let eye: Vec<f64> = (0..m * m)
            .map(|k| if k / m == k % m { 1.0 } else { 0.0 })
            .collect();
        let (lower, upper) = (vec![0.0; m], vec![f64::INFINITY; m]);
        let mut qp = Qp::new(m, m);
        qp.solve(
            &Problem::inequalities(m, &h, &g, &eye, &lower, &upper),
            false,
        )
        .expect("an NNLS problem is feasible");
        let lambda = qp.solution(m);
        let residual: f64 = (0..6)
            .map(|r| {
                let x: f64 = (0..m).map(|i| gens[i][r] * lambda[i]).sum();
                (x - w[r]).powi(2)
            })
            .sum();
        residual.sqrt() < 1e-6
    }

    /// The closed-form rows describe the cone the corner forces span: the generators satisfy
    /// every row, every row is a facet (5 independent generators on it), and random wrenches
    /// away from the boundary are inside by the rows iff they are combinations of generators.
    #[test]
    fn the_wrench_cone_is_the_span_of_the_corner_forces() {
        let (half, mu) = ([0.085, 0.03], 0.5);
        let cone = wrench_cone_local(half, mu);
        let gens = generators(half, mu);
        for (k, row) in cone.iter().enumerate() {
            let on: Vec<&[f64; 6]> = gens
                .iter()
                .filter(|g| {
                    let v: f64 = row.iter().zip(g.iter()).map(|(a, b)| a * b).sum();
                    assert!(v <= 1e-12, "generator outside row {k}: {v}");
                    v.abs() < 1e-12
                })
                .collect();
            // Rank of the generators on the row's plane.
            let mut m: Vec<[f64; 6]> = on.iter().map(|g| **g).collect();
            let mut rank = 0;
            for c in 0..6 {
                let Some(p) =
                    (rank..m.len()).max_by(|&a, &b| m[a][c].abs().total_cmp(&m[b][c].abs()))
                else {
                    break;
                };
                if m[p][c].abs() < 1e-12 {
                    continue;
                }
                m.swap(rank, p);
                let pivot = m[rank];
                for (r, other) in m.iter_mut().enumerate() {
                    if r != rank {
                        let f = other[c] / pivot[c];
                        for (x, p) in other.iter_mut().zip(&pivot) {
                            *x -= f * p;
                        }
                    }
                }
                rank += 1;
            }
            assert_eq!(rank, 5, "row {k} is not a facet");
        }
        let mut seed = 1u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let (mut inside, mut outside) = (0, 0);
        for _ in 0..400 {
            let w = [
                0.6 * next(),
                0.6 * next(),
                1.0,
                0.04 * next(),
                0.1 * next(),
                0.06 * next(),
            ];
            let excess = cone
                .iter()
                .map(|row| row.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>())
                .fold(f64::NEG_INFINITY, f64::max);
            if excess.abs() < 1e-3 {
                continue;
            }
            let by_rows = excess < 0.0;
            assert_eq!(by_rows, in_cone_by_generators(&gens, &w), "{w:?}");
            if by_rows {
                inside += 1;
            } else {
                outside += 1;
            }
        }
        assert!(inside > 40 && outside > 40, "{inside} / {outside}");
    }

    /// In world axes the cone turns with the sole.
    #[test]
    fn the_world_cone_turns_with_the_sole() {
        let rot = crate::dynamics::kinematics::yaw_rotation(0.7);
        let world = wrench_cone([0.1, 0.05], 0.6, &rot);
        let local = wrench_cone_local([0.1, 0.05], 0.6);
        let w_local = Force {
            lin: V3::new(0.2, -0.1, 1.0),
            ang: V3::new(0.02, -0.05, 0.01),
        };
        let w_world = Force {
            lin: rot * w_local.lin,
            ang: rot * w_local.ang,
        };
        assert!((cone_excess(&world, &w_world) - cone_excess(&local, &w_local)).abs() < 1e-12);
    }

    /// The split wrenches add up to the total one (about any point).
    #[test]
    fn the_shares_add_up_to_the_total() {
        let com = V3::new(0.05, 0.01, 0.3);
        let force = V3::new(3.0, -2.0, 160.0);
        let moment = V3::new(0.4, -0.3, 0.05);
        let soles = [V3::new(0.0, 0.06, 0.0), V3::new(0.1, -0.06, 0.0)];
        let s = split_reaction(force, moment, com, soles, [true, true]);
        let total_f: V3 = s.wrenches.iter().map(|w| w.lin).sum();
        assert!((total_f - force).norm() < 1e-12);
        // Moment about the COM of the shares equals the total moment about the COM.
        let total_m: V3 = (0..2)
            .map(|i| s.wrenches[i].ang + (soles[i] - com).cross(&s.wrenches[i].lin))
            .sum();
        assert!((total_m - moment).norm() < 1e-9, "{total_m:?}");
        assert!(s.wrenches.iter().all(|w| w.lin.z >= 0.0));
        let single = split_reaction(force, moment, com, soles, [false, true]);
        assert_eq!(single.wrenches[0], Force::zero());
    }
}
