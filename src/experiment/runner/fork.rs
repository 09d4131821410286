//! The task tree: a learner through its scenario group's shared episodes, forked where the
//! schedules diverge (docs/DESIGN.md, "Forking").

use super::Experiment;
use crate::agents::Agent;
use crate::env::LearningEnv;
use crate::error::Result;
use crate::experiment::config::ScenarioConfig;
use crate::records::{EpisodeOutcome, EpisodeRecord, FrontRecord, Method, RecordKey, RunRecords};
use indicatif::ProgressBar;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// A learner's whole mutable state; cloning it forks the run.
#[derive(Clone)]
pub(super) struct Learner {
    pub(super) env: LearningEnv,
    pub(super) agent: Box<dyn Agent>,
    pub(super) rng: ChaCha8Rng,
}

/// Records computed once for a set of scenarios that share them (each record once per scenario).
pub(super) struct SharedRecords {
    pub(super) records: RunRecords,
    /// Slots simulated for these records at the shipped step, once however many scenarios
    /// share them.
    pub(super) slots: u64,
    /// Physics steps of the phase ends' replays at the reference and the shipped step, which
    /// `slots` does not count.
    pub(super) replay_physics_steps: u64,
}

impl Experiment<'_> {
    /// First episode at or after `start` where the group's weights disagree, or the episode count.
    pub(super) fn shared_until(&self, group: &[usize], start: u32) -> u32 {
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
    pub(super) fn split(&self, group: &[usize], episode: u32) -> Vec<Vec<usize>> {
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
    pub(super) fn tree_episodes(&self, group: &[usize], start: u32) -> u64 {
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

    /// Runs the group's shared episodes from `start`, then forks into the groups that diverge.
    pub(super) fn run_node(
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
    pub(super) fn phase_ends_after(&self, scenario: &ScenarioConfig, episode: u32) -> bool {
        episode + 1 == self.config.episodes
            || scenario.schedule[1..]
                .iter()
                .any(|change| change.episode == episode + 1)
    }

    /// Whether a greedy evaluation follows training episode `episode` (`report.greedy_every`).
    pub(super) fn greedy_due(&self, episode: u32) -> bool {
        let every = self.config.report.greedy_every;
        every > 0 && ((episode + 1).is_multiple_of(every) || episode + 1 == self.config.episodes)
    }
}
