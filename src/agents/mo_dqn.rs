//! MO-DQN (this project's, not the paper's; docs/DESIGN.md, "MO-DQN"): the DQN of
//! [`super::deep`] with one Q-head per objective, `[Q_p, Q_v]` over the actions, on the 24-value
//! continuous state. It acts epsilon-greedily on `w Q_p + (1 - w) Q_v` at the current weight and
//! bootstraps both heads at the scalarised greedy action of the target network (the scalarised
//! rule of FI-MORL-S, not eq. (21)'s per-objective maximum), from vector rewards `[f_p, f_v]` in
//! its replay buffer. A weight change changes only the action rule, as in FI-MORL.
//!
//! With `conditioned = true` the weight is also an input of the network, and every sampled
//! transition is trained at the current weight and at one weight drawn from `relabel_weights`
//! (hindsight relabelling, as Envelope Q-learning and conditioned networks do), so one network
//! serves every weight.

use super::deep::{layer_sizes_of, DqnConfig, QLearner, Stored};
use super::nn;
use super::{check_unit_interval, top_gap, Agent, Belief, Observation, Transition};
use crate::env::Spaces;
use crate::error::Result;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// `[mo_dqn]`: what MO-DQN adds to the `[dqn]` hyperparameters, which it shares with DQN (same
/// network, replay, exploration and schedule), so the two differ only in what they learn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MoDqnConfig {
    /// The weight is an input of the network and transitions are relabelled with other weights.
    pub conditioned: bool,
    /// Weights a relabelled transition is also trained at, one drawn per sample (the front grid
    /// by default); used only when `conditioned`.
    pub relabel_weights: Vec<f64>,
}

impl Default for MoDqnConfig {
    fn default() -> Self {
        MoDqnConfig {
            conditioned: true,
            relabel_weights: (0..=20).map(|k| f64::from(k) * 0.05).collect(),
        }
    }
}

impl MoDqnConfig {
    /// Checks every value, naming keys under `mo_dqn`.
    pub fn validate(&self) -> Result<()> {
        crate::ensure!(
            !self.relabel_weights.is_empty(),
            "mo_dqn.relabel_weights",
            "[]",
            "name at least one weight"
        );
        for (i, &w) in self.relabel_weights.iter().enumerate() {
            check_unit_interval(format!("mo_dqn.relabel_weights[{i}]"), w)?;
        }
        Ok(())
    }
}

/// `w Q_p(a) + (1 - w) Q_v(a)` of a two-head output `[Q_p(0..A), Q_v(0..A)]`.
///
/// ```
/// # use snakegait::agents::mo_dqn::scalarized;
/// let q = [1.0, 0.0, 0.0, 2.0]; // Q_p = [1, 0], Q_v = [0, 2]
/// assert_eq!(scalarized(&q, 0.5, 0), 0.5);
/// assert_eq!(scalarized(&q, 0.5, 1), 1.0);
/// ```
#[must_use]
pub fn scalarized(q: &[f64], weight: f64, action: usize) -> f64 {
    let actions = q.len() / 2;
    weight * q[action] + (1.0 - weight) * q[actions + action]
}

/// The action maximising [`scalarized`] (first on ties) and its value.
fn scalarized_greedy(q: &[f64], weight: f64) -> (usize, f64) {
    let actions = q.len() / 2;
    let best = crate::math::argmax((0..actions).map(|a| scalarized(q, weight, a)));
    (best, scalarized(q, weight, best))
}

/// The loss of one transition: Huber on both heads at the taken action `action` against
/// `targets = [y_p, y_v]`; writes `dL/d(output)` into `grad` (zero elsewhere).
///
/// ```
/// # use snakegait::agents::mo_dqn::two_head_loss;
/// let mut grad = [9.0; 4];
/// let loss = two_head_loss(&[0.5, 0.0, 3.0, 0.0], 0, [0.0, 0.0], &mut grad);
/// assert_eq!(loss, 0.125 + 2.5); // quadratic below 1, linear above
/// assert_eq!(grad, [0.5, 0.0, 1.0, 0.0]);
/// ```
pub fn two_head_loss(q: &[f64], action: usize, targets: [f64; 2], grad: &mut [f64]) -> f64 {
    let actions = q.len() / 2;
    grad.fill(0.0);
    let mut loss = 0.0;
    for (head, target) in targets.into_iter().enumerate() {
        let index = head * actions + action;
        let (l, d) = nn::huber(q[index], target);
        loss += l;
        grad[index] = d;
    }
    loss
}

/// MO-DQN: two Q-heads, scalarised action choice and bootstrap; optionally weight-conditioned.
#[derive(Debug, Clone)]
pub struct MoDqn {
    core: QLearner<Stored<[f64; 2]>>,
    options: MoDqnConfig,
    scratch: Scratch,
}

/// Buffers of one training sample.
#[derive(Debug, Clone)]
struct Scratch {
    /// The network's input: the observation, then `w` when conditioned.
    input: Vec<f64>,
    /// `dL/d(output)`.
    grad_out: Vec<f64>,
}

impl MoDqn {
    /// Q and target networks with `2 x actions` outputs (and one more input when conditioned),
    /// initialised from `rng`; both configs are validated first.
    pub fn new(
        config: DqnConfig,
        options: MoDqnConfig,
        spaces: &Spaces,
        rng: &mut ChaCha8Rng,
    ) -> Result<MoDqn> {
        config.validate()?;
        options.validate()?;
        let actions = spaces.actions;
        super::check_action_count(actions)?;
        let inputs = spaces.observation_len + usize::from(options.conditioned);
        Ok(MoDqn {
            core: QLearner::new(config, &layer_sizes_of(inputs, 2 * actions), rng),
            scratch: Scratch {
                input: vec![0.0; inputs],
                grad_out: vec![0.0; 2 * actions],
            },
            options,
        })
    }

    /// The network input of `observation` at `weight`, into `input` (one longer than the
    /// observation when conditioned).
    fn fill_input(input: &mut [f64], observation: &[f64], weight: f64) {
        input[..observation.len()].copy_from_slice(observation);
        if let Some(w) = input.get_mut(observation.len()) {
            *w = weight;
        }
    }

    /// Both heads at `observation` and `weight`, with a workspace of their own.
    fn heads(&self, observation: &[f64], weight: f64) -> Vec<f64> {
        let mut input = vec![0.0; self.scratch.input.len()];
        Self::fill_input(&mut input, observation, weight);
        let q = &self.core.q;
        q.forward(&input, &mut q.workspace())
            .iter()
            .copied()
            .collect()
    }

    /// One minibatch's gradients of the two-head loss at `weight`, and at one relabelled weight
    /// per sample when conditioned; returns the number of (sample, weight) pairs.
    fn accumulate(
        options: &MoDqnConfig,
        scratch: &mut Scratch,
        weight: f64,
        core: &mut QLearner<Stored<[f64; 2]>>,
        rng: &mut ChaCha8Rng,
    ) -> usize {
        let batch = core.config.batch_size;
        let per_sample = 1 + usize::from(options.conditioned);
        for _ in 0..batch {
            let sample = core.replay.sample(rng);
            for k in 0..per_sample {
                let w = if k == 0 {
                    weight
                } else {
                    let grid = &options.relabel_weights;
                    grid[rng.random_range(0..grid.len())]
                };
                let targets = if sample.terminal {
                    sample.reward
                } else {
                    Self::fill_input(&mut scratch.input, &sample.next, w);
                    let next = core.target.forward(&scratch.input, &mut core.workspace);
                    let (best, _) = scalarized_greedy(next.as_slice(), w);
                    let actions = next.len() / 2;
                    [
                        sample.reward[0] + core.config.gamma * next[best],
                        sample.reward[1] + core.config.gamma * next[actions + best],
                    ]
                };
                Self::fill_input(&mut scratch.input, &sample.observation, w);
                let q = core.q.forward(&scratch.input, &mut core.workspace);
                two_head_loss(q.as_slice(), sample.action, targets, &mut scratch.grad_out);
                core.q
                    .backward(&mut core.workspace, &scratch.grad_out, &mut core.grads);
            }
        }
        batch * per_sample
    }
}

impl Agent for MoDqn {
    fn act(&mut self, observation: &Observation, weight: f64, rng: &mut ChaCha8Rng) -> usize {
        let (core, input) = (&mut self.core, &mut self.scratch.input);
        core.explore(core.q.outputs() / 2, rng).unwrap_or_else(|| {
            Self::fill_input(input, &observation.continuous, weight);
            let q = core.q.forward(input, &mut core.workspace);
            scalarized_greedy(q.as_slice(), weight).0
        })
    }

    fn greedy_action(&self, observation: &Observation, weight: f64) -> usize {
        scalarized_greedy(&self.heads(&observation.continuous, weight), weight).0
    }

    fn belief(&self, observation: &Observation, weight: f64) -> Option<Belief> {
        let q = self.heads(&observation.continuous, weight);
        let actions = q.len() / 2;
        Some(Belief {
            value_u: scalarized_greedy(&q, weight).1,
            discount: self.core.config.gamma,
            q_gap_u: Some(top_gap((0..actions).map(|a| scalarized(&q, weight, a)))),
            entropy_nats: None,
        })
    }

    fn learn(&mut self, t: &Transition<'_>, weight: f64, rng: &mut ChaCha8Rng) {
        let stored = Stored::of(t, t.rewards);
        let (options, scratch) = (&self.options, &mut self.scratch);
        self.core.record(stored, rng, |core, rng| {
            Self::accumulate(options, scratch, weight, core, rng)
        });
    }

    fn boxed_clone(&self) -> Box<dyn Agent> {
        Box::new(self.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// MO-DQN with SB3's DQN settings on the paper's snake (a 24-number observation), 5 actions.
    fn paper_sized(options: MoDqnConfig, rng: &mut ChaCha8Rng) -> Result<MoDqn> {
        MoDqn::new(DqnConfig::default(), options, &Spaces::of_snake(4, 5), rng)
    }
    use crate::agents::nn::Mlp;
    use rand::SeedableRng;

    fn observation(seed: u64) -> Observation {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        Observation {
            slot: 0,
            state: 0,
            continuous: (0..24).map(|_| rng.random_range(-1.0..1.0)).collect(),
        }
    }

    /// The two-head loss through the network against central differences of every parameter
    /// of the last two layers (the first layer's rule is the Mlp's own, tested in nn.rs).
    #[test]
    fn the_two_head_loss_gradient_matches_finite_differences() {
        for conditioned in [false, true] {
            let options = MoDqnConfig {
                conditioned,
                ..MoDqnConfig::default()
            };
            let mut rng = ChaCha8Rng::seed_from_u64(5);
            let agent = paper_sized(options, &mut rng).unwrap();
            let obs = observation(9).continuous;
            let (action, targets, weight) = (3, [0.4, -2.5], 0.3);
            let loss_of = |net: &Mlp| {
                let mut input = agent.scratch.input.clone();
                MoDqn::fill_input(&mut input, &obs, weight);
                let q = net.forward(&input, &mut net.workspace()).clone();
                two_head_loss(q.as_slice(), action, targets, &mut [0.0; 10])
            };
            let mut input = agent.scratch.input.clone();
            MoDqn::fill_input(&mut input, &obs, weight);
            let mut ws = agent.core.q.workspace();
            let q = agent.core.q.forward(&input, &mut ws).clone();
            let mut grad_out = vec![0.0; 10];
            two_head_loss(q.as_slice(), action, targets, &mut grad_out);
            assert!(grad_out.iter().filter(|g| **g != 0.0).count() == 2);
            let mut grads = agent.core.q.zero_grads();
            agent.core.q.backward(&mut ws, &grad_out, &mut grads);
            for layer in 1..agent.core.q.layers.len() {
                for index in (0..agent.core.q.layers[layer].w.len()).step_by(7) {
                    let h = 1e-6;
                    let mut plus = agent.core.q.clone();
                    plus.layers[layer].w.as_mut_slice()[index] += h;
                    let mut minus = agent.core.q.clone();
                    minus.layers[layer].w.as_mut_slice()[index] -= h;
                    let numeric = (loss_of(&plus) - loss_of(&minus)) / (2.0 * h);
                    let analytic = grads.layers[layer].w.as_slice()[index];
                    let scale = analytic.abs().max(numeric.abs()).max(1e-3);
                    assert!(
                        ((analytic - numeric) / scale).abs() < 1e-4,
                        "conditioned {conditioned}, layer {layer} [{index}]: {analytic} vs {numeric}"
                    );
                }
            }
        }
    }

    /// A hand-made network whose power head prefers action 0 and whose velocity head prefers
    /// action 4: the greedy action follows the weight at once, with no learning in between.
    #[test]
    fn a_weight_change_switches_the_greedy_action_where_the_heads_disagree() {
        for conditioned in [false, true] {
            let options = MoDqnConfig {
                conditioned,
                ..MoDqnConfig::default()
            };
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            let mut agent = paper_sized(options, &mut rng).unwrap();
            let last = agent.core.q.layers.last_mut().unwrap();
            last.w.fill(0.0);
            last.b
                .copy_from_slice(&[1.0, 0.5, 0.4, 0.3, 0.0, 0.0, 0.3, 0.4, 0.5, 1.0]);
            let obs = observation(2);
            assert_eq!(agent.greedy_action(&obs, 0.9), 0);
            assert_eq!(agent.greedy_action(&obs, 0.1), 4);
            assert_eq!(
                agent.greedy_action(&obs, 0.5),
                0,
                "a tie goes to the first action"
            );
            let belief = agent.belief(&obs, 0.9).unwrap();
            assert!((belief.value_u - 0.9).abs() < 1e-12);
            let mut explore = ChaCha8Rng::seed_from_u64(3);
            agent.core.config.exploration_initial_eps = 0.0;
            agent.core.config.exploration_final_eps = 0.0;
            assert_eq!(agent.act(&obs, 0.1, &mut explore), 4);
        }
    }

    /// Both heads bootstrap at the target network's scalarised greedy action: with power head
    /// [1, 0] and velocity head [0, 2] (two actions), w = 0.9 picks action 0 and the targets are
    /// r + gamma [1, 0]; w = 0.2 picks action 1 and r + gamma [0, 2].
    #[test]
    fn the_targets_bootstrap_both_heads_at_the_scalarised_greedy_action() {
        let q = [1.0, 0.0, 0.0, 2.0];
        assert_eq!(scalarized_greedy(&q, 0.9).0, 0);
        assert_eq!(scalarized_greedy(&q, 0.2).0, 1);
        // eq. (21)'s per-objective maximum would bootstrap [1, 2] at every weight.
        let (best, value) = scalarized_greedy(&q, 0.5);
        assert_eq!((best, value), (1, 1.0));
    }

    #[test]
    fn bad_relabel_weights_are_refused_naming_the_key() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let options = MoDqnConfig {
            conditioned: true,
            relabel_weights: vec![0.5, 1.5],
        };
        let err = paper_sized(options, &mut rng).unwrap_err();
        assert!(
            err.to_string().contains("mo_dqn.relabel_weights[1]"),
            "{err}"
        );
    }
}
