//! MO-EC, multi-objective episodic control over action sequences (this project's learner,
//! docs/DESIGN.md, "MO-EC"). It learns the judged quantity itself, the mean slot U of an
//! episode from rest to the goal, as a vector that serves every weight.
//!
//! * **What it remembers.** A trie of every action prefix it has played from rest, each with its
//!   objective sums `[sum f_p, sum f_v]` (eq. 14) so far, and every finished episode. The
//!   environment has no noise, so a prefix's sums are the same whichever episode played it, and
//!   eq. (22) is linear, so the mean U of a prefix or an episode at any weight is
//!   `(w sum f_p + (1 - w) sum f_v) / slots` exactly: nothing is relearned when the weight
//!   changes, and the greedy policy at a new weight is the remembered episode that scores best at
//!   it (re-weighting at once, as the paper claims for FI-MORL).
//! * **What it plays.** Greedily, that episode's actions by the observation's slot (the time
//!   since rest), its last action held past its end: open loop, as the optimum's search reasons
//!   (docs/DESIGN.md, "The optimum").
//! * **How it explores.** Each training episode serves one target weight: the current weight with
//!   probability `focus`, otherwise the next of `search_weights` in turn, so that the sequences of
//!   weights to come are found before the weight changes (as MO-DQN trains at relabelled
//!   weights); once `focus_patience` episodes served to the current weight found nothing better
//!   there, every episode serves the next search weight until one improves the current weight.
//!   Per target it runs the optimum's two searches with episodes instead of snapshots. First a
//!   beam search: every child (one more action) of the `beam_width` best unfinished
//!   prefixes of a depth by mean U so far is played from rest (the prefix, then the new action
//!   held), and the best children make the next depth; a child another episode already played
//!   costs nothing, so the trie shared by all targets makes later searches cheaper. Then a local
//!   search from the best episode at the target: every single-slot change (in a seeded order, the
//!   rest of the sequence kept), and once none is left, 2 to `kick_slots` random changes at once;
//!   a better episode at the target (from any search) restarts its changes. The first beam step
//!   plays every constant action, so the greedy return is never below the best constant action's
//!   from rest, and no sequence whose outcome is known (it plays a remembered episode's actions)
//!   is played twice.

use super::{check_action_count, check_discount, check_unit_interval};
use super::{Agent, Belief, Observation, Transition};
use crate::env::{scalarize, Spaces};
use crate::error::Result;
use rand::seq::SliceRandom;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// `focus_patience`'s default (docs/DESIGN.md, "MO-EC": measured on weight_change).
const PATIENCE: u64 = 400;

/// Random changes drawn for one episode before one already played is replayed (only a tiny
/// problem runs out of new sequences).
const KICK_DRAWS: usize = 256;

/// `[mo_ec]`: MO-EC's hyperparameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MoEcConfig {
    /// Probability that a training episode serves the current weight rather than one of
    /// `search_weights`.
    pub focus: f64,
    /// The other weights it searches sequences for, in turn (empty: the current weight only).
    pub search_weights: Vec<f64>,
    /// Prefixes kept per depth by each weight's beam search.
    pub beam_width: u64,
    /// Most slots a random change alters at once (at least two: it is drawn once no single-slot
    /// change of the best episode is left).
    pub kick_slots: u64,
    /// The discount its value estimate at rest is reported in (`diagnostics.parquet`, beside the
    /// other learners'); it does not learn with a discount.
    pub gamma: f64,
    /// Episodes served to the current weight without a better episode at it, after which
    /// `focus` stops applying: every episode serves the next of `search_weights` (the current
    /// weight among them) until any episode improves the current weight again. 0: `focus`
    /// always applies.
    pub focus_patience: u64,
}

impl Default for MoEcConfig {
    fn default() -> Self {
        MoEcConfig {
            focus: 0.75,
            search_weights: (0..=10).map(|k| f64::from(k) * 0.1).collect(),
            beam_width: 10,
            kick_slots: 3,
            gamma: 0.9,
            focus_patience: PATIENCE,
        }
    }
}

impl MoEcConfig {
    /// Checks every value, naming keys under `mo_ec`.
    pub fn validate(&self) -> Result<()> {
        check_unit_interval("mo_ec.focus".into(), self.focus)?;
        for (i, &w) in self.search_weights.iter().enumerate() {
            check_unit_interval(format!("mo_ec.search_weights[{i}]"), w)?;
        }
        crate::ensure!(
            self.beam_width >= 1,
            "mo_ec.beam_width",
            self.beam_width,
            "must be at least 1"
        );
        crate::ensure!(
            self.kick_slots >= 2,
            "mo_ec.kick_slots",
            self.kick_slots,
            "must be at least 2 (single-slot changes are tried first)"
        );
        check_discount("mo_ec.gamma".into(), self.gamma)
    }
}

/// No node (a missing child or sibling, the root's parent).
const NONE: u32 = u32::MAX;

/// Bytes MO-EC holds after `episodes` episodes of at most `max_slots` slots, at most: a trie
/// node per slot played and a remembered episode (its actions and numbers) per episode.
#[must_use]
pub fn memory_bound_bytes(episodes: u64, max_slots: usize) -> u64 {
    let node = std::mem::size_of::<Node>();
    let episode = std::mem::size_of::<Episode>() + max_slots;
    episodes * (max_slots * node + episode) as u64
}

/// One played prefix.
#[derive(Debug, Clone)]
struct Node {
    parent: u32,
    action: u8,
    /// Slots from rest.
    depth: u32,
    /// `[sum f_p, sum f_v]` over its slots.
    sums: [f64; 2],
    /// An episode ended after its last slot.
    done: bool,
    first_child: u32,
    next_sibling: u32,
}

/// One finished episode.
#[derive(Debug, Clone)]
struct Episode {
    actions: Vec<u8>,
    /// Mean objectives `[f_p, f_v]` over its slots.
    mean: [f64; 2],
    /// Its discounted objective sums from rest, and the last slot's objectives (its belief
    /// holds them past the episode's end, as its policy holds the last action).
    discounted: [f64; 2],
    last: [f64; 2],
}

/// Where one target weight's search is.
#[derive(Debug, Clone)]
enum Stage {
    /// Beam search: the kept prefixes of the current depth, and their children still to be
    /// looked at, `(prefix, action)`, taken from the back.
    Beam {
        frontier: Vec<u32>,
        pending: Vec<(u32, u8)>,
    },
    /// Local search from the best episode at the target: the one being changed and its
    /// single-slot changes not yet played, `(slot, action)`, taken from the back.
    Local {
        incumbent: Option<usize>,
        untried: Vec<(usize, u8)>,
    },
}

#[derive(Debug, Clone)]
struct Search {
    weight: f64,
    stage: Stage,
}

/// How the current weight's search is going, for `focus_patience`.
#[derive(Debug, Clone)]
struct Focus {
    weight: f64,
    /// The best mean U at `weight` remembered.
    best_u: f64,
    /// New episodes served to `weight` since `best_u` last rose (replaying a remembered one,
    /// which only a tiny problem does, teaches nothing and is not counted).
    stale: u64,
}

/// The episode being played.
#[derive(Debug, Clone)]
struct Current {
    plan: Vec<u8>,
    /// The weight whose search chose `plan`.
    target: f64,
    node: u32,
    discounted: [f64; 2],
    discount: f64,
    last: [f64; 2],
}

/// MO-EC (module docs).
#[derive(Debug, Clone)]
pub struct MoEc {
    config: MoEcConfig,
    actions: u8,
    /// The trie; node 0 is the empty prefix (rest).
    nodes: Vec<Node>,
    episodes: Vec<Episode>,
    searches: Vec<Search>,
    next_search_weight: usize,
    focus: Option<Focus>,
    current: Option<Current>,
}

impl MoEc {
    /// A learner with an empty memory for `spaces`' actions.
    pub fn new(config: MoEcConfig, spaces: &Spaces) -> Result<MoEc> {
        check_action_count(spaces.actions)?;
        config.validate()?;
        let root = Node {
            parent: NONE,
            action: 0,
            depth: 0,
            sums: [0.0; 2],
            done: false,
            first_child: NONE,
            next_sibling: NONE,
        };
        Ok(MoEc {
            config,
            actions: spaces.actions as u8,
            nodes: vec![root],
            episodes: Vec::new(),
            searches: Vec::new(),
            next_search_weight: 0,
            focus: None,
            current: None,
        })
    }

    /// The remembered episodes: each played sequence's actions and mean U at `weight`, in the
    /// order first played.
    #[must_use]
    pub fn remembered(&self, weight: f64) -> Vec<(Vec<u8>, f64)> {
        self.episodes
            .iter()
            .map(|e| (e.actions.clone(), scalarize(weight, e.mean)))
            .collect()
    }

    /// The remembered episode of the best mean U at `weight` (the first on ties).
    fn best(&self, weight: f64) -> Option<usize> {
        let mut best: Option<(usize, f64)> = None;
        for (i, e) in self.episodes.iter().enumerate() {
            let u = scalarize(weight, e.mean);
            if best.is_none_or(|(_, b)| u > b) {
                best = Some((i, u));
            }
        }
        best.map(|(i, _)| i)
    }

    fn child(&self, node: u32, action: u8) -> Option<u32> {
        self.children(node)
            .find(|&c| self.nodes[c as usize].action == action)
    }

    fn children(&self, node: u32) -> impl Iterator<Item = u32> + '_ {
        std::iter::successors(
            Some(self.nodes[node as usize].first_child).filter(|&c| c != NONE),
            |&c| Some(self.nodes[c as usize].next_sibling).filter(|&s| s != NONE),
        )
    }

    /// The actions from rest to `node`.
    fn path(&self, mut node: u32) -> Vec<u8> {
        let mut actions = Vec::with_capacity(self.nodes[node as usize].depth as usize);
        while node != 0 {
            let n = &self.nodes[node as usize];
            actions.push(n.action);
            node = n.parent;
        }
        actions.reverse();
        actions
    }

    /// Mean U of a prefix at `weight`.
    fn prefix_u(&self, node: u32, weight: f64) -> f64 {
        let n = &self.nodes[node as usize];
        scalarize(weight, n.sums) / f64::from(n.depth.max(1))
    }

    /// Whether playing `plan` (its last action held) from rest repeats a remembered episode:
    /// the environment is deterministic, so the trie decides its outcome when it holds the
    /// plan's actions up to an episode's end.
    fn outcome_known(&self, plan: &[u8]) -> bool {
        let mut node = 0;
        for slot in 0.. {
            match self.child(node, plan[slot.min(plan.len() - 1)]) {
                Some(child) if self.nodes[child as usize].done => return true,
                Some(child) => node = child,
                None => return false,
            }
        }
        unreachable!("the loop returns")
    }

    /// The target weight of the next training episode.
    fn target_weight(&mut self, weight: f64, rng: &mut ChaCha8Rng) -> f64 {
        let stale = match &self.focus {
            Some(focus) if focus.weight == weight => focus.stale,
            _ => {
                let best_u = self.best(weight).map_or(f64::NEG_INFINITY, |i| {
                    scalarize(weight, self.episodes[i].mean)
                });
                self.focus = Some(Focus {
                    weight,
                    best_u,
                    stale: 0,
                });
                0
            }
        };
        let patience = self.config.focus_patience;
        let stalled = patience > 0 && stale >= patience;
        let others = &self.config.search_weights;
        if others.is_empty() || (!stalled && rng.random::<f64>() < self.config.focus) {
            return weight;
        }
        let target = others[self.next_search_weight % others.len()];
        self.next_search_weight += 1;
        target
    }

    /// The children of `frontier` to look at, in (prefix, action) order once popped.
    fn pending(&self, frontier: &[u32]) -> Vec<(u32, u8)> {
        let mut pending: Vec<(u32, u8)> = frontier
            .iter()
            .flat_map(|&node| (0..self.actions).map(move |a| (node, a)))
            .collect();
        pending.reverse();
        pending
    }

    /// The sequence the next training episode plays, and the weight whose search chose it.
    fn next_plan(&mut self, weight: f64, rng: &mut ChaCha8Rng) -> (Vec<u8>, f64) {
        let target = self.target_weight(weight, rng);
        let index = match self.searches.iter().position(|s| s.weight == target) {
            Some(index) => index,
            None => {
                let stage = Stage::Beam {
                    frontier: vec![0],
                    pending: self.pending(&[0]),
                };
                self.searches.push(Search {
                    weight: target,
                    stage,
                });
                self.searches.len() - 1
            }
        };
        let plan = match self.beam_plan(index) {
            Some(plan) => plan,
            None => self.local_plan(index, rng),
        };
        (plan, target)
    }

    /// The beam's next child to play, advancing a depth when every child of the frontier is
    /// known; `None` once the beam has no unfinished prefix left (the search turns local).
    fn beam_plan(&mut self, index: usize) -> Option<Vec<u8>> {
        let weight = self.searches[index].weight;
        let Stage::Beam {
            mut frontier,
            mut pending,
        } = self.searches[index].stage.clone()
        else {
            return None;
        };
        let plan = loop {
            if let Some((node, action)) = pending.pop() {
                if self.child(node, action).is_none() {
                    let mut plan = self.path(node);
                    plan.push(action);
                    break Some(plan);
                }
                continue;
            }
            let mut next: Vec<u32> = frontier
                .iter()
                .flat_map(|&node| self.children(node))
                .filter(|&c| !self.nodes[c as usize].done)
                .collect();
            next.sort_by(|&a, &b| {
                self.prefix_u(b, weight)
                    .total_cmp(&self.prefix_u(a, weight))
                    .then(a.cmp(&b))
            });
            next.truncate(self.config.beam_width as usize);
            if next.is_empty() {
                self.searches[index].stage = Stage::Local {
                    incumbent: None,
                    untried: Vec::new(),
                };
                return None;
            }
            pending = self.pending(&next);
            frontier = next;
        };
        self.searches[index].stage = Stage::Beam { frontier, pending };
        plan
    }

    /// The local search's next change of the best episode at the search's weight.
    fn local_plan(&mut self, index: usize, rng: &mut ChaCha8Rng) -> Vec<u8> {
        let weight = self.searches[index].weight;
        let best = self
            .best(weight)
            .expect("the beam's first step finishes episodes");
        let sequence = self.episodes[best].actions.clone();
        if self.actions == 1 {
            return sequence;
        }
        let Stage::Local {
            incumbent,
            mut untried,
        } = self.searches[index].stage.clone()
        else {
            unreachable!("beam_plan returned None")
        };
        if incumbent != Some(best) {
            let actions = self.actions;
            untried = sequence
                .iter()
                .enumerate()
                .flat_map(|(slot, &played)| {
                    (0..actions)
                        .filter(move |&a| a != played)
                        .map(move |a| (slot, a))
                })
                .collect();
            untried.shuffle(rng);
        }
        let mut plan = None;
        while let Some((slot, action)) = untried.pop() {
            let mut changed = sequence.clone();
            changed[slot] = action;
            if !self.outcome_known(&changed) {
                plan = Some(changed);
                break;
            }
        }
        self.searches[index].stage = Stage::Local {
            incumbent: Some(best),
            untried,
        };
        plan.unwrap_or_else(|| self.kick(&sequence, rng))
    }

    /// `sequence` with 2 to `kick_slots` distinct random slots changed to other actions (fewer in
    /// a shorter sequence): the first of a bounded number of draws not played before (the last
    /// draw when every one was).
    fn kick(&self, sequence: &[u8], rng: &mut ChaCha8Rng) -> Vec<u8> {
        let most = (self.config.kick_slots as usize).min(sequence.len());
        let mut plan = sequence.to_vec();
        for _ in 0..KICK_DRAWS {
            plan = sequence.to_vec();
            let changed = rng.random_range(most.min(2)..=most);
            for slot in rand::seq::index::sample(rng, sequence.len(), changed) {
                let other = rng.random_range(1..self.actions);
                plan[slot] = (plan[slot] + other) % self.actions;
            }
            if !self.outcome_known(&plan) {
                break;
            }
        }
        plan
    }

    /// The trie node after `node` plays `action` for a slot with `rewards`.
    fn step_node(&mut self, node: u32, action: u8, rewards: [f64; 2]) -> u32 {
        if let Some(child) = self.child(node, action) {
            return child;
        }
        let parent = &self.nodes[node as usize];
        let child = Node {
            parent: node,
            action,
            depth: parent.depth + 1,
            sums: [parent.sums[0] + rewards[0], parent.sums[1] + rewards[1]],
            done: false,
            first_child: NONE,
            next_sibling: parent.first_child,
        };
        let id = self.nodes.len() as u32;
        self.nodes.push(child);
        self.nodes[node as usize].first_child = id;
        id
    }

    fn finish(&mut self, current: Current) {
        let node = &mut self.nodes[current.node as usize];
        if current.node == 0 || node.done {
            return;
        }
        node.done = true;
        let slots = f64::from(node.depth);
        let mean = node.sums.map(|s| s / slots);
        if let Some(focus) = &mut self.focus {
            let u = scalarize(focus.weight, mean);
            if u > focus.best_u {
                focus.best_u = u;
                focus.stale = 0;
            } else if current.target == focus.weight {
                focus.stale += 1;
            }
        }
        self.episodes.push(Episode {
            actions: self.path(current.node),
            mean,
            discounted: current.discounted,
            last: current.last,
        });
    }
}

impl Agent for MoEc {
    fn act(&mut self, observation: &Observation, weight: f64, rng: &mut ChaCha8Rng) -> usize {
        if self.current.is_none() {
            let (plan, target) = self.next_plan(weight, rng);
            self.current = Some(Current {
                plan,
                target,
                node: 0,
                discounted: [0.0; 2],
                discount: 1.0,
                last: [0.0; 2],
            });
        }
        let plan = &self.current.as_ref().expect("planned above").plan;
        usize::from(plan[observation.slot.min(plan.len() - 1)])
    }

    fn greedy_action(&self, observation: &Observation, weight: f64) -> usize {
        self.best(weight).map_or(0, |i| {
            let actions = &self.episodes[i].actions;
            usize::from(actions[observation.slot.min(actions.len() - 1)])
        })
    }

    fn learn(&mut self, transition: &Transition<'_>, _weight: f64, _rng: &mut ChaCha8Rng) {
        let gamma = self.config.gamma;
        let Some(mut current) = self.current.take() else {
            return;
        };
        current.node = self.step_node(current.node, transition.action as u8, transition.rewards);
        for k in 0..2 {
            current.discounted[k] += current.discount * transition.rewards[k];
        }
        current.discount *= gamma;
        current.last = transition.rewards;
        self.current = Some(current);
    }

    fn end_episode(&mut self, _rng: &mut ChaCha8Rng) {
        if let Some(current) = self.current.take() {
            self.finish(current);
        }
    }

    fn boxed_clone(&self) -> Box<dyn Agent> {
        Box::new(self.clone())
    }

    /// From rest: the discounted U of its best episode at `weight`, the last slot's U held past
    /// the episode's end (as the diagnostics' rollout past the goal holds its last action).
    fn belief(&self, _observation: &Observation, weight: f64) -> Option<Belief> {
        let gamma = self.config.gamma;
        let best = &self.episodes[self.best(weight)?];
        let tail = gamma.powi(best.actions.len() as i32) / (1.0 - gamma);
        let value = [0, 1].map(|k| best.discounted[k] + tail * best.last[k]);
        Some(Belief {
            value_u: scalarize(weight, value),
            discount: gamma,
            q_gap_u: None,
            entropy_nats: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn transition<'a>(
        obs: &'a Observation,
        action: usize,
        rewards: [f64; 2],
        end: bool,
    ) -> Transition<'a> {
        Transition {
            observation: obs,
            action,
            rewards,
            reward_u: scalarize(0.5, rewards),
            next_observation: obs,
            terminal: end,
            episode_end: end,
        }
    }

    /// Plays one episode of `slots` slots whose rewards are `rewards(slot, action)`.
    fn play(
        agent: &mut MoEc,
        weight: f64,
        slots: usize,
        rewards: impl Fn(usize, usize) -> [f64; 2],
        rng: &mut ChaCha8Rng,
    ) -> Vec<usize> {
        play_for(agent, weight, slots, rewards, rng).0
    }

    /// [`play`], also returning the weight whose search chose the episode.
    fn play_for(
        agent: &mut MoEc,
        weight: f64,
        slots: usize,
        rewards: impl Fn(usize, usize) -> [f64; 2],
        rng: &mut ChaCha8Rng,
    ) -> (Vec<usize>, f64) {
        let mut played = Vec::new();
        let mut target = f64::NAN;
        for slot in 0..slots {
            let obs = Observation {
                slot,
                ..Observation::initial(24)
            };
            let action = agent.act(&obs, weight, rng);
            target = agent.current.as_ref().expect("act plans an episode").target;
            agent.learn(
                &transition(&obs, action, rewards(slot, action), slot + 1 == slots),
                weight,
                rng,
            );
            played.push(action);
        }
        agent.end_episode(rng);
        (played, target)
    }

    #[test]
    fn it_plays_each_constant_action_first_and_never_repeats_a_sequence() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut agent = MoEc::new(MoEcConfig::default(), &Spaces::of_snake(4, 3)).unwrap();
        let mut seen = Vec::new();
        for episode in 0..20 {
            let played = play(&mut agent, 0.5, 3, |_, a| [a as f64, 0.0], &mut rng);
            if episode < 3 {
                assert_eq!(played, vec![episode; 3]);
            }
            assert!(!seen.contains(&played), "{played:?} played twice");
            seen.push(played);
        }
    }

    #[test]
    fn a_stalled_current_weight_hands_its_episodes_to_the_search_weights_until_the_weight_changes()
    {
        // every sequence scores the same, so only the first episode improves a weight
        let config = MoEcConfig {
            focus: 1.0,
            search_weights: vec![0.0, 1.0],
            focus_patience: 3,
            ..MoEcConfig::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut agent = MoEc::new(config.clone(), &Spaces::of_snake(4, 3)).unwrap();
        let mut targets = |agent: &mut MoEc, weight: f64, episodes: usize| -> Vec<f64> {
            (0..episodes)
                .map(|_| play_for(agent, weight, 3, |_, _| [1.0, 1.0], &mut rng).1)
                .collect()
        };
        // the first episode improves 0.5 and three more do not: then the others in turn
        assert_eq!(
            targets(&mut agent, 0.5, 8),
            [0.5, 0.5, 0.5, 0.5, 0.0, 1.0, 0.0, 1.0]
        );
        // a new weight is focused on again, for `focus_patience` episodes that do not improve it
        assert_eq!(targets(&mut agent, 0.9, 5), [0.9, 0.9, 0.9, 0.0, 1.0]);
        // without patience, focus 1 serves the current weight only
        let mut agent = MoEc::new(
            MoEcConfig {
                focus_patience: 0,
                ..config
            },
            &Spaces::of_snake(4, 3),
        )
        .unwrap();
        assert_eq!(targets(&mut agent, 0.5, 6), [0.5; 6]);
    }

    #[test]
    fn its_greedy_sequence_is_the_best_remembered_one_at_every_weight() {
        // action 0 pays power, action 1 velocity; slot 1 pays double
        let rewards = |slot: usize, a: usize| {
            let scale = if slot == 1 { 2.0 } else { 1.0 };
            if a == 0 {
                [scale, 0.0]
            } else {
                [0.0, scale]
            }
        };
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut agent = MoEc::new(MoEcConfig::default(), &Spaces::of_snake(4, 2)).unwrap();
        for _ in 0..8 {
            play(&mut agent, 0.5, 3, rewards, &mut rng);
        }
        // all 8 sequences of 3 slots are remembered; at w = 0.9 the all-power one wins, at 0.1
        // the all-velocity one, and at 0.5 any sequence whose slot 1 is either
        assert_eq!(
            agent.remembered(0.5).len(),
            8,
            "{:?}",
            agent.remembered(0.5)
        );
        for (weight, expected) in [(0.9, 0), (0.1, 1)] {
            for slot in 0..5 {
                let obs = Observation {
                    slot,
                    ..Observation::initial(24)
                };
                assert_eq!(agent.greedy_action(&obs, weight), expected);
            }
        }
        let belief = agent.belief(&Observation::initial(24), 0.9).unwrap();
        // 0.9 x (1 + 2 x 0.9 + 0.81 + 0.729 / 0.1)
        assert!((belief.value_u - 0.9 * (1.0 + 1.8 + 0.81 + 7.29)).abs() < 1e-12);
    }

    #[test]
    fn its_memory_bound_counts_a_node_per_slot_and_an_episode_per_episode() {
        // a 40-byte node per slot and per episode its 72 bytes plus an action byte per slot:
        // weight_change's 5000 episodes of at most 400 slots
        assert_eq!(std::mem::size_of::<Node>(), 40);
        assert_eq!(memory_bound_bytes(5000, 400), 5000 * (400 * 40 + 72 + 400));
    }

    #[test]
    fn bad_values_name_their_key() {
        for (config, key) in [
            (
                MoEcConfig {
                    focus: 1.5,
                    ..MoEcConfig::default()
                },
                "mo_ec.focus",
            ),
            (
                MoEcConfig {
                    search_weights: vec![0.2, -1.0],
                    ..MoEcConfig::default()
                },
                "mo_ec.search_weights[1]",
            ),
            (
                MoEcConfig {
                    kick_slots: 1,
                    ..MoEcConfig::default()
                },
                "mo_ec.kick_slots",
            ),
            (
                MoEcConfig {
                    beam_width: 0,
                    ..MoEcConfig::default()
                },
                "mo_ec.beam_width",
            ),
            (
                MoEcConfig {
                    gamma: 1.0,
                    ..MoEcConfig::default()
                },
                "mo_ec.gamma",
            ),
        ] {
            let err = config.validate().unwrap_err().to_string();
            assert!(err.contains(key), "{err}");
        }
    }
}
