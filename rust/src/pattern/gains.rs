//! Gains of the preview servo for one configuration: the Riccati solution P̃, K_e, K_x and the
//! preview gains in geometric form (the batch recursion); the explicit G(1..N_L) of the online
//! step's direct kernel follow from them on first use. Computed once per configuration and
//! shared through a small process-wide cache, so rebuilding a generator with the same settings
//! costs a lookup.

use std::sync::{Arc, Mutex, OnceLock};

use nalgebra::SMatrix;

use super::config::{GeneratorConfig, ModelKind, MAX_PREVIEW_STEPS};
use super::layout::StateLayout;
use super::models;
use super::recursion::{self, WindowSums};
use super::servo::{self, FastRun, Servo};
use crate::error::{Error, Result};
use crate::lqr::{
    augment, decay_horizon_bound, solve_dare, DareError, DareOptions, DareSolution, Defect,
    GeometricPreview,
};

/// Gains and system matrices of a configured generator. Matrices are row-major.
#[derive(Debug, Clone)]
pub struct PreviewGains {
    /// The configuration these gains were computed for.
    pub config: GeneratorConfig,
    /// Where r, ṙ, r̈, H, Ḣ sit in the state.
    pub layout: &'static StateLayout,
    /// State dimension nx.
    pub nx: usize,
    /// Input dimension nu.
    pub nu: usize,
    /// Pattern system A, (nx, nx).
    pub a: Vec<f64>,
    /// Pattern system B, (nx, nu).
    pub b: Vec<f64>,
    /// Output C, (2, nx): the ZMP of the pattern.
    pub c: Vec<f64>,
    /// Riccati solution P̃, (2 + nx, 2 + nx).
    pub riccati: Vec<f64>,
    /// Integral gain K_e, (nu, 2).
    pub k_e: Vec<f64>,
    /// State gain K_x, (nu, nx).
    pub k_x: Vec<f64>,
    /// The explicit gains of the direct kernel, built on first use ([`PreviewGains::kernel`]).
    kernel: OnceLock<Kernel>,
    /// The geometric form of the gains: the batch `run`'s preview sums in O(N), and the
    /// source of the direct kernel's gains.
    pub window_sums: Arc<dyn WindowSums>,
    /// The state update in fixed sizes per block (shared by `step` and `run`).
    pub servo: Arc<dyn Servo>,
    /// The whole batch run in AVX2 lanes when the problem splits per axis (x86-64); `run`
    /// uses it when the CPU has AVX2 and FMA.
    pub fast_run: Option<Arc<dyn FastRun>>,
    /// Relative residual of the Riccati equation.
    pub residual: f64,
    /// Riccati iterations (doubling plus Newton steps).
    pub iterations: usize,
    /// A proven upper bound of ρ(Ã − B̃K̃), below 1 (`lqr::DareSolution::stability_bound`).
    pub stability_bound: f64,
    /// ρ(Ã − B̃K̃), computed on first use ([`PreviewGains::spectral_radius`]).
    spectral_radius: OnceLock<f64>,
}

/// The explicit preview gains of the online step's direct kernel.
#[derive(Debug, Clone)]
pub struct Kernel {
    /// Gains n: N_L, or for an infinite preview the decay horizon (the rest of the sequence
    /// below 2⁻⁵⁶ of the whole; `lqr::GeometricPreview::decay_horizon`).
    pub steps: usize,
    /// G(1..=n), (n, nu, 2); G(1) = −K_e. For an infinite preview G(n) also carries
    /// Σ_{j>n} G(j), so that a reference held from k+n on is previewed exactly.
    pub preview: Vec<f64>,
    /// The same gains laid out for the kernel, (nu, 2, n): row (a, o) is
    /// [G(1)[a,o], G(2)[a,o], …, G(n)[a,o]].
    pub rows: Vec<f64>,
    /// Whether row (a, o) of `rows` has a non-zero entry, (nu, 2).
    pub active: Vec<bool>,
}

impl Kernel {
    fn new(
        gains: &PreviewGains,
        window_sums: &dyn WindowSums,
        config: &GeneratorConfig,
        nu: usize,
    ) -> Self {
        let steps = match config.preview_steps {
            Some(n_l) => n_l,
            None => window_sums.decay_horizon(gains.spectral_radius(), MAX_PREVIEW_STEPS),
        };
        let preview = window_sums.gains(steps, nu);
        // Kernel layout: input a, output channel o, horizon j at [(a * 2 + o) * n + j].
        let mut rows = vec![0.0; preview.len()];
        for (j, g) in preview.chunks_exact(2 * nu).enumerate() {
            for (ao, &v) in g.iter().enumerate() {
                rows[ao * steps + j] = v;
            }
        }
        let active = rows
            .chunks_exact(steps.max(1))
            .map(|row| row.iter().any(|&g| g != 0.0))
            .collect();
        Self {
            steps,
            preview,
            rows,
            active,
        }
    }
}

impl PreviewGains {
    /// Preview horizon N_L; `None` for an infinite preview.
    pub fn preview_steps(&self) -> Option<usize> {
        self.config.preview_steps
    }

    /// The direct kernel's explicit gains, computed on the first call (O(N_L); `run` never
    /// needs them, `step` and `Gains.preview` do).
    pub fn kernel(&self) -> &Kernel {
        self.kernel
            .get_or_init(|| Kernel::new(self, &*self.window_sums, &self.config, self.nu))
    }

    /// Spectral radius of the augmented closed loop Ã − B̃K̃ (< 1), from its Schur form on
    /// the first call; the Riccati solve proved it below 1 without it ([`Self::stability_bound`]).
    pub fn spectral_radius(&self) -> f64 {
        *self
            .spectral_radius
            .get_or_init(|| self.window_sums.spectral_radius())
    }

    /// Samples the direct kernel of `step` reads: N_L, or the decay horizon of an infinite
    /// preview (see [`Kernel::steps`]).
    pub fn kernel_steps(&self) -> usize {
        self.kernel().steps
    }

    /// Computes the gains for `config` (validated here), without the cache.
    pub fn compute(config: &GeneratorConfig) -> Result<Self> {
        config.validate()?;
        let (dt, z, g) = (config.dt, config.com_height, config.gravity);
        match config.model {
            ModelKind::TableCart => {
                let (a, b, c) = models::table_cart(dt, z, g);
                compute_for::<6, 2, 8, 4, 1, 3>(config, (&a, &b, &c))
            }
            ModelKind::General => {
                let (a, b, c) = models::general(dt, z, g, config.mass);
                compute_for::<10, 4, 12, 6, 2, 5>(config, (&a, &b, &c))
            }
        }
    }

    /// Gains for `config`, from the process-wide cache when the same configuration was seen.
    pub fn cached(config: &GeneratorConfig) -> Result<Arc<Self>> {
        const CAPACITY: usize = 16;
        static CACHE: Mutex<Vec<Arc<PreviewGains>>> = Mutex::new(Vec::new());
        {
            let mut cache = CACHE.lock().unwrap_or_else(|e| e.into_inner());
            if let Some(i) = cache.iter().position(|g| g.config == *config) {
                let hit = cache.remove(i);
                cache.push(hit.clone());
                return Ok(hit);
            }
        }
        let gains = Arc::new(Self::compute(config)?);
        let mut cache = CACHE.lock().unwrap_or_else(|e| e.into_inner());
        if cache.len() >= CAPACITY {
            cache.remove(0);
        }
        cache.push(gains.clone());
        Ok(gains)
    }
}

fn row_major<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> Vec<f64> {
    let mut v = Vec::with_capacity(R * C);
    for i in 0..R {
        for j in 0..C {
            v.push(m[(i, j)]);
        }
    }
    v
}

/// The solved servo in full (augmented) coordinates.
struct Solved<const NA: usize, const NU: usize, const NG: usize, const MG: usize> {
    /// The two halves' geometric previews when the problem split.
    halves: Option<[GeometricPreview<NG, MG, 1>; 2]>,
    p: SMatrix<f64, NA, NA>,
    k: SMatrix<f64, NU, NA>,
    window_sums: Arc<dyn WindowSums>,
    residual: f64,
    iterations: usize,
    stability_bound: f64,
}

/// The geometric form of one (sub)problem's gains for `horizon`.
fn geometric<const N: usize, const M: usize, const NY: usize>(
    b: &SMatrix<f64, N, M>,
    sol: &DareSolution<N, M>,
    horizon: Option<usize>,
) -> std::result::Result<GeometricPreview<N, M, NY>, DareError> {
    GeometricPreview::new(b, sol, horizon).ok_or_else(singular_loop)
}

fn singular_loop() -> DareError {
    DareError::NoStabilizingSolution("I − Ãc is singular: the closed loop has a unit pole".into())
}

/// Refuses an infinite preview whose gains cannot decay to round-off within
/// [`MAX_PREVIEW_STEPS`] samples (the online step could not sum them); `run` alone would not
/// mind, but a generator must be able to step. `rho` is asked only for an infinite preview.
fn check_decay(horizon: Option<usize>, rho: impl FnOnce() -> f64) -> Result<()> {
    if horizon.is_some() {
        return Ok(());
    }
    let rho = rho();
    if decay_horizon_bound(rho) >= MAX_PREVIEW_STEPS as f64 {
        return Err(crate::invalid!(
            "preview_steps = None (infinite preview): the preview gains decay too slowly \
             (closed-loop spectral radius {rho:.9}) for the online step to sum them within \
             {MAX_PREVIEW_STEPS} samples; give a finite preview_steps"
        ));
    }
    Ok(())
}

/// Index sets that split the augmented problem into two independent halves: the states and
/// inputs that drive p_x, and those that drive p_y (augmented state index 0 resp. 1 first),
/// read from the model's [`StateLayout`].
struct AxisSplit<const NG: usize, const MG: usize> {
    states: [[usize; NG]; 2],
    inputs: [[usize; MG]; 2],
    /// Signs (states, inputs) that turn the x half into the y half when the weights are
    /// symmetric: −1 on the blocks reaching the ZMP through S (H, Ḣ) and on Ḧ.
    mirror: ([f64; NG], [f64; MG]),
}

/// One half's (Ã, B̃, Q, R).
type Half<const NG: usize, const MG: usize> = (
    SMatrix<f64, NG, NG>,
    SMatrix<f64, NG, MG>,
    SMatrix<f64, NG, NG>,
    SMatrix<f64, MG, MG>,
);

/// `T m T'` for diagonal sign matrices T = diag(`rows`), T' = diag(`cols`): exact.
fn flip<const R: usize, const C: usize>(
    m: &SMatrix<f64, R, C>,
    rows: &[f64; R],
    cols: &[f64; C],
) -> SMatrix<f64, R, C> {
    SMatrix::from_fn(|i, j| rows[i] * cols[j] * m[(i, j)])
}

/// A half with the signs of `(s, u)` flipped: (T Ã T, T B̃ U, T Q T, U R U).
fn mirror<const NG: usize, const MG: usize>(
    (a, b, q, r): &Half<NG, MG>,
    (s, u): &([f64; NG], [f64; MG]),
) -> Half<NG, MG> {
    (flip(a, s, s), flip(b, s, u), flip(q, s, s), flip(r, u, u))
}

/// The geometric preview of the mirrored half: M' = T M T, X(1)' = T X(1), L' = U L T,
/// G(1)' = U G(1), and the leaving and hold terms flipped like X(1) (p keeps its sign).
fn mirrored_preview<const NG: usize, const MG: usize>(
    geo: &GeometricPreview<NG, MG, 1>,
    (s, u): &([f64; NG], [f64; MG]),
) -> GeometricPreview<NG, MG, 1> {
    GeometricPreview {
        g1: flip(&geo.g1, u, &[1.0]),
        l: flip(&geo.l, u, s),
        m: flip(&geo.m, s, s),
        x1: flip(&geo.x1, s, &[1.0]),
        leaving: flip(&geo.leaving, s, &[1.0]),
        hold: flip(&geo.hold, s, &[1.0]),
        infinite: geo.infinite,
    }
}

/// The solution of the mirrored half: P' = T P T, K' = U K T, Λ' = U Λ U, Ãc' = T Ãc T
/// (it solves the mirrored equation exactly, as sign flips are exact); the same residual,
/// iterations and spectrum.
fn mirrored<const NG: usize, const MG: usize>(
    sol: &DareSolution<NG, MG>,
    (s, u): &([f64; NG], [f64; MG]),
) -> DareSolution<NG, MG> {
    DareSolution {
        p: flip(&sol.p, s, s),
        k: flip(&sol.k, u, s),
        gain_inverse: flip(&sol.gain_inverse, u, u),
        closed_loop: flip(&sol.closed_loop, s, s),
        ..sol.clone()
    }
}

impl<const NG: usize, const MG: usize> AxisSplit<NG, MG> {
    /// The split of `layout`: per axis p, then one state per block (H and Ḣ crossed through
    /// S, so p_x takes H_y and Ḣ_y), and the jerk of the axis with Ḧ of the other one.
    fn of(layout: &StateLayout) -> Self {
        let axis = |g: usize| {
            let mut states = [0; NG];
            let mut it =
                std::iter::once(g).chain(layout.axis_states(g).map(StateLayout::augmented));
            for s in &mut states {
                *s = it.next().expect("NG = 1 + blocks");
            }
            assert!(it.next().is_none(), "NG = 1 + blocks");
            let mut inputs = [0; MG];
            let mut it = layout.axis_inputs(g);
            for u in &mut inputs {
                *u = it.next().expect("MG = inputs per axis");
            }
            assert!(it.next().is_none(), "MG = inputs per axis");
            (states, inputs)
        };
        let ((sx, ux), (sy, uy)) = (axis(0), axis(1));
        let sign = |crossed: bool| if crossed { -1.0 } else { 1.0 };
        let mut state_signs = [1.0; NG];
        for (b, s) in state_signs.iter_mut().skip(1).enumerate() {
            *s = sign(layout.crosses_axes(b));
        }
        let input_signs = std::array::from_fn(|i| sign(i > 0 && layout.ham_acc.is_some()));
        Self {
            states: [sx, sy],
            inputs: [ux, uy],
            mirror: (state_signs, input_signs),
        }
    }

    /// True when no entry of A, B, Q or R couples the two halves (exactly zero).
    fn decouples<const NA: usize, const NU: usize>(
        &self,
        a: &SMatrix<f64, NA, NA>,
        b: &SMatrix<f64, NA, NU>,
        q: &SMatrix<f64, NA, NA>,
        r: &SMatrix<f64, NU, NU>,
    ) -> bool {
        let (s, u) = (&self.states, &self.inputs);
        let zero = |m: f64| m == 0.0;
        for (g, h) in [(0, 1), (1, 0)] {
            for &i in &s[g] {
                if !s[h].iter().all(|&j| zero(a[(i, j)]) && zero(q[(i, j)])) {
                    return false;
                }
                if !u[h].iter().all(|&j| zero(b[(i, j)])) {
                    return false;
                }
            }
            for &i in &u[g] {
                if !u[h].iter().all(|&j| zero(r[(i, j)])) {
                    return false;
                }
            }
        }
        true
    }

    /// Solves the two halves independently and assembles the full solution.
    fn solve<const NA: usize, const NU: usize>(
        &self,
        (a, b, q, r): Problem<'_, NA, NU>,
        (options, layout): (&DareOptions, &StateLayout),
        horizon: Option<usize>,
    ) -> std::result::Result<Solved<NA, NU, NG, MG>, Failure> {
        let mut halves: Vec<(SMatrix<f64, NG, MG>, DareSolution<NG, MG>)> = Vec::with_capacity(2);
        let mut problems = Vec::with_capacity(2);
        for g in 0..2 {
            let (s, u) = (&self.states[g], &self.inputs[g]);
            let ag = SMatrix::<f64, NG, NG>::from_fn(|i, j| a[(s[i], s[j])]);
            let bg = SMatrix::<f64, NG, MG>::from_fn(|i, j| b[(s[i], u[j])]);
            let qg = SMatrix::<f64, NG, NG>::from_fn(|i, j| q[(s[i], s[j])]);
            let rg = SMatrix::<f64, MG, MG>::from_fn(|i, j| r[(u[i], u[j])]);
            // Symmetric weights: the y half is the x half with the signs of `mirror` flipped
            // (exactly), so its solution is the x half's with the same flips.
            if g == 1 && mirror(&problems[0], &self.mirror) == (ag, bg, qg, rg) {
                let (_, sol) = &halves[0];
                halves.push((bg, mirrored(sol, &self.mirror)));
                continue;
            }
            // State names only matter for an error: made then, for the whole problem.
            let sol = solve_dare(&ag, &bg, &qg, &rg, options)
                .map_err(|e| e.remap(s, &layout.augmented_state_names()))?;
            problems.push((ag, bg, qg, rg));
            halves.push((bg, sol));
        }
        let stability_bound = halves
            .iter()
            .map(|h| h.1.stability_bound)
            .fold(0.0, f64::max);
        check_decay(horizon, || {
            halves[0]
                .1
                .spectral_radius()
                .max(halves[1].1.spectral_radius())
        })?;
        let mut p = SMatrix::<f64, NA, NA>::zeros();
        let mut k = SMatrix::<f64, NU, NA>::zeros();
        let mut blocks: Vec<recursion::Block<NG, MG, 1>> = Vec::with_capacity(2);
        let mut iterations = 0;
        // ‖F(P) − P‖ and ‖P‖ of the assembled problem from the halves' (the full P is the
        // halves' blocks, so the squared Frobenius norms add).
        let (mut defect2, mut norm2) = (0.0, 0.0);
        let mirrored_y = halves.len() == 2 && problems.len() == 1;
        for (g, (bg, sol)) in halves.iter().enumerate() {
            let (s, u) = (&self.states[g], &self.inputs[g]);
            for i in 0..NG {
                for j in 0..NG {
                    p[(s[i], s[j])] = sol.p[(i, j)];
                }
            }
            for i in 0..MG {
                for j in 0..NG {
                    k[(u[i], s[j])] = sol.k[(i, j)];
                }
            }
            let geo = match (g, mirrored_y) {
                (1, true) => mirrored_preview(&blocks[0].geo, &self.mirror),
                _ => geometric::<NG, MG, 1>(bg, sol, horizon)?,
            };
            blocks.push(recursion::Block {
                geo,
                inputs: *u,
                channels: [g],
            });
            iterations = iterations.max(sol.iterations);
            let norm = sol.p.norm_squared();
            norm2 += norm;
            defect2 += sol.residual * sol.residual * norm;
        }
        let residual = (defect2 / norm2.max(f64::MIN_POSITIVE)).sqrt();
        let blocks: [recursion::Block<NG, MG, 1>; 2] = blocks
            .try_into()
            .map_err(|_| Error::Internal("two axis halves".into()))?;
        Ok(Solved {
            halves: Some([blocks[0].geo.clone(), blocks[1].geo.clone()]),
            p,
            k,
            window_sums: Arc::new(recursion::Blocks { blocks, horizon }),
            residual,
            iterations,
            stability_bound,
        })
    }
}

/// (Ã, B̃, Q, R) of the augmented problem.
type Problem<'a, const NA: usize, const NU: usize> = (
    &'a SMatrix<f64, NA, NA>,
    &'a SMatrix<f64, NA, NU>,
    &'a SMatrix<f64, NA, NA>,
    &'a SMatrix<f64, NU, NU>,
);

/// Solves the full augmented problem without exploiting any structure.
fn solve_full<const NA: usize, const NU: usize, const NG: usize, const MG: usize>(
    (a, b, q, r): Problem<'_, NA, NU>,
    (options, layout): (&DareOptions, &StateLayout),
    horizon: Option<usize>,
) -> std::result::Result<Solved<NA, NU, NG, MG>, Failure> {
    let identity: [usize; NA] = std::array::from_fn(|i| i);
    let sol = solve_dare(a, b, q, r, options)
        .map_err(|e| e.remap(&identity, &layout.augmented_state_names()))?;
    check_decay(horizon, || sol.spectral_radius())?;
    let block = recursion::Block {
        geo: geometric::<NA, NU, 2>(b, &sol, horizon)?,
        inputs: std::array::from_fn(|i| i),
        channels: [0, 1],
    };
    Ok(Solved {
        halves: None,
        p: sol.p,
        k: sol.k,
        window_sums: Arc::new(recursion::Blocks {
            blocks: [block],
            horizon,
        }),
        residual: sol.residual,
        iterations: sol.iterations,
        stability_bound: sol.stability_bound,
    })
}

fn compute_for<
    const NX: usize,
    const NU: usize,
    const NA: usize,
    const NG: usize,
    const MG: usize,
    const NS: usize,
>(
    config: &GeneratorConfig,
    (a, b, c): (
        &SMatrix<f64, NX, NX>,
        &SMatrix<f64, NX, NU>,
        &SMatrix<f64, 2, NX>,
    ),
) -> Result<PreviewGains> {
    let layout = config.model.layout();
    let (a_aug, b_aug) = augment::<NX, NU, 2, NA>(a, b, c);
    let mut q = SMatrix::<f64, NA, NA>::zeros();
    for i in 0..2 {
        for j in 0..2 {
            q[(i, j)] = config.q_e[i * 2 + j];
        }
    }
    let q_x = config.effective_q_x();
    for i in 0..NX {
        for j in 0..NX {
            q[(2 + i, 2 + j)] = q_x[i * NX + j];
        }
    }
    let r = SMatrix::<f64, NU, NU>::from_row_slice(&config.r);
    let options = DareOptions::default();
    let horizon = config.preview_steps;
    let split = AxisSplit::<NG, MG>::of(layout);
    let problem = (&a_aug, &b_aug, &q, &r);
    let splits = split.decouples(&a_aug, &b_aug, &q, &r);
    let solved = if splits {
        split.solve(problem, (&options, layout), horizon)
    } else {
        solve_full(problem, (&options, layout), horizon)
    }
    .map_err(|e| explain(e, config))?;
    if solved.residual.is_nan() || solved.residual > options.max_residual {
        return Err(Error::NotConverged {
            what: "Riccati equation (relative residual of the assembled solution)",
            iterations: solved.iterations,
            change: solved.residual,
        });
    }
    let k_e: SMatrix<f64, NU, 2> = solved.k.fixed_columns::<2>(0).into_owned();
    let k_x: SMatrix<f64, NU, NX> = solved.k.fixed_columns::<NX>(2).into_owned();
    let (a, b, c, k_e, k_x) = (
        row_major(a),
        row_major(b),
        row_major(c),
        row_major(&k_e),
        row_major(&k_x),
    );
    let system = (&a[..], &b[..], &c[..]);
    let feedback = (&k_e[..], &k_x[..]);
    let mut fast_run = None;
    let servo: Arc<dyn Servo> = if let Some(halves) = &solved.halves {
        let block = |g: usize| {
            let mut axis_states = layout.axis_states(g);
            let states = std::array::from_fn(|_| axis_states.next().expect("NS = blocks"));
            servo::Block::<NS, MG, 1>::new(
                (states, split.inputs[g], [g]),
                system,
                feedback,
                (NX, NU),
            )
        };
        let blocks = [block(0), block(1)];
        fast_run = paired_run::<NG, NS, MG>(halves, &blocks, horizon, (NX, NU));
        Arc::new(servo::Blocks {
            blocks,
            dims: (NX, NU),
        })
    } else {
        let ids = (
            std::array::from_fn(|i| i),
            std::array::from_fn(|i| i),
            [0, 1],
        );
        Arc::new(servo::Blocks {
            blocks: [servo::Block::<NX, NU, 2>::new(
                ids,
                system,
                feedback,
                (NX, NU),
            )],
            dims: (NX, NU),
        })
    };
    Ok(PreviewGains {
        config: config.clone(),
        layout,
        nx: NX,
        nu: NU,
        a,
        b,
        c,
        riccati: row_major(&solved.p),
        k_e,
        k_x,
        kernel: OnceLock::new(),
        window_sums: solved.window_sums,
        servo,
        fast_run,
        residual: solved.residual,
        iterations: solved.iterations,
        stability_bound: solved.stability_bound,
        spectral_radius: OnceLock::new(),
    })
}

/// The AVX2 batch run of a split problem (x86-64; the built-in shapes N = 4, 6).
#[cfg(target_arch = "x86_64")]
fn paired_run<const NG: usize, const NS: usize, const MG: usize>(
    geo: &[GeometricPreview<NG, MG, 1>; 2],
    blocks: &[servo::Block<NS, MG, 1>; 2],
    horizon: Option<usize>,
    dims: (usize, usize),
) -> Option<Arc<dyn FastRun>> {
    use super::paired::{AxisHalf, Paired};
    let halves = [0, 1].map(|g| AxisHalf {
        geo: &geo[g],
        servo: &blocks[g],
    });
    match NG {
        4 => Paired::<NG, MG, 2>::new(halves, horizon, dims).map(|p| Arc::new(p) as _),
        6 => Paired::<NG, MG, 3>::new(halves, horizon, dims).map(|p| Arc::new(p) as _),
        _ => None,
    }
}

#[cfg(not(target_arch = "x86_64"))]
fn paired_run<const NG: usize, const NS: usize, const MG: usize>(
    _: &[GeometricPreview<NG, MG, 1>; 2],
    _: &[servo::Block<NS, MG, 1>; 2],
    _: Option<usize>,
    _: (usize, usize),
) -> Option<Arc<dyn FastRun>> {
    None
}

/// Why computing the gains failed: a Riccati failure (typed, explained by [`explain`]) or
/// another error.
enum Failure {
    Dare(DareError),
    Other(Error),
}

impl From<DareError> for Failure {
    fn from(e: DareError) -> Self {
        Self::Dare(e)
    }
}

impl From<Error> for Failure {
    fn from(e: Error) -> Self {
        Self::Other(e)
    }
}

/// The crate error for a failed solve, with the model-level reason when there is one: in
/// the general model an undetectable mode carried by ΔH means λ_H = 0 (H reaches the ZMP only
/// through Ḣ, so it must be weighted). Decided on the mode's state indices, not its text.
fn explain(failure: Failure, config: &GeneratorConfig) -> Error {
    let e = match failure {
        Failure::Dare(e) => e,
        Failure::Other(e) => return e,
    };
    if let DareError::UnreachableMode {
        mode,
        defect: Defect::Undetectable,
        ..
    } = &e
    {
        let layout = config.model.layout();
        let ham = layout
            .ham
            .map(|h| StateLayout::pair(h).map(StateLayout::augmented));
        if ham.is_some_and(|h| mode.states.iter().any(|s| h.contains(s))) {
            return Error::NoStabilizingSolution(format!(
                "{e}. The horizontal angular momentum H enters the ZMP only through Ḣ, so it \
                 is unobservable and must be weighted: use lambda_h > 0 (got {}) or a q_x with \
                 a positive H block",
                config.lambda_h
            ));
        }
    }
    e.into()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Kajita's classic setting: z_c = 0.814 m, Δt = 5 ms, 1.6 s preview, Q_e = 1, R = 10⁻⁶,
    /// Q_x = 0, g = 9.81. Published values, as printed in `src/data/PreviewControlParameters.ini`
    /// of JRL-Japan's jrl-walkgen (Stasse et al.): Kx = 72719 21550 177.01, Ks = 618.7,
    /// F(1..) = 618.7 777.51 952.26 1082.3 1155.3 1181.4, where F(j) = −G(j).
    #[test]
    fn kajita_classic_gains_match_published_values() {
        let mut config =
            GeneratorConfig::paper(ModelKind::TableCart, crate::pattern::testing::paper_mass());
        config.com_height = 0.814;
        config.preview_steps = Some(320);
        let g = PreviewGains::compute(&config).unwrap();
        let close = |x: f64, printed: f64, digits: i32| {
            let scale = 10f64.powi(printed.abs().log10().floor() as i32 - digits + 1);
            (x - printed).abs() <= 0.5 * scale + 1e-9
        };
        // Per axis the x-gains sit at columns 0, 2, 4 of K_x (blocks r, ṙ, r̈).
        let kx: Vec<f64> = (0..3).map(|i| g.k_x[2 * i]).collect();
        assert!(close(kx[0], 72719.0, 5), "Kx[0] = {}", kx[0]);
        assert!(close(kx[1], 21550.0, 5), "Kx[1] = {}", kx[1]);
        assert!(close(kx[2], 177.01, 5), "Kx[2] = {}", kx[2]);
        assert!(close(g.k_e[0], 618.7, 4), "Ke = {}", g.k_e[0]);
        for (j, printed) in [618.7, 777.51, 952.26, 1082.3, 1155.3, 1181.4]
            .iter()
            .enumerate()
        {
            let gj = -g.kernel().preview[j * 4]; // G(j+1)[x-input, x-output]
            assert!(
                close(gj, *printed, 5),
                "F({}) = {gj}, printed {printed}",
                j + 1
            );
        }
        // Decoupled axes: the y gains equal the x gains.
        assert_eq!(g.k_e[0], g.k_e[3]);
        assert!(g.residual < 1e-10 && g.spectral_radius() < 1.0);
        assert!(g.spectral_radius() <= g.stability_bound && g.stability_bound < 1.0);
    }

    #[test]
    fn general_paper_gains_are_stabilizing() {
        let g = PreviewGains::compute(&GeneratorConfig::paper(
            ModelKind::General,
            crate::pattern::testing::paper_mass(),
        ))
        .unwrap();
        assert!(g.residual < 1e-10, "residual {}", g.residual);
        assert!(g.spectral_radius() < 1.0);
        assert_eq!(g.kernel().preview.len(), 400 * 4 * 2);
    }

    #[test]
    fn zero_lambda_h_is_refused_with_reason() {
        let mut config =
            GeneratorConfig::paper(ModelKind::General, crate::pattern::testing::paper_mass());
        config.lambda_h = 0.0;
        match PreviewGains::compute(&config).unwrap_err() {
            Error::NoStabilizingSolution(msg) => {
                assert!(msg.contains("lambda_h") && msg.contains("ΔH_"), "{msg}");
            }
            other => panic!("unexpected {other:?}"),
        }
    }

    /// The λ_H explanation is decided on the mode's state indices (ΔH in the layout), not on
    /// its name: every state is named "ΔH…" here, and only the true ΔH index is explained.
    #[test]
    fn the_lambda_h_reason_is_decided_on_the_state_not_its_name() {
        use crate::lqr::BadMode;
        let general =
            GeneratorConfig::paper(ModelKind::General, crate::pattern::testing::paper_mass());
        let names = vec!["ΔH_looks_like_it".to_string(); 12];
        let mode = |states: Vec<usize>, defect| {
            Failure::Dare(DareError::UnreachableMode {
                mode: BadMode {
                    eigenvalue_magnitude: 1.0,
                    states,
                },
                defect,
                names: names.clone(),
            })
        };
        let h_y = StateLayout::augmented(StateLayout::pair(general.model.layout().ham.unwrap())[1]);
        let explained = |f: Failure, config: &GeneratorConfig| {
            let e = explain(f, config);
            assert!(matches!(e, Error::NoStabilizingSolution(_)), "{e:?}");
            e.to_string().contains("lambda_h > 0")
        };
        assert!(explained(mode(vec![h_y], Defect::Undetectable), &general));
        assert!(
            !explained(mode(vec![2, 4], Defect::Undetectable), &general),
            "Δr, Δṙ"
        );
        assert!(!explained(
            mode(vec![h_y], Defect::Unstabilizable),
            &general
        ));
        let cart =
            GeneratorConfig::paper(ModelKind::TableCart, crate::pattern::testing::paper_mass());
        assert!(
            !explained(mode(vec![h_y], Defect::Undetectable), &cart),
            "no H there"
        );
    }

    /// An infinite preview: the kernel's gains fold the rest of the sequence into the last
    /// one, so they sum to the infinite total (the sum of 20,000 gains here).
    #[test]
    fn infinite_preview_gains_sum_to_the_whole_sequence() {
        for model in [ModelKind::TableCart, ModelKind::General] {
            let mut config = GeneratorConfig::paper(model, crate::pattern::testing::paper_mass());
            config.preview_steps = None;
            let inf = PreviewGains::compute(&config).unwrap();
            config.preview_steps = Some(20_000);
            let long = PreviewGains::compute(&config).unwrap();
            let n = inf.kernel_steps();
            assert!((500..4000).contains(&n), "{model:?}: {n}");
            let sum = |g: &PreviewGains| {
                let mut s = vec![0.0; 2 * g.nu];
                for row in g.kernel().preview.chunks_exact(2 * g.nu) {
                    s.iter_mut().zip(row).for_each(|(a, b)| *a += b);
                }
                s
            };
            let (a, b) = (sum(&inf), sum(&long));
            let scale = b.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
            for (x, y) in a.iter().zip(&b) {
                assert!((x - y).abs() <= 1e-12 * scale, "{model:?}: {x} vs {y}");
            }
            assert_eq!(inf.preview_steps(), None);
        }
    }

    /// Symmetric weights solve the x half and mirror it; a y weight 1 ulp off forces a
    /// second solve, which must agree with the mirror to round-off.
    #[test]
    fn mirrored_half_equals_a_solved_one() {
        for model in [ModelKind::TableCart, ModelKind::General] {
            let config = GeneratorConfig::paper(model, crate::pattern::testing::paper_mass());
            let mirrored = PreviewGains::compute(&config).unwrap();
            let mut skewed = config.clone();
            let nu = model.nu();
            let y_jerk = StateLayout::pair(model.layout().jerk)[1];
            skewed.r[y_jerk * nu + y_jerk] = f64::from_bits(1e-6_f64.to_bits() + 1);
            let solved = PreviewGains::compute(&skewed).unwrap();
            let rel = |a: &[f64], b: &[f64]| {
                let scale = b.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
                a.iter()
                    .zip(b)
                    .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
                    / scale
            };
            assert!(
                rel(&mirrored.riccati, &solved.riccati) < 1e-12,
                "{model:?} P"
            );
            assert!(rel(&mirrored.k_x, &solved.k_x) < 1e-12, "{model:?} K_x");
            assert!(rel(&mirrored.k_e, &solved.k_e) < 1e-12, "{model:?} K_e");
            let (a, b) = (&mirrored.kernel().preview, &solved.kernel().preview);
            assert!(rel(a, b) < 1e-12, "{model:?} G");
        }
    }

    #[test]
    fn cache_returns_the_same_gains() {
        let config =
            GeneratorConfig::paper(ModelKind::TableCart, crate::pattern::testing::paper_mass());
        let a = PreviewGains::cached(&config).unwrap();
        let b = PreviewGains::cached(&config).unwrap();
        assert!(Arc::ptr_eq(&a, &b));
    }

    #[test]
    fn axis_split_equals_the_full_solve() {
        for model in [ModelKind::TableCart, ModelKind::General] {
            let mut config = GeneratorConfig::paper(model, crate::pattern::testing::paper_mass());
            config.preview_steps = Some(50);
            let split = PreviewGains::compute(&config).unwrap();
            // A tiny cross weight between p_x and p_y defeats the split: the full 2-D solve.
            config.q_e = [1.0, 1e-300, 1e-300, 1.0];
            let full = PreviewGains::compute(&config).unwrap();
            let rel = |a: &[f64], b: &[f64]| {
                let scale = a.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
                a.iter()
                    .zip(b)
                    .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
                    / scale
            };
            assert!(rel(&split.riccati, &full.riccati) < 1e-9, "{model:?} P");
            assert!(rel(&split.k_x, &full.k_x) < 1e-9, "{model:?} K_x");
            assert!(rel(&split.k_e, &full.k_e) < 1e-9, "{model:?} K_e");
            let (gs, gf) = (&split.kernel().preview, &full.kernel().preview);
            assert!(rel(gs, gf) < 1e-9, "{model:?} G");
            assert!((split.spectral_radius() - full.spectral_radius()).abs() < 1e-9);
        }
    }
}
