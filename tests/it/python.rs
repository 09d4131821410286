//! The Python package (README, "Python"): built with maturin into a virtualenv under `target/`,
//! its pytest suite (python/tests/) run, and a seeded random-action episode recorded through
//! Python replayed through the Rust `LearningEnv`.

use serde_json::Value;
use snakegait::experiment::config::ExperimentConfig;
use snakegait::experiment::EnvFactory;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The virtualenv's interpreter with the package built and installed (once per test process).
fn python() -> &'static Path {
    static PYTHON: OnceLock<PathBuf> = OnceLock::new();
    PYTHON.get_or_init(|| {
        let target = Path::new(env!("CARGO_MANIFEST_DIR")).join("target");
        let venv = target.join("python-venv");
        let python = venv.join("bin/python");
        let requirements = std::fs::read_to_string("python/requirements-test.txt").unwrap();
        let installed = venv.join("requirements-test.txt");
        if std::fs::read_to_string(&installed).ok().as_deref() != Some(&requirements) {
            run(Command::new("python3")
                .args(["-m", "venv", "--clear"])
                .arg(&venv));
            run(Command::new(&python).args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
                "-r",
                "python/requirements-test.txt",
            ]));
            std::fs::write(&installed, requirements).unwrap();
        }
        // Its own target folder: the extension builds with other features than the test build,
        // and cargo's lock on `target/release` is held while this test runs.
        run(Command::new(venv.join("bin/maturin"))
            .args(["develop", "--release", "--quiet"])
            .env("VIRTUAL_ENV", &venv)
            .env("CARGO_TARGET_DIR", target.join("python")));
        python
    })
}

fn run(command: &mut Command) {
    let output = command.output().expect("command starts");
    assert!(
        output.status.success(),
        "{command:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
}

#[test]
fn the_python_package_passes_its_test_suite() {
    let output = Command::new(python())
        .args([
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            "python/tests",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let summary = stdout.lines().last().unwrap_or_default();
    assert!(
        summary.contains(" passed") && !summary.contains("failed"),
        "{summary}"
    );
}

#[test]
fn a_seeded_python_episode_equals_the_same_actions_through_learning_env() {
    let out = std::env::temp_dir().join(format!(
        "snakegait-python-episode-{}.json",
        std::process::id()
    ));
    run(Command::new(python())
        .arg("python/tests/record_episode.py")
        .arg(&out));
    let record: Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let _ = std::fs::remove_file(&out);
    let mut settings: toml::Table = toml::Value::try_from(&record["settings"])
        .unwrap()
        .try_into()
        .unwrap();
    settings.insert("model".into(), "models/snake8.xml".into());
    let config = ExperimentConfig::of_environment(Path::new("replay"), None, settings).unwrap();
    let factory = EnvFactory::calibrated(&config, Path::new("replay")).unwrap();
    let mut env = factory.env(record["w"].as_f64().unwrap()).unwrap();
    let start = record["start"].as_u64().unwrap();
    assert!(start > 0, "the seed drew a lifted start");
    env.reset(u32::try_from(start).unwrap()).unwrap();
    let steps = record["steps"].as_array().unwrap();
    assert!(steps.len() > 10);
    for (k, python) in steps.iter().enumerate() {
        let step = env
            .step(usize::try_from(python["action"].as_u64().unwrap()).unwrap())
            .unwrap();
        assert_eq!(
            python["reward"].as_f64().unwrap(),
            step.reward_u,
            "slot {k}"
        );
        assert_eq!(
            python["power_w"].as_f64().unwrap(),
            step.slot.power_w,
            "slot {k}"
        );
        assert_eq!(
            python["fuzzy_state"].as_u64().unwrap() as usize,
            step.observation.state
        );
        assert_eq!(python["terminated"].as_bool().unwrap(), step.terminated);
        assert_eq!(python["truncated"].as_bool().unwrap(), step.truncated);
        let observation: Vec<f32> = python["observation"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() as f32)
            .collect();
        let expected: Vec<f32> = step
            .observation
            .continuous
            .iter()
            .map(|&x| x as f32)
            .collect();
        assert_eq!(observation, expected, "slot {k}");
    }
    assert!(
        steps.last().unwrap()["truncated"].as_bool().unwrap()
            || steps.last().unwrap()["terminated"].as_bool().unwrap()
    );
}
