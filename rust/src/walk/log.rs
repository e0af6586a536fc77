//! The log of a walk, at the simulator's period (row-major arrays).

use super::support::MAX_VERTICES;

/// The log of a walk at the simulator's period (N ≤ N_s samples, row-major arrays).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WalkLog {
    /// Samples logged N.
    pub len: usize,
    /// Simulator period [s].
    pub dt: f64,
    /// Time of each sample (the start of its step) [s], (N,).
    pub t: Vec<f64>,
    /// Configuration (Model convention), (N, nq).
    pub q: Vec<f64>,
    /// Velocity, (N, nv).
    pub v: Vec<f64>,
    /// Joint torques that acted during the step (the controller's, clamped to the effort
    /// limits when the simulator clamps), (N, nv − 6).
    pub tau: Vec<f64>,
    /// Measured ZMP (CoP of all contacts) of the step, (N, 2); NaN without contact.
    pub zmp: Vec<f64>,
    /// ZMP reference of the generator sample in force, (N, 2).
    pub zmp_ref: Vec<f64>,
    /// The generator's model ZMP C X + d of that sample, (N, 2).
    pub zmp_pattern: Vec<f64>,
    /// The ZMP the controller planned (of its total reaction), (N, 2).
    pub zmp_planned: Vec<f64>,
    /// COM measured at the start of the step, (N, 3).
    pub com: Vec<f64>,
    /// COM target, (N, 3).
    pub com_ref: Vec<f64>,
    /// HAM measured, (N, 2).
    pub ham: Vec<f64>,
    /// HAM target (generated + known), (N, 2).
    pub ham_ref: Vec<f64>,
    /// Measured per-foot reaction [force; moment about the foot's CoP], (N, 2, 6).
    pub foot_wrench: Vec<f64>,
    /// Measured per-foot CoP, (N, 2, 3).
    pub foot_cop: Vec<f64>,
    /// Planned per-foot contact flags (left, right), (N, 2).
    pub contact: Vec<bool>,
    /// External (disturbance) force of the step, (N, 3) [N].
    pub external_force: Vec<f64>,
    /// The planned support polygon of the step, counter-clockwise, NaN-padded,
    /// (N, MAX_VERTICES, 2) [m].
    pub support_polygon: Vec<f64>,
    /// Signed distance of the measured ZMP to that polygon's edge, (N,) [m]: positive inside,
    /// NaN without contact.
    pub support_distance: Vec<f64>,
    /// Tilt of the base from its nominal orientation at the start of the step, (N,) [rad].
    pub tilt: Vec<f64>,
    /// Steps in which each joint's torque was clamped to its effort limit, (nv − 6,).
    pub effort_clamped: Vec<u64>,
    /// Largest excursion of each joint beyond its position limits over the walk, (nv − 6,)
    /// [rad or m] (0: within its limits throughout).
    pub limit_excess: Vec<f64>,
    /// Largest base-row residual of the controller's inverse dynamics over the walk [N, N·m].
    pub max_base_residual: f64,
    /// Time of the fall, if the robot fell [s].
    pub fell_at: Option<f64>,
    /// Why the walk stopped early, if it did.
    pub stop_reason: Option<String>,
    /// Wall time of the loop [s].
    pub wall_seconds: f64,
}

/// Width of one row of [`WalkLog::support_polygon`].
pub const POLYGON_WIDTH: usize = 2 * MAX_VERTICES;

impl WalkLog {
    /// An empty log at period `dt` with room for `n` samples of a model with `nq`, `nv`.
    pub fn with_capacity(dt: f64, n: usize, nq: usize, nv: usize) -> Self {
        let v = |w: usize| Vec::with_capacity(n * w);
        Self {
            dt,
            t: v(1),
            q: v(nq),
            v: v(nv),
            tau: v(nv - 6),
            zmp: v(2),
            zmp_ref: v(2),
            zmp_pattern: v(2),
            zmp_planned: v(2),
            com: v(3),
            com_ref: v(3),
            ham: v(2),
            ham_ref: v(2),
            foot_wrench: v(12),
            foot_cop: v(6),
            contact: Vec::with_capacity(2 * n),
            external_force: v(3),
            support_polygon: v(POLYGON_WIDTH),
            support_distance: v(1),
            tilt: v(1),
            ..Default::default()
        }
    }
}
