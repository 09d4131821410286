//! The results folder (SPEC 9), written into a temporary sibling folder and renamed into place, so
//! an interrupted or failed run never leaves a half-written folder.

use super::tables::polars_error;
use crate::error::{Error, Result};
use polars::prelude::*;
use std::path::{Path, PathBuf};

/// Everything that goes into a results folder.
pub struct ResultFiles {
    /// `episodes.parquet` + `episodes.csv`.
    pub episodes: DataFrame,
    /// `greedy.parquet` + `greedy.csv`: the greedy evaluations, with the episodes' columns.
    pub greedy: DataFrame,
    /// `table4.parquet` + `table4.csv`.
    pub table4: DataFrame,
    /// `steady_state.csv`.
    pub steady_state: DataFrame,
    /// `curves.csv`.
    pub curves: DataFrame,
    /// `normalization.csv`.
    pub normalization: DataFrame,
    /// `manifest.json`.
    pub manifest: serde_json::Value,
}

fn create(path: &Path) -> Result<std::fs::File> {
    std::fs::File::create(path).map_err(|err| Error::io(path, err))
}

fn write_csv(dir: &Path, name: &str, frame: &mut DataFrame) -> Result<()> {
    let path = dir.join(name);
    CsvWriter::new(create(&path)?)
        .finish(frame)
        .map_err(polars_error)
}

fn write_parquet(dir: &Path, name: &str, frame: &mut DataFrame) -> Result<()> {
    let path = dir.join(name);
    ParquetWriter::new(create(&path)?)
        .finish(frame)
        .map_err(polars_error)?;
    Ok(())
}

impl ResultFiles {
    fn write_into(mut self, dir: &Path) -> Result<()> {
        write_parquet(dir, "episodes.parquet", &mut self.episodes)?;
        write_csv(dir, "episodes.csv", &mut self.episodes)?;
        write_parquet(dir, "greedy.parquet", &mut self.greedy)?;
        write_csv(dir, "greedy.csv", &mut self.greedy)?;
        write_parquet(dir, "table4.parquet", &mut self.table4)?;
        write_csv(dir, "table4.csv", &mut self.table4)?;
        write_csv(dir, "steady_state.csv", &mut self.steady_state)?;
        write_csv(dir, "curves.csv", &mut self.curves)?;
        write_csv(dir, "normalization.csv", &mut self.normalization)?;
        let manifest = serde_json::to_string_pretty(&self.manifest)
            .map_err(|err| Error::Table(err.to_string()))?;
        let path = dir.join("manifest.json");
        std::fs::write(&path, manifest + "\n").map_err(|err| Error::io(&path, err))
    }

    /// Writes every file into `dir` atomically, replacing an earlier folder of the same name.
    pub fn write(self, dir: &Path) -> Result<()> {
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
        let written = self.write_into(&tmp).and_then(|()| {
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
}
