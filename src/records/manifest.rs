//! `manifest.json` and a shard's `info.json`, one typed struct each, written by the runner and
//! `merge` and read by `report` and `merge` (README, "Results folder"). Keys are an API: tests
//! and users read them with any JSON reader.

use super::{Normalization, ReportSettings, RunDescription};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One constant action's calibration means.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibratedAction {
    /// Gait frequency F, degrees per control step.
    pub freq_deg: f64,
    /// Mean robot power, watts.
    pub power_w: f64,
    /// Mean of the objective's velocity, m/s.
    pub velocity_mps: f64,
    /// Largest per-joint mean power, watts.
    pub max_joint_power_w: f64,
}

/// The calibration of a run: every action's means and the eq. (14) bounds in use.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Per action, in config order (empty when every bound was fixed in the config).
    #[serde(default)]
    pub actions: Vec<CalibratedAction>,
    /// The bounds.
    pub normalization: Normalization,
}

/// The integration a run simulated with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhysicsInfo {
    /// Model timestep, seconds.
    pub timestep_s: f64,
    /// `Euler`, `RK4` or `implicit`.
    pub integrator: String,
    /// Physics steps of the run: `setup_physics_steps` plus every task's, i.e. what a run of its
    /// config from scratch simulates, however it was divided into resumed segments or shards (a
    /// reused task whose count its folder did not record counts 0).
    pub physics_steps: u64,
    /// Physics steps of the calibration and the oracle, which every process computes; counted
    /// once.
    #[serde(default)]
    pub setup_physics_steps: u64,
    /// Physics steps of each task, by task id (README, "Long runs"): training, greedy and front
    /// evaluations and diagnostics rollouts, a shared first phase once.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub task_physics_steps: BTreeMap<String, u64>,
    /// Physics steps of the optimum's searches and replays (docs/DESIGN.md, "The optimum"), not
    /// in `physics_steps`: a cost of the yardstick, not of the learners.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub optimum_physics_steps: u64,
}

fn is_zero(value: &u64) -> bool {
    *value == 0
}

impl PhysicsInfo {
    /// The physics of a run at `timestep_s` with `integrator`, whose calibration and oracle
    /// simulated `setup_physics_steps` and whose tasks `task_physics_steps`.
    #[must_use]
    pub fn new(
        timestep_s: f64,
        integrator: String,
        setup_physics_steps: u64,
        task_physics_steps: BTreeMap<String, u64>,
    ) -> PhysicsInfo {
        PhysicsInfo {
            timestep_s,
            integrator,
            physics_steps: setup_physics_steps + task_physics_steps.values().sum::<u64>(),
            setup_physics_steps,
            task_physics_steps,
            optimum_physics_steps: 0,
        }
    }

    /// The same with the optimum's physics steps.
    #[must_use]
    pub fn with_optimum(self, physics_steps: u64) -> PhysicsInfo {
        PhysicsInfo {
            optimum_physics_steps: physics_steps,
            ..self
        }
    }
}

/// What a run (or a shard) records about itself before the report: a shard's `info.json`, and
/// the part of `manifest.json` that `merge` carries over.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// The config file: relative to the repository holding it (README, "Results folder"), else
    /// as given on the command line.
    pub config_file: String,
    /// FNV-1a of the config file's bytes, hex (absent from folders written before it was
    /// recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub config_fnv1a: Option<String>,
    /// `--set` overrides, in order.
    #[serde(default)]
    pub overrides: Vec<String>,
    /// Calibration means and bounds.
    pub calibration: Calibration,
    /// Integration (absent from folders written before it was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub physics: Option<PhysicsInfo>,
    /// FNV-1a of the model file's bytes, hex (absent from folders written before it was
    /// recorded): `--resume` on a finished folder extends it only with the same model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_fnv1a: Option<String>,
    /// FNV-1a of MuJoCo's binary model compiled from the model file and every file it
    /// includes (`Model::binary`), hex (absent from folders written before it was recorded):
    /// an edited included file is another model, too.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_compiled_fnv1a: Option<String>,
    /// A merged folder: the partial folders it came from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub merged_from: Option<Vec<String>>,
    /// Wall time of the optimum's search, seconds, when the process that wrote the folder
    /// computed it (not in `physics`, which is the same however a run was divided, nor in
    /// `optimum.parquet`, whose bytes do not depend on the machine).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub optimum_wall_s: Option<f64>,
}

/// Versions of the code that wrote a folder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Versions {
    /// snakegait's crate version.
    pub snakegait: String,
    /// The linked MuJoCo library's version.
    pub mujoco: String,
}

/// `manifest.json`: what a results folder is and how it was made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Config file, overrides, calibration, physics, merge.
    #[serde(flatten)]
    pub info: RunInfo,
    /// The resolved config, as the config's own schema writes it.
    pub config: serde_json::Value,
    /// Code versions.
    pub versions: Versions,
    /// The commit snakegait was built from (embedded at build time; null outside a git checkout).
    pub git_commit: Option<String>,
    /// Worker threads (0 for a merge).
    pub threads: usize,
    /// Wall time of the process that wrote the folder (the run, its last segment when resumed,
    /// or the merge), seconds.
    pub wall_time_s: f64,
    /// What the records hold.
    pub records: RunDescription,
    /// How `report` aggregates them.
    pub report_settings: ReportSettings,
    /// The clips rendered into `clips/` (absent from folders without them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clips: Option<Clips>,
}

/// The clips of a folder's learned greedy policies in its `clips/` (README, "Rendering"), as the
/// report page links them, or why there are none.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Clips {
    /// The camera (`top`, `side`, `tracking`).
    pub camera: String,
    /// Frame width, pixels.
    pub width: usize,
    /// Frame height, pixels.
    pub height: usize,
    /// Frames per second of simulated time.
    pub fps: f64,
    /// The seed whose policies were rendered.
    pub seed: u32,
    /// Every clip, by method (config order), scenario and phase.
    pub rendered: Vec<RenderedClip>,
    /// Why no clip was rendered (no OpenGL context, say).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skipped: Option<String>,
}

/// One rendered clip of a learned greedy policy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RenderedClip {
    /// The learner.
    pub method: super::Method,
    /// The scenario's name.
    pub scenario: String,
    /// The phase whose end's greedy policy it shows.
    pub phase: String,
    /// The animated PNG, relative to the folder.
    pub clip: String,
    /// Its middle frame as a PNG, relative to the folder.
    pub still: String,
}

/// The commit this binary was built from (`build.rs`), if it was built in a git checkout.
pub const BUILD_COMMIT: Option<&str> = option_env!("SNAKEGAIT_GIT_COMMIT");
