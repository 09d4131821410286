//! `snakegait optimum RESULTS_DIR`: the optimum, the best fuzzy-state policies and the tabular
//! learners' replays at the reference step added to a finished results folder without
//! recomputing its tasks (README, "The optimum"). Refused, before anything is simulated or
//! written, when the folder's model file, physics or calibration differ from what the optimum
//! would use, since its yardstick would then be another robot's.

use super::config::ExperimentConfig;
use super::runner::Experiment;
use super::EnvFactory;
use crate::error::{Error, Result};
use crate::records::columns::{
    front_frame, optimum_frame, read_front, read_optional_diagnostics, read_optional_optimum,
};
use crate::records::manifest::Manifest;
use crate::records::store::{self as files, OutputFile};
use crate::records::{DiagnosticKind, FrontRecord, Method, OptimumPolicy, OptimumRecord};
use crate::report;
use rayon::prelude::*;
use std::collections::HashMap;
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
pub(crate) fn folder_config(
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
    folder_model(manifest_path, manifest, config)?;
    let factory = EnvFactory::calibrated(config, manifest_path)?;
    if factory.task().normalization != manifest.info.calibration.normalization {
        return Err(refuse(
            manifest_path.into(),
            "its calibration differs from the one this build computes for its config (another build of the physics)".into(),
        ));
    }
    Ok(factory)
}

/// The folder's model with its `[physics]`, checked to be the one its run simulated: the same
/// file and included files (fingerprints) and the same timestep and integrator.
pub(crate) fn folder_model(
    manifest_path: &Path,
    manifest: &Manifest,
    config: &ExperimentConfig,
) -> Result<std::sync::Arc<crate::mujoco::Model>> {
    same_model_files(manifest_path, manifest, config)?;
    let model = config.load_model(manifest_path)?;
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
    Ok(model)
}

/// Whether the model file of `config` and every file it includes are the ones the folder's run
/// simulated (its manifest's fingerprints).
pub(crate) fn same_model_files(
    manifest_path: &Path,
    manifest: &Manifest,
    config: &ExperimentConfig,
) -> Result<()> {
    let (fingerprint, compiled, _) = super::pipeline::model_fingerprints(&config.model)?;
    if let Some(recorded) = manifest
        .info
        .model_compiled_fnv1a
        .as_deref()
        .filter(|recorded| *recorded != compiled)
    {
        return Err(refuse(
            manifest_path.into(),
            format!(
                "its model_compiled_fnv1a {recorded:?} is not {compiled} of {}: the model or a file it includes changed since the run",
                config.model.display()
            ),
        ));
    }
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
    Ok(())
}

/// The folder's front records with every tabular learner's phase-end greedy policy replayed at
/// its phase's weight (docs/DESIGN.md, "The optimum"): a tabular greedy policy is its table of
/// greedy actions, which `diagnostics.parquet` keeps, so the replay is the policy's own. Deep
/// learners keep no policy in the records; their rows stay without replays, as do rows a run
/// already replayed. Also returns the physics steps simulated.
fn replay_tables(
    dir: &Path,
    manifest: &Manifest,
    config: &ExperimentConfig,
    factory: &EnvFactory,
) -> Result<(Vec<FrontRecord>, u64)> {
    let run = &manifest.records;
    let mut front = read_front(&dir.join("front.parquet"), run)?;
    let diagnostics_path = dir.join("diagnostics.parquet");
    let diagnostics = read_optional_diagnostics(&diagnostics_path, run)?;
    let actions = factory.task().actions_deg.len();
    let states = factory.spaces().states;
    let mut tables: HashMap<(Method, usize, u32, u32), Vec<Option<usize>>> = HashMap::new();
    for d in diagnostics
        .iter()
        .filter(|d| d.kind == DiagnosticKind::State)
    {
        let state = d.index as usize;
        let action = d.action.map(|a| a as usize).filter(|&a| a < actions);
        if state >= states || action.is_none() {
            return Err(refuse(
                diagnostics_path,
                format!(
                    "a state row of {} seed {} names state {} and action {:?}, not a state below {} and an action below {actions}",
                    d.method.name(),
                    d.seed,
                    d.index,
                    d.action,
                    states
                ),
            ));
        }
        tables
            .entry((d.method, d.scenario, d.seed, d.episode))
            .or_insert_with(|| vec![None; states])[state] = action;
    }
    let reference = super::optimum::reference_factory(factory, &config.optimum)?;
    let starts = config.report.oracle_starts;
    let wanted: Vec<(usize, Vec<usize>)> = front
        .iter()
        .enumerate()
        .filter(|(_, r)| r.replays.is_none() && r.w_eval == r.w_trained)
        .filter_map(|(i, r)| {
            let table = tables.get(&(r.method, r.scenario, r.seed, r.episode))?;
            Some((i, table.iter().copied().collect::<Option<Vec<usize>>>()?))
        })
        .collect();
    // scenarios that share a phase share its table: each distinct (table, weight) once
    let mut distinct: Vec<(&[usize], f64)> = Vec::new();
    for (i, table) in &wanted {
        let key = (table.as_slice(), front[*i].w_eval);
        if !distinct.contains(&key) {
            distinct.push(key);
        }
    }
    let replayed = distinct
        .par_iter()
        .map(|&(table, weight)| {
            super::optimum::policy_replays(
                factory,
                &reference,
                &|observation| table[observation.state],
                weight,
                starts,
            )
        })
        .collect::<Result<Vec<_>>>()?;
    let steps = replayed.iter().map(|r| r.1).sum();
    for (i, table) in &wanted {
        let key = (table.as_slice(), front[*i].w_eval);
        let found = distinct.iter().position(|d| *d == key);
        front[*i].replays = found.map(|k| replayed[k].0);
    }
    Ok((front, steps))
}

/// Computes the optimum of the results folder `dir` and adds it: `optimum.parquet`,
/// `optimum.csv`, the tabular learners' replays in `front.parquet` / `front.csv`, the manifest
/// (its `[optimum]` settings and the cost), and the tables that read them (every derived table
/// when the folder holds its training records, else those the front, oracle and optimum records
/// give: `hypervolume.csv`, `yardstick.csv` and their figure). Rows of the folder's own
/// `optimum.parquet` whose search settings are the requested ones are kept, not searched again.
pub fn add_optimum(dir: &Path, options: &OptimumOptions) -> Result<OptimumSummary> {
    let manifest_path = dir.join("manifest.json");
    let mut manifest = files::read_manifest(dir)?;
    let config = folder_config(&manifest_path, &manifest, &options.overrides)?;
    if let Some(from) = &config.optimum.from {
        return Err(refuse(
            manifest_path,
            format!(
                "its optimum is borrowed (optimum.from = {:?}): it is searched in that folder, not here",
                from.display()
            ),
        ));
    }
    let earlier = folder_config(&manifest_path, &manifest, &[])?.optimum;
    let folder_optimum = read_optional_optimum(&dir.join("optimum.parquet"))?.unwrap_or_default();
    // what the folder's earlier replays cost: its optimum's steps beyond its rows' (they are kept,
    // as the front rows they filled are)
    let earlier_replay_steps = manifest.info.physics.as_ref().map_or(0, |p| {
        p.optimum_physics_steps
            .saturating_sub(folder_optimum.iter().map(|r| r.physics_steps).sum())
    });
    let known: Vec<OptimumRecord> = if earlier.same_sequence_search(&config.optimum) {
        folder_optimum
            .into_iter()
            .filter(|r| {
                r.policy == OptimumPolicy::Sequence
                    || earlier.table_passes == config.optimum.table_passes
            })
            .collect()
    } else {
        Vec::new()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(super::threads(options.threads)?)
        .build()
        .map_err(|err| Error::io("rayon thread pool", std::io::Error::other(err.to_string())))?;
    let factory = pool.install(|| folder_environment(&manifest_path, &manifest, &config))?;
    let started = Instant::now();
    let experiment = Experiment::new(&config, factory.clone());
    let optimum = pool.install(|| {
        experiment.optimum(&known, &|record, wall_s| {
            eprintln!("{}", report::optimum_line(record, wall_s));
        })
    })?;
    let (front, replay_steps) = if config.optimum.enabled {
        pool.install(|| replay_tables(dir, &manifest, &config, &factory))?
    } else {
        (
            read_front(&dir.join("front.parquet"), &manifest.records)?,
            0,
        )
    };
    let wall_s = started.elapsed().as_secs_f64();
    manifest.config = serde_json::to_value(&config)?;
    if let Some(physics) = manifest.info.physics.take() {
        let steps = optimum.iter().map(|r| r.physics_steps).sum::<u64>()
            + earlier_replay_steps
            + replay_steps;
        manifest.info.physics = Some(physics.with_optimum(steps));
    }
    // rows kept from the folder cost what the folder's manifest says they cost
    let kept_wall_s = if known.is_empty() {
        0.0
    } else {
        manifest.info.optimum_wall_s.unwrap_or(0.0)
    };
    manifest.info.optimum_wall_s = Some(kept_wall_s + wall_s);
    let mut output: Vec<OutputFile> =
        OutputFile::parquet_and_csv("optimum", &mut optimum_frame(&optimum)?)?.into();
    output.push(files::optimum_poses_file(&optimum)?);
    output.extend(OutputFile::parquet_and_csv(
        "front",
        &mut front_frame(&front, &manifest.records)?,
    )?);
    output.push(files::manifest_file(&manifest)?);
    let derived = report::derive_available(dir, &manifest, &optimum, &front)?;
    let rewritten = derived.iter().map(|f| f.name.clone()).collect();
    output.extend(derived);
    files::write_files(dir, &output)?;
    Ok(OptimumSummary {
        optimum,
        wall_s,
        rewritten,
    })
}
