//! [`Telemetry`]: a `Copy` snapshot of every intermediate of one tick.

use crate::faults::Faults;
use crate::joints::Side;
use crate::types::{Amplitude, ComState, Command, Mode, StepTimeCase, Zmp};

/// Everything needed to plot the paper's Figs. 5, 12 and 14 for one tick. `Copy`, small.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Telemetry {
    /// Controller time: the sum of the usable `dt`s, s (accumulated in whole
    /// microseconds, so it does not stall; the `f32` shown here resolves 1 ms up to
    /// about 4.6 h and 0.03 s at 73 h).
    pub time: f32,
    /// The mode after this tick.
    pub mode: Mode,
    /// Faults of this tick.
    pub faults: Faults,
    /// The acceleration-limited command V̌ used this tick.
    pub command: Command,
    /// The support foot λ from state estimation.
    pub support: Side,
    /// True if state estimation saw a support exchange this tick.
    pub support_exchanged: bool,
    /// Motion phase μ, rad.
    pub phase: f32,
    /// Gait weight (0 = halt pose, 1 = full gait).
    pub gait_weight: f32,
    /// Trunk roll and pitch used for the tilted pose, rad.
    pub trunk_roll: f32,
    /// Trunk pitch, rad.
    pub trunk_pitch: f32,
    /// Swing minus support sole height, m.
    pub foot_height_difference: f32,
    /// The ankle feedback's correction of both feet's roll this tick, rad, before the
    /// gait weight scales it into the joint targets (`motion.ankle_feedback`, with its
    /// ZMP feed-forward −k·Z_y; 0 while it is off, slewing back to 0 without a trusted
    /// IMU).
    pub foot_correction_roll: f32,
    /// The ankle feedback's correction of both feet's pitch this tick, rad (positive:
    /// the feet turned as the trunk's positive pitch, so a forward lean is pushed back;
    /// with the ZMP feed-forward +k·Z_x).
    pub foot_correction_pitch: f32,
    /// rx: raw CoM state from state estimation (footstep frame).
    pub com_measured: ComState,
    /// mx: the predictive filter's model state.
    pub com_filtered: ComState,
    /// tx: the latency-compensated state balance control used.
    pub com_predicted: ComState,
    /// s: the nominal exchange state.
    pub nominal: ComState,
    /// Z: ZMP offset, m.
    pub zmp: Zmp,
    /// A: swing amplitude from footstep control.
    pub amplitude: Amplitude,
    /// T: step time from footstep control, s.
    pub step_time: f32,
    /// The step time actually handed to the motion generator (T resynchronised with the
    /// motion phase, see [`crate::motion::phase::resynchronised_step_time`]), s.
    pub motion_step_time: f32,
    /// Ť: nominal step time left, s.
    pub nominal_step_time: f32,
    /// The case of Eq. (28) that chose T.
    pub step_time_case: StepTimeCase,
    /// True if capture steps were active (not open loop) this tick.
    pub closed_loop: bool,
}
