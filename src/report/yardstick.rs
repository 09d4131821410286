//! The optimum as the yardstick (docs/DESIGN.md, "The optimum"): how far each learner's final
//! greedy policy gets towards it (`yardstick.csv`), and the best-known front, the best value any
//! source reached at each front weight (`best_front.csv`), against which `hypervolume.csv`
//! measures every front.
//!
//! Everything here reads the `front`, `oracle` and `optimum` records only, so a results folder
//! whose training records are not kept (the committed reference runs) still derives it.

use super::front::front_groups;
use super::tables::{summary_columns, Rows};
use super::Settings;
use crate::error::Result;
use crate::records::{
    fuzzy_optimum_at, optimum_at, oracle_at, FrontRecord, Method, RunDescription, RunRecords,
};
use polars::prelude::DataFrame;

/// The source name of a best-known value that the search found.
pub(crate) const OPTIMUM_SOURCE: &str = "optimum";

/// The best-known value at one front weight.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct BestKnown {
    /// Weight `w`.
    pub weight: f64,
    /// The best return: the optimum's reference ensemble mean, or a learner's greedy return
    /// where one is higher.
    pub return_u: f64,
    /// [`OPTIMUM_SOURCE`] or the method whose policy gave it.
    pub source: String,
    /// Its objectives.
    pub f_p: f64,
    /// Its objectives.
    pub f_v: f64,
    /// The optimum's own value at this weight, if the records hold one.
    pub optimum_u: Option<f64>,
}

/// The front weights, in the order evaluated (the first seed's).
fn front_weights(front: &[FrontRecord]) -> Vec<f64> {
    let Some(first) = front.first() else {
        return Vec::new();
    };
    front
        .iter()
        .take_while(|r| {
            (r.method, r.scenario, r.seed, r.episode)
                == (first.method, first.scenario, first.seed, first.episode)
        })
        .map(|r| r.w_eval)
        .collect()
}

/// The best-known front: at every front weight (or, without a front, every optimum weight),
/// the higher of the optimum and every evaluated policy's return there.
pub(crate) fn best_known(records: &RunRecords) -> Vec<BestKnown> {
    let mut weights = front_weights(&records.front);
    if weights.is_empty() {
        weights = (records.optimum.iter())
            .filter(|r| optimum_at(&records.optimum, r.weight) == Some(r))
            .map(|r| r.weight)
            .collect();
    }
    weights
        .into_iter()
        .filter_map(|weight| {
            let optimum = optimum_at(&records.optimum, weight);
            let from_optimum = optimum.map(|o| BestKnown {
                weight,
                return_u: o.return_u,
                source: OPTIMUM_SOURCE.into(),
                f_p: o.f_p,
                f_v: o.f_v,
                optimum_u: Some(o.return_u),
            });
            let policy = (records.front.iter())
                .filter(|r| r.w_eval == weight)
                .max_by(|a, b| a.return_u.total_cmp(&b.return_u));
            let from_policy = policy.map(|r| BestKnown {
                weight,
                return_u: r.return_u,
                source: r.method.name().into(),
                f_p: r.f_p,
                f_v: r.f_v,
                optimum_u: optimum.map(|o| o.return_u),
            });
            match (from_optimum, from_policy) {
                (Some(o), Some(p)) if p.return_u > o.return_u => Some(p),
                (Some(o), _) => Some(o),
                (None, p) => p,
            }
        })
        .collect()
}

/// `best_front.csv`: per front weight the best-known value, where it came from, and the
/// optimum's own value.
pub(crate) fn best_front_table(records: &RunRecords) -> Result<DataFrame> {
    let mut rows = Rows::default();
    for best in best_known(records) {
        rows.push(
            &[("source", best.source)],
            &[
                ("weight".into(), Some(best.weight)),
                ("best_known_u".into(), Some(best.return_u)),
                ("f_p".into(), Some(best.f_p)),
                ("f_v".into(), Some(best.f_v)),
                ("optimum_u".into(), best.optimum_u),
            ],
            &[],
        );
    }
    rows.into_frame()
}

/// Expected utility (Zintgraf et al. 2015) of the points: the mean over `best`'s weights of the
/// best weighted return any point gives; and the maximum utility loss against `best`.
pub(crate) fn utility(points: &[(f64, f64)], best: &[BestKnown]) -> Option<(f64, f64)> {
    if points.is_empty() || best.is_empty() {
        return None;
    }
    let mut sum = 0.0;
    let mut loss: f64 = f64::NEG_INFINITY;
    for b in best {
        let u = points
            .iter()
            .map(|&(f_p, f_v)| crate::env::scalarize(b.weight, [f_p, f_v]))
            .fold(f64::NEG_INFINITY, f64::max);
        sum += u;
        loss = loss.max(b.return_u - u);
    }
    Some((sum / best.len() as f64, loss))
}

/// `yardstick.csv`: per (method, scenario, phase), the final greedy policy's return at the
/// phase's weight (from the front, over seeds) against the oracle and the optimum:
/// `regret_optimum` = optimum - greedy per seed, `gap_closed` = (greedy - oracle) / (optimum -
/// oracle) of the seeds' mean, and the seeds within `report.optimum_tolerance` of the optimum.
pub(crate) fn yardstick_table(
    run: &RunDescription,
    settings: &Settings,
    records: &RunRecords,
) -> Result<DataFrame> {
    let mut rows = Rows::default();
    for group in front_groups(&records.front) {
        let first = &group[0][0];
        let scenario = &run.scenarios[first.scenario];
        let phase = scenario.phase_of(first.episode, run.episodes);
        let weight = first.w_trained;
        let greedy: Vec<f64> = group
            .iter()
            .filter_map(|seed| seed.iter().find(|r| r.w_eval == weight))
            .map(|r| r.return_u)
            .collect();
        if greedy.is_empty() {
            continue;
        }
        let label = format!(
            "yardstick/{}/{}/{}",
            first.method.name(),
            scenario.name,
            phase.name
        );
        let oracle_u = oracle_at(&records.oracle, weight).map(|o| o.0);
        let optimum = optimum_at(&records.optimum, weight);
        let optimum_u = optimum.map(|o| o.return_u);
        let mean = greedy.iter().sum::<f64>() / greedy.len() as f64;
        let regrets: Option<Vec<f64>> = optimum_u.map(|o| greedy.iter().map(|g| o - g).collect());
        let gap_closed = oracle_u
            .zip(optimum_u)
            .filter(|(oracle, optimum)| optimum > oracle)
            .map(|(oracle, optimum)| (mean - oracle) / (optimum - oracle));
        let mut floats = vec![("weight".to_string(), Some(weight))];
        floats.extend(summary_columns(
            "greedy_u",
            Some(&greedy),
            run,
            settings,
            &label,
        ));
        floats.extend([
            ("oracle_u".to_string(), oracle_u),
            ("optimum_u".to_string(), optimum_u),
            (
                "optimum_ci_low".to_string(),
                optimum.map(|o| o.return_u_ci_low),
            ),
            (
                "optimum_ci_high".to_string(),
                optimum.map(|o| o.return_u_ci_high),
            ),
            (
                "optimum_shipped_u".to_string(),
                optimum.map(|o| o.shipped_return_u),
            ),
        ]);
        floats.extend(summary_columns(
            "regret_optimum",
            regrets.as_deref(),
            run,
            settings,
            &label,
        ));
        floats.push(("gap_closed".to_string(), gap_closed));
        let replays: Vec<_> = group
            .iter()
            .filter_map(|seed| seed.iter().find(|r| r.w_eval == weight)?.replays)
            .collect();
        floats.extend(replay_columns(&replays, run, settings, &label));
        let fuzzy = fuzzy_optimum_at(&records.optimum, weight);
        let reference_mean = (!replays.is_empty()).then(|| {
            replays.iter().map(|r| r.reference_return_u).sum::<f64>() / replays.len() as f64
        });
        floats.extend([
            ("fuzzy_optimum_u".to_string(), fuzzy.map(|f| f.return_u)),
            (
                "fuzzy_optimum_ci_low".to_string(),
                fuzzy.map(|f| f.return_u_ci_low),
            ),
            (
                "fuzzy_optimum_ci_high".to_string(),
                fuzzy.map(|f| f.return_u_ci_high),
            ),
            (
                "representation_gap".to_string(),
                optimum_u.zip(fuzzy).map(|(o, f)| o - f.return_u),
            ),
            (
                "regret_fuzzy_optimum".to_string(),
                fuzzy.zip(reference_mean).map(|(f, r)| f.return_u - r),
            ),
        ]);
        let at_optimum = optimum_u.map(|o| {
            greedy
                .iter()
                .filter(|&&g| g >= o - settings.optimum_tolerance)
                .count() as i64
        });
        rows.push(
            &[
                ("method", first.method.name().to_string()),
                ("scenario", scenario.name.clone()),
                ("phase", phase.name),
            ],
            &floats,
            &[
                ("seeds_at_optimum", at_optimum),
                ("reference_seeds", Some(replays.len() as i64)),
                ("n_seeds", Some(greedy.len() as i64)),
            ],
        );
    }
    rows.into_frame()
}

/// The summary columns of phase-end greedy policies replayed at the reference step
/// (`reference_greedy_u`) and of what the integrator changes in each (`integrator_gap`: the
/// shipped-step ensemble mean minus the reference one), over the seeds that have them; null
/// without any.
pub(crate) fn replay_columns(
    replays: &[crate::records::PolicyReplays],
    run: &RunDescription,
    settings: &Settings,
    label: &str,
) -> Vec<(String, Option<f64>)> {
    let reference: Vec<f64> = replays.iter().map(|r| r.reference_return_u).collect();
    let gap: Vec<f64> = replays
        .iter()
        .map(|r| r.ensemble_return_u - r.reference_return_u)
        .collect();
    let present =
        |values: &[f64]| -> Option<Vec<f64>> { (!values.is_empty()).then(|| values.to_vec()) };
    let mut columns = summary_columns(
        "reference_greedy_u",
        present(&reference).as_deref(),
        run,
        settings,
        label,
    );
    columns.extend(summary_columns(
        "integrator_gap",
        present(&gap).as_deref(),
        run,
        settings,
        label,
    ));
    columns
}

/// The phase-end replays of `method`'s seeds in scenario `scenario` after episode `episode`,
/// at the weight they were trained at.
pub(crate) fn phase_end_replays(
    front: &[FrontRecord],
    method: Method,
    scenario: usize,
    episode: u32,
) -> Vec<crate::records::PolicyReplays> {
    front
        .iter()
        .filter(|r| {
            (r.method, r.scenario, r.episode) == (method, scenario, episode)
                && r.w_eval == r.w_trained
        })
        .filter_map(|r| r.replays)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn best(weight: f64, return_u: f64) -> BestKnown {
        BestKnown {
            weight,
            return_u,
            source: OPTIMUM_SOURCE.into(),
            f_p: 0.0,
            f_v: 0.0,
            optimum_u: Some(return_u),
        }
    }

    #[test]
    fn utility_of_known_fronts() {
        let front = [best(0.0, 1.0), best(0.5, 0.75), best(1.0, 1.0)];
        // (1, 0) alone: U = 0, 0.5, 1; mean 0.5; worst loss 1 at w = 0
        assert_eq!(utility(&[(1.0, 0.0)], &front), Some((0.5, 1.0)));
        // both extremes: U = 1, 0.5, 1; mean 2.5 / 3; loss 0.25 at w = 0.5
        let (eu, loss) = utility(&[(1.0, 0.0), (0.0, 1.0)], &front).unwrap();
        assert!((eu - 2.5 / 3.0).abs() < 1e-15);
        assert!((loss - 0.25).abs() < 1e-15);
        assert_eq!(utility(&[], &front), None);
    }
}
