//! Everything derived from a run's records, and the files that hold it: Table 4, steady state,
//! learning curves (polars), the rollout CSV, and the results folder itself.
//!
//! The report reads nothing but [`crate::records`] and its own [`Settings`]: a run produces its
//! tables through [`derive()`], and `snakegait report RESULTS_DIR` ([`rewrite`]) produces the same
//! bytes from the folder's Parquet files and manifest, with no simulation.

pub mod animation;
pub(crate) mod claims;
pub mod converge;
pub(crate) mod figures;
pub mod files;
pub(crate) mod front;
pub mod page;
pub(crate) mod series;
pub mod stats;
pub mod tables;
pub(crate) mod yardstick;

use crate::error::{Error, Result};
use crate::records::io::{
    diagnostics_frame, episodes_frame, front_frame, optimum_frame, optimum_poses_frame,
    oracle_frame, poses_frame, read_episodes, read_front, read_optional_diagnostics, read_oracle,
    read_poses, OPTIMUM_POSES,
};
use crate::records::manifest::Manifest;
use crate::records::{OptimumRecord, RunDescription, RunRecords};
use files::{csv_bytes, parquet_bytes};
use polars::prelude::DataFrame;
use std::io::Write;
use std::path::Path;

pub use crate::records::ReportSettings as Settings;

/// A file of a results folder, by name, with its bytes.
pub struct OutputFile {
    /// File name inside the results folder.
    pub name: String,
    /// Contents.
    pub bytes: Vec<u8>,
}

/// The derived tables of a run, encoded.
pub struct Derived {
    /// Table 4 (for the terminal).
    pub table4: DataFrame,
    /// `table4.parquet`, `table4.csv`, `steady_state.csv`, `curves.csv`, `hypervolume.csv`,
    /// `claims.csv`, `figures/*.svg` and `*.png`, `report.html`.
    pub files: Vec<OutputFile>,
}

impl OutputFile {
    /// `<stem>.parquet` and `<stem>.csv` of one frame.
    pub(crate) fn parquet_and_csv(stem: &str, frame: &mut DataFrame) -> Result<[OutputFile; 2]> {
        Ok([
            OutputFile {
                name: format!("{stem}.parquet"),
                bytes: parquet_bytes(frame)?,
            },
            OutputFile::csv(stem, frame)?,
        ])
    }

    /// `<stem>.csv` of one frame.
    pub(crate) fn csv(stem: &str, frame: &mut DataFrame) -> Result<OutputFile> {
        Ok(OutputFile {
            name: format!("{stem}.csv"),
            bytes: csv_bytes(frame)?,
        })
    }
}

/// The record tables of a run, encoded: `episodes`, `greedy`, `oracle`, `optimum`, `front` and
/// `diagnostics`, Parquet and CSV, and `poses` and `optimum_poses` (Parquet only: only animations
/// read them).
pub(crate) fn record_files(run: &RunDescription, records: &RunRecords) -> Result<Vec<OutputFile>> {
    let mut files = Vec::new();
    for (stem, mut frame) in [
        ("episodes", episodes_frame(&records.episodes, run)?),
        ("greedy", episodes_frame(&records.greedy, run)?),
        ("oracle", oracle_frame(&records.oracle)?),
        ("optimum", optimum_frame(&records.optimum)?),
        ("front", front_frame(&records.front, run)?),
        ("diagnostics", diagnostics_frame(&records.diagnostics, run)?),
    ] {
        files.extend(OutputFile::parquet_and_csv(stem, &mut frame)?);
    }
    files.push(OutputFile {
        name: "poses.parquet".into(),
        bytes: parquet_bytes(&mut poses_frame(&records.poses, run)?)?,
    });
    files.push(optimum_poses_file(&records.optimum)?);
    Ok(files)
}

/// `optimum_poses.parquet`: the optimum sequences' gait animations.
pub(crate) fn optimum_poses_file(optimum: &[OptimumRecord]) -> Result<OutputFile> {
    Ok(OutputFile {
        name: OPTIMUM_POSES.into(),
        bytes: parquet_bytes(&mut optimum_poses_frame(optimum)?)?,
    })
}

/// Every derived table, figure and the page of `records`; `manifest` is the run's
/// `manifest.json`, summarised on the page.
pub fn derive(records: &RunRecords, manifest: &Manifest) -> Result<Derived> {
    let (run, settings) = (&manifest.records, &manifest.report_settings);
    let series = series::phase_series(run, records);
    let mut table4 = tables::table4(run, settings, &records.oracle, &records.optimum, &series)?;
    let mut steady_state = tables::steady_state(run, settings, records, &series)?;
    let claims = claims::claims(run, settings, records, &series);
    let (figures, skipped) = figures::figures(run, settings, records, &series)?;
    let mut animations = animation::animations(run, &records.poses);
    animations.extend(animation::optimum_animations(run, &records.optimum));
    let html = page::page(&page::PageInputs {
        manifest,
        table4: &table4,
        steady_state: &steady_state,
        claims: &claims,
        figures: &figures,
        skipped_figures: &skipped,
        animations: &animations,
    });
    let mut files: Vec<OutputFile> = OutputFile::parquet_and_csv("table4", &mut table4)?.into();
    files.push(OutputFile::csv("steady_state", &mut steady_state)?);
    files.push(OutputFile::csv(
        "curves",
        &mut tables::curves(run, settings, &series)?,
    )?);
    files.extend(optimum_tables(run, settings, records)?);
    files.push(OutputFile::csv(
        "claims",
        &mut claims::claims_frame(&claims)?,
    )?);
    for figure in figures {
        files.extend(figure.files);
    }
    files.extend(animations);
    files.push(OutputFile {
        name: "report.html".into(),
        bytes: html.into_bytes(),
    });
    Ok(Derived { table4, files })
}

/// The tables that read the front, oracle and optimum records alone: `hypervolume.csv`,
/// `yardstick.csv` and `best_front.csv`.
fn optimum_tables(
    run: &RunDescription,
    settings: &Settings,
    records: &RunRecords,
) -> Result<Vec<OutputFile>> {
    Ok(vec![
        OutputFile::csv(
            "hypervolume",
            &mut front::hypervolume_table(run, settings, records)?,
        )?,
        OutputFile::csv(
            "yardstick",
            &mut yardstick::yardstick_table(run, settings, records)?,
        )?,
        OutputFile::csv("best_front", &mut yardstick::best_front_table(records)?)?,
    ])
}

/// The files derived from the records of results folder `dir` (its manifest `manifest`) with
/// `optimum` as its optimum and `front` as its front: every derived file when the folder holds
/// its training records, else (neither `episodes.parquet` nor `greedy.parquet`) the tables and
/// the figure that the front, oracle and optimum records alone give (a committed reference run
/// keeps only those).
pub fn derive_available(
    dir: &Path,
    manifest: &Manifest,
    optimum: &[crate::records::OptimumRecord],
    front: &[crate::records::FrontRecord],
) -> Result<Vec<OutputFile>> {
    let kept = |name: &str| std::fs::symlink_metadata(dir.join(name)).is_ok();
    // a folder that kept either training record file must have both (a missing one is an error)
    if kept("episodes.parquet") || kept("greedy.parquet") {
        let mut folder = ResultsFolder::read(dir)?;
        folder.records.optimum = optimum.to_vec();
        folder.records.front = front.to_vec();
        return Ok(derive(&folder.records, manifest)?.files);
    }
    let run = &manifest.records;
    let records = RunRecords {
        oracle: read_oracle(&dir.join("oracle.parquet"))?,
        front: front.to_vec(),
        optimum: optimum.to_vec(),
        ..RunRecords::default()
    };
    run.check_records(&records, false)
        .map_err(|mismatch| Error::Results {
            path: dir.join(mismatch.file),
            message: mismatch.message,
        })?;
    let mut files = optimum_tables(run, &manifest.report_settings, &records)?;
    files.extend(figures::yardstick_figure(
        run,
        &manifest.report_settings,
        &records,
    )?);
    files.extend(animation::optimum_animations(run, optimum));
    Ok(files)
}

/// Writes `files` into results folder `dir`, each atomically; every path is checked before the
/// first write, so a refused one changes nothing.
pub fn write_files(dir: &Path, output: &[OutputFile]) -> Result<()> {
    let paths = output
        .iter()
        .map(|file| files::inside(dir, &file.name))
        .collect::<Result<Vec<_>>>()?;
    for (file, path) in output.iter().zip(paths) {
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|err| Error::io(parent, err))?;
        }
        write_atomically(&path, &file.bytes)?;
    }
    Ok(())
}

/// Reads and checks results folder `dir`'s `manifest.json`; an error names the file and key.
pub fn read_manifest(dir: &Path) -> Result<Manifest> {
    let manifest_path = dir.join("manifest.json");
    if std::fs::symlink_metadata(&manifest_path).is_err() {
        return Err(Error::Results {
            path: dir.to_path_buf(),
            message: "not a snakegait results folder (no manifest.json)".into(),
        });
    }
    let text = crate::records::io::read_regular_to_string(&manifest_path)?;
    let invalid = |message: String| Error::Results {
        path: manifest_path.clone(),
        message,
    };
    let manifest: Manifest = serde_json::from_str(&text)
        .map_err(|err| invalid(crate::error::one_line(&err.to_string())))?;
    manifest
        .report_settings
        .validate()
        .map_err(|err| invalid(format!("key 'report_settings': {err}")))?;
    manifest
        .records
        .validate()
        .map_err(|err| invalid(format!("key 'records': {err}")))?;
    Ok(manifest)
}

/// The optimum for the terminal: one line per (policy, horizon, weight).
#[must_use]
pub fn optimum_table(optimum: &[crate::records::OptimumRecord]) -> String {
    use std::fmt::Write as _;
    let mut out = String::from(
        "policy       horizon  weight  optimum_u [95 % CI]         shipped_u  best_constant  slots  source                   actions_deg\n",
    );
    for r in optimum {
        let _ = writeln!(
            out,
            "{:<11}  {:<7}  {:>6}  {:.4} [{:.4}, {:.4}]  {:>9.4}  {:.4} (F={:<2})  {:>5}  {:<23}  {}",
            r.policy.name(),
            r.horizon.name(),
            r.weight,
            r.return_u,
            r.return_u_ci_low,
            r.return_u_ci_high,
            r.shipped_return_u,
            r.best_constant_u,
            r.best_constant_freq_deg,
            r.actions_deg.len(),
            r.source.name(),
            r.actions_deg
                .iter()
                .map(f64::to_string)
                .collect::<Vec<_>>()
                .join(" ")
        );
    }
    out
}

/// One line of progress: an optimum just computed and its wall time (`None`: kept from the
/// folder, not computed).
#[must_use]
pub fn optimum_line(r: &crate::records::OptimumRecord, wall_s: Option<f64>) -> String {
    let cost = match wall_s {
        Some(wall_s) => format!("{} physics steps in {wall_s:.1} s", r.physics_steps),
        None => format!("{} physics steps, kept from the folder", r.physics_steps),
    };
    format!(
        "optimum ({} {}, w = {}): {:.4} [{:.4}, {:.4}] at the reference step, {:.4} shipped, best constant {:.4}; {} slots from {}; {cost}",
        r.policy.name(),
        r.horizon.name(),
        r.weight,
        r.return_u,
        r.return_u_ci_low,
        r.return_u_ci_high,
        r.shipped_return_u,
        r.best_constant_u,
        r.actions_deg.len(),
        r.source.name(),
    )
}

/// What a results folder holds: its manifest (with the records' description and the report
/// settings) and its records.
pub struct ResultsFolder {
    /// `manifest.json`.
    pub manifest: Manifest,
    /// The record files.
    pub records: RunRecords,
}

impl ResultsFolder {
    /// Whether `dir` looks like a results folder snakegait wrote (a manifest with its records).
    pub(crate) fn is_results_folder(dir: &Path) -> bool {
        crate::records::io::read_regular_to_string(&dir.join("manifest.json"))
            .ok()
            .and_then(|text| serde_json::from_str::<serde_json::Value>(&text).ok())
            .is_some_and(|m| m.get("records").is_some())
    }

    /// Reads a results folder; an error names the file (and the column or key) that is wrong.
    pub fn read(dir: &Path) -> Result<ResultsFolder> {
        let manifest = read_manifest(dir)?;
        let run = &manifest.records;
        let records = RunRecords {
            episodes: read_episodes(&dir.join("episodes.parquet"), run)?,
            greedy: read_episodes(&dir.join("greedy.parquet"), run)?,
            oracle: read_oracle(&dir.join("oracle.parquet"))?,
            optimum: crate::records::io::read_optional_optimum(&dir.join("optimum.parquet"))?
                .unwrap_or_default(),
            front: read_front(&dir.join("front.parquet"), run)?,
            poses: read_poses(&dir.join("poses.parquet"), run)?,
            diagnostics: read_optional_diagnostics(&dir.join("diagnostics.parquet"), run)?,
        };
        run.check_records(&records, true)
            .map_err(|mismatch| Error::Results {
                path: dir.join(mismatch.file),
                message: mismatch.message,
            })?;
        Ok(ResultsFolder { manifest, records })
    }
}

/// `snakegait report RESULTS_DIR`: recomputes every derived table of the folder from its records
/// and rewrites them (each file atomically); returns the names written. A folder whose training
/// records are not kept (`episodes.parquet` absent: the committed reference runs) gets the tables
/// and the figure its front, oracle and optimum records give ([`derive_available`]). Everything
/// is read and computed before the first write, so a folder that cannot be read is left
/// unchanged.
pub fn rewrite(dir: &Path) -> Result<Vec<String>> {
    let manifest = read_manifest(dir)?;
    let optimum = crate::records::io::read_optional_optimum(&dir.join("optimum.parquet"))?
        .unwrap_or_default();
    let front = read_front(&dir.join("front.parquet"), &manifest.records)?;
    let files = derive_available(dir, &manifest, &optimum, &front)?;
    write_files(dir, &files)?;
    Ok(files.into_iter().map(|f| f.name).collect())
}

/// Writes `contents` to `path` through a temporary sibling file and a rename, so that a failure never
/// leaves a half-written file behind. An existing `path` that is not a regular file (a link, a
/// device, a pipe) is refused and left as it is.
pub fn write_atomically(path: &Path, contents: &[u8]) -> Result<()> {
    if let Ok(existing) = std::fs::symlink_metadata(path) {
        if !existing.is_file() {
            return Err(Error::Results {
                path: path.to_path_buf(),
                message: "is not a regular file (a link, a folder, a device or a pipe); it is left as it is".into(),
            });
        }
    }
    let file_name = path
        .file_name()
        .ok_or_else(|| Error::io(path, std::io::Error::other("not a file path")))?;
    // An unpredictable name, created only if nothing is there (O_EXCL: a link planted at the
    // name is never followed), so a temporary file never writes through to another file.
    let (tmp, file) = (0..16)
        .find_map(|_| {
            let tmp = path.with_file_name(format!(
                ".{}.tmp-{:016x}",
                file_name.to_string_lossy(),
                rand::random::<u64>()
            ));
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&tmp)
            {
                Ok(file) => Some(Ok((tmp, file))),
                Err(err) if err.kind() == std::io::ErrorKind::AlreadyExists => None,
                Err(err) => Some(Err(err)),
            }
        })
        .unwrap_or_else(|| {
            Err(std::io::Error::other(
                "no free temporary name beside it after 16 tries",
            ))
        })
        .map_err(|err| Error::io(path, err))?;
    let mut file = file;
    let written = file
        .write_all(contents)
        .and_then(|()| file.sync_all())
        .and_then(|()| std::fs::rename(&tmp, path));
    written.map_err(|err| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, err)
    })
}
