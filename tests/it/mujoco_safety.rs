//! MuJoCo's fatal errors and simulation warnings surface as `Error`s; the process survives.

use snakegait::mujoco::{Data, Model};
use snakegait::Error;
use std::io::Write;

fn temp_model(name: &str, xml: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("snakegait-safety-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::File::create(&path)
        .unwrap()
        .write_all(xml.as_bytes())
        .unwrap();
    path
}

#[test]
fn runtime_is_mujoco_222() {
    assert_eq!(snakegait::mujoco::ensure_runtime().unwrap(), 222);
    assert_eq!(snakegait::mujoco::version_string(), "2.2.2");
}

#[test]
fn stack_overflow_inside_mj_step_is_an_error_not_an_exit() {
    // a tiny mjData stack makes mj_step call mju_error ("mj_stackAlloc: insufficient memory")
    let path = temp_model(
        "tiny_stack.xml",
        r#"<mujoco><size nstack="200"/><worldbody><geom type="plane" size="1 1 .1"/>
           <body pos="0 0 .1"><freejoint/><geom type="box" size=".05 .05 .05"/></body></worldbody></mujoco>"#,
    );
    let model = Model::from_xml(&path).unwrap();
    let mut data = Data::new(&model).unwrap();
    let mut failure = None;
    for _ in 0..500 {
        if let Err(err) = data.step() {
            failure = Some(err);
            break;
        }
    }
    match failure {
        Some(Error::Mujoco { call, message }) => {
            assert_eq!(call, "mj_step");
            assert!(message.to_lowercase().contains("stack"), "{message}");
        }
        other => panic!("expected a MuJoCo error, got {other:?}"),
    }
    // the data was reset and is usable again
    assert_eq!(data.time(), 0.0);
}

#[test]
fn bad_qpos_auto_reset_is_reported() {
    let model = Model::from_xml("models/snake8.xml").unwrap();
    let mut data = Data::new(&model).unwrap();
    data.step().unwrap();
    data.check_warnings().unwrap();
    data.qpos_mut()[0] = f64::NAN;
    data.step().unwrap();
    match data.check_warnings() {
        Err(Error::SimulationWarning { warning, .. }) => assert_eq!(warning, "mjWARN_BADQPOS"),
        other => panic!("expected a simulation warning, got {other:?}"),
    }
    data.reset();
    data.check_warnings().unwrap();
}

#[test]
fn model_errors_name_the_file_and_mujocos_message() {
    let malformed = temp_model(
        "malformed.xml",
        "<mujoco><worldbody><body></worldbody></mujoco>",
    );
    let err = Model::from_xml(&malformed).unwrap_err().to_string();
    assert!(err.starts_with(&malformed.display().to_string()), "{err}");
    assert!(err.to_lowercase().contains("xml"), "{err}");

    let missing = Model::from_xml("models/nope.xml").unwrap_err().to_string();
    assert!(
        missing.contains("models/nope.xml") && missing.contains("not found"),
        "{missing}"
    );
}

/// The shipped model made to go unstable after its first slot: a stiffer servo, no torque limit
/// and a 25 ms step (Euler diverges within a few slots).
fn unstable_after_the_first_slot() -> std::path::PathBuf {
    let shipped = std::fs::read_to_string("models/snake8.xml").unwrap();
    let unstable = shipped
        .replace(r#"timestep="0.002""#, r#"timestep="0.025""#)
        .replace(r#"kp="3""#, r#"kp="10""#)
        .replace(r#"forcerange="-0.52 0.52""#, r#"forcerange="-1e9 1e9""#);
    assert_ne!(unstable, shipped);
    temp_model("unstable_later.xml", &unstable)
}

/// A gait that goes unstable after its first slot: MuJoCo resets its clock with the state, so
/// the error must give the end of the slot the warning came in (from the steps taken), which
/// is the end of the 0.5 s slot holding MuJoCo's own time of the warning, not the 50 ms its
/// clock shows after the reset.
#[test]
fn a_warning_after_the_first_slot_names_the_slot_it_came_in() {
    let path = unstable_after_the_first_slot();
    let output = crate::common::snakegait(&[
        "rollout",
        "--model",
        path.to_str().unwrap(),
        "--freq-deg",
        "31",
        "--slots",
        "40",
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    crate::common::assert_one_line_error(&output, &["mjWARN_BADQACC", "end of the slot"]);
    let number_after = |needle: &str| -> f64 {
        let rest = &stderr[stderr.find(needle).unwrap() + needle.len()..];
        let end = rest
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap();
        rest[..end].trim_end_matches('.').parse().unwrap()
    };
    let mujoco_time_s = number_after("Time = ");
    let reported_s = number_after("t = ");
    let slot_s = 0.5;
    assert!(
        mujoco_time_s > slot_s,
        "{stderr}: unstable in the first slot"
    );
    assert!(
        (reported_s - (mujoco_time_s / slot_s).ceil() * slot_s).abs() < 1e-9,
        "{stderr}"
    );
}

/// The start-up estimate is printed before the calibration (which takes tens of seconds with a
/// large `[calibration]`): a calibration that fails still leaves the estimate above its error.
#[test]
fn the_estimate_is_printed_before_the_calibration() {
    let model = unstable_after_the_first_slot();
    let text = std::fs::read_to_string("experiments/smoke.toml")
        .unwrap()
        .replace(
            r#"model = "models/snake8.xml""#,
            &format!("model = {:?}", model.display().to_string()),
        );
    let dir = model.parent().unwrap().join("estimate_first");
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("unstable.toml");
    std::fs::write(&config, text).unwrap();
    let output = crate::common::snakegait(&[
        "run",
        config.to_str().unwrap(),
        "--out",
        dir.join("r").to_str().unwrap(),
    ]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 2, "{stderr}");
    assert!(lines[0].starts_with("estimate (upper bound"), "{stderr}");
    assert!(
        lines[1].starts_with("error: ") && lines[1].contains("mjWARN_BADQACC"),
        "{stderr}"
    );
    assert!(!dir.join("r").exists() && !dir.join(".r.partial").exists());
}
