//! Generator settings and their validation.

use crate::error::Result;
use crate::invalid;

use super::layout::{StateLayout, GENERAL, TABLE_CART};

/// Longest preview horizon accepted (samples). 10⁵ samples is 500 s at 5 ms, far past any
/// useful preview; the bound keeps a typo such as 10⁹ from allocating gigabytes.
pub const MAX_PREVIEW_STEPS: usize = 100_000;

/// Preview horizon of the defaults [s]: two 1 s walking steps, the paper's choice.
pub const DEFAULT_PREVIEW_TIME: f64 = 2.0;

/// Which pattern model drives the generator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ModelKind {
    /// Kajita's table-cart model: X = (r, ṙ, r̈), U = jerk.
    TableCart,
    /// Park & Youm's general model: X = (r, ṙ, H, r̈, Ḣ), U = (jerk, Ḧ).
    General,
}

impl ModelKind {
    /// Parses `"table_cart"` or `"general"`.
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "table_cart" | "table-cart" | "tablecart" => Ok(Self::TableCart),
            "general" => Ok(Self::General),
            other => Err(invalid!(
                "model must be \"table_cart\" or \"general\", got {other:?}"
            )),
        }
    }

    /// The canonical name.
    pub fn name(self) -> &'static str {
        match self {
            Self::TableCart => "table_cart",
            Self::General => "general",
        }
    }

    /// Where r, ṙ, r̈, H, Ḣ sit in this model's state (the one definition of the layout).
    pub fn layout(self) -> &'static StateLayout {
        match self {
            Self::TableCart => &TABLE_CART,
            Self::General => &GENERAL,
        }
    }

    /// State dimension nx.
    pub fn nx(self) -> usize {
        self.layout().nx
    }

    /// Input dimension nu.
    pub fn nu(self) -> usize {
        self.layout().nu
    }
}

/// Everything that determines the gains. Matrices are row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct GeneratorConfig {
    /// Pattern model.
    pub model: ModelKind,
    /// Sampling period Δt [s].
    pub dt: f64,
    /// Constant COM height z_c [m].
    pub com_height: f64,
    /// Gravity g [m/s²].
    pub gravity: f64,
    /// Total mass M [kg] (general model; unused by the table-cart model, which takes NaN for
    /// "not given").
    pub mass: f64,
    /// Preview horizon N_L [samples]; `None` previews to the end of the reference and beyond
    /// (N_L → ∞, the reference held at its last value).
    pub preview_steps: Option<usize>,
    /// ZMP-error weight Q_e, (2, 2).
    pub q_e: [f64; 4],
    /// Weight on ΔX, (nx, nx). `None`: zero for the table-cart model and
    /// diag{0, 0, λ_H I, 0, 0} for the general model.
    pub q_x: Option<Vec<f64>>,
    /// λ_H, the HAM weight of the general model's shorthand Q_x.
    pub lambda_h: f64,
    /// Input weight R, (nu, nu).
    pub r: Vec<f64>,
}

impl GeneratorConfig {
    /// The paper's settings for `model` and a robot of `mass` [kg], gzmp's defaults: Δt = 5 ms,
    /// Q_e = I, R = 10⁻⁶ I, λ_H = 10, z_c = 0.3 m, g = 9.81 m/s², a preview of
    /// [`DEFAULT_PREVIEW_TIME`] (N_L = 400).
    pub fn paper(model: ModelKind, mass: f64) -> Self {
        let nu = model.nu();
        let mut r = vec![0.0; nu * nu];
        for i in 0..nu {
            r[i * nu + i] = 1e-6;
        }
        let dt = 0.005;
        Self {
            model,
            dt,
            com_height: 0.3,
            gravity: crate::dynamics::STANDARD_GRAVITY,
            mass,
            preview_steps: Some((DEFAULT_PREVIEW_TIME / dt).round() as usize),
            q_e: [1.0, 0.0, 0.0, 1.0],
            q_x: None,
            lambda_h: 10.0,
            r,
        }
    }

    /// The weight on ΔX actually used, (nx, nx) row-major.
    pub fn effective_q_x(&self) -> Vec<f64> {
        let nx = self.model.nx();
        if let Some(q) = &self.q_x {
            return q.clone();
        }
        let mut q = vec![0.0; nx * nx];
        if let Some(h) = self.model.layout().ham {
            for i in StateLayout::pair(h) {
                q[i * nx + i] = self.lambda_h;
            }
        }
        q
    }

    /// Checks every setting; the message names the offending one.
    pub fn validate(&self) -> Result<()> {
        let positive = |name: &str, value: f64, unit: &str| -> Result<()> {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(invalid!(
                    "{name} must be a positive finite number [{unit}], got {value}"
                ))
            }
        };
        positive("dt", self.dt, "s")?;
        positive("com_height", self.com_height, "m")?;
        positive("gravity", self.gravity, "m/s²")?;
        if self.model == ModelKind::General || !self.mass.is_nan() {
            positive("mass", self.mass, "kg")?;
        }
        if let Some(n_l) = self.preview_steps {
            if n_l == 0 || n_l > MAX_PREVIEW_STEPS {
                return Err(invalid!(
                    "preview_steps must be in 1..={MAX_PREVIEW_STEPS} samples (or None for an \
                     infinite preview), got {n_l}"
                ));
            }
        }
        if !self.lambda_h.is_finite() || self.lambda_h < 0.0 {
            return Err(invalid!(
                "lambda_h must be finite and ≥ 0, got {}",
                self.lambda_h
            ));
        }
        let (nx, nu) = (self.model.nx(), self.model.nu());
        check_matrix("q_e", &self.q_e, 2)?;
        check_matrix("r", &self.r, nu)?;
        if let Some(q) = &self.q_x {
            check_matrix("q_x", q, nx)?;
        }
        Ok(())
    }
}

/// Checks that `m` is an n×n finite symmetric matrix.
fn check_matrix(name: &str, m: &[f64], n: usize) -> Result<()> {
    if m.len() != n * n {
        return Err(invalid!(
            "{name} must be ({n}, {n}), got {} entries",
            m.len()
        ));
    }
    if let Some(i) = m.iter().position(|x| !x.is_finite()) {
        return Err(invalid!(
            "{name} has a non-finite entry at ({}, {})",
            i / n,
            i % n
        ));
    }
    let scale = m.iter().fold(0.0_f64, |s, x| s.max(x.abs()));
    for i in 0..n {
        for j in 0..i {
            if (m[i * n + j] - m[j * n + i]).abs() > 1e-12 * scale {
                return Err(invalid!(
                    "{name} must be symmetric: ({i}, {j}) ≠ ({j}, {i})"
                ));
            }
        }
    }
    Ok(())
}
