//! The shared vocabulary of the controller: what goes in, what comes out, and the
//! states and commands every stage speaks of. At the bottom of the house: it depends
//! only on the joint set and the math helpers.

use crate::joints::{JointArray, Side};
use crate::math;

/// The CoM state of one axis relative to the pendulum base: position (m) and velocity (m/s).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct AxisState {
    /// Position relative to the pendulum base, m.
    pub position: f32,
    /// Velocity, m/s.
    pub velocity: f32,
}

/// The 2-D CoM state c = (c_x, ċ_x, c_y, ċ_y) in the support-foot frame (origin under
/// the support ankle, x forward, y left, z up): for state estimation (Section 5.2) the
/// ground projection of the tracked point (hip midpoint + CoM offset) in the footstep
/// frame, for footstep control the pendulum's state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ComState {
    /// Sagittal position c_x, m.
    pub x: f32,
    /// Sagittal velocity ċ_x, m/s.
    pub vx: f32,
    /// Lateral position c_y, m.
    pub y: f32,
    /// Lateral velocity ċ_y, m/s.
    pub vy: f32,
}

impl ComState {
    /// True if all four components are finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.vx.is_finite() && self.y.is_finite() && self.vy.is_finite()
    }

    /// The sagittal axis as an [`AxisState`].
    pub fn sagittal(&self) -> AxisState {
        AxisState {
            position: self.x,
            velocity: self.vx,
        }
    }

    /// The lateral axis as an [`AxisState`].
    pub fn lateral(&self) -> AxisState {
        AxisState {
            position: self.y,
            velocity: self.vy,
        }
    }

    /// Euclidean norm of the difference of two states over all four components
    /// (metres and metres per second mixed, as in the paper's Eq. 26).
    pub fn distance(&self, other: &ComState) -> f32 {
        let dx = self.x - other.x;
        let dvx = self.vx - other.vx;
        let dy = self.y - other.y;
        let dvy = self.vy - other.vy;
        math::sqrt(dx * dx + dvx * dvx + dy * dy + dvy * dvy)
    }
}

/// A ZMP offset Z = (Z_x, Z_y) from the support-foot origin, m.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Zmp {
    /// Sagittal offset Z_x, m.
    pub x: f32,
    /// Lateral offset Z_y, m.
    pub y: f32,
}

/// The walking command V̌ = (V̌_x, V̌_y, V̌_ψ) ∈ [−1, 1]³ (sagittal, lateral, rotational),
/// a fraction of the configured maximum step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Command {
    /// Sagittal command V̌_x (forward positive), 1.
    pub x: f32,
    /// Lateral command V̌_y (left positive), 1.
    pub y: f32,
    /// Rotational command V̌_ψ (counter-clockwise positive), 1.
    pub yaw: f32,
}

impl Command {
    /// A command.
    pub const fn new(x: f32, y: f32, yaw: f32) -> Self {
        Command { x, y, yaw }
    }

    /// Each component clamped to [−1, 1]; NaN becomes 0 (stand still).
    pub fn sanitized(self) -> Command {
        let f = |v: f32| {
            if v.is_nan() {
                0.0
            } else {
                math::clamp(v, -1.0, 1.0)
            }
        };
        Command {
            x: f(self.x),
            y: f(self.y),
            yaw: f(self.yaw),
        }
    }
}

/// The swing amplitude A = (A_x, A_y, A_ψ) handed to the motion generator: sagittal,
/// lateral and rotational step, in units of the command (1 = the nominal full step).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Amplitude {
    /// A_x, sagittal (drives leg pitch), 1.
    pub x: f32,
    /// A_y, lateral (drives leg roll), 1.
    pub y: f32,
    /// A_ψ, rotational (drives leg yaw), 1.
    pub yaw: f32,
}

impl Amplitude {
    /// The zero amplitude (stepping in place).
    pub const ZERO: Amplitude = Amplitude {
        x: 0.0,
        y: 0.0,
        yaw: 0.0,
    };

    /// ‖A‖∞ = max(|A_x|, |A_y|, |A_ψ|) (used by Eq. 7). NaN components count as 0.
    pub fn inf_norm(&self) -> f32 {
        let x = math::abs(math::finite_or(self.x, 0.0));
        let y = math::abs(math::finite_or(self.y, 0.0));
        let yaw = math::abs(math::finite_or(self.yaw, 0.0));
        let xy = if x > y { x } else { y };
        if xy > yaw { xy } else { yaw }
    }

    /// Each component made finite (NaN/±∞ → 0: stop in that direction) and clamped
    /// into [−`max_amplitude`, `max_amplitude`] (a non-finite or negative bound acts as 0).
    pub fn sanitized(&self, max_amplitude: f32) -> Amplitude {
        let m = if max_amplitude.is_finite() && max_amplitude > 0.0 {
            max_amplitude
        } else {
            0.0
        };
        let f = |x: f32| math::clamp(math::finite_or(x, 0.0), -m, m);
        Amplitude {
            x: f(self.x),
            y: f(self.y),
            yaw: f(self.yaw),
        }
    }

    /// Moves `self` toward `target` by at most `max_change` per component (slew limit).
    pub fn approach(&self, target: &Amplitude, max_change: f32) -> Amplitude {
        let m = if max_change.is_finite() && max_change > 0.0 {
            max_change
        } else {
            0.0
        };
        Amplitude {
            x: math::approach(self.x, target.x, m),
            y: math::approach(self.y, target.y, m),
            yaw: math::approach(self.yaw, target.yaw, m),
        }
    }
}

/// One tick's IMU data.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ImuReading {
    /// Roll and pitch reported by the IMU, rad (convention in the module docs).
    Attitude {
        /// Trunk roll, rad.
        roll: f32,
        /// Trunk pitch, rad.
        pitch: f32,
    },
    /// Raw inertial data. The two vectors are plain arrays, so that `Sensors` keeps its
    /// serde and defmt forms; an nalgebra `Vector3<f32>` converts with `.into()` both
    /// ways (`gyro: v.into()`, `Vector3::from(gyro)`).
    Raw {
        /// Angular velocity of the trunk, rad/s, trunk frame (x, y, z).
        gyro: [f32; 3],
        /// Specific force (reads +g upward at rest), m/s², trunk frame (x, y, z).
        accel: [f32; 3],
    },
    /// No IMU data this tick.
    Missing,
}

/// What the robot reports each control cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Sensors {
    /// Measured joint angles q̂, rad, in the conventions of [`crate::joints`].
    pub joint_angles: JointArray<f32>,
    /// The IMU's reading this cycle.
    pub imu: ImuReading,
    /// Which entries of `joint_angles` are fresh this cycle. A servo that did not answer
    /// is `false` (stale), not NaN: its angle is ignored, the joint's last good value is
    /// used, and `Faults::JOINT_STALE` is raised. [`Sensors::new`] marks all fresh.
    pub joint_valid: JointArray<bool>,
    /// Time since the previous tick, s (nominally the control period). State estimation
    /// and the motion phase use it; footstep control assumes the configured period ρ
    /// (`footstep.control_period`), so jitter is tolerated but a different loop rate
    /// needs ρ configured to match.
    pub dt: f32,
}

impl Sensors {
    /// Sensor data with every joint angle fresh.
    pub fn new(joint_angles: JointArray<f32>, imu: ImuReading, dt: f32) -> Self {
        Sensors {
            joint_angles,
            imu,
            joint_valid: JointArray::splat(true),
            dt,
        }
    }
}

/// Joint position targets q, rad: finite and within the configured joint limits.
pub type JointTargets = JointArray<f32>;

/// The controller's mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Mode {
    /// Standing in the halt pose.
    #[default]
    Halt,
    /// Blending from the halt pose into stepping in place.
    Starting,
    /// Walking: the command is followed, capture steps (or the open loop) active.
    Walking,
    /// Blending from stepping back to the halt pose (entered from `Walking` at a support
    /// exchange, or from `Starting` at once when walking is no longer requested).
    Stopping,
    /// The trunk tilted beyond the fall threshold: no stepping, halt pose.
    Fallen,
}

/// The cases of Eq. (28) / Fig. 10, in the crate's total order (see `footstep::balance::step_time`, Eq. 28).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum StepTimeCase {
    /// Fig. 10a: T = T(s_y), the CoM reaches the lateral exchange location.
    #[default]
    LateralExchange,
    /// Fig. 10b: the sagittal limit ±c_x^max is reached first.
    SagittalLimit,
    /// Fig. 10c: s_y is never reached; step at the irregular lateral apex.
    IrregularApex,
    /// Fig. 10c: s_y is never reached and no apex lies ahead; step now (T = 0).
    Immediate,
    /// Fig. 10d: the CoM tips over the support foot; slow the stepping down.
    Tipping,
}

/// A support exchange the motion side (the motion generator, or a world that realises
/// the commanded steps) executed: footstep control's own clock for the step.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Exchange {
    /// The foot that supports after the exchange.
    pub support: Side,
    /// How long before this tick it happened, s (within the last one or two periods).
    pub age: f32,
}

impl Exchange {
    /// The same exchange `dt` s later (its age grown by `dt`, s).
    pub fn aged(self, dt: f32) -> Exchange {
        Exchange {
            support: self.support,
            age: self.age + dt,
        }
    }
}
