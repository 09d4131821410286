//! `report.html`: one self-contained page per results folder (README, "Report page"): the run's
//! summary, Table 4 and re-convergence with their intervals, the claims with verdicts (colour and
//! word), every figure inline as SVG with a caption, and what was skipped and why. No scripts, no
//! network: it opens from disk in any browser.

use super::claims::ClaimRow;
use super::figures::FigureFiles;
use crate::records::io::Columns;
use crate::records::manifest::Clips;
use crate::records::Method;
use polars::prelude::DataFrame;
use std::fmt::Write;
use std::path::Path;

/// Text for HTML.
///
/// ```
/// assert_eq!(snakegait::report::page::escape("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
/// ```
#[must_use]
pub fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn number(value: Option<f64>, digits: usize) -> String {
    value.map_or("–".into(), |v| format!("{v:.digits$}"))
}

/// A table of `frame`'s columns: plain columns as they are, and each `(label, metric, digits)`
/// as "mean [ci_low, ci_high]".
fn table(frame: &DataFrame, keys: &[&str], metrics: &[(&str, &str, usize)]) -> String {
    let columns = Columns::new(Path::new("table"), frame);
    let mut html = String::from("<table><thead><tr>");
    for key in keys {
        let _ = write!(html, "<th>{}</th>", escape(key));
    }
    for (label, _, _) in metrics {
        let _ = write!(html, "<th>{}</th>", escape(label));
    }
    html += "</tr></thead><tbody>";
    let text: Vec<Vec<String>> = keys
        .iter()
        .map(|k| {
            columns
                .str(k)
                .or_else(|_| {
                    columns
                        .f64(k)
                        .map(|v| v.iter().map(|x| format!("{x}")).collect())
                })
                .unwrap_or_default()
        })
        .collect();
    let optional = |name: &str| -> Vec<Option<f64>> {
        frame
            .column(name)
            .ok()
            .and_then(|c| c.f64().ok().map(|v| v.iter().collect()))
            .unwrap_or_else(|| vec![None; frame.height()])
    };
    let values: Vec<[Vec<Option<f64>>; 3]> = metrics
        .iter()
        .map(|(_, m, _)| {
            [
                optional(&format!("{m}_mean")),
                optional(&format!("{m}_ci_low")),
                optional(&format!("{m}_ci_high")),
            ]
        })
        .collect();
    for row in 0..frame.height() {
        html += "<tr>";
        for column in &text {
            let _ = write!(
                html,
                "<td>{}</td>",
                escape(column.get(row).map_or("", String::as_str))
            );
        }
        for ((_, _, digits), [mean, low, high]) in metrics.iter().zip(&values) {
            let _ = write!(
                html,
                "<td>{} <span class=\"ci\">[{}, {}]</span></td>",
                number(mean[row], *digits),
                number(low[row], *digits),
                number(high[row], *digits)
            );
        }
        html += "</tr>";
    }
    html + "</tbody></table>"
}

fn claims_table(claims: &[ClaimRow]) -> String {
    let mut html = String::from(
        "<table id=\"claims\"><thead><tr><th>claim</th><th>scenario</th><th>phase</th><th>metric</th>\
         <th>A</th><th>B</th><th>paper</th><th>A mean [95 % CI]</th><th>B mean [95 % CI]</th>\
         <th>difference [95 % CI]</th><th>P(A better)</th><th>verdict</th></tr></thead><tbody>",
    );
    for (c, n) in claims
        .iter()
        .filter_map(|c| c.numbers.as_ref().map(|n| (c, n)))
    {
        let _ = write!(
            html,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>\
             <td>{:.4} <span class=\"ci\">[{:.4}, {:.4}]</span></td>\
             <td>{:.4} <span class=\"ci\">[{:.4}, {:.4}]</span></td>\
             <td>{:.4} <span class=\"ci\">[{:.4}, {:.4}]</span></td><td>{}</td>\
             <td class=\"verdict {}\">{}</td></tr>",
            c.claim,
            escape(&c.scenario),
            escape(&c.phase),
            escape(&c.metric),
            escape(&c.method_a),
            escape(&c.method_b),
            escape(&c.paper_value),
            n.a.mean,
            n.a.ci_low,
            n.a.ci_high,
            n.b.mean,
            n.b.ci_low,
            n.b.ci_high,
            n.diff.0,
            n.diff.1,
            n.diff.2,
            number(n.prob_improvement, 2),
            c.verdict,
            c.verdict
        );
    }
    html + "</tbody></table>"
}

/// The summary's row of stills: each method's gait at the end of its first scenario's last phase,
/// linking its clip (none without clips).
fn stills_row(clips: Option<&Clips>) -> String {
    let Some(clips) = clips.filter(|c| !c.rendered.is_empty()) else {
        return String::new();
    };
    let mut row = String::from("<tr><th>gaits (rendered)</th><td id=\"stills\">");
    let first_scenario = &clips.rendered[0].scenario;
    // the clips are in method order, so each method's are together
    let mut methods: Vec<Method> = clips.rendered.iter().map(|c| c.method).collect();
    methods.dedup();
    for method in methods {
        let Some(clip) = (clips.rendered.iter().rev())
            .find(|c| c.method == method && c.scenario == *first_scenario)
        else {
            continue;
        };
        let _ = write!(
            row,
            "<figure style=\"display:inline-block;margin:0 6px\"><a href=\"{}\"><img src=\"{}\" width=\"{}\" alt=\"{} {} {}\"></a><figcaption>{} ({})</figcaption></figure>",
            escape(&clip.clip),
            escape(&clip.still),
            clips.width.min(240),
            escape(method.name()),
            escape(&clip.scenario),
            escape(&clip.phase),
            escape(method.name()),
            escape(&clip.phase),
        );
    }
    row + "</td></tr>"
}

/// The rendered clips, linked: one per method, scenario and phase.
fn clips_section(clips: Option<&Clips>) -> String {
    let Some(clips) = clips else {
        return String::new();
    };
    let mut html = format!(
        "<h2>Rendered clips</h2>\n<p>Seed {}'s greedy policy at the end of each phase, from rest to the goal, rendered by MuJoCo (README, \"Rendering\"): {} camera, {} x {} pixels, {} frames per second of simulated time (animated PNG, plays in any browser).</p>\n<ul id=\"clips\">",
        clips.seed,
        escape(&clips.camera),
        clips.width,
        clips.height,
        clips.fps
    );
    for clip in &clips.rendered {
        let _ = write!(
            html,
            "<li>{} {} {}: <a href=\"{}\">clip</a>, <a href=\"{}\">still</a></li>",
            escape(clip.method.name()),
            escape(&clip.scenario),
            escape(&clip.phase),
            escape(&clip.clip),
            escape(&clip.still)
        );
    }
    if let Some(reason) = &clips.skipped {
        let _ = write!(html, "<li>none rendered: {}</li>", escape(reason));
    }
    html + "</ul>\n"
}

/// Everything the page shows.
pub(crate) struct PageInputs<'a> {
    /// `manifest.json`.
    pub manifest: &'a crate::records::manifest::Manifest,
    /// Table 4.
    pub table4: &'a DataFrame,
    /// `steady_state.csv`'s frame.
    pub steady_state: &'a DataFrame,
    /// The claims.
    pub claims: &'a [ClaimRow],
    /// The drawn figures.
    pub figures: &'a [FigureFiles],
    /// Figures not drawn, with the reason.
    pub skipped_figures: &'a [super::figures::Skipped],
    /// The gait animations (linked, not inlined: they are large).
    pub animations: &'a [super::OutputFile],
}

/// The page.
pub(crate) fn page(inputs: &PageInputs<'_>) -> String {
    let m = inputs.manifest;
    let name = &m.records.name;
    // this project's learners are marked as ours wherever the page lists the run's learners
    let methods: Vec<String> = (m.records.methods.iter())
        .map(|x| match x.learner().origin {
            crate::agents::registry::Origin::Ours => format!("{} (ours)", x.name()),
            crate::agents::registry::Origin::Paper => x.name().to_string(),
        })
        .collect();
    let velocity_point = match &m.config["velocity_point"] {
        serde_json::Value::String(point) => point.clone(),
        _ => "–".into(),
    };
    let mut html = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>snakegait: {}</title>\
         <style>body{{font-family:DejaVu Sans,Arial,sans-serif;margin:2em;max-width:1400px;color:#111}}\
         table{{border-collapse:collapse;margin:1em 0;font-size:13px}}th,td{{border:1px solid #bbb;padding:3px 6px;text-align:left}}\
         th{{background:#eee}}.ci{{color:#555}}.verdict{{font-weight:bold}}\
         .holds{{background:#b7e4c7}}.fails{{background:#f4b6b6}}.inconclusive{{background:#fde7a9}}\
         figure{{margin:2em 0}}figcaption{{font-size:14px;color:#333}}svg{{max-width:100%;height:auto}}</style></head><body>\n",
        escape(name)
    );
    let _ = write!(
        html,
        "<h1>snakegait results: {}</h1>\n<table id=\"summary\"><tbody>\
         <tr><th>config</th><td>{}</td></tr><tr><th>overrides</th><td>{}</td></tr>\
         <tr><th>methods</th><td>{}</td></tr><tr><th>seeds</th><td>{}</td></tr>\
         <tr><th>episodes</th><td>{}</td></tr><tr><th>velocity point</th><td>{}</td></tr>\
         <tr><th>snakegait / MuJoCo</th><td>{} / {}</td></tr><tr><th>threads</th><td>{}</td></tr>\
         <tr><th>wall time (s)</th><td>{}</td></tr><tr><th>git commit</th><td>{}</td></tr>{}\
         </tbody></table>\n",
        escape(name),
        escape(&m.info.config_file),
        escape(&m.info.overrides.join(" ")),
        escape(&methods.join(", ")),
        m.records.seeds,
        m.records.episodes,
        escape(&velocity_point),
        escape(&m.versions.snakegait),
        escape(&m.versions.mujoco),
        m.threads,
        m.wall_time_s,
        escape(m.git_commit.as_deref().unwrap_or("–")),
        stills_row(m.clips.as_ref()),
    );
    html += "<h2>Claims</h2>\n<p>Each row compares method A with B; the difference is oriented so that positive favours A. \
             Verdict: <b>holds</b> when the 95 % interval excludes 0 in A's favour, <b>fails</b> when it excludes 0 against A, \
             <b>inconclusive</b> otherwise (C6: the relative change against its bound).</p>\n";
    html += &claims_table(inputs.claims);
    html += "\n<h2>Table 4 (last steady_window episodes of each phase; mean [95 % bootstrap CI] over seeds)</h2>\n";
    html += &table(
        inputs.table4,
        &["method", "scenario", "phase"],
        &[
            ("power (W)", "power_w", 3),
            ("velocity (m/s)", "velocity_mps", 4),
            ("return U", "return_u", 4),
            ("greedy return U", "greedy_return_u", 4),
        ],
    );
    html += "\n<h2>Re-convergence (greedy evaluations against oracle_u)</h2>\n";
    html += &table(
        inputs.steady_state,
        &["method", "scenario", "phase"],
        &[
            ("episodes to oracle", "episodes_to_oracle", 0),
            ("regret", "regret", 4),
            ("regret, first 500 episodes", "regret_500", 4),
        ],
    );
    html += "\n<h2>Figures</h2>\n";
    for figure in inputs.figures {
        let _ = writeln!(
            html,
            "<figure id=\"{}\">{}<figcaption>{}</figcaption></figure>",
            figure.stem,
            figure
                .svg
                .trim_start_matches(|c| c != '<')
                .trim_start_matches("<?xml version=\"1.0\" encoding=\"UTF-8\"?>"),
            escape(&figure.caption)
        );
    }
    html += "<h2>Gait animations</h2>\n<p>Seed 0's greedy policy at the end of each phase, and the optimum sequence (README, \"The optimum\") at each weight it was searched at, from rest: side view at real-time speed (animated SVG, opens in any browser):</p>\n<ul id=\"animations\">";
    for animation in inputs.animations {
        let _ = write!(
            html,
            "<li><a href=\"{0}\">{0}</a></li>",
            escape(&animation.name)
        );
    }
    html += "</ul>\n";
    html += &clips_section(m.clips.as_ref());
    html += "<h2>Skipped</h2>\n<ul id=\"skipped\">";
    if let Some(reason) = m.clips.as_ref().and_then(|c| c.skipped.as_ref()) {
        let _ = write!(html, "<li>clips: {}</li>", escape(reason));
    }
    for (stem, reason) in inputs.skipped_figures {
        let _ = write!(html, "<li>figure {stem}: {}</li>", escape(reason));
    }
    for c in inputs.claims.iter().filter(|c| c.numbers.is_none()) {
        let _ = write!(
            html,
            "<li>claim {} ({}): {}</li>",
            c.claim,
            escape(&c.paper_value),
            escape(&c.note)
        );
    }
    html + "</ul>\n</body></html>\n"
}
