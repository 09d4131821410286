//! The parallel runner: one learner per (method, seed) and scenario group, with shared schedule
//! prefixes run once and forked (docs/DESIGN.md, "Forking"), on a rayon pool.
//!
//! Determinism: a learner's random stream is seeded from (experiment seed, method, seed) only, and
//! every learner owns its environment, agent and RNG, so results do not depend on the thread count
//! or on scheduling order. A fork clones all three, so a forked scenario equals the same scenario
//! run on its own.

use super::config::{ExperimentConfig, ScenarioConfig};
use super::constant::{self, EpisodeMeans};
use super::EnvFactory;
use crate::agents::episode::{play_episode, Policy, SlotTimes};
use crate::agents::tabular::TabularConfig;
use crate::agents::Agent;
use crate::env::LearningEnv;
#[cfg(feature = "report")]
use crate::env::Normalization;
use crate::error::Result;
use crate::math::Ensemble;
#[cfg(feature = "report")]
use crate::mujoco::Model;
use crate::records::{
    DiagnosticKind, DiagnosticRecord, EpisodeOutcome, EpisodeRecord, FrontRecord, Method,
    OracleRecord, PoseRecord, RecordKey, RunRecords,
};
use indicatif::ProgressBar;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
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

/// A learner's whole mutable state; cloning it forks the run.
#[derive(Clone)]
struct Learner {
    env: LearningEnv,
    agent: Box<dyn Agent>,
    rng: ChaCha8Rng,
}

/// Records computed once for a set of scenarios that share them (each record once per scenario).
struct SharedRecords {
    records: RunRecords,
    /// Slots simulated for these records at the shipped step, once however many scenarios
    /// share them.
    slots: u64,
    /// Physics steps of the phase ends' replays at the reference and the shipped step, which
    /// `slots` does not count.
    replay_physics_steps: u64,
}

/// One unit of work: a learner of `method` and `seed` through the scenarios of `group` (those
/// with equal learner settings, whose shared schedule prefixes run once). Tasks are what a
/// resumed run skips, what shards divide, and what `merge` checks.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Task {
    /// Learner.
    pub method: Method,
    /// Seed index.
    pub seed: u32,
    /// Indices of the scenarios the learner runs through.
    pub group: Vec<usize>,
}

impl Task {
    /// A stable name, e.g. `FI-MORL_seed3_group0` (the group's index among the config's groups).
    ///
    /// # Panics
    /// If the task's group is not one of `config`'s scenario groups (a task of another config).
    #[must_use]
    pub fn id(&self, config: &ExperimentConfig) -> String {
        let index = scenario_groups(config)
            .iter()
            .position(|g| *g == self.group)
            .expect("a task's group is one of the config's");
        format!("{}_seed{}_group{index}", self.method.name(), self.seed)
    }
}

/// Scenarios that can share computation: equal learner hyperparameters, in config order.
pub(crate) fn scenario_groups(config: &ExperimentConfig) -> Vec<Vec<usize>> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (index, scenario) in config.scenarios.iter().enumerate() {
        let tabular = config.tabular_for(scenario);
        match groups
            .iter_mut()
            .find(|g| config.tabular_for(&config.scenarios[g[0]]) == tabular)
        {
            Some(group) => group.push(index),
            None => groups.push(vec![index]),
        }
    }
    groups
}

/// Every task of a config, in a fixed order (method, seed, group): the order shards divide.
#[must_use]
pub fn tasks(config: &ExperimentConfig) -> Vec<Task> {
    let groups = scenario_groups(config);
    let mut out = Vec::new();
    for method in config.methods() {
        for seed in 0..config.seeds {
            out.extend(groups.iter().map(|group| Task {
                method,
                seed,
                group: group.clone(),
            }));
        }
    }
    out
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

    /// The oracle: every constant action's episodes from rest, one per start of its ensemble
    /// (`report.oracle_starts`), at every weight the schedules use, ordered by weight, then
    /// action; each record holds the ensemble means and the 95 % interval of the return. Also
    /// returns the physics steps its episodes simulated.
    pub(crate) fn oracle(&self) -> Result<(Vec<OracleRecord>, u64)> {
        let weights = self.config.schedule_weights();
        let actions = &self.config.gait.actions_deg;
        let starts = self.config.report.oracle_starts as usize;
        let jobs: Vec<(usize, usize)> = (0..actions.len())
            .flat_map(|a| (0..starts).map(move |k| (a, k)))
            .collect();
        let runs: Vec<(EpisodeMeans, u64)> = jobs
            .par_iter()
            .map(|&(action, member)| {
                let run = constant::run(
                    self.factory.model(),
                    self.factory.env_config(),
                    actions[action],
                    constant::lift_of(member),
                    0,
                )?;
                Ok((
                    run.episode(&self.factory.task().normalization, self.config.velocity),
                    run.physics_steps,
                ))
            })
            .collect::<Result<_>>()?;
        let physics_steps = runs.iter().map(|(_, steps)| steps).sum();
        let episodes: Vec<EpisodeMeans> = runs.into_iter().map(|(e, _)| e).collect();
        let mut out = Vec::new();
        for &weight in &weights {
            for (action, &freq_deg) in actions.iter().enumerate() {
                let members: Vec<&EpisodeMeans> = jobs
                    .iter()
                    .zip(&episodes)
                    .filter(|((a, _), _)| *a == action)
                    .map(|(_, e)| e)
                    .collect();
                let mean = |f: fn(&EpisodeMeans) -> f64| {
                    members.iter().map(|e| f(e)).sum::<f64>() / members.len() as f64
                };
                let returns: Vec<f64> = members.iter().map(|e| e.return_u(weight)).collect();
                let ensemble = Ensemble::of(&returns);
                out.push(OracleRecord {
                    weight,
                    freq_deg,
                    return_u: ensemble.mean,
                    return_u_ci_low: ensemble.ci_low,
                    return_u_ci_high: ensemble.ci_high,
                    starts: starts as u32,
                    power_w: mean(|e| e.power_w),
                    velocity_mps: mean(|e| e.velocity_mps),
                    f_p: mean(|e| e.f_p),
                    f_v: mean(|e| e.f_v),
                });
            }
        }
        Ok((out, physics_steps))
    }

    /// The optimum (docs/DESIGN.md, "The optimum"; none when `optimum.enabled` is false) to the
    /// goal at every weight of the schedules
    /// and of `report.front_weights`, and over the long horizon at the schedules' weights;
    /// `done` sees each record and its wall time (seconds; `None` when taken from `known`) as soon
    /// as it is computed. A record of
    /// `known` (computed earlier with the same model and sequence settings) is taken, not
    /// searched again.
    pub fn optimum(
        &self,
        known: &[crate::records::OptimumRecord],
        done: &dyn Fn(&crate::records::OptimumRecord, Option<f64>),
    ) -> Result<Vec<crate::records::OptimumRecord>> {
        if !self.config.optimum.enabled {
            return Ok(Vec::new());
        }
        let schedule = self.config.schedule_weights();
        let mut weights: Vec<f64> = schedule
            .iter()
            .chain(&self.config.report.front_weights)
            .copied()
            .collect();
        weights.sort_by(f64::total_cmp);
        weights.dedup();
        super::optimum::Search::new(
            &self.factory,
            &self.config.optimum,
            self.config.report.oracle_starts,
        )?
        .run(&weights, &schedule, known, done)
    }

    /// First episode at or after `start` where the group's weights disagree, or the episode count.
    fn shared_until(&self, group: &[usize], start: u32) -> u32 {
        let scenarios: Vec<&ScenarioConfig> =
            group.iter().map(|&i| &self.config.scenarios[i]).collect();
        (start..self.config.episodes)
            .find(|&e| {
                scenarios
                    .iter()
                    .any(|s| s.weight_at(e) != scenarios[0].weight_at(e))
            })
            .unwrap_or(self.config.episodes)
    }

    /// The group's scenarios split by their weight at `episode`, in config order.
    fn split(&self, group: &[usize], episode: u32) -> Vec<Vec<usize>> {
        let mut parts: Vec<(f64, Vec<usize>)> = Vec::new();
        for &index in group {
            let w = self.config.scenarios[index].weight_at(episode);
            match parts.iter_mut().find(|(pw, _)| *pw == w) {
                Some((_, part)) => part.push(index),
                None => parts.push((w, vec![index])),
            }
        }
        parts.into_iter().map(|(_, part)| part).collect()
    }

    #[cfg(feature = "report")]
    fn tree_episodes(&self, group: &[usize], start: u32) -> u64 {
        let end = self.shared_until(group, start);
        let own = u64::from(end - start);
        if end == self.config.episodes {
            own
        } else {
            own + self
                .split(group, end)
                .iter()
                .map(|part| self.tree_episodes(part, end))
                .sum::<u64>()
        }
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
        let actions = self.config.gait.actions_deg.len();
        (method.learner().build)(&self.config.hyperparameters(tabular), actions, rng)
    }

    /// Runs the group's shared episodes from `start`, then forks into the groups that diverge.
    fn run_node(
        &self,
        method: Method,
        seed: u32,
        group: Vec<usize>,
        start: u32,
        mut learner: Learner,
        progress: &ProgressBar,
    ) -> Result<Vec<SharedRecords>> {
        let end = self.shared_until(&group, start);
        let scenario = &self.config.scenarios[group[0]];
        let mut records = RunRecords::default();
        let mut slots = 0;
        let mut replay_physics_steps = 0;
        // one key per scenario sharing this episode
        let keys_at = |episode: u32| -> Vec<RecordKey> {
            group
                .iter()
                .map(|&scenario| RecordKey {
                    method,
                    scenario,
                    seed,
                    episode,
                })
                .collect()
        };
        for episode in start..end {
            let weight = scenario.weight_at(episode);
            let keys = keys_at(episode);
            let Learner { env, agent, rng } = &mut learner;
            let outcome = self.run_episode(env, agent.as_mut(), rng, weight)?;
            slots += u64::from(outcome.slots);
            let records_of = |outcome: &EpisodeOutcome| -> Vec<EpisodeRecord> {
                keys.iter()
                    .map(|&key| EpisodeRecord::new(key, outcome))
                    .collect()
            };
            records.episodes.extend(records_of(&outcome));
            let phase_end = self.phase_ends_after(scenario, episode);
            if self.greedy_due(episode) {
                let outcome = self.evaluate_greedy(agent.as_ref(), weight)?;
                slots += u64::from(outcome.slots);
                records.greedy.extend(records_of(&outcome));
            }
            if self.greedy_due(episode) || phase_end {
                let (rows, rollout_slots) =
                    self.diagnose(agent.as_ref(), weight, phase_end, &keys)?;
                slots += rollout_slots;
                records.diagnostics.extend(rows);
            }
            if phase_end {
                if seed == 0 {
                    let (poses, posed_slots) = self.posed_greedy(agent.as_ref(), weight, &keys)?;
                    slots += posed_slots;
                    records.poses.extend(poses);
                }
                for &w_eval in &self.config.report.front_weights {
                    let outcome = self.evaluate_greedy(agent.as_ref(), w_eval)?;
                    slots += u64::from(outcome.slots);
                    let replays = if w_eval == weight && self.config.optimum.enabled {
                        let (replays, steps) = self.replay_greedy(agent.as_ref(), weight)?;
                        replay_physics_steps += steps;
                        Some(replays)
                    } else {
                        None
                    };
                    records.front.extend(keys.iter().map(|key| FrontRecord {
                        method,
                        scenario: key.scenario,
                        seed,
                        episode,
                        w_trained: weight,
                        w_eval,
                        power_w: outcome.power_w,
                        velocity_mps: outcome.velocity_mps,
                        f_p: outcome.f_p,
                        f_v: outcome.f_v,
                        return_u: outcome.return_u,
                        replays,
                    }));
                }
            }
            progress.inc(1);
        }
        let mut out = vec![SharedRecords {
            records,
            slots,
            replay_physics_steps,
        }];
        if end < self.config.episodes {
            let mut parts = self.split(&group, end);
            // Every fork gets its own copy; the last one takes the original.
            let last = parts.pop().map(|part| (part, learner.clone()));
            let branches: Vec<(Vec<usize>, Learner)> = parts
                .into_iter()
                .map(|part| (part, learner.clone()))
                .chain(last)
                .collect();
            let forks: Vec<Vec<SharedRecords>> = branches
                .into_par_iter()
                .map(|(part, learner)| self.run_node(method, seed, part, end, learner, progress))
                .collect::<Result<_>>()?;
            out.extend(forks.into_iter().flatten());
        }
        Ok(out)
    }

    /// Whether training episode `episode` is the last of a phase of `scenario` (the front is
    /// evaluated there).
    fn phase_ends_after(&self, scenario: &ScenarioConfig, episode: u32) -> bool {
        episode + 1 == self.config.episodes
            || scenario.schedule[1..]
                .iter()
                .any(|change| change.episode == episode + 1)
    }

    /// Whether a greedy evaluation follows training episode `episode` (`report.greedy_every`).
    fn greedy_due(&self, episode: u32) -> bool {
        let every = self.config.report.greedy_every;
        every > 0 && ((episode + 1).is_multiple_of(every) || episode + 1 == self.config.episodes)
    }

    /// One episode of `agent`'s greedy policy at weight `weight`, in a fresh environment, without
    /// exploration or learning: the environment is deterministic, so one episode measures the
    /// policy exactly, and the learner's own state and random stream are untouched.
    pub fn evaluate_greedy(&self, agent: &dyn Agent, weight: f64) -> Result<EpisodeOutcome> {
        let mut env = self.new_env()?;
        self.episode(&mut env, Policy::Greedy(agent), weight, None)
    }

    /// `agent`'s greedy policy at `weight` replayed from the ensemble of lifted starts at the
    /// optimum's reference step and at the shipped step, and the physics steps simulated.
    pub(crate) fn replay_greedy(
        &self,
        agent: &dyn Agent,
        weight: f64,
    ) -> Result<(crate::records::PolicyReplays, u64)> {
        let reference = super::optimum::reference_factory(&self.factory, &self.config.optimum)?;
        super::optimum::policy_replays(
            &self.factory,
            &reference,
            &|observation| agent.greedy_action(observation, weight),
            weight,
            self.config.report.oracle_starts,
        )
    }

    /// What `agent` believes at the start state against what its greedy policy earns there
    /// (docs/DESIGN.md, "Learner diagnostics"): the greedy policy is rolled out from rest past
    /// the goal for [`diagnostic_horizon`] slots, so the discounted return it earns is the value
    /// a learner estimates (the goal is no terminal state) to within 1e-3 / (1 - gamma). At a
    /// phase end the rows also hold that path, slot by slot, and a tabular learner's states.
    /// The rows are made once under each of `keys`. Also returns the slots rolled out.
    fn diagnose(
        &self,
        agent: &dyn Agent,
        weight: f64,
        phase_end: bool,
        keys: &[RecordKey],
    ) -> Result<(Vec<DiagnosticRecord>, u64)> {
        let Some(belief) = agent.belief(&self.new_env()?.reset(0)?, weight) else {
            return Ok((Vec::new(), 0));
        };
        let mut config = self.factory.env_config().clone();
        config.goal_distance_m = f64::MAX;
        config.max_slots = diagnostic_horizon(belief.discount);
        let mut env = LearningEnv::new(
            self.factory.model(),
            config,
            Arc::clone(self.factory.task()),
            weight,
        )?;
        let mut path = Vec::new();
        let (mut true_u, mut discount, mut slots) = (0.0, 1.0, 0u64);
        play_episode(
            &mut env,
            &mut Policy::Greedy(agent),
            0,
            None,
            |action, observation, step| {
                slots += 1;
                true_u += discount * step.reward_u;
                discount *= belief.discount;
                if phase_end {
                    path.push((action, observation.state, step.reward_u));
                }
            },
        )?;
        let states = if phase_end {
            agent.state_beliefs(weight)
        } else {
            Vec::new()
        };
        let mut rows = Vec::new();
        for &key in keys {
            let row = |kind, index| DiagnosticRecord::empty(key, weight, kind, index);
            rows.push(DiagnosticRecord {
                estimate_u: Some(belief.value_u),
                true_u: Some(true_u),
                q_gap_u: belief.q_gap_u,
                entropy_nats: belief.entropy_nats,
                ..row(DiagnosticKind::Estimate, 0)
            });
            rows.extend(
                path.iter()
                    .enumerate()
                    .map(|(slot, &(action, state, reward_u))| DiagnosticRecord {
                        action: Some(action as u32),
                        fuzzy_state: Some(state as u32),
                        reward_u: Some(reward_u),
                        ..row(DiagnosticKind::Path, slot as u32)
                    }),
            );
            rows.extend(
                states
                    .iter()
                    .enumerate()
                    .map(|(state, s)| DiagnosticRecord {
                        action: Some(s.greedy_action as u32),
                        visits: Some(s.visits),
                        estimate_u: Some(s.value_u),
                        bias_u: s.bias_u,
                        ..row(DiagnosticKind::State, state as u32)
                    }),
            );
        }
        Ok((rows, slots))
    }

    /// The poses of one greedy episode (as [`Experiment::evaluate_greedy`] plays it), for the
    /// animation of the policy at the end of a phase, and its slots.
    fn posed_greedy(
        &self,
        agent: &dyn Agent,
        weight: f64,
        keys: &[RecordKey],
    ) -> Result<(Vec<PoseRecord>, u64)> {
        let mut env = self.new_env()?;
        env.record_poses()?;
        let outcome = self.episode(&mut env, Policy::Greedy(agent), weight, None)?;
        let frames = env.take_poses();
        let poses = keys
            .iter()
            .flat_map(|key| {
                frames.iter().enumerate().flat_map(move |(frame, pose)| {
                    pose.iter()
                        .enumerate()
                        .map(move |(link, &[x_m, z_m])| PoseRecord {
                            method: key.method,
                            scenario: key.scenario,
                            episode: key.episode,
                            frame: frame as u32,
                            link: link as u32,
                            x_m,
                            z_m,
                        })
                })
            })
            .collect();
        Ok((poses, u64::from(outcome.slots)))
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

    /// One episode of `agent` from rest until the goal or the slot cap (Algorithm 1, lines 2-8).
    pub fn run_episode(
        &self,
        env: &mut LearningEnv,
        agent: &mut dyn Agent,
        rng: &mut ChaCha8Rng,
        weight: f64,
    ) -> Result<EpisodeOutcome> {
        self.episode(env, Policy::Learning(agent, rng), weight, None)
    }

    /// [`Experiment::run_episode`], adding the wall time spent in the environment (physics) and in
    /// the agent (acting and learning) to `times`. Only `bench` asks; an untimed episode reads no
    /// clock.
    pub(crate) fn run_episode_timed(
        &self,
        env: &mut LearningEnv,
        agent: &mut dyn Agent,
        rng: &mut ChaCha8Rng,
        weight: f64,
        times: &mut SlotTimes,
    ) -> Result<EpisodeOutcome> {
        self.episode(env, Policy::Learning(agent, rng), weight, Some(times))
    }

    fn episode(
        &self,
        env: &mut LearningEnv,
        mut policy: Policy<'_>,
        weight: f64,
        times: Option<&mut SlotTimes>,
    ) -> Result<EpisodeOutcome> {
        env.set_weight(weight)?;
        let mut sums = EpisodeSums::default();
        let last = play_episode(env, &mut policy, 0, times, |_, _, step| {
            sums.add(
                step.slot.power_w,
                step.slot.velocity_mps,
                step.slot.speed_eq10_mps,
                step.objectives,
                step.reward_u,
            );
        })?
        .slot;
        let n = sums.slots as f64;
        let slot_s = last.t_end_s / n;
        Ok(EpisodeOutcome {
            weight,
            slots: sums.slots,
            sim_time_s: last.t_end_s,
            power_w: sums.power / n,
            velocity_mps: sums.velocity / n,
            speed_eq10_mps: sums.speed_eq10 / n,
            energy_j: sums.power * slot_s,
            distance_m: last.progress_m,
            return_u: sums.return_u / n,
            f_p: sums.f_p / n,
            f_v: sums.f_v / n,
            terminated: last.terminated,
        })
    }
}

#[derive(Default)]
struct EpisodeSums {
    slots: u32,
    power: f64,
    velocity: f64,
    speed_eq10: f64,
    f_p: f64,
    f_v: f64,
    return_u: f64,
}

impl EpisodeSums {
    fn add(
        &mut self,
        power: f64,
        velocity: f64,
        speed_eq10: f64,
        objectives: [f64; 2],
        return_u: f64,
    ) {
        self.slots += 1;
        self.power += power;
        self.velocity += velocity;
        self.speed_eq10 += speed_eq10;
        self.f_p += objectives[0];
        self.f_v += objectives[1];
        self.return_u += return_u;
    }
}

/// The seed of a learner's random stream, from (experiment seed, method, seed) only (SplitMix64
/// finaliser over the three, with the method's name hashed by FNV-1a). FI-MORL-S draws FI-MORL's
/// stream: the same initial tables and exploration draws, so the two differ by their bootstrap
/// alone (a paired comparison).
pub(crate) fn task_seed(experiment_seed: u64, method: Method, seed: u32) -> u64 {
    let stream = match method {
        Method::FiMorlS => Method::FiMorl,
        other => other,
    };
    let name_hash = crate::math::fnv1a(stream.name().as_bytes());
    [name_hash, u64::from(seed)]
        .iter()
        .fold(splitmix(experiment_seed), |acc, v| splitmix(acc ^ v))
}

/// Slots of a diagnostic rollout: the first `H` with `gamma^H <= 1e-3`, so the return beyond it is
/// at most `1e-3 / (1 - gamma)` (U is at most 1 per slot); at most 1000.
///
/// ```
/// use snakegait::experiment::runner::diagnostic_horizon;
/// assert_eq!(diagnostic_horizon(0.9), 66);
/// assert_eq!(diagnostic_horizon(0.0), 1);
/// ```
#[must_use]
pub fn diagnostic_horizon(gamma: f64) -> usize {
    if gamma <= 0.0 {
        return 1;
    }
    let slots = (1e-3f64.ln() / gamma.ln()).ceil();
    if slots.is_finite() {
        (slots as usize).clamp(1, 1000)
    } else {
        1000
    }
}

fn splitmix(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}
