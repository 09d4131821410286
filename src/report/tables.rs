//! Table 4, steady state and re-convergence, and learning curves (README, "Results folder"),
//! aggregated in plain Rust from the records, with the bootstrap intervals of [`super::stats`].

use super::series::{Field, PhaseSeries};
use super::stats::{self, episodes_to_steady, greedy_episodes_to_steady, mean_sd, median};
use super::Settings;
use crate::error::Result;
use crate::records::io::frame;
use crate::records::{
    optimum_at, oracle_at, OptimumRecord, OracleRecord, RunDescription, RunRecords,
};
use polars::prelude::*;

/// Table 4's three quantities.
pub(crate) const TABLE4_METRICS: [(&str, Field); 3] = [
    ("power_w", |r| r.outcome.power_w),
    ("velocity_mps", |r| r.outcome.velocity_mps),
    ("return_u", |r| r.outcome.return_u),
];

/// Rows of string keys and float (nullable) and integer columns, in the order first pushed.
#[derive(Default)]
pub(crate) struct Rows {
    keys: Vec<(String, Vec<String>)>,
    floats: Vec<(String, Vec<Option<f64>>)>,
    counts: Vec<(String, Vec<Option<i64>>)>,
}

impl Rows {
    /// Appends one row; every row must name the same columns in the same order.
    pub(crate) fn push(
        &mut self,
        keys: &[(&str, String)],
        floats: &[(String, Option<f64>)],
        counts: &[(&str, Option<i64>)],
    ) {
        if self.keys.is_empty() {
            self.keys = keys
                .iter()
                .map(|(n, _)| (n.to_string(), Vec::new()))
                .collect();
            self.floats = floats
                .iter()
                .map(|(n, _)| (n.clone(), Vec::new()))
                .collect();
            self.counts = counts
                .iter()
                .map(|(n, _)| (n.to_string(), Vec::new()))
                .collect();
        }
        for ((_, column), (_, value)) in self.keys.iter_mut().zip(keys) {
            column.push(value.clone());
        }
        for ((_, column), (_, value)) in self.floats.iter_mut().zip(floats) {
            column.push(*value);
        }
        for ((_, column), (_, value)) in self.counts.iter_mut().zip(counts) {
            column.push(*value);
        }
    }

    /// The frame: keys, then floats, then counts.
    pub(crate) fn into_frame(self) -> Result<DataFrame> {
        let keys = self
            .keys
            .into_iter()
            .map(|(name, values)| Column::new(name.into(), values));
        let floats = self
            .floats
            .into_iter()
            .map(|(name, values)| Column::new(name.into(), values));
        let counts = self
            .counts
            .into_iter()
            .map(|(name, values)| Column::new(name.into(), values));
        frame(keys.chain(floats).chain(counts).collect())
    }
}

/// The columns `<name>_mean, _sd, _ci_low, _ci_high, _iqm` of per-seed `values` (null without
/// values, SD null for one seed); the interval's stream is named by `label`.
pub(crate) fn summary_columns(
    name: &str,
    values: Option<&[f64]>,
    run: &RunDescription,
    settings: &Settings,
    label: &str,
) -> Vec<(String, Option<f64>)> {
    let mut rng = stats::stream(run.experiment_seed, &format!("{label}/{name}"));
    let summary = values.and_then(|v| stats::summarize(v, settings.bootstrap_resamples, &mut rng));
    let sd = values.and_then(|v| mean_sd(v).1);
    [
        ("mean", summary.map(|s| s.mean)),
        ("sd", sd),
        ("ci_low", summary.map(|s| s.ci_low)),
        ("ci_high", summary.map(|s| s.ci_high)),
        ("iqm", summary.map(|s| s.iqm)),
    ]
    .into_iter()
    .map(|(suffix, value)| (format!("{name}_{suffix}"), value))
    .collect()
}

fn keys(run: &RunDescription, p: &PhaseSeries<'_>) -> [(&'static str, String); 3] {
    [
        ("method", p.method.name().to_string()),
        ("scenario", run.scenarios[p.scenario].name.clone()),
        ("phase", p.phase.name.clone()),
    ]
}

/// How close to the oracle's return a seed's final greedy policy must come to count in
/// `seeds_at_oracle`, U per slot.
pub(crate) const SEEDS_AT_ORACLE_TOLERANCE_U: f64 = 0.01;

/// Seeds whose last greedy evaluation of the phase returns at least the oracle's return of the
/// phase's weight minus [`SEEDS_AT_ORACLE_TOLERANCE_U`]; `None` without an oracle or greedy
/// evaluations.
fn seeds_at_oracle(p: &PhaseSeries<'_>, oracle: &[OracleRecord]) -> Option<i64> {
    let (oracle_u, _) = oracle_at(oracle, p.phase.weight)?;
    let last: Option<Vec<f64>> = p
        .seeds
        .iter()
        .map(|s| s.greedy.last().map(|r| r.outcome.return_u))
        .collect();
    Some(
        last?
            .into_iter()
            .filter(|&u| u >= oracle_u - SEEDS_AT_ORACLE_TOLERANCE_U)
            .count() as i64,
    )
}

/// `optimum_u`, `regret_optimum` = optimum - `greedy_u` and `gap_closed` = (`greedy_u` - oracle)
/// / (optimum - oracle) at `weight` (each null without its inputs; `gap_closed` also when the
/// optimum does not exceed the oracle).
fn against_optimum(
    weight: f64,
    greedy_u: Option<f64>,
    oracle: &[OracleRecord],
    optimum: &[OptimumRecord],
) -> [(String, Option<f64>); 3] {
    let optimum_u = optimum_at(optimum, weight).map(|o| o.return_u);
    let oracle_u = oracle_at(oracle, weight).map(|o| o.0);
    let gap = |(g, (o, best)): (f64, (f64, f64))| (best > o).then(|| (g - o) / (best - o));
    [
        ("optimum_u".into(), optimum_u),
        (
            "regret_optimum".into(),
            optimum_u.zip(greedy_u).map(|(o, g)| o - g),
        ),
        (
            "gap_closed".into(),
            greedy_u.zip(oracle_u.zip(optimum_u)).and_then(gap),
        ),
    ]
}

/// Table 4: per (method, scenario, phase), each seed's mean over the last `steady_window`
/// episodes of the phase, then over seeds the mean, sample SD, 95 % bootstrap interval and IQM;
/// the `greedy_*` columns do the same over the greedy evaluations in that window (null when
/// there are none); `seeds_at_oracle` counts the seeds whose final greedy policy is within 0.01
/// of the oracle; `optimum_u`, `regret_optimum` (optimum - greedy mean) and `gap_closed`
/// ((greedy mean - oracle) / (optimum - oracle)) measure the greedy mean against the optimum
/// (null without one).
pub(crate) fn table4(
    run: &RunDescription,
    settings: &Settings,
    oracle: &[OracleRecord],
    optimum: &[OptimumRecord],
    series: &[PhaseSeries<'_>],
) -> Result<DataFrame> {
    let window = settings.steady_window;
    let mut rows = Rows::default();
    let metrics = TABLE4_METRICS;
    for p in series {
        let label = format!("table4/{}", p.label(run));
        let mut floats = vec![("weight".to_string(), Some(p.phase.weight))];
        for (name, f) in metrics {
            let values = p.tail_means(window as usize, f);
            floats.extend(summary_columns(name, Some(&values), run, settings, &label));
        }
        for (name, f) in metrics {
            let values = p.greedy_tail_means(window, f);
            floats.extend(summary_columns(
                &format!("greedy_{name}"),
                values.as_deref(),
                run,
                settings,
                &label,
            ));
        }
        let greedy_u = p
            .greedy_tail_means(window, |r| r.outcome.return_u)
            .map(|v| stats::mean(&v));
        floats.extend(against_optimum(p.phase.weight, greedy_u, oracle, optimum));
        rows.push(
            &keys(run, p),
            &floats,
            &[
                ("seeds_at_oracle", seeds_at_oracle(p, oracle)),
                ("n_seeds", Some(p.seeds.len() as i64)),
            ],
        );
    }
    rows.into_frame()
}

/// Steady state and re-convergence per (method, scenario, phase) (docs/DESIGN.md,
/// "Statistics"): the moving-average counts of the training and greedy returns (mean, SD,
/// median, interval), and, against the oracle of the phase's weight, `episodes_to_oracle` (with
/// the number of censored seeds), `regret` and `regret_500`.
pub(crate) fn steady_state(
    run: &RunDescription,
    settings: &Settings,
    records: &RunRecords,
    series: &[PhaseSeries<'_>],
) -> Result<DataFrame> {
    let mut rows = Rows::default();
    for p in series {
        let label = format!("steady_state/{}", p.label(run));
        let counts: Vec<f64> = p
            .seeds
            .iter()
            .map(|seed| {
                let returns: Vec<f64> = seed.episodes.iter().map(|r| r.outcome.return_u).collect();
                episodes_to_steady(
                    &returns,
                    settings.steady_window as usize,
                    settings.steady_tolerance,
                ) as f64
            })
            .collect();
        let evaluations = p.evaluations();
        let greedy_counts: Option<Vec<f64>> = evaluations.as_ref().map(|seeds| {
            seeds
                .iter()
                .map(|evals| f64::from(greedy_episodes_to_steady(evals, settings.steady_tolerance)))
                .collect()
        });
        let oracle = oracle_at(&records.oracle, p.phase.weight);
        // per seed, episodes until the greedy policy holds `target_u` within `tolerance`
        let episodes_to = |target_u: f64, tolerance: f64| {
            evaluations.as_ref().map(|seeds| {
                seeds
                    .iter()
                    .map(|evals| {
                        stats::episodes_to_oracle(
                            evals,
                            target_u,
                            tolerance,
                            settings.hold_evaluations as usize,
                            p.phase.end - p.phase.start,
                        )
                    })
                    .collect::<Vec<_>>()
            })
        };
        let to_oracle =
            oracle.and_then(|(oracle_u, _)| episodes_to(oracle_u, settings.oracle_tolerance));
        let regrets = |within: Option<u32>| -> Option<Vec<f64>> {
            let (oracle_u, _) = oracle?;
            evaluations
                .as_ref()?
                .iter()
                .map(|evals| stats::regret(evals, oracle_u, within))
                .collect()
        };
        let mut floats = vec![
            ("oracle_u".to_string(), oracle.map(|o| o.0)),
            ("oracle_freq_deg".to_string(), oracle.map(|o| o.1)),
        ];
        let with_median = |name: &str, values: Option<&[f64]>| {
            let mut columns = summary_columns(name, values, run, settings, &label);
            columns.push((format!("{name}_median"), values.map(median)));
            columns
        };
        floats.extend(with_median("episodes_to_steady", Some(&counts)));
        floats.extend(with_median(
            "greedy_episodes_to_steady",
            greedy_counts.as_deref(),
        ));
        let oracle_episodes: Option<Vec<f64>> = to_oracle
            .as_ref()
            .map(|seeds| seeds.iter().map(|t| f64::from(t.episodes)).collect());
        floats.extend(with_median(
            "episodes_to_oracle",
            oracle_episodes.as_deref(),
        ));
        floats.extend(summary_columns(
            "regret",
            regrets(None).as_deref(),
            run,
            settings,
            &label,
        ));
        floats.extend(summary_columns(
            "regret_500",
            regrets(Some(500)).as_deref(),
            run,
            settings,
            &label,
        ));
        let censored = to_oracle
            .as_ref()
            .map(|seeds| seeds.iter().filter(|t| t.censored).count() as i64);
        let optimum_u = optimum_at(&records.optimum, p.phase.weight).map(|o| o.return_u);
        let to_optimum = optimum_u.and_then(|o| episodes_to(o, settings.optimum_tolerance));
        let optimum_episodes: Option<Vec<f64>> = to_optimum
            .as_ref()
            .map(|seeds| seeds.iter().map(|t| f64::from(t.episodes)).collect());
        floats.extend(with_median(
            "episodes_to_optimum",
            optimum_episodes.as_deref(),
        ));
        let optimum_regrets: Option<Vec<f64>> = optimum_u.and_then(|o| {
            evaluations
                .as_ref()?
                .iter()
                .map(|evals| stats::regret(evals, o, None))
                .collect()
        });
        floats.extend(summary_columns(
            "regret_optimum",
            optimum_regrets.as_deref(),
            run,
            settings,
            &label,
        ));
        let last_greedy: Option<Vec<f64>> = p
            .seeds
            .iter()
            .map(|s| s.greedy.last().map(|r| r.outcome.return_u))
            .collect();
        let [optimum_column, _, gap_closed] = against_optimum(
            p.phase.weight,
            last_greedy.as_deref().map(stats::mean),
            &records.oracle,
            &records.optimum,
        );
        floats.extend([optimum_column, gap_closed]);
        floats.extend(summary_columns(
            "final_greedy_u",
            last_greedy.as_deref(),
            run,
            settings,
            &label,
        ));
        let replays = super::yardstick::phase_end_replays(
            &records.front,
            p.method,
            p.scenario,
            p.phase.end - 1,
        );
        floats.extend(super::yardstick::replay_columns(
            &replays, run, settings, &label,
        ));
        let optimum_censored = to_optimum
            .as_ref()
            .map(|seeds| seeds.iter().filter(|t| t.censored).count() as i64);
        let seeds_at_optimum = optimum_u.zip(last_greedy.as_ref()).map(|(o, last)| {
            last.iter()
                .filter(|&&u| u >= o - settings.optimum_tolerance)
                .count() as i64
        });
        rows.push(
            &keys(run, p),
            &floats,
            &[
                ("episodes_to_oracle_censored", censored),
                ("seeds_at_oracle", seeds_at_oracle(p, &records.oracle)),
                ("episodes_to_optimum_censored", optimum_censored),
                ("seeds_at_optimum", seeds_at_optimum),
                ("n_seeds", Some(p.seeds.len() as i64)),
            ],
        );
    }
    rows.into_frame()
}

/// Learning curves: per (method, scenario, block of `curve_block` episodes counted from each
/// phase's start, [`PhaseSeries::blocks`]), means over the block and the seeds, and the SD over
/// seeds of the block's mean return. Blocks are numbered through the scenario.
pub(crate) fn curves(
    run: &RunDescription,
    settings: &Settings,
    series: &[PhaseSeries<'_>],
) -> Result<DataFrame> {
    let block = settings.curve_block as usize;
    let (mut method, mut scenario) = (Vec::new(), Vec::new());
    let mut ints: [Vec<i64>; 3] = Default::default();
    let mut floats: [Vec<Option<f64>>; 5] = Default::default();
    let mut index = 0;
    for (k, p) in series.iter().enumerate() {
        if k == 0 || (series[k - 1].method, series[k - 1].scenario) != (p.method, p.scenario) {
            index = 0;
        }
        for b in p.blocks(block) {
            let seeds_mean = |f: Field| mean_sd(&b.seed_means(f));
            let (u, u_sd) = seeds_mean(|r| r.outcome.return_u);
            method.push(p.method.name());
            scenario.push(run.scenarios[p.scenario].name.clone());
            for (column, value) in
                ints.iter_mut()
                    .zip([index, i64::from(b.start), i64::from(b.end) - 1])
            {
                column.push(value);
            }
            let values = [
                Some(p.phase.weight),
                Some(u),
                u_sd,
                Some(seeds_mean(|r| r.outcome.power_w).0),
                Some(seeds_mean(|r| r.outcome.velocity_mps).0),
            ];
            for (column, value) in floats.iter_mut().zip(values) {
                column.push(value);
            }
            index += 1;
        }
    }
    let [block_index, first, last] = ints;
    let [weight, u, u_sd, p, v] = floats;
    frame(vec![
        Column::new("method".into(), method),
        Column::new("scenario".into(), scenario),
        Column::new("block".into(), block_index),
        Column::new("episode_start".into(), first),
        Column::new("episode_end".into(), last),
        Column::new("weight".into(), weight),
        Column::new("return_u_mean".into(), u),
        Column::new("return_u_sd".into(), u_sd),
        Column::new("power_w_mean".into(), p),
        Column::new("velocity_mps_mean".into(), v),
    ])
}

/// Table 4 as a compact text table for the terminal (power in mW, as in the paper).
pub fn format_table4(table4: &DataFrame) -> Result<String> {
    let text = |name: &str| -> Result<Vec<String>> {
        Ok(table4
            .column(name)
            .and_then(|c| c.str())?
            .iter()
            .map(|v| v.unwrap_or_default().to_string())
            .collect())
    };
    let number = |name: &str| -> Result<Vec<Option<f64>>> {
        Ok(table4.column(name).and_then(|c| c.f64())?.iter().collect())
    };
    let (method, scenario, phase) = (text("method")?, text("scenario")?, text("phase")?);
    let (w, p, p_sd) = (
        number("weight")?,
        number("power_w_mean")?,
        number("power_w_sd")?,
    );
    let (v, v_sd, u, u_sd) = (
        number("velocity_mps_mean")?,
        number("velocity_mps_sd")?,
        number("return_u_mean")?,
        number("return_u_sd")?,
    );
    let greedy_u = number("greedy_return_u_mean")?;
    let sd = |x: Option<f64>, scale: f64, digits: usize| {
        x.map_or("-".to_string(), |x| format!("{:.digits$}", x * scale))
    };
    let mut out = format!(
        "{:<8} {:<12} {:<7} {:>4} {:>18} {:>20} {:>16} {:>9}\n",
        "method", "scenario", "phase", "w", "power (mW)", "velocity (m/s)", "return U", "greedy U"
    );
    for i in 0..method.len() {
        out += &format!(
            "{:<8} {:<12} {:<7} {:>4.2} {:>10.1} +- {:<5} {:>8.4} +- {:<7} {:>7.4} +- {:<6} {:>8}\n",
            method[i],
            scenario[i],
            phase[i],
            w[i].unwrap_or(f64::NAN),
            p[i].unwrap_or(f64::NAN) * 1000.0,
            sd(p_sd[i], 1000.0, 1),
            v[i].unwrap_or(f64::NAN),
            sd(v_sd[i], 1.0, 4),
            u[i].unwrap_or(f64::NAN),
            sd(u_sd[i], 1.0, 4),
            sd(greedy_u[i], 1.0, 4),
        );
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steady_state_waits_for_the_moving_average_to_settle() {
        let mut returns = vec![0.1; 10];
        returns.extend(vec![0.6; 40]);
        // window 10: the average reaches 0.6 once the window holds no 0.1 (from episode 19 on)
        assert_eq!(episodes_to_steady(&returns, 10, 0.02), 19);
        assert_eq!(episodes_to_steady(&[0.5; 5], 10, 0.02), 0);
    }

    #[test]
    fn mean_and_sample_sd() {
        let (mean, sd) = mean_sd(&[1.0, 2.0, 3.0]);
        assert_eq!(mean, 2.0);
        assert!((sd.unwrap() - 1.0).abs() < 1e-12);
        assert_eq!(mean_sd(&[4.0]).1, None);
    }
}
