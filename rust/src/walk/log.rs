//! The log of a walk: one row per control step in named channels, and the walk's summary.
//!
//! A logged quantity is added here and nowhere else: a line in the [`channels!`] table (its
//! name, shape per step, unit and meaning — the Python `gzmp.Walk` exposes it as an attribute
//! and documents it from this table) and a line in [`WalkLog::record`] that takes it from the
//! step's [`StepRecord`].

use super::replan::ReplanEvent;
use super::support::{Polygon, MAX_VERTICES};
use crate::control::{ControlOutput, Targets};
use crate::dynamics::spatial::V3;
use crate::pattern::PatternSample;
use crate::sim::ContactReport;

/// One dimension of a channel's per-step shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dim {
    /// A fixed size.
    N(usize),
    /// The configuration's size nq.
    Nq,
    /// The velocity's size nv.
    Nv,
    /// The number of actuated joints nv − 6.
    Joints,
}

impl Dim {
    /// The size for a model with `nq`, `nv`.
    pub fn size(self, nq: usize, nv: usize) -> usize {
        match self {
            Self::N(n) => n,
            Self::Nq => nq,
            Self::Nv => nv,
            Self::Joints => nv - 6,
        }
    }

    /// How the documentation writes it.
    pub fn label(self) -> String {
        match self {
            Self::N(n) => n.to_string(),
            Self::Nq => "nq".into(),
            Self::Nv => "nv".into(),
            Self::Joints => "n_joints".into(),
        }
    }
}

/// Name, per-step shape, unit and meaning of a channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelInfo {
    /// Attribute name.
    pub name: &'static str,
    /// Shape of one step's row (the log's arrays are (N, *shape)).
    pub shape: &'static [Dim],
    /// SI unit ("" for a mixed or unitless row).
    pub unit: &'static str,
    /// What it holds.
    pub doc: &'static str,
    /// True for flags (stored as 0.0 / 1.0, given to Python as bool).
    pub boolean: bool,
}

impl ChannelInfo {
    /// Values per step.
    pub fn width(&self, nq: usize, nv: usize) -> usize {
        self.shape.iter().map(|d| d.size(nq, nv)).product()
    }
}

macro_rules! channels {
    ($( #[doc = $doc:literal] $name:ident: [$($dim:expr),*], $unit:literal $(, $flag:ident)?; )*) => {
        /// The per-step channels, row-major (N, *shape) each; see [`CHANNELS`].
        #[derive(Debug, Clone, PartialEq, Default)]
        pub struct Channels {
            $( #[doc = $doc] pub $name: Vec<f64>, )*
        }

        /// Every channel's name, shape, unit and meaning, in the order of [`Channels::data`].
        pub const CHANNELS: &[ChannelInfo] = &[$(ChannelInfo {
            name: stringify!($name),
            shape: &[$($dim),*],
            unit: $unit,
            doc: $doc,
            boolean: channels!(@flag $($flag)?),
        },)*];

        impl Channels {
            /// Every channel's data, in the order of [`CHANNELS`].
            pub fn data(&self) -> Vec<&[f64]> {
                vec![$(&self.$name),*]
            }

            fn reserve(&mut self, n: usize, nq: usize, nv: usize) {
                let mut info = CHANNELS.iter();
                $( let width = info.next().map_or(1, |c| c.width(nq, nv));
                   self.$name.reserve(n * width); )*
            }
        }
    };
    (@flag bool) => { true };
    (@flag) => { false };
}

use Dim::{Joints, Nq, Nv, N};

channels! {
    /// Time of the step (its start) [s].
    t: [], "s";
    /// Configuration at the start of the step (Pinocchio's convention).
    q: [Nq], "";
    /// Velocity at the start of the step (base linear, angular in the base frame; joints).
    v: [Nv], "";
    /// Joint torques that acted during the step (the commanded ones, clamped to the effort limits when the simulator clamps) [N·m].
    tau: [Joints], "N·m";
    /// Joint torques the controller commanded [N·m].
    tau_commanded: [Joints], "N·m";
    /// Measured ZMP: the CoP of all contact forces of the step; NaN without contact [m].
    zmp: [N(2)], "m";
    /// ZMP reference of the generator sample in force [m].
    zmp_ref: [N(2)], "m";
    /// The generator's model ZMP C X + d of that sample [m].
    zmp_pattern: [N(2)], "m";
    /// The ZMP of the total reaction the controller planned [m].
    zmp_planned: [N(2)], "m";
    /// COM measured at the start of the step [m].
    com: [N(3)], "m";
    /// COM target [m].
    com_ref: [N(3)], "m";
    /// HAM about the COM measured (x, y) [kg·m²/s].
    ham: [N(2)], "kg·m²/s";
    /// HAM target: the generated one plus the known (predicted) one [kg·m²/s].
    ham_ref: [N(2)], "kg·m²/s";
    /// Measured reaction per foot (left, right): force, moment about the foot's CoP [N, N·m].
    foot_wrench: [N(2), N(6)], "";
    /// Measured CoP per foot (left, right) [m].
    foot_cop: [N(2), N(3)], "m";
    /// The reaction per foot the controller planned (left, right): force, moment about the sole centre, world axes [N, N·m].
    foot_wrench_planned: [N(2), N(6)], "";
    /// Planned sole centre per foot (left, right): x, y, z [m] and yaw [rad].
    foot_target: [N(2), N(4)], "";
    /// Planned contact per foot (left, right).
    contact: [N(2)], "", bool;
    /// External (disturbance) force of the step [N].
    external_force: [N(3)], "N";
    /// The planned support polygon of the step, counter-clockwise, NaN-padded [m].
    support_polygon: [N(MAX_VERTICES), N(2)], "m";
    /// Signed distance of the measured ZMP to that polygon's edge, positive inside; NaN without contact [m].
    support_polygon_distance: [], "m";
    /// Tilt of the base from its nominal orientation at the start of the step [rad].
    tilt: [], "rad";
}

/// What one control step produced, for [`WalkLog::record`].
pub struct StepRecord<'a> {
    /// Time [s].
    pub t: f64,
    /// State at the start of the step.
    pub q: &'a [f64],
    /// Its velocity.
    pub v: &'a [f64],
    /// Torques that acted.
    pub tau: &'a [f64],
    /// The controller's output (torques commanded, planned ZMP and wrenches, measured COM/HAM).
    pub out: &'a ControlOutput,
    /// The targets of the step.
    pub targets: &'a Targets,
    /// The planned soles' headings (left, right), unwrapped [rad].
    pub foot_yaw: [f64; 2],
    /// The generator sample in force.
    pub pattern: &'a PatternSample,
    /// Measured ZMP (NaN without contact).
    pub zmp: [f64; 2],
    /// The simulator's contact report of the step.
    pub contacts: &'a ContactReport,
    /// External force of the step.
    pub external_force: V3,
    /// The planned support polygon.
    pub polygon: &'a Polygon,
    /// The measured ZMP's distance to its edge.
    pub support_distance: f64,
    /// The base's tilt.
    pub tilt: f64,
}

/// Where a walk's wall time went [s].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WalkTiming {
    /// The whole walk: the walker's set-up (its prediction and reach check) and the loop.
    pub total: f64,
    /// The walker's set-up.
    pub setup: f64,
    /// The momentum prediction (the plan's and the replans').
    pub prediction: f64,
    /// The reachability checks.
    pub reach: f64,
    /// The pattern generator.
    pub generator: f64,
    /// The pattern controller.
    pub controller: f64,
    /// The simulator's steps.
    pub simulator: f64,
    /// Replans, their predictions excluded.
    pub replan: f64,
}

/// The log of a walk (N ≤ N_s steps).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WalkLog {
    /// Steps logged N.
    pub len: usize,
    /// Control (simulator) period [s].
    pub dt: f64,
    /// The per-step channels.
    pub channels: Channels,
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
    /// Where the wall time went.
    pub timing: WalkTiming,
    /// The replans taken, in time order.
    pub replans: Vec<ReplanEvent>,
}

/// Width of one row of the support polygon channel.
pub const POLYGON_WIDTH: usize = 2 * MAX_VERTICES;

impl WalkLog {
    /// An empty log at period `dt` with room for `n` steps of a model with `nq`, `nv`.
    pub fn with_capacity(dt: f64, n: usize, nq: usize, nv: usize) -> Self {
        let mut channels = Channels::default();
        channels.reserve(n, nq, nv);
        Self {
            dt,
            channels,
            effort_clamped: vec![0; nv - 6],
            limit_excess: vec![0.0; nv - 6],
            ..Default::default()
        }
    }

    /// Appends one step.
    pub fn record(&mut self, r: &StepRecord<'_>) {
        let c = &mut self.channels;
        c.t.push(r.t);
        c.q.extend_from_slice(r.q);
        c.v.extend_from_slice(r.v);
        c.tau.extend_from_slice(r.tau);
        c.tau_commanded.extend_from_slice(&r.out.tau);
        c.zmp.extend_from_slice(&r.zmp);
        c.zmp_ref.extend_from_slice(&r.pattern.zmp_ref);
        c.zmp_pattern.extend_from_slice(&r.pattern.zmp);
        c.zmp_planned.extend_from_slice(&r.out.zmp);
        c.com.extend_from_slice(r.out.com.as_slice());
        c.com_ref.extend_from_slice(r.targets.com[0].as_slice());
        c.ham.extend_from_slice(&r.out.ham);
        c.ham_ref.extend_from_slice(&r.targets.ham[0]);
        for i in 0..2 {
            let w = r.contacts.feet.get(i).copied().unwrap_or_default();
            c.foot_wrench.extend_from_slice(w.force.as_slice());
            c.foot_wrench.extend_from_slice(w.moment.as_slice());
            c.foot_cop.extend_from_slice(w.cop.as_slice());
            c.foot_wrench_planned
                .extend_from_slice(&r.out.wrenches[i].to_array());
            let foot = &r.targets.feet[i];
            let p = foot.placement.trans;
            c.foot_target
                .extend_from_slice(&[p.x, p.y, p.z, r.foot_yaw[i]]);
            c.contact.push(if foot.contact { 1.0 } else { 0.0 });
        }
        c.external_force
            .extend_from_slice(r.external_force.as_slice());
        c.support_polygon
            .extend(r.polygon.padded().iter().flatten().copied());
        c.support_polygon_distance.push(r.support_distance);
        c.tilt.push(r.tilt);
        self.len += 1;
    }
}
