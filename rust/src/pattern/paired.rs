//! The batch run of a problem that splits per axis (`gains::AxisSplit`) with the x and y
//! halves side by side in the lanes of AVX2 registers, using fused multiply-add; chosen at
//! run time when the CPU has AVX2 and FMA (x86-64), else [`super::recursion`] +
//! [`super::servo`] do the same in portable code.
//!
//! Per axis the half has N = 1 + NS states (p and the axis' ΔX entries for the preview
//! recursion; e and the axis' X entries for the servo) and MB inputs. A per-axis vector
//! v (N,) is stored interleaved, lanes (v₀ˣ, v₀ʸ, v₁ˣ, v₁ʸ), (v₂ˣ, …), so N/2 registers hold
//! both axes and every matrix–vector product is N column FMAs with a broadcast pair.
//!
//! Pass 1 (backward) is the preview recursion of [`crate::lqr::preview`]. Pass 2 (forward)
//! runs the servo in closed-loop form: with z = [e; X_b], e' = e + C X + d − p_d,
//!
//! ```text
//! z(k+1) = Φ z(k) + Γ_p (d − p_d)(k) + Γ_f f(k)
//! Φ = [[1, C], [−B K_e, A − B K_x − B K_e C]],  Γ_p = [1; −B K_e],  Γ_f = [0; −B]
//! ```
//!
//! and reports X(k), p(k) = C X(k) + d(k), the error sum e(k+1) and
//! u(k) = −f(k) − K_e e(k+1) − K_x X(k) — the equations of [`super::servo`], rearranged.

use std::arch::x86_64::*;
use std::mem::MaybeUninit;

use nalgebra::SMatrix;

use super::layout::MAX_NX;
use super::servo::{FastRun, RunBuffers};

/// Four lanes as stored: two (x, y) pairs.
type Lanes = [f64; 4];

/// The data of both passes for N states, MB inputs per axis and R = N/2 registers a vector.
#[derive(Debug, Clone)]
pub struct Paired<const N: usize, const MB: usize, const R: usize> {
    /// Columns of M = Ãcᵀ.
    m_cols: [[Lanes; R]; N],
    /// X(1), M^{N_L−1} X(1) (zero for N_L = ∞) and the hold H.
    x1: [Lanes; R],
    leaving: [Lanes; R],
    hold: [Lanes; R],
    /// Columns of L = Λ B̃ᵀ, input pair i of the axis in lanes (2i, 2i+1).
    l_cols: [Lanes; N],
    /// G(1).
    g1: Lanes,
    /// N_L; `None` = infinite.
    horizon: Option<usize>,
    /// Columns of Φ, Γ_p and the columns of Γ_f.
    phi_cols: [[Lanes; R]; N],
    gp: [Lanes; R],
    gf_cols: [[Lanes; R]; MB],
    /// Columns of C and K_x over z (column 0, the error sum, is zero), and K_e.
    c_cols: [Lanes; N],
    kx_cols: [Lanes; N],
    ke: Lanes,
    /// X entry of z entry j ≥ 1 for the x and the y axis.
    state_index: [[usize; 2]; N],
    /// Per register of z: lane order that turns its (x, y) pairs into row order. Pair j ≥ 1
    /// of z is 2-D block j − 1 of X (entries 2(j−1), 2(j−1)+1), swapped when the block reaches
    /// the ZMP crossed (H, Ḣ); so the state row is z's lanes 2.. after the swaps.
    state_order: [[i64; 4]; R],
    /// The same for the inputs: pair i is 2-D input block i, swapped for Ḧ.
    input_order: [i64; 4],
    /// nx, nu of the full model.
    dims: (usize, usize),
}

/// One axis' part: recursion matrices, servo block matrices and index maps.
pub struct AxisHalf<'a, const N: usize, const NS: usize, const MB: usize> {
    /// The geometric preview of the axis (M, X(1), leaving, hold, L, G(1)).
    pub geo: &'a crate::lqr::GeometricPreview<N, MB, 1>,
    /// The servo block of the axis.
    pub servo: &'a super::servo::Block<NS, MB, 1>,
}

/// The lane groups of a per-axis vector of `len` entries, entry i of axis a being `f(a, i)`
/// (zero past `len`): group r holds entries 2r and 2r + 1 of both axes.
fn lanes_of<const R: usize>(len: usize, f: impl Fn(usize, usize) -> f64) -> [Lanes; R] {
    std::array::from_fn(|r| {
        let at = |i: usize, a: usize| if i < len { f(a, i) } else { 0.0 };
        [
            at(2 * r, 0),
            at(2 * r, 1),
            at(2 * r + 1, 0),
            at(2 * r + 1, 1),
        ]
    })
}

/// One lane group: entries 0 and 1 of both axes.
fn lanes(len: usize, f: impl Fn(usize, usize) -> f64) -> Lanes {
    lanes_of::<1>(len, f)[0]
}

impl<const N: usize, const MB: usize, const R: usize> Paired<N, MB, R> {
    /// Both axes' data; `NS = N − 1`. `None` unless N = 2R and MB ≤ 2.
    pub fn new<const NS: usize>(
        halves: [AxisHalf<'_, N, NS, MB>; 2],
        horizon: Option<usize>,
        dims: (usize, usize),
    ) -> Option<Self> {
        if N != 2 * R || NS + 1 != N || MB > 2 {
            return None;
        }
        let [hx, hy] = &halves;
        let geo = [hx.geo, hy.geo];
        // Recursion data.
        let m_cols = std::array::from_fn(|j| lanes_of(N, |a, i| geo[a].m[(i, j)]));
        let x1 = lanes_of(N, |a, i| geo[a].x1[i]);
        let leaving = lanes_of(N, |a, i| geo[a].leaving[i]);
        let hold = lanes_of(N, |a, i| geo[a].hold[i]);
        let l_cols = std::array::from_fn(|j| lanes(MB, |a, i| geo[a].l[(i, j)]));
        let g1 = lanes(MB, |a, i| geo[a].g1[i]);
        // Servo in closed-loop form over z = [e; X_b].
        let blocks = [hx.servo, hy.servo];
        let phi = |a: usize| -> SMatrix<f64, N, N> {
            let b = blocks[a];
            let mut m = SMatrix::<f64, N, N>::zeros();
            m[(0, 0)] = 1.0;
            let lower = b.a_cl - b.b_ke * b.c;
            for j in 0..NS {
                m[(0, 1 + j)] = b.c[(0, j)];
                m[(1 + j, 0)] = -b.b_ke[(j, 0)];
                for i in 0..NS {
                    m[(1 + i, 1 + j)] = lower[(i, j)];
                }
            }
            m
        };
        let phis = [phi(0), phi(1)];
        let phi_cols = std::array::from_fn(|j| lanes_of(N, |a, i| phis[a][(i, j)]));
        // Γ_p = [1; −B K_e], Γ_f = [0; −B].
        let gp = lanes_of(N, |a, i| if i == 0 { 1.0 } else { -blocks[a].b_ke[i - 1] });
        let gf_cols = std::array::from_fn(|m| {
            lanes_of(N, |a, i| if i > 0 { -blocks[a].b[(i - 1, m)] } else { 0.0 })
        });
        // Over z the error sum (entry 0) has no C or K_x column.
        let over_z = |j: usize, f: &dyn Fn(usize, usize) -> f64, len: usize| -> Lanes {
            if j == 0 {
                [0.0; 4]
            } else {
                lanes(len, f)
            }
        };
        let c_cols = std::array::from_fn(|j| over_z(j, &|a, _| blocks[a].c[j.max(1) - 1], 1));
        let kx_cols =
            std::array::from_fn(|j| over_z(j, &|a, i| blocks[a].k_x[(i, j.max(1) - 1)], MB));
        let ke = lanes(MB, |a, i| blocks[a].k_e[i]);
        let state_index = std::array::from_fn(|j| {
            if j == 0 {
                [0, 0]
            } else {
                [hx.servo.states[j - 1], hy.servo.states[j - 1]]
            }
        });
        let input_index: [[usize; 2]; MB] =
            std::array::from_fn(|i| [hx.servo.inputs[i], hy.servo.inputs[i]]);
        // Whole-register row stores need pair j ↦ block j − 1 (inputs: pair i ↦ block i).
        let swap = |index: [usize; 2], block: usize| match index {
            [x, y] if x == 2 * block && y == 2 * block + 1 => Some(false),
            [x, y] if y == 2 * block && x == 2 * block + 1 => Some(true),
            _ => None,
        };
        let order = |swapped: bool| if swapped { [2, 0] } else { [0, 2] };
        let mut state_order = [[0; 4]; R];
        for j in 1..N {
            let [a, b] = order(swap(state_index[j], j - 1)?);
            state_order[j / 2][2 * (j % 2)] = a;
            state_order[j / 2][2 * (j % 2) + 1] = b;
        }
        let mut input_order = [0, 2, 0, 2];
        for (i, &index) in input_index.iter().enumerate() {
            let [a, b] = order(swap(index, i)?);
            input_order[2 * i] = a;
            input_order[2 * i + 1] = b;
        }
        if dims != (2 * NS, 2 * MB) {
            return None;
        }
        Some(Self {
            m_cols,
            x1,
            leaving,
            hold,
            l_cols,
            g1,
            horizon,
            phi_cols,
            gp,
            gf_cols,
            c_cols,
            kx_cols,
            ke,
            state_index,
            state_order,
            input_order,
            dims,
        })
    }
}

// SAFETY: `run` writes every entry: per sample the state row by one 128-bit and R − 1
// 256-bit stores (2 + 4(R − 1) = 2N − 2 = nx entries, checked in `forward_with`), the ZMP and
// error-sum rows by one 128-bit store each and the input row by one store of nu = 2 MB
// entries; the chunks cover every sample.
unsafe impl<const N: usize, const MB: usize, const R: usize> FastRun for Paired<N, MB, R> {
    fn available(&self) -> bool {
        std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
    }

    fn run(
        &self,
        chunk: usize,
        state: [f64; MAX_NX],
        zmp_ref: &[[f64; 2]],
        zmp_offset: Option<&[[f64; 2]]>,
        out: RunBuffers<'_>,
    ) -> bool {
        assert!(
            self.available(),
            "the AVX2 + FMA batch run needs a CPU that has them"
        );
        assert!(chunk > 0, "chunks of at least one sample");
        let (nx, nu) = self.dims;
        let n = zmp_ref.len();
        assert!(zmp_offset.is_none_or(|d| d.len() == n));
        assert!(out.state.len() == n * nx && out.input.len() == n * nu);
        assert!(out.zmp.len() == 2 * n && out.error_sum.len() == 2 * n);
        let src = Source {
            zmp_ref,
            zmp_offset,
        };
        // SAFETY: AVX2 and FMA are available (asserted above).
        unsafe { self.run_chunked(chunk, state, &src, out) }
    }
}

/// The reference of a run: p̃ = p_d − d is formed where it is read.
struct Source<'a> {
    zmp_ref: &'a [[f64; 2]],
    zmp_offset: Option<&'a [[f64; 2]]>,
}

impl<const N: usize, const MB: usize, const R: usize> Paired<N, MB, R> {
    /// Both passes, chunk by chunk: a first backward sweep keeps only the recursion state at
    /// each chunk start; then per chunk the sums are recomputed from the checkpoint after it
    /// (the same operations, so the same bits) and the servo runs over it. Scratch memory is
    /// O(N / chunk + chunk) instead of O(N).
    #[target_feature(enable = "avx2,fma")]
    unsafe fn run_chunked(
        &self,
        chunk: usize,
        state: [f64; MAX_NX],
        src: &Source<'_>,
        mut out: RunBuffers<'_>,
    ) -> bool {
        let n = src.zmp_ref.len();
        let chunks = n.div_ceil(chunk);
        // checkpoints[c] = h(c · chunk), the state entering chunk c − 1 from above.
        let mut checkpoints: Vec<Option<[__m256d; R]>> = vec![None; chunks];
        if chunks > 1 {
            let mut h = None;
            for c in (1..chunks).rev() {
                let (lo, hi) = (c * chunk, ((c + 1) * chunk).min(n));
                h = Some(self.backward(src, lo, hi, h, None));
                checkpoints[c] = h;
            }
        }
        // Written in full by `backward` before `forward` reads it.
        let mut sums: Vec<Lanes> = Vec::with_capacity(chunk.min(n));
        let mut z = self.initial(state);
        for c in 0..chunks {
            let (lo, hi) = (c * chunk, ((c + 1) * chunk).min(n));
            let above = checkpoints.get(c + 1).copied().flatten();
            sums.clear();
            self.backward(
                src,
                lo,
                hi,
                above,
                Some(&mut sums.spare_capacity_mut()[..hi - lo]),
            );
            // SAFETY: `backward` with sums wrote f(k) for every k in lo..hi, entry k − lo.
            unsafe { sums.set_len(hi - lo) };
            self.forward(&mut z, src, lo, &sums, &mut out);
        }
        // A non-finite entry of z spreads to every entry of its block within one step (Φ z
        // multiplies every column, and 0·∞ is NaN) and stays: the final z tells.
        let mut lanes = [0.0; 4];
        let mut probe = _mm256_setzero_pd();
        for zr in &z {
            probe = _mm256_add_pd(probe, _mm256_mul_pd(_mm256_setzero_pd(), *zr));
        }
        st(&mut lanes, probe);
        lanes.iter().all(|v| v.is_finite())
    }

    /// z(0) = [e = 0; X_b(0)] for both axes, interleaved.
    #[target_feature(enable = "avx2,fma")]
    fn initial(&self, state: [f64; MAX_NX]) -> [__m256d; R] {
        let mut z0 = [[0.0; 2]; N];
        for (j, zj) in z0.iter_mut().enumerate().skip(1) {
            *zj = self.state_index[j].map(|i| state[i]);
        }
        std::array::from_fn(|r| {
            ld(&[
                z0[2 * r][0],
                z0[2 * r][1],
                z0[2 * r + 1][0],
                z0[2 * r + 1][1],
            ])
        })
    }

    /// The backward recursion over samples lo..hi: from h(hi) (`above`; `None` when hi is
    /// the end, where h(N−1) = H p̃(N−1)) down to h(lo), which it returns. With `sums`, also
    /// writes f(k) to `sums[k − lo]` (interleaved lanes: input pair i of both axes).
    #[target_feature(enable = "avx2,fma")]
    fn backward(
        &self,
        src: &Source<'_>,
        lo: usize,
        hi: usize,
        above: Option<[__m256d; R]>,
        sums: Option<&mut [MaybeUninit<Lanes>]>,
    ) -> [__m256d; R] {
        match (src.zmp_offset, sums) {
            (None, None) => self.backward_with::<false, false>(src, lo, hi, above, &mut []),
            (None, Some(s)) => self.backward_with::<false, true>(src, lo, hi, above, s),
            (Some(_), None) => self.backward_with::<true, false>(src, lo, hi, above, &mut []),
            (Some(_), Some(s)) => self.backward_with::<true, true>(src, lo, hi, above, s),
        }
    }

    /// [`Self::backward`] for a reference with (`OFFSET`) or without known offsets, writing
    /// the sums or not (`EMIT`).
    #[target_feature(enable = "avx2,fma")]
    fn backward_with<const OFFSET: bool, const EMIT: bool>(
        &self,
        src: &Source<'_>,
        lo: usize,
        hi: usize,
        above: Option<[__m256d; R]>,
        sums: &mut [MaybeUninit<Lanes>],
    ) -> [__m256d; R] {
        let n = src.zmp_ref.len();
        assert!(lo < hi && hi <= n && (!EMIT || sums.len() == hi - lo));
        assert!(!OFFSET || src.zmp_offset.is_some_and(|d| d.len() == n));
        let last = n - 1;
        let p = src.zmp_ref.as_ptr() as *const f64;
        let d = src.zmp_offset.map_or(p, |d| d.as_ptr() as *const f64);
        // p̃ at sample i (held past the end) in both halves.
        let q = |i: usize| -> __m256d {
            let i = i.min(last);
            // SAFETY: i ≤ last < n, and both arrays hold n (x, y) pairs.
            unsafe {
                if OFFSET {
                    let v = _mm_sub_pd(_mm_loadu_pd(p.add(2 * i)), _mm_loadu_pd(d.add(2 * i)));
                    _mm256_set_m128d(v, v)
                } else {
                    _mm256_broadcast_pd(&*(p.add(2 * i) as *const __m128d))
                }
            }
        };
        let (m, x1, lv) = (&self.m_cols, ld_r(&self.x1), ld_r(&self.leaving));
        let l = &self.l_cols;
        let g1 = ld(&self.g1);
        let n_l = self.horizon.unwrap_or(0);
        let leave = self.horizon.is_some();
        let out = sums.as_mut_ptr();
        // The broadcast pairs of h: used for f(k) and again for h(k − 1).
        let broadcast = |h: &[__m256d; R]| -> [__m256d; N] {
            let mut hb = [_mm256_setzero_pd(); N];
            for (j, b) in hb.iter_mut().enumerate() {
                *b = pair(h, j);
            }
            hb
        };
        let emit = |hb: &[__m256d; N], k: usize| {
            if EMIT {
                let mut f = _mm256_mul_pd(g1, q(k + 1));
                for (lj, hbj) in l.iter().zip(hb) {
                    f = _mm256_fmadd_pd(ld(lj), *hbj, f);
                }
                // SAFETY: lo ≤ k < hi and `sums` holds hi − lo entries (asserted).
                unsafe { _mm256_storeu_pd(out.add(k - lo) as *mut f64, f) };
            }
        };
        let (mut h, top) = match above {
            Some(h) => (h, hi),
            None => {
                let hold = ld_r(&self.hold);
                let q_last = q(last);
                let mut h = [_mm256_setzero_pd(); R];
                for r in 0..R {
                    h[r] = _mm256_mul_pd(hold[r], q_last);
                }
                emit(&broadcast(&h), last);
                (h, last)
            }
        };
        let mut hb = broadcast(&h);
        for k in (lo..top).rev() {
            let q2 = q(k + 2);
            let ql = if leave { q(k + n_l + 1) } else { q2 };
            let mut next = [_mm256_setzero_pd(); R];
            for r in 0..R {
                let mut even = _mm256_mul_pd(x1[r], q2);
                if leave {
                    even = _mm256_fnmadd_pd(lv[r], ql, even);
                }
                let mut odd = _mm256_mul_pd(ld(&m[1][r]), hb[1]);
                even = _mm256_fmadd_pd(ld(&m[0][r]), hb[0], even);
                let mut j = 2;
                while j + 1 < N {
                    even = _mm256_fmadd_pd(ld(&m[j][r]), hb[j], even);
                    odd = _mm256_fmadd_pd(ld(&m[j + 1][r]), hb[j + 1], odd);
                    j += 2;
                }
                next[r] = _mm256_add_pd(even, odd);
            }
            h = next;
            hb = broadcast(&h);
            emit(&hb, k);
        }
        h
    }

    /// The servo over samples lo..lo + sums.len() from z = [e; X_b] (updated in place),
    /// writing their output rows.
    #[target_feature(enable = "avx2,fma")]
    fn forward(
        &self,
        z: &mut [__m256d; R],
        src: &Source<'_>,
        lo: usize,
        sums: &[Lanes],
        out: &mut RunBuffers<'_>,
    ) {
        if src.zmp_offset.is_some() {
            self.forward_with::<true>(z, src, lo, sums, out)
        } else {
            self.forward_with::<false>(z, src, lo, sums, out)
        }
    }

    /// [`Self::forward`] with (`OFFSET`) or without known offsets.
    #[target_feature(enable = "avx2,fma")]
    fn forward_with<const OFFSET: bool>(
        &self,
        z: &mut [__m256d; R],
        src: &Source<'_>,
        lo: usize,
        sums: &[Lanes],
        out: &mut RunBuffers<'_>,
    ) {
        let (nx, nu) = self.dims;
        let n = src.zmp_ref.len();
        let hi = lo + sums.len();
        // The row stores below write exactly these ranges.
        assert!(hi <= n && nx == 2 * N - 2 && nu == 2 * MB);
        assert!(out.state.len() == n * nx && out.input.len() == n * nu);
        assert!(out.zmp.len() == 2 * n && out.error_sum.len() == 2 * n);
        assert!(!OFFSET || src.zmp_offset.is_some_and(|d| d.len() == n));
        let p = src.zmp_ref.as_ptr() as *const f64;
        let d = src.zmp_offset.map_or(p, |d| d.as_ptr() as *const f64);
        let gp = ld_r(&self.gp);
        let ke = ld(&self.ke);
        let state_order: [__m256i; R] = std::array::from_fn(|r| ldi(&self.state_order[r]));
        let input_order = ldi(&self.input_order);
        let (xs, zs, es, us) = (
            out.state.as_mut_ptr() as *mut f64,
            out.zmp.as_mut_ptr() as *mut f64,
            out.error_sum.as_mut_ptr() as *mut f64,
            out.input.as_mut_ptr() as *mut f64,
        );
        for (k, sum) in (lo..hi).zip(sums) {
            // SAFETY: k < n; every pointer below stays inside its buffer (asserted sizes).
            unsafe {
                let p_d = _mm_loadu_pd(p.add(2 * k));
                let off = if OFFSET {
                    _mm_loadu_pd(d.add(2 * k))
                } else {
                    _mm_setzero_pd()
                };
                let dp = _mm_sub_pd(off, p_d);
                let dp = _mm256_set_m128d(dp, dp);
                let f = ld(sum);
                let fb = [
                    _mm256_permute4x64_pd::<0x44>(f),
                    _mm256_permute4x64_pd::<0xEE>(f),
                ];
                let mut zb = [_mm256_setzero_pd(); N];
                for (j, b) in zb.iter_mut().enumerate() {
                    *b = pair(z, j);
                }
                // z' = Φ z + Γ_p (d − p_d) + Γ_f f
                let mut next = [_mm256_setzero_pd(); R];
                for r in 0..R {
                    let mut even = _mm256_mul_pd(gp[r], dp);
                    for (gf, fbi) in self.gf_cols.iter().zip(&fb) {
                        even = _mm256_fmadd_pd(ld(&gf[r]), *fbi, even);
                    }
                    let mut odd = _mm256_mul_pd(ld(&self.phi_cols[1][r]), zb[1]);
                    even = _mm256_fmadd_pd(ld(&self.phi_cols[0][r]), zb[0], even);
                    let mut j = 2;
                    while j + 1 < N {
                        even = _mm256_fmadd_pd(ld(&self.phi_cols[j][r]), zb[j], even);
                        odd = _mm256_fmadd_pd(ld(&self.phi_cols[j + 1][r]), zb[j + 1], odd);
                        j += 2;
                    }
                    next[r] = _mm256_add_pd(even, odd);
                }
                // p = C X + d, u = −(f + K_x X + K_e e').
                let mut cx = _mm256_castpd128_pd256(off);
                let mut kx = f;
                for ((cj, kj), zbj) in self.c_cols.iter().zip(&self.kx_cols).zip(&zb).skip(1) {
                    cx = _mm256_fmadd_pd(ld(cj), *zbj, cx);
                    kx = _mm256_fmadd_pd(ld(kj), *zbj, kx);
                }
                let e_next = next[0];
                let u = _mm256_fnmsub_pd(ke, pair(&next, 0), kx);
                // Rows of sample k: X(k) is z's lanes 2.. in row order, then p, e', u.
                let row = xs.add(k * nx);
                let z0 = _mm256_permutevar_pd(z[0], state_order[0]);
                _mm_storeu_pd(row, _mm256_extractf128_pd::<1>(z0));
                for r in 1..R {
                    let zr = _mm256_permutevar_pd(z[r], state_order[r]);
                    _mm256_storeu_pd(row.add(4 * r - 2), zr);
                }
                _mm_storeu_pd(zs.add(2 * k), _mm256_castpd256_pd128(cx));
                _mm_storeu_pd(es.add(2 * k), _mm256_castpd256_pd128(e_next));
                let u = _mm256_permutevar_pd(u, input_order);
                if MB == 2 {
                    _mm256_storeu_pd(us.add(k * nu), u);
                } else {
                    _mm_storeu_pd(us.add(k * nu), _mm256_castpd256_pd128(u));
                }
                *z = next;
            }
        }
    }
}

/// Loads four lane selectors.
#[inline(always)]
fn ldi(a: &[i64; 4]) -> __m256i {
    // SAFETY: `a` holds four i64; only called from AVX-enabled kernels.
    unsafe { _mm256_loadu_si256(a.as_ptr() as *const __m256i) }
}

/// Loads four lanes.
#[inline(always)]
fn ld(a: &Lanes) -> __m256d {
    // SAFETY: `a` holds four f64; only called from AVX-enabled kernels.
    unsafe { _mm256_loadu_pd(a.as_ptr()) }
}

/// Loads R lane groups.
#[inline(always)]
fn ld_r<const R: usize>(a: &[Lanes; R]) -> [__m256d; R] {
    std::array::from_fn(|r| ld(&a[r]))
}

/// Stores four lanes.
#[inline(always)]
fn st(a: &mut Lanes, v: __m256d) {
    // SAFETY: `a` holds four f64; only called from AVX-enabled kernels.
    unsafe { _mm256_storeu_pd(a.as_mut_ptr(), v) }
}

/// Entry pair j (x, y) of an interleaved vector, broadcast to both halves.
#[inline(always)]
fn pair<const R: usize>(v: &[__m256d; R], j: usize) -> __m256d {
    // SAFETY: only called from AVX2-enabled kernels.
    unsafe {
        if j.is_multiple_of(2) {
            _mm256_permute4x64_pd::<0x44>(v[j / 2])
        } else {
            _mm256_permute4x64_pd::<0xEE>(v[j / 2])
        }
    }
}
