//! Experiments: config -> calibration -> parallel runner -> records, handed to the report.

pub mod calibration;
pub mod config;
pub mod runner;

use crate::error::{Error, Result};
use crate::mujoco::Model;
use crate::report::{self, files, OutputFile};
use calibration::ActionSummary;
use config::ExperimentConfig;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use polars::prelude::DataFrame;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How to run a config.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// `--set KEY=VALUE` overrides.
    pub overrides: Vec<String>,
    /// Results folder instead of `<output_dir>/<name>`.
    pub out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    pub threads: Option<usize>,
    /// Draw the progress bar on stderr.
    pub progress: bool,
}

/// What a finished run reports.
pub struct RunSummary {
    /// The results folder.
    pub out_dir: PathBuf,
    /// Table 4, as written.
    pub table4: DataFrame,
    /// Wall time of the whole run, seconds.
    pub wall_s: f64,
    /// Threads used.
    pub threads: usize,
}

/// Runs the experiment in `config_path` and writes its results folder.
pub fn run(config_path: &Path, options: &RunOptions) -> Result<RunSummary> {
    let started = Instant::now();
    let config = ExperimentConfig::load(config_path, &options.overrides)?;
    let out_dir = options
        .out
        .clone()
        .unwrap_or_else(|| config.output_dir.join(&config.name));
    let threads = match options.threads {
        Some(0) => {
            return Err(Error::InvalidValue {
                key: "--threads".into(),
                value: "0".into(),
                reason: "must be at least 1".into(),
            })
        }
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|err| Error::io("rayon thread pool", std::io::Error::other(err.to_string())))?;
    let (summaries, records, normalization) = pool.install(|| -> Result<_> {
        let (experiment, summaries) = prepare(&config, config_path)?;
        let progress = if options.progress {
            ProgressBar::with_draw_target(
                Some(experiment.simulated_episodes()),
                ProgressDrawTarget::stderr(),
            )
        } else {
            ProgressBar::hidden()
        };
        progress.set_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {pos}/{len} episodes, ETA {eta}",
            )
            .expect("static template"),
        );
        let records = experiment.run(&progress)?;
        progress.finish_and_clear();
        Ok((summaries, records, *experiment.normalization()))
    })?;
    let run = config.describe(normalization.joint_p_max_w)?;
    let settings = config.report.settings();
    let wall_s = started.elapsed().as_secs_f64();
    let mut manifest = manifest(&config, config_path, options, threads, wall_s, &summaries);
    manifest[report::MANIFEST_RECORDS] = serde_json::json!(run);
    manifest[report::MANIFEST_SETTINGS] = serde_json::json!(settings);
    let derived = report::derive(&run, &settings, &records, &manifest)?;
    let mut output = report::record_files(&run, &records)?;
    output.extend(derived.files);
    output.push(OutputFile::csv(
        "normalization",
        &mut calibration::normalization_frame(&normalization)?,
    )?);
    output.push(files::manifest_file(&manifest)?);
    files::write_folder(&out_dir, &output)?;
    Ok(RunSummary {
        out_dir,
        table4: derived.table4,
        wall_s,
        threads,
    })
}

/// Loads the config's model, calibrates the eq. (14) bounds and binds both into an experiment;
/// also returns the calibration's per-action summaries (for the manifest).
pub fn prepare<'a>(
    config: &'a ExperimentConfig,
    config_path: &Path,
) -> Result<(runner::Experiment<'a>, Vec<ActionSummary>)> {
    let model = Model::from_xml(&config.model)?;
    let (summaries, normalization) = calibration::calibrate(config, config_path, &model)?;
    Ok((
        runner::Experiment::new(config, model, normalization)?,
        summaries,
    ))
}

fn manifest(
    config: &ExperimentConfig,
    config_path: &Path,
    options: &RunOptions,
    threads: usize,
    wall_s: f64,
    summaries: &[ActionSummary],
) -> serde_json::Value {
    let git_commit = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|out| out.status.success())
        .map(|out| String::from_utf8_lossy(&out.stdout).trim().to_string());
    let calibration: Vec<serde_json::Value> = summaries
        .iter()
        .map(|s| {
            serde_json::json!({
                "freq_deg": s.freq_deg,
                "power_w": s.power_w,
                "velocity_mps": s.velocity_mps,
                "max_joint_power_w": s.joint_power_w,
            })
        })
        .collect();
    serde_json::json!({
        "config_file": config_path.display().to_string(),
        "overrides": options.overrides,
        "config": config,
        "versions": {
            "snakegait": env!("CARGO_PKG_VERSION"),
            "mujoco": crate::mujoco::version_string(),
        },
        "threads": threads,
        "wall_time_s": wall_s,
        "git_commit": git_commit,
        "calibration_actions": calibration,
    })
}
