//! `snakegait bench`: how fast the environment runs next to the bare physics (README, "Command
//! line"; results in BENCHMARKS.md).

use crate::env::{EnvConfig, SnakeEnv};
use crate::error::Result;
use crate::mujoco::{Data, Model};
use crate::robot::PAPER_ACTIONS_DEG;
use rand::{Rng, SeedableRng};
use std::sync::Arc;
use std::time::Instant;

/// Measured throughput of the three loops.
#[derive(Debug, Clone)]
pub struct BenchReport {
    /// Physics steps per loop.
    pub steps: usize,
    /// Env loop (random action every slot, power and observations included), physics steps/s.
    pub env_steps_per_s: f64,
    /// Bare `mj_step` loop replaying the env loop's control sequence from the same start.
    pub raw_steps_per_s: f64,
    /// Bare `mj_step` from rest with zero control (compare with `mujoco-testspeed MODEL N 1 0`).
    pub rest_steps_per_s: f64,
    /// Mean contacts per step in the crawling (env) trajectory.
    pub crawling_contacts_per_step: f64,
    /// Mean contacts per step at rest.
    pub rest_contacts_per_step: f64,
    /// Simulated seconds per wall second in the env loop.
    pub env_realtime_factor: f64,
    /// Forward head progress over the env loop, metres.
    pub env_progress_m: f64,
    /// With profiling: microseconds per step in each MuJoCo stage of the replayed loop (stage
    /// names of [`crate::mujoco::STAGE_NAMES`]).
    pub stage_us_per_step: Vec<(&'static str, f64)>,
}

impl BenchReport {
    /// `key=value` lines for scripts.
    #[must_use]
    pub fn to_key_values(&self) -> String {
        let stages: String = self
            .stage_us_per_step
            .iter()
            .map(|(name, us)| format!("stage_{name}_us_per_step={us:.3}\n"))
            .collect();
        stages
            + &format!(
            "steps={}\nenv_steps_per_s={:.0}\nraw_steps_per_s={:.0}\nrest_steps_per_s={:.0}\nenv_over_raw={:.4}\n\
             crawling_contacts_per_step={:.2}\nrest_contacts_per_step={:.2}\nenv_realtime_factor={:.1}\nenv_progress_m={:.3}\n",
            self.steps,
            self.env_steps_per_s,
            self.raw_steps_per_s,
            self.rest_steps_per_s,
            self.env_steps_per_s / self.raw_steps_per_s,
            self.crawling_contacts_per_step,
            self.rest_contacts_per_step,
            self.env_realtime_factor,
            self.env_progress_m,
        )
    }
}

/// Runs the three loops for about `steps` physics steps each (rounded up to whole slots); with
/// `profile`, replays the control sequence once more with MuJoCo's stage timers on.
pub fn run(model: &Arc<Model>, steps: usize, seed: u64, profile: bool) -> Result<BenchReport> {
    let config = EnvConfig {
        max_slots: usize::MAX,
        ..EnvConfig::default()
    };
    let mut env = SnakeEnv::new(model, config.clone())?;
    let steps_per_slot = env.physics_steps_per_control() * config.control_steps_per_slot;
    let slots = steps.div_ceil(steps_per_slot).max(1);
    let steps = slots * steps_per_slot;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let actions: Vec<f64> = (0..slots)
        .map(|_| PAPER_ACTIONS_DEG[rng.random_range(0..PAPER_ACTIONS_DEG.len())])
        .collect();

    let started = Instant::now();
    let mut contacts = 0.0;
    let mut progress = 0.0;
    for &action in &actions {
        let report = env.step_slot(action)?;
        contacts += report.mean_contacts;
        progress = report.progress_m;
    }
    let env_s = started.elapsed().as_secs_f64();

    // The same control sequence, recorded from the env's own control steps (untimed), so the
    // timed loop is nothing but ctrl writes and mj_step.
    let mut sequence = Vec::with_capacity(slots * config.control_steps_per_slot);
    env.reset()?;
    for &action in &actions {
        for _ in 0..config.control_steps_per_slot {
            env.step_control(action)?;
            sequence.push(env.data().ctrl().to_vec());
        }
    }
    let mut data = Data::new(model)?;
    data.forward()?;
    let substeps = env.physics_steps_per_control();
    let started = Instant::now();
    for ctrl in &sequence {
        data.ctrl_mut().copy_from_slice(ctrl);
        for _ in 0..substeps {
            data.step()?;
        }
    }
    let raw_s = started.elapsed().as_secs_f64();

    let stage_us_per_step = if profile {
        crate::mujoco::enable_stage_timers()?;
        let mut data = Data::new(model)?;
        data.forward()?;
        for ctrl in &sequence {
            data.ctrl_mut().copy_from_slice(ctrl);
            for _ in 0..substeps {
                data.step()?;
            }
        }
        crate::mujoco::STAGE_NAMES
            .iter()
            .zip(data.stage_times_us())
            .map(|(&name, us)| (name, us / steps as f64))
            .collect()
    } else {
        Vec::new()
    };
    data.reset();
    let started = Instant::now();
    let mut rest_contacts = 0usize;
    for _ in 0..steps {
        data.step()?;
        rest_contacts += data.ncon();
    }
    let rest_s = started.elapsed().as_secs_f64();
    data.check_warnings()?;

    Ok(BenchReport {
        steps,
        env_steps_per_s: steps as f64 / env_s,
        raw_steps_per_s: steps as f64 / raw_s,
        rest_steps_per_s: steps as f64 / rest_s,
        crawling_contacts_per_step: contacts / slots as f64,
        rest_contacts_per_step: rest_contacts as f64 / steps as f64,
        env_realtime_factor: steps as f64 * model.timestep() / env_s,
        env_progress_m: progress,
        stage_us_per_step,
    })
}

/// Per method: microseconds per slot in the agent (act + learn) and in the environment.
#[derive(Debug, Clone)]
pub struct AgentTiming {
    /// Method name.
    pub method: &'static str,
    /// Slots timed.
    pub slots: u64,
    /// Agent time per slot, microseconds.
    pub agent_us_per_slot: f64,
    /// Environment (physics) time per slot, microseconds.
    pub physics_us_per_slot: f64,
}

/// Runs `episodes` episodes of every method of the config at its first scenario's first weight,
/// on one thread, timing agent and environment separately.
pub fn agents(config_path: &std::path::Path, episodes: usize) -> Result<Vec<AgentTiming>> {
    use crate::experiment::{config::ExperimentConfig, prepare};
    let config = ExperimentConfig::load(config_path, &[])?;
    let (experiment, _) = prepare(&config, config_path)?;
    let weight = config.scenarios[0].schedule[0].w;
    config
        .methods()
        .into_iter()
        .map(|method| {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
            let mut agent = experiment.new_agent(method, &config.tabular, &mut rng)?;
            let mut env = experiment.new_env()?;
            let mut times = crate::agents::episode::SlotTimes::default();
            for _ in 0..episodes {
                experiment.run_episode_timed(
                    &mut env,
                    agent.as_mut(),
                    &mut rng,
                    weight,
                    &mut times,
                )?;
            }
            let per_slot = |s: f64| s * 1e6 / times.slots.max(1) as f64;
            Ok(AgentTiming {
                method: method.name(),
                slots: times.slots,
                agent_us_per_slot: per_slot(times.agent_s),
                physics_us_per_slot: per_slot(times.env_s),
            })
        })
        .collect()
}
