//! Serpenoid gait generator, paper eq. (5), with the gaits of Table 2 as named presets.

use super::compound::CompoundSerpenoid;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Shape parameters of eq. (5); the frequency `F` is the learner's action and is passed per call.
///
/// Conventions (docs/DESIGN.md, "Gait and time"): `t` is the control-step index since the episode
/// start, `F` is in degrees per control step, amplitudes and phases are in degrees, joints are
/// numbered `i = 1..8` in model order from the head; odd joints (male) follow the sine, even joints
/// (female) the cosine.
///
/// ```
/// use snakegait::robot::Serpenoid;
/// let gait = Serpenoid::new(30.0, 30.0, 180.0, 180.0);
/// // joint 2 (female, cosine) at t = 0: 30 cos(0 + 360 deg) = 30 deg
/// assert!((gait.joint_angle_deg(2, 0, 10.0) - 30.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Serpenoid {
    /// Amplitude of the male (odd) joints, `A_m`, degrees.
    pub amp_male_deg: f64,
    /// Amplitude of the female (even) joints, `A_f`, degrees.
    pub amp_female_deg: f64,
    /// Phase step of the male joints, `delta_m`, degrees.
    pub phase_male_deg: f64,
    /// Phase step of the female joints, `delta_f`, degrees.
    pub phase_female_deg: f64,
}

impl Serpenoid {
    /// A gait from its four shape parameters (degrees).
    #[must_use]
    pub fn new(
        amp_male_deg: f64,
        amp_female_deg: f64,
        phase_male_deg: f64,
        phase_female_deg: f64,
    ) -> Self {
        Serpenoid {
            amp_male_deg,
            amp_female_deg,
            phase_male_deg,
            phase_female_deg,
        }
    }

    /// Eq. (5): target angle of joint `i` (1-based) at control step `t` for frequency `F`, degrees.
    #[must_use]
    pub fn joint_angle_deg(&self, joint: usize, t: u64, freq_deg: f64) -> f64 {
        self.joint_angle_at_wave_deg(joint, freq_deg * t as f64)
    }

    /// Eq. (5) with the travelling phase `F t` given directly (see [`GaitClock`]), degrees.
    #[must_use]
    pub fn joint_angle_at_wave_deg(&self, joint: usize, wave: f64) -> f64 {
        let i = joint as f64;
        if joint % 2 == 1 {
            self.amp_male_deg * (wave + self.phase_male_deg * i).to_radians().sin()
        } else {
            self.amp_female_deg * (wave + self.phase_female_deg * i).to_radians().cos()
        }
    }

    /// Rejects amplitudes outside the joints' +-90 deg range and non-finite values.
    pub fn validate(&self) -> Result<()> {
        for (key, value) in [
            ("gait.amp_male_deg", self.amp_male_deg),
            ("gait.amp_female_deg", self.amp_female_deg),
        ] {
            if !(0.0..=90.0).contains(&value) {
                return Err(crate::invalid!(
                    key,
                    value,
                    "amplitude must be within 0..=90 deg, the joint range"
                ));
            }
        }
        for (key, value) in [
            ("gait.phase_male_deg", self.phase_male_deg),
            ("gait.phase_female_deg", self.phase_female_deg),
        ] {
            if !value.is_finite() {
                return Err(crate::invalid!(
                    key,
                    value,
                    "phase must be a finite number of degrees"
                ));
            }
        }
        Ok(())
    }
}

/// The shape a gait gives the joints: eq. (5) as the paper writes it, or the compound serpenoid of
/// the gait families (its generalisation, [`CompoundSerpenoid::from_eq5`]). The action `F` drives
/// either through the phase `F t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gait {
    /// Eq. (5).
    Eq5(Serpenoid),
    /// Separate dorsal and lateral waves (Tesch et al. 2009).
    Compound(CompoundSerpenoid),
}

impl From<Serpenoid> for Gait {
    fn from(gait: Serpenoid) -> Gait {
        Gait::Eq5(gait)
    }
}

impl From<CompoundSerpenoid> for Gait {
    fn from(gait: CompoundSerpenoid) -> Gait {
        Gait::Compound(gait)
    }
}

impl Gait {
    /// The target of joint `joint` (1-based) at the phase `wave_deg = F t`, degrees.
    #[must_use]
    pub fn joint_angle_at_wave_deg(&self, joint: usize, wave_deg: f64) -> f64 {
        match self {
            Gait::Eq5(gait) => gait.joint_angle_at_wave_deg(joint, wave_deg),
            Gait::Compound(gait) => gait.joint_angle_at_wave_deg(joint, wave_deg),
        }
    }

    /// Every joint's target at phase `wave_deg = F t` (degrees), in radians (MuJoCo's unit),
    /// joint 1 first.
    pub fn targets_rad(&self, wave_deg: f64, targets: &mut [f64]) {
        for (index, target) in targets.iter_mut().enumerate() {
            *target = self
                .joint_angle_at_wave_deg(index + 1, wave_deg)
                .to_radians();
        }
    }

    /// The shape's own rules ([`Serpenoid::validate`], [`CompoundSerpenoid::validate`]).
    pub fn validate(&self) -> Result<()> {
        match self {
            Gait::Eq5(gait) => gait.validate(),
            Gait::Compound(gait) => gait.validate(),
        }
    }
}

/// How the phase `F t` of eq. (5) evolves when the action `F` changes during an episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhaseMode {
    /// The phase advances by the current `F` each control step, so a change of action changes the
    /// wave's speed but not its position (the default; see docs/DESIGN.md for the measurements).
    #[default]
    Continuous,
    /// `F t` with `t` the control step since the episode start, literally: a change of `F` jumps the
    /// phase by `(F_new - F_old) t`.
    Literal,
}

/// The clock of eq. (5): the control step `t` and the phase `F t` under a [`PhaseMode`].
///
/// For a constant action both modes give exactly `F * t`; in continuous mode the phase after a
/// switch at step `t0` is `phase(t0) + F (t - t0)`.
///
/// ```
/// use snakegait::robot::gait::{GaitClock, PhaseMode};
/// let mut clock = GaitClock::new(PhaseMode::Continuous);
/// for _ in 0..3 { clock.tick(10.0); }          // t = 0, 1, 2 at F = 10
/// assert_eq!(clock.tick(31.0), 30.0);          // t = 3: 30 deg, no jump
/// assert_eq!(clock.tick(31.0), 61.0);
/// let mut literal = GaitClock::new(PhaseMode::Literal);
/// for _ in 0..3 { literal.tick(10.0); }
/// assert_eq!(literal.tick(31.0), 93.0);        // 31 x 3
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaitClock {
    mode: PhaseMode,
    t: u64,
    segment_start: u64,
    segment_phase: f64,
    segment_freq: Option<f64>,
}

impl GaitClock {
    /// A clock at `t = 0`, phase 0.
    #[must_use]
    pub fn new(mode: PhaseMode) -> GaitClock {
        GaitClock {
            mode,
            t: 0,
            segment_start: 0,
            segment_phase: 0.0,
            segment_freq: None,
        }
    }

    /// The phase `F t` (degrees) of the current control step at frequency `freq_deg`; advances `t`.
    pub fn tick(&mut self, freq_deg: f64) -> f64 {
        let phase = match self.mode {
            PhaseMode::Literal => freq_deg * self.t as f64,
            PhaseMode::Continuous => {
                if self.segment_freq != Some(freq_deg) {
                    if let Some(old) = self.segment_freq {
                        self.segment_phase += old * (self.t - self.segment_start) as f64;
                    }
                    self.segment_start = self.t;
                    self.segment_freq = Some(freq_deg);
                }
                self.segment_phase + freq_deg * (self.t - self.segment_start) as f64
            }
        };
        self.t += 1;
        phase
    }

    /// Control steps ticked since the start.
    #[must_use]
    pub fn t(&self) -> u64 {
        self.t
    }
}

/// The gaits of the paper: Table 2's twelve columns (all with `delta = 180 deg`), Fig. 2's example and
/// the experiment's gait of Section V.
///
/// Table 2 names side-winding and rolling gaits for a robot whose module joints are perpendicular;
/// on this model all joints pitch (models/README.md), so those presets produce planar motions only.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GaitPreset {
    /// Section V: `A_m = A_f = 30`, `delta = 180` (the learning experiments' gait).
    Paper,
    /// Fig. 2: `A_m = A_f = 30`, `delta = 45`.
    Fig2,
    /// Table 2, linear progression `(A_m, A_f) = (30, 0)`.
    LinearProgression1,
    /// Table 2, linear progression `(30, 10)`.
    LinearProgression2,
    /// Table 2, linear progression `(45, 0)`.
    LinearProgression3,
    /// Table 2, side-winding `(40, 0)`.
    SideWinding1,
    /// Table 2, side-winding `(20, 0)`.
    SideWinding2,
    /// Table 2, side-winding `(30, 0)`.
    SideWinding3,
    /// Table 2, lateral rolling `(10, 10)`.
    LateralRolling1,
    /// Table 2, lateral rolling `(20, 20)`.
    LateralRolling2,
    /// Table 2, lateral rolling `(5, 5)`.
    LateralRolling3,
    /// Table 2, helix rolling `(60, 60)`.
    HelixRolling1,
    /// Table 2, helix rolling `(80, 80)`.
    HelixRolling2,
    /// Table 2, helix rolling `(40, 40)`.
    HelixRolling3,
}

impl GaitPreset {
    /// Every preset, in Table 2 order after the two figures' gaits.
    pub const ALL: [GaitPreset; 14] = [
        GaitPreset::Paper,
        GaitPreset::Fig2,
        GaitPreset::LinearProgression1,
        GaitPreset::LinearProgression2,
        GaitPreset::LinearProgression3,
        GaitPreset::SideWinding1,
        GaitPreset::SideWinding2,
        GaitPreset::SideWinding3,
        GaitPreset::LateralRolling1,
        GaitPreset::LateralRolling2,
        GaitPreset::LateralRolling3,
        GaitPreset::HelixRolling1,
        GaitPreset::HelixRolling2,
        GaitPreset::HelixRolling3,
    ];

    /// The preset's name in configs and on the command line.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            GaitPreset::Paper => "paper",
            GaitPreset::Fig2 => "fig2",
            GaitPreset::LinearProgression1 => "linear_progression_1",
            GaitPreset::LinearProgression2 => "linear_progression_2",
            GaitPreset::LinearProgression3 => "linear_progression_3",
            GaitPreset::SideWinding1 => "side_winding_1",
            GaitPreset::SideWinding2 => "side_winding_2",
            GaitPreset::SideWinding3 => "side_winding_3",
            GaitPreset::LateralRolling1 => "lateral_rolling_1",
            GaitPreset::LateralRolling2 => "lateral_rolling_2",
            GaitPreset::LateralRolling3 => "lateral_rolling_3",
            GaitPreset::HelixRolling1 => "helix_rolling_1",
            GaitPreset::HelixRolling2 => "helix_rolling_2",
            GaitPreset::HelixRolling3 => "helix_rolling_3",
        }
    }

    /// Looks a preset up by name.
    ///
    /// ```
    /// use snakegait::robot::GaitPreset;
    /// assert_eq!(GaitPreset::from_name("paper").unwrap().gait().amp_female_deg, 30.0);
    /// assert!(GaitPreset::from_name("moonwalk").is_err());
    /// ```
    pub fn from_name(name: &str) -> Result<GaitPreset> {
        GaitPreset::ALL
            .into_iter()
            .find(|preset| preset.name() == name)
            .ok_or_else(|| Error::InvalidValue {
                key: "gait.preset".into(),
                value: format!("\"{name}\""),
                reason: format!(
                    "known presets: {}",
                    GaitPreset::ALL.map(GaitPreset::name).join(", ")
                ),
            })
    }

    /// The preset's eq. (5) parameters.
    #[must_use]
    pub fn gait(self) -> Serpenoid {
        let (amp_male, amp_female, phase) = match self {
            GaitPreset::Paper => (30.0, 30.0, 180.0),
            GaitPreset::Fig2 => (30.0, 30.0, 45.0),
            GaitPreset::LinearProgression1 => (30.0, 0.0, 180.0),
            GaitPreset::LinearProgression2 => (30.0, 10.0, 180.0),
            GaitPreset::LinearProgression3 => (45.0, 0.0, 180.0),
            GaitPreset::SideWinding1 => (40.0, 0.0, 180.0),
            GaitPreset::SideWinding2 => (20.0, 0.0, 180.0),
            GaitPreset::SideWinding3 => (30.0, 0.0, 180.0),
            GaitPreset::LateralRolling1 => (10.0, 10.0, 180.0),
            GaitPreset::LateralRolling2 => (20.0, 20.0, 180.0),
            GaitPreset::LateralRolling3 => (5.0, 5.0, 180.0),
            GaitPreset::HelixRolling1 => (60.0, 60.0, 180.0),
            GaitPreset::HelixRolling2 => (80.0, 80.0, 180.0),
            GaitPreset::HelixRolling3 => (40.0, 40.0, 180.0),
        };
        Serpenoid::new(amp_male, amp_female, phase, phase)
    }
}

// By name, as in configs (`"paper"`, `"side_winding_1"`, ...); an unknown name lists the known.
serde_by_name!(GaitPreset, GaitPreset::name, |name: &str| {
    GaitPreset::from_name(name).map_err(|_| {
        format!(
            "unknown preset {name:?}; known presets: {}",
            GaitPreset::ALL.map(GaitPreset::name).join(", ")
        )
    })
});

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq5_odd_joints_sine_even_joints_cosine() {
        let gait = Serpenoid::new(30.0, 20.0, 45.0, 60.0);
        for t in [0u64, 1, 7, 123] {
            for freq in [10.0, 31.0] {
                let male = 30.0 * (freq * t as f64 + 45.0 * 3.0).to_radians().sin();
                let female = 20.0 * (freq * t as f64 + 60.0 * 4.0).to_radians().cos();
                assert_eq!(gait.joint_angle_deg(3, t, freq), male);
                assert_eq!(gait.joint_angle_deg(4, t, freq), female);
            }
        }
    }

    #[test]
    fn targets_are_eq5_in_radians() {
        let gait = GaitPreset::Paper.gait();
        let mut targets = [0.0; 2 * crate::robot::PAPER_MODULES];
        Gait::from(gait).targets_rad(5.0 * 18.0, &mut targets);
        for (index, target) in targets.iter().enumerate() {
            assert_eq!(
                *target,
                gait.joint_angle_deg(index + 1, 5, 18.0).to_radians()
            );
            assert!(target.abs() <= 30f64.to_radians() + 1e-12);
        }
    }

    #[test]
    fn every_preset_round_trips_by_name_and_is_valid() {
        for preset in GaitPreset::ALL {
            assert_eq!(GaitPreset::from_name(preset.name()).unwrap(), preset);
            preset.gait().validate().unwrap();
        }
    }

    #[test]
    fn amplitude_beyond_joint_range_is_rejected() {
        let err = Serpenoid::new(95.0, 30.0, 180.0, 180.0)
            .validate()
            .unwrap_err();
        assert!(err.to_string().contains("gait.amp_male_deg"));
    }
}
