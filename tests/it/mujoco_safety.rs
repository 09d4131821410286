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
