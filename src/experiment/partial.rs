//! The partial folder of a run (README, "Long runs"): created and locked before any simulation,
//! it records what the run is (its resolved config and shard) and collects every finished task
//! atomically, so that a killed run resumes with `--resume` and loses at most the tasks in
//! flight. A shard's partial folder is its output; `merge` joins them. An ordinary run keeps it
//! next to the results folder as `.<name>.partial` and removes it once the results are in place.

use super::runner::{Task, TaskRecords};
use crate::error::{Error, Result};
use crate::records::columns::{
    diagnostics_frame, episodes_frame, front_frame, optimum_frame, oracle_frame, poses_frame,
    read_episodes, read_front, read_optional_diagnostics, read_optional_optimum, read_oracle,
    read_poses, OPTIMUM_POSES_FILE,
};
use crate::records::manifest::RunInfo;
use crate::records::store::{own_folder, parquet_bytes, refuse_planted, write_new, Owned};
use crate::records::{Method, OptimumRecord, OracleRecord, RunDescription, RunRecords};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::io::Write;
use std::path::{Path, PathBuf};

/// What a run is, for `--resume` and `merge` (`run.json`): the resolved config and, for a Slurm
/// shard, which one.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunIdentity {
    /// The resolved config (every default filled in).
    pub config: super::config::ExperimentConfig,
    /// The shard, or `None` for a whole run.
    pub shard: Option<Shard>,
    /// FNV-1a of the model file's bytes (`math::fnv1a`, hex): a changed model file under the same
    /// name is another run.
    pub model_fnv1a: String,
    /// FNV-1a of the compiled model (`Model::binary`, hex), which covers the files the model
    /// includes; `None` in identities recorded before it was (they are compared on the file
    /// alone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_compiled_fnv1a: Option<String>,
    /// Modules of the model's snake (sizes the fuzzy states and observations); recorded only
    /// when not the paper's four, so four-module identities keep their bytes.
    #[serde(
        default = "crate::records::paper_modules",
        skip_serializing_if = "crate::records::is_paper_modules"
    )]
    pub modules: usize,
}

/// What `--resume` may change about a run without touching a finished task (README, "Long
/// runs"): the lists of methods and seeds, the report's settings that only the derived tables
/// read, the clips (`[render]`, rendered from the records at the end), and the section of a
/// method none of whose tasks has finished. `used` names the methods with finished tasks.
fn may_differ(key: &str, used: &[Method]) -> bool {
    const REPORT_ONLY: [&str; 8] = [
        "steady_window",
        "steady_tolerance",
        "curve_block",
        "oracle_tolerance",
        "optimum_tolerance",
        "hold_evaluations",
        "bootstrap_resamples",
        "oracle_starts",
    ];
    let Some(key) = key.strip_prefix("config.") else {
        return false;
    };
    let section = key.split('.').next().unwrap_or(key);
    // the name only chooses the default folder; a borrowed optimum is no task's input
    matches!(key, "methods" | "seeds" | "name" | "optimum.from")
        || section == "render"
        || key
            .strip_prefix("report.")
            .is_some_and(|k| REPORT_ONLY.contains(&k))
        || (Method::ALL
            .iter()
            .any(|m| m.learner().sections.contains(&section))
            && !used.iter().any(|m| m.learner().sections.contains(&section)))
}

/// The keys in which two identities differ that [`may_differ`] does not allow, given the methods
/// `used` by the tasks that would be reused.
pub(crate) fn refused_keys(old: &Value, new: &Value, used: &[Method]) -> Vec<String> {
    // a run recorded before the compiled model was fingerprinted is judged on its file's
    let unrecorded = |key: &str| old.get(key).is_none_or(Value::is_null);
    differing_keys(old, new)
        .into_iter()
        .filter(|key| !may_differ(key, used))
        .filter(|key| !(key == COMPILED && unrecorded(COMPILED)))
        .collect()
}

/// [`RunIdentity::model_compiled_fnv1a`]'s key.
const COMPILED: &str = "model_compiled_fnv1a";

/// One shard of a run split across machines (`--shard INDEX/COUNT`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// 0-based index.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

const LOCK: &str = "lock";
const IDENTITY: &str = "run.json";
const TASKS: &str = "tasks";
const ORACLE: &str = "oracle.parquet";
const OPTIMUM: &str = "optimum.parquet";
/// A finished task's physics step count, beside its records.
const TASK_PHYSICS: &str = "physics.json";
/// The files of one finished task's folder (`tasks/<id>/`).
const TASK_FILES: [&str; 6] = [
    "episodes.parquet",
    "greedy.parquet",
    "front.parquet",
    "poses.parquet",
    "diagnostics.parquet",
    TASK_PHYSICS,
];
/// A shard's record of its calibration and physics, written when it finishes.
const INFO: &str = "info.json";
/// Where the results folder is staged before it is renamed into place, and where the earlier
/// one waits until then.
const STAGING: &str = "final";
const STAGING_OLD: &str = "final.old";

/// The entries of partial folder `dir` that snakegait did not write, relative to `dir`: a run
/// starting over removes the folder's contents, so a folder holding any is refused and kept.
fn foreign_in_partial(dir: &Path) -> Result<Vec<String>> {
    fn entries(dir: &Path) -> Result<Vec<(String, std::fs::FileType)>> {
        let mut found = Vec::new();
        for entry in std::fs::read_dir(dir).map_err(io(dir))? {
            let entry = entry.map_err(io(dir))?;
            let kind = entry.file_type().map_err(io(dir))?;
            found.push((entry.file_name().to_string_lossy().into_owned(), kind));
        }
        Ok(found)
    }
    let mut foreign = Vec::new();
    for (name, kind) in entries(dir)? {
        let path = dir.join(&name);
        let file = [LOCK, IDENTITY, ORACLE, OPTIMUM, OPTIMUM_POSES_FILE, INFO]
            .contains(&name.as_str())
            || crate::records::store::temporary_stem(&name).is_some();
        if file && kind.is_file() {
            continue;
        }
        if kind.is_dir() && name == TASKS {
            for (task, task_kind) in entries(&path)? {
                let folder = path.join(&task);
                if !task_kind.is_dir() {
                    foreign.push(format!("{TASKS}/{task}"));
                    continue;
                }
                for (file, file_kind) in entries(&folder)? {
                    if !(file_kind.is_file() && TASK_FILES.contains(&file.as_str())) {
                        foreign.push(format!("{TASKS}/{task}/{file}"));
                    }
                }
            }
        } else if kind.is_dir() && (name == STAGING || name == STAGING_OLD) {
            let staged = crate::records::store::foreign_entries(&path)?;
            foreign.extend(staged.into_iter().map(|f| format!("{name}/{f}")));
        } else {
            foreign.push(name);
        }
    }
    foreign.sort();
    Ok(foreign)
}

/// The methods with a finished task in partial folder `dir` (task ids start with
/// `<method>_seed`).
fn finished_methods_in(dir: &Path) -> Vec<Method> {
    let ids: Vec<String> = std::fs::read_dir(dir.join(TASKS))
        .map(|entries| {
            entries
                .filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|name| !name.starts_with('.'))
                .collect()
        })
        .unwrap_or_default();
    Method::ALL
        .into_iter()
        .filter(|m| {
            let prefix = format!("{}_seed", m.name());
            ids.iter().any(|id| id.starts_with(&prefix))
        })
        .collect()
}

/// Refuses `--shard`'s `--out` unless it is the partial folder of the same shard of the same
/// run: its `run.json` a regular file this tool wrote, differing from `identity` at most where
/// `--resume` allows.
pub(crate) fn refuse_other_shard(dir: &Path, identity: &RunIdentity) -> Result<()> {
    let refuse = |why: String| Error::Results {
        path: dir.to_path_buf(),
        message: format!("{why}; snakegait leaves it alone (choose another --out)"),
    };
    let old = Partial::identity_of(dir).map_err(|_| {
        refuse("exists and is not a snakegait shard's partial folder (no readable run.json)".into())
    })?;
    if old.shard != identity.shard {
        return Err(refuse(format!(
            "holds shard {} of a run, not shard {}",
            old.shard.map_or("none (a whole run)".into(), |s| format!(
                "{}/{}",
                s.index, s.count
            )),
            identity
                .shard
                .map_or("none".into(), |s| format!("{}/{}", s.index, s.count))
        )));
    }
    let refused = refused_keys(
        &serde_json::to_value(&old)?,
        &serde_json::to_value(identity)?,
        &finished_methods_in(dir),
    );
    if refused.is_empty() {
        Ok(())
    } else {
        Err(refuse(format!(
            "holds a shard of another run ({} differ)",
            refused.join(", ")
        )))
    }
}

/// The contents of a finished task's [`TASK_PHYSICS`] file.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TaskPhysics {
    physics_steps: u64,
}

/// The physics steps recorded in a finished task's `path`; `None` when the task was saved
/// before they were recorded.
fn read_task_physics(path: &Path) -> Result<Option<u64>> {
    if std::fs::symlink_metadata(path).is_err() {
        return Ok(None);
    }
    let text = crate::records::io::read_regular_to_string(path)?;
    let physics: TaskPhysics = serde_json::from_str(&text).map_err(|err| Error::Results {
        path: path.to_path_buf(),
        message: crate::error::one_line(&err.to_string()),
    })?;
    Ok(Some(physics.physics_steps))
}

/// A locked partial folder. The lock is an exclusive `flock` on `<dir>/lock`, held for as long
/// as this value lives: exactly one of any number of simultaneous starts gets it, and the kernel
/// releases it when the process ends, however it ends, so a killed run's lock is never mistaken
/// for a live one (the PID in the file is for the message only).
pub(crate) struct Partial {
    dir: PathBuf,
    _lock: std::fs::File,
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |err| Error::io(path, err)
}

/// The partial folder beside a results folder: `<parent>/.<name>.partial`.
pub(crate) fn beside(results: &Path) -> Result<PathBuf> {
    let name = results
        .file_name()
        .ok_or_else(|| Error::Results {
            path: results.to_path_buf(),
            message: "not a folder name".into(),
        })?
        .to_string_lossy()
        .into_owned();
    let parent = results
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    Ok(parent.join(format!(".{name}.partial")))
}

/// Runs `work` holding the lock a run of results folder `results` holds (`.NAME.partial/lock`,
/// README, "Long runs"): `report` and `optimum` rewrite a folder only while no run is writing
/// it, and no run swaps its results in under them (a locked folder is refused naming the run's
/// PID). A partial folder made only for the lock is removed afterwards.
pub fn with_results_lock<T>(results: &Path, work: impl FnOnce() -> Result<T>) -> Result<T> {
    let _lock = lock_folder(results)?;
    work()
}

/// The lock of a folder a command reads (see [`with_results_lock`]), held until dropped: a
/// results folder's is its run's `.NAME.partial/lock` (the partial folder made for it alone is
/// removed again), a shard's partial folder's is its own. `None` when `dir` is not a folder:
/// then nothing can change it, and reading it names what is wrong.
pub(crate) struct FolderLock {
    made: Option<PathBuf>,
    partial: Option<Partial>,
}

impl FolderLock {
    /// The locked partial folder, kept: a command that goes on to write the results folder
    /// keeps the lock it read it under.
    pub(crate) fn into_partial(mut self) -> Partial {
        self.made = None;
        self.partial
            .take()
            .expect("a lock holds its partial folder until dropped")
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // under the lock: a run opening the folder meanwhile retries on the removed lock file
        if let Some(dir) = &self.made {
            let _ = std::fs::remove_file(dir.join(LOCK));
            let _ = std::fs::remove_dir(dir);
        }
    }
}

/// Takes the lock of folder `dir` (see [`FolderLock`]).
pub(crate) fn lock_folder(dir: &Path) -> Result<Option<FolderLock>> {
    if !std::fs::symlink_metadata(dir).is_ok_and(|m| m.is_dir()) {
        return Ok(None);
    }
    if std::fs::symlink_metadata(dir.join(IDENTITY)).is_ok() {
        return Ok(Some(FolderLock {
            made: None,
            partial: Some(Partial::open_as(dir, Holder::Reader)?),
        }));
    }
    let beside = beside(dir)?;
    let made_here = std::fs::symlink_metadata(&beside).is_err();
    let partial = Partial::open_as(&beside, Holder::Reader)?;
    Ok(Some(FolderLock {
        made: made_here.then_some(beside),
        partial: Some(partial),
    }))
}

/// Refuses an output location inside any run's partial folder (`.<name>.partial`), as given or
/// after resolving the symbolic links of the part that exists: a run there would write into
/// another run's working files, and lose its results when that run finishes.
pub(crate) fn refuse_inside_partial(out: &Path) -> Result<()> {
    let is_partial = |p: &Path| {
        p.components().any(|c| {
            let name = c.as_os_str().to_string_lossy();
            name.starts_with('.') && name.ends_with(".partial") && name.len() > ".partial".len()
        })
    };
    let absolute = std::path::absolute(out).map_err(io(out))?;
    let resolved = absolute
        .ancestors()
        .find_map(|existing| existing.canonicalize().ok())
        .unwrap_or_default();
    if is_partial(&absolute) || is_partial(&resolved) {
        return Err(Error::Results {
            path: out.to_path_buf(),
            message: "is inside a snakegait partial folder (.NAME.partial); choose another --out"
                .into(),
        });
    }
    Ok(())
}

/// Who holds a folder's lock: a run (which writes the folder for as long as it takes) or a
/// reader (`report`, `optimum`, `merge`, done in seconds).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Holder {
    Run,
    Reader,
}

/// What the lock file says after the holder's PID.
const READER_MARK: &str = "reader";

/// The PID the holder of `lock` wrote and whether it is a reader, waiting briefly for a holder
/// that has the lock but has not written yet.
fn holder_of(lock: &Path) -> Option<(u32, Holder)> {
    for _ in 0..50 {
        let text = std::fs::read_to_string(lock).unwrap_or_default();
        let mut words = text.split_whitespace();
        if let Some(pid) = words.next().and_then(|w| w.parse::<u32>().ok()) {
            let holder = match words.next() {
                Some(READER_MARK) => Holder::Reader,
                _ => Holder::Run,
            };
            return Some((pid, holder));
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    None
}

/// How long an opener waits for a reader holding the lock before it gives up.
const READER_WAIT: std::time::Duration = std::time::Duration::from_secs(60);

impl Partial {
    /// Creates `dir` (and its parents) and takes its lock for a run; a lock held by a live run
    /// is refused with that run's PID, one held by a reader is waited for.
    pub(crate) fn open(dir: &Path) -> Result<Partial> {
        Partial::open_as(dir, Holder::Run)
    }

    /// [`Partial::open`] for `holder`.
    pub(crate) fn open_as(dir: &Path, holder: Holder) -> Result<Partial> {
        use std::os::unix::fs::MetadataExt;
        // A partial folder, and its lock, are the tool's own: a symbolic link (or anything
        // but a folder / a regular file) planted in their place is refused, never followed,
        // and kept as it is.
        let lock = dir.join(LOCK);
        let started = std::time::Instant::now();
        loop {
            // (again after a reader removed the folder it made for its lock)
            refuse_planted(dir, Owned::Folder)?;
            std::fs::create_dir_all(dir).map_err(io(dir))?;
            refuse_planted(dir, Owned::Folder)?;
            refuse_planted(&lock, Owned::File)?;
            let opened = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&lock);
            let mut file = match opened {
                // the folder was removed (renamed away) since we made it: start again
                Err(err)
                    if err.kind() == std::io::ErrorKind::NotFound
                        && started.elapsed() < READER_WAIT =>
                {
                    continue;
                }
                other => other.map_err(io(&lock))?,
            };
            match file.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => match holder_of(&lock) {
                    Some((_, Holder::Reader)) if started.elapsed() < READER_WAIT => {
                        std::thread::sleep(std::time::Duration::from_millis(20));
                        continue;
                    }
                    found => {
                        let holder = match found {
                            Some((pid, Holder::Reader)) => format!(
                                "a snakegait report or merge (PID {pid}) has been reading here for a minute"
                            ),
                            Some((pid, Holder::Run)) => {
                                format!("another snakegait run (PID {pid}) is writing here")
                            }
                            None => "another snakegait run (PID unknown) is writing here".into(),
                        };
                        return Err(Error::Results {
                            path: dir.to_path_buf(),
                            message: format!("{holder}; wait for it or stop it"),
                        });
                    }
                },
                Err(std::fs::TryLockError::Error(err)) => return Err(Error::io(&lock, err)),
            }
            // The file may have been removed (a finished run removes its folder, a reader the
            // folder it made) between our open and our lock: then the lock is on a file nobody
            // else will see; start again.
            let same = std::fs::symlink_metadata(&lock)
                .ok()
                .zip(file.metadata().ok())
                .is_some_and(|(path, open)| path.ino() == open.ino() && path.dev() == open.dev());
            if !same {
                if started.elapsed() > READER_WAIT {
                    return Err(Error::Results {
                        path: dir.to_path_buf(),
                        message: "could not take the lock (the folder keeps being removed)".into(),
                    });
                }
                continue;
            }
            match holder {
                Holder::Run => {
                    file.set_len(0).map_err(io(&lock))?;
                    writeln!(file, "{}", std::process::id()).map_err(io(&lock))?;
                }
                // a reader leaves a folder it reads as it found it: it marks only a lock file
                // it made (a shard's, or a killed run's, keeps its PID)
                Holder::Reader => {
                    if file.metadata().map_err(io(&lock))?.len() == 0 {
                        writeln!(file, "{} {READER_MARK}", std::process::id())
                            .map_err(io(&lock))?;
                    }
                }
            }
            return Ok(Partial {
                dir: dir.to_path_buf(),
                _lock: file,
            });
        }
    }

    /// Records what this run is. A new run starts from an empty folder (a killed run's leftovers
    /// are removed); `--resume` keeps them if the identity differs at most in what
    /// [`may_differ`] allows (added or removed methods and seeds): otherwise it fails naming the
    /// keys that differ.
    pub(crate) fn claim(&self, identity: &RunIdentity, resume: bool) -> Result<()> {
        let path = self.dir.join(IDENTITY);
        let existing: Option<Value> = crate::records::io::read_regular_to_string(&path)
            .ok()
            .and_then(|text| serde_json::from_str(&text).ok());
        // compared as JSON so that a run.json of an older build (another key set) is named, not
        // mistaken for a corrupt file
        let identity = serde_json::to_value(identity)?;
        match existing {
            Some(old) if resume => {
                let refused = refused_keys(&old, &identity, &self.finished_methods());
                if !refused.is_empty() {
                    return Err(Error::Results {
                        path: path.clone(),
                        message: format!(
                            "--resume: the interrupted run had a different config ({} differ; only methods, seeds and the report's own settings may change); run without --resume to start over",
                            refused.join(", ")
                        ),
                    });
                }
                if old != identity {
                    let text = serde_json::to_string_pretty(&identity)?;
                    self.write(IDENTITY, format!("{text}\n").as_bytes())?;
                }
                Ok(())
            }
            _ => {
                let foreign = foreign_in_partial(&self.dir)?;
                if !foreign.is_empty() {
                    return Err(Error::Results {
                        path: self.dir.clone(),
                        message: format!(
                            "{}, which starting the run over would delete; it is left as it is: move them or choose another --out",
                            crate::records::store::foreign_files_held(&foreign)
                        ),
                    });
                }
                for entry in std::fs::read_dir(&self.dir).map_err(io(&self.dir))? {
                    let entry = entry.map_err(io(&self.dir))?;
                    if entry.file_name() != LOCK {
                        let p = entry.path();
                        if p.is_dir() {
                            std::fs::remove_dir_all(&p).map_err(io(&p))?;
                        } else {
                            std::fs::remove_file(&p).map_err(io(&p))?;
                        }
                    }
                }
                let text = serde_json::to_string_pretty(&identity)?;
                self.write(IDENTITY, format!("{text}\n").as_bytes())
            }
        }
    }

    /// Whether a run has claimed this folder (its `run.json` exists).
    pub(crate) fn has_identity(&self) -> bool {
        std::fs::symlink_metadata(self.dir.join(IDENTITY)).is_ok()
    }

    /// The methods with a finished task in this folder.
    fn finished_methods(&self) -> Vec<Method> {
        finished_methods_in(&self.dir)
    }

    /// Takes a finished results folder's records as this folder's finished tasks, with the
    /// identity they were computed under, so that `--resume` can extend a finished run.
    pub(crate) fn adopt(
        &self,
        dir: &Path,
        results: &crate::records::store::ResultsFolder,
    ) -> Result<()> {
        let identity = identity_of_results(dir, results)?;
        self.claim(&identity, false)?;
        for (id, task) in tasks_of_results(&identity, results) {
            self.save_task(&id, &results.manifest.records, &task)?;
        }
        if !results.records.optimum.is_empty() {
            self.save_optimum(&results.records.optimum)?;
        }
        Ok(())
    }

    /// The identity recorded by [`Partial::claim`] in the partial folder `dir` (for `merge`).
    pub(crate) fn identity_of(dir: &Path) -> Result<RunIdentity> {
        let path = dir.join(IDENTITY);
        if std::fs::symlink_metadata(&path).is_err() {
            return Err(Error::Results {
                path: dir.to_path_buf(),
                message: format!(
                    "not a snakegait partial or results folder (no {IDENTITY} or manifest.json)"
                ),
            });
        }
        let text = crate::records::io::read_regular_to_string(&path)?;
        serde_json::from_str(&text).map_err(|err| Error::Results {
            path,
            message: err.to_string(),
        })
    }

    /// Writes one finished task's records, atomically (a folder renamed into place).
    pub(crate) fn save_task(
        &self,
        id: &str,
        run: &RunDescription,
        task: &TaskRecords,
    ) -> Result<()> {
        let records = &task.records;
        // every folder on the way made (or found) as a real folder: a link planted at `tasks`
        // while the run proceeds is refused, never written through; the task's folder has an
        // unpredictable name, created only if nothing is there
        let tasks = own_folder(&self.dir, Path::new(TASKS))?;
        let tmp = tasks.join(format!(".{id}.tmp-{:016x}", rand::random::<u64>()));
        std::fs::create_dir(&tmp).map_err(io(&tmp))?;
        for (name, mut frame) in [
            ("episodes.parquet", episodes_frame(&records.episodes, run)?),
            ("greedy.parquet", episodes_frame(&records.greedy, run)?),
            ("front.parquet", front_frame(&records.front, run)?),
            ("poses.parquet", poses_frame(&records.poses, run)?),
            (
                "diagnostics.parquet",
                diagnostics_frame(&records.diagnostics, run)?,
            ),
        ] {
            write_new(&tmp.join(name), &parquet_bytes(&mut frame)?)?;
        }
        if let Some(steps) = task.physics_steps {
            let path = tmp.join(TASK_PHYSICS);
            let text = serde_json::to_string(&TaskPhysics {
                physics_steps: steps,
            })?;
            write_new(&path, format!("{text}\n").as_bytes())?;
        }
        refuse_planted(&tasks, Owned::Folder)?;
        let done = tasks.join(id);
        std::fs::rename(&tmp, &done).map_err(io(&done))
    }

    /// The finished tasks found in partial folder `dir`, by id.
    fn tasks_in(dir: &Path, run: &RunDescription) -> Result<Vec<(String, TaskRecords)>> {
        let tasks = dir.join(TASKS);
        refuse_planted(&tasks, Owned::Folder)?;
        let Ok(entries) = std::fs::read_dir(&tasks) else {
            return Ok(Vec::new());
        };
        let mut ids: Vec<String> = entries
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|name| !name.starts_with('.'))
            .collect();
        ids.sort();
        ids.into_iter()
            .map(|id| {
                let folder = tasks.join(&id);
                refuse_planted(&folder, Owned::Folder)?;
                let records = RunRecords {
                    episodes: read_episodes(&folder.join("episodes.parquet"), run)?,
                    greedy: read_episodes(&folder.join("greedy.parquet"), run)?,
                    front: read_front(&folder.join("front.parquet"), run)?,
                    poses: read_poses(&folder.join("poses.parquet"), run)?,
                    diagnostics: read_optional_diagnostics(
                        &folder.join("diagnostics.parquet"),
                        run,
                    )?,
                    oracle: Vec::new(),
                    optimum: Vec::new(),
                };
                let physics_steps = read_task_physics(&folder.join(TASK_PHYSICS))?;
                Ok((
                    id,
                    TaskRecords {
                        records,
                        physics_steps,
                    },
                ))
            })
            .collect()
    }

    /// The finished tasks of this folder.
    pub(crate) fn finished(&self, run: &RunDescription) -> Result<Vec<(String, TaskRecords)>> {
        Partial::tasks_in(&self.dir, run)
    }

    /// Writes the file `name` of this folder atomically, once the folder is checked to be still
    /// the real folder the run claimed (not a link planted in its place while the run proceeds).
    pub(crate) fn write(&self, name: &str, bytes: &[u8]) -> Result<()> {
        refuse_planted(&self.dir, Owned::Folder)?;
        crate::records::store::write_atomically(&self.dir.join(name), bytes)
    }

    /// Saves the oracle (every shard computes it; `merge` takes the first).
    pub(crate) fn save_oracle(&self, records: &RunRecords) -> Result<()> {
        self.write(ORACLE, &parquet_bytes(&mut oracle_frame(&records.oracle)?)?)
    }

    /// Saves the optimum as soon as it is computed, so that `--resume` reuses it (shard 0
    /// computes it for every shard; `merge` takes the first input's that has one).
    pub(crate) fn save_optimum(&self, optimum: &[OptimumRecord]) -> Result<()> {
        let poses = crate::records::store::optimum_poses_file(optimum)?;
        self.write(&poses.name, &poses.bytes)?;
        // the table last: a partial folder with an optimum has its poses
        self.write(OPTIMUM, &parquet_bytes(&mut optimum_frame(optimum)?)?)
    }

    /// The optimum an earlier segment of this run saved.
    pub(crate) fn saved_optimum(&self) -> Result<Option<Vec<OptimumRecord>>> {
        read_optional_optimum(&self.dir.join(OPTIMUM))
    }

    /// Where the results folder is staged before it is renamed into place.
    pub(crate) fn staging(&self) -> PathBuf {
        self.dir.join(STAGING)
    }

    /// Removes the folder (the results are in place). It is renamed away first, under the
    /// lock, so that a reader arriving meanwhile makes a fresh folder for its own lock rather
    /// than a lock file inside the one being removed.
    pub(crate) fn remove(self) -> Result<()> {
        let dir = self.dir.clone();
        let name = dir.file_name().unwrap_or_default().to_string_lossy();
        let doomed = dir.with_file_name(format!("{name}.removed-{:016x}", rand::random::<u64>()));
        std::fs::rename(&dir, &doomed).map_err(io(&dir))?;
        std::fs::remove_dir_all(&doomed).map_err(io(&doomed))
    }
}

/// One input of `merge`: a finished shard's partial folder or a finished results folder (README,
/// "Long runs").
pub(crate) struct MergeInput {
    /// The folder.
    pub(crate) dir: PathBuf,
    /// The run it belongs to.
    pub(crate) identity: RunIdentity,
    /// Its calibration and physics (a shard's `info.json`, a results folder's manifest).
    pub(crate) info: RunInfo,
    /// A results folder's contents, read once.
    results: Option<crate::records::store::ResultsFolder>,
}

impl MergeInput {
    /// Reads what `dir` is: a results folder if it has a manifest, else a shard's partial folder,
    /// which must have finished (its `info.json` exists).
    pub(crate) fn open(dir: &Path) -> Result<MergeInput> {
        if crate::records::store::ResultsFolder::is_results_folder(dir) {
            let results = crate::records::store::ResultsFolder::read(dir)?;
            return Ok(MergeInput {
                dir: dir.to_path_buf(),
                identity: identity_of_results(dir, &results)?,
                info: results.manifest.info.clone(),
                results: Some(results),
            });
        }
        let identity = Partial::identity_of(dir)?;
        let path = dir.join(INFO);
        if std::fs::symlink_metadata(&path).is_err() {
            return Err(Error::Results {
                path: dir.to_path_buf(),
                message: "the shard has not finished (no info.json)".into(),
            });
        }
        let text = crate::records::io::read_regular_to_string(&path)?;
        let info = serde_json::from_str(&text).map_err(|err| Error::Results {
            path,
            message: crate::error::one_line(&err.to_string()),
        })?;
        Ok(MergeInput {
            dir: dir.to_path_buf(),
            identity,
            info,
            results: None,
        })
    }

    /// The file that says which run it belongs to (for a message).
    pub(crate) fn identity_file(&self) -> PathBuf {
        self.dir.join(match self.results {
            Some(_) => "manifest.json",
            None => IDENTITY,
        })
    }

    /// The file that holds its calibration and physics (for a message).
    pub(crate) fn info_file(&self) -> PathBuf {
        self.dir.join(match self.results {
            Some(_) => "manifest.json",
            None => "info.json",
        })
    }

    /// The oracle it holds, and the file it came from (for a message).
    pub(crate) fn oracle(&self) -> Result<(Vec<OracleRecord>, PathBuf)> {
        let path = self.dir.join(ORACLE);
        let oracle = match &self.results {
            Some(results) => results.records.oracle.clone(),
            None => read_oracle(&path)?,
        };
        Ok((oracle, path))
    }

    /// The optimum it holds (empty when it has none: a shard other than 0, an older folder).
    pub(crate) fn optimum(&self) -> Result<Vec<OptimumRecord>> {
        match &self.results {
            Some(results) => Ok(results.records.optimum.clone()),
            None => Ok(read_optional_optimum(&self.dir.join(OPTIMUM))?.unwrap_or_default()),
        }
    }

    /// Its finished tasks, by id (a shard's read with `run`, the merged run's description).
    pub(crate) fn tasks(&self, run: &RunDescription) -> Result<Vec<(String, TaskRecords)>> {
        match &self.results {
            Some(results) => Ok(tasks_of_results(&self.identity, results)),
            None => Partial::tasks_in(&self.dir, run),
        }
    }
}

/// The identity a finished results folder was computed under (its manifest's config and model
/// fingerprint; no shard).
pub(crate) fn identity_of_results(
    dir: &Path,
    results: &crate::records::store::ResultsFolder,
) -> Result<RunIdentity> {
    let manifest = &results.manifest;
    let config = serde_json::from_value(manifest.config.clone()).map_err(|err| Error::Results {
        path: dir.join("manifest.json"),
        message: format!("its config: {}", crate::error::one_line(&err.to_string())),
    })?;
    Ok(RunIdentity {
        config,
        shard: None,
        model_fnv1a: manifest.info.model_fnv1a.clone().unwrap_or_default(),
        model_compiled_fnv1a: manifest.info.model_compiled_fnv1a.clone(),
        modules: manifest.records.setup.modules,
    })
}

/// A finished results folder's records split into the tasks of the config it was computed
/// under, by id: each task's records are those of its method, seed and scenarios (poses: seed
/// 0's), with the physics steps its manifest recorded for it.
pub(crate) fn tasks_of_results(
    identity: &RunIdentity,
    results: &crate::records::store::ResultsFolder,
) -> Vec<(String, TaskRecords)> {
    let records = &results.records;
    let steps = results.manifest.info.physics.as_ref();
    super::runner::tasks(&identity.config)
        .into_iter()
        .map(|task| {
            let mine = |method: Method, seed: u32, scenario: usize| {
                method == task.method && seed == task.seed && task.group.contains(&scenario)
            };
            let owned = RunRecords {
                episodes: (records.episodes.iter())
                    .filter(|r| mine(r.key.method, r.key.seed, r.key.scenario))
                    .cloned()
                    .collect(),
                greedy: (records.greedy.iter())
                    .filter(|r| mine(r.key.method, r.key.seed, r.key.scenario))
                    .cloned()
                    .collect(),
                front: (records.front.iter())
                    .filter(|r| mine(r.method, r.seed, r.scenario))
                    .cloned()
                    .collect(),
                poses: (records.poses.iter())
                    .filter(|r| mine(r.method, 0, r.scenario))
                    .cloned()
                    .collect(),
                diagnostics: (records.diagnostics.iter())
                    .filter(|r| mine(r.method, r.seed, r.scenario))
                    .cloned()
                    .collect(),
                oracle: Vec::new(),
                optimum: Vec::new(),
            };
            let id = task.id().to_string();
            let physics_steps = steps.and_then(|p| p.task_physics_steps.get(&id).copied());
            (
                id,
                TaskRecords {
                    records: owned,
                    physics_steps,
                },
            )
        })
        .collect()
}

/// The dotted paths of the values that differ between two identities, down to the leaves of
/// nested tables (a list is one value).
///
/// ```
/// use snakegait::experiment::partial::differing_keys;
/// let a = serde_json::json!({"config": {"seeds": 2, "episodes": 40, "dqn": {"gamma": 0.9}}});
/// let b = serde_json::json!({"config": {"seeds": 2, "episodes": 50, "dqn": {"gamma": 0.8}}});
/// assert_eq!(differing_keys(&a, &b), ["config.dqn.gamma", "config.episodes"]);
/// ```
#[must_use]
pub fn differing_keys(a: &Value, b: &Value) -> Vec<String> {
    let empty = serde_json::Map::new();
    let keys = |v: &Value| {
        v.as_object()
            .unwrap_or(&empty)
            .keys()
            .cloned()
            .collect::<Vec<_>>()
    };
    let mut names: Vec<String> = keys(a).into_iter().chain(keys(b)).collect();
    names.sort();
    names.dedup();
    let mut out = Vec::new();
    for name in names {
        match (&a[&name], &b[&name]) {
            (x, y) if x == y => {}
            (x @ Value::Object(_), y @ Value::Object(_)) => out.extend(
                differing_keys(x, y)
                    .into_iter()
                    .map(|k| format!("{name}.{k}")),
            ),
            _ => out.push(name),
        }
    }
    out
}

/// Task ids for a check: which of `expected` are missing from `found`, and which of `found` are
/// not expected.
pub(crate) fn missing_and_foreign(
    expected: &[String],
    found: &[String],
) -> (Vec<String>, Vec<String>) {
    let missing = expected
        .iter()
        .filter(|id| !found.contains(id))
        .cloned()
        .collect();
    let foreign = found
        .iter()
        .filter(|id| !expected.contains(id))
        .cloned()
        .collect();
    (missing, foreign)
}

/// The tasks of shard `index` of `count`: every `count`-th task from the `index`-th, in the
/// config's task order.
///
/// ```
/// use snakegait::experiment::partial::shard_of;
/// assert_eq!(shard_of(&[0, 1, 2, 3, 4], 1, 2), [1, 3]);
/// ```
pub fn shard_of<T: Clone>(tasks: &[T], index: usize, count: usize) -> Vec<T> {
    tasks
        .iter()
        .skip(index)
        .step_by(count.max(1))
        .cloned()
        .collect()
}

/// Task ids of `tasks` (see [`Task::id`]).
#[must_use]
pub fn ids(tasks: &[Task]) -> Vec<String> {
    tasks.iter().map(|t| t.id().to_string()).collect()
}
