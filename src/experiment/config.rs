//! Experiment configuration (SPEC 7): TOML with `deny_unknown_fields`, `--set` overrides by dotted
//! path, and validation whose every error names the file, the key and the bad value.

use crate::agents::deep::{DqnConfig, OnPolicyConfig};
use crate::agents::tabular::TabularConfig;
use crate::env::EnvConfig;
use crate::error::{Error, Result};
use crate::fuzzy::FuzzyConfig;
use crate::robot::gait::PhaseMode;
use crate::robot::{GaitPreset, Serpenoid, PAPER_ACTIONS_DEG};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The learners, by their names in configs and outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Method {
    /// Fuzzy-inference multi-objective Q-learning (the paper's method).
    FiMorl,
    /// Fuzzy-inference single-objective Q-learning.
    FiSorl,
    /// Deep Q-network.
    Dqn,
    /// Proximal policy optimisation.
    Ppo,
    /// Advantage actor-critic.
    Ac,
    /// Vanilla policy gradient (REINFORCE with a value baseline).
    Vpg,
}

impl Method {
    /// Every method, in Table 4 order.
    pub const ALL: [Method; 6] = [
        Method::FiMorl,
        Method::FiSorl,
        Method::Dqn,
        Method::Ppo,
        Method::Ac,
        Method::Vpg,
    ];

    /// The method's name (`FI-MORL`, `FI-SORL`).
    pub fn name(self) -> &'static str {
        match self {
            Method::FiMorl => "FI-MORL",
            Method::FiSorl => "FI-SORL",
            Method::Dqn => "DQN",
            Method::Ppo => "PPO",
            Method::Ac => "AC",
            Method::Vpg => "VPG",
        }
    }

    /// Looks a method up by name.
    pub fn from_name(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// Which velocity is the second objective (SPEC 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum VelocityMeasure {
    /// Forward (x) head velocity, the default.
    #[default]
    Forward,
    /// The paper's eq. (10): Euclidean (x, y) head speed.
    Eq10,
}

/// One weight change: from `episode` on, the weight is `w`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeightChange {
    /// First episode (0-based) with this weight.
    pub episode: u32,
    /// Weight `w` of the power objective.
    pub w: f64,
}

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
    pub fn weight_at(&self, episode: u32) -> f64 {
        self.schedule
            .iter()
            .rev()
            .find(|change| change.episode <= episode)
            .map_or(self.schedule[0].w, |change| change.w)
    }
}

/// `[gait]`: the eq. (5) shape and the action set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaitConfig {
    /// A preset of `GaitPreset` (`paper`, `fig2`, Table 2 names).
    pub preset: String,
    /// Overrides of the preset's parameters (degrees).
    pub amp_male_deg: Option<f64>,
    /// Female amplitude override.
    pub amp_female_deg: Option<f64>,
    /// Male phase override.
    pub phase_male_deg: Option<f64>,
    /// Female phase override.
    pub phase_female_deg: Option<f64>,
    /// Actions: gait frequencies `F`, degrees per control step.
    pub actions_deg: Vec<f64>,
    /// How eq. (5)'s phase follows a change of action: `continuous` (default) or `literal`.
    pub phase: PhaseMode,
}

impl Default for GaitConfig {
    fn default() -> Self {
        GaitConfig {
            preset: GaitPreset::Paper.name().into(),
            amp_male_deg: None,
            amp_female_deg: None,
            phase_male_deg: None,
            phase_female_deg: None,
            actions_deg: PAPER_ACTIONS_DEG.to_vec(),
            phase: PhaseMode::default(),
        }
    }
}

impl GaitConfig {
    /// The resolved eq. (5) parameters.
    pub fn serpenoid(&self) -> Result<Serpenoid> {
        let base = GaitPreset::from_name(&self.preset)?.gait();
        Ok(Serpenoid {
            amp_male_deg: self.amp_male_deg.unwrap_or(base.amp_male_deg),
            amp_female_deg: self.amp_female_deg.unwrap_or(base.amp_female_deg),
            phase_male_deg: self.phase_male_deg.unwrap_or(base.phase_male_deg),
            phase_female_deg: self.phase_female_deg.unwrap_or(base.phase_female_deg),
        })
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
}

impl Default for EnvSection {
    fn default() -> Self {
        let env = EnvConfig::default();
        EnvSection {
            control_dt_s: env.control_dt_s,
            control_steps_per_slot: env.control_steps_per_slot,
            goal_distance_m: env.goal_distance_m,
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

/// `[report]`: steady-state and curve settings.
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
}

impl Default for ReportConfig {
    fn default() -> Self {
        ReportConfig {
            steady_window: 100,
            steady_tolerance: 0.02,
            curve_block: 100,
            greedy_every: 50,
        }
    }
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
    /// Normalisation bounds.
    #[serde(default)]
    pub calibration: CalibrationConfig,
    /// Fuzzy membership breakpoints.
    #[serde(default)]
    pub fuzzy: FuzzyConfig,
    /// Tabular learners' hyperparameters.
    #[serde(default)]
    pub tabular: TabularConfig,
    /// DQN's hyperparameters.
    #[serde(default)]
    pub dqn: DqnConfig,
    /// PPO's hyperparameters.
    #[serde(default = "OnPolicyConfig::ppo")]
    pub ppo: OnPolicyConfig,
    /// AC's hyperparameters.
    #[serde(default = "OnPolicyConfig::ac")]
    pub ac: OnPolicyConfig,
    /// VPG's hyperparameters.
    #[serde(default = "OnPolicyConfig::vpg")]
    pub vpg: OnPolicyConfig,
    /// Output settings.
    #[serde(default)]
    pub report: ReportConfig,
}

impl ExperimentConfig {
    /// Reads `path`, applies `--set KEY=VALUE` overrides, merges scenario tables and validates.
    pub fn load(path: &Path, overrides: &[String]) -> Result<ExperimentConfig> {
        let text = std::fs::read_to_string(path).map_err(|err| Error::io(path, err))?;
        let mut table: toml::Table =
            toml::from_str(&text).map_err(|err| parse_error(path, &text, &err))?;
        let base = table.clone();
        for assignment in overrides {
            apply_override(path, &mut table, assignment)?;
        }
        if overrides.is_empty() {
            // Deserialising the text itself keeps spans, so schema errors get a line number.
            toml::from_str::<ExperimentConfig>(&text)
                .map_err(|err| parse_error(path, &text, &err))?;
        }
        let config = from_table(table).map_err(|err| Error::Config {
            file: path.to_path_buf(),
            key: blame_override(path, base, overrides)
                .unwrap_or_else(|| "with --set overrides".into()),
            message: one_line(err.message()),
        })?;
        config.validate(path)?;
        Ok(config)
    }

    /// The parsed methods (validated by [`ExperimentConfig::validate`]).
    pub fn methods(&self) -> Vec<Method> {
        self.methods
            .iter()
            .filter_map(|name| Method::from_name(name))
            .collect()
    }

    /// The environment configuration.
    pub fn env_config(&self) -> Result<EnvConfig> {
        Ok(EnvConfig {
            gait: self.gait.serpenoid()?,
            phase: self.gait.phase,
            control_dt_s: self.env.control_dt_s,
            control_steps_per_slot: self.env.control_steps_per_slot,
            goal_distance_m: self.env.goal_distance_m,
            max_slots: self.env.max_slots,
        })
    }

    /// Tabular hyperparameters of a scenario (its own, or the top-level ones).
    pub fn tabular_for(&self, scenario: &ScenarioConfig) -> TabularConfig {
        scenario
            .tabular
            .clone()
            .unwrap_or_else(|| self.tabular.clone())
    }

    /// Checks every value; the first problem becomes an error naming file, key and value.
    pub fn validate(&self, file: &Path) -> Result<()> {
        let bad = |key: String, value: String, reason: &str| Error::ConfigValue {
            file: file.to_path_buf(),
            key,
            value,
            reason: reason.into(),
        };
        if self.name.is_empty() || self.name.contains(['/', '\\']) || self.name.starts_with('.') {
            return Err(bad(
                "name".into(),
                format!("{:?}", self.name),
                "must be a plain folder name",
            ));
        }
        if !self.model.is_file() {
            return Err(bad(
                "model".into(),
                format!("{:?}", self.model.display().to_string()),
                "model file not found",
            ));
        }
        if self.seeds == 0 {
            return Err(bad("seeds".into(), "0".into(), "must be at least 1"));
        }
        if self.episodes == 0 {
            return Err(bad("episodes".into(), "0".into(), "must be at least 1"));
        }
        if self.methods.is_empty() {
            return Err(bad(
                "methods".into(),
                "[]".into(),
                "name at least one method",
            ));
        }
        for (index, name) in self.methods.iter().enumerate() {
            if Method::from_name(name).is_none() {
                let known: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
                return Err(bad(
                    format!("methods[{index}]"),
                    format!("{name:?}"),
                    &format!("unknown method; known: {}", known.join(", ")),
                ));
            }
            if self.methods[..index].contains(name) {
                return Err(bad(
                    format!("methods[{index}]"),
                    format!("{name:?}"),
                    "listed twice",
                ));
            }
        }
        if self.scenarios.is_empty() {
            return Err(bad(
                "scenarios".into(),
                "[]".into(),
                "define at least one [[scenarios]]",
            ));
        }
        for (index, scenario) in self.scenarios.iter().enumerate() {
            let key = |field: &str| format!("scenarios[{index}].{field}");
            if scenario.name.is_empty() || scenario.name.contains([',', '"', '\n']) {
                return Err(bad(
                    key("name"),
                    format!("{:?}", scenario.name),
                    "must be non-empty, without commas or quotes",
                ));
            }
            if self.scenarios[..index]
                .iter()
                .any(|s| s.name == scenario.name)
            {
                return Err(bad(
                    key("name"),
                    format!("{:?}", scenario.name),
                    "scenario names must be unique",
                ));
            }
            let Some(first) = scenario.schedule.first() else {
                return Err(bad(
                    key("schedule"),
                    "[]".into(),
                    "needs at least one { episode, w }",
                ));
            };
            if first.episode != 0 {
                return Err(bad(
                    key("schedule[0].episode"),
                    first.episode.to_string(),
                    "the first weight must start at episode 0",
                ));
            }
            for (step, change) in scenario.schedule.iter().enumerate() {
                if !(change.w > 0.0 && change.w < 1.0) {
                    return Err(bad(
                        key(&format!("schedule[{step}].w")),
                        change.w.to_string(),
                        "w must be in (0, 1)",
                    ));
                }
                if change.episode >= self.episodes {
                    return Err(bad(
                        key(&format!("schedule[{step}].episode")),
                        change.episode.to_string(),
                        &format!("must be below episodes = {}", self.episodes),
                    ));
                }
                if step > 0 && change.episode <= scenario.schedule[step - 1].episode {
                    return Err(bad(
                        key(&format!("schedule[{step}].episode")),
                        change.episode.to_string(),
                        "schedule episodes must be strictly increasing",
                    ));
                }
            }
            validate_tabular(
                &self.tabular_for(scenario),
                &format!("scenarios[{index}].tabular"),
                &bad,
            )?;
        }
        validate_tabular(&self.tabular, "tabular", &bad)?;
        validate_dqn(&self.dqn, &bad)?;
        for (section, config) in [("ppo", &self.ppo), ("ac", &self.ac), ("vpg", &self.vpg)] {
            validate_on_policy(config, section, &bad)?;
        }
        if self.gait.actions_deg.len() > crate::agents::nn::MAX_ACTIONS {
            return Err(bad(
                "gait.actions_deg".into(),
                format!("{} actions", self.gait.actions_deg.len()),
                &format!("at most {} actions", crate::agents::nn::MAX_ACTIONS),
            ));
        }
        self.gait
            .serpenoid()
            .and_then(|gait| gait.validate())
            .map_err(|err| err.in_config(file))?;
        if self.gait.actions_deg.is_empty() {
            return Err(bad(
                "gait.actions_deg".into(),
                "[]".into(),
                "name at least one frequency",
            ));
        }
        for (index, freq) in self.gait.actions_deg.iter().enumerate() {
            if !(freq.is_finite() && *freq > 0.0) {
                return Err(bad(
                    format!("gait.actions_deg[{index}]"),
                    freq.to_string(),
                    "must be a positive frequency",
                ));
            }
        }
        let env = &self.env;
        if !(env.control_dt_s.is_finite() && env.control_dt_s > 0.0) {
            return Err(bad(
                "env.control_dt_s".into(),
                env.control_dt_s.to_string(),
                "must be positive",
            ));
        }
        for (key, value) in [
            ("env.control_steps_per_slot", env.control_steps_per_slot),
            ("env.max_slots", env.max_slots),
            ("calibration.slots", self.calibration.slots),
        ] {
            if value == 0 {
                return Err(bad(key.into(), "0".into(), "must be at least 1"));
            }
        }
        if !(env.goal_distance_m.is_finite() && env.goal_distance_m > 0.0) {
            return Err(bad(
                "env.goal_distance_m".into(),
                env.goal_distance_m.to_string(),
                "must be positive",
            ));
        }
        let cal = &self.calibration;
        for (key, value) in [
            ("calibration.p_min_w", cal.p_min_w),
            ("calibration.p_max_w", cal.p_max_w),
            ("calibration.v_min_mps", cal.v_min_mps),
            ("calibration.v_max_mps", cal.v_max_mps),
            ("calibration.joint_p_max_w", cal.joint_p_max_w),
        ] {
            if value.is_some_and(|v| !v.is_finite()) {
                return Err(bad(key.into(), format!("{value:?}"), "must be finite"));
            }
        }
        if cal.joint_p_max_w.is_some_and(|v| v <= 0.0) {
            return Err(bad(
                "calibration.joint_p_max_w".into(),
                format!("{:?}", cal.joint_p_max_w),
                "must be positive",
            ));
        }
        self.fuzzy.validate().map_err(|err| err.in_config(file))?;
        let report = &self.report;
        if report.steady_window == 0 || report.curve_block == 0 {
            return Err(bad(
                "report.steady_window / report.curve_block".into(),
                format!("{} / {}", report.steady_window, report.curve_block),
                "must be at least 1",
            ));
        }
        if !(report.steady_tolerance > 0.0 && report.steady_tolerance < 1.0) {
            return Err(bad(
                "report.steady_tolerance".into(),
                report.steady_tolerance.to_string(),
                "must be in (0, 1)",
            ));
        }
        Ok(())
    }
}

fn validate_tabular(
    config: &TabularConfig,
    prefix: &str,
    bad: &impl Fn(String, String, &str) -> Error,
) -> Result<()> {
    let checks = [
        (
            "alpha",
            config.alpha,
            config.alpha > 0.0 && config.alpha <= 1.0,
            "must be in (0, 1]",
        ),
        (
            "gamma",
            config.gamma,
            (0.0..1.0).contains(&config.gamma),
            "must be in [0, 1)",
        ),
        (
            "epsilon",
            config.epsilon,
            (0.0..=1.0).contains(&config.epsilon),
            "must be in [0, 1]",
        ),
        (
            "init_scale",
            config.init_scale,
            config.init_scale >= 0.0 && config.init_scale.is_finite(),
            "must be >= 0",
        ),
    ];
    for (key, value, ok, reason) in checks {
        if !ok {
            return Err(bad(format!("{prefix}.{key}"), value.to_string(), reason));
        }
    }
    Ok(())
}

fn check(
    ok: bool,
    key: String,
    value: String,
    reason: &str,
    bad: &impl Fn(String, String, &str) -> Error,
) -> Result<()> {
    if ok {
        Ok(())
    } else {
        Err(bad(key, value, reason))
    }
}

fn validate_dqn(c: &DqnConfig, bad: &impl Fn(String, String, &str) -> Error) -> Result<()> {
    let rate = |v: f64| v.is_finite() && v > 0.0;
    check(
        rate(c.learning_rate),
        "dqn.learning_rate".into(),
        c.learning_rate.to_string(),
        "must be positive",
        bad,
    )?;
    check(
        (0.0..1.0).contains(&c.gamma),
        "dqn.gamma".into(),
        c.gamma.to_string(),
        "must be in [0, 1)",
        bad,
    )?;
    check(
        c.batch_size >= 1 && c.batch_size <= c.buffer_size,
        "dqn.batch_size".into(),
        c.batch_size.to_string(),
        "must be in 1..=buffer_size",
        bad,
    )?;
    check(
        c.train_freq >= 1,
        "dqn.train_freq".into(),
        c.train_freq.to_string(),
        "must be at least 1",
        bad,
    )?;
    check(
        c.target_update_interval >= 1,
        "dqn.target_update_interval".into(),
        c.target_update_interval.to_string(),
        "must be at least 1",
        bad,
    )?;
    for (key, v) in [
        ("dqn.exploration_initial_eps", c.exploration_initial_eps),
        ("dqn.exploration_final_eps", c.exploration_final_eps),
    ] {
        check(
            (0.0..=1.0).contains(&v),
            key.into(),
            v.to_string(),
            "must be in [0, 1]",
            bad,
        )?;
    }
    check(
        rate(c.max_grad_norm),
        "dqn.max_grad_norm".into(),
        c.max_grad_norm.to_string(),
        "must be positive",
        bad,
    )
}

fn validate_on_policy(
    c: &OnPolicyConfig,
    section: &str,
    bad: &impl Fn(String, String, &str) -> Error,
) -> Result<()> {
    let key = |field: &str| format!("{section}.{field}");
    let rate = |v: f64| v.is_finite() && v > 0.0;
    check(
        rate(c.learning_rate),
        key("learning_rate"),
        c.learning_rate.to_string(),
        "must be positive",
        bad,
    )?;
    check(
        rate(c.value_learning_rate),
        key("value_learning_rate"),
        c.value_learning_rate.to_string(),
        "must be positive",
        bad,
    )?;
    check(
        (0.0..1.0).contains(&c.gamma),
        key("gamma"),
        c.gamma.to_string(),
        "must be in [0, 1)",
        bad,
    )?;
    check(
        (0.0..=1.0).contains(&c.gae_lambda),
        key("gae_lambda"),
        c.gae_lambda.to_string(),
        "must be in [0, 1]",
        bad,
    )?;
    check(
        c.clip_range >= 0.0 && c.clip_range < 1.0,
        key("clip_range"),
        c.clip_range.to_string(),
        "must be in [0, 1)",
        bad,
    )?;
    check(
        c.n_epochs >= 1,
        key("n_epochs"),
        c.n_epochs.to_string(),
        "must be at least 1",
        bad,
    )?;
    check(
        c.ent_coef >= 0.0 && c.ent_coef.is_finite(),
        key("ent_coef"),
        c.ent_coef.to_string(),
        "must be >= 0",
        bad,
    )?;
    check(
        rate(c.max_grad_norm),
        key("max_grad_norm"),
        c.max_grad_norm.to_string(),
        "must be positive",
        bad,
    )
}

fn one_line(message: &str) -> String {
    message.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// A TOML syntax or schema error as one line with the line number, when the source text is known.
fn parse_error(path: &Path, text: &str, err: &toml::de::Error) -> Error {
    let line = err
        .span()
        .filter(|_| !text.is_empty())
        .map(|span| text[..span.start.min(text.len())].matches('\n').count() + 1);
    Error::Config {
        file: path.to_path_buf(),
        key: line.map_or_else(String::new, |l| format!("line {l}")),
        message: one_line(err.message()),
    }
}

/// Applies one `KEY=VALUE`: the value is parsed as TOML (a bare word falls back to a string) and
/// written at the dotted path, creating tables as needed. Unknown keys are caught by
/// `deny_unknown_fields` afterwards.
/// The config of a parsed (and overridden) table: scenario tables merged, the on-policy sections'
/// per-algorithm defaults filled in.
fn from_table(mut table: toml::Table) -> std::result::Result<ExperimentConfig, toml::de::Error> {
    merge_scenario_tables(&mut table);
    for (section, defaults) in [
        ("ppo", OnPolicyConfig::ppo()),
        ("ac", OnPolicyConfig::ac()),
        ("vpg", OnPolicyConfig::vpg()),
    ] {
        fill_section_defaults(&mut table, section, &defaults);
    }
    ExperimentConfig::deserialize(toml::Value::Table(table))
}

/// The first `--set` assignment after which the config no longer deserialises (a type error in an
/// override has no span to name it otherwise); `None` if the file alone already fails.
fn blame_override(path: &Path, mut table: toml::Table, overrides: &[String]) -> Option<String> {
    from_table(table.clone()).ok()?;
    overrides
        .iter()
        .find(|assignment| {
            apply_override(path, &mut table, assignment).is_err()
                || from_table(table.clone()).is_err()
        })
        .map(|assignment| format!("--set {assignment}"))
}

fn apply_override(path: &Path, table: &mut toml::Table, assignment: &str) -> Result<()> {
    let invalid = |message: String| Error::Config {
        file: path.to_path_buf(),
        key: format!("--set {assignment}"),
        message,
    };
    let (key, raw) = assignment
        .split_once('=')
        .ok_or_else(|| invalid("expected KEY=VALUE".into()))?;
    let key = key.trim();
    let value = match format!("v = {raw}").parse::<toml::Table>() {
        Ok(mut parsed) => parsed.remove("v").expect("parsed key"),
        Err(_) => toml::Value::String(raw.trim().to_string()),
    };
    let mut parts: Vec<&str> = key.split('.').collect();
    let last = parts
        .pop()
        .filter(|k| !k.is_empty())
        .ok_or_else(|| invalid("empty key".into()))?;
    let mut node = table;
    for part in parts {
        let entry = node
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        node = entry
            .as_table_mut()
            .ok_or_else(|| invalid(format!("'{part}' is not a table")))?;
    }
    node.insert(last.to_string(), value);
    Ok(())
}

/// Fills the keys a `[section]` table does not set with that algorithm's defaults (the three
/// on-policy learners share one struct but not its defaults).
fn fill_section_defaults(table: &mut toml::Table, section: &str, defaults: &OnPolicyConfig) {
    let Some(own) = table.get_mut(section).and_then(|v| v.as_table_mut()) else {
        return;
    };
    let defaults = toml::Table::try_from(defaults).expect("plain struct serialises");
    for (key, value) in defaults {
        own.entry(key).or_insert(value);
    }
}

/// Fills each scenario's `tabular` table with the top-level `[tabular]` keys it does not set.
fn merge_scenario_tables(table: &mut toml::Table) {
    let global = table
        .get("tabular")
        .and_then(|v| v.as_table())
        .cloned()
        .unwrap_or_default();
    let Some(scenarios) = table.get_mut("scenarios").and_then(|v| v.as_array_mut()) else {
        return;
    };
    for scenario in scenarios {
        if let Some(own) = scenario.get_mut("tabular").and_then(|v| v.as_table_mut()) {
            for (key, value) in &global {
                own.entry(key.clone()).or_insert_with(|| value.clone());
            }
        }
    }
}
