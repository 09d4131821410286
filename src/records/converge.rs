//! What `snakegait converge` measures (docs/DESIGN.md, "Converged physics"): every constant
//! action under every integration setting of a ladder, each as an ensemble of slightly lifted
//! starts, with the cost of each setting. The report judges them against the finest setting.

use crate::math::Ensemble;

/// One integration setting of the ladder.
#[derive(Debug, Clone, PartialEq)]
pub struct SettingRecord {
    /// MuJoCo's integrator name (`Euler`, `RK4`, `implicit`).
    pub integrator: String,
    /// Physics timestep, seconds.
    pub timestep_s: f64,
    /// The model's own setting (the one `converge` judges).
    pub model_own: bool,
    /// Physics steps simulated for this setting (all actions and starts).
    pub physics_steps: u64,
    /// Wall time of those steps, summed over the threads that ran them, seconds.
    pub wall_s: f64,
    /// Simulated time of those steps, seconds.
    pub sim_s: f64,
}

impl SettingRecord {
    /// Physics steps per wall second on one core (environment stage included).
    #[must_use]
    pub fn steps_per_s(&self) -> f64 {
        self.physics_steps as f64 / self.wall_s
    }

    /// Simulated seconds per wall second on one core.
    #[must_use]
    pub fn sim_s_per_wall_s(&self) -> f64 {
        self.sim_s / self.wall_s
    }

    /// `Euler 1 ms`, for tables and messages.
    #[must_use]
    pub fn label(&self) -> String {
        format!("{} {} ms", self.integrator, self.timestep_s * 1e3)
    }
}

/// One constant action under one setting, over the start ensemble.
#[derive(Debug, Clone, PartialEq)]
pub struct ActionRecord {
    /// Index into the ladder's settings.
    pub setting: usize,
    /// Gait frequency, degrees per control step.
    pub freq_deg: f64,
    /// Mean robot power over the rollout's slots after the start-up, watts.
    pub power_w: Ensemble,
    /// Mean objective velocity over the same slots, m/s.
    pub velocity_mps: Ensemble,
    /// The oracle episode's (from rest to the goal) mean U at each of the ladder's weights.
    pub return_u: Vec<Ensemble>,
}

/// One action sequence that switches (docs/DESIGN.md, "Converged physics": switching checks)
/// under one setting: each start's episode from rest (the sequence played open loop, its last
/// action held to the goal).
#[derive(Debug, Clone, PartialEq)]
pub struct SwitchingRecord {
    /// Index into the ladder's settings.
    pub setting: usize,
    /// Index into [`Ladder::sequences`].
    pub sequence: usize,
    /// Each start's mean U from rest to the goal, per weight of the ladder: `[weight][start]`.
    pub returns_u: Vec<Vec<f64>>,
}

/// The whole ladder.
#[derive(Debug, Clone, PartialEq)]
pub struct Ladder {
    /// The model file.
    pub model: String,
    /// The settings, finest first.
    pub settings: Vec<SettingRecord>,
    /// Every (setting, action), settings in order.
    pub actions: Vec<ActionRecord>,
    /// The weights of the config's schedules, ascending.
    pub weights: Vec<f64>,
    /// Starts per ensemble.
    pub starts: usize,
    /// Rollout slots (the first `skip_slots` are not averaged).
    pub rollout_slots: usize,
    /// Start-up slots left out of the rollout means.
    pub skip_slots: usize,
    /// The switching sequences, frequencies per slot, and where each came from (`random`, a
    /// file, a results folder).
    pub sequences: Vec<(String, Vec<f64>)>,
    /// Every (setting, sequence), settings in order.
    pub switching: Vec<SwitchingRecord>,
}

impl Ladder {
    /// The switching records of setting `setting`, in sequence order.
    #[must_use]
    pub fn switching_of(&self, setting: usize) -> Vec<&SwitchingRecord> {
        self.switching
            .iter()
            .filter(|r| r.setting == setting)
            .collect()
    }

    /// The actions of setting `setting`, in action order.
    #[must_use]
    pub fn actions_of(&self, setting: usize) -> Vec<&ActionRecord> {
        self.actions
            .iter()
            .filter(|a| a.setting == setting)
            .collect()
    }
}
