//! Mamdani fuzzy inference of Section IV: per module, two joint powers -> one linguistic label
//! (Table 3, eqs. 17-19); `N` module labels -> one of `3^N` states (eq. 20; 81 for the paper's
//! four modules).
//!
//! Membership functions and rules are data, so a config can change the breakpoints and the tests
//! can fire each rule on purpose.

use crate::error::Result;
use serde::{Deserialize, Serialize};

/// Linguistic terms of every fuzzy variable (sets A, B and C of Section IV).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Label {
    /// "Low".
    Low = 0,
    /// "Medium".
    Medium = 1,
    /// "High".
    High = 2,
}

impl Label {
    /// All labels, in index order.
    pub const ALL: [Label; 3] = [Label::Low, Label::Medium, Label::High];

    fn from_index(index: usize) -> Label {
        Label::ALL[index]
    }
}

/// Most modules a fuzzy state encodes: `3^20` (3.5e9) states still fit a `u32`-sized table index
/// and are far past any table's memory (models/README.md, "The model family": one 5-action
/// table of f64 is `3^N x 40` bytes, 1.7 GB at 16 modules).
pub const MAX_MODULES: usize = 20;

/// Number of states of eq. (20): `3^N` for `N` modules.
///
/// ```
/// assert_eq!(snakegait::fuzzy::n_states(4), 81);
/// assert_eq!(snakegait::fuzzy::n_states(2), 9);
/// ```
///
/// # Panics
/// If `modules` exceeds [`MAX_MODULES`].
#[must_use]
pub fn n_states(modules: usize) -> usize {
    assert!(
        modules <= MAX_MODULES,
        "{modules} modules: at most {MAX_MODULES}"
    );
    3usize.pow(modules as u32)
}

/// A membership function with breakpoints in watts.
///
/// ```
/// use snakegait::fuzzy::Membership;
/// let medium = Membership::Triangle([1.0, 2.0, 3.0]);
/// assert_eq!(medium.degree(1.5), 0.5);
/// let high = Membership::Trapezoid([2.0, 3.0, f64::INFINITY, f64::INFINITY]);
/// assert_eq!(high.degree(100.0), 1.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Membership {
    /// Rises from `a` to a peak at `b`, falls to zero at `c`.
    Triangle([f64; 3]),
    /// Rises from `a` to `b`, is 1 on `[b, c]`, falls to zero at `d`; `a = b = -inf` or
    /// `c = d = inf` make an open shoulder.
    Trapezoid([f64; 4]),
}

impl Membership {
    /// Degree of membership of `x`, in `[0, 1]`.
    #[must_use]
    pub fn degree(&self, x: f64) -> f64 {
        let [a, b, c, d] = match *self {
            Membership::Triangle([a, b, c]) => [a, b, b, c],
            Membership::Trapezoid(points) => points,
        };
        if x < a || x > d {
            0.0
        } else if x < b {
            (x - a) / (b - a)
        } else if x <= c {
            1.0
        } else {
            (d - x) / (d - c)
        }
    }
}

/// Low / Medium / High membership functions of one input variable.
#[derive(Debug, Clone, PartialEq)]
pub struct FuzzyVariable {
    /// Indexed by [`Label`].
    pub sets: [Membership; 3],
}

impl FuzzyVariable {
    /// Membership degrees of `x` in Low, Medium and High.
    #[must_use]
    pub fn fuzzify(&self, x: f64) -> [f64; 3] {
        self.sets.map(|set| set.degree(x))
    }
}

/// One rule of Table 3: if the male joint's power is `male` and the female's is `female`, the
/// module's power is `output`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rule {
    /// `A_u`: label of `P_{2j-1}` (male joint).
    pub male: Label,
    /// `B_u`: label of `P_{2j}` (female joint).
    pub female: Label,
    /// `C_u`: the consequent.
    pub output: Label,
}

/// Table 3, in the paper's rule order (the tie-break order of eq. 18).
pub const TABLE3_RULES: [Rule; 9] = {
    use Label::{High as H, Low as L, Medium as M};
    const fn rule(male: Label, female: Label, output: Label) -> Rule {
        Rule {
            male,
            female,
            output,
        }
    }
    [
        rule(L, L, L),
        rule(L, M, M),
        rule(L, H, M),
        rule(M, L, M),
        rule(M, M, M),
        rule(M, H, H),
        rule(H, L, M),
        rule(H, M, H),
        rule(H, H, H),
    ]
};

/// Breakpoints of the input memberships as fractions of a power scale (the calibrated largest
/// joint slot power, `joint_p_max_w`), configurable in `[fuzzy]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FuzzyConfig {
    /// Low: left-shoulder trapezoid, 1 up to `low[0]`, 0 from `low[1]`.
    pub low: [f64; 2],
    /// Medium: triangle `[a, peak, c]`.
    pub medium: [f64; 3],
    /// High: right-shoulder trapezoid, 0 up to `high[0]`, 1 from `high[1]`.
    pub high: [f64; 2],
}

impl Default for FuzzyConfig {
    /// Evenly spread, overlapping Low / Medium / High over `[0, joint_p_max_w]`.
    fn default() -> Self {
        FuzzyConfig {
            low: [0.2, 0.45],
            medium: [0.2, 0.45, 0.7],
            high: [0.45, 0.7],
        }
    }
}

impl FuzzyConfig {
    /// Checks that every breakpoint list is increasing and that the sets overlap, so some label
    /// always has a positive degree (the label set covers the whole input range).
    pub fn validate(&self) -> Result<()> {
        let invalid = |key: &str, value: &[f64], reason: &str| {
            crate::invalid!(format!("fuzzy.{key}"), format!("{value:?}"), "{}", reason)
        };
        for (key, points) in [
            ("low", &self.low[..]),
            ("medium", &self.medium[..]),
            ("high", &self.high[..]),
        ] {
            if points.iter().any(|p| !p.is_finite() || *p < 0.0)
                || points.windows(2).any(|w| w[0] >= w[1])
            {
                return Err(invalid(
                    key,
                    points,
                    "breakpoints must be finite, non-negative and strictly increasing",
                ));
            }
        }
        if self.medium[0] >= self.low[1] || self.high[0] >= self.medium[2] {
            return Err(invalid(
                "medium",
                &self.medium,
                "Low/Medium and Medium/High must overlap (medium[0] < low[1], high[0] < medium[2])",
            ));
        }
        Ok(())
    }

    /// The input variable for a power scale in watts.
    #[must_use]
    pub fn variable(&self, scale_w: f64) -> FuzzyVariable {
        let [l0, l1] = self.low.map(|f| f * scale_w);
        let [m0, m1, m2] = self.medium.map(|f| f * scale_w);
        let [h0, h1] = self.high.map(|f| f * scale_w);
        FuzzyVariable {
            sets: [
                Membership::Trapezoid([f64::NEG_INFINITY, f64::NEG_INFINITY, l0, l1]),
                Membership::Triangle([m0, m1, m2]),
                Membership::Trapezoid([h0, h1, f64::INFINITY, f64::INFINITY]),
            ],
        }
    }
}

/// The Mamdani system of one module.
#[derive(Debug, Clone, PartialEq)]
pub struct ModuleFis {
    /// Memberships of the male joint's power.
    pub male: FuzzyVariable,
    /// Memberships of the female joint's power.
    pub female: FuzzyVariable,
    /// Rules, in tie-break order.
    pub rules: Vec<Rule>,
}

impl ModuleFis {
    /// Table 3 with the same memberships for both inputs.
    #[must_use]
    pub fn table3(variable: FuzzyVariable) -> ModuleFis {
        ModuleFis {
            male: variable.clone(),
            female: variable,
            rules: TABLE3_RULES.to_vec(),
        }
    }

    /// Eq. (17): each rule's firing strength, `min` of its two antecedents' degrees.
    #[must_use]
    pub fn firing_strengths(&self, male_w: f64, female_w: f64) -> Vec<f64> {
        let (male, female) = (self.male.fuzzify(male_w), self.female.fuzzify(female_w));
        self.rules
            .iter()
            .map(|rule| male[rule.male as usize].min(female[rule.female as usize]))
            .collect()
    }

    /// Eqs. (18)-(19): the consequent of the strongest fired rule; ties go to the earlier rule.
    #[must_use]
    pub fn infer(&self, male_w: f64, female_w: f64) -> Label {
        self.rules[self.winning_rule(male_w, female_w)].output
    }

    /// Index of the rule that decides the label (for diagnostics and tests).
    #[must_use]
    pub fn winning_rule(&self, male_w: f64, female_w: f64) -> usize {
        crate::math::argmax(self.firing_strengths(male_w, female_w))
    }
}

/// Eq. (20): joint slot powers -> module labels -> state index.
#[derive(Debug, Clone, PartialEq)]
pub struct StateEncoder {
    fis: ModuleFis,
}

impl StateEncoder {
    /// One encoder for all modules (they are identical).
    #[must_use]
    pub fn new(fis: ModuleFis) -> StateEncoder {
        StateEncoder { fis }
    }

    /// Module labels for joint powers `P_1..P_2N` (module `j` has joints `2j-1`, `2j`).
    #[must_use]
    pub fn labels(&self, joint_power_w: &[f64]) -> Vec<Label> {
        joint_power_w
            .chunks_exact(2)
            .map(|module| self.fis.infer(module[0], module[1]))
            .collect()
    }

    /// The state index of eq. (20).
    #[must_use]
    pub fn state(&self, joint_power_w: &[f64]) -> usize {
        joint_power_w.chunks_exact(2).fold(0, |state, module| {
            state * 3 + self.fis.infer(module[0], module[1]) as usize
        })
    }
}

/// Base-3 number of the module labels, module 1 most significant; all Low is state 0 (`s_0`).
///
/// ```
/// use snakegait::fuzzy::{decode_state, encode_state, Label::*};
/// assert_eq!(encode_state(&[Low, Low, Low, Low]), 0);
/// assert_eq!(encode_state(&[High, High, High, High]), 80);
/// assert_eq!(decode_state(encode_state(&[Low, High, Medium, Low]), 4), [Low, High, Medium, Low]);
/// assert_eq!(decode_state(5, 2), [Medium, High]);
/// ```
#[must_use]
pub fn encode_state(labels: &[Label]) -> usize {
    labels
        .iter()
        .fold(0, |state, label| state * 3 + *label as usize)
}

/// Inverse of [`encode_state`] for a snake of `modules` modules.
///
/// # Panics
/// If `state` is not below [`n_states`]`(modules)`.
#[must_use]
pub fn decode_state(state: usize, modules: usize) -> Vec<Label> {
    let states = n_states(modules);
    assert!(state < states, "state {state} out of 0..{states}");
    let mut labels = vec![Label::Low; modules];
    let mut rest = state;
    for label in labels.iter_mut().rev() {
        *label = Label::from_index(rest % 3);
        rest /= 3;
    }
    labels
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fis() -> ModuleFis {
        ModuleFis::table3(FuzzyConfig::default().variable(1.0))
    }

    /// A power whose only label with full membership is `label`.
    fn typical(label: Label) -> f64 {
        match label {
            Label::Low => 0.05,
            Label::Medium => 0.45,
            Label::High => 0.95,
        }
    }

    #[test]
    fn each_table3_rule_wins_on_an_input_built_to_fire_it() {
        let fis = fis();
        for (index, rule) in TABLE3_RULES.iter().enumerate() {
            let (male, female) = (typical(rule.male), typical(rule.female));
            assert_eq!(fis.winning_rule(male, female), index, "rule {}", index + 1);
            assert_eq!(fis.infer(male, female), rule.output, "rule {}", index + 1);
            assert_eq!(fis.firing_strengths(male, female)[index], 1.0);
        }
    }

    #[test]
    fn memberships_stay_in_unit_interval_and_cover_the_input_range() {
        let variable = FuzzyConfig::default().variable(2.0);
        for step in 0..=4000 {
            let x = step as f64 * 0.001;
            let degrees = variable.fuzzify(x);
            assert!(
                degrees.iter().all(|d| (0.0..=1.0).contains(d)),
                "x = {x}: {degrees:?}"
            );
            assert!(degrees.iter().any(|d| *d > 0.0), "x = {x}: no label");
        }
        assert_eq!(variable.fuzzify(1e6), [0.0, 0.0, 1.0]);
    }

    #[test]
    fn ties_go_to_the_earlier_rule() {
        let fis = fis();
        // 0.325 is half Low and half Medium for both inputs: rules 1, 2, 4, 5 all fire at 0.5
        let x = 0.325;
        let strengths = fis.firing_strengths(x, x);
        assert!((strengths[0] - 0.5).abs() < 1e-12 && (strengths[4] - 0.5).abs() < 1e-12);
        assert_eq!(fis.winning_rule(x, x), 0);
        assert_eq!(fis.infer(x, x), Label::Low);
    }

    #[test]
    fn state_index_round_trips_over_all_3_to_the_n_states() {
        for modules in [1, 2, 4, 6] {
            for state in 0..n_states(modules) {
                assert_eq!(encode_state(&decode_state(state, modules)), state);
            }
        }
        let encoder = StateEncoder::new(fis());
        assert_eq!(encoder.state(&[0.0; 8]), 0);
        let powers = [0.05, 0.05, 0.95, 0.95, 0.45, 0.05, 0.95, 0.45];
        assert_eq!(
            encoder.labels(&powers),
            [Label::Low, Label::High, Label::Medium, Label::High]
        );
        assert_eq!(
            encoder.state(&powers),
            encode_state(&encoder.labels(&powers))
        );
        // two modules: 9 states, the same labels per module (Low, High: 0 x 3 + 2)
        assert_eq!(encoder.state(&powers[..4]), 2);
        assert_eq!(encoder.state(&[0.95; 4]), n_states(2) - 1);
    }

    #[test]
    fn invalid_breakpoints_are_rejected() {
        let config = FuzzyConfig {
            medium: [0.5, 0.4, 0.7],
            ..FuzzyConfig::default()
        };
        assert!(config
            .validate()
            .unwrap_err()
            .to_string()
            .contains("fuzzy.medium"));
        let gap = FuzzyConfig {
            low: [0.1, 0.2],
            medium: [0.3, 0.45, 0.7],
            high: [0.45, 0.7],
        };
        assert!(gap.validate().is_err());
    }
}
