//! Walking-pattern generation by ZMP preview control.
//!
//! * [`layout`]: where r, ṙ, r̈, H, Ḣ sit in each model's state and input (defined once).
//! * [`models`]: the table-cart model (paper eq. 1–3) and the general model with horizontal
//!   angular momentum (eq. 8–11), as discrete state-space systems.
//! * [`config`]: the generator settings, validated.
//! * [`gains`]: Riccati solution and preview gains for a configuration, cached process-wide.
//! * [`queue`]: the preview queue of future references and known output offsets.
//! * [`kernel`]: the preview sum Σ G(j) p(k+j) of one tick, summed directly (online `step`).
//! * [`recursion`]: the preview sums of a whole reference by a backward recursion, O(N)
//!   whatever N_L (batch `run`).
//! * [`servo`]: the state update of eq. 6 in fixed sizes per axis block (`step` and `run`).
//! * `paired` (x86-64): the batch run with both axes in the lanes of AVX2 registers.
//! * [`generator`]: the servo of eq. 6 — online `step` and batch `run`.

pub mod config;
pub mod gains;
pub mod generator;
pub mod kernel;
pub mod layout;
pub mod models;
#[cfg(target_arch = "x86_64")]
pub mod paired;
pub mod queue;
pub mod recursion;
pub mod servo;
#[cfg(test)]
mod testing;

pub use config::{GeneratorConfig, ModelKind, DEFAULT_PREVIEW_TIME, MAX_PREVIEW_STEPS};
pub use gains::PreviewGains;
pub use generator::{
    preview_sums, preview_sums_direct, run, run_portable, Generator, OnlineState, PatternPoint,
    PatternSample, Trajectory,
};
pub use layout::StateLayout;
pub use queue::PreviewQueue;
