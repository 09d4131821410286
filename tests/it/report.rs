//! `snakegait report RESULTS_DIR` through the binary: it reproduces a run's derived tables byte
//! for byte from the records alone, and refuses a folder it cannot read without changing it.

use crate::common::{scratch, snakegait, snapshot};
use polars::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn run(args: &[&str]) -> String {
    let output = snakegait(args);
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(output.status.success(), "{args:?}: {stderr}");
    stderr
}

/// Non-zero exit with one line that names every needle, and the folder unchanged.
fn assert_refused(dir: &Path, needles: &[&str]) {
    let before = snapshot(dir);
    let output = snakegait(&["report", dir.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "accepted {}", dir.display());
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    for needle in needles {
        assert!(stderr.contains(needle), "'{needle}' missing from: {stderr}");
    }
    assert_eq!(snapshot(dir), before, "the folder changed");
}

/// The reduced smoke run on the coarse 5 ms variant (these tests are about the report, not
/// physics), through `run` (`subcommand`) or the bare form.
fn smoke_with(dir: &Path, subcommand: bool) {
    let mut args = vec![
        "experiments/smoke.toml",
        "--quiet",
        "--set",
        "physics.timestep_s=0.005",
        "--set",
        "optimum.enabled=false",
        "--set",
        "episodes=24",
        "--set",
        "report.greedy_every=4",
        "--out",
        dir.to_str().unwrap(),
    ];
    if subcommand {
        args.insert(0, "run");
    }
    run(&args);
}

/// The reduced smoke run through `run`, made once for every test of this file (a run is the most
/// expensive thing they do); a test that changes files works on a copy.
fn shared_smoke() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = scratch("report-shared").join("smoke");
        smoke_with(&dir, true);
        dir
    })
}

/// A copy of the shared smoke run at `dir`.
fn copy_of_smoke(dir: &Path) -> PathBuf {
    for (file, bytes) in snapshot(shared_smoke()) {
        let path = dir.join(file);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, bytes).unwrap();
    }
    dir.to_path_buf()
}

#[test]
fn report_rewrites_every_table_byte_for_byte() {
    let dir = copy_of_smoke(&scratch("report-same").join("r"));
    let written = snapshot(&dir);
    for derived in [
        "table4.parquet",
        "table4.csv",
        "steady_state.csv",
        "curves.csv",
        "hypervolume.csv",
        "claims.csv",
        "report.html",
    ] {
        std::fs::remove_file(dir.join(derived)).unwrap();
    }
    std::fs::remove_dir_all(dir.join("figures")).unwrap();
    run(&["report", dir.to_str().unwrap()]);
    let rewritten = snapshot(&dir);
    assert_eq!(
        written.keys().collect::<Vec<_>>(),
        rewritten.keys().collect::<Vec<_>>()
    );
    for (name, bytes) in &written {
        assert!(bytes == &rewritten[name], "{name} differs after report");
    }
}

#[test]
fn the_bare_form_and_run_give_the_same_results() {
    let bare = scratch("report-run").join("bare");
    smoke_with(&bare, false);
    let (a, b) = (snapshot(&bare), snapshot(shared_smoke()));
    for (name, bytes) in &a {
        // the manifest (and the page that summarises it) records wall time and the command
        if name != "manifest.json" && name != "report.html" {
            assert!(bytes == &b[name], "{name} differs between the two forms");
        }
    }
}

#[test]
fn a_folder_it_cannot_read_is_refused_and_left_unchanged() {
    let root = scratch("report-bad");
    let copy = |name: &str| copy_of_smoke(&root.join(name));

    let plain = root.join("plain");
    std::fs::create_dir_all(&plain).unwrap();
    std::fs::write(plain.join("notes.txt"), "mine").unwrap();
    assert_refused(
        &plain,
        &[plain.to_str().unwrap(), "not a snakegait results folder"],
    );

    let missing = copy("missing");
    std::fs::remove_file(missing.join("episodes.parquet")).unwrap();
    assert_refused(&missing, &["episodes.parquet"]);

    // a tables-only folder, as the committed results/reduced_2ms: nothing to recompute
    let tables = copy("tables");
    for record in ["episodes.parquet", "greedy.parquet", "front.parquet"] {
        std::fs::remove_file(tables.join(record)).unwrap();
    }
    assert_refused(
        &tables,
        &[tables.to_str().unwrap(), "no record file to derive from"],
    );

    let dropped = copy("dropped");
    let path = dropped.join("episodes.parquet");
    let mut frame = ParquetReader::new(std::fs::File::open(&path).unwrap())
        .finish()
        .unwrap()
        .drop("power_w")
        .unwrap();
    ParquetWriter::new(std::fs::File::create(&path).unwrap())
        .finish(&mut frame)
        .unwrap();
    assert_refused(&dropped, &["episodes.parquet", "power_w", "missing"]);

    let manifest = copy("manifest");
    let path = manifest.join("manifest.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    json.as_object_mut().unwrap().remove("records");
    std::fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
    assert_refused(&manifest, &["manifest.json", "records"]);
}
