//! The config of an environment on its own (README, "Python"): the keys that describe the robot,
//! its physics, calibration and fuzzy states, without the methods, seeds and scenarios of a run.

use super::{overrides, ExperimentConfig};
use crate::error::{one_line, Error, Result};
use std::path::Path;

/// The top-level config keys an environment uses; sections (`gait`, `env`, `physics`,
/// `calibration`, `fuzzy`) are tables of their README keys.
pub const ENV_KEYS: [&str; 9] = [
    "model",
    "velocity",
    "velocity_point",
    "terminal_at_goal",
    "gait",
    "env",
    "physics",
    "calibration",
    "fuzzy",
];

/// What only a run needs, filled in so that an environment's config is a valid config: one
/// method, seed and episode, and a scenario at w = 0.5. The environment never reads them.
const RUN_PLACEHOLDERS: &str = r#"
name = "environment"
seeds = 1
episodes = 1
methods = ["FI-MORL"]
scenarios = [{ name = "environment", schedule = [{ episode = 0, w = 0.5 }] }]
"#;

impl ExperimentConfig {
    /// An environment's config: the [`ENV_KEYS`] of the config file `base` (its other keys are
    /// ignored), with `settings` over them (a section's table merges key by key into the base's
    /// section), validated. Errors name `origin` (or the base file) and the key.
    ///
    /// ```
    /// use snakegait::experiment::config::ExperimentConfig;
    /// let settings: toml::Table = toml::from_str("model = 'models/snake8.xml'\nenv = { max_slots = 50 }").unwrap();
    /// let config = ExperimentConfig::of_environment("SnakeGaitEnv".as_ref(), None, settings).unwrap();
    /// assert_eq!(config.env.max_slots, 50);
    /// assert_eq!(config.env.control_steps_per_slot, 10, "the other env keys keep their defaults");
    ///
    /// let settings: toml::Table = toml::from_str("seeds = 3").unwrap();
    /// let err = ExperimentConfig::of_environment("SnakeGaitEnv".as_ref(), None, settings).unwrap_err();
    /// assert!(err.to_string().starts_with("SnakeGaitEnv: seeds: not an environment setting"), "{err}");
    /// ```
    pub fn of_environment(
        origin: &Path,
        base: Option<&Path>,
        settings: toml::Table,
    ) -> Result<ExperimentConfig> {
        let config_error = |file: &Path, message: &str| Error::Config {
            file: file.to_path_buf(),
            key: String::new(),
            message: one_line(message),
        };
        let mut table: toml::Table =
            toml::from_str(RUN_PLACEHOLDERS).map_err(|err| config_error(origin, err.message()))?;
        if let Some(file) = base {
            let config = ExperimentConfig::load(file, &[])?;
            let text =
                toml::to_string(&config).map_err(|err| config_error(file, &err.to_string()))?;
            let mut file_table: toml::Table =
                toml::from_str(&text).map_err(|err| config_error(file, err.message()))?;
            for key in ENV_KEYS {
                if let Some(value) = file_table.remove(key) {
                    table.insert(key.into(), value);
                }
            }
        }
        let origin = base.unwrap_or(origin);
        for (key, value) in settings {
            if !ENV_KEYS.contains(&key.as_str()) {
                return Err(Error::Config {
                    file: origin.to_path_buf(),
                    key,
                    message: format!(
                        "not an environment setting (the environment takes {})",
                        ENV_KEYS.join(", ")
                    ),
                });
            }
            match (table.get_mut(&key), value) {
                (Some(toml::Value::Table(section)), toml::Value::Table(new)) => section.extend(new),
                (_, value) => {
                    table.insert(key, value);
                }
            }
        }
        if !table.contains_key("model") {
            return Err(Error::Config {
                file: origin.to_path_buf(),
                key: "model".into(),
                message: "missing: name the MJCF model file".into(),
            });
        }
        let mut config =
            overrides::from_table(table).map_err(|err| config_error(origin, err.message()))?;
        config
            .gait
            .resolve_actions()
            .and_then(|()| config.validate())
            .map_err(|err| err.in_config(origin))?;
        Ok(config)
    }
}
