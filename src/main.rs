//! The `snakegait` command line (README, "Command line"). Parsing and printing only; the work lives
//! in the library.

use clap::{Args, Parser, Subcommand};
use snakegait::env::{EnvConfig, SnakeEnv};
use snakegait::experiment::{MergeTarget, RunOptions};
use snakegait::mujoco::{self, Model, ObjectKind};
use snakegait::robot::Serpenoid;
use snakegait::{report, Error, Result};
use std::path::PathBuf;
use std::process::ExitCode;

const DEFAULT_MODEL: &str = "models/snake8.xml";

/// Standard output as every command prints to it (README, "Command line"): a write error is an
/// [`Error`] naming standard output, so a full device is a one-line error and a closed pipe
/// (`snakegait info | head -1`) ends the command quietly in `main`, where `print!` would panic.
fn write_stdout(text: &str) -> Result<()> {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    stdout
        .write_all(text.as_bytes())
        .and_then(|()| stdout.flush())
        .map_err(|source| Error::Io {
            path: "standard output".into(),
            source,
        })
}

/// `print!` through [`write_stdout`], returning its error from the enclosing function.
macro_rules! out {
    ($($arg:tt)*) => {
        write_stdout(&format!($($arg)*))?
    };
}

/// `println!` through [`write_stdout`].
macro_rules! outln {
    ($($arg:tt)*) => {
        write_stdout(&format!("{}\n", format_args!($($arg)*)))?
    };
}

/// The exit status of a command whose reader closed its standard output, as a shell reports a
/// process that SIGPIPE ended (128 + 13).
const CLOSED_PIPE_STATUS: u8 = 141;

/// Exit status of a command line that does not parse (clap's own, as for `--bogus`).
const USAGE_STATUS: u8 = 2;

#[derive(Parser)]
#[command(
    name = "snakegait",
    version,
    about = "Energy-efficient snake gaits with FI-MORL in MuJoCo 2.2",
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// `snakegait CONFIG ...` is `snakegait run CONFIG ...`.
    #[command(flatten)]
    run: RunArgs,
}

/// `snakegait render`'s flags.
#[derive(Args)]
struct RenderArgs {
    /// A results folder: renders its greedy policies (the one --method picks, else every
    /// method, scenario and phase of --seed into the folder's `clips/`).
    results_dir: Option<PathBuf>,
    /// Learner of the policy to render (with RESULTS_DIR).
    #[arg(long, requires = "results_dir")]
    method: Option<String>,
    /// Scenario of the policy (default: the folder's first).
    #[arg(long, requires = "method")]
    scenario: Option<String>,
    /// Seed of the policy.
    #[arg(long, default_value_t = 0, requires = "results_dir")]
    seed: u32,
    /// Phase whose end's greedy policy is rendered (`before`, `after`, ...).
    #[arg(long, default_value = "after", requires = "method")]
    phase: String,
    /// MJCF model file of a constant gait (without RESULTS_DIR).
    #[arg(long, default_value = DEFAULT_MODEL, conflicts_with = "results_dir")]
    model: PathBuf,
    /// Constant gait frequency F, degrees per control step (without RESULTS_DIR).
    #[arg(long, allow_hyphen_values = true, conflicts_with = "results_dir")]
    freq_deg: Option<f64>,
    /// Eq. (5) preset of the constant gait (`paper`, `fig2`, Table 2's columns).
    #[arg(long, conflicts_with_all = ["results_dir", "family"])]
    preset: Option<String>,
    /// Compound-serpenoid family of the constant gait (`linear_progression`, `side_winding`,
    /// `lateral_rolling`, `helix_rolling`), with --amp-deg and --spatial-deg.
    #[arg(long, conflicts_with = "results_dir", requires_all = ["amp_deg", "spatial_deg"])]
    family: Option<String>,
    /// The family's amplitude A, degrees.
    #[arg(long, allow_hyphen_values = true, requires = "family")]
    amp_deg: Option<f64>,
    /// The family's spatial frequency Omega, degrees.
    #[arg(long, allow_hyphen_values = true, requires = "family")]
    spatial_deg: Option<f64>,
    /// Slots of the constant gait (0.5 s each).
    #[arg(long, default_value_t = 20, conflicts_with = "results_dir")]
    slots: usize,
    /// Camera: `tracking` (follows the robot), `top` or `side` (fixed over the path's middle).
    #[arg(long, default_value = "tracking")]
    camera: String,
    /// Frame width, pixels.
    #[arg(long, default_value_t = 640)]
    width: usize,
    /// Frame height, pixels.
    #[arg(long, default_value_t = 480)]
    height: usize,
    /// Frames per second of simulated time (20: one per 50 ms control step).
    #[arg(long, allow_hyphen_values = true, default_value_t = 20.0)]
    fps: f64,
    /// The animated PNG to write (required unless rendering a whole folder or --frames).
    #[arg(long, value_name = "FILE.png")]
    out: Option<PathBuf>,
    /// Also write every frame as a PNG into this new folder.
    #[arg(long, value_name = "DIR")]
    frames: Option<PathBuf>,
    /// Hide the progress bar.
    #[arg(long)]
    quiet: bool,
}

impl RenderArgs {
    fn options(&self) -> Result<snakegait::experiment::clips::ClipOptions> {
        use snakegait::experiment::clips::ClipOptions;
        use snakegait::mujoco::render::Camera;
        Ok(ClipOptions {
            width: self.width,
            height: self.height,
            fps: self.fps,
            camera: Camera::from_name(&self.camera)?,
        })
    }
}

/// Running an experiment config.
/// `snakegait model`'s flags: [`SnakeParameters`]' fields (robot/model.rs) and the output.
#[derive(Args)]
struct ModelArgs {
    /// Two-joint modules (1 to 16).
    #[arg(long, allow_hyphen_values = true, default_value_t = 4)]
    modules: usize,
    /// Joint arrangement: `pitch` (every joint pitches) or `pitch-yaw` (each module's second
    /// joint yaws, so the body bends in two planes).
    #[arg(long, default_value = "pitch")]
    joints: String,
    /// A link's box: length, width, height in metres (comma-separated).
    #[arg(long, allow_hyphen_values = true, value_delimiter = ',', default_values_t = [0.06, 0.065, 0.065])]
    link_size_m: Vec<f64>,
    /// Distance between neighbouring links' centres, metres.
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.065)]
    link_spacing_m: f64,
    /// A link's mass, kilograms.
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.05)]
    link_mass_kg: f64,
    /// Position servo stiffness, N m per radian.
    #[arg(long, allow_hyphen_values = true, default_value_t = 3.0)]
    servo_kp: f64,
    /// Largest servo torque, N m.
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.52)]
    servo_torque_nm: f64,
    /// Link-floor sliding friction coefficient (along world x when --friction-across is given).
    #[arg(long, allow_hyphen_values = true, default_value_t = 1.0)]
    friction: f64,
    /// Sliding friction across world x (along y): an anisotropic floor (default: isotropic).
    #[arg(long, allow_hyphen_values = true)]
    friction_across: Option<f64>,
    /// Physics timestep, milliseconds (default: the arrangement's converged step, 2 for `pitch`,
    /// 0.5 for `pitch-yaw`).
    #[arg(long, allow_hyphen_values = true)]
    timestep_ms: Option<f64>,
    /// Numerical integrator: Euler, RK4 or implicit.
    #[arg(long, default_value = "Euler")]
    integrator: String,
    /// Output MJCF file (default: stdout).
    #[arg(long)]
    out: Option<PathBuf>,
}

impl ModelArgs {
    /// The parameters the flags name; a flag no robot can have is a one-line error.
    fn parameters(self) -> Result<snakegait::robot::model::SnakeParameters> {
        use snakegait::robot::model::{JointArrangement, SnakeParameters};
        let joints = JointArrangement::from_name(&self.joints).ok_or_else(|| {
            snakegait::invalid!("--joints", self.joints, "`pitch` or `pitch-yaw`")
        })?;
        let link_size_m: [f64; 3] = self.link_size_m.as_slice().try_into().map_err(|_| {
            snakegait::invalid!(
                "--link-size-m",
                format!("{:?}", self.link_size_m),
                "three numbers: length, width, height"
            )
        })?;
        Ok(SnakeParameters {
            modules: self.modules,
            joints,
            link_size_m,
            link_spacing_m: self.link_spacing_m,
            link_mass_kg: self.link_mass_kg,
            servo_kp: self.servo_kp,
            servo_torque_nm: self.servo_torque_nm,
            friction: self.friction,
            friction_across: self.friction_across,
            timestep_s: self
                .timestep_ms
                .map_or(joints.converged_timestep_s(), |ms| ms / 1e3),
            integrator: parse_integrator(self.integrator)?,
            ..SnakeParameters::default()
        })
    }
}

/// `snakegait gaits`' flags: [`SweepOptions`]' and [`GaitSettings`]' fields and the output.
#[derive(Args)]
struct GaitsArgs {
    /// Joint arrangement of the generated snake: `pitch-yaw` or `pitch`.
    #[arg(long, default_value = "pitch-yaw")]
    joints: String,
    /// Floors: MU (isotropic) or MUX/MUY (friction along world x, across it), comma-separated.
    #[arg(
        long,
        allow_hyphen_values = true,
        value_delimiter = ',',
        default_value = "1,0.5,0.5/1"
    )]
    floors: Vec<String>,
    /// Families (comma-separated; default: all four).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "linear_progression,side_winding,lateral_rolling,helix_rolling"
    )]
    families: Vec<String>,
    /// Amplitudes A, degrees (comma-separated).
    #[arg(
        long,
        allow_hyphen_values = true,
        value_delimiter = ',',
        default_value = "15,30,45,60"
    )]
    amps_deg: Vec<f64>,
    /// Spatial frequencies Omega, degrees per joint (comma-separated; lateral rolling has none).
    #[arg(
        long,
        allow_hyphen_values = true,
        value_delimiter = ',',
        default_value = "30,45,60"
    )]
    spatial_deg: Vec<f64>,
    /// Temporal frequencies F, degrees per control step (comma-separated).
    #[arg(
        long,
        allow_hyphen_values = true,
        value_delimiter = ',',
        default_value = "10,12,18,22,31"
    )]
    freqs_deg: Vec<f64>,
    /// Starts per point (start k lifted by k x 0.1 um).
    #[arg(long, default_value_t = 4)]
    starts: usize,
    /// Slots of each rollout from rest.
    #[arg(long, default_value_t = 40)]
    slots: usize,
    /// Start-up slots left out of the measurement.
    #[arg(long, default_value_t = 4)]
    skip_slots: usize,
    /// Physics timestep of the generated snakes, milliseconds (default: the arrangement's
    /// converged step, 0.5 for `pitch-yaw`).
    #[arg(long, allow_hyphen_values = true)]
    timestep_ms: Option<f64>,
    /// Weights w of U at which each family's best point is given (comma-separated).
    #[arg(
        long,
        allow_hyphen_values = true,
        value_delimiter = ',',
        default_value = "0.5,0.9,0.1"
    )]
    weights: Vec<f64>,
    /// Folder for the records, tables, claims, figure and models.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

impl GaitsArgs {
    /// The sweep and its judgement the flags name; a bad flag is a one-line error.
    fn options(
        &self,
    ) -> Result<(
        snakegait::experiment::gaits::SweepOptions,
        snakegait::report::gaits::GaitSettings,
    )> {
        use snakegait::records::gaits::Floor;
        use snakegait::robot::model::JointArrangement;
        use snakegait::robot::GaitFamily;
        let joints = JointArrangement::from_name(&self.joints).ok_or_else(|| {
            snakegait::invalid!("--joints", self.joints, "`pitch` or `pitch-yaw`")
        })?;
        for &w in &self.weights {
            if !(0.0..=1.0).contains(&w) {
                return Err(snakegait::invalid!("--weights", w, "a weight is in [0, 1]"));
            }
        }
        let families = self
            .families
            .iter()
            .map(|name| {
                GaitFamily::from_name(name).map_err(|_| {
                    snakegait::invalid!(
                        "--families",
                        name,
                        "known families: {}",
                        GaitFamily::ALL.map(GaitFamily::name).join(", ")
                    )
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let sweep = snakegait::experiment::gaits::SweepOptions {
            joints,
            floors: self
                .floors
                .iter()
                .map(|text| Floor::parse(text))
                .collect::<Result<Vec<_>>>()?,
            families,
            amps_deg: self.amps_deg.clone(),
            spatial_deg: self.spatial_deg.clone(),
            freqs_deg: self.freqs_deg.clone(),
            starts: self.starts,
            slots: self.slots,
            skip_slots: self.skip_slots,
            timestep_s: self
                .timestep_ms
                .map_or(joints.converged_timestep_s(), |ms| ms / 1e3),
        };
        let settings = snakegait::report::gaits::GaitSettings {
            weights: self.weights.clone(),
            ..Default::default()
        };
        Ok((sweep, settings))
    }
}

#[derive(Args)]
struct RunArgs {
    /// Experiment config (TOML) to run.
    #[arg(required = true)]
    config: Option<PathBuf>,
    /// Results folder (default: <output_dir>/<name> from the config).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Override a config key by dotted path, the value parsed as TOML (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Continue an interrupted run of the same resolved config (finished tasks are kept).
    #[arg(long)]
    resume: bool,
    /// Run only shard I of N (0-based) of the tasks into the partial folder --out.
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// Render no clips at the end, whatever `[render]` says.
    #[arg(long)]
    no_render: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Run an experiment config (the same as `snakegait CONFIG ...`).
    Run(RunArgs),
    /// Recompute every derived table of a results folder from its records (no simulation).
    Report {
        /// A results folder written by `snakegait run`.
        results_dir: PathBuf,
    },
    /// Add the optimum (the best sequence a search finds at every weight) to a finished results
    /// folder, and the tables that read it.
    Optimum {
        /// A results folder written by `snakegait run`.
        results_dir: PathBuf,
        /// Override an `optimum.` key of the folder's config (repeatable).
        #[arg(long = "set", value_name = "optimum.KEY=VALUE")]
        set: Vec<String>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Join the partial folders of `run --shard I/N` into one results folder; with --config,
    /// also finished results folders and runs of configs that differ in methods or seeds.
    Merge {
        /// The results folder to write.
        out: PathBuf,
        /// The shards' partial folders (with --config: also results folders).
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// The merged run's config, when the inputs' configs differ from it in methods, seeds or
        /// the report's own settings (their other tasks are dropped).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Override a key of --config (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE", requires = "config")]
        set: Vec<String>,
        /// Render no clips, whatever the merged config's `[render]` says.
        #[arg(long)]
        no_render: bool,
    },
    /// Run one constant gait and write its per-slot CSV.
    Rollout {
        /// MJCF model file.
        #[arg(long, default_value = DEFAULT_MODEL)]
        model: PathBuf,
        /// Gait frequency F, degrees per control step.
        #[arg(long, allow_hyphen_values = true)]
        freq_deg: f64,
        /// Amplitude A_m = A_f, degrees.
        #[arg(long, default_value_t = 30.0)]
        amp_deg: f64,
        /// Phase delta_m = delta_f, degrees.
        #[arg(long, default_value_t = 180.0)]
        phase_deg: f64,
        /// Number of 0.5 s time slots.
        #[arg(long, default_value_t = 40)]
        slots: usize,
        /// Also write the rollout as an animated side-view SVG.
        #[arg(long, value_name = "FILE.svg")]
        animate: Option<PathBuf>,
        /// Where `velocity_mps` is measured: `com` (the robot's centre of mass) or `head`.
        #[arg(long, default_value = "com", allow_hyphen_values = true)]
        velocity_point: String,
        /// Output CSV file (default: stdout).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Check the model's integration against a ladder of finer and coarser settings.
    Converge {
        /// MJCF model file (default: the config's model).
        #[arg(long)]
        model: Option<PathBuf>,
        /// Experiment config whose actions, weights, environment and calibration are used.
        #[arg(long, default_value = "experiments/weight_change.toml")]
        config: PathBuf,
        /// Timesteps of the ladder, milliseconds (comma-separated).
        #[arg(long, value_delimiter = ',', default_value = "0.25,0.5,1,2,5")]
        timesteps_ms: Vec<f64>,
        /// Integrators of the ladder: Euler, RK4, implicit (comma-separated).
        #[arg(long, value_delimiter = ',', default_value = "Euler")]
        integrators: Vec<String>,
        /// Starts per ensemble (start k lifted by k x 0.1 um).
        #[arg(long, default_value_t = 8)]
        starts: usize,
        /// Rollout length, slots.
        #[arg(long, default_value_t = 60)]
        slots: usize,
        /// Start-up slots left out of the rollout means.
        #[arg(long, default_value_t = 4)]
        skip_slots: usize,
        /// Seeded random switching sequences checked beside the constant actions.
        #[arg(long, default_value_t = 12)]
        switching: usize,
        /// Slots of each random switching sequence (its last action is held to the goal).
        #[arg(long, default_value_t = 12)]
        switching_slots: usize,
        /// Also check the sequences of FILE (one per line, frequencies separated by spaces).
        #[arg(long, value_name = "FILE")]
        sequences: Option<PathBuf>,
        /// Also check the optimum's sequences of a results folder (`optimum.parquet`).
        #[arg(long, value_name = "RESULTS_DIR")]
        sequences_from: Option<PathBuf>,
        /// Folder for the CSV tables and the figure.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Measure env, bare-physics and rest throughput (key=value lines).
    Bench {
        /// MJCF model file.
        #[arg(long, default_value = DEFAULT_MODEL)]
        model: PathBuf,
        /// Physics steps per loop.
        #[arg(long, default_value_t = 200_000)]
        steps: usize,
        /// Also time every method of this experiment config (agent vs physics per slot).
        #[arg(long, value_name = "CONFIG")]
        agents: Option<PathBuf>,
        /// Episodes per method for `--agents`.
        #[arg(long, default_value_t = 30)]
        agent_episodes: usize,
        /// Override the model's timestep, milliseconds.
        #[arg(long)]
        timestep_ms: Option<f64>,
        /// Override the model's integrator (Euler, RK4, implicit).
        #[arg(long)]
        integrator: Option<String>,
        /// Also time MuJoCo's pipeline stages (stage_*_us_per_step lines).
        #[arg(long)]
        profile: bool,
    },
    /// MuJoCo version and a model summary.
    Info {
        /// MJCF model file.
        #[arg(long, default_value = DEFAULT_MODEL)]
        model: PathBuf,
    },
    /// Write a snake model (MJCF) from its parameters; the defaults give models/snake8.xml.
    Model(ModelArgs),
    /// Compare the gait families of Table 2 (compound serpenoid) on generated snakes: sweeps,
    /// fronts, best points and claim C0.
    Gaits(GaitsArgs),
    /// Render a gait, or a results folder's learned greedy policies, with MuJoCo's renderer
    /// (offscreen) to animated PNGs.
    Render(RenderArgs),
    /// The columns of the record files (name, type, unit, meaning), as the README lists them.
    Columns {
        /// One record file by name (`episodes`, `greedy`, `oracle`, ...; default: all).
        file: Option<String>,
    },
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // `--help` and `--version` are not errors: clap prints them to stdout
        Err(err) if !err.use_stderr() => err.exit(),
        Err(err) => {
            eprintln!("{}", one_line_usage_error(&err));
            return ExitCode::from(USAGE_STATUS);
        }
    };
    let result = match cli.command {
        Some(command) => run(command),
        None => experiment(&cli.run),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Error::Io { source, .. }) if source.kind() == std::io::ErrorKind::BrokenPipe => {
            ExitCode::from(CLOSED_PIPE_STATUS)
        }
        Err(err) => {
            eprintln!("error: {}", escaped(&err.to_string()));
            ExitCode::FAILURE
        }
    }
}

/// clap's message for a command line it cannot parse, as one line: its first paragraph with the
/// lines joined (a missing argument is named on the line after "not provided:"), without the tip
/// and usage that follow, which `--help` gives.
fn one_line_usage_error(err: &clap::Error) -> String {
    let rendered = err.render().to_string();
    let first_paragraph: Vec<&str> = rendered
        .lines()
        .map(str::trim)
        .take_while(|line| !line.is_empty())
        .collect();
    format!(
        "{} (--help lists the options)",
        escaped(&first_paragraph.join(" "))
    )
}

/// `message` with its control characters escaped (`\n`, `\t`, `\u{1b}`), so that an error naming
/// a path with a newline in it is still one line.
fn escaped(message: &str) -> String {
    message
        .chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

fn run(command: Command) -> Result<()> {
    match command {
        Command::Run(args) => experiment(&args),
        Command::Merge {
            out,
            inputs,
            config,
            set,
            no_render,
        } => {
            let target = config.map(|config_file| MergeTarget {
                config_file,
                overrides: set,
            });
            let summary = snakegait::experiment::merge(&out, &inputs, target.as_ref(), !no_render)?;
            out!("{}", report::tables::format_table4(&summary.table4)?);
            eprintln!(
                "results in {} ({} tasks from {} inputs, {} dropped)",
                summary.out_dir.display(),
                summary.tasks_taken,
                inputs.len(),
                summary.tasks_dropped
            );
            Ok(())
        }
        Command::Optimum {
            results_dir,
            set,
            threads,
        } => {
            let options = snakegait::experiment::OptimumOptions {
                overrides: set,
                threads,
            };
            let summary = snakegait::experiment::partial::with_results_lock(&results_dir, || {
                snakegait::experiment::add_optimum(&results_dir, &options)
            })?;
            out!("{}", report::optimum_table(&summary.optimum));
            eprintln!(
                "optimum added to {} ({:.1} s; rewrote {} derived file(s))",
                results_dir.display(),
                summary.wall_s,
                summary.rewritten.len()
            );
            Ok(())
        }
        Command::Report { results_dir } => {
            let written = snakegait::experiment::partial::with_results_lock(&results_dir, || {
                report::rewrite(&results_dir)
            })?;
            eprintln!(
                "{} derived file(s) rewritten in {}",
                written.len(),
                results_dir.display()
            );
            Ok(())
        }
        Command::Rollout {
            model,
            freq_deg,
            amp_deg,
            phase_deg,
            slots,
            velocity_point,
            animate,
            out,
        } => rollout(
            model,
            Serpenoid::new(amp_deg, amp_deg, phase_deg, phase_deg),
            freq_deg,
            bounded("--slots", slots, MAX_ROLLOUT_SLOTS)?,
            &velocity_point,
            animate,
            out,
        ),
        Command::Bench {
            model,
            steps,
            agents,
            agent_episodes,
            timestep_ms,
            integrator,
            profile,
        } => {
            let steps = bounded("--steps", steps, MAX_BENCH_STEPS)?;
            let agent_episodes = bounded("--agent-episodes", agent_episodes, MAX_BENCH_EPISODES)?;
            let model = with_integration(Model::from_xml(model)?, timestep_ms, integrator)?;
            out!(
                "{}",
                snakegait::bench::run(&model, steps, 0, profile)?.to_key_values()
            );
            if let Some(config) = agents {
                for timing in snakegait::bench::agents(&config, agent_episodes)? {
                    outln!(
                        "agent_us_per_slot_{}={:.1}",
                        timing.method,
                        timing.agent_us_per_slot
                    );
                    outln!(
                        "physics_us_per_slot_{}={:.1}",
                        timing.method,
                        timing.physics_us_per_slot
                    );
                    outln!("slots_{}={}", timing.method, timing.slots);
                }
            }
            Ok(())
        }
        Command::Info { model } => info(model),
        Command::Model(mut args) => {
            let out = args.out.take();
            let xml = args.parameters()?.mjcf()?;
            match out {
                Some(path) => snakegait::records::store::write_atomically(&path, xml.as_bytes()),
                None => {
                    out!("{xml}");
                    Ok(())
                }
            }
        }
        Command::Columns { file } => {
            let tables = snakegait::records::column_tables();
            let chosen: Vec<_> = match &file {
                None => tables.iter().collect(),
                Some(name) => tables
                    .iter()
                    .filter(|(stems, _)| stems.contains(&name.trim_end_matches(".parquet")))
                    .collect(),
            };
            if chosen.is_empty() {
                let known: Vec<&str> = tables
                    .iter()
                    .flat_map(|(stems, _)| stems.iter().copied())
                    .collect();
                return Err(Error::InvalidValue {
                    key: "FILE".into(),
                    value: file.unwrap_or_default(),
                    reason: format!("not a record file; known: {}", known.join(", ")),
                });
            }
            for (stems, table) in chosen {
                let files: Vec<String> = stems.iter().map(|s| format!("{s}.parquet")).collect();
                out!("{}\n\n{table}\n", files.join(", "));
            }
            Ok(())
        }
        Command::Render(args) => render(&args),
        Command::Gaits(args) => {
            if let Some(out) = &args.out {
                report::gaits::check_out(out)?;
            }
            let (options, settings) = args.options()?;
            let sweep = snakegait::experiment::gaits::run(&options, args.threads)?;
            let derived = report::gaits::derive(&sweep.records, &settings);
            out!(
                "{} rollouts, {} physics steps in {:.0} s\n{}",
                sweep.records.len(),
                sweep.physics_steps,
                sweep.wall_s,
                derived.summary()
            );
            if let Some(out) = &args.out {
                let floor = &options.floors[0];
                let mut poses = Vec::new();
                for gait in report::gaits::animated_gaits(&derived) {
                    poses.extend(snakegait::experiment::gaits::poses(&options, floor, gait)?);
                }
                let files = report::gaits::files(&sweep.records, &derived, &poses, &sweep.models)?;
                report::gaits::write_folder(out, &files)?;
            }
            Ok(())
        }
        Command::Converge {
            model,
            config,
            timesteps_ms,
            integrators,
            starts,
            slots,
            skip_slots,
            switching,
            switching_slots,
            sequences,
            sequences_from,
            out,
            threads,
        } => {
            if let Some(out) = &out {
                report::converge::check_out(out)?;
            }
            let mut given = Vec::new();
            if let Some(file) = sequences {
                given.extend(report::converge::sequences_of_file(&file)?);
            }
            if let Some(dir) = sequences_from {
                given.extend(report::converge::sequences_of_results(&dir)?);
            }
            let integrators = integrators
                .iter()
                .map(|name| {
                    name.parse().map_err(|reason| Error::InvalidValue {
                        key: "--integrators".into(),
                        value: name.clone(),
                        reason,
                    })
                })
                .collect::<Result<Vec<_>>>()?;
            let options = snakegait::experiment::converge::LadderOptions {
                timesteps_s: timesteps_ms.iter().map(|ms| ms * 1e-3).collect(),
                integrators,
                starts,
                rollout_slots: slots,
                skip_slots,
                random_sequences: switching,
                sequence_slots: switching_slots,
                sequences: given,
            };
            let ladder = snakegait::experiment::converge::run(&config, model, &options, threads)?;
            let judgements = report::converge::judge(&ladder);
            out!("{}", report::converge::table(&ladder, &judgements));
            if let Some(out) = out {
                report::converge::write_folder(&out, &ladder, &judgements)?;
            }
            report::converge::verdict(&ladder, &judgements)
        }
    }
}

fn experiment(cli: &RunArgs) -> Result<()> {
    let config = cli
        .config
        .as_deref()
        .expect("clap requires CONFIG without a subcommand");
    let shard = cli.shard.as_deref().map(parse_shard).transpose()?;
    if shard.is_some() && cli.out.is_none() {
        return Err(snakegait::invalid!(
            "--shard",
            cli.shard.clone().unwrap_or_default(),
            "needs --out PARTIAL_FOLDER"
        ));
    }
    let options = RunOptions {
        overrides: cli.set.clone(),
        out: cli.out.clone(),
        threads: cli.threads,
        progress: !cli.quiet,
        resume: cli.resume,
        shard,
        render: !cli.no_render,
    };
    let summary = snakegait::experiment::run(config, &options)?;
    if let Some(table4) = &summary.table4 {
        out!("{}", report::tables::format_table4(table4)?);
    }
    eprintln!(
        "{} in {} ({:.1} s, {} threads, {} tasks run, {} resumed, {} dropped)",
        if shard.is_some() { "shard" } else { "results" },
        summary.out_dir.display(),
        summary.wall_s,
        summary.threads,
        summary.tasks_run,
        summary.tasks_resumed,
        summary.tasks_dropped
    );
    Ok(())
}

/// The model with `--timestep-ms` / `--integrator` applied (the loaded model when neither is given).
fn with_integration(
    model: std::sync::Arc<Model>,
    timestep_ms: Option<f64>,
    integrator: Option<String>,
) -> Result<std::sync::Arc<Model>> {
    if timestep_ms.is_none() && integrator.is_none() {
        return Ok(model);
    }
    let integrator = match integrator {
        Some(name) => parse_integrator(name)?,
        None => model.integrator(),
    };
    let timestep_s = timestep_ms.map_or(model.timestep(), |ms| ms * 1e-3);
    model.with_integration(timestep_s, integrator)
}

/// `--integrator`'s value, case-insensitively.
fn parse_integrator(name: String) -> Result<mujoco::Integrator> {
    name.parse().map_err(|reason| Error::InvalidValue {
        key: "--integrator".into(),
        value: name,
        reason,
    })
}

/// `I/N` of `--shard`.
fn parse_shard(text: &str) -> Result<(usize, usize)> {
    let invalid = || snakegait::invalid!("--shard", text, "expected I/N with 0 <= I < N, e.g. 0/2");
    let (i, n) = text.split_once('/').ok_or_else(invalid)?;
    let (i, n): (usize, usize) = (
        i.trim().parse().map_err(|_| invalid())?,
        n.trim().parse().map_err(|_| invalid())?,
    );
    if n == 0 || i >= n {
        return Err(invalid());
    }
    Ok((i, n))
}

/// Largest `bench --steps`: about 20 minutes of physics at the bench's rate (BENCHMARKS.md).
const MAX_BENCH_STEPS: usize = 100_000_000;
/// Largest `bench --agent-episodes`.
const MAX_BENCH_EPISODES: usize = 10_000;
/// Largest `rollout --slots`, as `env.max_slots` (README, "Experiment configs").
const MAX_ROLLOUT_SLOTS: usize = 100_000;

/// `value` of command-line flag `flag` if it is in 1..=`max`, else the one-line error naming
/// both: every command is bounded before it works.
fn bounded(flag: &str, value: usize, max: usize) -> Result<usize> {
    if (1..=max).contains(&value) {
        Ok(value)
    } else {
        Err(snakegait::invalid!(flag, value, "must be in 1..={max}"))
    }
}

/// `snakegait render`: one clip to --out (and --frames), or a folder's clips into its `clips/`.
fn render(args: &RenderArgs) -> Result<()> {
    use snakegait::experiment::clips;
    let options = args.options()?;
    let progress = |frames: u64| {
        let bar = clips::frames_bar(!args.quiet);
        bar.set_length(frames);
        bar
    };
    if let (Some(dir), None) = (&args.results_dir, &args.method) {
        if args.out.is_some() || args.frames.is_some() {
            return Err(snakegait::invalid!(
                "--out",
                "(set)",
                "a whole folder's clips go into its clips/; pick one policy with --method"
            ));
        }
        let written = clips::render_folder(dir, args.seed, &options, &progress(0))?;
        outln!(
            "{} clips and stills in {}",
            written.len(),
            dir.join("clips").display()
        );
        return Ok(());
    }
    if args.out.is_none() && args.frames.is_none() {
        return Err(snakegait::invalid!(
            "--out",
            "(none)",
            "name the animated PNG to write (or --frames DIR)"
        ));
    }
    let (model, env, freqs_deg, stop_at_goal) = match (&args.results_dir, &args.method) {
        (Some(dir), Some(method)) => {
            let scenario = match &args.scenario {
                Some(name) => name.clone(),
                None => snakegait::records::store::read_manifest(dir)?
                    .records
                    .scenarios[0]
                    .name
                    .clone(),
            };
            let choice = clips::PolicyChoice {
                method: snakegait::records::Method::from_name(method).ok_or_else(|| {
                    snakegait::invalid!("--method", method, "is not a learner's name")
                })?,
                scenario,
                seed: args.seed,
                phase: args.phase.clone(),
            };
            let policy = clips::FolderSource::read(dir)?.source().policy(&choice)?;
            (policy.model, policy.env, policy.freqs_deg, true)
        }
        _ => {
            let freq_deg = args.freq_deg.ok_or_else(|| {
                snakegait::invalid!(
                    "--freq-deg",
                    "(none)",
                    "name a gait frequency or a results folder"
                )
            })?;
            let freq_deg = positive_freq_deg(freq_deg)?;
            let gait: snakegait::robot::Gait = match (&args.preset, &args.family) {
                (_, Some(family)) => snakegait::robot::GaitFamily::from_name(family)?
                    .gait(args.amp_deg.unwrap_or(0.0), args.spatial_deg.unwrap_or(0.0))
                    .into(),
                (Some(preset), None) => snakegait::robot::GaitPreset::from_name(preset)?
                    .gait()
                    .into(),
                (None, None) => snakegait::robot::GaitPreset::Paper.gait().into(),
            };
            let slots = bounded("--slots", args.slots, MAX_ROLLOUT_SLOTS)?.max(1);
            let env = EnvConfig {
                gait,
                max_slots: slots,
                ..EnvConfig::default()
            };
            (
                Model::from_xml(&args.model)?,
                env,
                vec![freq_deg; slots],
                false,
            )
        }
    };
    if let Some(dir) = &args.frames {
        clips::check_new_folder(dir)?;
    }
    let slots = freqs_deg.len().min(env.max_slots);
    let bar = progress(clips::frame_count(&env, slots, &options)?);
    let clip = clips::render_gait(&model, &env, &freqs_deg, stop_at_goal, &options, &|| {
        bar.inc(1)
    })?;
    bar.finish_and_clear();
    if let Some(dir) = &args.frames {
        clips::write_frames(dir, &clip)?;
    }
    if let Some(path) = &args.out {
        snakegait::records::store::write_atomically(path, &clip.apng()?)?;
    }
    outln!(
        "{} frames at {} fps, {} slots, progress {:.3} m",
        clip.frames.len(),
        clip.fps,
        clip.slots,
        clip.progress_m
    );
    Ok(())
}

/// `--freq-deg`, refused unless a positive, finite number.
fn positive_freq_deg(freq_deg: f64) -> Result<f64> {
    if freq_deg.is_finite() && freq_deg > 0.0 {
        Ok(freq_deg)
    } else {
        Err(snakegait::invalid!(
            "--freq-deg",
            freq_deg,
            "must be a positive number of degrees per control step"
        ))
    }
}

fn rollout(
    model: PathBuf,
    gait: Serpenoid,
    freq_deg: f64,
    slots: usize,
    velocity_point: &str,
    animate: Option<PathBuf>,
    out: Option<PathBuf>,
) -> Result<()> {
    let velocity_point = velocity_point
        .parse()
        .map_err(|reason| Error::InvalidValue {
            key: "--velocity-point".into(),
            value: velocity_point.into(),
            reason,
        })?;
    let freq_deg = positive_freq_deg(freq_deg)?;
    let model = Model::from_xml(model)?;
    let config = EnvConfig {
        gait: gait.into(),
        velocity_point,
        max_slots: slots.max(1),
        ..EnvConfig::default()
    };
    let mut env = SnakeEnv::new(&model, config)?;
    if animate.is_some() {
        env.record_poses()?;
    }
    let reports = (0..slots)
        .map(|_| env.step_slot(freq_deg))
        .collect::<Result<Vec<_>>>()?;
    if let Some(path) = animate {
        let frames = env.take_poses();
        let title = format!("constant gait F = {freq_deg} deg per control step");
        let svg = report::animation::animated_svg(&title, &frames, env.config().control_dt_s);
        snakegait::records::store::write_atomically(&path, svg.as_bytes())?;
    }
    let csv = snakegait::env::rollout::to_csv(env.layout().joints(), &reports);
    match out {
        Some(path) => snakegait::records::store::write_atomically(&path, csv.as_bytes()),
        None => {
            out!("{csv}");
            Ok(())
        }
    }
}

fn info(path: PathBuf) -> Result<()> {
    let model = Model::from_xml(&path)?;
    let env = SnakeEnv::new(&model, EnvConfig::default())?;
    let layout = env.layout();
    outln!("mujoco_version={}", mujoco::version_string());
    outln!("model={}", path.display());
    outln!("timestep_s={}", model.timestep());
    outln!("integrator={}", model.integrator());
    outln!(
        "nq={} nv={} nu={} nbody={} ngeom={}",
        model.nq(),
        model.nv(),
        model.nu(),
        model.nbody(),
        model.ngeom()
    );
    outln!("joint_spacing_m={}", layout.joint_spacing_m);
    let masses: Vec<f64> = layout
        .link_bodies
        .iter()
        .map(|&b| model.body_mass()[b])
        .collect();
    outln!("total_mass_kg={:.4}", masses.iter().sum::<f64>());
    for (link, mass) in masses.iter().enumerate() {
        outln!("link_{} mass_kg={mass:.4}", link + 1);
    }
    for joint in 0..layout.joints() {
        let actuator = layout.joint_actuator[joint];
        let jid = model.require_id(ObjectKind::Joint, &format!("joint_{}", joint + 1))?;
        let [lo, hi] = model.jnt_range()[jid];
        let [flo, fhi] = model.actuator_forcerange()[actuator];
        outln!(
            "joint_{} range_deg=[{:.1},{:.1}] actuator={} kp={} forcerange_nm=[{},{}]",
            joint + 1,
            lo.to_degrees(),
            hi.to_degrees(),
            model.name(ObjectKind::Actuator, actuator),
            model.actuator_gain(actuator),
            flo,
            fhi
        );
    }
    Ok(())
}
