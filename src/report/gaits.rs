//! `snakegait gaits`' judgement (models/README.md, "Gait families"; docs/RESULTS.md, "Gait
//! families (C0)"): each point's means over its starts, U at the weights under one calibration,
//! each family's front in (power, travel speed) and best point at each weight, and claim C0, the
//! paper's reason for linear progression, per family pair with intervals over starts and floors.
//! It reads nothing but the sweep's records.

use super::stats::{self, Better, Comparison, Verdict};
use crate::error::Result;
use crate::records::gaits::{GaitPoseRecord, GaitRecord};
use crate::records::io::frame;
use crate::records::store::{parquet_bytes, OutputFile};
use crate::robot::GaitFamily;
use plotters::coord::Shift;
use plotters::prelude::*;
use polars::prelude::{Column, DataFrame};

/// How the sweep is judged.
#[derive(Debug, Clone)]
pub struct GaitSettings {
    /// Weights `w` of `U = w f_p + (1 - w) f_v` (eq. 22) for each family's best point.
    pub weights: Vec<f64>,
    /// Bootstrap resamples of C0's intervals.
    pub resamples: u32,
    /// Root of the bootstrap's random stream.
    pub seed: u64,
}

impl Default for GaitSettings {
    /// The weight change's three weights, and the runs' bootstrap.
    fn default() -> Self {
        GaitSettings {
            weights: vec![0.5, 0.9, 0.1],
            resamples: 10_000,
            seed: 0,
        }
    }
}

/// One point of a family on a floor, over its starts.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Floor name.
    pub floor: String,
    /// The family and its parameters.
    pub family: GaitFamily,
    /// Amplitude, degrees.
    pub amp_deg: f64,
    /// Spatial frequency, degrees per joint.
    pub spatial_deg: f64,
    /// Temporal frequency, degrees per control step.
    pub freq_deg: f64,
    /// Mean power over starts, watts.
    pub power_w: f64,
    /// Mean travel speed over starts, m/s.
    pub travel_speed_mps: f64,
    /// Its spread over starts (sample SD; 0 for one start), m/s.
    pub travel_speed_sd_mps: f64,
    /// Mean cost of transport over the starts that moved (`None` if none did).
    pub cost_of_transport: Option<f64>,
    /// Mean velocity along the body's axis, m/s.
    pub along_body_mps: f64,
    /// Mean velocity across it, m/s.
    pub across_body_mps: f64,
    /// Mean net roll of the middle link, degrees.
    pub roll_deg: f64,
    /// Mean travel heading, degrees from +x (circular mean over starts).
    pub heading_deg: f64,
    /// On its family's front on its floor: no point of the family there has both less power and
    /// more speed.
    pub on_front: bool,
    /// U at each of the settings' weights.
    pub u: Vec<f64>,
}

/// The one calibration every point's U uses: the extremes of the points' mean power and travel
/// speed over the whole sweep (every floor and family), so that U compares families and floors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    /// Least mean power, watts.
    pub p_min_w: f64,
    /// Most.
    pub p_max_w: f64,
    /// Least mean travel speed, m/s.
    pub v_min_mps: f64,
    /// Most.
    pub v_max_mps: f64,
}

impl Calibration {
    /// Eq. (22) with eq. (14)'s min-max objectives.
    ///
    /// ```
    /// use snakegait::report::gaits::Calibration;
    /// let c = Calibration { p_min_w: 1.0, p_max_w: 3.0, v_min_mps: 0.0, v_max_mps: 0.2 };
    /// assert!((c.u(2.0, 0.1, 0.5) - 0.5).abs() < 1e-12);
    /// ```
    #[must_use]
    pub fn u(&self, power_w: f64, speed_mps: f64, weight: f64) -> f64 {
        let span = |lo: f64, hi: f64| (hi - lo).max(f64::MIN_POSITIVE);
        let f_p = (self.p_max_w - power_w) / span(self.p_min_w, self.p_max_w);
        let f_v = (speed_mps - self.v_min_mps) / span(self.v_min_mps, self.v_max_mps);
        weight * f_p + (1.0 - weight) * f_v
    }
}

/// C0 for one family pair, one metric and one floor (or `all` floors).
#[derive(Debug, Clone, PartialEq)]
pub struct ClaimRow {
    /// A floor's name, or `all`.
    pub floor: String,
    /// The family linear progression is compared with.
    pub family: GaitFamily,
    /// `travel_speed_mps` (the family's fastest point, higher better), `cost_of_transport` (its
    /// most economical moving point, lower better) or `both` (the verdict of the two).
    pub metric: &'static str,
    /// Linear progression's mean over the samples (starts, or starts x floors).
    pub linear_progression: Option<f64>,
    /// The other family's.
    pub other: Option<f64>,
    /// The comparison, oriented so that positive favours linear progression.
    pub comparison: Option<Comparison>,
    /// The verdict.
    pub verdict: Verdict,
}

/// Everything derived from a sweep.
#[derive(Debug, Clone)]
pub struct GaitReport {
    /// Every point, in the records' order.
    pub points: Vec<Point>,
    /// The calibration of U.
    pub calibration: Calibration,
    /// The weights U is given at.
    pub weights: Vec<f64>,
    /// For each floor, weight and family: the index into `points` of its best point.
    pub best: Vec<(String, f64, GaitFamily, usize)>,
    /// C0.
    pub claims: Vec<ClaimRow>,
}

/// Records of one point, consecutive in a sweep's order.
fn same_point(a: &GaitRecord, b: &GaitRecord) -> bool {
    (&a.floor, a.family, a.amp_deg, a.spatial_deg, a.freq_deg)
        == (&b.floor, b.family, b.amp_deg, b.spatial_deg, b.freq_deg)
}

/// Each floor's name, in the records' order.
fn floors(records: &[GaitRecord]) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for record in records {
        if !names.contains(&record.floor) {
            names.push(record.floor.clone());
        }
    }
    names
}

/// The families swept, in [`GaitFamily::ALL`]'s order.
fn families(records: &[GaitRecord]) -> Vec<GaitFamily> {
    GaitFamily::ALL
        .into_iter()
        .filter(|f| records.iter().any(|r| r.family == *f))
        .collect()
}

fn point_of(records: &[GaitRecord]) -> Point {
    let first = &records[0];
    let mean_of =
        |f: fn(&GaitRecord) -> f64| stats::mean(&records.iter().map(f).collect::<Vec<_>>());
    let speeds: Vec<f64> = records.iter().map(|r| r.motion.travel_speed_mps).collect();
    let costs: Vec<f64> = records
        .iter()
        .filter_map(|r| r.motion.cost_of_transport)
        .collect();
    let (sin, cos) = records.iter().fold((0.0, 0.0), |(s, c), r| {
        let h = r.motion.heading_deg.to_radians();
        (s + h.sin(), c + h.cos())
    });
    Point {
        floor: first.floor.clone(),
        family: first.family,
        amp_deg: first.amp_deg,
        spatial_deg: first.spatial_deg,
        freq_deg: first.freq_deg,
        power_w: mean_of(|r| r.motion.power_w),
        travel_speed_mps: stats::mean(&speeds),
        travel_speed_sd_mps: stats::mean_sd(&speeds).1.unwrap_or(0.0),
        cost_of_transport: (!costs.is_empty()).then(|| stats::mean(&costs)),
        along_body_mps: mean_of(|r| r.motion.along_body_mps),
        across_body_mps: mean_of(|r| r.motion.across_body_mps),
        roll_deg: mean_of(|r| r.motion.roll_deg),
        heading_deg: sin.atan2(cos).to_degrees() + 0.0,
        on_front: false,
        u: Vec::new(),
    }
}

/// Per start: a family's fastest travel and its most economical moving point on one floor.
fn per_start(
    records: &[GaitRecord],
    floor: &str,
    family: GaitFamily,
    pick: fn(&GaitRecord) -> Option<f64>,
    better: Better,
) -> Vec<f64> {
    let mut by_start: std::collections::BTreeMap<u32, f64> = Default::default();
    for record in records
        .iter()
        .filter(|r| r.floor == floor && r.family == family)
    {
        let Some(value) = pick(record) else { continue };
        by_start
            .entry(record.start)
            .and_modify(|best| {
                *best = match better {
                    Better::Higher => best.max(value),
                    Better::Lower => best.min(value),
                }
            })
            .or_insert(value);
    }
    by_start.into_values().collect()
}

/// A metric of C0: its name, how a record gives it, and which way is better.
type Metric = (&'static str, fn(&GaitRecord) -> Option<f64>, Better);

/// The metrics of C0.
const C0_METRICS: [Metric; 2] = [
    (
        "travel_speed_mps",
        |r| Some(r.motion.travel_speed_mps),
        Better::Higher,
    ),
    (
        "cost_of_transport",
        |r| r.motion.cost_of_transport,
        Better::Lower,
    ),
];

fn claim_rows(records: &[GaitRecord], settings: &GaitSettings) -> Vec<ClaimRow> {
    let floor_names = floors(records);
    let mut scopes: Vec<(String, Vec<String>)> = floor_names
        .iter()
        .map(|f| (f.clone(), vec![f.clone()]))
        .collect();
    if floor_names.len() > 1 {
        scopes.push(("all".into(), floor_names.clone()));
    }
    let mut rows = Vec::new();
    let others = families(records)
        .into_iter()
        .filter(|f| *f != GaitFamily::LinearProgression);
    for family in others {
        for (scope, members) in &scopes {
            let mut verdicts = Vec::new();
            for (metric, pick, better) in C0_METRICS {
                let samples = |of: GaitFamily| -> Vec<f64> {
                    members
                        .iter()
                        .flat_map(|floor| per_start(records, floor, of, pick, better))
                        .collect()
                };
                let (lp, other) = (samples(GaitFamily::LinearProgression), samples(family));
                let mut rng = stats::stream(
                    settings.seed,
                    &format!("gaits/C0/{}/{scope}/{metric}", family.name()),
                );
                let comparison = stats::compare(&lp, &other, better, settings.resamples, &mut rng);
                let verdict = comparison.map_or(Verdict::Inconclusive, |c| {
                    Verdict::of_difference(c.diff_ci_low, c.diff_ci_high)
                });
                verdicts.push(verdict);
                let mean = |v: &[f64]| (!v.is_empty()).then(|| stats::mean(v));
                rows.push(ClaimRow {
                    floor: scope.clone(),
                    family,
                    metric,
                    linear_progression: mean(&lp),
                    other: mean(&other),
                    comparison,
                    verdict,
                });
            }
            let both = if verdicts.iter().all(|v| *v == Verdict::Holds) {
                Verdict::Holds
            } else if verdicts.contains(&Verdict::Fails) {
                Verdict::Fails
            } else {
                Verdict::Inconclusive
            };
            rows.push(ClaimRow {
                floor: scope.clone(),
                family,
                metric: "both",
                linear_progression: None,
                other: None,
                comparison: None,
                verdict: both,
            });
        }
    }
    rows
}

/// Derives everything from a sweep's records.
///
/// # Panics
/// If `records` is empty.
#[must_use]
pub fn derive(records: &[GaitRecord], settings: &GaitSettings) -> GaitReport {
    let mut points: Vec<Point> = records.chunk_by(same_point).map(point_of).collect();
    let calibration = Calibration {
        p_min_w: points
            .iter()
            .map(|p| p.power_w)
            .fold(f64::INFINITY, f64::min),
        p_max_w: points
            .iter()
            .map(|p| p.power_w)
            .fold(f64::NEG_INFINITY, f64::max),
        v_min_mps: points
            .iter()
            .map(|p| p.travel_speed_mps)
            .fold(f64::INFINITY, f64::min),
        v_max_mps: points
            .iter()
            .map(|p| p.travel_speed_mps)
            .fold(f64::NEG_INFINITY, f64::max),
    };
    let dominated = |p: &Point, all: &[Point]| {
        all.iter().any(|q| {
            q.floor == p.floor
                && q.family == p.family
                && q.power_w <= p.power_w
                && q.travel_speed_mps >= p.travel_speed_mps
                && (q.power_w < p.power_w || q.travel_speed_mps > p.travel_speed_mps)
        })
    };
    let fronts: Vec<bool> = points.iter().map(|p| !dominated(p, &points)).collect();
    for (point, on_front) in points.iter_mut().zip(fronts) {
        point.on_front = on_front;
        point.u = settings
            .weights
            .iter()
            .map(|&w| calibration.u(point.power_w, point.travel_speed_mps, w))
            .collect();
    }
    let mut best = Vec::new();
    for floor in floors(records) {
        for (k, &weight) in settings.weights.iter().enumerate() {
            for family in families(records) {
                let found = (0..points.len())
                    .filter(|&i| points[i].floor == floor && points[i].family == family)
                    .max_by(|&a, &b| points[a].u[k].total_cmp(&points[b].u[k]).then(b.cmp(&a)));
                if let Some(index) = found {
                    best.push((floor.clone(), weight, family, index));
                }
            }
        }
    }
    GaitReport {
        claims: claim_rows(records, settings),
        points,
        calibration,
        weights: settings.weights.clone(),
        best,
    }
}

fn f64s(name: &str, values: Vec<f64>) -> Column {
    Column::new(name.into(), values)
}

fn opt_f64s(name: &str, values: Vec<Option<f64>>) -> Column {
    Column::new(name.into(), values)
}

fn strs(name: &str, values: Vec<String>) -> Column {
    Column::new(name.into(), values)
}

impl GaitReport {
    /// `gait_points.csv`: one row per point and weight (long: a weight is a value, not a column
    /// name).
    fn points_frame(&self) -> Result<DataFrame> {
        let rows: Vec<(&Point, usize)> = self
            .points
            .iter()
            .flat_map(|p| (0..self.weights.len()).map(move |k| (p, k)))
            .collect();
        let column =
            |name: &str, f: fn(&Point) -> f64| f64s(name, rows.iter().map(|(p, _)| f(p)).collect());
        frame(vec![
            strs("floor", rows.iter().map(|(p, _)| p.floor.clone()).collect()),
            strs(
                "family",
                rows.iter().map(|(p, _)| p.family.name().into()).collect(),
            ),
            column("amp_deg", |p| p.amp_deg),
            column("spatial_deg", |p| p.spatial_deg),
            column("freq_deg", |p| p.freq_deg),
            column("power_w", |p| p.power_w),
            column("travel_speed_mps", |p| p.travel_speed_mps),
            column("travel_speed_sd_mps", |p| p.travel_speed_sd_mps),
            opt_f64s(
                "cost_of_transport",
                rows.iter().map(|(p, _)| p.cost_of_transport).collect(),
            ),
            column("along_body_mps", |p| p.along_body_mps),
            column("across_body_mps", |p| p.across_body_mps),
            column("roll_deg", |p| p.roll_deg),
            column("heading_deg", |p| p.heading_deg),
            Column::new(
                "on_front".into(),
                rows.iter().map(|(p, _)| p.on_front).collect::<Vec<_>>(),
            ),
            f64s(
                "weight",
                rows.iter().map(|&(_, k)| self.weights[k]).collect(),
            ),
            f64s("u", rows.iter().map(|&(p, k)| p.u[k]).collect()),
        ])
    }

    /// `gait_best.csv`: each family's best point at each weight on each floor.
    fn best_frame(&self) -> Result<DataFrame> {
        let at = |f: fn(&Point) -> f64| {
            self.best
                .iter()
                .map(|(_, _, _, i)| f(&self.points[*i]))
                .collect::<Vec<_>>()
        };
        let u = self
            .best
            .iter()
            .map(|(_, w, _, i)| {
                let k = self.weights.iter().position(|x| x == w).unwrap_or(0);
                self.points[*i].u[k]
            })
            .collect();
        frame(vec![
            strs("floor", self.best.iter().map(|b| b.0.clone()).collect()),
            f64s("weight", self.best.iter().map(|b| b.1).collect()),
            strs(
                "family",
                self.best.iter().map(|b| b.2.name().into()).collect(),
            ),
            f64s("amp_deg", at(|p| p.amp_deg)),
            f64s("spatial_deg", at(|p| p.spatial_deg)),
            f64s("freq_deg", at(|p| p.freq_deg)),
            f64s("u", u),
            f64s("power_w", at(|p| p.power_w)),
            f64s("travel_speed_mps", at(|p| p.travel_speed_mps)),
            opt_f64s(
                "cost_of_transport",
                self.best
                    .iter()
                    .map(|b| self.points[b.3].cost_of_transport)
                    .collect(),
            ),
        ])
    }

    /// `claims.csv`: C0's rows.
    fn claims_frame(&self) -> Result<DataFrame> {
        let rows = &self.claims;
        let c = |f: fn(&Comparison) -> f64| {
            rows.iter()
                .map(|r| r.comparison.as_ref().map(f))
                .collect::<Vec<_>>()
        };
        frame(vec![
            strs("claim", rows.iter().map(|_| "C0".into()).collect()),
            strs("floor", rows.iter().map(|r| r.floor.clone()).collect()),
            strs(
                "comparison",
                rows.iter()
                    .map(|r| format!("linear_progression vs {}", r.family.name()))
                    .collect(),
            ),
            strs("metric", rows.iter().map(|r| r.metric.into()).collect()),
            opt_f64s(
                "linear_progression",
                rows.iter().map(|r| r.linear_progression).collect(),
            ),
            opt_f64s("other", rows.iter().map(|r| r.other).collect()),
            opt_f64s("diff_mean", c(|c| c.diff_mean)),
            opt_f64s("diff_ci_low", c(|c| c.diff_ci_low)),
            opt_f64s("diff_ci_high", c(|c| c.diff_ci_high)),
            opt_f64s("prob_improvement", c(|c| c.prob_improvement)),
            strs(
                "verdict",
                rows.iter().map(|r| r.verdict.name().into()).collect(),
            ),
        ])
    }

    /// `gait_calibration.csv`.
    fn calibration_frame(&self) -> Result<DataFrame> {
        let c = self.calibration;
        frame(vec![
            f64s("p_min_w", vec![c.p_min_w]),
            f64s("p_max_w", vec![c.p_max_w]),
            f64s("v_min_mps", vec![c.v_min_mps]),
            f64s("v_max_mps", vec![c.v_max_mps]),
        ])
    }

    /// One line per family pair of C0 on all floors (or the only one), for the terminal.
    #[must_use]
    pub fn summary(&self) -> String {
        let scope = if self.claims.iter().any(|r| r.floor == "all") {
            "all"
        } else {
            self.claims.first().map_or("all", |r| r.floor.as_str())
        };
        let mut text =
            String::from("C0: linear progression has higher velocity and lower power than ...\n");
        for row in self.claims.iter().filter(|r| r.floor == scope) {
            let numbers = match (&row.comparison, row.linear_progression, row.other) {
                (Some(c), Some(lp), Some(other)) => format!(
                    "{lp:.4} vs {other:.4}, difference {:+.4} [{:+.4}, {:+.4}]",
                    c.diff_mean, c.diff_ci_low, c.diff_ci_high
                ),
                _ => String::new(),
            };
            text += &format!(
                "  {:<16} {:<18} {:<13} {numbers}\n",
                row.family.name(),
                row.metric,
                row.verdict.name()
            );
        }
        text
    }
}

/// The families' colours in the figure.
fn colour(family: GaitFamily) -> RGBColor {
    super::figures::SERIES_COLOURS[GaitFamily::ALL
        .iter()
        .position(|f| *f == family)
        .unwrap_or(0)]
}

/// `figures/gait_fronts`: one panel per floor, each family's points in (travel speed, power)
/// and its front.
struct Fronts<'a> {
    report: &'a GaitReport,
    floors: Vec<String>,
}

impl super::figures::Figure for Fronts<'_> {
    fn stem(&self) -> &'static str {
        "gait_fronts"
    }
    fn size(&self) -> (u32, u32) {
        (440 * self.floors.len().max(1) as u32, 460)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> super::figures::Drawn {
        use super::figures::{err, legend, FONT};
        let points = &self.report.points;
        let v_max = points
            .iter()
            .map(|p| p.travel_speed_mps)
            .fold(0.0, f64::max)
            * 1.05;
        let p_max = points.iter().map(|p| p.power_w).fold(0.0, f64::max) * 1.05;
        let areas = root.split_evenly((1, self.floors.len().max(1)));
        for (area, floor) in areas.iter().zip(&self.floors) {
            let mut chart = ChartBuilder::on(area)
                .caption(format!("Gait families, floor {floor}"), (FONT, 15))
                .margin(10)
                .x_label_area_size(45)
                .y_label_area_size(50)
                .build_cartesian_2d(0.0..v_max.max(1e-3), 0.0..p_max.max(1e-3))
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc("travel speed (m/s)")
                .y_desc("power (W)")
                .label_style((FONT, 12))
                .draw()
                .map_err(err)?;
            for family in GaitFamily::ALL {
                let mine: Vec<&Point> = points
                    .iter()
                    .filter(|p| &p.floor == floor && p.family == family)
                    .collect();
                if mine.is_empty() {
                    continue;
                }
                let c = colour(family);
                chart
                    .draw_series(mine.iter().map(|p| {
                        Circle::new((p.travel_speed_mps, p.power_w), 3, c.mix(0.5).filled())
                    }))
                    .map_err(err)?;
                let mut front: Vec<(f64, f64)> = mine
                    .iter()
                    .filter(|p| p.on_front)
                    .map(|p| (p.travel_speed_mps, p.power_w))
                    .collect();
                front.sort_by(|a, b| a.0.total_cmp(&b.0));
                chart
                    .draw_series(LineSeries::new(front, c.stroke_width(2)))
                    .map_err(err)?
                    .label(family.name())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2))
                    });
            }
            legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        }
        Ok(())
    }
}

/// The folder's files: the records, the derived tables, the figure and the models that ran.
pub fn files(
    records: &[GaitRecord],
    report: &GaitReport,
    poses: &[GaitPoseRecord],
    models: &[(String, String)],
) -> Result<Vec<OutputFile>> {
    let mut output = Vec::new();
    let mut records_frame = crate::records::columns::gaits_frame(records)?;
    output.extend(OutputFile::parquet_and_csv("gaits", &mut records_frame)?);
    output.push(OutputFile::csv("gait_points", &mut report.points_frame()?)?);
    output.push(OutputFile::csv("gait_best", &mut report.best_frame()?)?);
    output.push(OutputFile::csv(
        "gait_calibration",
        &mut report.calibration_frame()?,
    )?);
    let mut claims = report.claims_frame()?;
    output.push(OutputFile {
        name: "claims.parquet".into(),
        bytes: parquet_bytes(&mut claims)?,
    });
    output.push(OutputFile::csv("claims", &mut claims)?);
    let figure = Fronts {
        report,
        floors: floors(records),
    };
    let drawn = super::figures::render(
        &figure,
        "each family's points and front in (travel speed, power), per floor".into(),
    )?;
    output.extend(drawn.files);
    output.push(OutputFile {
        name: "gait_poses.parquet".into(),
        bytes: parquet_bytes(&mut crate::records::columns::gait_poses_frame(poses)?)?,
    });
    output.extend(animations(poses, report));
    for (floor, xml) in models {
        output.push(OutputFile {
            name: format!("models/{floor}.xml"),
            bytes: xml.clone().into_bytes(),
        });
    }
    Ok(output)
}

/// Each recorded gait seen from above (`figures/gait_<family>_top.svg`): rolling and side-winding
/// cannot be seen from the side.
fn animations(poses: &[GaitPoseRecord], report: &GaitReport) -> Vec<OutputFile> {
    let which = report
        .best
        .first()
        .map(|(floor, weight, _, _)| format!("the family's best at w = {weight} on floor {floor}"))
        .unwrap_or_default();
    poses
        .chunk_by(|a, b| a.family == b.family)
        .map(|gait| {
            let first = &gait[0];
            let frames: Vec<super::animation::Frame> = gait
                .chunk_by(|a, b| a.frame == b.frame)
                .map(|frame| frame.iter().map(|r| [r.x_m, r.y_m]).collect())
                .collect();
            let title = format!(
                "{}: A = {} deg, Omega = {} deg, F = {} deg/step ({which})",
                first.family.name(),
                first.amp_deg,
                first.spatial_deg,
                first.freq_deg
            );
            // frames are a control step apart; the sum of physics steps rounded to the ns
            let dt_s = gait
                .iter()
                .find(|r| r.frame == 1)
                .map_or(0.0, |r| ((r.t_s - first.t_s) * 1e9).round() / 1e9);
            OutputFile {
                name: format!("figures/gait_{}_top.svg", first.family.name()),
                bytes: super::animation::animated_view_svg(
                    &title,
                    &frames,
                    dt_s,
                    super::animation::View::Top,
                )
                .into_bytes(),
            }
        })
        .collect()
}

/// The gaits [`files`] animates: each family's best point at the first weight on the first
/// floor.
#[must_use]
pub fn animated_gaits(report: &GaitReport) -> Vec<(GaitFamily, f64, f64, f64)> {
    let Some((floor, weight, _, _)) = report.best.first() else {
        return Vec::new();
    };
    report
        .best
        .iter()
        .filter(|(f, w, _, _)| f == floor && w == weight)
        .map(|&(_, _, family, i)| {
            let p = &report.points[i];
            (family, p.amp_deg, p.spatial_deg, p.freq_deg)
        })
        .collect()
}

/// The file a gaits folder is recognised by.
const MARKER: &str = "gaits.parquet";

/// Refuses an `--out` that is a link, a file, or a folder of something else.
pub fn check_out(out: &std::path::Path) -> Result<()> {
    super::converge::check_folder(out, MARKER, "gaits")
}

/// Writes the folder `out` atomically (staged beside it).
pub fn write_folder(out: &std::path::Path, files: &[OutputFile]) -> Result<()> {
    check_out(out)?;
    let name = out.file_name().unwrap_or_default().to_string_lossy();
    let staging = out.with_file_name(format!(".{name}.staging"));
    crate::records::store::write_folder(out, &staging, files, |_| Ok(()))
}
