//! The convergence criterion and the outputs of `snakegait converge` (docs/DESIGN.md, "Converged
//! physics"): every setting of a [`Ladder`] judged against its finest one, three CSV tables, a
//! table for the terminal and a figure of the errors against the timestep.
//!
//! The criterion (a setting *meets* it when all hold, compared with the finest setting):
//! * every constant action's rollout power within [`POWER_TOLERANCE`] (relative), its velocity
//!   within [`VELOCITY_TOLERANCE`] (relative) and its oracle return U at every weight within
//!   [`RETURN_TOLERANCE`] (absolute); where the finest setting's ensemble of that quantity is
//!   chaotic (spread of at least [`STEADY_SPREAD`]), a mean that does not differ significantly
//!   from the finest one also passes (the difference within the 95 % half-widths of both
//!   ensembles added in quadrature);
//! * at every weight every pair of actions that the finest setting resolves (95 % intervals
//!   disjoint and means more than [`RETURN_TOLERANCE`] apart) keeps its order by U.

use super::figures::{self, Drawn, Figure, FigureFiles, LineChart, FONT, SERIES_COLOURS};
use super::OutputFile;
use crate::error::Result;
use crate::math::Ensemble;
use crate::records::converge::{ActionRecord, Ladder};
use crate::records::io::frame;
use plotters::coord::Shift;
use plotters::prelude::*;
use polars::prelude::Column;
use std::fmt::Write;

/// Largest relative change of a steady gait's power against the finest setting.
pub const POWER_TOLERANCE: f64 = 0.03;
/// Largest relative change of a steady gait's velocity against the finest setting.
pub const VELOCITY_TOLERANCE: f64 = 0.08;
/// Largest change of a steady gait's oracle return U at any schedule weight.
pub const RETURN_TOLERANCE: f64 = 0.015;
/// An ensemble whose relative spread `(max - min) / |mean|` is below this is steady.
pub const STEADY_SPREAD: f64 = 0.01;

/// Whether an action's rollout is steady: its power and velocity ensembles both spread less than
/// [`STEADY_SPREAD`].
#[must_use]
pub fn steady(action: &ActionRecord) -> bool {
    action.power_w.spread < STEADY_SPREAD && action.velocity_mps.spread < STEADY_SPREAD
}

/// One setting against the finest.
#[derive(Debug, Clone, PartialEq)]
pub struct Judgement {
    /// Largest relative power change of any action.
    pub max_power_err: f64,
    /// Largest relative velocity change of any action.
    pub max_velocity_err: f64,
    /// Largest change of U of any action at any weight.
    pub max_return_err: f64,
    /// The actions keep their order by U at every weight.
    pub ranking_unchanged: bool,
    /// Each violated part of the criterion, in words.
    pub failures: Vec<String>,
}

impl Judgement {
    /// Whether the setting meets the criterion.
    #[must_use]
    pub fn meets(&self) -> bool {
        self.failures.is_empty()
    }
}

/// Action indices by U at weight index `w`, best first (ties keep action order).
fn ranking(actions: &[&ActionRecord], w: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..actions.len()).collect();
    order.sort_by(|&a, &b| {
        actions[b].return_u[w]
            .mean
            .total_cmp(&actions[a].return_u[w].mean)
    });
    order
}

fn ranking_text(actions: &[&ActionRecord], order: &[usize]) -> String {
    order
        .iter()
        .map(|&a| format!("{}", actions[a].freq_deg))
        .collect::<Vec<_>>()
        .join(" > ")
}

/// Whether the finest setting tells actions `a` and `b` apart at weight index `w`: disjoint 95 %
/// intervals and means more than [`RETURN_TOLERANCE`] apart (closer pairs are ties at the
/// criterion's own resolution).
fn resolved(reference: &[&ActionRecord], w: usize, a: usize, b: usize) -> bool {
    let (x, y) = (&reference[a].return_u[w], &reference[b].return_u[w]);
    (x.ci_low > y.ci_high || y.ci_low > x.ci_high) && (x.mean - y.mean).abs() > RETURN_TOLERANCE
}

/// Half the width of an ensemble's 95 % interval.
fn half_width(e: &Ensemble) -> f64 {
    (e.ci_high - e.ci_low) / 2.0
}

/// Whether a quantity passes: within `tolerance`, or, where the reference ensemble is chaotic,
/// not significantly different from it.
fn passes(error: f64, tolerance: f64, reference: &Ensemble, value: &Ensemble) -> bool {
    error.abs() <= tolerance
        || (reference.spread >= STEADY_SPREAD
            && (value.mean - reference.mean).abs()
                <= half_width(reference).hypot(half_width(value)))
}

/// Every setting of the ladder judged against the finest (`settings[0]`), in ladder order.
#[must_use]
pub fn judge(ladder: &Ladder) -> Vec<Judgement> {
    let reference = ladder.actions_of(0);
    (0..ladder.settings.len())
        .map(|s| {
            let actions = ladder.actions_of(s);
            let mut failures = Vec::new();
            let (mut max_power, mut max_velocity, mut max_return) = (0.0f64, 0.0f64, 0.0f64);
            for (a, r) in actions.iter().zip(&reference) {
                let power_err = a.power_w.mean / r.power_w.mean - 1.0;
                let velocity_err = a.velocity_mps.mean / r.velocity_mps.mean - 1.0;
                max_power = max_power.max(power_err.abs());
                max_velocity = max_velocity.max(velocity_err.abs());
                if !passes(power_err, POWER_TOLERANCE, &r.power_w, &a.power_w) {
                    failures.push(format!(
                        "F = {}: power {:+.1} % (limit {} %)",
                        a.freq_deg,
                        100.0 * power_err,
                        100.0 * POWER_TOLERANCE
                    ));
                }
                if !passes(
                    velocity_err,
                    VELOCITY_TOLERANCE,
                    &r.velocity_mps,
                    &a.velocity_mps,
                ) {
                    failures.push(format!(
                        "F = {}: velocity {:+.1} % (limit {} %)",
                        a.freq_deg,
                        100.0 * velocity_err,
                        100.0 * VELOCITY_TOLERANCE
                    ));
                }
                for (w, weight) in ladder.weights.iter().enumerate() {
                    let err = a.return_u[w].mean - r.return_u[w].mean;
                    max_return = max_return.max(err.abs());
                    if !passes(err, RETURN_TOLERANCE, &r.return_u[w], &a.return_u[w]) {
                        failures.push(format!(
                            "F = {}: U at w = {weight} {err:+.3} (limit {RETURN_TOLERANCE})",
                            a.freq_deg
                        ));
                    }
                }
            }
            let mut ranking_unchanged = true;
            for (w, weight) in ladder.weights.iter().enumerate() {
                let value = |set: &[&ActionRecord], i: usize| set[i].return_u[w].mean;
                let swapped = (0..actions.len()).any(|i| {
                    (i + 1..actions.len()).any(|j| {
                        resolved(&reference, w, i, j)
                            && (value(&reference, i) > value(&reference, j))
                                != (value(&actions, i) > value(&actions, j))
                    })
                });
                if swapped {
                    ranking_unchanged = false;
                    failures.push(format!(
                        "w = {weight}: actions rank {} (finest: {})",
                        ranking_text(&actions, &ranking(&actions, w)),
                        ranking_text(&reference, &ranking(&reference, w))
                    ));
                }
            }
            Judgement {
                max_power_err: max_power,
                max_velocity_err: max_velocity,
                max_return_err: max_return,
                ranking_unchanged,
                failures,
            }
        })
        .collect()
}

/// `converge_settings.csv`, `converge_actions.csv`, `converge_returns.csv` and the figure.
pub(crate) fn files(ladder: &Ladder, judgements: &[Judgement]) -> Result<Vec<OutputFile>> {
    let settings = &ladder.settings;
    let f64s = |name: &str, v: Vec<f64>| Column::new(name.into(), v);
    let strs = |name: &str, v: Vec<String>| Column::new(name.into(), v);
    let bools = |name: &str, v: Vec<bool>| Column::new(name.into(), v);
    let mut settings_frame = frame(vec![
        strs(
            "integrator",
            settings.iter().map(|s| s.integrator.clone()).collect(),
        ),
        f64s(
            "timestep_ms",
            settings.iter().map(|s| s.timestep_s * 1e3).collect(),
        ),
        bools("finest", (0..settings.len()).map(|s| s == 0).collect()),
        bools("model_own", settings.iter().map(|s| s.model_own).collect()),
        Column::new(
            "physics_steps".into(),
            settings
                .iter()
                .map(|s| s.physics_steps as i64)
                .collect::<Vec<_>>(),
        ),
        f64s(
            "steps_per_s",
            settings.iter().map(|s| s.steps_per_s()).collect(),
        ),
        f64s(
            "sim_s_per_wall_s",
            settings.iter().map(|s| s.sim_s_per_wall_s()).collect(),
        ),
        f64s(
            "max_power_err_rel",
            judgements.iter().map(|j| j.max_power_err).collect(),
        ),
        f64s(
            "max_velocity_err_rel",
            judgements.iter().map(|j| j.max_velocity_err).collect(),
        ),
        f64s(
            "max_return_u_err",
            judgements.iter().map(|j| j.max_return_err).collect(),
        ),
        bools(
            "ranking_unchanged",
            judgements.iter().map(|j| j.ranking_unchanged).collect(),
        ),
        bools(
            "meets_criterion",
            judgements.iter().map(|j| j.meets()).collect(),
        ),
        strs(
            "failures",
            judgements.iter().map(|j| j.failures.join("; ")).collect(),
        ),
    ])?;
    let reference = ladder.actions_of(0);
    let of_setting = |a: &ActionRecord| &settings[a.setting];
    let finest = |a: &ActionRecord| {
        reference
            .iter()
            .find(|r| r.freq_deg == a.freq_deg)
            .expect("every setting has every action")
    };
    let acts = &ladder.actions;
    let ens = |prefix: &str, get: fn(&ActionRecord) -> Ensemble| {
        [
            f64s(
                &format!("{prefix}_mean"),
                acts.iter().map(|a| get(a).mean).collect(),
            ),
            f64s(
                &format!("{prefix}_ci_low"),
                acts.iter().map(|a| get(a).ci_low).collect(),
            ),
            f64s(
                &format!("{prefix}_ci_high"),
                acts.iter().map(|a| get(a).ci_high).collect(),
            ),
            f64s(
                &format!("{prefix}_spread"),
                acts.iter().map(|a| get(a).spread).collect(),
            ),
            f64s(
                &format!("{prefix}_err_rel"),
                acts.iter()
                    .map(|a| get(a).mean / get(finest(a)).mean - 1.0)
                    .collect(),
            ),
        ]
    };
    let mut columns = vec![
        strs(
            "integrator",
            acts.iter()
                .map(|a| of_setting(a).integrator.clone())
                .collect(),
        ),
        f64s(
            "timestep_ms",
            acts.iter()
                .map(|a| of_setting(a).timestep_s * 1e3)
                .collect(),
        ),
        f64s("freq_deg", acts.iter().map(|a| a.freq_deg).collect()),
        bools("steady", acts.iter().map(steady).collect()),
    ];
    columns.extend(ens("power_w", |a| a.power_w));
    columns.extend(ens("velocity_mps", |a| a.velocity_mps));
    let mut actions_frame = frame(columns)?;
    let rows: Vec<(&ActionRecord, usize)> = acts
        .iter()
        .flat_map(|a| (0..ladder.weights.len()).map(move |w| (a, w)))
        .collect();
    let rank_of = |a: &ActionRecord, w: usize| {
        let mine = ladder.actions_of(a.setting);
        let order = ranking(&mine, w);
        let index = mine
            .iter()
            .position(|m| m.freq_deg == a.freq_deg)
            .unwrap_or(0);
        order.iter().position(|&i| i == index).unwrap_or(0) as i64 + 1
    };
    let mut returns_frame = frame(vec![
        strs(
            "integrator",
            rows.iter()
                .map(|(a, _)| of_setting(a).integrator.clone())
                .collect(),
        ),
        f64s(
            "timestep_ms",
            rows.iter()
                .map(|(a, _)| of_setting(a).timestep_s * 1e3)
                .collect(),
        ),
        f64s(
            "weight",
            rows.iter().map(|&(_, w)| ladder.weights[w]).collect(),
        ),
        f64s("freq_deg", rows.iter().map(|(a, _)| a.freq_deg).collect()),
        f64s(
            "return_u_mean",
            rows.iter().map(|&(a, w)| a.return_u[w].mean).collect(),
        ),
        f64s(
            "return_u_ci_low",
            rows.iter().map(|&(a, w)| a.return_u[w].ci_low).collect(),
        ),
        f64s(
            "return_u_ci_high",
            rows.iter().map(|&(a, w)| a.return_u[w].ci_high).collect(),
        ),
        f64s(
            "return_u_spread",
            rows.iter().map(|&(a, w)| a.return_u[w].spread).collect(),
        ),
        f64s(
            "return_u_err",
            rows.iter()
                .map(|&(a, w)| a.return_u[w].mean - finest(a).return_u[w].mean)
                .collect(),
        ),
        Column::new(
            "rank".into(),
            rows.iter()
                .map(|&(a, w)| rank_of(a, w))
                .collect::<Vec<i64>>(),
        ),
    ])?;
    let figure = figures::render(&ErrorFigure { ladder }, String::new())?;
    let FigureFiles {
        files: [svg, png], ..
    } = figure;
    Ok(vec![
        OutputFile::csv("converge_settings", &mut settings_frame)?,
        OutputFile::csv("converge_actions", &mut actions_frame)?,
        OutputFile::csv("converge_returns", &mut returns_frame)?,
        OutputFile::csv("converge_switching", &mut switching_frame(ladder)?)?,
        svg,
        png,
    ])
}

/// How much the mean |dU| of a setting may exceed the chaos floor and still meet the switching
/// criterion at every weight (a factor, and an absolute slack for sequences whose floor is near
/// 0).
pub const SWITCHING_FLOOR_FACTOR: f64 = 1.5;
/// The absolute slack of the switching criterion, U per slot.
pub const SWITCHING_SLACK_U: f64 = 0.002;

/// One setting's switching sequences against the finest setting's, start by start, per weight
/// of the ladder (a chaotic fast gait's floor at w = 0.1 is not a slow gait's at w = 0.9).
#[derive(Debug, Clone, PartialEq)]
pub struct SwitchingJudgement {
    /// Per weight: mean over sequences and starts of |U - U_finest| at the same start.
    pub mean_abs_err: Vec<f64>,
    /// Per weight: the largest of those differences.
    pub max_abs_err: Vec<f64>,
    /// Per weight: the chaos floor, the mean over sequences and starts k > 0 of the finest
    /// setting's |U(start k) - U(start 0)|, what lifting the start by 0.1 um changes.
    pub floor: Vec<f64>,
}

impl SwitchingJudgement {
    /// Whether the setting is indistinguishable from the finest one on switching sequences: at
    /// every weight `mean_abs_err <= SWITCHING_FLOOR_FACTOR x floor + SWITCHING_SLACK_U`.
    #[must_use]
    pub fn meets(&self) -> bool {
        self.mean_abs_err
            .iter()
            .zip(&self.floor)
            .all(|(err, floor)| *err <= SWITCHING_FLOOR_FACTOR * floor + SWITCHING_SLACK_U)
    }

    /// The weight index where the error is largest against its floor.
    #[must_use]
    pub fn worst(&self) -> usize {
        let excess = |w: usize| self.mean_abs_err[w] - SWITCHING_FLOOR_FACTOR * self.floor[w];
        (0..self.floor.len())
            .max_by(|&a, &b| excess(a).total_cmp(&excess(b)))
            .unwrap_or(0)
    }
}

fn mean_of(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len().max(1) as f64
}

/// Every setting's switching judgement, in setting order; `None` without switching sequences.
#[must_use]
pub fn judge_switching(ladder: &Ladder) -> Option<Vec<SwitchingJudgement>> {
    let finest = ladder.switching_of(0);
    if finest.is_empty() {
        return None;
    }
    let weights = ladder.weights.len();
    let floor: Vec<f64> = (0..weights)
        .map(|w| {
            let lifted: Vec<f64> = (finest.iter())
                .flat_map(|r| {
                    let starts = &r.returns_u[w];
                    starts.iter().skip(1).map(|u| (u - starts[0]).abs())
                })
                .collect();
            mean_of(&lifted)
        })
        .collect();
    Some(
        (0..ladder.settings.len())
            .map(|s| {
                let errors: Vec<Vec<f64>> = (0..weights)
                    .map(|w| {
                        (ladder.switching_of(s).iter().zip(&finest))
                            .flat_map(|(record, reference)| {
                                (record.returns_u[w].iter())
                                    .zip(&reference.returns_u[w])
                                    .map(|(u, r)| (u - r).abs())
                            })
                            .collect()
                    })
                    .collect();
                SwitchingJudgement {
                    mean_abs_err: errors.iter().map(|e| mean_of(e)).collect(),
                    max_abs_err: (errors.iter())
                        .map(|e| e.iter().copied().fold(0.0, f64::max))
                        .collect(),
                    floor: floor.clone(),
                }
            })
            .collect(),
    )
}

/// `converge_switching.csv`: per (setting, sequence, weight), the ensemble's mean U, its spread
/// over the starts, and the mean |dU| against the finest setting, start by start.
fn switching_frame(ladder: &Ladder) -> Result<polars::prelude::DataFrame> {
    let finest = ladder.switching_of(0);
    let mut rows = Vec::new();
    for record in &ladder.switching {
        for (w, starts) in record.returns_u.iter().enumerate() {
            let reference = &finest[record.sequence].returns_u[w];
            let n = starts.len() as f64;
            let err = starts
                .iter()
                .zip(reference)
                .map(|(u, r)| (u - r).abs())
                .sum::<f64>()
                / n;
            rows.push((
                record,
                w,
                starts.iter().sum::<f64>() / n,
                Ensemble::of(starts).spread,
                err,
            ));
        }
    }
    let setting = |r: &&crate::records::converge::SwitchingRecord| &ladder.settings[r.setting];
    frame(vec![
        Column::new(
            "integrator".into(),
            rows.iter()
                .map(|r| setting(&r.0).integrator.clone())
                .collect::<Vec<_>>(),
        ),
        Column::new(
            "timestep_ms".into(),
            rows.iter()
                .map(|r| setting(&r.0).timestep_s * 1e3)
                .collect::<Vec<_>>(),
        ),
        Column::new(
            "source".into(),
            rows.iter()
                .map(|r| ladder.sequences[r.0.sequence].0.clone())
                .collect::<Vec<_>>(),
        ),
        Column::new(
            "actions_deg".into(),
            rows.iter()
                .map(|r| {
                    (ladder.sequences[r.0.sequence].1.iter())
                        .map(f64::to_string)
                        .collect::<Vec<_>>()
                        .join(" ")
                })
                .collect::<Vec<_>>(),
        ),
        Column::new(
            "weight".into(),
            rows.iter().map(|r| ladder.weights[r.1]).collect::<Vec<_>>(),
        ),
        Column::new(
            "return_u_mean".into(),
            rows.iter().map(|r| r.2).collect::<Vec<_>>(),
        ),
        Column::new(
            "return_u_spread".into(),
            rows.iter().map(|r| r.3).collect::<Vec<_>>(),
        ),
        Column::new(
            "mean_abs_err_u".into(),
            rows.iter().map(|r| r.4).collect::<Vec<_>>(),
        ),
    ])
}

/// The sequences of a file: one per line, frequencies separated by spaces or commas; blank
/// lines and `#` comments are skipped. An error names the file and line.
pub fn sequences_of_file(path: &std::path::Path) -> Result<Vec<(String, Vec<f64>)>> {
    let text = crate::records::io::read_regular_to_string(path)?;
    let mut out = Vec::new();
    for (number, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or_default().trim();
        if line.is_empty() {
            continue;
        }
        let parsed: Option<Vec<f64>> = line
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|f| !f.is_empty())
            .map(|f| f.parse().ok().filter(|f: &f64| f.is_finite()))
            .collect();
        let sequence = parsed.ok_or_else(|| crate::Error::Results {
            path: path.to_path_buf(),
            message: format!("line {}: {line:?} is not a list of frequencies", number + 1),
        })?;
        out.push((format!("{} line {}", path.display(), number + 1), sequence));
    }
    Ok(out)
}

/// The optimum's sequences of results folder `dir` (goal horizon), one per weight.
pub fn sequences_of_results(dir: &std::path::Path) -> Result<Vec<(String, Vec<f64>)>> {
    let records = crate::records::columns::read_optimum(&dir.join("optimum.parquet"))?;
    Ok(records
        .into_iter()
        .filter(|r| r.horizon == crate::records::OptimumHorizon::Goal)
        .map(|r| {
            let name = match r.policy {
                crate::records::OptimumPolicy::Sequence => "optimum",
                crate::records::OptimumPolicy::FuzzyTable => "best fuzzy-state policy",
            };
            (format!("{name} w = {}", r.weight), r.actions_deg)
        })
        .collect())
}

/// The terminal table: one line per setting, then each action's ensemble at every setting.
#[must_use]
pub fn table(ladder: &Ladder, judgements: &[Judgement]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<18} {:>10} {:>9} {:>8} {:>8} {:>7} {:>8}  verdict",
        "setting", "steps/s", "sim s/s", "power", "velocity", "U", "ranking"
    );
    for (setting, j) in ladder.settings.iter().zip(judgements) {
        let mark = match (
            setting.model_own,
            std::ptr::eq(setting, &ladder.settings[0]),
        ) {
            (_, true) => " (finest)",
            (true, _) => " (model)",
            _ => "",
        };
        let _ = writeln!(
            out,
            "{:<18} {:>10.0} {:>9.1} {:>7.1}% {:>7.1}% {:>7.3} {:>8}  {}{mark}",
            setting.label(),
            setting.steps_per_s(),
            setting.sim_s_per_wall_s(),
            100.0 * j.max_power_err,
            100.0 * j.max_velocity_err,
            j.max_return_err,
            if j.ranking_unchanged {
                "same"
            } else {
                "changed"
            },
            if j.meets() { "meets" } else { "fails" },
        );
    }
    if let Some(switching) = judge_switching(ladder) {
        let floors: Vec<String> = (ladder.weights.iter().zip(&switching[0].floor))
            .map(|(w, f)| format!("{f:.4} at w = {w}"))
            .collect();
        let _ = writeln!(
            out,
            "\nswitching sequences ({}), U from rest to the goal, start by start against the finest setting; chaos floor {}:",
            ladder.sequences.len(),
            floors.join(", ")
        );
        for (setting, j) in ladder.settings.iter().zip(&switching) {
            let w = j.worst();
            let _ = writeln!(
                out,
                "{:<18} worst at w = {}: mean |dU| {:.4} ({:.1} x floor), max {:.4}  {}",
                setting.label(),
                ladder.weights[w],
                j.mean_abs_err[w],
                j.mean_abs_err[w] / j.floor[w].max(f64::MIN_POSITIVE),
                j.max_abs_err[w],
                if j.meets() { "meets" } else { "fails" },
            );
        }
    }
    let _ = writeln!(
        out,
        "\n{:<18} {:>5} {:>22} {:>24} {:>7}",
        "setting", "F", "power W (95 % CI)", "velocity m/s (95 % CI)", "steady"
    );
    for a in &ladder.actions {
        let _ = writeln!(
            out,
            "{:<18} {:>5} {:>8.3} [{:.3}, {:.3}] {:>8.4} [{:.4}, {:.4}] {:>7}",
            ladder.settings[a.setting].label(),
            a.freq_deg,
            a.power_w.mean,
            a.power_w.ci_low,
            a.power_w.ci_high,
            a.velocity_mps.mean,
            a.velocity_mps.ci_low,
            a.velocity_mps.ci_high,
            if steady(a) { "yes" } else { "no" },
        );
    }
    out
}

/// Relative power and velocity error and U error of every action against the timestep (log
/// axis), one line per action and integrator.
struct ErrorFigure<'a> {
    ladder: &'a Ladder,
}

impl Figure for ErrorFigure<'_> {
    fn stem(&self) -> &'static str {
        "converge"
    }
    fn size(&self) -> (u32, u32) {
        (1350, 520)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        let ladder = self.ladder;
        let reference = ladder.actions_of(0);
        let log_ms = |s: usize| (ladder.settings[s].timestep_s * 1e3).log10();
        let xs: Vec<f64> = (0..ladder.settings.len()).map(log_ms).collect();
        let (x_lo, x_hi) = xs
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| {
                (l.min(x), h.max(x))
            });
        let x_range = (x_lo - 0.1)..(x_hi + 0.1);
        type Error = fn(&ActionRecord, &ActionRecord) -> f64;
        let panels: [(&str, Error, f64); 3] = [
            (
                "power change (%)",
                |a, r| 100.0 * (a.power_w.mean / r.power_w.mean - 1.0),
                100.0 * POWER_TOLERANCE,
            ),
            (
                "velocity change (%)",
                |a, r| 100.0 * (a.velocity_mps.mean / r.velocity_mps.mean - 1.0),
                100.0 * VELOCITY_TOLERANCE,
            ),
            (
                "largest U change over the weights",
                |a, r| {
                    a.return_u
                        .iter()
                        .zip(&r.return_u)
                        .map(|(x, y)| x.mean - y.mean)
                        .fold(0.0, |m: f64, d| if d.abs() > m.abs() { d } else { m })
                },
                RETURN_TOLERANCE,
            ),
        ];
        let (plots, key) = root.split_horizontally(1180);
        let areas = plots.split_evenly((1, 3));
        let integrators: Vec<String> = {
            let mut names: Vec<String> = ladder
                .settings
                .iter()
                .map(|s| s.integrator.clone())
                .collect();
            names.dedup();
            names.sort();
            names.dedup();
            names
        };
        let mut first = true;
        for (area, (title, error, tolerance)) in areas.iter().zip(panels) {
            let all: Vec<f64> = ladder
                .actions
                .iter()
                .map(|a| {
                    let r = reference.iter().find(|r| r.freq_deg == a.freq_deg).copied();
                    r.map_or(0.0, |r| error(a, r))
                })
                .chain([tolerance, -tolerance])
                .collect();
            let span = all.iter().fold(0.0f64, |m, v| m.max(v.abs())) * 1.15;
            let mut chart: LineChart<'_, DB> = ChartBuilder::on(area)
                .caption(title, (FONT, 16))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(55)
                .build_cartesian_2d(x_range.clone(), -span..span)
                .map_err(figures::err)?;
            chart
                .configure_mesh()
                .x_desc("timestep (ms, log scale)")
                .x_labels(0)
                .disable_x_mesh()
                .label_style((FONT, 12))
                .draw()
                .map_err(figures::err)?;
            // Ticks at the ladder's own timesteps (a log axis has no round numbers to offer).
            let (base_x, base_y) = area.get_base_pixel();
            for (s, setting) in ladder.settings.iter().enumerate() {
                let x = log_ms(s);
                chart
                    .draw_series(LineSeries::new(
                        [(x, -span), (x, span)],
                        BLACK.mix(0.08).stroke_width(1),
                    ))
                    .map_err(figures::err)?;
                let (px, py) = chart.backend_coord(&(x, -span));
                area.draw(&Text::new(
                    format!("{}", setting.timestep_s * 1e3),
                    (px - base_x - 10, py - base_y + 6),
                    (FONT, 12),
                ))
                .map_err(figures::err)?;
            }
            for bound in [tolerance, -tolerance] {
                chart
                    .draw_series(LineSeries::new(
                        [(x_range.start, bound), (x_range.end, bound)],
                        BLACK.mix(0.4).stroke_width(1),
                    ))
                    .map_err(figures::err)?;
            }
            for (i, r) in reference.iter().enumerate() {
                for (k, integrator) in integrators.iter().enumerate() {
                    let points: Vec<(f64, f64)> = ladder
                        .actions
                        .iter()
                        .filter(|a| {
                            a.freq_deg == r.freq_deg
                                && ladder.settings[a.setting].integrator == *integrator
                        })
                        .map(|a| (log_ms(a.setting), error(a, r)))
                        .collect();
                    if points.is_empty() {
                        continue;
                    }
                    let colour = SERIES_COLOURS[i % SERIES_COLOURS.len()];
                    // Integrators of one action share its colour, fainter and thinner in turn.
                    let style = colour
                        .mix(1.0 - 0.3 * k.min(2) as f64)
                        .stroke_width(3 - k.min(2) as u32);
                    chart
                        .draw_series(points.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                        .map_err(figures::err)?;
                    chart
                        .draw_series(LineSeries::new(points, style))
                        .map_err(figures::err)?;
                    if first {
                        let y = 40 + 22 * (i * integrators.len() + k) as i32;
                        key.draw(&PathElement::new(vec![(8, y), (34, y)], style))
                            .map_err(figures::err)?;
                        key.draw(&Text::new(
                            format!("F = {} {integrator}", r.freq_deg),
                            (40, y - 7),
                            (FONT, 13),
                        ))
                        .map_err(figures::err)?;
                    }
                }
            }
            first = false;
        }
        Ok(())
    }
}

/// Checks that `converge` may write its folder `out` (before the ladder, so a bad `--out` costs
/// nothing, and again when writing): it must not exist, or be empty, or be an earlier `converge`
/// folder; a link or anything else is refused untouched.
pub fn check_out(out: &std::path::Path) -> Result<()> {
    check_folder(out, "converge_settings.csv", "converge")
}

/// Checks that a command may write its own folder `out`: it must not exist, or be empty, or hold
/// `marker` (an earlier folder of the same `kind`); a link or anything else is refused untouched.
pub(crate) fn check_folder(out: &std::path::Path, marker: &str, kind: &str) -> Result<()> {
    let refuse = |message: String| crate::Error::Results {
        path: out.to_path_buf(),
        message,
    };
    if let Ok(meta) = std::fs::symlink_metadata(out) {
        if meta.file_type().is_symlink() {
            return Err(refuse(
                "is a symbolic link; snakegait leaves it alone (give the folder it points to)"
                    .into(),
            ));
        }
        if !meta.is_dir() {
            return Err(refuse(
                "exists and is not a folder; snakegait leaves it alone".into(),
            ));
        }
        let empty = std::fs::read_dir(out)
            .map_err(|err| crate::Error::io(out, err))?
            .next()
            .is_none();
        if !empty && !out.join(marker).is_file() {
            return Err(refuse(format!(
                "exists and is not a {kind} folder (no {marker}); snakegait leaves it alone"
            )));
        }
    }
    out.file_name()
        .ok_or_else(|| refuse("names no folder".into()))?;
    Ok(())
}

/// Writes the ladder's files into the folder `out` atomically (staged beside it), after
/// [`check_out`].
pub fn write_folder(
    out: &std::path::Path,
    ladder: &Ladder,
    judgements: &[Judgement],
) -> Result<()> {
    check_out(out)?;
    let name = out.file_name().unwrap_or_default().to_string_lossy();
    let staging = out.with_file_name(format!(".{name}.staging"));
    crate::records::store::write_folder(out, &staging, &files(ladder, judgements)?, |_| Ok(()))
}

/// `Ok` when the model's own setting meets the criterion; otherwise the error naming each
/// violated part.
pub fn verdict(ladder: &Ladder, judgements: &[Judgement]) -> Result<()> {
    let own = ladder
        .settings
        .iter()
        .position(|s| s.model_own)
        .unwrap_or(0);
    if judgements[own].meets() {
        return Ok(());
    }
    Err(crate::Error::NotConverged {
        model: ladder.model.clone().into(),
        setting: ladder.settings[own].label(),
        finest: ladder.settings[0].label(),
        failures: judgements[own].failures.join("; "),
    })
}
