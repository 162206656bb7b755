//! Actuator model: static gravity compensation for compliant position servos.
//!
//! The paper's robot runs its Dynamixel servos in a compliant, low-gain position mode
//! (Section 7). A position servo with proportional gain K (N·m/rad) holding a load
//! torque τ settles at an error τ/K: at the factory gain (MX-106, P = 32: K ≈ 45 N·m/rad
//! per servo) a support leg carrying 17.5 kg with the CoM 5 cm ahead of the ankle sags
//! by 0.1 rad at the ankle alone, and the sag changes with every support exchange. The
//! NimbRo robots that the paper's framework was built on do not let the servos sag:
//! their actuator layer adds a model-predicted torque to each goal position
//! (M. Schwarz, S. Behnke, "Compliant robot behavior using servo actuator models
//! identified by iterative learning control", RoboCup Symposium 2013: "we apply the
//! learned actuator models to our humanoid soccer robot NimbRo-OP").
//!
//! This module is the simplest version of that layer: a **static** model, no dynamics,
//! no friction.
//! - A **lumped-mass model**: the upper body (trunk, arms, head) as one mass at a point
//!   fixed in the trunk frame, each leg as four masses (the hip block at the hip joint,
//!   the thigh and the shank at their link midpoints, the foot at its sole centre).
//! - **Which leg carries the body**: a weight share per leg from the motion phase μ: the
//!   support leg of Eq. (7)'s case split carries all of it, and the weight moves from
//!   one leg to the other linearly over `weight_transfer_phase` rad around each expected
//!   support exchange (μ = 0 and μ = ±π). The phase is the commanded one, so the
//!   compensation is open loop: it uses no sensor.
//! - **Gravity** points along the support foot's −z axis: the commanded pose has the
//!   support sole flat on level ground.
//! - **Torque at each leg joint**: a leg with weight share w holds the share w of the
//!   gravity moment of everything above the joint (the body it carries) and the share
//!   1 − w of the moment of the leg below the joint (the part it holds up in swing):
//!   τ_j = a_j · (w·M_above − (1 − w)·M_below), with a_j the joint axis and
//!   M = Σ m_i (p_i − p_j) × g the moment about the joint point p_j (all in the trunk
//!   frame).
//! - **Goal offset**: Δq_j = τ_j / K_j, K_j the joint's stiffness (two servos in
//!   parallel: twice one servo's), clamped to ±`max_offset`.
//!
//! Frames and conventions: the trunk frame of [`crate::estimation::kinematics`], the
//! joint conventions of [`crate::joints`] (right-hand rotations about +x, +y, +z). The
//! servo applies τ = K·(q_goal − q) to the joint's distal body, so q settles at the
//! commanded angle when q_goal = q_commanded + τ/K.
//!
//! Why our own code: no `no_std` crate computes static joint torques of a humanoid's
//! leg chain from a lumped-mass model; the arithmetic is a few cross products on the
//! chain the kinematics module already has.

use crate::estimation::kinematics::{
    KinematicModel, axis, hip_position, rot_x, rot_y, rot_z, tilt_rotation,
};
use crate::joints::{JointArray, JointId, LegJoints, Side};
use crate::math::{self, PI};
use crate::motion::primitives::leg_phase;
use nalgebra::{Rotation3, Vector3};

pub(crate) mod config;
pub use config::{ActuationConfig, LegStiffness, LumpedMassModel, Position};

/// Standard gravity, m/s².
pub const GRAVITY: f32 = 9.806_65;

/// The share of the body's weight that leg `side` carries at motion phase μ (in
/// [0, 1]; the two legs' shares add up to 1).
///
/// A leg's own phase φ (Eq. 8) is ≤ 0 in support: the share is 1 inside its support
/// half, 0 inside its swing half, and linear over `transfer` rad centred on φ = 0
/// (the weight leaves) and φ = ±π (the weight arrives). Non-finite μ counts as 0, a
/// non-finite or non-positive `transfer` as an instant exchange.
pub fn support_weight(side: Side, phase: f32, transfer: f32) -> f32 {
    let phi = leg_phase(side, phase);
    let half = if transfer.is_finite() && transfer > 0.0 {
        0.5 * if transfer < PI { transfer } else { PI }
    } else {
        1.0e-6
    };
    let weight = if phi.abs() <= 0.5 * PI {
        // Near φ = 0: support ends (φ < 0 → 1, φ > 0 → 0).
        0.5 - 0.5 * phi / half
    } else {
        // Near φ = ±π: support begins. ψ = φ ∓ π, negative just before π (end of swing).
        let psi = if phi > 0.0 { phi - PI } else { phi + PI };
        0.5 + 0.5 * psi / half
    };
    math::clamp(weight, 0.0, 1.0)
}

/// One leg's joint points and axes in the trunk frame (m, unit vectors).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegFrames {
    /// Hip joint point (yaw, roll and pitch axes meet here).
    pub hip: Vector3<f32>,
    /// Knee joint point.
    pub knee: Vector3<f32>,
    /// Ankle joint point (pitch and roll axes meet here).
    pub ankle: Vector3<f32>,
    /// Sole centre.
    pub sole: Vector3<f32>,
    /// Axes in the order hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll.
    pub axes: [Vector3<f32>; 6],
    /// The foot's orientation (foot frame → trunk frame).
    pub foot_orientation: Rotation3<f32>,
}

/// The joint points and axes of one leg at joint angles `leg` (the chain of
/// [`crate::estimation::kinematics::leg_forward_kinematics`]). Six `sin_cos` calls.
pub fn leg_frames(model: &KinematicModel, side: Side, leg: &LegJoints) -> LegFrames {
    let yaw = math::sin_cos(leg.hip_yaw);
    let roll = math::sin_cos(leg.hip_roll);
    let (s_thigh, c_thigh) = math::sin_cos(leg.hip_pitch);
    let (s_shank, c_shank) = math::sin_cos(leg.hip_pitch + leg.knee);
    let foot_pitch = math::sin_cos(leg.hip_pitch + leg.knee + leg.ankle_pitch);
    let foot_roll = math::sin_cos(leg.ankle_roll);
    let rot_yaw = rot_z(yaw);
    let yaw_roll = rot_yaw * rot_x(roll);
    let hip = hip_position(model, side);
    let hip_to_knee = Vector3::new(
        -model.thigh_length * s_thigh,
        0.0,
        -model.thigh_length * c_thigh,
    );
    let knee_to_ankle = Vector3::new(
        -model.shank_length * s_shank,
        0.0,
        -model.shank_length * c_shank,
    );
    let knee = hip + yaw_roll * hip_to_knee;
    let ankle = knee + yaw_roll * knee_to_ankle;
    let foot_orientation = yaw_roll * (rot_y(foot_pitch) * rot_x(foot_roll));
    let sole = ankle + foot_orientation * Vector3::new(0.0, 0.0, -model.foot_height);
    let pitch_axis = axis(&yaw_roll, 1);
    LegFrames {
        hip,
        knee,
        ankle,
        sole,
        axes: [
            Vector3::new(0.0, 0.0, 1.0),
            axis(&rot_yaw, 0),
            pitch_axis,
            pitch_axis,
            pitch_axis,
            axis(&foot_orientation, 0),
        ],
        foot_orientation,
    }
}

/// The point masses of one leg: (mass kg, position in the trunk frame m), in the order
/// hip block, thigh, shank, foot.
fn leg_masses(mass: &LumpedMassModel, frames: &LegFrames) -> [(f32, Vector3<f32>); 4] {
    [
        (mass.hip_mass, frames.hip),
        (mass.thigh_mass, (frames.hip + frames.knee) * 0.5),
        (mass.shank_mass, (frames.knee + frames.ankle) * 0.5),
        (mass.foot_mass, frames.sole),
    ]
}

/// Σ mᵢ·(pᵢ − pivot) × g over `masses` (N·m, trunk frame), `gravity` the acceleration
/// vector (m/s²).
fn gravity_moment(
    masses: &[(f32, Vector3<f32>)],
    pivot: Vector3<f32>,
    gravity: Vector3<f32>,
) -> Vector3<f32> {
    masses
        .iter()
        .fold(Vector3::new(0.0, 0.0, 0.0), |sum, &(m, p)| {
            sum + (p - pivot).cross(&(gravity * m))
        })
}

/// The static joint torques of both legs' joints (N·m, in [`LegJoints`]' field order,
/// left then right), at the commanded joint angles and motion phase; the torque a
/// joint's servo applies to its distal body. `tilt` is the trunk's (roll, pitch) in rad
/// that sets the direction of gravity, `None` for gravity along the carrying foot's
/// normal.
pub fn leg_gravity_torques(
    config: &ActuationConfig,
    model: &KinematicModel,
    joints: &JointArray<f32>,
    phase: f32,
    tilt: Option<(f32, f32)>,
) -> [[f32; 6]; 2] {
    let left = leg_frames(model, Side::Left, &joints.leg(Side::Left));
    let right = leg_frames(model, Side::Right, &joints.leg(Side::Right));
    let w_left = support_weight(Side::Left, phase, config.weight_transfer_phase);
    let w_right = 1.0 - w_left;
    let gravity = match tilt {
        // The measured trunk tilt (roll, pitch): gravity in the trunk frame.
        Some((roll, pitch)) => {
            tilt_rotation(roll, pitch).transpose() * Vector3::new(0.0, 0.0, -GRAVITY)
        }
        // Gravity along the carrying foot's −z (its sole flat on level ground).
        None => {
            let carrier = if w_left >= w_right { &left } else { &right };
            axis(&carrier.foot_orientation, 2) * -GRAVITY
        }
    };
    let Position {
        x: ux,
        y: uy,
        z: uz,
    } = config.mass.upper_body_com;
    let upper = (
        config.mass.upper_body_mass,
        Vector3::new(ux, uy, uz - model.hip_offset_below_trunk),
    );
    let left_masses = leg_masses(&config.mass, &left);
    let right_masses = leg_masses(&config.mass, &right);
    let total_mass = config.mass.total_mass();
    let weighted = |sum: Vector3<f32>, &(m, p): &(f32, Vector3<f32>)| sum + p * m;
    let com = left_masses
        .iter()
        .chain(right_masses.iter())
        .fold(upper.1 * upper.0, weighted)
        * (1.0 / total_mass);
    [
        leg_torques(
            config,
            &left,
            &left_masses,
            w_left,
            com,
            total_mass,
            gravity,
        ),
        leg_torques(
            config,
            &right,
            &right_masses,
            w_right,
            com,
            total_mass,
            gravity,
        ),
    ]
}

/// One leg's six joint torques (N·m): the leg carries the share `w` of the body
/// (`total_mass` kg, CoM `com`), pressing through its centre of pressure, and holds up
/// its own `masses` below each joint; `gravity` is the acceleration vector (m/s²), all
/// in the trunk frame.
fn leg_torques(
    config: &ActuationConfig,
    frames: &LegFrames,
    masses: &[(f32, Vector3<f32>); 4],
    w: f32,
    com: Vector3<f32>,
    total_mass: f32,
    gravity: Vector3<f32>,
) -> [f32; 6] {
    // The CoM's projection along gravity onto this sole's plane (normal n).
    let normal = axis(&frames.foot_orientation, 2);
    let down = normal.dot(&gravity);
    let ground = if down < -1.0e-3 {
        com + gravity * ((frames.sole - com).dot(&normal) / down)
    } else {
        com
    };
    // The leg's centre of pressure: under the CoM in single support, moving to its own
    // sole centre as its share falls (the two legs' CoPs average to the CoM for a stance
    // symmetric about it); a foot presses only through its sole, so the CoP stays
    // inside the sole rectangle (half-extents in the foot frame).
    let cop = ground + (frames.sole - ground) * (1.0 - w);
    let local = frames.foot_orientation.transpose() * (cop - frames.sole);
    let (half_length, half_width) = (config.mass.sole_half_length, config.mass.sole_half_width);
    let local = Vector3::new(
        math::clamp(local.x, -half_length, half_length),
        math::clamp(local.y, -half_width, half_width),
        0.0,
    );
    let cop = frames.sole + frames.foot_orientation * local;
    // The ground's reaction on this leg, w·M·g upward, at the CoP.
    let reaction = gravity * (-w * total_mass);
    // Pivot and the masses distal to it, per joint: hip yaw, roll, pitch (the hip
    // block sits on the hip point, so it adds nothing to the hip's moments), knee,
    // ankle pitch and roll.
    let [hip_block, thigh, shank, foot] = *masses;
    let pivots = [
        frames.hip,
        frames.hip,
        frames.hip,
        frames.knee,
        frames.ankle,
        frames.ankle,
    ];
    let hip_distal = [hip_block, thigh, shank, foot];
    let distal: [&[(f32, Vector3<f32>)]; 6] = [
        &hip_distal,
        &hip_distal,
        &hip_distal,
        &[shank, foot],
        &[foot],
        &[foot],
    ];
    let mut torques = [0.0; 6];
    for (((torque, pivot), below), axis) in
        torques.iter_mut().zip(pivots).zip(distal).zip(frames.axes)
    {
        // Equilibrium of the distal part: servo torque + reaction moment + its weight's
        // moment = 0 about the joint.
        let moment = (cop - pivot).cross(&reaction) + gravity_moment(below, pivot, gravity);
        *torque = -axis.dot(&moment);
    }
    torques
}

/// Adds the gravity compensation τ_j/K_j (clamped to ±`max_offset`) to the leg joints
/// of `targets` (rad, the core's joint conventions), at motion phase μ. Does nothing
/// unless `config.gravity_compensation`. A non-finite offset (from non-finite
/// targets, or a zero stiffness) is dropped: the target stays as it was.
pub fn compensate(
    config: &ActuationConfig,
    model: &KinematicModel,
    targets: &mut JointArray<f32>,
    phase: f32,
    tilt: Option<(f32, f32)>,
) {
    if !config.gravity_compensation {
        return;
    }
    let [left, right] = leg_gravity_torques(config, model, targets, phase, tilt);
    let stiffness = config.stiffness.as_array();
    for (side, torques) in [(Side::Left, left), (Side::Right, right)] {
        let ids: [JointId; 6] = crate::joints::leg_joint_ids(side);
        for ((id, torque), k) in ids.into_iter().zip(torques).zip(stiffness) {
            let raw = torque / k;
            if raw.is_finite() {
                targets[id] += math::clamp(raw, -config.max_offset, config.max_offset);
            }
        }
    }
}
