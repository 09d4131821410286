//! Experiment configuration (README, "Experiment configs"): the schema, as serde types with their
//! defaults. [`validate`] holds every rule a value must meet and [`overrides`] the `--set`
//! machinery; every error names the file, the key (or the override) and the bad value.

mod environment;
pub mod overrides;
pub mod validate;

use crate::agents::deep::{DqnConfig, OnPolicyConfig};
use crate::agents::mo_dqn::MoDqnConfig;
use crate::agents::mo_ec::MoEcConfig;
use crate::agents::tabular::TabularConfig;
use crate::agents::Hyperparameters;
use crate::env::{EnvConfig, VelocityPoint};
use crate::error::{Error, Result};
use crate::fuzzy::FuzzyConfig;
use crate::records::weight_at;
use crate::records::Method;
pub use crate::records::WeightChange;
#[cfg(feature = "report")]
use crate::records::{RunDescription, Scenario, Setup};
use crate::robot::gait::PhaseMode;
use crate::robot::{GaitPreset, Serpenoid, PAPER_ACTIONS_DEG};
pub use environment::ENV_KEYS;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub use crate::env::VelocityMeasure;

/// A named weight schedule, optionally with its own tabular hyperparameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioConfig {
    /// Scenario name, used in outputs.
    pub name: String,
    /// Weight changes, starting at episode 0.
    pub schedule: Vec<WeightChange>,
    /// Tabular hyperparameters for this scenario; keys not given here come from the top-level
    /// `[tabular]` table (merged when the file is loaded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tabular: Option<TabularConfig>,
}

impl ScenarioConfig {
    /// The weight in force at `episode`.
    pub(crate) fn weight_at(&self, episode: u32) -> f64 {
        weight_at(&self.schedule, episode)
    }
}

/// `[gait]`: the eq. (5) shape and the action set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaitConfig {
    /// The preset whose eq. (5) parameters the overrides below start from (`paper`, `fig2`,
    /// Table 2 names).
    pub preset: GaitPreset,
    /// Overrides of the preset's parameters (degrees).
    pub amp_male_deg: Option<f64>,
    /// Female amplitude override.
    pub amp_female_deg: Option<f64>,
    /// Male phase override.
    pub phase_male_deg: Option<f64>,
    /// Female phase override.
    pub phase_female_deg: Option<f64>,
    /// Actions: gait frequencies `F`, degrees per control step (with `actions`: theirs).
    pub actions_deg: Vec<f64>,
    /// Actions that mix gait families: each a compound-serpenoid family with its amplitude and
    /// spatial frequency at a frequency of its own (README, "`[gait]` `actions`"); empty: every
    /// action of `actions_deg` plays the eq. (5) gait above.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub actions: Vec<GaitAction>,
    /// How eq. (5)'s phase follows a change of action: `continuous` (default) or `literal`.
    pub phase: PhaseMode,
}

impl Default for GaitConfig {
    fn default() -> Self {
        GaitConfig {
            preset: GaitPreset::Paper,
            amp_male_deg: None,
            amp_female_deg: None,
            phase_male_deg: None,
            phase_female_deg: None,
            actions_deg: PAPER_ACTIONS_DEG.to_vec(),
            actions: Vec::new(),
            phase: PhaseMode::default(),
        }
    }
}

/// One action of a mixed-family action set: a compound-serpenoid gait family (Tesch et al. 2009,
/// `snakegait gaits`) with its amplitude and spatial frequency, at gait frequency `freq_deg`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitAction {
    /// Gait frequency F, degrees per control step; distinct across the actions (records name an
    /// action by its frequency).
    pub freq_deg: f64,
    /// The family (`linear_progression`, `side_winding`, `lateral_rolling`, `helix_rolling`).
    pub family: crate::robot::GaitFamily,
    /// Amplitude A, degrees.
    pub amp_deg: f64,
    /// Spatial frequency Omega, degrees per joint pair.
    pub spatial_deg: f64,
}

impl GaitConfig {
    /// `actions_deg` from `actions` when those are given (the two may not disagree): every
    /// part of a run reads the action frequencies from `actions_deg`.
    pub(crate) fn resolve_actions(&mut self) -> Result<()> {
        if self.actions.is_empty() {
            return Ok(());
        }
        let freqs: Vec<f64> = self.actions.iter().map(|a| a.freq_deg).collect();
        if self.actions_deg != freqs && self.actions_deg != PAPER_ACTIONS_DEG {
            return Err(crate::invalid!(
                "gait.actions_deg",
                format!("{:?}", self.actions_deg),
                "give the action frequencies in gait.actions or in gait.actions_deg, not both"
            ));
        }
        self.actions_deg = freqs;
        Ok(())
    }

    /// The gait of each action of `actions`.
    fn action_gaits(&self) -> Vec<crate::env::ActionGait> {
        self.actions
            .iter()
            .map(|a| crate::env::ActionGait {
                freq_deg: a.freq_deg,
                gait: a.family.gait(a.amp_deg, a.spatial_deg).into(),
            })
            .collect()
    }

    /// The resolved eq. (5) parameters.
    pub(crate) fn serpenoid(&self) -> Serpenoid {
        let base = self.preset.gait();
        Serpenoid {
            amp_male_deg: self.amp_male_deg.unwrap_or(base.amp_male_deg),
            amp_female_deg: self.amp_female_deg.unwrap_or(base.amp_female_deg),
            phase_male_deg: self.phase_male_deg.unwrap_or(base.phase_male_deg),
            phase_female_deg: self.phase_female_deg.unwrap_or(base.phase_female_deg),
        }
    }
}

/// `[env]`: time structure and episode limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvSection {
    /// Control step, seconds.
    pub control_dt_s: f64,
    /// Control steps per time slot.
    pub control_steps_per_slot: usize,
    /// Head progress that ends an episode, metres.
    pub goal_distance_m: f64,
    /// Slot cap per episode.
    pub max_slots: usize,
    /// Which way progress, velocity and the goal are measured: `forward` (x, the default) or
    /// `travel` (along the measuring point's net displacement since the start).
    #[serde(skip_serializing_if = "is_default")]
    pub direction: crate::env::Direction,
}

/// `[physics]`: the model's integration, overridden without editing the MJCF (default: the
/// model file's own `<option timestep integrator>`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsSection {
    /// Physics timestep, seconds.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub timestep_s: Option<f64>,
    /// MuJoCo integrator: `Euler`, `RK4` or `implicit`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub integrator: Option<crate::mujoco::Integrator>,
}

impl Default for EnvSection {
    fn default() -> Self {
        let env = EnvConfig::default();
        EnvSection {
            control_dt_s: env.control_dt_s,
            control_steps_per_slot: env.control_steps_per_slot,
            goal_distance_m: env.goal_distance_m,
            direction: env.direction,
            max_slots: env.max_slots,
        }
    }
}

/// Which calibration statistics become the eq. (14) bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Bounds {
    /// Min and max over actions of each action's slot mean (default): the five actions span
    /// `[0, 1]` on both objectives; single slots outside are clipped.
    #[default]
    ActionMeans,
    /// Min and max over all calibration slots of all actions (eqs. 12-13 read per slot): little
    /// clipping, but the wide per-slot velocity swing compresses `f_v`.
    SlotExtremes,
}

/// `[calibration]`: how the eq. (14) bounds are found, or their fixed values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CalibrationConfig {
    /// Slots of each constant action from rest.
    pub slots: usize,
    /// Which statistics become the bounds.
    pub bounds: Bounds,
    /// Fixed `P_min` (W) instead of the calibrated one.
    pub p_min_w: Option<f64>,
    /// Fixed `P_max` (W).
    pub p_max_w: Option<f64>,
    /// Fixed `v_min` (m/s).
    pub v_min_mps: Option<f64>,
    /// Fixed `v_max` (m/s).
    pub v_max_mps: Option<f64>,
    /// Fixed power scale of the fuzzy memberships (W).
    pub joint_p_max_w: Option<f64>,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        CalibrationConfig {
            slots: 40,
            bounds: Bounds::default(),
            p_min_w: None,
            p_max_w: None,
            v_min_mps: None,
            v_max_mps: None,
            joint_p_max_w: None,
        }
    }
}

/// `[report]`: the report's settings, and the greedy evaluations the runner records for it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReportConfig {
    /// Episodes at the end of a phase averaged for Table 4, and the moving-average window of the
    /// steady-state detection.
    pub steady_window: u32,
    /// Relative tolerance of the steady-state detection.
    pub steady_tolerance: f64,
    /// Episodes per block of `curves.csv`.
    pub curve_block: u32,
    /// After every `greedy_every`-th training episode (and the last), each learner runs one
    /// greedy episode (no exploration, no learning) into `greedy.parquet`; 0 turns this off.
    pub greedy_every: u32,
    /// Re-convergence: greedy returns within this much of `oracle_u(w)` count as there.
    pub oracle_tolerance: f64,
    /// Re-convergence: greedy returns within this much of the optimum count as there.
    pub optimum_tolerance: f64,
    /// Re-convergence: consecutive greedy evaluations whose mean must be there.
    pub hold_evaluations: u32,
    /// Resamples of every bootstrap interval.
    pub bootstrap_resamples: u32,
    /// Weights at which each learner's greedy policy is evaluated at the end of every phase
    /// (`front.parquet`); empty turns the front off.
    pub front_weights: Vec<f64>,
    /// Starts of each constant action's oracle ensemble (start k lifted by k x 0.1 um);
    /// `oracle_u` is the ensemble mean (docs/DESIGN.md, "Steady and chaotic gaits").
    pub oracle_starts: u32,
}

impl Default for ReportConfig {
    fn default() -> Self {
        ReportConfig {
            steady_window: 100,
            steady_tolerance: 0.02,
            curve_block: 100,
            greedy_every: 50,
            oracle_tolerance: 0.02,
            optimum_tolerance: crate::records::default_optimum_tolerance(),
            hold_evaluations: 5,
            bootstrap_resamples: 10_000,
            front_weights: (0..=20).map(|k| f64::from(k) / 20.0).collect(),
            oracle_starts: 8,
        }
    }
}

impl ReportConfig {
    /// The settings the report aggregates with.
    pub(crate) fn settings(&self) -> crate::records::ReportSettings {
        crate::records::ReportSettings {
            steady_window: self.steady_window,
            steady_tolerance: self.steady_tolerance,
            curve_block: self.curve_block,
            oracle_tolerance: self.oracle_tolerance,
            optimum_tolerance: self.optimum_tolerance,
            hold_evaluations: self.hold_evaluations,
            bootstrap_resamples: self.bootstrap_resamples,
        }
    }
}

/// `[render]`: the clips of the learned greedy policies that a run renders into its folder's
/// `clips/` at the end (README, "Rendering"); the report page links them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderConfig {
    /// Render the clips (`--no-render` turns them off for one run).
    pub clips: bool,
    /// The seed whose policies are rendered.
    pub seed: u32,
    /// The camera: `side` (default: the planar snake's waves are vertical), `top` (for a snake
    /// that bends sideways) or `tracking`; the fixed ones keep a clip small.
    pub camera: crate::mujoco::render::Camera,
    /// Frame width, pixels.
    pub width: usize,
    /// Frame height, pixels.
    pub height: usize,
    /// Frames per second of simulated time; must divide the control rate.
    pub fps: f64,
}

impl Default for RenderConfig {
    /// Seed 0, side view, 320 x 240 at 10 frames per second: a full weight_change run's 32
    /// clips cost about 1 % of the run and a few megabytes (BENCHMARKS.md, "Rendering").
    fn default() -> Self {
        RenderConfig {
            clips: true,
            seed: 0,
            camera: crate::mujoco::render::Camera::Side,
            width: 320,
            height: 240,
            fps: 10.0,
        }
    }
}

/// Control steps of `control_dt_s` between frames at `fps` frames per second of simulated
/// time, when that is a whole number of at least one.
///
/// ```
/// use snakegait::experiment::config::control_steps_per_frame;
/// assert_eq!(control_steps_per_frame(10.0, 0.05), Some(2));
/// assert_eq!(control_steps_per_frame(20.0, 0.05), Some(1));
/// assert_eq!(control_steps_per_frame(30.0, 0.05), None);
/// assert_eq!(control_steps_per_frame(40.0, 0.05), None);
/// ```
#[must_use]
pub fn control_steps_per_frame(fps: f64, control_dt_s: f64) -> Option<usize> {
    let steps = 1.0 / (fps * control_dt_s);
    (fps.is_finite() && fps > 0.0 && steps >= 1.0 - 1e-9 && (steps - steps.round()).abs() <= 1e-6)
        .then(|| steps.round() as usize)
}

/// The largest config file read (a config is a few kilobytes; this refuses `/dev/zero` and
/// other files that are not configs before reading them).
pub(crate) const MAX_CONFIG_BYTES: u64 = 1 << 20;

fn read_config_text(path: &Path) -> Result<String> {
    let meta = std::fs::metadata(path).map_err(|err| Error::io(path, err))?;
    let refuse = |message: String| Error::Config {
        file: path.to_path_buf(),
        key: String::new(),
        message,
    };
    if !meta.is_file() {
        return Err(refuse("not a regular file".into()));
    }
    if meta.len() > MAX_CONFIG_BYTES {
        return Err(refuse(format!(
            "{} bytes; a config is at most {MAX_CONFIG_BYTES}",
            meta.len()
        )));
    }
    std::fs::read_to_string(path).map_err(|err| Error::io(path, err))
}

fn default_seeds() -> u32 {
    10
}

fn default_output_dir() -> PathBuf {
    PathBuf::from("results")
}

/// A whole experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentConfig {
    /// Experiment name; results go to `<output_dir>/<name>/`.
    pub name: String,
    /// MJCF model file (relative paths are relative to the working directory).
    pub model: PathBuf,
    /// Number of seeds: seeds `0..seeds`.
    #[serde(default = "default_seeds")]
    pub seeds: u32,
    /// Episodes per (method, scenario, seed).
    pub episodes: u32,
    /// Method names.
    pub methods: Vec<String>,
    /// Weight schedules.
    pub scenarios: Vec<ScenarioConfig>,
    /// Root of every task's random stream.
    #[serde(default)]
    pub experiment_seed: u64,
    /// Parent folder of the results folder.
    #[serde(default = "default_output_dir")]
    pub output_dir: PathBuf,
    /// The second objective's velocity.
    #[serde(default)]
    pub velocity: VelocityMeasure,
    /// Where velocity, goal distance and `distance_m` are measured: `com` (default) or `head`.
    #[serde(default)]
    pub velocity_point: VelocityPoint,
    /// Whether reaching the goal distance is a terminal state for the learners (no bootstrapping
    /// past it). Default `false`: the goal only ends the episode of a continuing locomotion task,
    /// like a time limit, so a fast gait is not penalised for collecting fewer slot rewards.
    #[serde(default)]
    pub terminal_at_goal: bool,
    /// Gait and actions.
    #[serde(default)]
    pub gait: GaitConfig,
    /// Time structure.
    #[serde(default)]
    pub env: EnvSection,
    /// Integration overrides of the model.
    #[serde(default, skip_serializing_if = "is_default")]
    pub physics: PhysicsSection,
    /// Normalisation bounds.
    #[serde(default)]
    pub calibration: CalibrationConfig,
    /// Fuzzy membership breakpoints.
    #[serde(default)]
    pub fuzzy: FuzzyConfig,
    /// Tabular learners' hyperparameters.
    #[serde(default)]
    pub tabular: TabularConfig,
    /// DQN's hyperparameters (MO-DQN's too).
    #[serde(default)]
    pub dqn: DqnConfig,
    /// What MO-DQN adds to `[dqn]`.
    #[serde(default)]
    pub mo_dqn: MoDqnConfig,
    /// PPO's hyperparameters.
    #[serde(default = "OnPolicyConfig::ppo")]
    pub ppo: OnPolicyConfig,
    /// AC's hyperparameters.
    #[serde(default = "OnPolicyConfig::ac")]
    pub ac: OnPolicyConfig,
    /// VPG's hyperparameters.
    #[serde(default = "OnPolicyConfig::vpg")]
    pub vpg: OnPolicyConfig,
    /// MO-EC's hyperparameters; not serialised while they are the defaults, so the manifests
    /// of runs made before MO-EC keep their bytes.
    #[serde(default, skip_serializing_if = "is_default")]
    pub mo_ec: MoEcConfig,
    /// Output settings.
    #[serde(default)]
    pub report: ReportConfig,
    /// The optimum's search (README, "`[optimum]`").
    #[serde(default)]
    pub optimum: super::optimum::OptimumConfig,
    /// The clips a run renders at its end (README, "Rendering"); not serialised while it is the
    /// default, so the manifests of earlier runs keep their bytes.
    #[serde(default, skip_serializing_if = "is_default")]
    pub render: RenderConfig,
}

fn is_default<T: Default + PartialEq>(value: &T) -> bool {
    *value == T::default()
}

impl ExperimentConfig {
    /// The hyperparameter sections a learner is built from, with `tabular` (the config's or a
    /// scenario's own).
    #[must_use]
    pub fn hyperparameters<'a>(&'a self, tabular: &'a TabularConfig) -> Hyperparameters<'a> {
        Hyperparameters {
            tabular,
            dqn: &self.dqn,
            mo_dqn: &self.mo_dqn,
            ppo: &self.ppo,
            ac: &self.ac,
            vpg: &self.vpg,
            mo_ec: &self.mo_ec,
        }
    }

    /// Loads the config's model with the `[physics]` overrides applied; a bad override is
    /// attributed to the config file `file`.
    pub(crate) fn load_model(&self, file: &Path) -> Result<std::sync::Arc<crate::mujoco::Model>> {
        let model = crate::mujoco::Model::from_xml(&self.model)?;
        let physics = &self.physics;
        if physics == &PhysicsSection::default() {
            return Ok(model);
        }
        let integrator = physics.integrator.unwrap_or(model.integrator());
        let timestep_s = physics.timestep_s.unwrap_or(model.timestep());
        model
            .with_integration(timestep_s, integrator)
            .map_err(|err| match err {
                Error::InvalidValue { value, reason, .. } => Error::InvalidValue {
                    key: "physics.timestep_s".into(),
                    value,
                    reason,
                }
                .in_config(file),
                other => other,
            })
    }

    /// Reads `path`, applies `--set KEY=VALUE` overrides, merges scenario tables and validates;
    /// an error names the file and the key, and the override when one set the bad value.
    pub fn load(path: &Path, overrides: &[String]) -> Result<ExperimentConfig> {
        let text = read_config_text(path)?;
        let mut config = overrides::resolve(path, &text, overrides)?;
        config
            .gait
            .resolve_actions()
            .and_then(|()| config.validate())
            .map_err(|err| overrides::attribute(err, path, overrides))?;
        Ok(config)
    }

    /// Every weight any schedule uses, ascending, each once (the oracle's and the convergence
    /// ladder's weights).
    pub(crate) fn schedule_weights(&self) -> Vec<f64> {
        let mut weights: Vec<f64> = self
            .scenarios
            .iter()
            .flat_map(|s| s.schedule.iter().map(|change| change.w))
            .collect();
        weights.sort_by(f64::total_cmp);
        weights.dedup();
        weights
    }

    /// The parsed methods (validated by [`ExperimentConfig::validate`]).
    pub(crate) fn methods(&self) -> Vec<Method> {
        self.methods
            .iter()
            .filter_map(|name| Method::from_name(name))
            .collect()
    }

    /// The environment configuration.
    pub(crate) fn env_config(&self) -> Result<EnvConfig> {
        Ok(EnvConfig {
            gait: self.gait.serpenoid().into(),
            action_gaits: self.gait.action_gaits(),
            phase: self.gait.phase,
            control_dt_s: self.env.control_dt_s,
            control_steps_per_slot: self.env.control_steps_per_slot,
            goal_distance_m: self.env.goal_distance_m,
            velocity_point: self.velocity_point,
            direction: self.env.direction,
            max_slots: self.env.max_slots,
            start_lift_m: 0.0,
        })
    }

    /// Tabular hyperparameters of a scenario (its own, or the top-level ones).
    pub(crate) fn tabular_for(&self, scenario: &ScenarioConfig) -> TabularConfig {
        scenario
            .tabular
            .clone()
            .unwrap_or_else(|| self.tabular.clone())
    }

    #[cfg(feature = "report")]
    /// What the run's records are about, for the report (manifest key `records`), with the
    /// calibrated membership scale `joint_p_max_w`.
    /// `modules` is the model's snake's.
    pub(crate) fn describe(&self, joint_p_max_w: f64, modules: usize) -> Result<RunDescription> {
        Ok(RunDescription {
            name: self.name.clone(),
            methods: self.methods(),
            seeds: self.seeds,
            episodes: self.episodes,
            scenarios: self
                .scenarios
                .iter()
                .map(|s| Scenario {
                    name: s.name.clone(),
                    schedule: s.schedule.clone(),
                    epsilon: self.tabular_for(s).epsilon,
                })
                .collect(),
            experiment_seed: self.experiment_seed,
            setup: Setup {
                gait: self.gait.serpenoid(),
                actions_deg: self.gait.actions_deg.clone(),
                action_families: (self.gait.actions.iter())
                    .map(|a| a.family.name().to_string())
                    .collect(),
                control_dt_s: self.env.control_dt_s,
                fuzzy: self.fuzzy.clone(),
                joint_p_max_w,
                modules,
            },
        })
    }
}
