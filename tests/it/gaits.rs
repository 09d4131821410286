//! `snakegait gaits` (src/experiment/gaits, src/report/gaits.rs): a small sweep through the
//! binary writes its records, tables, claims, figure and models; the records do not depend on the
//! thread count; bad flags are one-line errors that write nothing.

use crate::common::{assert_one_line_error, assert_success, read_parquet, scratch, snakegait};
use std::path::Path;

/// Two floors (one anisotropic), every family at one point and two frequencies, two starts.
fn sweep(out: &Path, threads: &str) {
    let output = snakegait(&[
        "gaits",
        "--floors",
        "1,0.5/1",
        "--amps-deg",
        "20",
        "--spatial-deg",
        "45",
        "--freqs-deg",
        "10,22",
        "--starts",
        "2",
        "--slots",
        "12",
        "--threads",
        threads,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_success(&output);
    assert!(String::from_utf8_lossy(&output.stdout).contains("C0"));
}

#[test]
fn a_gait_sweep_writes_records_fronts_best_points_and_claim_c0() {
    let dir = scratch("gaits_sweep");
    let (one, two) = (dir.join("one"), dir.join("two"));
    sweep(&one, "1");
    sweep(&two, "2");
    for name in [
        "gaits.parquet",
        "gaits.csv",
        "gait_points.csv",
        "gait_best.csv",
        "gait_calibration.csv",
        "claims.csv",
        "claims.parquet",
        "figures/gait_fronts.svg",
        "figures/gait_fronts.png",
        "models/mu_1.xml",
        "models/mu_0.5_1.xml",
    ] {
        assert!(one.join(name).is_file(), "{name}");
        assert_eq!(
            std::fs::read(one.join(name)).unwrap(),
            std::fs::read(two.join(name)).unwrap(),
            "{name} differs between 1 and 2 threads"
        );
    }
    // 2 floors x (3 families x 1 amplitude x 1 spatial + lateral rolling) x 2 frequencies x 2 starts
    let records = read_parquet(&one.join("gaits.parquet"));
    assert_eq!(records.height(), 2 * 4 * 2 * 2);
    // its columns are the declared ones, in order
    let listed = String::from_utf8_lossy(&snakegait(&["columns", "gaits"]).stdout).into_owned();
    let declared: Vec<&str> = listed
        .lines()
        .filter_map(|line| line.strip_prefix("| `")?.split_once('`').map(|(n, _)| n))
        .collect();
    let written: Vec<String> = records
        .get_column_names()
        .iter()
        .map(|n| n.to_string())
        .collect();
    assert_eq!(declared, written);
    // C0: each of three families against linear progression, on each floor and on both, with
    // speed, cost of transport and the two together
    let claims = std::fs::read_to_string(one.join("claims.csv")).unwrap();
    let rows: Vec<&str> = claims.lines().skip(1).collect();
    assert_eq!(rows.len(), 3 * 3 * 3, "{claims}");
    for family in ["side_winding", "lateral_rolling", "helix_rolling"] {
        for floor in ["mu_1", "mu_0.5_1", "all"] {
            let pair = format!("C0,{floor},linear_progression vs {family},");
            assert_eq!(
                rows.iter().filter(|r| r.starts_with(&pair)).count(),
                3,
                "{pair}"
            );
        }
    }
    assert!(rows.iter().all(|r| ["holds", "fails", "inconclusive"]
        .iter()
        .any(|v| r.ends_with(v))));
    // the anisotropic floor's model is the generator's, with its pairs
    let aniso = std::fs::read_to_string(one.join("models/mu_0.5_1.xml")).unwrap();
    assert!(
        aniso.contains("<pair geom1=\"floor\" geom2=\"shell_1\" condim=\"3\" friction=\"1 0.5 ")
    );
    // best points: one per floor, weight and family
    let best = std::fs::read_to_string(one.join("gait_best.csv")).unwrap();
    assert_eq!(best.lines().count() - 1, 2 * 3 * 4);
    // an earlier gaits folder is replaced; a folder of anything else is refused untouched
    sweep(&one, "2");
    let other = dir.join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(other.join("notes.txt"), "mine").unwrap();
    let refused = snakegait(&["gaits", "--out", other.to_str().unwrap()]);
    assert_one_line_error(&refused, &["other", "not a gaits folder"]);
    assert_eq!(
        std::fs::read_to_string(other.join("notes.txt")).unwrap(),
        "mine"
    );
}

#[test]
fn bad_gait_sweep_flags_are_one_line_errors_that_write_nothing() {
    let dir = scratch("gaits_bad");
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    for (flag, value, needle) in [
        ("--floors", "-1", "--floors"),
        ("--floors", "0.5/x", "--floors"),
        ("--families", "moonwalk", "helix_rolling"),
        ("--amps-deg", "100", "--amps-deg"),
        ("--spatial-deg", "200", "--spatial-deg"),
        ("--freqs-deg", "0", "--freqs-deg"),
        ("--starts", "0", "--starts"),
        ("--skip-slots", "40", "--skip-slots"),
        ("--weights", "2", "--weights"),
        ("--joints", "twist", "--joints"),
    ] {
        let output = snakegait(&["gaits", flag, value, "--out", out]);
        assert_one_line_error(&output, &[needle, value]);
        assert!(!Path::new(out).exists(), "{flag} {value} wrote {out}");
    }
}

/// `experiments/gait_choice.toml` shortened: one seed, two learners, four ten-slot episodes with
/// the change at the third, a short calibration, one oracle start, no optimum; small clips.
fn short_gait_choice(dir: &Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string("experiments/gait_choice.toml")
        .unwrap()
        .replace("seeds = 4", "seeds = 1")
        .replace("episodes = 1000", "episodes = 4")
        .replace("episode = 500", "episode = 2")
        .replace(
            r#"methods = ["FI-MORL", "FI-SORL", "DQN", "MO-DQN"]"#,
            r#"methods = ["FI-MORL", "DQN"]"#,
        )
        .replace(
            "direction = \"travel\"",
            "direction = \"travel\"\nmax_slots = 10",
        )
        .replace(
            "camera = \"top\"",
            "camera = \"top\"\nwidth = 48\nheight = 36\nfps = 5",
        );
    // the config itself turns the optimum off (G1's bar is the oracle)
    assert!(["episodes = 4", "max_slots = 10", "enabled = false"]
        .iter()
        .all(|line| text.contains(line)));
    let text = text
        + "\n[calibration]\nslots = 4\n\n[report]\n\
           steady_window = 2\ncurve_block = 2\ngreedy_every = 2\nfront_weights = [0.5]\noracle_starts = 1\n";
    let path = dir.join("gait_choice.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_mixed_family_action_set_plays_each_actions_gait_through_the_runner_and_the_report() {
    use crate::common::load_config;
    // each action plays its own family: linear progression (actions 0, 1) leaves the yaw joints
    // (each module's second) straight, lateral rolling (2, 3) bends them
    let config = load_config("experiments/gait_choice.toml", &[]);
    assert_eq!(config.gait.actions_deg, [31.0, 10.0, 22.0, 12.0]);
    let factory = snakegait::experiment::EnvFactory::calibrated(
        &config,
        Path::new("experiments/gait_choice.toml"),
    )
    .unwrap();
    let mut env = factory.env(0.5).unwrap();
    assert_eq!(env.actions(), 4);
    let yaw_targets = |env: &snakegait::env::LearningEnv| -> f64 {
        let sim = env.sim();
        let actuators = &sim.layout().joint_actuator;
        (1..actuators.len())
            .step_by(2)
            .map(|joint| sim.data().ctrl()[actuators[joint]].abs())
            .fold(0.0, f64::max)
    };
    env.reset(0).unwrap();
    for (action, bends) in [(0, false), (2, true), (1, false), (3, true)] {
        env.step(action).unwrap();
        assert_eq!(yaw_targets(&env) > 0.01, bends, "action {action}");
    }
    // the whole run: calibration, oracle, learners, report and clips over the four gaits
    let dir = scratch("gait-choice");
    let out = dir.join("results");
    let run = snakegait(&[
        "run",
        short_gait_choice(&dir).to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_success(&run);
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    let families: Vec<&str> = manifest["config"]["gait"]["actions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["family"].as_str().unwrap())
        .collect();
    assert_eq!(
        families,
        [
            "linear_progression",
            "linear_progression",
            "lateral_rolling",
            "lateral_rolling"
        ]
    );
    let oracle = read_parquet(&out.join("oracle.parquet"));
    let mut freqs: Vec<f64> = oracle
        .column("freq_deg")
        .unwrap()
        .f64()
        .unwrap()
        .into_no_null_iter()
        .collect();
    freqs.sort_by(f64::total_cmp);
    freqs.dedup();
    assert_eq!(freqs, [10.0, 12.0, 22.0, 31.0]);
    let table4 = std::fs::read_to_string(out.join("table4.csv")).unwrap();
    assert!(
        table4.contains("FI-MORL") && table4.contains("DQN"),
        "{table4}"
    );
    assert_eq!(
        manifest["records"]["setup"]["action_families"],
        serde_json::json!(families)
    );
    // G1: every learner's greedy return in every phase against the best single family's
    let claims = crate::common::read_csv_rows(&out.join("claims.csv"));
    let g1: Vec<&Vec<String>> = claims.iter().filter(|row| row[0] == "G1").collect();
    assert_eq!(g1.len(), 8, "{claims:?}");
    for row in g1 {
        assert!(row[5].starts_with("best single family ("), "{row:?}");
        assert_ne!(row[18], "skipped", "{row:?}");
    }
    let rendered = manifest["clips"]["rendered"].as_array().unwrap();
    assert_eq!(rendered.len(), 8, "{}", manifest["clips"]);
    let page = std::fs::read_to_string(out.join("report.html")).unwrap();
    for clip in rendered {
        let name = clip["clip"].as_str().unwrap();
        assert!(
            name.ends_with("_top.png") && out.join(name).is_file(),
            "{name}"
        );
        assert!(page.contains(&format!("href=\"{name}\"")), "{name}");
    }
}
