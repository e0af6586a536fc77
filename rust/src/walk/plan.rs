//! What the closed loop follows: the ZMP reference and the known momentum at the generator's
//! period, the two sole trajectories at the simulator's period.

use crate::control::FootTarget;
use crate::dynamics::kinematics::yaw_rotation;
use crate::dynamics::spatial::{Motion, Se3, V3};
use crate::error::Result;
use crate::invalid;

/// A sole trajectory sampled at the simulator's period (N_s samples).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FootPlan {
    /// Sole-centre position, (N_s, 3) [m].
    pub position: Vec<[f64; 3]>,
    /// Its velocity [m/s].
    pub velocity: Vec<[f64; 3]>,
    /// Its acceleration [m/s²].
    pub acceleration: Vec<[f64; 3]>,
    /// Heading (rotation about z) [rad].
    pub yaw: Vec<f64>,
    /// Heading rate [rad/s].
    pub yaw_rate: Vec<f64>,
    /// Heading acceleration [rad/s²].
    pub yaw_acc: Vec<f64>,
    /// True while the foot stands.
    pub contact: Vec<bool>,
}

impl FootPlan {
    /// Checks lengths (`n` samples) and finiteness; `name` labels the messages.
    pub fn check(&self, name: &str, n: usize) -> Result<()> {
        let lens = [
            self.position.len(),
            self.velocity.len(),
            self.acceleration.len(),
            self.yaw.len(),
            self.yaw_rate.len(),
            self.yaw_acc.len(),
            self.contact.len(),
        ];
        if lens.iter().any(|&l| l != n) {
            return Err(invalid!(
                "every array of the {name} foot plan must have {n} samples (one per simulator \
                 step), got lengths {lens:?}"
            ));
        }
        let finite = self
            .position
            .iter()
            .chain(&self.velocity)
            .chain(&self.acceleration)
            .flatten()
            .chain(&self.yaw)
            .chain(&self.yaw_rate)
            .chain(&self.yaw_acc)
            .all(|x| x.is_finite());
        if !finite {
            return Err(invalid!("the {name} foot plan contains NaN or Inf"));
        }
        Ok(())
    }

    /// Samples `from..to` of this plan followed by the whole of `tail`.
    pub fn joined(&self, from: usize, to: usize, tail: &FootPlan) -> FootPlan {
        fn cat<T: Clone>(head: &[T], tail: &[T]) -> Vec<T> {
            head.iter().chain(tail).cloned().collect()
        }
        FootPlan {
            position: cat(&self.position[from..to], &tail.position),
            velocity: cat(&self.velocity[from..to], &tail.velocity),
            acceleration: cat(&self.acceleration[from..to], &tail.acceleration),
            yaw: cat(&self.yaw[from..to], &tail.yaw),
            yaw_rate: cat(&self.yaw_rate[from..to], &tail.yaw_rate),
            yaw_acc: cat(&self.yaw_acc[from..to], &tail.yaw_acc),
            contact: cat(&self.contact[from..to], &tail.contact),
        }
    }

    /// The controller's target at sample `k`.
    pub fn target(&self, k: usize) -> FootTarget {
        FootTarget {
            placement: Se3 {
                rot: yaw_rotation(self.yaw[k]),
                trans: V3::from(self.position[k]),
            },
            velocity: Motion::new(
                V3::from(self.velocity[k]),
                V3::new(0.0, 0.0, self.yaw_rate[k]),
            ),
            acceleration: Motion::new(
                V3::from(self.acceleration[k]),
                V3::new(0.0, 0.0, self.yaw_acc[k]),
            ),
            contact: self.contact[k],
        }
    }
}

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
