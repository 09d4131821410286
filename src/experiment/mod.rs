//! Experiments: config -> calibration -> parallel runner -> records, handed to the report.

pub mod calibration;
#[cfg(feature = "report")]
pub mod clips;
pub mod config;
pub(crate) mod constant;
pub mod converge;
pub(crate) mod estimate;
pub mod gaits;
pub mod optimum;
#[cfg(feature = "report")]
pub mod partial;
pub mod runner;

use crate::env::{EnvConfig, LearningEnv, LearningTask, Normalization, SnakeLayout, Spaces};
use crate::error::Result;
use crate::fuzzy::{ModuleFis, StateEncoder};
use crate::mujoco::Model;
use calibration::ActionSummary;
use config::ExperimentConfig;
use std::path::Path;
use std::sync::Arc;

#[cfg(feature = "report")]
mod add_optimum;
#[cfg(feature = "report")]
mod borrow;
#[cfg(feature = "report")]
mod pipeline;
#[cfg(feature = "report")]
pub use add_optimum::{add_optimum, OptimumOptions, OptimumSummary};
#[cfg(feature = "report")]
pub use pipeline::{merge, run, MergeSummary, MergeTarget, RunOptions, RunSummary};

/// The most worker threads a run accepts (more than this many cores is a typo, not a machine).
pub(crate) const MAX_THREADS: usize = 256;

/// Worker threads: `requested`, or every core.
pub(crate) fn threads(requested: Option<usize>) -> Result<usize> {
    match requested {
        Some(n) if n == 0 || n > MAX_THREADS => Err(crate::invalid!(
            "--threads",
            n,
            "must be in 1..={MAX_THREADS}"
        )),
        Some(n) => Ok(n),
        None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
    }
}

/// Loads the config's model, refuses a run its start-up estimate says cannot fit, calibrates the eq. (14) bounds and binds both into an experiment;
/// also returns the calibration's per-action summaries (for the manifest).
pub fn prepare<'a>(
    config: &'a ExperimentConfig,
    config_path: &Path,
) -> Result<(runner::Experiment<'a>, Vec<ActionSummary>)> {
    prepare_announcing(config, config_path, |_| {})
}

/// [`prepare`], handing the start-up estimate to `announce` once it is checked and before the
/// calibration (which takes tens of seconds with a large `[calibration]`).
pub(crate) fn prepare_announcing<'a>(
    config: &'a ExperimentConfig,
    config_path: &Path,
    announce: impl FnOnce(&estimate::Estimate),
) -> Result<(runner::Experiment<'a>, Vec<ActionSummary>)> {
    let model = config.load_model(config_path)?;
    let env = config.env_config()?;
    let physics_steps_per_slot = crate::env::physics_steps_per_control(&model, &env)
        .map_err(|err| err.in_config(config_path))?
        * env.control_steps_per_slot;
    let modules = SnakeLayout::resolve(&model)?.modules();
    let estimate = estimate::Estimate::of(
        config,
        physics_steps_per_slot as u64,
        &Spaces::of_snake(modules, config.gait.actions_deg.len()),
        rayon::current_num_threads(),
    );
    estimate
        .check(estimate::machine_memory_bytes())
        .map_err(|err| err.in_config(config_path))?;
    announce(&estimate);
    let (summaries, normalization) = calibration::calibrate(config, config_path, &model)?;
    let factory = EnvFactory::new(config, model, normalization)?;
    Ok((runner::Experiment::new(config, factory), summaries))
}

/// A config's learning environment without a run: its model (with `[physics]` applied), time
/// structure, actions, calibrated eq. (14) bounds and fuzzy states, shared by every environment
/// made from it. The runner's experiments hold one, and so does each Python environment.
#[derive(Clone)]
pub struct EnvFactory {
    model: Arc<Model>,
    env_config: EnvConfig,
    task: Arc<LearningTask>,
    spaces: Spaces,
}

impl EnvFactory {
    /// Loads the model of `config` (read from `config_path`, which errors name) and calibrates
    /// its bounds (README, `[calibration]`): no start-up estimate, no results folder.
    pub fn calibrated(config: &ExperimentConfig, config_path: &Path) -> Result<EnvFactory> {
        let model = config.load_model(config_path)?;
        let (_, normalization) = calibration::calibrate(config, config_path, &model)?;
        EnvFactory::new(config, model, normalization)
    }

    /// Binds a validated config to its model and normalisation.
    pub(crate) fn new(
        config: &ExperimentConfig,
        model: Arc<Model>,
        normalization: Normalization,
    ) -> Result<EnvFactory> {
        let variable = config.fuzzy.variable(normalization.joint_p_max_w);
        let modules = SnakeLayout::resolve(&model)?.modules();
        Ok(EnvFactory {
            spaces: Spaces::of_snake(modules, config.gait.actions_deg.len()),
            env_config: config.env_config()?,
            task: Arc::new(LearningTask {
                actions_deg: config.gait.actions_deg.clone(),
                normalization,
                velocity: config.velocity,
                terminal_at_goal: config.terminal_at_goal,
                encoder: StateEncoder::new(ModuleFis::table3(variable)),
            }),
            model,
        })
    }

    /// The same task (actions, calibration, fuzzy states) on another integration of the model
    /// or with other episode limits: the optimum's reference-step and long-horizon twins.
    pub(crate) fn with_physics(
        &self,
        model: Arc<Model>,
        env_config: EnvConfig,
    ) -> Result<EnvFactory> {
        env_config.validate()?;
        crate::env::physics_steps_per_control(&model, &env_config)?;
        let modules = SnakeLayout::resolve(&model)?.modules();
        crate::ensure!(
            modules == self.spaces.modules,
            "model",
            model.path().display(),
            "has {modules} modules where the task's snake has {}",
            self.spaces.modules
        );
        Ok(EnvFactory {
            model,
            env_config,
            task: Arc::clone(&self.task),
            spaces: self.spaces,
        })
    }

    /// A fresh environment at weight `weight`, reset to start 0.
    pub fn env(&self, weight: f64) -> Result<LearningEnv> {
        LearningEnv::new(
            &self.model,
            self.env_config.clone(),
            Arc::clone(&self.task),
            weight,
        )
    }

    /// The model in use.
    #[must_use]
    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    /// The environment configuration.
    #[must_use]
    pub fn env_config(&self) -> &EnvConfig {
        &self.env_config
    }

    /// The action, fuzzy-state and observation spaces of its environments (what learners are
    /// built for).
    #[must_use]
    pub fn spaces(&self) -> Spaces {
        self.spaces
    }

    /// What turns slots into a learning problem (actions, normalisation, fuzzy states).
    #[must_use]
    pub fn task(&self) -> &Arc<LearningTask> {
        &self.task
    }
}
