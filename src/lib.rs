//! snakegait: energy-efficient gait learning for a snake-like modular robot simulated in MuJoCo 2.2,
//! reproducing "Energy-Efficient Gait Optimization of Snake-Like Modular Robots by Using
//! Multiobjective Reinforcement Learning and a Fuzzy Inference System" (FI-MORL).
//!
//! Data flows one way: config -> runner -> [`env`](mod@env) + agents -> [`records`] -> [`report`].
//! [`mujoco`] holds the FFI and the crate's only `unsafe` code; [`robot`] the gait (eq. 5) and
//! kinematics (eqs. 1-4); [`env`](mod@env) the time slots and objectives (eqs. 6-14); [`fuzzy`] the state
//! (eqs. 17-20); [`agents`] the learners (eqs. 16, 21, 22); [`experiment`] config, calibration and
//! the parallel runner; [`records`] what a run produces, self-describing; [`report`] everything
//! derived from the records, which it reads and nothing else. The design contracts (units, the
//! equation mapping, config keys, output schema) are in the README and `docs/DESIGN.md`.

#![deny(missing_docs)]
// A pure function's value must be used; a public function that asserts says when.
#![warn(clippy::must_use_candidate, clippy::missing_panics_doc)]

/// Serde by name for a closed set (an enum of names): written as `$name(value)`, read back
/// through `$parse(&str) -> Result<Self, String>`, whose message becomes the deserializer's (in a
/// config, one line naming the file, line and key).
macro_rules! serde_by_name {
    ($type:ty, $name:expr, $parse:expr) => {
        impl serde::Serialize for $type {
            fn serialize<S: serde::Serializer>(
                &self,
                serializer: S,
            ) -> std::result::Result<S::Ok, S::Error> {
                serializer.serialize_str($name(*self))
            }
        }

        impl<'de> serde::Deserialize<'de> for $type {
            fn deserialize<D: serde::Deserializer<'de>>(
                deserializer: D,
            ) -> std::result::Result<Self, D::Error> {
                let name = <String as serde::Deserialize>::deserialize(deserializer)?;
                $parse(&name).map_err(serde::de::Error::custom)
            }
        }
    };
}

pub mod agents;
pub mod bench;
pub mod env;
pub mod error;
pub mod experiment;
pub mod fuzzy;
pub mod math;
pub mod mujoco;
#[cfg(feature = "python")]
mod python;
pub mod records;
#[cfg(feature = "report")]
pub mod report;
pub mod robot;

pub use error::{Error, Result};
