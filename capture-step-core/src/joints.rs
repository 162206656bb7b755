//! The generic humanoid joint set of the paper's Fig. 4.
//!
//! # Frames and sign conventions
//! Robot (trunk) frame: right-handed, **x forward, y left, z up**. Every joint angle is a
//! right-hand rotation about its axis *in the zero pose* (all links hanging straight
//! down, feet flat, arms down): roll about +x, pitch about +y, yaw about +z, for the left
//! and the right side alike (not mirrored). So, from the zero pose:
//! - positive hip/ankle **roll** moves the foot to the **left** (+y),
//! - positive hip **pitch** moves the foot **backward** (−x); a positive **knee** angle
//!   bends the shank backward (the human knee); positive ankle pitch tilts the toes
//!   **down** (a right-hand rotation about +y turns +x towards −z),
//! - positive hip **yaw** turns the toes to the **left**.
//! - Arms: positive shoulder pitch swings the hand backward, positive shoulder roll
//!   moves it to the left, positive elbow bends the forearm backward (raising it forward
//!   needs a negative elbow angle under this rule; see the arm interface).
//! - Head: positive yaw looks left, positive pitch looks down.
//!
//! These are exactly the conventions under which the paper's Eqs. (1)–(5) and (10)–(12)
//! hold as printed (e.g. the pushout `−λ·K6·|A|` moves the right leg, λ = +1, to −y).
//! A robot whose servos are mounted otherwise maps through per-joint signs and offsets
//! in its hardware binding, not here.

/// The sign λ of a side: −1 for the left, +1 for the right (paper, Section 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Side {
    /// Left side, λ = −1.
    Left,
    /// Right side, λ = +1 (the default).
    #[default]
    Right,
}

impl Side {
    /// The paper's sign λ ∈ {−1, +1}: −1 for the left, +1 for the right.
    #[inline]
    pub const fn sign(self) -> f32 {
        match self {
            Side::Left => -1.0,
            Side::Right => 1.0,
        }
    }

    /// The other side.
    #[inline]
    pub const fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }

    /// The side whose sign is `lambda`'s sign (`Right` for +0 and NaN).
    #[inline]
    pub fn from_sign(lambda: f32) -> Side {
        if lambda < 0.0 {
            Side::Left
        } else {
            Side::Right
        }
    }
}

macro_rules! joints {
    ($( $(#[$doc:meta])* $name:ident = $idx:expr, $text:literal ),* $(,)?) => {
        /// One joint of the generic humanoid chain (Fig. 4).
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        #[cfg_attr(feature = "defmt", derive(defmt::Format))]
        #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
        #[repr(u8)]
        pub enum JointId {
            $( $(#[$doc])* $name = $idx, )*
        }

        impl JointId {
            /// Every joint, in index order.
            pub const ALL: [JointId; JOINT_COUNT] = [ $( JointId::$name, )* ];

            /// The joint's stable name, snake case (`"left_hip_yaw"`, …, `"head_pitch"`):
            /// what [`Display`](core::fmt::Display) prints and
            /// [`FromStr`](core::str::FromStr) parses.
            pub const fn name(self) -> &'static str {
                match self {
                    $( JointId::$name => $text, )*
                }
            }
        }
    };
}

/// Number of joints in the generic chain.
pub const JOINT_COUNT: usize = 20;

joints! {
    /// Left hip yaw (about z).
    LeftHipYaw = 0, "left_hip_yaw",
    /// Left hip roll (about x).
    LeftHipRoll = 1, "left_hip_roll",
    /// Left hip pitch (about y).
    LeftHipPitch = 2, "left_hip_pitch",
    /// Left knee (pitch, about y).
    LeftKnee = 3, "left_knee",
    /// Left ankle pitch (about y).
    LeftAnklePitch = 4, "left_ankle_pitch",
    /// Left ankle roll (about x).
    LeftAnkleRoll = 5, "left_ankle_roll",
    /// Right hip yaw.
    RightHipYaw = 6, "right_hip_yaw",
    /// Right hip roll.
    RightHipRoll = 7, "right_hip_roll",
    /// Right hip pitch.
    RightHipPitch = 8, "right_hip_pitch",
    /// Right knee.
    RightKnee = 9, "right_knee",
    /// Right ankle pitch.
    RightAnklePitch = 10, "right_ankle_pitch",
    /// Right ankle roll.
    RightAnkleRoll = 11, "right_ankle_roll",
    /// Left shoulder pitch (about y).
    LeftShoulderPitch = 12, "left_shoulder_pitch",
    /// Left shoulder roll (about x).
    LeftShoulderRoll = 13, "left_shoulder_roll",
    /// Left elbow (pitch, about y).
    LeftElbow = 14, "left_elbow",
    /// Right shoulder pitch.
    RightShoulderPitch = 15, "right_shoulder_pitch",
    /// Right shoulder roll.
    RightShoulderRoll = 16, "right_shoulder_roll",
    /// Right elbow.
    RightElbow = 17, "right_elbow",
    /// Head yaw (about z).
    HeadYaw = 18, "head_yaw",
    /// Head pitch (about y).
    HeadPitch = 19, "head_pitch",
}

impl core::fmt::Display for JointId {
    /// The snake-case name, e.g. `left_hip_yaw`.
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// A string that names no joint (see [`JointId::name`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct UnknownJoint;

impl core::fmt::Display for UnknownJoint {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("not a joint name (left_hip_yaw … head_pitch)")
    }
}

impl core::error::Error for UnknownJoint {}

impl core::str::FromStr for JointId {
    type Err = UnknownJoint;

    /// Parses the snake-case name that [`JointId::name`] gives.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        JointId::ALL
            .into_iter()
            .find(|j| j.name() == s)
            .ok_or(UnknownJoint)
    }
}

/// How a hardware joint's angle maps onto the generic joint of [`JointId`]:
/// `hardware = sign · generic + offset` (rad). The HAL and the simulator both map
/// through it, so a robot whose servos are mounted otherwise than the conventions of
/// this module needs only these two numbers per joint.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct JointCalibration {
    /// +1 if the hardware turns the same way as the generic joint, −1 if the opposite
    /// (any other value is invalid and maps to NaN).
    pub sign: f32,
    /// Hardware angle at the generic zero, rad.
    pub offset: f32,
}

impl Default for JointCalibration {
    /// The identity: same sense, no offset.
    fn default() -> Self {
        JointCalibration {
            sign: 1.0,
            offset: 0.0,
        }
    }
}

impl JointCalibration {
    /// The hardware angle (rad) for a generic angle (rad).
    pub fn to_hardware(&self, generic: f32) -> f32 {
        self.sign * generic + self.offset
    }

    /// The generic angle (rad) for a hardware angle (rad); a sign other than ±1 gives
    /// NaN, which state estimation treats as an invalid joint.
    pub fn to_generic(&self, hardware: f32) -> f32 {
        if self.sign == 1.0 {
            hardware - self.offset
        } else if self.sign == -1.0 {
            self.offset - hardware
        } else {
            f32::NAN
        }
    }
}

impl JointId {
    /// Position of this joint in a [`JointArray`].
    #[inline]
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// A fixed-size array with one value per joint, indexed by [`JointId`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct JointArray<T>(pub [T; JOINT_COUNT]);

impl<T: Copy> JointArray<T> {
    /// Every joint set to `value`.
    pub const fn splat(value: T) -> Self {
        JointArray([value; JOINT_COUNT])
    }
}

impl<T: Copy + Default> Default for JointArray<T> {
    fn default() -> Self {
        JointArray([T::default(); JOINT_COUNT])
    }
}

impl<T> JointArray<T> {
    /// Iterates over `(JointId, &value)` pairs in index order.
    pub fn iter(&self) -> impl Iterator<Item = (JointId, &T)> {
        JointId::ALL.iter().copied().zip(self.0.iter())
    }
}

impl<T> core::ops::Index<JointId> for JointArray<T> {
    type Output = T;
    #[inline]
    // `joint.index()` < JOINT_COUNT for every variant (the enum's discriminants are
    // 0..JOINT_COUNT, checked by a test), so this index cannot panic.
    #[allow(clippy::indexing_slicing)]
    fn index(&self, joint: JointId) -> &T {
        &self.0[joint.index()]
    }
}

impl<T> core::ops::IndexMut<JointId> for JointArray<T> {
    #[inline]
    #[allow(clippy::indexing_slicing)] // see `index`
    fn index_mut(&mut self, joint: JointId) -> &mut T {
        &mut self.0[joint.index()]
    }
}

/// The six joint angles of one leg (radians).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct LegJoints {
    /// Hip yaw (about z), rad.
    pub hip_yaw: f32,
    /// Hip roll (about x), rad.
    pub hip_roll: f32,
    /// Hip pitch (about y), rad.
    pub hip_pitch: f32,
    /// Knee (about y), rad.
    pub knee: f32,
    /// Ankle pitch (about y), rad.
    pub ankle_pitch: f32,
    /// Ankle roll (about x), rad.
    pub ankle_roll: f32,
}

/// The three joint angles of one arm (radians).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ArmJoints {
    /// Shoulder pitch (about y), rad.
    pub shoulder_pitch: f32,
    /// Shoulder roll (about x), rad.
    pub shoulder_roll: f32,
    /// Elbow (about y), rad.
    pub elbow: f32,
}

/// The six joints of one leg, from the hip down: hip yaw, hip roll, hip pitch, knee,
/// ankle pitch, ankle roll.
pub const fn leg_joint_ids(side: Side) -> [JointId; 6] {
    use JointId::*;
    match side {
        Side::Left => [
            LeftHipYaw,
            LeftHipRoll,
            LeftHipPitch,
            LeftKnee,
            LeftAnklePitch,
            LeftAnkleRoll,
        ],
        Side::Right => [
            RightHipYaw,
            RightHipRoll,
            RightHipPitch,
            RightKnee,
            RightAnklePitch,
            RightAnkleRoll,
        ],
    }
}

/// The three joints of one arm: shoulder pitch, shoulder roll, elbow.
pub const fn arm_joint_ids(side: Side) -> [JointId; 3] {
    use JointId::*;
    match side {
        Side::Left => [LeftShoulderPitch, LeftShoulderRoll, LeftElbow],
        Side::Right => [RightShoulderPitch, RightShoulderRoll, RightElbow],
    }
}

/// The twelve leg joints, left leg first (the order of [`leg_joint_ids`]).
pub const LEG_JOINTS: [JointId; 12] = {
    let [a, b, c, d, e, f] = leg_joint_ids(Side::Left);
    let [g, h, i, j, k, l] = leg_joint_ids(Side::Right);
    [a, b, c, d, e, f, g, h, i, j, k, l]
};

impl JointArray<f32> {
    /// The leg joints of `side`.
    pub fn leg(&self, side: Side) -> LegJoints {
        let [y, r, p, k, ap, ar] = leg_joint_ids(side);
        LegJoints {
            hip_yaw: self[y],
            hip_roll: self[r],
            hip_pitch: self[p],
            knee: self[k],
            ankle_pitch: self[ap],
            ankle_roll: self[ar],
        }
    }

    /// Writes the leg joints of `side`.
    pub fn set_leg(&mut self, side: Side, leg: LegJoints) {
        let [y, r, p, k, ap, ar] = leg_joint_ids(side);
        self[y] = leg.hip_yaw;
        self[r] = leg.hip_roll;
        self[p] = leg.hip_pitch;
        self[k] = leg.knee;
        self[ap] = leg.ankle_pitch;
        self[ar] = leg.ankle_roll;
    }

    /// The arm joints of `side`.
    pub fn arm(&self, side: Side) -> ArmJoints {
        let [p, r, e] = arm_joint_ids(side);
        ArmJoints {
            shoulder_pitch: self[p],
            shoulder_roll: self[r],
            elbow: self[e],
        }
    }

    /// Writes the arm joints of `side`.
    pub fn set_arm(&mut self, side: Side, arm: ArmJoints) {
        let [p, r, e] = arm_joint_ids(side);
        self[p] = arm.shoulder_pitch;
        self[r] = arm.shoulder_roll;
        self[e] = arm.elbow;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_names_are_snake_case_and_parse_back() {
        assert_eq!(JointId::LeftHipYaw.name(), "left_hip_yaw");
        assert_eq!(JointId::RightAnklePitch.name(), "right_ankle_pitch");
        assert_eq!(JointId::HeadPitch.name(), "head_pitch");
        for j in JointId::ALL {
            let text = test_std::format!("{j}");
            assert_eq!(text, j.name());
            assert!(
                text.chars().all(|c| c.is_ascii_lowercase() || c == '_'),
                "{text}"
            );
            assert_eq!(text.parse::<JointId>(), Ok(j));
        }
        assert_eq!("LeftHipYaw".parse::<JointId>(), Err(UnknownJoint));
        assert_eq!("neck_yaw".parse::<JointId>(), Err(UnknownJoint));
    }

    #[test]
    fn calibration_maps_both_ways() {
        let identity = JointCalibration::default();
        assert_eq!(identity.to_hardware(0.3), 0.3);
        let calibration = JointCalibration {
            sign: -1.0,
            offset: 0.25,
        };
        for q in [-1.5f32, -0.1, 0.0, 0.7, 3.0] {
            let hw = calibration.to_hardware(q);
            assert!((hw - (0.25 - q)).abs() < 1e-6);
            assert!((calibration.to_generic(hw) - q).abs() < 1e-6);
        }
        let bad = JointCalibration {
            sign: 0.0,
            offset: 0.0,
        };
        assert!(bad.to_generic(0.1).is_nan());
    }

    #[test]
    fn indices_are_dense_and_names_unique() {
        for (i, j) in JointId::ALL.iter().enumerate() {
            assert_eq!(j.index(), i);
        }
        for a in JointId::ALL {
            for b in JointId::ALL {
                if a != b {
                    assert_ne!(a.name(), b.name());
                }
            }
        }
    }

    #[test]
    fn leg_and_arm_round_trip() {
        let mut q = JointArray::splat(0.0f32);
        let leg = LegJoints {
            hip_yaw: 1.0,
            hip_roll: 2.0,
            hip_pitch: 3.0,
            knee: 4.0,
            ankle_pitch: 5.0,
            ankle_roll: 6.0,
        };
        q.set_leg(Side::Right, leg);
        assert_eq!(q.leg(Side::Right), leg);
        assert_eq!(q.leg(Side::Left), LegJoints::default());
        assert_eq!(q[JointId::RightKnee], 4.0);
        let arm = ArmJoints {
            shoulder_pitch: 0.1,
            shoulder_roll: 0.2,
            elbow: 0.3,
        };
        q.set_arm(Side::Left, arm);
        assert_eq!(q.arm(Side::Left), arm);
        assert_eq!(q[JointId::LeftElbow], 0.3);
    }

    #[test]
    fn side_signs_follow_the_paper() {
        assert_eq!(Side::Left.sign(), -1.0);
        assert_eq!(Side::Right.sign(), 1.0);
        assert_eq!(Side::from_sign(-0.5), Side::Left);
        assert_eq!(Side::Left.other(), Side::Right);
    }
}
