//! A run from config to results folder, and `merge`: output checks, the partial folder, the
//! parallel runner, the manifest and the report (the `report` feature).

use super::calibration::{self, ActionSummary};
use super::clips;
use super::config::ExperimentConfig;
use super::partial::{self, MergeInput, Partial};
use super::runner::{self, Task, TaskRecords};
use super::{prepare_announcing, threads};
use crate::env::Normalization;
use crate::error::{Context, Error, Result};
use crate::records::io::frame;
use crate::records::manifest::{
    CalibratedAction, Calibration, Manifest, PhysicsInfo, RunInfo, Versions, BUILD_COMMIT,
};
use crate::records::store::{self as files, OutputFile, ResultsFolder};
use crate::records::{Method, RunRecords};
use crate::report;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use polars::prelude::{Column, DataFrame};
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What a finished merge reports.
pub struct MergeSummary {
    /// The merged results folder.
    pub out_dir: PathBuf,
    /// Table 4, as written.
    pub table4: DataFrame,
    /// Wall time of the merge, seconds.
    pub wall_s: f64,
    /// Tasks taken from the inputs.
    pub tasks_taken: usize,
    /// Tasks of the inputs that the merged config does not have, hence left out.
    pub tasks_dropped: usize,
}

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
    /// Render the clips `[render]` asks for at the end (`--no-render`: false).
    pub render: bool,
}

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
    /// Tasks computed by this process.
    pub tasks_run: usize,
    /// Tasks a resumed run found finished.
    pub tasks_resumed: usize,
    /// Finished tasks found but no longer in the config, hence left out.
    pub tasks_dropped: usize,
}
/// Refuses an output location that is a link, a file or a folder snakegait did not write (it is
/// left untouched); an empty folder, a results folder (replaced at the end) or, for a shard, the
/// partial folder of the same shard of the same run are fine.
fn check_output(out_dir: &Path, shard: Option<&partial::RunIdentity>) -> Result<()> {
    let refuse = |message: &str| {
        Err(Error::Results {
            path: out_dir.to_path_buf(),
            message: message.into(),
        })
    };
    let Ok(meta) = std::fs::symlink_metadata(out_dir) else {
        return Ok(());
    };
    if meta.file_type().is_symlink() {
        // a results folder is replaced as a whole, so the link would become a folder, and a
        // dangling one would fail only after the whole run
        return refuse(
            "is a symbolic link; snakegait leaves it alone (give the folder it points to as --out)",
        );
    }
    if !meta.is_dir() {
        return refuse(
            "exists and is not a folder; snakegait leaves it alone (choose another --out)",
        );
    }
    let empty = std::fs::read_dir(out_dir)
        .map_err(|err| Error::io(out_dir, err))?
        .next()
        .is_none();
    if empty {
        return Ok(());
    }
    match shard {
        Some(identity) => partial::refuse_other_shard(out_dir, identity),
        None if ResultsFolder::is_results_folder(out_dir) => still_ours(out_dir),
        None => refuse("exists and is not a snakegait results folder (no manifest.json); snakegait leaves it alone (choose another --out)"),
    }
}

/// Refuses a results folder holding anything snakegait did not write: replacing it would
/// delete those files. Checked at the start and again immediately before the swap, so files a
/// user adds during a run are kept too.
fn still_ours(out_dir: &Path) -> Result<()> {
    let foreign = files::foreign_entries(out_dir)?;
    if foreign.is_empty() {
        return Ok(());
    }
    Err(Error::Results {
        path: out_dir.to_path_buf(),
        message: format!(
            "{}, which replacing the folder would delete; move them or choose another --out",
            files::foreign_files_held(&foreign)
        ),
    })
}

/// What a run is, for `--resume` and `merge`: the resolved config, the shard, the model file and
/// the model compiled from it and its includes.
fn identity(
    config: &ExperimentConfig,
    shard: Option<(usize, usize)>,
) -> Result<partial::RunIdentity> {
    let (file, compiled, modules) = model_fingerprints(&config.model)?;
    Ok(partial::RunIdentity {
        config: config.clone(),
        shard: shard.map(|(index, count)| partial::Shard { index, count }),
        model_fnv1a: file,
        model_compiled_fnv1a: Some(compiled),
        modules,
    })
}

/// FNV-1a (hex) of model file `path`'s bytes and of the binary model MuJoCo compiles from it
/// (with every file it includes), and the modules of its snake.
pub(crate) fn model_fingerprints(path: &Path) -> Result<(String, String, usize)> {
    // compiled first: it refuses a file, or an include, that is not a regular file
    let model = crate::mujoco::Model::from_xml(path)?;
    let modules = crate::env::SnakeLayout::resolve(&model)?.modules();
    let bytes = std::fs::read(path).map_err(|err| Error::io(path, err))?;
    let hex = |bytes: &[u8]| format!("{:016x}", crate::math::fnv1a(bytes));
    Ok((hex(&bytes), hex(&model.binary()?), modules))
}

/// How a file or folder is named in a results folder's provenance (`config_file`,
/// `merged_from`): relative to the repository holding it (the nearest folder above it with a
/// `.git`), so a committed results folder names no path of the machine it was made on; as given
/// when no repository holds it (tested through a run given the config by its absolute path).
fn recorded_path(path: &Path) -> String {
    let Ok(canonical) = path.canonicalize() else {
        return path.display().to_string();
    };
    canonical
        .ancestors()
        .skip(1)
        .find(|dir| dir.join(".git").exists())
        .and_then(|root| canonical.strip_prefix(root).ok())
        .map_or_else(|| path.display().to_string(), |p| p.display().to_string())
}

/// FNV-1a (hex) of the config file's bytes, beside its name in the manifest: the same name
/// may hold another config later.
fn config_fingerprint(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|err| Error::io(path, err))?;
    Ok(format!("{:016x}", crate::math::fnv1a(&bytes)))
}

/// Task ids for a message: every id up to eight, else the first eight and a count.
fn task_list(ids: &[&String]) -> String {
    let shown: Vec<&str> = ids.iter().take(8).map(|s| s.as_str()).collect();
    match ids.len() {
        0 => "none".into(),
        n if n <= 8 => shown.join(", "),
        n => format!("{}, and {} more", shown.join(", "), n - 8),
    }
}

/// A progress bar on stderr counting `unit` up to `length` (hidden unless `show`).
pub(crate) fn progress_bar(show: bool, length: u64, unit: &str) -> ProgressBar {
    let progress = if show {
        ProgressBar::with_draw_target(Some(length), ProgressDrawTarget::stderr())
    } else {
        ProgressBar::hidden()
    };
    progress.set_style(
        ProgressStyle::with_template(&format!(
            "{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {unit}, ETA {{eta}}"
        ))
        .expect("a template of literal keys"),
    );
    progress
}

/// Runs the experiment in `config_path` and writes its results folder (or, with a shard, its
/// partial folder). The output location is checked and locked before any simulation; every
/// finished task is saved at once, so a killed run continues with `--resume`. The stages:
/// claim the folder, prepare (calibration, the optimum), plan (which tasks are finished and
/// which remain), execute (the tasks and the oracle), then write the results.
pub fn run(config_path: &Path, options: &RunOptions) -> Result<RunSummary> {
    let started = Instant::now();
    let mut config = ExperimentConfig::load(config_path, &options.overrides)?;
    let borrowed = super::borrow::borrow(&mut config, config_path)
        .map_err(|err| super::config::overrides::attribute(err, config_path, &options.overrides))?;
    let claimed = claim_folder(&config, options)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(claimed.threads)
        .build()
        .map_err(|err| Error::io("rayon thread pool", std::io::Error::other(err.to_string())))?;
    let show = options.progress;
    let calibrated = pool.install(|| {
        prepare_announcing(&config, config_path, |estimate| {
            if show {
                eprintln!("{estimate}");
            }
        })
    });
    let (experiment, summaries) = match calibrated {
        Ok(calibrated) => calibrated,
        Err(err) => {
            // Nothing was computed: a fresh partial folder beside the results goes again (a
            // resumed one keeps its tasks; a shard's folder is the user's --out).
            if !options.resume && options.shard.is_none() {
                let _ = claimed.partial.remove();
            }
            return Err(err);
        }
    };
    let (optimum, optimum_wall_s) = match borrowed {
        Some(records) => {
            claimed.partial.save_optimum(&records)?;
            (records, None)
        }
        None => optimum_once(&experiment, &claimed.partial, options, &pool)?,
    };
    let prepared = Prepared {
        experiment,
        summaries,
        optimum,
        optimum_wall_s,
    };
    let plan = plan_tasks(&config, options, &claimed.partial, &prepared.experiment)?;
    let executed = execute(
        &prepared.experiment,
        &claimed.partial,
        &plan,
        &pool,
        options,
    )?;
    let input = RunInput {
        config_path,
        options,
        config: &config,
        started,
    };
    write_results(&input, claimed, prepared, plan, executed)
}

/// What a run was asked: the config (its file and as loaded), the options, its start.
struct RunInput<'a> {
    config_path: &'a Path,
    options: &'a RunOptions,
    config: &'a ExperimentConfig,
    started: Instant,
}

/// The output folder a run has claimed: checked, locked and holding this run's identity.
struct Claimed {
    out_dir: PathBuf,
    partial: Partial,
    identity: partial::RunIdentity,
    threads: usize,
}

/// Checks the output location, locks its partial folder and records the run's identity there
/// (adopting a finished results folder's records when `--resume` extends it).
fn claim_folder(config: &ExperimentConfig, options: &RunOptions) -> Result<Claimed> {
    let out_dir = options
        .out
        .clone()
        .unwrap_or_else(|| config.output_dir.join(&config.name));
    let threads = threads(options.threads)?;
    if let Some((index, count)) = options.shard {
        if count == 0 || index >= count {
            return Err(crate::invalid!(
                "--shard",
                format!("{index}/{count}"),
                "must be I/N with 0 <= I < N"
            ));
        }
    }
    partial::refuse_inside_partial(&out_dir)?;
    let identity = identity(config, options.shard)?;
    check_output(&out_dir, options.shard.map(|_| &identity))?;
    let partial_dir = match options.shard {
        Some(_) => out_dir.clone(),
        None => partial::beside(&out_dir)?,
    };
    let partial = Partial::open(&partial_dir)?;
    let extending = options.resume
        && options.shard.is_none()
        && !partial.has_identity()
        && ResultsFolder::is_results_folder(&out_dir);
    // extending a finished run: its records become the finished tasks, in a partial folder that
    // goes again if the new config is refused (the results folder is never touched then)
    let claimed = if extending {
        ResultsFolder::read(&out_dir)
            .and_then(|results| partial.adopt(&out_dir, &results))
            .and_then(|()| partial.claim(&identity, true))
    } else {
        partial.claim(&identity, options.resume)
    };
    if let Err(err) = claimed {
        if extending {
            let _ = partial.remove();
        }
        return Err(err);
    }
    Ok(Claimed {
        out_dir,
        partial,
        identity,
        threads,
    })
}

/// A run's set-up: the experiment (model, calibration), the calibrated actions and the optimum.
struct Prepared<'a> {
    experiment: runner::Experiment<'a>,
    summaries: Vec<ActionSummary>,
    optimum: Vec<crate::records::OptimumRecord>,
    /// Wall time of the optimum's search, when this process computed it.
    optimum_wall_s: Option<f64>,
}

/// The optimum, computed once per run (by shard 0 for every shard) and saved at once so that a
/// resumed run reuses it, with the wall time of its search when this process computed it.
fn optimum_once(
    experiment: &runner::Experiment<'_>,
    partial: &Partial,
    options: &RunOptions,
    pool: &rayon::ThreadPool,
) -> Result<(Vec<crate::records::OptimumRecord>, Option<f64>)> {
    if let Some(saved) = partial.saved_optimum()? {
        return Ok((saved, None));
    }
    if options.shard.is_some_and(|(index, _)| index > 0) {
        return Ok((Vec::new(), None));
    }
    let started = Instant::now();
    let show = options.progress;
    let optimum = pool.install(|| {
        experiment.optimum(&[], &|record, wall_s| {
            if show {
                eprintln!("{}", report::optimum_line(record, wall_s));
            }
        })
    })?;
    partial.save_optimum(&optimum)?;
    let wall_s = (!optimum.is_empty()).then(|| started.elapsed().as_secs_f64());
    Ok((optimum, wall_s))
}

/// Which of this process's tasks are finished (reused) and which remain.
struct Plan {
    run: crate::records::RunDescription,
    finished: Vec<(String, TaskRecords)>,
    todo: Vec<Task>,
    /// Finished tasks found but no longer in the config.
    tasks_dropped: usize,
}

/// This process's tasks (a shard's share), matched by id against the partial folder's finished
/// ones: a finished task of a method or seed the config no longer has is dropped.
fn plan_tasks(
    config: &ExperimentConfig,
    options: &RunOptions,
    partial: &Partial,
    experiment: &runner::Experiment<'_>,
) -> Result<Plan> {
    let run = config.describe(
        experiment.normalization().joint_p_max_w,
        experiment.spaces().modules,
    )?;
    let all = runner::tasks(config);
    let mine = match options.shard {
        Some((index, count)) => partial::shard_of(&all, index, count),
        None => all,
    };
    let mine_ids: std::collections::HashSet<&str> = mine.iter().map(Task::id).collect();
    let mut finished = partial.finished(&run)?;
    let found = finished.len();
    finished.retain(|(id, _)| mine_ids.contains(id.as_str()));
    let tasks_dropped = found - finished.len();
    let done_ids: Vec<&String> = finished.iter().map(|(id, _)| id).collect();
    let done: std::collections::HashSet<&str> = done_ids.iter().map(|id| id.as_str()).collect();
    let todo: Vec<Task> = mine
        .iter()
        .filter(|t| !done.contains(t.id()))
        .cloned()
        .collect();
    if options.progress && !finished.is_empty() {
        let todo_ids: Vec<String> = todo.iter().map(|t| t.id().to_string()).collect();
        eprintln!(
            "resuming: {} finished task(s) reused ({}), {} to compute ({})",
            finished.len(),
            task_list(&done_ids),
            todo_ids.len(),
            task_list(&todo_ids.iter().collect::<Vec<_>>())
        );
    }
    Ok(Plan {
        run,
        finished,
        todo,
        tasks_dropped,
    })
}

/// What the tasks and the oracle computed.
struct Executed {
    computed: Vec<(Task, TaskRecords)>,
    oracle: Vec<crate::records::OracleRecord>,
    oracle_steps: u64,
}

/// Runs the remaining tasks on the pool, each saved as it finishes, then the oracle. Finished
/// tasks are written by a thread of their own: polars' writer blocking inside a rayon worker
/// would let that worker steal a whole other task before the write completes.
fn execute(
    experiment: &runner::Experiment<'_>,
    partial: &Partial,
    plan: &Plan,
    pool: &rayon::ThreadPool,
    options: &RunOptions,
) -> Result<Executed> {
    let progress = progress_bar(
        options.progress,
        plan.todo.iter().map(|t| experiment.task_episodes(t)).sum(),
        "episodes",
    );
    let (sender, receiver) = std::sync::mpsc::channel::<(String, TaskRecords)>();
    // a bar drawn nowhere (a batch job's log, a Slurm output file) leaves a line per task instead
    let log_tasks = options.progress && !std::io::stderr().is_terminal();
    let started = Instant::now();
    let (computed, (oracle, oracle_steps)) = std::thread::scope(|scope| {
        let writer = scope.spawn(|| -> Result<()> {
            for (done, (id, task)) in receiver.into_iter().enumerate() {
                partial
                    .save_task(&id, &plan.run, &task)
                    .context(|| format!("saving finished task {id}"))?;
                if log_tasks {
                    eprintln!(
                        "task {id} finished and saved ({} of {} to compute, {:.0} s)",
                        done + 1,
                        plan.todo.len(),
                        started.elapsed().as_secs_f64()
                    );
                }
            }
            Ok(())
        });
        let computed = pool.install(|| -> Result<_> {
            let computed = experiment.run_tasks(&plan.todo, &progress, &|task, records| {
                sender
                    .send((task.id().to_string(), records.clone()))
                    .map_err(|_| Error::WorkerStopped("task writer"))
            })?;
            Ok((computed, experiment.oracle()?))
        });
        drop(sender);
        let saved = writer
            .join()
            .unwrap_or(Err(Error::WorkerStopped("task writer")));
        // a failed save stops the tasks (their records have nowhere to go): its error, which
        // names the file and the cause (a full disk, say), is the one to report
        saved.and(computed)
    })?;
    progress.finish_and_clear();
    Ok(Executed {
        computed,
        oracle,
        oracle_steps,
    })
}

/// Gathers every task's records with the oracle and the optimum, and writes the results folder
/// (a shard: its oracle and `info.json` into its partial folder).
fn write_results(
    input: &RunInput<'_>,
    claimed: Claimed,
    prepared: Prepared<'_>,
    plan: Plan,
    executed: Executed,
) -> Result<RunSummary> {
    let RunInput {
        config_path,
        options,
        config,
        started,
    } = *input;
    let Claimed {
        out_dir,
        partial,
        identity,
        threads,
    } = claimed;
    let (tasks_run, tasks_resumed) = (executed.computed.len(), plan.finished.len());
    let experiment = &prepared.experiment;
    // a borrowed optimum's searches are its folder's cost, not this run's
    let optimum_steps = match config.optimum.from {
        Some(_) => 0,
        None => prepared.optimum.iter().map(|r| r.physics_steps).sum(),
    };
    let mut records = RunRecords {
        oracle: executed.oracle,
        optimum: prepared.optimum,
        ..RunRecords::default()
    };
    let computed = (executed.computed.into_iter()).map(|(t, r)| (t.id().to_string(), r));
    let task_physics_steps = gather(&mut records, plan.finished.into_iter().chain(computed));
    records.sort();
    let wall_s = started.elapsed().as_secs_f64();
    let model = experiment.model();
    let calibration_steps = (prepared.summaries.len()
        * config.calibration.slots
        * experiment.new_env()?.physics_steps_per_slot()) as u64;
    let info = RunInfo {
        config_file: recorded_path(config_path),
        config_fnv1a: Some(config_fingerprint(config_path)?),
        overrides: options.overrides.clone(),
        calibration: calibration_info(&prepared.summaries, experiment.normalization()),
        physics: Some(
            PhysicsInfo::new(
                model.timestep(),
                model.integrator().name().to_string(),
                executed.oracle_steps + calibration_steps,
                task_physics_steps,
            )
            .with_optimum(optimum_steps),
        ),
        model_fnv1a: Some(identity.model_fnv1a.clone()),
        model_compiled_fnv1a: identity.model_compiled_fnv1a.clone(),
        merged_from: None,
        optimum_wall_s: prepared.optimum_wall_s,
    };
    let table4 = if options.shard.is_some() {
        partial.save_oracle(&records)?;
        partial.write("info.json", format!("{}\n", to_json(&info)?).as_bytes())?;
        None
    } else {
        let manifest = manifest(config, info, identity.modules, threads, wall_s)?;
        let rendering = Rendering {
            wanted: options.render,
            progress: options.progress,
        };
        let (manifest, clips) =
            rendering.clips(manifest, config, || Ok(model.clone()), &records, &out_dir)?;
        Some(finish(&out_dir, partial, &records, &manifest, clips)?)
    };
    Ok(RunSummary {
        out_dir,
        table4,
        wall_s,
        threads,
        tasks_run,
        tasks_resumed,
        tasks_dropped: plan.tasks_dropped,
    })
}

/// Whether a finished run renders its clips, and shows their progress.
struct Rendering {
    /// Not turned off by `--no-render`.
    wanted: bool,
    /// Draw a progress bar.
    progress: bool,
}

impl Rendering {
    /// The clips of `[render]` for a finished run's `records` (none when turned off) and the
    /// manifest that records them; `model` loads the run's model when there are clips to
    /// render. A run whose clips cannot be rendered gets a warning and a manifest that says why
    /// (`clips::run_clips`).
    fn clips(
        &self,
        manifest: Manifest,
        config: &ExperimentConfig,
        model: impl FnOnce() -> Result<std::sync::Arc<crate::mujoco::Model>>,
        records: &RunRecords,
        out_dir: &Path,
    ) -> Result<(Manifest, Vec<OutputFile>)> {
        if !(self.wanted && config.render.clips) {
            return Ok((manifest, Vec::new()));
        }
        let model = model()?;
        let source = clips::RunSource {
            config,
            model: &model,
            run: &manifest.records,
            diagnostics: &records.diagnostics,
            diagnostics_path: out_dir.join("diagnostics.parquet"),
        };
        let (files, rendered) = clips::run_clips(&source, &clips::frames_bar(self.progress));
        let manifest = Manifest {
            clips: Some(rendered),
            ..manifest
        };
        Ok((manifest, files))
    }
}

/// Derives every table, figure and the page, writes the results folder (with `clips`, the
/// rendered clips) through the partial folder's staging area, renames it into place (replacing
/// an earlier results folder) and removes the partial folder.
fn finish(
    out_dir: &Path,
    partial: Partial,
    records: &RunRecords,
    manifest: &Manifest,
    clips: Vec<OutputFile>,
) -> Result<DataFrame> {
    let derived = report::derive(records, manifest)?;
    let mut output = files::record_files(&manifest.records, records)?;
    output.extend(derived.files);
    output.extend(clips);
    output.push(OutputFile::csv(
        "normalization",
        &mut normalization_frame(&manifest.info.calibration.normalization)?,
    )?);
    output.push(files::manifest_file(manifest)?);
    let staging = partial.staging();
    files::write_folder(out_dir, &staging, &output, |dir| {
        still_ours(dir).map_err(|err| match err {
            Error::Results { path, message } => Error::Results {
                path,
                message: format!(
                    "{message}: files were added during the run, so it is left as it is; the new results are in {}",
                    staging.display()
                ),
            },
            other => other,
        })
    })?;
    partial.remove()?;
    Ok(derived.table4)
}

/// Moves the finished `tasks`' records into `records` and returns their physics step counts by
/// task id (tasks saved before the counts were recorded have none).
fn gather(
    records: &mut RunRecords,
    tasks: impl IntoIterator<Item = (String, TaskRecords)>,
) -> BTreeMap<String, u64> {
    let mut task_physics_steps = BTreeMap::new();
    for (id, task) in tasks {
        if let Some(steps) = task.physics_steps {
            task_physics_steps.insert(id, steps);
        }
        records.extend(task.records);
    }
    task_physics_steps
}

/// Pretty JSON of a manifest part.
fn to_json(value: &impl serde::Serialize) -> Result<String> {
    Ok(serde_json::to_string_pretty(value)?)
}

/// The config `merge` writes when its inputs come from different configs (`--config`, `--set`).
#[derive(Debug, Clone, Default)]
pub struct MergeTarget {
    /// The config file.
    pub config_file: PathBuf,
    /// `--set KEY=VALUE` overrides.
    pub overrides: Vec<String>,
}

/// `snakegait merge OUT INPUT...`: joins finished shards' partial folders into the results folder
/// `out_dir`. Without `target`, every input must come from the same config and shard count. With
/// it, an input may also be a finished results folder and may differ from the target config as
/// `--resume` allows (methods, seeds, the report's own settings but `oracle_starts`, which the
/// inputs' oracle was computed with, and the sections of methods the two do not share); its
/// tasks no longer in the target are dropped, and a task found twice is taken once if both copies
/// hold the same records. Without a target every task must be found exactly once; either way
/// every task of the merged config must be found, and every input's calibration, physics and
/// oracle must equal the first's.
pub fn merge(
    out_dir: &Path,
    inputs: &[PathBuf],
    target: Option<&MergeTarget>,
    render: bool,
) -> Result<MergeSummary> {
    let mode = match target {
        Some(target) => MergeMode::Joined(target),
        None => MergeMode::Shards,
    };
    let started = Instant::now();
    let Some(first_dir) = inputs.first() else {
        return Err(crate::invalid!(
            "INPUT",
            "none",
            "name the shards' partial folders"
        ));
    };
    // Nothing it reads or replaces changes under it: a run or a `report` of an input or of
    // the output waits for the merge (the output may be one of the inputs).
    partial::refuse_inside_partial(out_dir)?;
    let out_lock = partial::lock_folder(out_dir)?;
    // each folder locked once (an input named twice is refused below, naming its tasks)
    let mut locked: Vec<PathBuf> = out_lock
        .iter()
        .filter_map(|_| out_dir.canonicalize().ok())
        .collect();
    let mut held = Vec::new();
    for dir in inputs {
        let canonical = dir.canonicalize().unwrap_or_else(|_| dir.clone());
        if !locked.contains(&canonical) {
            held.push(partial::lock_folder(dir)?);
            locked.push(canonical);
        }
    }
    let first = MergeInput::open(first_dir)?;
    let merged = mode.merged(&first)?;
    let config = &merged.identity.config;
    let run = config.describe(
        first.info.calibration.normalization.joint_p_max_w,
        merged.identity.modules,
    )?;
    run.validate().map_err(|err| Error::Results {
        path: mode.config_path(&first),
        message: err.to_string(),
    })?;
    let expected = partial::ids(&runner::tasks(config));
    let (oracle, _) = first.oracle()?;
    let mut records = RunRecords {
        oracle,
        ..RunRecords::default()
    };
    let mut seen: Vec<(String, PathBuf, TaskRecords)> = Vec::new();
    let mut seen_at: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    let mut dropped = 0;
    for (index, dir) in inputs.iter().enumerate() {
        let opened;
        let input = if index == 0 {
            &first
        } else {
            opened = MergeInput::open(dir)?;
            &opened
        };
        let refused = match mode {
            MergeMode::Joined(_) => refused_for_merge(input, &merged.identity)?,
            MergeMode::Shards => refused_for_shard(&input.identity, &first.identity)?,
        };
        if !refused.is_empty() {
            return Err(Error::Results {
                path: dir.clone(),
                message: mode.mismatch(&refused, first_dir),
            });
        }
        check_same_build(input, &first)?;
        if records.optimum.is_empty() {
            records.optimum = input.optimum()?;
        }
        for (id, task) in input.tasks(&run)? {
            if !expected.contains(&id) {
                dropped += 1;
                continue;
            }
            match seen_at.get(&id).map(|&at| &seen[at]) {
                Some((_, earlier_dir, earlier)) => {
                    let same = earlier.records == task.records;
                    if let Some(message) = mode.duplicate(&id, earlier_dir, same) {
                        return Err(Error::Results {
                            path: dir.clone(),
                            message,
                        });
                    }
                }
                None => {
                    seen_at.insert(id.clone(), seen.len());
                    seen.push((id, dir.clone(), task));
                }
            }
        }
    }
    let found: Vec<String> = seen.iter().map(|(id, _, _)| id.clone()).collect();
    let task_physics_steps = gather(
        &mut records,
        seen.into_iter().map(|(id, _, task)| (id, task)),
    );
    let (missing, _) = partial::missing_and_foreign(&expected, &found);
    if !missing.is_empty() {
        return Err(Error::Results {
            path: out_dir.to_path_buf(),
            message: format!(
                "the inputs miss {} task(s) of the merged config: {} (a shard missing or unfinished, or a method or seed no input has)",
                missing.len(),
                task_list(&missing.iter().collect::<Vec<_>>())
            ),
        });
    }
    records.sort();
    check_output(out_dir, None)?;
    let partial = match out_lock {
        Some(lock) => lock.into_partial(),
        None => Partial::open(&partial::beside(out_dir)?)?,
    };
    partial.claim(&merged.identity, false)?;
    let mut info = first.info.clone();
    if let Some(physics) = &mut info.physics {
        *physics = PhysicsInfo::new(
            physics.timestep_s,
            physics.integrator.clone(),
            physics.setup_physics_steps,
            task_physics_steps,
        )
        .with_optimum(physics.optimum_physics_steps);
    }
    info.config_file = merged.config_file;
    info.config_fnv1a = merged.config_fnv1a;
    info.overrides = merged.overrides;
    info.model_fnv1a = Some(merged.identity.model_fnv1a.clone());
    info.model_compiled_fnv1a = merged.identity.model_compiled_fnv1a.clone();
    info.merged_from = Some(inputs.iter().map(|p| recorded_path(p)).collect());
    let wall_s = started.elapsed().as_secs_f64();
    let manifest = manifest(config, info, merged.identity.modules, 0, wall_s)?;
    let rendering = Rendering {
        wanted: render,
        progress: false,
    };
    let model = || config.load_model(&mode.config_path(&first));
    let (manifest, clips) = rendering.clips(manifest, config, model, &records, out_dir)?;
    let table4 = finish(out_dir, partial, &records, &manifest, clips)?;
    Ok(MergeSummary {
        out_dir: out_dir.to_path_buf(),
        table4,
        wall_s,
        tasks_taken: found.len(),
        tasks_dropped: dropped,
    })
}

/// What a merge joins.
#[derive(Clone, Copy)]
enum MergeMode<'t> {
    /// The shards of one run (no `--config`): every input is a shard of the same run.
    Shards,
    /// Runs that may differ in methods, seeds and the report's own settings, joined under the
    /// target config.
    Joined(&'t MergeTarget),
}

/// The merged run: its identity and the provenance its manifest records.
struct Merged {
    identity: partial::RunIdentity,
    config_file: String,
    config_fnv1a: Option<String>,
    overrides: Vec<String>,
}

impl MergeMode<'_> {
    /// The merged run: the target config's, or the first shard's run without its shard.
    fn merged(self, first: &MergeInput) -> Result<Merged> {
        Ok(match self {
            MergeMode::Joined(t) => Merged {
                identity: identity(&ExperimentConfig::load(&t.config_file, &t.overrides)?, None)?,
                config_file: recorded_path(&t.config_file),
                config_fnv1a: Some(config_fingerprint(&t.config_file)?),
                overrides: t.overrides.clone(),
            },
            MergeMode::Shards => Merged {
                identity: partial::RunIdentity {
                    shard: None,
                    ..first.identity.clone()
                },
                config_file: first.info.config_file.clone(),
                config_fnv1a: first.info.config_fnv1a.clone(),
                overrides: first.info.overrides.clone(),
            },
        })
    }

    /// Where the merged config comes from, for an error about it.
    fn config_path(self, first: &MergeInput) -> PathBuf {
        match self {
            MergeMode::Joined(t) => t.config_file.clone(),
            MergeMode::Shards => first.identity_file(),
        }
    }

    /// Why an input whose identity differs in `refused` keys does not belong.
    fn mismatch(self, refused: &[String], first_dir: &Path) -> String {
        match self {
            MergeMode::Joined(t) => format!(
                "does not fit the config {}: {} differ (only methods, seeds and the report's own settings but oracle_starts may)",
                t.config_file.display(),
                refused.join(", ")
            ),
            MergeMode::Shards => format!(
                "comes from a different run than {} ({} differ; merge --config CONFIG joins runs that differ in methods or seeds)",
                first_dir.display(),
                refused.join(", ")
            ),
        }
    }

    /// The error for task `id` found again after `earlier_dir` (`same`: with equal records), if
    /// it is one: joined runs may hold a task twice (a seed added on shards that recompute the
    /// old ones), taken once when both copies agree; shards never.
    fn duplicate(self, id: &str, earlier_dir: &Path, same: bool) -> Option<String> {
        match self {
            MergeMode::Joined(_) if same => None,
            MergeMode::Joined(_) => Some(format!(
                "task {id} is also in {}, with other records (another build or model)",
                earlier_dir.display()
            )),
            MergeMode::Shards => Some(format!("task {id} is also in {}", earlier_dir.display())),
        }
    }
}

/// What a shard differs in from the first shard of a merge without a target config: any config
/// key, or the shard count.
fn refused_for_shard(
    shard: &partial::RunIdentity,
    first: &partial::RunIdentity,
) -> Result<Vec<String>> {
    let count = |i: &partial::RunIdentity| i.shard.map(|s| s.count);
    if shard.config == first.config
        && shard.model_fnv1a == first.model_fnv1a
        && shard.model_compiled_fnv1a == first.model_compiled_fnv1a
        && count(shard) == count(first)
    {
        return Ok(Vec::new());
    }
    let mut keys =
        partial::differing_keys(&serde_json::to_value(first)?, &serde_json::to_value(shard)?);
    keys.retain(|k| k != "shard" || count(shard) != count(first));
    Ok(keys)
}

/// What an input differs in from the merged run beyond what `--resume` allows, given the methods
/// both have; `report.oracle_starts` too, because the merged oracle is the inputs'. Calibration
/// bounds the input fixed and the merged config leaves to calibration (a borrowed optimum fixes
/// them, `optimum.from`) are no difference when they are the very bounds the merged config
/// calibrates to from the input's own per-action means: its U is the merged run's U.
fn refused_for_merge(
    input_folder: &MergeInput,
    merged: &partial::RunIdentity,
) -> Result<Vec<String>> {
    let input = &input_folder.identity;
    let has = |i: &partial::RunIdentity, m: &Method| i.config.methods.iter().any(|n| n == m.name());
    let shared: Vec<Method> = (Method::ALL.into_iter())
        .filter(|m| has(input, m) && has(merged, m))
        .collect();
    let as_run = |i: &partial::RunIdentity| {
        serde_json::to_value(partial::RunIdentity {
            shard: None,
            ..i.clone()
        })
    };
    let mut keys = partial::refused_keys(&as_run(input)?, &as_run(merged)?, &shared);
    if input.config.report.oracle_starts != merged.config.report.oracle_starts {
        keys.push("config.report.oracle_starts".into());
    }
    let recorded = &input_folder.info.calibration;
    let own = calibration::normalization_from_means(&recorded.actions, &merged.config.calibration);
    if own == Some(recorded.normalization) {
        keys.retain(|key| !CALIBRATION_BOUNDS.iter().any(|bound| key == bound));
    }
    Ok(keys)
}

/// The identity keys of the eq. (14) bounds a config may fix.
const CALIBRATION_BOUNDS: [&str; 5] = [
    "config.calibration.p_min_w",
    "config.calibration.p_max_w",
    "config.calibration.v_min_mps",
    "config.calibration.v_max_mps",
    "config.calibration.joint_p_max_w",
];

/// Refuses an input of `merge` whose calibration, physics or oracle differ from the first's (a
/// shard of another model or build).
fn check_same_build(input: &MergeInput, first: &MergeInput) -> Result<()> {
    let integration = |i: &RunInfo| {
        i.physics
            .as_ref()
            .map(|p| (p.timestep_s.to_bits(), p.integrator.clone()))
    };
    for (key, differs) in [
        (
            "calibration",
            input.info.calibration != first.info.calibration,
        ),
        (
            "physics (timestep, integrator)",
            integration(&input.info) != integration(&first.info),
        ),
    ] {
        if differs {
            return Err(Error::Results {
                path: input.info_file(),
                message: format!(
                    "its {key} differs from {}'s (a shard of another model or build)",
                    first.dir.display()
                ),
            });
        }
    }
    let (oracle, path) = input.oracle()?;
    if oracle != first.oracle()?.0 {
        return Err(Error::Results {
            path,
            message: format!("differs from {}'s oracle", first.dir.display()),
        });
    }
    Ok(())
}

/// The calibration's per-action means and the bounds in use, for the manifest.
fn calibration_info(summaries: &[ActionSummary], normalization: &Normalization) -> Calibration {
    Calibration {
        actions: summaries
            .iter()
            .map(|s| CalibratedAction {
                freq_deg: s.freq_deg,
                power_w: s.power_w,
                velocity_mps: s.velocity_mps,
                max_joint_power_w: s.joint_power_w,
            })
            .collect(),
        normalization: *normalization,
    }
}

/// `manifest.json`: `info` (config file, overrides, calibration, physics; `merged_from` for a
/// merge) with the resolved config, its records description and report settings, versions,
/// threads, wall time and the commit the binary was built from.
fn manifest(
    config: &ExperimentConfig,
    info: RunInfo,
    modules: usize,
    threads: usize,
    wall_s: f64,
) -> Result<Manifest> {
    Ok(Manifest {
        records: config.describe(info.calibration.normalization.joint_p_max_w, modules)?,
        report_settings: config.report.settings(),
        info,
        config: serde_json::to_value(config)?,
        versions: Versions {
            snakegait: env!("CARGO_PKG_VERSION").to_string(),
            mujoco: crate::mujoco::version_string(),
        },
        git_commit: BUILD_COMMIT.map(str::to_string),
        threads,
        wall_time_s: wall_s,
        clips: None,
    })
}

/// `normalization.csv`: the bounds in use, one row.
pub(crate) fn normalization_frame(n: &Normalization) -> Result<DataFrame> {
    frame(vec![
        Column::new("p_min_w".into(), [n.p_min_w]),
        Column::new("p_max_w".into(), [n.p_max_w]),
        Column::new("v_min_mps".into(), [n.v_min_mps]),
        Column::new("v_max_mps".into(), [n.v_max_mps]),
        Column::new("joint_p_max_w".into(), [n.joint_p_max_w]),
    ])
}
