//! The deep baselines on problems with known answers (built on the same `Agent` trait as the
//! robot), and on the real environment against a uniformly random policy.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use snakegait::agents::deep::{Dqn, DqnConfig, OnPolicy, OnPolicyConfig};
use snakegait::agents::episode::{play_episode, Environment, Feedback, Policy};
use snakegait::agents::{Agent, Observation};
use snakegait::env::Spaces;

/// The paper's snake's spaces (a 24-number observation) with `actions` actions.
fn spaces(actions: usize) -> Spaces {
    Spaces::of_snake(4, actions)
}

fn one_hot(index: usize) -> Observation {
    let mut continuous = vec![0.0; spaces(1).observation_len];
    continuous[index] = 1.0;
    Observation {
        slot: 0,
        state: index,
        continuous,
    }
}

/// A tiny episodic problem: `reset` gives the first state, `step` the reward, next state and
/// whether the episode terminated.
trait Problem {
    fn reset(&mut self, rng: &mut ChaCha8Rng) -> usize;
    fn step(&mut self, state: usize, action: usize) -> (f64, usize, bool);
    const MAX_STEPS: usize;
}

/// Two contexts; action 0 pays 1 in context 0, action 1 pays 1 in context 1; one step per episode.
struct Bandit;

impl Problem for Bandit {
    const MAX_STEPS: usize = 1;
    fn reset(&mut self, rng: &mut ChaCha8Rng) -> usize {
        rng.random_range(0..2)
    }
    fn step(&mut self, state: usize, action: usize) -> (f64, usize, bool) {
        (if action == state { 1.0 } else { 0.0 }, state, true)
    }
}

/// A 4-state chain from state 0: action 1 moves right, action 0 left; reaching state 3 pays 1 and
/// ends the episode; at most 12 steps (a truncation, not a terminal state).
struct Chain;

impl Problem for Chain {
    const MAX_STEPS: usize = 12;
    fn reset(&mut self, _: &mut ChaCha8Rng) -> usize {
        0
    }
    fn step(&mut self, state: usize, action: usize) -> (f64, usize, bool) {
        let next = if action == 1 {
            state + 1
        } else {
            state.saturating_sub(1)
        };
        if next == 3 {
            (1.0, next, true)
        } else {
            (0.0, next, false)
        }
    }
}

/// A toy problem as an environment of the one episode loop: one-hot observations, the reward
/// as both objectives, truncation after `P::MAX_STEPS` steps, its own random stream.
struct Toy<P> {
    problem: P,
    state: usize,
    steps: usize,
    rng: ChaCha8Rng,
}

/// A toy step: the next observation, the reward, terminated, done.
type ToyStep = (Observation, f64, bool, bool);

impl<P: Problem> Environment for Toy<P> {
    type Step = ToyStep;
    fn reset(&mut self, _seed: u32) -> snakegait::Result<Observation> {
        self.state = self.problem.reset(&mut self.rng);
        self.steps = 0;
        Ok(one_hot(self.state))
    }
    fn step(&mut self, action: usize) -> snakegait::Result<ToyStep> {
        let (reward, next, terminal) = self.problem.step(self.state, action);
        self.state = next;
        self.steps += 1;
        let done = terminal || self.steps == P::MAX_STEPS;
        Ok((one_hot(next), reward, terminal, done))
    }
    fn feedback(step: &ToyStep) -> Feedback<'_> {
        Feedback {
            observation: &step.0,
            objectives: [step.1, step.1],
            reward_u: step.1,
            terminated: step.2,
            done: step.3,
        }
    }
    fn weight(&self) -> f64 {
        0.5
    }
}

/// Trains `agent` on `problem` for at least `slots` steps, whole episodes, through the episode
/// loop the runner uses.
fn train<P: Problem>(problem: P, agent: &mut dyn Agent, slots: usize, rng: &mut ChaCha8Rng) {
    let mut env = Toy {
        problem,
        state: 0,
        steps: 0,
        rng: ChaCha8Rng::seed_from_u64(rng.random()),
    };
    let mut done = 0;
    while done < slots {
        play_episode(
            &mut env,
            &mut Policy::Learning(&mut *agent, &mut *rng),
            0,
            None,
            |_, _, _| done += 1,
        )
        .unwrap();
    }
}

#[test]
fn constructors_refuse_settings_that_would_fail_inside_learning() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let zero_freq = DqnConfig {
        train_freq: 0,
        ..DqnConfig::default()
    };
    let err = Dqn::new(zero_freq, &spaces(5), &mut rng)
        .unwrap_err()
        .to_string();
    assert!(err.contains("dqn.train_freq: 0"), "{err}");
    let err = Dqn::new(DqnConfig::default(), &spaces(0), &mut rng)
        .unwrap_err()
        .to_string();
    assert!(err.contains("0 actions"), "{err}");
    let no_epochs = OnPolicyConfig {
        n_epochs: 0,
        ..OnPolicyConfig::ppo()
    };
    let err = OnPolicy::new(no_epochs, &spaces(5), &mut rng)
        .unwrap_err()
        .to_string();
    assert!(err.contains("on_policy.n_epochs: 0"), "{err}");
    assert!(Dqn::new(DqnConfig::default(), &spaces(5), &mut rng).is_ok());
}

fn agents(actions: usize, rng: &mut ChaCha8Rng) -> Vec<(&'static str, Box<dyn Agent>)> {
    vec![
        (
            "DQN",
            Box::new(
                Dqn::new(
                    DqnConfig {
                        learning_rate: 1e-3,
                        exploration_slots: 2000,
                        ..DqnConfig::default()
                    },
                    &spaces(actions),
                    rng,
                )
                .expect("a valid config"),
            ),
        ),
        (
            "PPO",
            Box::new(
                OnPolicy::new(
                    OnPolicyConfig {
                        learning_rate: 1e-3,
                        value_learning_rate: 1e-3,
                        ..OnPolicyConfig::ppo()
                    },
                    &spaces(actions),
                    rng,
                )
                .expect("a valid config"),
            ),
        ),
        (
            "AC",
            Box::new(
                OnPolicy::new(OnPolicyConfig::ac(), &spaces(actions), rng).expect("a valid config"),
            ),
        ),
        (
            "VPG",
            Box::new(
                OnPolicy::new(
                    OnPolicyConfig {
                        learning_rate: 1e-3,
                        ..OnPolicyConfig::vpg()
                    },
                    &spaces(actions),
                    rng,
                )
                .expect("a valid config"),
            ),
        ),
    ]
}

#[test]
fn every_deep_agent_solves_a_contextual_bandit() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for (name, mut agent) in agents(2, &mut rng) {
        train(Bandit, agent.as_mut(), 6000, &mut rng);
        for context in 0..2 {
            assert_eq!(
                agent.greedy_action(&one_hot(context), 0.5),
                context,
                "{name} in context {context}"
            );
        }
    }
}

#[test]
fn every_deep_agent_solves_a_short_chain() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    for (name, mut agent) in agents(2, &mut rng) {
        train(Chain, agent.as_mut(), 12000, &mut rng);
        for state in 0..3 {
            assert_eq!(
                agent.greedy_action(&one_hot(state), 0.5),
                1,
                "{name} in state {state}"
            );
        }
    }
}

/// On the coarse 5 ms variant without the yardstick: a learning test, not a physics one
/// (docs/DESIGN.md, "What the learning tests assert").
#[test]
fn every_deep_agent_beats_a_random_policy_on_the_robot() {
    use snakegait::records::Method;
    let path = "experiments/smoke.toml";
    let config = crate::common::load_config(
        path,
        &[
            "physics.timestep_s=0.005",
            "optimum.enabled=false",
            "episodes=200",
            "seeds=2",
            r#"methods=["DQN", "PPO", "AC", "VPG"]"#,
            r#"scenarios=[{ name = "w05", schedule = [{ episode = 0, w = 0.5 }] }]"#,
        ],
    );
    let experiment = crate::common::experiment(&config, path);
    let actions = config.gait.actions_deg.len();
    let random = crate::common::policy_return(
        &experiment,
        &mut crate::common::Uniform(actions),
        0.5,
        40,
        2,
    );
    let records = experiment
        .run(&indicatif::ProgressBar::hidden())
        .unwrap()
        .episodes;
    for method in [Method::Dqn, Method::Ppo, Method::Ac, Method::Vpg] {
        let last: Vec<f64> = records
            .iter()
            .filter(|r| r.key.method == method && r.key.episode >= 150)
            .map(|r| r.outcome.return_u)
            .collect();
        let mean = last.iter().sum::<f64>() / last.len() as f64;
        println!(
            "{}: last 50 episodes {mean:.4}, random {random:.4}",
            method.name()
        );
        assert!(
            mean > random + 0.02,
            "{}: {mean} vs random {random}",
            method.name()
        );
    }
}
