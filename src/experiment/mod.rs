//! Experiments: config -> calibration -> parallel runner -> results folder.

pub mod calibration;
pub mod config;
pub mod runner;

use crate::error::{Error, Result};
use crate::mujoco::Model;
use crate::report::files::ResultFiles;
use crate::report::tables;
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
    let model = Model::from_xml(&config.model)?;
    let (summaries, records, normalization) = pool.install(|| -> Result<_> {
        let (summaries, normalization) = calibration::calibrate(&config, config_path, &model)?;
        let experiment = runner::Experiment::new(&config, model.clone(), normalization)?;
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
        Ok((summaries, records, normalization))
    })?;
    let table4 = tables::table4(&records, &config)?;
    let wall_s = started.elapsed().as_secs_f64();
    let files = ResultFiles {
        episodes: tables::episodes(&records.episodes, &config)?,
        greedy: tables::episodes(&records.greedy, &config)?,
        table4: table4.clone(),
        steady_state: tables::steady_state(&records, &config)?,
        curves: tables::curves(&records.episodes, &config)?,
        normalization: tables::normalization(&normalization)?,
        manifest: manifest(&config, config_path, options, threads, wall_s, &summaries),
    };
    files.write(&out_dir)?;
    Ok(RunSummary {
        out_dir,
        table4,
        wall_s,
        threads,
    })
}

fn manifest(
    config: &ExperimentConfig,
    config_path: &Path,
    options: &RunOptions,
    threads: usize,
    wall_s: f64,
    summaries: &[calibration::ActionSummary],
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
