//! Constant actions from rest, over an ensemble of slightly lifted starts: the oracle's episodes
//! and the rollouts of `snakegait converge` (docs/DESIGN.md, "Steady and chaotic gaits").
//!
//! An episode of a constant action is the prefix of a longer rollout of the same action from the
//! same start (the physics is deterministic), so one simulation gives both: the episode up to the
//! goal and the rollout's slot means.

use super::config::VelocityMeasure;
use crate::env::{EnvConfig, Normalization, SlotReport, SnakeEnv, ENSEMBLE_LIFT_STEP_M};
use crate::error::Result;
use crate::mujoco::Model;
use std::sync::Arc;
use std::time::Instant;

/// One constant action from one start: every slot until both the rollout length and the episode
/// end (goal or slot cap) are reached.
#[derive(Debug, Clone)]
pub(crate) struct ConstantRun {
    /// The slots, from the first.
    pub reports: Vec<SlotReport>,
    /// Slots of the episode (from rest to the goal, or to the slot cap).
    pub episode_slots: usize,
    /// Physics steps simulated.
    pub physics_steps: u64,
    /// Wall time of the simulation, seconds.
    pub wall_s: f64,
}

/// Means over an episode's slots (as the runner records them, eq. 11 and 14).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct EpisodeMeans {
    /// Mean robot power, watts.
    pub power_w: f64,
    /// Mean objective velocity, m/s.
    pub velocity_mps: f64,
    /// Mean clipped f_p.
    pub f_p: f64,
    /// Mean clipped f_v.
    pub f_v: f64,
}

impl EpisodeMeans {
    /// The episode's mean U at `weight` (eq. 22 is linear, so the mean of the slots' U is the
    /// scalarised mean of their objectives).
    pub(crate) fn return_u(&self, weight: f64) -> f64 {
        crate::env::scalarize(weight, [self.f_p, self.f_v])
    }
}

/// The start lift of ensemble member `member` (member 0 is the model's own start).
pub(crate) fn lift_of(member: usize) -> f64 {
    member as f64 * ENSEMBLE_LIFT_STEP_M
}

/// Runs `freq_deg` from rest with the start lifted by `lift_m`, for at least `rollout_slots` slots
/// and until the episode ends (goal or `env.max_slots`).
pub(crate) fn run(
    model: &Arc<Model>,
    env: &EnvConfig,
    freq_deg: f64,
    lift_m: f64,
    rollout_slots: usize,
) -> Result<ConstantRun> {
    let started = Instant::now();
    let mut sim = SnakeEnv::new(
        model,
        EnvConfig {
            max_slots: usize::MAX,
            start_lift_m: lift_m,
            ..env.clone()
        },
    )?;
    let mut reports = Vec::new();
    let mut episode_slots = None;
    while episode_slots.is_none() || reports.len() < rollout_slots {
        let report = sim.step_slot(freq_deg)?;
        let ended = report.progress_m >= env.goal_distance_m || report.slot >= env.max_slots;
        reports.push(report);
        if ended && episode_slots.is_none() {
            episode_slots = Some(reports.len());
        }
    }
    let physics_steps =
        (reports.len() * env.control_steps_per_slot * sim.physics_steps_per_control()) as u64;
    Ok(ConstantRun {
        reports,
        episode_slots: episode_slots.unwrap_or(0),
        physics_steps,
        wall_s: started.elapsed().as_secs_f64(),
    })
}

impl ConstantRun {
    /// Means over the episode's slots, normalised by `normalization`.
    pub(crate) fn episode(
        &self,
        normalization: &Normalization,
        measure: VelocityMeasure,
    ) -> EpisodeMeans {
        let slots = &self.reports[..self.episode_slots];
        let n = slots.len() as f64;
        let mut sums = [0.0; 4];
        for report in slots {
            let velocity = report.objective_velocity_mps(measure);
            let [f_p, f_v] = normalization.objectives(report.power_w, velocity);
            for (sum, v) in sums.iter_mut().zip([report.power_w, velocity, f_p, f_v]) {
                *sum += v;
            }
        }
        let [power_w, velocity_mps, f_p, f_v] = sums.map(|s| s / n);
        EpisodeMeans {
            power_w,
            velocity_mps,
            f_p,
            f_v,
        }
    }

    /// Mean robot power and objective velocity over slots `skip + 1 ..= slots` of the rollout
    /// (the start-up excluded).
    pub(crate) fn rollout_means(
        &self,
        skip: usize,
        slots: usize,
        measure: VelocityMeasure,
    ) -> [f64; 2] {
        let window = &self.reports[skip.min(slots - 1)..slots];
        let n = window.len() as f64;
        [
            window.iter().map(|r| r.power_w).sum::<f64>() / n,
            window
                .iter()
                .map(|r| r.objective_velocity_mps(measure))
                .sum::<f64>()
                / n,
        ]
    }
}
