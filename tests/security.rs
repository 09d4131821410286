//! Nothing escapes the output folder and one run holds a folder (README, "Long runs"): names
//! that would become paths, crafted results folders, planted symbolic links, simultaneous
//! starts, and outputs inside another run's partial folder, all through the binary.

mod common;

use common::{assert_one_line_error, scratch, snakegait};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The smoke config cut to one fast learner on the coarse 5 ms variant: these tests are about
/// files and processes.
fn config(dir: &Path, episodes: u32) -> String {
    let text = common::coarse_smoke(r#"["FI-SORL"]"#, episodes);
    let path = dir.join(format!("security_{episodes}.toml"));
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

/// Every path below `dir`, sorted, with each file's bytes.
fn tree(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(folder) = stack.pop() {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            let name = path.strip_prefix(dir).unwrap().display().to_string();
            if path.is_dir() && !path.is_symlink() {
                stack.push(path.clone());
                out.push((name, Vec::new()));
            } else {
                out.push((name, std::fs::read(&path).unwrap_or_default()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn names_that_would_become_paths_are_refused_before_anything_is_written() {
    let dir = scratch("names");
    let config = config(&dir, 24);
    let out = dir.join("deep").join("out");
    let scenario = |name: &str| {
        format!(r#"scenarios=[{{ name = "{name}", schedule = [{{ episode = 0, w = 0.5 }}] }}]"#)
    };
    for (assignment, needle) in [
        (scenario("../../../../ESCAPED"), "scenarios[0].name"),
        (scenario("a/b"), "scenarios[0].name"),
        (r#"name=".hidden""#.to_string(), "name"),
        (format!("name=\"{}\"", "x".repeat(65)), "name"),
    ] {
        let output = snakegait(&[
            "run",
            &config,
            "--quiet",
            "--set",
            &assignment,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_one_line_error(&output, &[needle, "A-Z a-z 0-9 . _ -"]);
    }
    assert_eq!(
        tree(&dir),
        tree(&dir)
            .into_iter()
            .filter(|(name, _)| name.starts_with("security_"))
            .collect::<Vec<_>>(),
        "nothing but the config was written"
    );
}

/// A finished results folder `dir/r` of the cut smoke config.
fn finished_run(dir: &Path) -> std::path::PathBuf {
    let config = config(dir, 24);
    let out = dir.join("r");
    let run = snakegait(&["run", &config, "--quiet", "--out", out.to_str().unwrap()]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    out
}

#[test]
fn report_refuses_crafted_names_and_planted_links_and_changes_nothing() {
    let dir = scratch("crafted");
    let out = finished_run(&dir);

    // A manifest naming a scenario "../../x": refused, nothing rewritten.
    let manifest_path = out.join("manifest.json");
    let manifest = std::fs::read_to_string(&manifest_path).unwrap();
    let crafted = manifest.replace("\"name\": \"to_0.9\"", "\"name\": \"../../x\"");
    assert_ne!(crafted, manifest, "the manifest names the scenario");
    std::fs::write(&manifest_path, &crafted).unwrap();
    let before = tree(&dir);
    let output = snakegait(&["report", out.to_str().unwrap()]);
    assert_one_line_error(&output, &["manifest.json", "../../x", "A-Z a-z 0-9 . _ -"]);
    assert_eq!(tree(&dir), before);
    std::fs::write(&manifest_path, &manifest).unwrap();

    // figures/ replaced by a link to a folder outside: refused, the outside untouched.
    let outside = dir.join("outside");
    std::fs::create_dir_all(&outside).unwrap();
    std::fs::remove_dir_all(out.join("figures")).unwrap();
    std::os::unix::fs::symlink(&outside, out.join("figures")).unwrap();
    let before = tree(&out);
    let output = snakegait(&["report", out.to_str().unwrap()]);
    assert_one_line_error(&output, &["symbolic link"]);
    assert!(std::fs::read_dir(&outside).unwrap().next().is_none());
    assert_eq!(tree(&out), before, "a refused report changes nothing");
}

#[test]
fn an_output_inside_a_partial_folder_is_refused() {
    let dir = scratch("inside-partial");
    let config = config(&dir, 24);
    for out in [
        dir.join(".r.partial").join("final"),
        dir.join(".r.partial").join("x").join("y"),
    ] {
        let output = snakegait(&["run", &config, "--quiet", "--out", out.to_str().unwrap()]);
        assert_one_line_error(&output, &["inside a snakegait partial folder"]);
        assert!(!out.exists());
    }
}

#[test]
fn of_fifty_simultaneous_starts_exactly_one_runs() {
    let dir = scratch("fifty");
    let config = config(&dir, 2000);
    let out = dir.join("r");
    let children: Vec<_> = (0..50)
        .map(|_| {
            Command::new(env!("CARGO_BIN_EXE_snakegait"))
                .args(["run", &config, "--quiet", "--threads", "1", "--out"])
                .arg(&out)
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    // The winner runs 2000 episodes (minutes); every other start ends at the lock at once.
    let mut children: Vec<Option<std::process::Child>> = children.into_iter().map(Some).collect();
    let started = Instant::now();
    let mut refused = 0;
    while refused < 49 && started.elapsed() < Duration::from_secs(120) {
        for slot in children.iter_mut() {
            let Some(child) = slot else { continue };
            if let Some(status) = child.try_wait().unwrap() {
                let mut stderr = String::new();
                std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut stderr).unwrap();
                assert!(!status.success(), "a second run got past the lock");
                assert!(
                    stderr.contains("another snakegait run (PID")
                        && stderr.trim_end().lines().count() == 1,
                    "{stderr}"
                );
                refused += 1;
                *slot = None;
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut running: Vec<std::process::Child> = children.into_iter().flatten().collect();
    assert!(running.iter_mut().all(|c| c.try_wait().unwrap().is_none()));
    assert_eq!((running.len(), refused), (1, 49));
    for mut child in running {
        child.kill().unwrap();
        child.wait().unwrap();
    }
}

#[test]
fn every_size_is_bounded_before_any_simulation() {
    let dir = scratch("sizes");
    let config = config(&dir, 24);
    let out = dir.join("r");
    for (assignment, needles) in [
        ("seeds=1000000", &["seeds = 1000000", "at most 1000"][..]),
        (
            "ppo.n_steps=1000000000000",
            &["ppo.n_steps", "at most 1000000"],
        ),
        (
            "dqn.buffer_size=1000000000",
            &["dqn.buffer_size", "at most 1000000"],
        ),
        (
            "report.bootstrap_resamples=4294967295",
            &["report.bootstrap_resamples", "1..=1000000"],
        ),
        ("env.control_dt_s=1e9", &["env.control_dt_s", "at most 1 s"]),
        (
            "env.control_steps_per_slot=1000000000",
            &["env.control_steps_per_slot", "at most 1000"],
        ),
        (
            "physics.timestep_s=1e-9",
            &["physics.timestep_s", "between"],
        ),
        ("episodes=1000000", &["episodes", "episode records"]),
    ] {
        let started = Instant::now();
        let output = snakegait(&[
            "run",
            &config,
            "--quiet",
            "--set",
            "seeds=50",
            "--set",
            assignment,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_one_line_error(&output, needles);
        assert!(
            started.elapsed() < Duration::from_secs(30),
            "{assignment} took {:?}",
            started.elapsed()
        );
        assert!(!out.exists(), "{assignment} wrote {}", out.display());
    }
}

#[test]
fn report_refuses_a_manifest_whose_settings_are_out_of_range() {
    let dir = scratch("settings");
    let out = finished_run(&dir);
    let manifest_path = out.join("manifest.json");
    let manifest = std::fs::read_to_string(&manifest_path).unwrap();
    for (from, to, needle) in [
        (
            "\"steady_window\": 10",
            "\"steady_window\": 0",
            "report.steady_window",
        ),
        (
            "\"bootstrap_resamples\": 10000",
            "\"bootstrap_resamples\": 4294967295",
            "report.bootstrap_resamples",
        ),
    ] {
        assert!(manifest.contains(from), "{from}");
        std::fs::write(&manifest_path, manifest.replace(from, to)).unwrap();
        let before = tree(&out);
        let output = snakegait(&["report", out.to_str().unwrap()]);
        assert_one_line_error(&output, &["manifest.json", needle]);
        assert_eq!(tree(&out), before, "a refused report changes nothing");
    }
}

#[test]
fn the_minor_inputs_get_one_line_naming_the_key() {
    let dir = scratch("minor");
    let config = config(&dir, 24);
    let out = dir.join("r");
    let fifo = dir.join("model.fifo");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let fifo_model = format!("model=\"{}\"", fifo.display());
    for (assignment, needles) in [
        (
            "episodes=21\nfoo=3",
            &["--set episodes=21", "more than one line"][..],
        ),
        (
            "dqn.buffer_size=0",
            &["--set dqn.buffer_size=0", "dqn.buffer_size = 0"],
        ),
        (fifo_model.as_str(), &["model", "is not a regular file"]),
    ] {
        let output = snakegait(&[
            "run",
            &config,
            "--quiet",
            "--set",
            assignment,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_one_line_error(&output, needles);
        assert!(!out.exists());
    }
    // A partial [fuzzy] section keeps the defaults of the keys it leaves out.
    let partial = snakegait::experiment::config::ExperimentConfig::load(
        Path::new(&config),
        &["fuzzy.low=[0.1, 0.45]".to_string()],
    )
    .unwrap();
    let defaults = snakegait::fuzzy::FuzzyConfig::default();
    assert_eq!(partial.fuzzy.low, [0.1, 0.45]);
    assert_eq!(
        (partial.fuzzy.medium, partial.fuzzy.high),
        (defaults.medium, defaults.high)
    );
}

#[test]
fn a_results_folder_with_a_users_file_is_refused_and_kept() {
    let dir = scratch("foreign");
    let out = finished_run(&dir);
    std::fs::write(out.join("my_notes.txt"), "mine").unwrap();
    std::fs::write(out.join("figures").join("sketch.pdf"), "mine too").unwrap();
    let before = tree(&dir);
    let config = config(&dir, 24);
    let output = snakegait(&["run", &config, "--quiet", "--out", out.to_str().unwrap()]);
    assert_one_line_error(
        &output,
        &[
            "2 file(s) snakegait did not write",
            "figures/sketch.pdf",
            "my_notes.txt",
        ],
    );
    assert_eq!(tree(&dir), before, "nothing was touched");
}

#[test]
fn a_start_that_fails_after_taking_the_folder_leaves_nothing_behind() {
    let dir = scratch("late-failure");
    // A model the config accepts but the snake cannot use: preparation fails after the lock.
    let model = dir.join("no_snake.xml");
    std::fs::write(
        &model,
        r#"<mujoco><worldbody><body><freejoint/><geom type="box" size=".05 .05 .05"/></body></worldbody></mujoco>"#,
    )
    .unwrap();
    let config = config(&dir, 24);
    let out = dir.join("r");
    let output = snakegait(&[
        "run",
        &config,
        "--quiet",
        "--set",
        &format!("model=\"{}\"", model.display()),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_one_line_error(&output, &["no_snake.xml"]);
    let mut left: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(left, ["no_snake.xml", "security_24.toml"]);
}
