//! The experiment runner end to end through the binary: determinism across thread counts, forked
//! scenarios, the results folder's schema, and bad configs.

use crate::common::{
    assert_one_line_error, assert_success, read_csv_rows, read_parquet, scratch, snakegait, text,
};
use polars::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The smoke config's methods: every learner.
const METHODS: usize = crate::common::SMOKE_METHODS.len();

/// The smoke config on the coarse 5 ms variant of the model (`[physics]`): these tests are about
/// the runner and its files, not physics (docs/DESIGN.md, "What the learning tests assert").
fn run_smoke(out: &Path, extra: &[&str]) {
    run_smoke_from("experiments/smoke.toml", out, extra);
}

/// [`run_smoke`] with the smoke config named by `config`.
fn run_smoke_from(config: &str, out: &Path, extra: &[&str]) {
    let mut args = vec![
        config,
        "--quiet",
        "--set",
        "physics.timestep_s=0.005",
        "--set",
        "optimum.enabled=false",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let output = snakegait(&args);
    assert_success(&output);
}

/// The plain smoke run (all cores), run once for every test of this file that compares against it
/// or reads its files: a smoke run is the most expensive thing these tests do.
fn shared_smoke() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let out = scratch("shared").join("smoke");
        run_smoke(&out, &[]);
        out
    })
}

#[test]
fn thread_count_does_not_change_results() {
    let one = scratch("threads").join("one");
    run_smoke(&one, &["--threads", "1"]);
    let two = shared_smoke();
    for table in ["episodes.parquet", "greedy.parquet", "front.parquet"] {
        let (a, b) = (
            read_parquet(&one.join(table)),
            read_parquet(&two.join(table)),
        );
        assert!(a.height() > 0);
        assert!(
            a.equals_missing(&b),
            "{table} differs between --threads 1 and all cores"
        );
    }
    for file in [
        "episodes.csv",
        "greedy.csv",
        "oracle.csv",
        "front.csv",
        "table4.csv",
        "steady_state.csv",
        "curves.csv",
        "hypervolume.csv",
        "claims.csv",
        "normalization.csv",
    ] {
        assert_eq!(
            std::fs::read(one.join(file)).unwrap(),
            std::fs::read(two.join(file)).unwrap(),
            "{file}"
        );
    }
}

#[test]
fn forked_scenario_equals_the_scenario_run_alone() {
    let both = shared_smoke();
    let alone = scratch("fork").join("alone");
    run_smoke(
        &alone,
        &[
            "--set",
            r#"scenarios=[{ name = "to_0.1", schedule = [{ episode = 0, w = 0.5 }, { episode = 20, w = 0.1 }] }]"#,
        ],
    );
    let only = |frame: DataFrame| {
        let mask = frame
            .column("scenario")
            .unwrap()
            .str()
            .unwrap()
            .equal("to_0.1");
        frame.filter(&mask).unwrap()
    };
    let forked = only(read_parquet(&both.join("episodes.parquet")));
    let separate = only(read_parquet(&alone.join("episodes.parquet")));
    assert_eq!(forked.height(), METHODS * 2 * 40);
    assert!(forked.equals_missing(&separate));
    let forked = only(read_parquet(&both.join("greedy.parquet")));
    let separate = only(read_parquet(&alone.join("greedy.parquet")));
    assert_eq!(forked.height(), METHODS * 2 * 4);
    assert!(forked.equals_missing(&separate));
    let forked = only(read_parquet(&both.join("diagnostics.parquet")));
    let separate = only(read_parquet(&alone.join("diagnostics.parquet")));
    assert!(forked.height() > 0);
    assert!(forked.equals_missing(&separate));
    // the shared prefix really is shared: both scenarios agree before the change, not after
    let all = read_parquet(&both.join("episodes.parquet"));
    let return_of = |scenario: &str, episode: i64| {
        let s = all
            .column("scenario")
            .unwrap()
            .str()
            .unwrap()
            .equal(scenario);
        let e = all.column("episode").unwrap().i64().unwrap().equal(episode);
        let row = all.filter(&(s & e)).unwrap();
        row.column("return_u")
            .unwrap()
            .f64()
            .unwrap()
            .get(0)
            .unwrap()
    };
    assert_eq!(return_of("to_0.9", 19), return_of("to_0.1", 19));
    assert_ne!(return_of("to_0.9", 25), return_of("to_0.1", 25));
}

/// `<metric>_mean, _sd, _ci_low, _ci_high, _iqm`.
fn summary(metric: &str) -> Vec<String> {
    ["mean", "sd", "ci_low", "ci_high", "iqm"]
        .iter()
        .map(|s| format!("{metric}_{s}"))
        .collect()
}

/// Table 4's documented columns.
fn table4_columns() -> Vec<String> {
    let metrics = ["power_w", "velocity_mps", "return_u"];
    ["method", "scenario", "phase", "weight"]
        .iter()
        .map(|n| n.to_string())
        .chain(metrics.iter().flat_map(|m| summary(m)))
        .chain(metrics.iter().flat_map(|m| summary(&format!("greedy_{m}"))))
        .chain(
            [
                "optimum_u",
                "regret_optimum",
                "gap_closed",
                "seeds_at_oracle",
                "n_seeds",
            ]
            .map(String::from),
        )
        .collect()
}

/// The header line of a CSV file.
fn header(path: &Path) -> String {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .next()
        .unwrap()
        .to_string()
}

/// Every learner of the registry is in the smoke config and runs through it: every seed,
/// scenario and episode of each has its training record, its greedy evaluations and its front,
/// and Table 4 has its rows.
#[test]
fn every_learner_in_the_registry_runs_through_the_smoke_config() {
    use snakegait::agents::registry::LEARNERS;
    let config = snakegait::experiment::config::ExperimentConfig::load(
        Path::new("experiments/smoke.toml"),
        &[],
    )
    .unwrap();
    let names: Vec<&str> = LEARNERS.iter().map(|l| l.name).collect();
    assert_eq!(
        config.methods, names,
        "the smoke config lists every learner"
    );
    let read = snakegait::records::store::ResultsFolder::read(shared_smoke()).unwrap();
    let per_method = (config.seeds * config.episodes) as usize * config.scenarios.len();
    let table4 = read_parquet(&shared_smoke().join("table4.parquet"));
    let table4_methods: Vec<String> = (0..table4.height())
        .map(|i| text(table4.column("method").unwrap().get(i).unwrap()))
        .collect();
    for learner in LEARNERS {
        let count = |records: &[snakegait::records::EpisodeRecord]| {
            records
                .iter()
                .filter(|r| r.key.method == learner.method)
                .count()
        };
        assert_eq!(
            count(&read.records.episodes),
            per_method,
            "{}",
            learner.name
        );
        assert!(count(&read.records.greedy) > 0, "{}", learner.name);
        assert!(
            read.records
                .front
                .iter()
                .any(|r| r.method == learner.method),
            "{}",
            learner.name
        );
        assert!(
            table4_methods.iter().any(|m| m == learner.name),
            "{}",
            learner.name
        );
    }
}

/// A config inside the repository is recorded relative to it however it was named (here by its
/// absolute path), with its bytes' FNV-1a beside it: a committed manifest names no machine path.
#[test]
fn the_manifest_names_the_config_relative_to_the_repository_with_its_fingerprint() {
    let config = std::env::current_dir()
        .unwrap()
        .join("experiments/smoke.toml");
    assert!(config.is_absolute());
    let out = scratch("provenance").join("r");
    run_smoke_from(
        config.to_str().unwrap(),
        &out,
        &["--set", r#"methods=["FI-SORL"]"#, "--set", "seeds=1"],
    );
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["config_file"], "experiments/smoke.toml");
    let bytes = std::fs::read(&config).unwrap();
    assert_eq!(
        manifest["config_fnv1a"],
        format!("{:016x}", snakegait::math::fnv1a(&bytes))
    );
}

#[test]
fn results_folder_has_the_documented_schema() {
    let out = shared_smoke();
    let dir = out.parent().unwrap();
    let episodes = read_parquet(&out.join("episodes.parquet"));
    let expected = [
        ("method", DataType::String),
        ("scenario", DataType::String),
        ("seed", DataType::Int64),
        ("episode", DataType::Int64),
        ("weight", DataType::Float64),
        ("slots", DataType::Int64),
        ("sim_time_s", DataType::Float64),
        ("power_w", DataType::Float64),
        ("velocity_mps", DataType::Float64),
        ("speed_eq10_mps", DataType::Float64),
        ("energy_j", DataType::Float64),
        ("distance_m", DataType::Float64),
        ("return_u", DataType::Float64),
        ("f_p", DataType::Float64),
        ("f_v", DataType::Float64),
        ("terminated", DataType::Boolean),
    ];
    let schema: Vec<(String, DataType)> = episodes
        .schema()
        .iter()
        .map(|(name, dtype)| (name.to_string(), dtype.clone()))
        .collect();
    let expected: Vec<(String, DataType)> = expected
        .iter()
        .map(|(n, t)| (n.to_string(), t.clone()))
        .collect();
    assert_eq!(schema, expected);
    // every method x 2 scenarios x 2 seeds x 40 episodes
    assert_eq!(episodes.height(), METHODS * 2 * 2 * 40);
    // the greedy evaluations have the episodes' schema, one row after every 10th episode
    let greedy = read_parquet(&out.join("greedy.parquet"));
    assert_eq!(greedy.schema(), episodes.schema());
    assert_eq!(greedy.height(), METHODS * 2 * 2 * 4);
    let evaluated: Vec<i64> = greedy
        .column("episode")
        .unwrap()
        .i64()
        .unwrap()
        .into_no_null_iter()
        .take(4)
        .collect();
    assert_eq!(evaluated, [9, 19, 29, 39]);
    let table4 = read_parquet(&out.join("table4.parquet"));
    let names: Vec<String> = table4
        .get_column_names()
        .iter()
        .map(|n| n.to_string())
        .collect();
    assert_eq!(names, table4_columns());
    // every method x 2 scenarios x (before, after)
    assert_eq!(table4.height(), METHODS * 4);
    let methods: Vec<&str> = table4
        .column("method")
        .unwrap()
        .str()
        .unwrap()
        .iter()
        .step_by(4)
        .map(|m| m.unwrap())
        .collect();
    assert_eq!(methods, crate::common::SMOKE_METHODS);
    assert!(table4
        .column("n_seeds")
        .unwrap()
        .i64()
        .unwrap()
        .into_no_null_iter()
        .all(|n| n == 2));
    let read_csv = |name: &str| std::fs::read_to_string(out.join(name)).unwrap();
    let steady_state = read_csv("steady_state.csv");
    let steady_columns: Vec<String> =
        ["method", "scenario", "phase", "oracle_u", "oracle_freq_deg"]
            .iter()
            .map(|n| n.to_string())
            .chain(
                [
                    "episodes_to_steady",
                    "greedy_episodes_to_steady",
                    "episodes_to_oracle",
                ]
                .iter()
                .flat_map(|m| summary(m).into_iter().chain([format!("{m}_median")])),
            )
            .chain(summary("regret"))
            .chain(summary("regret_500"))
            .chain(summary("episodes_to_optimum"))
            .chain(["episodes_to_optimum_median".into()])
            .chain(summary("regret_optimum"))
            .chain(["optimum_u", "gap_closed"].map(String::from))
            .chain(summary("final_greedy_u"))
            .chain(summary("reference_greedy_u"))
            .chain(summary("integrator_gap"))
            .chain(
                [
                    "episodes_to_oracle_censored",
                    "seeds_at_oracle",
                    "episodes_to_optimum_censored",
                    "seeds_at_optimum",
                    "n_seeds",
                ]
                .map(String::from),
            )
            .collect();
    assert_eq!(
        steady_state.lines().next().unwrap(),
        steady_columns.join(",")
    );
    assert_eq!(
        read_csv("steady_state.csv").lines().count(),
        1 + METHODS * 4
    );
    assert!(read_csv("curves.csv")
        .starts_with("method,scenario,block,episode_start,episode_end,weight,return_u_mean"));
    assert_eq!(read_csv("curves.csv").lines().count(), 1 + METHODS * 2 * 4);
    let normalization = read_csv("normalization.csv");
    assert!(normalization.starts_with("p_min_w,p_max_w,v_min_mps,v_max_mps,joint_p_max_w\n"));
    assert_eq!(normalization.lines().count(), 2);
    let manifest: serde_json::Value = serde_json::from_str(&read_csv("manifest.json")).unwrap();
    assert_eq!(manifest["versions"]["mujoco"], "2.2.2");
    assert_eq!(manifest["config"]["episodes"], 40);
    // the model's integration as simulated (the tests' [physics] override), and its steps
    assert_eq!(manifest["physics"]["timestep_s"], 0.005);
    assert_eq!(manifest["physics"]["integrator"], "Euler");
    assert!(manifest["physics"]["physics_steps"].as_u64().unwrap() > 0);
    assert_eq!(
        header(&out.join("oracle.csv")),
        "weight,freq_deg,return_u,return_u_ci_low,return_u_ci_high,starts,power_w,velocity_mps,f_p,f_v"
    );
    // three weights (0.1, 0.5, 0.9) x five actions
    assert_eq!(read_parquet(&out.join("oracle.parquet")).height(), 15);
    assert_eq!(
        header(&out.join("front.csv")),
        "method,scenario,seed,phase,episode,w_trained,w_eval,power_w,velocity_mps,f_p,f_v,return_u,\
         reference_return_u,reference_return_u_ci_low,reference_return_u_ci_high,ensemble_return_u,\
         ensemble_return_u_ci_low,ensemble_return_u_ci_high"
    );
    // every method x 2 scenarios x 2 seeds x 2 phase ends x 5 front weights
    assert_eq!(
        read_parquet(&out.join("front.parquet")).height(),
        METHODS * 2 * 2 * 2 * 5
    );
    assert_eq!(
        header(&out.join("diagnostics.csv")),
        "method,scenario,seed,phase,episode,w,kind,index,action,fuzzy_state,visits,reward_u,estimate_u,true_u,bias_u,q_gap_u,entropy_nats"
    );
    let diagnostics = read_parquet(&out.join("diagnostics.parquet"));
    let kinds: Vec<&str> = diagnostics
        .column("kind")
        .unwrap()
        .str()
        .unwrap()
        .iter()
        .map(|k| k.unwrap())
        .collect();
    let count = |kind: &str| kinds.iter().filter(|&&k| k == kind).count();
    // an estimate after every greedy evaluation (episodes 9, 19, 29, 39; the phase ends among them)
    assert_eq!(count("estimate"), METHODS * 2 * 2 * 4);
    // at each phase end the greedy path over the 66-slot horizon of gamma = 0.9, and the 81 fuzzy
    // states of the three tabular learners
    assert_eq!(count("path"), METHODS * 2 * 2 * 2 * 66);
    assert_eq!(count("state"), 3 * 2 * 2 * 2 * 81);
    assert_eq!(
        header(&out.join("hypervolume.csv")),
        ["method,scenario,phase,w_trained".to_string()]
            .into_iter()
            .chain(summary("hypervolume"))
            .chain(summary("hypervolume_fraction"))
            .chain(summary("expected_utility"))
            .chain(summary("max_utility_loss"))
            .chain(["n_seeds".to_string()])
            .collect::<Vec<_>>()
            .join(",")
    );
    // the learners' rows, the constant actions' and the best-known front's (here, with the
    // optimum off, the best evaluated policy at each front weight)
    assert_eq!(
        read_csv("hypervolume.csv").lines().count(),
        1 + METHODS * 4 + 2
    );
    assert_eq!(
        header(&out.join("optimum.csv")),
        "policy,horizon,weight,return_u,return_u_ci_low,return_u_ci_high,shipped_return_u,\
         shipped_return_u_mean,shipped_return_u_ci_low,shipped_return_u_ci_high,best_constant_u,\
         best_constant_freq_deg,actions_deg,slots,table_deg,power_w,velocity_mps,f_p,f_v,source,\
         starts,reference_timestep_s,physics_steps"
    );
    assert_eq!(
        header(&out.join("best_front.csv")),
        "source,weight,best_known_u,f_p,f_v,optimum_u"
    );
    assert!(header(&out.join("yardstick.csv")).starts_with(
        "method,scenario,phase,weight,greedy_u_mean,greedy_u_sd,greedy_u_ci_low,greedy_u_ci_high,\
         greedy_u_iqm,oracle_u,optimum_u,optimum_ci_low,optimum_ci_high,optimum_shipped_u,"
    ));
    let yardstick = header(&out.join("yardstick.csv"));
    for column in [
        "reference_greedy_u_mean",
        "integrator_gap_mean",
        "fuzzy_optimum_u",
        "representation_gap",
        "regret_fuzzy_optimum",
        "reference_seeds",
    ] {
        assert!(yardstick.split(',').any(|c| c == column), "{yardstick}");
    }
    assert_eq!(
        header(&out.join("claims.csv")),
        "claim,scenario,phase,metric,method_a,method_b,paper_value,a_mean,a_ci_low,a_ci_high,\
         b_mean,b_ci_low,b_ci_high,diff_mean,diff_ci_low,diff_ci_high,prob_improvement,n_seeds,\
         verdict,note"
    );
    // every claim has a row, and every verdict is one of the documented words
    let claims = read_csv_rows(&out.join("claims.csv"));
    for claim in [
        "C1", "C2", "C3", "C4", "C5", "C6", "S1", "S2", "M1", "M2", "M3", "O1", "O2", "O3",
    ] {
        assert!(claims.iter().any(|row| row[0] == claim), "{claim} missing");
    }
    for row in &claims {
        assert!(
            ["holds", "fails", "inconclusive", "skipped"].contains(&row[18].as_str()),
            "{row:?}"
        );
        // a compared claim names the phase its numbers come from
        assert!(
            row[18] == "skipped" || ["before", "after"].contains(&row[2].as_str()),
            "{row:?}"
        );
    }
    // every episode either reached the goal or hit the cap, and energy is power x time
    let terminated = episodes.column("terminated").unwrap().bool().unwrap();
    let slots = episodes.column("slots").unwrap().i64().unwrap();
    for (done, n) in terminated.iter().zip(slots.iter()) {
        let (done, n) = (done.unwrap(), n.unwrap());
        assert!(done || n == 400);
    }
    // no temporary folders are left next to the results
    let leftovers: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(leftovers, vec![std::ffi::OsString::from("smoke")]);
}

/// The rows of `frame` whose method is one of `methods`.
fn of_methods(frame: DataFrame, methods: &[&str]) -> DataFrame {
    let column = frame.column("method").unwrap().str().unwrap().clone();
    let mask: BooleanChunked = column
        .iter()
        .map(|m| m.is_some_and(|m| methods.contains(&m)))
        .collect();
    frame.filter(&mask).unwrap()
}

/// A task depends on nothing but its own inputs (README, "Long runs"), so a run of three methods
/// is compared with those methods' records in the shared run of all eight.
const THREE: [&str; 3] = ["FI-MORL", "DQN", "PPO"];
const THREE_SET: &str = r#"methods=["FI-MORL", "DQN", "PPO"]"#;

#[test]
fn greedy_evaluations_leave_training_untouched() {
    let with = shared_smoke();
    let without = scratch("greedy").join("without");
    run_smoke(
        &without,
        &["--set", THREE_SET, "--set", "report.greedy_every=0"],
    );
    let (a, b) = (
        of_methods(read_parquet(&with.join("episodes.parquet")), &THREE),
        read_parquet(&without.join("episodes.parquet")),
    );
    assert!(a.height() > 0 && a.equals_missing(&b));
    // after episodes 9, 19, 29 and the last one, 39
    assert_eq!(
        of_methods(read_parquet(&with.join("greedy.parquet")), &THREE).height(),
        3 * 2 * 2 * 4
    );
    assert_eq!(read_parquet(&without.join("greedy.parquet")).height(), 0);
    let table4 = read_parquet(&without.join("table4.parquet"));
    let greedy_u = table4.column("greedy_return_u_mean").unwrap();
    assert_eq!(greedy_u.null_count(), table4.height());
    let table4 = read_parquet(&with.join("table4.parquet"));
    assert_eq!(
        table4.column("greedy_return_u_mean").unwrap().null_count(),
        0
    );
}

/// Non-zero exit, one line naming every needle, and no results folder.
fn assert_rejected(config_text: &str, extra: &[&str], needles: &[&str]) {
    let dir = scratch(&format!("bad-{:x}", config_text.len() * 31 + extra.len()));
    let path = dir.join("bad.toml");
    std::fs::write(&path, config_text).unwrap();
    let out = dir.join("results");
    let mut args = vec![
        path.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let output = snakegait(&args);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "accepted: {config_text}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    for needle in needles.iter().chain([&path.to_str().unwrap()]) {
        assert!(stderr.contains(needle), "'{needle}' missing from: {stderr}");
    }
    assert!(!out.exists(), "a results folder was left behind");
}

const GOOD: &str = r#"
name = "bad"
model = "models/snake8.xml"
seeds = 1
episodes = 10
methods = ["FI-MORL"]
[[scenarios]]
name = "s"
schedule = [{ episode = 0, w = 0.5 }, { episode = 5, w = 0.9 }]
"#;

#[test]
fn bad_configs_are_rejected_with_key_and_value() {
    assert_rejected(
        &GOOD.replace("seeds = 1", "seeds = 1\nseedz = 3"),
        &[],
        &["seedz", "line 5"],
    );
    // serde names the bad value only; the message adds the key on that line
    assert_rejected(
        &GOOD.replace("seeds = 1", "seeds = 1\nvelocity = \"sideways\""),
        &[],
        &["line 5 (velocity)", "sideways"],
    );
    assert_rejected(
        GOOD,
        &["--set", "env.direction=\"sideways\""],
        &["env.direction", "sideways", "travel"],
    );
    assert_rejected(
        &GOOD.replace("w = 0.9", "w = 1.5"),
        &[],
        &["scenarios[0].schedule[1].w", "1.5"],
    );
    assert_rejected(
        &GOOD.replace("episode = 5", "episode = 0"),
        &[],
        &["scenarios[0].schedule[1].episode", "increasing"],
    );
    assert_rejected(
        &GOOD.replace(r#"["FI-MORL"]"#, r#"["FI-MORL", "Q-LAMBDA"]"#),
        &[],
        &["methods[1]", "Q-LAMBDA"],
    );
    assert_rejected(
        &GOOD.replace("models/snake8.xml", "models/gone.xml"),
        &[],
        &["model", "models/gone.xml"],
    );
    assert_rejected(
        &GOOD.replace("episode = 5", "episode = 50"),
        &[],
        &["schedule[1].episode", "50"],
    );
    assert_rejected(GOOD, &["--set", "tabular.epsilonn=0.2"], &["epsilonn"]);
    assert_rejected(GOOD, &["--set", "tabular.alpha=0"], &["tabular.alpha", "0"]);
    assert_rejected(
        GOOD,
        &["--set", "seeds=2", "--set", "report.greedy_every=-1"],
        &["report.greedy_every=-1", "u32"],
    );
    assert_rejected("name = ", &[], &["line 1"]);
    // a mixed-family action set: frequencies distinct, families known, one list of actions
    let action = |freq: u32, family: &str| {
        format!("{{ freq_deg = {freq}, family = \"{family}\", amp_deg = 20, spatial_deg = 45 }}")
    };
    let actions = |list: &[String]| format!("gait.actions=[{}]", list.join(", "));
    assert_rejected(
        GOOD,
        &[
            "--set",
            &actions(&[action(10, "side_winding"), action(10, "linear_progression")]),
        ],
        &["gait.actions[1].freq_deg", "10"],
    );
    assert_rejected(
        GOOD,
        &["--set", &actions(&[action(10, "slithering")])],
        &["slithering"],
    );
    assert_rejected(
        GOOD,
        &[
            "--set",
            &actions(&[action(10, "side_winding")]),
            "--set",
            "gait.actions_deg=[12]",
        ],
        &["gait.actions_deg", "not both"],
    );
    assert_rejected(
        GOOD,
        &[
            "--set",
            &actions(&[action(10, "side_winding").replace("amp_deg = 20", "amp_deg = 120")]),
        ],
        &["gait.actions[0].amp_deg", "120"],
    );
    // [mo_ec]: every key named with its value, nothing written
    for (set, needles) in [
        ("mo_ec.focus=1.5", &["mo_ec.focus", "1.5"][..]),
        (
            "mo_ec.search_weights=[0.5, 2.0]",
            &["mo_ec.search_weights[1]", "2"],
        ),
        ("mo_ec.beam_width=0", &["mo_ec.beam_width", "0"]),
        (
            "mo_ec.kick_slots=1",
            &["mo_ec.kick_slots", "1", "at least 2"],
        ),
        ("mo_ec.gamma=1.0", &["mo_ec.gamma", "1"]),
        ("mo_ec.focus_patience=-1", &["mo_ec.focus_patience", "-1"]),
        ("mo_ec.beam=3", &["beam"]),
    ] {
        assert_rejected(GOOD, &["--set", set], needles);
    }
    // [render]: every key named with its value
    for (set, needles) in [
        ("render.fps=30", &["render.fps", "30", "20 Hz"][..]),
        ("render.seed=1", &["render.seed", "below seeds (1)"]),
        ("render.width=0", &["render.width", "1..=4096"]),
        ("render.height=5000", &["render.height", "5000"]),
        ("render.camera=\"overhead\"", &["render.camera", "overhead"]),
    ] {
        assert_rejected(GOOD, &["--set", set], needles);
    }
}

#[test]
fn set_overrides_reach_the_run() {
    let dir = scratch("set");
    let out = dir.join("r");
    run_smoke(
        &out,
        &[
            "--set",
            "seeds=1",
            "--set",
            "episodes=24",
            "--set",
            r#"methods=["FI-SORL"]"#,
            "--set",
            "report.curve_block=3",
        ],
    );
    let episodes = read_parquet(&out.join("episodes.parquet"));
    assert_eq!(episodes.height(), 2 * 24);
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["config"]["methods"][0], "FI-SORL");
    assert_eq!(
        manifest["overrides"].as_array().unwrap().len(),
        6,
        "four, the coarse physics and no optimum"
    );
}

/// Rows of a frame as (key columns as strings, float columns).
fn rows(frame: &DataFrame, keys: &[&str], floats: &[&str]) -> Vec<(Vec<String>, Vec<f64>)> {
    (0..frame.height())
        .map(|i| {
            let key = keys
                .iter()
                .map(|k| text(frame.column(k).unwrap().get(i).unwrap()))
                .collect();
            let values = floats
                .iter()
                .map(|f| frame.column(f).unwrap().f64().unwrap().get(i).unwrap())
                .collect();
            (key, values)
        })
        .collect()
}

#[test]
fn the_front_is_read_off_the_greedy_policies_without_touching_training() {
    let with = shared_smoke();
    let without = scratch("front").join("without");
    run_smoke(
        &without,
        &["--set", THREE_SET, "--set", "report.front_weights=[]"],
    );
    for table in ["episodes.parquet", "greedy.parquet"] {
        assert!(
            of_methods(read_parquet(&with.join(table)), &THREE)
                .equals_missing(&read_parquet(&without.join(table))),
            "{table} depends on the front"
        );
    }
    assert_eq!(read_parquet(&without.join("front.parquet")).height(), 0);
    let objectives = ["power_w", "velocity_mps", "f_p", "f_v", "return_u"];
    let front = rows(
        &of_methods(read_parquet(&with.join("front.parquet")), &THREE),
        &["method", "scenario", "seed", "episode"],
        &[
            "w_trained",
            "w_eval",
            "power_w",
            "velocity_mps",
            "f_p",
            "f_v",
            "return_u",
        ],
    );
    let greedy = rows(
        &of_methods(read_parquet(&with.join("greedy.parquet")), &THREE),
        &["method", "scenario", "seed", "episode"],
        &objectives,
    );
    let mut checked = 0;
    for (key, values) in &front {
        let (w_trained, w_eval) = (values[0], values[1]);
        if key[0] == "FI-MORL" && w_eval == w_trained {
            // the front's point at the trained weight is the greedy evaluation after that episode
            let (_, evaluation) = greedy.iter().find(|(k, _)| k == key).expect("evaluated");
            assert_eq!(&values[2..], &evaluation[..], "{key:?}");
            checked += 1;
        }
        if key[0] != "FI-MORL" {
            // a single-objective policy ignores w_eval: one point, its return recomputed at w_eval
            let same: Vec<_> = front.iter().filter(|(k, _)| k == key).collect();
            for (_, other) in same {
                assert_eq!(&other[2..6], &values[2..6], "{key:?}");
            }
            let u = w_eval * values[4] + (1.0 - w_eval) * values[5];
            assert!((values[6] - u).abs() < 1e-12, "{key:?}");
        }
    }
    // 2 scenarios x 2 seeds x 2 phase ends
    assert_eq!(checked, 8);
}

#[test]
fn a_tasks_physics_steps_are_its_slots_times_the_steps_per_slot() {
    // One phase, no greedy or front evaluations: a task simulates its training episodes and one
    // diagnostics rollout of `diagnostic_horizon(gamma)` slots at the phase end; seed 0 also
    // plays the greedy episode whose poses are animated. A slot at 5 ms is 10 control steps of
    // 0.05 s, 100 physics steps.
    let out = scratch("task_steps").join("run");
    run_smoke(
        &out,
        &[
            "--set",
            r#"methods=["FI-MORL"]"#,
            "--set",
            "episodes=12",
            "--set",
            r#"scenarios=[{ name = "w05", schedule = [{ episode = 0, w = 0.5 }] }]"#,
            "--set",
            "report.greedy_every=0",
            "--set",
            "report.front_weights=[]",
        ],
    );
    let text = std::fs::read_to_string(out.join("manifest.json")).unwrap();
    let physics = serde_json::from_str::<serde_json::Value>(&text).unwrap()["physics"].clone();
    let episodes = read_parquet(&out.join("episodes.parquet"));
    let training_slots = |seed: i64| -> u64 {
        let seeds = episodes.column("seed").unwrap().i64().unwrap();
        let slots = episodes
            .column("slots")
            .unwrap()
            .cast(&DataType::UInt64)
            .unwrap();
        seeds
            .iter()
            .zip(slots.u64().unwrap().iter())
            .filter(|(s, _)| *s == Some(seed))
            .map(|(_, n)| n.unwrap())
            .sum()
    };
    let horizon = snakegait::experiment::runner::diagnostic_horizon(0.9) as u64;
    let task = |seed: i64| {
        physics["task_physics_steps"][format!("FI-MORL_seed{seed}_group0")]
            .as_u64()
            .unwrap()
    };
    assert_eq!(task(1), (training_slots(1) + horizon) * 100);
    let posed_slots = task(0) / 100 - training_slots(0) - horizon;
    assert!(
        task(0) % 100 == 0 && (1..=400).contains(&posed_slots),
        "{posed_slots}"
    );
    assert_eq!(
        physics["physics_steps"].as_u64().unwrap(),
        physics["setup_physics_steps"].as_u64().unwrap() + task(0) + task(1)
    );
}

/// `snakegait columns` lists, for every record file, exactly the columns a run writes, in their
/// order: the documentation and the files come from one declaration.
#[test]
fn snakegait_columns_lists_the_columns_every_record_file_has() {
    let dir = shared_smoke();
    let stems = [
        "episodes",
        "greedy",
        "oracle",
        "optimum",
        "front",
        "poses",
        "optimum_poses",
        "diagnostics",
    ];
    for stem in stems {
        let output = snakegait(&["columns", stem]);
        assert_success(&output);
        let listed: Vec<String> = String::from_utf8_lossy(&output.stdout)
            .lines()
            .filter_map(|line| {
                let (name, _) = line.strip_prefix("| `")?.split_once('`')?;
                Some(name.to_string())
            })
            .collect();
        let written: Vec<String> = read_parquet(&dir.join(format!("{stem}.parquet")))
            .get_column_names()
            .iter()
            .map(|name| name.to_string())
            .collect();
        assert_eq!(listed, written, "{stem}.parquet");
    }
    assert_one_line_error(&snakegait(&["columns", "table5"]), &["table5", "episodes"]);
}

/// A run on a generated snake of two modules (models/README.md, "Any number of modules"): the
/// learners are built for its 9 fuzzy states and 12-number observation, the manifest records
/// its size, the diagnostics list its 9 states and Fig. 2 draws its four joints.
#[test]
fn a_run_on_a_two_module_snake_learns_over_its_nine_fuzzy_states() {
    let dir = scratch("two_modules");
    let model = dir.join("snake4.xml");
    assert_success(&snakegait(&[
        "model",
        "--modules",
        "2",
        "--out",
        model.to_str().unwrap(),
    ]));
    let out = dir.join("run");
    let model_set = format!("model={:?}", model.to_str().unwrap());
    run_smoke_from(
        "experiments/smoke.toml",
        &out,
        &[
            "--set",
            &model_set,
            "--set",
            r#"methods=["FI-MORL","DQN"]"#,
            "--set",
            "seeds=1",
            "--set",
            "episodes=6",
            "--set",
            r#"scenarios=[{ name = "a", schedule = [{ episode = 0, w = 0.5 }, { episode = 3, w = 0.9 }] }]"#,
            "--set",
            "report.greedy_every=3",
            "--set",
            "report.steady_window=2",
            "--set",
            "report.curve_block=2",
        ],
    );
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["records"]["setup"]["modules"], 2);
    let diagnostics = read_parquet(&out.join("diagnostics.parquet"));
    let kinds = diagnostics.column("kind").unwrap().str().unwrap();
    let index = diagnostics.column("index").unwrap().i64().unwrap();
    let states: Vec<i64> = kinds
        .iter()
        .zip(index.iter())
        .filter(|(kind, _)| *kind == Some("state"))
        .map(|(_, i)| i.unwrap())
        .collect();
    // FI-MORL's table at each of the two phase ends: every one of the 3^2 states
    assert_eq!(states.len(), 2 * 9);
    assert!(states.iter().all(|&s| (0..9).contains(&s)));
    let fig2 = std::fs::read_to_string(out.join("figures/fig2_joint_angles.svg")).unwrap();
    assert!(fig2.contains("joint 4") && !fig2.contains("joint 5"));
}
