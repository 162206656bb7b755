//! The fault flags of one tick (the bad-input policy is in [`crate::controller`]).

/// Fault flags of one tick (a bit set; see the module docs for the policy).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Faults(pub u16);

impl Faults {
    /// No fault.
    pub const NONE: Faults = Faults(0);
    /// A joint angle was invalid and replaced.
    pub const JOINT_ANGLE_INVALID: Faults = Faults(1 << 0);
    /// The IMU reading was invalid (non-finite or implausible).
    pub const IMU_INVALID: Faults = Faults(1 << 1);
    /// The IMU repeated the same reading for too long.
    pub const IMU_STALE: Faults = Faults(1 << 2);
    /// No IMU reading this tick.
    pub const IMU_MISSING: Faults = Faults(1 << 3);
    /// `dt` was not usable.
    pub const TIME_JUMP: Faults = Faults(1 << 4);
    /// The CoM state was not finite; the filter coasted.
    pub const COM_REJECTED: Faults = Faults(1 << 5);
    /// The CoM state was implausible and clamped.
    pub const COM_CLAMPED: Faults = Faults(1 << 6);
    /// The command was sanitised.
    pub const COMMAND_SANITIZED: Faults = Faults(1 << 7);
    /// The robot is considered fallen.
    pub const FALLEN: Faults = Faults(1 << 8);
    /// Footstep control fell back to the open-loop gait because of IMU faults.
    pub const OPEN_LOOP_FALLBACK: Faults = Faults(1 << 9);
    /// A joint angle was marked stale in [`Sensors::joint_valid`](crate::Sensors) (its
    /// servo did not answer) and its last good value was used.
    pub const JOINT_STALE: Faults = Faults(1 << 10);

    /// True if every flag of `other` is set.
    pub const fn contains(self, other: Faults) -> bool {
        self.0 & other.0 == other.0
    }

    /// True if no flag is set.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    pub(crate) fn set_if(&mut self, flag: Faults, condition: bool) {
        if condition {
            self.0 |= flag.0;
        }
    }
}
