//! Reading a record file's bytes: regular files only, Parquet frames, and typed access to a
//! frame's columns with errors naming the file, the column and the row. What the columns are is
//! declared in [`super::columns`].

use crate::error::{Error, Result};
use polars::prelude::*;
use std::path::Path;

/// A frame from columns of equal length.
pub(crate) fn frame(columns: Vec<Column>) -> Result<DataFrame> {
    Ok(DataFrame::new_infer_height(columns)?)
}

/// Opens `path` for reading only if it is a regular file: a FIFO would block the reader forever,
/// a device or a planted symlink would read what snakegait did not write.
pub(crate) fn open_regular(path: &Path) -> Result<std::fs::File> {
    let meta = std::fs::symlink_metadata(path).map_err(|err| Error::io(path, err))?;
    if !meta.file_type().is_file() {
        return Err(Error::Results {
            path: path.to_path_buf(),
            message: "is not a regular file; snakegait reads only the files it wrote".into(),
        });
    }
    std::fs::File::open(path).map_err(|err| Error::io(path, err))
}

/// Reads a regular file's text (see [`open_regular`]).
pub(crate) fn read_regular_to_string(path: &Path) -> Result<String> {
    let mut text = String::new();
    std::io::Read::read_to_string(&mut open_regular(path)?, &mut text)
        .map_err(|err| Error::io(path, err))?;
    Ok(text)
}

/// Reads a Parquet file, failing with its path.
pub(crate) fn read_parquet(path: &Path) -> Result<DataFrame> {
    let file = open_regular(path)?;
    ParquetReader::new(file)
        .finish()
        .map_err(|err| Error::Results {
            path: path.to_path_buf(),
            message: crate::error::one_line(&err.to_string()),
        })
}

/// Typed access to one frame's columns, every error naming the file and the column.
pub(crate) struct Columns<'a> {
    path: &'a Path,
    frame: &'a DataFrame,
}

impl<'a> Columns<'a> {
    /// Columns of `frame`, read from `path`.
    pub(crate) fn new(path: &'a Path, frame: &'a DataFrame) -> Self {
        Columns { path, frame }
    }

    /// An error naming the file and `column`.
    pub(crate) fn error(&self, column: &str, message: String) -> Error {
        Error::Results {
            path: self.path.to_path_buf(),
            message: format!("column '{column}': {message}"),
        }
    }

    /// Whether the frame has a column `name`.
    pub(crate) fn has(&self, name: &str) -> bool {
        self.frame.column(name).is_ok()
    }

    fn column(&self, name: &str) -> Result<&'a Column> {
        self.frame
            .column(name)
            .map_err(|_| self.error(name, "missing".into()))
    }

    /// The non-null values of column `name`, read by `typed` (polars' typed view, which fails
    /// for another type).
    fn typed<T>(
        &self,
        name: &str,
        expected: &str,
        typed: impl Fn(&'a Column) -> PolarsResult<Vec<Option<T>>>,
    ) -> Result<Vec<T>> {
        let column = self.column(name)?;
        let values = typed(column).map_err(|_| {
            self.error(
                name,
                format!("expected {expected}, found {}", column.dtype()),
            )
        })?;
        values
            .into_iter()
            .enumerate()
            .map(|(row, v)| v.ok_or_else(|| self.error(name, format!("null in row {row}"))))
            .collect()
    }

    /// A Float64 column without nulls, every value finite (a record is a measurement: NaN or
    /// infinity means a damaged file, and no table or figure can be derived from it).
    pub(crate) fn f64(&self, name: &str) -> Result<Vec<f64>> {
        let values = self.typed(name, "Float64", |c| Ok(c.f64()?.iter().collect()))?;
        self.finite(name, values.iter().copied().map(Some))?;
        Ok(values)
    }

    /// The first non-finite value of column `name`, as the error naming its row.
    fn finite(&self, name: &str, values: impl Iterator<Item = Option<f64>>) -> Result<()> {
        for (row, value) in values.enumerate() {
            if let Some(v) = value.filter(|v| !v.is_finite()) {
                return Err(self.error(name, format!("non-finite value {v} in row {row}")));
            }
        }
        Ok(())
    }

    /// An Int64 column without nulls.
    pub(crate) fn i64(&self, name: &str) -> Result<Vec<i64>> {
        self.typed(name, "Int64", |c| Ok(c.i64()?.iter().collect()))
    }

    /// A Boolean column without nulls.
    pub(crate) fn bool(&self, name: &str) -> Result<Vec<bool>> {
        self.typed(name, "Boolean", |c| Ok(c.bool()?.iter().collect()))
    }

    /// A String column without nulls.
    pub(crate) fn str(&self, name: &str) -> Result<Vec<String>> {
        self.typed(name, "String", |c| {
            Ok(c.str()?.iter().map(|v| v.map(str::to_string)).collect())
        })
    }

    /// A Float64 column that may hold nulls, every value finite.
    pub(crate) fn optional_f64(&self, name: &str) -> Result<Vec<Option<f64>>> {
        let column = self.column(name)?;
        let values: Vec<Option<f64>> = column
            .f64()
            .map(|c| c.iter().collect())
            .map_err(|_| self.error(name, format!("expected Float64, found {}", column.dtype())))?;
        self.finite(name, values.iter().copied())?;
        Ok(values)
    }

    /// An Int64 column without nulls, its values in `0..=max`.
    pub(crate) fn unsigned(&self, name: &str, max: u64) -> Result<Vec<u64>> {
        self.i64(name)?
            .into_iter()
            .map(|v| self.in_range(name, v, max))
            .collect()
    }

    /// An Int64 column that may hold nulls, its values in `0..=max`.
    pub(crate) fn optional_unsigned(&self, name: &str, max: u64) -> Result<Vec<Option<u64>>> {
        let column = self.column(name)?;
        let values = column
            .i64()
            .map_err(|_| self.error(name, format!("expected Int64, found {}", column.dtype())))?;
        values
            .iter()
            .map(|v| v.map(|v| self.in_range(name, v, max)).transpose())
            .collect()
    }

    fn in_range(&self, name: &str, value: i64, max: u64) -> Result<u64> {
        u64::try_from(value)
            .ok()
            .filter(|&v| v <= max)
            .ok_or_else(|| self.error(name, format!("value {value} out of range")))
    }
}
