//! The pattern models as discrete systems `X(k+1) = A X(k) + B U(k)`, `p(k) = C X(k)`.
//!
//! Every block is 2-D (x, y); the blocks sit where [`super::layout`] says. Table-cart
//! (eq. 3): X = (r, ṙ, r̈), U = u (jerk). General (eq. 11): X = (r, ṙ, H, r̈, Ḣ),
//! U = (u, w) = (jerk, Ḧ), and `C = [I, 0, 0, −T_c² I, S/(M g)]`, S = [[0, −1], [1, 0]],
//! T_c² = z_c / g. Jerk and Ḧ are constant over a period, so the discretization is exact.

use nalgebra::SMatrix;

use super::layout::{StateLayout, GENERAL, TABLE_CART};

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

/// (A, B, C) of the model laid out as `l`: a triple integrator from the jerk to r, a double
/// integrator from Ḧ to H when the layout has H, and the ZMP of eq. 9.
fn system<const NX: usize, const NU: usize>(
    l: &StateLayout,
    dt: f64,
    z_c: f64,
    g: f64,
    mass: f64,
) -> (
    SMatrix<f64, NX, NX>,
    SMatrix<f64, NX, NU>,
    SMatrix<f64, 2, NX>,
) {
    assert!(l.nx == NX && l.nu == NU, "layout and matrix sizes differ");
    let mut a = SMatrix::<f64, NX, NX>::identity();
    let mut b = SMatrix::<f64, NX, NU>::zeros();
    let mut c = SMatrix::<f64, 2, NX>::zeros();
    let (r, rd, rdd) = (l.com, l.com_vel, l.com_acc);
    set_block(&mut a, r, rd, dt);
    set_block(&mut a, r, rdd, dt * dt / 2.0);
    set_block(&mut a, rd, rdd, dt);
    set_block(&mut b, r, l.jerk, dt * dt * dt / 6.0);
    set_block(&mut b, rd, l.jerk, dt * dt / 2.0);
    set_block(&mut b, rdd, l.jerk, dt);
    set_block(&mut c, 0, r, 1.0);
    set_block(&mut c, 0, rdd, -z_c / g);
    if let (Some(h), Some(hd), Some(w)) = (l.ham, l.ham_rate, l.ham_acc) {
        set_block(&mut a, h, hd, dt);
        set_block(&mut b, h, w, dt * dt / 2.0);
        set_block(&mut b, hd, w, dt);
        // S Ḣ / (M g): the columns of Ḣ_x and Ḣ_y are the ZMP shifts of unit rates.
        let [hd_x, hd_y] = StateLayout::pair(hd);
        for (axis, column) in [(0, hd_x), (1, hd_y)] {
            let mut unit = [0.0; 2];
            unit[axis] = 1.0;
            let shift = ham_rate_zmp_shift(unit, mass, g);
            c[(0, column)] = shift[0];
            c[(1, column)] = shift[1];
        }
    }
    (a, b, c)
}

/// Table-cart system (A, B, C) for period `dt` [s], COM height `z_c` [m], gravity `g` [m/s²].
pub fn table_cart(
    dt: f64,
    z_c: f64,
    g: f64,
) -> (SMatrix<f64, 6, 6>, SMatrix<f64, 6, 2>, SMatrix<f64, 2, 6>) {
    system(&TABLE_CART, dt, z_c, g, 1.0)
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
    system(&GENERAL, dt, z_c, g, mass)
}

/// The ZMP shift S Ḣ / (M g) of a horizontal angular-momentum rate Ḣ = (Ḣ_x, Ḣ_y) [N·m] for a
/// robot of `mass` [kg] under gravity `g` [m/s²]: (−Ḣ_y, Ḣ_x) / (M g) [m] (paper eq. 9,
/// S = [[0, −1], [1, 0]]). The general model's output row and the momentum prediction's ZMP
/// offset both use it.
#[inline]
pub fn ham_rate_zmp_shift(ham_rate: [f64; 2], mass: f64, g: f64) -> [f64; 2] {
    [-ham_rate[1] / (mass * g), ham_rate[0] / (mass * g)]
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
