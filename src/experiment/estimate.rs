//! The start-up estimate (README, "The start-up estimate"): an upper bound of the episodes,
//! physics steps and memory a config asks for, computed from the config and the model's physics
//! steps per slot before any simulation, so a run that cannot fit is refused with the keys that
//! size it instead of growing until the machine gives up.

use super::config::ExperimentConfig;
use crate::agents::registry::Family;
use crate::env::Spaces;
use crate::error::{Error, Result};
use crate::records::Method;

/// Most physics steps a run may ask for: about 150 core-days at the benchmark's rate
/// ([`BENCHMARK_STEPS_PER_S`]), some 400 times the paper's full run on the converged model.
pub(crate) const MAX_PHYSICS_STEPS: u64 = 1_000_000_000_000;

/// Physics steps per second per core of the full environment on the converged model
/// (BENCHMARKS.md, "Converged physics": median env rate at 2 ms), for the wall-time guess.
pub(crate) const BENCHMARK_STEPS_PER_S: f64 = 76_000.0;

/// Bytes one episode record (with its share of greedy, front and pose records) holds until the
/// final write, measured on the full run: 535 MB for 600,000 episode rows.
pub(crate) const BYTES_PER_EPISODE_RECORD: u64 = 1_000;
/// Bytes of one `diagnostics` row held until the final write (17 columns, most of them null).
pub(crate) const BYTES_PER_DIAGNOSTIC_ROW: u64 = 200;

/// What a config will cost at most.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Estimate {
    /// Training, greedy, front, oracle and calibration episodes (shared schedule prefixes counted
    /// once per scenario, so an upper bound).
    pub episodes: u64,
    /// Physics steps if every episode ran to `env.max_slots`.
    pub physics_steps: u64,
    /// Peak memory: the records held until the final write and every worker's learner buffers.
    pub memory_bytes: u64,
    /// Worker threads the memory estimate assumes.
    pub threads: usize,
    /// The key that sizes the largest learner's buffers (`dqn.buffer_size`, `ppo.n_steps`, ...,
    /// or `model` for the tabular learners' 3^N-state tables), if a learner has any: a memory
    /// refusal names it.
    pub buffer_key: Option<&'static str>,
}

impl Estimate {
    /// The bound of `config` whose slots are `physics_steps_per_slot` physics steps each
    /// ([`crate::env::LearningEnv::physics_steps_per_slot`]) in environments of `spaces`, run
    /// on `threads` workers.
    pub(crate) fn of(
        config: &ExperimentConfig,
        physics_steps_per_slot: u64,
        spaces: &Spaces,
        threads: usize,
    ) -> Estimate {
        let methods = config.methods();
        let learners = methods.len() as u64 * u64::from(config.seeds);
        let episodes = u64::from(config.episodes);
        let scenarios = config.scenarios.len() as u64;
        let training = learners * scenarios * episodes;
        let report = &config.report;
        let greedy = match report.greedy_every {
            0 => 0,
            every => learners * scenarios * (episodes / u64::from(every) + 1),
        };
        let phase_ends: u64 = config
            .scenarios
            .iter()
            .map(|s| s.schedule.len() as u64)
            .sum();
        let front = learners * phase_ends * (report.front_weights.len() as u64 + 1);
        // a diagnostic rollout after every greedy evaluation and at every phase end
        let diagnostic_rollouts = greedy + learners * phase_ends;
        let horizon = super::runner::diagnostic_horizon(max_discount(config)) as u64;
        let diagnostic_rows =
            diagnostic_rollouts + learners * phase_ends * (horizon + spaces.states as u64);
        let actions = config.gait.actions_deg.len() as u64;
        let oracle = actions * u64::from(report.oracle_starts);
        let evaluated = training + greedy + front + oracle;
        let slots = evaluated * config.env.max_slots as u64
            + diagnostic_rollouts * horizon
            + actions * config.calibration.slots as u64;
        let largest = methods
            .iter()
            .copied()
            .max_by_key(|&method| learner_bytes(config, spaces, method));
        let per_learner = largest.map_or(0, |method| learner_bytes(config, spaces, method));
        let records = (training + greedy + front) * BYTES_PER_EPISODE_RECORD
            + diagnostic_rows * BYTES_PER_DIAGNOSTIC_ROW;
        Estimate {
            episodes: evaluated + diagnostic_rollouts + actions,
            physics_steps: slots.saturating_mul(physics_steps_per_slot),
            memory_bytes: records + per_learner * threads.min(learners.max(1) as usize) as u64,
            threads,
            buffer_key: largest.map(|m| m.learner().buffer.map_or("model", |buffer| buffer.key)),
        }
    }

    /// Core-hours at [`BENCHMARK_STEPS_PER_S`].
    pub(crate) fn core_hours(&self) -> f64 {
        self.physics_steps as f64 / BENCHMARK_STEPS_PER_S / 3600.0
    }

    /// Refuses a run above [`MAX_PHYSICS_STEPS`] or above `memory_limit_bytes` (the machine's
    /// memory, when known), naming the keys that size it.
    pub(crate) fn check(&self, memory_limit_bytes: Option<u64>) -> Result<()> {
        if self.physics_steps > MAX_PHYSICS_STEPS {
            return Err(Error::InvalidValue {
                key: "methods x seeds x scenarios x episodes x env.max_slots x env.control_steps_per_slot".into(),
                value: format!("{:.3e} physics steps", self.physics_steps as f64),
                reason: format!(
                    "about {:.0} core-hours; at most {MAX_PHYSICS_STEPS:.0e} steps",
                    self.core_hours()
                ),
            });
        }
        if let Some(limit) = memory_limit_bytes {
            if self.memory_bytes > limit {
                let buffers = self
                    .buffer_key
                    .map_or(String::new(), |key| format!("{key}, "));
                return Err(Error::InvalidValue {
                    key: format!("methods x seeds x scenarios x episodes, {buffers}--threads"),
                    value: format!("{} MB estimated", self.memory_bytes / 1_000_000),
                    reason: format!(
                        "more than this machine's {} MB of memory",
                        limit / 1_000_000
                    ),
                });
            }
        }
        Ok(())
    }
}

impl std::fmt::Display for Estimate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "estimate (upper bound, every episode to env.max_slots): {} episodes, {:.2e} physics steps (at most {:.1} core-hours, {:.1} h on {} threads), peak memory about {} MB",
            self.episodes,
            self.physics_steps as f64,
            self.core_hours(),
            self.core_hours() / self.threads.max(1) as f64,
            self.threads,
            self.memory_bytes.div_ceil(1_000_000)
        )
    }
}

/// The largest discount of any learner of `config`, which sets the longest diagnostic rollout.
fn max_discount(config: &ExperimentConfig) -> f64 {
    let tabular = std::iter::once(config.tabular.gamma).chain(
        config
            .scenarios
            .iter()
            .filter_map(|s| s.tabular.as_ref().map(|t| t.gamma)),
    );
    tabular
        .chain([
            config.dqn.gamma,
            config.ppo.gamma,
            config.ac.gamma,
            config.vpg.gamma,
        ])
        .fold(0.0, f64::max)
}

/// Bytes one learner of `method` holds in its buffers, at most: a replay buffer or rollout of
/// transitions (two observations, their two heap headers and four numbers each), a tabular
/// learner's tables over the `3^N` fuzzy states (two tables of values and the visit counts), or
/// an episodic learner's memory (its trie and its episodes).
fn learner_bytes(config: &ExperimentConfig, spaces: &Spaces, method: Method) -> u64 {
    let word = std::mem::size_of::<f64>();
    let learner = method.learner();
    match learner.family {
        Family::Tabular => return ((2 * spaces.actions + 1) * spaces.states * word) as u64,
        Family::Episodic => {
            return crate::agents::mo_ec::memory_bound_bytes(
                u64::from(config.episodes),
                config.env.max_slots,
            );
        }
        Family::Deep => {}
    }
    let transition = ((2 * spaces.observation_len + 2 * 3 + 4) * word) as u64;
    let hyperparameters = config.hyperparameters(&config.tabular);
    let transitions = learner.buffer.map_or(0, |buffer| {
        (buffer.transitions)(&hyperparameters, config.env.max_slots)
    });
    transitions as u64 * transition
}

/// The machine's physical memory (`MemTotal` of /proc/meminfo), when the system says.
pub(crate) fn machine_memory_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    /// The smoke config cut to one DQN learner pair on one single-phase scenario.
    fn small() -> ExperimentConfig {
        let overrides = [
            r#"methods=["DQN"]"#,
            "seeds=2",
            "episodes=100",
            r#"scenarios=[{ name = "a", schedule = [{ episode = 0, w = 0.5 }] }]"#,
            "report.greedy_every=50",
            "report.front_weights=[0.0, 1.0]",
            "report.oracle_starts=8",
            "calibration.slots=40",
            "env.max_slots=400",
            "env.control_steps_per_slot=10",
            "env.control_dt_s=0.05",
            "dqn.buffer_size=100000",
        ]
        .map(String::from);
        ExperimentConfig::load(Path::new("experiments/smoke.toml"), &overrides).unwrap()
    }

    #[test]
    fn the_estimate_of_a_small_config_is_counted_by_hand() {
        let estimate = Estimate::of(&small(), 10 * 25, &Spaces::of_snake(4, 5), 1);
        // 2 learners x 100 episodes; greedy after episodes 50, 100 (and the last): 2 x 3; the
        // front at the one phase end: 2 x (2 weights + the pose episode); oracle 5 actions x 8;
        // a diagnostic rollout after each greedy evaluation and at the phase end: 2 x (3 + 1)
        assert_eq!(estimate.episodes, 200 + 6 + 6 + 40 + 8 + 5);
        // 252 episodes x 400 slots + 8 rollouts x 66 slots (gamma 0.9) + 5 x 40 calibration
        // slots, 10 x 25 physics steps each
        assert_eq!(
            estimate.physics_steps,
            (252 * 400 + 8 * 66 + 5 * 40) * 10 * 25
        );
        // 212 learner records x 1 kB, 8 estimate rows and 2 x (66 path + 81 state) rows x 200 B,
        // one replay buffer of 100,000 x (2 x 24 + 2 x 3 + 4) words (3 x 8 joints observed, two
        // vector headers)
        let records = 212 * 1_000 + (8 + 2 * (66 + 81)) * 200;
        assert_eq!(estimate.memory_bytes, records + 100_000 * 58 * 8);
        // a second worker holds the second learner's buffer
        assert_eq!(
            Estimate::of(&small(), 10 * 25, &Spaces::of_snake(4, 5), 8).memory_bytes,
            records + 2 * 100_000 * 58 * 8
        );
        // a snake of 8 modules observes 48 numbers, and has 6561 fuzzy states (rows)
        let eight = Estimate::of(&small(), 10 * 25, &Spaces::of_snake(8, 5), 1);
        let records = 212 * 1_000 + (8 + 2 * (66 + 6561)) * 200;
        assert_eq!(eight.memory_bytes, records + 100_000 * 106 * 8);
    }

    #[test]
    fn the_check_refuses_what_cannot_fit_and_names_the_keys() {
        let estimate = Estimate::of(&small(), 10 * 25, &Spaces::of_snake(4, 5), 1);
        assert!(estimate.check(Some(estimate.memory_bytes)).is_ok());
        let err = estimate
            .check(Some(estimate.memory_bytes - 1))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("dqn.buffer_size") && err.contains("memory"),
            "{err}"
        );
        // a PPO-only run's memory is sized by its rollout, not by a replay buffer it has none of
        let mut ppo = small();
        ppo.methods = vec!["PPO".into()];
        let only_ppo = Estimate::of(&ppo, 10 * 25, &Spaces::of_snake(4, 5), 1);
        let err = only_ppo
            .check(Some(only_ppo.memory_bytes - 1))
            .unwrap_err()
            .to_string();
        assert!(err.contains("ppo.n_steps") && !err.contains("dqn"), "{err}");
        // VPG's rollout is one episode (n_steps = 0): up to env.max_slots transitions, not none
        let mut vpg = small();
        vpg.methods = vec!["VPG".into()];
        let (with_vpg, records_only) = (Estimate::of(&vpg, 10 * 25, &Spaces::of_snake(4, 5), 1), {
            let mut tabular = small();
            tabular.methods = vec!["FI-SORL".into()];
            Estimate::of(&tabular, 10 * 25, &Spaces::of_snake(4, 5), 1)
        });
        // (less FI-SORL's values and visits, 11 words per state)
        assert_eq!(
            with_vpg.memory_bytes - records_only.memory_bytes,
            400 * 58 * 8 - 11 * 81 * 8
        );
        // a tabular learner on 16 modules holds 3^16 x 11 words (3.8 GB): refused, naming the model
        let mut tabular = small();
        tabular.methods = vec!["FI-MORL".into()];
        let big = Estimate::of(&tabular, 10 * 25, &Spaces::of_snake(16, 5), 1);
        assert!(big.memory_bytes > 3u64.pow(16) * 11 * 8);
        let err = big.check(Some(2_000_000_000)).unwrap_err().to_string();
        assert!(err.contains("model") && err.contains("memory"), "{err}");
        let huge = Estimate {
            physics_steps: MAX_PHYSICS_STEPS + 1,
            ..estimate
        };
        let err = huge.check(None).unwrap_err().to_string();
        assert!(
            err.contains("env.max_slots") && err.contains("physics steps"),
            "{err}"
        );
    }
}
