//! The normalised objectives of eq. (14) and the scalarised reward of eq. (22).

use serde::{Deserialize, Serialize};

/// Bounds of eq. (12)-(13) used by eq. (14), and the fuzzy power scale.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Normalization {
    /// `P^min`, watts.
    pub p_min_w: f64,
    /// `P^max`, watts.
    pub p_max_w: f64,
    /// `v^min`, m/s.
    pub v_min_mps: f64,
    /// `v^max`, m/s.
    pub v_max_mps: f64,
    /// Largest calibrated joint slot power, the scale of the fuzzy memberships, watts.
    pub joint_p_max_w: f64,
}

impl Normalization {
    /// Eq. (14), clipped to `[0, 1]`: `[f_p, f_v]` of a slot's robot power and velocity.
    ///
    /// ```
    /// use snakegait::env::Normalization;
    /// let n = Normalization { p_min_w: 2.0, p_max_w: 10.0, v_min_mps: 0.25, v_max_mps: 0.75, joint_p_max_w: 1.0 };
    /// assert_eq!(n.objectives(2.0, 0.75), [1.0, 1.0]);
    /// assert_eq!(n.objectives(6.0, 0.5), [0.5, 0.5]);
    /// assert_eq!(n.objectives(20.0, -1.0), [0.0, 0.0]);
    /// ```
    #[must_use]
    pub fn objectives(&self, power_w: f64, velocity_mps: f64) -> [f64; 2] {
        let f_p = (self.p_max_w - power_w) / (self.p_max_w - self.p_min_w);
        let f_v = (velocity_mps - self.v_min_mps) / (self.v_max_mps - self.v_min_mps);
        [f_p.clamp(0.0, 1.0), f_v.clamp(0.0, 1.0)]
    }
}

/// Eq. (22): `U = w f_p + (1 - w) f_v`.
#[must_use]
pub fn scalarize(weight: f64, objectives: [f64; 2]) -> f64 {
    weight * objectives[0] + (1.0 - weight) * objectives[1]
}
