//! The optimum (docs/DESIGN.md, "The optimum"): the best greedy-episode return from rest that a
//! search over open-loop action sequences finds in a run's own environment and calibration, the
//! yardstick above the oracle's best constant action.
//!
//! The search is a beam search with MuJoCo state snapshots: a node holds its environment (an
//! `mjData` copied with `mj_copyData` when the node is expanded), so no prefix is ever simulated
//! twice; the children of a depth are simulated in parallel (rayon) and collected in a fixed
//! order, so the result does not depend on the thread count. The best sequence found is then
//! improved one slot at a time (change one slot's action, re-simulate the suffix from the snapshot
//! at that slot, keep the best improvement) until no change improves it. Every constant action is
//! a candidate too, so the optimum is never below the oracle.
//!
//! A yardstick must hold on the robot, not only at the shipped step: every candidate is replayed
//! at the reference step of `snakegait converge` from the ensemble of lifted starts
//! (`report.oracle_starts`), and the optimum is the candidate with the best reference ensemble
//! mean. At the schedules' weights the search also runs at the reference step itself, because a
//! sequence tuned at the shipped step can rely on its integration error (docs/RESULTS.md, "The
//! optimum").
//!
//! A sequence is open loop: slot `k` plays its `k`-th action, and a sequence that ends before the
//! episode does holds its last action (so a one-action sequence is that constant action).

use super::EnvFactory;
use crate::env::{EnvConfig, LearningEnv, Observation};
use crate::error::Result;
use crate::math::Ensemble;
use crate::records::{OptimumPolicy, OptimumRecord, OptimumSource, PolicyReplays};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// `[optimum]`: the search's sizes (README, "`[optimum]`").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OptimumConfig {
    /// Whether a run computes the optimum (tests of files and processes turn it off).
    pub enabled: bool,
    /// Sequences kept at each depth of the shipped-step beam search.
    pub beam_width: usize,
    /// Sequences kept at each depth of the reference-step beam search (schedule weights only).
    pub reference_beam_width: usize,
    /// Most passes of the one-slot improvement of the shipped-step search's best sequence.
    pub improve_passes: usize,
    /// Most passes of the one-slot improvement of the reference-step search's best sequence
    /// (each costs the shipped step's passes times the steps per slot's ratio).
    pub reference_improve_passes: usize,
    /// Best finished sequences of each search replayed at the reference step (besides the
    /// improved one and the constant actions).
    pub finalists: usize,
    /// Most passes of the coordinate ascent over fuzzy-state policies at each schedule weight
    /// (0: no fuzzy-state search).
    pub table_passes: usize,
    /// Longest sequence searched, slots: a sequence whose episode has not ended by then is not a
    /// candidate.
    pub max_slots: usize,
    /// Slots of the long-horizon search without the goal (schedule weights only): tells a better
    /// gait from a better start.
    pub long_horizon_slots: usize,
    /// The reference physics timestep, seconds (the finest setting of `snakegait converge`).
    pub reference_timestep_s: f64,
    /// A results folder whose optimum the run takes instead of searching (`super::borrow`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub from: Option<std::path::PathBuf>,
}

impl Default for OptimumConfig {
    fn default() -> Self {
        OptimumConfig {
            enabled: true,
            beam_width: 40,
            reference_beam_width: 10,
            improve_passes: 20,
            reference_improve_passes: 3,
            finalists: 4,
            table_passes: 20,
            max_slots: 200,
            long_horizon_slots: 60,
            reference_timestep_s: 0.000_25,
            from: None,
        }
    }
}

impl OptimumConfig {
    /// Whether `other`'s sequence searches are this config's (the fuzzy-state search aside), so
    /// that their records can be taken over.
    #[must_use]
    pub fn same_sequence_search(&self, other: &OptimumConfig) -> bool {
        *self
            == OptimumConfig {
                table_passes: self.table_passes,
                ..other.clone()
            }
    }
}

/// Largest beam width accepted (memory: one `mjData` per child, width x actions at a time).
const MAX_BEAM_WIDTH: usize = 4096;

impl OptimumConfig {
    /// Every size in its bounds; an error names the `optimum.` key and the value.
    pub fn validate(&self) -> Result<()> {
        for (key, value, range) in [
            ("optimum.beam_width", self.beam_width, 1..=MAX_BEAM_WIDTH),
            (
                "optimum.reference_beam_width",
                self.reference_beam_width,
                1..=MAX_BEAM_WIDTH,
            ),
            ("optimum.improve_passes", self.improve_passes, 0..=10_000),
            (
                "optimum.reference_improve_passes",
                self.reference_improve_passes,
                0..=10_000,
            ),
            ("optimum.finalists", self.finalists, 1..=64),
            ("optimum.table_passes", self.table_passes, 0..=10_000),
            ("optimum.max_slots", self.max_slots, 1..=10_000),
            (
                "optimum.long_horizon_slots",
                self.long_horizon_slots,
                1..=10_000,
            ),
        ] {
            if !range.contains(&value) {
                return Err(crate::invalid!(
                    key,
                    value,
                    "must be in {}..={}",
                    range.start(),
                    range.end()
                ));
            }
        }
        if let Some(folder) = self.from.as_ref().filter(|_| !self.enabled) {
            return Err(crate::invalid!(
                "optimum.from",
                format!("{:?}", folder.display()),
                "a borrowed optimum needs optimum.enabled = true"
            ));
        }
        let dt = self.reference_timestep_s;
        if !(dt.is_finite()
            && (crate::mujoco::MIN_TIMESTEP_S..=crate::mujoco::MAX_TIMESTEP_S).contains(&dt))
        {
            return Err(crate::invalid!(
                "optimum.reference_timestep_s",
                dt,
                "must be between {} and {} s",
                crate::mujoco::MIN_TIMESTEP_S,
                crate::mujoco::MAX_TIMESTEP_S
            ));
        }
        Ok(())
    }
}

/// Sums over an episode's slots of what its record averages.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Sums {
    u: f64,
    f_p: f64,
    f_v: f64,
    power_w: f64,
    velocity_mps: f64,
}

impl Sums {
    fn add(&mut self, step: &crate::env::Step, velocity: crate::env::VelocityMeasure) {
        self.u += step.reward_u;
        self.f_p += step.objectives[0];
        self.f_v += step.objectives[1];
        self.power_w += step.slot.power_w;
        self.velocity_mps += step.slot.objective_velocity_mps(velocity);
    }
}

/// A sequence and its episode (or the part played so far) from start 0.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Scored {
    /// Action indices, one per slot played.
    pub actions: Vec<usize>,
    sums: Sums,
    /// The episode has ended (goal or slot cap).
    pub done: bool,
}

impl Scored {
    /// Mean U over the slots played: the episode's `return_u` once it is done.
    pub(crate) fn return_u(&self) -> f64 {
        self.sums.u / self.actions.len().max(1) as f64
    }

    /// Best first; equal returns by action sequence, so the order never depends on scheduling.
    fn rank(a: &Scored, b: &Scored) -> std::cmp::Ordering {
        b.return_u()
            .total_cmp(&a.return_u())
            .then_with(|| a.actions.cmp(&b.actions))
    }
}

/// A search node: a sequence, the environment it left (its snapshot) and the observation there.
#[derive(Clone)]
struct Node {
    env: LearningEnv,
    observation: Observation,
    scored: Scored,
}

impl Node {
    fn root(factory: &EnvFactory, weight: f64) -> Result<Node> {
        Node::at_start(factory, weight, 0)
    }

    /// The node at rest at lifted start `start` of the ensemble.
    fn at_start(factory: &EnvFactory, weight: f64, start: u32) -> Result<Node> {
        let mut env = factory.env(weight)?;
        let observation = env.reset(start)?;
        Ok(Node {
            env,
            observation,
            scored: Scored {
                actions: Vec::new(),
                sums: Sums::default(),
                done: false,
            },
        })
    }

    /// The node after one more slot of each of `actions` actions, in action order: copies of
    /// this node's state, the last one this node itself.
    fn children(self, actions: usize, factory: &EnvFactory) -> Result<Vec<Node>> {
        let mut out = Vec::with_capacity(actions);
        for action in 0..actions.saturating_sub(1) {
            let mut next = self.clone();
            next.play(action, factory)?;
            out.push(next);
        }
        let mut last = self;
        last.play(actions - 1, factory)?;
        out.push(last);
        Ok(out)
    }

    fn play(&mut self, action: usize, factory: &EnvFactory) -> Result<()> {
        let step = self.env.step(action)?;
        self.scored.sums.add(&step, factory.task().velocity);
        self.scored.actions.push(action);
        self.scored.done = step.done();
        self.observation = step.observation;
        Ok(())
    }

    /// Plays `policy` (closed loop: an action for each observation) until the episode ends or
    /// the node holds `max_slots` slots.
    fn play_policy(
        &mut self,
        policy: &dyn Fn(&Observation) -> usize,
        max_slots: usize,
        factory: &EnvFactory,
    ) -> Result<()> {
        while !self.scored.done && self.scored.actions.len() < max_slots {
            let action = policy(&self.observation);
            self.play(action, factory)?;
        }
        Ok(())
    }

    /// Plays `actions` after this node's own, then holds the last one, until the episode ends or
    /// the node holds `max_slots` slots.
    fn play_out(
        &mut self,
        actions: &[usize],
        max_slots: usize,
        factory: &EnvFactory,
    ) -> Result<()> {
        let hold = actions.last().or(self.scored.actions.last()).copied();
        let mut next = actions.iter().copied();
        while !self.scored.done && self.scored.actions.len() < max_slots {
            let Some(action) = next.next().or(hold) else {
                break;
            };
            self.play(action, factory)?;
        }
        Ok(())
    }
}

/// What a search found and what it cost.
pub(crate) struct SearchResult {
    /// Finished sequences, best first.
    pub finished: Vec<Scored>,
    /// Slots simulated.
    pub slots: u64,
}

/// Beam search from rest at `weight`: at each depth every kept sequence is extended by every
/// action, finished episodes are set aside, and the `width` best unfinished ones (by mean U so
/// far) are kept, until none is left or sequences reach `max_slots`.
pub(crate) fn beam_search(
    factory: &EnvFactory,
    weight: f64,
    width: usize,
    max_slots: usize,
) -> Result<SearchResult> {
    let actions = factory.task().actions_deg.len();
    let mut beam = vec![Node::root(factory, weight)?];
    let mut finished = Vec::new();
    let mut slots = 0u64;
    for _ in 0..max_slots {
        if beam.is_empty() {
            break;
        }
        // Each node moves into its own task (an `mjData` is `Send`, not `Sync`); the children
        // come back in (node, action) order whatever the thread count.
        let children: Vec<Node> = beam
            .into_par_iter()
            .map(|node| node.children(actions, factory))
            .collect::<Result<Vec<_>>>()?
            .into_iter()
            .flatten()
            .collect();
        slots += children.len() as u64;
        let (done, mut open): (Vec<Node>, Vec<Node>) =
            children.into_iter().partition(|n| n.scored.done);
        finished.extend(done.into_iter().map(|n| n.scored));
        open.sort_by(|a, b| Scored::rank(&a.scored, &b.scored));
        open.truncate(width);
        beam = open;
    }
    finished.sort_by(Scored::rank);
    Ok(SearchResult { finished, slots })
}

/// One-slot improvement of `start` at `weight`: each pass tries every other action at every slot
/// (the suffix re-simulated from the snapshot at that slot, then the old suffix, then its last
/// action held) and keeps the best strict improvement; stops when a pass finds none or after
/// `passes` passes. Returns the improved sequence and the slots simulated.
pub(crate) fn improve(
    factory: &EnvFactory,
    weight: f64,
    start: &Scored,
    passes: usize,
    max_slots: usize,
) -> Result<(Scored, u64)> {
    let actions = factory.task().actions_deg.len();
    let mut best = start.clone();
    let mut slots = 0u64;
    for _ in 0..passes {
        let mut node = Node::root(factory, weight)?;
        let mut snapshots = Vec::with_capacity(best.actions.len());
        for &action in &best.actions {
            snapshots.push(node.clone());
            node.play(action, factory)?;
        }
        slots += best.actions.len() as u64;
        let current = &best.actions;
        let tried: Vec<Scored> = snapshots
            .into_par_iter()
            .enumerate()
            .map(|(i, snapshot)| {
                (0..actions)
                    .filter(|&a| a != current[i])
                    .map(|a| {
                        let mut node = snapshot.clone();
                        node.play(a, factory)?;
                        node.play_out(&current[i + 1..], max_slots, factory)?;
                        Ok(node.scored)
                    })
                    .collect::<Result<Vec<_>>>()
            })
            .collect::<Result<Vec<_>>>()?
            .into_iter()
            .flatten()
            .collect();
        // each tried sequence re-simulated its slots from the changed one on
        slots += tried
            .iter()
            .map(|s| (s.actions.len() - first_change(current, &s.actions)) as u64)
            .sum::<u64>();
        let Some(better) = tried
            .into_iter()
            .filter(|s| s.done && s.return_u() > best.return_u() + IMPROVEMENT_EPS)
            .min_by(Scored::rank)
        else {
            break;
        };
        best = better;
    }
    Ok((best, slots))
}

/// Coordinate ascent over deterministic fuzzy-state policies (tables state -> action) at
/// `weight`, from rest: each pass tries every other action in every state the current table's
/// episode visits (its episode re-simulated from the snapshot at that state's first visit, which
/// is where the change first matters) and keeps the best strict improvement; stops when a pass
/// finds none or after `passes` passes. Returns the table, its episode and the slots simulated.
pub(crate) fn ascend_table(
    factory: &EnvFactory,
    weight: f64,
    start: Vec<usize>,
    passes: usize,
    max_slots: usize,
) -> Result<(Vec<usize>, Scored, u64)> {
    let actions = factory.task().actions_deg.len();
    let mut table = start;
    let mut root = Node::root(factory, weight)?;
    root.play_policy(&|o| table[o.state], max_slots, factory)?;
    let mut best = root.scored;
    let mut slots = best.actions.len() as u64;
    for _ in 0..passes {
        let mut node = Node::root(factory, weight)?;
        let mut first_visits = Vec::new();
        let mut seen = vec![false; factory.spaces().states];
        while !node.scored.done && node.scored.actions.len() < max_slots {
            let state = node.observation.state;
            if !std::mem::replace(&mut seen[state], true) {
                first_visits.push(node.clone());
            }
            node.play(table[state], factory)?;
        }
        slots += node.scored.actions.len() as u64;
        let current = &table;
        let tried: Vec<(Vec<usize>, Scored, u64)> = first_visits
            .into_par_iter()
            .map(|snapshot| {
                let state = snapshot.observation.state;
                let played = snapshot.scored.actions.len();
                (0..actions)
                    .filter(|&a| a != current[state])
                    .map(|a| {
                        let mut changed = current.clone();
                        changed[state] = a;
                        let mut node = snapshot.clone();
                        node.play_policy(&|o| changed[o.state], max_slots, factory)?;
                        let cost = (node.scored.actions.len() - played) as u64;
                        Ok((changed, node.scored, cost))
                    })
                    .collect::<Result<Vec<_>>>()
            })
            .collect::<Result<Vec<_>>>()?
            .into_iter()
            .flatten()
            .collect();
        slots += tried.iter().map(|t| t.2).sum::<u64>();
        // the first of equally good changes, in (first visit, action) order
        let Some((better_table, better, _)) = tried
            .into_iter()
            .filter(|(_, s, _)| s.done && s.return_u() > best.return_u() + IMPROVEMENT_EPS)
            .min_by(|a, b| b.1.return_u().total_cmp(&a.1.return_u()))
        else {
            break;
        };
        table = better_table;
        best = better;
    }
    Ok((table, best, slots))
}

/// The fuzzy-state table that plays `actions` from rest: each state takes the action of the
/// slot where the sequence's episode first visits it, every other state the last action. A
/// sequence found at another step may outlast its episode here; its slots after the episode's
/// end are not visited.
fn table_of_sequence(factory: &EnvFactory, weight: f64, actions: &[usize]) -> Result<Vec<usize>> {
    let last = *actions.last().expect("a sequence has an action");
    let mut table = vec![None; factory.spaces().states];
    let mut node = Node::root(factory, weight)?;
    for &action in actions {
        if node.scored.done {
            break;
        }
        table[node.observation.state].get_or_insert(action);
        node.play(action, factory)?;
    }
    Ok(table.into_iter().map(|a| a.unwrap_or(last)).collect())
}

/// The first slot where two sequences differ.
fn first_change(a: &[usize], b: &[usize]) -> usize {
    a.iter().zip(b).take_while(|(x, y)| x == y).count()
}

/// Smallest gain the improvement keeps (below it, a change is rounding).
const IMPROVEMENT_EPS: f64 = 1e-12;

/// A sequence's episodes from starts `0..starts` (lifted by k x 0.1 um), each played open loop
/// and held to the episode's end: per start, the slot means of power, objective velocity, f_p
/// and f_v. None of it depends on the weight (an episode's mean U is the scalarised mean of its
/// objectives, eq. 22 being linear), so one replay serves every weight.
pub(crate) struct Replay {
    /// `[power_w, velocity_mps, f_p, f_v]` means of each start's episode.
    pub episodes: Vec<[f64; 4]>,
    /// Slots simulated.
    pub slots: u64,
}

impl Replay {
    /// Each start's `return_u` at `weight`.
    pub(crate) fn returns(&self, weight: f64) -> Vec<f64> {
        self.episodes
            .iter()
            .map(|e| crate::env::scalarize(weight, [e[2], e[3]]))
            .collect()
    }

    /// Means over the starts of `[power_w, velocity_mps, f_p, f_v]`.
    pub(crate) fn means(&self) -> [f64; 4] {
        let n = self.episodes.len() as f64;
        let mut means = [0.0; 4];
        for e in &self.episodes {
            for (mean, value) in means.iter_mut().zip(e) {
                *mean += value / n;
            }
        }
        means
    }
}

impl Replay {
    /// The replay made of `episodes`, one per start.
    fn of(episodes: &[Scored]) -> Replay {
        Replay {
            episodes: episodes
                .iter()
                .map(|e| {
                    let n = e.actions.len() as f64;
                    [e.sums.power_w, e.sums.velocity_mps, e.sums.f_p, e.sums.f_v].map(|sum| sum / n)
                })
                .collect(),
            slots: episodes.iter().map(|e| e.actions.len() as u64).sum(),
        }
    }
}

/// One episode from lifted start `start`, `policy` choosing each slot's action from the slot
/// index and the observation, until the episode ends.
fn episode_from(
    factory: &EnvFactory,
    start: u32,
    policy: &dyn Fn(usize, &Observation) -> usize,
) -> Result<Scored> {
    // the weight only scales U, which a replay does not keep
    let mut node = Node::at_start(factory, 0.5, start)?;
    while !node.scored.done {
        let action = policy(node.scored.actions.len(), &node.observation);
        node.play(action, factory)?;
    }
    Ok(node.scored)
}

/// Replays `actions` open loop (the last held) from `starts` lifted starts in `factory`'s
/// environment.
pub(crate) fn replay(factory: &EnvFactory, actions: &[usize], starts: u32) -> Result<Replay> {
    let hold = *actions.last().expect("a sequence has an action");
    let episodes: Vec<Scored> = (0..starts)
        .into_par_iter()
        .map(|start| {
            episode_from(factory, start, &|k, _| {
                actions.get(k).copied().unwrap_or(hold)
            })
        })
        .collect::<Result<_>>()?;
    Ok(Replay::of(&episodes))
}

/// Replays the fuzzy-state policy `table` (state -> action) from `starts` lifted starts.
pub(crate) fn replay_table(factory: &EnvFactory, table: &[usize], starts: u32) -> Result<Replay> {
    let episodes: Vec<Scored> = (0..starts)
        .into_par_iter()
        .map(|start| episode_from(factory, start, &|_, o| table[o.state]))
        .collect::<Result<_>>()?;
    Ok(Replay::of(&episodes))
}

/// Replays a closed-loop `policy` from `starts` lifted starts, one start after another (a
/// learner is not shared between threads).
pub(crate) fn replay_policy(
    factory: &EnvFactory,
    policy: &dyn Fn(&Observation) -> usize,
    starts: u32,
) -> Result<Replay> {
    let episodes: Vec<Scored> = (0..starts)
        .map(|start| episode_from(factory, start, &|_, o| policy(o)))
        .collect::<Result<_>>()?;
    Ok(Replay::of(&episodes))
}

/// `policy` at `weight` from `starts` lifted starts in `shipped` and `reference`, and the
/// physics steps simulated.
pub(crate) fn policy_replays(
    shipped: &EnvFactory,
    reference: &EnvFactory,
    policy: &dyn Fn(&Observation) -> usize,
    weight: f64,
    starts: u32,
) -> Result<(PolicyReplays, u64)> {
    let mut steps = 0;
    let mut ensemble = |factory: &EnvFactory| -> Result<Ensemble> {
        let replayed = replay_policy(factory, policy, starts)?;
        steps += replayed.slots * factory.env(weight)?.physics_steps_per_slot() as u64;
        Ok(Ensemble::of(&replayed.returns(weight)))
    };
    let (at_reference, at_shipped) = (ensemble(reference)?, ensemble(shipped)?);
    let replays = PolicyReplays {
        reference_return_u: at_reference.mean,
        reference_return_u_ci_low: at_reference.ci_low,
        reference_return_u_ci_high: at_reference.ci_high,
        ensemble_return_u: at_shipped.mean,
        ensemble_return_u_ci_low: at_shipped.ci_low,
        ensemble_return_u_ci_high: at_shipped.ci_high,
    };
    Ok((replays, steps))
}

/// The reference-step twin of `shipped` (`optimum.reference_timestep_s`, the same integrator).
pub(crate) fn reference_factory(
    shipped: &EnvFactory,
    settings: &OptimumConfig,
) -> Result<EnvFactory> {
    let model = shipped.model();
    let reference_model =
        model.with_integration(settings.reference_timestep_s, model.integrator())?;
    shipped.with_physics(reference_model, shipped.env_config().clone())
}

/// The two episode ends a yardstick is computed for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum Horizon {
    /// From rest to the goal (or the slot cap): the greedy episode the learners are judged on.
    Goal,
    /// A fixed number of slots without the goal.
    Long(usize),
}

/// Replays by (horizon, at the reference step, sequence).
type ReplayCache = HashMap<(Horizon, bool, Vec<usize>), Arc<Replay>>;

/// One candidate sequence with where it came from.
struct Candidate {
    actions: Vec<usize>,
    source: OptimumSource,
}

/// Everything the optimum of one configuration needs: the environments at the shipped and the
/// reference step, the settings and the ensemble size.
pub(crate) struct Search<'a> {
    /// The run's environment (shipped step).
    pub shipped: &'a EnvFactory,
    /// The same environment at the reference step.
    pub reference: EnvFactory,
    /// `[optimum]`.
    pub settings: &'a OptimumConfig,
    /// Lifted starts of every replay ensemble.
    pub starts: u32,
    /// The reference step is the shipped one (its replays are the shipped step's).
    same_physics: bool,
    /// Replays by (horizon, at the reference step, sequence), shared by every weight.
    replays: Mutex<ReplayCache>,
}

impl<'a> Search<'a> {
    /// The search for `shipped`'s environment, with its reference-step twin.
    pub(crate) fn new(
        shipped: &'a EnvFactory,
        settings: &'a OptimumConfig,
        starts: u32,
    ) -> Result<Search<'a>> {
        let reference = reference_factory(shipped, settings)?;
        Ok(Search {
            same_physics: reference.model().timestep() == shipped.model().timestep(),
            reference,
            shipped,
            settings,
            starts,
            replays: Mutex::new(HashMap::new()),
        })
    }

    /// The replay of `actions` in `factory` (the `reference` step or not) at `horizon`, and the
    /// physics steps it cost (0 when an earlier weight already replayed it).
    fn replay(
        &self,
        factory: &EnvFactory,
        horizon: Horizon,
        reference: bool,
        actions: &[usize],
    ) -> Result<(Arc<Replay>, u64)> {
        let key = (horizon, reference && !self.same_physics, actions.to_vec());
        if let Some(found) = self.lock_replays().get(&key) {
            return Ok((Arc::clone(found), 0));
        }
        let replayed = Arc::new(replay(factory, actions, self.starts)?);
        let steps = replayed.slots * factory.env(0.5)?.physics_steps_per_slot() as u64;
        self.lock_replays().insert(key, Arc::clone(&replayed));
        Ok((replayed, steps))
    }

    fn lock_replays(&self) -> std::sync::MutexGuard<'_, ReplayCache> {
        // a panic while holding the lock leaves a consistent map: entries are inserted whole
        self.replays
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// The optimum at every weight of `weights` (to the goal) and the long-horizon optimum at
    /// every weight of `schedule_weights`, where the reference step is searched too; ordered by
    /// horizon (goal first), then weight.
    /// `done` sees each record as soon as it is computed, with its wall time in seconds (`None`
    /// for a record of `known`).
    /// A record of `known` with the same policy, horizon and weight is taken as it is.
    pub(crate) fn run(
        &self,
        weights: &[f64],
        schedule_weights: &[f64],
        known: &[OptimumRecord],
        done: &dyn Fn(&OptimumRecord, Option<f64>),
    ) -> Result<Vec<OptimumRecord>> {
        let known_as = |policy: OptimumPolicy, horizon: Horizon, weight: f64| {
            let horizon = match horizon {
                Horizon::Goal => crate::records::OptimumHorizon::Goal,
                Horizon::Long(_) => crate::records::OptimumHorizon::Long,
            };
            known
                .iter()
                .find(|r| r.policy == policy && r.horizon == horizon && r.weight == weight)
                .cloned()
        };
        let long = Horizon::Long(self.settings.long_horizon_slots);
        let jobs = (weights
            .iter()
            .map(|&w| (w, Horizon::Goal, schedule_weights.contains(&w))))
        .chain(schedule_weights.iter().map(|&w| (w, long, false)));
        let mut out = Vec::new();
        for (weight, horizon, search_reference) in jobs {
            let started = std::time::Instant::now();
            let (mut record, wall_s) = match known_as(OptimumPolicy::Sequence, horizon, weight) {
                Some(record) => (record, None),
                None => {
                    let record = self.at(weight, horizon, search_reference)?;
                    (record, Some(started.elapsed().as_secs_f64()))
                }
            };
            // a kept row of a folder written before the animation existed gets its poses too
            if horizon == Horizon::Goal && record.poses.is_empty() {
                record.poses = self.posed(&self.action_indices(&record.actions_deg))?;
            }
            done(&record, wall_s);
            out.push(record);
        }
        if self.settings.table_passes > 0 {
            for &weight in schedule_weights {
                let started = std::time::Instant::now();
                let sequence = crate::records::optimum_at(&out, weight)
                    .map(|r| self.action_indices(&r.actions_deg))
                    .expect("every schedule weight's optimum is searched first");
                let (record, wall_s) =
                    match known_as(OptimumPolicy::FuzzyTable, Horizon::Goal, weight) {
                        Some(record) => (record, None),
                        None => {
                            let record = self.table_at(weight, &sequence)?;
                            (record, Some(started.elapsed().as_secs_f64()))
                        }
                    };
                done(&record, wall_s);
                out.push(record);
            }
        }
        Ok(out)
    }

    /// The links' poses after every control step (the start pose first) of `actions` played
    /// open loop from rest, start 0, at the shipped step: the optimum's gait animation. Its one
    /// episode is not counted in `physics_steps` (a search simulates about 10^5 times more).
    fn posed(&self, actions: &[usize]) -> Result<Vec<Vec<[f64; 2]>>> {
        let mut node = Node::root(self.shipped, 0.5)?;
        node.env.record_poses()?;
        node.play_out(actions, usize::MAX, self.shipped)?;
        Ok(node.env.take_poses().iter().map(|p| p.to_vec()).collect())
    }

    /// Action indices of frequencies the task's actions hold.
    fn action_indices(&self, frequencies_deg: &[f64]) -> Vec<usize> {
        let actions = &self.shipped.task().actions_deg;
        frequencies_deg
            .iter()
            .map(|f| {
                actions
                    .iter()
                    .position(|a| a == f)
                    .expect("a searched sequence plays the task's actions")
            })
            .collect()
    }

    /// The environments of `horizon`: shipped and reference.
    fn environments(&self, horizon: Horizon) -> Result<(EnvFactory, EnvFactory)> {
        let end = |factory: &EnvFactory| match horizon {
            Horizon::Goal => Ok(factory.clone()),
            Horizon::Long(slots) => factory.with_physics(
                factory.model().clone(),
                EnvConfig {
                    max_slots: slots,
                    goal_distance_m: f64::MAX,
                    ..factory.env_config().clone()
                },
            ),
        };
        Ok((end(self.shipped)?, end(&self.reference)?))
    }

    /// The best sequences of one search at one step: its finalists and its best improved.
    fn search(
        &self,
        factory: &EnvFactory,
        weight: f64,
        (width, passes): (usize, usize),
        max_slots: usize,
        sources: [OptimumSource; 2],
    ) -> Result<(Vec<Candidate>, u64)> {
        let found = beam_search(factory, weight, width, max_slots)?;
        let mut slots = found.slots;
        let mut out: Vec<Candidate> = found
            .finished
            .iter()
            .take(self.settings.finalists)
            .map(|s| Candidate {
                actions: s.actions.clone(),
                source: sources[0],
            })
            .collect();
        if let Some(best) = found.finished.first() {
            let (improved, cost) = improve(factory, weight, best, passes, max_slots)?;
            slots += cost;
            if improved.actions != best.actions {
                out.insert(
                    0,
                    Candidate {
                        actions: improved.actions,
                        source: sources[1],
                    },
                );
            }
        }
        Ok((out, slots))
    }

    /// The optimum at one weight and horizon.
    fn at(&self, weight: f64, horizon: Horizon, search_reference: bool) -> Result<OptimumRecord> {
        let (shipped, reference) = self.environments(horizon)?;
        let max_slots = match horizon {
            Horizon::Goal => self.settings.max_slots,
            Horizon::Long(slots) => slots,
        };
        let per_slot =
            |f: &EnvFactory| -> Result<u64> { Ok(f.env(weight)?.physics_steps_per_slot() as u64) };
        let (shipped_steps, reference_steps) = (per_slot(&shipped)?, per_slot(&reference)?);
        let mut physics_steps = 0;
        let mut candidates: Vec<Candidate> = (0..shipped.task().actions_deg.len())
            .map(|a| Candidate {
                actions: vec![a],
                source: OptimumSource::Constant,
            })
            .collect();
        let (found, slots) = self.search(
            &shipped,
            weight,
            (self.settings.beam_width, self.settings.improve_passes),
            max_slots,
            [OptimumSource::Beam, OptimumSource::BeamImproved],
        )?;
        physics_steps += slots * shipped_steps;
        candidates.extend(found);
        if search_reference && !self.same_physics {
            let (found, slots) = self.search(
                &reference,
                weight,
                (
                    self.settings.reference_beam_width,
                    self.settings.reference_improve_passes,
                ),
                max_slots,
                [
                    OptimumSource::ReferenceBeam,
                    OptimumSource::ReferenceBeamImproved,
                ],
            )?;
            physics_steps += slots * reference_steps;
            candidates.extend(found);
        }
        let mut seen = std::collections::HashSet::new();
        candidates.retain(|c| seen.insert(c.actions.clone()));
        let mut replays = Vec::with_capacity(candidates.len());
        for candidate in &candidates {
            let (at_reference, cost_reference) =
                self.replay(&reference, horizon, true, &candidate.actions)?;
            let (at_shipped, cost_shipped) =
                self.replay(&shipped, horizon, false, &candidate.actions)?;
            physics_steps += cost_reference + cost_shipped;
            replays.push((at_reference, at_shipped));
        }
        let mean = |r: &Replay| Ensemble::of(&r.returns(weight)).mean;
        let best_of = |keep: &dyn Fn(&Candidate) -> bool| {
            (0..candidates.len())
                .filter(|&i| keep(&candidates[i]))
                .max_by(|&a, &b| {
                    mean(&replays[a].0)
                        .total_cmp(&mean(&replays[b].0))
                        .then(b.cmp(&a))
                })
                .expect("every constant action is a candidate")
        };
        let best = best_of(&|_| true);
        let constant = best_of(&|c| c.source == OptimumSource::Constant);
        let (at_reference, at_shipped) = &replays[best];
        Ok(self.record(
            Found {
                policy: OptimumPolicy::Sequence,
                horizon,
                weight,
                source: candidates[best].source,
                at_reference,
                at_shipped,
                actions: &candidates[best].actions,
                table: &[],
                best_constant: (mean(&replays[constant].0), candidates[constant].actions[0]),
            },
            physics_steps,
        ))
    }

    /// The best fuzzy-state policy to the goal at `weight` (docs/DESIGN.md, "The optimum"):
    /// coordinate ascent at the shipped step from every constant action's table and from the
    /// table of `sequence` (the optimum's), each result replayed as an ensemble at both steps;
    /// the best reference ensemble mean wins, as for sequences.
    fn table_at(&self, weight: f64, sequence: &[usize]) -> Result<OptimumRecord> {
        let (shipped, reference) = (self.shipped, &self.reference);
        let per_slot =
            |f: &EnvFactory| -> Result<u64> { Ok(f.env(weight)?.physics_steps_per_slot() as u64) };
        let shipped_steps = per_slot(shipped)?;
        let actions = shipped.task().actions_deg.len();
        let starts = (0..actions)
            .map(|a| {
                (
                    vec![a; shipped.spaces().states],
                    OptimumSource::ConstantTable,
                )
            })
            .chain([(
                table_of_sequence(shipped, weight, sequence)?,
                OptimumSource::SequenceTable,
            )]);
        let mut physics_steps = 0;
        let mut candidates: Vec<(Vec<usize>, OptimumSource)> = Vec::new();
        // the start tables are candidates too: a constant action's table is that constant
        // action, so the best table is never below the best constant action
        for (start, source) in starts {
            let (table, _, slots) = ascend_table(
                shipped,
                weight,
                start.clone(),
                self.settings.table_passes,
                self.settings.max_slots,
            )?;
            physics_steps += slots * shipped_steps;
            for table in [table, start] {
                if candidates.iter().all(|(seen, _)| *seen != table) {
                    candidates.push((table, source));
                }
            }
        }
        let replays = candidates
            .par_iter()
            .map(|(table, _)| {
                Ok((
                    replay_table(reference, table, self.starts)?,
                    replay_table(shipped, table, self.starts)?,
                ))
            })
            .collect::<Result<Vec<(Replay, Replay)>>>()?;
        physics_steps += replays
            .iter()
            .map(|(r, s)| Ok(r.slots * per_slot(reference)? + s.slots * shipped_steps))
            .sum::<Result<u64>>()?;
        let mean = |r: &Replay| Ensemble::of(&r.returns(weight)).mean;
        let best = (0..candidates.len())
            .max_by(|&a, &b| {
                mean(&replays[a].0)
                    .total_cmp(&mean(&replays[b].0))
                    .then(b.cmp(&a))
            })
            .expect("every constant action's table is a candidate");
        let (table, source) = &candidates[best];
        let played = episode_from(shipped, 0, &|_, o| table[o.state])?;
        physics_steps += played.actions.len() as u64 * shipped_steps;
        let constant_u = |a: usize| -> Result<(f64, u64)> {
            let (replayed, cost) = self.replay(reference, Horizon::Goal, true, &[a])?;
            Ok((mean(&replayed), cost))
        };
        let mut best_constant = (f64::NEG_INFINITY, 0);
        for a in 0..actions {
            let (u, cost) = constant_u(a)?;
            physics_steps += cost;
            if u > best_constant.0 {
                best_constant = (u, a);
            }
        }
        let (at_reference, at_shipped) = &replays[best];
        Ok(self.record(
            Found {
                policy: OptimumPolicy::FuzzyTable,
                horizon: Horizon::Goal,
                weight,
                source: *source,
                at_reference,
                at_shipped,
                actions: &played.actions,
                table,
                best_constant,
            },
            physics_steps,
        ))
    }

    /// The record of what a search found.
    fn record(&self, found: Found<'_>, physics_steps: u64) -> OptimumRecord {
        let weight = found.weight;
        let robust = Ensemble::of(&found.at_reference.returns(weight));
        let shipped_returns = found.at_shipped.returns(weight);
        let shipped_ensemble = Ensemble::of(&shipped_returns);
        let means = found.at_reference.means();
        let actions_deg = &self.shipped.task().actions_deg;
        let frequencies = |actions: &[usize]| actions.iter().map(|&a| actions_deg[a]).collect();
        OptimumRecord {
            policy: found.policy,
            horizon: match found.horizon {
                Horizon::Goal => crate::records::OptimumHorizon::Goal,
                Horizon::Long(_) => crate::records::OptimumHorizon::Long,
            },
            weight,
            return_u: robust.mean,
            return_u_ci_low: robust.ci_low,
            return_u_ci_high: robust.ci_high,
            shipped_return_u: shipped_returns[0],
            shipped_return_u_mean: shipped_ensemble.mean,
            shipped_return_u_ci_low: shipped_ensemble.ci_low,
            shipped_return_u_ci_high: shipped_ensemble.ci_high,
            best_constant_u: found.best_constant.0,
            best_constant_freq_deg: actions_deg[found.best_constant.1],
            actions_deg: frequencies(found.actions),
            table_deg: frequencies(found.table),
            power_w: means[0],
            velocity_mps: means[1],
            f_p: means[2],
            f_v: means[3],
            source: found.source,
            starts: self.starts,
            reference_timestep_s: self.settings.reference_timestep_s,
            physics_steps,
            poses: Vec::new(),
        }
    }
}

/// What one search found at one weight, for its record.
struct Found<'a> {
    policy: OptimumPolicy,
    horizon: Horizon,
    weight: f64,
    source: OptimumSource,
    at_reference: &'a Replay,
    at_shipped: &'a Replay,
    /// The sequence (for a table, the one it plays at the shipped step from start 0).
    actions: &'a [usize],
    /// The fuzzy-state policy (empty for a sequence).
    table: &'a [usize],
    /// The best constant action's reference ensemble mean and index.
    best_constant: (f64, usize),
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::config::ExperimentConfig;
    use std::path::Path;

    /// The smoke config on the coarse 5 ms model with episodes of at most `slots` slots.
    fn factory(slots: usize) -> (ExperimentConfig, EnvFactory) {
        let path = Path::new("experiments/smoke.toml");
        let config = ExperimentConfig::load(
            path,
            &[
                "physics.timestep_s=0.005".into(),
                format!("env.max_slots={slots}"),
            ],
        )
        .unwrap();
        let factory = EnvFactory::calibrated(&config, path).unwrap();
        (config, factory)
    }

    /// Every sequence of `slots` actions, played from rest.
    fn exhaustive(factory: &EnvFactory, weight: f64, slots: u32) -> Vec<Scored> {
        let actions = factory.task().actions_deg.len();
        (0..actions.pow(slots))
            .map(|mut code| {
                let sequence: Vec<usize> = (0..slots)
                    .map(|_| {
                        let a = code % actions;
                        code /= actions;
                        a
                    })
                    .rev()
                    .collect();
                let mut node = Node::root(factory, weight).unwrap();
                node.play_out(&sequence, usize::MAX, factory).unwrap();
                assert!(node.scored.done, "the slot cap ends every episode");
                node.scored
            })
            .collect()
    }

    #[test]
    fn a_restored_snapshot_continues_bit_for_bit() {
        let (_, factory) = factory(400);
        let mut uninterrupted = factory.env(0.5).unwrap();
        let mut restored = None;
        let mut from_snapshot = Vec::new();
        let mut straight = Vec::new();
        for (k, &action) in [2, 0, 4, 1, 3, 3, 0].iter().enumerate() {
            if k == 2 {
                restored = Some(uninterrupted.clone());
            }
            straight.push(uninterrupted.step(action).unwrap());
            if let Some(env) = restored.as_mut() {
                from_snapshot.push(env.step(action).unwrap());
            }
        }
        // every float of every slot equal: PartialEq on f64 is bitwise for finite values
        assert_eq!(from_snapshot, straight[2..]);
    }

    #[test]
    fn beam_search_on_short_episodes_equals_exhaustive_enumeration() {
        let (_, factory) = factory(3);
        for weight in [0.1, 0.5, 0.9] {
            let mut all = exhaustive(&factory, weight, 3);
            all.sort_by(Scored::rank);
            // width 25 = 5^2 keeps every prefix: the beam enumerates all 125 sequences
            let found = beam_search(&factory, weight, 25, 10).unwrap();
            assert_eq!(found.finished.len(), 125);
            assert_eq!(found.finished, all, "w = {weight}");
            // a narrower beam finds a sequence no better than the exhaustive best
            let narrow = beam_search(&factory, weight, 2, 10).unwrap();
            assert!(narrow.finished[0].return_u() <= all[0].return_u());
            // the one-slot improvement of the narrow beam's best never loses and ends at a
            // sequence no single change improves
            let (improved, _) = improve(&factory, weight, &narrow.finished[0], 50, 10).unwrap();
            assert!(improved.return_u() >= narrow.finished[0].return_u());
            let neighbours = all.iter().filter(|s| {
                s.actions
                    .iter()
                    .zip(&improved.actions)
                    .filter(|(a, b)| a != b)
                    .count()
                    == 1
            });
            for neighbour in neighbours {
                assert!(neighbour.return_u() <= improved.return_u() + IMPROVEMENT_EPS);
            }
        }
    }

    #[test]
    fn the_optimum_is_never_below_a_constant_action() {
        let (config, factory) = factory(6);
        let search = Search::new(&factory, &config.optimum, 3).unwrap();
        for weight in [0.0, 0.5, 1.0] {
            let record = search.at(weight, Horizon::Goal, weight == 0.5).unwrap();
            for action in 0..factory.task().actions_deg.len() {
                let (constant, _) = search
                    .replay(&search.reference, Horizon::Goal, true, &[action])
                    .unwrap();
                let u = Ensemble::of(&constant.returns(weight)).mean;
                assert!(record.return_u >= u, "w = {weight}, action {action}");
            }
            assert!(record.return_u >= record.best_constant_u);
            assert_eq!(record.starts, 3);
        }
    }

    /// `table`'s episode from rest at `weight`, at most `max_slots` slots.
    fn play_table(factory: &EnvFactory, weight: f64, table: &[usize], max_slots: usize) -> Scored {
        let mut node = Node::root(factory, weight).unwrap();
        node.play_policy(&|o| table[o.state], max_slots, factory)
            .unwrap();
        node.scored
    }

    #[test]
    fn table_ascent_ends_where_no_single_state_change_improves() {
        let (_, factory) = factory(4);
        let actions = factory.task().actions_deg.len();
        for weight in [0.1, 0.5, 0.9] {
            let start = vec![0; factory.spaces().states];
            let (table, found, _) = ascend_table(&factory, weight, start.clone(), 50, 10).unwrap();
            assert_eq!(play_table(&factory, weight, &table, 10), found);
            assert!(found.return_u() >= play_table(&factory, weight, &start, 10).return_u());
            for state in 0..factory.spaces().states {
                for action in 0..actions {
                    let mut changed = table.clone();
                    changed[state] = action;
                    let u = play_table(&factory, weight, &changed, 10).return_u();
                    assert!(u <= found.return_u() + IMPROVEMENT_EPS, "w = {weight}");
                }
            }
        }
    }

    #[test]
    fn a_sequences_table_starts_as_the_sequence_and_replays_its_own_episode() {
        let (config, factory) = factory(6);
        let table = table_of_sequence(&factory, 0.5, &[2, 0, 4]).unwrap();
        let played = play_table(&factory, 0.5, &table, 10);
        assert_eq!(
            played.actions[0], 2,
            "the start state takes the first slot's action"
        );
        // a sequence longer than its episode (found at another step) still gives a table
        let long = table_of_sequence(&factory, 0.5, &[1; 12]).unwrap();
        assert_eq!(long, vec![1; factory.spaces().states]);
        // one start at the shipped step is the episode itself
        let reference = reference_factory(&factory, &config.optimum).unwrap();
        let (replays, steps) =
            policy_replays(&factory, &reference, &|o| table[o.state], 0.5, 1).unwrap();
        assert_eq!(replays.ensemble_return_u, played.return_u());
        assert!(steps > 0);
        // the best table tops every constant action (each is a table)
        let search = Search::new(&factory, &config.optimum, 3).unwrap();
        let best = search.table_at(0.5, &[2, 0, 4]).unwrap();
        assert_eq!(best.table_deg.len(), factory.spaces().states);
        assert!(best.return_u >= best.best_constant_u);
    }

    #[test]
    fn bad_sizes_name_their_key() {
        for (change, key) in [
            (
                OptimumConfig {
                    beam_width: 0,
                    ..OptimumConfig::default()
                },
                "optimum.beam_width",
            ),
            (
                OptimumConfig {
                    finalists: 65,
                    ..OptimumConfig::default()
                },
                "optimum.finalists",
            ),
            (
                OptimumConfig {
                    reference_timestep_s: f64::NAN,
                    ..OptimumConfig::default()
                },
                "optimum.reference_timestep_s",
            ),
        ] {
            let err = change.validate().unwrap_err().to_string();
            assert!(err.contains(key), "{err}");
        }
        OptimumConfig::default().validate().unwrap();
    }
}
