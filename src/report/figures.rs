//! Figures (README, "Figures"), drawn with plotters from the records alone, each as SVG and PNG
//! into `figures/`: the paper's Figs. 2, 3, 7, 8, 9, 10 and the front. Text uses the bundled DejaVu
//! Sans (`assets/fonts`), so a PNG has its glyphs on any machine; colours are the Okabe-Ito
//! palette (colour-blind safe), and every series also differs by its legend entry.

use super::series::{Field, PhaseSeries};
use super::stats;
use super::{OutputFile, Settings};
use crate::error::{Error, Result};
use crate::records::{
    oracle_at, DiagnosticKind, EpisodeRecord, FrontRecord, Method, RunDescription, RunRecords,
};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::fmt::Display;

/// Eight distinguishable colours for the joints of Fig. 2 (Okabe-Ito and black).
pub(super) const SERIES_COLOURS: [RGBColor; 8] = [
    RGBColor(0xD5, 0x5E, 0x00),
    RGBColor(0x00, 0x72, 0xB2),
    RGBColor(0x00, 0x9E, 0x73),
    RGBColor(0xE6, 0x9F, 0x00),
    RGBColor(0x56, 0xB4, 0xE9),
    RGBColor(0xCC, 0x79, 0xA7),
    RGBColor(0x00, 0x00, 0x00),
    RGBColor(0x99, 0x99, 0x99),
];

/// Most scatter points per method and panel in Fig. 7: every k-th episode, k the smallest step
/// that keeps the count at or below this.
pub(crate) const SCATTER_POINTS: usize = 1000;

fn colour(method: Method) -> RGBColor {
    let [r, g, b] = method.learner().colour;
    RGBColor(r, g, b)
}

pub(super) const FONT: &str = "sans-serif";

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font(
            FONT,
            FontStyle::Normal,
            include_bytes!("../../assets/fonts/DejaVuSans.ttf"),
        )
        .unwrap_or_else(|_| panic!("the bundled font parses"));
    });
}

pub(super) type Drawn = std::result::Result<(), String>;

pub(super) fn err(e: impl Display) -> String {
    e.to_string()
}

/// A figure: its file stem, caption, size and drawing (the same for both backends).
pub(super) trait Figure {
    fn stem(&self) -> &'static str;
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn;
}

/// One drawn figure: its files and caption.
pub(crate) struct FigureFiles {
    /// File stem, e.g. `fig8_learning_curves`.
    pub stem: &'static str,
    /// One line for the report page.
    pub caption: String,
    /// The SVG text.
    pub svg: String,
    /// `figures/<stem>.svg` and `figures/<stem>.png`.
    pub files: [OutputFile; 2],
}

pub(super) fn render(figure: &impl Figure, caption: String) -> Result<FigureFiles> {
    register_font();
    let (w, h) = figure.size();
    let failed = |message: String| Error::Figure {
        stem: figure.stem(),
        message,
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(err).map_err(failed)?;
        figure.draw(&root).map_err(failed)?;
        root.present().map_err(err).map_err(failed)?;
    }
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(err).map_err(failed)?;
        figure.draw(&root).map_err(failed)?;
        root.present().map_err(err).map_err(failed)?;
    }
    let mut png_bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut png_bytes, w, h);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        // `Best` spent half of `snakegait report` in deflate for 1.7 % smaller files
        // (BENCHMARKS.md, "Report").
        encoder.set_compression(png::Compression::Default);
        encoder.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        let mut writer = encoder.write_header().map_err(err).map_err(failed)?;
        writer.write_image_data(&rgb).map_err(err).map_err(failed)?;
    }
    let stem = figure.stem();
    Ok(FigureFiles {
        stem,
        caption,
        files: [
            OutputFile {
                name: format!("figures/{stem}.svg"),
                bytes: svg.clone().into_bytes(),
            },
            OutputFile {
                name: format!("figures/{stem}.png"),
                bytes: png_bytes,
            },
        ],
        svg,
    })
}

/// A figure that was not drawn: its stem and why.
pub(crate) type Skipped = (&'static str, String);

/// A block curve point: (episode at the block's middle, mean over seeds, CI low, CI high).
type BlockPoint = (f64, f64, f64, f64);

/// Every figure the records support, and (stem, reason) for each one they do not.
pub(crate) fn figures(
    run: &RunDescription,
    settings: &Settings,
    records: &RunRecords,
    series: &[PhaseSeries<'_>],
) -> Result<(Vec<FigureFiles>, Vec<Skipped>)> {
    let mut drawn = Vec::new();
    let mut skipped = Vec::new();
    let freq = run.setup.actions_deg[0];
    drawn.push(render(
        &JointAngles { run, freq_deg: freq },
        format!("Fig. 2: eq. (5) joint angles of the experiment's gait over two cycles at F = {freq} deg per control step."),
    )?);
    drawn.push(render(
        &Memberships { run },
        "Fig. 3: the fuzzy membership functions of a joint's slot power as configured, and Table 3's rules (a module's label).".into(),
    )?);
    let panels = phase_panels(run, series);
    if series
        .iter()
        .any(|p| matches!(p.method, Method::FiMorl | Method::FiSorl))
    {
        drawn.push(render(
            &Scatter { run, series, panels: &panels },
            format!("Fig. 7: per-episode (f_v, f_p) of FI-MORL and FI-SORL, one panel per phase (at most {SCATTER_POINTS} episodes per method and panel, evenly spaced)."),
        )?);
    } else {
        skipped.push(("fig7_scatter", "needs FI-MORL or FI-SORL".to_string()));
    }
    drawn.push(render(
        &Curves::new(run, settings, records, series),
        format!("Fig. 8: learning curves ({}-episode means over seeds, 95 % bootstrap band; dashed: oracle_u; grey: weight change), and below them the greedy evaluations.", settings.curve_block),
    )?);
    if let Some(phase) = half_phase(run) {
        drawn.push(render(
            &Boxplots { run, settings, series, phase },
            format!("Fig. 9: power and velocity per method at w = 0.5, the last {} episodes of every seed.", settings.steady_window),
        )?);
    } else {
        skipped.push(("fig9_boxplots", "needs a phase at w = 0.5".to_string()));
    }
    let sweep = epsilon_sweep(run);
    if sweep.len() > 1 {
        drawn.push(render(
            &EpsilonSweep::new(run, settings, series, &sweep),
            "Fig. 10: FI-MORL's power and velocity per epsilon (block means over seeds).".into(),
        )?);
    } else {
        skipped.push((
            "fig10_epsilon",
            "the run is not an epsilon sweep (one-weight scenarios that differ in tabular.epsilon)"
                .to_string(),
        ));
    }
    let estimates = Estimates::new(run, records);
    if estimates.is_empty() {
        skipped.push((
            "diagnostics_estimates",
            "the records hold no learner diagnostics (a folder written before they existed)"
                .to_string(),
        ));
    } else {
        drawn.push(render(
            &estimates,
            "Learner diagnostics: each learner's own value estimate at the start state (dashed) against the discounted return its greedy policy earns from rest (solid), mean over seeds, at every greedy evaluation.".into(),
        )?);
    }
    if records.front.is_empty() {
        skipped.push(("front", "report.front_weights is empty".to_string()));
    } else {
        drawn.push(render(
            &Front::new(run, settings, records, &panels),
            "The front from one run: each method's greedy policy at every front weight (mean over seeds, 95 % interval whiskers) against the constant actions; hypervolume in the legend.".into(),
        )?);
    }
    match yardstick(run, settings, records)? {
        Some(figure) => drawn.push(figure),
        None => skipped.push((
            "yardstick",
            "the records hold no optimum or no front (a folder written before the optimum existed; `snakegait optimum` adds it)".to_string(),
        )),
    }
    Ok((drawn, skipped))
}

/// The distinct (scenario, phase) panels: every phase, the shared first phase once.
fn phase_panels(run: &RunDescription, series: &[PhaseSeries<'_>]) -> Vec<(usize, String)> {
    let mut panels: Vec<(usize, String)> = Vec::new();
    for p in series {
        let shared_first = p.phase.start == 0
            && panels.iter().any(|(s, name)| {
                name == &p.phase.name
                    && run.scenarios[*s].schedule[0] == run.scenarios[p.scenario].schedule[0]
                    && run.scenarios[*s].epsilon == run.scenarios[p.scenario].epsilon
            });
        if !shared_first && !panels.contains(&(p.scenario, p.phase.name.clone())) {
            panels.push((p.scenario, p.phase.name.clone()));
        }
    }
    panels
}

fn panel_title(run: &RunDescription, (scenario, phase): &(usize, String)) -> String {
    let s = &run.scenarios[*scenario];
    let w = s
        .phases(run.episodes)
        .into_iter()
        .find(|p| &p.name == phase)
        .map_or(f64::NAN, |p| p.weight);
    if phase == "before" && s.schedule.len() > 1 {
        format!("w = {w} (before the change)")
    } else {
        format!("{}: w = {w} ({phase})", s.name)
    }
}

/// The first scenario's first phase at w = 0.5.
fn half_phase(run: &RunDescription) -> Option<(usize, String)> {
    run.scenarios.iter().enumerate().find_map(|(i, s)| {
        s.phases(run.episodes)
            .into_iter()
            .find(|p| p.weight == 0.5)
            .map(|p| (i, p.name))
    })
}

/// One-weight scenarios at the first one's weight, if their epsilons differ.
fn epsilon_sweep(run: &RunDescription) -> Vec<usize> {
    let single: Vec<usize> = (0..run.scenarios.len())
        .filter(|&i| run.scenarios[i].schedule.len() == 1)
        .collect();
    let Some(&first) = single.first() else {
        return Vec::new();
    };
    let w = run.scenarios[first].schedule[0].w;
    let same: Vec<usize> = single
        .into_iter()
        .filter(|&i| run.scenarios[i].schedule[0].w == w)
        .collect();
    let distinct = same
        .iter()
        .any(|&i| run.scenarios[i].epsilon != run.scenarios[first].epsilon);
    if distinct {
        same
    } else {
        Vec::new()
    }
}

fn range(values: impl Iterator<Item = f64>, pad: f64) -> std::ops::Range<f64> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    // No finite value, or values no snakegait run produces (a crafted record): plotters' tick
    // search does not end on an infinite span.
    if !lo.is_finite() || lo.abs().max(hi.abs()) > 1e100 {
        return 0.0..1.0;
    }
    let span = (hi - lo).max(1e-9);
    (lo - pad * span)..(hi + pad * span)
}

/// A panel over the run's `episodes` (x) and `y`, with its mesh drawn.
fn episode_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    title: &str,
    episodes: u32,
    y: std::ops::Range<f64>,
    y_desc: &str,
) -> std::result::Result<LineChart<'a, DB>, String> {
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 18))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(65)
        .build_cartesian_2d(0.0..f64::from(episodes), y)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("episode")
        .x_label_formatter(&episode_label)
        .y_desc(y_desc)
        .label_style((FONT, 13))
        .draw()
        .map_err(err)?;
    Ok(chart)
}

/// Episode ticks as whole numbers: "2500.0" is clipped at the plot's right edge.
fn episode_label(episode: &f64) -> String {
    format!("{episode:.0}")
}

/// `y` lowered so that a legend of `entries` lines in a lower corner sits below every data point
/// (about 7 % of the plot height per line plus its frame).
fn with_legend_room_below(y: std::ops::Range<f64>, entries: usize) -> std::ops::Range<f64> {
    let share = (0.07 * entries as f64 + 0.04).min(0.6);
    let span = y.end - y.start;
    (y.start - span * share / (1.0 - share))..y.end
}

pub(super) fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> Drawn {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 13))
        .draw()
        .map_err(err)
}

/// The chart type of every figure with real axes (the line figures, the objective plane).
pub(super) type LineChart<'a, DB> =
    ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A line series with its legend entry (a short sample of the same stroke).
pub(super) fn labelled_line<'a, DB: DrawingBackend + 'a>(
    chart: &mut LineChart<'a, DB>,
    points: impl IntoIterator<Item = (f64, f64)>,
    style: ShapeStyle,
    label: impl Into<String>,
) -> Drawn {
    chart
        .draw_series(LineSeries::new(points, style))
        .map_err(err)?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
    Ok(())
}

/// The shaded 95 % interval around a curve, from (x, low, high) points; nothing when empty.
fn confidence_band<'a, DB: DrawingBackend + 'a>(
    chart: &mut LineChart<'a, DB>,
    band: &[(f64, f64, f64)],
    colour: RGBColor,
) -> Drawn {
    if band.is_empty() {
        return Ok(());
    }
    let polygon: Vec<(f64, f64)> = band
        .iter()
        .map(|&(x, lo, _)| (x, lo))
        .chain(band.iter().rev().map(|&(x, _, hi)| (x, hi)))
        .collect();
    chart
        .draw_series([Polygon::new(polygon, colour.mix(0.18).filled())])
        .map_err(err)?;
    Ok(())
}

struct JointAngles<'a> {
    run: &'a RunDescription,
    freq_deg: f64,
}

impl Figure for JointAngles<'_> {
    fn stem(&self) -> &'static str {
        "fig2_joint_angles"
    }
    fn size(&self) -> (u32, u32) {
        (900, 500)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        let setup = &self.run.setup;
        let steps = (2.0 * 360.0 / self.freq_deg).ceil() as u64;
        let dt = setup.control_dt_s;
        let amplitude = setup
            .gait
            .amp_male_deg
            .max(setup.gait.amp_female_deg)
            .max(1.0);
        let mut chart = ChartBuilder::on(root)
            .caption(
                format!(
                    "Fig. 2: joint angles of eq. (5), F = {} deg/step",
                    self.freq_deg
                ),
                (FONT, 20),
            )
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..steps as f64 * dt, -1.25 * amplitude..1.25 * amplitude)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc("joint angle (deg)")
            .label_style((FONT, 13))
            .draw()
            .map_err(err)?;
        for joint in 1..=2 * setup.modules {
            let c = SERIES_COLOURS[(joint - 1) % SERIES_COLOURS.len()];
            let kind = if joint % 2 == 1 { "male" } else { "female" };
            labelled_line(
                &mut chart,
                (0..=steps).map(|t| {
                    (
                        t as f64 * dt,
                        setup.gait.joint_angle_deg(joint, t, self.freq_deg),
                    )
                }),
                c.stroke_width(2),
                format!("joint {joint} ({kind})"),
            )?;
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)
    }
}

struct Memberships<'a> {
    run: &'a RunDescription,
}

impl Figure for Memberships<'_> {
    fn stem(&self) -> &'static str {
        "fig3_memberships"
    }
    fn size(&self) -> (u32, u32) {
        (1100, 480)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        let setup = &self.run.setup;
        let (left, right) = root.split_horizontally(700);
        let scale = setup.joint_p_max_w;
        let variable = setup.fuzzy.variable(scale);
        let mut chart = ChartBuilder::on(&left)
            .caption("Fig. 3: memberships of a joint's slot power", (FONT, 20))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..1.1 * scale, 0.0..1.1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("joint power P_i,k (W)")
            .y_desc("degree of membership")
            .label_style((FONT, 13))
            .draw()
            .map_err(err)?;
        for (index, name) in ["Low", "Medium", "High"].iter().enumerate() {
            let c = SERIES_COLOURS[index];
            let set = variable.sets[index];
            chart
                .draw_series(LineSeries::new(
                    (0..=400).map(|k| {
                        let x = 1.1 * scale * f64::from(k) / 400.0;
                        (x, set.degree(x))
                    }),
                    c.stroke_width(3),
                ))
                .map_err(err)?
                .label(*name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(3))
                });
        }
        legend(&mut chart, SeriesLabelPosition::MiddleRight)?;
        let mut rules = ChartBuilder::on(&right)
            .caption("Table 3: module label", (FONT, 20))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..3.0, 0.0..3.0)
            .map_err(err)?;
        rules
            .configure_mesh()
            .disable_mesh()
            .x_labels(0)
            .y_labels(0)
            .x_desc("male joint (odd): Low | Medium | High")
            .y_desc("female joint (even): Low | Medium | High")
            .label_style((FONT, 13))
            .draw()
            .map_err(err)?;
        for rule in crate::fuzzy::TABLE3_RULES {
            let (x, y) = (rule.male as usize as f64, rule.female as usize as f64);
            let shade = SERIES_COLOURS[rule.output as usize].mix(0.35);
            rules
                .draw_series([Rectangle::new([(x, y), (x + 1.0, y + 1.0)], shade.filled())])
                .map_err(err)?;
            rules
                .draw_series([Text::new(
                    format!("{:?}", rule.output),
                    (x + 0.2, y + 0.6),
                    (FONT, 16),
                )])
                .map_err(err)?;
        }
        Ok(())
    }
}

struct Scatter<'a> {
    run: &'a RunDescription,
    series: &'a [PhaseSeries<'a>],
    panels: &'a [(usize, String)],
}

/// A panel of the objective plane, f_v across and f_p up, both from 0 to `top`, titled
/// `caption`, its mesh drawn (Fig. 7's scatter and the fronts).
fn objective_plane<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    caption: String,
    top: f64,
) -> std::result::Result<LineChart<'a, DB>, String> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 15))
        .margin(10)
        .x_label_area_size(45)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..top, 0.0..top)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("f_v (velocity objective)")
        .y_desc("f_p (power objective)")
        .label_style((FONT, 12))
        .draw()
        .map_err(err)?;
    Ok(chart)
}

/// Every k-th of `records`, k the smallest step that keeps at most [`SCATTER_POINTS`].
pub(crate) fn subsample<'a>(records: &[&'a EpisodeRecord]) -> Vec<&'a EpisodeRecord> {
    let step = records.len().div_ceil(SCATTER_POINTS).max(1);
    records.iter().step_by(step).copied().collect()
}

impl Figure for Scatter<'_> {
    fn stem(&self) -> &'static str {
        "fig7_scatter"
    }
    fn size(&self) -> (u32, u32) {
        (420 * self.panels.len().max(1) as u32, 500)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        let areas = root.split_evenly((1, self.panels.len().max(1)));
        for (area, panel) in areas.iter().zip(self.panels) {
            let mut chart = objective_plane(
                area,
                format!("Fig. 7: {}", panel_title(self.run, panel)),
                1.0,
            )?;
            for method in [Method::FiMorl, Method::FiSorl] {
                let Some(p) = self.series.iter().find(|p| {
                    p.method == method && p.scenario == panel.0 && p.phase.name == panel.1
                }) else {
                    continue;
                };
                let all: Vec<&EpisodeRecord> = p
                    .seeds
                    .iter()
                    .flat_map(|s| s.episodes.iter().copied())
                    .collect();
                let c = colour(method);
                chart
                    .draw_series(subsample(&all).into_iter().map(|r| {
                        Circle::new((r.outcome.f_v, r.outcome.f_p), 2, c.mix(0.5).filled())
                    }))
                    .map_err(err)?
                    .label(method.name())
                    .legend(move |(x, y)| Circle::new((x + 8, y), 4, c.filled()));
            }
            legend(&mut chart, SeriesLabelPosition::LowerRight)?;
        }
        Ok(())
    }
}

/// Block means of one field over seeds ([`PhaseSeries::blocks`]): (block middle, mean, CI low,
/// CI high).
fn block_curve(
    p: &PhaseSeries<'_>,
    block: usize,
    f: Field,
    settings: &Settings,
    rng: &mut rand_chacha::ChaCha8Rng,
) -> Vec<BlockPoint> {
    p.blocks(block)
        .iter()
        .map(|b| {
            let means = b.seed_means(f);
            let (lo, hi) = stats::bootstrap_ci(&means, settings.bootstrap_resamples, rng)
                .unwrap_or((f64::NAN, f64::NAN));
            (b.middle(), stats::mean(&means), lo, hi)
        })
        .collect()
}

struct Curves<'a> {
    run: &'a RunDescription,
    records: &'a RunRecords,
    series: &'a [PhaseSeries<'a>],
    /// The training return's block curve of each series (same order), computed once for both
    /// backends.
    training: Vec<Vec<BlockPoint>>,
}

impl<'a> Curves<'a> {
    fn new(
        run: &'a RunDescription,
        settings: &Settings,
        records: &'a RunRecords,
        series: &'a [PhaseSeries<'a>],
    ) -> Self {
        let training = series
            .iter()
            .map(|p| {
                let mut rng = stats::stream(
                    run.experiment_seed,
                    &format!(
                        "fig8/{}/{}/{}",
                        p.method.name(),
                        run.scenarios[p.scenario].name,
                        p.phase.name
                    ),
                );
                block_curve(
                    p,
                    settings.curve_block as usize,
                    |r| r.outcome.return_u,
                    settings,
                    &mut rng,
                )
            })
            .collect();
        Curves {
            run,
            records,
            series,
            training,
        }
    }
}

impl Figure for Curves<'_> {
    fn stem(&self) -> &'static str {
        "fig8_learning_curves"
    }
    fn size(&self) -> (u32, u32) {
        (620 * self.run.scenarios.len() as u32, 900)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        let columns = self.run.scenarios.len();
        let areas = root.split_evenly((2, columns));
        let episodes = f64::from(self.run.episodes);
        for (index, scenario) in self.run.scenarios.iter().enumerate() {
            let phases = scenario.phases(self.run.episodes);
            for (row, greedy) in [(0, false), (1, true)] {
                let area = &areas[row * columns + index];
                let title = if greedy {
                    format!("Fig. 8: {}, greedy evaluations", scenario.name)
                } else {
                    format!("Fig. 8: {}, training return", scenario.name)
                };
                let mut chart = ChartBuilder::on(area)
                    .caption(title, (FONT, 16))
                    .margin(10)
                    .x_label_area_size(45)
                    .y_label_area_size(55)
                    .build_cartesian_2d(0.0..episodes, 0.0..1.0)
                    .map_err(err)?;
                chart
                    .configure_mesh()
                    .x_desc("episode")
                    .x_label_formatter(&episode_label)
                    .y_desc("return U (mean over seeds)")
                    .label_style((FONT, 12))
                    .draw()
                    .map_err(err)?;
                for change in &scenario.schedule[1..] {
                    let x = f64::from(change.episode);
                    chart
                        .draw_series(LineSeries::new(
                            [(x, 0.0), (x, 1.0)],
                            RGBColor(0x99, 0x99, 0x99).stroke_width(2),
                        ))
                        .map_err(err)?;
                }
                let mut oracle_labelled = false;
                for phase in &phases {
                    if let Some((oracle_u, _)) = oracle_at(&self.records.oracle, phase.weight) {
                        let series = chart
                            .draw_series(DashedLineSeries::new(
                                [
                                    (f64::from(phase.start), oracle_u),
                                    (f64::from(phase.end), oracle_u),
                                ],
                                6,
                                4,
                                BLACK.stroke_width(2),
                            ))
                            .map_err(err)?;
                        if !oracle_labelled {
                            series
                                .label("oracle_u (best constant action)")
                                .legend(|(x, y)| {
                                    PathElement::new(
                                        vec![(x, y), (x + 18, y)],
                                        BLACK.stroke_width(2),
                                    )
                                });
                            oracle_labelled = true;
                        }
                    }
                }
                for &method in &self.run.methods {
                    let c = colour(method);
                    let mut points: Vec<(f64, f64)> = Vec::new();
                    let mut band: Vec<(f64, f64, f64)> = Vec::new();
                    for (p, training) in self
                        .series
                        .iter()
                        .zip(&self.training)
                        .filter(|(p, _)| p.method == method && p.scenario == index)
                    {
                        if greedy {
                            let Some(evals) = p.evaluations() else {
                                continue;
                            };
                            let count = evals.iter().map(Vec::len).min().unwrap_or(0);
                            for k in 0..count {
                                let returns: Vec<f64> =
                                    evals.iter().map(|e| e[k].return_u).collect();
                                let x = f64::from(p.phase.start + evals[0][k].episodes);
                                points.push((x, stats::mean(&returns)));
                            }
                        } else {
                            for &(x, mean, lo, hi) in training {
                                points.push((x, mean));
                                band.push((x, lo, hi));
                            }
                        }
                    }
                    confidence_band(&mut chart, &band, c)?;
                    labelled_line(&mut chart, points, c.stroke_width(2), method.name())?;
                }
                legend(&mut chart, SeriesLabelPosition::LowerRight)?;
            }
        }
        Ok(())
    }
}

struct Boxplots<'a> {
    run: &'a RunDescription,
    settings: &'a Settings,
    series: &'a [PhaseSeries<'a>],
    phase: (usize, String),
}

impl Figure for Boxplots<'_> {
    fn stem(&self) -> &'static str {
        "fig9_boxplots"
    }
    fn size(&self) -> (u32, u32) {
        (1100, 480)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        let methods = &self.run.methods;
        let names: Vec<&str> = methods.iter().map(|m| m.name()).collect();
        let window = self.settings.steady_window as usize;
        let panels: [(&str, &str, Field); 2] = [
            ("Fig. 9: power at w = 0.5", "power (W)", |r| {
                r.outcome.power_w
            }),
            ("Fig. 9: velocity at w = 0.5", "velocity (m/s)", |r| {
                r.outcome.velocity_mps
            }),
        ];
        let areas = root.split_evenly((1, 2));
        for (area, (title, unit, f)) in areas.iter().zip(panels) {
            // per method, per seed, the seed's last `window` episodes
            let by_seed: Vec<Vec<Vec<f64>>> = methods
                .iter()
                .map(|&m| {
                    self.series
                        .iter()
                        .find(|p| {
                            p.method == m
                                && p.scenario == self.phase.0
                                && p.phase.name == self.phase.1
                        })
                        .map(|p| {
                            p.seeds
                                .iter()
                                .map(|s| {
                                    s.episodes[s.episodes.len().saturating_sub(window)..]
                                        .iter()
                                        .map(|r| f(r))
                                        .collect()
                                })
                                .collect()
                        })
                        .unwrap_or_default()
                })
                .collect();
            let values: Vec<Vec<f64>> = by_seed.iter().map(|seeds| seeds.concat()).collect();
            let y = range(values.iter().flatten().copied(), 0.05);
            let mut chart = ChartBuilder::on(area)
                .caption(title, (FONT, 18))
                .margin(12)
                .x_label_area_size(45)
                .y_label_area_size(60)
                .build_cartesian_2d(
                    (0..methods.len() as i32).into_segmented(),
                    (y.start as f32)..(y.end as f32),
                )
                .map_err(err)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_desc("method")
                .y_desc(unit)
                .x_label_formatter(&|v| match v {
                    SegmentValue::CenterOf(i) => names
                        .get(*i as usize)
                        .map_or(String::new(), |s| s.to_string()),
                    _ => String::new(),
                })
                .label_style((FONT, 13))
                .draw()
                .map_err(err)?;
            for (index, ((method, values), seeds)) in
                methods.iter().zip(&values).zip(&by_seed).enumerate()
            {
                if values.is_empty() {
                    continue;
                }
                let c = colour(*method);
                chart
                    .draw_series([Boxplot::new_vertical(
                        SegmentValue::CenterOf(index as i32),
                        &Quartiles::new(values),
                    )
                    .width(30)
                    .style(c.stroke_width(2))])
                    .map_err(err)?;
                // the per-seed strip: each seed's mean, so a split of the seeds shows
                let seed_means = seeds
                    .iter()
                    .filter(|tail| !tail.is_empty())
                    .map(|tail| tail.iter().sum::<f64>() / tail.len() as f64);
                chart
                    .draw_series(seed_means.map(|m| {
                        Circle::new(
                            (SegmentValue::CenterOf(index as i32), m as f32),
                            4,
                            BLACK.mix(0.6).filled(),
                        )
                    }))
                    .map_err(err)?;
            }
        }
        Ok(())
    }
}

/// The learners' value estimates at the start state against the discounted return their greedy
/// policy earns there (`diagnostics.parquet`, kind `estimate`), mean over seeds, per scenario.
struct Estimates<'a> {
    run: &'a RunDescription,
    /// Per scenario, per method, in episode order.
    curves: Vec<Vec<(Method, Vec<EstimatePoint>)>>,
}

/// (episode, mean estimate over seeds, mean truth over seeds).
type EstimatePoint = (f64, f64, f64);

impl<'a> Estimates<'a> {
    fn new(run: &'a RunDescription, records: &RunRecords) -> Estimates<'a> {
        let curves = (0..run.scenarios.len())
            .map(|scenario| {
                run.methods
                    .iter()
                    .map(|&method| {
                        let mut points: Vec<(u32, f64, f64, u32)> = Vec::new();
                        for r in records.diagnostics.iter().filter(|r| {
                            r.kind == DiagnosticKind::Estimate
                                && r.method == method
                                && r.scenario == scenario
                        }) {
                            let (Some(estimate), Some(truth)) = (r.estimate_u, r.true_u) else {
                                continue;
                            };
                            match points.iter_mut().find(|p| p.0 == r.episode) {
                                Some(p) => {
                                    p.1 += estimate;
                                    p.2 += truth;
                                    p.3 += 1;
                                }
                                None => points.push((r.episode, estimate, truth, 1)),
                            }
                        }
                        points.sort_by_key(|p| p.0);
                        let means = points
                            .into_iter()
                            .map(|(episode, e, t, n)| {
                                (f64::from(episode), e / f64::from(n), t / f64::from(n))
                            })
                            .collect();
                        (method, means)
                    })
                    .collect()
            })
            .collect();
        Estimates { run, curves }
    }

    fn is_empty(&self) -> bool {
        self.curves
            .iter()
            .flatten()
            .all(|(_, points)| points.is_empty())
    }
}

impl Figure for Estimates<'_> {
    fn stem(&self) -> &'static str {
        "diagnostics_estimates"
    }
    fn size(&self) -> (u32, u32) {
        (560 * self.run.scenarios.len().max(1) as u32, 460)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        let areas = root.split_evenly((1, self.run.scenarios.len().max(1)));
        for ((area, scenario), curves) in areas.iter().zip(&self.run.scenarios).zip(&self.curves) {
            let values = curves
                .iter()
                .flat_map(|(_, points)| points.iter().flat_map(|p| [p.1, p.2]));
            let y = with_legend_room_below(range(values, 0.05), curves.len());
            let mut chart = episode_chart(
                area,
                &format!("{}: estimate (dashed) and truth (solid)", scenario.name),
                self.run.episodes,
                y,
                "discounted return from rest (U)",
            )?;
            for (method, points) in curves.iter().filter(|(_, p)| !p.is_empty()) {
                let c = colour(*method);
                chart
                    .draw_series(LineSeries::new(
                        points.iter().map(|p| (p.0, p.2)),
                        c.stroke_width(2),
                    ))
                    .map_err(err)?
                    .label(method.name())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                    });
                chart
                    .draw_series(DashedLineSeries::new(
                        points.iter().map(|p| (p.0, p.1)),
                        6,
                        4,
                        c.stroke_width(2),
                    ))
                    .map_err(err)?;
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
                .background_style(WHITE.mix(0.8))
                .label_font((FONT, 12))
                .draw()
                .map_err(err)?;
        }
        Ok(())
    }
}

/// Fig. 10's panels: (title, unit, the field drawn).
const EPSILON_PANELS: [(&str, &str, Field); 2] = [
    ("Fig. 10(a): power per epsilon", "power (W)", |r| {
        r.outcome.power_w
    }),
    ("Fig. 10(b): velocity per epsilon", "velocity (m/s)", |r| {
        r.outcome.velocity_mps
    }),
];

struct EpsilonSweep<'a> {
    run: &'a RunDescription,
    /// Per panel, FI-MORL's block curve of each swept scenario, computed once for both backends.
    curves: Vec<Vec<(usize, Vec<BlockPoint>)>>,
}

impl<'a> EpsilonSweep<'a> {
    fn new(
        run: &'a RunDescription,
        settings: &Settings,
        series: &[PhaseSeries<'_>],
        scenarios: &[usize],
    ) -> Self {
        let curves = EPSILON_PANELS
            .iter()
            .map(|&(_, unit, f)| {
                scenarios
                    .iter()
                    .filter_map(|&s| {
                        let p = series
                            .iter()
                            .find(|p| p.method == Method::FiMorl && p.scenario == s)?;
                        let mut rng = stats::stream(
                            run.experiment_seed,
                            &format!("fig10/{}/{unit}", run.scenarios[s].name),
                        );
                        Some((
                            s,
                            block_curve(p, settings.curve_block as usize, f, settings, &mut rng),
                        ))
                    })
                    .collect()
            })
            .collect();
        EpsilonSweep { run, curves }
    }
}

impl Figure for EpsilonSweep<'_> {
    fn stem(&self) -> &'static str {
        "fig10_epsilon"
    }
    fn size(&self) -> (u32, u32) {
        (1100, 480)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        let areas = root.split_evenly((1, 2));
        for ((area, (title, unit, _)), curves) in areas.iter().zip(EPSILON_PANELS).zip(&self.curves)
        {
            let y = with_legend_room_below(
                range(
                    curves
                        .iter()
                        .flat_map(|(_, c)| c.iter().flat_map(|p| [p.1, p.2, p.3])),
                    0.05,
                ),
                curves.len(),
            );
            let mut chart = episode_chart(area, title, self.run.episodes, y, unit)?;
            for (k, (s, curve)) in curves.iter().enumerate() {
                let c = SERIES_COLOURS[k % SERIES_COLOURS.len()];
                let band: Vec<(f64, f64, f64)> =
                    curve.iter().map(|&(x, _, lo, hi)| (x, lo, hi)).collect();
                confidence_band(&mut chart, &band, c)?;
                labelled_line(
                    &mut chart,
                    curve.iter().map(|p| (p.0, p.1)),
                    c.stroke_width(2),
                    format!("epsilon = {}", self.run.scenarios[*s].epsilon),
                )?;
            }
            legend(&mut chart, SeriesLabelPosition::LowerRight)?;
        }
        Ok(())
    }
}

/// A front point: (mean f_v, mean f_p, f_v interval, f_p interval).
type FrontPoint = (f64, f64, (f64, f64), (f64, f64));

/// One method's front in one panel: a point per front weight, and the mean hypervolume over
/// seeds.
struct FrontCurve {
    panel: (usize, String),
    method: Method,
    points: Vec<FrontPoint>,
    hypervolume: f64,
}

struct Front<'a> {
    run: &'a RunDescription,
    panels: &'a [(usize, String)],
    constant: Vec<(f64, f64, f64)>,
    constant_hv: f64,
    /// Computed once for both backends.
    curves: Vec<FrontCurve>,
}

impl<'a> Front<'a> {
    fn new(
        run: &'a RunDescription,
        settings: &Settings,
        records: &RunRecords,
        panels: &'a [(usize, String)],
    ) -> Self {
        let constant = super::front::constant_action_points(&records.oracle);
        let constant_hv =
            stats::hypervolume(&constant.iter().map(|&(_, p, v)| (p, v)).collect::<Vec<_>>());
        let mut curves = Vec::new();
        let groups = super::front::front_groups(&records.front);
        for panel in panels {
            for group in &groups {
                let first = &group[0][0];
                let phase = run.scenarios[first.scenario].phase_of(first.episode, run.episodes);
                if first.scenario != panel.0 || phase.name != panel.1 {
                    continue;
                }
                let mut rng = stats::stream(
                    run.experiment_seed,
                    &format!("front/{}/{}/{}", first.method.name(), panel.0, panel.1),
                );
                let ci = |v: &[f64], rng: &mut rand_chacha::ChaCha8Rng| {
                    stats::bootstrap_ci(v, settings.bootstrap_resamples, rng)
                        .unwrap_or((f64::NAN, f64::NAN))
                };
                let points = (0..group[0].len())
                    .map(|k| {
                        let at = |f: fn(&FrontRecord) -> f64| -> Vec<f64> {
                            group.iter().filter_map(|s| s.get(k)).map(f).collect()
                        };
                        let (fp, fv) = (at(|r| r.f_p), at(|r| r.f_v));
                        let (p_ci, v_ci) = (ci(&fp, &mut rng), ci(&fv, &mut rng));
                        (stats::mean(&fv), stats::mean(&fp), v_ci, p_ci)
                    })
                    .collect();
                let hv: Vec<f64> = group
                    .iter()
                    .map(|s| {
                        stats::hypervolume(&s.iter().map(|r| (r.f_p, r.f_v)).collect::<Vec<_>>())
                    })
                    .collect();
                curves.push(FrontCurve {
                    panel: panel.clone(),
                    method: first.method,
                    points,
                    hypervolume: stats::mean(&hv),
                });
            }
        }
        Front {
            run,
            panels,
            constant,
            constant_hv,
            curves,
        }
    }
}

impl Figure for Front<'_> {
    fn stem(&self) -> &'static str {
        "front"
    }
    fn size(&self) -> (u32, u32) {
        (460 * self.panels.len().max(1) as u32, 500)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        let areas = root.split_evenly((1, self.panels.len().max(1)));
        for (area, panel) in areas.iter().zip(self.panels) {
            let mut chart = objective_plane(
                area,
                format!("Front: {}", panel_title(self.run, panel)),
                1.05,
            )?;
            chart
                .draw_series(
                    self.constant
                        .iter()
                        .map(|&(_, p, v)| Cross::new((v, p), 6, BLACK.stroke_width(2))),
                )
                .map_err(err)?
                .label(format!("constant actions (HV {:.3})", self.constant_hv))
                .legend(|(x, y)| Cross::new((x + 8, y), 5, BLACK.stroke_width(2)));
            for curve in self.curves.iter().filter(|c| &c.panel == panel) {
                let c = colour(curve.method);
                let points = &curve.points;
                chart
                    .draw_series(points.iter().map(|&(v, p, _, (lo, hi))| {
                        ErrorBar::new_vertical(v, lo, p, hi, c.stroke_width(1), 6)
                    }))
                    .map_err(err)?;
                chart
                    .draw_series(points.iter().map(|&(v, p, (lo, hi), _)| {
                        ErrorBar::new_horizontal(p, lo, v, hi, c.stroke_width(1), 6)
                    }))
                    .map_err(err)?;
                labelled_line(
                    &mut chart,
                    points.iter().map(|p| (p.0, p.1)),
                    c.stroke_width(2),
                    format!("{} (HV {:.3})", curve.method.name(), curve.hypervolume),
                )?;
            }
            legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
        Ok(())
    }
}

/// One method's final greedy return at one weight: mean over seeds and its 95 % interval.
struct YardstickPoint {
    method: Method,
    mean: f64,
    ci: (f64, f64),
}

/// One panel of the yardstick figure: a weight of the phases.
struct YardstickPanel {
    weight: f64,
    constants: Vec<(f64, f64)>,
    optimum: Option<(f64, f64, f64)>,
    learners: Vec<YardstickPoint>,
}

/// Per phase weight: the constant actions' returns, the optimum with its interval and each
/// learner's final greedy return with its interval (docs/DESIGN.md, "The optimum").
struct Yardstick {
    panels: Vec<YardstickPanel>,
}

impl Yardstick {
    fn new(run: &RunDescription, settings: &Settings, records: &RunRecords) -> Yardstick {
        let mut panels: Vec<YardstickPanel> = Vec::new();
        for group in super::front::front_groups(&records.front) {
            let first = &group[0][0];
            let weight = first.w_trained;
            let finals: Vec<f64> = group
                .iter()
                .filter_map(|seed| seed.iter().find(|r| r.w_eval == weight))
                .map(|r| r.return_u)
                .collect();
            if finals.is_empty() {
                continue;
            }
            let index = match panels.iter().position(|p| p.weight == weight) {
                Some(index) => index,
                None => {
                    panels.push(YardstickPanel {
                        weight,
                        constants: (records.oracle.iter())
                            .filter(|r| r.weight == weight)
                            .map(|r| (r.freq_deg, r.return_u))
                            .collect(),
                        optimum: crate::records::optimum_at(&records.optimum, weight)
                            .map(|o| (o.return_u, o.return_u_ci_low, o.return_u_ci_high)),
                        learners: Vec::new(),
                    });
                    panels.len() - 1
                }
            };
            let panel = &mut panels[index];
            if panel.learners.iter().any(|l| l.method == first.method) {
                continue; // a shared first phase, already drawn
            }
            let mut rng = stats::stream(
                run.experiment_seed,
                &format!("yardstick/{}/{weight}", first.method.name()),
            );
            let mean = stats::mean(&finals);
            panel.learners.push(YardstickPoint {
                method: first.method,
                mean,
                ci: stats::bootstrap_ci(&finals, settings.bootstrap_resamples, &mut rng)
                    .unwrap_or((mean, mean)),
            });
        }
        panels.sort_by(|a, b| a.weight.total_cmp(&b.weight));
        Yardstick { panels }
    }
}

impl Figure for Yardstick {
    fn stem(&self) -> &'static str {
        "yardstick"
    }
    fn size(&self) -> (u32, u32) {
        (420 * self.panels.len().max(1) as u32, 500)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        let areas = root.split_evenly((1, self.panels.len().max(1)));
        for (area, panel) in areas.iter().zip(&self.panels) {
            let values = (panel.constants.iter().map(|c| c.1))
                .chain(panel.optimum.iter().flat_map(|o| [o.1, o.2]))
                .chain(panel.learners.iter().flat_map(|l| [l.ci.0, l.ci.1]));
            let columns = 2 + panel.learners.len();
            let mut chart = ChartBuilder::on(area)
                .caption(format!("w = {}", panel.weight), (FONT, 16))
                .margin(10)
                .x_label_area_size(85)
                .y_label_area_size(55)
                .build_cartesian_2d(-0.5..columns as f64 - 0.5, range(values, 0.1))
                .map_err(err)?;
            let names: Vec<String> = ["constant", "optimum"]
                .into_iter()
                .map(str::to_string)
                .chain(panel.learners.iter().map(|l| l.method.name().to_string()))
                .collect();
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(columns)
                .x_label_formatter(&|x| {
                    let i = x.round();
                    if (x - i).abs() < 1e-6 && i >= 0.0 {
                        names.get(i as usize).cloned().unwrap_or_default()
                    } else {
                        String::new()
                    }
                })
                .y_desc("mean U from rest to the goal")
                .label_style((FONT, 11))
                // method names side by side overlap: read them bottom to top
                .x_label_style(
                    TextStyle::from((FONT, 11).into_font()).transform(FontTransform::Rotate270),
                )
                .draw()
                .map_err(err)?;
            chart
                .draw_series(
                    panel
                        .constants
                        .iter()
                        .map(|&(_, u)| Cross::new((0.0, u), 5, BLACK.stroke_width(2))),
                )
                .map_err(err)?;
            if let Some((u, lo, hi)) = panel.optimum {
                chart
                    .draw_series([ErrorBar::new_vertical(
                        1.0,
                        lo,
                        u,
                        hi,
                        BLACK.stroke_width(2),
                        10,
                    )])
                    .map_err(err)?;
                chart
                    .draw_series([TriangleMarker::new((1.0, u), 7, BLACK.filled())])
                    .map_err(err)?;
            }
            for (k, learner) in panel.learners.iter().enumerate() {
                let x = 2.0 + k as f64;
                let c = colour(learner.method);
                chart
                    .draw_series([ErrorBar::new_vertical(
                        x,
                        learner.ci.0,
                        learner.mean,
                        learner.ci.1,
                        c.stroke_width(2),
                        8,
                    )])
                    .map_err(err)?;
                chart
                    .draw_series([Circle::new((x, learner.mean), 4, c.filled())])
                    .map_err(err)?;
            }
        }
        Ok(())
    }
}

/// The yardstick figure, when the records hold an optimum and a front.
fn yardstick(
    run: &RunDescription,
    settings: &Settings,
    records: &RunRecords,
) -> Result<Option<FigureFiles>> {
    if records.optimum.is_empty() || records.front.is_empty() {
        return Ok(None);
    }
    let figure = Yardstick::new(run, settings, records);
    render(
        &figure,
        "The yardstick: per trained weight, the constant actions (crosses), the optimum (triangle, 95 % interval over lifted starts at the reference step) and each learner's final greedy return (mean over seeds, 95 % bootstrap interval).".into(),
    )
    .map(Some)
}

/// The yardstick figure's files alone (a folder without its training records).
pub(crate) fn yardstick_figure(
    run: &RunDescription,
    settings: &Settings,
    records: &RunRecords,
) -> Result<Vec<OutputFile>> {
    Ok(yardstick(run, settings, records)?
        .map(|f| f.files.into())
        .unwrap_or_default())
}

#[cfg(test)]
mod tests {
    use super::with_legend_room_below;

    #[test]
    fn legend_room_leaves_the_data_in_the_upper_share() {
        let y = with_legend_room_below(2.0..4.0, 4);
        assert_eq!(y.end, 4.0);
        let data_share = (4.0 - 2.0) / (y.end - y.start);
        assert!((data_share - (1.0 - 0.32)).abs() < 1e-12, "{data_share}");
    }
}
