//! The pattern models as discrete systems `X(k+1) = A X(k) + B U(k)`, `p(k) = C X(k)`.
//!
//! Every block is 2-D (x, y). Table-cart (eq. 3): X = (r, ṙ, r̈), U = u (jerk).
//! General (eq. 11): X = (r, ṙ, H, r̈, Ḣ), U = (u, w) = (jerk, Ḧ), and
//! `C = [I, 0, 0, −T_c² I, S/(M g)]`, S = [[0, −1], [1, 0]], T_c² = z_c / g.

use nalgebra::SMatrix;

/// Table-cart state dimension (r, ṙ, r̈).
pub const TABLE_CART_NX: usize = 6;
/// Table-cart input dimension (jerk).
pub const TABLE_CART_NU: usize = 2;
/// General state dimension (r, ṙ, H, r̈, Ḣ).
pub const GENERAL_NX: usize = 10;
/// General input dimension (jerk, Ḧ).
pub const GENERAL_NU: usize = 4;

/// Sets block (i, j) of 2×2 blocks to `s · I₂`.
fn set_block<const R: usize, const C: usize>(
    m: &mut SMatrix<f64, R, C>,
    i: usize,
    j: usize,
    s: f64,
) {
    m[(2 * i, 2 * j)] = s;
    m[(2 * i + 1, 2 * j + 1)] = s;
}

/// Table-cart system (A, B, C) for period `dt` [s], COM height `z_c` [m], gravity `g` [m/s²].
pub fn table_cart(
    dt: f64,
    z_c: f64,
    g: f64,
) -> (SMatrix<f64, 6, 6>, SMatrix<f64, 6, 2>, SMatrix<f64, 2, 6>) {
    let mut a = SMatrix::<f64, 6, 6>::zeros();
    let mut b = SMatrix::<f64, 6, 2>::zeros();
    let mut c = SMatrix::<f64, 2, 6>::zeros();
    for (i, j, s) in [
        (0, 0, 1.0),
        (0, 1, dt),
        (0, 2, dt * dt / 2.0),
        (1, 1, 1.0),
        (1, 2, dt),
        (2, 2, 1.0),
    ] {
        set_block(&mut a, i, j, s);
    }
    set_block(&mut b, 0, 0, dt * dt * dt / 6.0);
    set_block(&mut b, 1, 0, dt * dt / 2.0);
    set_block(&mut b, 2, 0, dt);
    set_block(&mut c, 0, 0, 1.0);
    set_block(&mut c, 0, 2, -z_c / g);
    (a, b, c)
}

/// General system (A, B, C) for period `dt` [s], COM height `z_c` [m], gravity `g` [m/s²] and
/// total mass `mass` [kg].
pub fn general(
    dt: f64,
    z_c: f64,
    g: f64,
    mass: f64,
) -> (
    SMatrix<f64, 10, 10>,
    SMatrix<f64, 10, 4>,
    SMatrix<f64, 2, 10>,
) {
    let mut a = SMatrix::<f64, 10, 10>::zeros();
    let mut b = SMatrix::<f64, 10, 4>::zeros();
    let mut c = SMatrix::<f64, 2, 10>::zeros();
    // Blocks: 0 r, 1 ṙ, 2 H, 3 r̈, 4 Ḣ.
    for (i, j, s) in [
        (0, 0, 1.0),
        (0, 1, dt),
        (0, 3, dt * dt / 2.0),
        (1, 1, 1.0),
        (1, 3, dt),
        (2, 2, 1.0),
        (2, 4, dt),
        (3, 3, 1.0),
        (4, 4, 1.0),
    ] {
        set_block(&mut a, i, j, s);
    }
    // Input blocks: 0 u (jerk), 1 w (Ḧ).
    set_block(&mut b, 0, 0, dt * dt * dt / 6.0);
    set_block(&mut b, 1, 0, dt * dt / 2.0);
    set_block(&mut b, 2, 1, dt * dt / 2.0);
    set_block(&mut b, 3, 0, dt);
    set_block(&mut b, 4, 1, dt);
    set_block(&mut c, 0, 0, 1.0);
    set_block(&mut c, 0, 3, -z_c / g);
    // S Ḣ / (M g): the columns of Ḣ_x and Ḣ_y are the shifts of unit rates.
    for (axis, column) in [(0, 8), (1, 9)] {
        let mut unit = [0.0; 2];
        unit[axis] = 1.0;
        let shift = ham_rate_zmp_shift(unit, mass, g);
        c[(0, column)] = shift[0];
        c[(1, column)] = shift[1];
    }
    (a, b, c)
}

/// The ZMP shift S Ḣ / (M g) of a horizontal angular-momentum rate Ḣ = (Ḣ_x, Ḣ_y) [N·m] for a
/// robot of `mass` [kg] under gravity `g` [m/s²]: (−Ḣ_y, Ḣ_x) / (M g) [m] (paper eq. 9,
/// S = [[0, −1], [1, 0]]). The general model's output row and the momentum prediction's ZMP
/// offset both use it.
#[inline]
pub fn ham_rate_zmp_shift(ham_rate: [f64; 2], mass: f64, g: f64) -> [f64; 2] {
    [-ham_rate[1] / (mass * g), ham_rate[0] / (mass * g)]
}

/// Names of the table-cart state components, in order.
pub const TABLE_CART_STATE_NAMES: [&str; 6] = ["r_x", "r_y", "ṙ_x", "ṙ_y", "r̈_x", "r̈_y"];
/// Names of the general state components, in order.
pub const GENERAL_STATE_NAMES: [&str; 10] = [
    "r_x", "r_y", "ṙ_x", "ṙ_y", "H_x", "H_y", "r̈_x", "r̈_y", "Ḣ_x", "Ḣ_y",
];

/// Names of the augmented state X̃ = [p; ΔX] for the given state names.
pub fn augmented_state_names(names: &[&str]) -> Vec<String> {
    let mut out = vec![
        "p_x (ZMP error integral)".to_string(),
        "p_y (ZMP error integral)".to_string(),
    ];
    out.extend(names.iter().map(|n| format!("Δ{n}")));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn general_output_is_the_exact_zmp_equation() {
        let (dt, z, g, m) = (0.005, 0.3, 9.81, 16.424);
        let (_, _, c) = general(dt, z, g, m);
        let mut x = SMatrix::<f64, 10, 1>::zeros();
        // r = (0.1, −0.2), r̈ = (1, 2), Ḣ = (0.3, −0.4)
        x[0] = 0.1;
        x[1] = -0.2;
        x[6] = 1.0;
        x[7] = 2.0;
        x[8] = 0.3;
        x[9] = -0.4;
        let p = c * x;
        let t2 = z / g;
        assert!((p[0] - (0.1 - t2 * 1.0 + (0.4) / (m * g))).abs() < 1e-15);
        assert!((p[1] - (-0.2 - t2 * 2.0 + 0.3 / (m * g))).abs() < 1e-15);
    }

    #[test]
    fn table_cart_is_exact_for_constant_jerk() {
        let dt = 0.01;
        let (a, b, _) = table_cart(dt, 0.8, 9.81);
        let mut x = SMatrix::<f64, 6, 1>::zeros();
        let u = nalgebra::Vector2::new(2.0, -1.0);
        for _ in 0..100 {
            x = a * x + b * u;
        }
        let t: f64 = 1.0;
        assert!((x[0] - 2.0 * t.powi(3) / 6.0).abs() < 1e-12);
        assert!(
            (x[3] + t * t / 2.0).abs() < 1e-12,
            "ṙ_y = u_y t²/2 with u_y = −1"
        );
    }
}
