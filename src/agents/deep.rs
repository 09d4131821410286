//! Deep single-objective baselines on the 24-value continuous state (docs/DESIGN.md, "Objectives
//! and observations"), reward U: DQN, and the on-policy family PPO, advantage actor-critic (AC) and
//! REINFORCE with a value baseline (VPG), which share one rollout buffer and differ in their update.
//!
//! Defaults follow Stable-Baselines3 (v2) where it has the algorithm, rescaled where our runs are
//! far shorter than SB3's intended millions of steps; every deviation is noted on its field.
//! The discount is 0.9 for all, the tabular learners' value, so every method discounts the same
//! per-slot objective.

use super::nn::{self, Activation, Adam, Mlp, MlpGrads, Workspace};
use super::{check_at_least_one, check_discount, check_positive, check_unit_interval};
use super::{top_gap, Agent, Belief, Observation, Transition};
use crate::env::Spaces;
use crate::error::Result;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Hidden layers of every network (SB3's default `net_arch`).
const HIDDEN: [usize; 2] = [64, 64];

/// Layer sizes of a network of `inputs` inputs and `outputs` outputs.
pub(crate) fn layer_sizes_of(inputs: usize, outputs: usize) -> [usize; 4] {
    [inputs, HIDDEN[0], HIDDEN[1], outputs]
}

/// Layer sizes of a network over `spaces`' observation with `outputs` outputs.
fn layer_sizes(spaces: &Spaces, outputs: usize) -> [usize; 4] {
    layer_sizes_of(spaces.observation_len, outputs)
}

/// `[dqn]`: DQN hyperparameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DqnConfig {
    /// Adam learning rate (SB3: 1e-4).
    pub learning_rate: f64,
    /// Replay capacity in slots (SB3: 1e6; ours holds a whole run).
    pub buffer_size: usize,
    /// Slots before learning starts (SB3: 100).
    pub learning_starts: u64,
    /// Minibatch size (SB3: 32).
    pub batch_size: usize,
    /// Discount.
    pub gamma: f64,
    /// Slots between gradient steps (SB3: 4).
    pub train_freq: u64,
    /// Gradient steps per update (SB3: 1).
    pub gradient_steps: usize,
    /// Slots between target-network syncs (SB3: 10000; ours 1000 for runs of ~1e5 slots).
    pub target_update_interval: u64,
    /// Initial exploration rate (SB3: 1.0).
    pub exploration_initial_eps: f64,
    /// Final exploration rate (SB3: 0.05).
    pub exploration_final_eps: f64,
    /// Slots over which epsilon decays linearly (SB3: 10 % of the run; ours fixed).
    pub exploration_slots: u64,
    /// Gradient-norm clip (SB3: 10).
    pub max_grad_norm: f64,
}

impl Default for DqnConfig {
    fn default() -> Self {
        DqnConfig {
            learning_rate: 1e-4,
            buffer_size: 100_000,
            learning_starts: 100,
            batch_size: 32,
            gamma: 0.9,
            train_freq: 4,
            gradient_steps: 1,
            target_update_interval: 1000,
            exploration_initial_eps: 1.0,
            exploration_final_eps: 0.05,
            exploration_slots: 5000,
            max_grad_norm: 10.0,
        }
    }
}

impl DqnConfig {
    /// Checks every value, naming keys under `dqn`.
    pub fn validate(&self) -> Result<()> {
        let key = |field: &str| format!("dqn.{field}");
        check_positive(key("learning_rate"), self.learning_rate)?;
        check_discount(key("gamma"), self.gamma)?;
        check_positive(key("max_grad_norm"), self.max_grad_norm)?;
        check_at_least_one(key("buffer_size"), self.buffer_size as u64)?;
        crate::ensure!(
            self.batch_size >= 1 && self.batch_size <= self.buffer_size,
            key("batch_size"),
            self.batch_size,
            "must be in 1..=buffer_size"
        );
        check_at_least_one(key("train_freq"), self.train_freq)?;
        check_at_least_one(key("target_update_interval"), self.target_update_interval)?;
        check_unit_interval(key("exploration_initial_eps"), self.exploration_initial_eps)?;
        check_unit_interval(key("exploration_final_eps"), self.exploration_final_eps)
    }
}

/// DQN's replay buffer and its clock (SB3's): one transition per slot, the oldest overwritten once
/// the buffer is full, and when gradient steps and target-network syncs are due. DQN and MO-DQN
/// share it, with their own transitions.
#[derive(Debug, Clone)]
pub(crate) struct Replay<T> {
    buffer: Vec<T>,
    next_slot: usize,
    slots: u64,
}

impl<T> Replay<T> {
    pub(crate) fn new(config: &DqnConfig) -> Replay<T> {
        Replay {
            buffer: Vec::with_capacity(config.buffer_size.min(1 << 16)),
            next_slot: 0,
            slots: 0,
        }
    }

    /// Stores one slot's `item`; returns the gradient steps due now and whether the target
    /// network syncs after them.
    pub(crate) fn record(&mut self, config: &DqnConfig, item: T) -> (usize, bool) {
        if self.buffer.len() < config.buffer_size {
            self.buffer.push(item);
        } else {
            self.buffer[self.next_slot] = item;
        }
        self.next_slot = (self.next_slot + 1) % config.buffer_size;
        self.slots += 1;
        let train =
            self.slots >= config.learning_starts && self.slots.is_multiple_of(config.train_freq);
        (
            if train { config.gradient_steps } else { 0 },
            self.slots.is_multiple_of(config.target_update_interval),
        )
    }

    /// A stored transition drawn uniformly.
    pub(crate) fn sample(&self, rng: &mut ChaCha8Rng) -> &T {
        &self.buffer[rng.random_range(0..self.buffer.len())]
    }

    /// The exploration rate after the slots recorded so far (linear decay, then constant).
    pub(crate) fn epsilon(&self, config: &DqnConfig) -> f64 {
        let progress = (self.slots as f64 / config.exploration_slots.max(1) as f64).min(1.0);
        config.exploration_initial_eps
            + progress * (config.exploration_final_eps - config.exploration_initial_eps)
    }
}

/// One stored transition of a replay; `R` is its reward (DQN's U, MO-DQN's `[f_p, f_v]`).
#[derive(Debug, Clone)]
pub(crate) struct Stored<R> {
    pub(crate) observation: Vec<f64>,
    pub(crate) action: usize,
    pub(crate) reward: R,
    pub(crate) next: Vec<f64>,
    pub(crate) terminal: bool,
}

impl<R> Stored<R> {
    /// `t` with the reward the learner stores.
    pub(crate) fn of(t: &Transition<'_>, reward: R) -> Stored<R> {
        Stored {
            observation: t.observation.continuous.clone(),
            action: t.action,
            reward,
            next: t.next_observation.continuous.clone(),
            terminal: t.terminal,
        }
    }
}

/// What DQN and MO-DQN share: the Q and target networks, Adam, the gradient and activation
/// buffers, and the replay with its clock. Each learner adds its own transitions, targets and
/// loss (`accumulate` of [`QLearner::record`]).
#[derive(Debug, Clone)]
pub(crate) struct QLearner<T> {
    pub(crate) config: DqnConfig,
    pub(crate) q: Mlp,
    pub(crate) target: Mlp,
    adam: Adam,
    pub(crate) grads: MlpGrads,
    pub(crate) workspace: Workspace,
    pub(crate) replay: Replay<T>,
}

impl<T> QLearner<T> {
    /// A Q network of `sizes` (ReLU, SB3's DQN default) and its target copy, from `rng`.
    pub(crate) fn new(config: DqnConfig, sizes: &[usize], rng: &mut ChaCha8Rng) -> QLearner<T> {
        let q = Mlp::new(sizes, Activation::Relu, 1.0, rng);
        let mut target = q.clone();
        target.copy_params_from(&q);
        QLearner {
            adam: Adam::new(&q, config.learning_rate),
            grads: q.zero_grads(),
            workspace: q.workspace(),
            replay: Replay::new(&config),
            config,
            q,
            target,
        }
    }

    /// With the current exploration rate's probability, a uniformly random one of `actions`.
    pub(crate) fn explore(&self, actions: usize, rng: &mut ChaCha8Rng) -> Option<usize> {
        (rng.random::<f64>() < self.replay.epsilon(&self.config))
            .then(|| rng.random_range(0..actions))
    }

    /// Stores one slot's `item`, then runs the gradient steps now due and syncs the target
    /// network when due. `accumulate` adds one minibatch's gradients into `grads` and returns how
    /// many samples it added; their mean, clipped, is Adam's step.
    pub(crate) fn record(
        &mut self,
        item: T,
        rng: &mut ChaCha8Rng,
        mut accumulate: impl FnMut(&mut Self, &mut ChaCha8Rng) -> usize,
    ) {
        let (gradient_steps, sync) = self.replay.record(&self.config, item);
        for _ in 0..gradient_steps {
            self.grads.clear();
            let samples = accumulate(self, rng);
            self.grads.scale(1.0 / samples as f64);
            self.grads.clip_norm(self.config.max_grad_norm);
            self.adam.step(&mut self.q, &self.grads);
        }
        if sync {
            self.target.copy_params_from(&self.q);
        }
    }
}

/// Deep Q-network: replay buffer, target network, epsilon-greedy with linear decay, Huber loss.
#[derive(Debug, Clone)]
pub struct Dqn {
    core: QLearner<Stored<f64>>,
    grad_out: Vec<f64>,
}

impl Dqn {
    /// Q and target networks initialised from `rng`; `config` is validated first (a zero
    /// `train_freq` or `batch_size` would fail later inside `learn`).
    pub fn new(config: DqnConfig, spaces: &Spaces, rng: &mut ChaCha8Rng) -> Result<Dqn> {
        config.validate()?;
        super::check_action_count(spaces.actions)?;
        Ok(Dqn {
            core: QLearner::new(config, &layer_sizes(spaces, spaces.actions), rng),
            grad_out: vec![0.0; spaces.actions],
        })
    }

    /// One minibatch's gradients of the Huber loss against `r + gamma max_a Q'(s', a)`.
    fn accumulate(
        core: &mut QLearner<Stored<f64>>,
        grad_out: &mut [f64],
        rng: &mut ChaCha8Rng,
    ) -> usize {
        let batch = core.config.batch_size;
        for _ in 0..batch {
            let sample = core.replay.sample(rng);
            let future = if sample.terminal {
                0.0
            } else {
                core.target.forward(&sample.next, &mut core.workspace).max()
            };
            let target = sample.reward + core.config.gamma * future;
            let q = core.q.forward(&sample.observation, &mut core.workspace)[sample.action];
            let (_, dq) = nn::huber(q, target);
            grad_out.fill(0.0);
            grad_out[sample.action] = dq;
            core.q
                .backward(&mut core.workspace, grad_out, &mut core.grads);
        }
        batch
    }
}

impl Agent for Dqn {
    fn act(&mut self, observation: &Observation, _weight: f64, rng: &mut ChaCha8Rng) -> usize {
        let core = &mut self.core;
        core.explore(core.q.outputs(), rng).unwrap_or_else(|| {
            let q = core.q.forward(&observation.continuous, &mut core.workspace);
            crate::math::argmax(q.iter().copied())
        })
    }

    /// Evaluation only: a fresh workspace (four short vectors), so training's buffers and the
    /// network are untouched.
    fn greedy_action(&self, observation: &Observation, _weight: f64) -> usize {
        self.core.q.argmax_output(&observation.continuous)
    }

    fn belief(&self, observation: &Observation, _weight: f64) -> Option<Belief> {
        let q = &self.core.q;
        let q = q
            .forward(&observation.continuous, &mut q.workspace())
            .clone();
        Some(Belief {
            value_u: q.max(),
            discount: self.core.config.gamma,
            q_gap_u: Some(top_gap(q.iter().copied())),
            entropy_nats: None,
        })
    }

    fn learn(&mut self, t: &Transition<'_>, _weight: f64, rng: &mut ChaCha8Rng) {
        let stored = Stored::of(t, t.reward_u);
        let grad_out = &mut self.grad_out;
        self.core.record(stored, rng, |core, rng| {
            Dqn::accumulate(core, grad_out, rng)
        });
    }

    fn boxed_clone(&self) -> Box<dyn Agent> {
        Box::new(self.clone())
    }
}

/// How many slots an on-policy learner collects before an update (config key `n_steps`, a
/// number: 0 is [`Rollout::Episode`], as Spinning Up's VPG; N is `Slots(N)`, as SB3's
/// `n_steps`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(from = "usize", into = "usize")]
pub enum Rollout {
    /// One rollout per episode, updated at its end.
    Episode,
    /// A fixed number of slots, across episode ends.
    Slots(usize),
}

impl Rollout {
    /// The most slots a rollout holds when episodes have at most `max_slots` slots (a rollout
    /// of one episode holds the whole episode).
    #[must_use]
    pub fn most_slots(self, max_slots: usize) -> usize {
        match self {
            Rollout::Episode => max_slots,
            Rollout::Slots(n) => n,
        }
    }
}

impl From<usize> for Rollout {
    fn from(n_steps: usize) -> Rollout {
        match n_steps {
            0 => Rollout::Episode,
            n => Rollout::Slots(n),
        }
    }
}

impl From<Rollout> for usize {
    fn from(rollout: Rollout) -> usize {
        match rollout {
            Rollout::Episode => 0,
            Rollout::Slots(n) => n,
        }
    }
}

/// The minibatch of each gradient step (config key `batch_size`, a number: 0 is the whole
/// rollout).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(from = "usize", into = "usize")]
pub enum Minibatch {
    /// The whole rollout in one step.
    WholeRollout,
    /// Minibatches of this many slots (the last may be smaller).
    Size(usize),
}

impl From<usize> for Minibatch {
    fn from(batch_size: usize) -> Minibatch {
        match batch_size {
            0 => Minibatch::WholeRollout,
            n => Minibatch::Size(n),
        }
    }
}

impl From<Minibatch> for usize {
    fn from(batch: Minibatch) -> usize {
        match batch {
            Minibatch::WholeRollout => 0,
            Minibatch::Size(n) => n,
        }
    }
}

/// The policy loss (config key `clip_range`, a number: 0 is the plain policy gradient).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "f64", into = "f64")]
pub enum PolicyLoss {
    /// The policy gradient (AC, VPG).
    Plain,
    /// PPO's clipped surrogate with this clip range.
    Clipped(f64),
}

impl From<f64> for PolicyLoss {
    fn from(clip_range: f64) -> PolicyLoss {
        if clip_range == 0.0 {
            PolicyLoss::Plain
        } else {
            PolicyLoss::Clipped(clip_range)
        }
    }
}

impl From<PolicyLoss> for f64 {
    fn from(loss: PolicyLoss) -> f64 {
        match loss {
            PolicyLoss::Plain => 0.0,
            PolicyLoss::Clipped(range) => range,
        }
    }
}

/// Hyperparameters of the on-policy learners (`[ppo]`, `[ac]`, `[vpg]`). Keys missing from a
/// section take that algorithm's defaults (filled in when the config is loaded).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OnPolicyConfig {
    /// Adam learning rate of the policy.
    pub learning_rate: f64,
    /// Adam learning rate of the value network (the same as the policy's in SB3).
    pub value_learning_rate: f64,
    /// Slots per rollout (`n_steps`).
    pub n_steps: Rollout,
    /// Minibatch size (`batch_size`).
    pub batch_size: Minibatch,
    /// Passes over each rollout.
    pub n_epochs: usize,
    /// Extra value-only passes per rollout (Spinning Up's VPG fits the baseline harder).
    pub value_epochs: usize,
    /// Discount.
    pub gamma: f64,
    /// GAE lambda (1 = Monte Carlo returns with a bootstrap at truncation).
    pub gae_lambda: f64,
    /// The policy loss (`clip_range`).
    pub clip_range: PolicyLoss,
    /// Entropy bonus coefficient.
    pub ent_coef: f64,
    /// Normalise advantages per minibatch.
    pub normalize_advantage: bool,
    /// Gradient-norm clip per network.
    pub max_grad_norm: f64,
}

impl Default for OnPolicyConfig {
    fn default() -> Self {
        OnPolicyConfig::ppo()
    }
}

impl OnPolicyConfig {
    /// SB3's PPO defaults, with `n_steps` 512 instead of 2048 so a short run makes many updates.
    #[must_use]
    pub fn ppo() -> OnPolicyConfig {
        OnPolicyConfig {
            learning_rate: 3e-4,
            value_learning_rate: 3e-4,
            n_steps: Rollout::Slots(512),
            batch_size: Minibatch::Size(64),
            n_epochs: 10,
            value_epochs: 0,
            gamma: 0.9,
            gae_lambda: 0.95,
            clip_range: PolicyLoss::Clipped(0.2),
            ent_coef: 0.0,
            normalize_advantage: true,
            max_grad_norm: 0.5,
        }
    }

    /// SB3's A2C defaults (5-step returns, lr 7e-4, no advantage normalisation), with Adam instead
    /// of SB3's RMSprop, as the issue asks for Adam everywhere.
    #[must_use]
    pub fn ac() -> OnPolicyConfig {
        OnPolicyConfig {
            learning_rate: 7e-4,
            value_learning_rate: 7e-4,
            n_steps: Rollout::Slots(5),
            batch_size: Minibatch::WholeRollout,
            n_epochs: 1,
            value_epochs: 0,
            gamma: 0.9,
            gae_lambda: 1.0,
            clip_range: PolicyLoss::Plain,
            ent_coef: 0.0,
            normalize_advantage: false,
            max_grad_norm: 0.5,
        }
    }

    /// REINFORCE with a value baseline after Spinning Up's VPG: one update per episode, policy lr
    /// 3e-4, value lr 1e-3 with extra value passes, normalised advantages.
    #[must_use]
    pub fn vpg() -> OnPolicyConfig {
        OnPolicyConfig {
            learning_rate: 3e-4,
            value_learning_rate: 1e-3,
            n_steps: Rollout::Episode,
            batch_size: Minibatch::WholeRollout,
            n_epochs: 1,
            value_epochs: 10,
            gamma: 0.9,
            gae_lambda: 1.0,
            clip_range: PolicyLoss::Plain,
            ent_coef: 0.0,
            normalize_advantage: true,
            max_grad_norm: 0.5,
        }
    }
}

impl OnPolicyConfig {
    /// Checks every value, naming keys under `section` (`ppo`, `ac` or `vpg`).
    pub fn validate(&self, section: &str) -> Result<()> {
        let key = |field: &str| format!("{section}.{field}");
        check_positive(key("learning_rate"), self.learning_rate)?;
        check_discount(key("gamma"), self.gamma)?;
        check_positive(key("max_grad_norm"), self.max_grad_norm)?;
        check_positive(key("value_learning_rate"), self.value_learning_rate)?;
        check_unit_interval(key("gae_lambda"), self.gae_lambda)?;
        if let PolicyLoss::Clipped(range) = self.clip_range {
            crate::ensure!(
                range > 0.0 && range < 1.0,
                key("clip_range"),
                range,
                "must be in [0, 1)"
            );
        }
        check_at_least_one(key("n_epochs"), self.n_epochs as u64)?;
        crate::ensure!(
            self.ent_coef >= 0.0 && self.ent_coef.is_finite(),
            key("ent_coef"),
            self.ent_coef,
            "must be >= 0"
        );
        Ok(())
    }
}

/// One slot of a rollout.
#[derive(Debug, Clone)]
struct Step {
    observation: Vec<f64>,
    action: usize,
    log_prob: f64,
    value: f64,
    reward: f64,
    /// Value to bootstrap from when the episode ends after this slot (0 if terminal).
    end_value: Option<f64>,
    advantage: f64,
    ret: f64,
}

/// PPO, AC and VPG: a categorical policy network and a value network (separate 2x64 tanh MLPs, as
/// SB3's `MlpPolicy`), trained on rollouts of their own experience.
#[derive(Debug, Clone)]
pub struct OnPolicy {
    config: OnPolicyConfig,
    policy: Mlp,
    value: Mlp,
    policy_adam: Adam,
    value_adam: Adam,
    policy_grads: MlpGrads,
    value_grads: MlpGrads,
    policy_workspace: Workspace,
    value_workspace: Workspace,
    rollout: Vec<Step>,
    pending: Option<(f64, f64)>,
    grad_logits: Vec<f64>,
    logits: Vec<f64>,
    order: Vec<usize>,
}

impl OnPolicy {
    /// Networks initialised from `rng`; the policy head starts near uniform (gain 0.01, as SB3).
    /// `config` is validated first, its keys named under `on_policy`.
    pub fn new(config: OnPolicyConfig, spaces: &Spaces, rng: &mut ChaCha8Rng) -> Result<OnPolicy> {
        config.validate("on_policy")?;
        let actions = spaces.actions;
        super::check_action_count(actions)?;
        let policy = Mlp::new(&layer_sizes(spaces, actions), Activation::Tanh, 0.01, rng);
        let value = Mlp::new(&layer_sizes(spaces, 1), Activation::Tanh, 1.0, rng);
        Ok(OnPolicy {
            policy_adam: Adam::new(&policy, config.learning_rate),
            value_adam: Adam::new(&value, config.value_learning_rate),
            policy_grads: policy.zero_grads(),
            value_grads: value.zero_grads(),
            policy_workspace: policy.workspace(),
            value_workspace: value.workspace(),
            rollout: Vec::with_capacity(usize::from(config.n_steps).max(64)),
            pending: None,
            grad_logits: vec![0.0; actions],
            logits: vec![0.0; actions],
            order: Vec::new(),
            config,
            policy,
            value,
        })
    }

    fn value_of(&mut self, observation: &[f64]) -> f64 {
        self.value.forward(observation, &mut self.value_workspace)[0]
    }

    /// GAE(lambda) advantages and returns over the rollout; chains break at episode ends, which
    /// bootstrap from the stored end value.
    fn compute_advantages(&mut self, last_value: f64) {
        let (gamma, lambda) = (self.config.gamma, self.config.gae_lambda);
        let mut next_advantage = 0.0;
        let mut next_value = last_value;
        for step in self.rollout.iter_mut().rev() {
            if let Some(end) = step.end_value {
                next_value = end;
                next_advantage = 0.0;
            }
            let delta = step.reward + gamma * next_value - step.value;
            step.advantage = delta + gamma * lambda * next_advantage;
            step.ret = step.advantage + step.value;
            next_advantage = step.advantage;
            next_value = step.value;
        }
    }

    fn update(&mut self, last_value: f64, rng: &mut ChaCha8Rng) {
        self.compute_advantages(last_value);
        let n = self.rollout.len();
        let batch = match self.config.batch_size {
            Minibatch::WholeRollout => n,
            Minibatch::Size(size) => size.min(n),
        };
        self.order.clear();
        self.order.extend(0..n);
        for epoch in 0..self.config.n_epochs.max(self.config.value_epochs) {
            // Fisher-Yates with the task's RNG: deterministic minibatches
            for i in (1..n).rev() {
                self.order.swap(i, rng.random_range(0..=i));
            }
            let train_policy = epoch < self.config.n_epochs;
            let train_value = epoch < self.config.n_epochs.max(self.config.value_epochs);
            for start in (0..n).step_by(batch) {
                let end = (start + batch).min(n);
                self.minibatch(start, end, train_policy, train_value);
            }
        }
        self.rollout.clear();
    }

    fn minibatch(&mut self, start: usize, end: usize, train_policy: bool, train_value: bool) {
        let indices = &self.order[start..end];
        let (mut mean, mut sd) = (0.0, 1.0);
        if self.config.normalize_advantage && indices.len() > 1 {
            let m = indices.len() as f64;
            mean = indices
                .iter()
                .map(|&i| self.rollout[i].advantage)
                .sum::<f64>()
                / m;
            let var = indices
                .iter()
                .map(|&i| (self.rollout[i].advantage - mean).powi(2))
                .sum::<f64>()
                / (m - 1.0);
            sd = var.sqrt() + 1e-8;
        }
        self.policy_grads.clear();
        self.value_grads.clear();
        for &i in indices {
            let step = &self.rollout[i];
            if train_policy {
                let advantage = (step.advantage - mean) / sd;
                let out = self
                    .policy
                    .forward(&step.observation, &mut self.policy_workspace);
                self.logits.copy_from_slice(out.as_slice());
                let logits = &self.logits;
                if let PolicyLoss::Clipped(clip_range) = self.config.clip_range {
                    nn::ppo_clip_loss(
                        logits,
                        step.action,
                        step.log_prob,
                        advantage,
                        clip_range,
                        self.config.ent_coef,
                        &mut self.grad_logits,
                    );
                } else {
                    nn::policy_gradient_loss(
                        logits,
                        step.action,
                        advantage,
                        self.config.ent_coef,
                        &mut self.grad_logits,
                    );
                }
                self.policy.backward(
                    &mut self.policy_workspace,
                    &self.grad_logits,
                    &mut self.policy_grads,
                );
            }
            if train_value {
                let v = self
                    .value
                    .forward(&step.observation, &mut self.value_workspace)[0];
                let (_, dv) = nn::mse(v, step.ret);
                self.value
                    .backward(&mut self.value_workspace, &[dv], &mut self.value_grads);
            }
        }
        let scale = 1.0 / indices.len() as f64;
        if train_policy {
            self.policy_grads.scale(scale);
            self.policy_grads.clip_norm(self.config.max_grad_norm);
            self.policy_adam.step(&mut self.policy, &self.policy_grads);
        }
        if train_value {
            self.value_grads.scale(scale);
            self.value_grads.clip_norm(self.config.max_grad_norm);
            self.value_adam.step(&mut self.value, &self.value_grads);
        }
    }
}

impl Agent for OnPolicy {
    fn act(&mut self, observation: &Observation, _weight: f64, rng: &mut ChaCha8Rng) -> usize {
        let logits = self
            .policy
            .forward(&observation.continuous, &mut self.policy_workspace);
        let (action, log_prob) = nn::sample_categorical(logits.as_slice(), rng);
        let value = self.value_of(&observation.continuous);
        self.pending = Some((log_prob, value));
        action
    }

    /// Evaluation only: a fresh workspace, so training's buffers and the network are untouched.
    fn greedy_action(&self, observation: &Observation, _weight: f64) -> usize {
        self.policy.argmax_output(&observation.continuous)
    }

    fn belief(&self, observation: &Observation, _weight: f64) -> Option<Belief> {
        let logits = self
            .policy
            .forward(&observation.continuous, &mut self.policy.workspace())
            .clone();
        let value = self
            .value
            .forward(&observation.continuous, &mut self.value.workspace())[0];
        Some(Belief {
            value_u: value,
            discount: self.config.gamma,
            q_gap_u: None,
            entropy_nats: Some(nn::softmax_entropy(logits.as_slice())),
        })
    }

    fn learn(&mut self, t: &Transition<'_>, _weight: f64, rng: &mut ChaCha8Rng) {
        let (log_prob, value) = match self.pending.take() {
            Some(pending) => pending,
            None => {
                let logits = self
                    .policy
                    .forward(&t.observation.continuous, &mut self.policy_workspace);
                let logp = nn::log_prob(logits.as_slice(), t.action);
                (logp, self.value_of(&t.observation.continuous))
            }
        };
        let end_value = t.episode_end.then(|| {
            if t.terminal {
                0.0
            } else {
                self.value_of(&t.next_observation.continuous)
            }
        });
        self.rollout.push(Step {
            observation: t.observation.continuous.clone(),
            action: t.action,
            log_prob,
            value,
            reward: t.reward_u,
            end_value,
            advantage: 0.0,
            ret: 0.0,
        });
        let full = match self.config.n_steps {
            Rollout::Episode => t.episode_end,
            Rollout::Slots(n) => self.rollout.len() >= n,
        };
        if full {
            let last_value = if t.terminal {
                0.0
            } else {
                self.value_of(&t.next_observation.continuous)
            };
            self.update(last_value, rng);
        }
    }

    fn boxed_clone(&self) -> Box<dyn Agent> {
        Box::new(self.clone())
    }
}
