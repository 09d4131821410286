//! The environment a learner steps: one time slot per step, with everything Algorithm 1 (lines
//! 3-7) computes around the physics — the action's gait frequency, the eq. (14) objectives, U at
//! the current weight (eq. 15), the fuzzy state (eq. 20) — in the shape of Gymnasium's
//! `reset` / `step`. The runner's training, greedy, oracle-free evaluation and front episodes are
//! loops over it, and so is any external agent (the Python package, `src/python/`).

use super::ENSEMBLE_LIFT_STEP_M;
use super::{
    scalarize, EnvConfig, Normalization, Observation, SlotReport, SnakeEnv, Spaces, VelocityMeasure,
};
use crate::error::Result;
use crate::fuzzy::StateEncoder;
use crate::mujoco::Model;
use std::sync::Arc;

/// What turns slots into a learning problem: the actions, the normalisation, the velocity the
/// second objective uses, whether the goal is terminal, and the fuzzy state encoder. Shared by
/// every environment of an experiment.
#[derive(Debug, Clone)]
pub struct LearningTask {
    /// Gait frequency of each action, degrees per control step.
    pub actions_deg: Vec<f64>,
    /// Eq. (14) bounds.
    pub normalization: Normalization,
    /// The velocity of the second objective.
    pub velocity: VelocityMeasure,
    /// Whether reaching the goal is a terminal state (no bootstrapping) rather than a truncation.
    pub terminal_at_goal: bool,
    /// Eq. (20) state from the joint powers.
    pub encoder: StateEncoder,
}

/// Most starts [`LearningEnv::reset`] accepts: start 10,000 is lifted by 1 mm, the largest
/// perturbation of a start (`env.start_lift_m`).
pub const MAX_START: u32 = 10_000;

/// One slot's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The observation at the slot's end: the next action's.
    pub observation: Observation,
    /// `[f_p, f_v]` of eq. (14), each in [0, 1].
    pub objectives: [f64; 2],
    /// U at the current weight (eq. 15).
    pub reward_u: f64,
    /// The slot's physical quantities.
    pub slot: SlotReport,
    /// The episode ended in a terminal state (the goal, when the task says it is terminal).
    pub terminated: bool,
    /// The episode ended otherwise (the slot cap, or the goal when it is not terminal).
    pub truncated: bool,
}

impl Step {
    /// Whether the episode is over (terminated or truncated).
    #[must_use]
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// A snake that learners step slot by slot.
///
/// ```
/// use snakegait::env::{EnvConfig, LearningEnv, LearningTask, Normalization};
/// use snakegait::fuzzy::{FuzzyConfig, ModuleFis, StateEncoder};
/// let model = snakegait::mujoco::Model::from_xml("models/snake8.xml").unwrap();
/// let normalization = Normalization { p_min_w: 1.0, p_max_w: 12.0, v_min_mps: 0.0, v_max_mps: 0.13, joint_p_max_w: 3.0 };
/// let task = LearningTask {
///     actions_deg: vec![10.0, 12.0, 18.0, 22.0, 31.0],
///     normalization,
///     velocity: Default::default(),
///     terminal_at_goal: false,
///     encoder: StateEncoder::new(ModuleFis::table3(FuzzyConfig::default().variable(3.0))),
/// };
/// let mut env = LearningEnv::new(&model, EnvConfig::default(), task.into(), 0.5).unwrap();
/// let start = env.reset(0).unwrap();
/// assert_eq!(start.state, 0);
/// assert_eq!(env.spaces().states, 81);
/// assert_eq!(start.continuous.len(), env.spaces().observation_len);
/// let step = env.step(2).unwrap();
/// assert_eq!(step.reward_u, 0.5 * step.objectives[0] + 0.5 * step.objectives[1]);
/// assert!(env.step(5).is_err(), "five actions: 0..5");
/// ```
#[derive(Clone)]
pub struct LearningEnv {
    sim: SnakeEnv,
    task: Arc<LearningTask>,
    weight: f64,
    done: bool,
}

impl LearningEnv {
    /// An environment of `task` on `model`, at weight `weight`, reset to start 0.
    pub fn new(
        model: &Arc<Model>,
        config: EnvConfig,
        task: Arc<LearningTask>,
        weight: f64,
    ) -> Result<LearningEnv> {
        if task.actions_deg.is_empty() {
            return Err(crate::invalid!(
                "gait.actions_deg",
                "[]",
                "name at least one action"
            ));
        }
        let mut env = LearningEnv {
            sim: SnakeEnv::new(model, config)?,
            task,
            weight: 0.0,
            done: false,
        };
        env.set_weight(weight)?;
        Ok(env)
    }

    /// Starts an episode from start `seed` of the ensemble (README, "Steady and chaotic gaits"):
    /// at rest, lifted by `seed` x 0.1 um, so seed 0 is the paper's start and the physics, which
    /// has no noise, repeats exactly for equal seeds. Returns the first observation.
    pub fn reset(&mut self, seed: u32) -> Result<Observation> {
        if seed > MAX_START {
            return Err(crate::invalid!(
                "seed",
                seed,
                "must be at most {MAX_START} (a lift of at most 1 mm)"
            ));
        }
        self.sim
            .set_start_lift_m(f64::from(seed) * ENSEMBLE_LIFT_STEP_M)?;
        self.sim.reset()?;
        self.done = false;
        Ok(Observation::initial(self.spaces().observation_len))
    }

    /// Plays action `action` for one slot.
    pub fn step(&mut self, action: usize) -> Result<Step> {
        let Some(&freq_deg) = self.task.actions_deg.get(action) else {
            return Err(crate::invalid!(
                "action",
                action,
                "must be in 0..{}",
                self.task.actions_deg.len()
            ));
        };
        if self.done {
            return Err(crate::invalid!(
                "action",
                action,
                "the episode has ended; reset first"
            ));
        }
        let slot = self.sim.step_slot(freq_deg)?;
        let task = &self.task;
        let objectives = task
            .normalization
            .objectives(slot.power_w, slot.objective_velocity_mps(task.velocity));
        let observation = Observation {
            slot: slot.slot,
            state: task.encoder.state(&slot.joint_power_w),
            continuous: slot.observation.clone(),
        };
        let terminated = slot.terminated && task.terminal_at_goal;
        let truncated = !terminated && (slot.terminated || slot.truncated);
        self.done = terminated || truncated;
        Ok(Step {
            observation,
            objectives,
            reward_u: scalarize(self.weight, objectives),
            slot,
            terminated,
            truncated,
        })
    }

    /// Sets the weight `w` of U = w f_p + (1 - w) f_v for the following steps.
    pub fn set_weight(&mut self, weight: f64) -> Result<()> {
        if !(0.0..=1.0).contains(&weight) {
            return Err(crate::invalid!("w", weight, "must be in [0, 1]"));
        }
        self.weight = weight;
        Ok(())
    }

    /// The weight in use.
    #[must_use]
    pub fn weight(&self) -> f64 {
        self.weight
    }

    /// The number of actions (valid actions are `0..actions()`).
    #[must_use]
    pub fn actions(&self) -> usize {
        self.task.actions_deg.len()
    }

    /// The action, fuzzy-state and observation spaces (the snake's size decides the last two).
    #[must_use]
    pub fn spaces(&self) -> Spaces {
        Spaces::of_snake(self.sim.layout().modules(), self.actions())
    }

    /// Physics steps one slot simulates.
    #[must_use]
    pub fn physics_steps_per_slot(&self) -> usize {
        self.sim.config().control_steps_per_slot * self.sim.physics_steps_per_control()
    }

    /// Whether `other` is an environment of the same task (model, actions, calibration): what
    /// a snapshot must be to be restored into this one.
    #[must_use]
    pub fn is_of_same_task(&self, other: &LearningEnv) -> bool {
        Arc::ptr_eq(&self.task, &other.task)
            && Arc::ptr_eq(self.sim.data().model(), other.sim.data().model())
    }

    /// The simulation underneath, for reading (poses, the model's state).
    #[must_use]
    pub fn sim(&self) -> &SnakeEnv {
        &self.sim
    }

    /// Starts recording the links' poses for an animation ([`SnakeEnv::record_poses`]).
    pub fn record_poses(&mut self) -> Result<()> {
        self.sim.record_poses()
    }

    /// The recorded poses ([`SnakeEnv::take_poses`]).
    pub fn take_poses(&mut self) -> Vec<super::Pose> {
        self.sim.take_poses()
    }
}
