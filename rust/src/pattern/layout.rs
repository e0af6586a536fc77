//! The state layout of a pattern model, defined once: which 2-D block of X holds r, ṙ, r̈, H
//! and Ḣ, which block of U holds the jerk and Ḧ, the dimensions and the names.
//!
//! Every block is 2-D (x, y): block b occupies entries `2b` (x) and `2b + 1` (y). Table-cart
//! (paper eq. 3): X = (r, ṙ, r̈), U = u. General (eq. 11): X = (r, ṙ, H, r̈, Ḣ), U = (u, w).
//! The model matrices (`models`), the per-axis split of the Riccati problem (`gains`), the
//! exact evaluation between samples ([`super::PatternSample::at`]) and the Python accessors
//! all read their indices from here.

/// Where each quantity sits in the state X and the input U of one pattern model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateLayout {
    /// State dimension nx (2 × blocks).
    pub nx: usize,
    /// Input dimension nu.
    pub nu: usize,
    /// State block of the COM position r [m].
    pub com: usize,
    /// State block of the COM velocity ṙ [m/s].
    pub com_vel: usize,
    /// State block of the COM acceleration r̈ [m/s²].
    pub com_acc: usize,
    /// State block of the horizontal angular momentum H [kg·m²/s] (general model only).
    pub ham: Option<usize>,
    /// State block of its rate Ḣ [kg·m²/s²] (general model only).
    pub ham_rate: Option<usize>,
    /// Input block of the COM jerk u [m/s³].
    pub jerk: usize,
    /// Input block of Ḧ, w [kg·m²/s³] (general model only).
    pub ham_acc: Option<usize>,
    /// Names of the state components, in order (nx of them).
    pub state_names: &'static [&'static str],
    /// Names of the input components, in order (nu of them).
    pub input_names: &'static [&'static str],
}

/// Largest state dimension of the built-in models (fixed-size buffers of a sample).
pub const MAX_NX: usize = GENERAL.nx;
/// Largest input dimension of the built-in models.
pub const MAX_NU: usize = GENERAL.nu;

/// Kajita's table-cart model: X = (r, ṙ, r̈), U = u.
pub const TABLE_CART: StateLayout = StateLayout {
    nx: 6,
    nu: 2,
    com: 0,
    com_vel: 1,
    com_acc: 2,
    ham: None,
    ham_rate: None,
    jerk: 0,
    ham_acc: None,
    state_names: &["r_x", "r_y", "ṙ_x", "ṙ_y", "r̈_x", "r̈_y"],
    input_names: &["u_x", "u_y"],
};

/// Park & Youm's general model: X = (r, ṙ, H, r̈, Ḣ), U = (u, w).
pub const GENERAL: StateLayout = StateLayout {
    nx: 10,
    nu: 4,
    com: 0,
    com_vel: 1,
    com_acc: 3,
    ham: Some(2),
    ham_rate: Some(4),
    jerk: 0,
    ham_acc: Some(1),
    state_names: &[
        "r_x", "r_y", "ṙ_x", "ṙ_y", "H_x", "H_y", "r̈_x", "r̈_y", "Ḣ_x", "Ḣ_y",
    ],
    input_names: &["u_x", "u_y", "w_x", "w_y"],
};

impl StateLayout {
    /// Number of 2-D state blocks (nx / 2).
    pub const fn blocks(&self) -> usize {
        self.nx / 2
    }

    /// Entry of `axis` (0 = x, 1 = y) of 2-D block `block`.
    pub const fn index(block: usize, axis: usize) -> usize {
        2 * block + axis
    }

    /// True for the state blocks that reach the ZMP crossed through S = [[0, −1], [1, 0]]
    /// (H and Ḣ: p_x moves with Ḣ_y and p_y with Ḣ_x).
    pub fn crosses_axes(&self, block: usize) -> bool {
        self.ham == Some(block) || self.ham_rate == Some(block)
    }

    /// The state entries that drive ZMP axis `axis`, one per block, in block order.
    pub fn axis_states(&self, axis: usize) -> impl Iterator<Item = usize> + '_ {
        (0..self.blocks()).map(move |b| {
            let a = if self.crosses_axes(b) { 1 - axis } else { axis };
            Self::index(b, a)
        })
    }

    /// The input entries that drive ZMP axis `axis`: the jerk of that axis, then Ḧ of the
    /// other one (general model).
    pub fn axis_inputs(&self, axis: usize) -> impl Iterator<Item = usize> + '_ {
        std::iter::once(Self::index(self.jerk, axis))
            .chain(self.ham_acc.map(|b| Self::index(b, 1 - axis)))
    }

    /// Entries of the state block `block`, (x, y).
    pub const fn pair(block: usize) -> [usize; 2] {
        [2 * block, 2 * block + 1]
    }

    /// Entry of the augmented state X̃ = [p; ΔX] (2 + nx) that holds ΔX entry `i`.
    pub const fn augmented(i: usize) -> usize {
        2 + i
    }

    /// Names of the augmented state X̃ = [p; ΔX].
    pub fn augmented_state_names(&self) -> Vec<String> {
        let mut out = vec![
            "p_x (ZMP error integral)".to_string(),
            "p_y (ZMP error integral)".to_string(),
        ];
        out.extend(self.state_names.iter().map(|n| format!("Δ{n}")));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_are_consistent() {
        for l in [TABLE_CART, GENERAL] {
            assert_eq!(l.state_names.len(), l.nx);
            assert_eq!(l.input_names.len(), l.nu);
            let mut blocks = vec![l.com, l.com_vel, l.com_acc];
            blocks.extend(l.ham);
            blocks.extend(l.ham_rate);
            blocks.sort_unstable();
            assert_eq!(
                blocks,
                (0..l.blocks()).collect::<Vec<_>>(),
                "each block once"
            );
            for (b, what) in [(l.com, "r_"), (l.com_vel, "ṙ_"), (l.com_acc, "r̈_")]
                .into_iter()
                .chain(l.ham.map(|b| (b, "H_")))
                .chain(l.ham_rate.map(|b| (b, "Ḣ_")))
            {
                assert_eq!(l.state_names[2 * b], format!("{what}x"));
                assert_eq!(l.state_names[2 * b + 1], format!("{what}y"));
            }
        }
    }

    #[test]
    fn axis_split_of_the_general_model_crosses_the_momentum() {
        let x: Vec<usize> = GENERAL.axis_states(0).collect();
        assert_eq!(x, vec![0, 2, 5, 6, 9], "r_x ṙ_x H_y r̈_x Ḣ_y");
        let u: Vec<usize> = GENERAL.axis_inputs(0).collect();
        assert_eq!(u, vec![0, 3], "u_x w_y");
        let y: Vec<usize> = TABLE_CART.axis_states(1).collect();
        assert_eq!(y, vec![1, 3, 5]);
    }
}
