//! What a record file's declaration is made of: a [`Schema`] lists the file's columns in table
//! order, each with its unit, its meaning and how a record holds it, and from it come the file's
//! writer ([`Schema::frame`]), its reader ([`Schema::read`]) and its column table in the README
//! ([`Schema::markdown`], checked against the README by a test). The declarations themselves are
//! in [`super::columns`].

use super::io::{frame, read_parquet, Columns};
use super::{Method, RunDescription};
use crate::error::{Error, Result};
use polars::prelude::*;
use std::path::Path;

/// The columns of one kind of record file.
pub(crate) struct Schema<R: 'static> {
    /// The files it describes, by stem (`episodes` and `greedy` share one schema).
    pub(crate) stems: &'static [&'static str],
    /// Whether a `.csv` twin is written beside each `.parquet`.
    pub(crate) csv: bool,
    /// A record before any column is read into it: every required column overwrites its field,
    /// so its values are never seen.
    pub(crate) blank: fn() -> R,
    /// The columns, in table order.
    pub(crate) columns: &'static [Field<R>],
}

/// One column: its name, unit and meaning (the README's table), and how a record holds it.
pub(crate) struct Field<R: 'static> {
    pub(crate) name: &'static str,
    /// `-` when the value has none.
    pub(crate) unit: &'static str,
    pub(crate) meaning: &'static str,
    pub(crate) cell: Cell<R>,
    /// What a file written before the column existed reads as (run after every present column is
    /// read); `None`: the column is required.
    pub(crate) absent: Option<fn(&mut R)>,
}

/// How a record's value becomes a column and back. Getters and setters are plain functions, so a
/// declaration is a `static`.
pub(crate) enum Cell<R: 'static> {
    /// The learner's name (String).
    Method(fn(&R) -> Method, fn(&mut R, Method)),
    /// The scenario's name (String), an index into the manifest's scenarios in the record.
    Scenario(fn(&R) -> usize, fn(&mut R, usize)),
    /// The phase's name of (scenario, episode) (String): written only, the manifest's schedules
    /// give it back.
    Phase(fn(&R) -> (usize, u32)),
    /// A count (Int64) no larger than the third value.
    Count(fn(&R) -> u64, fn(&mut R, u64), u64),
    /// A count derived from other fields (Int64): written only.
    DerivedCount(fn(&R) -> u64),
    /// A count that may be null (Int64), no larger than the third value.
    OptionalCount(fn(&R) -> Option<u64>, fn(&mut R, Option<u64>), u64),
    /// A finite real (Float64).
    Real(fn(&R) -> f64, fn(&mut R, f64)),
    /// A finite real that may be null (Float64).
    OptionalReal(fn(&R) -> Option<f64>, fn(&mut R, Option<f64>)),
    /// A flag (Boolean).
    Flag(fn(&R) -> bool, fn(&mut R, bool)),
    /// Text (String): a name of a closed set or numbers separated by spaces; the setter says
    /// whether it knew the value.
    Text(fn(&R) -> String, fn(&mut R, &str) -> bool),
}

impl<R: 'static> Cell<R> {
    /// The column's Parquet type, as the README names it.
    fn type_name(&self) -> &'static str {
        match self {
            Cell::Method(..) | Cell::Scenario(..) | Cell::Phase(..) | Cell::Text(..) => "String",
            Cell::Count(..) | Cell::DerivedCount(..) | Cell::OptionalCount(..) => "Int64",
            Cell::Real(..) | Cell::OptionalReal(..) => "Float64",
            Cell::Flag(..) => "Boolean",
        }
    }

    fn nullable(&self) -> bool {
        matches!(self, Cell::OptionalCount(..) | Cell::OptionalReal(..))
    }
}

/// The run's description a keyed schema (method, scenario or phase columns) needs to name its
/// keys; `None` for the files of the run's set-up (oracle, optimum).
fn keys_of<'r>(run: Option<&'r RunDescription>, stem: &str) -> Result<&'r RunDescription> {
    run.ok_or_else(|| {
        Error::io(
            Path::new(stem),
            std::io::Error::other("a keyed record file needs the run's description"),
        )
    })
}

fn saturating_i64(v: u64) -> i64 {
    i64::try_from(v).unwrap_or(i64::MAX)
}

impl<R: 'static> Schema<R> {
    /// The file's stem (the first, when several files share the schema).
    fn stem(&self) -> &'static str {
        self.stems[0]
    }

    /// The table of `records`, one row each, columns in declaration order.
    pub(crate) fn frame(&self, records: &[R], run: Option<&RunDescription>) -> Result<DataFrame> {
        let mut columns = Vec::with_capacity(self.columns.len());
        for field in self.columns {
            let name = field.name.into();
            columns.push(match field.cell {
                Cell::Method(get, _) => Column::new(
                    name,
                    records.iter().map(|r| get(r).name()).collect::<Vec<_>>(),
                ),
                Cell::Scenario(get, _) => {
                    let run = keys_of(run, self.stem())?;
                    Column::new(
                        name,
                        records
                            .iter()
                            .map(|r| run.scenarios[get(r)].name.as_str())
                            .collect::<Vec<_>>(),
                    )
                }
                Cell::Phase(get) => {
                    let run = keys_of(run, self.stem())?;
                    let phase = |r: &R| {
                        let (scenario, episode) = get(r);
                        run.scenarios[scenario].phase_of(episode, run.episodes).name
                    };
                    Column::new(name, records.iter().map(phase).collect::<Vec<_>>())
                }
                Cell::Count(get, ..) | Cell::DerivedCount(get) => Column::new(
                    name,
                    records
                        .iter()
                        .map(|r| saturating_i64(get(r)))
                        .collect::<Vec<i64>>(),
                ),
                Cell::OptionalCount(get, ..) => Column::new(
                    name,
                    records
                        .iter()
                        .map(|r| get(r).map(saturating_i64))
                        .collect::<Vec<Option<i64>>>(),
                ),
                Cell::Real(get, _) => {
                    Column::new(name, records.iter().map(get).collect::<Vec<f64>>())
                }
                Cell::OptionalReal(get, _) => {
                    Column::new(name, records.iter().map(get).collect::<Vec<Option<f64>>>())
                }
                Cell::Flag(get, _) => {
                    Column::new(name, records.iter().map(get).collect::<Vec<bool>>())
                }
                Cell::Text(get, _) => {
                    Column::new(name, records.iter().map(get).collect::<Vec<String>>())
                }
            });
        }
        frame(columns)
    }

    /// The records of the Parquet file `path` written by [`Schema::frame`]; an error names the
    /// file, the column and the row.
    pub(crate) fn read(&self, path: &Path, run: Option<&RunDescription>) -> Result<Vec<R>> {
        let frame = read_parquet(path)?;
        let columns = Columns::new(path, &frame);
        let mut records: Vec<R> = (0..frame.height()).map(|_| (self.blank)()).collect();
        let mut fallbacks = Vec::new();
        for field in self.columns {
            let name = field.name;
            if let Some(fallback) = field.absent.filter(|_| !columns.has(name)) {
                fallbacks.push(fallback);
                continue;
            }
            match field.cell {
                Cell::Method(_, set) => {
                    for (r, value) in records.iter_mut().zip(columns.str(name)?) {
                        let method = Method::from_name(&value).ok_or_else(|| {
                            columns.error(name, format!("unknown method {value:?}"))
                        })?;
                        set(r, method);
                    }
                }
                Cell::Scenario(_, set) => {
                    let run = keys_of(run, self.stem())?;
                    for (r, value) in records.iter_mut().zip(columns.str(name)?) {
                        let scenario = run.scenario_index(&value).ok_or_else(|| {
                            columns.error(name, format!("{value:?} is not in the manifest"))
                        })?;
                        set(r, scenario);
                    }
                }
                Cell::Phase(_) | Cell::DerivedCount(_) => {}
                Cell::Count(_, set, max) => {
                    for (r, value) in records.iter_mut().zip(columns.unsigned(name, max)?) {
                        set(r, value);
                    }
                }
                Cell::OptionalCount(_, set, max) => {
                    for (r, value) in records
                        .iter_mut()
                        .zip(columns.optional_unsigned(name, max)?)
                    {
                        set(r, value);
                    }
                }
                Cell::Real(_, set) => {
                    for (r, value) in records.iter_mut().zip(columns.f64(name)?) {
                        set(r, value);
                    }
                }
                Cell::OptionalReal(_, set) => {
                    for (r, value) in records.iter_mut().zip(columns.optional_f64(name)?) {
                        set(r, value);
                    }
                }
                Cell::Flag(_, set) => {
                    for (r, value) in records.iter_mut().zip(columns.bool(name)?) {
                        set(r, value);
                    }
                }
                Cell::Text(_, set) => {
                    for (row, (r, value)) in records.iter_mut().zip(columns.str(name)?).enumerate()
                    {
                        if !set(r, &value) {
                            return Err(columns
                                .error(name, format!("unknown value {value:?} in row {row}")));
                        }
                    }
                }
            }
        }
        for record in &mut records {
            for fallback in &fallbacks {
                fallback(record);
            }
        }
        Ok(records)
    }

    /// [`Schema::read`], or no records when there is no file at `path` (a folder written before
    /// the file existed).
    pub(crate) fn read_optional(
        &self,
        path: &Path,
        run: Option<&RunDescription>,
    ) -> Result<Option<Vec<R>>> {
        if std::fs::symlink_metadata(path).is_err() {
            return Ok(None);
        }
        self.read(path, run).map(Some)
    }

    /// The README's table of the file's columns: name, type, unit, meaning.
    pub(crate) fn markdown(&self) -> String {
        let mut table = String::from("| column | type | unit | meaning |\n|---|---|---|---|\n");
        for field in self.columns {
            let nullable = if field.cell.nullable() { ", null" } else { "" };
            table.push_str(&format!(
                "| `{}` | {}{nullable} | {} | {} |\n",
                field.name,
                field.cell.type_name(),
                field.unit,
                field.meaning
            ));
        }
        table
    }
}

/// Frequencies separated by spaces, as the optimum's `actions_deg` and `table_deg` hold them.
pub(crate) fn frequencies_text(frequencies: &[f64]) -> String {
    frequencies
        .iter()
        .map(f64::to_string)
        .collect::<Vec<_>>()
        .join(" ")
}

/// The frequencies of [`frequencies_text`]'s text, every one finite; `None` for anything else.
pub(crate) fn parse_frequencies(text: &str) -> Option<Vec<f64>> {
    text.split_whitespace()
        .map(|f| f.parse().ok().filter(|f: &f64| f.is_finite()))
        .collect()
}
