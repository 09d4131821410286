//! The unit of interaction, as Gymnasium's `reset` / `step` and border's `Env`: one episode loop
//! (act, step, learn) over one small environment trait. Training, greedy evaluation, the posed
//! and the front's episodes, the learner diagnostics' rollouts, `bench` and the tests' toy
//! problems all play their episodes through [`play_episode`].

use super::{Agent, Observation, Transition};
use crate::error::Result;
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// What a learner sees of one step.
#[derive(Debug, Clone, Copy)]
pub struct Feedback<'a> {
    /// The observation after the step (the next action's).
    pub observation: &'a Observation,
    /// Per-objective rewards `[f_p, f_v]` (eq. 14).
    pub objectives: [f64; 2],
    /// U at the environment's weight (eq. 22).
    pub reward_u: f64,
    /// The episode ended in a terminal state (no bootstrapping past it).
    pub terminated: bool,
    /// The episode is over (terminated or truncated).
    pub done: bool,
}

/// An environment a learner plays episodes in.
pub trait Environment {
    /// What a step returns (the snake's [`crate::env::Step`] carries the slot's physics too).
    type Step;
    /// Starts an episode from start `seed`; returns the first observation.
    fn reset(&mut self, seed: u32) -> Result<Observation>;
    /// Plays `action` for one step.
    fn step(&mut self, action: usize) -> Result<Self::Step>;
    /// What the learner sees of `step`.
    fn feedback(step: &Self::Step) -> Feedback<'_>;
    /// The weight `w` the environment's U uses, which the learner is told too.
    fn weight(&self) -> f64;
}

/// What plays an episode: a learner (exploring and learning) or a frozen greedy policy.
pub enum Policy<'p> {
    /// Acts with exploration and learns from every transition.
    Learning(&'p mut dyn Agent, &'p mut ChaCha8Rng),
    /// The learned policy's greedy action, no learning, no randomness.
    Greedy(&'p dyn Agent),
}

/// Where an episode's wall time goes, per step (only `bench` asks; an untimed episode reads no
/// clock).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SlotTimes {
    /// Steps timed.
    pub slots: u64,
    /// Seconds in the environment's `step` (physics and measurements).
    pub env_s: f64,
    /// Seconds in `Agent::act` and `Agent::learn`.
    pub agent_s: f64,
}

impl SlotTimes {
    fn add(&mut self, started: Instant, acted: Instant, stepped: Instant, learned: Instant) {
        self.slots += 1;
        self.env_s += (stepped - acted).as_secs_f64();
        self.agent_s += (acted - started).as_secs_f64() + (learned - stepped).as_secs_f64();
    }
}

/// Plays one episode of `policy` in `env` from start `seed` until it is done (Algorithm 1, lines
/// 2-8): each step the policy acts on the observation, the environment steps, a learning policy
/// learns from the transition, and `observe(action, observation acted on, step)` sees it. A
/// learning policy's `end_episode` follows the last step. `times`, when given, gains each step's
/// time in the environment and in the agent. Returns the last step.
///
/// ```
/// use snakegait::agents::episode::{play_episode, Environment, Feedback, Policy};
/// use snakegait::agents::{Agent, Observation, Transition};
/// use snakegait::Result;
///
/// /// Three steps whatever the action; action 1 pays 1.
/// struct Corridor(usize, Observation);
/// impl Environment for Corridor {
///     type Step = (Observation, f64, bool);
///     fn reset(&mut self, _seed: u32) -> Result<Observation> {
///         self.0 = 0;
///         Ok(self.1.clone())
///     }
///     fn step(&mut self, action: usize) -> Result<Self::Step> {
///         self.0 += 1;
///         Ok((self.1.clone(), action as f64, self.0 == 3))
///     }
///     fn feedback(step: &Self::Step) -> Feedback<'_> {
///         Feedback { observation: &step.0, objectives: [step.1; 2], reward_u: step.1,
///                    terminated: step.2, done: step.2 }
///     }
///     fn weight(&self) -> f64 { 0.5 }
/// }
///
/// #[derive(Clone)]
/// struct Always(usize);
/// impl Agent for Always {
///     fn act(&mut self, _: &Observation, _: f64, _: &mut rand_chacha::ChaCha8Rng) -> usize { self.0 }
///     fn greedy_action(&self, _: &Observation, _: f64) -> usize { self.0 }
///     fn learn(&mut self, _: &Transition<'_>, _: f64, _: &mut rand_chacha::ChaCha8Rng) {}
///     fn boxed_clone(&self) -> Box<dyn Agent> { Box::new(self.clone()) }
/// }
///
/// let mut env = Corridor(0, Observation::initial(24));
/// let mut earned = Vec::new();
/// let last = play_episode(&mut env, &mut Policy::Greedy(&Always(1)), 0, None, |a, _, s| {
///     earned.push((a, s.1));
/// })
/// .unwrap();
/// assert_eq!(earned, vec![(1, 1.0); 3]);
/// assert!(last.2);
/// ```
pub fn play_episode<E: Environment>(
    env: &mut E,
    policy: &mut Policy<'_>,
    seed: u32,
    mut times: Option<&mut SlotTimes>,
    mut observe: impl FnMut(usize, &Observation, &E::Step),
) -> Result<E::Step> {
    let weight = env.weight();
    let mut observation = env.reset(seed)?;
    loop {
        let started = times.as_ref().map(|_| Instant::now());
        let action = match policy {
            Policy::Learning(agent, rng) => agent.act(&observation, weight, rng),
            Policy::Greedy(agent) => agent.greedy_action(&observation, weight),
        };
        let acted = started.map(|_| Instant::now());
        let step = env.step(action)?;
        let stepped = started.map(|_| Instant::now());
        let feedback = E::feedback(&step);
        if let Policy::Learning(agent, rng) = policy {
            agent.learn(
                &Transition {
                    observation: &observation,
                    action,
                    rewards: feedback.objectives,
                    reward_u: feedback.reward_u,
                    next_observation: feedback.observation,
                    terminal: feedback.terminated,
                    episode_end: feedback.done,
                },
                weight,
                rng,
            );
        }
        if let (Some(times), Some(started), Some(acted), Some(stepped)) =
            (times.as_deref_mut(), started, acted, stepped)
        {
            times.add(started, acted, stepped, Instant::now());
        }
        observe(action, &observation, &step);
        if feedback.done {
            if let Policy::Learning(agent, rng) = policy {
                agent.end_episode(rng);
            }
            return Ok(step);
        }
        observation = feedback.observation.clone();
    }
}

impl Environment for crate::env::LearningEnv {
    type Step = crate::env::Step;
    fn reset(&mut self, seed: u32) -> Result<Observation> {
        crate::env::LearningEnv::reset(self, seed)
    }
    fn step(&mut self, action: usize) -> Result<crate::env::Step> {
        crate::env::LearningEnv::step(self, action)
    }
    fn feedback(step: &crate::env::Step) -> Feedback<'_> {
        Feedback {
            observation: &step.observation,
            objectives: step.objectives,
            reward_u: step.reward_u,
            terminated: step.terminated,
            done: step.done(),
        }
    }
    fn weight(&self) -> f64 {
        crate::env::LearningEnv::weight(self)
    }
}
