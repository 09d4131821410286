//! Episodes and evaluations: training and greedy episodes through the one episode loop, the
//! phase ends' replays, the posed episode and the learner diagnostics.

use super::Experiment;
use crate::agents::episode::{play_episode, Policy, SlotTimes};
use crate::agents::Agent;
use crate::env::LearningEnv;
use crate::error::Result;
use crate::records::{DiagnosticKind, DiagnosticRecord, EpisodeOutcome, PoseRecord, RecordKey};
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

impl Experiment<'_> {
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
        let reference =
            crate::experiment::optimum::reference_factory(&self.factory, &self.config.optimum)?;
        crate::experiment::optimum::policy_replays(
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
    pub(super) fn diagnose(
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
    pub(super) fn posed_greedy(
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

    pub(super) fn episode(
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
