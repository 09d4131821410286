//! Experiments: config -> calibration -> parallel runner -> records, handed to the report.

pub mod calibration;
pub mod config;
pub(crate) mod constant;
pub mod converge;
pub(crate) mod estimate;
#[cfg(feature = "report")]
pub mod partial;
pub mod runner;

use crate::error::Result;
use calibration::ActionSummary;
use config::ExperimentConfig;
use std::path::Path;

#[cfg(feature = "report")]
mod pipeline;
#[cfg(feature = "report")]
pub use pipeline::{merge, run, RunOptions, RunSummary};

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
    let model = config.load_model(config_path)?;
    let env = config.env_config()?;
    let physics_steps_per_slot = crate::env::physics_steps_per_control(&model, &env)
        .map_err(|err| err.in_config(config_path))?
        * env.control_steps_per_slot;
    estimate::Estimate::of(
        config,
        physics_steps_per_slot as u64,
        rayon::current_num_threads(),
    )
    .check(estimate::machine_memory_bytes())
    .map_err(|err| err.in_config(config_path))?;
    let (summaries, normalization) = calibration::calibrate(config, config_path, &model)?;
    Ok((
        runner::Experiment::new(config, model, normalization)?,
        summaries,
    ))
}
