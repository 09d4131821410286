//! `snakegait optimum RESULTS_DIR`: the optimum added to a finished results folder without
//! recomputing its tasks (README, "The optimum"). Refused, before anything is simulated or
//! written, when the folder's model file, physics or calibration differ from what the optimum
//! would use, since its yardstick would then be another robot's.

use super::config::ExperimentConfig;
use super::runner::Experiment;
use super::EnvFactory;
use crate::error::{Error, Result};
use crate::records::io::optimum_frame;
use crate::records::manifest::Manifest;
use crate::records::OptimumRecord;
use crate::report::{self, files, OutputFile};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What `snakegait optimum` was asked for.
#[derive(Debug, Clone, Default)]
pub struct OptimumOptions {
    /// `--set optimum.KEY=VALUE` overrides of the folder's `[optimum]` settings.
    pub overrides: Vec<String>,
    /// Worker threads (default: all cores).
    pub threads: Option<usize>,
}

/// What `snakegait optimum` did.
pub struct OptimumSummary {
    /// The records written to `optimum.parquet`.
    pub optimum: Vec<OptimumRecord>,
    /// Wall time of the search, seconds.
    pub wall_s: f64,
    /// The files rewritten besides `optimum.*` and `manifest.json`.
    pub rewritten: Vec<String>,
}

fn refuse(path: PathBuf, message: String) -> Error {
    Error::Results { path, message }
}

/// The folder's config with `overrides` applied; only `optimum.` keys may be overridden, since
/// the folder's tasks were computed with everything else.
fn folder_config(
    manifest_path: &Path,
    manifest: &Manifest,
    overrides: &[String],
) -> Result<ExperimentConfig> {
    if let Some(other) = overrides
        .iter()
        .find(|o| !o.trim_start().starts_with("optimum."))
    {
        return Err(crate::invalid!(
            "--set",
            other,
            "only optimum.KEY=VALUE may change: the folder's tasks were computed with the rest"
        ));
    }
    let config: ExperimentConfig =
        serde_json::from_value(manifest.config.clone()).map_err(|err| {
            refuse(
                manifest_path.into(),
                format!("its config: {}", crate::error::one_line(&err.to_string())),
            )
        })?;
    let text = toml::to_string(&config)
        .map_err(|err| refuse(manifest_path.into(), format!("its config: {err}")))?;
    let config = super::config::overrides::resolve(manifest_path, &text, overrides)?;
    config
        .validate()
        .map_err(|err| err.in_config(manifest_path))?;
    Ok(config)
}

/// Checks that the model file, physics and calibration are the folder's, and returns the
/// environment of the folder's run.
fn folder_environment(
    manifest_path: &Path,
    manifest: &Manifest,
    config: &ExperimentConfig,
) -> Result<EnvFactory> {
    let bytes = std::fs::read(&config.model).map_err(|err| Error::io(&config.model, err))?;
    let fingerprint = format!("{:016x}", crate::math::fnv1a(&bytes));
    if manifest.info.model_fnv1a.as_deref() != Some(fingerprint.as_str()) {
        return Err(refuse(
            manifest_path.into(),
            format!(
                "its model_fnv1a {:?} is not {} of {}: the model file changed since the run",
                manifest.info.model_fnv1a.as_deref().unwrap_or("(none)"),
                fingerprint,
                config.model.display()
            ),
        ));
    }
    let factory = EnvFactory::calibrated(config, manifest_path)?;
    let model = factory.model();
    let physics = manifest.info.physics.as_ref();
    if physics.map(|p| (p.timestep_s.to_bits(), p.integrator.as_str()))
        != Some((model.timestep().to_bits(), model.integrator().name()))
    {
        return Err(refuse(
            manifest_path.into(),
            format!(
                "its physics ({}) differ from the model's ({} s, {})",
                physics.map_or("none recorded".into(), |p| format!(
                    "{} s, {}",
                    p.timestep_s, p.integrator
                )),
                model.timestep(),
                model.integrator().name()
            ),
        ));
    }
    if factory.task().normalization != manifest.info.calibration.normalization {
        return Err(refuse(
            manifest_path.into(),
            "its calibration differs from the one this build computes for its config (another build of the physics)".into(),
        ));
    }
    Ok(factory)
}

/// Computes the optimum of the results folder `dir` and adds it: `optimum.parquet`,
/// `optimum.csv`, the manifest (its `[optimum]` settings and the search's cost), and the tables
/// that read it (every derived table when the folder holds its training records, else those the
/// front, oracle and optimum records give: `hypervolume.csv`, `yardstick.csv` and their figure).
pub fn add_optimum(dir: &Path, options: &OptimumOptions) -> Result<OptimumSummary> {
    let manifest_path = dir.join("manifest.json");
    let mut manifest = report::read_manifest(dir)?;
    let config = folder_config(&manifest_path, &manifest, &options.overrides)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(super::threads(options.threads)?)
        .build()
        .map_err(|err| Error::io("rayon thread pool", std::io::Error::other(err.to_string())))?;
    let factory = pool.install(|| folder_environment(&manifest_path, &manifest, &config))?;
    let started = Instant::now();
    let optimum = pool.install(|| {
        Experiment::new(&config, factory).optimum(&|record, wall_s| {
            eprintln!("{}", report::optimum_line(record, wall_s));
        })
    })?;
    let wall_s = started.elapsed().as_secs_f64();
    manifest.config = serde_json::to_value(&config)?;
    if let Some(physics) = manifest.info.physics.take() {
        let steps = optimum.iter().map(|r| r.physics_steps).sum();
        manifest.info.physics = Some(physics.with_optimum(steps));
    }
    manifest.info.optimum_wall_s = Some(wall_s);
    let mut output: Vec<OutputFile> =
        OutputFile::parquet_and_csv("optimum", &mut optimum_frame(&optimum)?)?.into();
    output.push(files::manifest_file(&manifest)?);
    let derived = report::derive_available(dir, &manifest, &optimum)?;
    let rewritten = derived.iter().map(|f| f.name.clone()).collect();
    output.extend(derived);
    report::write_files(dir, &output)?;
    Ok(OptimumSummary {
        optimum,
        wall_s,
        rewritten,
    })
}
