//! The COM task's reference: capture-point (DCM) feedback whose commanded ZMP is saturated in
//! the support polygon.
//!
//! With ω² = g̃ / h (g̃ = g + z̈_ref, h the COM height above the stance soles), the divergent
//! component of motion ξ = r + ṙ/ω and the pattern's ZMP p_d = r_d − r̈_d/ω², the horizontal
//! law commands the ZMP
//!
//! ```text
//! p_c = p_d + K_ξ (ξ − ξ_d) + K_r (r − r_d) − (k_i/ω²) ∫(r_d − r),   K_ξ = k_v/ω,  K_r = 1 + k_p/ω² − k_v/ω
//! r̈_ref = ω² (r − p_c)
//! ```
//!
//! which is the COM task's PD law r̈_d + k_p (r_d − r) + k_v (ṙ_d − ṙ) + k_i ∫ written in DCM
//! terms (so the walks keep their numbers while nothing saturates; with k_p = ω_c², k_v = 2ω_c
//! it is the DCM gain 2ω_c/ω plus the COM term (1 − ω_c/ω)²). The whole ZMP the tasks command
//! is p = p_c + S Ḣ_d / (M g̃) (the paper's eq. 8, S = [[0, −1], [1, 0]]); when it leaves the
//! support polygon shrunk by a margin it is clamped to the polygon's nearest point and r̈_ref
//! follows from the clamped p: under a push the COM task then asks for the most the feet can
//! give — the ZMP at the sole's edge — instead of a COM acceleration no contact can produce.
//! The vertical axis keeps the PD law.

use crate::dynamics::spatial::V3;
use crate::walk::support::Polygon;

use super::settings::TaskGains;

/// The state and targets the law reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComState {
    /// Target COM position, velocity, acceleration [m, m/s, m/s²].
    pub target: [V3; 3],
    /// Measured COM [m] and its velocity [m/s].
    pub com: V3,
    /// Measured COM velocity [m/s].
    pub velocity: V3,
    /// ∫(r_d − r) dt [m·s].
    pub integral: V3,
    /// Target rate of the horizontal angular momentum (Ḣ_x, Ḣ_y) [N·m].
    pub ham_rate: [f64; 2],
    /// Mean height of the stance soles [m].
    pub ground: f64,
    /// Gravity's magnitude [m/s²] and the robot's mass [kg].
    pub gravity: f64,
    /// Mass [kg].
    pub mass: f64,
}

/// What the law commands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComCommand {
    /// Reference COM acceleration [m/s²].
    pub acceleration: V3,
    /// The ZMP the unsaturated law commands [m].
    pub zmp: [f64; 2],
    /// The ZMP after the clamp [m] (`zmp` when not saturated).
    pub zmp_clamped: [f64; 2],
    /// Whether the clamp acted.
    pub saturated: bool,
}

/// The COM reference acceleration of `s` with gains `g`, its ZMP clamped into `support`
/// shrunk by `margin` [m].
pub fn com_command(g: &TaskGains, s: &ComState, support: &Polygon, margin: f64) -> ComCommand {
    let [r_d, rd_d, rdd_d] = s.target;
    let (r, rd) = (s.com, s.velocity);
    let pd_law = rdd_d + (rd_d - rd) * g.kv + (r_d - r) * g.kp + s.integral * g.ki;
    let g_tilde = s.gravity + pd_law.z;
    let height = r.z - s.ground;
    if !(g_tilde > 0.0 && height > 0.0) {
        // No inverted pendulum to speak of (falling, or the COM below the soles).
        return ComCommand {
            acceleration: pd_law,
            zmp: [f64::NAN; 2],
            zmp_clamped: [f64::NAN; 2],
            saturated: false,
        };
    }
    let w2 = g_tilde / height;
    let w = w2.sqrt();
    let (k_xi, k_r) = (g.kv / w, 1.0 + g.kp / w2 - g.kv / w);
    let ham_shift = [
        -s.ham_rate[1] / (s.mass * g_tilde),
        s.ham_rate[0] / (s.mass * g_tilde),
    ];
    let mut p_c = [0.0; 2];
    let mut zmp = [0.0; 2];
    for a in 0..2 {
        let p_d = r_d[a] - rdd_d[a] / w2;
        let xi_error = (r[a] + rd[a] / w) - (r_d[a] + rd_d[a] / w);
        p_c[a] = p_d + k_xi * xi_error + k_r * (r[a] - r_d[a]) - g.ki * s.integral[a] / w2;
        zmp[a] = p_c[a] + ham_shift[a];
    }
    let clamped = support.clamp(zmp, margin);
    let saturated = clamped != zmp;
    if saturated {
        for a in 0..2 {
            p_c[a] = clamped[a] - ham_shift[a];
        }
    }
    ComCommand {
        acceleration: V3::new(w2 * (r.x - p_c[0]), w2 * (r.y - p_c[1]), pd_law.z),
        zmp,
        zmp_clamped: clamped,
        saturated,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state() -> ComState {
        ComState {
            target: [
                V3::new(0.02, -0.01, 0.3),
                V3::new(0.1, 0.05, 0.0),
                V3::new(-0.4, 0.3, 0.1),
            ],
            com: V3::new(0.025, -0.012, 0.301),
            velocity: V3::new(0.12, 0.03, 0.01),
            integral: V3::new(1e-4, -2e-4, 0.0),
            ham_rate: [0.3, -0.2],
            ground: 0.0,
            gravity: 9.81,
            mass: 20.0,
        }
    }

    /// Unsaturated, the DCM form is the PD law to round-off.
    #[test]
    fn unsaturated_it_is_the_pd_law() {
        let g = TaskGains {
            kp: 400.0,
            kv: 40.0,
            ki: 5.0,
        };
        let s = state();
        let big = Polygon::of_soles(&[([0.0, 0.0], 0.0)], [2.0, 2.0]);
        let c = com_command(&g, &s, &big, 0.005);
        let [r_d, rd_d, rdd_d] = s.target;
        let pd = rdd_d + (rd_d - s.velocity) * g.kv + (r_d - s.com) * g.kp + s.integral * g.ki;
        assert!(!c.saturated);
        assert!(
            (c.acceleration - pd).norm() < 1e-12,
            "{:?} vs {pd:?}",
            c.acceleration
        );
        // The commanded ZMP is the ZMP equation of that acceleration and the HAM rate.
        let g_tilde = 9.81 + pd.z;
        let zmp_x = s.com.x - s.com.z * pd.x / g_tilde - s.ham_rate[1] / (s.mass * g_tilde);
        assert!((c.zmp[0] - zmp_x).abs() < 1e-12);
    }

    /// A ZMP commanded beyond the sole is put on its edge (less the margin), and the
    /// acceleration is the one that ZMP produces.
    #[test]
    fn a_commanded_zmp_off_the_sole_is_saturated() {
        let g = TaskGains::critical(20.0);
        let mut s = state();
        s.velocity = V3::new(0.5, 0.0, 0.0); // pushed forward
        s.ham_rate = [0.0; 2];
        let sole = Polygon::of_soles(&[([0.0, 0.0], 0.0)], [0.2, 0.1]);
        let c = com_command(&g, &s, &sole, 0.01);
        assert!(c.saturated && c.zmp[0] > 0.09);
        assert!(
            (c.zmp_clamped[0] - 0.09).abs() < 1e-12,
            "{:?}",
            c.zmp_clamped
        );
        let w2 = (9.81 + c.acceleration.z) / s.com.z;
        assert!((c.acceleration.x - w2 * (s.com.x - 0.09)).abs() < 1e-12);
        // It decelerates the COM less than the unsaturated law asked for.
        let free = com_command(
            &g,
            &s,
            &Polygon::of_soles(&[([0.0, 0.0], 0.0)], [9.0, 9.0]),
            0.0,
        );
        assert!(free.acceleration.x < c.acceleration.x && c.acceleration.x < 0.0);
    }
}
