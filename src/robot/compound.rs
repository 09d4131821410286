//! The compound serpenoid of the snake-robot literature (Tesch et al. 2009, "Parameterized and
//! scripted gaits for modular snake robots"): a dorsal wave on the pitch (odd) joints and a
//! lateral wave on the yaw (even) joints of a pitch-yaw snake, each with its own amplitude,
//! spatial frequency and temporal frequency, and a phase offset between them. Eq. (5) is the
//! special case of equal temporal frequencies and a 90 deg offset ([`CompoundSerpenoid::from_eq5`]),
//! and the four gait families of Table 2 are points of it ([`GaitFamily`]); models/README.md,
//! "Gait families", says why each family's shape is the one below and what each does on the
//! 3-D model.

use crate::error::Result;
use serde::{Deserialize, Serialize};

/// One travelling wave: joint `i` (1-based, in model order) of the wave's kind follows
/// `offset + amp sin(spatial i + time_ratio (F t) + phase)`, degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Wave {
    /// Amplitude `A`, degrees.
    pub amp_deg: f64,
    /// Spatial frequency `Omega`: the phase step from one joint to the next (of any kind; a wave's
    /// own joints are two apart), degrees per joint.
    pub spatial_deg: f64,
    /// Temporal frequency as a multiple of the action's `F` (1 for both waves of every family).
    pub time_ratio: f64,
    /// Constant phase, degrees: the offset `delta` between the two waves sits here.
    pub phase_deg: f64,
    /// Constant bend `beta` added to every joint of the wave, degrees (turning gaits).
    pub offset_deg: f64,
}

impl Wave {
    /// A wave with no constant bend and the action's own temporal frequency.
    #[must_use]
    pub fn new(amp_deg: f64, spatial_deg: f64, phase_deg: f64) -> Wave {
        Wave {
            amp_deg,
            spatial_deg,
            time_ratio: 1.0,
            phase_deg,
            offset_deg: 0.0,
        }
    }

    /// The wave's angle at joint `joint` when the action's phase is `wave_deg` (`F t`), degrees.
    #[must_use]
    pub fn angle_deg(&self, joint: usize, wave_deg: f64) -> f64 {
        let phase = self.spatial_deg * joint as f64 + self.time_ratio * wave_deg + self.phase_deg;
        self.offset_deg + self.amp_deg * phase.to_radians().sin()
    }
}

/// The two waves of a compound serpenoid: `dorsal` drives the odd (male, pitch) joints and
/// `lateral` the even (female, yaw on `pitch-yaw` models) joints.
///
/// ```
/// use snakegait::robot::compound::{CompoundSerpenoid, Wave};
/// // side-winding: equal waves a quarter period apart
/// let gait = CompoundSerpenoid { dorsal: Wave::new(30.0, 45.0, 0.0), lateral: Wave::new(30.0, 45.0, 90.0) };
/// // joint 2 (lateral) at F t = 0: 30 sin(2 x 45 + 90) = 0
/// assert!(gait.joint_angle_at_wave_deg(2, 0.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CompoundSerpenoid {
    /// The wave of the odd joints.
    pub dorsal: Wave,
    /// The wave of the even joints.
    pub lateral: Wave,
}

impl CompoundSerpenoid {
    /// Eq. (5) as a compound serpenoid: `A_m sin(F t + delta_m i)` on the odd joints and
    /// `A_f cos(F t + delta_f i) = A_f sin(F t + delta_f i + 90 deg)` on the even ones.
    ///
    /// ```
    /// use snakegait::robot::compound::CompoundSerpenoid;
    /// use snakegait::robot::GaitPreset;
    /// let eq5 = GaitPreset::Fig2.gait();
    /// let compound = CompoundSerpenoid::from_eq5(&eq5);
    /// for joint in 1..=8 {
    ///     let (a, b) = (eq5.joint_angle_at_wave_deg(joint, 37.0), compound.joint_angle_at_wave_deg(joint, 37.0));
    ///     assert!((a - b).abs() < 1e-12);
    /// }
    /// ```
    #[must_use]
    pub fn from_eq5(gait: &super::Serpenoid) -> CompoundSerpenoid {
        CompoundSerpenoid {
            dorsal: Wave::new(gait.amp_male_deg, gait.phase_male_deg, 0.0),
            lateral: Wave::new(gait.amp_female_deg, gait.phase_female_deg, 90.0),
        }
    }

    /// The target of joint `joint` (1-based) at the action's phase `wave_deg`, degrees.
    #[must_use]
    pub fn joint_angle_at_wave_deg(&self, joint: usize, wave_deg: f64) -> f64 {
        if joint % 2 == 1 {
            self.dorsal.angle_deg(joint, wave_deg)
        } else {
            self.lateral.angle_deg(joint, wave_deg)
        }
    }

    /// Rejects waves that leave the joints' +-90 deg range and non-finite values.
    pub fn validate(&self) -> Result<()> {
        for (name, wave) in [("dorsal", self.dorsal), ("lateral", self.lateral)] {
            let reach = wave.offset_deg.abs() + wave.amp_deg;
            crate::ensure!(
                wave.amp_deg >= 0.0 && reach <= 90.0,
                format!("gait.{name}.amp_deg"),
                wave.amp_deg,
                "amplitude plus constant bend must stay within 0..=90 deg, the joint range"
            );
            for (key, value) in [
                ("spatial_deg", wave.spatial_deg),
                ("time_ratio", wave.time_ratio),
                ("phase_deg", wave.phase_deg),
            ] {
                crate::ensure!(
                    value.is_finite(),
                    format!("gait.{name}.{key}"),
                    value,
                    "must be a finite number"
                );
            }
        }
        Ok(())
    }
}

/// The gait families of Table 2 as the compound serpenoid writes them (Tesch et al. 2009), each
/// with the parameters a sweep varies: an amplitude `A` and a spatial frequency `Omega` (the
/// temporal frequency is the action `F`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum GaitFamily {
    /// A dorsal wave only: the body arches in the vertical plane and inches forward.
    LinearProgression,
    /// Equal dorsal and lateral waves an eighth of a period apart (`delta = 45 deg`, Tesch et
    /// al.'s side-winding): the body touches the floor in a few places and moves across its own
    /// axis.
    SideWinding,
    /// Every joint of a kind in phase (`Omega = 0`), the lateral wave a quarter period behind the
    /// dorsal one: a C-shaped arc that turns about the long axis, rolling sideways.
    LateralRolling,
    /// Equal waves a quarter period apart (`delta = 90 deg`) with a spatial wave (`Omega` > 0):
    /// the body coils into a helix turning about its axis.
    HelixRolling,
}

impl GaitFamily {
    /// Every family, linear progression (the paper's choice) first.
    pub const ALL: [GaitFamily; 4] = [
        GaitFamily::LinearProgression,
        GaitFamily::SideWinding,
        GaitFamily::LateralRolling,
        GaitFamily::HelixRolling,
    ];

    /// Its name in configs, tables and on the command line.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            GaitFamily::LinearProgression => "linear_progression",
            GaitFamily::SideWinding => "side_winding",
            GaitFamily::LateralRolling => "lateral_rolling",
            GaitFamily::HelixRolling => "helix_rolling",
        }
    }

    /// The family of a name, or a one-line error listing the known ones.
    ///
    /// ```
    /// use snakegait::robot::compound::GaitFamily;
    /// assert_eq!(GaitFamily::from_name("side_winding").unwrap(), GaitFamily::SideWinding);
    /// assert!(GaitFamily::from_name("moonwalk").unwrap_err().to_string().contains("helix_rolling"));
    /// ```
    pub fn from_name(name: &str) -> Result<GaitFamily> {
        GaitFamily::ALL
            .into_iter()
            .find(|family| family.name() == name)
            .ok_or_else(|| {
                crate::invalid!(
                    "family",
                    format!("\"{name}\""),
                    "known families: {}",
                    GaitFamily::ALL.map(GaitFamily::name).join(", ")
                )
            })
    }

    /// The family's gait at amplitude `amp_deg` and spatial frequency `spatial_deg` (lateral
    /// rolling has none: its `Omega` is 0 whatever is passed).
    ///
    /// ```
    /// use snakegait::robot::compound::GaitFamily;
    /// let rolling = GaitFamily::LateralRolling.gait(20.0, 45.0);
    /// // every lateral joint has the same angle: the arc turns without a travelling wave
    /// assert_eq!(rolling.joint_angle_at_wave_deg(2, 33.0), rolling.joint_angle_at_wave_deg(8, 33.0));
    /// ```
    #[must_use]
    pub fn gait(self, amp_deg: f64, spatial_deg: f64) -> CompoundSerpenoid {
        match self {
            GaitFamily::LinearProgression => CompoundSerpenoid {
                dorsal: Wave::new(amp_deg, spatial_deg, 0.0),
                lateral: Wave::new(0.0, spatial_deg, 0.0),
            },
            GaitFamily::SideWinding => CompoundSerpenoid {
                dorsal: Wave::new(amp_deg, spatial_deg, 0.0),
                lateral: Wave::new(amp_deg, spatial_deg, 45.0),
            },
            GaitFamily::HelixRolling => CompoundSerpenoid {
                dorsal: Wave::new(amp_deg, spatial_deg, 0.0),
                lateral: Wave::new(amp_deg, spatial_deg, 90.0),
            },
            GaitFamily::LateralRolling => CompoundSerpenoid {
                dorsal: Wave::new(amp_deg, 0.0, 0.0),
                lateral: Wave::new(amp_deg, 0.0, 90.0),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_of_eq5_is_its_compound_serpenoid() {
        for preset in crate::robot::GaitPreset::ALL {
            let eq5 = preset.gait();
            let compound = CompoundSerpenoid::from_eq5(&eq5);
            for joint in 1..=16 {
                for wave in [0.0, 13.0, 180.0, 1234.5] {
                    let (a, b) = (
                        eq5.joint_angle_at_wave_deg(joint, wave),
                        compound.joint_angle_at_wave_deg(joint, wave),
                    );
                    assert!((a - b).abs() < 1e-9, "{preset:?} joint {joint}: {a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn families_round_trip_by_name_and_stay_in_the_joint_range() {
        for family in GaitFamily::ALL {
            assert_eq!(GaitFamily::from_name(family.name()).unwrap(), family);
            family.gait(90.0, 45.0).validate().unwrap();
            assert!(family.gait(91.0, 45.0).validate().is_err());
        }
    }

    #[test]
    fn linear_progression_leaves_the_lateral_joints_still() {
        let gait = GaitFamily::LinearProgression.gait(30.0, 45.0);
        for wave in [0.0, 90.0, 200.0] {
            assert_eq!(gait.joint_angle_at_wave_deg(4, wave), 0.0);
            assert_ne!(gait.joint_angle_at_wave_deg(3, wave), 0.0);
        }
    }
}
