//! Calibration of the eq. (14) bounds: every constant action from rest (docs/DESIGN.md, "Eq. (14)
//! bounds").

use super::config::{Bounds, CalibrationConfig, ExperimentConfig, VelocityMeasure};
use crate::env::{EnvConfig, Normalization, SlotReport, SnakeEnv};
use crate::error::Result;
use crate::mujoco::Model;
use rayon::prelude::*;
use std::sync::Arc;

/// Slot means of one constant action.
#[derive(Debug, Clone, PartialEq)]
pub struct ActionSummary {
    /// Gait frequency, degrees per control step.
    pub freq_deg: f64,
    /// Mean robot power (eq. 8), watts.
    pub power_w: f64,
    /// Mean of the objective's velocity measure, m/s.
    pub velocity_mps: f64,
    /// Largest per-joint mean slot power, watts.
    pub joint_power_w: f64,
    /// Smallest and largest slot power, watts.
    pub slot_power_range_w: [f64; 2],
    /// Smallest and largest slot velocity (objective measure), m/s.
    pub slot_velocity_range_mps: [f64; 2],
}

/// Runs each action for `slots` slots from rest (deterministic: the physics has no noise).
pub(crate) fn summarize_actions(
    model: &Arc<Model>,
    env: &EnvConfig,
    actions: &[f64],
    slots: usize,
    measure: VelocityMeasure,
) -> Result<Vec<ActionSummary>> {
    actions
        .par_iter()
        .map(|&freq_deg| {
            let mut env = SnakeEnv::new(
                model,
                EnvConfig {
                    max_slots: usize::MAX,
                    ..env.clone()
                },
            )?;
            let reports = (0..slots)
                .map(|_| env.step_slot(freq_deg))
                .collect::<Result<Vec<_>>>()?;
            let n = reports.len() as f64;
            let range = |f: &dyn Fn(&SlotReport) -> f64| {
                reports
                    .iter()
                    .map(f)
                    .fold([f64::INFINITY, f64::NEG_INFINITY], |[lo, hi], v| {
                        [lo.min(v), hi.max(v)]
                    })
            };
            let joint_means: Vec<f64> = (0..reports[0].joint_power_w.len())
                .map(|j| reports.iter().map(|r| r.joint_power_w[j]).sum::<f64>() / n)
                .collect();
            Ok(ActionSummary {
                freq_deg,
                power_w: reports.iter().map(|r| r.power_w).sum::<f64>() / n,
                velocity_mps: reports
                    .iter()
                    .map(|r| r.objective_velocity_mps(measure))
                    .sum::<f64>()
                    / n,
                joint_power_w: joint_means.iter().copied().fold(0.0, f64::max),
                slot_power_range_w: range(&|r| r.power_w),
                slot_velocity_range_mps: range(&|r| r.objective_velocity_mps(measure)),
            })
        })
        .collect()
}

/// The whole calibration of a config: every action's summary and the resulting bounds, with
/// range errors attributed to the config file.
pub(crate) fn calibrate(
    config: &ExperimentConfig,
    file: &std::path::Path,
    model: &Arc<Model>,
) -> Result<(Vec<ActionSummary>, Normalization)> {
    let summaries = summarize_actions(
        model,
        &config.env_config()?,
        &config.gait.actions_deg,
        config.calibration.slots,
        config.velocity,
    )?;
    let bounds =
        normalization(&summaries, &config.calibration).map_err(|err| err.in_config(file))?;
    Ok((summaries, bounds))
}

/// Bounds from the calibration (see [`Bounds`]), with any fixed values of `overrides`.
pub(crate) fn normalization(
    summaries: &[ActionSummary],
    overrides: &CalibrationConfig,
) -> Result<Normalization> {
    let min_max = |lo: fn(&ActionSummary) -> f64, hi: fn(&ActionSummary) -> f64| {
        let lo = summaries.iter().map(lo).fold(f64::INFINITY, f64::min);
        let hi = summaries.iter().map(hi).fold(f64::NEG_INFINITY, f64::max);
        (lo, hi)
    };
    let ((p_min, p_max), (v_min, v_max)) = match overrides.bounds {
        Bounds::ActionMeans => (
            min_max(|s| s.power_w, |s| s.power_w),
            min_max(|s| s.velocity_mps, |s| s.velocity_mps),
        ),
        Bounds::SlotExtremes => (
            min_max(|s| s.slot_power_range_w[0], |s| s.slot_power_range_w[1]),
            min_max(
                |s| s.slot_velocity_range_mps[0],
                |s| s.slot_velocity_range_mps[1],
            ),
        ),
    };
    let (_, joint_max) = min_max(|s| s.joint_power_w, |s| s.joint_power_w);
    let n = Normalization {
        p_min_w: overrides.p_min_w.unwrap_or(p_min),
        p_max_w: overrides.p_max_w.unwrap_or(p_max),
        v_min_mps: overrides.v_min_mps.unwrap_or(v_min),
        v_max_mps: overrides.v_max_mps.unwrap_or(v_max),
        joint_p_max_w: overrides.joint_p_max_w.unwrap_or(joint_max),
    };
    for (key, lo, hi) in [
        ("calibration.p_min_w/p_max_w", n.p_min_w, n.p_max_w),
        ("calibration.v_min_mps/v_max_mps", n.v_min_mps, n.v_max_mps),
    ] {
        if lo.is_nan() || hi.is_nan() || lo >= hi {
            return Err(crate::invalid!(key, format!("{lo} / {hi}"), "the minimum must be below the maximum (with a single action, set both bounds in [calibration])"));
        }
    }
    Ok(n)
}

/// The bounds `calibration` gives from a run's recorded per-action means (its manifest's
/// `calibration.actions`): what a run of that calibration section on the same physics uses.
/// `None` when the means cannot give them: no action recorded, or slot-extreme bounds, whose slot
/// ranges a manifest does not keep. (`merge --config` reads it.)
#[cfg(feature = "report")]
pub(crate) fn normalization_from_means(
    actions: &[crate::records::manifest::CalibratedAction],
    calibration: &CalibrationConfig,
) -> Option<Normalization> {
    if actions.is_empty() || calibration.bounds != Bounds::ActionMeans {
        return None;
    }
    let summaries: Vec<ActionSummary> = actions
        .iter()
        .map(|action| ActionSummary {
            freq_deg: action.freq_deg,
            power_w: action.power_w,
            velocity_mps: action.velocity_mps,
            joint_power_w: action.max_joint_power_w,
            // action-mean bounds never read the slot ranges
            slot_power_range_w: [f64::NAN; 2],
            slot_velocity_range_mps: [f64::NAN; 2],
        })
        .collect();
    normalization(&summaries, calibration).ok()
}
