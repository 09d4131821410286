//! Table 4, steady state and re-convergence, and learning curves (README, "Results folder"),
//! aggregated in plain Rust from the records, with the bootstrap intervals of [`super::stats`].

use super::stats::{self, Evaluation};
use super::Settings;
use crate::error::Result;
use crate::records::io::{frame, polars_error};
use crate::records::{oracle_at, EpisodeRecord, Method, Phase, RunDescription, RunRecords};
use polars::prelude::*;

/// Sample mean and standard deviation (`None` for fewer than two values).
pub fn mean_sd(values: &[f64]) -> (f64, Option<f64>) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let sd = (values.len() > 1)
        .then(|| (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt());
    (mean, sd)
}

/// Median of `values` (the mean of the middle two for an even count; NaN for none).
///
/// ```
/// use snakegait::report::tables::median;
/// assert_eq!(median(&[50.0, 2350.0, 50.0, 150.0]), 100.0);
/// ```
pub fn median(values: &[f64]) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    match sorted.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => sorted[n / 2],
        n => (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0,
    }
}

/// Episodes from the start of a phase until the moving average of `return_u` (window `window`,
/// restricted to the phase) stays within `tolerance` (relative) of its final value.
///
/// ```
/// use snakegait::report::tables::episodes_to_steady;
/// let returns = [0.0, 0.2, 0.4, 0.5, 0.5, 0.5, 0.5, 0.5];
/// assert_eq!(episodes_to_steady(&returns, 1, 0.02), 3);
/// ```
pub fn episodes_to_steady(returns: &[f64], window: usize, tolerance: f64) -> usize {
    let moving: Vec<f64> = (0..returns.len())
        .map(|i| {
            let from = (i + 1).saturating_sub(window);
            returns[from..=i].iter().sum::<f64>() / (i + 1 - from) as f64
        })
        .collect();
    let Some(&last) = moving.last() else { return 0 };
    let band = tolerance * last.abs();
    moving
        .iter()
        .rposition(|m| (m - last).abs() > band)
        .map_or(0, |outside| outside + 1)
}

/// Training episodes of a phase before its greedy evaluations settle: the greedy returns stay
/// within `tolerance` (relative) of the phase's last one from that evaluation on.
///
/// ```
/// use snakegait::report::stats::Evaluation;
/// use snakegait::report::tables::greedy_episodes_to_steady;
/// let evals: Vec<Evaluation> = [0.3, 0.6, 0.5, 0.5]
///     .iter()
///     .zip([50, 100, 150, 200])
///     .map(|(&return_u, episodes)| Evaluation { episodes, return_u })
///     .collect();
/// assert_eq!(greedy_episodes_to_steady(&evals, 0.02), 150);
/// ```
pub fn greedy_episodes_to_steady(evaluations: &[Evaluation], tolerance: f64) -> u32 {
    let returns: Vec<f64> = evaluations.iter().map(|e| e.return_u).collect();
    let settled = episodes_to_steady(&returns, 1, tolerance);
    evaluations.get(settled).map_or(0, |e| e.episodes)
}

/// A numeric field of an episode record.
pub type Field = fn(&EpisodeRecord) -> f64;

/// Table 4's three quantities.
pub const TABLE4_METRICS: [(&str, Field); 3] = [
    ("power_w", |r| r.power_w),
    ("velocity_mps", |r| r.velocity_mps),
    ("return_u", |r| r.return_u),
];

/// Records of one (method, scenario), grouped by seed and ordered by episode.
struct MethodScenario<'a> {
    method: Method,
    scenario: usize,
    by_seed: Vec<Vec<&'a EpisodeRecord>>,
}

/// Sorted records grouped by (method, scenario), then by seed.
fn series(records: &[EpisodeRecord]) -> Vec<MethodScenario<'_>> {
    let mut out: Vec<MethodScenario<'_>> = Vec::new();
    for seed in
        records.chunk_by(|a, b| (a.method, a.scenario, a.seed) == (b.method, b.scenario, b.seed))
    {
        let (method, scenario) = (seed[0].method, seed[0].scenario);
        if out
            .last()
            .is_none_or(|s| (s.method, s.scenario) != (method, scenario))
        {
            out.push(MethodScenario {
                method,
                scenario,
                by_seed: Vec::new(),
            });
        }
        out.last_mut()
            .expect("just pushed")
            .by_seed
            .push(seed.iter().collect());
    }
    out
}

/// One seed's records within one phase.
pub struct SeedPhase<'a> {
    /// The phase's training episodes, in order.
    pub episodes: Vec<&'a EpisodeRecord>,
    /// The greedy evaluations that followed them, in order.
    pub greedy: Vec<&'a EpisodeRecord>,
}

/// The records of one (method, scenario, phase), seed by seed.
pub struct PhaseSeries<'a> {
    /// Learner.
    pub method: Method,
    /// Index into the description's scenarios.
    pub scenario: usize,
    /// The phase.
    pub phase: Phase,
    /// One entry per seed, in seed order.
    pub seeds: Vec<SeedPhase<'a>>,
}

impl PhaseSeries<'_> {
    /// Per seed, the mean of `f` over the phase's last `window` training episodes.
    pub fn tail_means(&self, window: usize, f: Field) -> Vec<f64> {
        self.seeds
            .iter()
            .map(|seed| {
                let tail = &seed.episodes[seed.episodes.len().saturating_sub(window)..];
                tail.iter().map(|r| f(r)).sum::<f64>() / tail.len() as f64
            })
            .collect()
    }

    /// Per seed, the mean of `f` over the greedy evaluations that followed the phase's last
    /// `window` training episodes; `None` if a seed has none.
    pub fn greedy_tail_means(&self, window: u32, f: Field) -> Option<Vec<f64>> {
        let from = self.phase.end.saturating_sub(window).max(self.phase.start);
        self.seeds
            .iter()
            .map(|seed| {
                let tail: Vec<f64> = seed
                    .greedy
                    .iter()
                    .filter(|r| r.episode >= from)
                    .map(|r| f(r))
                    .collect();
                (!tail.is_empty()).then(|| stats::mean(&tail))
            })
            .collect()
    }

    /// Per seed, the greedy evaluations as (training episodes of the phase so far, return);
    /// `None` if a seed has none.
    pub fn evaluations(&self) -> Option<Vec<Vec<Evaluation>>> {
        self.seeds
            .iter()
            .map(|seed| {
                (!seed.greedy.is_empty()).then(|| {
                    seed.greedy
                        .iter()
                        .map(|r| Evaluation {
                            episodes: r.episode + 1 - self.phase.start,
                            return_u: r.return_u,
                        })
                        .collect()
                })
            })
            .collect()
    }

    /// `scenario/phase` with the method, for labels.
    fn label(&self, run: &RunDescription) -> String {
        format!(
            "{}/{}/{}",
            self.method.name(),
            run.scenarios[self.scenario].name,
            self.phase.name
        )
    }
}

/// Every (method, scenario, phase) of the records, in table order.
pub fn phase_series<'a>(run: &RunDescription, records: &'a RunRecords) -> Vec<PhaseSeries<'a>> {
    let greedy = series(&records.greedy);
    let mut out = Vec::new();
    for s in series(&records.episodes) {
        let evaluated = greedy
            .iter()
            .find(|g| (g.method, g.scenario) == (s.method, s.scenario));
        for phase in run.scenarios[s.scenario].phases(run.episodes) {
            let range = phase.start..phase.end;
            let seeds = s
                .by_seed
                .iter()
                .map(|episodes| SeedPhase {
                    episodes: episodes
                        .iter()
                        .copied()
                        .filter(|r| range.contains(&r.episode))
                        .collect(),
                    greedy: evaluated
                        .and_then(|g| g.by_seed.iter().find(|e| e[0].seed == episodes[0].seed))
                        .map(|e| {
                            e.iter()
                                .copied()
                                .filter(|r| range.contains(&r.episode))
                                .collect()
                        })
                        .unwrap_or_default(),
                })
                .collect();
            out.push(PhaseSeries {
                method: s.method,
                scenario: s.scenario,
                phase,
                seeds,
            });
        }
    }
    out
}

/// Rows of string keys and float (nullable) and integer columns, in the order first pushed.
#[derive(Default)]
pub struct Rows {
    keys: Vec<(String, Vec<String>)>,
    floats: Vec<(String, Vec<Option<f64>>)>,
    counts: Vec<(String, Vec<Option<i64>>)>,
}

impl Rows {
    /// Appends one row; every row must name the same columns in the same order.
    pub fn push(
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
    pub fn into_frame(self) -> Result<DataFrame> {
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
pub fn summary_columns(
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

/// Table 4: per (method, scenario, phase), each seed's mean over the last `steady_window`
/// episodes of the phase, then over seeds the mean, sample SD, 95 % bootstrap interval and IQM;
/// the `greedy_*` columns do the same over the greedy evaluations in that window (null when
/// there are none).
pub fn table4(
    run: &RunDescription,
    settings: &Settings,
    records: &RunRecords,
) -> Result<DataFrame> {
    let window = settings.steady_window;
    let mut rows = Rows::default();
    let metrics = TABLE4_METRICS;
    for p in phase_series(run, records) {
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
        rows.push(
            &keys(run, &p),
            &floats,
            &[("n_seeds", Some(p.seeds.len() as i64))],
        );
    }
    rows.into_frame()
}

/// Steady state and re-convergence per (method, scenario, phase) (docs/DESIGN.md,
/// "Statistics"): the moving-average counts of the training and greedy returns (mean, SD,
/// median, interval), and, against the oracle of the phase's weight, `episodes_to_oracle` (with
/// the number of censored seeds), `regret` and `regret_500`.
pub fn steady_state(
    run: &RunDescription,
    settings: &Settings,
    records: &RunRecords,
) -> Result<DataFrame> {
    let mut rows = Rows::default();
    for p in phase_series(run, records) {
        let label = format!("steady_state/{}", p.label(run));
        let counts: Vec<f64> = p
            .seeds
            .iter()
            .map(|seed| {
                let returns: Vec<f64> = seed.episodes.iter().map(|r| r.return_u).collect();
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
        let to_oracle = oracle
            .zip(evaluations.as_ref())
            .map(|((oracle_u, _), seeds)| {
                seeds
                    .iter()
                    .map(|evals| {
                        stats::episodes_to_oracle(
                            evals,
                            oracle_u,
                            settings.oracle_tolerance,
                            settings.hold_evaluations as usize,
                            p.phase.end - p.phase.start,
                        )
                    })
                    .collect::<Vec<_>>()
            });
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
        rows.push(
            &keys(run, &p),
            &floats,
            &[
                ("episodes_to_oracle_censored", censored),
                ("n_seeds", Some(p.seeds.len() as i64)),
            ],
        );
    }
    rows.into_frame()
}

/// Learning curves: per (method, scenario, block of `curve_block` episodes), means over the block
/// and the seeds, and the SD over seeds of the block's mean return.
pub fn curves(
    run: &RunDescription,
    settings: &Settings,
    records: &[EpisodeRecord],
) -> Result<DataFrame> {
    let block = settings.curve_block as usize;
    let (mut method, mut scenario) = (Vec::new(), Vec::new());
    let mut ints: [Vec<i64>; 3] = Default::default();
    let mut floats: [Vec<Option<f64>>; 5] = Default::default();
    for s in series(records) {
        let episodes = s.by_seed[0].len();
        for (index, start) in (0..episodes).step_by(block).enumerate() {
            let end = (start + block).min(episodes);
            let block_mean = |seed: &Vec<&EpisodeRecord>, f: fn(&EpisodeRecord) -> f64| {
                seed[start..end].iter().map(|r| f(r)).sum::<f64>() / (end - start) as f64
            };
            let seeds_mean = |f: fn(&EpisodeRecord) -> f64| {
                mean_sd(
                    &s.by_seed
                        .iter()
                        .map(|seed| block_mean(seed, f))
                        .collect::<Vec<_>>(),
                )
            };
            let (u, u_sd) = seeds_mean(|r| r.return_u);
            method.push(s.method.name());
            scenario.push(run.scenarios[s.scenario].name.clone());
            for (column, value) in ints
                .iter_mut()
                .zip([index as i64, start as i64, end as i64 - 1])
            {
                column.push(value);
            }
            let values = [
                Some(s.by_seed[0][start].weight),
                Some(u),
                u_sd,
                Some(seeds_mean(|r| r.power_w).0),
                Some(seeds_mean(|r| r.velocity_mps).0),
            ];
            for (column, value) in floats.iter_mut().zip(values) {
                column.push(value);
            }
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
            .and_then(|c| c.str())
            .map_err(polars_error)?
            .iter()
            .map(|v| v.unwrap_or_default().to_string())
            .collect())
    };
    let number = |name: &str| -> Result<Vec<Option<f64>>> {
        Ok(table4
            .column(name)
            .and_then(|c| c.f64())
            .map_err(polars_error)?
            .iter()
            .collect())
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
