//! Encoding tables, and writing a whole results folder (README, "Results folder") into a temporary
//! sibling folder that is renamed into place, so an interrupted or failed run never leaves a
//! half-written folder.

use super::OutputFile;
use crate::error::{Error, Result};
use crate::records::io::polars_error;
use polars::prelude::*;
use std::path::{Path, PathBuf};

/// `frame` as CSV.
pub fn csv_bytes(frame: &mut DataFrame) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    CsvWriter::new(&mut bytes)
        .finish(frame)
        .map_err(polars_error)?;
    Ok(bytes)
}

/// `frame` as Parquet.
pub fn parquet_bytes(frame: &mut DataFrame) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    ParquetWriter::new(&mut bytes)
        .finish(frame)
        .map_err(polars_error)?;
    Ok(bytes)
}

/// `manifest.json`'s bytes: pretty JSON and a final newline.
pub fn manifest_file(manifest: &serde_json::Value) -> Result<OutputFile> {
    let text =
        serde_json::to_string_pretty(manifest).map_err(|err| Error::Table(err.to_string()))?;
    Ok(OutputFile {
        name: "manifest.json".into(),
        bytes: (text + "\n").into_bytes(),
    })
}

fn write_into(dir: &Path, files: &[OutputFile]) -> Result<()> {
    for file in files {
        let path = dir.join(&file.name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|err| Error::io(parent, err))?;
        }
        std::fs::write(&path, &file.bytes).map_err(|err| Error::io(&path, err))?;
    }
    Ok(())
}

/// Writes `files` as the folder `dir` atomically, replacing an earlier folder of the same name.
pub fn write_folder(dir: &Path, files: &[OutputFile]) -> Result<()> {
    let parent = dir
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|err| Error::io(parent, err))?;
    let name = dir
        .file_name()
        .ok_or_else(|| Error::io(dir, std::io::Error::other("not a folder name")))?
        .to_string_lossy()
        .into_owned();
    let sibling =
        |tag: &str| -> PathBuf { parent.join(format!(".{name}.{tag}-{}", std::process::id())) };
    let (tmp, old) = (sibling("tmp"), sibling("old"));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir(&tmp).map_err(|err| Error::io(&tmp, err))?;
    let written = write_into(&tmp, files).and_then(|()| {
        if dir.exists() {
            std::fs::rename(dir, &old).map_err(|err| Error::io(dir, err))?;
        }
        std::fs::rename(&tmp, dir).map_err(|err| Error::io(dir, err))
    });
    if written.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
        if old.exists() && !dir.exists() {
            let _ = std::fs::rename(&old, dir);
        }
    }
    let _ = std::fs::remove_dir_all(&old);
    written
}
