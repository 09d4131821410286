//! The model family (`snakegait model`, src/robot/model.rs): the generator reproduces the shipped
//! model, its snakes compile for every size and arrangement, and the arrangement decides in which
//! planes the body bends.

use crate::common::{assert_one_line_error, scratch, snakegait};
use snakegait::mujoco::{Data, Model};
use snakegait::robot::model::{JointArrangement, SnakeParameters, MAX_MODULES};
use std::path::Path;

/// The generated model through the binary, compiled.
fn generated(dir: &Path, name: &str, args: &[&str]) -> std::sync::Arc<Model> {
    let path = dir.join(name);
    let mut all = vec!["model", "--out", path.to_str().unwrap()];
    all.extend_from_slice(args);
    let output = snakegait(&all);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    Model::from_xml(&path).unwrap()
}

#[test]
fn the_generator_with_its_defaults_is_the_shipped_model() {
    let dir = scratch("model_default");
    let shipped = Model::from_xml("models/snake8.xml").unwrap();
    let made = generated(&dir, "snake8.xml", &[]);
    // MuJoCo's binary model holds every compiled number and name: equal bytes, equal models
    assert_eq!(made.binary().unwrap(), shipped.binary().unwrap());
    // and the library writes the same text the command does
    assert_eq!(
        std::fs::read_to_string(dir.join("snake8.xml")).unwrap(),
        SnakeParameters::default().mjcf().unwrap()
    );
}

#[test]
fn snakes_of_every_size_compile_with_two_joints_and_a_servo_per_module() {
    for modules in [1, 2, 8, MAX_MODULES] {
        for joints in JointArrangement::ALL {
            let parameters = SnakeParameters {
                modules,
                joints,
                ..SnakeParameters::default()
            };
            let dir = scratch(&format!("model_{modules}_{}", joints.name()));
            let path = dir.join("snake.xml");
            std::fs::write(&path, parameters.mjcf().unwrap()).unwrap();
            let model = Model::from_xml(&path).unwrap();
            let joints_n = 2 * modules;
            assert_eq!(model.nu(), joints_n, "{modules} {joints:?}");
            assert_eq!(model.njnt(), joints_n + 1, "hinges and the free joint");
            assert_eq!(model.nbody(), joints_n + 2, "links and the world");
            let mut data = Data::new(&model).unwrap();
            for _ in 0..500 {
                data.step().unwrap();
            }
            assert!(data.qpos().iter().all(|q| q.is_finite()));
        }
    }
}

/// The largest sideways (y) excursion of any link after the second joint is driven to 0.8 rad.
fn sideways_m(joints: JointArrangement) -> f64 {
    let parameters = SnakeParameters {
        joints,
        ..SnakeParameters::default()
    };
    let dir = scratch(&format!("model_bend_{}", joints.name()));
    let path = dir.join("snake.xml");
    std::fs::write(&path, parameters.mjcf().unwrap()).unwrap();
    let model = Model::from_xml(&path).unwrap();
    let mut data = Data::new(&model).unwrap();
    data.ctrl_mut()[1] = 0.8;
    for _ in 0..1000 {
        data.step().unwrap();
    }
    data.kinematics().unwrap();
    data.xpos().iter().map(|p| p[1].abs()).fold(0.0, f64::max)
}

#[test]
fn a_pitch_yaw_snake_bends_sideways_and_a_pitch_snake_stays_in_its_plane() {
    let (planar, bent) = (
        sideways_m(JointArrangement::Pitch),
        sideways_m(JointArrangement::PitchYaw),
    );
    assert!(
        planar < 1e-6,
        "pitch joints moved the tail sideways by {planar} m"
    );
    // the yawing joint swings the two links ahead of it out by 7 cm (its 0.52 N m cannot drag
    // the seven behind it against the floor's friction)
    assert!(bent > 0.05, "pitch-yaw links sideways by only {bent} m");
}

#[test]
fn bad_generator_arguments_are_one_line_errors_and_write_nothing() {
    let dir = scratch("model_bad");
    let out = dir.join("bad.xml");
    for (args, needle) in [
        (vec!["--modules", "0"], "--modules"),
        (vec!["--modules", "17"], "--modules"),
        (vec!["--joints", "roll"], "--joints"),
        (vec!["--link-mass-kg", "-1"], "--link-mass-kg"),
        (vec!["--friction", "nan"], "--friction"),
        (vec!["--timestep-ms", "0"], "--timestep-ms"),
        (vec!["--integrator", "leapfrog"], "--integrator"),
    ] {
        let mut all = vec!["model", "--out", out.to_str().unwrap()];
        all.extend_from_slice(&args);
        assert_one_line_error(&snakegait(&all), &[needle]);
        assert!(!out.exists(), "{args:?} wrote a file");
    }
}
