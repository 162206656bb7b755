//! One fault vocabulary for every stage: [`Faults`], the flags of one tick. State
//! estimation and footstep control each return the flags they raised, the controller
//! merges them with its own (the bad-input policy is in [`crate::controller`]). Bits
//! 0–13 are taken; the hardware layer and the simulator have room above them for their
//! own (bus errors, injected faults) in the same `u32`.
//!
//! A bit set through the `bitflags` crate (`no_std`): `contains`, `insert`, `|`, `bits`,
//! `iter_names` …; the representation is private.

bitflags::bitflags! {
    /// Fault flags of one tick. Each clears as soon as its cause is gone.
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
    #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
    #[cfg_attr(feature = "serde", serde(transparent))]
    pub struct Faults: u32 {
        /// A joint angle was invalid (non-finite or beyond the plausible range) and its
        /// last good value was used.
        const JOINT_ANGLE_INVALID = 1 << 0;
        /// The IMU reading was invalid (non-finite or implausible).
        const IMU_INVALID = 1 << 1;
        /// The IMU repeated the same reading for too long.
        const IMU_STALE = 1 << 2;
        /// No IMU reading this tick.
        const IMU_MISSING = 1 << 3;
        /// `dt` was not usable.
        const TIME_JUMP = 1 << 4;
        /// The CoM state was not finite; the filter coasted.
        const COM_REJECTED = 1 << 5;
        /// The CoM state was implausible and clamped.
        const COM_CLAMPED = 1 << 6;
        /// The command was sanitised.
        const COMMAND_SANITIZED = 1 << 7;
        /// The robot is considered fallen.
        const FALLEN = 1 << 8;
        /// Footstep control fell back to the open-loop gait because of IMU faults.
        const OPEN_LOOP_FALLBACK = 1 << 9;
        /// A joint angle was marked stale in [`Sensors::joint_valid`](crate::Sensors)
        /// (its servo did not answer) and its last good value was used.
        const JOINT_STALE = 1 << 10;
        /// The predictive filter's model left the plausible range and was reset to the
        /// measurement.
        const MODEL_RESET = 1 << 11;
        /// The model crossed an executed support exchange that the measurement did not
        /// show within `footstep.exchange_tolerance`; it was reset to the measurement.
        const EXCHANGE_MISMATCH = 1 << 12;
    }
}

impl Faults {
    /// No fault.
    pub const NONE: Faults = Faults::empty();

    /// Sets `flag` if `condition` holds (never clears).
    pub(crate) fn set_if(&mut self, flag: Faults, condition: bool) {
        if condition {
            self.insert(flag);
        }
    }
}

#[cfg(feature = "defmt")]
impl defmt::Format for Faults {
    fn format(&self, f: defmt::Formatter) {
        defmt::write!(f, "Faults({=u32:#x})", self.bits());
    }
}
