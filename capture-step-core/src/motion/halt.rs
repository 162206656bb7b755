//! Halt pose, the halt ↔ gait blend, and the soft (interface) and hard (joint) limits.
//!
//! The joint targets of one tick are built as
//! `halt pose + w·(gait offsets)` in Leg/Arm Interface space, then the soft limits
//! (interface space, "outward" mirrored by the leg sign λ), then Eqs. 1–5, then the hard
//! per-joint limits as the final guard (which also maps any NaN to a finite value).
//!
//! "Outward" quantities are positive away from the body's mid-plane for both sides:
//! robot-frame value = −λ·outward (λ = −1 left, +1 right), so a positive outward roll is
//! a positive roll on the left leg and a negative roll on the right one.

use crate::joints::{JointArray, JointId, Side, arm_joint_ids, leg_joint_ids};
use crate::math;
use crate::motion::leg_interface::{ArmInterface, LegInterface};

/// A closed interval `[min, max]` (units of the quantity it bounds).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Interval {
    /// Lower bound.
    pub min: f32,
    /// Upper bound (≥ `min` in a valid configuration).
    pub max: f32,
}

impl Interval {
    /// `[min, max]`.
    pub const fn new(min: f32, max: f32) -> Self {
        Interval { min, max }
    }

    /// `x` saturated into the interval (a plain clamp: 1-Lipschitz, exact inside the
    /// interval; NaN → `min`; an inverted interval → `min`).
    #[inline]
    pub fn saturate(&self, x: f32) -> f32 {
        math::clamp(x, self.min, self.max)
    }
}

/// The robot-frame value of an "outward" quantity for `side`: −λ·outward.
#[inline]
pub fn outward_to_robot(side: Side, outward: f32) -> f32 {
    -side.sign() * outward
}

/// The halt (standing) pose in interface space. "Outward" values are mirrored per side.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct HaltPose {
    /// Leg extension η (dimensionless, [0, 1]).
    pub leg_extension: f32,
    /// Leg roll, positive outward (rad).
    pub leg_roll_outward: f32,
    /// Leg pitch (rad, positive = foot backward).
    pub leg_pitch: f32,
    /// Foot roll relative to the trunk, positive outward (rad; outward = the sole's outer
    /// edge up).
    pub foot_roll_outward: f32,
    /// Foot pitch relative to the trunk (rad, positive = toes down, the right-hand rule of `crate::joints`).
    pub foot_pitch: f32,
    /// Arm extension (dimensionless, [0, 1]).
    pub arm_extension: f32,
    /// Arm roll, positive outward (rad).
    pub arm_roll_outward: f32,
    /// Arm pitch (rad, positive = hand backward).
    pub arm_pitch: f32,
}

impl Default for HaltPose {
    /// The reference robot's halt pose (reference-robot.md, "Gait (open loop)").
    fn default() -> Self {
        HaltPose {
            leg_extension: 0.03,
            leg_roll_outward: 0.12,
            leg_pitch: 0.015,
            foot_roll_outward: 0.02,
            foot_pitch: 0.0,
            arm_extension: 0.07,
            arm_roll_outward: 0.12,
            arm_pitch: -0.08,
        }
    }
}

impl HaltPose {
    /// The halt Leg Interface of `side` (robot frame, leg yaw 0).
    pub fn leg(&self, side: Side) -> LegInterface {
        LegInterface {
            extension: self.leg_extension,
            leg_roll: outward_to_robot(side, self.leg_roll_outward),
            leg_pitch: self.leg_pitch,
            leg_yaw: 0.0,
            foot_roll: outward_to_robot(side, self.foot_roll_outward),
            foot_pitch: self.foot_pitch,
        }
    }

    /// The halt Arm Interface of `side` (robot frame).
    pub fn arm(&self, side: Side) -> ArmInterface {
        ArmInterface {
            extension: self.arm_extension,
            arm_roll: outward_to_robot(side, self.arm_roll_outward),
            arm_pitch: self.arm_pitch,
        }
    }
}

/// Soft limits in interface space ("outward" ones mirrored per side).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct InterfaceLimits {
    /// Leg extension η (dimensionless, within [0, 1]).
    pub leg_extension: Interval,
    /// Leg roll, positive outward (rad).
    pub leg_roll_outward: Interval,
    /// Leg pitch (rad).
    pub leg_pitch: Interval,
    /// Leg yaw, positive outward = toes out (rad).
    pub leg_yaw_outward: Interval,
    /// Foot roll, positive outward (rad).
    pub foot_roll_outward: Interval,
    /// Foot pitch (rad).
    pub foot_pitch: Interval,
    /// Arm extension (dimensionless, within [0, 1]).
    pub arm_extension: Interval,
    /// Arm roll, positive outward (rad).
    pub arm_roll_outward: Interval,
    /// Arm pitch (rad).
    pub arm_pitch: Interval,
}

impl Default for InterfaceLimits {
    /// The reference robot's soft limits; the extension and leg-yaw limits are this
    /// crate's own (the reference lists none).
    fn default() -> Self {
        InterfaceLimits {
            leg_extension: Interval::new(0.0, 0.5),
            leg_roll_outward: Interval::new(-0.2, 0.5),
            leg_pitch: Interval::new(-0.5, 0.6),
            leg_yaw_outward: Interval::new(-0.6, 0.6),
            foot_roll_outward: Interval::new(-0.4, 0.4),
            foot_pitch: Interval::new(-0.5, 0.5),
            arm_extension: Interval::new(0.0, 0.5),
            arm_roll_outward: Interval::new(0.05, 0.8),
            arm_pitch: Interval::new(-0.8, 0.8),
        }
    }
}

fn saturate_outward(side: Side, robot_value: f32, limit: &Interval) -> f32 {
    // robot = −λ·outward ⇔ outward = −λ·robot (λ² = 1).
    outward_to_robot(side, limit.saturate(outward_to_robot(side, robot_value)))
}

impl InterfaceLimits {
    /// Soft limits applied to a Leg Interface of `side` (a clamp per parameter).
    pub fn limit_leg(&self, side: Side, leg: &LegInterface) -> LegInterface {
        LegInterface {
            extension: self.leg_extension.saturate(leg.extension),
            leg_roll: saturate_outward(side, leg.leg_roll, &self.leg_roll_outward),
            leg_pitch: self.leg_pitch.saturate(leg.leg_pitch),
            leg_yaw: saturate_outward(side, leg.leg_yaw, &self.leg_yaw_outward),
            foot_roll: saturate_outward(side, leg.foot_roll, &self.foot_roll_outward),
            foot_pitch: self.foot_pitch.saturate(leg.foot_pitch),
        }
    }

    /// Soft limits applied to an Arm Interface of `side`.
    pub fn limit_arm(&self, side: Side, arm: &ArmInterface) -> ArmInterface {
        ArmInterface {
            extension: self.arm_extension.saturate(arm.extension),
            arm_roll: saturate_outward(side, arm.arm_roll, &self.arm_roll_outward),
            arm_pitch: self.arm_pitch.saturate(arm.arm_pitch),
        }
    }
}

/// Hard per-joint limits (rad), the final guard on every output.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct JointLimits {
    /// Smallest allowed angle of each joint (rad).
    pub min: JointArray<f32>,
    /// Largest allowed angle of each joint (rad).
    pub max: JointArray<f32>,
}

impl Default for JointLimits {
    /// Generic placeholders for a humanoid of the Fig. 4 chain, wide enough for the
    /// reference gait and halt pose; a robot's configuration must set its own.
    fn default() -> Self {
        use JointId::*;
        let mut min = JointArray::splat(0.0);
        let mut max = JointArray::splat(0.0);
        let mut set = |j: JointId, lo: f32, hi: f32| {
            min[j] = lo;
            max[j] = hi;
        };
        for [yaw, roll, pitch, knee, ankle_pitch, ankle_roll] in
            [leg_joint_ids(Side::Left), leg_joint_ids(Side::Right)]
        {
            set(yaw, -1.0, 1.0);
            set(roll, -0.8, 0.8);
            set(pitch, -1.8, 1.0);
            set(knee, 0.0, 2.4);
            set(ankle_pitch, -1.6, 1.2);
            set(ankle_roll, -0.8, 0.8);
        }
        for [pitch, roll, elbow] in [arm_joint_ids(Side::Left), arm_joint_ids(Side::Right)] {
            set(pitch, -2.5, 2.5);
            set(roll, -1.5, 1.5);
            set(elbow, -2.5, 0.3);
        }
        set(HeadYaw, -1.5, 1.5);
        set(HeadPitch, -0.6, 1.0);
        JointLimits { min, max }
    }
}

impl JointLimits {
    /// Clamps every joint into its limits; a NaN/±∞ target first becomes 0 rad (then
    /// clamped). With finite, ordered limits the result is finite and within them.
    pub fn apply(&self, joints: &mut JointArray<f32>) {
        for ((q, lo), hi) in joints
            .0
            .iter_mut()
            .zip(self.min.0.iter())
            .zip(self.max.0.iter())
        {
            *q = math::clamp(math::finite_or(*q, 0.0), *lo, *hi);
        }
    }
}

/// Smoothstep 3x² − 2x³ of `x` clamped into [0, 1] (NaN → 0): C¹, slope ≤ 1.5, with
/// zero slope at both ends, so the blend starts and ends without a velocity jump.
pub fn smoothstep(x: f32) -> f32 {
    let x = math::clamp(x, 0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// One tick of the linear blend progress p ∈ [0, 1] toward 1 (`gait_active`) or 0 at
/// `rate` (1/s) over `dt` (s). The gait weight is `smoothstep(p)`. Non-finite or
/// negative rate/dt → no change; a NaN progress restarts from 0.
pub fn advance_blend(progress: f32, gait_active: bool, rate: f32, dt: f32) -> f32 {
    let p = math::clamp(progress, 0.0, 1.0);
    let step = rate * dt;
    let step = if step.is_finite() && step > 0.0 {
        step
    } else {
        0.0
    };
    if gait_active {
        math::clamp(p + step, 0.0, 1.0)
    } else {
        math::clamp(p - step, 0.0, 1.0)
    }
}

/// `halt + weight·offset`, the blended value of one interface parameter.
#[inline]
pub fn blend(halt: f32, weight: f32, offset: f32) -> f32 {
    halt + weight * offset
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn halt_pose_spreads_both_legs_and_arms_outward() {
        let h = HaltPose::default();
        let (l, r) = (h.leg(Side::Left), h.leg(Side::Right));
        assert!(l.leg_roll > 0.0 && r.leg_roll < 0.0 && l.leg_roll == -r.leg_roll);
        assert!(l.foot_roll == -r.foot_roll);
        assert_eq!(l.leg_pitch, r.leg_pitch);
        let (la, ra) = (h.arm(Side::Left), h.arm(Side::Right));
        assert!(la.arm_roll > 0.0 && ra.arm_roll < 0.0);
        assert_eq!(la.arm_pitch, ra.arm_pitch);
    }

    #[test]
    fn soft_limits_are_mirrored_outward() {
        let lim = InterfaceLimits::default();
        // 0.45 rad outward is inside [−0.2, 0.5]; 0.3 rad inward is outside.
        let wide = LegInterface {
            leg_roll: 0.45,
            ..Default::default()
        };
        assert_eq!(lim.limit_leg(Side::Left, &wide).leg_roll, 0.45);
        assert_eq!(
            lim.limit_leg(Side::Right, &wide).leg_roll,
            0.2,
            "0.45 left on the right leg is inward"
        );
        let r = LegInterface {
            leg_roll: -0.45,
            ..Default::default()
        };
        assert_eq!(lim.limit_leg(Side::Right, &r).leg_roll, -0.45);
        let arm = ArmInterface {
            arm_roll: 0.0,
            ..Default::default()
        };
        assert_eq!(lim.limit_arm(Side::Left, &arm).arm_roll, 0.05);
        assert_eq!(lim.limit_arm(Side::Right, &arm).arm_roll, -0.05);
    }

    #[test]
    fn blend_is_smooth_and_monotone() {
        assert_eq!(smoothstep(0.0), 0.0);
        assert_eq!(smoothstep(1.0), 1.0);
        assert_eq!(smoothstep(f32::NAN), 0.0);
        let mut p = 0.0;
        let mut w = 0.0;
        for _ in 0..200 {
            p = advance_blend(p, true, 1.0, 0.01);
            let nw = smoothstep(p);
            assert!(nw >= w && nw - w <= 1.5 * 0.01 + 1e-6);
            w = nw;
        }
        assert_eq!(w, 1.0);
        assert_eq!(advance_blend(0.5, false, f32::NAN, 0.01), 0.5);
    }

    proptest! {
        #[test]
        fn hard_limits_always_hold(v in proptest::collection::vec(any::<f32>(), 20)) {
            let lim = JointLimits::default();
            let mut q = JointArray::splat(0.0);
            for (a, b) in q.0.iter_mut().zip(v.iter()) { *a = *b; }
            lim.apply(&mut q);
            for (j, x) in q.iter() {
                prop_assert!(x.is_finite() && *x >= lim.min[j] && *x <= lim.max[j]);
            }
        }
    }
}
