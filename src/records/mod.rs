//! What a run produces, in a form that describes itself: the learners' names, the episode and
//! greedy-evaluation records, and the scenarios and phases they belong to. Both the runner (which
//! writes them) and the report (which reads nothing else) depend on this module; it depends on
//! neither.
//!
//! A results folder holds the records as Parquet files, each declared once in `columns` (its
//! writer, reader and README column table come from the declaration, `schema`), and the
//! [`RunDescription`] in `manifest.json` (key `records`); `store` reads and writes the folder.

#[cfg(feature = "report")]
pub(crate) mod columns;
pub mod converge;
pub mod gaits;
#[cfg(feature = "report")]
pub(crate) mod io;
pub mod manifest;
#[cfg(feature = "report")]
pub(crate) mod schema;
#[cfg(feature = "report")]
pub mod store;

use serde::{Deserialize, Serialize};

/// Longest name [`is_identifier`] accepts.
pub const MAX_NAME_LEN: usize = 64;

/// Whether `name` can name an experiment or a scenario, and so become part of a file name: 1 to
/// [`MAX_NAME_LEN`] characters from `A-Z a-z 0-9 . _ -`, not starting with `.` (README,
/// "Experiment configs").
///
/// ```
/// use snakegait::records::is_identifier;
/// assert!(is_identifier("to_0.9") && is_identifier("weight-change"));
/// for bad in ["", "..", ".hidden", "a/b", "../../x", "a b", "a,b", &"x".repeat(65)] {
///     assert!(!is_identifier(bad), "{bad}");
/// }
/// ```
#[must_use]
pub fn is_identifier(name: &str) -> bool {
    (1..=MAX_NAME_LEN).contains(&name.len())
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'))
}

/// What [`is_identifier`] requires, for error messages.
pub const IDENTIFIER_RULE: &str =
    "must be 1 to 64 characters from A-Z a-z 0-9 . _ - and not start with '.'";

pub use crate::agents::registry::Method;
#[cfg(feature = "report")]
pub use columns::column_tables;

/// One weight change: from `episode` on, the weight is `w`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeightChange {
    /// First episode (0-based) with this weight.
    pub episode: u32,
    /// Weight `w` of the power objective (eq. 22).
    pub w: f64,
}

/// A named weight schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    /// Scenario name, as in the outputs.
    pub name: String,
    /// Weight changes, the first at episode 0, episodes strictly increasing.
    pub schedule: Vec<WeightChange>,
    /// The tabular learners' exploration rate in this scenario (the epsilon sweep's variable).
    pub epsilon: f64,
}

impl Scenario {
    /// The phases of this scenario over `episodes` episodes.
    #[must_use]
    pub fn phases(&self, episodes: u32) -> Vec<Phase> {
        phases(&self.schedule, episodes)
    }

    /// The phase that contains `episode`.
    ///
    /// # Panics
    /// If the schedule is empty (a validated description has at least one phase).
    #[must_use]
    pub fn phase_of(&self, episode: u32, episodes: u32) -> Phase {
        self.phases(episodes)
            .into_iter()
            .rev()
            .find(|p| p.start <= episode)
            .expect("schedules start at episode 0")
    }
}

/// The weight in force at `episode` under `schedule`.
///
/// ```
/// use snakegait::records::{weight_at, WeightChange};
/// let schedule = [WeightChange { episode: 0, w: 0.5 }, WeightChange { episode: 10, w: 0.9 }];
/// assert_eq!((weight_at(&schedule, 9), weight_at(&schedule, 10)), (0.5, 0.9));
/// ```
#[must_use]
pub fn weight_at(schedule: &[WeightChange], episode: u32) -> f64 {
    schedule
        .iter()
        .rev()
        .find(|change| change.episode <= episode)
        .map_or(schedule[0].w, |change| change.w)
}

/// A contiguous run of episodes with one weight.
#[derive(Debug, Clone, PartialEq)]
pub struct Phase {
    /// `before` (the first), `after` (the last) or `phase_k` in between.
    pub name: String,
    /// Weight in force.
    pub weight: f64,
    /// First episode.
    pub start: u32,
    /// One past the last episode.
    pub end: u32,
}

/// The phases of `schedule` over `episodes` episodes.
///
/// ```
/// use snakegait::records::{phases, WeightChange};
/// let schedule = [WeightChange { episode: 0, w: 0.5 }, WeightChange { episode: 30, w: 0.9 }];
/// let p = phases(&schedule, 100);
/// assert_eq!((p[0].name.as_str(), p[0].start, p[0].end), ("before", 0, 30));
/// assert_eq!((p[1].name.as_str(), p[1].start, p[1].end, p[1].weight), ("after", 30, 100, 0.9));
/// ```
#[must_use]
pub fn phases(schedule: &[WeightChange], episodes: u32) -> Vec<Phase> {
    let count = schedule.len();
    schedule
        .iter()
        .enumerate()
        .map(|(k, change)| Phase {
            name: match k {
                0 => "before".into(),
                k if k + 1 == count => "after".into(),
                k => format!("phase_{}", k + 1),
            },
            weight: change.w,
            start: change.episode,
            end: schedule.get(k + 1).map_or(episodes, |next| next.episode),
        })
        .collect()
}

/// What the records of a run are about: enough to aggregate them without the config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunDescription {
    /// Experiment name.
    pub name: String,
    /// Learners, in config order.
    pub methods: Vec<Method>,
    /// Seeds `0..seeds`.
    pub seeds: u32,
    /// Training episodes per (method, scenario, seed).
    pub episodes: u32,
    /// Scenarios, in config order; [`RecordKey::scenario`] indexes this list.
    pub scenarios: Vec<Scenario>,
    /// Root of every learner's random stream (and of the report's bootstrap stream).
    pub experiment_seed: u64,
    /// What the figures of the gait and the fuzzy state draw.
    pub setup: Setup,
}

/// The gait and fuzzy set-up of a run, as the figures need it (Figs. 2 and 3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Setup {
    /// Eq. (5) shape parameters.
    pub gait: crate::robot::Serpenoid,
    /// The actions: frequencies `F`, degrees per control step.
    pub actions_deg: Vec<f64>,
    /// The gait family of each action of a mixed-family set (`[gait] actions`); empty, and not
    /// written, when every action plays the eq. (5) gait.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub action_families: Vec<String>,
    /// Control step, seconds.
    pub control_dt_s: f64,
    /// Membership breakpoints, as fractions of `joint_p_max_w`.
    pub fuzzy: crate::fuzzy::FuzzyConfig,
    /// The calibrated power scale of the memberships, watts.
    pub joint_p_max_w: f64,
    /// Modules of the snake (Fig. 2 draws its joints); written only when not the paper's four,
    /// so the manifests of four-module runs keep their bytes.
    #[serde(default = "paper_modules", skip_serializing_if = "is_paper_modules")]
    pub modules: usize,
}

/// The paper's module count, the default of records that do not say.
#[must_use]
pub fn paper_modules() -> usize {
    crate::robot::PAPER_MODULES
}

/// Whether `modules` is the paper's (then it is not written).
#[allow(clippy::trivially_copy_pass_by_ref)] // serde's skip_serializing_if passes a reference
#[must_use]
pub fn is_paper_modules(modules: &usize) -> bool {
    *modules == crate::robot::PAPER_MODULES
}

/// Most seeds a run may have (README, "Upper bounds").
pub const MAX_SEEDS: u32 = 1_000;
/// Most training episodes a run may have.
pub const MAX_EPISODES: u32 = 1_000_000;
/// Most scenarios a description read from a manifest may have.
pub const MAX_SCENARIOS: usize = 1_000;

/// The rule every action set meets, in a config (`gait.actions_deg`) and in a manifest's
/// description (`setup.actions_deg`): 1 to [`crate::agents::MAX_ACTIONS`] frequencies, each in
/// (0, [`crate::robot::MAX_ACTION_DEG`]] degrees per control step.
pub fn validate_actions(key: &str, actions: &[f64]) -> crate::error::Result<()> {
    use crate::agents::MAX_ACTIONS;
    use crate::robot::MAX_ACTION_DEG;
    crate::ensure!(
        !actions.is_empty(),
        key,
        "[]",
        "name at least one frequency"
    );
    crate::ensure!(
        actions.len() <= MAX_ACTIONS,
        key,
        format!("{} actions", actions.len()),
        "at most {MAX_ACTIONS} actions"
    );
    for (index, &freq) in actions.iter().enumerate() {
        crate::ensure!(
            freq > 0.0 && freq <= MAX_ACTION_DEG,
            format!("{key}[{index}]"),
            freq,
            "must be a positive frequency of at most {MAX_ACTION_DEG} deg per control step"
        );
    }
    Ok(())
}

impl RunDescription {
    /// Checks a description read from a file against the rules its config met (names, sizes,
    /// schedules, the figures' set-up), so that nothing a crafted manifest holds can hang,
    /// abort or mislead the report; an error names the key under `records` and the value.
    pub fn validate(&self) -> crate::error::Result<()> {
        use crate::ensure;
        if let Some(name) = self.first_bad_name() {
            return Err(crate::invalid!(
                "name",
                format!("{name:?}"),
                IDENTIFIER_RULE
            ));
        }
        ensure!(
            !self.methods.is_empty(),
            "methods",
            "[]",
            "name at least one method"
        );
        for (index, method) in self.methods.iter().enumerate() {
            ensure!(
                !self.methods[..index].contains(method),
                format!("methods[{index}]"),
                method.name(),
                "listed twice"
            );
        }
        ensure!(
            (1..=MAX_SEEDS).contains(&self.seeds),
            "seeds",
            self.seeds,
            "must be in 1..={MAX_SEEDS}"
        );
        ensure!(
            (1..=MAX_EPISODES).contains(&self.episodes),
            "episodes",
            self.episodes,
            "must be in 1..={MAX_EPISODES}"
        );
        ensure!(
            (1..=MAX_SCENARIOS).contains(&self.scenarios.len()),
            "scenarios",
            self.scenarios.len(),
            "must be 1 to {MAX_SCENARIOS} scenarios"
        );
        for (index, scenario) in self.scenarios.iter().enumerate() {
            let key = format!("scenarios[{index}]");
            ensure!(
                (0.0..=1.0).contains(&scenario.epsilon),
                format!("{key}.epsilon"),
                scenario.epsilon,
                "must be in [0, 1]"
            );
            let schedule = &scenario.schedule;
            ensure!(
                schedule.first().is_some_and(|c| c.episode == 0),
                format!("{key}.schedule"),
                format!("{} changes", schedule.len()),
                "must start at episode 0"
            );
            for (k, change) in schedule.iter().enumerate() {
                let at = format!("{key}.schedule[{k}]");
                ensure!(
                    (0.0..=1.0).contains(&change.w),
                    format!("{at}.w"),
                    change.w,
                    "must be in [0, 1]"
                );
                ensure!(
                    change.episode < self.episodes
                        && (k == 0 || change.episode > schedule[k - 1].episode),
                    format!("{at}.episode"),
                    change.episode,
                    "must increase and stay below episodes"
                );
            }
        }
        let setup = &self.setup;
        setup.gait.validate()?;
        setup.fuzzy.validate()?;
        validate_actions("setup.actions_deg", &setup.actions_deg)?;
        ensure!(
            setup.action_families.is_empty()
                || (setup.action_families.len() == setup.actions_deg.len()
                    && (setup.action_families.iter())
                        .all(|name| crate::robot::GaitFamily::from_name(name).is_ok())),
            "setup.action_families",
            format!("{:?}", setup.action_families),
            "must name one known gait family per action"
        );
        ensure!(
            setup.control_dt_s > 0.0 && setup.control_dt_s <= crate::robot::MAX_CONTROL_DT_S,
            "setup.control_dt_s",
            setup.control_dt_s,
            "must be in (0, {}] s",
            crate::robot::MAX_CONTROL_DT_S
        );
        ensure!(
            setup.joint_p_max_w.is_finite() && setup.joint_p_max_w > 0.0,
            "setup.joint_p_max_w",
            setup.joint_p_max_w,
            "must be a positive power"
        );
        Ok(())
    }

    /// The first of the experiment's and scenarios' names that is not an identifier (they
    /// become file names; [`IDENTIFIER_RULE`]).
    pub fn first_bad_name(&self) -> Option<&str> {
        std::iter::once(&self.name)
            .chain(self.scenarios.iter().map(|s| &s.name))
            .find(|name| !is_identifier(name))
            .map(String::as_str)
    }

    /// Index of the scenario called `name`.
    #[must_use]
    pub fn scenario_index(&self, name: &str) -> Option<usize> {
        self.scenarios.iter().position(|s| s.name == name)
    }

    /// Checks records read from a results folder against this description (README, "Results
    /// folder"): every row's method, seed and episode are the run's, its weight is the one
    /// its scenario's schedule sets (training) or a weight at all (evaluations), no training
    /// episode appears twice, and the training records (when `training` says the folder keeps
    /// them) hold every episode of every method, scenario and seed. An error names the file and
    /// the first row that does not fit.
    pub fn check_records(
        &self,
        records: &RunRecords,
        training: bool,
    ) -> Result<(), RecordMismatch> {
        let mismatch = |file: &'static str, row: usize, message: String| RecordMismatch {
            file,
            message: format!("row {row}: {message}"),
        };
        let rows = |file: &'static str, keys: &mut dyn Iterator<Item = (Method, u32, u32, f64)>| {
            for (row, (method, seed, episode, weight)) in keys.enumerate() {
                if !self.methods.contains(&method) {
                    return Err(mismatch(
                        file,
                        row,
                        format!("method {} is not in the manifest's methods", method.name()),
                    ));
                }
                if seed >= self.seeds {
                    return Err(mismatch(
                        file,
                        row,
                        format!("seed {seed}, where the manifest has {} seed(s)", self.seeds),
                    ));
                }
                if episode > self.episodes {
                    return Err(mismatch(
                        file,
                        row,
                        format!(
                            "episode {episode}, where the manifest has {} episodes",
                            self.episodes
                        ),
                    ));
                }
                if !(0.0..=1.0).contains(&weight) {
                    return Err(mismatch(
                        file,
                        row,
                        format!("weight {weight} is not in [0, 1]"),
                    ));
                }
            }
            Ok(())
        };
        let episode_keys =
            |r: &EpisodeRecord| (r.key.method, r.key.seed, r.key.episode, r.outcome.weight);
        rows(
            "episodes.parquet",
            &mut records.episodes.iter().map(episode_keys),
        )?;
        rows(
            "greedy.parquet",
            &mut records.greedy.iter().map(episode_keys),
        )?;
        rows(
            "front.parquet",
            &mut records
                .front
                .iter()
                .map(|r| (r.method, r.seed, r.episode, r.w_eval)),
        )?;
        if !training {
            return Ok(());
        }
        let mut seen = std::collections::HashSet::new();
        for (row, r) in records.episodes.iter().enumerate() {
            if r.key.episode == self.episodes {
                return Err(mismatch(
                    "episodes.parquet",
                    row,
                    format!(
                        "episode {}, where the manifest has {} episodes (0 to {})",
                        r.key.episode,
                        self.episodes,
                        self.episodes - 1
                    ),
                ));
            }
            let scenario = &self.scenarios[r.key.scenario];
            let scheduled = weight_at(&scenario.schedule, r.key.episode);
            if r.outcome.weight.to_bits() != scheduled.to_bits() {
                return Err(mismatch(
                    "episodes.parquet",
                    row,
                    format!(
                        "episode {} at weight {}, where scenario {}'s schedule sets {scheduled}",
                        r.key.episode, r.outcome.weight, scenario.name
                    ),
                ));
            }
            if !seen.insert(r.key) {
                return Err(mismatch(
                    "episodes.parquet",
                    row,
                    format!(
                        "{} {} seed {} episode {} appears twice",
                        r.key.method.name(),
                        self.scenarios[r.key.scenario].name,
                        r.key.seed,
                        r.key.episode
                    ),
                ));
            }
        }
        let expected = self.methods.len() as u64
            * self.scenarios.len() as u64
            * u64::from(self.seeds)
            * u64::from(self.episodes);
        if records.episodes.len() as u64 != expected {
            return Err(RecordMismatch {
                file: "episodes.parquet",
                message: format!(
                    "holds {} rows, where the manifest's {} method(s) x {} scenario(s) x {} seed(s) x {} episodes make {expected}",
                    records.episodes.len(),
                    self.methods.len(),
                    self.scenarios.len(),
                    self.seeds,
                    self.episodes
                ),
            });
        }
        Ok(())
    }
}

/// Records that contradict their run's description ([`RunDescription::check_records`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RecordMismatch {
    /// The record file, in the results folder.
    pub file: &'static str,
    /// What does not fit, and where.
    pub message: String,
}

/// The eq. (14) bounds a run's records were normalised with (the environment owns the type).
pub use crate::env::Normalization;

/// How the records are aggregated (`[report]` in a config, `report_settings` in a manifest).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReportSettings {
    /// Episodes at the end of a phase averaged for Table 4, and the moving-average window of the
    /// steady-state detection.
    pub steady_window: u32,
    /// Relative tolerance of the steady-state detection.
    pub steady_tolerance: f64,
    /// Episodes per block of `curves.csv`.
    pub curve_block: u32,
    /// Re-convergence: greedy returns within this much of `oracle_u(w)` count as there.
    pub oracle_tolerance: f64,
    /// Re-convergence: greedy returns within this much of the optimum count as there.
    #[serde(default = "default_optimum_tolerance")]
    pub optimum_tolerance: f64,
    /// Re-convergence: consecutive greedy evaluations whose mean must be there.
    pub hold_evaluations: u32,
    /// Resamples of every bootstrap interval.
    pub bootstrap_resamples: u32,
}

/// `report.optimum_tolerance` of a manifest written before it existed.
pub(crate) fn default_optimum_tolerance() -> f64 {
    0.02
}

/// Most resamples of a bootstrap interval: far above the 10,000 used, low enough that no
/// interval's resampling runs for hours.
pub(crate) const MAX_BOOTSTRAP_RESAMPLES: u64 = 1_000_000;

impl ReportSettings {
    /// The rules every setting meets (config validation and `report` reading a manifest both
    /// check them); an error names the `report.<key>` and the value.
    pub(crate) fn validate(&self) -> crate::error::Result<()> {
        let max_resamples = MAX_BOOTSTRAP_RESAMPLES;
        let checks = [
            (
                "report.steady_window",
                self.steady_window.to_string(),
                self.steady_window >= 1,
                "must be at least 1".to_string(),
            ),
            (
                "report.curve_block",
                self.curve_block.to_string(),
                self.curve_block >= 1,
                "must be at least 1".into(),
            ),
            (
                "report.steady_tolerance",
                self.steady_tolerance.to_string(),
                self.steady_tolerance > 0.0 && self.steady_tolerance < 1.0,
                "must be in (0, 1)".into(),
            ),
            (
                "report.oracle_tolerance",
                self.oracle_tolerance.to_string(),
                self.oracle_tolerance.is_finite() && self.oracle_tolerance >= 0.0,
                "must be >= 0".into(),
            ),
            (
                "report.optimum_tolerance",
                self.optimum_tolerance.to_string(),
                self.optimum_tolerance.is_finite() && self.optimum_tolerance >= 0.0,
                "must be >= 0".into(),
            ),
            (
                "report.hold_evaluations",
                self.hold_evaluations.to_string(),
                self.hold_evaluations >= 1,
                "must be at least 1".into(),
            ),
            (
                "report.bootstrap_resamples",
                self.bootstrap_resamples.to_string(),
                (1..=max_resamples).contains(&u64::from(self.bootstrap_resamples)),
                format!("must be in 1..={max_resamples}"),
            ),
        ];
        match checks.into_iter().find(|check| !check.2) {
            Some((key, value, _, reason)) => Err(crate::error::Error::InvalidValue {
                key: key.into(),
                value,
                reason,
            }),
            None => Ok(()),
        }
    }
}

/// Which learner, scenario, seed and episode a record belongs to. Every record of a learner is
/// built from one, by the code that knows it: there is no default to forget to overwrite. Keys
/// order by method, scenario, seed, then episode, the order records are kept in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RecordKey {
    /// Learner.
    pub method: Method,
    /// Index into [`RunDescription::scenarios`].
    pub scenario: usize,
    /// Seed index.
    pub seed: u32,
    /// Episode index, from 0 (for an evaluation: the training episode it follows).
    pub episode: u32,
}

/// What one episode measured; an [`EpisodeRecord`] is it under its key.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeOutcome {
    /// Weight `w` in force.
    pub weight: f64,
    /// Slots run.
    pub slots: u32,
    /// Simulated duration, seconds.
    pub sim_time_s: f64,
    /// Mean robot power over the slots (eq. 8; Table 4 "power"), watts.
    pub power_w: f64,
    /// Mean forward velocity over the slots (eq. 11 with forward slot velocities), m/s.
    pub velocity_mps: f64,
    /// Mean eq. (10) speed over the slots, m/s.
    pub speed_eq10_mps: f64,
    /// Energy: sum of slot power x slot duration, joules.
    pub energy_j: f64,
    /// Forward progress of the measuring point, metres.
    pub distance_m: f64,
    /// Mean scalarised reward U over the slots (eq. 22; Table 4 "average return").
    pub return_u: f64,
    /// Mean f_p over the slots (eq. 14).
    pub f_p: f64,
    /// Mean f_v over the slots (eq. 14).
    pub f_v: f64,
    /// The episode reached the goal distance (else it was truncated at the slot cap).
    pub terminated: bool,
}

/// One row of `episodes.parquet` and `greedy.parquet` (columns in README, "Results folder"): an
/// episode's outcome under the key of the learner, scenario, seed and episode it belongs to (for
/// a greedy evaluation, the training episode it follows).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeRecord {
    /// Whose episode it is.
    pub key: RecordKey,
    /// What it measured.
    pub outcome: EpisodeOutcome,
}

impl EpisodeRecord {
    /// The record of `outcome` under `key`.
    #[must_use]
    pub fn new(key: RecordKey, outcome: &EpisodeOutcome) -> EpisodeRecord {
        EpisodeRecord {
            key,
            outcome: *outcome,
        }
    }
}

/// A recorded greedy episode of seed 0 at the end of a phase, for its animation
/// (`poses.parquet`): the links' side-view positions after every control step.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseRecord {
    /// Learner.
    pub method: Method,
    /// Index into [`RunDescription::scenarios`].
    pub scenario: usize,
    /// The phase's last training episode, after which the policy was played.
    pub episode: u32,
    /// Control step of the episode (0 is the start pose).
    pub frame: u32,
    /// Link, 0 = head.
    pub link: u32,
    /// x of the link's centre of mass, metres.
    pub x_m: f64,
    /// z (height) of the link's centre of mass, metres.
    pub z_m: f64,
}

/// Everything a run records, sorted by method, scenario, seed and episode.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunRecords {
    /// One record per training episode (`episodes.parquet`).
    pub episodes: Vec<EpisodeRecord>,
    /// One record per greedy evaluation (`greedy.parquet`); its `episode` is the training episode
    /// after which the learner was evaluated.
    pub greedy: Vec<EpisodeRecord>,
    /// Every constant action's episode from rest at every weight of the schedules
    /// (`oracle.parquet`), by weight then action.
    pub oracle: Vec<OracleRecord>,
    /// The greedy policies at the end of every phase, at every front weight (`front.parquet`).
    pub front: Vec<FrontRecord>,
    /// The best sequence a search finds at every weight (`optimum.parquet`), by horizon then
    /// weight; empty for a folder written before the optimum existed.
    pub optimum: Vec<OptimumRecord>,
    /// Seed 0's greedy episode at the end of every phase, pose by pose (`poses.parquet`).
    pub poses: Vec<PoseRecord>,
    /// What each learner believes against what its greedy policy earns (`diagnostics.parquet`).
    pub diagnostics: Vec<DiagnosticRecord>,
}

/// What a row of `diagnostics.parquet` describes (docs/DESIGN.md, "Learner diagnostics").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DiagnosticKind {
    /// At a greedy evaluation or a phase end: the learner's estimate at the start state against
    /// the discounted return its greedy episode from rest earned.
    Estimate,
    /// At a phase end: one slot of the greedy episode from rest (action, fuzzy state, U).
    Path,
    /// At a phase end, tabular learners: one fuzzy state (visits, greedy action, value, bias).
    State,
}

impl DiagnosticKind {
    /// Every kind, in table order.
    pub const ALL: [DiagnosticKind; 3] = [
        DiagnosticKind::Estimate,
        DiagnosticKind::Path,
        DiagnosticKind::State,
    ];

    /// The `kind` column's value.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            DiagnosticKind::Estimate => "estimate",
            DiagnosticKind::Path => "path",
            DiagnosticKind::State => "state",
        }
    }
}

/// One row of `diagnostics.parquet`; the columns a kind does not use are null.
#[derive(Debug, Clone, PartialEq)]
pub struct DiagnosticRecord {
    /// Learner.
    pub method: Method,
    /// Index into [`RunDescription::scenarios`].
    pub scenario: usize,
    /// Seed index.
    pub seed: u32,
    /// The training episode after which the learner was examined.
    pub episode: u32,
    /// Weight `w` in force.
    pub weight: f64,
    /// What the row describes.
    pub kind: DiagnosticKind,
    /// Slot (path) or fuzzy state (state); 0 for an estimate.
    pub index: u32,
    /// Action taken (path) or greedy (state).
    pub action: Option<u32>,
    /// Fuzzy state the action was chosen in (path).
    pub fuzzy_state: Option<u32>,
    /// Learning updates from the state so far (state).
    pub visits: Option<u64>,
    /// U earned in the slot (path).
    pub reward_u: Option<f64>,
    /// The learner's value estimate: at the start state (estimate) or of the state (state), U.
    pub estimate_u: Option<f64>,
    /// Discounted return `sum_t gamma^t U_t` of the greedy episode from rest (estimate), U.
    pub true_u: Option<f64>,
    /// Eq. (21)'s bootstrap bias at the state (state, FI-MORL and FI-MORL-S), U.
    pub bias_u: Option<f64>,
    /// Best minus second-best action value at the start state (estimate, value learners), U.
    pub q_gap_u: Option<f64>,
    /// Entropy of the policy at the start state (estimate, policy learners), nats.
    pub entropy_nats: Option<f64>,
}

impl DiagnosticRecord {
    /// A row of `kind` under `key` at weight `weight`, with every optional column null.
    #[must_use]
    pub fn empty(
        key: RecordKey,
        weight: f64,
        kind: DiagnosticKind,
        index: u32,
    ) -> DiagnosticRecord {
        DiagnosticRecord {
            method: key.method,
            scenario: key.scenario,
            seed: key.seed,
            episode: key.episode,
            weight,
            kind,
            index,
            action: None,
            fuzzy_state: None,
            visits: None,
            reward_u: None,
            estimate_u: None,
            true_u: None,
            bias_u: None,
            q_gap_u: None,
            entropy_nats: None,
        }
    }
}

impl RunRecords {
    /// Appends another run's records (unsorted; call [`RunRecords::sort`] after the last).
    pub fn extend(&mut self, other: RunRecords) {
        self.episodes.extend(other.episodes);
        self.greedy.extend(other.greedy);
        self.oracle.extend(other.oracle);
        self.optimum.extend(other.optimum);
        self.front.extend(other.front);
        self.poses.extend(other.poses);
        self.diagnostics.extend(other.diagnostics);
    }

    /// Sorts the learners' lists by (method, scenario, seed, episode), the order of every table;
    /// the front keeps its evaluation weights in the configured order.
    pub fn sort(&mut self) {
        for records in [&mut self.episodes, &mut self.greedy] {
            records.sort_by_key(|r| r.key);
        }
        self.front
            .sort_by_key(|r| (r.method, r.scenario, r.seed, r.episode));
        self.poses
            .sort_by_key(|r| (r.method, r.scenario, r.episode, r.frame, r.link));
        self.diagnostics
            .sort_by_key(|r| (r.method, r.scenario, r.seed, r.episode, r.kind, r.index));
    }
}

/// One constant action's episodes from rest at one weight (`oracle.parquet`), as the mean over an
/// ensemble of slightly lifted starts: the yardstick of re-convergence (docs/DESIGN.md, "Oracle";
/// "Steady and chaotic gaits"). Power, velocity and the objectives are ensemble means too.
#[derive(Debug, Clone, PartialEq)]
pub struct OracleRecord {
    /// Weight `w` of the episode's return.
    pub weight: f64,
    /// The constant action's frequency, degrees per control step.
    pub freq_deg: f64,
    /// Mean scalarised reward U over the slots, averaged over the starts.
    pub return_u: f64,
    /// Lower end of the 95 % interval of `return_u` over the starts.
    pub return_u_ci_low: f64,
    /// Upper end of the 95 % interval of `return_u` over the starts.
    pub return_u_ci_high: f64,
    /// Starts in the ensemble.
    pub starts: u32,
    /// Mean robot power, watts.
    pub power_w: f64,
    /// Mean forward velocity of the measuring point, m/s.
    pub velocity_mps: f64,
    /// Mean f_p over the slots.
    pub f_p: f64,
    /// Mean f_v over the slots.
    pub f_v: f64,
}

/// Which policies an [`OptimumRecord`]'s search ranged over.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OptimumPolicy {
    /// Open-loop action sequences (the optimum).
    Sequence,
    /// Deterministic fuzzy-state policies, one action per state of the 81 (what a tabular
    /// learner's greedy policy can be).
    FuzzyTable,
}

/// Which episode end an [`OptimumRecord`] is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OptimumHorizon {
    /// From rest to the goal (or the slot cap): the episode learners are judged on.
    Goal,
    /// `optimum.long_horizon_slots` slots without the goal: a better gait, not a better start.
    Long,
}

/// Where an optimum's sequence came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OptimumSource {
    /// A constant action (the oracle's kind).
    Constant,
    /// The beam search at the shipped step.
    Beam,
    /// The beam search at the shipped step, then the one-slot improvement.
    BeamImproved,
    /// The beam search at the reference step.
    ReferenceBeam,
    /// The beam search at the reference step, then the one-slot improvement.
    ReferenceBeamImproved,
    /// Coordinate ascent over fuzzy-state policies from a constant action's table.
    ConstantTable,
    /// Coordinate ascent over fuzzy-state policies from the table of the optimum's sequence.
    SequenceTable,
}

/// Names of the enums' values as the `policy`, `horizon` and `source` columns write them.
macro_rules! named_enum {
    ($ty:ident { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $ty {
            /// Every value.
            pub const ALL: &'static [$ty] = &[$($ty::$variant),+];

            /// The value's name in tables.
            #[must_use]
            pub fn name(self) -> &'static str {
                match self { $($ty::$variant => $name),+ }
            }

            /// The value of a table's name.
            #[must_use]
            pub fn from_name(name: &str) -> Option<$ty> {
                $ty::ALL.iter().copied().find(|v| v.name() == name)
            }
        }
    };
}

named_enum!(OptimumPolicy { Sequence => "sequence", FuzzyTable => "fuzzy_table" });
named_enum!(OptimumHorizon { Goal => "goal", Long => "long" });
named_enum!(OptimumSource {
    Constant => "constant",
    Beam => "beam",
    BeamImproved => "beam_improved",
    ReferenceBeam => "reference_beam",
    ReferenceBeamImproved => "reference_beam_improved",
    ConstantTable => "constant_table",
    SequenceTable => "sequence_table",
});

/// The optimum at one weight (docs/DESIGN.md, "The optimum"): the sequence of the best
/// reference-step ensemble mean among the searches' best, the constant actions included.
#[derive(Debug, Clone, PartialEq)]
pub struct OptimumRecord {
    /// What was searched: open-loop sequences, or fuzzy-state policies (what FI-MORL and FI-SORL
    /// can express).
    pub policy: OptimumPolicy,
    /// The episode end.
    pub horizon: OptimumHorizon,
    /// Weight `w` of U.
    pub weight: f64,
    /// The optimum: mean over the reference-step ensemble of the episode's mean U.
    pub return_u: f64,
    /// Lower end of the 95 % interval of `return_u` over the starts.
    pub return_u_ci_low: f64,
    /// Upper end of the 95 % interval of `return_u` over the starts.
    pub return_u_ci_high: f64,
    /// The same sequence at the shipped step from start 0 (what a greedy episode measures).
    pub shipped_return_u: f64,
    /// The same sequence at the shipped step, mean over the ensemble of starts.
    pub shipped_return_u_mean: f64,
    /// Lower end of the 95 % interval of `shipped_return_u_mean`.
    pub shipped_return_u_ci_low: f64,
    /// Upper end of the 95 % interval of `shipped_return_u_mean`.
    pub shipped_return_u_ci_high: f64,
    /// The best constant action's reference-step ensemble mean at this weight and horizon.
    pub best_constant_u: f64,
    /// That constant action's frequency, degrees per control step.
    pub best_constant_freq_deg: f64,
    /// The open-loop sequence, one frequency per slot, the last held to the episode's end (for a
    /// fuzzy-state policy, the sequence it plays at the shipped step from start 0).
    pub actions_deg: Vec<f64>,
    /// A fuzzy-state policy's frequency in each of the 81 states (empty for a sequence).
    pub table_deg: Vec<f64>,
    /// Mean robot power over the reference ensemble, watts.
    pub power_w: f64,
    /// Mean objective velocity over the reference ensemble, m/s.
    pub velocity_mps: f64,
    /// Mean f_p over the reference ensemble.
    pub f_p: f64,
    /// Mean f_v over the reference ensemble.
    pub f_v: f64,
    /// Where the sequence came from.
    pub source: OptimumSource,
    /// Starts of each ensemble (`report.oracle_starts`).
    pub starts: u32,
    /// The reference physics timestep, seconds.
    pub reference_timestep_s: f64,
    /// Physics steps the searches and replays of this row simulated (both steps counted alike).
    pub physics_steps: u64,
    /// The links' side-view positions `[x_m, z_m]` (head first) after every control step, the
    /// start pose first, of the sequence played from rest (start 0) at the shipped step: the
    /// optimum's gait animation (`optimum_poses.parquet`). Only sequences to the goal have them.
    pub poses: Vec<Vec<[f64; 2]>>,
}

/// The optimum to the goal at `weight`, if the records hold it.
#[must_use]
pub fn optimum_at(optimum: &[OptimumRecord], weight: f64) -> Option<&OptimumRecord> {
    policy_optimum_at(optimum, OptimumPolicy::Sequence, weight)
}

/// The best fuzzy-state policy found to the goal at `weight`, if the records hold it.
#[must_use]
pub fn fuzzy_optimum_at(optimum: &[OptimumRecord], weight: f64) -> Option<&OptimumRecord> {
    policy_optimum_at(optimum, OptimumPolicy::FuzzyTable, weight)
}

fn policy_optimum_at(
    optimum: &[OptimumRecord],
    policy: OptimumPolicy,
    weight: f64,
) -> Option<&OptimumRecord> {
    optimum
        .iter()
        .find(|r| r.policy == policy && r.horizon == OptimumHorizon::Goal && r.weight == weight)
}

/// The best constant action at `weight`: its return `oracle_u(w)` and frequency; `None` when the
/// oracle has no episode at that weight.
///
/// ```
/// use snakegait::records::{oracle_at, OracleRecord};
/// let row = |freq_deg, return_u| OracleRecord { weight: 0.5, freq_deg, return_u, return_u_ci_low: return_u, return_u_ci_high: return_u, starts: 1, power_w: 0.0, velocity_mps: 0.0, f_p: 0.0, f_v: 0.0 };
/// assert_eq!(oracle_at(&[row(10.0, 0.6), row(31.0, 0.7)], 0.5), Some((0.7, 31.0)));
/// assert_eq!(oracle_at(&[row(10.0, 0.6)], 0.9), None);
/// ```
#[must_use]
pub fn oracle_at(oracle: &[OracleRecord], weight: f64) -> Option<(f64, f64)> {
    oracle
        .iter()
        .filter(|r| r.weight == weight)
        .fold(None, |best: Option<&OracleRecord>, r| match best {
            Some(b) if b.return_u >= r.return_u => Some(b),
            _ => Some(r),
        })
        .map(|r| (r.return_u, r.freq_deg))
}

/// One greedy evaluation of a learner at the end of a phase, at one evaluation weight
/// (`front.parquet`): FI-MORL's choice of action follows `w_eval`, a single-objective learner's
/// does not.
#[derive(Debug, Clone, PartialEq)]
pub struct FrontRecord {
    /// Learner.
    pub method: Method,
    /// Index into [`RunDescription::scenarios`].
    pub scenario: usize,
    /// Seed index.
    pub seed: u32,
    /// The phase's last training episode, after which the policy was evaluated.
    pub episode: u32,
    /// Weight the learner was trained at in that phase.
    pub w_trained: f64,
    /// Weight the greedy policy was evaluated (and its return computed) at.
    pub w_eval: f64,
    /// Mean robot power, watts.
    pub power_w: f64,
    /// Mean forward velocity, m/s.
    pub velocity_mps: f64,
    /// Mean f_p over the slots.
    pub f_p: f64,
    /// Mean f_v over the slots.
    pub f_v: f64,
    /// Mean U at `w_eval` over the slots.
    pub return_u: f64,
    /// The same policy at `w_eval` replayed as ensembles at the reference and the shipped step
    /// (where `w_eval` is `w_trained` and the run computes the optimum; `None` elsewhere and in
    /// folders written before it existed).
    pub replays: Option<PolicyReplays>,
}

/// A greedy policy replayed from the ensemble of lifted starts (`report.oracle_starts`) at the
/// optimum's reference step and at the shipped step (docs/DESIGN.md, "The optimum": which
/// learned gaits depend on the integrator).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolicyReplays {
    /// Mean `return_u` of the reference-step ensemble.
    pub reference_return_u: f64,
    /// Lower end of its 95 % interval.
    pub reference_return_u_ci_low: f64,
    /// Upper end of its 95 % interval.
    pub reference_return_u_ci_high: f64,
    /// Mean `return_u` of the shipped-step ensemble (start 0 is `return_u`).
    pub ensemble_return_u: f64,
    /// Lower end of its 95 % interval.
    pub ensemble_return_u_ci_low: f64,
    /// Upper end of its 95 % interval.
    pub ensemble_return_u_ci_high: f64,
}
