//! The Python extension module `snakegait._snakegait` (README, "Python"): the environments of
//! [`EnvFactory`] for the Gymnasium classes of the `snakegait` package (`python/snakegait/`),
//! which hold these objects. Built by maturin with the `python` feature and without `report`.
//!
//! Every slot is simulated with the interpreter released (`Python::detach`), so other Python
//! threads run meanwhile; the vector environment steps its environments on rayon's threads.
//! Observations leave as lists of `f64` that the package turns into `float32` arrays: a slot
//! costs about a millisecond of physics, the conversion about a microsecond (BENCHMARKS.md), so
//! a zero-copy array type (the `numpy` crate) would buy nothing measurable.

use crate::env::learning::MAX_START;
use crate::env::{LearningEnv, Step};
use crate::error::Error;
use crate::experiment::config::ExperimentConfig;
use crate::experiment::EnvFactory;
use crate::mujoco::render::{Camera, View};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

pyo3::create_exception!(
    _snakegait,
    RenderError,
    PyRuntimeError,
    "No frame could be rendered (no EGL or OpenGL on this machine): the message says why."
);

/// What bad input raises ([`PyValueError`], with the one-line message) and what a failing
/// simulation raises ([`PyRuntimeError`]).
fn to_python(err: Error) -> PyErr {
    match err {
        Error::InvalidValue { .. }
        | Error::Config { .. }
        | Error::ConfigValue { .. }
        | Error::ModelLoad { .. }
        | Error::UnknownName { .. }
        | Error::ModelStructure { .. }
        | Error::Io { .. } => PyValueError::new_err(err.to_string()),
        Error::Render(_) => RenderError::new_err(err.to_string()),
        other => PyRuntimeError::new_err(other.to_string()),
    }
}

/// This process's thread pool, made on first use in each process. rayon's global pool is not
/// used: a process forked from one that used it (Gymnasium's async vector environment under
/// Linux's default `fork` start method, which first makes an environment in the parent) inherits
/// the pool without its threads, and its first parallel call waited for them forever.
fn pool() -> PyResult<Arc<rayon::ThreadPool>> {
    static POOL: Mutex<Option<(u32, Arc<rayon::ThreadPool>)>> = Mutex::new(None);
    let pid = std::process::id();
    let mut owned = POOL.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some((owner, pool)) = owned.as_ref() {
        if *owner == pid {
            return Ok(Arc::clone(pool));
        }
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .build()
        .map(Arc::new)
        .map_err(|err| PyRuntimeError::new_err(format!("no thread pool: {err}")))?;
    // a parent's pool is forgotten, not dropped: its threads are not in this process
    if let Some(inherited) = owned.replace((pid, Arc::clone(&pool))) {
        std::mem::forget(inherited);
    }
    Ok(pool)
}

/// The environments' factory of JSON `settings` (config keys, [`crate::experiment::config::ENV_KEYS`])
/// over the config file `config`, calibrated.
fn factory(settings: &str, config: Option<PathBuf>) -> PyResult<EnvFactory> {
    let origin = Path::new("snakegait environment");
    let json: serde_json::Value = serde_json::from_str(settings)
        .map_err(|err| PyValueError::new_err(format!("settings are not JSON: {err}")))?;
    let table = match toml::Value::try_from(json) {
        Ok(toml::Value::Table(table)) => table,
        Ok(other) => {
            return Err(PyValueError::new_err(format!(
                "settings must be a mapping, got {other}"
            )))
        }
        Err(err) => {
            return Err(PyValueError::new_err(format!(
                "settings: {err} (None is not a setting value)"
            )))
        }
    };
    let file = config.as_deref().unwrap_or(origin);
    let config =
        ExperimentConfig::of_environment(origin, config.as_deref(), table).map_err(to_python)?;
    pool()?
        .install(|| EnvFactory::calibrated(&config, file))
        .map_err(to_python)
}

/// The action index `action` as the environment takes it (an error names negative ones too).
fn action_index(action: i64, actions: usize) -> Result<usize, Error> {
    usize::try_from(action)
        .ok()
        .filter(|&a| a < actions)
        .ok_or_else(|| crate::invalid!("action", action, "must be in 0..{actions}"))
}

/// One slot as Python receives it: observation, reward U, terminated, truncated, info.
type StepTuple<'py> = (Vec<f64>, f64, bool, bool, Bound<'py, PyDict>);

/// The slot's `info` (README, "Python"): its physical quantities, fuzzy state and objectives.
/// How an info field is read off a step.
type StepField = fn(&Step) -> f64;

/// The info fields that are one float per step: a single step's dict holds them with the
/// slot, the joint powers, the fuzzy state and U; a vector step holds them (and the fuzzy state)
/// as one array per key.
const FLOAT_INFO: [(&str, StepField); 9] = [
    ("t_end_s", |s| s.slot.t_end_s),
    ("power_w", |s| s.slot.power_w),
    ("velocity_mps", |s| s.slot.velocity_mps),
    ("head_velocity_mps", |s| s.slot.head_velocity_mps),
    ("com_velocity_mps", |s| s.slot.com_velocity_mps),
    ("speed_eq10_mps", |s| s.slot.speed_eq10_mps),
    ("progress_m", |s| s.slot.progress_m),
    ("f_p", |s| s.objectives[0]),
    ("f_v", |s| s.objectives[1]),
];

fn info<'py>(py: Python<'py>, step: &Step) -> PyResult<Bound<'py, PyDict>> {
    let info = PyDict::new(py);
    info.set_item("slot", step.slot.slot)?;
    info.set_item("joint_power_w", step.slot.joint_power_w.to_vec())?;
    for (key, value) in FLOAT_INFO {
        info.set_item(key, value(step))?;
    }
    info.set_item("fuzzy_state", step.observation.state)?;
    info.set_item("reward_u", step.reward_u)?;
    Ok(info)
}

fn step_tuple<'py>(py: Python<'py>, step: &Step) -> PyResult<StepTuple<'py>> {
    Ok((
        step.observation.continuous.to_vec(),
        step.reward_u,
        step.terminated,
        step.truncated,
        info(py, step)?,
    ))
}

/// One environment (the Rust half of `snakegait.SnakeGaitEnv`).
#[pyclass(module = "snakegait._snakegait")]
struct Env {
    factory: EnvFactory,
    // The simulation's data may move between threads but not be shared (`Data` is `Send`, not
    // `Sync`); methods take `&mut self`, so `get_mut` reaches it without locking.
    env: Mutex<LearningEnv>,
}

impl Env {
    fn env(&mut self) -> &mut LearningEnv {
        self.env
            .get_mut()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

#[pymethods]
impl Env {
    #[new]
    #[pyo3(signature = (settings, config, w))]
    fn new(settings: &str, config: Option<PathBuf>, w: f64) -> PyResult<Env> {
        let factory = factory(settings, config)?;
        let env = factory.env(w).map_err(to_python)?;
        Ok(Env {
            factory,
            env: Mutex::new(env),
        })
    }

    /// Starts an episode from start `start` of the ensemble; returns the observation.
    fn reset(&mut self, py: Python<'_>, start: u32) -> PyResult<Vec<f64>> {
        let env = self.env();
        let observation = py.detach(|| env.reset(start)).map_err(to_python)?;
        Ok(observation.continuous.to_vec())
    }

    /// Plays `action` for one slot.
    fn step<'py>(&mut self, py: Python<'py>, action: i64) -> PyResult<StepTuple<'py>> {
        let env = self.env();
        let action = action_index(action, env.actions()).map_err(to_python)?;
        let step = py.detach(|| env.step(action)).map_err(to_python)?;
        step_tuple(py, &step)
    }

    /// The weight `w` of U = w f_p + (1 - w) f_v.
    #[getter]
    fn get_w(&mut self) -> f64 {
        self.env().weight()
    }

    #[setter]
    fn set_w(&mut self, w: f64) -> PyResult<()> {
        self.env().set_weight(w).map_err(to_python)
    }

    /// Number of actions.
    #[getter]
    fn actions(&mut self) -> usize {
        self.env().actions()
    }

    /// Length of the observation: three numbers per joint of the model's snake.
    #[getter]
    fn observation_len(&mut self) -> usize {
        self.env().spaces().observation_len
    }

    /// Fuzzy states of eq. (20): 3^N for the model's N modules.
    #[getter]
    fn fuzzy_states(&mut self) -> usize {
        self.env().spaces().states
    }

    /// Physics steps per slot.
    #[getter]
    fn physics_steps_per_slot(&mut self) -> usize {
        self.env().physics_steps_per_slot()
    }

    /// The eq. (14) bounds in use: `p_min_w`, `p_max_w`, `v_min_mps`, `v_max_mps`,
    /// `joint_p_max_w`.
    fn normalization<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let n = &self.factory.task().normalization;
        let out = PyDict::new(py);
        for (key, value) in [
            ("p_min_w", n.p_min_w),
            ("p_max_w", n.p_max_w),
            ("v_min_mps", n.v_min_mps),
            ("v_max_mps", n.v_max_mps),
            ("joint_p_max_w", n.joint_p_max_w),
        ] {
            out.set_item(key, value)?;
        }
        Ok(out)
    }

    /// A snapshot of the environment: MuJoCo's whole state (`mj_copyData`), the gait's phase,
    /// the slot, the measuring points and the weight. `set_state` of it continues bit for bit.
    fn get_state(&mut self) -> State {
        State {
            env: Mutex::new(self.env().clone()),
        }
    }

    /// Returns the environment to `state`, a snapshot of this environment or of a copy of it.
    fn set_state(&mut self, state: &State) -> PyResult<()> {
        let snapshot = state.env.lock().unwrap_or_else(|p| p.into_inner());
        let env = self.env();
        if !env.is_of_same_task(&snapshot) {
            return Err(PyValueError::new_err(
                "state: a snapshot of another environment (its model, actions or calibration differ)",
            ));
        }
        *env = snapshot.clone();
        Ok(())
    }

    /// An independent copy in the same state, mid-episode included.
    fn copy(&mut self) -> Env {
        Env {
            factory: self.factory.clone(),
            env: Mutex::new(self.env().clone()),
        }
    }

    /// Control steps per second and per slot (what a frame rate is made of).
    #[getter]
    fn slot_s(&mut self) -> f64 {
        let config = self.factory.env_config();
        config.control_dt_s * config.control_steps_per_slot as f64
    }

    /// The oracle's episode of constant action `action` from start `start`, as the runner
    /// computes it (its means over the episode's slots): `slots`, `power_w`, `velocity_mps`,
    /// `f_p`, `f_v`.
    fn constant_action_episode<'py>(
        &self,
        py: Python<'py>,
        action: i64,
        start: u32,
    ) -> PyResult<Bound<'py, PyDict>> {
        let task = self.factory.task();
        let action = action_index(action, task.actions_deg.len()).map_err(to_python)?;
        if start > MAX_START {
            return Err(to_python(crate::invalid!(
                "start",
                start,
                "must be at most {MAX_START}"
            )));
        }
        let run = py
            .detach(|| {
                crate::experiment::constant::run(
                    self.factory.model(),
                    self.factory.env_config(),
                    task.actions_deg[action],
                    crate::experiment::constant::lift_of(start as usize),
                    0,
                )
            })
            .map_err(to_python)?;
        let means = run.episode(&task.normalization, task.velocity);
        let out = PyDict::new(py);
        out.set_item("slots", run.episode_slots)?;
        out.set_item("power_w", means.power_w)?;
        out.set_item("velocity_mps", means.velocity_mps)?;
        out.set_item("f_p", means.f_p)?;
        out.set_item("f_v", means.f_v)?;
        Ok(out)
    }
}

/// A snapshot of an [`Env`] (`Env.get_state`).
#[pyclass(module = "snakegait._snakegait")]
struct State {
    // not `Sync` (MuJoCo's data), so behind a lock as [`Env`]'s is
    env: Mutex<LearningEnv>,
}

/// The camera view of `camera` in `sim`'s current state: the tracking camera follows the
/// robot's centre of mass, the top and side views look at it.
fn view_of(sim: &crate::env::SnakeEnv, camera: Camera) -> View {
    match camera {
        Camera::Tracking => View::Tracking {
            body: sim.layout().link_bodies[0],
        },
        Camera::Top => View::Top { lookat: sim.com() },
        Camera::Side => View::Side { lookat: sim.com() },
    }
}

/// MuJoCo's offscreen renderer for one environment's model (`render_mode="rgb_array"`). Bound
/// to the thread that made it, as its OpenGL context is.
#[pyclass(module = "snakegait._snakegait", unsendable)]
struct Renderer {
    renderer: crate::mujoco::render::Renderer,
    camera: Camera,
}

#[pymethods]
impl Renderer {
    #[new]
    #[pyo3(signature = (env, width, height, camera))]
    fn new(
        env: &Bound<'_, PyAny>,
        width: usize,
        height: usize,
        camera: &str,
    ) -> PyResult<Renderer> {
        let camera = Camera::from_name(camera).map_err(to_python)?;
        let model = if let Ok(env) = env.cast::<Env>() {
            Arc::clone(env.borrow().factory.model())
        } else {
            let mut vector = env.cast::<VectorEnv>()?.borrow_mut();
            let envs = vector.envs.get_mut().unwrap_or_else(|p| p.into_inner());
            Arc::clone(envs[0].sim().data().model())
        };
        let renderer =
            crate::mujoco::render::Renderer::new(&model, width, height).map_err(to_python)?;
        Ok(Renderer { renderer, camera })
    }

    /// The frame of `env`'s current state: `height` rows of `width` RGB pixels, top row first.
    fn render<'py>(
        &mut self,
        py: Python<'py>,
        mut env: PyRefMut<'_, Env>,
    ) -> PyResult<Bound<'py, PyBytes>> {
        let sim = env.env().sim();
        let frame = self
            .renderer
            .render(sim.data(), view_of(sim, self.camera))
            .map_err(to_python)?;
        Ok(PyBytes::new(py, &frame.rgb))
    }

    /// The frame of environment `index` of the vector environment `envs`.
    fn render_vector<'py>(
        &mut self,
        py: Python<'py>,
        mut envs: PyRefMut<'_, VectorEnv>,
        index: usize,
    ) -> PyResult<Bound<'py, PyBytes>> {
        let envs = envs.envs.get_mut().unwrap_or_else(|p| p.into_inner());
        let env = envs.get(index).ok_or_else(|| {
            to_python(crate::invalid!(
                "index",
                index,
                "must be below {}",
                envs.len()
            ))
        })?;
        let frame = self
            .renderer
            .render(env.sim().data(), view_of(env.sim(), self.camera))
            .map_err(to_python)?;
        Ok(PyBytes::new(py, &frame.rgb))
    }
}

/// `num_envs` environments stepped together on rayon's threads, with Gymnasium's default
/// (next-step) autoreset: the step after an episode's end resets that environment instead of
/// playing its action (the Rust half of `snakegait.SnakeGaitVectorEnv`).
#[pyclass(module = "snakegait._snakegait")]
struct VectorEnv {
    envs: Mutex<Vec<LearningEnv>>,
    ended: Vec<bool>,
    joints: usize,
}

/// A vector step as Python receives it: observations, rewards, terminated, truncated, which
/// environments were reset instead of stepped, each one-number info key's values and the joint
/// powers (0 where reset): the single environment's info keys, one array per key.
type VectorStep = (
    Vec<Vec<f64>>,
    Vec<f64>,
    Vec<bool>,
    Vec<bool>,
    Vec<bool>,
    Vec<(&'static str, Vec<f64>)>,
    Vec<Vec<f64>>,
);

/// The info keys of a vector step that are one number per environment besides [`FLOAT_INFO`]:
/// the counts Python turns into integers, and U.
const VECTOR_EXTRA_INFO: [(&str, StepField); 3] = [
    ("slot", |s| s.slot.slot as f64),
    ("fuzzy_state", |s| s.observation.state as f64),
    ("reward_u", |s| s.reward_u),
];

/// What one environment of a vector step did.
enum Outcome {
    Stepped(Box<Step>),
    Reset(Vec<f64>),
}

/// The most environments one vector environment holds: each holds a MuJoCo model's data, so the
/// bound keeps a mistyped count (`2**40`) from exhausting memory before anything is simulated.
const MAX_VECTOR_ENVS: usize = 1024;

#[pymethods]
impl VectorEnv {
    #[new]
    #[pyo3(signature = (settings, config, w, num_envs))]
    fn new(settings: &str, config: Option<PathBuf>, w: f64, num_envs: usize) -> PyResult<Self> {
        if !(1..=MAX_VECTOR_ENVS).contains(&num_envs) {
            return Err(to_python(crate::invalid!(
                "num_envs",
                num_envs,
                "must be in 1..={MAX_VECTOR_ENVS}"
            )));
        }
        let factory = factory(settings, config)?;
        let envs = (0..num_envs)
            .map(|_| factory.env(w))
            .collect::<Result<Vec<_>, _>>()
            .map_err(to_python)?;
        Ok(VectorEnv {
            joints: factory.spaces().modules * 2,
            envs: Mutex::new(envs),
            ended: vec![false; num_envs],
        })
    }

    /// Number of actions (every environment's: they share one config).
    #[getter]
    fn actions(&mut self) -> usize {
        let envs = self.envs.get_mut().unwrap_or_else(|p| p.into_inner());
        envs.first().map_or(0, LearningEnv::actions)
    }

    /// Length of each environment's observation (three numbers per joint).
    #[getter]
    fn observation_len(&mut self) -> usize {
        let envs = self.envs.get_mut().unwrap_or_else(|p| p.into_inner());
        envs.first().map_or(0, |env| env.spaces().observation_len)
    }

    /// Resets every environment, environment `i` to start `starts[i]`.
    fn reset(&mut self, py: Python<'_>, starts: Vec<u32>) -> PyResult<Vec<Vec<f64>>> {
        let envs = self.envs.get_mut().unwrap_or_else(|p| p.into_inner());
        check_len("starts", starts.len(), envs.len())?;
        let pool = pool()?;
        let observations = py
            .detach(|| {
                pool.install(|| {
                    envs.par_iter_mut()
                        .zip(&starts)
                        .map(|(env, &start)| env.reset(start).map(|o| o.continuous.to_vec()))
                        .collect::<Result<Vec<_>, _>>()
                })
            })
            .map_err(to_python)?;
        self.ended.fill(false);
        Ok(observations)
    }

    /// Plays `actions[i]` in environment `i`, or resets it to `starts[i]` if its episode ended
    /// at the previous step.
    fn step(
        &mut self,
        py: Python<'_>,
        actions: Vec<i64>,
        starts: Vec<u32>,
    ) -> PyResult<VectorStep> {
        let envs = self.envs.get_mut().unwrap_or_else(|p| p.into_inner());
        check_len("actions", actions.len(), envs.len())?;
        check_len("starts", starts.len(), envs.len())?;
        let actions = actions
            .iter()
            .map(|&a| action_index(a, envs[0].actions()))
            .collect::<Result<Vec<_>, _>>()
            .map_err(to_python)?;
        let ended = &self.ended;
        let pool = pool()?;
        let outcomes = py
            .detach(|| {
                pool.install(|| {
                    envs.par_iter_mut()
                        .enumerate()
                        .map(|(i, env)| {
                            if ended[i] {
                                env.reset(starts[i])
                                    .map(|o| Outcome::Reset(o.continuous.to_vec()))
                            } else {
                                env.step(actions[i]).map(|s| Outcome::Stepped(Box::new(s)))
                            }
                        })
                        .collect::<Result<Vec<_>, _>>()
                })
            })
            .map_err(to_python)?;
        Ok(self.collect(outcomes))
    }

    /// Sets the weight of every environment.
    #[setter]
    fn set_w(&mut self, w: f64) -> PyResult<()> {
        let envs = self.envs.get_mut().unwrap_or_else(|p| p.into_inner());
        envs.iter_mut()
            .try_for_each(|env| env.set_weight(w))
            .map_err(to_python)
    }
}

impl VectorEnv {
    fn collect(&mut self, outcomes: Vec<Outcome>) -> VectorStep {
        let n = outcomes.len();
        let mut out: VectorStep = (
            Vec::with_capacity(n),
            vec![0.0; n],
            vec![false; n],
            vec![false; n],
            vec![false; n],
            (FLOAT_INFO.iter().chain(&VECTOR_EXTRA_INFO))
                .map(|(key, _)| (*key, vec![0.0; n]))
                .collect(),
            Vec::with_capacity(n),
        );
        for (i, outcome) in outcomes.into_iter().enumerate() {
            match outcome {
                Outcome::Reset(observation) => {
                    out.0.push(observation);
                    out.6.push(vec![0.0; self.joints]);
                    out.4[i] = true;
                    self.ended[i] = false;
                }
                Outcome::Stepped(step) => {
                    let values = (FLOAT_INFO.iter().chain(&VECTOR_EXTRA_INFO))
                        .map(|(_, value)| value(&step));
                    for ((_, column), value) in out.5.iter_mut().zip(values) {
                        column[i] = value;
                    }
                    out.6.push(step.slot.joint_power_w.to_vec());
                    out.1[i] = step.reward_u;
                    out.2[i] = step.terminated;
                    out.3[i] = step.truncated;
                    self.ended[i] = step.done();
                    out.0.push(step.observation.continuous.to_vec());
                }
            }
        }
        out
    }
}

fn check_len(key: &str, len: usize, num_envs: usize) -> PyResult<()> {
    if len == num_envs {
        Ok(())
    } else {
        Err(to_python(crate::invalid!(
            key,
            len,
            "must hold one value per environment ({num_envs})"
        )))
    }
}

/// The hypervolume of `(f_p, f_v)` points against `(0, 0)`, as `hypervolume.csv` computes it
/// ([`crate::math::hypervolume`]): external agents' fronts are measured with the same rule.
#[pyfunction]
fn hypervolume(points: Vec<(f64, f64)>) -> f64 {
    crate::math::hypervolume(&points)
}

/// snakegait's environments, for the Gymnasium classes of the `snakegait` package.
#[pymodule(name = "_snakegait")]
mod extension {
    #[pymodule_export]
    use super::{hypervolume, Env, Renderer, State, VectorEnv};

    use pyo3::prelude::*;

    #[pymodule_init]
    fn init(module: &Bound<'_, PyModule>) -> PyResult<()> {
        // The largest start index `reset` takes (a lift of 1 mm).
        module.add("MAX_START", super::MAX_START)?;
        // Objectives of the vector reward (f_p, f_v; eq. 14).
        module.add("REWARD_DIM", crate::env::REWARD_DIM)?;
        module.add("RenderError", module.py().get_type::<super::RenderError>())
    }
}
