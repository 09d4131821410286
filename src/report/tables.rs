//! Table 4, steady-state episodes and learning curves (README, "Results folder"), aggregated in
//! plain Rust from the episode records, and the polars frames that hold them.

use super::Settings;
use crate::error::Result;
use crate::records::io::{frame, polars_error};
use crate::records::{phases, EpisodeRecord, Phase, RunDescription, RunRecords};
use polars::prelude::*;
use std::ops::Range;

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

/// Records of one (method, scenario), grouped by seed and ordered by episode.
#[derive(Clone)]
struct MethodScenario<'a> {
    method: &'static str,
    scenario: &'a str,
    by_seed: Vec<Vec<&'a EpisodeRecord>>,
}

fn series<'a>(records: &'a [EpisodeRecord], run: &'a RunDescription) -> Vec<MethodScenario<'a>> {
    let mut out: Vec<MethodScenario<'a>> = Vec::new();
    for record in records {
        let (method, scenario) = (
            record.method.name(),
            run.scenarios[record.scenario].name.as_str(),
        );
        if out
            .last()
            .is_none_or(|s| s.method != method || s.scenario != scenario)
        {
            out.push(MethodScenario {
                method,
                scenario,
                by_seed: Vec::new(),
            });
        }
        let current = out.last_mut().expect("just pushed");
        if current
            .by_seed
            .last()
            .is_none_or(|seed: &Vec<&EpisodeRecord>| seed[0].seed != record.seed)
        {
            current.by_seed.push(Vec::new());
        }
        current
            .by_seed
            .last_mut()
            .expect("just pushed")
            .push(record);
    }
    out
}

/// Every (method, scenario) series with each phase of its scenario's schedule.
fn series_phases<'a>(
    records: &'a [EpisodeRecord],
    run: &'a RunDescription,
) -> Vec<(MethodScenario<'a>, Phase)> {
    let mut out = Vec::new();
    for s in series(records, run) {
        let scenario = run
            .scenarios
            .iter()
            .find(|c| c.name == s.scenario)
            .expect("known scenario");
        for phase in phases(&scenario.schedule, run.episodes) {
            out.push((s.clone(), phase));
        }
    }
    out
}

/// Accumulates rows of string keys and float statistics.
#[derive(Default)]
struct Rows {
    method: Vec<&'static str>,
    scenario: Vec<String>,
    phase: Vec<String>,
    floats: Vec<(String, Vec<Option<f64>>)>,
    counts: Vec<(String, Vec<i64>)>,
}

impl Rows {
    fn push(
        &mut self,
        method: &'static str,
        scenario: &str,
        phase: &str,
        floats: &[(&str, Option<f64>)],
        counts: &[(&str, i64)],
    ) {
        self.method.push(method);
        self.scenario.push(scenario.to_string());
        self.phase.push(phase.to_string());
        if self.floats.is_empty() {
            self.floats = floats
                .iter()
                .map(|(name, _)| (name.to_string(), Vec::new()))
                .collect();
            self.counts = counts
                .iter()
                .map(|(name, _)| (name.to_string(), Vec::new()))
                .collect();
        }
        for ((_, column), (_, value)) in self.floats.iter_mut().zip(floats) {
            column.push(*value);
        }
        for ((_, column), (_, value)) in self.counts.iter_mut().zip(counts) {
            column.push(*value);
        }
    }

    fn into_frame(self, phase_column: &str) -> Result<DataFrame> {
        let mut columns = vec![
            Column::new("method".into(), self.method),
            Column::new("scenario".into(), self.scenario),
            Column::new(phase_column.into(), self.phase),
        ];
        columns.extend(
            self.floats
                .into_iter()
                .map(|(name, values)| Column::new(name.into(), values)),
        );
        columns.extend(
            self.counts
                .into_iter()
                .map(|(name, values)| Column::new(name.into(), values)),
        );
        frame(columns)
    }
}

/// Per seed of `s`, the greedy evaluations (`greedy`, grouped by [`series`]) that followed its
/// training episodes in `episodes`; a seed without any gets an empty list.
fn greedy_of<'a>(
    greedy: &[MethodScenario<'a>],
    s: &MethodScenario<'_>,
    episodes: Range<u32>,
) -> Vec<Vec<&'a EpisodeRecord>> {
    let evaluated = greedy
        .iter()
        .find(|g| g.method == s.method && g.scenario == s.scenario);
    s.by_seed
        .iter()
        .map(|seed| {
            evaluated
                .and_then(|g| g.by_seed.iter().find(|e| e[0].seed == seed[0].seed))
                .map(|e| {
                    e.iter()
                        .copied()
                        .filter(|r| episodes.contains(&r.episode))
                        .collect()
                })
                .unwrap_or_default()
        })
        .collect()
}

/// Mean, sample SD and median of per-seed counts.
fn spread(counts: &[f64]) -> (Option<f64>, Option<f64>, Option<f64>) {
    let (mean, sd) = mean_sd(counts);
    (Some(mean), sd, Some(median(counts)))
}

/// Mean and SD over seeds of each seed's mean of `f`; `None` if a seed has no records.
fn seeds_mean_sd(
    by_seed: &[Vec<&EpisodeRecord>],
    f: fn(&EpisodeRecord) -> f64,
) -> (Option<f64>, Option<f64>) {
    if by_seed.is_empty() || by_seed.iter().any(|seed| seed.is_empty()) {
        return (None, None);
    }
    let means: Vec<f64> = by_seed
        .iter()
        .map(|seed| seed.iter().map(|r| f(r)).sum::<f64>() / seed.len() as f64)
        .collect();
    let (mean, sd) = mean_sd(&means);
    (Some(mean), sd)
}

/// Table 4: per (method, scenario, phase), means over the last `steady_window` episodes of the
/// phase, then mean and sample SD over seeds; the `greedy_*` columns do the same over the greedy
/// evaluations in that window (null when there are none).
pub fn table4(
    run: &RunDescription,
    settings: &Settings,
    records: &RunRecords,
) -> Result<DataFrame> {
    let window = settings.steady_window as usize;
    let greedy_series = series(&records.greedy, run);
    let mut rows = Rows::default();
    for (s, phase) in series_phases(&records.episodes, run) {
        let per_seed = |f: fn(&EpisodeRecord) -> f64| -> Vec<f64> {
            s.by_seed
                .iter()
                .map(|episodes| {
                    let in_phase = &episodes[phase.start as usize..phase.end as usize];
                    let tail = &in_phase[in_phase.len().saturating_sub(window)..];
                    tail.iter().map(|r| f(r)).sum::<f64>() / tail.len() as f64
                })
                .collect()
        };
        let (p, p_sd) = mean_sd(&per_seed(|r| r.power_w));
        let (v, v_sd) = mean_sd(&per_seed(|r| r.velocity_mps));
        let (u, u_sd) = mean_sd(&per_seed(|r| r.return_u));
        let tail_start = phase.end.saturating_sub(window as u32).max(phase.start);
        let greedy = greedy_of(&greedy_series, &s, tail_start..phase.end);
        let (greedy_u, greedy_u_sd) = seeds_mean_sd(&greedy, |r| r.return_u);
        rows.push(
            s.method,
            s.scenario,
            &phase.name,
            &[
                ("weight", Some(phase.weight)),
                ("power_w_mean", Some(p)),
                ("power_w_sd", p_sd),
                ("velocity_mps_mean", Some(v)),
                ("velocity_mps_sd", v_sd),
                ("return_u_mean", Some(u)),
                ("return_u_sd", u_sd),
                (
                    "greedy_power_w_mean",
                    seeds_mean_sd(&greedy, |r| r.power_w).0,
                ),
                (
                    "greedy_velocity_mps_mean",
                    seeds_mean_sd(&greedy, |r| r.velocity_mps).0,
                ),
                ("greedy_return_u_mean", greedy_u),
                ("greedy_return_u_sd", greedy_u_sd),
            ],
            &[("n_seeds", s.by_seed.len() as i64)],
        );
    }
    rows.into_frame("phase")
}

/// Training episodes of a phase before its greedy evaluations settle: the greedy returns (one per
/// evaluation, in order; `episodes[j]` the training episode evaluation `j` followed) stay within
/// `tolerance` (relative) of the phase's last one from the first evaluation counted on.
///
/// ```
/// use snakegait::report::tables::greedy_episodes_to_steady;
/// let returns = [0.3, 0.6, 0.5, 0.5];
/// assert_eq!(greedy_episodes_to_steady(&returns, &[149, 199, 249, 299], 100, 0.02), 150);
/// ```
pub fn greedy_episodes_to_steady(
    returns: &[f64],
    episodes: &[u32],
    phase_start: u32,
    tolerance: f64,
) -> u32 {
    let settled = episodes_to_steady(returns, 1, tolerance);
    episodes.get(settled).map_or(0, |&e| e + 1 - phase_start)
}

/// Episodes to steady state per (method, scenario, phase): mean, SD and median over seeds (one
/// seed's late dip moves the mean by hundreds of episodes, the median not), from the training
/// returns and (`greedy_*`, null without evaluations) from the greedy evaluations.
pub fn steady_state(
    run: &RunDescription,
    settings: &Settings,
    records: &RunRecords,
) -> Result<DataFrame> {
    let greedy_series = series(&records.greedy, run);
    let mut rows = Rows::default();
    for (s, phase) in series_phases(&records.episodes, run) {
        let counts: Vec<f64> = s
            .by_seed
            .iter()
            .map(|episodes| {
                let returns: Vec<f64> = episodes[phase.start as usize..phase.end as usize]
                    .iter()
                    .map(|r| r.return_u)
                    .collect();
                episodes_to_steady(
                    &returns,
                    settings.steady_window as usize,
                    settings.steady_tolerance,
                ) as f64
            })
            .collect();
        let (mean, sd, median) = spread(&counts);
        let greedy = greedy_of(&greedy_series, &s, phase.start..phase.end);
        let (greedy_mean, greedy_sd, greedy_median) = if greedy.iter().any(|seed| seed.is_empty()) {
            (None, None, None)
        } else {
            let counts: Vec<f64> = greedy
                .iter()
                .map(|seed| {
                    let returns: Vec<f64> = seed.iter().map(|r| r.return_u).collect();
                    let episodes: Vec<u32> = seed.iter().map(|r| r.episode).collect();
                    let tolerance = settings.steady_tolerance;
                    f64::from(greedy_episodes_to_steady(
                        &returns,
                        &episodes,
                        phase.start,
                        tolerance,
                    ))
                })
                .collect();
            spread(&counts)
        };
        rows.push(
            s.method,
            s.scenario,
            &phase.name,
            &[
                ("episodes_to_steady_mean", mean),
                ("episodes_to_steady_sd", sd),
                ("episodes_to_steady_median", median),
                ("greedy_episodes_to_steady_mean", greedy_mean),
                ("greedy_episodes_to_steady_sd", greedy_sd),
                ("greedy_episodes_to_steady_median", greedy_median),
            ],
            &[],
        );
    }
    rows.into_frame("phase")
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
    for s in series(records, run) {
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
            method.push(s.method);
            scenario.push(s.scenario.to_string());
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
