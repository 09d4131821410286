//! `optimum.from`: a run that takes its optimum from another results folder instead of searching
//! (README, "The optimum"). The optimum is a property of the robot, its environment and its
//! calibration, not of the step the learners train on, so a run that trains on another physics
//! timestep (MO-EC on the reference step, docs/RESULTS.md "MO-EC") can be judged against the
//! optimum of a run at the shipped step: the same model file, the same environment and
//! `[optimum]` search, the same reference step and ensemble. Its U must be the optimum's U, so
//! the run takes the folder's calibration too.

use super::config::ExperimentConfig;
use crate::error::Result;
use crate::records::columns::read_optional_optimum;
use crate::records::manifest::Manifest;
use crate::records::OptimumRecord;
use serde_json::{json, Value};
use std::path::Path;

/// The key every refusal names.
const KEY: &str = "optimum.from";

/// When `config` borrows its optimum, checks the folder it names against the config, fills the
/// calibration bounds the config leaves to calibration with the folder's and returns the
/// folder's optimum records; `None` when the config searches its own. Every refusal names
/// `optimum.from` (or the calibration key) and what differs, before anything is simulated.
pub(crate) fn borrow(
    config: &mut ExperimentConfig,
    config_path: &Path,
) -> Result<Option<Vec<OptimumRecord>>> {
    let Some(folder) = config.optimum.from.clone() else {
        return Ok(None);
    };
    let refuse = |reason: String| crate::invalid!(KEY, format!("{:?}", folder.display()), reason);
    let manifest = crate::records::store::read_manifest(&folder)
        .map_err(|err| refuse(crate::error::one_line(&err.to_string())))?;
    let source = super::add_optimum::folder_config(&folder.join("manifest.json"), &manifest, &[])
        .map_err(|err| refuse(crate::error::one_line(&err.to_string())))?;
    super::add_optimum::same_model_files(&folder.join("manifest.json"), &manifest, config)
        .map_err(|err| refuse(crate::error::one_line(&err.to_string())))?;
    same_integrator(config, config_path, &manifest).map_err(refuse)?;
    let (here, there) = (optimum_settings(config)?, optimum_settings(&source)?);
    if let Some(key) = super::partial::differing_keys(&here, &there).first() {
        let value = |settings: &Value| {
            let pointer = format!("/{}", key.replace('.', "/"));
            settings
                .pointer(&pointer)
                .map_or_else(|| "absent".into(), Value::to_string)
        };
        return Err(refuse(format!(
            "{key} is {} here and {} in the folder: its optimum is another environment's or another search's",
            value(&here),
            value(&there)
        )));
    }
    take_calibration(config, &manifest)?;
    let records = read_optional_optimum(&folder.join("optimum.parquet"))
        .map_err(|err| refuse(crate::error::one_line(&err.to_string())))?
        .filter(|records| !records.is_empty())
        .ok_or_else(|| refuse("the folder holds no optimum (optimum.parquet)".into()))?;
    covers_weights(config, &records).map_err(refuse)?;
    Ok(Some(records))
}

/// The same integrator: the timestep is the one setting a borrowing run may change.
fn same_integrator(
    config: &ExperimentConfig,
    config_path: &Path,
    manifest: &Manifest,
) -> std::result::Result<(), String> {
    let integrator = config
        .load_model(config_path)
        .map_err(|err| err.to_string())?
        .integrator()
        .name();
    match &manifest.info.physics {
        Some(physics) if physics.integrator == integrator => Ok(()),
        recorded => Err(format!(
            "the folder's run integrated with {}, this one with {integrator}",
            recorded
                .as_ref()
                .map_or("an unrecorded integrator", |p| p.integrator.as_str())
        )),
    }
}

/// The settings that make an optimum what it is, besides the model, the timestep and the
/// calibration: the environment's keys, the `[optimum]` search and the ensemble of starts.
fn optimum_settings(config: &ExperimentConfig) -> Result<Value> {
    let mut optimum = serde_json::to_value(&config.optimum)?;
    if let Some(search) = optimum.as_object_mut() {
        search.remove("from");
    }
    Ok(json!({
        "velocity": config.velocity,
        "velocity_point": config.velocity_point,
        "terminal_at_goal": config.terminal_at_goal,
        "gait": config.gait,
        "env": config.env,
        "fuzzy": config.fuzzy,
        "optimum": optimum,
        "report": { "oracle_starts": config.report.oracle_starts },
    }))
}

/// Fills every calibration bound the config leaves to calibration with the folder's; a bound the
/// config fixes must be the folder's.
fn take_calibration(config: &mut ExperimentConfig, manifest: &Manifest) -> Result<()> {
    let folder = &manifest.info.calibration.normalization;
    let calibration = &mut config.calibration;
    for (key, bound, value) in [
        (
            "calibration.p_min_w",
            &mut calibration.p_min_w,
            folder.p_min_w,
        ),
        (
            "calibration.p_max_w",
            &mut calibration.p_max_w,
            folder.p_max_w,
        ),
        (
            "calibration.v_min_mps",
            &mut calibration.v_min_mps,
            folder.v_min_mps,
        ),
        (
            "calibration.v_max_mps",
            &mut calibration.v_max_mps,
            folder.v_max_mps,
        ),
        (
            "calibration.joint_p_max_w",
            &mut calibration.joint_p_max_w,
            folder.joint_p_max_w,
        ),
    ] {
        match *bound {
            Some(fixed) if fixed.to_bits() != value.to_bits() => {
                return Err(crate::invalid!(
                    key,
                    fixed,
                    "is not {value}, the calibration of the folder optimum.from names: the borrowed optimum's U is under its calibration (leave the key out to take it)"
                ));
            }
            _ => *bound = Some(value),
        }
    }
    Ok(())
}

/// Every weight the run measures against the optimum (the schedules' and the front's) has an
/// optimum to the goal in the records.
fn covers_weights(
    config: &ExperimentConfig,
    records: &[OptimumRecord],
) -> std::result::Result<(), String> {
    let missing: Vec<String> = config
        .schedule_weights()
        .iter()
        .chain(&config.report.front_weights)
        .filter(|&&w| crate::records::optimum_at(records, w).is_none())
        .map(f64::to_string)
        .collect();
    if missing.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "the folder's optimum has no row at w = {}",
            missing.join(", ")
        ))
    }
}
