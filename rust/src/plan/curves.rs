//! The two shapes every curve of a plan is made of: the minimum-jerk quintic (swings in x, y and
//! yaw, the retarget correction, blends of the walk) and the height bump of a swing. The only
//! implementation in gzmp; public so that blends elsewhere use it.

/// The minimum-jerk quintic s(τ) = τ³ (10 − 15 τ + 6 τ²), from 0 at τ = 0 to 1 at τ = 1 with
/// zero first and second derivatives at both ends: `[s, ds/dτ, d²s/dτ²]`. τ outside [0, 1] is
/// clamped (the curve rests at its ends; NaN stays NaN).
#[inline]
pub fn min_jerk(tau: f64) -> [f64; 3] {
    let t = tau.clamp(0.0, 1.0);
    let u = 1.0 - t;
    [
        t * t * t * (10.0 - 15.0 * t + 6.0 * (t * t)),
        30.0 * (t * t) * (u * u),
        60.0 * t * u * (1.0 - 2.0 * t),
    ]
}

/// The swing height bump h(τ) = 64 τ³ (1 − τ)³: 0 at both ends, 1 at τ = 1/2, with zero first
/// and second derivatives at both ends: `[h, dh/dτ, d²h/dτ²]`. τ outside [0, 1] is clamped.
#[inline]
pub fn bump(tau: f64) -> [f64; 3] {
    let t = tau.clamp(0.0, 1.0);
    let a = t * (1.0 - t);
    let b = 1.0 - 2.0 * t;
    [
        64.0 * (a * a * a),
        192.0 * (a * a) * b,
        384.0 * a * (b * b - a),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central differences of `f` at τ: (df, d²f).
    fn differences(f: fn(f64) -> [f64; 3], tau: f64) -> [f64; 2] {
        let h = 1e-5;
        let (a, b, c) = (f(tau - h)[0], f(tau)[0], f(tau + h)[0]);
        [(c - a) / (2.0 * h), (c - 2.0 * b + a) / (h * h)]
    }

    #[test]
    fn the_shapes_start_and_end_at_rest() {
        for f in [min_jerk, bump] {
            for tau in [0.0, 1.0] {
                let [_, d, dd] = f(tau);
                assert_eq!((d, dd), (0.0, 0.0), "{tau}");
            }
        }
        assert_eq!(min_jerk(0.0)[0], 0.0);
        assert_eq!(min_jerk(1.0)[0], 1.0);
        assert_eq!(min_jerk(0.5)[0], 0.5);
        assert_eq!(bump(0.5)[0], 1.0);
        assert_eq!(bump(1.0)[0], 0.0);
        assert_eq!(min_jerk(-3.0), min_jerk(0.0));
        assert_eq!(bump(7.0), bump(1.0));
    }

    #[test]
    fn the_derivatives_are_those_of_the_value() {
        for f in [min_jerk, bump] {
            for tau in [0.1, 0.3, 0.5, 0.77, 0.9] {
                let [_, d, dd] = f(tau);
                let [fd, fdd] = differences(f, tau);
                assert!((d - fd).abs() < 1e-8, "{tau}: {d} vs {fd}");
                assert!((dd - fdd).abs() < 1e-4, "{tau}: {dd} vs {fdd}");
            }
        }
    }
}
