//! The measured ZMP fed back into the generator: raw, or through a first-order low-pass and
//! in single support only.

use super::options::ZmpFeedback;

/// The state of the feedback path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Feedback {
    mode: ZmpFeedback,
    alpha: f64,
    measured: Option<[f64; 2]>,
    filtered: Option<[f64; 2]>,
}

impl Feedback {
    /// A feedback path of `mode` updated every `dt` [s].
    pub fn new(mode: ZmpFeedback, dt: f64) -> Self {
        let alpha = match mode {
            ZmpFeedback::Filtered { cutoff, .. } => {
                1.0 - (-2.0 * std::f64::consts::PI * cutoff * dt).exp()
            }
            _ => 1.0,
        };
        Self {
            mode,
            alpha,
            measured: None,
            filtered: None,
        }
    }

    /// Takes the ZMP measured in the last step (ignored when not finite: no contact).
    pub fn update(&mut self, zmp: [f64; 2]) {
        if !zmp[0].is_finite() {
            return;
        }
        self.measured = Some(zmp);
        self.filtered = Some(match self.filtered {
            None => zmp,
            Some(f) => [
                f[0] + self.alpha * (zmp[0] - f[0]),
                f[1] + self.alpha * (zmp[1] - f[1]),
            ],
        });
    }

    /// What the generator gets now (`None`: its own model ZMP).
    pub fn value(&self, single_support: bool) -> Option<[f64; 2]> {
        match self.mode {
            ZmpFeedback::Off => None,
            ZmpFeedback::Raw => self.measured,
            ZmpFeedback::Filtered {
                single_support_only,
                ..
            } => {
                if single_support_only && !single_support {
                    None
                } else {
                    self.filtered
                }
            }
        }
    }
}
