//! `snakegait converge` and its criterion (docs/DESIGN.md, "Converged physics"): the judge on
//! ladders with known answers, the shipped model meeting the criterion, the 5 ms Euler variant
//! failing it, and the ensembles telling steady gaits from chaotic ones.

use crate::common::{scratch, snakegait};
use snakegait::math::Ensemble;
use snakegait::records::converge::{ActionRecord, Ladder, SettingRecord, SwitchingRecord};
use snakegait::report::converge::{
    judge, judge_switching, steady, POWER_TOLERANCE, RETURN_TOLERANCE, STEADY_SPREAD,
    VELOCITY_TOLERANCE,
};
use std::collections::HashMap;
use std::path::Path;

fn setting(timestep_s: f64) -> SettingRecord {
    SettingRecord {
        integrator: "Euler".into(),
        timestep_s,
        model_own: false,
        physics_steps: 1000,
        wall_s: 1.0,
        sim_s: 1000.0 * timestep_s,
    }
}

/// An ensemble around `mean` with relative half-spread `half` (three members).
fn ensemble(mean: f64, half: f64) -> Ensemble {
    Ensemble::of(&[mean * (1.0 - half), mean, mean * (1.0 + half)])
}

/// Two actions under two settings: the finest, and one whose action 0 is off by `power`,
/// `velocity` (relative) and `u` (absolute, at the one weight).
fn ladder(power: f64, velocity: f64, u: f64, chaotic: bool) -> Ladder {
    let half = if chaotic { 0.1 } else { 0.0 };
    let action = |setting, freq_deg, p: f64, v: f64, ret: f64| ActionRecord {
        setting,
        freq_deg,
        power_w: ensemble(p, if setting == 0 { half } else { 0.0 }),
        velocity_mps: ensemble(v, if setting == 0 { half } else { 0.0 }),
        return_u: vec![ensemble(ret, if setting == 0 { half } else { 0.0 })],
    };
    Ladder {
        model: "m.xml".into(),
        settings: vec![setting(0.00025), setting(0.001)],
        actions: vec![
            action(0, 10.0, 2.0, 0.02, 0.60),
            action(0, 31.0, 11.0, 0.14, 0.40),
            action(
                1,
                10.0,
                2.0 * (1.0 + power),
                0.02 * (1.0 + velocity),
                0.60 + u,
            ),
            action(1, 31.0, 11.0, 0.14, 0.40),
        ],
        weights: vec![0.5],
        starts: 3,
        rollout_slots: 60,
        skip_slots: 4,
        sequences: Vec::new(),
        switching: Vec::new(),
    }
}

#[test]
fn the_criterion_has_known_answers() {
    let within = judge(&ladder(0.029, -0.079, 0.0149, false));
    assert!(within[0].meets() && within[1].meets(), "{within:?}");
    assert!((within[1].max_velocity_err - 0.079).abs() < 1e-12);
    for (power, velocity, u, part) in [
        (0.031, 0.0, 0.0, "power +3.1 %"),
        (0.0, 0.081, 0.0, "velocity +8.1 %"),
        (0.0, 0.0, -0.016, "U at w = 0.5 -0.016"),
    ] {
        let judged = judge(&ladder(power, velocity, u, false));
        assert!(!judged[1].meets());
        assert_eq!(judged[1].failures.len(), 1, "{:?}", judged[1].failures);
        assert!(
            judged[1].failures[0].contains(part),
            "{:?}",
            judged[1].failures
        );
        assert!(judged[1].ranking_unchanged);
    }
    // A chaotic reference (10 % spread) lets a 5 % change through: the difference is within
    // the ensembles' 95 % half-widths.
    assert!(judge(&ladder(0.05, 0.05, 0.03, true))[1].meets());
    // Pushing action 0's U below action 1's reorders two actions the finest setting resolves.
    let reordered = judge(&ladder(0.0, 0.0, -0.25, false));
    assert!(!reordered[1].ranking_unchanged);
    assert!(reordered[1]
        .failures
        .iter()
        .any(|f| f.contains("rank 31 > 10 (finest: 10 > 31)")));
    // Two actions 0.01 apart are a tie at the criterion's resolution: swapping them is no
    // failure (each U moved by 0.006, within the tolerance).
    let mut tie = ladder(0.0, 0.0, 0.0, false);
    tie.actions[1].return_u = vec![ensemble(0.59, 0.0)];
    tie.actions[2].return_u = vec![ensemble(0.594, 0.0)];
    tie.actions[3].return_u = vec![ensemble(0.596, 0.0)];
    assert!(judge(&tie)[1].meets(), "{:?}", judge(&tie)[1]);
    assert_eq!(
        (POWER_TOLERANCE, VELOCITY_TOLERANCE, RETURN_TOLERANCE),
        (0.03, 0.08, 0.015)
    );
}

/// Rows of a CSV as maps from column name to text.
fn read_csv(path: &Path) -> Vec<HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|line| {
            header
                .iter()
                .cloned()
                .zip(line.split(',').map(String::from))
                .collect()
        })
        .collect()
}

fn num(row: &HashMap<String, String>, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|_| panic!("{key}: {}", row[key]))
}

/// Where the reference ensemble of `quantity` is chaotic: the difference of the means within the
/// two 95 % half-widths added in quadrature.
fn insignificant(
    reference: &HashMap<String, String>,
    row: &HashMap<String, String>,
    quantity: &str,
) -> bool {
    let half = |r: &HashMap<String, String>| {
        (num(r, &format!("{quantity}_ci_high")) - num(r, &format!("{quantity}_ci_low"))) / 2.0
    };
    num(reference, &format!("{quantity}_spread")) >= STEADY_SPREAD
        && (num(row, &format!("{quantity}_mean")) - num(reference, &format!("{quantity}_mean")))
            .abs()
            <= half(reference).hypot(half(row))
}

/// The ladder of the shipped model against 0.25 ms Euler, the criterion asserted on its tables.
#[test]
fn the_shipped_model_meets_the_criterion() {
    let dir = scratch("converge-shipped");
    let out = dir.join("ladder");
    let output = snakegait(&[
        "converge",
        "--timesteps-ms",
        "0.25",
        "--starts",
        "4",
        "--switching",
        "2",
        "--switching-slots",
        "6",
        "--out",
        out.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(
        stdout.contains("(finest)") && stdout.contains("(model)"),
        "{stdout}"
    );
    for file in ["converge.svg", "converge.png"] {
        assert!(out.join("figures").join(file).is_file(), "{file}");
    }
    // the finest setting against itself: no difference, at any floor
    assert!(
        stdout.lines().any(|l| l.starts_with("Euler 0.25 ms")
            && l.contains("mean |dU| 0.0000")
            && l.ends_with("meets")),
        "{stdout}"
    );
    let switching = read_csv(&out.join("converge_switching.csv"));
    // 2 sequences x 2 settings x the schedules' 3 weights
    assert_eq!(switching.len(), 12);
    let settings = read_csv(&out.join("converge_settings.csv"));
    let own = settings.iter().find(|r| r["model_own"] == "true").unwrap();
    assert_eq!(own["meets_criterion"], "true", "{own:?}");
    let actions = read_csv(&out.join("converge_actions.csv"));
    let finest = |freq: &str| {
        actions
            .iter()
            .find(|r| r["timestep_ms"] == "0.25" && r["freq_deg"] == freq)
            .unwrap()
    };
    let is_own = |r: &&HashMap<String, String>| r["timestep_ms"] == own["timestep_ms"];
    for row in actions.iter().filter(is_own) {
        let reference = finest(&row["freq_deg"]);
        for (quantity, tolerance) in [
            ("power_w", POWER_TOLERANCE),
            ("velocity_mps", VELOCITY_TOLERANCE),
        ] {
            let err = num(row, &format!("{quantity}_mean"))
                / num(reference, &format!("{quantity}_mean"))
                - 1.0;
            assert!(
                err.abs() <= tolerance || insignificant(reference, row, quantity),
                "{quantity} {row:?}"
            );
        }
    }
    let returns = read_csv(&out.join("converge_returns.csv"));
    for row in returns.iter().filter(is_own) {
        let reference = returns
            .iter()
            .find(|r| {
                r["timestep_ms"] == "0.25"
                    && r["weight"] == row["weight"]
                    && r["freq_deg"] == row["freq_deg"]
            })
            .unwrap();
        let err = num(row, "return_u_mean") - num(reference, "return_u_mean");
        assert!(
            err.abs() <= RETURN_TOLERANCE || insignificant(reference, row, "return_u"),
            "{row:?}"
        );
    }
    // Every pair the finest setting resolves (disjoint intervals, more than the tolerance apart)
    // keeps its order at every weight.
    let at = |timestep: &str, weight: &str| -> Vec<&HashMap<String, String>> {
        returns
            .iter()
            .filter(|r| r["timestep_ms"] == timestep && r["weight"] == weight)
            .collect()
    };
    for weight in ["0.1", "0.5", "0.9"] {
        let (fine, mine) = (at("0.25", weight), at(&own["timestep_ms"], weight));
        assert_eq!(fine.len(), 5);
        for i in 0..fine.len() {
            for j in i + 1..fine.len() {
                let (a, b) = (fine[i], fine[j]);
                let disjoint = num(a, "return_u_ci_low") > num(b, "return_u_ci_high")
                    || num(b, "return_u_ci_low") > num(a, "return_u_ci_high");
                let gap = num(a, "return_u_mean") - num(b, "return_u_mean");
                if disjoint && gap.abs() > RETURN_TOLERANCE {
                    let own_gap = num(mine[i], "return_u_mean") - num(mine[j], "return_u_mean");
                    assert_eq!(gap > 0.0, own_gap > 0.0, "w = {weight}: {a:?} vs {b:?}");
                }
            }
        }
    }
    // Steady and chaotic gaits as measured and documented (models/README.md): the slow gaits
    // repeat to well under 1 % whatever the start, F = 31 does not.
    let spread = |freq: &str| {
        let row = actions
            .iter()
            .filter(is_own)
            .find(|r| r["freq_deg"] == freq)
            .unwrap();
        num(row, "velocity_mps_spread").max(num(row, "power_w_spread"))
    };
    assert!(
        spread("10.0") < STEADY_SPREAD,
        "F = 10 spread {}",
        spread("10.0")
    );
    assert!(
        spread("31.0") >= STEADY_SPREAD,
        "F = 31 spread {}",
        spread("31.0")
    );
    let own_actions: Vec<_> = actions.iter().filter(is_own).collect();
    assert_eq!(
        own_actions.iter().filter(|r| r["steady"] == "true").count(),
        own_actions
            .iter()
            .filter(|r| num(r, "velocity_mps_spread").max(num(r, "power_w_spread")) < STEADY_SPREAD)
            .count()
    );
    for row in &own_actions {
        let record = ActionRecord {
            setting: 0,
            freq_deg: num(row, "freq_deg"),
            power_w: spread_only(num(row, "power_w_spread")),
            velocity_mps: spread_only(num(row, "velocity_mps_spread")),
            return_u: Vec::new(),
        };
        assert_eq!(steady(&record), row["steady"] == "true");
    }
}

fn spread_only(spread: f64) -> Ensemble {
    Ensemble {
        mean: 1.0,
        ci_low: 1.0,
        ci_high: 1.0,
        spread,
    }
}

#[test]
fn the_5ms_euler_variant_fails_the_criterion() {
    let dir = scratch("converge-5ms");
    let xml = std::fs::read_to_string("models/snake8.xml").unwrap();
    let coarse = with_attribute(
        &with_attribute(&xml, "timestep", "0.005"),
        "integrator",
        "Euler",
    );
    let model = dir.join("snake8_5ms.xml");
    std::fs::write(&model, coarse).unwrap();
    let output = snakegait(&[
        "converge",
        "--model",
        model.to_str().unwrap(),
        "--timesteps-ms",
        "0.25",
        "--starts",
        "4",
        "--switching",
        "3",
        "--switching-slots",
        "8",
    ]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    for needle in [
        "snake8_5ms.xml",
        "Euler 5 ms does not meet the convergence criterion against",
        "velocity",
        "w = 0.5: actions rank",
    ] {
        assert!(stderr.contains(needle), "'{needle}' missing: {stderr}");
    }
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(stdout.contains("fails (model)"));
    // switching sequences: 5 ms departs from 0.25 ms by more than the chaos floor allows
    let switching = stdout
        .lines()
        .find(|l| l.starts_with("Euler 5 ms") && l.contains("mean |dU|"))
        .unwrap_or_else(|| panic!("{stdout}"));
    assert!(switching.ends_with("fails"), "{switching}");
}

fn switching_record(setting: usize, starts: &[f64]) -> SwitchingRecord {
    SwitchingRecord {
        setting,
        sequence: 0,
        returns_u: vec![starts.to_vec()],
    }
}

/// The switching criterion on known answers: the floor is the finest setting's mean |U(start k)
/// - U(start 0)|, a setting's error its mean |dU| start by start.
#[test]
fn switching_judgement_compares_with_the_chaos_floor() {
    let mut ladder = ladder(0.0, 0.0, 0.0, false);
    ladder.settings.push(setting(0.002));
    ladder.sequences = vec![("given".into(), vec![10.0, 31.0])];
    ladder.switching = vec![
        switching_record(0, &[0.50, 0.52, 0.48]),
        switching_record(1, &[0.53, 0.55, 0.51]),
        switching_record(2, &[0.56, 0.58, 0.54]),
    ];
    let judged = judge_switching(&ladder).unwrap();
    for j in &judged {
        assert!((j.floor[0] - 0.02).abs() < 1e-12, "{j:?}");
    }
    assert_eq!(judged[0].mean_abs_err, [0.0]);
    assert!((judged[1].mean_abs_err[0] - 0.03).abs() < 1e-12);
    assert!((judged[2].max_abs_err[0] - 0.06).abs() < 1e-12);
    // 0.03 <= 1.5 x 0.02 + 0.002; 0.06 is not
    assert_eq!(
        judged.iter().map(|j| j.meets()).collect::<Vec<_>>(),
        [true, true, false]
    );
    // per weight: within the floor at w = 0.5, ten floors off at w = 0.1, so it fails
    ladder.weights = vec![0.1, 0.5];
    let two = |setting, low: &[f64], half: &[f64]| SwitchingRecord {
        setting,
        sequence: 0,
        returns_u: vec![low.to_vec(), half.to_vec()],
    };
    ladder.switching = vec![
        two(0, &[0.70, 0.71, 0.69], &[0.50, 0.52, 0.48]),
        two(1, &[0.80, 0.81, 0.79], &[0.50, 0.52, 0.48]),
        two(2, &[0.70, 0.71, 0.69], &[0.53, 0.55, 0.51]),
    ];
    let judged = judge_switching(&ladder).unwrap();
    assert!((judged[1].mean_abs_err[0] - 0.1).abs() < 1e-12);
    assert_eq!(judged[1].worst(), 0);
    assert_eq!(
        judged.iter().map(|j| j.meets()).collect::<Vec<_>>(),
        [true, false, true]
    );
    ladder.switching.clear();
    assert_eq!(judge_switching(&ladder), None);
}

/// The MJCF text with the `<option>` attribute `name` set to `value` (added when absent).
fn with_attribute(xml: &str, name: &str, value: &str) -> String {
    let option = xml
        .find("<option")
        .expect("the model has an <option> element");
    let key = format!(" {name}=\"");
    match xml[option..].find(&key) {
        Some(at) => {
            let start = option + at + key.len();
            let end = start + xml[start..].find('"').unwrap();
            format!("{}{value}{}", &xml[..start], &xml[end..])
        }
        None => xml.replacen("<option", &format!("<option {name}=\"{value}\""), 1),
    }
}
