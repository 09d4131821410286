//! The record files of a results folder, one declaration each (README, "Results folder"): the
//! columns of `episodes` / `greedy`, `oracle`, `optimum`, `optimum_poses`, `front`, `poses` and
//! `diagnostics`, in table order. A new record file, or a new column, is a change here; its writer,
//! reader and the README's column table follow ([`super::schema`]).

use super::gaits::{GaitPoseRecord, GaitRecord, Motion};
use super::schema::{frequencies_text, parse_frequencies, Cell, Field, Schema};
use super::{
    DiagnosticKind, DiagnosticRecord, EpisodeOutcome, EpisodeRecord, FrontRecord, Method,
    OptimumHorizon, OptimumPolicy, OptimumRecord, OptimumSource, OracleRecord, PolicyReplays,
    PoseRecord, RecordKey, RunDescription,
};
use crate::error::{Error, Result};
use crate::robot::GaitFamily;
use polars::prelude::DataFrame;
use std::path::Path;

/// A column of a struct field, its name the field's: `real!(power_w, "W", "...")`.
/// A field of a nested struct is named by its path, its column by the last part:
/// `real!(outcome.power_w, "W", "...")`.
macro_rules! real {
    ($field:ident, $unit:literal, $meaning:literal) => {
        real!(stringify!($field) => $field, $unit, $meaning)
    };
    ($via:ident . $field:ident, $unit:literal, $meaning:literal) => {
        real!(stringify!($field) => $via.$field, $unit, $meaning)
    };
    ($name:expr => $($field:ident).+, $unit:literal, $meaning:literal) => {
        Field {
            name: $name,
            unit: $unit,
            meaning: $meaning,
            cell: Cell::Real(|r| r.$($field).+, |r, v| r.$($field).+ = v),
            absent: None,
        }
    };
}

/// A `u32` count column of a struct field: `count!(seed, "...")`.
macro_rules! count {
    ($field:ident, $meaning:literal) => {
        count!(stringify!($field) => $field, $meaning)
    };
    ($via:ident . $field:ident, $meaning:literal) => {
        count!(stringify!($field) => $via.$field, $meaning)
    };
    ($name:expr => $($field:ident).+, $meaning:literal) => {
        Field {
            name: $name,
            unit: "-",
            meaning: $meaning,
            cell: Cell::Count(
                |r| u64::from(r.$($field).+),
                |r, v| r.$($field).+ = v as u32,
                u32::MAX as u64,
            ),
            absent: None,
        }
    };
}

/// The `method` and `scenario` key columns of a learner's records (`learner_keys!(R, key)` when
/// they are `R`'s `key.method` and `key.scenario`).
macro_rules! learner_keys {
    ($record:ty $(, $via:ident)?) => {
        [
            Field {
                name: "method",
                unit: "-",
                meaning: "learner (a name of the config's `methods`)",
                cell: Cell::Method(
                    |r: &$record| r$(.$via)?.method,
                    |r: &mut $record, v| r$(.$via)?.method = v,
                ),
                absent: None,
            },
            Field {
                name: "scenario",
                unit: "-",
                meaning: "scenario name (the config's `scenarios`)",
                cell: Cell::Scenario(
                    |r: &$record| r$(.$via)?.scenario,
                    |r: &mut $record, v| r$(.$via)?.scenario = v,
                ),
                absent: None,
            },
        ]
    };
}

/// The `phase` column of a learner's records.
macro_rules! phase {
    () => {
        Field {
            name: "phase",
            unit: "-",
            meaning: "phase of the scenario the episode is in: `before` (the first schedule entry), `after` (the last) or `phase_k` between",
            cell: Cell::Phase(|r| (r.scenario, r.episode)),
            absent: None,
        }
    };
}

const fn with_absent<R>(field: Field<R>, absent: fn(&mut R)) -> Field<R> {
    Field {
        absent: Some(absent),
        ..field
    }
}

/// `episodes.parquet` and `greedy.parquet`.
pub(crate) static EPISODES: Schema<EpisodeRecord> = Schema {
    stems: &["episodes", "greedy"],
    csv: true,
    blank: || EpisodeRecord {
        key: RecordKey {
            method: Method::FiMorl,
            scenario: 0,
            seed: 0,
            episode: 0,
        },
        outcome: EpisodeOutcome {
            weight: 0.0,
            slots: 0,
            sim_time_s: 0.0,
            power_w: 0.0,
            velocity_mps: 0.0,
            speed_eq10_mps: 0.0,
            energy_j: 0.0,
            distance_m: 0.0,
            return_u: 0.0,
            f_p: 0.0,
            f_v: 0.0,
            terminated: false,
        },
    },
    columns: &{
        let [method, scenario] = learner_keys!(EpisodeRecord, key);
        [
            method,
            scenario,
            count!(key.seed, "seed index, from 0"),
            count!(key.episode, "episode index, from 0 (`greedy`: the training episode the evaluation followed)"),
            real!(outcome.weight, "-", "w in force"),
            count!(outcome.slots, "slots run (0.5 s each)"),
            real!(outcome.sim_time_s, "s", "simulated duration"),
            real!(outcome.power_w, "W", "mean over slots of robot power P_k (eq. 8); Table 4's power"),
            real!(outcome.velocity_mps, "m/s", "mean over slots of the forward velocity of the measuring point (`velocity_point`; eq. 11 with forward slot velocities)"),
            real!(outcome.speed_eq10_mps, "m/s", "mean over slots of the eq. (10) speed"),
            real!(outcome.energy_j, "J", "sum over slots of P_k x 0.5 s"),
            real!(outcome.distance_m, "m", "forward (x) progress of the measuring point"),
            real!(outcome.return_u, "-", "mean over slots of U = w f_p + (1 - w) f_v (eq. 22); Table 4's average return"),
            real!(outcome.f_p, "-", "mean over slots of the normalised power objective (eq. 14, clipped to [0, 1])"),
            real!(outcome.f_v, "-", "mean over slots of the normalised velocity objective (eq. 14, clipped to [0, 1])"),
            Field {
                name: "terminated",
                unit: "-",
                meaning: "the head reached the goal distance (else the slot cap ended the episode)",
                cell: Cell::Flag(|r| r.outcome.terminated, |r, v| r.outcome.terminated = v),
                absent: None,
            },
        ]
    },
};

/// `oracle.parquet`. A folder written before the oracle had start ensembles (no `starts`, no
/// interval) reads as one start each.
pub(crate) static ORACLE: Schema<OracleRecord> = Schema {
    stems: &["oracle"],
    csv: true,
    blank: || OracleRecord {
        weight: 0.0,
        freq_deg: 0.0,
        return_u: 0.0,
        return_u_ci_low: 0.0,
        return_u_ci_high: 0.0,
        starts: 1,
        power_w: 0.0,
        velocity_mps: 0.0,
        f_p: 0.0,
        f_v: 0.0,
    },
    columns: &[
        real!(weight, "-", "w of the episodes' return (every weight of the schedules)"),
        real!(freq_deg, "deg", "the constant action's frequency F"),
        real!(return_u, "-", "that action's mean slot U from rest to the goal, mean over the starts; `oracle_u(w)` is the best at `w`"),
        with_absent(
            real!(return_u_ci_low, "-", "95 % Student-t interval of `return_u` over the starts, low end (as wide as the gait is chaotic)"),
            |r| r.return_u_ci_low = r.return_u,
        ),
        with_absent(
            real!(return_u_ci_high, "-", "the same, high end"),
            |r| r.return_u_ci_high = r.return_u,
        ),
        with_absent(
            count!(starts, "starts of the ensemble (`report.oracle_starts`; start k lifted by k x 0.1 um)"),
            |r| r.starts = 1,
        ),
        real!(power_w, "W", "mean robot power, mean over the starts"),
        real!(velocity_mps, "m/s", "mean forward velocity, mean over the starts"),
        real!(f_p, "-", "mean f_p, mean over the starts"),
        real!(f_v, "-", "mean f_v, mean over the starts"),
    ],
};

/// A closed set's name column of an optimum record.
macro_rules! optimum_name {
    ($field:ident, $ty:ident, $meaning:literal) => {
        Field {
            name: stringify!($field),
            unit: "-",
            meaning: $meaning,
            cell: Cell::Text(
                |r| r.$field.name().into(),
                |r, v| $ty::from_name(v).map(|v| r.$field = v).is_some(),
            ),
            absent: None,
        }
    };
}

/// `optimum.parquet` (docs/DESIGN.md, "The optimum"). A folder written before fuzzy-state
/// policies were searched holds sequences only (no `policy`, no `table_deg`).
pub(crate) static OPTIMUM: Schema<OptimumRecord> = Schema {
    stems: &["optimum"],
    csv: true,
    blank: || OptimumRecord {
        policy: OptimumPolicy::Sequence,
        horizon: OptimumHorizon::Goal,
        weight: 0.0,
        return_u: 0.0,
        return_u_ci_low: 0.0,
        return_u_ci_high: 0.0,
        shipped_return_u: 0.0,
        shipped_return_u_mean: 0.0,
        shipped_return_u_ci_low: 0.0,
        shipped_return_u_ci_high: 0.0,
        best_constant_u: 0.0,
        best_constant_freq_deg: 0.0,
        actions_deg: Vec::new(),
        table_deg: Vec::new(),
        power_w: 0.0,
        velocity_mps: 0.0,
        f_p: 0.0,
        f_v: 0.0,
        source: OptimumSource::Constant,
        starts: 0,
        reference_timestep_s: 0.0,
        physics_steps: 0,
        poses: Vec::new(),
    },
    columns: &[
        with_absent(
            optimum_name!(policy, OptimumPolicy, "`sequence` (open-loop action sequences: the optimum) or `fuzzy_table` (deterministic fuzzy-state policies, at the schedules' weights, goal horizon)"),
            |_| {},
        ),
        optimum_name!(horizon, OptimumHorizon, "`goal` (from rest to the 0.5 m goal, at every weight of the schedules and of `report.front_weights`) or `long` (`optimum.long_horizon_slots` slots without the goal, at the schedules' weights)"),
        real!(weight, "-", "w of U"),
        real!(return_u, "-", "**the optimum**: the best sequence's mean slot U over `starts` lifted starts at the reference step (`reference_timestep_s`)"),
        real!(return_u_ci_low, "-", "95 % Student-t interval of `return_u` over the starts, low end"),
        real!(return_u_ci_high, "-", "the same, high end"),
        real!(shipped_return_u, "-", "the same sequence at the shipped step from start 0 (what a greedy episode measures)"),
        real!(shipped_return_u_mean, "-", "the same sequence at the shipped step, mean over the starts"),
        real!(shipped_return_u_ci_low, "-", "its 95 % interval, low end"),
        real!(shipped_return_u_ci_high, "-", "its 95 % interval, high end"),
        real!(best_constant_u, "-", "the best constant action's reference-step mean (at `goal`, the oracle's yardstick at the reference step)"),
        real!(best_constant_freq_deg, "deg", "that action's frequency F"),
        Field {
            name: "actions_deg",
            unit: "deg",
            meaning: "the open-loop sequence, frequencies separated by spaces, the last held to the episode's end (a table: what it plays from rest at the shipped step)",
            cell: Cell::Text(
                |r| frequencies_text(&r.actions_deg),
                |r, v| {
                    parse_frequencies(v)
                        .filter(|a| !a.is_empty())
                        .map(|a| r.actions_deg = a)
                        .is_some()
                },
            ),
            absent: None,
        },
        Field {
            name: "slots",
            unit: "-",
            meaning: "the sequence's length",
            cell: Cell::DerivedCount(|r| r.actions_deg.len() as u64),
            absent: None,
        },
        Field {
            name: "table_deg",
            unit: "deg",
            meaning: "a fuzzy-state policy's frequency in each of the 81 states, separated by spaces (empty for a sequence)",
            cell: Cell::Text(
                |r| frequencies_text(&r.table_deg),
                |r, v| parse_frequencies(v).map(|t| r.table_deg = t).is_some(),
            ),
            absent: Some(|_| {}),
        },
        real!(power_w, "W", "mean robot power, reference-step ensemble mean"),
        real!(velocity_mps, "m/s", "mean forward velocity, reference-step ensemble mean"),
        real!(f_p, "-", "mean f_p, reference-step ensemble mean"),
        real!(f_v, "-", "mean f_v, reference-step ensemble mean"),
        optimum_name!(source, OptimumSource, "where the sequence came from: `constant`, `beam`, `beam_improved`, `reference_beam`, `reference_beam_improved`; for a table `constant_table` or `sequence_table` (the ascent's start)"),
        count!(starts, "starts of each ensemble (`report.oracle_starts`)"),
        real!(reference_timestep_s, "s", "the reference physics step"),
        Field {
            name: "physics_steps",
            unit: "-",
            meaning: "physics steps of the row's searches and replays (a replay shared with an earlier weight counts once)",
            cell: Cell::Count(|r| r.physics_steps, |r, v| r.physics_steps = v, u64::MAX),
            absent: None,
        },
    ],
};

/// One row of `optimum_poses.parquet`: a link's side-view position at one control step of the
/// optimum sequence to the goal at one weight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct OptimumPoseRow {
    weight: f64,
    frame: u32,
    link: u32,
    x_m: f64,
    z_m: f64,
}

/// The file beside `optimum.parquet` that holds the optimum sequences' poses.
pub(crate) const OPTIMUM_POSES_FILE: &str = "optimum_poses.parquet";

/// `optimum_poses.parquet` (Parquet only: only animations read it).
pub(crate) static OPTIMUM_POSES: Schema<OptimumPoseRow> = Schema {
    stems: &["optimum_poses"],
    csv: false,
    blank: || OptimumPoseRow {
        weight: 0.0,
        frame: 0,
        link: 0,
        x_m: 0.0,
        z_m: 0.0,
    },
    columns: &[
        real!(weight, "-", "the weight of the optimum's row"),
        count!(frame, "control step of the episode (0 is the start pose)"),
        count!(link, "link, 0 = head"),
        real!(x_m, "m", "x of the link's centre of mass"),
        real!(z_m, "m", "z (height) of the link's centre of mass"),
    ],
};

/// A nullable column of a front record's replays: all six are written together or none.
macro_rules! replayed {
    ($field:ident, $meaning:literal) => {
        Field {
            name: stringify!($field),
            unit: "-",
            meaning: $meaning,
            cell: Cell::OptionalReal(
                |r| r.replays.map(|p| p.$field),
                |r, v| match (v, r.replays.as_mut()) {
                    (Some(v), Some(replays)) => replays.$field = v,
                    _ => r.replays = None,
                },
            ),
            absent: Some(|r| r.replays = None),
        }
    };
}

/// `front.parquet`. A folder written before policies were replayed has no replay columns.
pub(crate) static FRONT: Schema<FrontRecord> = Schema {
    stems: &["front"],
    csv: true,
    blank: || FrontRecord {
        method: Method::FiMorl,
        scenario: 0,
        seed: 0,
        episode: 0,
        w_trained: 0.0,
        w_eval: 0.0,
        power_w: 0.0,
        velocity_mps: 0.0,
        f_p: 0.0,
        f_v: 0.0,
        return_u: 0.0,
        // every replay column sets its value or clears them all (all six, or none)
        replays: Some(PolicyReplays {
            reference_return_u: 0.0,
            reference_return_u_ci_low: 0.0,
            reference_return_u_ci_high: 0.0,
            ensemble_return_u: 0.0,
            ensemble_return_u_ci_low: 0.0,
            ensemble_return_u_ci_high: 0.0,
        }),
    },
    columns: &{
        let [method, scenario] = learner_keys!(FrontRecord);
        [
            method,
            scenario,
            count!(seed, "seed index, from 0"),
            phase!(),
            count!(episode, "the phase's last training episode, after which the greedy policy was played"),
            real!(w_trained, "-", "the weight the learner was trained at in the phase"),
            real!(w_eval, "-", "the weight the policy was played and its return computed at (FI-MORL chooses its actions by it; the others ignore it)"),
            real!(power_w, "W", "mean robot power"),
            real!(velocity_mps, "m/s", "mean forward velocity"),
            real!(f_p, "-", "mean f_p"),
            real!(f_v, "-", "mean f_v"),
            real!(return_u, "-", "mean slot U at `w_eval`, from rest at the shipped step"),
            replayed!(reference_return_u, "where `w_eval` is `w_trained`: the policy replayed closed loop from `report.oracle_starts` lifted starts at the optimum's reference step, mean `return_u`"),
            replayed!(reference_return_u_ci_low, "its 95 % Student-t interval, low end"),
            replayed!(reference_return_u_ci_high, "its 95 % Student-t interval, high end"),
            replayed!(ensemble_return_u, "the same replay at the shipped step, mean `return_u`"),
            replayed!(ensemble_return_u_ci_low, "its 95 % Student-t interval, low end"),
            replayed!(ensemble_return_u_ci_high, "its 95 % Student-t interval, high end"),
        ]
    },
};

/// `poses.parquet` (Parquet only: only animations read it).
pub(crate) static POSES: Schema<PoseRecord> = Schema {
    stems: &["poses"],
    csv: false,
    blank: || PoseRecord {
        method: Method::FiMorl,
        scenario: 0,
        episode: 0,
        frame: 0,
        link: 0,
        x_m: 0.0,
        z_m: 0.0,
    },
    columns: &{
        let [method, scenario] = learner_keys!(PoseRecord);
        [
            method,
            scenario,
            count!(
                episode,
                "the phase's last training episode, after which seed 0's greedy policy was played"
            ),
            count!(frame, "control step of the episode (0 is the start pose)"),
            count!(link, "link, 0 = head"),
            real!(x_m, "m", "x of the link's centre of mass"),
            real!(z_m, "m", "z (height) of the link's centre of mass"),
        ]
    },
};

/// A nullable real column of a diagnostics record.
macro_rules! diagnostic {
    ($field:ident, $unit:literal, $meaning:literal) => {
        Field {
            name: stringify!($field),
            unit: $unit,
            meaning: $meaning,
            cell: Cell::OptionalReal(|r| r.$field, |r, v| r.$field = v),
            absent: None,
        }
    };
}

/// A nullable `u32` count column of a diagnostics record.
macro_rules! optional_count {
    ($field:ident, $meaning:literal) => {
        Field {
            name: stringify!($field),
            unit: "-",
            meaning: $meaning,
            cell: Cell::OptionalCount(
                |r| r.$field.map(u64::from),
                |r, v| r.$field = v.map(|v| v as u32),
                u32::MAX as u64,
            ),
            absent: None,
        }
    };
}

/// `diagnostics.parquet` (docs/DESIGN.md, "Learner diagnostics").
pub(crate) static DIAGNOSTICS: Schema<DiagnosticRecord> = Schema {
    stems: &["diagnostics"],
    csv: true,
    blank: || {
        let key = RecordKey {
            method: Method::FiMorl,
            scenario: 0,
            seed: 0,
            episode: 0,
        };
        DiagnosticRecord::empty(key, 0.0, DiagnosticKind::Estimate, 0)
    },
    columns: &{
        let [method, scenario] = learner_keys!(DiagnosticRecord);
        [
            method,
            scenario,
            count!(seed, "seed index, from 0"),
            phase!(),
            count!(episode, "the training episode after which the learner was examined"),
            real!("w" => weight, "-", "w in force"),
            Field {
                name: "kind",
                unit: "-",
                meaning: "what the row describes: `estimate`, `path` or `state` (below)",
                cell: Cell::Text(
                    |r| r.kind.name().into(),
                    |r, v| {
                        DiagnosticKind::ALL
                            .into_iter()
                            .find(|k| k.name() == v)
                            .map(|k| r.kind = k)
                            .is_some()
                    },
                ),
                absent: None,
            },
            count!(index, "slot (`path`), fuzzy state (`state`), 0 (`estimate`)"),
            optional_count!(action, "action taken (`path`) or greedy (`state`), an index into `actions_deg`"),
            optional_count!(fuzzy_state, "the fuzzy state (0-80) the action was chosen in (`path`)"),
            Field {
                name: "visits",
                unit: "-",
                meaning: "learning updates made from the state so far (`state`)",
                cell: Cell::OptionalCount(|r| r.visits, |r, v| r.visits = v, u64::MAX),
                absent: None,
            },
            diagnostic!(reward_u, "U", "U earned in the slot (`path`)"),
            diagnostic!(estimate_u, "U", "the learner's value of its greedy action: at the start state (`estimate`) or of the state (`state`)"),
            diagnostic!(true_u, "U", "discounted return `sum_t gamma^t U_t` of the greedy episode from rest (`estimate`)"),
            diagnostic!(bias_u, "U", "eq. (21)'s bootstrap bias at the state (`state`; FI-MORL and FI-MORL-S)"),
            diagnostic!(q_gap_u, "U", "best minus second-best action value at the start state (`estimate`; value learners)"),
            diagnostic!(entropy_nats, "nats", "entropy of the policy at the start state (`estimate`; PPO, AC, VPG)"),
        ]
    },
};

/// A column of a gait record's motion: `motion!(power_w, "W", "...")`.
macro_rules! motion {
    ($field:ident, $unit:literal, $meaning:literal) => {
        Field {
            name: stringify!($field),
            unit: $unit,
            meaning: $meaning,
            cell: Cell::Real(|r| r.motion.$field, |r, v| r.motion.$field = v),
            absent: None,
        }
    };
}

/// `gaits.parquet`, the records of `snakegait gaits` (its own folder, not a run's).
pub(crate) static GAITS: Schema<GaitRecord> = Schema {
    stems: &["gaits"],
    csv: true,
    blank: || GaitRecord {
        floor: String::new(),
        friction_x: 0.0,
        friction_y: 0.0,
        family: GaitFamily::LinearProgression,
        amp_deg: 0.0,
        spatial_deg: 0.0,
        freq_deg: 0.0,
        start: 0,
        motion: Motion {
            power_w: 0.0,
            velocity_x_mps: 0.0,
            velocity_y_mps: 0.0,
            travel_speed_mps: 0.0,
            heading_deg: 0.0,
            body_heading_deg: 0.0,
            along_body_mps: 0.0,
            across_body_mps: 0.0,
            roll_deg: 0.0,
            cost_of_transport: None,
        },
    },
    columns: &[
        Field {
            name: "floor",
            unit: "-",
            meaning: "the floor: `mu_<x>` (isotropic friction) or `mu_<x>_<y>` (along world x, across it)",
            cell: Cell::Text(|r| r.floor.clone(), |r, v| {
                r.floor = v.into();
                true
            }),
            absent: None,
        },
        real!(friction_x, "-", "the floor's sliding friction along world x (the body's axis at rest)"),
        real!(friction_y, "-", "the floor's sliding friction along world y"),
        Field {
            name: "family",
            unit: "-",
            meaning: "gait family: `linear_progression`, `side_winding`, `lateral_rolling` or `helix_rolling` (compound serpenoid, models/README.md)",
            cell: Cell::Text(
                |r| r.family.name().into(),
                |r, v| GaitFamily::from_name(v).map(|v| r.family = v).is_ok(),
            ),
            absent: None,
        },
        real!(amp_deg, "deg", "the family's amplitude `A` (both waves where it has two)"),
        real!(spatial_deg, "deg", "spatial frequency `Omega`, phase step per joint (0 for lateral rolling)"),
        real!(freq_deg, "deg/step", "temporal frequency `F`, degrees per control step"),
        count!(start, "start ensemble member: the start is lifted by `start` x 0.1 um"),
        motion!(power_w, "W", "mean robot power (eq. 8) over the measured slots"),
        motion!(velocity_x_mps, "m/s", "the centre of mass's mean velocity along world x"),
        motion!(velocity_y_mps, "m/s", "... along world y"),
        motion!(travel_speed_mps, "m/s", "speed along the direction of travel: net displacement of the centre of mass / time"),
        motion!(heading_deg, "deg", "direction of travel, counter-clockwise from +x"),
        motion!(body_heading_deg, "deg", "direction the body points (its links' mean forward axis, seen from above) at the end"),
        motion!(along_body_mps, "m/s", "mean velocity of the centre of mass along the body's own axis"),
        motion!(across_body_mps, "m/s", "... across it (to the body's left)"),
        motion!(roll_deg, "deg", "net roll of the middle link about its long axis"),
        Field {
            name: "cost_of_transport",
            unit: "-",
            meaning: "`power / (m g travel_speed)`; null for a gait slower than 1 mm/s",
            cell: Cell::OptionalReal(
                |r| r.motion.cost_of_transport,
                |r, v| r.motion.cost_of_transport = v,
            ),
            absent: None,
        },
    ],
};

/// `gait_poses.parquet`: each family's best gait (at the first weight, on the first floor) link by
/// link, control step by control step.
pub(crate) static GAIT_POSES: Schema<GaitPoseRecord> = Schema {
    stems: &["gait_poses"],
    csv: false,
    blank: || GaitPoseRecord {
        family: GaitFamily::LinearProgression,
        amp_deg: 0.0,
        spatial_deg: 0.0,
        freq_deg: 0.0,
        frame: 0,
        t_s: 0.0,
        link: 0,
        x_m: 0.0,
        y_m: 0.0,
        z_m: 0.0,
    },
    columns: &[
        Field {
            name: "family",
            unit: "-",
            meaning: "gait family (as in `gaits.parquet`)",
            cell: Cell::Text(
                |r| r.family.name().into(),
                |r, v| GaitFamily::from_name(v).map(|v| r.family = v).is_ok(),
            ),
            absent: None,
        },
        real!(amp_deg, "deg", "the gait's amplitude `A`"),
        real!(spatial_deg, "deg", "its spatial frequency `Omega`"),
        real!(freq_deg, "deg/step", "its temporal frequency `F`"),
        count!(frame, "control step since rest (0 is the start pose)"),
        real!(t_s, "s", "simulated time of the frame since rest"),
        count!(link, "link, 0 = head"),
        real!(x_m, "m", "x of the link's centre of mass"),
        real!(y_m, "m", "y of the link's centre of mass"),
        real!(z_m, "m", "z (height) of the link's centre of mass"),
    ],
};

/// Every record file's stems (several when they share their columns) with its column table
/// (name, type, unit, meaning), in the README's order: what `snakegait columns` prints.
#[must_use]
pub fn column_tables() -> Vec<(&'static [&'static str], String)> {
    vec![
        (EPISODES.stems, EPISODES.markdown()),
        (ORACLE.stems, ORACLE.markdown()),
        (OPTIMUM.stems, OPTIMUM.markdown()),
        (FRONT.stems, FRONT.markdown()),
        (POSES.stems, POSES.markdown()),
        (OPTIMUM_POSES.stems, OPTIMUM_POSES.markdown()),
        (DIAGNOSTICS.stems, DIAGNOSTICS.markdown()),
        (GAITS.stems, GAITS.markdown()),
        (GAIT_POSES.stems, GAIT_POSES.markdown()),
    ]
}

/// The `episodes` (or `greedy`) table.
pub(crate) fn episodes_frame(records: &[EpisodeRecord], run: &RunDescription) -> Result<DataFrame> {
    EPISODES.frame(records, Some(run))
}

/// The records of an `episodes` / `greedy` Parquet file.
pub(crate) fn read_episodes(path: &Path, run: &RunDescription) -> Result<Vec<EpisodeRecord>> {
    EPISODES.read(path, Some(run))
}

/// The `oracle` table.
pub(crate) fn oracle_frame(records: &[OracleRecord]) -> Result<DataFrame> {
    ORACLE.frame(records, None)
}

/// The records of an `oracle` Parquet file.
pub(crate) fn read_oracle(path: &Path) -> Result<Vec<OracleRecord>> {
    ORACLE.read(path, None)
}

/// The `optimum` table.
pub(crate) fn optimum_frame(records: &[OptimumRecord]) -> Result<DataFrame> {
    OPTIMUM.frame(records, None)
}

/// The optimum records of `path`, `None` when there is no such file (a folder written before
/// the optimum existed, a shard other than 0).
pub(crate) fn read_optional_optimum(path: &Path) -> Result<Option<Vec<OptimumRecord>>> {
    if std::fs::symlink_metadata(path).is_err() {
        return Ok(None);
    }
    read_optimum(path).map(Some)
}

/// The records of an `optimum` Parquet file, with the poses of the `optimum_poses.parquet`
/// beside it (a folder without it, written before the optimum had an animation, leaves them
/// empty).
pub(crate) fn read_optimum(path: &Path) -> Result<Vec<OptimumRecord>> {
    let mut records = OPTIMUM.read(path, None)?;
    let poses_path = path.with_file_name(OPTIMUM_POSES_FILE);
    if let Some(rows) = OPTIMUM_POSES.read_optional(&poses_path, None)? {
        attach_optimum_poses(&poses_path, &rows, &mut records)?;
    }
    Ok(records)
}

/// Whether `record` is one of the rows that have poses: a sequence to the goal.
fn has_poses(record: &OptimumRecord) -> bool {
    record.policy == OptimumPolicy::Sequence && record.horizon == OptimumHorizon::Goal
}

/// The `optimum_poses` table: one row per link and control step of each sequence to the goal
/// that has poses.
pub(crate) fn optimum_poses_frame(records: &[OptimumRecord]) -> Result<DataFrame> {
    let rows: Vec<OptimumPoseRow> = records
        .iter()
        .filter(|r| has_poses(r))
        .flat_map(|r| {
            r.poses.iter().zip(0u32..).flat_map(move |(pose, frame)| {
                pose.iter()
                    .zip(0u32..)
                    .map(move |(&[x_m, z_m], link)| OptimumPoseRow {
                        weight: r.weight,
                        frame,
                        link,
                        x_m,
                        z_m,
                    })
            })
        })
        .collect();
    OPTIMUM_POSES.frame(&rows, None)
}

/// Gives each sequence to the goal in `records` its poses from `rows` (read from `path`, in
/// order of weight, frame and link).
fn attach_optimum_poses(
    path: &Path,
    rows: &[OptimumPoseRow],
    records: &mut [OptimumRecord],
) -> Result<()> {
    for (i, row) in rows.iter().enumerate() {
        let bad = |message: String| Error::Results {
            path: path.to_path_buf(),
            message: format!("row {i}: {message}"),
        };
        let record = records
            .iter_mut()
            .find(|r| has_poses(r) && r.weight == row.weight)
            .ok_or_else(|| bad(format!("weight {} has no optimum sequence", row.weight)))?;
        let (frame, link) = (row.frame as usize, row.link as usize);
        if frame == record.poses.len() {
            record.poses.push(Vec::new());
        }
        match record.poses.get_mut(frame) {
            Some(pose) if pose.len() == link => pose.push([row.x_m, row.z_m]),
            _ => {
                return Err(bad(format!(
                    "frame {frame}, link {link} out of order (rows go by weight, frame, link)"
                )))
            }
        }
    }
    Ok(())
}

/// The `front` table.
pub(crate) fn front_frame(records: &[FrontRecord], run: &RunDescription) -> Result<DataFrame> {
    FRONT.frame(records, Some(run))
}

/// The records of a `front` Parquet file.
pub(crate) fn read_front(path: &Path, run: &RunDescription) -> Result<Vec<FrontRecord>> {
    FRONT.read(path, Some(run))
}

/// The `poses` table.
pub(crate) fn poses_frame(records: &[PoseRecord], run: &RunDescription) -> Result<DataFrame> {
    POSES.frame(records, Some(run))
}

/// The records of a `poses` Parquet file.
pub(crate) fn read_poses(path: &Path, run: &RunDescription) -> Result<Vec<PoseRecord>> {
    POSES.read(path, Some(run))
}

/// The `diagnostics` table.
pub(crate) fn diagnostics_frame(
    records: &[DiagnosticRecord],
    run: &RunDescription,
) -> Result<DataFrame> {
    DIAGNOSTICS.frame(records, Some(run))
}

/// [`DIAGNOSTICS`]' records of `path`, or none when there is no such file (a folder written
/// before the diagnostics existed).
pub(crate) fn read_optional_diagnostics(
    path: &Path,
    run: &RunDescription,
) -> Result<Vec<DiagnosticRecord>> {
    Ok(DIAGNOSTICS
        .read_optional(path, Some(run))?
        .unwrap_or_default())
}

/// The `gait_poses` table.
pub(crate) fn gait_poses_frame(records: &[GaitPoseRecord]) -> Result<DataFrame> {
    GAIT_POSES.frame(records, None)
}

/// The `gaits` table.
pub(crate) fn gaits_frame(records: &[GaitRecord]) -> Result<DataFrame> {
    GAITS.frame(records, None)
}

#[cfg(test)]
mod tests {
    /// Every record file's column table in the README is the one its declaration gives: the
    /// README's tables are the schema's documentation, not a second copy of it.
    #[test]
    fn the_readme_column_tables_are_the_declarations() {
        let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md"))
            .expect("README.md");
        let tables = super::column_tables();
        for (stems, expected) in tables {
            let stem = stems[0];
            let marker = format!("<!-- columns of {stem}.parquet -->\n");
            let start = readme
                .find(&marker)
                .unwrap_or_else(|| panic!("README.md has no {marker:?}"))
                + marker.len();
            let table: String = readme[start..]
                .lines()
                .take_while(|line| line.starts_with('|'))
                .map(|line| format!("{line}\n"))
                .collect();
            assert_eq!(
                table, expected,
                "README.md's table of {stem}.parquet differs from its declaration (src/records/columns.rs); the declaration's:\n{expected}"
            );
        }
    }
}
