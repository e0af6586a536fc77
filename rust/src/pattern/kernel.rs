//! The preview sum `out[a] = Σ_o Σ_j G(j)[a, o] · p̃_o(k+j)` — Σ_j G(j) p̃(k+j) — summed
//! directly over the window: nearly all of an online tick's arithmetic (up to 3,200
//! multiply-adds for the general model at N_L = 400). Gains are stored per (input, output
//! axis) row; rows that are exactly zero (the axes decouple in the built-in models, so half
//! of them are) are skipped. On x86-64 with AVX2 and FMA (checked once at run time) the dot
//! products run 16 lanes of fused multiply-add; elsewhere a 4-accumulator scalar loop. Both
//! are deterministic on a given machine. The batch `run` gets the same sums from the
//! backward recursion ([`super::recursion`]) and is tested against this kernel.

use std::sync::OnceLock;

/// Preview sum for `out.len()` inputs. `rows` is (nu, 2, n) with n = window length;
/// `active[a * 2 + o]` says whether row (a, o) has any non-zero entry. Rows reading the same
/// window channel are taken two at a time so that each window load feeds two FMAs.
pub fn preview_sum(rows: &[f64], active: &[bool], window: (&[f64], &[f64]), out: &mut [f64]) {
    let n = window.0.len();
    debug_assert_eq!(rows.len(), out.len() * 2 * n);
    let kernels = kernels();
    out.fill(0.0);
    for (axis, w) in [window.0, window.1].into_iter().enumerate() {
        let mut pending: Option<usize> = None;
        for a in 0..out.len() {
            let row = a * 2 + axis;
            if !active[row] {
                continue;
            }
            match pending.take() {
                None => pending = Some(a),
                Some(first) => {
                    let r0 = &rows[(first * 2 + axis) * n..(first * 2 + axis + 1) * n];
                    let r1 = &rows[row * n..(row + 1) * n];
                    let [s0, s1] = (kernels.dot2)([r0, r1], w);
                    out[first] += s0;
                    out[a] += s1;
                }
            }
        }
        if let Some(a) = pending {
            let row = a * 2 + axis;
            let [s] = (kernels.dot1)([&rows[row * n..(row + 1) * n]], w);
            out[a] += s;
        }
    }
}

/// Dot products of K equally long rows with one window.
type DotFn<const K: usize> = fn([&[f64]; K], &[f64]) -> [f64; K];

/// The fastest kernels this CPU supports, chosen once.
struct Kernels {
    dot1: DotFn<1>,
    dot2: DotFn<2>,
}

fn kernels() -> &'static Kernels {
    static KERNELS: OnceLock<Kernels> = OnceLock::new();
    KERNELS.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                return Kernels {
                    dot1: dot_avx2_fma_checked::<1>,
                    dot2: dot_avx2_fma_checked::<2>,
                };
            }
        }
        Kernels {
            dot1: dot_portable::<1>,
            dot2: dot_portable::<2>,
        }
    })
}

/// Safe entry to the AVX2 kernel; only ever selected after the CPU check in `kernels`.
#[cfg(target_arch = "x86_64")]
fn dot_avx2_fma_checked<const K: usize>(rows: [&[f64]; K], w: &[f64]) -> [f64; K] {
    // SAFETY: `kernels` returns this function only when AVX2 and FMA are available.
    unsafe { dot_avx2_fma(rows, w) }
}

/// Portable kernel: four accumulators per row.
fn dot_portable<const K: usize>(rows: [&[f64]; K], w: &[f64]) -> [f64; K] {
    let n = w.len();
    let mut out = [0.0; K];
    for (o, row) in out.iter_mut().zip(rows) {
        let row = &row[..n];
        let mut acc = [0.0; 4];
        let mut i = 0;
        while i + 4 <= n {
            for l in 0..4 {
                acc[l] += row[i + l] * w[i + l];
            }
            i += 4;
        }
        let mut tail = 0.0;
        while i < n {
            tail += row[i] * w[i];
            i += 1;
        }
        *o = (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail;
    }
    out
}

/// AVX2 kernel: per row two 4-lane FMA accumulators, each window load shared by K rows.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dot_avx2_fma<const K: usize>(rows: [&[f64]; K], w: &[f64]) -> [f64; K] {
    use std::arch::x86_64::*;
    let n = w.len();
    for row in &rows {
        assert!(row.len() >= n, "row shorter than the window");
    }
    let pw = w.as_ptr();
    let mut acc = [[_mm256_setzero_pd(); 2]; K];
    let mut i = 0;
    // SAFETY: every load reads indices i..i+8 < n, within `w` and every row (asserted above).
    unsafe {
        while i + 8 <= n {
            let w0 = _mm256_loadu_pd(pw.add(i));
            let w1 = _mm256_loadu_pd(pw.add(i + 4));
            for (a, row) in acc.iter_mut().zip(&rows) {
                let pr = row.as_ptr();
                a[0] = _mm256_fmadd_pd(_mm256_loadu_pd(pr.add(i)), w0, a[0]);
                a[1] = _mm256_fmadd_pd(_mm256_loadu_pd(pr.add(i + 4)), w1, a[1]);
            }
            i += 8;
        }
    }
    let mut out = [0.0; K];
    for ((o, a), row) in out.iter_mut().zip(&acc).zip(&rows) {
        let mut lanes = [0.0; 4];
        // SAFETY: `lanes` holds exactly four f64.
        unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), _mm256_add_pd(a[0], a[1])) };
        let mut total = (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]);
        for j in i..n {
            total = row[j].mul_add(w[j], total);
        }
        *o = total;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_a_plain_sum() {
        for n in [0, 1, 3, 4, 15, 16, 17, 37, 400] {
            let wx: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
            let wy: Vec<f64> = (0..n).map(|i| (i as f64 * 0.21).cos()).collect();
            let rows: Vec<f64> = (0..3 * 2 * n).map(|i| (i as f64 * 0.11).cos()).collect();
            let active = [true, true, false, true, true, false];
            let mut out = [0.0; 3];
            preview_sum(&rows, &active, (&wx, &wy), &mut out);
            for a in 0..3 {
                let mut plain = 0.0;
                for (o, w) in [&wx, &wy].into_iter().enumerate() {
                    if active[a * 2 + o] {
                        plain += (0..n)
                            .map(|t| rows[(a * 2 + o) * n + t] * w[t])
                            .sum::<f64>();
                    }
                }
                assert!(
                    (out[a] - plain).abs() <= 1e-12 * (1.0 + plain.abs()),
                    "n {n}"
                );
            }
        }
    }
}
