//! Standing on a servo that stopped answering: the halt pose around held leg joints.
//!
//! A Dynamixel servo cut off the bus keeps driving to the last goal it received
//! (`capture-step-sim`'s servo dropout models exactly that), so a stale leg joint is a
//! joint *held* at its last target. Blending the other joints to the ordinary halt pose
//! around it makes a pose the robot cannot stand in: a knee frozen bent mid-swing
//! (0.8 rad against the halt pose's 0.5 on the kid-size model) with the hip and ankle at
//! their halt angles leaves that foot tilted and the leg short, and the robot tips over.
//!
//! Here the halt pose is solved around the held joints instead, on the two identities
//! of Eqs. (1)–(5) for a leg at zero yaw ([`super::leg_interface`]):
//! - foot pitch relative to the trunk = hip pitch + knee + ankle pitch, and
//!   leg pitch = hip pitch + knee / 2;
//! - foot roll relative to the trunk = hip roll + ankle roll.
//!
//! For each leg, the joints that are not held are chosen so that, in this order of
//! priority, (1) the foot keeps its halt-pose pitch and roll relative to the trunk (the
//! sole stays flat), (2) the leg pitch keeps its halt value (the foot stays under the
//! hip, where the halt pose put it: a loaded foot cannot move), and (3) the knee — the
//! leg extension — takes the preferred value. So a held hip or ankle pitch is met by
//! crouching or stretching that leg, not by moving its foot. The preferred knee is the
//! halt pose's, unless the *other* leg has a held pitch joint: then it is that leg's
//! knee, so both legs have the same extension and the trunk stays level. (When both
//! legs hold pitch joints each is solved on its own, and their extensions can differ.)
//! A held hip yaw
//! is kept as it is and changes nothing else (the identities above hold to first order
//! in the yaw). With all three pitch joints (or both roll joints) of a leg held there is
//! nothing left to choose and the foot is where they put it.
//!
//! Pure functions over plain data; the [`MotionGenerator`](super::MotionGenerator)
//! decides when to hold (a stale leg joint), moves each held angle from the halt pose's
//! to the servo's goal over 1/`safe_stop_blend_rate` (and back over 1/`gait_blend_rate`
//! once it answers), and adds the result weighted by 1 − the gait weight. The held goal
//! is the motion generator's target; with the core's actuator model on
//! (`actuation.gravity_compensation`, off by default) the servo was sent that target
//! plus the compensation, which this does not know.

use crate::joints::{JointArray, LegJoints, Side, leg_joint_ids};
use crate::math;

/// The held angles of one leg's joints (rad, `None`: not held), named as in
/// [`LegJoints`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct HeldLegJoints {
    /// Hip yaw, rad.
    pub hip_yaw: Option<f32>,
    /// Hip roll, rad.
    pub hip_roll: Option<f32>,
    /// Hip pitch, rad.
    pub hip_pitch: Option<f32>,
    /// Knee, rad.
    pub knee: Option<f32>,
    /// Ankle pitch, rad.
    pub ankle_pitch: Option<f32>,
    /// Ankle roll, rad.
    pub ankle_roll: Option<f32>,
}

impl HeldLegJoints {
    /// The held leg joints of `side` in a whole-body array.
    pub fn of(held: &JointArray<Option<f32>>, side: Side) -> Self {
        let [y, r, p, k, ap, ar] = leg_joint_ids(side);
        HeldLegJoints {
            hip_yaw: held[y],
            hip_roll: held[r],
            hip_pitch: held[p],
            knee: held[k],
            ankle_pitch: held[ap],
            ankle_roll: held[ar],
        }
    }

    /// True if no joint of the leg is held.
    pub fn is_empty(&self) -> bool {
        *self == HeldLegJoints::default()
    }

    /// True if a pitch joint of the leg (hip pitch, knee, ankle pitch) is held.
    pub fn holds_pitch(&self) -> bool {
        self.hip_pitch.is_some() || self.knee.is_some() || self.ankle_pitch.is_some()
    }
}

/// One leg's halt joints (rad) re-solved around its held joints: every held joint at
/// its held angle; the others keep, in this order, the foot's halt pitch (hip pitch +
/// knee + ankle pitch) and roll (hip roll + ankle roll) relative to the trunk, the halt
/// leg pitch (hip pitch + knee / 2: the foot stays under the hip), and the knee
/// `preferred_knee` (rad). A free knee is never negative (a leg straighter than
/// straight): where keeping the leg pitch would take one, the knee is 0 and the leg
/// pitch gives way; where the flat sole would (hip and ankle pitch held), the knee is
/// 0 and the sole tilts. The hard joint limits apply afterwards and can cut a free
/// joint too (then the sole is not flat either). See the
/// module docs. Non-finite held angles must not be passed (the caller holds targets,
/// which are finite); the result is finite for finite input.
pub fn leg_around_held_joints(
    halt: &LegJoints,
    held: &HeldLegJoints,
    preferred_knee: f32,
) -> LegJoints {
    let foot_pitch = halt.hip_pitch + halt.knee + halt.ankle_pitch;
    let leg_pitch = halt.hip_pitch + 0.5 * halt.knee;
    let foot_roll = halt.hip_roll + halt.ankle_roll;
    let straight_or_bent = |knee: f32| math::clamp(knee, 0.0, f32::MAX);

    // Sagittal: hip pitch, knee, ankle pitch.
    let (hip_pitch, knee, ankle_pitch) = match (held.hip_pitch, held.knee, held.ankle_pitch) {
        (Some(hip), Some(knee), Some(ankle)) => (hip, knee, ankle),
        (Some(hip), Some(knee), None) => (hip, knee, foot_pitch - hip - knee),
        (None, Some(knee), Some(ankle)) => (foot_pitch - ankle - knee, knee, ankle),
        // Hip and ankle held: the knee is what keeps the foot flat (if it can bend so).
        (Some(hip), None, Some(ankle)) => (hip, straight_or_bent(foot_pitch - hip - ankle), ankle),
        (None, Some(knee), None) => {
            let hip = leg_pitch - 0.5 * knee;
            (hip, knee, foot_pitch - hip - knee)
        }
        // hip = leg pitch − knee/2.
        (Some(hip), None, None) => {
            let knee = straight_or_bent(2.0 * (leg_pitch - hip));
            (hip, knee, foot_pitch - hip - knee)
        }
        // ankle = foot pitch − hip − knee = foot pitch − leg pitch − knee/2.
        (None, None, Some(ankle)) => {
            let knee = straight_or_bent(2.0 * (foot_pitch - leg_pitch - ankle));
            (foot_pitch - ankle - knee, knee, ankle)
        }
        (None, None, None) => {
            let hip = leg_pitch - 0.5 * preferred_knee;
            (hip, preferred_knee, foot_pitch - hip - preferred_knee)
        }
    };

    // Lateral: hip roll, ankle roll.
    let hip_roll = match (held.hip_roll, held.ankle_roll) {
        (Some(hip), _) => hip,
        (None, Some(ankle)) => foot_roll - ankle,
        (None, None) => halt.hip_roll,
    };
    let ankle_roll = held.ankle_roll.unwrap_or(foot_roll - hip_roll);

    LegJoints {
        hip_yaw: held.hip_yaw.unwrap_or(halt.hip_yaw),
        hip_roll,
        hip_pitch,
        knee,
        ankle_pitch,
        ankle_roll,
    }
}

/// The whole-body joint offsets (rad) that turn the halt pose `halt` into the halt pose
/// around the held joints `held` ([`leg_around_held_joints`] for each leg, the other
/// leg's held knee as the preferred knee); zero for the arms, the head and a leg with
/// nothing held whose other knee is free.
pub fn halt_offsets_for_held_joints(
    halt: &JointArray<f32>,
    held: &JointArray<Option<f32>>,
) -> JointArray<f32> {
    let mut offsets = JointArray::splat(0.0);
    for side in [Side::Left, Side::Right] {
        let own = HeldLegJoints::of(held, side);
        let other = HeldLegJoints::of(held, side.other());
        let halt_leg = halt.leg(side);
        // A leg whose pitch joints are all free takes the other leg's extension, when a
        // held pitch joint sets that one.
        let preferred_knee = if !own.holds_pitch() && other.holds_pitch() {
            leg_around_held_joints(&halt.leg(side.other()), &other, halt_leg.knee).knee
        } else {
            halt_leg.knee
        };
        if own.is_empty() && preferred_knee == halt_leg.knee {
            continue;
        }
        let solved = leg_around_held_joints(&halt_leg, &own, preferred_knee);
        offsets.set_leg(
            side,
            LegJoints {
                hip_yaw: solved.hip_yaw - halt_leg.hip_yaw,
                hip_roll: solved.hip_roll - halt_leg.hip_roll,
                hip_pitch: solved.hip_pitch - halt_leg.hip_pitch,
                knee: solved.knee - halt_leg.knee,
                ankle_pitch: solved.ankle_pitch - halt_leg.ankle_pitch,
                ankle_roll: solved.ankle_roll - halt_leg.ankle_roll,
            },
        );
    }
    offsets
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::joints::JointId;
    use crate::motion::MotionConfig;
    use capture_step_testkit::poses::{Geometry, Leg, M3, leg_fk, mul, transpose};
    use proptest::prelude::*;

    /// The kid-size model's leg (m): the lengths do not matter to flatness, only to the
    /// positions the tests compare.
    const GEOMETRY: Geometry = Geometry {
        thigh: 0.17,
        shank: 0.17,
        hip_width: 0.09,
        hip_offset: 0.0,
        foot_height: 0.03,
        com_offset: (0.0, 0.0),
    };

    fn angles(leg: &LegJoints) -> [f64; 6] {
        [
            leg.hip_yaw,
            leg.hip_roll,
            leg.hip_pitch,
            leg.knee,
            leg.ankle_pitch,
            leg.ankle_roll,
        ]
        .map(f64::from)
    }

    fn fk(side: Side, leg: &LegJoints) -> ([f64; 3], M3) {
        let leg_of = match side {
            Side::Left => Leg::Left,
            Side::Right => Leg::Right,
        };
        leg_fk(&GEOMETRY, leg_of, &angles(leg))
    }

    /// The angle (rad) of the rotation between two orientations.
    fn rotation_between(a: &M3, b: &M3) -> f64 {
        let r = mul(&transpose(a), b);
        let trace = r[0][0] + r[1][1] + r[2][2];
        libm::acos(((trace - 1.0) / 2.0).clamp(-1.0, 1.0))
    }

    /// The default configuration's halt pose, as the motion generator builds it.
    fn halt() -> JointArray<f32> {
        super::super::halt_targets(&MotionConfig::default())
    }

    fn solved(held: &JointArray<Option<f32>>) -> JointArray<f32> {
        let halt = halt();
        let offsets = halt_offsets_for_held_joints(&halt, held);
        let mut q = halt;
        for (v, o) in q.0.iter_mut().zip(offsets.0.iter()) {
            *v += o;
        }
        q
    }

    #[test]
    fn nothing_held_changes_nothing() {
        let offsets = halt_offsets_for_held_joints(&halt(), &JointArray::splat(None));
        assert!(offsets.0.iter().all(|o| *o == 0.0));
    }

    /// A knee frozen bent (mid-swing) or straighter than the halt pose: both legs take
    /// its extension, both soles keep the halt pose's orientation and height difference
    /// (the trunk stays level), and the feet stay under the hips, by a serial forward
    /// kinematics that shares nothing with the solve.
    #[test]
    fn a_held_knee_crouches_both_legs_with_flat_feet() {
        let halt = halt();
        let (halt_left, halt_left_rot) = fk(Side::Left, &halt.leg(Side::Left));
        let (halt_right, halt_right_rot) = fk(Side::Right, &halt.leg(Side::Right));
        for knee in [0.1f32, 0.3, 0.49, 0.8, 1.2, 1.6] {
            let mut held = JointArray::splat(None);
            held[JointId::LeftKnee] = Some(knee);
            let q = solved(&held);
            assert!(
                (q[JointId::LeftKnee] - knee).abs() < 1e-6,
                "{knee}: the held knee"
            );
            assert!(
                (q[JointId::RightKnee] - knee).abs() < 1e-6,
                "{knee}: the other knee"
            );
            let (left, left_rot) = fk(Side::Left, &q.leg(Side::Left));
            let (right, right_rot) = fk(Side::Right, &q.leg(Side::Right));
            assert!(
                rotation_between(&left_rot, &halt_left_rot) < 1e-6,
                "{knee}: left sole"
            );
            assert!(
                rotation_between(&right_rot, &halt_right_rot) < 1e-6,
                "{knee}: right sole"
            );
            let halt_dz = halt_left[2] - halt_right[2];
            assert!(
                ((left[2] - right[2]) - halt_dz).abs() < 1e-6,
                "{knee}: level"
            );
            // The leg pitch is kept: the ankles move straight up or down with the hips.
            let halt_dx = halt_left[0] - halt_right[0];
            assert!(
                ((left[0] - right[0]) - halt_dx).abs() < 1e-6,
                "{knee}: under the hips"
            );
            let expected_rise = 2.0
                * 0.17
                * (libm::cos(f64::from(halt[JointId::LeftKnee]) / 2.0)
                    - libm::cos(f64::from(knee) / 2.0));
            let pitch = f64::from(halt[JointId::LeftHipPitch] + 0.5 * halt[JointId::LeftKnee]);
            let roll = f64::from(halt[JointId::LeftHipRoll]);
            let rise = left[2] - halt_left[2];
            // Hip-to-ankle distance 2L·cos(knee/2) along the leg's direction.
            let along = expected_rise * libm::cos(pitch) * libm::cos(roll);
            assert!(
                (rise - along).abs() < 1e-6,
                "{knee}: rise {rise} vs {along}"
            );
        }
    }

    /// A hip or ankle pitch frozen away from the halt pose: that leg crouches or
    /// stretches instead of moving its foot — the hip-to-ankle direction and the sole's
    /// orientation stay the halt pose's — and the other leg takes the same extension,
    /// so both soles stay level (serial forward kinematics).
    #[test]
    fn a_held_hip_or_ankle_pitch_keeps_the_feet_where_they_are() {
        let halt = halt();
        let ankle = |side, q: &JointArray<f32>| {
            let flat = Geometry {
                foot_height: 0.0,
                ..GEOMETRY
            };
            let leg_of = if side == Side::Left {
                Leg::Left
            } else {
                Leg::Right
            };
            let (p, _) = leg_fk(&flat, leg_of, &angles(&q.leg(side)));
            let hip = flat.hip(leg_of);
            [p[0] - hip[0], p[1] - hip[1], p[2] - hip[2]]
        };
        let direction_change = |a: [f64; 3], b: [f64; 3]| {
            let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
            let norm = |v: [f64; 3]| libm::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            libm::acos((dot / (norm(a) * norm(b))).clamp(-1.0, 1.0))
        };
        for joint in [JointId::LeftHipPitch, JointId::LeftAnklePitch] {
            for change in [-0.3f32, -0.15, 0.05, 0.1] {
                let mut held = JointArray::splat(None);
                held[joint] = Some(halt[joint] + change);
                let q = solved(&held);
                assert!((q[joint] - (halt[joint] + change)).abs() < 1e-6);
                assert!(
                    q[JointId::LeftKnee] > 0.0,
                    "{joint:?} {change}: a bent knee"
                );
                assert!(
                    (q[JointId::LeftKnee] - q[JointId::RightKnee]).abs() < 1e-5,
                    "{joint:?} {change}: the same extension"
                );
                for side in [Side::Left, Side::Right] {
                    let turned = direction_change(ankle(side, &q), ankle(side, &halt));
                    assert!(
                        turned < 1e-5,
                        "{joint:?} {change} {side:?}: the foot moved ({turned} rad)"
                    );
                    let (_, rot) = fk(side, &q.leg(side));
                    let (_, halt_rot) = fk(side, &halt.leg(side));
                    assert!(
                        rotation_between(&rot, &halt_rot) < 1e-5,
                        "{joint:?} {change}: sole"
                    );
                }
                let (left, _) = fk(Side::Left, &q.leg(Side::Left));
                let (right, _) = fk(Side::Right, &q.leg(Side::Right));
                let (halt_left, _) = fk(Side::Left, &halt.leg(Side::Left));
                let (halt_right, _) = fk(Side::Right, &halt.leg(Side::Right));
                let level = (left[2] - right[2]) - (halt_left[2] - halt_right[2]);
                assert!(level.abs() < 1e-5, "{joint:?} {change}: level ({level})");
            }
        }
    }

    fn held_leg() -> impl Strategy<Value = HeldLegJoints> {
        let joint = || proptest::option::weighted(0.4, -0.6f32..0.6);
        (
            joint(),
            joint(),
            joint(),
            proptest::option::weighted(0.4, 0.0f32..1.8),
            joint(),
            joint(),
        )
            .prop_map(|(y, r, p, k, ap, ar)| HeldLegJoints {
                hip_yaw: y,
                hip_roll: r,
                hip_pitch: p,
                knee: k,
                ankle_pitch: ap,
                ankle_roll: ar,
            })
    }

    fn held_body() -> impl Strategy<Value = JointArray<Option<f32>>> {
        (held_leg(), held_leg()).prop_map(|(left, right)| {
            let mut held = JointArray::splat(None);
            for (side, leg) in [(Side::Left, left), (Side::Right, right)] {
                let [y, r, p, k, ap, ar] = leg_joint_ids(side);
                held[y] = leg.hip_yaw;
                held[r] = leg.hip_roll;
                held[p] = leg.hip_pitch;
                held[k] = leg.knee;
                held[ap] = leg.ankle_pitch;
                held[ar] = leg.ankle_roll;
            }
            held
        })
    }

    proptest! {
        /// Held joints in both legs, through the whole-body offsets: every held joint at
        /// its angle, every value finite; a leg with nothing held keeps a flat sole by
        /// the forward kinematics (also when the other leg's solve straightens its knee),
        /// and takes the other leg's knee when only that leg holds a pitch joint.
        #[test]
        fn both_legs_held_keep_the_free_leg_flat_and_at_the_held_extension(held in held_body()) {
            let halt = halt();
            let q = solved(&held);
            for (j, v) in q.iter() {
                prop_assert!(v.is_finite(), "{j:?}");
                if let Some(h) = held[j] {
                    prop_assert!((v - h).abs() < 1e-6, "{j:?}: {v} vs held {h}");
                }
            }
            for side in [Side::Left, Side::Right] {
                let own = HeldLegJoints::of(&held, side);
                let other = HeldLegJoints::of(&held, side.other());
                if !own.is_empty() {
                    continue;
                }
                let (_, rot) = fk(side, &q.leg(side));
                let (_, halt_rot) = fk(side, &halt.leg(side));
                let err = rotation_between(&rot, &halt_rot);
                prop_assert!(err < 2e-6, "{side:?}: the free leg's sole turned {err} rad");
                prop_assert!(q.leg(side).knee >= 0.0);
                if other.holds_pitch() {
                    let other_knee = q.leg(side.other()).knee;
                    prop_assert!((q.leg(side).knee - other_knee.max(0.0)).abs() < 1e-5,
                        "{side:?}: knee {} vs the held leg's {other_knee}", q.leg(side).knee);
                }
            }
        }
    }

    proptest! {
        /// Any set of held joints: each keeps its angle; with a pitch joint (and a roll
        /// joint) free and the yaw free, the sole keeps the halt pose's orientation by
        /// the forward kinematics — exactly without roll, and otherwise up to the
        /// rotation that adding roll angles across a pitched foot costs (at most the
        /// foot pitch times the change of the hip roll); with at most one pitch joint
        /// held the leg pitch is kept (unless that needs a negative knee), and with none
        /// the knee is the preferred one.
        #[test]
        fn held_joints_keep_their_angles_and_the_sole_its_orientation(
            held in held_leg(),
            preferred in 0.0f32..1.8,
            halt_roll in -0.2f32..0.2,
            halt_foot_pitch in -0.1f32..0.1,
        ) {
            let mut halt = halt().leg(Side::Left);
            halt.hip_roll = halt_roll;
            halt.ankle_pitch += halt_foot_pitch;
            let q = leg_around_held_joints(&halt, &held, preferred);
            for (value, held) in [
                (q.hip_yaw, held.hip_yaw), (q.hip_roll, held.hip_roll),
                (q.hip_pitch, held.hip_pitch), (q.knee, held.knee),
                (q.ankle_pitch, held.ankle_pitch), (q.ankle_roll, held.ankle_roll),
            ] {
                prop_assert!(value.is_finite());
                if let Some(h) = held {
                    prop_assert_eq!(value, h);
                }
            }
            let pitch_free = held.hip_pitch.is_none() || held.knee.is_none() || held.ankle_pitch.is_none();
            let roll_free = held.hip_roll.is_none() || held.ankle_roll.is_none();
            let held_pitch_joints = [held.hip_pitch, held.knee, held.ankle_pitch]
                .iter()
                .filter(|h| h.is_some())
                .count();
            if held_pitch_joints == 0 {
                prop_assert_eq!(q.knee, preferred);
            }
            if held_pitch_joints <= 1 && q.knee > 0.0 {
                let leg_pitch = q.hip_pitch + 0.5 * q.knee;
                let halt_leg_pitch = halt.hip_pitch + 0.5 * halt.knee;
                prop_assert!((leg_pitch - halt_leg_pitch).abs() < 1e-5, "leg pitch {leg_pitch} vs {halt_leg_pitch}");
            }
            prop_assert!(q.knee >= 0.0 || held.knee.is_some());
            // Hip and ankle pitch held so that only a negative knee would keep the sole
            // flat: the knee straight instead, the sole tilted.
            let straightened = match (held.hip_pitch, held.knee, held.ankle_pitch) {
                (Some(hip), None, Some(ankle)) => halt.hip_pitch + halt.knee + halt.ankle_pitch - hip - ankle < 0.0,
                _ => false,
            };
            if straightened {
                prop_assert_eq!(q.knee, 0.0);
            }
            if pitch_free && roll_free && held.hip_yaw.is_none() && !straightened {
                let (_, rot) = fk(Side::Left, &q);
                let (_, halt_rot) = fk(Side::Left, &halt);
                let foot_pitch = f64::from(halt.hip_pitch + halt.knee + halt.ankle_pitch);
                let roll_change = f64::from(q.hip_roll - halt.hip_roll);
                let bound = 1.01 * (foot_pitch * roll_change).abs() + 2e-6;
                let err = rotation_between(&rot, &halt_rot);
                prop_assert!(err <= bound, "sole turned {err} > {bound} ({q:?})");
            }
        }
    }
}
