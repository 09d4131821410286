//! Encoding tables, and writing a whole results folder (README, "Results folder") into a temporary
//! sibling folder that is renamed into place, so an interrupted or failed run never leaves a
//! half-written folder.

use super::OutputFile;
use crate::error::{Error, Result};
use polars::prelude::*;
use std::path::Path;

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
pub(crate) fn manifest_file(manifest: &crate::records::manifest::Manifest) -> Result<OutputFile> {
    let text = serde_json::to_string_pretty(manifest)?;
    Ok(OutputFile {
        name: "manifest.json".into(),
        bytes: (text + "\n").into_bytes(),
    })
}

/// The top-level files a results folder holds (README, "Results folder"); `figures/` holds only
/// `.svg` and `.png` files.
const RESULTS_FILES: [&str; 26] = [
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
    "normalization.csv",
    "manifest.json",
    "report.html",
    "figures",
];

/// Whether `name` is a temporary file [`super::write_atomically`] makes beside a results file
/// (`.<result name>.tmp-<16 hex digits>`).
///
/// ```
/// use snakegait::report::files::is_own_temporary;
/// assert!(is_own_temporary(".table4.csv.tmp-00ff00ff00ff00ff"));
/// assert!(!is_own_temporary(".notes.txt.tmp-00ff00ff00ff00ff"));
/// assert!(!is_own_temporary(".table4.csv.tmp-mine"));
/// ```
#[must_use]
pub fn is_own_temporary(name: &str) -> bool {
    temporary_stem(name).is_some_and(|stem| RESULTS_FILES.contains(&stem))
}

/// The file a temporary name of [`super::write_atomically`] (or a task's staging folder) stands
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
        if !RESULTS_FILES.contains(&name.as_str()) {
            foreign.push(name);
        } else if name != "figures" && !kind.is_file() {
            // a folder or a link under a result's name holds the user's files, not ours
            foreign.push(format!("{name} (not a regular file)"));
        } else if name == "figures" {
            let figures = entry.path();
            if figures.is_symlink() || !figures.is_dir() {
                foreign.push(name);
                continue;
            }
            for figure in std::fs::read_dir(&figures).map_err(|err| Error::io(&figures, err))? {
                let figure = figure.map_err(|err| Error::io(&figures, err))?;
                let file = figure.file_name().to_string_lossy().into_owned();
                let figure_file = |name: &str| name.ends_with(".svg") || name.ends_with(".png");
                let drawn = (figure_file(&file) || temporary_stem(&file).is_some_and(figure_file))
                    && figure.file_type().is_ok_and(|t| t.is_file());
                if !drawn {
                    foreign.push(format!("figures/{file}"));
                }
            }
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
/// use snakegait::report::files::inside;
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
