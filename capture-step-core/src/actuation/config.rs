//! The actuator model's configuration (a leaf: the crate's `Config` imports it without
//! the model's code).

use crate::config_error::{ConfigError, check};
use crate::math::PI;

/// A point in the trunk frame, m (x forward, y left, z up).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Position {
    /// Forward, m.
    pub x: f32,
    /// Left, m.
    pub y: f32,
    /// Up, m.
    pub z: f32,
}

/// The lumped-mass model of the robot (kg, and m in the trunk frame).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct LumpedMassModel {
    /// Trunk, arms and head, kg.
    pub upper_body_mass: f32,
    /// The upper body's centre of mass relative to the hip midpoint, trunk frame, m
    /// (x forward, y left, z up).
    pub upper_body_com: Position,
    /// Per leg: the masses at the hip joint (hip yaw and roll servos and brackets), kg.
    pub hip_mass: f32,
    /// Per leg: the thigh, at the midpoint of hip and knee, kg.
    pub thigh_mass: f32,
    /// Per leg: the shank, at the midpoint of knee and ankle, kg.
    pub shank_mass: f32,
    /// Per leg: the ankle block and the foot, at the sole centre, kg.
    pub foot_mass: f32,
    /// Half the sole's length (foot frame x), m: the centre of pressure stays within.
    pub sole_half_length: f32,
    /// Half the sole's width (foot frame y), m.
    pub sole_half_width: f32,
}

impl Default for LumpedMassModel {
    /// The reference robot's 17.5 kg (reference-robot.md), split as the simulator's
    /// NimbRo-OP2-class model splits it.
    fn default() -> Self {
        LumpedMassModel {
            upper_body_mass: 9.5,
            upper_body_com: Position {
                x: 0.0,
                y: 0.0,
                z: 0.19,
            },
            hip_mass: 0.85,
            thigh_mass: 1.3,
            shank_mass: 1.0,
            foot_mass: 0.85,
            sole_half_length: 0.15,
            sole_half_width: 0.085,
        }
    }
}

impl LumpedMassModel {
    /// One leg's mass, kg.
    pub fn leg_mass(&self) -> f32 {
        self.hip_mass + self.thigh_mass + self.shank_mass + self.foot_mass
    }

    /// The whole robot's mass, kg.
    pub fn total_mass(&self) -> f32 {
        self.upper_body_mass + 2.0 * self.leg_mass()
    }
}

/// The position-servo stiffness of each leg joint, N·m/rad (both legs alike).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct LegStiffness {
    /// Hip yaw, N·m/rad.
    pub hip_yaw: f32,
    /// Hip roll, N·m/rad.
    pub hip_roll: f32,
    /// Hip pitch, N·m/rad.
    pub hip_pitch: f32,
    /// Knee, N·m/rad.
    pub knee: f32,
    /// Ankle pitch, N·m/rad.
    pub ankle_pitch: f32,
    /// Ankle roll, N·m/rad.
    pub ankle_roll: f32,
}

impl Default for LegStiffness {
    /// MX-106 at P = 32, 12 V (servo-model.md: 44.8 N·m/rad per servo), two servos on
    /// every leg joint but hip yaw.
    fn default() -> Self {
        LegStiffness {
            hip_yaw: 44.8,
            hip_roll: 89.6,
            hip_pitch: 89.6,
            knee: 89.6,
            ankle_pitch: 89.6,
            ankle_roll: 89.6,
        }
    }
}

impl LegStiffness {
    /// The stiffnesses in the order of [`crate::joints::LegJoints`]' fields (hip yaw, hip roll, hip
    /// pitch, knee, ankle pitch, ankle roll).
    pub fn as_array(&self) -> [f32; 6] {
        [
            self.hip_yaw,
            self.hip_roll,
            self.hip_pitch,
            self.knee,
            self.ankle_pitch,
            self.ankle_roll,
        ]
    }
}

/// Configuration of the actuator model.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct ActuationConfig {
    /// Add the gravity compensation to the leg joints' goals (`false`: the targets are
    /// the motion generator's joint angles as they are).
    pub gravity_compensation: bool,
    /// The lumped-mass model.
    pub mass: LumpedMassModel,
    /// The servos' stiffness.
    pub stiffness: LegStiffness,
    /// Motion-phase span over which the body's weight moves from one leg to the other,
    /// centred on each expected support exchange, rad.
    pub weight_transfer_phase: f32,
    /// Largest goal offset per joint, rad.
    pub max_offset: f32,
    /// How much of the measured trunk tilt sets the direction of gravity, in [0, 1]:
    /// 0 takes gravity along the support foot's normal in the commanded pose (pure
    /// feedforward), 1 takes it from the estimated trunk roll and pitch, so a robot
    /// leaning on its ankle gets the torque that holds the lean (the paper's "stiff
    /// ankle", made of a compliant servo and this model).
    pub tilt_feedback: f32,
}

impl Default for ActuationConfig {
    fn default() -> Self {
        ActuationConfig {
            gravity_compensation: false,
            mass: LumpedMassModel::default(),
            stiffness: LegStiffness::default(),
            weight_transfer_phase: 0.6,
            max_offset: 0.25,
            tilt_feedback: 0.0,
        }
    }
}

impl ActuationConfig {
    /// Checks every parameter; the error names the first offending one.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let m = &self.mass;
        check::range(
            "actuation.mass.upper_body_mass",
            m.upper_body_mass,
            0.1,
            500.0,
        )?;
        for (name, v) in [
            ("actuation.mass.upper_body_com.x", m.upper_body_com.x),
            ("actuation.mass.upper_body_com.y", m.upper_body_com.y),
            ("actuation.mass.upper_body_com.z", m.upper_body_com.z),
        ] {
            check::range(name, v, -2.0, 2.0)?;
        }
        for (name, v) in [
            ("actuation.mass.hip_mass", m.hip_mass),
            ("actuation.mass.thigh_mass", m.thigh_mass),
            ("actuation.mass.shank_mass", m.shank_mass),
            ("actuation.mass.foot_mass", m.foot_mass),
        ] {
            check::range(name, v, 0.0, 100.0)?;
        }
        check::range(
            "actuation.mass.sole_half_length",
            m.sole_half_length,
            0.005,
            0.5,
        )?;
        check::range(
            "actuation.mass.sole_half_width",
            m.sole_half_width,
            0.005,
            0.5,
        )?;
        let k = &self.stiffness;
        for (name, v) in [
            ("actuation.stiffness.hip_yaw", k.hip_yaw),
            ("actuation.stiffness.hip_roll", k.hip_roll),
            ("actuation.stiffness.hip_pitch", k.hip_pitch),
            ("actuation.stiffness.knee", k.knee),
            ("actuation.stiffness.ankle_pitch", k.ankle_pitch),
            ("actuation.stiffness.ankle_roll", k.ankle_roll),
        ] {
            check::range(name, v, 0.1, 10_000.0)?;
        }
        check::range(
            "actuation.weight_transfer_phase",
            self.weight_transfer_phase,
            0.01,
            PI,
        )?;
        check::range("actuation.max_offset", self.max_offset, 0.0, 1.0)?;
        check::range("actuation.tilt_feedback", self.tilt_feedback, 0.0, 1.0)?;
        Ok(())
    }
}
