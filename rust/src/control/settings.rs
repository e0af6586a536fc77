//! Gains and weights of the pattern controller ([`super::controller`]): each by name, as the
//! `[controller]` table and `gzmp.controller_defaults()` see them.

use crate::error::{Error, Result};
use crate::invalid;

/// Stiffness, damping and integral gain of one task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskGains {
    /// Position (or, for the HAM, integral) gain [1/s²].
    pub kp: f64,
    /// Rate gain [1/s].
    pub kv: f64,
    /// Integral gain on the position error [1/s³] (COM only).
    pub ki: f64,
}

impl TaskGains {
    /// PD gains with critical damping for natural frequency `omega` [rad/s].
    pub const fn critical(omega: f64) -> Self {
        Self {
            kp: omega * omega,
            kv: 2.0 * omega,
            ki: 0.0,
        }
    }
}

/// Gains and weights of the controller (nothing robot-specific: the frames come from the
/// [`Robot`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerSettings {
    /// COM task gains.
    pub com: TaskGains,
    /// COM task weight.
    pub com_weight: f64,
    /// HAM task: `kv` multiplies H_des − H, `kp` its integral (the paper's k_v, k_p).
    pub ham: TaskGains,
    /// HAM task weight (0 leaves the HAM free, as for the table-cart pattern).
    pub ham_weight: f64,
    /// Swing-sole task gains.
    pub swing: TaskGains,
    /// Swing-sole task weight.
    pub swing_weight: f64,
    /// Base-orientation task gains.
    pub base: TaskGains,
    /// Base-orientation task weight.
    pub base_weight: f64,
    /// Joint-posture task gains (towards the configuration at reset).
    pub posture: TaskGains,
    /// Joint-posture weight on every joint (a regularisation: keep it small).
    pub posture_weight: f64,
    /// Posture weight added on the joints off the legs (arms, torso, head): they hold their
    /// posture unless the HAM task needs them.
    pub upper_body_weight: f64,
    /// Joint-limit damper gains: within `limit_margin` of a position limit at distance d, a
    /// joint may approach the limit at up to √kp · d [rad/s or m/s]; a faster approach is
    /// braked at rate kv [1/s] (`ki` unused).
    pub limit: TaskGains,
    /// Joint-limit task weight.
    pub limit_weight: f64,
    /// Distance from a position limit where the joint-limit task starts [rad or m] (at most a
    /// quarter of the joint's range).
    pub limit_margin: f64,
    /// Damping of the stance soles' velocity in the contact constraint [1/s].
    pub contact_damping: f64,
    /// Coulomb friction coefficient of the stance soles' contact wrench cones (their
    /// inscribed pyramid, μ/√2 per tangent axis, is the constraint).
    pub friction: f64,
    /// Distance [m] inside the support polygon where the COM task's commanded ZMP is clamped
    /// (the saturation of the DCM feedback).
    pub zmp_margin: f64,
    /// Weight of the stance wrenches' deviation from the double-support split when a wrench
    /// or torque limit binds: ‖Δf‖² / (M g)² + ‖Δτ‖² / (M g ℓ)², ℓ the sole's half-length.
    pub force_weight: f64,
    /// ε of the ‖v̇‖² regularisation.
    pub regularization: f64,
    /// Controller period [s] (for the integral terms).
    pub dt: f64,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        Self {
            com: TaskGains::critical(20.0),
            com_weight: 10.0,
            ham: TaskGains {
                kp: 0.0,
                kv: 20.0,
                ki: 0.0,
            },
            ham_weight: 1.0,
            swing: TaskGains::critical(30.0),
            swing_weight: 10.0,
            base: TaskGains::critical(20.0),
            base_weight: 1.0,
            posture: TaskGains::critical(5.0),
            posture_weight: 1e-4,
            upper_body_weight: 0.0,
            limit: TaskGains::critical(20.0),
            limit_weight: 100.0,
            limit_margin: 0.05,
            contact_damping: 10.0,
            friction: 0.7,
            zmp_margin: 0.005,
            force_weight: 1e-3,
            regularization: 1e-8,
            dt: 1e-3,
        }
    }
}

impl ControllerSettings {
    /// The gains by task name.
    pub fn gains(&self) -> [(&'static str, TaskGains); 6] {
        [
            ("com", self.com),
            ("ham", self.ham),
            ("swing", self.swing),
            ("base", self.base),
            ("posture", self.posture),
            ("limit", self.limit),
        ]
    }

    /// The weights by name.
    pub fn weights(&self) -> [(&'static str, f64); 12] {
        [
            ("com_weight", self.com_weight),
            ("ham_weight", self.ham_weight),
            ("swing_weight", self.swing_weight),
            ("base_weight", self.base_weight),
            ("posture_weight", self.posture_weight),
            ("upper_body_weight", self.upper_body_weight),
            ("limit_weight", self.limit_weight),
            ("limit_margin", self.limit_margin),
            ("contact_damping", self.contact_damping),
            ("friction", self.friction),
            ("zmp_margin", self.zmp_margin),
            ("force_weight", self.force_weight),
        ]
    }

    /// Sets the gains of task `name` (a name of [`Self::gains`]).
    pub fn set_gains(&mut self, name: &str, gains: TaskGains) -> Result<()> {
        let slot = match name {
            "com" => &mut self.com,
            "ham" => &mut self.ham,
            "swing" => &mut self.swing,
            "base" => &mut self.base,
            "posture" => &mut self.posture,
            "limit" => &mut self.limit,
            other => return Err(self.unknown(other)),
        };
        *slot = gains;
        Ok(())
    }

    /// Sets a number: a weight of [`Self::weights`] or `regularization`.
    pub fn set_number(&mut self, name: &str, value: f64) -> Result<()> {
        let slot = match name {
            "com_weight" => &mut self.com_weight,
            "ham_weight" => &mut self.ham_weight,
            "swing_weight" => &mut self.swing_weight,
            "base_weight" => &mut self.base_weight,
            "posture_weight" => &mut self.posture_weight,
            "upper_body_weight" => &mut self.upper_body_weight,
            "limit_weight" => &mut self.limit_weight,
            "limit_margin" => &mut self.limit_margin,
            "contact_damping" => &mut self.contact_damping,
            "friction" => &mut self.friction,
            "zmp_margin" => &mut self.zmp_margin,
            "force_weight" => &mut self.force_weight,
            "regularization" => &mut self.regularization,
            other => return Err(self.unknown(other)),
        };
        *slot = value;
        Ok(())
    }

    /// True when `name` is a task whose setting is (kp, kv, ki) gains.
    pub fn is_gains(&self, name: &str) -> bool {
        self.gains().iter().any(|(n, _)| *n == name)
    }

    fn unknown(&self, name: &str) -> Error {
        let gains: Vec<&str> = self.gains().iter().map(|(n, _)| *n).collect();
        let numbers: Vec<&str> = self.weights().iter().map(|(n, _)| *n).collect();
        invalid!(
            "unknown controller setting {name:?}; known: {} (each (kp, kv, ki)), {}, regularization",
            gains.join(", "),
            numbers.join(", ")
        )
    }

    /// Checks the numbers; the message names the setting.
    pub fn validate(&self) -> Result<()> {
        for (name, g) in self.gains() {
            for (part, x) in [("kp", g.kp), ("kv", g.kv), ("ki", g.ki)] {
                if !(x.is_finite() && x >= 0.0) {
                    return Err(invalid!("{name}.{part} must be finite and ≥ 0, got {x}"));
                }
            }
        }
        for (name, w) in self.weights() {
            if !(w.is_finite() && w >= 0.0) {
                return Err(invalid!("{name} must be finite and ≥ 0, got {w}"));
            }
        }
        for (name, x) in [
            ("friction", self.friction),
            ("force_weight", self.force_weight),
        ] {
            if x <= 0.0 {
                return Err(invalid!(
                    "{name} must be positive (the contact wrench cone needs it), got {x}"
                ));
            }
        }
        if !(self.regularization.is_finite() && self.regularization > 0.0) {
            return Err(invalid!(
                "regularization must be positive (it keeps the KKT system regular), got {}",
                self.regularization
            ));
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(invalid!("dt must be positive, got {}", self.dt));
        }
        Ok(())
    }
}
