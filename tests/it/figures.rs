//! Figures and the report page of `experiments/smoke.toml`'s results: every figure exists, parses
//! and holds its series; the page opens in a real headless Chromium with every figure and the
//! claims table.

use crate::common::{assert_success, scratch, snakegait};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

const FIGURES: [&str; 7] = [
    "fig2_joint_angles",
    "fig3_memberships",
    "fig7_scatter",
    "fig8_learning_curves",
    "fig9_boxplots",
    "front",
    "yardstick",
];

/// Okabe-Ito colour of FI-MORL and FI-SORL in the figures.
const FI_MORL: &str = "#D55E00";
const FI_SORL: &str = "#0072B2";

/// The smoke results on the coarse 5 ms variant (figures and page, not physics), run once for all
/// tests of this file.
fn results() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = scratch("figures").join("smoke");
        let output = snakegait(&[
            "run",
            "experiments/smoke.toml",
            "--quiet",
            "--set",
            "physics.timestep_s=0.005",
            // the optimum's reference step twice as fine as the run's, not five times: the
            // yardstick's figure and animations need an optimum, not an accurate one
            "--set",
            "optimum.reference_timestep_s=0.0025",
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert_success(&output);
        dir
    })
}

fn svg(stem: &str) -> String {
    std::fs::read_to_string(results().join("figures").join(format!("{stem}.svg"))).unwrap()
}

/// Data polylines (more than two points: legend samples have two) of one stroke colour.
fn data_paths(svg: &str, colour: &str) -> usize {
    let document = roxmltree::Document::parse(svg).unwrap();
    document
        .descendants()
        .filter(|n| n.has_tag_name("polyline") && n.attribute("stroke") == Some(colour))
        .filter(|n| {
            n.attribute("points")
                .unwrap_or("")
                .split_whitespace()
                .count()
                > 2
        })
        .count()
}

#[test]
fn every_figure_exists_as_svg_and_png_and_parses() {
    for stem in FIGURES {
        let svg = svg(stem);
        let document = roxmltree::Document::parse(&svg).unwrap_or_else(|e| panic!("{stem}: {e}"));
        let root = document.root_element();
        assert_eq!(root.tag_name().name(), "svg", "{stem}");
        let (width, height): (u32, u32) = (
            root.attribute("width").unwrap().parse().unwrap(),
            root.attribute("height").unwrap().parse().unwrap(),
        );
        // every figure has a title with its number and labelled axes
        assert!(
            document
                .descendants()
                .filter(|n| n.has_tag_name("text"))
                .count()
                > 10,
            "{stem} has too little text"
        );
        let png =
            std::fs::File::open(results().join("figures").join(format!("{stem}.png"))).unwrap();
        let mut reader = png::Decoder::new(png).read_info().unwrap();
        let mut pixels = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut pixels).unwrap();
        assert_eq!((info.width, info.height), (width, height), "{stem}");
        // not blank: dark pixels (axes, glyphs) on the white background
        let dark = pixels[..info.buffer_size()]
            .chunks(3)
            .filter(|p| p.iter().all(|&c| c < 80))
            .count();
        assert!(dark > 500, "{stem}: {dark} dark pixels");
    }
    // the smoke run is not an epsilon sweep: no Fig. 10, and the page says why
    assert!(!results().join("figures/fig10_epsilon.svg").exists());
    let page = std::fs::read_to_string(results().join("report.html")).unwrap();
    assert!(page.contains("figure fig10_epsilon: the run is not an epsilon sweep"));
}

#[test]
fn fig8_has_one_path_per_method_and_panel_and_fig7_one_point_per_episode() {
    // two scenarios x (training, greedy)
    let fig8 = svg("fig8_learning_curves");
    for colour in [
        "#D55E00", "#0072B2", "#009E73", "#E69F00", "#56B4E9", "#CC79A7",
    ] {
        assert_eq!(data_paths(&fig8, colour), 4, "{colour}");
    }
    // three panels (the shared w = 0.5 phase, then each scenario's after), 20 episodes x 2 seeds
    let fig7 = roxmltree::Document::parse(&svg("fig7_scatter"))
        .unwrap()
        .descendants()
        .fold([0, 0], |[morl, sorl], n| {
            let point = n.has_tag_name("circle") && n.attribute("r") == Some("2");
            match n.attribute("fill") {
                Some(FI_MORL) if point => [morl + 1, sorl],
                Some(FI_SORL) if point => [morl, sorl + 1],
                _ => [morl, sorl],
            }
        });
    assert_eq!(fig7, [3 * 20 * 2, 3 * 20 * 2]);
}

/// Headless Chromium with the flags this machine needs (no sandbox as root, no background
/// networking on a closed network).
fn chromium(args: &[&str]) -> Option<std::process::Output> {
    let binary = ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .into_iter()
        .find(|b| Path::new(b).exists());
    let Some(binary) = binary else {
        assert!(
            std::env::var_os("CI").is_none(),
            "chromium is missing but CI is set: .ci/run installs it"
        );
        println!("skipped: chromium is not installed (apt-get install chromium)");
        return None;
    };
    let profile = scratch("chromium-profile");
    let output = Command::new(binary)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            &format!("--user-data-dir={}", profile.display()),
        ])
        .args(args)
        .output()
        .expect("chromium runs");
    Some(output)
}

#[test]
fn the_report_page_renders_in_a_real_browser() {
    let page = format!(
        "file://{}",
        results()
            .join("report.html")
            .canonicalize()
            .unwrap()
            .display()
    );
    let shot = scratch("screenshot").join("page.png");
    let Some(output) = chromium(&[
        "--window-size=1400,2000",
        &format!("--screenshot={}", shot.display()),
        &page,
    ]) else {
        return;
    };
    assert!(
        shot.exists(),
        "no screenshot: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let mut reader = png::Decoder::new(std::fs::File::open(&shot).unwrap())
        .read_info()
        .unwrap();
    let mut pixels = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut pixels).unwrap();
    let channels = info.color_type.samples();
    let frame = &pixels[..info.buffer_size()];
    let distinct: std::collections::BTreeSet<&[u8]> = frame.chunks(channels).collect();
    let non_white = frame
        .chunks(channels)
        .filter(|p| p[..3].iter().any(|&c| c < 200))
        .count();
    assert!(
        distinct.len() > 50,
        "{} colours: blank page",
        distinct.len()
    );
    assert!(non_white > 10_000, "{non_white} non-white pixels");
    // the DOM as the browser built it holds every figure, the claims table and the verdicts
    let dom = chromium(&["--dump-dom", &page]).unwrap();
    let dom = String::from_utf8_lossy(&dom.stdout);
    for stem in FIGURES {
        assert!(
            dom.contains(&format!("<figure id=\"{stem}\"><svg")),
            "{stem} missing"
        );
    }
    assert!(dom.contains("<table id=\"claims\">"));
    assert!(dom.contains("class=\"verdict "), "no verdict cells");
    assert!(dom.contains("<ul id=\"skipped\">"));
}

/// The number of frames of an animated side view, and checks that it is one.
fn frames(svg: &str) -> usize {
    let document = roxmltree::Document::parse(svg).unwrap();
    let animate = document
        .descendants()
        .find(|n| n.has_tag_name("animate"))
        .expect("an <animate> element");
    assert_eq!(animate.attribute("attributeName"), Some("points"));
    animate.attribute("values").unwrap().split(';').count()
}

#[test]
fn each_method_scenario_and_phase_has_a_gait_animation() {
    use polars::prelude::{ParquetReader, SerReader};
    let poses = std::fs::File::open(results().join("poses.parquet")).unwrap();
    let poses = ParquetReader::new(poses).finish().unwrap();
    for method in crate::common::SMOKE_METHODS {
        for scenario in ["to_0.9", "to_0.1"] {
            for phase in ["before", "after"] {
                let svg = svg(&format!("anim_{method}_{scenario}_{phase}"));
                let n = frames(&svg);
                // one frame per control step of the recorded episode, and the start pose
                let recorded = poses
                    .column("method")
                    .unwrap()
                    .str()
                    .unwrap()
                    .iter()
                    .zip(poses.column("scenario").unwrap().str().unwrap().iter())
                    .zip(poses.column("episode").unwrap().i64().unwrap().iter())
                    .filter(|((m, s), e)| {
                        *m == Some(method)
                            && *s == Some(scenario)
                            && *e == Some(if phase == "before" { 19 } else { 39 })
                    })
                    .count();
                assert_eq!(n * 9, recorded, "{method} {scenario} {phase}");
                assert!(n > 10, "{method} {scenario} {phase}: {n} frames");
            }
        }
    }
    let page = std::fs::read_to_string(results().join("report.html")).unwrap();
    assert!(page.contains("figures/anim_FI-MORL_to_0.9_after.svg"));
}

#[test]
fn the_optimum_sequence_at_each_trained_weight_has_a_gait_animation() {
    let poses = crate::common::read_parquet(&results().join("optimum_poses.parquet"));
    let page = std::fs::read_to_string(results().join("report.html")).unwrap();
    let weights = poses.column("weight").unwrap().f64().unwrap();
    for w in [0.1, 0.5, 0.9] {
        let name = format!("anim_optimum_w{w}");
        let n = frames(&svg(&name));
        let recorded = weights.iter().filter(|x| *x == Some(w)).count();
        assert_eq!(n * 9, recorded, "w = {w}");
        // the sequence to the goal, played from rest: one frame per control step of its slots,
        // and the start pose
        // 10 control steps per 0.5 s slot and the start pose: the episode from rest to the goal
        // (at the shipped step; a sequence found at the reference step may reach it sooner or
        // later there)
        assert_eq!((n - 1) % 10, 0, "w = {w}: {n} frames");
        assert!(n > 10, "w = {w}: {n} frames");
        assert!(page.contains(&format!("figures/{name}.svg")), "{name}");
    }
}

#[test]
fn rollout_animates_its_gait_at_one_frame_per_control_step() {
    let path = scratch("animate").join("f22.svg");
    let output = snakegait(&[
        "rollout",
        "--freq-deg",
        "22",
        "--slots",
        "4",
        "--animate",
        path.to_str().unwrap(),
    ]);
    assert_success(&output);
    let svg = std::fs::read_to_string(&path).unwrap();
    // 4 slots x 10 control steps, and the start pose; 41 x 0.05 s
    assert_eq!(frames(&svg), 41);
    assert!(svg.contains("dur=\"2.050s\""));
}
