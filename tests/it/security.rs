//! Nothing escapes the output folder and one run holds a folder (README, "Long runs"): names
//! that would become paths, crafted results folders, planted symbolic links, simultaneous
//! starts, and outputs inside another run's partial folder, all through the binary.

use crate::common::{assert_one_line_error, assert_success, scratch, snakegait};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The smoke config cut to one fast learner on the coarse 5 ms variant: these tests are about
/// files and processes.
fn config(dir: &Path, episodes: u32) -> String {
    let text = crate::common::coarse_smoke(r#"["FI-SORL"]"#, episodes);
    let path = dir.join(format!("security_{episodes}.toml"));
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

/// A named pipe at `path` (a reader of it would block until a writer comes).
fn mkfifo(path: &Path) {
    assert!(Command::new("mkfifo").arg(path).status().unwrap().success());
}

/// Every path below `dir`, sorted, with each file's bytes.
fn tree(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(folder) = stack.pop() {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            let name = path.strip_prefix(dir).unwrap().display().to_string();
            let kind = std::fs::symlink_metadata(&path).unwrap().file_type();
            if kind.is_dir() {
                stack.push(path.clone());
                out.push((name, Vec::new()));
            } else if kind.is_file() {
                out.push((name, std::fs::read(&path).unwrap()));
            } else {
                // a FIFO would block a read; a link is compared by its target
                let target = std::fs::read_link(&path).unwrap_or_default();
                out.push((name, target.display().to_string().into_bytes()));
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
    assert_success(&run);
    out
}

/// A run of `config` into `out`, spawned, returned once it has claimed its partial folder
/// (`run.json` written) and before it computes anything.
fn claimed_run(config: &str, out: &Path) -> std::process::Child {
    let run = Command::new(env!("CARGO_BIN_EXE_snakegait"))
        .args(["run", config, "--quiet", "--out", out.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let name = out.file_name().unwrap().to_string_lossy();
    let identity = out
        .with_file_name(format!(".{name}.partial"))
        .join("run.json");
    let started = Instant::now();
    while !identity.exists() {
        assert!(started.elapsed() < Duration::from_secs(60), "never started");
        std::thread::sleep(Duration::from_millis(2));
    }
    run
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
    std::fs::remove_file(out.join("figures")).unwrap();

    // A FIFO where a record file belongs would block a reader forever: refused at once.
    let episodes = out.join("episodes.parquet");
    std::fs::rename(&episodes, dir.join("episodes.parquet")).unwrap();
    mkfifo(&episodes);
    let started = Instant::now();
    assert_report_refused(&out, &["episodes.parquet", "is not a regular file"]);
    assert!(started.elapsed() < Duration::from_secs(30));
}

/// `report` of `out` fails with one line naming every needle, and `out` is unchanged.
fn assert_report_refused(out: &Path, needles: &[&str]) {
    let before = tree(out);
    let output = snakegait(&["report", out.to_str().unwrap()]);
    assert_one_line_error(&output, needles);
    assert_eq!(tree(out), before, "a refused report changes nothing");
}

#[test]
fn a_record_holding_nan_is_refused_naming_file_column_and_row() {
    use polars::prelude::{ChunkSet, IntoColumn, ParquetReader, ParquetWriter, SerReader};
    let dir = scratch("nan-record");
    let out = finished_run(&dir);
    let path = out.join("episodes.parquet");
    let mut frame = ParquetReader::new(std::fs::File::open(&path).unwrap())
        .finish()
        .unwrap();
    let power = frame.column("power_w").unwrap().f64().unwrap().clone();
    let poisoned = power.scatter_single([3], Some(f64::NAN)).unwrap();
    frame.with_column(poisoned.into_column()).unwrap();
    ParquetWriter::new(std::fs::File::create(&path).unwrap())
        .finish(&mut frame)
        .unwrap();
    // before: plotters panicked inside a figure (exit 101)
    assert_report_refused(&out, &["episodes.parquet", "power_w", "NaN", "row 3"]);
}

#[test]
fn report_waits_for_no_run_it_refuses_a_locked_folder_and_changes_nothing() {
    let dir = scratch("report-lock");
    let out = finished_run(&dir);
    // a finished run leaves no partial folder, and neither does a report
    let partial = dir.join(".r.partial");
    assert!(!partial.exists());
    assert_success(&snakegait(&["report", out.to_str().unwrap()]));
    assert!(
        !partial.exists(),
        "report removes the partial folder it made for the lock"
    );
    // a run holding the lock (as `Partial::open` takes it): report and optimum refuse, at once
    std::fs::create_dir(&partial).unwrap();
    let lock = std::fs::File::create(partial.join("lock")).unwrap();
    lock.try_lock().unwrap();
    std::fs::write(partial.join("lock"), "4242\n").unwrap();
    let before = tree(&dir);
    for command in ["report", "optimum"] {
        let output = snakegait(&[command, out.to_str().unwrap()]);
        assert_one_line_error(&output, &[".r.partial", "PID 4242", "is writing here"]);
        assert_eq!(
            tree(&dir),
            before,
            "{command} under a run's lock changes nothing"
        );
    }
    drop(lock);
    assert_success(&snakegait(&["report", out.to_str().unwrap()]));
    assert!(
        partial.join("lock").exists(),
        "a partial folder report did not make is kept"
    );
}

/// A victim outside the results folder: a folder with a file, and a file.
fn victims(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let folder = dir.join("victim_folder");
    std::fs::create_dir_all(&folder).unwrap();
    std::fs::write(folder.join("precious.txt"), "keep me").unwrap();
    let file = dir.join("victim.txt");
    std::fs::write(&file, "keep me too").unwrap();
    (folder, file)
}

#[test]
fn links_planted_in_tool_owned_names_are_refused_and_never_followed() {
    let dir = scratch("planted");
    let config = config(&dir, 24);
    let (victim_folder, victim_file) = victims(&dir);
    let out = dir.join("r");
    let run = |extra: &[&str]| {
        let mut args = vec!["run", &config, "--quiet", "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        snakegait(&args)
    };

    // the partial folder planted as a link to another folder: refused, the folder kept
    let partial = dir.join(".r.partial");
    std::os::unix::fs::symlink(&victim_folder, &partial).unwrap();
    let before = tree(&dir);
    assert_one_line_error(&run(&[]), &[".r.partial", "not a folder snakegait made"]);
    assert_eq!(tree(&dir), before);
    std::fs::remove_file(&partial).unwrap();

    // its lock planted as a link to a file: refused, the file not truncated
    std::fs::create_dir(&partial).unwrap();
    std::os::unix::fs::symlink(&victim_file, partial.join("lock")).unwrap();
    let before = tree(&dir);
    assert_one_line_error(&run(&["--resume"]), &["lock", "not a file snakegait made"]);
    assert_eq!(tree(&dir), before);
    std::fs::remove_dir_all(&partial).unwrap();

    // a finished folder whose record file is a link: report refuses to replace it, and the
    // file the link names keeps its bytes
    let second = dir.join("second");
    std::fs::create_dir(&second).unwrap();
    let finished = finished_run(&second);
    let table = finished.join("table4.csv");
    std::fs::remove_file(&table).unwrap();
    std::os::unix::fs::symlink(&victim_file, &table).unwrap();
    let before = tree(&dir);
    let output = snakegait(&["report", finished.to_str().unwrap()]);
    assert_one_line_error(&output, &["table4.csv", "symbolic link"]);
    assert_eq!(tree(&dir), before);
    assert_eq!(
        std::fs::read_to_string(&victim_file).unwrap(),
        "keep me too"
    );
}

/// Every name the tool owns in a partial folder and a results folder, planted as a link to a
/// victim before a run: the run refuses, naming it, and writes nothing through it.
#[test]
fn a_link_at_any_tool_owned_name_is_refused_and_never_written_through() {
    let dir = scratch("planted-everywhere");
    let config = config(&dir, 24);
    let (victim_folder, victim_file) = victims(&dir);
    let victims_before = (tree(&victim_folder), std::fs::read(&victim_file).unwrap());
    let out = finished_run(&dir);
    let partial = dir.join(".r.partial");
    let run = |extra: &[&str]| {
        let mut args = vec!["run", &config, "--quiet", "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        snakegait(&args)
    };
    let partial_names = [
        "run.json",
        "tasks",
        "final",
        "final.old",
        "oracle.parquet",
        "optimum.parquet",
        "optimum_poses.parquet",
        "info.json",
    ];
    for name in partial_names {
        std::fs::create_dir_all(&partial).unwrap();
        let folder = matches!(name, "tasks" | "final" | "final.old");
        let target = if folder { &victim_folder } else { &victim_file };
        std::os::unix::fs::symlink(target, partial.join(name)).unwrap();
        assert_one_line_error(&run(&[]), &[".r.partial", name]);
        std::fs::remove_dir_all(&partial).unwrap();
    }
    for name in [
        "table4.csv",
        "episodes.parquet",
        "manifest.json",
        "figures/front.svg",
    ] {
        let path = out.join(name);
        let kept = path.with_extension("kept");
        std::fs::rename(&path, &kept).unwrap();
        std::os::unix::fs::symlink(&victim_file, &path).unwrap();
        let output = run(&[]);
        assert!(!output.status.success(), "{name}: accepted");
        assert!(!String::from_utf8_lossy(&output.stderr).contains("panicked"));
        std::fs::remove_file(&path).unwrap();
        std::fs::rename(&kept, &path).unwrap();
    }
    assert_eq!(
        (tree(&victim_folder), std::fs::read(&victim_file).unwrap()),
        victims_before,
        "a victim changed"
    );
    assert_success(&run(&[]));
}

#[test]
fn rollout_refuses_to_replace_a_pipe_or_a_link() {
    let dir = scratch("rollout-out");
    let (_, victim_file) = victims(&dir);
    let fifo = dir.join("pipe.csv");
    mkfifo(&fifo);
    let link = dir.join("link.csv");
    std::os::unix::fs::symlink(&victim_file, &link).unwrap();
    for target in [&fifo, &link] {
        let before = tree(&dir);
        let output = snakegait(&[
            "rollout",
            "--freq-deg",
            "12",
            "--slots",
            "1",
            "--out",
            target.to_str().unwrap(),
        ]);
        assert_one_line_error(&output, &["not a regular file"]);
        assert_eq!(tree(&dir), before, "{}", target.display());
    }
}

#[test]
fn a_closed_pipe_ends_quietly_and_a_full_device_is_one_line() {
    use std::io::{BufRead, BufReader};
    // `snakegait info | head -1`, `rollout | head -1`: the reader goes after one line
    // (info's few lines fit the pipe's buffer, so it may finish first; rollout's 300 rows,
    // 110 kB, do not, so it meets the closed pipe)
    for (args, statuses) in [
        (vec!["info"], &[0, 141][..]),
        (
            vec!["rollout", "--freq-deg", "12", "--slots", "300"],
            &[141][..],
        ),
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_snakegait"))
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut first = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut first)
            .unwrap();
        assert!(!first.is_empty());
        let output = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        // a closed pipe before the end: the shell's SIGPIPE status, and nothing said
        let status = output.status.code().unwrap();
        assert!(statuses.contains(&status), "{args:?}: {status} {stderr}");
        assert!(stderr.is_empty(), "{args:?}: {stderr}");
    }
    // `info > /dev/full`: one line naming the output and the cause
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_snakegait"))
        .arg("info")
        .stdout(full)
        .output()
        .unwrap();
    assert_one_line_error(&output, &["standard output", "No space left on device"]);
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
        // each bound holds, the start-up estimate does not: 50 seeds x 2 scenarios x 100,000
        // episodes x 100,000 slots x 10 x 10 physics steps
        (
            "env.max_slots=100000\nepisodes=100000",
            &[
                "env.max_slots",
                "physics steps",
                "core-hours",
                "at most 1e12",
            ],
        ),
    ] {
        let started = Instant::now();
        let mut args = vec!["run", &config, "--quiet", "--set", "seeds=50"];
        for one in assignment.split('\n') {
            args.extend(["--set", one]);
        }
        args.extend(["--out", out.to_str().unwrap()]);
        let output = snakegait(&args);
        assert_one_line_error(&output, needles);
        assert!(
            started.elapsed() < Duration::from_secs(30),
            "{assignment} took {:?}",
            started.elapsed()
        );
        assert!(!out.exists(), "{assignment} wrote {}", out.display());
    }
    // the other commands too (before: allocated 32 TB, or ran until killed)
    let csv = dir.join("rollout.csv");
    for (args, needles) in [
        (
            &["bench", "--steps", "1000000000000000"][..],
            &["--steps: 1000000000000000", "must be in 1..=100000000"][..],
        ),
        (
            &[
                "bench",
                "--agents",
                &config,
                "--agent-episodes",
                "1000000000",
            ],
            &["--agent-episodes: 1000000000", "1..=10000"],
        ),
        (
            &[
                "rollout",
                "--freq-deg",
                "12",
                "--slots",
                "1000000000",
                "--out",
                csv.to_str().unwrap(),
            ],
            &["--slots: 1000000000", "1..=100000"],
        ),
    ] {
        let started = Instant::now();
        assert_one_line_error(&snakegait(args), needles);
        assert!(started.elapsed() < Duration::from_secs(30), "{args:?}");
        assert!(!csv.exists());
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
        // found by the manifest property test: Fig. 2's ticks never ended, its period divided
        // by zero
        (
            "\"amp_male_deg\": 30.0",
            "\"amp_male_deg\": 1e308",
            "gait.amp_male_deg",
        ),
        (
            "\"control_dt_s\": 0.05",
            "\"control_dt_s\": 1e308",
            "control_dt_s",
        ),
        ("\"episodes\": 24", "\"episodes\": 0", "episodes"),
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
    // a path with a newline in it: escaped, so the error stays one line
    let odd = dir.join("two\nlines.xml");
    let output = snakegait(&["info", "--model", odd.to_str().unwrap()]);
    assert_one_line_error(&output, &["two\\nlines.xml", "model file not found"]);
    let fifo = dir.join("model.fifo");
    mkfifo(&fifo);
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
        // an array where a section belongs: before, ignored (empty) or read positionally
        (
            "tabular=[]",
            &[
                "--set tabular=[]",
                "tabular: expected a table",
                "found array",
            ],
        ),
        ("env=[]", &["--set env=[]", "env: expected a table"]),
        (
            "tabular=[0.5]",
            &["--set tabular=[0.5]", "tabular: expected a table"],
        ),
        (
            r#"scenarios=[[0.5]]"#,
            &["scenarios[0]: expected a table", "found array"],
        ),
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
    // The same in the file itself names the file and the key.
    let text = "gait = []\n".to_string() + &std::fs::read_to_string(&config).unwrap();
    let file = dir.join("array_section.toml");
    std::fs::write(&file, text).unwrap();
    let output = snakegait(&[
        "run",
        file.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_one_line_error(&output, &["array_section.toml", "gait: expected a table"]);
    assert!(!out.exists());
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
fn a_folder_under_a_results_name_and_a_dangling_out_link_are_refused_at_once() {
    let dir = scratch("result-names");
    let out = finished_run(&dir);
    // a folder named like a record file holds the user's files, not ours
    std::fs::remove_file(out.join("episodes.csv")).unwrap();
    std::fs::create_dir(out.join("episodes.csv")).unwrap();
    std::fs::write(out.join("episodes.csv").join("precious.txt"), "mine").unwrap();
    let before = tree(&dir);
    let config = config(&dir, 24);
    let output = snakegait(&["run", &config, "--quiet", "--out", out.to_str().unwrap()]);
    assert_one_line_error(&output, &["episodes.csv (not a regular file)"]);
    assert_eq!(tree(&dir), before, "nothing was touched");
    // --out a dangling link: refused before any simulation (it failed after the whole run)
    let link = dir.join("dangling");
    std::os::unix::fs::symlink(dir.join("nowhere"), &link).unwrap();
    let output = snakegait(&["run", &config, "--quiet", "--out", link.to_str().unwrap()]);
    assert_one_line_error(&output, &["dangling", "symbolic link"]);
    assert!(!dir.join("nowhere").exists() && !dir.join(".dangling.partial").exists());
}

#[test]
fn a_partial_folder_holding_a_users_file_is_refused_and_kept() {
    let dir = scratch("foreign-partial");
    let config = config(&dir, 24);
    let out = dir.join("r");
    let partial = dir.join(".r.partial");
    for (planted, named) in [
        ("notes.txt", "notes.txt"),
        (
            "tasks/FI-SORL_seed0_group0/precious.txt",
            "tasks/FI-SORL_seed0_group0/precious.txt",
        ),
        ("final/analysis/plot.py", "final/analysis"),
    ] {
        let path = partial.join(planted);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, "mine").unwrap();
        // everything but the lock file (the tool's own name, taken before the check) is kept
        let kept = || {
            let mut files = tree(&dir);
            files.retain(|(name, _)| name != ".r.partial/lock");
            files
        };
        let before = kept();
        let output = snakegait(&["run", &config, "--quiet", "--out", out.to_str().unwrap()]);
        assert_one_line_error(&output, &[".r.partial", "did not write", named]);
        assert_eq!(kept(), before, "{planted}: nothing was touched");
        std::fs::remove_dir_all(&partial).unwrap();
    }
}

#[test]
fn files_a_user_adds_during_a_run_are_kept_and_the_new_results_wait_in_the_partial_folder() {
    let dir = scratch("added-during");
    let out = finished_run(&dir);
    let config = config(&dir, 48);
    let partial = dir.join(".r.partial");
    // the run has claimed its partial folder (and checked the results folder) before it
    // computes anything: add a file now
    let run = claimed_run(&config, &out);
    std::fs::create_dir(out.join("analysis")).unwrap();
    std::fs::write(out.join("analysis").join("plot.py"), "mine").unwrap();
    let before = tree(&out);
    let output = run.wait_with_output().unwrap();
    assert_one_line_error(
        &output,
        &[
            "analysis",
            "added during the run",
            "new results are in",
            ".r.partial/final",
        ],
    );
    assert_eq!(tree(&out), before, "the folder is as the user left it");
    let staged = partial.join("final");
    assert!(staged.join("manifest.json").is_file() && staged.join("table4.csv").is_file());
}

/// The case the property test below found: a link planted at `tasks` once the run has started
/// (before its first task finishes) had the tasks written into the folder it names.
#[test]
fn a_link_planted_at_tasks_while_a_run_proceeds_is_refused_and_never_written_through() {
    let dir = scratch("tasks-link-during");
    let config = config(&dir, 24);
    let (victim_folder, _) = victims(&dir);
    let before = tree(&victim_folder);
    let out = dir.join("r");
    let partial = dir.join(".r.partial");
    let run = claimed_run(&config, &out);
    assert!(!partial.join("tasks").exists(), "a task finished already");
    std::os::unix::fs::symlink(&victim_folder, partial.join("tasks")).unwrap();
    let output = run.wait_with_output().unwrap();
    assert_one_line_error(&output, &["tasks", "not a folder snakegait made"]);
    assert!(
        tree(&victim_folder) == before,
        "tasks were written into the victim"
    );
    assert!(!out.exists());
}

#[test]
fn a_shard_takes_only_a_folder_holding_its_own_run_json() {
    let dir = scratch("shard-out");
    let config = config(&dir, 24);
    let out = dir.join("shard");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("precious.txt"), "mine").unwrap();
    let shard = |index: &str| {
        snakegait(&[
            "run",
            &config,
            "--quiet",
            "--shard",
            index,
            "--out",
            out.to_str().unwrap(),
        ])
    };
    // any file named run.json made it a shard folder, and the rest was deleted
    std::fs::write(out.join("run.json"), "{}").unwrap();
    let before = tree(&dir);
    assert_one_line_error(
        &shard("0/2"),
        &["shard", "not a snakegait shard's partial folder"],
    );
    assert_eq!(tree(&dir), before);
    // another shard's folder, or another run's
    std::fs::remove_dir_all(&out).unwrap();
    assert_success(&shard("1/2"));
    let before = tree(&dir);
    assert_one_line_error(&shard("0/2"), &["holds shard 1/2 of a run, not shard 0/2"]);
    assert_eq!(tree(&dir), before);
    let output = snakegait(&[
        "run",
        &config,
        "--quiet",
        "--shard",
        "1/2",
        "--set",
        "tabular.alpha=0.2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_one_line_error(&output, &["another run", "config.tabular.alpha"]);
    assert_eq!(tree(&dir), before);
    // its own folder: taken again
    assert_success(&shard("1/2"));
}

#[test]
fn an_edited_include_is_another_model_and_a_pipe_include_is_refused_at_once() {
    let dir = scratch("include");
    let shipped = std::fs::read_to_string("models/snake8.xml").unwrap();
    let size = r#"<size njmax="200" nconmax="100"/>"#;
    assert!(shipped.contains(size), "the shipped model sets its sizes");
    let model = dir.join("snake.xml");
    std::fs::write(
        &model,
        shipped.replace(size, r#"<include file="size.xml"/>"#),
    )
    .unwrap();
    let include = dir.join("size.xml");
    std::fs::write(&include, format!("<mujoco>{size}</mujoco>")).unwrap();
    let config = config(&dir, 24);
    let out = dir.join("r");
    let model_set = format!("model=\"{}\"", model.display());
    let run = |extra: &[&str]| {
        let mut args = vec!["run", &config, "--quiet", "--set", &model_set, "--out"];
        args.push(out.to_str().unwrap());
        args.extend_from_slice(extra);
        snakegait(&args)
    };
    assert_success(&run(&[]));
    // the model file is byte for byte the same; what it includes is not
    std::fs::write(
        &include,
        format!("<mujoco>{}</mujoco>", size.replace("100", "90")),
    )
    .unwrap();
    let before = tree(&dir);
    assert_one_line_error(&run(&["--resume"]), &["model_compiled_fnv1a"]);
    assert_one_line_error(
        &snakegait(&["optimum", out.to_str().unwrap()]),
        &["model_compiled_fnv1a", "includes changed"],
    );
    assert_eq!(tree(&dir), before, "refused, nothing written");
    // an included FIFO blocked MuJoCo's parser (and `info` and `run` with it)
    std::fs::remove_file(&include).unwrap();
    mkfifo(&include);
    let started = Instant::now();
    let output = snakegait(&["info", "--model", model.to_str().unwrap()]);
    assert_one_line_error(&output, &["snake.xml", "size.xml", "not a regular file"]);
    assert!(started.elapsed() < Duration::from_secs(30));
}

#[test]
fn records_that_contradict_the_manifest_are_refused_naming_file_and_row() {
    use polars::prelude::{ChunkSet, IntoColumn, ParquetReader, ParquetWriter, SerReader};
    let dir = scratch("contradicting");
    let out = finished_run(&dir);
    let read = |name: &str| {
        ParquetReader::new(std::fs::File::open(out.join(name)).unwrap())
            .finish()
            .unwrap()
    };
    let write = |name: &str, frame: &mut polars::prelude::DataFrame| {
        ParquetWriter::new(std::fs::File::create(out.join(name)).unwrap())
            .finish(frame)
            .unwrap();
    };
    let (episodes, greedy) = (read("episodes.parquet"), read("greedy.parquet"));
    // no rows at all
    write("episodes.parquet", &mut episodes.head(Some(0)));
    assert_report_refused(&out, &["episodes.parquet", "holds 0 rows", "make 96"]);
    // a row twice
    let mut doubled = episodes
        .head(Some(1))
        .vstack(&episodes.head(Some(episodes.height() - 1)))
        .unwrap();
    write("episodes.parquet", &mut doubled);
    assert_report_refused(&out, &["episodes.parquet", "row 1", "appears twice"]);
    // a seed the run does not have
    let seeds = episodes.column("seed").unwrap().i64().unwrap().clone();
    let mut seeded = episodes.clone();
    seeded
        .with_column(seeds.scatter_single([5], Some(999)).unwrap().into_column())
        .unwrap();
    write("episodes.parquet", &mut seeded);
    assert_report_refused(
        &out,
        &["episodes.parquet", "row 5", "seed 999", "2 seed(s)"],
    );
    write("episodes.parquet", &mut episodes.clone());
    // an evaluation at a weight no run can have
    let weights = greedy.column("weight").unwrap().f64().unwrap().clone();
    let mut heavy = greedy.clone();
    heavy
        .with_column(
            weights
                .scatter_single([2], Some(5.0))
                .unwrap()
                .into_column(),
        )
        .unwrap();
    write("greedy.parquet", &mut heavy);
    assert_report_refused(
        &out,
        &["greedy.parquet", "row 2", "weight 5 is not in [0, 1]"],
    );
    write("greedy.parquet", &mut greedy.clone());
    // a manifest claiming many more episodes than the records hold
    let path = out.join("manifest.json");
    let manifest = std::fs::read_to_string(&path).unwrap();
    let claimed = manifest.replace("\"episodes\": 24", "\"episodes\": 1000000");
    assert_ne!(claimed, manifest);
    std::fs::write(&path, claimed).unwrap();
    assert_report_refused(&out, &["episodes.parquet", "make 4000000"]);
    std::fs::write(&path, manifest).unwrap();
    assert_success(&snakegait(&["report", out.to_str().unwrap()]));
}

#[test]
fn merge_waits_for_no_run_of_its_inputs() {
    let dir = scratch("merge-lock");
    let out = finished_run(&dir);
    let partial = dir.join(".r.partial");
    std::fs::create_dir(&partial).unwrap();
    let lock = std::fs::File::create(partial.join("lock")).unwrap();
    lock.try_lock().unwrap();
    std::fs::write(partial.join("lock"), "4343\n").unwrap();
    let merged = dir.join("merged");
    let before = tree(&dir);
    let output = snakegait(&["merge", merged.to_str().unwrap(), out.to_str().unwrap()]);
    assert_one_line_error(&output, &[".r.partial", "PID 4343", "is writing here"]);
    assert_eq!(tree(&dir), before, "a refused merge writes nothing");
    drop(lock);
    assert_success(&snakegait(&[
        "merge",
        merged.to_str().unwrap(),
        out.to_str().unwrap(),
    ]));
    assert!(!dir.join(".merged.partial").exists());
}

/// A `report` looping beside runs of the same folder: with the lock, every table it leaves was
/// derived from the records beside it (before: 11 of 20 runs left tables of the previous
/// records, and 1 in 38 lost the old results).
#[test]
fn report_racing_runs_always_leaves_tables_that_match_their_records() {
    let dir = scratch("race");
    let out = finished_run(&dir);
    let config = config(&dir, 24);
    for attempt in 0..4 {
        let seed = format!("experiment_seed={}", attempt + 10);
        let mut run = Command::new(env!("CARGO_BIN_EXE_snakegait"))
            .args([
                "run",
                &config,
                "--quiet",
                "--set",
                &seed,
                "--out",
                out.to_str().unwrap(),
            ])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let started = Instant::now();
        let mut reports = 0;
        while run.try_wait().unwrap().is_none() {
            assert!(
                started.elapsed() < Duration::from_secs(120),
                "the run never ended"
            );
            let output = snakegait(&["report", out.to_str().unwrap()]);
            let stderr = String::from_utf8_lossy(&output.stderr);
            assert!(
                output.status.success() || stderr.contains("is writing here"),
                "attempt {attempt}: {stderr}"
            );
            reports += 1;
        }
        let finished = run.wait_with_output().unwrap();
        assert!(
            finished.status.success(),
            "attempt {attempt}: {}",
            String::from_utf8_lossy(&finished.stderr)
        );
        assert!(reports > 0);
        // the tables beside the records are the ones the records give
        let copy = dir.join("copy");
        let _ = std::fs::remove_dir_all(&copy);
        assert!(Command::new("cp")
            .arg("-r")
            .arg(&out)
            .arg(&copy)
            .status()
            .unwrap()
            .success());
        assert_success(&snakegait(&["report", copy.to_str().unwrap()]));
        assert_eq!(tree(&copy), tree(&out), "attempt {attempt}");
        std::fs::remove_dir_all(&copy).unwrap();
    }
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

/// Property-based tests (README, "Testing"): thousands of random and mutated configs, `--set`
/// overrides and manifests, each of which must be accepted or refused with one line naming the
/// file and the key, never a panic, an abort or a hang. The seed is fixed so that CI is
/// reproducible; proptest shrinks any failure to a minimal input.
mod properties {
    use super::*;
    use proptest::prelude::*;
    use proptest::test_runner::{Config, RngSeed};
    use snakegait::experiment::config::ExperimentConfig;

    fn runner_config(cases: u32) -> Config {
        Config {
            cases,
            rng_seed: RngSeed::Fixed(0x5EED_0017),
            failure_persistence: None,
            ..Config::default()
        }
    }

    /// Every key of the README's key table, a few indexed ones and some that do not exist.
    const KEYS: &[&str] = &[
        "name",
        "model",
        "seeds",
        "episodes",
        "methods",
        "experiment_seed",
        "velocity",
        "velocity_point",
        "output_dir",
        "scenarios",
        "scenarios[0].name",
        "scenarios.0.name",
        "env.control_dt_s",
        "env.control_steps_per_slot",
        "env.goal_distance_m",
        "env.max_slots",
        "env",
        "physics.timestep_s",
        "physics.integrator",
        "calibration.slots",
        "calibration.bounds",
        "calibration.p_min_w",
        "calibration.p_max_w",
        "calibration.v_min_mps",
        "calibration.v_max_mps",
        "calibration.joint_p_max_w",
        "fuzzy.low",
        "fuzzy.medium",
        "fuzzy.high",
        "tabular.alpha",
        "tabular.gamma",
        "tabular.epsilon",
        "tabular.init_scale",
        "gait.preset",
        "gait.amp_male_deg",
        "gait.phase_female_deg",
        "gait.actions_deg",
        "gait.phase",
        "report.steady_window",
        "report.steady_tolerance",
        "report.curve_block",
        "report.oracle_tolerance",
        "report.hold_evaluations",
        "report.bootstrap_resamples",
        "report.oracle_starts",
        "report.front_weights",
        "report.greedy_every",
        "render.clips",
        "render.seed",
        "render.camera",
        "render.width",
        "render.fps",
        "dqn.learning_rate",
        "dqn.buffer_size",
        "dqn.learning_starts",
        "dqn.batch_size",
        "dqn.gamma",
        "dqn.train_freq",
        "dqn.gradient_steps",
        "dqn.target_update_interval",
        "dqn.exploration_initial_eps",
        "dqn.exploration_final_eps",
        "dqn.exploration_slots",
        "dqn.max_grad_norm",
        "ppo.n_steps",
        "ppo.batch_size",
        "ppo.n_epochs",
        "ppo.value_epochs",
        "ppo.gamma",
        "ppo.gae_lambda",
        "ppo.clip_range",
        "ppo.ent_coef",
        "ppo.normalize_advantage",
        "ppo.max_grad_norm",
        "ppo.learning_rate",
        "ac.n_steps",
        "vpg.n_steps",
        "vpg.value_epochs",
        "nosuchkey",
        "dqn.nosuchkey",
        "report.",
        ".seeds",
        "a..b",
        "",
    ];

    /// TOML values at and beyond every edge.
    const VALUES: &[&str] = &[
        "0",
        "-1",
        "1",
        "2",
        "3",
        "10",
        "4294967295",
        "4294967296",
        "18446744073709551615",
        "-9223372036854775808",
        "1e308",
        "-1e308",
        "nan",
        "inf",
        "-inf",
        "0.5",
        "1e-320",
        "-0.0",
        "0.999999",
        "true",
        "false",
        "\"\"",
        "\"../x\"",
        "\"a/b\"",
        "\"x\"",
        "[]",
        "[1, 2]",
        "[[]]",
        "[0.1, 0.45]",
        "[0.2, 0.45, 0.7]",
        "{}",
        "{ a = 1 }",
        "[\"FI-MORL\"]",
        "[\"FI-MORL\", \"FI-MORL\"]",
        "[\"DQN\", \"PPO\"]",
        "\"Euler\"",
        "\"RK4\"",
        "\"scalarized\"",
        "\"paper\"",
        "\"slot_extremes\"",
        "1979-05-27",
        "[{ name = \"a\", schedule = [{ episode = 0, w = 0.5 }] }]",
        "[{ name = \"a\", schedule = [] }]",
        "[{ name = \"a\", schedule = [{ episode = 5, w = 2 }] }]",
        "\"models/snake8.xml\"",
        "\"/dev/zero\"",
        "\"/\"",
        "0.05",
        "0.002",
        "1e-9",
        "\"\\u0000\"",
    ];

    fn value() -> impl Strategy<Value = String> {
        prop_oneof![
            4 => proptest::sample::select(VALUES).prop_map(str::to_string),
            1 => "[ -~]{0,16}",
            1 => any::<i64>().prop_map(|v| v.to_string()),
            1 => any::<f64>().prop_map(|v| format!("{v:e}")),
        ]
    }

    fn assignment() -> impl Strategy<Value = String> {
        prop_oneof![
            6 => (proptest::sample::select(KEYS), value()).prop_map(|(k, v)| format!("{k}={v}")),
            1 => "[ -~]{0,24}",
        ]
    }

    /// One line; names `file`; names the key when it is a value error.
    fn assert_one_line_naming(err: &snakegait::error::Error, file: &str) {
        let message = err.to_string();
        assert_eq!(message.lines().count(), 1, "{message:?}");
        assert!(
            !message.contains('\n') && !message.is_empty(),
            "{message:?}"
        );
        assert!(message.contains(file), "{file} missing from {message:?}");
        if let snakegait::error::Error::ConfigValue { key, .. } = err {
            assert!(!key.is_empty(), "{message:?}");
        }
    }

    fn smoke_text() -> String {
        std::fs::read_to_string("experiments/smoke.toml").unwrap()
    }

    /// A mutation of a config's text: which line, what to do, with which key and value.
    fn mutated(text: &str, line: usize, kind: u8, key: &str, value: &str, byte: char) -> String {
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        let at = line % lines.len();
        match kind {
            0 => {
                lines.remove(at);
            }
            1 => {
                if let Some((k, _)) = lines[at].clone().split_once('=') {
                    lines[at] = format!("{k}= {value}");
                }
            }
            2 => lines[at] = format!("{key} = {value}"),
            3 => lines.insert(at, format!("{key} = {value}")),
            4 => lines.insert(at, lines[at].clone()),
            5 => lines.truncate(at),
            _ => {
                let mut chars: Vec<char> = lines[at].chars().collect();
                let position = (line / lines.len()) % (chars.len() + 1);
                chars.insert(position, byte);
                lines[at] = chars.into_iter().collect();
            }
        }
        lines.join("\n")
    }

    #[test]
    fn mutated_configs_load_or_fail_in_one_line_naming_the_file() {
        let dir = scratch("prop-config");
        let path = dir.join("mutant.toml");
        let file = path.display().to_string();
        let text = smoke_text();
        let strategy = (
            any::<usize>(),
            0u8..7,
            proptest::sample::select(KEYS),
            value(),
            any::<char>(),
        );
        proptest::test_runner::TestRunner::new(runner_config(2000))
            .run(&strategy, |(line, kind, key, value, byte)| {
                let mutant = mutated(&text, line, kind, key, &value, byte);
                std::fs::write(&path, &mutant).unwrap();
                if let Err(err) = ExperimentConfig::load(&path, &[]) {
                    assert_one_line_naming(&err, &file);
                }
                Ok(())
            })
            .unwrap();
        // and text that is not a config at all
        proptest::test_runner::TestRunner::new(runner_config(500))
            .run(&"\\PC{0,200}", |garbage| {
                std::fs::write(&path, &garbage).unwrap();
                if let Err(err) = ExperimentConfig::load(&path, &[]) {
                    assert_one_line_naming(&err, &file);
                }
                Ok(())
            })
            .unwrap();
    }

    #[test]
    fn random_overrides_apply_or_fail_in_one_line_naming_the_override() {
        let path = Path::new("experiments/smoke.toml");
        let strategy = proptest::collection::vec(assignment(), 1..4);
        proptest::test_runner::TestRunner::new(runner_config(3000))
            .run(&strategy, |overrides| {
                match ExperimentConfig::load(path, &overrides) {
                    Ok(config) => assert!(config.validate().is_ok()),
                    Err(err) => {
                        assert_one_line_naming(&err, "smoke.toml");
                        let message = err.to_string();
                        // a value the file itself does not have comes from an override: say which
                        if let snakegait::error::Error::ConfigValue { origin, .. } = &err {
                            let named = overrides.iter().any(|o| message.contains(o.trim()));
                            assert!(origin.is_none() || named, "{message:?}");
                        }
                    }
                }
                Ok(())
            })
            .unwrap();
    }

    /// Every JSON pointer of `value`.
    fn pointers(value: &serde_json::Value, at: String, out: &mut Vec<String>) {
        match value {
            serde_json::Value::Object(map) => {
                for (key, inner) in map {
                    pointers(inner, format!("{at}/{key}"), out);
                }
            }
            serde_json::Value::Array(items) => {
                for (index, inner) in items.iter().enumerate() {
                    pointers(inner, format!("{at}/{index}"), out);
                }
            }
            _ => {}
        }
        out.push(at);
    }

    const JSON_VALUES: &[&str] = &[
        "null",
        "true",
        "-1",
        "0",
        "1",
        "0.5",
        "1e308",
        "4294967295",
        "4294967296",
        "18446744073709551615",
        "-9223372036854775808",
        "\"\"",
        "\"../x\"",
        "\"a/b\"",
        "\"FI-MORL\"",
        "\"x\"",
        "[]",
        "{}",
        "[1, 2]",
        "{\"a\": 1}",
        "[\"../x\"]",
        "1000000",
    ];

    #[test]
    fn mutated_manifests_read_or_fail_in_one_line_and_derive_without_panic() {
        let dir = scratch("prop-manifest");
        let config = config(&dir, 24);
        let out = dir.join("r");
        let run = snakegait(&[
            "run",
            &config,
            "--quiet",
            "--set",
            "report.bootstrap_resamples=200",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_success(&run);
        let manifest_path = out.join("manifest.json");
        let original: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&manifest_path).unwrap()).unwrap();
        let mut paths = Vec::new();
        pointers(&original, String::new(), &mut paths);
        let folder = out.display().to_string();
        let strategy = (
            proptest::sample::select(paths),
            0u8..3,
            proptest::sample::select(JSON_VALUES),
            any::<usize>(),
        );
        let accepted = std::cell::Cell::new(0usize);
        proptest::test_runner::TestRunner::new(runner_config(2000))
            .run(&strategy, |(pointer, kind, value, cut)| {
                let mut manifest = original.clone();
                let text = match kind {
                    0 => {
                        *manifest.pointer_mut(&pointer).unwrap() =
                            serde_json::from_str(value).unwrap();
                        manifest.to_string()
                    }
                    1 => {
                        let (parent, key) = pointer.rsplit_once('/').unwrap_or(("", ""));
                        match manifest.pointer_mut(parent) {
                            Some(serde_json::Value::Object(map)) => {
                                map.remove(key);
                            }
                            Some(serde_json::Value::Array(items)) if !items.is_empty() => {
                                items.pop();
                            }
                            _ => {}
                        }
                        manifest.to_string()
                    }
                    _ => {
                        let whole = original.to_string();
                        whole[..cut % whole.len()].to_string()
                    }
                };
                std::fs::write(&manifest_path, &text).unwrap();
                match snakegait::records::store::ResultsFolder::read(&out) {
                    Ok(read) => {
                        // Deriving (bootstraps, figures) takes about 0.3 s: every 8th accepted
                        // manifest is derived, and none above 10,000 resamples (bounded, slow).
                        accepted.set(accepted.get() + 1);
                        if accepted.get().is_multiple_of(8)
                            && read.manifest.report_settings.bootstrap_resamples <= 10_000
                        {
                            let _ = snakegait::report::derive(&read.records, &read.manifest);
                        }
                    }
                    Err(err) => assert_one_line_naming(&err, &folder),
                }
                Ok(())
            })
            .unwrap();
    }

    /// Names the tool owns while a run proceeds: in its partial folder (`tasks/TASK` is a task's
    /// folder) and in the results folder it will replace; two names the user owns beside them.
    const PLANTED_NAMES: &[&str] = &[
        ".r.partial/lock",
        ".r.partial/run.json",
        ".r.partial/info.json",
        ".r.partial/oracle.parquet",
        ".r.partial/optimum.parquet",
        ".r.partial/tasks",
        ".r.partial/tasks/TASK",
        ".r.partial/tasks/TASK/episodes.parquet",
        ".r.partial/final",
        ".r.partial/final/table4.csv",
        ".r.partial/final.old",
        "r/table4.csv",
        "r/episodes.parquet",
        "r/manifest.json",
        "r/figures",
        "r/figures/front.svg",
        "r/notes.txt",
        "r/analysis/plot.py",
    ];

    /// What is planted: a link to the victim file, a link to the victim folder, a file, a folder.
    fn plant(path: &Path, kind: u8, victim_file: &Path, victim_folder: &Path) -> bool {
        let _ = std::fs::create_dir_all(path.parent().unwrap());
        if let Ok(meta) = std::fs::symlink_metadata(path) {
            let _ = if meta.is_dir() {
                std::fs::remove_dir_all(path)
            } else {
                std::fs::remove_file(path)
            };
        }
        match kind {
            0 => std::os::unix::fs::symlink(victim_file, path),
            1 => std::os::unix::fs::symlink(victim_folder, path),
            2 => std::fs::write(path, "mine"),
            _ => std::fs::create_dir(path).and_then(|()| std::fs::write(path.join("mine"), "m")),
        }
        .is_ok()
    }

    /// Links and files planted at any tool-owned name at any moment of a run (from its start to
    /// after its end): nothing outside the folders is written through a link, the run ends with
    /// success or one line (never a panic), and whatever was planted in the results folder is
    /// there afterwards as the user left it (the run refuses to swap, or it came after the swap).
    #[test]
    fn links_and_files_planted_while_a_run_proceeds_are_never_followed_nor_lost() {
        let dir = scratch("prop-planted");
        let config = super::config(&dir, 24);
        let (victim_folder, victim_file) = victims(&dir);
        let victims_before = (tree(&victim_folder), std::fs::read(&victim_file).unwrap());
        let template = dir.join("template");
        std::fs::create_dir(&template).unwrap();
        let finished = finished_run(&template);
        let loaded = ExperimentConfig::load(Path::new(&config), &[]).unwrap();
        let tasks = snakegait::experiment::runner::tasks(&loaded);
        let task = snakegait::experiment::partial::ids(&tasks)[0].clone();
        let case = std::cell::Cell::new(0);
        let strategy = (proptest::sample::select(PLANTED_NAMES), 0u8..4, 0u64..2_500);
        proptest::test_runner::TestRunner::new(runner_config(10))
            .run(&strategy, |(name, kind, delay_ms)| {
                case.set(case.get() + 1);
                let base = dir.join(format!("case{}", case.get()));
                std::fs::create_dir(&base).unwrap();
                let out = base.join("r");
                assert!(Command::new("cp")
                    .args(["-a", finished.to_str().unwrap(), out.to_str().unwrap()])
                    .status()
                    .unwrap()
                    .success());
                let run = claimed_run(&config, &out);
                std::thread::sleep(Duration::from_millis(delay_ms));
                let path = base.join(name.replace("TASK", &task));
                let planted = plant(&path, kind, &victim_file, &victim_folder);
                let planted_tree = (planted && name.starts_with("r/")).then(|| tree(&out));
                let output = run.wait_with_output().unwrap();
                let stderr = String::from_utf8_lossy(&output.stderr);
                let context = format!("{name} kind {kind} after {delay_ms} ms: {stderr}");
                assert!(!stderr.contains("panicked"), "{context}");
                assert!(matches!(output.status.code(), Some(0 | 1)), "{context}");
                if !output.status.success() {
                    assert_eq!(stderr.trim_end().lines().count(), 1, "{context}");
                }
                let victims_now = (tree(&victim_folder), std::fs::read(&victim_file).unwrap());
                assert!(
                    victims_now == victims_before,
                    "a victim changed ({:?}): {context}",
                    victims_now
                        .0
                        .iter()
                        .map(|(name, _)| name)
                        .collect::<Vec<_>>()
                );
                if planted && name.starts_with("r/") {
                    let now = std::fs::symlink_metadata(&path).map(|m| m.file_type());
                    assert!(now.is_ok(), "the planted {name} is gone: {context}");
                    if !output.status.success() {
                        assert!(Some(tree(&out)) == planted_tree, "changed: {context}");
                    }
                }
                std::fs::remove_dir_all(&base).unwrap();
                Ok(())
            })
            .unwrap();
    }
}
