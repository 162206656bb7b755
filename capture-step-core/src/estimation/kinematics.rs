//! Forward kinematics of the generic leg chain and the tilted whole-body pose
//! (paper, Section 5.1 and Fig. 4).
//!
//! # Frames
//! - **Trunk frame** (`T`): the robot frame of [`crate::joints`]: right-handed, x forward,
//!   y left, z up, fixed to the trunk. The hip joints sit at `y = ±hip_width/2`
//!   (left `+`, right `−`, i.e. `y = −λ·hip_width/2`) and `hip_offset_below_trunk` below
//!   the trunk origin.
//! - **Foot frame**: fixed to a foot, origin at its sole centre, axes equal to the trunk
//!   axes in the zero pose.
//! - **Tilted frame** (`W`): the gravity-aligned frame of the tilted pose. Origin at the
//!   *pivot* foot's sole centre (the support foot: the point the model is rotated about),
//!   z up (against gravity), x the horizontal heading of the trunk ("the trunk yaw stays
//!   as in the model": the IMU yaw is never used).
//!
//! # Chain (Fig. 4)
//! hip yaw (z) → hip roll (x) → hip pitch (y) → thigh → knee (y) → shank → ankle
//! pitch (y) → ankle roll (x) → `foot_height` straight down in the foot frame to the sole
//! centre. Each angle is a right-hand rotation about its axis (see [`crate::joints`]), so
//! positive hip pitch moves the foot backward and positive roll moves it left.
//!
//! Cost: six `sin_cos` per leg (the three pitch joints are parallel, so the thigh, shank
//! and foot directions use the cumulative pitch angles) and two for the tilt.
//!
//! # Geometry types
//! Points and directions are nalgebra's `Vector3<f32>`, rotations its `Rotation3<f32>`
//! (a rotation matrix: the chain multiplies rotations, and a product of matrices costs
//! less than one of quaternions plus the conversions), so code that already speaks
//! nalgebra (ROS bridges, simulators) passes them straight in and out;
//! [`FootPose::isometry`] gives a foot's pose as an `IsometryMatrix3`. The elementary
//! rotations [`rot_x`], [`rot_y`], [`rot_z`] are built from a precomputed `(sin, cos)`
//! so that every angle still goes through the crate's own `f32` kernel
//! [`math::sin_cos`]. nalgebra multiplies 3×3 matrices and matrix × vector in the same
//! order as the hand-written code it replaced (`Σ_k a_ik·b_kj`, k = 0, 1, 2, left to
//! right, no fused multiply-add; the one difference, a sum of all-zero products may now
//! be −0 where it was +0, changed no bit of the golden trace), and its `norm` takes
//! libm's `sqrtf`
//! (feature `libm-force`), so the results are those of the hand-written code, bit for
//! bit, on the host and on the Cortex-M. The cost per tick on the M4F is the same to
//! within 0.1 % (the gate: no more than 5 % more), so no hand-written geometry
//! was kept for speed.

use super::config::EstimationConfig;
use crate::joints::{JointArray, LegJoints, Side};
use crate::math;
use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Translation3, Vector3};

/// Right-hand rotation about x from its `(sin, cos)`.
///
/// The rotations are built from a precomputed `(sin, cos)` pair, not from an angle:
/// the pair comes from the crate's `f32` kernel [`math::sin_cos`], where nalgebra's
/// `Rotation3::from_axis_angle` would call libm's `sinf` and `cosf` (evaluated in
/// `f64`: about 1,200 Cortex-M4F instructions each). `Matrix3::new` takes the entries
/// row by row.
#[inline]
pub const fn rot_x((s, c): (f32, f32)) -> Rotation3<f32> {
    Rotation3::from_matrix_unchecked(Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c))
}

/// Right-hand rotation about y from its `(sin, cos)` (see [`rot_x`]).
#[inline]
pub const fn rot_y((s, c): (f32, f32)) -> Rotation3<f32> {
    Rotation3::from_matrix_unchecked(Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c))
}

/// Right-hand rotation about z from its `(sin, cos)` (see [`rot_x`]).
#[inline]
pub const fn rot_z((s, c): (f32, f32)) -> Rotation3<f32> {
    Rotation3::from_matrix_unchecked(Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0))
}

/// Column `j` (0, 1 or 2) of a rotation: the image of the `j`-th unit axis.
#[inline]
pub fn axis(rotation: &Rotation3<f32>, j: usize) -> Vector3<f32> {
    rotation.matrix().column(j).into_owned()
}

/// The link dimensions of the generic kinematic chain (Fig. 4), metres.
///
/// Only the ratios matter for the paper's purposes (Section 5.1), but the CoM state is
/// reported in metres, so use the robot's real dimensions.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct KinematicModel {
    /// Hip pitch axis to knee axis, m.
    pub thigh_length: f32,
    /// Knee axis to ankle pitch axis, m.
    pub shank_length: f32,
    /// Distance between the two hip joints along the trunk y axis, m.
    pub hip_width: f32,
    /// How far the hip joints lie below the trunk-frame origin (along −z of the trunk), m.
    pub hip_offset_below_trunk: f32,
    /// Sole centre below the ankle joints along the foot's −z, m.
    pub foot_height: f32,
}

/// The kinematic model's share of the configuration.
impl EstimationConfig {
    /// The link dimensions as a [`KinematicModel`].
    pub fn kinematic_model(&self) -> KinematicModel {
        KinematicModel {
            thigh_length: self.thigh_length,
            shank_length: self.shank_length,
            hip_width: self.hip_width,
            hip_offset_below_trunk: self.hip_offset_below_trunk,
            foot_height: self.foot_height,
        }
    }
}

/// Pose of one foot in the trunk frame.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FootPose {
    /// Sole centre, m, trunk frame.
    #[cfg_attr(feature = "defmt", defmt(Debug2Format))]
    pub sole_position: Vector3<f32>,
    /// Orientation: columns are the foot axes expressed in the trunk frame (foot → trunk).
    #[cfg_attr(feature = "defmt", defmt(Debug2Format))]
    pub orientation: Rotation3<f32>,
}

impl FootPose {
    /// The foot frame → trunk frame transform (sole centre as the origin), for code
    /// that works with nalgebra's rigid motions (`pose.isometry() * point`).
    #[inline]
    pub fn isometry(&self) -> IsometryMatrix3<f32> {
        IsometryMatrix3::from_parts(Translation3::from(self.sole_position), self.orientation)
    }
}

/// The kinematic model set in pose by the measured joint angles, trunk frame.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct PosedModel {
    /// Left foot, trunk frame.
    pub left_foot: FootPose,
    /// Right foot, trunk frame.
    pub right_foot: FootPose,
    /// Centre point between the two hip joints, m, trunk frame.
    #[cfg_attr(feature = "defmt", defmt(Debug2Format))]
    pub hip_midpoint: Vector3<f32>,
    /// The tracked fixed point ("CoM"): hip midpoint plus the configured CoM offset
    /// (x, y in the trunk frame), m, trunk frame.
    #[cfg_attr(feature = "defmt", defmt(Debug2Format))]
    pub com_reference: Vector3<f32>,
}

impl PosedModel {
    /// The foot of `side`.
    #[inline]
    pub fn foot(&self, side: Side) -> &FootPose {
        match side {
            Side::Left => &self.left_foot,
            Side::Right => &self.right_foot,
        }
    }
}

/// Hip joint position of `side` in the trunk frame: `(0, −λ·hip_width/2, −offset)`.
#[inline]
pub fn hip_position(model: &KinematicModel, side: Side) -> Vector3<f32> {
    Vector3::new(
        0.0,
        -side.sign() * 0.5 * model.hip_width,
        -model.hip_offset_below_trunk,
    )
}

/// Forward kinematics of one leg (paper, Section 5.1: "the measured joint angles are
/// applied to set the kinematic model in pose with a forward kinematics algorithm").
///
/// Returns the sole centre and the foot orientation in the trunk frame. Six `sin_cos`
/// calls. Finite angles give finite output; the caller sanitises the angles first.
pub fn leg_forward_kinematics(model: &KinematicModel, side: Side, leg: &LegJoints) -> FootPose {
    let yaw = math::sin_cos(leg.hip_yaw);
    let roll = math::sin_cos(leg.hip_roll);
    let (s_thigh, c_thigh) = math::sin_cos(leg.hip_pitch);
    let (s_shank, c_shank) = math::sin_cos(leg.hip_pitch + leg.knee);
    let foot_pitch = math::sin_cos(leg.hip_pitch + leg.knee + leg.ankle_pitch);
    let foot_roll = math::sin_cos(leg.ankle_roll);

    // Rotation of the hip's yaw-roll frame, in which every pitch axis is the y axis.
    let yaw_roll = rot_z(yaw) * rot_x(roll);
    // Hip → ankle in the yaw-roll frame: a link of length L at cumulative pitch p points
    // along Ry(p)·(0, 0, −L) = (−L sin p, 0, −L cos p).
    let hip_to_ankle = Vector3::new(
        -(model.thigh_length * s_thigh + model.shank_length * s_shank),
        0.0,
        -(model.thigh_length * c_thigh + model.shank_length * c_shank),
    );
    let foot_in_yaw_roll = rot_y(foot_pitch) * rot_x(foot_roll);
    let ankle_to_sole = foot_in_yaw_roll * Vector3::new(0.0, 0.0, -model.foot_height);
    let sole_position = hip_position(model, side) + yaw_roll * (hip_to_ankle + ankle_to_sole);
    FootPose {
        sole_position,
        orientation: yaw_roll * foot_in_yaw_roll,
    }
}

/// Sets the whole kinematic model in pose (paper, Section 5.1): both legs' forward
/// kinematics plus the tracked fixed point (hip midpoint + `com_offset` = (x, y) in the
/// trunk frame, m). Twelve `sin_cos` calls.
pub fn pose_model(
    model: &KinematicModel,
    joint_angles: &JointArray<f32>,
    com_offset: (f32, f32),
) -> PosedModel {
    let left_foot = leg_forward_kinematics(model, Side::Left, &joint_angles.leg(Side::Left));
    let right_foot = leg_forward_kinematics(model, Side::Right, &joint_angles.leg(Side::Right));
    let hip_midpoint = Vector3::new(0.0, 0.0, -model.hip_offset_below_trunk);
    let com_reference = hip_midpoint + Vector3::new(com_offset.0, com_offset.1, 0.0);
    PosedModel {
        left_foot,
        right_foot,
        hip_midpoint,
        com_reference,
    }
}

/// The trunk orientation in the gravity-aligned frame with the trunk's own yaw:
/// `Ry(pitch)·Rx(roll)` (Z-Y-X Euler angles with yaw 0). Positive roll lowers the
/// right side (tilts to the right about +x); positive pitch tilts the trunk forward
/// (nose down, about +y). Two `sin_cos` calls.
pub fn tilt_rotation(roll: f32, pitch: f32) -> Rotation3<f32> {
    rot_y(math::sin_cos(pitch)) * rot_x(math::sin_cos(roll))
}

/// The tilted whole-body pose (paper, Section 5.1), in the tilted frame `W` whose
/// origin is the pivot foot's sole centre (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct TiltedPose {
    /// The foot the model was rotated about (the support foot).
    pub pivot: Side,
    /// Left sole centre, m, tilted frame.
    #[cfg_attr(feature = "defmt", defmt(Debug2Format))]
    pub left_sole: Vector3<f32>,
    /// Right sole centre, m, tilted frame.
    #[cfg_attr(feature = "defmt", defmt(Debug2Format))]
    pub right_sole: Vector3<f32>,
    /// Left foot x axis (its forward direction), unit, tilted frame.
    #[cfg_attr(feature = "defmt", defmt(Debug2Format))]
    pub left_forward: Vector3<f32>,
    /// Right foot x axis, unit, tilted frame.
    #[cfg_attr(feature = "defmt", defmt(Debug2Format))]
    pub right_forward: Vector3<f32>,
    /// Hip midpoint, m, tilted frame.
    #[cfg_attr(feature = "defmt", defmt(Debug2Format))]
    pub hip_midpoint: Vector3<f32>,
    /// Tracked fixed point ("CoM": hip midpoint + offset), m, tilted frame.
    #[cfg_attr(feature = "defmt", defmt(Debug2Format))]
    pub com_reference: Vector3<f32>,
}

impl TiltedPose {
    /// Sole centre of `side`, m, tilted frame.
    #[inline]
    pub fn sole(&self, side: Side) -> Vector3<f32> {
        match side {
            Side::Left => self.left_sole,
            Side::Right => self.right_sole,
        }
    }

    /// Height (z) of `side`'s sole centre above the pivot foot's sole centre, m, in the
    /// gravity-aligned frame (paper, Section 5.3 "vertical coordinate" of a foot).
    #[inline]
    pub fn foot_height(&self, side: Side) -> f32 {
        self.sole(side).z
    }

    /// Forward (x) axis of `side`'s foot, tilted frame.
    #[inline]
    pub fn forward(&self, side: Side) -> Vector3<f32> {
        match side {
            Side::Left => self.left_forward,
            Side::Right => self.right_forward,
        }
    }
}

/// Rotates the posed model about the sole centre of `pivot` so that the trunk's roll
/// and pitch equal the measured ones (paper, Section 5.1: "the entire kinematic model is
/// rotated around the center of the current support foot such that the trunk attitude
/// equals the roll and pitch angles measured"). The trunk yaw stays as in the model.
///
/// Like the paper, this pivots about the sole *centre*, not about a foot edge. Every
/// quantity this module derives (foot heights, the CoM relative to the support foot) is
/// a difference of two points of the rigid model, so the choice of pivot only fixes the
/// origin of `W`, never a result.
pub fn tilt_about_support(posed: &PosedModel, roll: f32, pitch: f32, pivot: Side) -> TiltedPose {
    let tilt = tilt_rotation(roll, pitch);
    let origin = posed.foot(pivot).sole_position;
    let place = |p: Vector3<f32>| tilt * (p - origin);
    TiltedPose {
        pivot,
        left_sole: place(posed.left_foot.sole_position),
        right_sole: place(posed.right_foot.sole_position),
        left_forward: tilt * axis(&posed.left_foot.orientation, 0),
        right_forward: tilt * axis(&posed.right_foot.orientation, 0),
        hip_midpoint: place(posed.hip_midpoint),
        com_reference: place(posed.com_reference),
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use crate::estimation::EstimationConfig;
    use crate::estimation::poses::{self, M3, V3};
    use proptest::prelude::*;

    fn model() -> KinematicModel {
        EstimationConfig::default().kinematic_model()
    }

    #[test]
    fn zero_pose_hangs_straight_down() {
        let m = model();
        let q = JointArray::splat(0.0f32);
        let posed = pose_model(&m, &q, (0.0, 0.0));
        let depth = m.hip_offset_below_trunk + m.thigh_length + m.shank_length + m.foot_height;
        let l = posed.left_foot.sole_position;
        let r = posed.right_foot.sole_position;
        assert!((l.y - m.hip_width / 2.0).abs() < 1e-6 && (r.y + m.hip_width / 2.0).abs() < 1e-6);
        assert!((l.z + depth).abs() < 1e-6 && (r.z + depth).abs() < 1e-6);
        assert!(l.x.abs() < 1e-6 && r.x.abs() < 1e-6);
    }

    #[test]
    fn sign_conventions_of_joints_rs_hold() {
        let m = model();
        let foot = |leg: LegJoints| leg_forward_kinematics(&m, Side::Right, &leg);
        let zero = foot(LegJoints::default()).sole_position;
        // Positive hip pitch: foot backward.
        assert!(
            foot(LegJoints {
                hip_pitch: 0.2,
                ..Default::default()
            })
            .sole_position
            .x < zero.x - 0.05
        );
        // Positive hip roll: foot to the left.
        assert!(
            foot(LegJoints {
                hip_roll: 0.2,
                ..Default::default()
            })
            .sole_position
            .y > zero.y + 0.05
        );
        // Positive knee bends the shank backward.
        assert!(
            foot(LegJoints {
                knee: 0.4,
                ..Default::default()
            })
            .sole_position
            .x < zero.x - 0.05
        );
        // Positive hip yaw turns the toes left: foot x axis gains +y.
        let yawed = foot(LegJoints {
            hip_yaw: 0.3,
            ..Default::default()
        });
        assert!(axis(&yawed.orientation, 0).y > 0.25);
        // Positive ankle pitch is a right-hand rotation about +y, so it tilts the toes
        // DOWN (foot x axis gains −z), as `crate::joints` documents.
        let toes = foot(LegJoints {
            ankle_pitch: 0.3,
            ..Default::default()
        });
        assert!(axis(&toes.orientation, 0).z < -0.25);
    }

    #[test]
    fn foot_isometry_is_the_sole_position_and_orientation() {
        let leg = LegJoints {
            hip_yaw: 0.2,
            hip_roll: -0.1,
            hip_pitch: 0.3,
            knee: 0.5,
            ankle_pitch: -0.2,
            ankle_roll: 0.05,
        };
        let foot = leg_forward_kinematics(&model(), Side::Left, &leg);
        let iso = foot.isometry();
        let sole = iso * nalgebra::Point3::origin();
        assert_eq!(sole.coords, foot.sole_position);
        assert_eq!(iso.rotation, foot.orientation);
        // A point 1 cm ahead of the sole centre, in the foot frame, lies along the
        // foot's forward axis.
        let ahead = iso * nalgebra::Point3::new(0.01, 0.0, 0.0);
        let along = (ahead.coords - foot.sole_position) * 100.0;
        assert!((along - axis(&foot.orientation, 0)).norm() < 1e-5);
    }

    #[test]
    fn analytic_ik_round_trips_through_forward_kinematics() {
        // Second, independent FK path: the generic 4x4-free f64 chain of
        // `capture_step_testkit::poses`.
        let cfg = EstimationConfig::default();
        let geom = poses::geometry(&cfg);
        for (i, side) in [Side::Left, Side::Right].into_iter().enumerate() {
            let sole: V3 = [0.03 - 0.02 * i as f64, -side.sign() as f64 * 0.1, -0.6];
            let rot: M3 = poses::mul(
                &poses::rz(0.2),
                &poses::mul(&poses::ry(-0.1), &poses::rx(0.05)),
            );
            let q = poses::leg_ik(&geom, side.into(), sole, &rot);
            let (sole_fk, rot_fk) = poses::leg_fk(&geom, side.into(), &q);
            for k in 0..3 {
                assert!((sole_fk[k] - sole[k]).abs() < 1e-9);
                for j in 0..3 {
                    assert!((rot_fk[k][j] - rot[k][j]).abs() < 1e-9);
                }
            }
        }
    }

    proptest! {
        #[test]
        fn fast_fk_matches_the_generic_chain(
            q in proptest::array::uniform6(-1.5f32..1.5),
            right in any::<bool>(),
        ) {
            let cfg = EstimationConfig::default();
            let m = cfg.kinematic_model();
            let geom = poses::geometry(&cfg);
            let side = if right { Side::Right } else { Side::Left };
            let leg = LegJoints { hip_yaw: q[0], hip_roll: q[1], hip_pitch: q[2], knee: q[3], ankle_pitch: q[4], ankle_roll: q[5] };
            let fast = leg_forward_kinematics(&m, side, &leg);
            let q64 = q.map(f64::from);
            let (sole, rot) = poses::leg_fk(&geom, side.into(), &q64);
            let s = fast.sole_position;
            prop_assert!((s.x as f64 - sole[0]).abs() < 5e-6);
            prop_assert!((s.y as f64 - sole[1]).abs() < 5e-6);
            prop_assert!((s.z as f64 - sole[2]).abs() < 5e-6);
            for k in 0..3 {
                for j in 0..3 {
                    prop_assert!((fast.orientation[(k, j)] as f64 - rot[k][j]).abs() < 5e-6);
                }
            }
        }

        #[test]
        fn tilt_is_rigid_and_puts_the_pivot_at_the_origin(
            q in proptest::array::uniform12(-1.0f32..1.0),
            roll in -0.6f32..0.6, pitch in -0.6f32..0.6, right in any::<bool>(),
        ) {
            let m = model();
            let mut joints = JointArray::splat(0.0f32);
            for (k, v) in q.iter().enumerate() { joints.0[k] = *v; }
            let posed = pose_model(&m, &joints, (0.01, -0.02));
            let pivot = if right { Side::Right } else { Side::Left };
            let t = tilt_about_support(&posed, roll, pitch, pivot);
            prop_assert!(t.sole(pivot).norm() < 1e-6);
            // Distances are preserved.
            let d_model = (posed.left_foot.sole_position - posed.right_foot.sole_position).norm();
            let d_tilted = (t.left_sole - t.right_sole).norm();
            prop_assert!((d_model - d_tilted).abs() < 1e-5);
            // The trunk's z axis in W has the measured roll/pitch: up_trunk = R^T e_z.
            let tilt = tilt_rotation(roll, pitch);
            let up_in_trunk = tilt.transpose() * Vector3::new(0.0, 0.0, 1.0);
            let roll_back = math::atan2(up_in_trunk.y, up_in_trunk.z);
            let pitch_back = math::atan2(-up_in_trunk.x, math::sqrt(up_in_trunk.y * up_in_trunk.y + up_in_trunk.z * up_in_trunk.z));
            prop_assert!((roll_back - roll).abs() < 1e-5 && (pitch_back - pitch).abs() < 1e-5);
        }
    }
}
