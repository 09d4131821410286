//! Gait animations (README, "Figures"): the links' side view (x-z) or top view (x-y) as an
//! animated SVG (SMIL, no script), one frame per control step, played at real-time speed.

use super::OutputFile;
use crate::records::{OptimumHorizon, OptimumPolicy, OptimumRecord, PoseRecord, RunDescription};
use std::fmt::Write;

/// One frame: the links' (x, z), head first, metres.
pub(crate) type Frame = Vec<[f64; 2]>;

const WIDTH_PX: f64 = 900.0;

/// Which plane an animation shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum View {
    /// x right, z up, above the floor line: frames are (x, z).
    Side,
    /// x right, y up, seen from above: frames are (x, y); sideways motion and rolling show here.
    Top,
}

/// The animated SVG of `frames`, `dt_s` apart, titled `title`, seen from the side.
///
/// ```
/// let frames = vec![vec![[0.0, 0.03], [-0.065, 0.03]], vec![[0.01, 0.03], [-0.055, 0.04]]];
/// let svg = snakegait::report::animation::animated_svg("test", &frames, 0.05);
/// assert!(svg.contains("<animate") && svg.contains("dur=\"0.100s\""));
/// ```
#[must_use]
pub fn animated_svg(title: &str, frames: &[Frame], dt_s: f64) -> String {
    animated_view_svg(title, frames, dt_s, View::Side)
}

/// The animated SVG of `frames` in `view`.
///
/// ```
/// use snakegait::report::animation::{animated_view_svg, View};
/// let frames = vec![vec![[0.0, -0.2], [-0.065, -0.2]], vec![[0.0, 0.3], [-0.065, 0.3]]];
/// assert!(animated_view_svg("test", &frames, 0.05, View::Top).contains("top view"));
/// ```
#[must_use]
pub fn animated_view_svg(title: &str, frames: &[Frame], dt_s: f64, view: View) -> String {
    let points = frames.iter().flatten();
    let (x_lo, x_hi) = points
        .clone()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p[0]), hi.max(p[0]))
        });
    let margin = 0.05;
    // the vertical coordinate's range: from the floor up in a side view, the body's in a top one
    let (v_lo, v_hi) = match view {
        View::Side => (0.0, points.fold(0.05_f64, |hi, p| hi.max(p[1])) + margin),
        View::Top => {
            let (lo, hi) = points.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p[1]), hi.max(p[1]))
            });
            (lo - margin, hi + margin)
        }
    };
    let (x0, x1) = (x_lo - margin, x_hi + margin);
    let scale = WIDTH_PX / (x1 - x0).max(1e-6);
    let height_px = ((v_hi - v_lo) * scale).max(120.0) + 60.0;
    let ground = height_px - 30.0;
    let map = |p: &[f64; 2]| ((p[0] - x0) * scale, ground - (p[1] - v_lo) * scale);
    let polyline = |frame: &Frame| {
        frame
            .iter()
            .map(|p| {
                let (x, y) = map(p);
                format!("{x:.1},{y:.1}")
            })
            .collect::<Vec<_>>()
            .join(" ")
    };
    let duration = dt_s * frames.len() as f64;
    let (plane, floor_line) = match view {
        View::Side => (
            "side view (x right, z up)",
            format!("<line x1=\"0\" y1=\"{ground:.1}\" x2=\"{WIDTH_PX}\" y2=\"{ground:.1}\" stroke=\"#999999\" stroke-width=\"2\"/>\n"),
        ),
        View::Top => ("top view (x right, y up)", String::new()),
    };
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{WIDTH_PX}\" height=\"{height_px:.0}\" \
         viewBox=\"0 0 {WIDTH_PX} {height_px:.0}\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"10\" y=\"20\" font-family=\"DejaVu Sans, sans-serif\" font-size=\"15\">{}</text>\n\
         <text x=\"10\" y=\"{:.0}\" font-family=\"DejaVu Sans, sans-serif\" font-size=\"12\">{plane}, {} frames of {} s, real time; 0.1 m = {:.0} px</text>\n{floor_line}",
        super::page::escape(title),
        height_px - 8.0,
        frames.len(),
        dt_s,
        0.1 * scale
    );
    let first = frames.first().map(polyline).unwrap_or_default();
    let values: Vec<String> = frames.iter().map(polyline).collect();
    let _ = writeln!(
        svg,
        "<polyline fill=\"none\" stroke=\"#0072B2\" stroke-width=\"6\" stroke-linejoin=\"round\" points=\"{first}\">\
         <animate attributeName=\"points\" dur=\"{duration:.3}s\" repeatCount=\"indefinite\" calcMode=\"discrete\" values=\"{}\"/></polyline>",
        values.join(";")
    );
    svg + "</svg>\n"
}

/// The frames of every recorded episode in `poses` (sorted by method, scenario, episode, frame,
/// link), with a file stem and title each.
pub(crate) fn animations(run: &RunDescription, poses: &[PoseRecord]) -> Vec<OutputFile> {
    let mut out = Vec::new();
    for episode in poses
        .chunk_by(|a, b| (a.method, a.scenario, a.episode) == (b.method, b.scenario, b.episode))
    {
        let first = &episode[0];
        let scenario = &run.scenarios[first.scenario];
        let phase = scenario.phase_of(first.episode, run.episodes);
        let frames: Vec<Frame> = episode
            .chunk_by(|a, b| a.frame == b.frame)
            .map(|frame| frame.iter().map(|r| [r.x_m, r.z_m]).collect())
            .collect();
        let title = format!(
            "{} greedy policy, seed 0, {} {} (w = {}), after episode {}",
            first.method.name(),
            scenario.name,
            phase.name,
            phase.weight,
            first.episode
        );
        out.push(OutputFile {
            name: format!(
                "figures/anim_{}_{}_{}.svg",
                first.method.name(),
                scenario.name,
                phase.name
            ),
            bytes: animated_svg(&title, &frames, run.setup.control_dt_s).into_bytes(),
        });
    }
    out
}

/// The gait animation of the optimum sequence to the goal at every weight whose record has
/// poses (`figures/anim_optimum_w<weight>.svg`): what the best gait a search finds looks like.
pub(crate) fn optimum_animations(
    run: &RunDescription,
    optimum: &[OptimumRecord],
) -> Vec<OutputFile> {
    optimum
        .iter()
        .filter(|r| {
            r.policy == OptimumPolicy::Sequence
                && r.horizon == OptimumHorizon::Goal
                && !r.poses.is_empty()
        })
        .map(|r| {
            let title = format!(
                "The optimum sequence at w = {} from rest, shipped step: mean U {:.4} (reference step {:.4})",
                r.weight, r.shipped_return_u, r.return_u
            );
            OutputFile {
                name: format!("figures/anim_optimum_w{}.svg", r.weight),
                bytes: animated_svg(&title, &r.poses, run.setup.control_dt_s).into_bytes(),
            }
        })
        .collect()
}
