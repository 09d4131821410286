//! The crate's single error type, in the style of polars: one enum, one `Result` alias, and every
//! variant carries the context (file, key, value, MuJoCo's own message) a user needs to fix it.

use std::path::PathBuf;

/// Everything that can go wrong in snakegait.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The linked MuJoCo library is not the version the FFI was generated for.
    #[error("MuJoCo version mismatch: linked library reports {found}, snakegait needs {expected} (Debian libmujoco-dev 2.2.2)")]
    MujocoVersion {
        /// Version the build expects (`mjVERSION_HEADER`).
        expected: i32,
        /// Version reported by `mj_version()`.
        found: i32,
    },
    /// MuJoCo refused to load or compile a model file.
    #[error("{}: {message}", path.display())]
    ModelLoad {
        /// The model file.
        path: PathBuf,
        /// MuJoCo's message (or ours, for a missing file).
        message: String,
    },
    /// A named element the robot needs is absent from the model.
    #[error("{}: no {kind} named '{name}' in the model", path.display())]
    UnknownName {
        /// The model file.
        path: PathBuf,
        /// Element kind (body, joint, actuator).
        kind: &'static str,
        /// The missing name.
        name: String,
    },
    /// The model loads, but does not have the structure the snake environment assumes.
    #[error("{}: {message}", path.display())]
    ModelStructure {
        /// The model file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// MuJoCo raised a fatal error (`mju_error`) inside a call; the data has been reset.
    #[error("MuJoCo error in {call}: {message}")]
    Mujoco {
        /// The API call that failed.
        call: &'static str,
        /// MuJoCo's message.
        message: String,
    },
    /// Offscreen rendering is unavailable or failed (no EGL / OpenGL, a MuJoCo GL error).
    #[error("rendering: {0}")]
    Render(String),
    /// The simulation raised a warning (bad qacc, auto-reset, contact overflow...); the rollout is void.
    #[error("{}: MuJoCo simulation warning {warning} ({message}; detected at the end of the slot, t = {time_s:.3} s)", model.display())]
    SimulationWarning {
        /// The model file.
        model: PathBuf,
        /// Warning kind, named after `mjtWarning`.
        warning: &'static str,
        /// Simulated time when it was detected (MuJoCo's message gives the time it occurred).
        time_s: f64,
        /// MuJoCo's message, if it sent one.
        message: String,
    },
    /// The simulation state contains a non-finite value.
    #[error("non-finite simulation state at t = {time_s:.3} s ({what})")]
    NonFinite {
        /// Simulated time when it was detected.
        time_s: f64,
        /// Which quantity.
        what: &'static str,
    },
    /// A command-line or configuration value is out of its valid range.
    #[error("invalid value for {key}: {value} ({reason})")]
    InvalidValue {
        /// The option or key.
        key: String,
        /// The offending value.
        value: String,
        /// Why it is rejected.
        reason: String,
    },
    /// A configuration file cannot be parsed or has an unknown key.
    #[error("{}: {}{message}", file.display(), if key.is_empty() { String::new() } else { format!("{key}: ") })]
    Config {
        /// The config file.
        file: PathBuf,
        /// Where: a line number or the `--set` assignment (may be empty).
        key: String,
        /// What is wrong, one line.
        message: String,
    },
    /// A configuration value is out of range or inconsistent.
    #[error("{}: {}{key} = {value}: {reason}", file.display(), origin.as_ref().map_or(String::new(), |o| format!("{o}: ")))]
    ConfigValue {
        /// The config file.
        file: PathBuf,
        /// The `--set` assignment that set the value, when one did.
        origin: Option<String>,
        /// Dotted key path, e.g. `scenarios[0].schedule[1].w`.
        key: String,
        /// The offending value.
        value: String,
        /// Why it is rejected.
        reason: String,
    },
    /// A results folder or one of its files is not what snakegait wrote (missing file, column or
    /// manifest key, wrong type).
    #[error("{}: {message}", path.display())]
    Results {
        /// The folder or file.
        path: PathBuf,
        /// What is wrong, one line.
        message: String,
    },
    /// A model's integration setting does not meet the convergence criterion of
    /// `snakegait converge` (docs/DESIGN.md, "Converged physics").
    #[error("{}: {setting} does not meet the convergence criterion against {finest}: {failures}", model.display())]
    NotConverged {
        /// The model file.
        model: PathBuf,
        /// The judged setting, e.g. `Euler 5 ms`.
        setting: String,
        /// The finest setting of the ladder.
        finest: String,
        /// Every violated part, `; `-separated.
        failures: String,
    },
    /// polars failed to build, encode or decode a table.
    #[cfg(feature = "report")]
    #[error("results table: {}", one_line(&.0.to_string()))]
    Polars(#[from] polars::prelude::PolarsError),
    /// JSON could not be encoded or decoded.
    #[error("JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// plotters failed to draw a figure.
    #[error("figure {stem}: {message}")]
    Figure {
        /// The figure's file stem.
        stem: &'static str,
        /// plotters' message.
        message: String,
    },
    /// A worker thread of the run ended before handing over its results.
    #[error("the {0} stopped before the run finished")]
    WorkerStopped(&'static str),
    /// An error with what was being done when it happened.
    #[error("{context}: {source}")]
    Context {
        /// What was being done.
        context: String,
        /// The error.
        #[source]
        source: Box<Error>,
    },
    /// File-system failure, with the path involved.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// `Result` with the crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

/// An [`Error::InvalidValue`] naming `key`, `value` and the reason: a format string with its
/// arguments, or any `Into<String>` expression; in the style of polars' `polars_err!`.
///
/// ```
/// use snakegait::invalid;
/// let low = 1;
/// let err = invalid!("env.max_slots", 0, "must be at least {low}");
/// assert_eq!(err.to_string(), "invalid value for env.max_slots: 0 (must be at least 1)");
/// let reason = String::from("unknown");
/// assert!(invalid!("methods[0]", "\"X\"", reason).to_string().ends_with("(unknown)"));
/// ```
#[macro_export]
macro_rules! invalid {
    ($key:expr, $value:expr, $format:literal $(,)?) => {
        $crate::error::Error::InvalidValue {
            key: ($key).into(),
            value: ($value).to_string(),
            reason: format!($format),
        }
    };
    ($key:expr, $value:expr, $format:literal, $($argument:tt)+) => {
        $crate::error::Error::InvalidValue {
            key: ($key).into(),
            value: ($value).to_string(),
            reason: format!($format, $($argument)+),
        }
    };
    ($key:expr, $value:expr, $reason:expr $(,)?) => {
        $crate::error::Error::InvalidValue {
            key: ($key).into(),
            value: ($value).to_string(),
            reason: ($reason).into(),
        }
    };
}

/// Returns an [`invalid!`] error unless `condition` holds, in the style of polars'
/// `polars_ensure!`.
///
/// ```
/// use snakegait::{ensure, error::Result};
/// fn slots(n: usize) -> Result<usize> {
///     ensure!(n >= 1, "env.max_slots", n, "must be at least 1");
///     Ok(n)
/// }
/// assert!(slots(0).unwrap_err().to_string().contains("env.max_slots: 0"));
/// assert_eq!(slots(3).unwrap(), 3);
/// ```
#[macro_export]
macro_rules! ensure {
    ($condition:expr, $key:expr, $value:expr, $($reason:tt)+) => {
        if !$condition {
            return Err($crate::invalid!($key, $value, $($reason)+));
        }
    };
}

/// Adds what was being done to an error ([`Error::Context`]).
pub trait Context<T> {
    /// `context` names the work, e.g. "writing task FI-MORL_seed0_group0".
    fn context(self, context: impl FnOnce() -> String) -> Result<T>;
}

impl<T, E: Into<Error>> Context<T> for std::result::Result<T, E> {
    fn context(self, context: impl FnOnce() -> String) -> Result<T> {
        self.map_err(|err| Error::Context {
            context: context(),
            source: Box::new(err.into()),
        })
    }
}

impl Error {
    /// Attributes a value error raised below the config layer to the config file it came from.
    pub(crate) fn in_config(self, file: &std::path::Path) -> Error {
        match self {
            Error::InvalidValue { key, value, reason } => Error::ConfigValue {
                file: file.to_path_buf(),
                origin: None,
                key,
                value,
                reason,
            },
            other => other,
        }
    }

    /// Wraps an I/O error with the path it concerns.
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}

/// A multi-line message (TOML, polars) folded into one line.
///
/// ```
/// assert_eq!(snakegait::error::one_line("a\n  b \n"), "a b");
/// ```
#[must_use]
pub fn one_line(message: &str) -> String {
    message.split_whitespace().collect::<Vec<_>>().join(" ")
}
