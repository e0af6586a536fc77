//! What the closed loop follows: the ZMP reference and the known momentum at the generator's
//! period, the two sole trajectories at the simulator's period.

use crate::error::Result;
use crate::invalid;
pub use crate::plan::FootPlan;

/// What the loop follows.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WalkPlan {
    /// ZMP reference at the generator's period, (N_g, 2) [m].
    pub zmp_ref: Vec<[f64; 2]>,
    /// Known ZMP offset d (the predicted momentum), (N_g, 2) [m], or none.
    pub zmp_offset: Option<Vec<[f64; 2]>>,
    /// Known HAM added to the generated one in the HAM target, (N_g, 2) [kg·m²/s], or none.
    pub ham_known: Option<Vec<[f64; 2]>>,
    /// Its rate, (N_g, 2) [N·m].
    pub ham_known_rate: Option<Vec<[f64; 2]>>,
    /// Left and right soles at the simulator's period, N_s = ratio · N_g samples.
    pub feet: [FootPlan; 2],
    /// COM height above the ground the controller holds [m].
    pub com_height: f64,
}

fn check_rows<const W: usize>(name: &str, rows: &[[f64; W]], n: usize) -> Result<()> {
    if rows.len() != n {
        return Err(invalid!("{name} must have {n} samples, got {}", rows.len()));
    }
    if rows.iter().flatten().any(|x| !x.is_finite()) {
        return Err(invalid!("{name} contains NaN or Inf"));
    }
    Ok(())
}

impl WalkPlan {
    /// Generator samples N_g.
    pub fn len(&self) -> usize {
        self.zmp_ref.len()
    }

    /// True without samples.
    pub fn is_empty(&self) -> bool {
        self.zmp_ref.is_empty()
    }

    /// Checks every array against N_g generator samples and `ratio` simulator steps per
    /// generator sample.
    pub fn check(&self, ratio: usize) -> Result<()> {
        let n_g = self.len();
        if n_g < 2 {
            return Err(invalid!("the plan needs at least 2 generator samples"));
        }
        check_rows("zmp_ref", &self.zmp_ref, n_g)?;
        for (name, rows) in [
            ("zmp_offset", &self.zmp_offset),
            ("ham_known", &self.ham_known),
            ("ham_known_rate", &self.ham_known_rate),
        ] {
            if let Some(rows) = rows {
                check_rows(name, rows, n_g)?;
            }
        }
        let n_s = n_g * ratio;
        self.feet[0].check("left", n_s)?;
        self.feet[1].check("right", n_s)?;
        if !(self.com_height.is_finite() && self.com_height > 0.0) {
            return Err(invalid!(
                "com_height must be positive, got {}",
                self.com_height
            ));
        }
        Ok(())
    }

    /// The known HAM and its rate at simulator sample `n` (`k` = n / ratio, `frac` ∈ [0, 1)
    /// the fraction of the generator period elapsed), linear between generator samples and
    /// held past the end; zero where not given.
    pub fn known_ham(&self, k: usize, frac: f64) -> [[f64; 2]; 2] {
        let k1 = (k + 1).min(self.len() - 1);
        let lerp = |rows: &Option<Vec<[f64; 2]>>| match rows {
            Some(r) => [0, 1].map(|a| r[k][a] + (r[k1][a] - r[k][a]) * frac),
            None => [0.0; 2],
        };
        [lerp(&self.ham_known), lerp(&self.ham_known_rate)]
    }

    /// Ground height under the stance feet at sample `n` (their mean; 0 in flight).
    pub fn ground(&self, n: usize) -> f64 {
        let (mut sum, mut count) = (0.0, 0);
        for f in &self.feet {
            if f.contact[n] {
                sum += f.position[n][2];
                count += 1;
            }
        }
        if count == 0 {
            0.0
        } else {
            sum / count as f64
        }
    }

    /// The base heading at sample `n` (the mean of the feet's), its rate and acceleration.
    pub fn heading(&self, n: usize) -> [f64; 3] {
        let [l, r] = &self.feet;
        [
            0.5 * (l.yaw[n] + r.yaw[n]),
            0.5 * (l.yaw_rate[n] + r.yaw_rate[n]),
            0.5 * (l.yaw_acc[n] + r.yaw_acc[n]),
        ]
    }

    /// True when exactly one foot stands at sample `n`.
    pub fn single_support(&self, n: usize) -> bool {
        self.feet[0].contact[n] != self.feet[1].contact[n]
    }
}
