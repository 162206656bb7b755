//! The controller's configuration: every parameter, SI units, validated once.

use crate::config_error::ConfigError;
use crate::footstep::FootstepConfig;

/// Every parameter of the controller. Build it (or take [`Config::default`], the
/// reference robot), then hand it to a constructor, which validates it once: no
/// controller can exist with an invalid configuration.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Config {
    /// Footstep Control (Section 6).
    pub footstep: FootstepConfig,
}

impl Config {
    /// Checks every parameter; the error names the first offending one and why.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.footstep.validate()
    }
}
