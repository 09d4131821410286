//! `snakegait gaits`: the gait families of Table 2, each swept over its amplitude, spatial
//! frequency and temporal frequency, on several floors, every point from an ensemble of lifted
//! starts, on models the generator writes (models/README.md, "Gait families"). The report judges
//! the sweep (claim C0, fronts, best points); this module only measures.

pub mod measure;

pub use measure::measure;

use crate::error::{Error, Result};
use crate::mujoco::Model;
use crate::records::gaits::{Floor, GaitPoseRecord, GaitRecord};
use crate::robot::model::{JointArrangement, SnakeParameters};
use crate::robot::GaitFamily;
use rayon::prelude::*;
use std::sync::Arc;

/// What to sweep.
#[derive(Debug, Clone)]
pub struct SweepOptions {
    /// The robot: the generator's default snake with this joint arrangement.
    pub joints: JointArrangement,
    /// Floors, each a model of its own.
    pub floors: Vec<Floor>,
    /// Families to sweep.
    pub families: Vec<GaitFamily>,
    /// Amplitudes `A`, degrees.
    pub amps_deg: Vec<f64>,
    /// Spatial frequencies `Omega`, degrees per joint (lateral rolling has none).
    pub spatial_deg: Vec<f64>,
    /// Temporal frequencies `F`, degrees per control step.
    pub freqs_deg: Vec<f64>,
    /// Starts per point (member `k` lifts the start by `k` x 0.1 um).
    pub starts: usize,
    /// Slots of each rollout from rest.
    pub slots: usize,
    /// Start-up slots left out of the measurement.
    pub skip_slots: usize,
    /// Physics timestep of the generated snakes, seconds.
    pub timestep_s: f64,
}

/// Most starts per point, slots per rollout and rollouts of a sweep (bounds its work up front).
const MAX_STARTS: usize = 64;
const MAX_SLOTS: usize = 2000;
const MAX_ROLLOUTS: usize = 1_000_000;

impl SweepOptions {
    fn validate(&self) -> Result<()> {
        for (key, empty) in [
            ("--floors", self.floors.is_empty()),
            ("--families", self.families.is_empty()),
            ("--amps-deg", self.amps_deg.is_empty()),
            ("--spatial-deg", self.spatial_deg.is_empty()),
            ("--freqs-deg", self.freqs_deg.is_empty()),
        ] {
            crate::ensure!(!empty, key, "none", "name at least one");
        }
        for &amp in &self.amps_deg {
            crate::ensure!(
                amp > 0.0 && amp <= 90.0,
                "--amps-deg",
                amp,
                "an amplitude is in (0, 90] deg, the joint range"
            );
        }
        for &spatial in &self.spatial_deg {
            crate::ensure!(
                spatial.is_finite() && (0.0..=180.0).contains(&spatial),
                "--spatial-deg",
                spatial,
                "a spatial frequency is in [0, 180] deg per joint"
            );
        }
        crate::records::validate_actions("--freqs-deg", &self.freqs_deg)?;
        crate::ensure!(
            (1..=MAX_STARTS).contains(&self.starts),
            "--starts",
            self.starts,
            "must be in 1..={MAX_STARTS}"
        );
        crate::ensure!(
            (1..=MAX_SLOTS).contains(&self.slots),
            "--slots",
            self.slots,
            "must be in 1..={MAX_SLOTS}"
        );
        crate::ensure!(
            self.skip_slots < self.slots,
            "--skip-slots",
            self.skip_slots,
            "must leave at least one of the {} slots to measure",
            self.slots
        );
        let rollouts = self.points().len() * self.floors.len() * self.starts;
        crate::ensure!(
            rollouts <= MAX_ROLLOUTS,
            "--starts",
            self.starts,
            "the sweep would be {rollouts} rollouts; at most {MAX_ROLLOUTS}"
        );
        Ok(())
    }

    /// Every (family, amplitude, spatial frequency, temporal frequency) of the sweep, in order.
    #[must_use]
    pub fn points(&self) -> Vec<(GaitFamily, f64, f64, f64)> {
        let mut points = Vec::new();
        for &family in &self.families {
            let spatial: &[f64] = if family == GaitFamily::LateralRolling {
                &[0.0]
            } else {
                &self.spatial_deg
            };
            for &amp in &self.amps_deg {
                for &omega in spatial {
                    for &freq in &self.freqs_deg {
                        points.push((family, amp, omega, freq));
                    }
                }
            }
        }
        points
    }

    /// The generator's parameters of the snake on `floor`.
    #[must_use]
    pub fn snake(&self, floor: &Floor) -> SnakeParameters {
        SnakeParameters {
            joints: self.joints,
            friction: floor.friction_x,
            friction_across: floor.anisotropic().then_some(floor.friction_y),
            timestep_s: self.timestep_s,
            ..SnakeParameters::default()
        }
    }
}

/// A finished sweep: its records (floor, point and start order) and the models it ran.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// One per floor x point x start.
    pub records: Vec<GaitRecord>,
    /// Each floor's name and MJCF text, as generated.
    pub models: Vec<(String, String)>,
    /// Physics steps simulated.
    pub physics_steps: u64,
    /// Wall time of the sweep, seconds.
    pub wall_s: f64,
}

/// Compiles the generated MJCF `xml` (MuJoCo 2.2 reads models from files: it goes through a
/// file of this process's own in the temporary folder, removed once compiled).
fn compile(name: &str, xml: &str) -> Result<Arc<Model>> {
    let path =
        std::env::temp_dir().join(format!("snakegait-gaits-{}-{name}.xml", std::process::id()));
    let written = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&path)
        .and_then(|mut file| std::io::Write::write_all(&mut file, xml.as_bytes()));
    written.map_err(|err| Error::io(&path, err))?;
    let model = Model::from_xml(&path);
    let _ = std::fs::remove_file(&path);
    model
}

/// Runs the sweep on `threads` worker threads (default: all cores); the records are the same
/// whatever the number.
pub fn run(options: &SweepOptions, threads: Option<usize>) -> Result<Sweep> {
    options.validate()?;
    let started = std::time::Instant::now();
    let mut models = Vec::new();
    let mut compiled = Vec::new();
    for floor in &options.floors {
        let xml = options.snake(floor).mjcf()?;
        compiled.push(compile(&floor.name, &xml)?);
        models.push((floor.name.clone(), xml));
    }
    let points = options.points();
    let jobs: Vec<(usize, usize, usize)> = (0..options.floors.len())
        .flat_map(|f| {
            (0..points.len()).flat_map(move |p| (0..options.starts).map(move |s| (f, p, s)))
        })
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(super::threads(threads)?)
        .build()
        .map_err(|err| Error::io("rayon thread pool", std::io::Error::other(err.to_string())))?;
    let records = pool.install(|| {
        jobs.par_iter()
            .map(|&(f, p, s)| {
                let (family, amp_deg, spatial_deg, freq_deg) = points[p];
                let floor = &options.floors[f];
                let motion = measure(
                    &compiled[f],
                    family.gait(amp_deg, spatial_deg).into(),
                    freq_deg,
                    options.slots,
                    options.skip_slots,
                    super::constant::lift_of(s),
                )?;
                Ok(GaitRecord {
                    floor: floor.name.clone(),
                    friction_x: floor.friction_x,
                    friction_y: floor.friction_y,
                    family,
                    amp_deg,
                    spatial_deg,
                    freq_deg,
                    start: s as u32,
                    motion,
                })
            })
            .collect::<Result<Vec<_>>>()
    })?;
    let env = crate::env::EnvConfig::default();
    let steps_per_slot = env.control_steps_per_slot as u64
        * (env.control_dt_s / compiled[0].timestep()).round() as u64;
    Ok(Sweep {
        physics_steps: jobs.len() as u64 * options.slots as u64 * steps_per_slot,
        records,
        models,
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// The links of `gait` at every control step of `options.slots` slots from rest on `floor`: the
/// frames of its animation.
pub fn poses(
    options: &SweepOptions,
    floor: &Floor,
    (family, amp_deg, spatial_deg, freq_deg): (GaitFamily, f64, f64, f64),
) -> Result<Vec<GaitPoseRecord>> {
    let model = compile(&floor.name, &options.snake(floor).mjcf()?)?;
    let config = crate::env::EnvConfig {
        gait: family.gait(amp_deg, spatial_deg).into(),
        max_slots: options.slots,
        goal_distance_m: f64::MAX,
        ..crate::env::EnvConfig::default()
    };
    let mut env = crate::env::SnakeEnv::new(&model, config)?;
    let mut rows = Vec::new();
    let mut log = |env: &crate::env::SnakeEnv, frame: u32| {
        let xipos = env.data().xipos();
        for (link, &body) in env.layout().link_bodies.iter().enumerate() {
            let [x_m, y_m, z_m] = xipos[body];
            rows.push(GaitPoseRecord {
                family,
                amp_deg,
                spatial_deg,
                freq_deg,
                frame,
                t_s: env.data().time(),
                link: link as u32,
                x_m,
                y_m,
                z_m,
            });
        }
    };
    log(&env, 0);
    let mut frame = 0;
    for _ in 0..options.slots {
        env.step_slot_watched(freq_deg, |env| {
            frame += 1;
            log(env, frame);
        })?;
    }
    Ok(rows)
}
