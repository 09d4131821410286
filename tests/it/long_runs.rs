//! Long runs through the binary (README, "Long runs"): outputs that lose nothing, resume after
//! `kill -9`, shards and merge, and the same on a real (local) Slurm cluster.

use crate::common::{
    assert_one_line_error, assert_success, read_parquet, scratch, snakegait, snapshot,
};
use polars::prelude::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// `experiments/smoke.toml` cut to two methods (one tabular, one deep) and 30 episodes, on the
/// coarse 5 ms variant of the model (`[physics]`): these tests are about files and processes, not
/// learning or physics.
fn config() -> &'static str {
    static PATH: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    PATH.get_or_init(|| {
        let text = crate::common::coarse_smoke(r#"["FI-MORL", "PPO"]"#, 30);
        let path = scratch("config").join("long_runs.toml");
        std::fs::write(&path, text).unwrap();
        path.display().to_string()
    })
}

fn smoke(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["run", config(), "--quiet", "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    snakegait(&args)
}

fn ok(output: Output) -> Output {
    assert_success(&output);
    output
}

/// The record and table Parquet files of two results folders hold the same contents, and their
/// manifests count the same physics steps, per task and in all, however each was computed.
fn assert_same_results(a: &Path, b: &Path) {
    let physics = |dir: &Path| {
        let text = std::fs::read_to_string(dir.join("manifest.json")).unwrap();
        serde_json::from_str::<serde_json::Value>(&text).unwrap()["physics"].clone()
    };
    let (a_physics, b_physics) = (physics(a), physics(b));
    let tasks = a_physics["task_physics_steps"].as_object().unwrap();
    assert!(!tasks.is_empty() && tasks.values().all(|steps| steps.as_u64().unwrap() > 0));
    let sum: u64 = tasks.values().map(|steps| steps.as_u64().unwrap()).sum();
    assert_eq!(
        a_physics["physics_steps"].as_u64().unwrap(),
        sum + a_physics["setup_physics_steps"].as_u64().unwrap()
    );
    assert_eq!(a_physics, b_physics, "physics steps differ");
    for table in [
        "episodes.parquet",
        "greedy.parquet",
        "oracle.parquet",
        "front.parquet",
        "poses.parquet",
        "diagnostics.parquet",
        "table4.parquet",
    ] {
        assert!(
            read_parquet(&a.join(table)).equals_missing(&read_parquet(&b.join(table))),
            "{table} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
    for csv in [
        "steady_state.csv",
        "claims.csv",
        "hypervolume.csv",
        "curves.csv",
    ] {
        assert_eq!(
            std::fs::read(a.join(csv)).unwrap(),
            std::fs::read(b.join(csv)).unwrap(),
            "{csv}"
        );
    }
}

/// A folder's entries, hidden ones included.
fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn bad_outputs_and_inputs_are_refused_at_start_and_touch_nothing() {
    let dir = scratch("outputs");
    // a folder of the user's
    let mine = dir.join("mine");
    std::fs::create_dir_all(&mine).unwrap();
    std::fs::write(mine.join("notes.txt"), "keep me").unwrap();
    let before = snapshot(&dir);
    assert_one_line_error(
        &smoke(&mine, &[]),
        &["mine", "not a snakegait results folder"],
    );
    // a file
    let file = dir.join("file.txt");
    std::fs::write(&file, "also mine").unwrap();
    let before_file = snapshot(&dir);
    assert_one_line_error(&smoke(&file, &[]), &["file.txt", "not a folder"]);
    assert_eq!(snapshot(&dir), before_file);
    assert_eq!(
        before.get("mine/notes.txt"),
        snapshot(&dir).get("mine/notes.txt")
    );
    // a location that cannot be created fails before any simulation
    assert_one_line_error(
        &smoke(Path::new("/proc/snakegait/x"), &[]),
        &["/proc/snakegait"],
    );
    let long = dir.join("x".repeat(250));
    assert_one_line_error(&smoke(&long, &[]), &["xxxx"]);
    assert_eq!(
        entries(&dir),
        ["file.txt", "mine"],
        "something was left behind"
    );
    // inputs
    let out = dir.join("r");
    assert_one_line_error(
        &smoke(&out, &["--threads", "10000"]),
        &["--threads", "10000"],
    );
    assert_one_line_error(
        &snakegait(&[
            "run",
            "/dev/zero",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]),
        &["/dev/zero", "not a regular file"],
    );
    assert_one_line_error(
        &smoke(&out, &["--set", "model=models"]),
        &["model", "is a folder"],
    );
    assert_one_line_error(
        &smoke(&out, &["--set", r#"name="two\nlines""#]),
        &["name", "A-Z a-z 0-9 . _ -"],
    );
    assert_one_line_error(
        &snakegait(&["rollout", "--freq-deg", "-10"]),
        &["--freq-deg", "-10", "positive"],
    );
    assert_one_line_error(&snakegait(&["bench", "--steps", "0"]), &["--steps", "0"]);
    assert_one_line_error(&smoke(&out, &["--shard", "2/2"]), &["--shard", "2/2"]);
    assert_eq!(
        entries(&dir),
        ["file.txt", "mine"],
        "something was left behind"
    );
}

#[test]
fn a_contact_overflow_names_the_model_and_both_times() {
    let dir = scratch("overflow");
    let model = dir.join("tiny_nconmax.xml");
    let xml = std::fs::read_to_string("models/snake8.xml")
        .unwrap()
        .replace("nconmax=\"100\"", "nconmax=\"1\"");
    assert!(
        xml.contains("nconmax=\"1\""),
        "the shipped model sets nconmax"
    );
    std::fs::write(&model, xml).unwrap();
    let output = snakegait(&[
        "rollout",
        "--model",
        model.to_str().unwrap(),
        "--freq-deg",
        "10",
        "--slots",
        "2",
    ]);
    assert_one_line_error(
        &output,
        &[
            "tiny_nconmax.xml",
            "mjWARN_CONTACTFULL",
            "Time = ",
            "end of the slot, t = 0.500 s",
        ],
    );
}

#[test]
fn a_second_run_into_the_same_folder_is_refused_with_the_first_ones_pid() {
    let dir = scratch("lock");
    let out = dir.join("r");
    let mut first = Command::new(env!("CARGO_BIN_EXE_snakegait"))
        .args(["run", config(), "--quiet", "--set", "episodes=200", "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let lock = dir.join(".r.partial").join("lock");
    let started = Instant::now();
    while !lock.exists() {
        assert!(started.elapsed() < Duration::from_secs(60), "no lock file");
        std::thread::sleep(Duration::from_millis(20));
    }
    let second = smoke(&out, &["--set", "episodes=200"]);
    assert_one_line_error(&second, &[&format!("PID {}", first.id()), ".r.partial"]);
    first.kill().unwrap();
    first.wait().unwrap();
}

/// The partial folder a run with `--out out` writes.
fn partial_of(out: &Path) -> PathBuf {
    out.parent().unwrap().join(format!(
        ".{}.partial",
        out.file_name().unwrap().to_string_lossy()
    ))
}

/// Starts a run, waits until `tasks` tasks are saved, and kills it with SIGKILL.
fn kill_after(out: &Path, extra: &[&str], tasks: usize) {
    let saved = partial_of(out).join("tasks");
    kill_when(out, extra, || {
        std::fs::read_dir(&saved)
            .map(|e| {
                e.filter(|e| {
                    !e.as_ref()
                        .unwrap()
                        .file_name()
                        .to_string_lossy()
                        .starts_with('.')
                })
                .count()
            })
            .unwrap_or(0)
            >= tasks
    });
}

/// Starts a run and kills it with SIGKILL as soon as `reached` holds.
fn kill_when(out: &Path, extra: &[&str], reached: impl Fn() -> bool) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_snakegait"))
        .args(["run", config(), "--quiet", "--threads", "2", "--out"])
        .arg(out)
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while !reached() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it was killed"
        );
        assert!(
            started.elapsed() < Duration::from_secs(300),
            "the run never got there"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    // SIGKILL: nothing runs after it
    child.kill().unwrap();
    child.wait().unwrap();
}

#[test]
fn a_killed_run_resumes_to_the_uninterrupted_result() {
    let dir = scratch("resume");
    let (whole, resumed) = (dir.join("whole"), dir.join("resumed"));
    let episodes = ["--set", "episodes=80"];
    ok(smoke(&whole, &episodes));
    kill_after(&resumed, &episodes, 1);
    assert!(!resumed.exists(), "a killed run left a results folder");
    // carried to a new machine through a checkpoint (scripts/checkpoint.sh): the partial folder
    // is saved, lost, and restored from the checkpoint alone
    let partial = dir.join(".resumed.partial");
    let checkpoint = scratch("resume-checkpoint").join("weight_change");
    ok(checkpoint_script("save", &partial, &checkpoint));
    std::fs::remove_dir_all(&partial).unwrap();
    ok(checkpoint_script("restore", &checkpoint, &partial));
    assert_one_line_error(
        &checkpoint_script("restore", &checkpoint, &partial),
        &[".resumed.partial", "exists"],
    );
    // a run grown by --resume (a seed added) rewrites run.json: the checkpoint takes the grown
    // run's while that partial folder holds every task it has, byte for byte, and refuses
    // another run's partial folder, which holds none of them
    let grown = dir.join("grown");
    ok(checkpoint_script(
        "restore",
        &checkpoint,
        &partial_of(&grown),
    ));
    let identity = |partial: &Path| std::fs::read(partial.join("run.json")).unwrap_or_default();
    let before = identity(&checkpoint);
    let grown_run = [episodes[0], episodes[1], "--set", "seeds=3", "--resume"];
    kill_when(&grown, &grown_run, || {
        identity(&partial_of(&grown)) != before
    });
    let saved = ok(checkpoint_script("save", &partial_of(&grown), &checkpoint));
    assert!(String::from_utf8_lossy(&saved.stdout).contains("run.json replaced"));
    assert_eq!(identity(&checkpoint), identity(&partial_of(&grown)));
    let other = dir.join("other");
    kill_when(&other, &["--set", "episodes=81"], || {
        !identity(&partial_of(&other)).is_empty()
    });
    assert_one_line_error(
        &checkpoint_script("save", &partial_of(&other), &checkpoint),
        &["run.json", "another run"],
    );
    assert_eq!(identity(&checkpoint), identity(&partial_of(&grown)));
    for killed in [&grown, &other] {
        std::fs::remove_dir_all(partial_of(killed)).unwrap();
    }
    // a different config is refused, naming what differs, and keeps the finished tasks
    let changed = smoke(&resumed, &["--set", "episodes=81", "--resume"]);
    assert_one_line_error(&changed, &["--resume", "config.episodes"]);
    let output = ok(smoke(&resumed, &[episodes[0], episodes[1], "--resume"]));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        !stderr.contains(" 0 resumed"),
        "nothing was resumed: {stderr}"
    );
    assert_same_results(&whole, &resumed);
    assert_same_files(&whole, &resumed);
    assert_eq!(
        entries(&dir),
        ["resumed", "whole"],
        "the partial folder was left behind"
    );
}

/// `scripts/checkpoint.sh COMMAND FROM TO`.
fn checkpoint_script(command: &str, from: &Path, to: &Path) -> Output {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/checkpoint.sh");
    Command::new(script)
        .arg(command)
        .args([from, to])
        .output()
        .unwrap()
}

/// A batch job's log (stderr not a terminal, so no bar) gets one line per finished task, each task
/// once; `--quiet` prints none of them.
#[test]
fn a_run_without_a_terminal_logs_each_finished_task() {
    let dir = scratch("task-log");
    let out = dir.join("logged");
    let output = ok(snakegait(&[
        "run",
        config(),
        "--out",
        out.to_str().unwrap(),
    ]));
    let stderr = String::from_utf8_lossy(&output.stderr);
    let mut logged: Vec<&str> = stderr
        .lines()
        .filter(|line| line.starts_with("task ") && line.contains(" finished and saved ("))
        .map(|line| line.split(' ').nth(1).unwrap())
        .collect();
    logged.sort_unstable();
    let mut tasks: Vec<String> = ["FI-MORL", "PPO"]
        .iter()
        .flat_map(|method| (0..2).map(move |seed| format!("{method}_seed{seed}_group0")))
        .collect();
    tasks.sort_unstable();
    assert_eq!(logged, tasks, "{stderr}");
    assert!(stderr.contains("(4 of 4 to compute, "), "{stderr}");
    let quiet = ok(smoke(&dir.join("quiet"), &[]));
    assert!(!String::from_utf8_lossy(&quiet.stderr).contains("finished and saved"));
}

/// The number just before `word` in a command's stdout and stderr (the counts of the `run` and
/// `merge` summary lines).
fn count_before(output: &Output, word: &str) -> usize {
    let text = String::from_utf8_lossy(&output.stdout).into_owned()
        + &String::from_utf8_lossy(&output.stderr);
    let at = text
        .find(word)
        .unwrap_or_else(|| panic!("no '{word}' in {text}"));
    text[..at]
        .split_whitespace()
        .last()
        .and_then(|n| n.trim_start_matches('(').parse().ok())
        .unwrap_or_else(|| panic!("no count before '{word}' in {text}"))
}

/// The `N tasks run, M resumed` counts of a run's summary line.
fn task_counts(output: &Output) -> (usize, usize) {
    (
        count_before(output, " tasks run"),
        count_before(output, " resumed"),
    )
}

#[test]
fn a_finished_run_grows_by_the_new_tasks_only_and_equals_a_run_from_scratch() {
    let dir = scratch("extend");
    let (grown, fresh) = (dir.join("grown"), dir.join("fresh"));
    let small = ["--set", r#"methods=["FI-MORL", "PPO"]"#, "--set", "seeds=1"];
    let large = [
        "--set",
        r#"methods=["FI-MORL", "FI-MORL-S", "PPO"]"#,
        "--set",
        "seeds=2",
    ];
    ok(smoke(&grown, &small));
    // one task per (method, seed): the two scenarios share their first phase
    let resumed = |extra: &[&str]| {
        let mut args: Vec<&str> = extra.to_vec();
        args.push("--resume");
        smoke(&grown, &args)
    };
    // a change to what a finished task used is refused, naming the key; the folder is untouched
    let before = crate::common::snapshot(&dir);
    let mut changed = large.to_vec();
    changed.extend(["--set", "tabular.alpha=0.2"]);
    assert_one_line_error(&resumed(&changed), &["--resume", "config.tabular.alpha"]);
    changed = large.to_vec();
    changed.extend(["--set", "episodes=31"]);
    assert_one_line_error(&resumed(&changed), &["--resume", "config.episodes"]);
    assert_eq!(
        crate::common::snapshot(&dir),
        before,
        "a refused resume changed files"
    );
    // adding a method and a seed computes only the four new tasks
    assert_eq!(task_counts(&ok(resumed(&large))), (4, 2));
    ok(smoke(&fresh, &large));
    assert_same_results(&grown, &fresh);
    assert_eq!(
        entries(&dir),
        ["fresh", "grown"],
        "a partial folder was left behind"
    );
    // removing a method drops its tasks and computes nothing
    let fewer = ["--set", r#"methods=["FI-MORL", "PPO"]"#, "--set", "seeds=2"];
    assert_eq!(task_counts(&ok(resumed(&fewer))), (0, 4));
    let methods: Vec<String> = read_parquet(&grown.join("episodes.parquet"))
        .column("method")
        .unwrap()
        .str()
        .unwrap()
        .iter()
        .map(|m| m.unwrap().to_string())
        .collect();
    assert!(methods.iter().all(|m| m != "FI-MORL-S"));
    assert_eq!(methods.len(), 2 * 2 * 2 * 30);
}

/// The `N tasks from K inputs, D dropped` counts of a merge's summary line.
fn merge_counts(output: &Output) -> (usize, usize) {
    (
        count_before(output, " tasks from"),
        count_before(output, " dropped"),
    )
}

#[test]
fn a_merge_with_a_config_adds_shards_of_new_methods_and_seeds_to_a_finished_run() {
    let dir = scratch("merge_extend");
    let (base, merged, fresh) = (dir.join("base"), dir.join("merged"), dir.join("fresh"));
    let old = [r#"methods=["FI-MORL", "PPO"]"#, "seeds=1"];
    let grown = [r#"methods=["FI-MORL", "FI-MORL-S", "PPO"]"#, "seeds=2"];
    let with_sets = |sets: &[&str], extra: &[&str]| -> Vec<String> {
        let mut args: Vec<String> = sets
            .iter()
            .flat_map(|s| ["--set", s])
            .map(String::from)
            .collect();
        args.extend(extra.iter().map(|s| s.to_string()));
        args
    };
    let run_into = |out: &Path, sets: &[&str], extra: &[&str]| {
        let args = with_sets(sets, extra);
        ok(smoke(
            out,
            &args.iter().map(String::as_str).collect::<Vec<_>>(),
        ));
    };
    run_into(&base, &old, &[]);
    // the new method on two shards of a config that has only it; the new seed of the old
    // methods on one shard, which recomputes seed 0 too (taken once: both copies agree)
    let (method_0, method_1, seed) = (dir.join("m0"), dir.join("m1"), dir.join("s"));
    let only_new = [r#"methods=["FI-MORL-S"]"#, "seeds=2"];
    run_into(&method_0, &only_new, &["--shard", "0/2"]);
    run_into(&method_1, &only_new, &["--shard", "1/2"]);
    run_into(&seed, &[old[0], "seeds=2"], &["--shard", "0/1"]);
    let merge = |sets: &[&str], inputs: &[&PathBuf]| {
        let mut args = vec!["merge".to_string(), merged.display().to_string()];
        args.extend(inputs.iter().map(|p| p.display().to_string()));
        args.extend(["--config".to_string(), config().to_string()]);
        args.extend(with_sets(sets, &[]));
        snakegait(&args.iter().map(String::as_str).collect::<Vec<_>>())
    };
    let all = [&base, &method_0, &method_1, &seed];
    // refused, naming the key or the missing tasks, and nothing written: another config without
    // --config, a task input changed, the oracle's starts changed, a missing shard
    let before = snapshot(&dir);
    let mut plain = vec!["merge".to_string(), merged.display().to_string()];
    plain.extend(all.iter().map(|p| p.display().to_string()));
    assert_one_line_error(
        &snakegait(&plain.iter().map(String::as_str).collect::<Vec<_>>()),
        &["m0", "different run", "config.methods"],
    );
    let changed = [grown[0], grown[1], "tabular.alpha=0.2"];
    assert_one_line_error(&merge(&changed, &all), &["base", "config.tabular.alpha"]);
    let changed = [grown[0], grown[1], "report.oracle_starts=3"];
    assert_one_line_error(
        &merge(&changed, &all),
        &["base", "config.report.oracle_starts"],
    );
    assert_one_line_error(
        &merge(&grown, &[&base, &method_0, &seed]),
        &["miss 1 task", "FI-MORL-S_seed1_group0"],
    );
    assert_eq!(snapshot(&dir), before, "a refused merge changed files");
    // six tasks: two from the finished folder, two new-method shards, two new seeds
    assert_eq!(merge_counts(&ok(merge(&grown, &all))), (6, 0));
    run_into(&fresh, &grown, &[]);
    assert_same_results(&merged, &fresh);
    // a smaller config drops what it no longer has, and a results folder can be its own input
    assert_eq!(merge_counts(&ok(merge(&old, &[&merged]))), (2, 4));
    assert_same_results(&merged, &base);
}

#[test]
fn a_kill_during_the_final_write_is_cleaned_up_by_the_next_run() {
    let dir = scratch("final-write");
    let out = dir.join("r");
    ok(smoke(&out, &[]));
    // the state a kill leaves inside the final write: a stale lock, finished tasks, a half
    // staged folder and the old results moved aside
    let partial = dir.join(".r.partial");
    std::fs::create_dir_all(partial.join("final")).unwrap();
    std::fs::write(partial.join("lock"), "4000000\n").unwrap();
    std::fs::write(partial.join("final").join("episodes.parquet"), b"").unwrap();
    ok(smoke(&out, &["--resume"]));
    assert_eq!(entries(&dir), ["r"]);
    std::fs::create_dir_all(partial.join("final")).unwrap();
    std::fs::write(partial.join("lock"), "4000000\n").unwrap();
    ok(smoke(&out, &[]));
    assert_eq!(entries(&dir), ["r"]);
    assert!(out.join("report.html").exists());
}

#[test]
fn shards_cover_every_task_once_and_merge_to_the_single_run() {
    let dir = scratch("shards");
    let single = dir.join("single");
    ok(smoke(&single, &[]));
    // every task of the full smoke config (12) lands in exactly one shard, for several N
    let smoke_config = snakegait::experiment::config::ExperimentConfig::load(
        Path::new("experiments/smoke.toml"),
        &[],
    )
    .unwrap();
    let tasks = snakegait::experiment::runner::tasks(&smoke_config);
    let ids = snakegait::experiment::partial::ids(&tasks);
    for n in [1, 2, 3, 5, ids.len(), ids.len() + 3] {
        let mut seen: Vec<String> = (0..n)
            .flat_map(|i| snakegait::experiment::partial::shard_of(&ids, i, n))
            .collect();
        seen.sort();
        let mut all = ids.clone();
        all.sort();
        assert_eq!(seen, all, "{n} shards");
    }
    let shard = |i: usize| -> PathBuf {
        let out = dir.join(format!("shard_{i}"));
        ok(smoke(&out, &["--shard", &format!("{i}/3")]));
        out
    };
    let shards: Vec<PathBuf> = (0..3).map(shard).collect();
    let merged = dir.join("merged");
    let merge = |out: &Path, parts: &[&PathBuf]| {
        let mut args = vec!["merge".to_string(), out.display().to_string()];
        args.extend(parts.iter().map(|p| p.display().to_string()));
        snakegait(&args.iter().map(String::as_str).collect::<Vec<_>>())
    };
    // incomplete, duplicated or foreign sets are refused and write nothing
    assert_one_line_error(
        &merge(&merged, &[&shards[0], &shards[1]]),
        &["miss", "task"],
    );
    assert_one_line_error(
        &merge(&merged, &[&shards[0], &shards[1], &shards[1]]),
        &["shard_1", "also in"],
    );
    let foreign = dir.join("foreign");
    ok(smoke(&foreign, &["--shard", "2/3", "--set", "seeds=1"]));
    assert_one_line_error(
        &merge(&merged, &[&shards[0], &shards[1], &foreign]),
        &["foreign", "different run", "config.seeds"],
    );
    // a shard whose calibration or oracle was changed after the fact is refused
    let tampered = dir.join("tampered");
    let copy = |from: &Path| {
        let _ = std::fs::remove_dir_all(&tampered);
        assert!(Command::new("cp")
            .arg("-r")
            .arg(from)
            .arg(&tampered)
            .status()
            .unwrap()
            .success());
    };
    copy(&shards[2]);
    let info_path = tampered.join("info.json");
    let info = std::fs::read_to_string(&info_path).unwrap();
    let mut changed: serde_json::Value = serde_json::from_str(&info).unwrap();
    let p_max = changed["calibration"]["normalization"]["p_max_w"]
        .as_f64()
        .unwrap();
    changed["calibration"]["normalization"]["p_max_w"] = serde_json::json!(p_max * (1.0 + 1e-12));
    std::fs::write(&info_path, changed.to_string()).unwrap();
    assert_one_line_error(
        &merge(&merged, &[&shards[0], &shards[1], &tampered]),
        &["tampered", "info.json", "calibration differs"],
    );
    copy(&shards[2]);
    let oracle_path = tampered.join("oracle.parquet");
    let mut oracle = read_parquet(&oracle_path);
    let nudged = oracle.column("return_u").unwrap().f64().unwrap() * 1.001;
    oracle
        .replace("return_u", nudged.into_series().into())
        .unwrap();
    ParquetWriter::new(std::fs::File::create(&oracle_path).unwrap())
        .finish(&mut oracle)
        .unwrap();
    assert_one_line_error(
        &merge(&merged, &[&shards[0], &shards[1], &tampered]),
        &["tampered", "oracle.parquet", "differs"],
    );
    copy(&shards[0]);
    let identity_path = tampered.join("run.json");
    let identity = std::fs::read_to_string(&identity_path).unwrap();
    let crafted = identity.replace("\"name\": \"to_0.9\"", "\"name\": \"../../x\"");
    assert_ne!(crafted, identity, "run.json names the scenario");
    std::fs::write(&identity_path, crafted).unwrap();
    assert_one_line_error(
        &merge(&merged, &[&tampered, &shards[1], &shards[2]]),
        &["run.json", "../../x", "A-Z a-z 0-9 . _ -"],
    );
    assert!(!merged.exists());
    assert!(!dir.join("x").exists() && !dir.parent().unwrap().join("x").exists());
    ok(merge(&merged, &[&shards[0], &shards[1], &shards[2]]));
    assert_same_results(&single, &merged);
    assert_same_files(&single, &merged);
}

/// Every file of two results folders is byte-identical, but for the manifest (threads, wall time,
/// `merged_from`) and the page's summary table, which shows those.
fn assert_same_files(a: &Path, b: &Path) {
    let (a_files, b_files) = (snapshot(a), snapshot(b));
    assert_eq!(
        a_files.keys().collect::<Vec<_>>(),
        b_files.keys().collect::<Vec<_>>()
    );
    let without_summary = |page: &[u8]| {
        let page = String::from_utf8_lossy(page).into_owned();
        let start = page.find("<table id=\"summary\">").expect("summary table");
        let end = start + page[start..].find("</table>").unwrap();
        page[..start].to_string() + &page[end..]
    };
    for (name, bytes) in &a_files {
        match name.as_str() {
            "manifest.json" => {}
            "report.html" => assert_eq!(without_summary(bytes), without_summary(&b_files[name])),
            _ => assert!(bytes == &b_files[name], "{name} differs"),
        }
    }
}

/// Whether a Slurm cluster answers (`.ci/run` starts one with scripts/slurm/local-cluster.sh).
fn slurm_up() -> bool {
    Command::new("sinfo")
        .args(["-h", "-o", "%T"])
        .output()
        .is_ok_and(|o| o.status.success() && String::from_utf8_lossy(&o.stdout).contains("idle"))
}

#[test]
fn a_two_shard_slurm_array_and_its_merge_equal_a_local_run() {
    if !slurm_up() {
        assert!(
            std::env::var_os("CI").is_none(),
            "no Slurm cluster but CI is set: .ci/run starts one"
        );
        println!("skipped: no Slurm cluster (scripts/slurm/local-cluster.sh start)");
        return;
    }
    let dir = scratch("slurm");
    let local = dir.join("local");
    ok(smoke(&local, &[]));
    let out = dir.join("cluster");
    let submitted = Command::new("scripts/slurm/submit.sh")
        .args([config(), "2", out.to_str().unwrap(), "1"])
        .env("SNAKEGAIT", env!("CARGO_BIN_EXE_snakegait"))
        .output()
        .unwrap();
    let ok_submit = submitted.status.success();
    let jobs = String::from_utf8_lossy(&submitted.stdout).to_string();
    assert!(ok_submit, "{}", String::from_utf8_lossy(&submitted.stderr));
    let merge_job = jobs
        .split_whitespace()
        .nth(1)
        .expect("array and merge job ids")
        .to_string();
    let started = Instant::now();
    loop {
        let queue = Command::new("squeue")
            .args(["-h", "-j", &merge_job])
            .output()
            .unwrap();
        if String::from_utf8_lossy(&queue.stdout).trim().is_empty() {
            break;
        }
        assert!(
            started.elapsed() < Duration::from_secs(600),
            "the Slurm jobs did not finish"
        );
        std::thread::sleep(Duration::from_millis(500));
    }
    assert!(
        out.join("manifest.json").exists(),
        "the merge job wrote no results (jobs {jobs})"
    );
    assert_same_results(&local, &out);
    assert_same_files(&local, &out);
}
