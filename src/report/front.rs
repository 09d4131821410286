//! The front from one run (README, "Results folder", `front` and `hypervolume.csv`): each
//! learner's greedy policy at the end of a phase, evaluated at every front weight, and the
//! hypervolume of those points in (f_p, f_v) against the constant actions' and the best-known
//! front's (`report::yardstick`), with the expected utility and maximum utility loss of each.

use super::stats::hypervolume;
use super::tables::{summary_columns, Rows};
use super::yardstick::{best_known, utility, BestKnown};
use super::Settings;
use crate::error::Result;
use crate::records::{FrontRecord, OracleRecord, RunDescription, RunRecords};
use polars::prelude::DataFrame;

/// Method name of the constant actions' row.
pub(crate) const CONSTANT_ACTIONS: &str = "constant actions";

/// The `(f_p, f_v)` points of the constant actions (one per action; the oracle holds each action
/// once per weight, with the same objectives).
pub(crate) fn constant_action_points(oracle: &[OracleRecord]) -> Vec<(f64, f64, f64)> {
    let Some(first) = oracle.first() else {
        return Vec::new();
    };
    oracle
        .iter()
        .filter(|r| r.weight == first.weight)
        .map(|r| (r.freq_deg, r.f_p, r.f_v))
        .collect()
}

/// Method name of the best-known front's row (docs/DESIGN.md, "The optimum").
pub(crate) const BEST_KNOWN_FRONT: &str = "best-known front";

/// Per seed's points: the hypervolume as a fraction of the best-known front's, the expected
/// utility and the maximum utility loss against it (summary columns; null without an optimum).
fn against_best(
    points: &[Vec<(f64, f64)>],
    best: &[BestKnown],
    run: &RunDescription,
    settings: &Settings,
    label: &str,
) -> Vec<(String, Option<f64>)> {
    let best_hv = hypervolume(&best.iter().map(|b| (b.f_p, b.f_v)).collect::<Vec<_>>());
    let fraction: Option<Vec<f64>> =
        (best_hv > 0.0).then(|| points.iter().map(|p| hypervolume(p) / best_hv).collect());
    let utilities: Option<Vec<(f64, f64)>> = points.iter().map(|p| utility(p, best)).collect();
    let eu: Option<Vec<f64>> = utilities.as_ref().map(|u| u.iter().map(|x| x.0).collect());
    let loss: Option<Vec<f64>> = utilities.as_ref().map(|u| u.iter().map(|x| x.1).collect());
    let mut out = summary_columns(
        "hypervolume_fraction",
        fraction.as_deref(),
        run,
        settings,
        label,
    );
    out.extend(summary_columns(
        "expected_utility",
        eu.as_deref(),
        run,
        settings,
        label,
    ));
    out.extend(summary_columns(
        "max_utility_loss",
        loss.as_deref(),
        run,
        settings,
        label,
    ));
    out
}

/// Front records grouped by (method, scenario, phase-end episode), then by seed.
pub(crate) fn front_groups(front: &[FrontRecord]) -> Vec<Vec<&[FrontRecord]>> {
    let mut out: Vec<Vec<&[FrontRecord]>> = Vec::new();
    for seed in front.chunk_by(|a, b| {
        (a.method, a.scenario, a.seed, a.episode) == (b.method, b.scenario, b.seed, b.episode)
    }) {
        let key = |r: &FrontRecord| (r.method, r.scenario, r.episode);
        match out.iter_mut().find(|g| key(&g[0][0]) == key(&seed[0])) {
            Some(group) => group.push(seed),
            None => out.push(vec![seed]),
        }
    }
    out
}

/// `hypervolume.csv`: per (method, scenario, phase), the hypervolume of each seed's front (mean,
/// SD, 95 % bootstrap interval and IQM over seeds), and one row for the constant actions.
pub(crate) fn hypervolume_table(
    run: &RunDescription,
    settings: &Settings,
    records: &RunRecords,
) -> Result<DataFrame> {
    let best = best_known(records);
    let mut rows = Rows::default();
    for group in front_groups(&records.front) {
        let first = &group[0][0];
        let scenario = &run.scenarios[first.scenario];
        let phase = scenario.phase_of(first.episode, run.episodes);
        let points: Vec<Vec<(f64, f64)>> = group
            .iter()
            .map(|seed| seed.iter().map(|r| (r.f_p, r.f_v)).collect())
            .collect();
        let values: Vec<f64> = points.iter().map(|p| hypervolume(p)).collect();
        let label = format!(
            "hypervolume/{}/{}/{}",
            first.method.name(),
            scenario.name,
            phase.name
        );
        let mut floats = vec![("w_trained".to_string(), Some(first.w_trained))];
        floats.extend(summary_columns(
            "hypervolume",
            Some(&values),
            run,
            settings,
            &label,
        ));
        floats.extend(against_best(&points, &best, run, settings, &label));
        rows.push(
            &[
                ("method", first.method.name().to_string()),
                ("scenario", scenario.name.clone()),
                ("phase", phase.name),
            ],
            &floats,
            &[("n_seeds", Some(group.len() as i64))],
        );
    }
    let constant: Vec<(f64, f64)> = constant_action_points(&records.oracle)
        .iter()
        .map(|&(_, p, v)| (p, v))
        .collect();
    let best_points: Vec<(f64, f64)> = best.iter().map(|b| (b.f_p, b.f_v)).collect();
    for (name, points) in [
        (CONSTANT_ACTIONS, constant),
        (BEST_KNOWN_FRONT, best_points),
    ] {
        if points.is_empty() {
            continue;
        }
        let label = format!("hypervolume/{name}");
        let mut floats = vec![("w_trained".to_string(), None)];
        floats.extend(summary_columns(
            "hypervolume",
            Some(&[hypervolume(&points)]),
            run,
            settings,
            &label,
        ));
        floats.extend(against_best(&[points], &best, run, settings, &label));
        rows.push(
            &[
                ("method", name.to_string()),
                ("scenario", String::new()),
                ("phase", String::new()),
            ],
            &floats,
            &[("n_seeds", None)],
        );
    }
    rows.into_frame()
}
