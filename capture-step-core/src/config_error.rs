//! The error that names an invalid configuration parameter and the reason.

use core::fmt;

/// Why a parameter was rejected.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum ConfigErrorReason {
    /// The value is NaN or infinite.
    NotFinite,
    /// The value is subnormal (non-zero but smaller in magnitude than the smallest normal
    /// `f32`, about 1.2e-38): no physical parameter is, and arithmetic on it overflows.
    Subnormal,
    /// The value lies outside `[min, max]`.
    OutOfRange {
        /// Smallest allowed value.
        min: f32,
        /// Largest allowed value.
        max: f32,
    },
    /// The value must be strictly greater than another parameter's value.
    MustExceed {
        /// The parameter it must exceed.
        other: &'static str,
    },
    /// The value must not exceed another parameter's value.
    MustNotExceed {
        /// The parameter it must not exceed.
        other: &'static str,
    },
    /// A relation that is explained in words.
    Invalid(&'static str),
}

/// An invalid configuration: which parameter, and why.
///
/// Returned by every constructor that takes a configuration; no controller can be
/// built from a configuration that produces one.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ConfigError {
    /// Dotted path of the parameter, e.g. `"footstep.lateral_apex_distance"`.
    pub parameter: &'static str,
    /// The value that was rejected (NaN if it was NaN).
    pub value: f32,
    /// Why it was rejected.
    pub reason: ConfigErrorReason,
}

impl fmt::Display for ConfigErrorReason {
    /// The reason in words, e.g. "must lie within [0.5, 20]".
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ConfigErrorReason::NotFinite => write!(f, "must be a finite number"),
            ConfigErrorReason::Subnormal => {
                write!(f, "must be zero or a normal number (it is subnormal)")
            }
            ConfigErrorReason::OutOfRange { min, max } => {
                write!(f, "must lie within [{min}, {max}]")
            }
            ConfigErrorReason::MustExceed { other } => write!(f, "must be greater than `{other}`"),
            ConfigErrorReason::MustNotExceed { other } => {
                write!(f, "must not be greater than `{other}`")
            }
            ConfigErrorReason::Invalid(why) => write!(f, "{why}"),
        }
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "invalid configuration parameter `{}` = {}: {}",
            self.parameter, self.value, self.reason
        )
    }
}

impl core::error::Error for ConfigError {}

/// Small checks used by every `validate()`.
pub(crate) mod check {
    use super::{ConfigError, ConfigErrorReason};

    fn err(parameter: &'static str, value: f32, reason: ConfigErrorReason) -> ConfigError {
        ConfigError {
            parameter,
            value,
            reason,
        }
    }

    /// Finite, and zero or normal (subnormals are rejected). Every other check starts
    /// with this one.
    pub fn finite(parameter: &'static str, value: f32) -> Result<f32, ConfigError> {
        if !value.is_finite() {
            Err(err(parameter, value, ConfigErrorReason::NotFinite))
        } else if value != 0.0 && !value.is_normal() {
            Err(err(parameter, value, ConfigErrorReason::Subnormal))
        } else {
            Ok(value)
        }
    }

    /// Finite and within `[min, max]`.
    pub fn range(
        parameter: &'static str,
        value: f32,
        min: f32,
        max: f32,
    ) -> Result<f32, ConfigError> {
        finite(parameter, value)?;
        if value >= min && value <= max {
            Ok(value)
        } else {
            Err(err(
                parameter,
                value,
                ConfigErrorReason::OutOfRange { min, max },
            ))
        }
    }

    /// `value > other_value`.
    pub fn exceeds(
        parameter: &'static str,
        value: f32,
        other: &'static str,
        other_value: f32,
    ) -> Result<f32, ConfigError> {
        if value > other_value {
            Ok(value)
        } else {
            Err(err(
                parameter,
                value,
                ConfigErrorReason::MustExceed { other },
            ))
        }
    }

    /// `value <= other_value`.
    pub fn not_above(
        parameter: &'static str,
        value: f32,
        other: &'static str,
        other_value: f32,
    ) -> Result<f32, ConfigError> {
        if value <= other_value {
            Ok(value)
        } else {
            Err(err(
                parameter,
                value,
                ConfigErrorReason::MustNotExceed { other },
            ))
        }
    }

    /// A relation explained in words.
    pub fn invalid(parameter: &'static str, value: f32, why: &'static str) -> ConfigError {
        err(parameter, value, ConfigErrorReason::Invalid(why))
    }
}
