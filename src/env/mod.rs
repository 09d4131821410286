//! The gait environment: time slots of held serpenoid targets, and every per-slot quantity of the
//! paper's Section III.B (eqs. 6-11) plus the observations the learners need.
//!
//! One slot ([`SnakeEnv::step_slot`]) runs as three named private stages, in the spirit of
//! rapier's pipeline:
//! 1. `apply_gait` writes the eq. (5) targets of the current control step into `ctrl`;
//! 2. `integrate_control_step` holds them for the control step's physics steps and
//!    accumulates joint power, torque and angular velocity in the same pass (no allocation);
//! 3. `finish_slot` turns the accumulators into a [`SlotReport`] and checks MuJoCo's
//!    warning counters and the state for non-finite values; body positions are brought up to date
//!    with `mj_kinematics` so that head and centre of mass are the ones at the slot's end.
//!
//! Learners do not step a [`SnakeEnv`] but a [`LearningEnv`], which adds the action's frequency,
//! the eq. (14) objectives, U and the fuzzy state to each slot (Gymnasium's `reset` / `step`).

pub mod layout;
pub mod learning;
pub mod objectives;
pub mod rollout;

pub use layout::SnakeLayout;
pub use learning::{LearningEnv, LearningTask, Step};
pub use objectives::{scalarize, Normalization};

use crate::error::{Error, Result};
use crate::mujoco::{Data, Model};
use crate::robot::gait::{GaitClock, PhaseMode};
use crate::robot::Gait;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Numbers of the continuous observation per joint (docs/DESIGN.md, "Objectives and
/// observations"): slot-mean torque, slot-mean angular velocity and angle at the slot's end.
pub const OBSERVATION_PER_JOINT: usize = 3;

/// A learning environment's spaces (Gymnasium's `action_space` and `observation_space`): what a
/// learner is built for. The snake's size decides the last two: `3^N` fuzzy states for `N`
/// modules (eq. 20) and three numbers per joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Spaces {
    /// Discrete actions, `0..actions`.
    pub actions: usize,
    /// Two-joint modules `N` of the snake.
    pub modules: usize,
    /// Fuzzy states of eq. (20), `0..states`.
    pub states: usize,
    /// Length of the continuous observation.
    pub observation_len: usize,
}

impl Spaces {
    /// The spaces of a snake of `modules` two-joint modules with `actions` actions.
    ///
    /// ```
    /// use snakegait::env::Spaces;
    /// let paper = Spaces::of_snake(4, 5);
    /// assert_eq!((paper.states, paper.observation_len), (81, 24));
    /// assert_eq!(Spaces::of_snake(2, 5).states, 9);
    /// ```
    #[must_use]
    pub fn of_snake(modules: usize, actions: usize) -> Spaces {
        Spaces {
            actions,
            modules,
            states: crate::fuzzy::n_states(modules),
            observation_len: OBSERVATION_PER_JOINT * 2 * modules,
        }
    }
}

/// Objectives of the vector reward: eq. (14)'s `f_p` (power) and `f_v` (velocity).
pub const REWARD_DIM: usize = 2;

/// Angular velocity that maps to 1.0 in the observation, rad/s (the fastest action's target speed,
/// `30 deg x 31 deg / 50 ms`, is about 5.7 rad/s).
pub(crate) const OBS_ANGVEL_SCALE: f64 = 10.0;

/// The point whose forward motion is the robot's velocity, goal distance and `distance_m`
/// (docs/DESIGN.md, "Velocity at the centre of mass").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VelocityPoint {
    /// The whole robot's centre of mass (mass-weighted link centres), the default.
    #[default]
    Com,
    /// The head link's centre of mass (the paper's literal choice).
    Head,
}

impl std::str::FromStr for VelocityPoint {
    type Err = String;

    /// `com` or `head`, as in configs.
    fn from_str(name: &str) -> std::result::Result<Self, String> {
        match name {
            "com" => Ok(VelocityPoint::Com),
            "head" => Ok(VelocityPoint::Head),
            other => Err(format!("unknown velocity point {other:?} (com or head)")),
        }
    }
}

/// Which way the measuring point's progress, velocity and goal distance are measured
/// (docs/DESIGN.md, "Direction of travel").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Along world x, the body's axis at rest (the paper's forward velocity), the default.
    #[default]
    Forward,
    /// Along the measuring point's net displacement since the episode start, whichever way that
    /// is: progress is the distance from the start in the floor plane, and a slot's velocity is
    /// its displacement projected on that direction (for gaits that move sideways or roll).
    Travel,
}

/// Lift of the start pose between neighbouring members of a start ensemble, metres (0.1 um):
/// far below anything a robot controls, so two members differ only where the gait is chaotic
/// (docs/DESIGN.md, "Steady and chaotic gaits").
pub const ENSEMBLE_LIFT_STEP_M: f64 = 1e-7;

/// Largest start lift a configuration accepts, metres: a perturbation, not a drop.
const MAX_START_LIFT_M: f64 = 1e-3;

/// What a learner observes at the start of a slot.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Slots played since the episode's start (0 at rest): the time since rest, which an
    /// open-loop policy acts on (as Gymnasium's `TimeAwareObservation` adds it).
    pub slot: usize,
    /// Fuzzy state of eq. (20), `0..3^N` (81 for the paper's four modules).
    pub state: usize,
    /// Scaled continuous joint state, three numbers per joint (docs/DESIGN.md, "Objectives and
    /// observations").
    pub continuous: Vec<f64>,
}

impl Observation {
    /// The episode's first observation of a snake whose observation has `len` numbers: all
    /// modules Low (`s_0`), joints at rest.
    #[must_use]
    pub fn initial(len: usize) -> Observation {
        Observation {
            slot: 0,
            state: 0,
            continuous: vec![0.0; len],
        }
    }
}

/// Which velocity is the second objective (README, `velocity`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum VelocityMeasure {
    /// Forward (x) velocity of the measuring point (`velocity_point`), the default.
    #[default]
    Forward,
    /// The paper's eq. (10): Euclidean (x, y) head speed.
    Eq10,
}

/// The gait one action frequency plays instead of [`EnvConfig::gait`]: an action set that mixes
/// gait families (README, "`[gait]` `actions`"). Actions are named by their frequency in every
/// record, so the frequencies of an action set are distinct.
#[derive(Debug, Clone, PartialEq)]
pub struct ActionGait {
    /// The action's gait frequency F, degrees per control step.
    pub freq_deg: f64,
    /// The joints' shape while the action plays.
    pub gait: Gait,
}

/// Time structure and episode limits (README, `[env]`).
#[derive(Debug, Clone, PartialEq)]
pub struct EnvConfig {
    /// The joints' shape: eq. (5), or a compound serpenoid of the gait families.
    pub gait: Gait,
    /// Gaits of their own for some action frequencies (empty: `gait` plays every frequency).
    pub action_gaits: Vec<ActionGait>,
    /// How eq. (5)'s phase follows a change of action.
    pub phase: PhaseMode,
    /// Control step (zero-order hold of the targets), seconds.
    pub control_dt_s: f64,
    /// Control steps per time slot (one learning step).
    pub control_steps_per_slot: usize,
    /// Progress of the measuring point (along [`EnvConfig::direction`]) that terminates an
    /// episode, metres.
    pub goal_distance_m: f64,
    /// The measuring point of velocity and progress.
    pub velocity_point: VelocityPoint,
    /// Which way velocity and progress are measured.
    pub direction: Direction,
    /// Slot cap that truncates an episode.
    pub max_slots: usize,
    /// Height added to the start pose, metres: 0 is the model's own start; the ensembles that
    /// tell steady gaits from chaotic ones lift it by multiples of [`ENSEMBLE_LIFT_STEP_M`].
    pub start_lift_m: f64,
}

impl EnvConfig {
    /// The gait that action frequency `freq_deg` plays.
    #[must_use]
    pub fn gait_at(&self, freq_deg: f64) -> &Gait {
        self.action_gaits
            .iter()
            .find(|a| a.freq_deg == freq_deg)
            .map_or(&self.gait, |a| &a.gait)
    }

    /// The rules every environment configuration must meet (checked by config validation, with
    /// the config's keys, and by [`SnakeEnv::new`]); the control step's fit to the model's
    /// timestep needs the model and is checked by [`SnakeEnv::new`] alone.
    pub fn validate(&self) -> Result<()> {
        self.gait.validate()?;
        for (index, action) in self.action_gaits.iter().enumerate() {
            action.gait.validate()?;
            if self.action_gaits[..index]
                .iter()
                .any(|a| a.freq_deg == action.freq_deg)
            {
                return Err(crate::invalid!(
                    format!("gait.actions[{index}].freq_deg"),
                    action.freq_deg,
                    "is another action's frequency; records name an action by its frequency"
                ));
            }
        }
        let invalid = |key: &str, value: String, reason: &str| {
            Err(Error::InvalidValue {
                key: key.into(),
                value,
                reason: reason.into(),
            })
        };
        if !(self.control_dt_s.is_finite()
            && self.control_dt_s > 0.0
            && self.control_dt_s <= crate::robot::MAX_CONTROL_DT_S)
        {
            return invalid(
                "env.control_dt_s",
                self.control_dt_s.to_string(),
                "must be positive and at most 1 s",
            );
        }
        for (key, value) in [
            ("env.control_steps_per_slot", self.control_steps_per_slot),
            ("env.max_slots", self.max_slots),
        ] {
            if value == 0 {
                return invalid(key, "0".into(), "must be at least 1");
            }
        }
        if !(self.start_lift_m.is_finite() && self.start_lift_m.abs() <= MAX_START_LIFT_M) {
            return invalid(
                "env.start_lift_m",
                self.start_lift_m.to_string(),
                "must be a perturbation of at most 1 mm",
            );
        }
        if !(self.goal_distance_m.is_finite() && self.goal_distance_m > 0.0) {
            return invalid(
                "env.goal_distance_m",
                self.goal_distance_m.to_string(),
                "must be a positive distance in metres",
            );
        }
        Ok(())
    }
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig {
            gait: crate::robot::GaitPreset::Paper.gait().into(),
            action_gaits: Vec::new(),
            phase: PhaseMode::default(),
            control_dt_s: 0.05,
            control_steps_per_slot: 10,
            goal_distance_m: 0.5,
            velocity_point: VelocityPoint::default(),
            direction: Direction::default(),
            max_slots: 400,
            start_lift_m: 0.0,
        }
    }
}

/// Everything measured over one time slot `k`.
#[derive(Debug, Clone, PartialEq)]
pub struct SlotReport {
    /// Slot index `k` within the episode, starting at 1.
    pub slot: usize,
    /// Simulated time at the slot's end, seconds since the episode start.
    pub t_end_s: f64,
    /// Eq. (6) as a time average: mean of `|tau_i * dphi_i|` over the slot's physics steps, watts.
    pub joint_power_w: Vec<f64>,
    /// Eq. (8): robot power, the sum of the joint powers, watts.
    pub power_w: f64,
    /// Velocity of the measuring point ([`EnvConfig::velocity_point`]) along the direction
    /// ([`EnvConfig::direction`]): its displacement over the slot along it / slot time.
    pub velocity_mps: f64,
    /// Forward velocity of the head link's centre of mass, m/s.
    pub head_velocity_mps: f64,
    /// Forward velocity of the robot's centre of mass, m/s.
    pub com_velocity_mps: f64,
    /// Eq. (10): Euclidean (x, y) displacement of the head over the slot / slot time.
    pub speed_eq10_mps: f64,
    /// Head centre of mass at the slot's end, world metres.
    pub head: [f64; 3],
    /// The robot's centre of mass at the slot's end, world metres.
    pub com: [f64; 3],
    /// Progress of the measuring point since the episode start along the direction, metres.
    pub progress_m: f64,
    /// Continuous state for the deep learners, scaled to about [-1, 1] (docs/DESIGN.md).
    pub observation: Vec<f64>,
    /// Mean number of contacts per physics step over the slot.
    pub mean_contacts: f64,
    /// The measuring point has progressed the goal distance.
    pub terminated: bool,
    /// The slot cap is reached without termination.
    pub truncated: bool,
}

impl SlotReport {
    /// The velocity this slot contributes to the second objective.
    #[must_use]
    pub fn objective_velocity_mps(&self, measure: VelocityMeasure) -> f64 {
        match measure {
            VelocityMeasure::Forward => self.velocity_mps,
            VelocityMeasure::Eq10 => self.speed_eq10_mps,
        }
    }

    /// Eq. (7): power of module `j` (1-based), the sum of its male and female joints, watts.
    ///
    /// # Panics
    /// If `module` is outside `1..=N` for the snake's `N` modules.
    #[must_use]
    pub fn module_power_w(&self, module: usize) -> f64 {
        let modules = self.joint_power_w.len() / 2;
        assert!(
            (1..=modules).contains(&module),
            "module {module} out of 1..={modules}"
        );
        self.joint_power_w[2 * module - 2] + self.joint_power_w[2 * module - 1]
    }
}

/// Per-slot sums filled by the physics loop, one entry per joint (allocated once per
/// environment, cleared each slot).
#[derive(Debug, Clone, Default)]
struct SlotAccumulator {
    power: Vec<f64>,
    torque: Vec<f64>,
    angvel: Vec<f64>,
    contacts: usize,
    steps: usize,
}

impl SlotAccumulator {
    fn new(joints: usize) -> SlotAccumulator {
        SlotAccumulator {
            power: vec![0.0; joints],
            torque: vec![0.0; joints],
            angvel: vec![0.0; joints],
            contacts: 0,
            steps: 0,
        }
    }

    fn clear(&mut self) {
        for sums in [&mut self.power, &mut self.torque, &mut self.angvel] {
            sums.fill(0.0);
        }
        self.contacts = 0;
        self.steps = 0;
    }
}

/// The snake on a flat floor, driven one time slot at a time.
///
/// ```
/// use snakegait::env::{EnvConfig, SnakeEnv};
/// let model = snakegait::mujoco::Model::from_xml("models/snake8.xml").unwrap();
/// let mut env = SnakeEnv::new(&model, EnvConfig::default()).unwrap();
/// let report = env.step_slot(18.0).unwrap();
/// assert_eq!(report.slot, 1);
/// assert!(report.power_w > 0.0);
/// ```
#[derive(Clone)]
pub struct SnakeEnv {
    data: Data,
    layout: SnakeLayout,
    config: EnvConfig,
    physics_steps_per_control: usize,
    clock: GaitClock,
    slot: usize,
    /// Head and centre of mass at the episode start and at the previous slot's end.
    start: Points,
    prev: Points,
    accumulator: SlotAccumulator,
    /// The current control step's joint targets (allocated once).
    targets: Vec<f64>,
    /// Link centres in the x-z plane after every control step, when asked for (animations).
    pose_log: Option<Vec<Pose>>,
}

/// The links' centres of mass in the x-z side view, head first, metres.
pub type Pose = Vec<[f64; 2]>;

/// The two measuring points, world metres.
#[derive(Debug, Clone, Copy, Default)]
struct Points {
    head: [f64; 3],
    com: [f64; 3],
}

impl SnakeEnv {
    /// Builds the environment on a loaded model and resets it to the episode start.
    pub fn new(model: &Arc<Model>, config: EnvConfig) -> Result<SnakeEnv> {
        config.validate()?;
        let physics_steps_per_control = physics_steps_per_control(model, &config)?;
        let layout = SnakeLayout::resolve(model)?;
        let joints = layout.joints();
        let mut env = SnakeEnv {
            data: Data::new(model)?,
            layout,
            config,
            physics_steps_per_control,
            clock: GaitClock::new(PhaseMode::default()),
            slot: 0,
            start: Points::default(),
            prev: Points::default(),
            pose_log: None,
            accumulator: SlotAccumulator::new(joints),
            targets: vec![0.0; joints],
        };
        env.reset()?;
        Ok(env)
    }

    /// Episode start: at rest at the origin, straight, gait phase `t = 0`.
    pub fn reset(&mut self) -> Result<()> {
        self.data.reset();
        self.data.qpos_mut()[self.layout.base_height_qpos] += self.config.start_lift_m;
        self.data.forward()?;
        self.clock = GaitClock::new(self.config.phase);
        self.slot = 0;
        self.start = self.points();
        self.prev = self.start;
        Ok(())
    }

    /// Sets the lift of the following episode starts ([`EnvConfig::start_lift_m`]).
    pub fn set_start_lift_m(&mut self, lift_m: f64) -> Result<()> {
        let config = EnvConfig {
            start_lift_m: lift_m,
            ..self.config.clone()
        };
        config.validate()?;
        self.config = config;
        Ok(())
    }

    /// One control step at gait frequency `freq_deg` outside any slot's measurements: the eq. (5)
    /// targets into `ctrl`, then the physics steps. For tests of the gait and for `bench`; an
    /// episode is made of [`SnakeEnv::step_slot`]s.
    pub fn step_control(&mut self, freq_deg: f64) -> Result<()> {
        self.apply_gait(freq_deg);
        self.integrate_control_step()
    }

    /// Runs one time slot at gait frequency `freq_deg` (degrees per control step) and reports it.
    pub fn step_slot(&mut self, freq_deg: f64) -> Result<SlotReport> {
        self.step_slot_watched(freq_deg, |_| {})
    }

    /// [`SnakeEnv::step_slot`], with `watch` shown the environment after every control step (what
    /// a slot's means hide: a link's roll, say).
    pub fn step_slot_watched(
        &mut self,
        freq_deg: f64,
        mut watch: impl FnMut(&SnakeEnv),
    ) -> Result<SlotReport> {
        self.accumulator.clear();
        for _ in 0..self.config.control_steps_per_slot {
            self.apply_gait(freq_deg);
            self.integrate_control_step()?;
            if self.pose_log.is_some() {
                self.log_pose()?;
            }
            watch(self);
        }
        self.finish_slot()
    }

    /// Starts recording the links' side-view positions after every control step (and the
    /// start pose); [`SnakeEnv::take_poses`] returns them. Costs one `mj_kinematics` per control
    /// step, so only animations ask for it.
    pub fn record_poses(&mut self) -> Result<()> {
        self.pose_log = Some(Vec::new());
        self.log_pose()
    }

    /// The recorded poses (empty when not recording), and recording stops.
    pub fn take_poses(&mut self) -> Vec<Pose> {
        self.pose_log.take().unwrap_or_default()
    }

    fn log_pose(&mut self) -> Result<()> {
        self.data.kinematics()?;
        let xipos = self.data.xipos();
        let pose: Pose = self
            .layout
            .link_bodies
            .iter()
            .map(|&body| [xipos[body][0], xipos[body][2]])
            .collect();
        if let Some(log) = &mut self.pose_log {
            log.push(pose);
        }
        Ok(())
    }

    /// Stage 1: eq. (5) targets of the current control step into `ctrl` (held for the whole step).
    fn apply_gait(&mut self, freq_deg: f64) {
        let wave = self.clock.tick(freq_deg);
        self.config
            .gait_at(freq_deg)
            .targets_rad(wave, &mut self.targets);
        let ctrl = self.data.ctrl_mut();
        for (joint, target) in self.targets.iter().enumerate() {
            ctrl[self.layout.joint_actuator[joint]] = *target;
        }
    }

    /// Stage 2: the control step's physics steps, with eq. (6)'s `|tau * dphi|` sampled each step.
    fn integrate_control_step(&mut self) -> Result<()> {
        let acc = &mut self.accumulator;
        for _ in 0..self.physics_steps_per_control {
            self.data.step()?;
            let force = self.data.actuator_force();
            let qvel = self.data.qvel();
            for joint in 0..self.layout.joints() {
                let tau = force[self.layout.joint_actuator[joint]];
                let omega = qvel[self.layout.joint_dof[joint]];
                acc.power[joint] += (tau * omega).abs();
                acc.torque[joint] += tau;
                acc.angvel[joint] += omega;
            }
            acc.contacts += self.data.ncon();
            acc.steps += 1;
        }
        Ok(())
    }

    /// Stage 3: slot averages (eqs. 6-8, 10), forward velocity, observation, termination.
    fn finish_slot(&mut self) -> Result<SlotReport> {
        if let Err(err) = self.data.check_warnings() {
            // MuJoCo resets the state after some warnings (bad qacc), and its clock with it:
            // the slot's end is counted from the steps taken instead
            return Err(match err {
                Error::SimulationWarning {
                    model,
                    warning,
                    message,
                    ..
                } => Error::SimulationWarning {
                    model,
                    warning,
                    message,
                    time_s: ((self.slot + 1)
                        * self.config.control_steps_per_slot
                        * self.physics_steps_per_control) as f64
                        * self.data.model().timestep(),
                },
                other => other,
            });
        }
        // Positions must describe the slot's end, not the state before its last integration.
        self.data.kinematics()?;
        let time_s = self.data.time();
        if !self
            .data
            .qpos()
            .iter()
            .chain(self.data.qvel())
            .all(|v| v.is_finite())
        {
            return Err(Error::NonFinite {
                time_s,
                what: "qpos/qvel",
            });
        }
        self.slot += 1;
        let acc = &self.accumulator;
        let steps = acc.steps.max(1) as f64;
        let slot_s = steps * self.data.model().timestep();
        let joint_power_w: Vec<f64> = acc.power.iter().map(|sum| sum / steps).collect();
        let power_w = joint_power_w.iter().sum();
        let now = self.points();
        let (dx, dy) = (
            now.head[0] - self.prev.head[0],
            now.head[1] - self.prev.head[1],
        );
        let com_dx = now.com[0] - self.prev.com[0];
        let (head_velocity_mps, com_velocity_mps) = (dx / slot_s, com_dx / slot_s);
        let (start, prev, point) = match self.config.velocity_point {
            VelocityPoint::Com => (self.start.com, self.prev.com, now.com),
            VelocityPoint::Head => (self.start.head, self.prev.head, now.head),
        };
        let (velocity_mps, progress_m) = match self.config.direction {
            Direction::Forward => ((point[0] - prev[0]) / slot_s, point[0] - start[0]),
            Direction::Travel => {
                let net = [point[0] - start[0], point[1] - start[1]];
                let distance = net[0].hypot(net[1]);
                let step = [point[0] - prev[0], point[1] - prev[1]];
                let along = if distance > 0.0 {
                    (step[0] * net[0] + step[1] * net[1]) / distance
                } else {
                    0.0
                };
                (along / slot_s, distance)
            }
        };
        let joints = self.layout.joints();
        let mut observation = vec![0.0; OBSERVATION_PER_JOINT * joints];
        let qpos = self.data.qpos();
        for joint in 0..joints {
            observation[joint] = acc.torque[joint] / steps / self.torque_scale(joint);
            observation[joints + joint] = acc.angvel[joint] / steps / OBS_ANGVEL_SCALE;
            observation[2 * joints + joint] =
                qpos[self.layout.joint_qpos[joint]] / std::f64::consts::FRAC_PI_2;
        }
        let terminated = progress_m >= self.config.goal_distance_m;
        let report = SlotReport {
            slot: self.slot,
            t_end_s: time_s,
            joint_power_w,
            power_w,
            velocity_mps,
            head_velocity_mps,
            com_velocity_mps,
            speed_eq10_mps: dx.hypot(dy) / slot_s,
            head: now.head,
            com: now.com,
            progress_m,
            observation,
            mean_contacts: acc.contacts as f64 / steps,
            terminated,
            truncated: !terminated && self.slot >= self.config.max_slots,
        };
        self.prev = now;
        Ok(report)
    }

    /// Torque that maps to 1.0 in the observation: the actuator's force limit.
    fn torque_scale(&self, joint: usize) -> f64 {
        let [lo, hi] = self.data.model().actuator_forcerange()[self.layout.joint_actuator[joint]];
        let limit = lo.abs().max(hi.abs());
        if limit > 0.0 {
            limit
        } else {
            1.0
        }
    }

    /// Head link's centre of mass, world metres.
    #[must_use]
    pub fn head(&self) -> [f64; 3] {
        self.data.xipos()[self.layout.link_bodies[0]]
    }

    /// The robot's centre of mass: the link centres weighted by the links' masses, world metres.
    #[must_use]
    pub fn com(&self) -> [f64; 3] {
        let (xipos, mass) = (self.data.xipos(), self.data.model().body_mass());
        let mut weighted = [0.0; 3];
        let mut total = 0.0;
        for &body in &self.layout.link_bodies {
            for (sum, x) in weighted.iter_mut().zip(xipos[body]) {
                *sum += mass[body] * x;
            }
            total += mass[body];
        }
        weighted.map(|sum| sum / total)
    }

    fn points(&self) -> Points {
        Points {
            head: self.head(),
            com: self.com(),
        }
    }

    /// Control steps since the episode start (`t` of eq. 5).
    #[must_use]
    pub fn control_step(&self) -> u64 {
        self.clock.t()
    }

    /// Physics steps per control step (control step / timestep).
    #[must_use]
    pub fn physics_steps_per_control(&self) -> usize {
        self.physics_steps_per_control
    }

    /// The environment's configuration.
    #[must_use]
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// The resolved model layout.
    #[must_use]
    pub fn layout(&self) -> &SnakeLayout {
        &self.layout
    }

    /// The simulation state (read-only).
    #[must_use]
    pub fn data(&self) -> &Data {
        &self.data
    }
}

/// Most physics steps per control step (a 50 ms step at the smallest sensible timestep, 10 us,
/// is 5,000): beyond, a model's tiny timestep would make a run that never ends.
const MAX_PHYSICS_STEPS_PER_CONTROL: usize = 10_000;

/// The control step must be a whole number of physics steps.
pub(crate) fn physics_steps_per_control(model: &Model, config: &EnvConfig) -> Result<usize> {
    let ratio = config.control_dt_s / model.timestep();
    let steps = ratio.round();
    if !(model.timestep().is_finite() && model.timestep() > 0.0) {
        return Err(Error::ModelStructure {
            path: model.path().to_path_buf(),
            message: format!("timestep {} s must be positive", model.timestep()),
        });
    }
    if steps > MAX_PHYSICS_STEPS_PER_CONTROL as f64 {
        return Err(Error::InvalidValue {
            key: "env.control_dt_s".into(),
            value: config.control_dt_s.to_string(),
            reason: format!(
                "is {steps} physics steps of {} s ({}); at most {MAX_PHYSICS_STEPS_PER_CONTROL}",
                model.timestep(),
                model.path().display()
            ),
        });
    }
    if steps < 1.0 || (ratio - steps).abs() > 1e-9 {
        return Err(Error::InvalidValue {
            key: "env.control_dt_s".into(),
            value: config.control_dt_s.to_string(),
            reason: format!(
                "must be a whole multiple of the model timestep {} s ({})",
                model.timestep(),
                model.path().display()
            ),
        });
    }
    Ok(steps as usize)
}
