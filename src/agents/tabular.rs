//! FI-MORL (two Q-tables, eq. 21), FI-MORL-S (the same tables with the scalarised bootstrap) and
//! FI-SORL (one Q-table, eq. 16 with reward eq. 22) on the 81 fuzzy states.

use super::{top_gap, Agent, Belief, Observation, StateBelief, Transition};
use crate::env::Spaces;
use crate::error::Result;
use crate::math::argmax;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// How a two-table learner bootstraps the next state's value: the difference between FI-MORL
/// (the paper's) and FI-MORL-S (docs/DESIGN.md, "Equations to code").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Bootstrap {
    /// The paper's eq. (21): each table bootstraps its own `max_a Q_i(s', a)`.
    PerObjective,
    /// Both tables bootstrap `a* = argmax_a [w Q1 + (1 - w) Q2](s', a)` (Van Moffaert et al. 2013).
    Scalarized,
}

/// Hyperparameters shared by the tabular learners (`[tabular]` in a config).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TabularConfig {
    /// Learning rate `alpha`.
    pub alpha: f64,
    /// Discount factor `gamma`.
    pub gamma: f64,
    /// Exploration rate `epsilon`.
    pub epsilon: f64,
    /// Q-values start uniform in `[0, init_scale)`. The default, 10 = 1 / (1 - gamma) for the
    /// default gamma, is the largest discounted value a `[0, 1]` reward can reach: optimistic,
    /// so every action is tried in every visited state before the values settle.
    pub init_scale: f64,
}

impl Default for TabularConfig {
    /// The paper's epsilon 0.1; alpha 0.1 and gamma 0.9 are this project's choice (the paper
    /// states no values for them; docs/DESIGN.md, "Learning set-up"); optimistic random initial
    /// values.
    fn default() -> Self {
        TabularConfig {
            alpha: 0.1,
            gamma: 0.9,
            epsilon: 0.1,
            init_scale: 10.0,
        }
    }
}

impl TabularConfig {
    /// Checks every value, naming keys under `section` (e.g. `tabular`).
    pub fn validate(&self, section: &str) -> Result<()> {
        let key = |field: &str| format!("{section}.{field}");
        crate::ensure!(
            self.alpha > 0.0 && self.alpha <= 1.0,
            key("alpha"),
            self.alpha,
            "must be in (0, 1]"
        );
        super::check_discount(key("gamma"), self.gamma)?;
        super::check_unit_interval(key("epsilon"), self.epsilon)?;
        crate::ensure!(
            self.init_scale >= 0.0 && self.init_scale.is_finite(),
            key("init_scale"),
            self.init_scale,
            "must be >= 0"
        );
        Ok(())
    }
}

/// A `states x actions` table of values.
#[derive(Debug, Clone, PartialEq)]
pub struct QTable {
    values: Vec<f64>,
    actions: usize,
}

impl QTable {
    /// A table over `spaces`' fuzzy states and actions with entries uniform in `[0, scale)`.
    pub fn random(spaces: &Spaces, scale: f64, rng: &mut ChaCha8Rng) -> QTable {
        let actions = spaces.actions;
        let values = (0..spaces.states * actions)
            .map(|_| {
                if scale > 0.0 {
                    rng.random_range(0.0..scale)
                } else {
                    0.0
                }
            })
            .collect();
        QTable { values, actions }
    }

    /// The fuzzy states it has a row for.
    #[must_use]
    pub fn states(&self) -> usize {
        self.values.len() / self.actions
    }

    /// The values of every action in `state`.
    #[must_use]
    pub fn row(&self, state: usize) -> &[f64] {
        &self.values[state * self.actions..(state + 1) * self.actions]
    }

    fn update(&mut self, state: usize, action: usize, target: f64, alpha: f64) {
        let q = &mut self.values[state * self.actions + action];
        *q = (1.0 - alpha) * *q + alpha * target;
    }
}

fn epsilon_greedy(
    epsilon: f64,
    actions: usize,
    greedy: impl FnOnce() -> usize,
    rng: &mut ChaCha8Rng,
) -> usize {
    if rng.random::<f64>() < epsilon {
        rng.random_range(0..actions)
    } else {
        greedy()
    }
}

/// FI-MORL: `Q1` learns `R1 = f_p`, `Q2` learns `R2 = f_v`; actions are epsilon-greedy on
/// `w Q1 + (1 - w) Q2` (Algorithm 1), so a weight change needs no relearning. With
/// [`Bootstrap::Scalarized`] it is FI-MORL-S.
#[derive(Debug, Clone)]
pub struct FiMorl {
    config: TabularConfig,
    bootstrap: Bootstrap,
    tables: [QTable; 2],
    visits: Vec<u64>,
}

impl FiMorl {
    /// Both tables randomly initialised from `rng`; `config` is validated first.
    pub fn new(
        config: TabularConfig,
        bootstrap: Bootstrap,
        spaces: &Spaces,
        rng: &mut ChaCha8Rng,
    ) -> Result<FiMorl> {
        config.validate("tabular")?;
        super::check_action_count(spaces.actions)?;
        let q1 = QTable::random(spaces, config.init_scale, rng);
        let q2 = QTable::random(spaces, config.init_scale, rng);
        Ok(FiMorl {
            config,
            bootstrap,
            tables: [q1, q2],
            visits: vec![0; spaces.states],
        })
    }

    /// `w Q1(s, .) + (1 - w) Q2(s, .)`.
    #[must_use]
    pub fn scalarized(&self, state: usize, weight: f64) -> Vec<f64> {
        let [q1, q2] = &self.tables;
        q1.row(state)
            .iter()
            .zip(q2.row(state))
            .map(|(a, b)| weight * a + (1.0 - weight) * b)
            .collect()
    }

    /// The two tables `[Q1, Q2]`.
    #[must_use]
    pub fn tables(&self) -> &[QTable; 2] {
        &self.tables
    }

    /// How much eq. (21)'s target overvalues `state` at weight `w`: each table bootstraps its own
    /// maximum, so the weighted sum values a continuation no single action achieves,
    /// `w max Q1 + (1 - w) max Q2 - max_a [w Q1 + (1 - w) Q2]` (never negative; 0 when one action
    /// is best for both objectives).
    ///
    /// ```
    /// use rand::SeedableRng;
    /// use snakegait::agents::tabular::{Bootstrap, FiMorl, TabularConfig};
    /// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    /// let config = TabularConfig { init_scale: 0.0, ..TabularConfig::default() };
    /// let spaces = snakegait::env::Spaces::of_snake(4, 5);
    /// let agent = FiMorl::new(config, Bootstrap::PerObjective, &spaces, &mut rng).unwrap();
    /// assert_eq!(agent.bootstrap_bias(0, 0.5), 0.0);
    /// ```
    #[must_use]
    pub fn bootstrap_bias(&self, state: usize, weight: f64) -> f64 {
        let max = |t: &QTable| {
            t.row(state)
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let [q1, q2] = &self.tables;
        let scalarized = self
            .scalarized(state, weight)
            .into_iter()
            .fold(f64::NEG_INFINITY, f64::max);
        weight * max(q1) + (1.0 - weight) * max(q2) - scalarized
    }
}

impl Agent for FiMorl {
    fn act(&mut self, observation: &Observation, weight: f64, rng: &mut ChaCha8Rng) -> usize {
        let actions = self.tables[0].actions;
        epsilon_greedy(
            self.config.epsilon,
            actions,
            || self.greedy_action(observation, weight),
            rng,
        )
    }

    fn greedy_action(&self, observation: &Observation, weight: f64) -> usize {
        argmax(self.scalarized(observation.state, weight))
    }

    /// Eq. (21) for `i = 1, 2` (FI-MORL); FI-MORL-S bootstraps both tables at the next state's
    /// scalarised greedy action instead.
    fn learn(&mut self, t: &Transition<'_>, weight: f64, _rng: &mut ChaCha8Rng) {
        self.visits[t.observation.state] += 1;
        let next = t.next_observation.state;
        let bootstrap_action = match self.bootstrap {
            Bootstrap::PerObjective => None,
            Bootstrap::Scalarized => Some(argmax(self.scalarized(next, weight))),
        };
        for (table, reward) in self.tables.iter_mut().zip(t.rewards) {
            let future = if t.terminal {
                0.0
            } else {
                match bootstrap_action {
                    None => table
                        .row(next)
                        .iter()
                        .copied()
                        .fold(f64::NEG_INFINITY, f64::max),
                    Some(action) => table.row(next)[action],
                }
            };
            table.update(
                t.observation.state,
                t.action,
                reward + self.config.gamma * future,
                self.config.alpha,
            );
        }
    }

    fn boxed_clone(&self) -> Box<dyn Agent> {
        Box::new(self.clone())
    }

    fn belief(&self, observation: &Observation, weight: f64) -> Option<Belief> {
        Some(tabular_belief(
            &self.scalarized(observation.state, weight),
            self.config.gamma,
        ))
    }

    fn state_beliefs(&self, weight: f64) -> Vec<StateBelief> {
        (0..self.visits.len())
            .map(|state| {
                let values = self.scalarized(state, weight);
                StateBelief {
                    visits: self.visits[state],
                    greedy_action: argmax(values.iter().copied()),
                    value_u: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                    bias_u: Some(self.bootstrap_bias(state, weight)),
                }
            })
            .collect()
    }
}

/// A table's view of one state: its best value and the gap to the runner-up.
fn tabular_belief(values: &[f64], discount: f64) -> Belief {
    Belief {
        value_u: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        discount,
        q_gap_u: Some(top_gap(values.iter().copied())),
        entropy_nats: None,
    }
}

/// FI-SORL: one Q-table learning the scalarised reward `U` (eqs. 16, 22).
#[derive(Debug, Clone)]
pub struct FiSorl {
    config: TabularConfig,
    table: QTable,
    visits: Vec<u64>,
}

impl FiSorl {
    /// The table randomly initialised from `rng`; `config` is validated first.
    pub fn new(config: TabularConfig, spaces: &Spaces, rng: &mut ChaCha8Rng) -> Result<FiSorl> {
        config.validate("tabular")?;
        super::check_action_count(spaces.actions)?;
        let table = QTable::random(spaces, config.init_scale, rng);
        Ok(FiSorl {
            config,
            table,
            visits: vec![0; spaces.states],
        })
    }

    /// The Q-table.
    #[must_use]
    pub fn table(&self) -> &QTable {
        &self.table
    }
}

impl Agent for FiSorl {
    fn act(&mut self, observation: &Observation, weight: f64, rng: &mut ChaCha8Rng) -> usize {
        let actions = self.table.actions;
        epsilon_greedy(
            self.config.epsilon,
            actions,
            || self.greedy_action(observation, weight),
            rng,
        )
    }

    fn greedy_action(&self, observation: &Observation, _weight: f64) -> usize {
        argmax(self.table.row(observation.state).iter().copied())
    }

    /// Eq. (16) with `R = U` (eq. 22).
    fn learn(&mut self, t: &Transition<'_>, _weight: f64, _rng: &mut ChaCha8Rng) {
        self.visits[t.observation.state] += 1;
        let next = self.table.row(t.next_observation.state);
        let future = if t.terminal {
            0.0
        } else {
            next.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        };
        self.table.update(
            t.observation.state,
            t.action,
            t.reward_u + self.config.gamma * future,
            self.config.alpha,
        );
    }

    fn boxed_clone(&self) -> Box<dyn Agent> {
        Box::new(self.clone())
    }

    fn belief(&self, observation: &Observation, _weight: f64) -> Option<Belief> {
        Some(tabular_belief(
            self.table.row(observation.state),
            self.config.gamma,
        ))
    }

    fn state_beliefs(&self, _weight: f64) -> Vec<StateBelief> {
        (0..self.visits.len())
            .map(|state| {
                let values = self.table.row(state);
                StateBelief {
                    visits: self.visits[state],
                    greedy_action: argmax(values.iter().copied()),
                    value_u: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                    bias_u: None,
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// FI-MORL on the paper's snake (81 states) with `actions` actions.
    fn fi_morl(config: TabularConfig, actions: usize, rng: &mut ChaCha8Rng) -> FiMorl {
        FiMorl::new(
            config,
            Bootstrap::PerObjective,
            &Spaces::of_snake(4, actions),
            rng,
        )
        .unwrap()
    }

    /// A one-state bandit whose action `a` pays `[1 - a/4, a/4]`: action 0 is best for power,
    /// action 4 for velocity.
    fn pull(agent: &mut dyn Agent, weight: f64, rng: &mut ChaCha8Rng) -> usize {
        let obs = Observation::initial(24);
        let action = agent.act(&obs, weight, rng);
        let f_v = action as f64 / 4.0;
        let rewards = [1.0 - f_v, f_v];
        let transition = Transition {
            observation: &obs,
            action,
            rewards,
            reward_u: weight * rewards[0] + (1.0 - weight) * rewards[1],
            next_observation: &obs,
            terminal: true,
            episode_end: true,
        };
        agent.learn(&transition, weight, rng);
        action
    }

    fn greedy_choice(agent: &dyn Agent, weight: f64) -> usize {
        agent.greedy_action(&Observation::initial(24), weight)
    }

    #[test]
    fn the_bootstrap_bias_has_known_answers_on_a_hand_made_table() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let config = TabularConfig {
            init_scale: 0.0,
            ..TabularConfig::default()
        };
        let mut agent = fi_morl(config, 2, &mut rng);
        // state 0: action 0 best for power, action 1 for speed; state 1: action 0 best for both
        let [q1, q2] = &mut agent.tables;
        q1.values[..4].copy_from_slice(&[1.0, 0.0, 2.0, 1.0]);
        q2.values[..4].copy_from_slice(&[0.0, 1.0, 3.0, 1.0]);
        // w max Q1 + (1 - w) max Q2 - max_a [w Q1 + (1 - w) Q2]
        assert_eq!(agent.bootstrap_bias(0, 0.5), 1.0 - 0.5);
        assert_eq!(agent.bootstrap_bias(0, 0.25), 1.0 - 0.75);
        assert_eq!(agent.bootstrap_bias(0, 1.0), 0.0);
        assert_eq!(agent.bootstrap_bias(1, 0.5), 0.0);
        let states = agent.state_beliefs(0.5);
        assert_eq!(states.len(), 81);
        assert_eq!(states[0].bias_u, Some(0.5));
        assert_eq!((states[1].greedy_action, states[1].value_u), (0, 2.5));
    }

    #[test]
    fn the_scalarised_bootstrap_takes_the_weighted_argmax_for_both_tables() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let config = TabularConfig {
            init_scale: 0.0,
            alpha: 1.0,
            ..TabularConfig::default()
        };
        let (obs, next) = (
            Observation::initial(24),
            Observation {
                state: 1,
                ..Observation::initial(24)
            },
        );
        let transition = Transition {
            observation: &obs,
            action: 0,
            rewards: [0.0, 0.0],
            reward_u: 0.0,
            next_observation: &next,
            terminal: false,
            episode_end: false,
        };
        let mut targets = Vec::new();
        for bootstrap in [Bootstrap::PerObjective, Bootstrap::Scalarized] {
            let mut agent =
                FiMorl::new(config.clone(), bootstrap, &Spaces::of_snake(4, 2), &mut rng).unwrap();
            // at the next state action 0 is best for power (Q1), action 1 for speed (Q2) and for
            // w = 0.5 overall
            agent.tables[0].values[2..4].copy_from_slice(&[1.0, 0.0]);
            agent.tables[1].values[2..4].copy_from_slice(&[0.0, 3.0]);
            agent.learn(&transition, 0.5, &mut rng);
            targets.push([agent.tables[0].row(0)[0], agent.tables[1].row(0)[0]]);
        }
        // eq. (21): each table its own max; scalarised: both at action 1
        assert_eq!(targets[0], [0.9 * 1.0, 0.9 * 3.0]);
        assert_eq!(targets[1], [0.9 * 0.0, 0.9 * 3.0]);
    }

    #[test]
    fn fi_morl_follows_a_weight_change_without_relearning() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let config = TabularConfig {
            epsilon: 0.3,
            ..TabularConfig::default()
        };
        let mut agent = fi_morl(config, 5, &mut rng);
        for _ in 0..2000 {
            pull(&mut agent, 0.5, &mut rng);
        }
        assert_eq!(greedy_choice(&agent, 0.9), 0);
        assert_eq!(greedy_choice(&agent, 0.1), 4);
    }

    #[test]
    fn fi_sorl_needs_to_relearn_after_a_weight_change() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let config = TabularConfig {
            epsilon: 0.3,
            ..TabularConfig::default()
        };
        let mut agent = FiSorl::new(config, &Spaces::of_snake(4, 5), &mut rng).unwrap();
        for _ in 0..2000 {
            pull(&mut agent, 0.9, &mut rng);
        }
        assert_eq!(
            greedy_choice(&agent, 0.1),
            0,
            "SORL ignores w until rewarded under it"
        );
        for _ in 0..2000 {
            pull(&mut agent, 0.1, &mut rng);
        }
        assert_eq!(greedy_choice(&agent, 0.1), 4);
    }

    #[test]
    fn eq21_update_moves_each_table_toward_its_own_target() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let config = TabularConfig {
            init_scale: 0.0,
            ..TabularConfig::default()
        };
        let mut agent = fi_morl(config, 5, &mut rng);
        let (obs, next) = (
            Observation::initial(24),
            Observation {
                state: 7,
                ..Observation::initial(24)
            },
        );
        let transition = Transition {
            observation: &obs,
            action: 2,
            rewards: [0.8, 0.2],
            reward_u: 0.5,
            next_observation: &next,
            terminal: false,
            episode_end: false,
        };
        agent.learn(&transition, 0.5, &mut rng);
        // Q_i <- (1 - 0.1) * 0 + 0.1 * (R_i + 0.9 * 0)
        assert!((agent.tables()[0].row(0)[2] - 0.08).abs() < 1e-12);
        assert!((agent.tables()[1].row(0)[2] - 0.02).abs() < 1e-12);
    }
}
