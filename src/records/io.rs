//! Records as polars frames and back: the `episodes` / `greedy` tables of a results folder.

use super::{
    DiagnosticKind, DiagnosticRecord, EpisodeRecord, FrontRecord, Method, OptimumHorizon,
    OptimumPolicy, OptimumRecord, OptimumSource, OracleRecord, PolicyReplays, PoseRecord,
    RunDescription,
};
use crate::error::{Error, Result};
use polars::prelude::*;
use std::path::Path;

/// A frame from columns of equal length.
pub(crate) fn frame(columns: Vec<Column>) -> Result<DataFrame> {
    Ok(DataFrame::new_infer_height(columns)?)
}

/// The `method` and `scenario` columns of a learner's records, by name.
fn key_columns<R>(
    records: &[R],
    key: fn(&R) -> (Method, usize),
    run: &RunDescription,
) -> [Column; 2] {
    [
        Column::new(
            "method".into(),
            records.iter().map(|r| key(r).0.name()).collect::<Vec<_>>(),
        ),
        Column::new(
            "scenario".into(),
            records
                .iter()
                .map(|r| run.scenarios[key(r).1].name.as_str())
                .collect::<Vec<_>>(),
        ),
    ]
}

/// The `phase` column of a learner's records: the name of the phase of (scenario, episode).
fn phase_column<R>(records: &[R], key: fn(&R) -> (usize, u32), run: &RunDescription) -> Column {
    Column::new(
        "phase".into(),
        records
            .iter()
            .map(|r| {
                let (scenario, episode) = key(r);
                run.scenarios[scenario].phase_of(episode, run.episodes).name
            })
            .collect::<Vec<_>>(),
    )
}

/// The `episodes` (or `greedy`) table: one row per record, columns as in the README.
pub(crate) fn episodes_frame(records: &[EpisodeRecord], run: &RunDescription) -> Result<DataFrame> {
    let col_f64 = |name: &str, f: fn(&EpisodeRecord) -> f64| {
        Column::new(name.into(), records.iter().map(f).collect::<Vec<f64>>())
    };
    let col_i64 = |name: &str, f: fn(&EpisodeRecord) -> i64| {
        Column::new(name.into(), records.iter().map(f).collect::<Vec<i64>>())
    };
    let [method, scenario] = key_columns(records, |r| (r.method, r.scenario), run);
    frame(vec![
        method,
        scenario,
        col_i64("seed", |r| i64::from(r.seed)),
        col_i64("episode", |r| i64::from(r.episode)),
        col_f64("weight", |r| r.weight),
        col_i64("slots", |r| i64::from(r.slots)),
        col_f64("sim_time_s", |r| r.sim_time_s),
        col_f64("power_w", |r| r.power_w),
        col_f64("velocity_mps", |r| r.velocity_mps),
        col_f64("speed_eq10_mps", |r| r.speed_eq10_mps),
        col_f64("energy_j", |r| r.energy_j),
        col_f64("distance_m", |r| r.distance_m),
        col_f64("return_u", |r| r.return_u),
        col_f64("f_p", |r| r.f_p),
        col_f64("f_v", |r| r.f_v),
        Column::new(
            "terminated".into(),
            records.iter().map(|r| r.terminated).collect::<Vec<bool>>(),
        ),
    ])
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

    fn error(&self, column: &str, message: String) -> Error {
        Error::Results {
            path: self.path.to_path_buf(),
            message: format!("column '{column}': {message}"),
        }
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

    /// Several Float64 columns without nulls, in the order named; the first bad one is the error.
    pub(crate) fn f64s<const N: usize>(&self, names: [&str; N]) -> Result<[Vec<f64>; N]> {
        let mut columns = Vec::with_capacity(N);
        for name in names {
            columns.push(self.f64(name)?);
        }
        Ok(columns.try_into().expect("one column per name"))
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

    /// [`Columns::optional_f64`], all null when the table has no such column (written before it
    /// existed).
    pub(crate) fn optional_f64_or_absent(&self, name: &str) -> Result<Vec<Option<f64>>> {
        if self.frame.column(name).is_err() {
            return Ok(vec![None; self.frame.height()]);
        }
        self.optional_f64(name)
    }

    /// An Int64 column that may hold nulls, its values at least 0.
    pub(crate) fn optional_u64(&self, name: &str) -> Result<Vec<Option<u64>>> {
        let column = self.column(name)?;
        let values = column
            .i64()
            .map_err(|_| self.error(name, format!("expected Int64, found {}", column.dtype())))?;
        values
            .iter()
            .map(|v| {
                v.map(|v| {
                    u64::try_from(v)
                        .map_err(|_| self.error(name, format!("value {v} out of range")))
                })
                .transpose()
            })
            .collect()
    }

    /// An Int64 column whose values fit `u32`.
    pub(crate) fn u32(&self, name: &str) -> Result<Vec<u32>> {
        self.i64(name)?
            .into_iter()
            .map(|v| {
                u32::try_from(v).map_err(|_| self.error(name, format!("value {v} out of range")))
            })
            .collect()
    }
}

/// The records of an `episodes` / `greedy` Parquet file written by [`episodes_frame`].
pub(crate) fn read_episodes(path: &Path, run: &RunDescription) -> Result<Vec<EpisodeRecord>> {
    let frame = read_parquet(path)?;
    let columns = Columns::new(path, &frame);
    let keys = Keys::read(&columns, run)?;
    let (seed, episode, slots) = (
        columns.u32("seed")?,
        columns.u32("episode")?,
        columns.u32("slots")?,
    );
    let [weight, sim_time_s, power_w, velocity_mps, speed_eq10_mps, energy_j, distance_m, return_u, f_p, f_v] =
        columns.f64s([
            "weight",
            "sim_time_s",
            "power_w",
            "velocity_mps",
            "speed_eq10_mps",
            "energy_j",
            "distance_m",
            "return_u",
            "f_p",
            "f_v",
        ])?;
    let terminated = columns.bool("terminated")?;
    Ok((0..frame.height())
        .map(|i| EpisodeRecord {
            method: keys.methods[i],
            scenario: keys.scenarios[i],
            seed: seed[i],
            episode: episode[i],
            weight: weight[i],
            slots: slots[i],
            sim_time_s: sim_time_s[i],
            power_w: power_w[i],
            velocity_mps: velocity_mps[i],
            speed_eq10_mps: speed_eq10_mps[i],
            energy_j: energy_j[i],
            distance_m: distance_m[i],
            return_u: return_u[i],
            f_p: f_p[i],
            f_v: f_v[i],
            terminated: terminated[i],
        })
        .collect())
}

/// The `oracle` table: `weight, freq_deg, return_u, return_u_ci_low, return_u_ci_high, starts,
/// power_w, velocity_mps, f_p, f_v`.
pub(crate) fn oracle_frame(records: &[OracleRecord]) -> Result<DataFrame> {
    let col = |name: &str, f: fn(&OracleRecord) -> f64| {
        Column::new(name.into(), records.iter().map(f).collect::<Vec<f64>>())
    };
    frame(vec![
        col("weight", |r| r.weight),
        col("freq_deg", |r| r.freq_deg),
        col("return_u", |r| r.return_u),
        col("return_u_ci_low", |r| r.return_u_ci_low),
        col("return_u_ci_high", |r| r.return_u_ci_high),
        Column::new(
            "starts".into(),
            records
                .iter()
                .map(|r| i64::from(r.starts))
                .collect::<Vec<i64>>(),
        ),
        col("power_w", |r| r.power_w),
        col("velocity_mps", |r| r.velocity_mps),
        col("f_p", |r| r.f_p),
        col("f_v", |r| r.f_v),
    ])
}

/// The records of an `oracle` Parquet file written by [`oracle_frame`]. A folder written before
/// the oracle had start ensembles (no `starts` column) reads as one start each.
pub(crate) fn read_oracle(path: &Path) -> Result<Vec<OracleRecord>> {
    let frame = read_parquet(path)?;
    let columns = Columns::new(path, &frame);
    let [weight, freq_deg, return_u, power_w, velocity_mps, f_p, f_v] = columns.f64s([
        "weight",
        "freq_deg",
        "return_u",
        "power_w",
        "velocity_mps",
        "f_p",
        "f_v",
    ])?;
    let ensemble = frame.column("starts").is_ok();
    let (ci_low, ci_high, starts) = if ensemble {
        let [low, high] = columns.f64s(["return_u_ci_low", "return_u_ci_high"])?;
        (low, high, columns.u32("starts")?)
    } else {
        (return_u.clone(), return_u.clone(), vec![1; frame.height()])
    };
    Ok((0..frame.height())
        .map(|i| OracleRecord {
            weight: weight[i],
            freq_deg: freq_deg[i],
            return_u: return_u[i],
            return_u_ci_low: ci_low[i],
            return_u_ci_high: ci_high[i],
            starts: starts[i],
            power_w: power_w[i],
            velocity_mps: velocity_mps[i],
            f_p: f_p[i],
            f_v: f_v[i],
        })
        .collect())
}

/// The `optimum` table (README, "Results folder"): one row per (policy, horizon, weight); the
/// sequence as `actions_deg` and a fuzzy-state policy as `table_deg`, frequencies separated by
/// spaces.
pub(crate) fn optimum_frame(records: &[OptimumRecord]) -> Result<DataFrame> {
    let col = |name: &str, f: fn(&OptimumRecord) -> f64| {
        Column::new(name.into(), records.iter().map(f).collect::<Vec<f64>>())
    };
    let col_i64 = |name: &str, f: fn(&OptimumRecord) -> i64| {
        Column::new(name.into(), records.iter().map(f).collect::<Vec<i64>>())
    };
    let col_str = |name: &str, f: fn(&OptimumRecord) -> String| {
        Column::new(name.into(), records.iter().map(f).collect::<Vec<String>>())
    };
    let col_frequencies = |name: &str, f: fn(&OptimumRecord) -> &[f64]| {
        let joined = |r: &OptimumRecord| {
            f(r).iter()
                .map(f64::to_string)
                .collect::<Vec<_>>()
                .join(" ")
        };
        Column::new(
            name.into(),
            records.iter().map(joined).collect::<Vec<String>>(),
        )
    };
    frame(vec![
        col_str("policy", |r| r.policy.name().into()),
        col_str("horizon", |r| r.horizon.name().into()),
        col("weight", |r| r.weight),
        col("return_u", |r| r.return_u),
        col("return_u_ci_low", |r| r.return_u_ci_low),
        col("return_u_ci_high", |r| r.return_u_ci_high),
        col("shipped_return_u", |r| r.shipped_return_u),
        col("shipped_return_u_mean", |r| r.shipped_return_u_mean),
        col("shipped_return_u_ci_low", |r| r.shipped_return_u_ci_low),
        col("shipped_return_u_ci_high", |r| r.shipped_return_u_ci_high),
        col("best_constant_u", |r| r.best_constant_u),
        col("best_constant_freq_deg", |r| r.best_constant_freq_deg),
        col_frequencies("actions_deg", |r| &r.actions_deg),
        col_i64("slots", |r| r.actions_deg.len() as i64),
        col_frequencies("table_deg", |r| &r.table_deg),
        col("power_w", |r| r.power_w),
        col("velocity_mps", |r| r.velocity_mps),
        col("f_p", |r| r.f_p),
        col("f_v", |r| r.f_v),
        col_str("source", |r| r.source.name().into()),
        col_i64("starts", |r| i64::from(r.starts)),
        col("reference_timestep_s", |r| r.reference_timestep_s),
        col_i64("physics_steps", |r| {
            i64::try_from(r.physics_steps).unwrap_or(i64::MAX)
        }),
    ])
}

/// The optimum records of `path`, `None` when there is no such file (a folder written before
/// the optimum existed, a shard other than 0).
pub(crate) fn read_optional_optimum(path: &Path) -> Result<Option<Vec<OptimumRecord>>> {
    if std::fs::symlink_metadata(path).is_err() {
        return Ok(None);
    }
    read_optimum(path).map(Some)
}

/// The records of an `optimum` Parquet file written by [`optimum_frame`], with the poses of the
/// `optimum_poses.parquet` beside it.
pub(crate) fn read_optimum(path: &Path) -> Result<Vec<OptimumRecord>> {
    let frame = read_parquet(path)?;
    let columns = Columns::new(path, &frame);
    let [weight, return_u, ci_low, ci_high, shipped, shipped_mean, shipped_low, shipped_high, constant_u, constant_freq, power_w, velocity_mps, f_p, f_v, reference_timestep_s] =
        columns.f64s([
            "weight",
            "return_u",
            "return_u_ci_low",
            "return_u_ci_high",
            "shipped_return_u",
            "shipped_return_u_mean",
            "shipped_return_u_ci_low",
            "shipped_return_u_ci_high",
            "best_constant_u",
            "best_constant_freq_deg",
            "power_w",
            "velocity_mps",
            "f_p",
            "f_v",
            "reference_timestep_s",
        ])?;
    let bad = |column: &str, row: usize, value: &str| Error::Results {
        path: path.to_path_buf(),
        message: format!("column '{column}': unknown value {value:?} in row {row}"),
    };
    let horizon = columns
        .str("horizon")?
        .iter()
        .enumerate()
        .map(|(row, v)| OptimumHorizon::from_name(v).ok_or_else(|| bad("horizon", row, v)))
        .collect::<Result<Vec<_>>>()?;
    let source = columns
        .str("source")?
        .iter()
        .enumerate()
        .map(|(row, v)| OptimumSource::from_name(v).ok_or_else(|| bad("source", row, v)))
        .collect::<Result<Vec<_>>>()?;
    // folders written before fuzzy-state policies were searched hold sequences only
    let has = |name: &str| frame.column(name).is_ok();
    let policy = if has("policy") {
        columns
            .str("policy")?
            .iter()
            .enumerate()
            .map(|(row, v)| OptimumPolicy::from_name(v).ok_or_else(|| bad("policy", row, v)))
            .collect::<Result<Vec<_>>>()?
    } else {
        vec![OptimumPolicy::Sequence; frame.height()]
    };
    let frequencies = |name: &str, allow_empty: bool| -> Result<Vec<Vec<f64>>> {
        if !has(name) && allow_empty {
            return Ok(vec![Vec::new(); frame.height()]);
        }
        columns
            .str(name)?
            .iter()
            .enumerate()
            .map(|(row, v)| {
                let parsed: Option<Vec<f64>> = v
                    .split_whitespace()
                    .map(|f| f.parse().ok().filter(|f: &f64| f.is_finite()))
                    .collect();
                parsed
                    .filter(|a| allow_empty || !a.is_empty())
                    .ok_or_else(|| bad(name, row, v))
            })
            .collect()
    };
    let actions = frequencies("actions_deg", false)?;
    let tables = frequencies("table_deg", true)?;
    let starts = columns.u32("starts")?;
    let physics_steps = columns
        .optional_u64("physics_steps")?
        .into_iter()
        .map(Option::unwrap_or_default)
        .collect::<Vec<_>>();
    let mut records: Vec<OptimumRecord> = (0..frame.height())
        .map(|i| OptimumRecord {
            policy: policy[i],
            horizon: horizon[i],
            weight: weight[i],
            return_u: return_u[i],
            return_u_ci_low: ci_low[i],
            return_u_ci_high: ci_high[i],
            shipped_return_u: shipped[i],
            shipped_return_u_mean: shipped_mean[i],
            shipped_return_u_ci_low: shipped_low[i],
            shipped_return_u_ci_high: shipped_high[i],
            best_constant_u: constant_u[i],
            best_constant_freq_deg: constant_freq[i],
            actions_deg: actions[i].clone(),
            table_deg: tables[i].clone(),
            power_w: power_w[i],
            velocity_mps: velocity_mps[i],
            f_p: f_p[i],
            f_v: f_v[i],
            source: source[i],
            starts: starts[i],
            reference_timestep_s: reference_timestep_s[i],
            physics_steps: physics_steps[i],
            poses: Vec::new(),
        })
        .collect();
    attach_optimum_poses(&path.with_file_name(OPTIMUM_POSES), &mut records)?;
    Ok(records)
}

/// The file beside `optimum.parquet` that holds the optimum sequences' poses.
pub(crate) const OPTIMUM_POSES: &str = "optimum_poses.parquet";

/// One row of the `optimum_poses` table: weight, frame, link, `[x_m, z_m]`.
type OptimumPoseRow = (f64, usize, usize, [f64; 2]);

/// The `optimum_poses` table (Parquet only: only animations read it): `weight, frame, link, x_m,
/// z_m`, one row per link and control step of each sequence to the goal that has poses.
pub(crate) fn optimum_poses_frame(records: &[OptimumRecord]) -> Result<DataFrame> {
    let rows: Vec<OptimumPoseRow> = records
        .iter()
        .filter(|r| r.policy == OptimumPolicy::Sequence && r.horizon == OptimumHorizon::Goal)
        .flat_map(|r| {
            r.poses.iter().enumerate().flat_map(move |(frame, pose)| {
                pose.iter()
                    .enumerate()
                    .map(move |(link, &xz)| (r.weight, frame, link, xz))
            })
        })
        .collect();
    let int = |name: &str, f: fn(&OptimumPoseRow) -> usize| {
        Column::new(
            name.into(),
            rows.iter().map(|r| f(r) as i64).collect::<Vec<i64>>(),
        )
    };
    let float = |name: &str, f: fn(&OptimumPoseRow) -> f64| {
        Column::new(name.into(), rows.iter().map(f).collect::<Vec<f64>>())
    };
    frame(vec![
        float("weight", |r| r.0),
        int("frame", |r| r.1),
        int("link", |r| r.2),
        float("x_m", |r| r.3[0]),
        float("z_m", |r| r.3[1]),
    ])
}

/// Gives each sequence to the goal in `records` its poses from `path` (written by
/// [`optimum_poses_frame`]); a folder without the file (written before the optimum had an
/// animation) leaves them empty.
fn attach_optimum_poses(path: &Path, records: &mut [OptimumRecord]) -> Result<()> {
    if std::fs::symlink_metadata(path).is_err() {
        return Ok(());
    }
    let frame = read_parquet(path)?;
    let columns = Columns::new(path, &frame);
    let (index, link) = (columns.u32("frame")?, columns.u32("link")?);
    let [weight, x_m, z_m] = columns.f64s(["weight", "x_m", "z_m"])?;
    for i in 0..frame.height() {
        let bad = |message: String| Error::Results {
            path: path.to_path_buf(),
            message: format!("row {i}: {message}"),
        };
        let record = records
            .iter_mut()
            .find(|r| {
                r.policy == OptimumPolicy::Sequence
                    && r.horizon == OptimumHorizon::Goal
                    && r.weight == weight[i]
            })
            .ok_or_else(|| bad(format!("weight {} has no optimum sequence", weight[i])))?;
        let (frame, link) = (index[i] as usize, link[i] as usize);
        if frame == record.poses.len() {
            record.poses.push(Vec::new());
        }
        match record.poses.get_mut(frame) {
            Some(pose) if pose.len() == link => pose.push([x_m[i], z_m[i]]),
            _ => {
                return Err(bad(format!(
                    "frame {frame}, link {link} out of order (rows go by weight, frame, link)"
                )))
            }
        }
    }
    Ok(())
}

/// The `front` table: `method, scenario, seed, phase, episode, w_trained, w_eval, power_w,
/// velocity_mps, f_p, f_v, return_u`.
pub(crate) fn front_frame(records: &[FrontRecord], run: &RunDescription) -> Result<DataFrame> {
    let col = |name: &str, f: fn(&FrontRecord) -> f64| {
        Column::new(name.into(), records.iter().map(f).collect::<Vec<f64>>())
    };
    let replayed = |name: &str, f: fn(&PolicyReplays) -> f64| {
        Column::new(
            name.into(),
            records
                .iter()
                .map(|r| r.replays.as_ref().map(f))
                .collect::<Vec<Option<f64>>>(),
        )
    };
    let [method, scenario] = key_columns(records, |r| (r.method, r.scenario), run);
    frame(vec![
        method,
        scenario,
        Column::new(
            "seed".into(),
            records
                .iter()
                .map(|r| i64::from(r.seed))
                .collect::<Vec<_>>(),
        ),
        phase_column(records, |r| (r.scenario, r.episode), run),
        Column::new(
            "episode".into(),
            records
                .iter()
                .map(|r| i64::from(r.episode))
                .collect::<Vec<_>>(),
        ),
        col("w_trained", |r| r.w_trained),
        col("w_eval", |r| r.w_eval),
        col("power_w", |r| r.power_w),
        col("velocity_mps", |r| r.velocity_mps),
        col("f_p", |r| r.f_p),
        col("f_v", |r| r.f_v),
        col("return_u", |r| r.return_u),
        replayed("reference_return_u", |r| r.reference_return_u),
        replayed("reference_return_u_ci_low", |r| r.reference_return_u_ci_low),
        replayed("reference_return_u_ci_high", |r| {
            r.reference_return_u_ci_high
        }),
        replayed("ensemble_return_u", |r| r.ensemble_return_u),
        replayed("ensemble_return_u_ci_low", |r| r.ensemble_return_u_ci_low),
        replayed("ensemble_return_u_ci_high", |r| r.ensemble_return_u_ci_high),
    ])
}

/// The records of a `front` Parquet file written by [`front_frame`].
pub(crate) fn read_front(path: &Path, run: &RunDescription) -> Result<Vec<FrontRecord>> {
    let frame = read_parquet(path)?;
    let columns = Columns::new(path, &frame);
    let keys = Keys::read(&columns, run)?;
    let (seed, episode) = (columns.u32("seed")?, columns.u32("episode")?);
    let [w_trained, w_eval, power_w, velocity_mps, f_p, f_v, return_u] = columns.f64s([
        "w_trained",
        "w_eval",
        "power_w",
        "velocity_mps",
        "f_p",
        "f_v",
        "return_u",
    ])?;
    let replays = [
        "reference_return_u",
        "reference_return_u_ci_low",
        "reference_return_u_ci_high",
        "ensemble_return_u",
        "ensemble_return_u_ci_low",
        "ensemble_return_u_ci_high",
    ]
    .map(|name| columns.optional_f64_or_absent(name));
    let replays = replays.into_iter().collect::<Result<Vec<_>>>()?;
    let replays_of = |i: usize| -> Option<PolicyReplays> {
        let v: Vec<f64> = replays.iter().map(|c| c[i]).collect::<Option<_>>()?;
        Some(PolicyReplays {
            reference_return_u: v[0],
            reference_return_u_ci_low: v[1],
            reference_return_u_ci_high: v[2],
            ensemble_return_u: v[3],
            ensemble_return_u_ci_low: v[4],
            ensemble_return_u_ci_high: v[5],
        })
    };
    Ok((0..frame.height())
        .map(|i| FrontRecord {
            method: keys.methods[i],
            scenario: keys.scenarios[i],
            seed: seed[i],
            episode: episode[i],
            w_trained: w_trained[i],
            w_eval: w_eval[i],
            power_w: power_w[i],
            velocity_mps: velocity_mps[i],
            f_p: f_p[i],
            f_v: f_v[i],
            return_u: return_u[i],
            replays: replays_of(i),
        })
        .collect())
}

/// The `method` and `scenario` columns of a learner's table, resolved against the description.
struct Keys {
    methods: Vec<Method>,
    scenarios: Vec<usize>,
}

impl Keys {
    fn read(columns: &Columns<'_>, run: &RunDescription) -> Result<Keys> {
        let methods = columns
            .str("method")?
            .into_iter()
            .map(|name| {
                Method::from_name(&name)
                    .ok_or_else(|| columns.error("method", format!("unknown method {name:?}")))
            })
            .collect::<Result<Vec<_>>>()?;
        let scenarios = columns
            .str("scenario")?
            .into_iter()
            .map(|name| {
                run.scenario_index(&name).ok_or_else(|| {
                    columns.error("scenario", format!("{name:?} is not in the manifest"))
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Keys { methods, scenarios })
    }
}

/// The `poses` table: `method, scenario, episode, frame, link, x_m, z_m`.
pub(crate) fn poses_frame(records: &[PoseRecord], run: &RunDescription) -> Result<DataFrame> {
    let [method, scenario] = key_columns(records, |r| (r.method, r.scenario), run);
    let int = |name: &str, f: fn(&PoseRecord) -> u32| {
        Column::new(
            name.into(),
            records
                .iter()
                .map(|r| i64::from(f(r)))
                .collect::<Vec<i64>>(),
        )
    };
    frame(vec![
        method,
        scenario,
        int("episode", |r| r.episode),
        int("frame", |r| r.frame),
        int("link", |r| r.link),
        Column::new(
            "x_m".into(),
            records.iter().map(|r| r.x_m).collect::<Vec<f64>>(),
        ),
        Column::new(
            "z_m".into(),
            records.iter().map(|r| r.z_m).collect::<Vec<f64>>(),
        ),
    ])
}

/// The records of a `poses` Parquet file written by [`poses_frame`].
pub(crate) fn read_poses(path: &Path, run: &RunDescription) -> Result<Vec<PoseRecord>> {
    let frame = read_parquet(path)?;
    let columns = Columns::new(path, &frame);
    let keys = Keys::read(&columns, run)?;
    let (episode, index, link) = (
        columns.u32("episode")?,
        columns.u32("frame")?,
        columns.u32("link")?,
    );
    let [x_m, z_m] = columns.f64s(["x_m", "z_m"])?;
    Ok((0..frame.height())
        .map(|i| PoseRecord {
            method: keys.methods[i],
            scenario: keys.scenarios[i],
            episode: episode[i],
            frame: index[i],
            link: link[i],
            x_m: x_m[i],
            z_m: z_m[i],
        })
        .collect())
}

/// The `diagnostics` table: `method, scenario, seed, phase, episode, w, kind, index, action,
/// fuzzy_state, visits, reward_u, estimate_u, true_u, bias_u, q_gap_u, entropy_nats` (README).
pub(crate) fn diagnostics_frame(
    records: &[DiagnosticRecord],
    run: &RunDescription,
) -> Result<DataFrame> {
    let int = |name: &str, f: fn(&DiagnosticRecord) -> u32| {
        Column::new(
            name.into(),
            records
                .iter()
                .map(|r| i64::from(f(r)))
                .collect::<Vec<i64>>(),
        )
    };
    let optional_int = |name: &str, f: fn(&DiagnosticRecord) -> Option<u64>| {
        Column::new(
            name.into(),
            records
                .iter()
                .map(|r| f(r).map(|v| i64::try_from(v).unwrap_or(i64::MAX)))
                .collect::<Vec<Option<i64>>>(),
        )
    };
    let optional = |name: &str, f: fn(&DiagnosticRecord) -> Option<f64>| {
        Column::new(
            name.into(),
            records.iter().map(f).collect::<Vec<Option<f64>>>(),
        )
    };
    let [method, scenario] = key_columns(records, |r| (r.method, r.scenario), run);
    frame(vec![
        method,
        scenario,
        int("seed", |r| r.seed),
        phase_column(records, |r| (r.scenario, r.episode), run),
        int("episode", |r| r.episode),
        Column::new(
            "w".into(),
            records.iter().map(|r| r.weight).collect::<Vec<f64>>(),
        ),
        Column::new(
            "kind".into(),
            records.iter().map(|r| r.kind.name()).collect::<Vec<_>>(),
        ),
        int("index", |r| r.index),
        optional_int("action", |r| r.action.map(u64::from)),
        optional_int("fuzzy_state", |r| r.fuzzy_state.map(u64::from)),
        optional_int("visits", |r| r.visits),
        optional("reward_u", |r| r.reward_u),
        optional("estimate_u", |r| r.estimate_u),
        optional("true_u", |r| r.true_u),
        optional("bias_u", |r| r.bias_u),
        optional("q_gap_u", |r| r.q_gap_u),
        optional("entropy_nats", |r| r.entropy_nats),
    ])
}

/// The records of a `diagnostics` Parquet file written by [`diagnostics_frame`].
pub(crate) fn read_diagnostics(path: &Path, run: &RunDescription) -> Result<Vec<DiagnosticRecord>> {
    let frame = read_parquet(path)?;
    let columns = Columns::new(path, &frame);
    let keys = Keys::read(&columns, run)?;
    let (seed, episode, index) = (
        columns.u32("seed")?,
        columns.u32("episode")?,
        columns.u32("index")?,
    );
    let weight = columns.f64("w")?;
    let kinds = columns
        .str("kind")?
        .into_iter()
        .map(|name| {
            DiagnosticKind::ALL
                .into_iter()
                .find(|k| k.name() == name)
                .ok_or_else(|| columns.error("kind", format!("unknown kind {name:?}")))
        })
        .collect::<Result<Vec<_>>>()?;
    let narrow = |name: &str| -> Result<Vec<Option<u32>>> {
        columns
            .optional_u64(name)?
            .into_iter()
            .map(|v| {
                v.map(|v| {
                    u32::try_from(v)
                        .map_err(|_| columns.error(name, format!("value {v} out of range")))
                })
                .transpose()
            })
            .collect()
    };
    let (action, fuzzy_state, visits) = (
        narrow("action")?,
        narrow("fuzzy_state")?,
        columns.optional_u64("visits")?,
    );
    let mut optional = Vec::new();
    for name in [
        "reward_u",
        "estimate_u",
        "true_u",
        "bias_u",
        "q_gap_u",
        "entropy_nats",
    ] {
        optional.push(columns.optional_f64(name)?);
    }
    let [reward_u, estimate_u, true_u, bias_u, q_gap_u, entropy_nats]: [Vec<Option<f64>>; 6] =
        optional.try_into().expect("one column per name");
    Ok((0..frame.height())
        .map(|i| DiagnosticRecord {
            method: keys.methods[i],
            scenario: keys.scenarios[i],
            seed: seed[i],
            episode: episode[i],
            weight: weight[i],
            kind: kinds[i],
            index: index[i],
            action: action[i],
            fuzzy_state: fuzzy_state[i],
            visits: visits[i],
            reward_u: reward_u[i],
            estimate_u: estimate_u[i],
            true_u: true_u[i],
            bias_u: bias_u[i],
            q_gap_u: q_gap_u[i],
            entropy_nats: entropy_nats[i],
        })
        .collect())
}

/// [`read_diagnostics`], or no records when `path` does not exist (a folder written before the
/// diagnostics existed).
pub(crate) fn read_optional_diagnostics(
    path: &Path,
    run: &RunDescription,
) -> Result<Vec<DiagnosticRecord>> {
    if std::fs::symlink_metadata(path).is_err() {
        return Ok(Vec::new());
    }
    read_diagnostics(path, run)
}
