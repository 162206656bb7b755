//! The controller's configuration: every parameter, SI units, validated once.

use crate::config_error::{ConfigError, check};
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
        // Relations between the blocks.
        let period = self.footstep.control_period;
        check::not_above(
            "estimation.min_dt",
            self.estimation.min_dt,
            "footstep.control_period",
            period,
        )?;
        check::not_above(
            "footstep.control_period",
            period,
            "estimation.max_dt",
            self.estimation.max_dt,
        )?;
        check::not_above(
            "footstep.control_period",
            period,
            "motion.max_tick_period",
            self.motion.max_tick_period,
        )?;
        // The motion generator must be able to step as fast as the nominal gait: the
        // shortest nominal step (walking in place, 2τ_δ) must not be shorter than
        // 1/max_step_frequency.
        let shape = self.footstep.shape();
        let shortest =
            2.0 * crate::footstep::reference::time_from_apex(&shape, shape.min_lateral_exchange);
        if shortest * self.motion.max_step_frequency < 1.0 {
            return Err(check::invalid(
                "motion.max_step_frequency",
                self.motion.max_step_frequency,
                "must allow the nominal step: at least 1/(2·τ_δ), τ_δ = acosh(footstep.min_lateral_exchange / footstep.lateral_apex_distance) / footstep.pendulum_constant",
            ));
        }
        Ok(())
    }
}
