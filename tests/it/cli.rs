//! The `snakegait` binary's contract (README, "Command line"): outputs, exit codes and one-line
//! errors.

use crate::common::{assert_one_line_error, assert_success, scratch, snakegait};
use std::process::Command;

#[test]
fn rollout_writes_the_documented_csv_reproducibly() {
    let dir = scratch("rollout");
    let (a, b) = (dir.join("a.csv"), dir.join("b.csv"));
    for out in [&a, &b] {
        let output = snakegait(&[
            "rollout",
            "--freq-deg",
            "22",
            "--slots",
            "12",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_success(&output);
    }
    let csv = std::fs::read_to_string(&a).unwrap();
    assert_eq!(
        csv,
        std::fs::read_to_string(&b).unwrap(),
        "same inputs, same bytes"
    );
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    let expected: Vec<String> =
        "slot,t_end_s,power_w,velocity_mps,speed_eq10_mps,head_x,head_y,head_z"
            .split(',')
            .map(String::from)
            .chain((1..=8).map(|j| format!("joint_power_w_{j}")))
            .chain(["com_x", "head_velocity_mps", "com_velocity_mps"].map(String::from))
            .collect();
    assert_eq!(header, expected.join(","));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 12);
    assert_eq!(rows[11][0], 12.0);
    assert!(rows[11][5] > 0.0, "head moved forward");
    // velocity_mps is the centre of mass's by default: its x displacement over the 0.5 s slot
    for k in 1..rows.len() {
        let (com_dx, head_dx) = (rows[k][16] - rows[k - 1][16], rows[k][5] - rows[k - 1][5]);
        assert!((rows[k][3] - com_dx / 0.5).abs() < 1e-9, "slot {k}");
        assert_eq!(rows[k][3], rows[k][18]);
        assert!((rows[k][17] - head_dx / 0.5).abs() < 1e-9, "slot {k}");
    }
    // --velocity-point head: the head's velocity, everything else unchanged
    let head = snakegait(&[
        "rollout",
        "--freq-deg",
        "22",
        "--slots",
        "12",
        "--velocity-point",
        "head",
    ]);
    let head_rows: Vec<Vec<f64>> = String::from_utf8_lossy(&head.stdout)
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    for (h, c) in head_rows.iter().zip(&rows) {
        assert_eq!(h[3], h[17], "velocity_mps is the head's");
        assert_eq!((&h[..3], &h[4..]), (&c[..3], &c[4..]));
    }
    let stdout = snakegait(&["rollout", "--freq-deg", "22", "--slots", "12"]);
    assert_eq!(
        String::from_utf8_lossy(&stdout.stdout),
        csv,
        "stdout and --out agree"
    );
}

#[test]
fn info_reports_version_and_model() {
    let output = snakegait(&["info"]);
    assert!(output.status.success());
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(text.contains("mujoco_version=2.2.2"));
    assert!(text.contains("timestep_s=0.002"));
    assert!(text.contains("integrator=Euler"));
    assert!(text.contains("nq=15 nv=14 nu=8"));
    assert!(text.contains("forcerange_nm=[-0.52,0.52]"));
}

#[test]
fn bench_prints_the_three_throughputs() {
    let output = snakegait(&["bench", "--steps", "3000"]);
    assert!(output.status.success());
    let text = String::from_utf8_lossy(&output.stdout);
    for key in [
        "env_steps_per_s",
        "raw_steps_per_s",
        "rest_steps_per_s",
        "crawling_contacts_per_step",
    ] {
        let value: f64 = text
            .lines()
            .find_map(|l| l.strip_prefix(&format!("{key}=")))
            .unwrap_or_else(|| panic!("{key} missing"))
            .parse()
            .unwrap();
        assert!(value > 0.0);
    }
}

#[test]
fn bench_times_every_method_of_a_config() {
    let output = snakegait(&[
        "bench",
        "--steps",
        "1000",
        "--agents",
        "experiments/smoke.toml",
        "--agent-episodes",
        "1",
    ]);
    assert_success(&output);
    let text = String::from_utf8_lossy(&output.stdout);
    for method in crate::common::SMOKE_METHODS {
        for key in ["agent_us_per_slot", "physics_us_per_slot"] {
            let line = format!("{key}_{method}=");
            let value: f64 = text
                .lines()
                .find_map(|l| l.strip_prefix(&line))
                .unwrap_or_else(|| panic!("{line} missing"))
                .parse()
                .unwrap();
            assert!(value > 0.0, "{line}{value}");
        }
    }
}

#[test]
fn missing_model_is_one_clear_line() {
    let output = snakegait(&[
        "rollout",
        "--model",
        "models/absent.xml",
        "--freq-deg",
        "10",
    ]);
    assert_one_line_error(&output, &["models/absent.xml", "not found"]);
}

#[test]
fn malformed_xml_reports_mujocos_parser_message() {
    let path = scratch("malformed").join("broken.xml");
    std::fs::write(&path, "<mujoco><worldbody><body name='a'></worldbody>").unwrap();
    let output = snakegait(&["info", "--model", path.to_str().unwrap()]);
    assert_one_line_error(&output, &[path.to_str().unwrap(), "XML"]);
}

#[test]
fn unknown_joint_name_reports_the_file_and_name() {
    let model = std::fs::read_to_string("models/snake8.xml").unwrap();
    let dir = scratch("unknown-joint");
    let cases = [
        // an actuator naming a joint that does not exist: MuJoCo's compiler rejects it
        (
            "bad_actuator.xml",
            r#"joint="joint_3""#,
            r#"joint="joint_99""#,
            "joint_99",
        ),
        // a joint renamed away: snakegait's layout lookup names the joint it needs
        ("renamed_joint.xml", "joint_5", "hinge_5", "joint_5"),
    ];
    for (file, from, to, needle) in cases {
        let path = dir.join(file);
        std::fs::write(&path, model.replace(from, to)).unwrap();
        let path = path.to_str().unwrap();
        let output = snakegait(&["rollout", "--model", path, "--freq-deg", "10"]);
        assert_one_line_error(&output, &[path, needle]);
    }
}

#[test]
fn non_positive_frequency_is_rejected() {
    let output = snakegait(&["rollout", "--freq-deg", "0"]);
    assert_one_line_error(&output, &["--freq-deg", "0"]);
}

#[test]
fn model_passes_debians_mujoco_testxml() {
    let output = Command::new("mujoco-testxml")
        .arg("models/snake8.xml")
        .output()
        .expect("mujoco-testxml (Debian package libmujoco-samples) is installed");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stdout)
    );
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(text.contains("Max difference : 0"), "{text}");
}

#[test]
fn a_command_line_that_does_not_parse_is_one_line() {
    let cases: [(&[&str], &[&str]); 3] = [
        (&["run", "--bogus", "x"], &["--bogus"]),
        (
            &["run", "experiments/smoke.toml", "--threads", "abc"],
            &["--threads", "abc"],
        ),
        (&["optimum"], &["<RESULTS_DIR>"]),
    ];
    for (args, needles) in cases {
        let output = snakegait(args);
        assert_one_line_error(&output, needles);
        assert_eq!(output.status.code(), Some(2), "{args:?}");
    }
    // help is not an error: the whole text, on stdout, exit 0
    let help = snakegait(&["run", "--help"]);
    assert_success(&help);
    assert!(String::from_utf8_lossy(&help.stdout).lines().count() > 5);
}
