//! The robot side of the system: the serpenoid gait generator (eq. 5) and the planar kinematics of
//! Section II (eqs. 1-4).

pub mod compound;
pub mod gait;
pub mod kinematics;
pub mod model;

/// Modules of the paper's snake (`models/snake8.xml`): 8 joints, 9 links, 81 fuzzy states. Any
/// other size is a generated model (`snakegait model --modules`); the environment reads the size
/// from the model it is given.
pub const PAPER_MODULES: usize = 4;

pub use compound::{CompoundSerpenoid, GaitFamily, Wave};
pub use gait::{Gait, GaitPreset, Serpenoid};

/// The five actions of Section V: gait frequencies `F_m = F_f` in degrees per control step.
pub const PAPER_ACTIONS_DEG: [f64; 5] = [10.0, 12.0, 18.0, 22.0, 31.0];

/// Largest action: a frequency above one full wave per control step only aliases a slower one.
pub const MAX_ACTION_DEG: f64 = 360.0;

/// Longest control step, seconds (a time structure, not a typo, stays below it).
pub const MAX_CONTROL_DT_S: f64 = 1.0;
