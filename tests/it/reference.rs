//! `examples/pipe_agent`, the seat a reference learner (scripts/reference/sb3_dqn.py) takes in this
//! environment: what crosses the pipe is exactly what a learner inside `snakegait` sees.

use crate::common::{experiment, load_config, policy_return, Constant};
use snakegait::env::OBSERVATION_LEN;
use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Command, Stdio};

const CONFIG: &str = "experiments/smoke.toml";

/// `cargo test` builds the examples next to the test binaries' folder.
fn pipe_agent() -> PathBuf {
    let deps = std::env::current_exe().unwrap();
    deps.parent()
        .and_then(|d| d.parent())
        .unwrap()
        .join("examples/pipe_agent")
}

fn floats(fields: &[&str]) -> Vec<f64> {
    fields.iter().map(|f| f.parse().unwrap()).collect()
}

#[test]
fn a_constant_policy_over_the_pipe_sees_the_runners_episodes() {
    let (action, w, episodes) = (0usize, 0.5, 2);
    let mut child = Command::new(pipe_agent())
        .args([CONFIG, &w.to_string(), &episodes.to_string()])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("pipe_agent was built with the tests");
    let mut input = child.stdin.take().unwrap();
    let output = BufReader::new(child.stdout.take().unwrap());
    let (mut returns, mut rewards) = (Vec::new(), Vec::new());
    let mut expected_observation: Option<Vec<f64>> = Some(vec![0.0; OBSERVATION_LEN]);
    let mut episode_ended = false;
    for line in output.lines() {
        let line = line.unwrap();
        let fields: Vec<&str> = line.split_whitespace().collect();
        match fields[0] {
            "obs" => {
                let observation = floats(&fields[1..]);
                // The first observation of an episode is the robot at rest; every other is the
                // `next` of the step before.
                let expected = expected_observation.take().expect("obs follows a step");
                assert_eq!(observation, expected);
                writeln!(input, "{action}").unwrap();
            }
            "step" => {
                let values = floats(&fields[1..]);
                assert_eq!(values.len(), 3 + OBSERVATION_LEN);
                assert_eq!(values[1], 0.0, "the goal is not terminal by default");
                rewards.push(values[0]);
                episode_ended = values[2] == 1.0;
                expected_observation = Some(if episode_ended {
                    vec![0.0; OBSERVATION_LEN]
                } else {
                    values[3..].to_vec()
                });
            }
            "episode" => {
                assert!(
                    episode_ended,
                    "an episode record follows the episode's last step"
                );
                let (return_u, slots): (f64, usize) =
                    (fields[1].parse().unwrap(), fields[2].parse().unwrap());
                let mean = rewards.iter().sum::<f64>() / rewards.len() as f64;
                assert_eq!(slots, rewards.len());
                assert!((return_u - mean).abs() < 1e-12);
                returns.push(return_u);
                rewards.clear();
            }
            other => panic!("unknown message {other:?}"),
        }
    }
    assert!(child.wait().unwrap().success());
    assert_eq!(returns.len(), episodes);

    let config = load_config(CONFIG, &[]);
    let experiment = experiment(&config, CONFIG);
    let inside = policy_return(&experiment, &mut Constant(action), w, 1, 0);
    for r in returns {
        assert_eq!(r, inside, "the same constant policy inside snakegait");
    }
}

#[test]
fn bad_arguments_are_one_line_naming_the_file_or_flag() {
    let out = Command::new(pipe_agent())
        .args(["experiments/missing.toml", "0.5", "1"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("experiments/missing.toml"), "{err}");

    let out = Command::new(pipe_agent())
        .args([CONFIG, "0.5", "1", "--sett", "seeds=2"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("--sett seeds=2"), "{err}");

    // an action the config does not have (five actions: 0..5) ends the pipe with one line
    let mut child = Command::new(pipe_agent())
        .args([CONFIG, "0.5", "1"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert!(first.starts_with("obs"), "{first}");
    writeln!(child.stdin.take().unwrap(), "5").unwrap();
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("action: 5 (must be in 0..5)"), "{err}");
}
