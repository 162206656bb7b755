//! The actuator model's static torques against a second derivation: the principle of
//! virtual work. A servo holding a static pose supplies τ_j = ∂V/∂q_j, V the
//! potential energy of everything its joint moves, computed here from positions only
//! (forward kinematics, no cross products) and differentiated numerically in f64.

use capture_step_core::Config;
use capture_step_core::actuation::{
    ActuationConfig, GRAVITY, LegFrames, compensate, leg_frames, leg_gravity_torques,
    support_weight,
};
use capture_step_core::estimation::kinematics::{KinematicModel, axis, leg_forward_kinematics};
use capture_step_core::joints::{JointArray, JointId, Side, leg_joint_ids};
use capture_step_core::nalgebra::Vector3;
use proptest::prelude::*;

/// μ = π/2: the left leg in mid-support (weight share 1), the right in mid-swing (0).
const LEFT_SUPPORT: f32 = core::f32::consts::FRAC_PI_2;

fn model() -> KinematicModel {
    Config::default().estimation.kinematic_model()
}

fn f64v(v: Vector3<f32>) -> [f64; 3] {
    [f64::from(v.x), f64::from(v.y), f64::from(v.z)]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// The lumped masses of one leg at its pose: (kg, position in the trunk frame).
fn leg_points(cfg: &ActuationConfig, f: &LegFrames) -> Vec<(f64, [f64; 3])> {
    let mid = |a: Vector3<f32>, b: Vector3<f32>| {
        f64v(Vector3::new(
            0.5 * (a.x + b.x),
            0.5 * (a.y + b.y),
            0.5 * (a.z + b.z),
        ))
    };
    vec![
        (f64::from(cfg.mass.hip_mass), f64v(f.hip)),
        (f64::from(cfg.mass.thigh_mass), mid(f.hip, f.knee)),
        (f64::from(cfg.mass.shank_mass), mid(f.knee, f.ankle)),
        (f64::from(cfg.mass.foot_mass), f64v(f.sole)),
    ]
}

/// The potential energy (J, up to a constant) with the left (support) foot fixed in
/// the world: −Σ m·g·(p − sole), `gravity_in_foot` (unit vector) fixed in the foot's
/// frame, each position taken into that frame.
fn energy_on_left_foot(
    cfg: &ActuationConfig,
    model: &KinematicModel,
    q: &JointArray<f32>,
    gravity_in_foot: [f64; 3],
) -> f64 {
    let left = leg_frames(model, Side::Left, &q.leg(Side::Left));
    let right = leg_frames(model, Side::Right, &q.leg(Side::Right));
    // "Up" in the trunk frame: the foot-frame direction against gravity, rotated out.
    let r = left.foot_orientation;
    let col = |j: usize| f64v(axis(&r, j));
    let up = {
        let [gx, gy, gz] = gravity_in_foot;
        let (c0, c1, c2) = (col(0), col(1), col(2));
        [
            -(c0[0] * gx + c1[0] * gy + c2[0] * gz),
            -(c0[1] * gx + c1[1] * gy + c2[1] * gz),
            -(c0[2] * gx + c1[2] * gy + c2[2] * gz),
        ]
    };
    let sole = f64v(left.sole);
    let capture_step_core::actuation::Position { x, y, z } = cfg.mass.upper_body_com;
    let mut points = vec![(
        f64::from(cfg.mass.upper_body_mass),
        [
            f64::from(x),
            f64::from(y),
            f64::from(z - model.hip_offset_below_trunk),
        ],
    )];
    points.extend(leg_points(cfg, &left));
    points.extend(leg_points(cfg, &right));
    let g = f64::from(GRAVITY);
    points
        .iter()
        .map(|&(m, p)| m * g * dot(up, sub(p, sole)))
        .sum()
}

/// The potential energy of the right (swing) leg alone, the trunk fixed, gravity along
/// the left foot's −z.
fn energy_of_right_leg(cfg: &ActuationConfig, model: &KinematicModel, q: &JointArray<f32>) -> f64 {
    let left = leg_frames(model, Side::Left, &q.leg(Side::Left));
    let right = leg_frames(model, Side::Right, &q.leg(Side::Right));
    let up = f64v(axis(&left.foot_orientation, 2));
    let g = f64::from(GRAVITY);
    leg_points(cfg, &right)
        .iter()
        .map(|&(m, p)| m * g * dot(up, p))
        .sum()
}

/// Central difference ∂E/∂q_j (step 1e-3 rad; the f32 kinematics limit the accuracy).
fn derivative(
    energy: impl Fn(&JointArray<f32>) -> f64,
    q: &JointArray<f32>,
    joint: JointId,
) -> f64 {
    let h = 1.0e-3_f32;
    let mut plus = *q;
    let mut minus = *q;
    plus[joint] += h;
    minus[joint] -= h;
    (energy(&plus) - energy(&minus)) / (2.0 * f64::from(h))
}

/// A standing pose with perturbations: knees bent, legs a little apart.
fn pose(perturb: &[f32; 12]) -> JointArray<f32> {
    let mut q = JointArray([0.0; capture_step_core::joints::JOINT_COUNT]);
    for side in [Side::Left, Side::Right] {
        let [yaw, roll, pitch, knee, ankle_pitch, ankle_roll] = leg_joint_ids(side);
        let out = 0.05 * -side.sign();
        q[yaw] = 0.0;
        q[roll] = out;
        q[pitch] = -0.25;
        q[knee] = 0.5;
        q[ankle_pitch] = -0.25;
        q[ankle_roll] = -out;
    }
    for (k, id) in leg_joint_ids(Side::Left)
        .into_iter()
        .chain(leg_joint_ids(Side::Right))
        .enumerate()
    {
        q[id] += perturb[k];
    }
    q
}

fn cfg() -> ActuationConfig {
    ActuationConfig {
        gravity_compensation: true,
        // A sole large enough that the CoP never reaches its edge here.
        mass: capture_step_core::actuation::LumpedMassModel {
            sole_half_length: 0.5,
            sole_half_width: 0.5,
            ..Default::default()
        },
        ..Default::default()
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Single support on the left foot: each left-leg servo holds ∂V/∂q_j of the whole
    /// robot standing on that foot; each right-leg servo holds ∂V/∂q_j of the right leg
    /// hanging from the trunk.
    #[test]
    fn static_torques_are_the_energy_gradient(
        perturb in proptest::array::uniform12(-0.2f32..0.2),
    ) {
        let cfg = cfg();
        let model = model();
        let q = pose(&perturb);
        prop_assert_eq!(support_weight(Side::Left, LEFT_SUPPORT, cfg.weight_transfer_phase), 1.0);
        prop_assert_eq!(support_weight(Side::Right, LEFT_SUPPORT, cfg.weight_transfer_phase), 0.0);
        let [left, right] = leg_gravity_torques(&cfg, &model, &q, LEFT_SUPPORT, None);
        for (k, id) in leg_joint_ids(Side::Left).into_iter().enumerate() {
            let expected =
                derivative(|q| energy_on_left_foot(&cfg, &model, q, [0.0, 0.0, -1.0]), &q, id);
            let got = f64::from(left[k]);
            prop_assert!(got.is_finite());
            prop_assert!((got - expected).abs() < 0.02 + 0.002 * expected.abs(),
                "support {id}: model {got} N·m, virtual work {expected} N·m");
        }
        for (k, id) in leg_joint_ids(Side::Right).into_iter().enumerate() {
            let expected = derivative(|q| energy_of_right_leg(&cfg, &model, q), &q, id);
            let got = f64::from(right[k]);
            prop_assert!((got - expected).abs() < 0.02 + 0.002 * expected.abs(),
                "swing {id}: model {got} N·m, virtual work {expected} N·m");
        }
    }

    /// The same with gravity from a measured trunk tilt (the tilt feedback): the support
    /// leg holds the energy gradient with gravity fixed in the world of its foot.
    #[test]
    fn tilted_static_torques_are_the_energy_gradient(
        perturb in proptest::array::uniform12(-0.15f32..0.15),
        roll in -0.2f32..0.2,
        pitch in -0.2f32..0.2,
    ) {
        let cfg = cfg();
        let model = model();
        let q = pose(&perturb);
        let [left, _] = leg_gravity_torques(&cfg, &model, &q, LEFT_SUPPORT, Some((roll, pitch)));
        // Gravity in the trunk frame, then in the left foot's frame at this pose.
        let g_trunk = capture_step_core::estimation::kinematics::tilt_rotation(roll, pitch)
            .transpose()
            * Vector3::new(0.0, 0.0, -1.0);
        let g_foot = leg_frames(&model, Side::Left, &q.leg(Side::Left))
            .foot_orientation
            .transpose()
            * g_trunk;
        for (k, id) in leg_joint_ids(Side::Left).into_iter().enumerate() {
            let expected =
                derivative(|q| energy_on_left_foot(&cfg, &model, q, f64v(g_foot)), &q, id);
            let got = f64::from(left[k]);
            prop_assert!((got - expected).abs() < 0.03 + 0.003 * expected.abs(),
                "tilted support {id}: model {got} N·m, virtual work {expected} N·m");
        }
    }

    /// The weight shares add up to 1 and lie in [0, 1] at every phase.
    #[test]
    fn weight_shares_add_up(phase in -4.0f32..4.0, transfer in 0.01f32..3.0) {
        let l = support_weight(Side::Left, phase, transfer);
        let r = support_weight(Side::Right, phase, transfer);
        prop_assert!((0.0..=1.0).contains(&l) && (0.0..=1.0).contains(&r));
        prop_assert!((l + r - 1.0).abs() < 1e-5, "{l} + {r}");
    }

    /// Any input, however bad: the compensated targets are finite, within
    /// ±max_offset of the input on the leg joints, unchanged elsewhere.
    #[test]
    fn bad_input_gives_bounded_finite_offsets(
        perturb in proptest::array::uniform12(-10.0f32..10.0),
        phase in prop_oneof![Just(f32::NAN), Just(f32::INFINITY), -10.0f32..10.0],
        tilt in prop_oneof![Just(None), Just(Some((f32::NAN, 0.1))), (-3.0f32..3.0, -3.0f32..3.0).prop_map(Some)],
    ) {
        let cfg = ActuationConfig { gravity_compensation: true, ..Default::default() };
        let q = pose(&perturb);
        let mut out = q;
        compensate(&cfg, &model(), &mut out, phase, tilt);
        for id in JointId::ALL {
            prop_assert!(out[id].is_finite());
            prop_assert!((out[id] - q[id]).abs() <= cfg.max_offset + 1e-6);
        }
    }
}

/// The chain of `leg_frames` is the estimator's forward kinematics.
#[test]
fn leg_frames_match_forward_kinematics() {
    let model = model();
    let q = pose(&[
        0.1, -0.05, 0.2, 0.3, -0.1, 0.05, -0.1, 0.02, -0.3, 0.6, 0.2, -0.04,
    ]);
    for side in [Side::Left, Side::Right] {
        let frames = leg_frames(&model, side, &q.leg(side));
        let fk = leg_forward_kinematics(&model, side, &q.leg(side));
        let d = frames.sole - fk.sole_position;
        assert!(d.norm() < 1e-6, "{side:?}: {d:?}");
        assert_eq!(frames.foot_orientation, fk.orientation);
    }
}

/// Standing still on both feet, the knees bent: each knee servo holds about half the
/// body above it, the sign that straightens the knee (negative: positive knee angle
/// bends it). Hand calculation for the default masses: the body above the knees acts
/// 0.0 m ahead of the hip, the knee 0.33559·sin(0.25) = 0.0830 m ahead of it, so
/// τ_knee ≈ −(M/2 − m_shank − m_foot)·g·0.083 ≈ −5.5 N·m.
#[test]
fn standing_knee_torque_by_hand() {
    let cfg = cfg();
    let q = pose(&[0.0; 12]);
    // μ = 0: the two legs share the weight equally.
    let [left, right] = leg_gravity_torques(&cfg, &model(), &q, 0.0, None);
    let knee = 3;
    assert!(
        (left[knee] - right[knee]).abs() < 1e-4,
        "symmetric: {left:?} {right:?}"
    );
    assert!(
        left[knee] < -3.5 && left[knee] > -8.0,
        "knee {} N·m",
        left[knee]
    );
}

/// Off by default: the targets pass through unchanged.
#[test]
fn disabled_changes_nothing() {
    let q = pose(&[0.05; 12]);
    let mut out = q;
    compensate(
        &ActuationConfig::default(),
        &model(),
        &mut out,
        0.3,
        Some((0.1, 0.1)),
    );
    assert_eq!(out, q);
}

/// Every actuation parameter is validated with its name.
#[test]
fn invalid_parameters_are_named() {
    let mut c = ActuationConfig::default();
    c.stiffness.knee = 0.0;
    let e = c.validate().unwrap_err();
    assert!(format!("{e}").contains("actuation.stiffness.knee"), "{e}");
    let c = ActuationConfig {
        tilt_feedback: f32::NAN,
        ..Default::default()
    };
    assert!(format!("{}", c.validate().unwrap_err()).contains("actuation.tilt_feedback"));
}
