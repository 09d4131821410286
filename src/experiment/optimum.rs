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
use crate::env::{EnvConfig, LearningEnv};
use crate::error::Result;
use crate::math::Ensemble;
use crate::records::{OptimumRecord, OptimumSource};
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
    /// Longest sequence searched, slots: a sequence whose episode has not ended by then is not a
    /// candidate.
    pub max_slots: usize,
    /// Slots of the long-horizon search without the goal (schedule weights only): tells a better
    /// gait from a better start.
    pub long_horizon_slots: usize,
    /// The reference physics timestep, seconds (the finest setting of `snakegait converge`).
    pub reference_timestep_s: f64,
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
            max_slots: 200,
            long_horizon_slots: 60,
            reference_timestep_s: 0.000_25,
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

/// A search node: a sequence and the environment it left (its snapshot).
#[derive(Clone)]
struct Node {
    env: LearningEnv,
    scored: Scored,
}

impl Node {
    fn root(factory: &EnvFactory, weight: f64) -> Result<Node> {
        Ok(Node {
            env: factory.env(weight)?,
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

/// Replays `actions` from `starts` lifted starts in `factory`'s environment.
pub(crate) fn replay(factory: &EnvFactory, actions: &[usize], starts: u32) -> Result<Replay> {
    let episodes: Vec<Scored> = (0..starts)
        .into_par_iter()
        .map(|start| {
            // the weight only scales U, which a replay does not keep
            let mut node = Node::root(factory, 0.5)?;
            node.env.reset(start)?;
            node.play_out(actions, usize::MAX, factory)?;
            Ok(node.scored)
        })
        .collect::<Result<_>>()?;
    Ok(Replay {
        episodes: episodes
            .iter()
            .map(|e| {
                let n = e.actions.len() as f64;
                [e.sums.power_w, e.sums.velocity_mps, e.sums.f_p, e.sums.f_v].map(|sum| sum / n)
            })
            .collect(),
        slots: episodes.iter().map(|e| e.actions.len() as u64).sum(),
    })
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
        let model = shipped.model();
        let reference_model =
            model.with_integration(settings.reference_timestep_s, model.integrator())?;
        Ok(Search {
            same_physics: reference_model.timestep() == model.timestep(),
            reference: shipped.with_physics(reference_model, shipped.env_config().clone())?,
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
    /// `done` sees each record as soon as it is computed, with its wall time in seconds.
    pub(crate) fn run(
        &self,
        weights: &[f64],
        schedule_weights: &[f64],
        done: &dyn Fn(&OptimumRecord, f64),
    ) -> Result<Vec<OptimumRecord>> {
        let long = Horizon::Long(self.settings.long_horizon_slots);
        let jobs = (weights
            .iter()
            .map(|&w| (w, Horizon::Goal, schedule_weights.contains(&w))))
        .chain(schedule_weights.iter().map(|&w| (w, long, false)));
        let mut out = Vec::new();
        for (weight, horizon, search_reference) in jobs {
            let started = std::time::Instant::now();
            let record = self.at(weight, horizon, search_reference)?;
            done(&record, started.elapsed().as_secs_f64());
            out.push(record);
        }
        Ok(out)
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
        let robust = Ensemble::of(&at_reference.returns(weight));
        let shipped_returns = at_shipped.returns(weight);
        let shipped_ensemble = Ensemble::of(&shipped_returns);
        let means = at_reference.means();
        let actions_deg = &shipped.task().actions_deg;
        Ok(OptimumRecord {
            horizon: match horizon {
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
            best_constant_u: mean(&replays[constant].0),
            best_constant_freq_deg: actions_deg[candidates[constant].actions[0]],
            actions_deg: candidates[best]
                .actions
                .iter()
                .map(|&a| actions_deg[a])
                .collect(),
            power_w: means[0],
            velocity_mps: means[1],
            f_p: means[2],
            f_v: means[3],
            source: candidates[best].source,
            starts: self.starts,
            reference_timestep_s: self.settings.reference_timestep_s,
            physics_steps,
        })
    }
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
