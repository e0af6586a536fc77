//! Whole-body stance kinematics: the configuration that puts both soles, the COM and the base
//! orientation where a plan sample says, for a robot of any size.
//!
//! The 18 task equations (two sole placements, 6 each; the COM, 3; the base orientation, 3)
//! fix a 12-joint legs-only biped completely; a robot with arms and a torso has freedom left,
//! which is held at the nominal posture: each Newton step is the damped least-squares task step
//! plus the posture error projected on the tasks' null space,
//!
//! ```text
//! Δq = Jᵀ (J Jᵀ + μ I)⁻¹ (−r)  +  (I − Q Qᵀ) (q_posture ⊖ q),      Q R = Jᵀ
//! ```
//!
//! so that the solution meets the tasks and is, among the configurations that do, the one
//! nearest the posture (to first order). μ = 10⁻¹⁰ + 10⁻⁶ ‖r‖² (Levenberg–Marquardt); the
//! projector uses an orthonormal basis Q of the task rows, not the damped inverse, so the
//! posture never pulls on the tasks; for a square J (a legs-only biped) it vanishes and this is
//! the damped Gauss–Newton step.
//! Joints are clamped into their limits after every step; a target that needs a joint beyond
//! its limit leaves a residual, reported with the joints at their limits.

use nalgebra::{DMatrix, DVector};

use crate::dynamics::centroidal::com_jacobian;
use crate::dynamics::configuration::{checked_configuration, difference, integrate};
use crate::dynamics::kinematics::{frame_jacobian, frame_placement, placements, Reference};
use crate::dynamics::spatial::{log3, Se3, M3, V3};
use crate::dynamics::{Data, JointKind, Model};
use crate::error::{Error, Result};
use crate::invalid;
use crate::robot::Robot;

/// Number of task equations.
pub const TASK_ROWS: usize = 18;

/// One sample of a plan: where the two soles, the COM and the base must be.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanPose {
    /// World placement of the left sole frame.
    pub left: Se3,
    /// World placement of the right sole frame.
    pub right: Se3,
    /// COM position [m].
    pub com: V3,
    /// Base orientation.
    pub base: M3,
}

/// Which frames carry the tasks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StanceTasks {
    /// Frame index of the left sole.
    pub left: usize,
    /// Frame index of the right sole.
    pub right: usize,
    /// Frame index of the base (orientation task).
    pub base: usize,
}

impl StanceTasks {
    /// The soles and the base of `robot`.
    pub fn of(robot: &Robot) -> Self {
        Self {
            left: robot.soles[0].frame,
            right: robot.soles[1].frame,
            base: robot.base,
        }
    }
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StanceSolution {
    /// Newton iterations taken.
    pub iterations: usize,
    /// Largest task residual [m or rad].
    pub residual: f64,
}

/// The task rows of the stance solve (see [`TASK_ROWS`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StanceTask {
    /// Rows 0–2: the left sole's position.
    LeftSolePosition,
    /// Rows 3–5: the left sole's orientation.
    LeftSoleOrientation,
    /// Rows 6–8: the right sole's position.
    RightSolePosition,
    /// Rows 9–11: the right sole's orientation.
    RightSoleOrientation,
    /// Rows 12–14: the COM.
    Com,
    /// Rows 15–17: the base orientation.
    BaseOrientation,
}

impl StanceTask {
    /// The task of residual row `row`.
    pub fn of_row(row: usize) -> Self {
        match row / 3 {
            0 => Self::LeftSolePosition,
            1 => Self::LeftSoleOrientation,
            2 => Self::RightSolePosition,
            3 => Self::RightSoleOrientation,
            4 => Self::Com,
            _ => Self::BaseOrientation,
        }
    }

    /// "the right sole's position", … for messages.
    pub fn label(self) -> &'static str {
        match self {
            Self::LeftSolePosition => "the left sole's position",
            Self::LeftSoleOrientation => "the left sole's orientation",
            Self::RightSolePosition => "the right sole's position",
            Self::RightSoleOrientation => "the right sole's orientation",
            Self::Com => "the COM",
            Self::BaseOrientation => "the base orientation",
        }
    }

    /// The residual's unit: "m" or "rad".
    pub fn unit(self) -> &'static str {
        match self {
            Self::LeftSolePosition | Self::RightSolePosition | Self::Com => "m",
            _ => "rad",
        }
    }
}

/// Which limit of a joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LimitSide {
    /// The lower limit.
    Lower,
    /// The upper limit.
    Upper,
}

impl LimitSide {
    /// "lower" or "upper".
    pub fn label(self) -> &'static str {
        match self {
            Self::Lower => "lower",
            Self::Upper => "upper",
        }
    }
}

/// The joint limit that holds the solve back: of the joints at a limit, the one the
/// unconstrained task step pushes hardest beyond it.
#[derive(Debug, Clone, PartialEq)]
pub struct BindingLimit {
    /// The joint's name.
    pub joint: String,
    /// Its body (index in the model's bodies).
    pub body: usize,
    /// Which limit.
    pub side: LimitSide,
    /// The limit's value [rad or m].
    pub limit: f64,
    /// How far the task step pushes beyond it [rad or m].
    pub push: f64,
}

/// Why a solve failed, typed so that callers add their context (the sample, the time, the
/// plan; [`super::diagnosis`]): the largest residual and its task, the limit that binds (none:
/// the target is out of the legs' reach, or a singular stance), the joints at their limits.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}", self.describe())]
pub struct StanceFailure {
    /// Largest task residual [m or rad].
    pub residual: f64,
    /// The task of the largest residual.
    pub task: StanceTask,
    /// The joint limit that binds, if one does.
    pub binding: Option<BindingLimit>,
    /// Names of the joints at a position limit in the last iterate.
    pub at_limits: Vec<String>,
    /// Iterations run.
    pub iterations: usize,
}

impl StanceFailure {
    /// "residual 3.1e-2 m on the right sole's position; joint "X" at its lower limit -0.520"
    /// for error messages.
    pub fn describe(&self) -> String {
        let mut out = format!(
            "residual {:.2e} {} on {}",
            self.residual,
            self.task.unit(),
            self.task.label()
        );
        if let Some(b) = &self.binding {
            out += &format!(
                "; joint {:?} at its {} limit {:.4}",
                b.joint,
                b.side.label(),
                b.limit
            );
        }
        if !self.at_limits.is_empty() {
            out += &format!("; joints at their limits: {:?}", self.at_limits);
        }
        out
    }
}

/// The workspace of the stance solver for one model (allocation-free after construction).
///
/// Matrices are row-major slices: J (18 × nv) and its copy with the limited joints' columns
/// zeroed, J Jᵀ and the Cholesky factors (18 × 18, lower triangle). A task row is non-zero only
/// on the DoFs its frame depends on (a sole: the floating base and its leg; the base: the
/// floating base; the COM: every DoF), so the products run over those columns only; J's
/// columns are the DoFs reordered (`slot`) so that those sets are contiguous — the DoFs both
/// soles depend on, then the left leg's, the right leg's, the rest.
#[derive(Debug, Clone)]
pub struct StanceSolver {
    tasks: StanceTasks,
    posture: Vec<f64>,
    data: Data,
    r: [f64; TASK_ROWS],
    jac: Vec<f64>,
    normal: Box<[f64; SQUARE]>,
    block: Vec<f64>,
    moments: Vec<(f64, V3)>,
    step: Vec<f64>,
    posture_error: Vec<f64>,
    projected: [f64; TASK_ROWS],
    rhs: [f64; TASK_ROWS],
    next: Vec<f64>,
    /// Cholesky factors (lower) of J Jᵀ + μ I (the task step) and of J Jᵀ (the projector).
    damped: Box<[f64; SQUARE]>,
    undamped: Box<[f64; SQUARE]>,
    /// J with the columns of the joints at a limit zeroed (the posture's projector), and its
    /// J Jᵀ.
    free_jac: Vec<f64>,
    free_normal: Box<[f64; SQUARE]>,
    /// The DoFs each row block (left sole, right sole, COM, base) can be non-zero on; and
    /// those two blocks share, `shared[a][b]`.
    columns: [Runs; 4],
    shared: [[Runs; 4]; 4],
    /// The column of each DoF.
    slot: Vec<usize>,
    /// The DoFs of the left sole's, the right sole's and the base's rows.
    frame_dofs: [Vec<usize>; 3],
    /// The task step and the projected posture error in column order (nv).
    step_p: Vec<f64>,
    posture_p: Vec<f64>,
}

/// The row block of task row `row`: 0 left sole, 1 right sole, 2 COM, 3 base.
#[inline]
fn block_of(row: usize) -> usize {
    match row {
        0..=5 => 0,
        6..=11 => 1,
        12..=14 => 2,
        _ => 3,
    }
}

/// Sets of DoFs as sorted runs of consecutive indices, [start, end).
type Runs = Vec<(usize, usize)>;

/// The runs of the sorted, distinct `dofs`.
fn runs_of(dofs: &[usize]) -> Runs {
    let mut runs: Runs = Vec::new();
    for &d in dofs {
        match runs.last_mut() {
            Some((_, end)) if *end == d => *end += 1,
            _ => runs.push((d, d + 1)),
        }
    }
    runs
}

/// The DoFs frame `f`'s placement depends on (its body's and its ancestors'), sorted.
fn frame_dofs(model: &Model, f: usize) -> Vec<usize> {
    let mut dofs = Vec::new();
    let mut body = model.frames[f].body;
    while let Some(b) = body {
        let jb = &model.bodies[b];
        dofs.extend(jb.idx_v..jb.idx_v + jb.kind.nv());
        body = jb.parent;
    }
    dofs.sort_unstable();
    dofs
}

/// The runs of the columns `slot` gives `dofs`.
fn runs_in_columns(dofs: &[usize], slot: &[usize]) -> Runs {
    let mut cols: Vec<usize> = dofs.iter().map(|&d| slot[d]).collect();
    cols.sort_unstable();
    runs_of(&cols)
}

/// The DoFs in both `a` and `b`, as runs.
fn intersection(a: &Runs, b: &Runs) -> Runs {
    let inside = |runs: &Runs, d: usize| runs.iter().any(|&(s, e)| (s..e).contains(&d));
    let dofs: Vec<usize> = a
        .iter()
        .flat_map(|&(s, e)| s..e)
        .filter(|&d| inside(b, d))
        .collect();
    runs_of(&dofs)
}

/// Σ a_i b_i over equal-length slices (in four interleaved partial sums, which the compiler
/// turns into vector instructions).
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    let mut acc = [0.0; 4];
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// `y += α x` over equal-length slices.
#[inline]
fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// The task rows of each row block.
const BLOCK_ROWS: [(usize, usize); 4] = [(0, 6), (6, 12), (12, 15), (15, 18)];

/// A Aᵀ (18 × 18, lower triangle) of the row-major `a` (18 × nv) over the shared columns.
fn normal_into(a: &[f64], nv: usize, shared: &[[Runs; 4]; 4], out: &mut [f64; SQUARE]) {
    for (bi, &(i0, i1)) in BLOCK_ROWS.iter().enumerate() {
        for (bj, &(j0, j1)) in BLOCK_ROWS.iter().enumerate().take(bi + 1) {
            let runs = &shared[bi][bj];
            for i in i0..i1 {
                let ri = &a[i * nv..(i + 1) * nv];
                for j in j0..j1.min(i + 1) {
                    let rj = &a[j * nv..(j + 1) * nv];
                    let mut s = 0.0;
                    for &(c0, c1) in runs {
                        s += dot(&ri[c0..c1], &rj[c0..c1]);
                    }
                    out[i * TASK_ROWS + j] = s;
                }
            }
        }
    }
}

/// `out = α Aᵀ y + β out` (nv) of the row-major `a` (18 × nv) over each row's columns.
fn transpose_times(
    a: &[f64],
    columns: &[Runs; 4],
    y: &[f64; TASK_ROWS],
    alpha: f64,
    beta: f64,
    out: &mut [f64],
) {
    let nv = out.len();
    if beta == 0.0 {
        out.fill(0.0);
    } else if beta != 1.0 {
        out.iter_mut().for_each(|x| *x *= beta);
    }
    for (i, yi) in y.iter().enumerate() {
        let row = &a[i * nv..(i + 1) * nv];
        for &(s, e) in &columns[block_of(i)] {
            axpy(alpha * yi, &row[s..e], &mut out[s..e]);
        }
    }
}

/// `out = A x` (18) of the row-major `a` (18 × nv) over each row's columns.
fn times(a: &[f64], columns: &[Runs; 4], x: &[f64], out: &mut [f64; TASK_ROWS]) {
    let nv = x.len();
    for (i, o) in out.iter_mut().enumerate() {
        let row = &a[i * nv..(i + 1) * nv];
        *o = columns[block_of(i)]
            .iter()
            .map(|&(s, e)| dot(&row[s..e], &x[s..e]))
            .sum();
    }
}

/// Entries of an 18 × 18 matrix.
const SQUARE: usize = TASK_ROWS * TASK_ROWS;

/// The lower Cholesky factor of `a + shift I` (symmetric positive definite, 18 × 18, its lower
/// triangle, row-major) into `l`, without allocating (right-looking: each column scaled, then
/// the trailing rows updated); false when it is not positive definite.
fn cholesky_into(a: &[f64; SQUARE], shift: f64, l: &mut [f64; SQUARE]) -> bool {
    const N: usize = TASK_ROWS;
    for i in 0..N {
        l[i * N..i * N + i + 1].copy_from_slice(&a[i * N..i * N + i + 1]);
        l[i * N + i] += shift;
    }
    let mut column = [0.0; N];
    for j in 0..N {
        let d = l[j * N + j];
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        l[j * N + j] = d;
        for i in j + 1..N {
            l[i * N + j] /= d;
            column[i] = l[i * N + j];
        }
        for i in j + 1..N {
            let lij = column[i];
            axpy(-lij, &column[j + 1..=i], &mut l[i * N + j + 1..=i * N + i]);
        }
    }
    true
}

/// Solves L Lᵀ x = b in place (`l` from [`cholesky_into`]).
fn cholesky_solve(l: &[f64; SQUARE], b: &mut [f64; TASK_ROWS]) {
    const N: usize = TASK_ROWS;
    for i in 0..N {
        b[i] = (b[i] - dot(&l[i * N..i * N + i], &b[..i])) / l[i * N + i];
    }
    for i in (0..N).rev() {
        b[i] /= l[i * N + i];
        let x = b[i];
        axpy(-x, &l[i * N..i * N + i], &mut b[..i]);
    }
}

/// Largest change of one coordinate in a Newton step [rad or m] (a trust region).
const MAX_STEP: f64 = 0.2;
/// The posture term has settled when its null-space step is below this [rad] (a micro-radian:
/// far below anything the momentum feels).
const POSTURE_TOLERANCE: f64 = 1e-6;

/// Joints within this of a limit are held there by the posture term [rad]: one the task step
/// has just moved a hair off its limit would otherwise be pulled back beyond it by the posture,
/// clamped, and so on every other iteration (a joint with its posture at a limit, e.g. Talos'
/// grippers).
const LIMIT_BAND: f64 = 1e-6;

/// Whether the posture term leaves joint `b` (revolute) at `x` where it is.
#[inline]
fn held_at_limit(b: &crate::dynamics::Body, x: f64) -> bool {
    x <= b.lower + LIMIT_BAND || x >= b.upper - LIMIT_BAND
}

/// Largest absolute entry.
fn amax(x: &[f64]) -> f64 {
    x.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
}

impl StanceSolver {
    /// A solver of `tasks` on `model` holding the free joints at `posture` (nq).
    pub fn new(model: &Model, tasks: StanceTasks, posture: &[f64]) -> Result<Self> {
        if !model.floating_base() {
            return Err(invalid!("the stance tasks need a floating-base model"));
        }
        if model
            .bodies
            .iter()
            .any(|b| matches!(b.kind, JointKind::Prismatic { .. }))
        {
            return Err(invalid!(
                "the stance solver handles revolute joints only (the model has a prismatic joint)"
            ));
        }
        for f in [tasks.left, tasks.right, tasks.base] {
            if f >= model.frames.len() {
                return Err(invalid!("frame index {f} out of range"));
            }
        }
        let posture = checked_configuration(model, posture, "posture")?;
        let nv = model.nv;
        let frame_dofs = [
            frame_dofs(model, tasks.left),
            frame_dofs(model, tasks.right),
            frame_dofs(model, tasks.base),
        ];
        let group = |d: usize| match (frame_dofs[0].contains(&d), frame_dofs[1].contains(&d)) {
            (true, true) => 0,
            (true, false) => 1,
            (false, true) => 2,
            (false, false) => 3,
        };
        let mut order: Vec<usize> = (0..nv).collect();
        order.sort_by_key(|&d| (group(d), d));
        let mut slot = vec![0; nv];
        for (c, &d) in order.iter().enumerate() {
            slot[d] = c;
        }
        let columns = [
            runs_in_columns(&frame_dofs[0], &slot),
            runs_in_columns(&frame_dofs[1], &slot),
            vec![(0, nv)],
            runs_in_columns(&frame_dofs[2], &slot),
        ];
        let shared = std::array::from_fn(|a| {
            std::array::from_fn(|b| intersection(&columns[a], &columns[b]))
        });
        Ok(Self {
            tasks,
            posture,
            data: Data::new(model),
            r: [0.0; TASK_ROWS],
            jac: vec![0.0; TASK_ROWS * nv],
            normal: Box::new([0.0; SQUARE]),
            block: vec![0.0; 6 * nv],
            moments: vec![(0.0, V3::zeros()); model.bodies.len()],
            step: vec![0.0; nv],
            posture_error: vec![0.0; nv],
            projected: [0.0; TASK_ROWS],
            rhs: [0.0; TASK_ROWS],
            next: vec![0.0; model.nq],
            damped: Box::new([0.0; SQUARE]),
            undamped: Box::new([0.0; SQUARE]),
            free_jac: vec![0.0; TASK_ROWS * nv],
            free_normal: Box::new([0.0; SQUARE]),
            columns,
            shared,
            slot,
            frame_dofs,
            step_p: vec![0.0; nv],
            posture_p: vec![0.0; nv],
        })
    }

    /// The task residuals at the current placements: left sole (position, orientation), right
    /// sole, COM, base orientation; world frame.
    fn residual(&mut self, model: &Model, target: &PlanPose) {
        let t = self.tasks;
        let data = &self.data;
        let mut k = 0;
        for (frame, goal) in [(t.left, &target.left), (t.right, &target.right)] {
            let x = frame_placement(model, data, frame);
            let dp = x.trans - goal.trans;
            let dr = log3(&(x.rot * goal.rot.transpose()));
            for i in 0..3 {
                self.r[k + i] = dp[i];
                self.r[k + 3 + i] = dr[i];
            }
            k += 6;
        }
        let c = crate::dynamics::centroidal::center_of_mass(model, data) - target.com;
        let base = frame_placement(model, data, t.base).rot;
        let dr = log3(&(base * target.base.transpose()));
        for i in 0..3 {
            self.r[12 + i] = c[i];
            self.r[15 + i] = dr[i];
        }
    }

    /// The task Jacobian (18 × nv) at the current placements: world-aligned sole Jacobians,
    /// the COM Jacobian (A_g's linear rows / M), the base's angular velocity in the world frame.
    fn jacobian(&mut self, model: &Model) {
        let nv = model.nv;
        let t = self.tasks;
        // Only the frames' own DoFs are written: the other entries of their rows stay zero.
        for (i, (row, frame, from)) in [(0, t.left, 0), (6, t.right, 0), (15, t.base, 3)]
            .into_iter()
            .enumerate()
        {
            frame_jacobian(
                model,
                &self.data,
                frame,
                Reference::LocalWorldAligned,
                &mut self.block,
            );
            for r in 0..6 - from {
                let (src, dst) = ((from + r) * nv, (row + r) * nv);
                for &d in &self.frame_dofs[i] {
                    self.jac[dst + self.slot[d]] = self.block[src + d];
                }
            }
        }
        com_jacobian(
            model,
            &self.data,
            &mut self.moments,
            &mut self.block[..3 * nv],
        );
        for r in 0..3 {
            let (src, dst) = (r * nv, (12 + r) * nv);
            for (d, &c) in self.slot.iter().enumerate() {
                self.jac[dst + c] = self.block[src + d];
            }
        }
    }

    /// Clamps the joints of `q` into their limits; true when one was at or beyond a limit.
    fn clamp(model: &Model, q: &mut [f64]) {
        for b in &model.bodies {
            if let JointKind::Revolute { .. } = b.kind {
                q[b.idx_q] = q[b.idx_q].clamp(b.lower, b.upper);
            }
        }
    }

    /// The joints the solve pushed to a limit (at a limit and away from their posture).
    fn at_limits(&self, model: &Model, q: &[f64]) -> Vec<String> {
        model
            .bodies
            .iter()
            .filter(|b| {
                let x = q[b.idx_q];
                matches!(b.kind, JointKind::Revolute { .. })
                    && (x <= b.lower + 1e-9 || x >= b.upper - 1e-9)
                    && (x - self.posture[b.idx_q]).abs() > 1e-9
            })
            .map(|b| b.joint_name.clone())
            .collect()
    }

    /// The damped task step Jᵀ (J Jᵀ + μ I)⁻¹ (−r) into `step_p` (column order), at the
    /// current J and r; false when J Jᵀ + μ I is not positive definite.
    /// `normal` must hold J Jᵀ ([`normal_into`]).
    fn task_step(&mut self, mu: f64) -> bool {
        if !cholesky_into(&self.normal, mu, &mut self.damped) {
            return false;
        }
        for (y, r) in self.rhs.iter_mut().zip(&self.r) {
            *y = -r;
        }
        cholesky_solve(&self.damped, &mut self.rhs);
        transpose_times(
            &self.jac,
            &self.columns,
            &self.rhs,
            1.0,
            0.0,
            &mut self.step_p,
        );
        true
    }

    /// `step` (DoF order) from `step_p` (column order).
    fn step_in_dof_order(&mut self) {
        for (s, &c) in self.step.iter_mut().zip(&self.slot) {
            *s = self.step_p[c];
        }
    }

    /// The posture error e (joints only) minus its part in the span of J's rows (of the
    /// columns of the joints not at a limit): e − Jᵀ (J Jᵀ)⁻¹ J e, or by an orthonormal basis
    /// of the rows (QR of Jᵀ) where J Jᵀ is singular; into `posture_p` (column order).
    fn projected_posture(&mut self, model: &Model, q: &[f64]) {
        let nv = model.nv;
        difference(model, q, &self.posture, &mut self.posture_error);
        self.posture_error[..6].fill(0.0);
        // The joints held at a limit: their columns zeroed in J and their outer products taken
        // off J Jᵀ.
        let mut limited = false;
        self.free_jac.copy_from_slice(&self.jac);
        for b in &model.bodies {
            if !(matches!(b.kind, JointKind::Revolute { .. }) && held_at_limit(b, q[b.idx_q])) {
                continue;
            }
            if !limited {
                self.free_normal.copy_from_slice(&self.normal[..]);
                limited = true;
            }
            self.posture_error[b.idx_v] = 0.0;
            let c = self.slot[b.idx_v];
            for i in 0..TASK_ROWS {
                let ji = self.jac[i * nv + c];
                if ji != 0.0 {
                    for j in 0..=i {
                        self.free_normal[i * TASK_ROWS + j] -= ji * self.jac[j * nv + c];
                    }
                }
                self.free_jac[i * nv + c] = 0.0;
            }
        }
        for (d, &c) in self.slot.iter().enumerate() {
            self.posture_p[c] = self.posture_error[d];
        }
        let (jac, normal) = if limited {
            (&self.free_jac, &self.free_normal)
        } else {
            (&self.jac, &self.normal)
        };
        if cholesky_into(normal, 0.0, &mut self.undamped) {
            times(jac, &self.columns, &self.posture_p, &mut self.projected);
            cholesky_solve(&self.undamped, &mut self.projected);
            transpose_times(
                jac,
                &self.columns,
                &self.projected,
                -1.0,
                1.0,
                &mut self.posture_p,
            );
        } else {
            // Rare (a singular stance): allocates.
            let jt = DMatrix::from_fn(nv, TASK_ROWS, |c, r| jac[r * nv + c]);
            let basis = jt.qr().q();
            let e = DVector::from_column_slice(&self.posture_p);
            let projected = basis.transpose() * &e;
            let rest = e - &basis * projected;
            self.posture_p.copy_from_slice(rest.as_slice());
        }
    }

    /// Solves for `q` (nq; in: the starting guess, checked; out: the solution). The posture
    /// term runs for the first half of `max_iterations`; then plain task steps finish the
    /// solve, so that it converges (quadratically) whenever the tasks can be met.
    pub fn solve(
        &mut self,
        model: &Model,
        target: &PlanPose,
        q: &mut [f64],
        tolerance: f64,
        max_iterations: usize,
    ) -> std::result::Result<StanceSolution, StanceFailure> {
        let nv = model.nv;
        let posture_budget = if nv > TASK_ROWS {
            max_iterations / 2
        } else {
            0
        };
        Self::clamp(model, q);
        for it in 0..=max_iterations {
            placements(model, &mut self.data, q);
            self.residual(model, target);
            let norm = amax(&self.r);
            if !norm.is_finite() {
                return Err(StanceFailure {
                    residual: norm,
                    task: StanceTask::Com,
                    binding: None,
                    at_limits: Vec::new(),
                    iterations: it,
                });
            }
            let with_posture = it < posture_budget;
            if norm <= tolerance && !with_posture {
                return Ok(StanceSolution {
                    iterations: it,
                    residual: norm,
                });
            }
            if it == max_iterations {
                break;
            }
            self.jacobian(model);
            normal_into(&self.jac, nv, &self.shared, &mut self.normal);
            if with_posture {
                // Posture error on the joints, projected on the tasks' null space, so that the
                // posture never pulls on the tasks (J of the projected error is zero to
                // round-off: the factor is of J Jᵀ itself, undamped). A joint at a limit is
                // left where it is by the posture (its column out of the projector): pushed on
                // through the null space, it would be clamped back every iteration, the tasks
                // perturbed by the clamp, and the solve never settle.
                self.projected_posture(model, q);
                if norm <= tolerance && amax(&self.posture_p) <= POSTURE_TOLERANCE {
                    return Ok(StanceSolution {
                        iterations: it,
                        residual: norm,
                    });
                }
            }
            let mu = 1e-10 + 1e-6 * norm * norm;
            if !self.task_step(mu) {
                return Err(self.failure(model, q, target, it));
            }
            if with_posture {
                for (s, e) in self.step_p.iter_mut().zip(&self.posture_p) {
                    *s += e;
                }
            }
            self.step_in_dof_order();
            let largest = amax(&self.step);
            if largest > MAX_STEP {
                let scale = MAX_STEP / largest;
                self.step.iter_mut().for_each(|s| *s *= scale);
            }
            integrate(model, q, &self.step, 1.0, &mut self.next);
            q.copy_from_slice(&self.next);
            Self::clamp(model, q);
        }
        Err(self.failure(model, q, target, max_iterations))
    }

    /// The failure at `q`: the residual and its task, and the limit the unconstrained task
    /// step pushes hardest against.
    fn failure(
        &mut self,
        model: &Model,
        q: &[f64],
        target: &PlanPose,
        iterations: usize,
    ) -> StanceFailure {
        placements(model, &mut self.data, q);
        self.residual(model, target);
        let mut row = 0;
        for (i, r) in self.r.iter().enumerate() {
            if r.abs() > self.r[row].abs() {
                row = i;
            }
        }
        let residual = self.r[row].abs();
        let task = StanceTask::of_row(row);
        let at_limits = self.at_limits(model, q);
        self.jacobian(model);
        normal_into(&self.jac, model.nv, &self.shared, &mut self.normal);
        let mu = 1e-10 + 1e-6 * residual * residual;
        let mut binding: Option<BindingLimit> = None;
        if self.task_step(mu) {
            self.step_in_dof_order();
            for (body, b) in model.bodies.iter().enumerate() {
                let JointKind::Revolute { .. } = b.kind else {
                    continue;
                };
                let (x, dx) = (q[b.idx_q], self.step[b.idx_v]);
                let (side, limit, push) = if x <= b.lower + 1e-9 && dx < 0.0 {
                    (LimitSide::Lower, b.lower, -dx)
                } else if x >= b.upper - 1e-9 && dx > 0.0 {
                    (LimitSide::Upper, b.upper, dx)
                } else {
                    continue;
                };
                if push > 1e-9 && binding.as_ref().is_none_or(|w| push > w.push) {
                    binding = Some(BindingLimit {
                        joint: b.joint_name.clone(),
                        body,
                        side,
                        limit,
                        push,
                    });
                }
            }
        }
        StanceFailure {
            residual,
            task,
            binding,
            at_limits,
            iterations,
        }
    }
}

/// A starting guess for the stance solver: the posture turned by `yaw` [rad], its root placed
/// so that its COM is at `com` (the posture's root is at the origin, turned into the walking
/// frame: its COM offset turns with the heading).
pub fn posture_guess(robot: &Robot, com: V3, yaw: f64) -> Vec<f64> {
    let model = &robot.model;
    let mut q = robot.posture.clone();
    let mut data = Data::new(model);
    let c0 = crate::dynamics::centroidal::com_at(model, &mut data, &q);
    let rot = crate::dynamics::kinematics::yaw_rotation(yaw) * robot.root_rotation();
    let base = com - crate::dynamics::kinematics::yaw_rotation(yaw) * c0;
    q[..3].copy_from_slice(base.as_slice());
    let quat = nalgebra::UnitQuaternion::from_matrix(&rot);
    q[3..7].copy_from_slice(&[quat.i, quat.j, quat.k, quat.w]);
    q
}

/// Maps a failure to the error the caller reports.
pub fn unreachable_error(what: String, failure: &StanceFailure) -> Error {
    invalid!("{what} ({})", failure.describe())
}
