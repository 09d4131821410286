//! What a run produces, in a form that describes itself: the learners' names, the episode and
//! greedy-evaluation records, and the scenarios and phases they belong to. Both the runner (which
//! writes them) and the report (which reads nothing else) depend on this module; it depends on
//! neither.
//!
//! A results folder holds the records as `episodes.parquet` and `greedy.parquet` and the
//! [`RunDescription`] in `manifest.json` (key `records`); [`io`] converts between the two forms.

pub mod io;

use serde::{Deserialize, Serialize};

/// The learners, by their names in configs and outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Method {
    /// Fuzzy-inference multi-objective Q-learning (the paper's method).
    FiMorl,
    /// Fuzzy-inference single-objective Q-learning.
    FiSorl,
    /// Deep Q-network.
    Dqn,
    /// Proximal policy optimisation.
    Ppo,
    /// Advantage actor-critic.
    Ac,
    /// Vanilla policy gradient (REINFORCE with a value baseline).
    Vpg,
}

impl Method {
    /// Every method, in Table 4 order.
    pub const ALL: [Method; 6] = [
        Method::FiMorl,
        Method::FiSorl,
        Method::Dqn,
        Method::Ppo,
        Method::Ac,
        Method::Vpg,
    ];

    /// The method's name (`FI-MORL`, `FI-SORL`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Method::FiMorl => "FI-MORL",
            Method::FiSorl => "FI-SORL",
            Method::Dqn => "DQN",
            Method::Ppo => "PPO",
            Method::Ac => "AC",
            Method::Vpg => "VPG",
        }
    }

    /// Looks a method up by name.
    ///
    /// ```
    /// use snakegait::records::Method;
    /// assert_eq!(Method::from_name("FI-MORL"), Some(Method::FiMorl));
    /// assert_eq!(Method::from_name("fi-morl"), None);
    /// ```
    pub fn from_name(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }
}

impl Serialize for Method {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Method {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let name = String::deserialize(deserializer)?;
        Method::from_name(&name)
            .ok_or_else(|| serde::de::Error::custom(format!("unknown method {name:?}")))
    }
}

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
}

/// The weight in force at `episode` under `schedule`.
///
/// ```
/// use snakegait::records::{weight_at, WeightChange};
/// let schedule = [WeightChange { episode: 0, w: 0.5 }, WeightChange { episode: 10, w: 0.9 }];
/// assert_eq!((weight_at(&schedule, 9), weight_at(&schedule, 10)), (0.5, 0.9));
/// ```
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
    /// Scenarios, in config order; [`EpisodeRecord::scenario`] indexes this list.
    pub scenarios: Vec<Scenario>,
    /// Root of every learner's random stream (and of the report's bootstrap stream).
    pub experiment_seed: u64,
}

impl RunDescription {
    /// Index of the scenario called `name`.
    pub fn scenario_index(&self, name: &str) -> Option<usize> {
        self.scenarios.iter().position(|s| s.name == name)
    }
}

/// One row of `episodes.parquet` (columns in README, "Results folder").
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeRecord {
    /// Learner.
    pub method: Method,
    /// Index into [`RunDescription::scenarios`].
    pub scenario: usize,
    /// Seed index.
    pub seed: u32,
    /// Episode index, from 0.
    pub episode: u32,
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

/// Everything a run records, sorted by method, scenario, seed and episode.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunRecords {
    /// One record per training episode (`episodes.parquet`).
    pub episodes: Vec<EpisodeRecord>,
    /// One record per greedy evaluation (`greedy.parquet`); its `episode` is the training episode
    /// after which the learner was evaluated.
    pub greedy: Vec<EpisodeRecord>,
}

impl RunRecords {
    /// Sorts both lists by (method, scenario, seed, episode), the order of every table.
    pub fn sort(&mut self) {
        for records in [&mut self.episodes, &mut self.greedy] {
            records.sort_by_key(|r| (r.method, r.scenario, r.seed, r.episode));
        }
    }
}
