//! What the pattern controller reads each tick ([`Targets`], a [`FootTarget`] per sole) and
//! what it returns ([`ControlOutput`]).

use crate::dynamics::spatial::{Force, Motion, Se3, M3, V3};

/// Where one sole must be: placement, twist and classical acceleration, world-aligned axes at
/// the sole origin, and whether it is a contact constraint (stance) or a task (swing).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootTarget {
    /// World placement of the sole frame.
    pub placement: Se3,
    /// [linear; angular] velocity [m/s, rad/s].
    pub velocity: Motion,
    /// [linear; angular] acceleration [m/s², rad/s²].
    pub acceleration: Motion,
    /// True while the foot stands on the ground.
    pub contact: bool,
}

/// The targets of one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Targets {
    /// COM position, velocity, acceleration [m, m/s, m/s²].
    pub com: [V3; 3],
    /// Horizontal angular momentum about the COM and its rate [kg·m²/s, N·m].
    pub ham: [[f64; 2]; 2],
    /// Base orientation, angular velocity and acceleration (world).
    pub base: (M3, V3, V3),
    /// Left and right sole.
    pub feet: [FootTarget; 2],
}

/// The tracking errors of one tick, target − measured, world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TaskErrors {
    /// COM position [m].
    pub com: V3,
    /// HAM about the COM (x, y) [kg·m²/s].
    pub ham: [f64; 2],
    /// Base orientation, as a rotation vector log(R_d Rᵀ) [rad].
    pub base: V3,
    /// Each sole's pose (left, right): position [m], rotation vector [rad]; zero in stance.
    pub feet: [[f64; 6]; 2],
}

/// What one tick computed.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlOutput {
    /// The tracking errors.
    pub errors: TaskErrors,
    /// Joint torques (nv − 6) [N·m].
    pub tau: Vec<f64>,
    /// The accelerations v̇ (nv) the torques realise.
    pub acceleration: Vec<f64>,
    /// Planned ground reaction per foot (left, right): [force; moment about the sole origin],
    /// world axes [N, N·m]; zero for a swing foot.
    pub wrenches: [Force; 2],
    /// The planned ZMP of the total reaction, on the stance soles' mean height [m].
    pub zmp: [f64; 2],
    /// Measured COM at this tick [m].
    pub com: V3,
    /// COM velocity [m/s].
    pub com_velocity: V3,
    /// Measured HAM (H_x, H_y) [kg·m²/s].
    pub ham: [f64; 2],
    /// Largest |base row| of RNEA with the planned wrenches (0 up to round-off when the
    /// wrenches balance the motion).
    pub base_residual: f64,
    /// The ZMP the COM task commanded before its saturation [m] (NaN when the COM is not
    /// above the soles).
    pub zmp_commanded: [f64; 2],
    /// Whether that ZMP was clamped into the support polygon.
    pub zmp_saturated: bool,
    /// Inequality rows (wrench cones, effort limits) active at the solution; 0: the
    /// equality-constrained solution and its split were the QP's.
    pub active_constraints: usize,
    /// Iterations of the QP solver (0 when it was not needed).
    pub qp_iterations: usize,
    /// False when the effort limits could not hold together with the wrench cones and the
    /// QP was solved with the cones only.
    pub effort_limits_held: bool,
}
