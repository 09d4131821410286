//! The optimum through the binary (README, "The optimum"): the same `optimum.parquet` whatever
//! `--threads`, `snakegait optimum` adding it to a finished folder, the tables that read it, and
//! refused inputs that change nothing.

use crate::common::{
    assert_one_line_error, assert_success, read_csv_rows, read_parquet, scratch, snakegait,
    snapshot,
};
use std::path::{Path, PathBuf};

/// A one-method run whose episodes end after 4 slots, on the coarse 5 ms model, with a small
/// search: cheap, and every sequence of the search is a finished episode.
fn config(dir: &Path, model: &str, optimum_enabled: bool) -> PathBuf {
    let text = crate::common::coarse_smoke(r#"["FI-MORL"]"#, 30)
        .replace(
            r#"model = "models/snake8.xml""#,
            &format!("model = {model:?}"),
        )
        .replace("enabled = false", &format!("enabled = {optimum_enabled}"))
        .replace(
            "front_weights = [0.0, 0.1, 0.5, 0.9, 1.0]",
            "front_weights = [0.0, 0.5, 1.0]",
        )
        + "\n[env]\nmax_slots = 4\n";
    let path = dir.join(format!("optimum_{optimum_enabled}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// A quiet run of `config` into `out`, with `extra` arguments.
fn run_command(config: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "run",
        config.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    snakegait(&args)
}

fn run(config: &Path, out: &Path, extra: &[&str]) {
    let output = run_command(config, out, extra);
    assert_success(&output);
}

#[test]
fn optimum_is_the_same_whatever_the_thread_count_and_tops_the_oracle() {
    let dir = scratch("optimum-threads");
    let config = config(&dir, "models/snake8.xml", true);
    let (one, two) = (dir.join("one"), dir.join("two"));
    run(&config, &one, &["--threads", "1"]);
    run(&config, &two, &["--threads", "2"]);
    for file in [
        "optimum.parquet",
        "optimum.csv",
        "yardstick.csv",
        "best_front.csv",
    ] {
        assert_eq!(
            std::fs::read(one.join(file)).unwrap(),
            std::fs::read(two.join(file)).unwrap(),
            "{file}"
        );
    }
    let optimum = read_parquet(&one.join("optimum.parquet"));
    // goal rows at 0, 0.1, 0.5, 0.9, 1 (front and schedule weights) and the fuzzy-state
    // policies' at the schedule's 0.1, 0.5, 0.9; long rows at the schedule's
    let horizon = optimum.column("horizon").unwrap().str().unwrap();
    assert_eq!(horizon.iter().filter(|h| *h == Some("goal")).count(), 5 + 3);
    assert_eq!(horizon.iter().filter(|h| *h == Some("long")).count(), 3);
    let column = |name: &str| -> Vec<f64> {
        optimum
            .column(name)
            .unwrap()
            .f64()
            .unwrap()
            .into_no_null_iter()
            .collect()
    };
    for (u, constant) in column("return_u").iter().zip(column("best_constant_u")) {
        assert!(*u >= constant);
    }
    // every slot of an at most 4-slot episode is a slot of the sequence
    let slots = optimum.column("slots").unwrap().i64().unwrap();
    assert!(slots.into_no_null_iter().all(|s| (1..=4).contains(&s)));
    // the best fuzzy-state policy at each schedule weight: a frequency for each of the 81 states
    let policy = optimum.column("policy").unwrap().str().unwrap();
    let tables = optimum.column("table_deg").unwrap().str().unwrap();
    let mut fuzzy = 0;
    for (policy, table) in policy.iter().zip(tables.iter()) {
        let (policy, table) = (policy.unwrap(), table.unwrap());
        let states = table.split_whitespace().count();
        match policy {
            "fuzzy_table" => {
                fuzzy += 1;
                assert_eq!(states, 81);
            }
            _ => assert_eq!((policy, states), ("sequence", 0)),
        }
    }
    assert_eq!(fuzzy, 3);
    // each phase end's greedy policy replayed at the reference step, on the row of the weight
    // it was trained at and on no other
    let front = read_parquet(&one.join("front.parquet"));
    let reference = front.column("reference_return_u").unwrap().f64().unwrap();
    let trained = front.column("w_trained").unwrap().f64().unwrap();
    let evaluated = front.column("w_eval").unwrap().f64().unwrap();
    let mut replayed = 0;
    for ((u, trained), evaluated) in reference.iter().zip(trained.iter()).zip(evaluated.iter()) {
        assert_eq!(u.is_some(), trained == evaluated);
        replayed += usize::from(u.is_some());
    }
    // FI-MORL x 2 scenarios x 2 seeds at the first phase's end (w = 0.5; 0.1 and 0.9, the
    // second phases' weights, are no front weights here)
    assert_eq!(replayed, 4);
    let yardstick = std::fs::read_to_string(one.join("yardstick.csv")).unwrap();
    let header = yardstick.lines().next().unwrap();
    for column in [
        "optimum_u",
        "regret_optimum_mean",
        "gap_closed",
        "seeds_at_optimum",
    ] {
        assert!(header.split(',').any(|c| c == column), "{header}");
    }
    let hypervolume = std::fs::read_to_string(one.join("hypervolume.csv")).unwrap();
    assert!(hypervolume.contains("best-known front"), "{hypervolume}");
    let table4 = std::fs::read_to_string(one.join("table4.csv")).unwrap();
    assert!(table4.lines().next().unwrap().contains("gap_closed"));
}

#[test]
fn optimum_command_adds_the_optimum_a_run_would_have_computed() {
    let dir = scratch("optimum-command");
    let with = dir.join("with");
    let without = dir.join("without");
    run(&config(&dir, "models/snake8.xml", true), &with, &[]);
    run(&config(&dir, "models/snake8.xml", false), &without, &[]);
    assert_eq!(read_parquet(&without.join("optimum.parquet")).height(), 0);
    // only optimum keys may change: the folder's tasks were computed with the rest
    let before = snapshot(&without);
    let refused = snakegait(&["optimum", without.to_str().unwrap(), "--set", "episodes=5"]);
    assert_one_line_error(&refused, &["--set", "episodes=5", "optimum."]);
    assert_eq!(snapshot(&without), before);
    let output = snakegait(&[
        "optimum",
        without.to_str().unwrap(),
        "--set",
        "optimum.enabled=true",
    ]);
    assert_success(&output);
    // the tabular learner's phase-end greedy tables, replayed by the command from the records,
    // are the learner's own policy: the same replays as the run's, bit for bit
    for file in [
        "optimum.parquet",
        "optimum_poses.parquet",
        "front.parquet",
        "yardstick.csv",
        "best_front.csv",
        "table4.csv",
        "steady_state.csv",
        "figures/anim_optimum_w0.5.svg",
    ] {
        assert_eq!(
            std::fs::read(with.join(file)).unwrap(),
            std::fs::read(without.join(file)).unwrap(),
            "{file}"
        );
    }
    // run again, it keeps every row and replay: the same records, the same cost
    let steps = |dir: &Path| {
        let manifest: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap();
        manifest["physics"]["optimum_physics_steps"]
            .as_u64()
            .unwrap()
    };
    let first = steps(&without);
    assert!(first > 0);
    let again = snakegait(&["optimum", without.to_str().unwrap()]);
    assert_success(&again);
    assert_eq!(
        steps(&without),
        first,
        "kept rows and replays keep their cost"
    );
    assert_eq!(
        std::fs::read(with.join("optimum_poses.parquet")).unwrap(),
        std::fs::read(without.join("optimum_poses.parquet")).unwrap()
    );
}

#[test]
fn optimum_command_refuses_a_folder_whose_model_changed() {
    let dir = scratch("optimum-model");
    let model = dir.join("snake.xml");
    std::fs::copy("models/snake8.xml", &model).unwrap();
    let out = dir.join("results");
    run(&config(&dir, model.to_str().unwrap(), false), &out, &[]);
    let text = std::fs::read_to_string(&model).unwrap();
    std::fs::write(&model, text + "\n<!-- edited -->\n").unwrap();
    let before = snapshot(&out);
    let output = snakegait(&["optimum", out.to_str().unwrap()]);
    assert_one_line_error(&output, &["manifest.json", "model_fnv1a", "changed"]);
    assert_eq!(snapshot(&out), before);
}

#[test]
fn bad_optimum_values_name_the_key_and_write_nothing() {
    let dir = scratch("optimum-bad");
    let config = config(&dir, "models/snake8.xml", true);
    for (set, key) in [
        ("optimum.beam_width=0", "optimum.beam_width"),
        ("optimum.max_slots=100000", "optimum.max_slots"),
        (
            "optimum.reference_timestep_s=-1",
            "optimum.reference_timestep_s",
        ),
        ("optimum.finalists=[1]", "optimum.finalists"),
    ] {
        let out = dir.join("never");
        let output = snakegait(&[
            "run",
            config.to_str().unwrap(),
            "--quiet",
            "--set",
            set,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_one_line_error(&output, &[key]);
        assert!(!out.exists(), "{set} wrote {}", out.display());
    }
}

/// `optimum.from`: a run at another timestep takes a folder's optimum and calibration instead of
/// searching (what MO-EC trained on the reference step is judged against), and a folder whose
/// optimum is another environment's, another integrator's or another calibration's is refused.
#[test]
fn a_run_at_another_step_borrows_a_folders_optimum_and_calibration() {
    let dir = scratch("optimum-borrow");
    let config = config(&dir, "models/snake8.xml", true);
    let (source, borrower) = (dir.join("source"), dir.join("borrower"));
    run(&config, &source, &[]);
    let from = format!("optimum.from={}", source.display());
    run(
        &config,
        &borrower,
        &["--set", "physics.timestep_s=0.0025", "--set", &from],
    );
    for file in ["optimum.parquet", "optimum_poses.parquet"] {
        assert_eq!(
            std::fs::read(source.join(file)).unwrap(),
            std::fs::read(borrower.join(file)).unwrap(),
            "{file}"
        );
    }
    let manifest = |dir: &Path| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap()
    };
    let (lent, borrowed) = (manifest(&source), manifest(&borrower));
    assert_eq!(borrowed["physics"]["timestep_s"], 0.0025);
    assert_eq!(lent["physics"]["timestep_s"], 0.005);
    let normalization = &lent["calibration"]["normalization"];
    assert_eq!(&borrowed["calibration"]["normalization"], normalization);
    // the config it records fixes the borrowed bounds, so its U is on the optimum's scale
    assert_eq!(
        borrowed["config"]["calibration"]["v_max_mps"],
        normalization["v_max_mps"]
    );
    assert!(lent["physics"]["optimum_physics_steps"].as_u64().unwrap() > 0);
    assert!(
        borrowed["physics"].get("optimum_physics_steps").is_none(),
        "the search was the source's cost: {}",
        borrowed["physics"]
    );
    // its learners are measured against the borrowed optimum
    let optimum_u = |dir: &Path| {
        let text = std::fs::read_to_string(dir.join("yardstick.csv")).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let column = header.iter().position(|c| *c == "optimum_u").unwrap();
        lines
            .map(|line| line.split(',').nth(column).unwrap().to_string())
            .collect::<Vec<_>>()
    };
    assert_eq!(optimum_u(&borrower), optimum_u(&source));

    // what it refuses, writing nothing
    let not_a_folder = format!("optimum.from={}", dir.display());
    let set_another_calibration = [normalization["v_max_mps"].as_f64().unwrap() * 1.1]
        .map(|v| format!("calibration.v_max_mps={v}"));
    for (sets, needles) in [
        (
            vec!["env.max_slots=5", &from],
            vec!["optimum.from", "env.max_slots", "5", "4"],
        ),
        (
            vec!["physics.integrator=RK4", &from],
            vec!["optimum.from", "RK4", "Euler"],
        ),
        (
            vec![&set_another_calibration[0], &from],
            vec!["calibration.v_max_mps", "optimum.from"],
        ),
        (vec![&not_a_folder], vec!["optimum.from", "manifest.json"]),
        (
            vec!["optimum.enabled=false", &from],
            vec!["optimum.from", "optimum.enabled"],
        ),
    ] {
        let out = dir.join("never");
        let extra: Vec<&str> = sets.iter().flat_map(|set| ["--set", set]).collect();
        assert_one_line_error(&run_command(&config, &out, &extra), &needles);
        assert!(!out.exists(), "{sets:?} wrote {}", out.display());
    }
    // a finished run at 2.5 ms with its own search and the source's calibration, extended with
    // --resume, may take the optimum (and another name): no task reads either, so every task is
    // reused (MO-EC's reference-step run in docs/RESULTS.md was extended so)
    let own = dir.join("own");
    let mut sets: Vec<String> = [
        "p_min_w",
        "p_max_w",
        "v_min_mps",
        "v_max_mps",
        "joint_p_max_w",
    ]
    .iter()
    .map(|key| format!("calibration.{key}={}", normalization[key]))
    .collect();
    sets.push("physics.timestep_s=0.0025".into());
    let with_sets = |extra: &[&'static str]| -> Vec<&str> {
        let mut args: Vec<&str> = sets.iter().flat_map(|set| ["--set", set]).collect();
        args.extend_from_slice(extra);
        args
    };
    run(&config, &own, &with_sets(&[]));
    assert_ne!(
        std::fs::read(own.join("optimum.parquet")).unwrap(),
        std::fs::read(source.join("optimum.parquet")).unwrap(),
        "its own search is at its own shipped step"
    );
    let mut extend = with_sets(&["--resume", "--set", "name=renamed", "--set"]);
    extend.push(&from);
    let extended = run_command(&config, &own, &extend);
    let stderr = String::from_utf8_lossy(&extended.stderr);
    assert!(extended.status.success(), "{stderr}");
    assert!(stderr.contains("0 tasks run, 2 resumed"), "{stderr}");
    assert_eq!(
        std::fs::read(own.join("optimum.parquet")).unwrap(),
        std::fs::read(source.join("optimum.parquet")).unwrap()
    );
    assert!(manifest(&own)["physics"]
        .get("optimum_physics_steps")
        .is_none());
    // `snakegait optimum` searches a folder's own optimum, which this one does not have
    let before = snapshot(&borrower);
    let output = snakegait(&["optimum", borrower.to_str().unwrap()]);
    assert_one_line_error(&output, &["borrowed", "optimum.from"]);
    assert_eq!(snapshot(&borrower), before);
}

/// A run that borrowed a folder's optimum at the same step joins that folder under `merge
/// --config`: the calibration it fixed is the one the merged config calibrates to, so the merge
/// equals one run of both methods. A fixed calibration of its own making is still refused.
#[test]
fn a_run_that_borrowed_the_optimum_merges_with_the_folder_it_came_from() {
    let dir = scratch("optimum-borrow-merge");
    let config = config(&dir, "models/snake8.xml", true);
    let (source, borrower, merged, fresh) = (
        dir.join("source"),
        dir.join("borrower"),
        dir.join("merged"),
        dir.join("fresh"),
    );
    run(&config, &source, &[]);
    let from = format!("optimum.from={}", source.display());
    run(
        &config,
        &borrower,
        &["--set", r#"methods=["FI-SORL"]"#, "--set", &from],
    );
    let both = r#"methods=["FI-MORL", "FI-SORL"]"#;
    let merge = |inputs: &[&Path]| {
        let mut args = vec!["merge", merged.to_str().unwrap()];
        args.extend(inputs.iter().map(|p| p.to_str().unwrap()));
        args.extend(["--config", config.to_str().unwrap(), "--set", both]);
        snakegait(&args)
    };
    // a calibration fixed 10 % off what the config calibrates to is another U: refused
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(source.join("manifest.json")).unwrap()).unwrap();
    let v_max = manifest["calibration"]["normalization"]["v_max_mps"]
        .as_f64()
        .unwrap();
    let off = dir.join("off");
    let off_calibration = format!("calibration.v_max_mps={}", v_max * 1.1);
    run(
        &config,
        &off,
        &["--set", r#"methods=["FI-SORL"]"#, "--set", &off_calibration],
    );
    let before = snapshot(&dir);
    assert_one_line_error(
        &merge(&[&source, &off]),
        &["off", "config.calibration.v_max_mps"],
    );
    assert_eq!(snapshot(&dir), before, "a refused merge changed files");

    let output = merge(&[&source, &borrower]);
    assert_success(&output);
    run(&config, &fresh, &["--set", both]);
    for table in [
        "episodes.parquet",
        "greedy.parquet",
        "front.parquet",
        "optimum.parquet",
        "table4.parquet",
    ] {
        assert!(
            read_parquet(&merged.join(table)).equals_missing(&read_parquet(&fresh.join(table))),
            "{table}"
        );
    }
    for csv in ["claims.csv", "yardstick.csv", "hypervolume.csv"] {
        assert_eq!(
            std::fs::read(merged.join(csv)).unwrap(),
            std::fs::read(fresh.join(csv)).unwrap(),
            "{csv}"
        );
    }
}

/// O1 and O3 read MO-EC's phase-end policies against the optimum and the best-known front: their
/// numbers are the yardstick's and the hypervolume table's, computed independently.
#[test]
fn mo_ec_claims_compare_its_final_policies_with_the_optimum_and_the_best_known_front() {
    let dir = scratch("optimum-mo-ec");
    let fi_morl = config(&dir, "models/snake8.xml", true);
    let text = std::fs::read_to_string(&fi_morl)
        .unwrap()
        .replace(r#"methods = ["FI-MORL"]"#, r#"methods = ["MO-EC"]"#);
    assert!(text.contains(r#"methods = ["MO-EC"]"#));
    let path = dir.join("mo_ec.toml");
    std::fs::write(&path, text).unwrap();
    let out = dir.join("run");
    run(&path, &out, &[]);
    let claims = read_csv_rows(&out.join("claims.csv"));
    let yardstick = read_csv_rows(&out.join("yardstick.csv"));
    let header = |file: &str| -> Vec<String> {
        let text = std::fs::read_to_string(out.join(file)).unwrap();
        text.lines()
            .next()
            .unwrap()
            .split(',')
            .map(String::from)
            .collect()
    };
    let (claim_columns, yardstick_columns) = (header("claims.csv"), header("yardstick.csv"));
    let at = |columns: &[String], row: &[String], name: &str| -> String {
        row[columns.iter().position(|c| c == name).unwrap()].clone()
    };
    let number = |text: String| -> f64 { text.parse().unwrap() };
    let o1: Vec<&Vec<String>> = claims.iter().filter(|r| r[0] == "O1").collect();
    // the first phase's end at w = 0.5 in both scenarios (0.1 and 0.9 are no front weights
    // here, so the second phases' final policies have no evaluation at their weight), shipped
    // step and reference step
    assert_eq!(o1.len(), 2 * 2, "{o1:?}");
    for row in o1 {
        let (scenario, phase) = (&row[1], &row[2]);
        let ours = yardstick
            .iter()
            .find(|y| &y[1] == scenario && &y[2] == phase)
            .unwrap();
        let optimum = number(at(&yardstick_columns, ours, "optimum_u"));
        let measured = match row[3].as_str() {
            "greedy_return_u" => "greedy_u_mean",
            "reference_return_u" => "reference_greedy_u_mean",
            other => panic!("unexpected O1 metric {other}"),
        };
        let a = number(at(&claim_columns, row, "a_mean"));
        let b = number(at(&claim_columns, row, "b_mean"));
        assert!((a - number(at(&yardstick_columns, ours, measured))).abs() < 1e-12);
        assert!((b - (optimum - 0.02)).abs() < 1e-12, "{row:?}");
        // against one bar value the seeds counted are MO-EC's
        assert_eq!(at(&claim_columns, row, "n_seeds"), "2", "{row:?}");
        let verdict = at(&claim_columns, row, "verdict");
        // two seeds: the verdict follows the interval of their mean against the one bar
        let (low, high) = (
            number(at(&claim_columns, row, "diff_ci_low")),
            number(at(&claim_columns, row, "diff_ci_high")),
        );
        let expected = if low > 0.0 {
            "holds"
        } else if high < 0.0 {
            "fails"
        } else {
            "inconclusive"
        };
        assert_eq!(verdict, expected, "{row:?}");
    }
    // O3's bar is 0.95 of the best-known front's hypervolume
    let hypervolume = read_csv_rows(&out.join("hypervolume.csv"));
    let best = hypervolume
        .iter()
        .find(|r| r[0] == "best-known front")
        .unwrap();
    let best_hv = number(at(&header("hypervolume.csv"), best, "hypervolume_mean"));
    let bar: Vec<&Vec<String>> = claims
        .iter()
        .filter(|r| r[0] == "O3" && r[5] == "0.95 x best-known front")
        .collect();
    assert_eq!(bar.len(), 2 * 2, "{bar:?}");
    for row in bar {
        // both written to six decimals
        assert!((number(at(&claim_columns, row, "b_mean")) - 0.95 * best_hv).abs() < 2e-6);
    }
}
