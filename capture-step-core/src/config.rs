//! The controller's configuration: every parameter, SI units, validated once.

use crate::config_error::ConfigError;
use crate::controller::ControllerConfig;
use crate::estimation::EstimationConfig;
use crate::footstep::FootstepConfig;
use crate::motion::MotionConfig;

/// Every parameter of the controller, one struct per block of the paper's Fig. 1.
///
/// Build it (or take [`Config::default`], the reference robot, NimbRo-OP2), then hand it
/// to [`Controller::new`](crate::Controller::new), which validates it once: no
/// controller can exist with an invalid configuration, and the error names the
/// parameter (`"footstep.lateral_apex_distance"`, `"motion.swing_start_phase"`, …) and
/// the reason.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Config {
    /// Footstep Control (Section 6).
    pub footstep: FootstepConfig,
    /// The Motion Generator (Section 4).
    pub motion: MotionConfig,
    /// State Estimation (Section 5).
    pub estimation: EstimationConfig,
    /// The controller's own logic: command limits, modes, fall handling.
    pub controller: ControllerConfig,
}

impl Config {
    /// Checks every parameter and the relations between blocks; the error names the
    /// first offending parameter and why.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.footstep.validate()?;
        self.motion.validate()?;
        self.estimation.validate()?;
        self.controller.validate()?;
        Ok(())
    }
}
