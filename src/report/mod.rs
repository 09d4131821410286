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
pub(crate) mod front;
pub mod gaits;
pub mod page;
pub(crate) mod series;
pub mod stats;
pub mod tables;
pub(crate) mod yardstick;

use crate::error::{Error, Result};
use crate::records::columns::{read_front, read_optional_optimum, read_oracle};
use crate::records::manifest::Manifest;
use crate::records::store::{read_manifest, write_files, OutputFile, ResultsFolder};
use crate::records::{RunDescription, RunRecords};
use polars::prelude::DataFrame;
use std::path::Path;

pub use crate::records::ReportSettings as Settings;

/// The derived tables of a run, encoded.
pub struct Derived {
    /// Table 4 (for the terminal).
    pub table4: DataFrame,
    /// `table4.parquet`, `table4.csv`, `steady_state.csv`, `curves.csv`, `hypervolume.csv`,
    /// `claims.csv`, `figures/*.svg` and `*.png`, `report.html`.
    pub files: Vec<OutputFile>,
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
    files.push(OutputFile::csv(
        "claim_seeds",
        &mut claims::claim_seeds_frame(&claims)?,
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

/// An optimum's reference-step return with its 95 % interval, `0.6800 [0.6780, 0.6860]`.
fn return_with_interval(r: &crate::records::OptimumRecord) -> String {
    format!(
        "{:.4} [{:.4}, {:.4}]",
        r.return_u, r.return_u_ci_low, r.return_u_ci_high
    )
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
            "{:<11}  {:<7}  {:>6}  {}  {:>9.4}  {:.4} (F={:<2})  {:>5}  {:<23}  {}",
            r.policy.name(),
            r.horizon.name(),
            r.weight,
            return_with_interval(r),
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
        "optimum ({} {}, w = {}): {} at the reference step, {:.4} shipped, best constant {:.4}; {} slots from {}; {cost}",
        r.policy.name(),
        r.horizon.name(),
        r.weight,
        return_with_interval(r),
        r.shipped_return_u,
        r.best_constant_u,
        r.actions_deg.len(),
        r.source.name(),
    )
}

/// `snakegait report RESULTS_DIR`: recomputes every derived table of the folder from its records
/// and rewrites them (each file atomically); returns the names written. A folder whose training
/// records are not kept (`episodes.parquet` absent: the committed reference runs) gets the tables
/// and the figure its front, oracle and optimum records give ([`derive_available`]). Everything
/// is read and computed before the first write, so a folder that cannot be read is left
/// unchanged.
pub fn rewrite(dir: &Path) -> Result<Vec<String>> {
    let manifest = read_manifest(dir)?;
    let optimum = read_optional_optimum(&dir.join("optimum.parquet"))?.unwrap_or_default();
    let front_file = dir.join("front.parquet");
    if !front_file.exists() && !dir.join("episodes.parquet").exists() {
        // a tables-only folder (results/reduced_2ms): nothing in it can be recomputed
        return Err(Error::Results {
            path: dir.to_path_buf(),
            message: "keeps no record file to derive from (episodes.parquet or front.parquet); \
                      its tables are final"
                .into(),
        });
    }
    let front = read_front(&front_file, &manifest.records)?;
    let files = derive_available(dir, &manifest, &optimum, &front)?;
    write_files(dir, &files)?;
    Ok(files.into_iter().map(|f| f.name).collect())
}
