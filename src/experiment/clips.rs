//! Clips: a gait, or a results folder's learned greedy policy, rendered by MuJoCo's own renderer
//! (src/mujoco/render.rs) to an animated PNG (README, "Rendering"; docs/DESIGN.md, "Clips").
//!
//! A clip is played from rest, slot by slot, with a frame every few control steps, so it shows
//! the simulated time in real time. A folder's greedy policy is replayed from its
//! `diagnostics.parquet`: the path rows hold, slot by slot, the action the greedy policy took
//! from rest at the end of each phase, and the environment is deterministic, so the replay is the
//! very episode the learner was judged on (tested against the rows' rewards).

use super::add_optimum::{folder_config, folder_model};
use super::config::{control_steps_per_frame, RenderConfig};
use crate::env::{EnvConfig, SnakeEnv};
use crate::error::{Error, Result};
use crate::mujoco::render::{Camera, Frame, Renderer, View};
use crate::mujoco::Model;
use crate::records::columns::read_optional_diagnostics;
use crate::records::manifest::{Clips, Manifest, RenderedClip};
use crate::records::store::{manifest_file, read_manifest, write_files, OutputFile};
use crate::records::{DiagnosticKind, DiagnosticRecord, Method, RunDescription};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// How a clip is rendered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClipOptions {
    /// Frame width, pixels.
    pub width: usize,
    /// Frame height, pixels.
    pub height: usize,
    /// Frames per second of simulated time; one frame every `1 / (fps x control_dt_s)` control
    /// steps, which must be a whole number.
    pub fps: f64,
    /// The camera.
    pub camera: Camera,
}

impl Default for ClipOptions {
    /// 640 x 480, 20 frames per second (one per 50 ms control step), tracking camera.
    fn default() -> Self {
        ClipOptions {
            width: 640,
            height: 480,
            fps: 20.0,
            camera: Camera::Tracking,
        }
    }
}

impl ClipOptions {
    /// Control steps between frames at control step `control_dt_s`.
    fn control_steps_per_frame(&self, control_dt_s: f64) -> Result<usize> {
        control_steps_per_frame(self.fps, control_dt_s).ok_or_else(|| {
            crate::invalid!(
                "--fps",
                self.fps,
                "must be {} divided by a whole number (one frame every whole number of {} s control steps)",
                1.0 / control_dt_s,
                control_dt_s
            )
        })
    }
}

impl From<&RenderConfig> for ClipOptions {
    fn from(config: &RenderConfig) -> Self {
        ClipOptions {
            width: config.width,
            height: config.height,
            fps: config.fps,
            camera: config.camera,
        }
    }
}

/// A rendered clip.
#[derive(Debug, Clone)]
pub struct Clip {
    /// The frames, from the start at rest.
    pub frames: Vec<Frame>,
    /// Frames per second of simulated time.
    pub fps: f64,
    /// Slots played.
    pub slots: usize,
    /// Progress along the environment's direction at the end, metres.
    pub progress_m: f64,
}

impl Clip {
    /// The clip as an animated PNG (APNG), looping, each frame shown for `1 / fps` s.
    pub fn apng(&self) -> Result<Vec<u8>> {
        let first = self.frames.first().ok_or_else(|| {
            crate::invalid!("clip", "0 frames", "a clip needs at least one frame")
        })?;
        let delay_ms = (1000.0 / self.fps).round().clamp(1.0, f64::from(u16::MAX)) as u16;
        let mut bytes = Vec::new();
        {
            let mut encoder = png_encoder(&mut bytes, first);
            encoder
                .set_animated(self.frames.len() as u32, 0)
                .and_then(|()| encoder.set_frame_delay(delay_ms, 1000))
                .map_err(png_error)?;
            let mut writer = encoder.write_header().map_err(png_error)?;
            writer.write_image_data(&first.rgb).map_err(png_error)?;
            // each later frame is stored as the rectangle that changed since the one before
            // (APNG's default disposal keeps the rest): a fixed camera's frames differ only
            // around the robot
            for pair in self.frames.windows(2) {
                let (x, y, width, height) = changed_rectangle(&pair[0], &pair[1]);
                writer
                    .reset_frame_position()
                    .and_then(|()| writer.set_frame_dimension(width as u32, height as u32))
                    .and_then(|()| writer.set_frame_position(x as u32, y as u32))
                    .map_err(png_error)?;
                writer
                    .write_image_data(&rectangle(&pair[1], x, y, width, height))
                    .map_err(png_error)?;
            }
            writer.finish().map_err(png_error)?;
        }
        Ok(bytes)
    }
}

/// The smallest rectangle `(x, y, width, height)` outside which `later` equals `earlier` (a
/// single pixel when they are equal).
fn changed_rectangle(earlier: &Frame, later: &Frame) -> (usize, usize, usize, usize) {
    let row = later.width * 3;
    let (mut left, mut right, mut top, mut bottom) = (later.width, 0, later.height, 0);
    for (y, (a, b)) in earlier
        .rgb
        .chunks_exact(row)
        .zip(later.rgb.chunks_exact(row))
        .enumerate()
    {
        if a == b {
            continue;
        }
        let differs = |x: &usize| a[x * 3..x * 3 + 3] != b[x * 3..x * 3 + 3];
        let first = (0..later.width).find(differs).unwrap_or(0);
        let last = (0..later.width).rev().find(differs).unwrap_or(0);
        (left, right, top, bottom) = (left.min(first), right.max(last), top.min(y), y);
    }
    if top > bottom {
        return (0, 0, 1, 1);
    }
    (left, top, right + 1 - left, bottom + 1 - top)
}

/// The pixels of `frame` in the rectangle at `(x, y)` of `width x height`, row by row.
fn rectangle(frame: &Frame, x: usize, y: usize, width: usize, height: usize) -> Vec<u8> {
    let row = frame.width * 3;
    (y..y + height)
        .flat_map(|line| &frame.rgb[line * row + x * 3..line * row + (x + width) * 3])
        .copied()
        .collect()
}

/// One frame as a PNG.
pub fn png(frame: &Frame) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    {
        let mut writer = png_encoder(&mut bytes, frame)
            .write_header()
            .map_err(png_error)?;
        writer.write_image_data(&frame.rgb).map_err(png_error)?;
        writer.finish().map_err(png_error)?;
    }
    Ok(bytes)
}

fn png_encoder<'a>(bytes: &'a mut Vec<u8>, frame: &Frame) -> png::Encoder<'a, &'a mut Vec<u8>> {
    let mut encoder = png::Encoder::new(bytes, frame.width as u32, frame.height as u32);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Default);
    encoder.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    encoder
}

fn png_error(err: png::EncodingError) -> Error {
    Error::Render(format!("PNG encoding failed: {err}"))
}

/// The gait frequencies `freqs_deg` (one per slot) played from rest on `model` with
/// environment `env`, rendered. With `stop_at_goal` the clip ends with the slot that ends the
/// episode (the goal or the slot cap), as an episode of the runner does; else it plays every
/// slot. `on_frame` is told each frame rendered (a progress bar).
///
/// The path is simulated once before rendering so that a fixed camera can be centred on it (the
/// simulation is deterministic: the second pass is the same motion).
pub fn render_gait(
    model: &Arc<Model>,
    env: &EnvConfig,
    freqs_deg: &[f64],
    stop_at_goal: bool,
    options: &ClipOptions,
    on_frame: &dyn Fn(),
) -> Result<Clip> {
    let every = options.control_steps_per_frame(env.control_dt_s)?;
    let mut sim = SnakeEnv::new(model, env.clone())?;
    let (mut low, mut high) = ([f64::MAX; 3], [f64::MIN; 3]);
    let mut track = |sim: &SnakeEnv| {
        for (axis, x) in sim.com().into_iter().enumerate() {
            low[axis] = low[axis].min(x);
            high[axis] = high[axis].max(x);
        }
    };
    track(&sim);
    let (mut slots, mut progress_m) = (0, 0.0);
    for &freq_deg in freqs_deg {
        let report = sim.step_slot_watched(freq_deg, &mut track)?;
        slots += 1;
        progress_m = report.progress_m;
        if stop_at_goal && (report.terminated || report.truncated) {
            break;
        }
    }
    let mut centre = [0.0; 3];
    for axis in 0..3 {
        centre[axis] = 0.5 * (low[axis] + high[axis]);
    }
    let view = match options.camera {
        Camera::Tracking => View::Tracking {
            body: sim.layout().link_bodies[0],
        },
        Camera::Top => View::Top { lookat: centre },
        Camera::Side => View::Side { lookat: centre },
    };
    let mut renderer = Renderer::new(model, options.width, options.height)?;
    let mut sim = SnakeEnv::new(model, env.clone())?;
    let mut frames = vec![renderer.render(sim.data(), view)?];
    on_frame();
    let mut failure = None;
    let mut control_step = 0usize;
    for &freq_deg in &freqs_deg[..slots] {
        sim.step_slot_watched(freq_deg, |sim| {
            control_step += 1;
            if control_step.is_multiple_of(every) && failure.is_none() {
                match renderer.render(sim.data(), view) {
                    Ok(frame) => {
                        frames.push(frame);
                        on_frame();
                    }
                    Err(err) => failure = Some(err),
                }
            }
        })?;
        if let Some(err) = failure {
            return Err(err);
        }
    }
    Ok(Clip {
        frames,
        fps: options.fps,
        slots,
        progress_m,
    })
}

/// The frames `render_gait` renders for `slots` slots at control steps of `control_dt_s` with
/// `control_steps_per_slot` of them (the start and one per `1 / fps` s): what a progress bar
/// counts up to.
pub fn frame_count(env: &EnvConfig, slots: usize, options: &ClipOptions) -> Result<u64> {
    let every = options.control_steps_per_frame(env.control_dt_s)?;
    Ok(1 + (slots * env.control_steps_per_slot / every) as u64)
}

/// Which learned policy of a results folder a clip shows.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyChoice {
    /// The learner.
    pub method: Method,
    /// The scenario's name.
    pub scenario: String,
    /// The seed.
    pub seed: u32,
    /// The phase's name (`before`, `after`, ...): the greedy policy at its end.
    pub phase: String,
}

/// A results folder's greedy policy, ready to render: its model and environment (checked to be
/// the run's) and the gait frequency of each slot of the greedy episode from rest.
pub struct FolderPolicy {
    /// The folder's model, with its `[physics]`.
    pub model: Arc<Model>,
    /// The folder's environment.
    pub env: EnvConfig,
    /// The gait frequency of each slot of the greedy path (beyond the goal: the clip stops at
    /// the episode's end).
    pub freqs_deg: Vec<f64>,
    /// The U the run recorded for each slot of the path.
    pub recorded_reward_u: Vec<f64>,
    /// The weight `w` in force.
    pub weight: f64,
}

fn refuse(path: PathBuf, message: String) -> Error {
    Error::Results { path, message }
}

/// The folder's manifest and config, and its model checked against the manifest.
fn folder_setup(dir: &Path) -> Result<(Manifest, super::config::ExperimentConfig, Arc<Model>)> {
    let manifest = read_manifest(dir)?;
    let manifest_path = dir.join("manifest.json");
    let config = folder_config(&manifest_path, &manifest, &[])?;
    let model = folder_model(&manifest_path, &manifest, &config)?;
    Ok((manifest, config, model))
}

/// What a clip of a run's policies is rendered from: the run's config, model and records.
pub struct RunSource<'a> {
    /// The run's config.
    pub config: &'a super::config::ExperimentConfig,
    /// Its model, with its `[physics]`.
    pub model: &'a Arc<Model>,
    /// What its records hold.
    pub run: &'a RunDescription,
    /// Its diagnostics (the greedy paths).
    pub diagnostics: &'a [DiagnosticRecord],
    /// Where the diagnostics are kept, for errors.
    pub diagnostics_path: PathBuf,
}

impl RunSource<'_> {
    /// The greedy policies the diagnostics keep: every (method, scenario, seed, phase) with a
    /// path, by method (config order), scenario, seed and phase.
    #[must_use]
    pub fn policies(&self) -> Vec<PolicyChoice> {
        let run = self.run;
        let mut choices: Vec<(usize, PolicyChoice)> = Vec::new();
        for d in self
            .diagnostics
            .iter()
            .filter(|d| d.kind == DiagnosticKind::Path && d.index == 0)
        {
            let scenario = &run.scenarios[d.scenario];
            let phase = scenario.phase_of(d.episode, run.episodes);
            let choice = PolicyChoice {
                method: d.method,
                scenario: scenario.name.clone(),
                seed: d.seed,
                phase: phase.name,
            };
            if !choices.iter().any(|(_, c)| *c == choice) {
                choices.push((d.scenario, choice));
            }
        }
        choices.sort_by_key(|(scenario, c)| {
            let order = run.methods.iter().position(|m| *m == c.method);
            (order, *scenario, c.seed, phase_order(&c.phase))
        });
        choices.into_iter().map(|(_, c)| c).collect()
    }

    /// The greedy policy `choice`, from the diagnostics' path rows.
    pub fn policy(&self, choice: &PolicyChoice) -> Result<FolderPolicy> {
        let run = self.run;
        let name = |what: &str, value: &str, known: Vec<String>| {
            crate::invalid!(
                what,
                value,
                "is not in the folder; it has {}",
                known.join(", ")
            )
        };
        if !run.methods.contains(&choice.method) {
            return Err(name(
                "--method",
                choice.method.name(),
                run.methods.iter().map(|m| m.name().to_string()).collect(),
            ));
        }
        let scenario_index = run.scenario_index(&choice.scenario).ok_or_else(|| {
            name(
                "--scenario",
                &choice.scenario,
                run.scenarios.iter().map(|s| s.name.clone()).collect(),
            )
        })?;
        let scenario = &run.scenarios[scenario_index];
        let phases = scenario.phases(run.episodes);
        let phase = phases
            .iter()
            .find(|p| p.name == choice.phase)
            .ok_or_else(|| {
                name(
                    "--phase",
                    &choice.phase,
                    phases.iter().map(|p| p.name.clone()).collect(),
                )
            })?;
        if choice.seed >= run.seeds {
            return Err(crate::invalid!(
                "--seed",
                choice.seed,
                "must be below the folder's {} seeds",
                run.seeds
            ));
        }
        let mut path: Vec<&DiagnosticRecord> = self
            .diagnostics
            .iter()
            .filter(|d| {
                d.kind == DiagnosticKind::Path
                    && d.method == choice.method
                    && d.scenario == scenario_index
                    && d.seed == choice.seed
                    && d.episode + 1 == phase.end
            })
            .collect();
        path.sort_by_key(|d| d.index);
        if path.is_empty() {
            return Err(refuse(
                self.diagnostics_path.clone(),
                format!(
                    "holds no greedy path of {} seed {} in {} at the end of phase {} (a learner without a value estimate has none)",
                    choice.method.name(),
                    choice.seed,
                    choice.scenario,
                    choice.phase
                ),
            ));
        }
        let actions = &self.config.gait.actions_deg;
        let freqs_deg = path
            .iter()
            .map(|d| {
                d.action
                    .and_then(|a| actions.get(a as usize).copied())
                    .ok_or_else(|| {
                        refuse(
                            self.diagnostics_path.clone(),
                            format!(
                                "a path row of {} seed {} names action {:?}, not one of the {} actions",
                                choice.method.name(),
                                choice.seed,
                                d.action,
                                actions.len()
                            ),
                        )
                    })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(FolderPolicy {
            model: Arc::clone(self.model),
            env: self.config.env_config()?,
            recorded_reward_u: path
                .iter()
                .map(|d| d.reward_u.unwrap_or(f64::NAN))
                .collect(),
            freqs_deg,
            weight: phase.weight,
        })
    }

    /// Renders every greedy policy of seed `seed` the diagnostics keep: an animated PNG per
    /// policy ([`clip_name`]) and a still of its middle frame (`..._still.png`), with the
    /// manifest's record of them; a policy that plays an earlier one's actions links that
    /// one's files. `progress` counts frames.
    pub fn render(
        &self,
        seed: u32,
        options: &ClipOptions,
        progress: &indicatif::ProgressBar,
    ) -> Result<(Vec<OutputFile>, Clips)> {
        let choices: Vec<PolicyChoice> = self
            .policies()
            .into_iter()
            .filter(|c| c.seed == seed)
            .collect();
        if choices.is_empty() {
            return Err(refuse(
                self.diagnostics_path.clone(),
                format!("holds no greedy path of seed {seed} to render"),
            ));
        }
        let policies = choices
            .iter()
            .map(|choice| self.policy(choice))
            .collect::<Result<Vec<_>>>()?;
        // a policy playing an earlier one's actions (every scenario's shared first phase, a
        // policy a weight change left as it was) is the same clip: linked, not rendered again
        let first_of = |index: usize| {
            (0..index)
                .find(|&earlier| policies[earlier].freqs_deg == policies[index].freqs_deg)
                .unwrap_or(index)
        };
        let total: u64 = (policies.iter().enumerate())
            .filter(|&(index, _)| first_of(index) == index)
            .map(|(_, p)| frame_count(&p.env, p.freqs_deg.len().min(p.env.max_slots), options))
            .sum::<Result<u64>>()?;
        progress.set_length(total);
        let mut files = Vec::new();
        let mut rendered: Vec<RenderedClip> = Vec::new();
        for (index, (choice, policy)) in choices.iter().zip(&policies).enumerate() {
            let (clip, still_name) = match first_of(index) {
                earlier if earlier < index => (
                    rendered[earlier].clip.clone(),
                    rendered[earlier].still.clone(),
                ),
                _ => {
                    let clip = render_gait(
                        &policy.model,
                        &policy.env,
                        &policy.freqs_deg,
                        true,
                        options,
                        &|| progress.inc(1),
                    )?;
                    let name = clip_name(choice, options.camera);
                    let still_name = name.replace(".png", "_still.png");
                    files.push(OutputFile {
                        name: name.clone(),
                        bytes: clip.apng()?,
                    });
                    files.push(OutputFile {
                        name: still_name.clone(),
                        bytes: png(still(&clip))?,
                    });
                    (name, still_name)
                }
            };
            rendered.push(RenderedClip {
                method: choice.method,
                scenario: choice.scenario.clone(),
                phase: choice.phase.clone(),
                clip,
                still: still_name,
            });
        }
        progress.finish_and_clear();
        Ok((files, clips_record(seed, options, rendered, None)))
    }
}

/// A progress bar of frames rendered on stderr (hidden unless `visible`).
#[must_use]
pub fn frames_bar(visible: bool) -> indicatif::ProgressBar {
    super::pipeline::progress_bar(visible, 0, "frames")
}

/// The manifest's record of clips rendered with `options` (`skipped`: why there are none).
fn clips_record(
    seed: u32,
    options: &ClipOptions,
    rendered: Vec<RenderedClip>,
    skipped: Option<String>,
) -> Clips {
    Clips {
        camera: options.camera.name().to_string(),
        width: options.width,
        height: options.height,
        fps: options.fps,
        seed,
        rendered,
        skipped,
    }
}

/// The clips a finished run renders into its folder (`[render]`, README, "Rendering"), or,
/// when they cannot be rendered (no OpenGL context, say), none and why: a one-line warning on
/// stderr, never a failed run.
pub(crate) fn run_clips(
    source: &RunSource<'_>,
    progress: &indicatif::ProgressBar,
) -> (Vec<OutputFile>, Clips) {
    let settings = &source.config.render;
    let options = ClipOptions::from(settings);
    match source.render(settings.seed, &options, progress) {
        Ok(rendered) => rendered,
        Err(err) => {
            progress.finish_and_clear();
            let reason = err.to_string();
            eprintln!("warning: no clips rendered: {reason}");
            (
                Vec::new(),
                clips_record(settings.seed, &options, Vec::new(), Some(reason)),
            )
        }
    }
}

/// `before` first, `after` last, `phase_k` by k between.
fn phase_order(name: &str) -> (u8, u32) {
    match name {
        "before" => (0, 0),
        "after" => (2, 0),
        other => (1, other.trim_start_matches("phase_").parse().unwrap_or(0)),
    }
}

/// A results folder's config, model, description and diagnostics, read once.
pub struct FolderSource {
    manifest: Manifest,
    config: super::config::ExperimentConfig,
    model: Arc<Model>,
    diagnostics: Vec<DiagnosticRecord>,
    diagnostics_path: PathBuf,
}

impl FolderSource {
    /// Reads folder `dir` (its model checked against its manifest).
    pub fn read(dir: &Path) -> Result<FolderSource> {
        let (manifest, config, model) = folder_setup(dir)?;
        let diagnostics_path = dir.join("diagnostics.parquet");
        let diagnostics = read_optional_diagnostics(&diagnostics_path, &manifest.records)?;
        Ok(FolderSource {
            manifest,
            config,
            model,
            diagnostics,
            diagnostics_path,
        })
    }

    /// The folder as a source of clips.
    #[must_use]
    pub fn source(&self) -> RunSource<'_> {
        RunSource {
            config: &self.config,
            model: &self.model,
            run: &self.manifest.records,
            diagnostics: &self.diagnostics,
            diagnostics_path: self.diagnostics_path.clone(),
        }
    }
}

/// The file name of `choice`'s clip in a folder's `clips/`.
#[must_use]
pub fn clip_name(choice: &PolicyChoice, camera: Camera) -> String {
    format!(
        "clips/{}_{}_seed{}_{}_{}.png",
        choice.method.name(),
        choice.scenario,
        choice.seed,
        choice.phase,
        camera.name()
    )
}

/// The frame at the middle of a clip: a still of its steady gait for the report's summary.
#[must_use]
pub fn still(clip: &Clip) -> &Frame {
    &clip.frames[clip.frames.len() / 2]
}

/// `snakegait render RESULTS_DIR`: renders every greedy policy of seed `seed` in results
/// folder `dir` into its `clips/` ([`RunSource::render`]), records them in its manifest and
/// rewrites its derived files, so the page links them. Every file is written atomically;
/// returns the clips' names. `progress` counts frames.
pub fn render_folder(
    dir: &Path,
    seed: u32,
    options: &ClipOptions,
    progress: &indicatif::ProgressBar,
) -> Result<Vec<String>> {
    let folder = FolderSource::read(dir)?;
    let (files, clips) = folder.source().render(seed, options, progress)?;
    write_files(dir, &files)?;
    let manifest = Manifest {
        clips: Some(clips),
        ..folder.manifest
    };
    write_files(dir, &[manifest_file(&manifest)?])?;
    crate::report::rewrite(dir)?;
    Ok(files.into_iter().map(|f| f.name).collect())
}

/// Refuses `dir` for `--frames` when something is already there (frames never overwrite a
/// user's files).
pub fn check_new_folder(dir: &Path) -> Result<()> {
    if std::fs::symlink_metadata(dir).is_ok() {
        return Err(refuse(
            dir.to_path_buf(),
            "already exists; --frames writes a new folder".into(),
        ));
    }
    Ok(())
}

/// Writes `clip`'s frames as `frame_00000.png`, ... into the new folder `dir`.
pub fn write_frames(dir: &Path, clip: &Clip) -> Result<()> {
    check_new_folder(dir)?;
    std::fs::create_dir_all(dir).map_err(|err| Error::io(dir, err))?;
    for (index, frame) in clip.frames.iter().enumerate() {
        let path = dir.join(format!("frame_{index:05}.png"));
        crate::records::store::write_new(&path, &png(frame)?)?;
    }
    Ok(())
}
