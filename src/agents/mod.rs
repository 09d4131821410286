//! Learners. All of them implement [`Agent`]: they see the same observation (the fuzzy state and the
//! continuous joint state), choose one of the same actions, and learn from the same transitions.
//!
//! The weight `w` reaches a single-objective learner only through `Transition::reward_u`;
//! FI-MORL also reads it to scalarise its two Q-tables when choosing actions.

pub mod deep;
pub mod episode;
pub mod mo_dqn;
pub mod mo_ec;
pub(crate) mod nn;
pub use nn::MAX_ACTIONS;
pub mod registry;
pub use registry::{Hyperparameters, Method};
pub mod tabular;

pub use crate::env::Observation;
use crate::error::Result;
use rand_chacha::ChaCha8Rng;

/// A learner's action count must fit the policy heads' fixed buffers.
fn check_action_count(actions: usize) -> Result<()> {
    crate::ensure!(
        (1..=nn::MAX_ACTIONS).contains(&actions),
        "gait.actions_deg",
        format!("{actions} actions"),
        "must hold 1 to {} actions",
        nn::MAX_ACTIONS
    );
    Ok(())
}

/// A discount factor in `[0, 1)`, named by its dotted key.
fn check_discount(key: String, gamma: f64) -> Result<()> {
    crate::ensure!((0.0..1.0).contains(&gamma), key, gamma, "must be in [0, 1)");
    Ok(())
}

/// A finite positive value (learning rates, clip norms), named by its dotted key.
fn check_positive(key: String, value: f64) -> Result<()> {
    crate::ensure!(
        value.is_finite() && value > 0.0,
        key,
        value,
        "must be positive"
    );
    Ok(())
}

/// A probability in `[0, 1]`, named by its dotted key.
fn check_unit_interval(key: String, value: f64) -> Result<()> {
    crate::ensure!(
        (0.0..=1.0).contains(&value),
        key,
        value,
        "must be in [0, 1]"
    );
    Ok(())
}

/// A count of at least one, named by its dotted key.
fn check_at_least_one(key: String, value: u64) -> Result<()> {
    crate::ensure!(value >= 1, key, value, "must be at least 1");
    Ok(())
}

/// One slot's experience.
#[derive(Debug, Clone, PartialEq)]
pub struct Transition<'a> {
    /// Observation the action was chosen in.
    pub observation: &'a Observation,
    /// Index of the action taken.
    pub action: usize,
    /// Per-objective rewards `[R1, R2] = [f_p, f_v]` (eq. 14).
    pub rewards: [f64; 2],
    /// Scalarised reward `U = w f_p + (1 - w) f_v` (eq. 22).
    pub reward_u: f64,
    /// Observation after the slot.
    pub next_observation: &'a Observation,
    /// The episode ended by reaching the goal (no bootstrapping past it). Truncation at the slot
    /// cap is not terminal.
    pub terminal: bool,
    /// The episode ends after this slot (goal or slot cap); the next `act` sees a reset robot.
    pub episode_end: bool,
}

/// A learner behind the experiment runner.
///
/// Each task owns one agent and one RNG; the agent must draw randomness only from the RNG it is
/// given, so that a task's results depend on its seed alone.
pub trait Agent: Send {
    /// Chooses an action index for `observation` under weight `weight`.
    fn act(&mut self, observation: &Observation, weight: f64, rng: &mut ChaCha8Rng) -> usize;
    /// The action the learned policy prefers, without exploration (for evaluation).
    fn greedy_action(&self, observation: &Observation, weight: f64) -> usize;
    /// Learns from one transition.
    fn learn(&mut self, transition: &Transition<'_>, weight: f64, rng: &mut ChaCha8Rng);
    /// Called after an episode's last transition.
    fn end_episode(&mut self, _rng: &mut ChaCha8Rng) {}
    /// A deep copy, used to fork a shared schedule prefix into several scenarios.
    fn boxed_clone(&self) -> Box<dyn Agent>;
    /// What the learner believes about `observation` under `weight` (`diagnostics.parquet`);
    /// `None` (the default) for an agent without a value estimate, which gets no diagnostics.
    fn belief(&self, _observation: &Observation, _weight: f64) -> Option<Belief> {
        None
    }
    /// Per fuzzy state, what a tabular learner knows (empty for the deep learners).
    fn state_beliefs(&self, _weight: f64) -> Vec<StateBelief> {
        Vec::new()
    }
}

/// A learner's own view of one observation (docs/DESIGN.md, "Learner diagnostics").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Belief {
    /// The learner's estimate of the discounted return of acting greedily from here, in units of
    /// U: `max_a [w Q1 + (1 - w) Q2]` (FI-MORL, FI-MORL-S), `max_a Q` (FI-SORL, DQN), `V` (PPO,
    /// AC, VPG).
    pub value_u: f64,
    /// The discount the estimate uses.
    pub discount: f64,
    /// Best minus second-best action value (value learners), U.
    pub q_gap_u: Option<f64>,
    /// Entropy of the policy's action distribution (policy learners), nats.
    pub entropy_nats: Option<f64>,
}

/// What a tabular learner knows about one fuzzy state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateBelief {
    /// Learning updates made from this state so far.
    pub visits: u64,
    /// Greedy action at the weight asked for.
    pub greedy_action: usize,
    /// Estimated value of the greedy action, U (as [`Belief::value_u`]).
    pub value_u: f64,
    /// Eq. (21)'s bootstrap bias at this state (FI-MORL's two tables only):
    /// `w max Q1 + (1 - w) max Q2 - max [w Q1 + (1 - w) Q2]`, U.
    pub bias_u: Option<f64>,
}

/// Best minus second-best of `values` (0 for a single value).
fn top_gap(values: impl IntoIterator<Item = f64>) -> f64 {
    let (mut best, mut second) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    for v in values {
        if v > best {
            second = best;
            best = v;
        } else if v > second {
            second = v;
        }
    }
    if second.is_finite() {
        best - second
    } else {
        0.0
    }
}

impl Clone for Box<dyn Agent> {
    fn clone(&self) -> Self {
        self.boxed_clone()
    }
}
