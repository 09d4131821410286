//! The parallel runner: one learner per (method, seed) and scenario group, with shared schedule
//! prefixes run once and forked (docs/DESIGN.md, "Forking"), on a rayon pool.
//!
//! Determinism: a learner's random stream is seeded from (experiment seed, method, seed) only, and
//! every learner owns its environment, agent and RNG, so results do not depend on the thread count
//! or on scheduling order. A fork clones all three, so a forked scenario equals the same scenario
//! run on its own.

mod evaluation;
mod fork;
mod tasks;
mod yardstick;

pub use evaluation::diagnostic_horizon;
use fork::{Learner, SharedRecords};
pub use tasks::{tasks, Task};

use super::config::ExperimentConfig;
use super::EnvFactory;
use crate::agents::tabular::TabularConfig;
use crate::agents::Agent;
use crate::env::LearningEnv;
#[cfg(feature = "report")]
use crate::env::Normalization;
use crate::error::Result;
#[cfg(feature = "report")]
use crate::mujoco::Model;
use crate::records::{Method, RunRecords};
use indicatif::ProgressBar;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
#[cfg(feature = "report")]
use std::sync::Arc;

/// Everything a learner needs that does not change between tasks.
pub struct Experiment<'a> {
    config: &'a ExperimentConfig,
    factory: EnvFactory,
}

/// One finished task: its records and the physics steps it simulated (training, greedy and front
/// evaluations, diagnostics rollouts; shared prefixes once), the numerator of a run's physics
/// lower bound (BENCHMARKS.md). `None` for a task saved before the count was recorded.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct TaskRecords {
    /// The task's records.
    pub records: RunRecords,
    /// Physics steps the task simulated.
    pub physics_steps: Option<u64>,
}

impl<'a> Experiment<'a> {
    /// Binds a validated config to the environments of its model and calibration.
    pub(crate) fn new(config: &'a ExperimentConfig, factory: EnvFactory) -> Self {
        Experiment { config, factory }
    }

    #[cfg(feature = "report")]
    /// The model in use.
    pub(crate) fn model(&self) -> &Arc<Model> {
        self.factory.model()
    }

    #[cfg(feature = "report")]
    /// Episodes one task simulates (shared prefixes counted once), for progress.
    pub(crate) fn task_episodes(&self, task: &Task) -> u64 {
        self.tree_episodes(&task.group, 0)
    }

    /// Runs every task and returns the records (with the oracle) sorted by method, scenario,
    /// seed and episode.
    pub fn run(&self, progress: &ProgressBar) -> Result<RunRecords> {
        let tasks = tasks(self.config);
        let done = self.run_tasks(&tasks, progress, &|_, _| Ok(()))?;
        let mut out = RunRecords {
            oracle: self.oracle()?.0,
            ..RunRecords::default()
        };
        for (_, task) in done {
            out.extend(task.records);
        }
        out.sort();
        Ok(out)
    }

    /// Runs `tasks` in parallel; `finished` sees each task's records as soon as it completes (a
    /// resumable run writes them to disk there).
    pub(crate) fn run_tasks(
        &self,
        tasks: &[Task],
        progress: &ProgressBar,
        finished: &(dyn Fn(&Task, &TaskRecords) -> Result<()> + Sync),
    ) -> Result<Vec<(Task, TaskRecords)>> {
        tasks
            .par_iter()
            .map(|task| {
                let records = self.run_task(task, progress)?;
                finished(task, &records)?;
                Ok((task.clone(), records))
            })
            .collect()
    }

    /// One task: a learner of one method and seed through its scenario group, forked where the
    /// schedules diverge; the records carry their scenario.
    pub(crate) fn run_task(&self, task: &Task, progress: &ProgressBar) -> Result<TaskRecords> {
        let tabular = self
            .config
            .tabular_for(&self.config.scenarios[task.group[0]]);
        let learner = self.new_learner(task.method, task.seed, &tabular)?;
        let shared = self.run_node(
            task.method,
            task.seed,
            task.group.clone(),
            0,
            learner,
            progress,
        )?;
        let mut out = RunRecords::default();
        let mut slots = 0;
        let mut replay_steps = 0;
        for SharedRecords {
            records,
            slots: node_slots,
            replay_physics_steps,
        } in shared
        {
            slots += node_slots;
            replay_steps += replay_physics_steps;
            out.extend(records);
        }
        out.sort();
        Ok(TaskRecords {
            records: out,
            physics_steps: Some(
                slots * self.new_env()?.physics_steps_per_slot() as u64 + replay_steps,
            ),
        })
    }

    fn new_learner(&self, method: Method, seed: u32, tabular: &TabularConfig) -> Result<Learner> {
        let mut rng =
            ChaCha8Rng::seed_from_u64(task_seed(self.config.experiment_seed, method, seed));
        let agent = self.new_agent(method, tabular, &mut rng)?;
        Ok(Learner {
            env: self.new_env()?,
            agent,
            rng,
        })
    }

    /// A fresh learner of `method` with this experiment's hyperparameters, initialised from `rng`.
    pub fn new_agent(
        &self,
        method: Method,
        tabular: &TabularConfig,
        rng: &mut ChaCha8Rng,
    ) -> Result<Box<dyn Agent>> {
        let spaces = self.factory.spaces();
        (method.learner().build)(&self.config.hyperparameters(tabular), &spaces, rng)
    }

    #[cfg(feature = "report")]
    /// The spaces its learners are built for.
    pub(crate) fn spaces(&self) -> crate::env::Spaces {
        self.factory.spaces()
    }

    /// A fresh learning environment with this experiment's model, time structure, actions,
    /// normalisation and fuzzy states, at weight 0.5.
    pub fn new_env(&self) -> Result<LearningEnv> {
        self.factory.env(0.5)
    }

    #[cfg(feature = "report")]
    /// The normalisation in use.
    pub(crate) fn normalization(&self) -> &Normalization {
        &self.factory.task().normalization
    }
}

/// The seed of a learner's random stream, from (experiment seed, method, seed) only (SplitMix64
/// finaliser over the three, with the name of the learner whose stream it draws hashed by FNV-1a:
/// the registry's `random_stream`).
pub(crate) fn task_seed(experiment_seed: u64, method: Method, seed: u32) -> u64 {
    let stream = method.learner().random_stream;
    let name_hash = crate::math::fnv1a(stream.name().as_bytes());
    [name_hash, u64::from(seed)]
        .iter()
        .fold(splitmix(experiment_seed), |acc, v| splitmix(acc ^ v))
}

fn splitmix(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}
