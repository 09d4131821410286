//! `snakegait gaits` (src/experiment/gaits, src/report/gaits.rs): a small sweep through the
//! binary writes its records, tables, claims, figure and models; the records do not depend on the
//! thread count; bad flags are one-line errors that write nothing.

use crate::common::{assert_one_line_error, read_parquet, scratch, snakegait};
use std::path::Path;

/// Two floors (one anisotropic), every family at one point and two frequencies, two starts.
fn sweep(out: &Path, threads: &str) {
    let output = snakegait(&[
        "gaits",
        "--floors",
        "1,0.5/1",
        "--amps-deg",
        "20",
        "--spatial-deg",
        "45",
        "--freqs-deg",
        "10,22",
        "--starts",
        "2",
        "--slots",
        "12",
        "--threads",
        threads,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(String::from_utf8_lossy(&output.stdout).contains("C0"));
}

#[test]
fn a_gait_sweep_writes_records_fronts_best_points_and_claim_c0() {
    let dir = scratch("gaits_sweep");
    let (one, two) = (dir.join("one"), dir.join("two"));
    sweep(&one, "1");
    sweep(&two, "2");
    for name in [
        "gaits.parquet",
        "gaits.csv",
        "gait_points.csv",
        "gait_best.csv",
        "gait_calibration.csv",
        "claims.csv",
        "claims.parquet",
        "figures/gait_fronts.svg",
        "figures/gait_fronts.png",
        "models/mu_1.xml",
        "models/mu_0.5_1.xml",
    ] {
        assert!(one.join(name).is_file(), "{name}");
        assert_eq!(
            std::fs::read(one.join(name)).unwrap(),
            std::fs::read(two.join(name)).unwrap(),
            "{name} differs between 1 and 2 threads"
        );
    }
    // 2 floors x (3 families x 1 amplitude x 1 spatial + lateral rolling) x 2 frequencies x 2 starts
    let records = read_parquet(&one.join("gaits.parquet"));
    assert_eq!(records.height(), 2 * 4 * 2 * 2);
    // its columns are the declared ones, in order
    let listed = String::from_utf8_lossy(&snakegait(&["columns", "gaits"]).stdout).into_owned();
    let declared: Vec<&str> = listed
        .lines()
        .filter_map(|line| line.strip_prefix("| `")?.split_once('`').map(|(n, _)| n))
        .collect();
    let written: Vec<String> = records
        .get_column_names()
        .iter()
        .map(|n| n.to_string())
        .collect();
    assert_eq!(declared, written);
    // C0: each of three families against linear progression, on each floor and on both, with
    // speed, cost of transport and the two together
    let claims = std::fs::read_to_string(one.join("claims.csv")).unwrap();
    let rows: Vec<&str> = claims.lines().skip(1).collect();
    assert_eq!(rows.len(), 3 * 3 * 3, "{claims}");
    for family in ["side_winding", "lateral_rolling", "helix_rolling"] {
        for floor in ["mu_1", "mu_0.5_1", "all"] {
            let pair = format!("C0,{floor},linear_progression vs {family},");
            assert_eq!(
                rows.iter().filter(|r| r.starts_with(&pair)).count(),
                3,
                "{pair}"
            );
        }
    }
    assert!(rows.iter().all(|r| ["holds", "fails", "inconclusive"]
        .iter()
        .any(|v| r.ends_with(v))));
    // the anisotropic floor's model is the generator's, with its pairs
    let aniso = std::fs::read_to_string(one.join("models/mu_0.5_1.xml")).unwrap();
    assert!(
        aniso.contains("<pair geom1=\"floor\" geom2=\"shell_1\" condim=\"3\" friction=\"1 0.5 ")
    );
    // best points: one per floor, weight and family
    let best = std::fs::read_to_string(one.join("gait_best.csv")).unwrap();
    assert_eq!(best.lines().count() - 1, 2 * 3 * 4);
    // an earlier gaits folder is replaced; a folder of anything else is refused untouched
    sweep(&one, "2");
    let other = dir.join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(other.join("notes.txt"), "mine").unwrap();
    let refused = snakegait(&["gaits", "--out", other.to_str().unwrap()]);
    assert_one_line_error(&refused, &["other", "not a gaits folder"]);
    assert_eq!(
        std::fs::read_to_string(other.join("notes.txt")).unwrap(),
        "mine"
    );
}

#[test]
fn bad_gait_sweep_flags_are_one_line_errors_that_write_nothing() {
    let dir = scratch("gaits_bad");
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    for (flag, value, needle) in [
        ("--floors", "-1", "--floors"),
        ("--floors", "0.5/x", "--floors"),
        ("--families", "moonwalk", "helix_rolling"),
        ("--amps-deg", "100", "--amps-deg"),
        ("--spatial-deg", "200", "--spatial-deg"),
        ("--freqs-deg", "0", "--freqs-deg"),
        ("--starts", "0", "--starts"),
        ("--skip-slots", "40", "--skip-slots"),
        ("--weights", "2", "--weights"),
        ("--joints", "twist", "--joints"),
    ] {
        let output = snakegait(&["gaits", flag, value, "--out", out]);
        assert_one_line_error(&output, &[needle, value]);
        assert!(!Path::new(out).exists(), "{flag} {value} wrote {out}");
    }
}
