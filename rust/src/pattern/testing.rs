//! Helpers of the pattern tests: a walk like the paper's and round-off comparisons.

use super::layout::MAX_NU;

/// The mass [kg] the pattern tests use: the packaged biped's (the paper's M), read from its
/// URDF.
pub fn paper_mass() -> f64 {
    crate::bench_inputs::biped().mass()
}

/// The paper's walk: 11 s, single support 0.85 s with the ZMP held on the foot, double
/// support 0.15 s moving linearly to the next one; 0.15 m steps, feet ±0.05 m; (N, 2) [m].
pub fn walk(dt: f64) -> Vec<[f64; 2]> {
    let n = (11.0 / dt).round() as usize;
    let foot = |i: i64| -> [f64; 2] {
        let i = i.clamp(0, 10);
        let y = match i {
            0 | 10 => 0.0,
            i if i % 2 == 1 => 0.05,
            _ => -0.05,
        };
        [0.15 * (i as f64 - 1.0).clamp(0.0, 8.0), y]
    };
    (0..n)
        .map(|k| {
            let t = k as f64 * dt;
            let step = t.floor() as i64;
            let s = t - step as f64;
            let (a, b) = (foot(step), foot(step + 1));
            let w = if s < 0.85 { 0.0 } else { (s - 0.85) / 0.15 };
            [a[0] + (b[0] - a[0]) * w, a[1] + (b[1] - a[1]) * w]
        })
        .collect()
}

/// A known offset like the predicted leg momentum's: smooth, a few mm.
pub fn offset(n: usize) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let t = k as f64 * 0.005;
            [0.003 * (2.1 * t).sin(), -0.002 * (3.3 * t).cos()]
        })
        .collect()
}

/// max |a − b| / max |b| over all entries of preview sums (N rows of nu).
pub fn rel_sums(a: &[[f64; MAX_NU]], b: &[[f64; MAX_NU]]) -> f64 {
    rel(a.as_flattened(), b.as_flattened())
}

/// max |a − b| / max |b|.
pub fn rel(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let err = a
        .iter()
        .zip(b)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
    err / scale.max(f64::MIN_POSITIVE)
}

/// The worst over columns of max_k |a − b| / max_k |b| for row-major (N, cols) arrays.
pub fn rel_columns(a: &[f64], b: &[f64], cols: usize) -> f64 {
    assert_eq!(a.len(), b.len());
    (0..cols)
        .map(|c| {
            let col = |v: &[f64]| v.iter().skip(c).step_by(cols).copied().collect::<Vec<_>>();
            rel(&col(a), &col(b))
        })
        .fold(0.0, f64::max)
}
