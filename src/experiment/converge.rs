//! `snakegait converge`: every constant action of a config under a ladder of integration
//! settings (timestep x integrator), each from an ensemble of slightly lifted starts, normalised
//! once with the finest setting's calibration so that differences are physics, not calibration
//! (docs/DESIGN.md, "Converged physics"). The report judges the ladder.

use super::calibration::calibrate;
use super::config::ExperimentConfig;
use super::constant::{self, ConstantRun};
use crate::error::{Error, Result};
use crate::math::Ensemble;
use crate::mujoco::{Integrator, Model};
use crate::records::converge::{ActionRecord, Ladder, SettingRecord, SwitchingRecord};
use rayon::prelude::*;
use std::path::Path;
use std::sync::Arc;

/// What to measure.
#[derive(Debug, Clone)]
pub struct LadderOptions {
    /// Timesteps, seconds.
    pub timesteps_s: Vec<f64>,
    /// Integrators (every timestep with each).
    pub integrators: Vec<Integrator>,
    /// Starts per ensemble (member `k` lifts the start by `k` x 0.1 um).
    pub starts: usize,
    /// Rollout length, slots.
    pub rollout_slots: usize,
    /// Start-up slots left out of the rollout means.
    pub skip_slots: usize,
    /// Seeded random switching sequences (uniform over the actions, slot by slot).
    pub random_sequences: usize,
    /// Slots of each random sequence (its last action is then held to the goal).
    pub sequence_slots: usize,
    /// Given switching sequences, frequencies per slot, each with its source's name.
    pub sequences: Vec<(String, Vec<f64>)>,
}

impl Default for LadderOptions {
    fn default() -> Self {
        LadderOptions {
            timesteps_s: vec![0.00025, 0.0005, 0.001, 0.002, 0.005],
            integrators: vec![Integrator::Euler],
            starts: 8,
            rollout_slots: 60,
            skip_slots: 4,
            random_sequences: 12,
            sequence_slots: 12,
            sequences: Vec::new(),
        }
    }
}

/// Most starts per ensemble and rollout slots `converge` accepts (bounds its work up front).
const MAX_STARTS: usize = 64;
const MAX_ROLLOUT_SLOTS: usize = 2000;
const MAX_SEQUENCES: usize = 1000;

impl LadderOptions {
    fn validate(&self) -> Result<()> {
        let invalid = |key: &str, value: String, reason: String| {
            Err(Error::InvalidValue {
                key: key.into(),
                value,
                reason,
            })
        };
        if self.timesteps_s.is_empty() {
            return invalid("--timesteps-ms", "none".into(), "name at least one".into());
        }
        if self.integrators.is_empty() {
            return invalid("--integrators", "none".into(), "name at least one".into());
        }
        if !(1..=MAX_STARTS).contains(&self.starts) {
            return invalid(
                "--starts",
                self.starts.to_string(),
                format!("must be in 1..={MAX_STARTS}"),
            );
        }
        if !(1..=MAX_ROLLOUT_SLOTS).contains(&self.rollout_slots) {
            return invalid(
                "--slots",
                self.rollout_slots.to_string(),
                format!("must be in 1..={MAX_ROLLOUT_SLOTS}"),
            );
        }
        if self.random_sequences + self.sequences.len() > MAX_SEQUENCES {
            return invalid(
                "--switching",
                (self.random_sequences + self.sequences.len()).to_string(),
                format!("at most {MAX_SEQUENCES} sequences in all"),
            );
        }
        if !(1..=MAX_ROLLOUT_SLOTS).contains(&self.sequence_slots) {
            return invalid(
                "--switching-slots",
                self.sequence_slots.to_string(),
                format!("must be in 1..={MAX_ROLLOUT_SLOTS}"),
            );
        }
        if self.skip_slots >= self.rollout_slots {
            return invalid(
                "--skip-slots",
                self.skip_slots.to_string(),
                format!("must be below --slots ({})", self.rollout_slots),
            );
        }
        Ok(())
    }
}

/// The ladder's settings: the model's own first among equals, then every (timestep,
/// integrator), finest timestep first; RK4 before the others at equal timestep (the most
/// accurate setting is the reference).
fn settings(model: &Model, options: &LadderOptions) -> Vec<(f64, Integrator)> {
    let mut all: Vec<(f64, Integrator)> = options
        .timesteps_s
        .iter()
        .flat_map(|&dt| options.integrators.iter().map(move |&i| (dt, i)))
        .chain([(model.timestep(), model.integrator())])
        .collect();
    let rank = |i: Integrator| match i {
        Integrator::Rk4 => 0,
        Integrator::Implicit => 1,
        Integrator::Euler => 2,
    };
    all.sort_by(|a, b| a.0.total_cmp(&b.0).then(rank(a.1).cmp(&rank(b.1))));
    all.dedup();
    all
}

/// Runs the ladder for the actions, weights, environment and calibration settings of `config`
/// (read from `config_path`) on `model`.
pub(crate) fn ladder(
    config: &ExperimentConfig,
    config_path: &Path,
    model: &Arc<Model>,
    options: &LadderOptions,
) -> Result<Ladder> {
    options.validate()?;
    let env = config.env_config()?;
    let models: Vec<Arc<Model>> = settings(model, options)
        .into_iter()
        .map(|(dt, integrator)| {
            let variant = model.with_integration(dt, integrator)?;
            // Every setting must hold the control step as whole physics steps.
            crate::env::SnakeEnv::new(&variant, env.clone())?;
            Ok(variant)
        })
        .collect::<Result<_>>()?;
    let (_, normalization) = calibrate(config, config_path, &models[0])?;
    let weights = config.schedule_weights();
    let actions = &config.gait.actions_deg;
    let jobs: Vec<(usize, usize, usize)> = (0..models.len())
        .flat_map(|s| {
            (0..actions.len()).flat_map(move |a| (0..options.starts).map(move |k| (s, a, k)))
        })
        .collect();
    let runs: Vec<ConstantRun> = jobs
        .par_iter()
        .map(|&(s, a, k)| {
            constant::run(
                &models[s],
                &env,
                actions[a],
                constant::lift_of(k),
                options.rollout_slots,
            )
        })
        .collect::<Result<_>>()?;
    let measure = config.velocity;
    let mut records = Vec::new();
    for s in 0..models.len() {
        for (a, &freq_deg) in actions.iter().enumerate() {
            let members: Vec<&ConstantRun> = jobs
                .iter()
                .zip(&runs)
                .filter(|((js, ja, _), _)| *js == s && *ja == a)
                .map(|(_, run)| run)
                .collect();
            let means: Vec<[f64; 2]> = members
                .iter()
                .map(|r| r.rollout_means(options.skip_slots, options.rollout_slots, measure))
                .collect();
            let episodes: Vec<_> = members
                .iter()
                .map(|r| r.episode(&normalization, measure))
                .collect();
            records.push(ActionRecord {
                setting: s,
                freq_deg,
                power_w: Ensemble::of(&means.iter().map(|m| m[0]).collect::<Vec<_>>()),
                velocity_mps: Ensemble::of(&means.iter().map(|m| m[1]).collect::<Vec<_>>()),
                return_u: weights
                    .iter()
                    .map(|&w| {
                        Ensemble::of(&episodes.iter().map(|e| e.return_u(w)).collect::<Vec<_>>())
                    })
                    .collect(),
            });
        }
    }
    let sequences = switching_sequences(config, options)?;
    let switching = switching(
        config,
        &models,
        normalization,
        &sequences,
        options.starts,
        &weights,
    )?;
    let settings = models
        .iter()
        .enumerate()
        .map(|(s, variant)| {
            let (physics_steps, wall_s) = jobs
                .iter()
                .zip(&runs)
                .filter(|((js, _, _), _)| *js == s)
                .fold((0u64, 0.0), |(n, w), (_, r)| {
                    (n + r.physics_steps, w + r.wall_s)
                });
            let (physics_steps, wall_s) = (physics_steps + switching[s].1, wall_s + switching[s].2);
            SettingRecord {
                integrator: variant.integrator().name().into(),
                timestep_s: variant.timestep(),
                model_own: variant.timestep() == model.timestep()
                    && variant.integrator() == model.integrator(),
                physics_steps,
                wall_s,
                sim_s: physics_steps as f64 * variant.timestep(),
            }
        })
        .collect();
    Ok(Ladder {
        model: model.path().display().to_string(),
        settings,
        actions: records,
        weights,
        starts: options.starts,
        rollout_slots: options.rollout_slots,
        skip_slots: options.skip_slots,
        sequences,
        switching: switching
            .into_iter()
            .flat_map(|(records, _, _)| records)
            .collect(),
    })
}

/// The random sequences (seeded ChaCha, the same for every ladder) and the given ones.
fn switching_sequences(
    config: &ExperimentConfig,
    options: &LadderOptions,
) -> Result<Vec<(String, Vec<f64>)>> {
    use rand::{Rng, SeedableRng};
    let actions = &config.gait.actions_deg;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(SWITCHING_SEED);
    let random = (0..options.random_sequences).map(|k| {
        let sequence = (0..options.sequence_slots)
            .map(|_| actions[rng.random_range(0..actions.len())])
            .collect();
        (format!("random {k}"), sequence)
    });
    let all: Vec<(String, Vec<f64>)> = random.chain(options.sequences.iter().cloned()).collect();
    for (source, sequence) in &all {
        if let Some(bad) = sequence.iter().find(|f| !actions.contains(f)) {
            return Err(crate::invalid!(
                "--sequences",
                bad,
                "{source}: every frequency must be one of the config's actions {actions:?}"
            ));
        }
        if sequence.is_empty() {
            return Err(crate::invalid!(
                "--sequences",
                source,
                "holds an empty sequence"
            ));
        }
    }
    Ok(all)
}

/// Seed of the random switching sequences.
const SWITCHING_SEED: u64 = 31;

/// Per setting: every sequence's episodes from each start, with the physics steps and the wall
/// time (summed over threads) they took.
fn switching(
    config: &ExperimentConfig,
    models: &[Arc<Model>],
    normalization: crate::env::Normalization,
    sequences: &[(String, Vec<f64>)],
    starts: usize,
    weights: &[f64],
) -> Result<Vec<(Vec<SwitchingRecord>, u64, f64)>> {
    let actions = &config.gait.actions_deg;
    models
        .iter()
        .enumerate()
        .map(|(s, model)| {
            let factory = super::EnvFactory::new(config, Arc::clone(model), normalization)?;
            let per_slot = factory.env(0.5)?.physics_steps_per_slot() as u64;
            let mut records = Vec::new();
            let (mut steps, mut wall_s) = (0, 0.0);
            for (k, (_, sequence)) in sequences.iter().enumerate() {
                let indices: Vec<usize> = sequence
                    .iter()
                    .map(|f| actions.iter().position(|a| a == f).expect("checked"))
                    .collect();
                let started = std::time::Instant::now();
                let replay = super::optimum::replay(&factory, &indices, starts as u32)?;
                wall_s += started.elapsed().as_secs_f64() * rayon::current_num_threads() as f64;
                steps += replay.slots * per_slot;
                records.push(SwitchingRecord {
                    setting: s,
                    sequence: k,
                    returns_u: weights.iter().map(|&w| replay.returns(w)).collect(),
                });
            }
            Ok((records, steps, wall_s))
        })
        .collect()
}

/// `snakegait converge`: loads `config_path` (its model unless `model` names another) and runs
/// the ladder on `threads` worker threads (default: all cores).
pub fn run(
    config_path: &Path,
    model: Option<std::path::PathBuf>,
    options: &LadderOptions,
    threads: Option<usize>,
) -> Result<Ladder> {
    let config = ExperimentConfig::load(config_path, &[])?;
    let model = match model {
        Some(path) => Model::from_xml(path)?,
        None => config.load_model(config_path)?,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(super::threads(threads)?)
        .build()
        .map_err(|err| Error::io("rayon thread pool", std::io::Error::other(err.to_string())))?;
    pool.install(|| ladder(&config, config_path, &model, options))
}
