//! The ground reaction the planned motion needs, its ZMP, and its split over the stance feet.
//!
//! The total reaction follows from the centroidal Newton–Euler equations
//! ḣ = A_g v̇ + Ȧ_g v = Σ f_c + M g. Double support is a closed chain: the total wrench is split
//! between the feet by where its ZMP lies on the segment joining the soles (α to the left foot,
//! 1 − α to the right, α ∈ [0, 1]), each foot getting its share of the force and of the moment
//! that is left once the shares of force act at the sole centres. Normal forces stay ≥ 0
//! whenever the total one is.

use crate::dynamics::spatial::{Force, V3};

/// The total reaction and its split.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReactionSplit {
    /// ZMP of the total reaction on the stance soles' mean height [m].
    pub zmp: [f64; 2],
    /// Per-foot wrenches (left, right): [force; moment about the sole centre], world axes
    /// [N, N·m]; zero for a swing foot.
    pub wrenches: [Force; 2],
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
    let n_stance = stance.iter().filter(|s| **s).count().max(1) as f64;
    let ground = (0..2)
        .filter(|&i| stance[i])
        .map(|i| soles[i].z)
        .sum::<f64>()
        / n_stance;
    let height = com.z - ground;
    let zmp = if force.z > 1e-9 {
        [
            com.x - (moment_com.y + height * force.x) / force.z,
            com.y + (moment_com.x - height * force.y) / force.z,
        ]
    } else {
        [com.x, com.y]
    };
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
