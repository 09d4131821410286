//! A results folder on disk (README, "Results folder"): encoding tables, reading a folder's
//! manifest and records, and writing files so that nothing the tool does not own is touched:
//! each file atomically through an unpredictable temporary name, a whole folder staged and
//! renamed into place, every tool-owned name checked before it is written through.

use super::columns::{
    optimum_poses_frame, read_episodes, read_front, read_optional_diagnostics,
    read_optional_optimum, read_oracle, read_poses, DIAGNOSTICS, EPISODES, FRONT, OPTIMUM,
    OPTIMUM_POSES_FILE, ORACLE, POSES,
};
use super::manifest::Manifest;
use super::schema::Schema;
use super::{OptimumRecord, RunDescription, RunRecords};
use crate::error::{Error, Result};
use polars::prelude::*;
use std::io::Write;
use std::path::Path;

/// A file of a results folder, by name, with its bytes.
pub struct OutputFile {
    /// File name inside the results folder.
    pub name: String,
    /// Contents.
    pub bytes: Vec<u8>,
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

/// `frame` as CSV.
pub(crate) fn csv_bytes(frame: &mut DataFrame) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    CsvWriter::new(&mut bytes).finish(frame)?;
    Ok(bytes)
}

/// `frame` as Parquet.
pub(crate) fn parquet_bytes(frame: &mut DataFrame) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    ParquetWriter::new(&mut bytes).finish(frame)?;
    Ok(bytes)
}

/// `manifest.json`'s bytes: pretty JSON and a final newline.
pub(crate) fn manifest_file(manifest: &Manifest) -> Result<OutputFile> {
    let text = serde_json::to_string_pretty(manifest)?;
    Ok(OutputFile {
        name: "manifest.json".into(),
        bytes: (text + "\n").into_bytes(),
    })
}

/// The top-level files a results folder holds (README, "Results folder"), and its folders
/// ([`RESULTS_FOLDERS`]).
const RESULTS_FILES: [&str; 28] = [
    "episodes.parquet",
    "episodes.csv",
    "greedy.parquet",
    "greedy.csv",
    "oracle.parquet",
    "oracle.csv",
    "optimum.parquet",
    "optimum.csv",
    "front.parquet",
    "front.csv",
    "poses.parquet",
    "optimum_poses.parquet",
    "diagnostics.parquet",
    "diagnostics.csv",
    "table4.parquet",
    "table4.csv",
    "steady_state.csv",
    "curves.csv",
    "hypervolume.csv",
    "yardstick.csv",
    "best_front.csv",
    "claims.csv",
    "claim_seeds.csv",
    "normalization.csv",
    "manifest.json",
    "report.html",
    "figures",
    "clips",
];

/// The folders of a results folder and the endings of the files they hold: `figures/` the
/// figures, `clips/` the rendered clips and stills (README, "Rendering").
const RESULTS_FOLDERS: [(&str, &[&str]); 2] =
    [("figures", &[".svg", ".png"]), ("clips", &[".png"])];

/// Whether `name` is a temporary file [`write_atomically`] makes beside a results file
/// (`.<result name>.tmp-<16 hex digits>`).
///
/// ```
/// use snakegait::records::store::is_own_temporary;
/// assert!(is_own_temporary(".table4.csv.tmp-00ff00ff00ff00ff"));
/// assert!(!is_own_temporary(".notes.txt.tmp-00ff00ff00ff00ff"));
/// assert!(!is_own_temporary(".table4.csv.tmp-mine"));
/// ```
#[must_use]
pub fn is_own_temporary(name: &str) -> bool {
    temporary_stem(name).is_some_and(|stem| RESULTS_FILES.contains(&stem))
}

/// The file a temporary name of [`write_atomically`] (or a task's staging folder) stands
/// for: `STEM` of `.STEM.tmp-<16 hex digits>`.
pub(crate) fn temporary_stem(name: &str) -> Option<&str> {
    let (stem, suffix) = name.strip_prefix('.')?.rsplit_once(".tmp-")?;
    (suffix.len() == 16 && suffix.chars().all(|c| c.is_ascii_hexdigit())).then_some(stem)
}

/// "holds N file(s) snakegait did not write (the first five, ...)": the start of the message
/// refusing a folder with `foreign` entries.
pub(crate) fn foreign_files_held(foreign: &[String]) -> String {
    let shown: Vec<&str> = foreign.iter().take(5).map(String::as_str).collect();
    format!(
        "holds {} file(s) snakegait did not write ({}{})",
        foreign.len(),
        shown.join(", "),
        if foreign.len() > shown.len() {
            ", ..."
        } else {
            ""
        }
    )
}

/// The entries of results folder `dir` that snakegait did not write, relative to `dir` (empty
/// when there are none): replacing the folder would delete them.
pub(crate) fn foreign_entries(dir: &Path) -> Result<Vec<String>> {
    let mut foreign = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|err| Error::io(dir, err))? {
        let entry = entry.map_err(|err| Error::io(dir, err))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let kind = entry.file_type().map_err(|err| Error::io(dir, err))?;
        if is_own_temporary(&name) && kind.is_file() {
            // a `report` writing beside a starting run, or one that was killed mid-write
            continue;
        }
        let folder = RESULTS_FOLDERS.iter().find(|(folder, _)| *folder == name);
        if !RESULTS_FILES.contains(&name.as_str()) {
            foreign.push(name);
        } else if let Some((_, endings)) = folder {
            let path = entry.path();
            if path.is_symlink() || !path.is_dir() {
                foreign.push(name);
                continue;
            }
            for inner in std::fs::read_dir(&path).map_err(|err| Error::io(&path, err))? {
                let inner = inner.map_err(|err| Error::io(&path, err))?;
                let file = inner.file_name().to_string_lossy().into_owned();
                let ours = |name: &str| endings.iter().any(|ending| name.ends_with(ending));
                let written = (ours(&file) || temporary_stem(&file).is_some_and(ours))
                    && inner.file_type().is_ok_and(|t| t.is_file());
                if !written {
                    foreign.push(format!("{name}/{file}"));
                }
            }
        } else if !kind.is_file() {
            // a folder or a link under a result's name holds the user's files, not ours
            foreign.push(format!("{name} (not a regular file)"));
        }
    }
    foreign.sort();
    Ok(foreign)
}

/// The path of output file `name` inside folder `dir`: the one place every output path is built.
/// `name` must be relative and made of plain components (no `..`, no root), and no existing
/// component below `dir` may be a symbolic link, so nothing written through it can land outside
/// `dir`.
///
/// ```
/// use snakegait::records::store::inside;
/// let dir = std::path::Path::new("results/x");
/// assert_eq!(inside(dir, "figures/a.svg").unwrap(), dir.join("figures/a.svg"));
/// for bad in ["../a", "/etc/passwd", "figures/../../a", ""] {
///     assert!(inside(dir, bad).is_err(), "{bad}");
/// }
/// ```
pub fn inside(dir: &Path, name: &str) -> Result<std::path::PathBuf> {
    use std::path::Component;
    let refuse = |why: &str| Error::Results {
        path: dir.join(name),
        message: format!("output file name {name:?} {why}; nothing written"),
    };
    let relative = Path::new(name);
    if name.is_empty()
        || !relative
            .components()
            .all(|c| matches!(c, Component::Normal(_)))
    {
        return Err(refuse("would leave the results folder"));
    }
    let mut path = dir.to_path_buf();
    for component in relative.components() {
        path.push(component);
        if path
            .symlink_metadata()
            .is_ok_and(|meta| meta.file_type().is_symlink())
        {
            return Err(refuse("passes through a symbolic link"));
        }
    }
    Ok(path)
}

/// What a tool-owned name must be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Owned {
    /// A folder (not a link to one).
    Folder,
    /// A regular file (not a link to one).
    File,
}

/// Refuses whatever stands at `path` if it is not what the tool makes there (a symbolic link, or
/// a file where a folder belongs): it is named and left as it is. Nothing at `path` is fine.
pub(crate) fn refuse_planted(path: &Path, kind: Owned) -> Result<()> {
    let planted = std::fs::symlink_metadata(path).ok().filter(|m| {
        m.file_type().is_symlink()
            || (kind == Owned::Folder && !m.is_dir())
            || (kind == Owned::File && !m.is_file())
    });
    match planted {
        Some(_) => Err(Error::Results {
            path: path.to_path_buf(),
            message: format!(
                "is not a {} snakegait made (a link or another kind of file); it is left as it is: remove it or choose another --out",
                if kind == Owned::Folder { "folder" } else { "file" }
            ),
        }),
        None => Ok(()),
    }
}

/// Makes folder `relative` below `base`, one component at a time, each a real folder: a link
/// planted at any component (before or while the run proceeds) is refused, never followed.
/// `base` itself is checked too. Between a component's check and the next write a link could
/// still be swapped in (std has no `openat`); the window is one system call wide.
pub(crate) fn own_folder(base: &Path, relative: &Path) -> Result<std::path::PathBuf> {
    refuse_planted(base, Owned::Folder)?;
    let mut path = base.to_path_buf();
    for component in relative.components() {
        path.push(component);
        match std::fs::create_dir(&path) {
            Ok(()) => {}
            Err(err) if err.kind() == std::io::ErrorKind::AlreadyExists => {}
            Err(err) => return Err(Error::io(&path, err)),
        }
        refuse_planted(&path, Owned::Folder)?;
    }
    Ok(path)
}

/// Writes `bytes` to the new file `path`, created only if nothing is there (`O_EXCL`: a link
/// planted at the name is never written through).
pub(crate) fn write_new(path: &Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write;
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
        .and_then(|mut file| file.write_all(bytes))
        .map_err(|err| Error::io(path, err))
}

fn write_into(dir: &Path, files: &[OutputFile]) -> Result<()> {
    for file in files {
        let path = inside(dir, &file.name)?;
        let parent = Path::new(&file.name).parent().unwrap_or(Path::new(""));
        own_folder(dir, parent)?;
        write_new(&path, &file.bytes)?;
    }
    Ok(())
}

/// Writes `files` as the folder `dir` atomically: into `staging` (a fresh folder on the same file
/// system), then renamed into place; an earlier folder `dir` is moved aside first and removed
/// only once the new one is in place. `still_ours` checks the earlier folder once the new one is
/// staged, immediately before the swap: a folder that gained a file meanwhile is refused and left
/// as it is, the new folder kept in `staging`.
pub(crate) fn write_folder(
    dir: &Path,
    staging: &Path,
    files: &[OutputFile],
    still_ours: impl Fn(&Path) -> Result<()>,
) -> Result<()> {
    let _ = std::fs::remove_dir_all(staging);
    let (Some(parent), Some(name)) = (staging.parent(), staging.file_name()) else {
        return Err(Error::io(staging, std::io::ErrorKind::InvalidInput.into()));
    };
    own_folder(parent, Path::new(name))?;
    write_into(staging, files)?;
    if std::fs::symlink_metadata(dir).is_ok() {
        still_ours(dir)?;
    }
    let old = staging.with_file_name(format!(
        "{}.old",
        staging
            .file_name()
            .map_or("staging".into(), |n| n.to_string_lossy())
    ));
    let _ = std::fs::remove_dir_all(&old);
    refuse_planted(&old, Owned::Folder)?;
    if dir.exists() {
        std::fs::rename(dir, &old).map_err(|err| Error::io(dir, err))?;
    }
    if let Err(err) = std::fs::rename(staging, dir) {
        if old.exists() {
            let _ = std::fs::rename(&old, dir);
        }
        return Err(Error::io(dir, err));
    }
    let _ = std::fs::remove_dir_all(&old);
    Ok(())
}

/// The files of records under `stem` of `schema`: `<stem>.parquet`, and `<stem>.csv` where the
/// schema has one.
fn schema_files<R>(
    schema: &Schema<R>,
    stem: &str,
    records: &[R],
    run: Option<&RunDescription>,
) -> Result<Vec<OutputFile>> {
    let mut frame = schema.frame(records, run)?;
    if schema.csv {
        return Ok(OutputFile::parquet_and_csv(stem, &mut frame)?.into());
    }
    Ok(vec![OutputFile {
        name: format!("{stem}.parquet"),
        bytes: parquet_bytes(&mut frame)?,
    }])
}

/// The record files of a run, encoded as their declarations say ([`super::columns`]).
pub(crate) fn record_files(run: &RunDescription, records: &RunRecords) -> Result<Vec<OutputFile>> {
    let keyed = Some(run);
    let mut files = Vec::new();
    files.extend(schema_files(
        &EPISODES,
        EPISODES.stems[0],
        &records.episodes,
        keyed,
    )?);
    files.extend(schema_files(
        &EPISODES,
        EPISODES.stems[1],
        &records.greedy,
        keyed,
    )?);
    files.extend(schema_files(
        &ORACLE,
        ORACLE.stems[0],
        &records.oracle,
        None,
    )?);
    files.extend(schema_files(
        &OPTIMUM,
        OPTIMUM.stems[0],
        &records.optimum,
        None,
    )?);
    files.extend(schema_files(&FRONT, FRONT.stems[0], &records.front, keyed)?);
    files.extend(schema_files(
        &DIAGNOSTICS,
        DIAGNOSTICS.stems[0],
        &records.diagnostics,
        keyed,
    )?);
    files.extend(schema_files(&POSES, POSES.stems[0], &records.poses, keyed)?);
    files.push(optimum_poses_file(&records.optimum)?);
    Ok(files)
}

/// `optimum_poses.parquet`: the optimum sequences' gait animations.
pub(crate) fn optimum_poses_file(optimum: &[OptimumRecord]) -> Result<OutputFile> {
    Ok(OutputFile {
        name: OPTIMUM_POSES_FILE.into(),
        bytes: parquet_bytes(&mut optimum_poses_frame(optimum)?)?,
    })
}

/// Writes `files` into results folder `dir`, each atomically; every path is checked before the
/// first write, so a refused one changes nothing.
pub fn write_files(dir: &Path, output: &[OutputFile]) -> Result<()> {
    let paths = output
        .iter()
        .map(|file| inside(dir, &file.name))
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
    let text = super::io::read_regular_to_string(&manifest_path)?;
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
        super::io::read_regular_to_string(&dir.join("manifest.json"))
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
            optimum: read_optional_optimum(&dir.join("optimum.parquet"))?.unwrap_or_default(),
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
