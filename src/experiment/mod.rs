//! Experiments: config -> calibration -> parallel runner -> records, handed to the report.

pub mod calibration;
pub mod config;
pub mod constant;
pub mod converge;
pub mod estimate;
pub mod partial;
pub mod runner;

use crate::error::{Error, Result};
use crate::records::RunRecords;
use crate::report::{self, files, OutputFile};
use calibration::ActionSummary;
use config::ExperimentConfig;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use partial::Partial;
use polars::prelude::DataFrame;
use runner::Task;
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
    /// Continue an interrupted run of the same resolved config.
    pub resume: bool,
    /// Run only shard `(index, count)` of the tasks into a partial folder.
    pub shard: Option<(usize, usize)>,
}

/// The most worker threads a run accepts (more than this many cores is a typo, not a machine).
pub const MAX_THREADS: usize = 256;

/// What a finished run reports.
pub struct RunSummary {
    /// The results folder (a shard: its partial folder).
    pub out_dir: PathBuf,
    /// Table 4, as written (none for a shard).
    pub table4: Option<DataFrame>,
    /// Wall time of the whole run, seconds.
    pub wall_s: f64,
    /// Threads used.
    pub threads: usize,
    /// Tasks computed by this process, and tasks found finished (resumed).
    pub tasks_run: usize,
    /// Tasks a resumed run found finished.
    pub tasks_resumed: usize,
}

pub(crate) fn threads(requested: Option<usize>) -> Result<usize> {
    match requested {
        Some(n) if n == 0 || n > MAX_THREADS => Err(Error::InvalidValue {
            key: "--threads".into(),
            value: n.to_string(),
            reason: format!("must be in 1..={MAX_THREADS}"),
        }),
        Some(n) => Ok(n),
        None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
    }
}

/// Refuses an output location that is a file or a folder snakegait did not write (it is left
/// untouched); an empty folder, a results folder (replaced at the end) or, for a shard, a partial
/// folder are fine.
fn check_output(out_dir: &Path, shard: bool) -> Result<()> {
    let refuse = |message: &str| {
        Err(Error::Results {
            path: out_dir.to_path_buf(),
            message: message.into(),
        })
    };
    if !out_dir.exists() {
        return Ok(());
    }
    if !out_dir.is_dir() {
        return refuse(
            "exists and is not a folder; snakegait leaves it alone (choose another --out)",
        );
    }
    let empty = std::fs::read_dir(out_dir)
        .map_err(|err| Error::io(out_dir, err))?
        .next()
        .is_none();
    let results = report::ResultsFolder::is_results_folder(out_dir);
    let partial = out_dir.join("run.json").is_file();
    if !shard && results {
        let foreign = files::foreign_entries(out_dir)?;
        if !foreign.is_empty() {
            let shown: Vec<&str> = foreign.iter().take(5).map(String::as_str).collect();
            return Err(Error::Results {
                path: out_dir.to_path_buf(),
                message: format!(
                    "holds {} file(s) snakegait did not write ({}{}), which replacing the folder would delete; move them or choose another --out",
                    foreign.len(),
                    shown.join(", "),
                    if foreign.len() > shown.len() { ", ..." } else { "" }
                ),
            });
        }
    }
    if empty || (!shard && results) || (shard && partial) {
        Ok(())
    } else if shard {
        refuse("exists and is not a snakegait partial folder; snakegait leaves it alone (choose another --out)")
    } else {
        refuse("exists and is not a snakegait results folder (no manifest.json); snakegait leaves it alone (choose another --out)")
    }
}

/// What a run is, for `--resume` and `merge`: the resolved config and the shard.
fn identity(config: &ExperimentConfig, shard: Option<(usize, usize)>) -> serde_json::Value {
    serde_json::json!({
        "config": config,
        "shard": shard.map(|(index, count)| serde_json::json!({"index": index, "count": count})),
    })
}

fn progress_bar(show: bool, episodes: u64) -> ProgressBar {
    let progress = if show {
        ProgressBar::with_draw_target(Some(episodes), ProgressDrawTarget::stderr())
    } else {
        ProgressBar::hidden()
    };
    progress.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} episodes, ETA {eta}",
        )
        .expect("static template"),
    );
    progress
}

/// Runs the experiment in `config_path` and writes its results folder (or, with a shard, its
/// partial folder). The output location is checked and locked before any simulation; every
/// finished task is saved at once, so a killed run continues with `--resume`.
pub fn run(config_path: &Path, options: &RunOptions) -> Result<RunSummary> {
    let started = Instant::now();
    let config = ExperimentConfig::load(config_path, &options.overrides)?;
    let out_dir = options
        .out
        .clone()
        .unwrap_or_else(|| config.output_dir.join(&config.name));
    let threads = threads(options.threads)?;
    if let Some((index, count)) = options.shard {
        if count == 0 || index >= count {
            return Err(Error::InvalidValue {
                key: "--shard".into(),
                value: format!("{index}/{count}"),
                reason: "must be I/N with 0 <= I < N".into(),
            });
        }
    }
    partial::refuse_inside_partial(&out_dir)?;
    check_output(&out_dir, options.shard.is_some())?;
    let partial_dir = match options.shard {
        Some(_) => out_dir.clone(),
        None => partial::beside(&out_dir)?,
    };
    let partial = Partial::open(&partial_dir)?;
    partial.claim(&identity(&config, options.shard), options.resume)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|err| Error::io("rayon thread pool", std::io::Error::other(err.to_string())))?;
    let (experiment, summaries) = match pool.install(|| prepare(&config, config_path)) {
        Ok(prepared) => prepared,
        Err(err) => {
            // Nothing was computed: a fresh partial folder beside the results goes again (a
            // resumed one keeps its tasks; a shard's folder is the user's --out).
            if !options.resume && options.shard.is_none() {
                let _ = partial.remove();
            }
            return Err(err);
        }
    };
    if options.progress {
        eprintln!(
            "{}",
            estimate::Estimate::of(&config, experiment.model().timestep(), threads)
        );
    }
    let normalization = *experiment.normalization();
    let run = config.describe(normalization.joint_p_max_w)?;
    let all = runner::tasks(&config);
    let mine = match options.shard {
        Some((index, count)) => partial::shard_of(&all, index, count),
        None => all,
    };
    let finished = partial.finished(&run)?;
    let done_ids: Vec<&String> = finished.iter().map(|(id, _)| id).collect();
    let todo: Vec<Task> = mine
        .iter()
        .filter(|t| !done_ids.contains(&&t.id(&config)))
        .cloned()
        .collect();
    let progress = progress_bar(
        options.progress,
        todo.iter().map(|t| experiment.task_episodes(t)).sum(),
    );
    // Finished tasks are written by a thread of their own: polars' writer blocking inside a rayon
    // worker would let that worker steal a whole other task before the write completes.
    let (sender, receiver) = std::sync::mpsc::channel::<(String, RunRecords)>();
    let (computed, oracle, saved) = std::thread::scope(|scope| {
        let writer = scope.spawn(|| -> Result<()> {
            for (id, records) in receiver {
                partial.save_task(&id, &run, &records)?;
            }
            Ok(())
        });
        let computed = pool.install(|| -> Result<_> {
            let computed = experiment.run_tasks(&todo, &progress, &|task, records| {
                sender
                    .send((task.id(&config), records.clone()))
                    .map_err(|_| Error::Table("the task writer stopped".into()))
            })?;
            Ok((computed, experiment.oracle()?))
        });
        drop(sender);
        let saved = writer
            .join()
            .unwrap_or_else(|_| Err(Error::Table("the task writer panicked".into())));
        computed.map(|(c, o)| (c, o, saved))
    })?;
    saved?;
    progress.finish_and_clear();
    let (tasks_run, tasks_resumed) = (computed.len(), finished.len());
    let mut records = RunRecords {
        oracle,
        ..RunRecords::default()
    };
    for (_, r) in finished {
        records.extend(r);
    }
    for (_, r) in computed {
        records.extend(r);
    }
    records.sort();
    let calibration = calibration_json(&summaries, &normalization);
    let wall_s = started.elapsed().as_secs_f64();
    let model = experiment.model();
    let calibration_steps = (summaries.len()
        * config.calibration.slots
        * experiment.new_env()?.physics_steps_per_slot()) as u64;
    let info = serde_json::json!({
        "config_file": config_path.display().to_string(),
        "overrides": options.overrides,
        "calibration": calibration,
        "physics": {
            "timestep_s": model.timestep(),
            "integrator": model.integrator().name(),
            "physics_steps": experiment.physics_steps() + calibration_steps,
        },
    });
    if options.shard.is_some() {
        partial.save_oracle(&records)?;
        let path = partial.dir().join("info.json");
        report::write_atomically(&path, format!("{info:#}\n").as_bytes())?;
        return Ok(RunSummary {
            out_dir,
            table4: None,
            wall_s,
            threads,
            tasks_run,
            tasks_resumed,
        });
    }
    let manifest = manifest(&config, &info, threads, wall_s);
    let table4 = finish(&out_dir, partial, &config, &records, manifest)?;
    Ok(RunSummary {
        out_dir,
        table4: Some(table4),
        wall_s,
        threads,
        tasks_run,
        tasks_resumed,
    })
}

/// Derives every table, figure and the page, writes the results folder through the partial
/// folder's staging area, renames it into place (replacing an earlier results folder) and removes
/// the partial folder.
fn finish(
    out_dir: &Path,
    partial: Partial,
    config: &ExperimentConfig,
    records: &RunRecords,
    mut manifest: serde_json::Value,
) -> Result<DataFrame> {
    let normalization: crate::env::Normalization =
        serde_json::from_value(manifest["calibration"]["normalization"].clone())
            .map_err(|err| Error::Table(err.to_string()))?;
    let run = config.describe(normalization.joint_p_max_w)?;
    let settings = config.report.settings();
    manifest[report::MANIFEST_RECORDS] = serde_json::json!(run);
    manifest[report::MANIFEST_SETTINGS] = serde_json::json!(settings);
    let derived = report::derive(&run, &settings, records, &manifest)?;
    let mut output = report::record_files(&run, records)?;
    output.extend(derived.files);
    output.push(OutputFile::csv(
        "normalization",
        &mut calibration::normalization_frame(&normalization)?,
    )?);
    output.push(files::manifest_file(&manifest)?);
    files::write_folder(out_dir, &partial.staging(), &output)?;
    partial.remove()?;
    Ok(derived.table4)
}

/// `snakegait merge OUT PARTIAL...`: checks that the partial folders come from the same config and
/// shard count and hold every task exactly once, then writes the results folder `out`.
pub fn merge(out_dir: &Path, partials: &[PathBuf]) -> Result<RunSummary> {
    let started = Instant::now();
    let Some(first) = partials.first() else {
        return Err(Error::InvalidValue {
            key: "PARTIAL".into(),
            value: "none".into(),
            reason: "name the shards' partial folders".into(),
        });
    };
    let identity = Partial::identity_of(first)?;
    let config: ExperimentConfig =
        serde_json::from_value(identity["config"].clone()).map_err(|err| Error::Results {
            path: first.join("run.json"),
            message: err.to_string(),
        })?;
    let info_path = first.join("info.json");
    let mut info = shard_info(first)?;
    let normalization: crate::env::Normalization =
        serde_json::from_value(info["calibration"]["normalization"].clone()).map_err(|err| {
            Error::Results {
                path: info_path.clone(),
                message: err.to_string(),
            }
        })?;
    let run = config.describe(normalization.joint_p_max_w)?;
    if let Some(name) = run.first_bad_name() {
        return Err(Error::Results {
            path: first.join("run.json"),
            message: format!("name {name:?} {}", crate::records::IDENTIFIER_RULE),
        });
    }
    let expected = partial::ids(&runner::tasks(&config), &config);
    let mut seen: Vec<(String, PathBuf)> = Vec::new();
    let mut records = Partial::oracle_in(first)?;
    let mut physics_steps = 0;
    for dir in partials {
        let other = Partial::identity_of(dir)?;
        if other["config"] != identity["config"]
            || other["shard"]["count"] != identity["shard"]["count"]
        {
            let mut keys = partial::differing_keys(&identity, &other);
            keys.retain(|k| k != "shard" || other["shard"]["count"] != identity["shard"]["count"]);
            return Err(Error::Results {
                path: dir.clone(),
                message: format!(
                    "comes from a different run than {} ({} differ)",
                    first.display(),
                    keys.join(", ")
                ),
            });
        }
        let other_info = shard_info(dir)?;
        for key in ["calibration", "physics.timestep_s", "physics.integrator"] {
            let pointer = format!("/{}", key.replace('.', "/"));
            if other_info.pointer(&pointer) != info.pointer(&pointer) {
                return Err(Error::Results {
                    path: dir.join("info.json"),
                    message: format!(
                        "its {key} differs from {}'s (a shard of another model or build)",
                        first.display()
                    ),
                });
            }
        }
        physics_steps += other_info["physics"]["physics_steps"]
            .as_u64()
            .ok_or_else(|| Error::Results {
                path: dir.join("info.json"),
                message: "key 'physics.physics_steps' is not a count".into(),
            })?;
        if Partial::oracle_in(dir)?.oracle != records.oracle {
            return Err(Error::Results {
                path: dir.join(partial::ORACLE),
                message: format!("differs from {}'s oracle", first.display()),
            });
        }
        for (id, task) in Partial::tasks_in(dir, &run)? {
            if let Some((_, earlier)) = seen.iter().find(|(seen_id, _)| *seen_id == id) {
                return Err(Error::Results {
                    path: dir.clone(),
                    message: format!("task {id} is also in {}", earlier.display()),
                });
            }
            seen.push((id, dir.clone()));
            records.extend(task);
        }
    }
    let found: Vec<String> = seen.into_iter().map(|(id, _)| id).collect();
    let (missing, foreign) = partial::missing_and_foreign(&expected, &found);
    if let Some(id) = foreign.first() {
        return Err(Error::Results {
            path: first.clone(),
            message: format!("task {id} does not belong to this config"),
        });
    }
    if !missing.is_empty() {
        return Err(Error::Results {
            path: out_dir.to_path_buf(),
            message: format!(
                "the partial folders miss {} task(s), e.g. {} (a shard missing or unfinished)",
                missing.len(),
                missing[0]
            ),
        });
    }
    records.sort();
    partial::refuse_inside_partial(out_dir)?;
    check_output(out_dir, false)?;
    let partial = Partial::open(&partial::beside(out_dir)?)?;
    partial.claim(&identity, false)?;
    info["physics"]["physics_steps"] = serde_json::json!(physics_steps);
    info["merged_from"] = serde_json::json!(partials
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>());
    let wall_s = started.elapsed().as_secs_f64();
    let manifest = manifest(&config, &info, 0, wall_s);
    let table4 = finish(out_dir, partial, &config, &records, manifest)?;
    Ok(RunSummary {
        out_dir: out_dir.to_path_buf(),
        table4: Some(table4),
        wall_s,
        threads: 0,
        tasks_run: 0,
        tasks_resumed: found.len(),
    })
}

/// A finished shard's `info.json` (calibration, physics), read as a regular file.
fn shard_info(dir: &Path) -> Result<serde_json::Value> {
    let path = dir.join("info.json");
    if std::fs::symlink_metadata(&path).is_err() {
        return Err(Error::Results {
            path: dir.to_path_buf(),
            message: "the shard has not finished (no info.json)".into(),
        });
    }
    let text = crate::records::io::read_regular_to_string(&path)?;
    serde_json::from_str(&text).map_err(|err| Error::Results {
        path,
        message: crate::error::one_line(&err.to_string()),
    })
}

/// Loads the config's model, refuses a run its start-up estimate says cannot fit, calibrates the eq. (14) bounds and binds both into an experiment;
/// also returns the calibration's per-action summaries (for the manifest).
pub fn prepare<'a>(
    config: &'a ExperimentConfig,
    config_path: &Path,
) -> Result<(runner::Experiment<'a>, Vec<ActionSummary>)> {
    let model = config.load_model(config_path)?;
    estimate::Estimate::of(config, model.timestep(), rayon::current_num_threads())
        .check(estimate::machine_memory_bytes())
        .map_err(|err| err.in_config(config_path))?;
    let (summaries, normalization) = calibration::calibrate(config, config_path, &model)?;
    Ok((
        runner::Experiment::new(config, model, normalization)?,
        summaries,
    ))
}

/// The calibration's per-action means and the bounds in use, for the manifest.
fn calibration_json(
    summaries: &[ActionSummary],
    normalization: &crate::env::Normalization,
) -> serde_json::Value {
    let actions: Vec<serde_json::Value> = summaries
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
    serde_json::json!({"actions": actions, "normalization": normalization})
}

/// `manifest.json`: `info` (config file, overrides, calibration; `merged_from` for a merge) with
/// the resolved config, versions, threads, wall time and git commit.
fn manifest(
    config: &ExperimentConfig,
    info: &serde_json::Value,
    threads: usize,
    wall_s: f64,
) -> serde_json::Value {
    let git_commit = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|out| out.status.success())
        .map(|out| String::from_utf8_lossy(&out.stdout).trim().to_string());
    let mut manifest = info.clone();
    manifest["config"] = serde_json::json!(config);
    manifest["versions"] = serde_json::json!({
        "snakegait": env!("CARGO_PKG_VERSION"),
        "mujoco": crate::mujoco::version_string(),
    });
    manifest["threads"] = serde_json::json!(threads);
    manifest["wall_time_s"] = serde_json::json!(wall_s);
    manifest["git_commit"] = serde_json::json!(git_commit);
    manifest
}
