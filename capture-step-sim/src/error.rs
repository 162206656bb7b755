//! One error type for everything a user can get wrong: every variant names the file
//! (and, where there is one, the field).

use std::path::PathBuf;

/// What went wrong while loading a robot or running a scenario.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A TOML file is not valid TOML, or has a field of the wrong type or an unknown field.
    #[error("{path}: {message}")]
    Toml {
        /// The file.
        path: PathBuf,
        /// What the parser said (it names the line and the field).
        message: String,
    },
    /// MuJoCo could not load the MJCF file.
    #[error("{path}: MuJoCo could not load the model: {message}")]
    Model {
        /// The MJCF file.
        path: PathBuf,
        /// MuJoCo's message.
        message: String,
    },
    /// The robot description (joint map, body names, sensors) does not fit the model.
    #[error("{path}: field `{field}`: {message}")]
    Field {
        /// The file with the offending field.
        path: PathBuf,
        /// The field, as a TOML path (`joints.left_knee.mjcf`).
        field: String,
        /// What is wrong.
        message: String,
    },
    /// The controller configuration is invalid (the core's own validation).
    #[error("{path}: field `{parameter}` = {value}: {reason}")]
    Config {
        /// The configuration file.
        path: PathBuf,
        /// The parameter the core rejected.
        parameter: &'static str,
        /// Its value.
        value: f32,
        /// Why.
        reason: String,
    },
    /// A fault-injection setting is invalid (from the `--faults` file or a flag).
    #[error("fault injection: field `{field}`: {message}")]
    Fault {
        /// The field, as a TOML path (`faults.weak_servo.fraction`).
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A scenario parameter is out of range (the command, the duration, …).
    #[error("scenario: {0}")]
    Scenario(String),
    /// The simulation produced a non-finite state (MuJoCo diverged).
    #[error("the simulation diverged at t = {time:.3} s: {message}")]
    Diverged {
        /// Simulated time, s.
        time: f64,
        /// What was non-finite.
        message: String,
    },
}

impl SimError {
    /// A [`SimError::Field`] for `path`.
    pub fn field(
        path: impl Into<PathBuf>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        SimError::Field {
            path: path.into(),
            field: field.into(),
            message: message.into(),
        }
    }

    /// A [`SimError::Fault`].
    pub fn fault(field: impl Into<String>, message: impl Into<String>) -> Self {
        SimError::Fault {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// `v` finite and within [`lo`, `hi`], or the error `(name, reason)` every run-condition
/// check reports (`SensorConfig::validate`, `FaultConfig::validate`).
pub(crate) fn check_range(
    name: &'static str,
    v: f64,
    lo: f64,
    hi: f64,
) -> Result<(), (&'static str, String)> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err((name, format!("must lie within [{lo}, {hi}], not {v}")))
    }
}
