//! The abstract kinematic interfaces (paper Section 4.1, Eqs. 1–5) for legs and arms.
//!
//! All interface angles are in the robot (trunk) frame of `crate::joints`, **not
//! mirrored**: positive roll moves the foot/hand to the left (+y), positive pitch moves it
//! backward (−x), positive yaw turns the toes to the left. "Outward" quantities (halt
//! pose, soft limits) are mirrored by the caller with the leg sign λ.
//!
//! The mapping is model free (no link lengths). For a leg with equal thigh and shank it
//! is exact in these senses (tested against a serial forward kinematics):
//! - hip-to-ankle distance = 2L·(1 − η);
//! - foot flat (sole parallel to the trunk's xy plane, yawed by the leg yaw) whenever the
//!   foot angle is zero, for any leg angle;
//! - hip-to-ankle direction = the leg angle's direction Rx(roll)·Ry(pitch)·(−z) in trunk
//!   axes exactly for zero yaw, and to third order in the angles for nonzero yaw (Eq. 1
//!   rotates the roll/pitch pair linearly);
//! - foot orientation = Rz(yaw)·Ry(foot pitch)·Rx(foot roll) exactly when the foot pitch
//!   or the rotated leg roll is zero, otherwise up to a rotation of at most
//!   |foot pitch · rotated leg roll| (Eq. 5 adds angles about different axes).

use crate::joints::{ArmJoints, LegJoints};
use crate::math::{self, PI};

/// Abstract leg pose (Leg Interface, Fig. 2), robot frame, not mirrored.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct LegInterface {
    /// Leg extension η ∈ [0, 1] (dimensionless): 0 = straight leg, hip-to-ankle
    /// distance (1 − η)·(thigh + shank) for equal links. Clamped into [0, 1].
    pub extension: f32,
    /// Leg roll φ_Leg^Roll (rad, about trunk x; positive moves the foot left).
    pub leg_roll: f32,
    /// Leg pitch φ_Leg^Pitch (rad, about trunk y; positive moves the foot backward).
    pub leg_pitch: f32,
    /// Leg yaw φ_Leg^Yaw (rad, about trunk z; positive turns the toes left).
    pub leg_yaw: f32,
    /// Foot roll φ_Foot^Roll relative to the trunk (rad, about x; positive = right-hand
    /// rotation about +x, lifting the sole's left edge).
    pub foot_roll: f32,
    /// Foot pitch φ_Foot^Pitch relative to the trunk (rad, about y; positive = toes down, the right-hand rule of `crate::joints`).
    pub foot_pitch: f32,
}

/// Abstract arm pose (Arm Interface, Section 4.2.3), robot frame, not mirrored.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ArmInterface {
    /// Arm extension ∈ [0, 1] (dimensionless): 0 = straight arm, shoulder-to-hand
    /// distance (1 − extension)·(upper arm + forearm) for equal links. Clamped.
    pub extension: f32,
    /// Arm roll (rad, about trunk x; positive moves the hand left).
    pub arm_roll: f32,
    /// Arm pitch (rad, about trunk y; positive swings the hand backward).
    pub arm_pitch: f32,
}

/// Interface angles are clamped into this range (rad) so that every sum below stays
/// finite; angles beyond ±π carry no meaning in the interface.
const ANGLE_BOUND: f32 = PI;

fn angle(x: f32) -> f32 {
    math::clamp(math::finite_or(x, 0.0), -ANGLE_BOUND, ANGLE_BOUND)
}

/// Eq. (2): the knee half-angle ζ = arccos(1 − η) (rad), ζ ∈ [0, π/2].
///
/// η is clamped into [0, 1] (NaN → 0, straight), which keeps arccos defined.
pub fn extension_half_angle(extension: f32) -> f32 {
    let eta = math::clamp(math::finite_or(extension, 0.0), 0.0, 1.0);
    math::acos(1.0 - eta)
}

/// Eq. (1): the leg's (pitch, roll) pair rotated by the negative leg yaw, `(φ'^Pitch,
/// φ'^Roll)` (rad), given `(sin ψ, cos ψ)` of the leg yaw ψ.
///
/// The hip yaw joint comes first in the chain, so the roll and pitch joints act about
/// yawed axes; R(−ψ) turns the desired trunk-frame leg direction into those axes. In the
/// ground plane the leg points at (x, y) = (−pitch, roll); rotating that vector by −ψ,
/// written on the (pitch, roll) pair, is
/// `φ'^Pitch = cos ψ·φ^Pitch − sin ψ·φ^Roll`, `φ'^Roll = sin ψ·φ^Pitch + cos ψ·φ^Roll`.
/// (Read as the standard matrix R(−ψ) applied to the tuple (pitch, roll) the signs of
/// the sine terms would flip: pitch maps to −x, which flips the handedness.)
pub fn rotate_leg_angle_by_negative_yaw(
    leg_pitch: f32,
    leg_roll: f32,
    sin_yaw: f32,
    cos_yaw: f32,
) -> (f32, f32) {
    (
        cos_yaw * leg_pitch - sin_yaw * leg_roll,
        sin_yaw * leg_pitch + cos_yaw * leg_roll,
    )
}

/// Eqs. (1)–(5): leg joint angles from the Leg Interface.
///
/// hip yaw = φ^Yaw; hip roll = φ'^Roll; hip pitch = φ'^Pitch − ζ; knee = 2ζ;
/// ankle pitch = φ_Foot^Pitch − φ'^Pitch − ζ; ankle roll = φ_Foot^Roll − φ'^Roll.
///
/// Total: non-finite angles are treated as 0 and angles are clamped into [−π, π];
/// η as in [`extension_half_angle`]. The result is always finite (no joint limits are
/// applied here). Cost: one `sin_cos`, one `acos`.
pub fn leg_joints_from_interface(leg: &LegInterface) -> LegJoints {
    let yaw = angle(leg.leg_yaw);
    let (sin_yaw, cos_yaw) = math::sin_cos(yaw);
    let (pitch, roll) = rotate_leg_angle_by_negative_yaw(
        angle(leg.leg_pitch),
        angle(leg.leg_roll),
        sin_yaw,
        cos_yaw,
    );
    let zeta = extension_half_angle(leg.extension);
    LegJoints {
        hip_yaw: yaw,
        hip_roll: roll,
        hip_pitch: pitch - zeta,
        knee: 2.0 * zeta,
        ankle_pitch: angle(leg.foot_pitch) - pitch - zeta,
        ankle_roll: angle(leg.foot_roll) - roll,
    }
}

/// Arm Interface (the arm analogue of Eqs. 2–4): arm joint angles.
///
/// ζ = arccos(1 − extension); shoulder pitch = arm pitch **+** ζ; shoulder roll = arm
/// roll; elbow = **−2ζ**. Under the `crate::joints` convention a negative elbow bends the
/// forearm *forward* (the human elbow), so the upper arm must lean *back* by ζ to keep
/// the hand on the arm line (the leg's Eq. 3 has −ζ because its knee bends backward).
/// For equal links the hand lies at distance 2L·(1 − extension) in the direction
/// Ry(arm pitch)·Rx(arm roll)·(−z) exactly when the arm roll is zero; with roll, the
/// shoulder order pitch → roll → elbow scales the lateral component by cos ζ (the elbow
/// bends in the rolled plane), a deviation of at most |sin roll|·(1 − cos ζ).
///
/// Total in the same way as [`leg_joints_from_interface`]. Cost: one `acos`.
pub fn arm_joints_from_interface(arm: &ArmInterface) -> ArmJoints {
    let zeta = extension_half_angle(arm.extension);
    ArmJoints {
        shoulder_pitch: angle(arm.arm_pitch) + zeta,
        shoulder_roll: angle(arm.arm_roll),
        elbow: -2.0 * zeta,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use capture_step_testkit::strategies::wild_f32;
    use proptest::prelude::*;

    // ---- An independent serial forward kinematics (f64, libm) -------------------------
    type V = [f64; 3];
    type M = [[f64; 3]; 3];

    fn mul(a: &M, b: &M) -> M {
        let mut r = [[0.0; 3]; 3];
        for (i, row) in r.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
            }
        }
        r
    }
    fn apply(a: &M, v: &V) -> V {
        [
            a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
            a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
            a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2],
        ]
    }
    fn add(a: &V, b: &V) -> V {
        [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
    }
    fn rx(t: f64) -> M {
        let (s, c) = (libm::sin(t), libm::cos(t));
        [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
    }
    fn ry(t: f64) -> M {
        let (s, c) = (libm::sin(t), libm::cos(t));
        [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
    }
    fn rz(t: f64) -> M {
        let (s, c) = (libm::sin(t), libm::cos(t));
        [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    }
    fn norm(v: &V) -> f64 {
        libm::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    }
    fn angle_between(a: &V, b: &V) -> f64 {
        let d = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (norm(a) * norm(b));
        libm::acos(d.clamp(-1.0, 1.0))
    }
    /// Rotation angle of `a^T b`.
    fn rotation_distance(a: &M, b: &M) -> f64 {
        let mut tr = 0.0;
        for i in 0..3 {
            for k in 0..3 {
                tr += a[k][i] * b[k][i];
            }
        }
        libm::acos(((tr - 1.0) / 2.0).clamp(-1.0, 1.0))
    }

    const DOWN: V = [0.0, 0.0, -1.0];
    const L: f64 = 0.33559;

    /// Hip yaw → roll → pitch → knee → ankle pitch → ankle roll, links along −z.
    /// Returns (hip-to-ankle vector, foot orientation).
    fn leg_fk(q: &LegJoints) -> (V, M) {
        let hip = mul(
            &mul(&rz(q.hip_yaw as f64), &rx(q.hip_roll as f64)),
            &ry(q.hip_pitch as f64),
        );
        let knee_frame = mul(&hip, &ry(q.knee as f64));
        let thigh = apply(&hip, &[0.0, 0.0, -L]);
        let shank = apply(&knee_frame, &[0.0, 0.0, -L]);
        let foot = mul(
            &mul(&knee_frame, &ry(q.ankle_pitch as f64)),
            &rx(q.ankle_roll as f64),
        );
        (add(&thigh, &shank), foot)
    }

    /// Shoulder pitch → roll → elbow, links along −z. Returns the shoulder-to-hand vector.
    fn arm_fk(q: &ArmJoints) -> V {
        let shoulder = mul(&ry(q.shoulder_pitch as f64), &rx(q.shoulder_roll as f64));
        let elbow = mul(&shoulder, &ry(q.elbow as f64));
        add(
            &apply(&shoulder, &[0.0, 0.0, -L]),
            &apply(&elbow, &[0.0, 0.0, -L]),
        )
    }

    fn intended_direction(roll: f64, pitch: f64) -> V {
        apply(&mul(&rx(roll), &ry(pitch)), &DOWN)
    }

    fn leg(
        eta: f32,
        roll: f32,
        pitch: f32,
        yaw: f32,
        foot_roll: f32,
        foot_pitch: f32,
    ) -> LegInterface {
        LegInterface {
            extension: eta,
            leg_roll: roll,
            leg_pitch: pitch,
            leg_yaw: yaw,
            foot_roll,
            foot_pitch,
        }
    }

    #[test]
    fn extension_sets_the_hip_to_ankle_distance() {
        for i in 0..=20 {
            let eta = i as f32 / 20.0;
            for &(r, p, y) in &[
                (0.0, 0.0, 0.0),
                (0.2, -0.3, 0.0),
                (-0.1, 0.4, 0.5),
                (0.3, 0.1, -1.0),
            ] {
                let (v, _) = leg_fk(&leg_joints_from_interface(&leg(eta, r, p, y, 0.0, 0.0)));
                let expected = 2.0 * L * (1.0 - eta as f64);
                assert!(
                    (norm(&v) - expected).abs() < 2e-6,
                    "eta {eta}: {} vs {expected}",
                    norm(&v)
                );
            }
        }
    }

    #[test]
    fn zero_yaw_direction_is_exactly_the_leg_angle() {
        for &(r, p) in &[
            (0.0, 0.0),
            (0.3, 0.0),
            (0.0, -0.4),
            (0.25, 0.35),
            (-0.2, -0.5),
        ] {
            for &eta in &[0.0, 0.1, 0.4] {
                let (v, _) = leg_fk(&leg_joints_from_interface(&leg(eta, r, p, 0.0, 0.0, 0.0)));
                let err = angle_between(&v, &intended_direction(r as f64, p as f64));
                assert!(err < 2e-6, "r {r} p {p} eta {eta}: {err}");
            }
        }
    }

    #[test]
    fn yawed_leg_keeps_its_trunk_frame_direction() {
        // Eq. 1 is needed for this: without the rotation the leg would point yawed.
        for &yaw in &[0.3f32, -0.5, 1.0, PI / 2.0, -PI / 2.0] {
            for &(r, p) in &[
                (0.0, 0.2),
                (0.2, 0.0),
                (0.1, -0.15),
                (-0.12, 0.1),
                (0.05, 0.05),
            ] {
                let (v, _) = leg_fk(&leg_joints_from_interface(&leg(0.2, r, p, yaw, 0.0, 0.0)));
                let err = angle_between(&v, &intended_direction(r as f64, p as f64));
                let size = (r.abs() + p.abs()) as f64;
                assert!(
                    err <= 0.5 * size * size * size + 2e-6,
                    "yaw {yaw} r {r} p {p}: {err}"
                );
                // The hip-to-ankle ground projection points at (−pitch, roll) to first order.
                let ground = [v[0] / norm(&v), v[1] / norm(&v)];
                assert!((ground[0] + p as f64).abs() < 0.5 * size * size + 1e-5);
                assert!((ground[1] - r as f64).abs() < 0.5 * size * size + 1e-5);
            }
        }
    }

    #[test]
    fn a_standard_matrix_reading_of_eq1_would_point_the_leg_wrong() {
        // Guards the sign choice of `rotate_leg_angle_by_negative_yaw`.
        let (yaw, p) = (0.8f32, 0.3f32);
        let (s, c) = math::sin_cos(yaw);
        let wrong = LegJoints {
            hip_yaw: yaw,
            hip_roll: -s * p,
            hip_pitch: c * p,
            ..Default::default()
        };
        let (v, _) = leg_fk(&wrong);
        assert!(angle_between(&v, &intended_direction(0.0, p as f64)) > 0.3);
    }

    #[test]
    fn foot_orientation_is_the_foot_angle() {
        for &yaw in &[0.0f32, 0.4, -0.9] {
            for &(r, p) in &[(0.0, 0.0), (0.2, -0.3), (-0.15, 0.25)] {
                for &(fr, fp) in &[
                    (0.0, 0.0),
                    (0.1, 0.0),
                    (0.0, -0.2),
                    (0.1, 0.15),
                    (-0.2, -0.1),
                ] {
                    let joints = leg_joints_from_interface(&leg(0.25, r, p, yaw, fr, fp));
                    let (_, foot) = leg_fk(&joints);
                    let intended = mul(&mul(&rz(yaw as f64), &ry(fp as f64)), &rx(fr as f64));
                    let err = rotation_distance(&foot, &intended);
                    // Eq. 5's stated accuracy: |foot pitch · rotated leg roll|.
                    let tol = 1.01 * (fp * joints.hip_roll).abs() as f64 + 5e-6;
                    assert!(
                        err <= tol,
                        "yaw {yaw} r {r} p {p} fr {fr} fp {fp}: {err} > {tol}"
                    );
                    if fr == 0.0 && fp == 0.0 {
                        // Sole exactly level.
                        let n = apply(&foot, &[0.0, 0.0, 1.0]);
                        assert!(angle_between(&n, &[0.0, 0.0, 1.0]) < 3e-6);
                    }
                }
            }
        }
    }

    #[test]
    fn arm_interface_puts_the_hand_on_the_arm_line() {
        for &ext in &[0.0f32, 0.07, 0.3] {
            for &p in &[-0.5f32, -0.08, 0.0, 0.4] {
                let q = arm_joints_from_interface(&ArmInterface {
                    extension: ext,
                    arm_roll: 0.0,
                    arm_pitch: p,
                });
                assert!(q.elbow <= 0.0, "the forearm bends forward");
                let v = arm_fk(&q);
                assert!((norm(&v) - 2.0 * L * (1.0 - ext as f64)).abs() < 2e-6);
                assert!(angle_between(&v, &intended_direction(0.0, p as f64)) < 3e-6);
                if ext > 0.0 {
                    // The elbow (end of the upper arm) lies behind the shoulder–hand line.
                    let upper = apply(&ry(q.shoulder_pitch as f64), &[0.0, 0.0, -L]);
                    let line = intended_direction(0.0, p as f64);
                    let cross_y = upper[2] * line[0] - upper[0] * line[2];
                    // (y of upper × line) = sin(pitch − shoulder pitch) = −sin ζ < 0.
                    assert!(cross_y < 0.0, "elbow must be behind the line");
                }
            }
            for &r in &[0.12f32, -0.3] {
                let q = arm_joints_from_interface(&ArmInterface {
                    extension: ext,
                    arm_roll: r,
                    arm_pitch: -0.08,
                });
                let v = arm_fk(&q);
                let lateral = v[1] / norm(&v);
                let zeta = extension_half_angle(ext) as f64;
                let bound = libm::sin(r as f64).abs() * (1.0 - libm::cos(zeta)) + 1e-6;
                assert!((lateral - libm::sin(r as f64)).abs() <= bound);
            }
        }
    }

    proptest! {
        #[test]
        fn any_interface_input_gives_finite_joints(
            a in wild_f32(1.0), b in wild_f32(1.0), c in wild_f32(1.0),
            d in wild_f32(1.0), e in wild_f32(1.0), f in wild_f32(1.0)
        ) {
            let q = leg_joints_from_interface(&leg(a, b, c, d, e, f));
            for v in [q.hip_yaw, q.hip_roll, q.hip_pitch, q.knee, q.ankle_pitch, q.ankle_roll] {
                prop_assert!(v.is_finite() && v.abs() <= 4.0 * PI);
            }
            prop_assert!(q.knee >= 0.0 && q.knee <= PI + 1e-6);
            let q = arm_joints_from_interface(&ArmInterface { extension: a, arm_roll: b, arm_pitch: c });
            for v in [q.shoulder_pitch, q.shoulder_roll, q.elbow] {
                prop_assert!(v.is_finite());
            }
        }

        #[test]
        fn random_small_interfaces_match_fk(
            eta in 0.0f32..0.8, r in -0.3f32..0.3, p in -0.4f32..0.4, y in -0.6f32..0.6,
        ) {
            let (v, foot) = leg_fk(&leg_joints_from_interface(&leg(eta, r, p, y, 0.0, 0.0)));
            prop_assert!((norm(&v) - 2.0 * L * (1.0 - eta as f64)).abs() < 3e-6);
            let size = (r.abs() + p.abs()) as f64;
            prop_assert!(angle_between(&v, &intended_direction(r as f64, p as f64))
                <= 0.5 * size * size * size + 3e-6);
            prop_assert!(rotation_distance(&foot, &rz(y as f64)) < 5e-6);
        }
    }
}
