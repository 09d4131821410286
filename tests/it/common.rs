//! Helpers shared by the integration tests: running the binary, scratch folders, reference
//! policies, and an experiment built from a config with `--set` overrides.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use snakegait::agents::{Agent, Observation, Transition};
use snakegait::experiment::config::ExperimentConfig;
use snakegait::experiment::runner::Experiment;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the `snakegait` binary.
pub fn snakegait(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_snakegait"))
        .args(args)
        .output()
        .expect("binary runs")
}

/// The command succeeded; else its standard error is the failure message.
pub fn assert_success(output: &Output) {
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
}

/// Non-zero exit, exactly one line on stderr that contains every `needle`, and no panic.
pub fn assert_one_line_error(output: &Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "accepted; stderr: {stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    for needle in needles {
        assert!(stderr.contains(needle), "'{needle}' missing from: {stderr}");
    }
}

/// The methods of `experiments/smoke.toml`, in Table 4 order: every method.
pub const SMOKE_METHODS: [&str; 9] = [
    "FI-MORL",
    "FI-MORL-S",
    "FI-SORL",
    "DQN",
    "MO-DQN",
    "PPO",
    "AC",
    "VPG",
    "MO-EC",
];

/// The text of `experiments/smoke.toml` with other `methods` (a TOML array) and `episodes`, on
/// the coarse 5 ms variant of the model (`[physics]`) and without the optimum: for tests of files
/// and processes, which need neither learning, converged physics nor the yardstick.
pub fn coarse_smoke(methods: &str, episodes: u32) -> String {
    let text = std::fs::read_to_string("experiments/smoke.toml").unwrap();
    let cut = text
        .replace(
            r#"methods = ["FI-MORL", "FI-MORL-S", "FI-SORL", "DQN", "MO-DQN", "PPO", "AC", "VPG", "MO-EC"]"#,
            &format!("methods = {methods}"),
        )
        .replace("episodes = 40", &format!("episodes = {episodes}"))
        .replace("[optimum]\n", "[optimum]\nenabled = false\n");
    assert!(
        cut.contains(&format!("methods = {methods}"))
            && cut.contains(&format!("episodes = {episodes}"))
            && cut.contains("enabled = false")
    );
    cut + "\n[physics]\ntimestep_s = 0.005\n"
}

/// A fresh, empty folder unique to this test process and `name`.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("snakegait-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Always the same action.
#[derive(Clone)]
pub struct Constant(pub usize);

impl Agent for Constant {
    fn act(&mut self, _: &Observation, _: f64, _: &mut ChaCha8Rng) -> usize {
        self.0
    }
    fn greedy_action(&self, _: &Observation, _: f64) -> usize {
        self.0
    }
    fn learn(&mut self, _: &Transition<'_>, _: f64, _: &mut ChaCha8Rng) {}
    fn boxed_clone(&self) -> Box<dyn Agent> {
        Box::new(self.clone())
    }
}

/// A uniformly random action among `self.0` every slot.
#[derive(Clone)]
pub struct Uniform(pub usize);

impl Agent for Uniform {
    fn act(&mut self, _: &Observation, _: f64, rng: &mut ChaCha8Rng) -> usize {
        rng.random_range(0..self.0)
    }
    fn greedy_action(&self, _: &Observation, _: f64) -> usize {
        0
    }
    fn learn(&mut self, _: &Transition<'_>, _: f64, _: &mut ChaCha8Rng) {}
    fn boxed_clone(&self) -> Box<dyn Agent> {
        Box::new(self.clone())
    }
}

/// The config `path` with `--set`-style overrides.
pub fn load_config(path: &str, overrides: &[&str]) -> ExperimentConfig {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    ExperimentConfig::load(Path::new(path), &overrides).unwrap()
}

/// The experiment of `config` (loaded from `path`), calibrated.
pub fn experiment<'a>(config: &'a ExperimentConfig, path: &str) -> Experiment<'a> {
    snakegait::experiment::prepare(config, Path::new(path))
        .unwrap()
        .0
}

/// Mean `return_u` of `episodes` episodes of `agent` at weight `w`.
pub fn policy_return(
    experiment: &Experiment,
    agent: &mut dyn Agent,
    w: f64,
    episodes: usize,
    seed: u64,
) -> f64 {
    let mut env = experiment.new_env().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let total: f64 = (0..episodes)
        .map(|_| {
            experiment
                .run_episode(&mut env, agent, &mut rng, w)
                .unwrap()
                .return_u
        })
        .sum();
    total / episodes as f64
}

/// Every file below `dir` (subfolders as `sub/name`) with its bytes.
pub fn snapshot(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    let mut files = std::collections::BTreeMap::new();
    if let Ok(entries) = std::fs::read_dir(dir) {
        for entry in entries {
            let path = entry.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            if path.is_dir() {
                for (inner, bytes) in snapshot(&path) {
                    files.insert(format!("{name}/{inner}"), bytes);
                }
            } else {
                files.insert(name, std::fs::read(&path).unwrap_or_default());
            }
        }
    }
    files
}

/// A Parquet file's frame.
pub fn read_parquet(path: &Path) -> polars::prelude::DataFrame {
    use polars::prelude::{ParquetReader, SerReader};
    ParquetReader::new(std::fs::File::open(path).unwrap())
        .finish()
        .unwrap()
}

/// A cell as text, strings without quotes.
pub fn text(value: polars::prelude::AnyValue<'_>) -> String {
    match value {
        polars::prelude::AnyValue::String(s) => s.to_string(),
        other => other.to_string(),
    }
}

/// The data rows of a CSV file as strings (polars parses the quoting).
pub fn read_csv_rows(path: &Path) -> Vec<Vec<String>> {
    use polars::prelude::SerReader;
    let frame = polars::prelude::CsvReadOptions::default()
        .try_into_reader_with_file_path(Some(path.to_path_buf()))
        .unwrap()
        .finish()
        .unwrap();
    (0..frame.height())
        .map(|i| {
            frame
                .columns()
                .iter()
                .map(|c| text(c.get(i).unwrap()))
                .collect()
        })
        .collect()
}
