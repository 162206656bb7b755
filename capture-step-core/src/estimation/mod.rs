//! State Estimation (paper, Section 5; the bottom-left block of Fig. 1).
//!
//! Per tick, from the measured joint angles q̂ and the trunk attitude θ̂:
//! 1. sanitise the leg joint angles ([`StateEstimator::update`], policy below);
//! 2. θ̂ = (roll, pitch) from the IMU ([`attitude`]);
//! 3. set the kinematic model in pose and tilt it about the support foot so that the
//!    trunk has the measured roll and pitch ([`kinematics`], Section 5.1);
//! 4. support foot λ from the foot heights with hysteresis ([`support`], Section 5.3);
//! 5. CoM state c = (c_x, ċ_x, c_y, ċ_y) of the hip midpoint (+ offset) in the
//!    footstep frame, with a least-squares differentiator whose history is carried
//!    across support exchanges ([`com`], Section 5.2).
//!
//! # Bad-input policy
//! [`StateEstimator::update`] never panics and every field of [`Estimate`] is finite
//! for any input (NaN, ±inf, 1e30, negative or huge `dt`). Bad data degrades to a
//! defined output and sets a flag in [`Faults`] *for that tick*; the flag
//! clears on the first tick whose data is good again.
//! - **Joint angles** (the twelve leg joints; arms and head are not used): a value that
//!   is non-finite or beyond ±`joint_angle_limit` is replaced by the last good value of
//!   that joint (0 if there never was one) → `JOINT_ANGLE_INVALID`.
//! - **IMU**: see [`attitude`] → `IMU_INVALID`, `IMU_STALE`, `IMU_MISSING`; the attitude
//!   then holds (or coasts on the gyro).
//! - **Tick period**: `dt` that is NaN, `< min_dt` (including 0 and negative) or
//!   `> max_dt` → `TIME_JUMP`: the velocity history is cleared (ċ = 0 until two samples
//!   exist again) and the gyro is not integrated.
//! - A configuration that fails [`EstimationConfig::validate`] still yields finite
//!   (but meaningless) output: every output is finally mapped through `finite_or(·, 0)`.
//!
//! Cost per tick: 14 `sin_cos` (12 for the legs, 2 for the tilt), 1–3 `sqrt`, and with
//! raw IMU data 2 `atan2`.

pub mod attitude;
pub mod com;
pub(crate) mod config;
pub mod kinematics;
pub mod support;

pub use config::{AttitudeConfig, AttitudeSource, EstimationConfig, MAX_VELOCITY_WINDOW};

use crate::config_error::ConfigError;
use crate::faults::Faults;
use crate::joints::{JointArray, Side};
use crate::math;
use crate::types::{ComState, ImuReading};
use attitude::AttitudeEstimator;
use com::{ComVelocityEstimator, FootstepFrame};
use support::SupportDetector;

/// One tick's sensor data.
#[derive(Clone, Copy, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct EstimationInput<'a> {
    /// Measured joint angles q̂, rad (only the legs are used).
    pub joint_angles: &'a JointArray<f32>,
    /// IMU data of this tick.
    pub imu: ImuReading,
    /// Time since the previous tick, s.
    pub dt: f32,
    /// Which joint angles are fresh this tick (`false`: stale, ignored).
    pub joint_valid: &'a JointArray<bool>,
}

/// The output of one tick: the paper's c and λ plus diagnostics. Every field is finite.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Estimate {
    /// CoM state c = (c_x, ċ_x, c_y, ċ_y): m and m/s, footstep frame.
    pub com: ComState,
    /// Support foot; its sign is λ (left −1, right +1).
    pub support: Side,
    /// Whether the support role changed this tick (the footstep frame was relocated).
    pub support_exchanged: bool,
    /// Trunk roll used for the tilt, rad.
    pub trunk_roll: f32,
    /// Trunk pitch used for the tilt, rad.
    pub trunk_pitch: f32,
    /// Swing-foot sole height minus support-foot sole height, m, gravity-aligned
    /// (≥ −hysteresis; negative only while the exchange is locked).
    pub foot_height_difference: f32,
    /// Faults of this tick.
    pub faults: Faults,
}

/// The twelve leg joints, the only ones the estimation uses.
use crate::joints::LEG_JOINTS;

/// The State Estimation module of the Capture Step Framework (paper, Section 5).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct StateEstimator {
    attitude: AttitudeEstimator,
    support: SupportDetector,
    velocity: ComVelocityEstimator,
    /// Last good value of every joint, rad (0 until one arrives).
    last_good_joints: JointArray<f32>,
}

impl StateEstimator {
    /// A fresh estimator with the left foot as initial support. Fails if `cfg` does not
    /// validate.
    pub fn new(cfg: &EstimationConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        Ok(Self::with_support(Side::Left))
    }

    fn with_support(support: Side) -> Self {
        StateEstimator {
            attitude: AttitudeEstimator::new(),
            support: SupportDetector::new(support),
            velocity: ComVelocityEstimator::new(),
            last_good_joints: JointArray::splat(0.0),
        }
    }

    /// Starts over with `support` as the support foot (paper, Section 5.3: "can be
    /// initialized with either the right or the left foot"): forgets the attitude
    /// filter, the velocity history and the last good joint angles.
    pub fn reset(&mut self, support: Side) {
        *self = Self::with_support(support);
    }

    /// The current support foot.
    pub fn support(&self) -> Side {
        self.support.support()
    }

    /// One tick of the State Estimation (paper, Section 5): tilted whole-body pose
    /// reconstruction (5.1), CoM state in the footstep frame (5.2) and support foot
    /// estimation (5.3). See the module docs for the order and the bad-input policy.
    pub fn update(&mut self, cfg: &EstimationConfig, input: &EstimationInput<'_>) -> Estimate {
        let mut faults = Faults::NONE;

        // Tick period.
        let dt = input.dt;
        let dt_valid = dt.is_finite() && dt >= cfg.min_dt && dt <= cfg.max_dt;
        faults.set_if(Faults::TIME_JUMP, !dt_valid);

        // Joint angles: last good value per joint.
        let limit = cfg.joint_angle_limit;
        let mut joints_bad = false;
        let mut joints_stale = false;
        for id in LEG_JOINTS {
            let q = input.joint_angles[id];
            if !input.joint_valid[id] {
                joints_stale = true;
            } else if q.is_finite() && math::abs(q) <= limit {
                self.last_good_joints[id] = q;
            } else {
                joints_bad = true;
            }
        }
        faults.set_if(Faults::JOINT_ANGLE_INVALID, joints_bad);
        faults.set_if(Faults::JOINT_STALE, joints_stale);

        // Attitude θ̂.
        let att = self
            .attitude
            .update(&cfg.attitude, &input.imu, dt_valid.then_some(dt));
        faults.set_if(Faults::IMU_INVALID, att.faults.invalid);
        faults.set_if(Faults::IMU_STALE, att.faults.stale);
        faults.set_if(Faults::IMU_MISSING, att.faults.missing);
        let (roll, pitch) = (
            math::finite_or(att.roll, 0.0),
            math::finite_or(att.pitch, 0.0),
        );

        // Section 5.1: posed model, tilted about the current support foot.
        let model = cfg.kinematic_model();
        let posed = kinematics::pose_model(
            &model,
            &self.last_good_joints,
            (cfg.com_offset_x, cfg.com_offset_y),
        );
        let old_support = self.support.support();
        let tilted = kinematics::tilt_about_support(&posed, roll, pitch, old_support);

        // Section 5.3: support foot.
        let exchanged = self.support.update(
            tilted.foot_height(Side::Left),
            tilted.foot_height(Side::Right),
            cfg.support_hysteresis,
        );
        let support = self.support.support();

        // Section 5.2: footstep frame and CoM state.
        let frame = FootstepFrame::of_foot(&tilted, support);
        if exchanged {
            let old_frame = FootstepFrame::of_foot(&tilted, old_support);
            self.velocity.reexpress(&old_frame, &frame);
        }
        let (cx, cy) = frame.project(tilted.com_reference);
        if !dt_valid {
            self.velocity.clear();
        }
        self.velocity
            .push(cx, cy, if dt_valid { dt } else { 0.0 }, cfg.velocity_window);
        let (vx, vy) = self.velocity.velocity();

        let height_difference = tilted.foot_height(support.other()) - tilted.foot_height(support);
        Estimate {
            com: ComState {
                x: math::finite_or(cx, 0.0),
                vx: math::finite_or(vx, 0.0),
                y: math::finite_or(cy, 0.0),
                vy: math::finite_or(vy, 0.0),
            },
            support,
            support_exchanged: exchanged,
            trunk_roll: roll,
            trunk_pitch: pitch,
            foot_height_difference: math::finite_or(height_difference, 0.0),
            faults,
        }
    }
}

/// The tests' adapter to [`capture_step_testkit::poses`], the independent `f64`
/// construction of robot poses (world scene, analytic leg IK, generic chain FK) that
/// this module's and [`kinematics`]' tests check the core against. That module speaks
/// plain data only, because the core types seen through the testkit are a different
/// copy from this crate's own; the conversions to and from this crate's types live here.
#[cfg(test)]
pub(crate) mod poses {
    pub use capture_step_testkit::poses::*;

    use super::EstimationConfig;
    use crate::joints::{JointArray, LegJoints, Side};

    impl From<Side> for Leg {
        fn from(side: Side) -> Self {
            match side {
                Side::Left => Leg::Left,
                Side::Right => Leg::Right,
            }
        }
    }

    /// The geometry of `cfg`, in `f64`.
    pub fn geometry(cfg: &EstimationConfig) -> Geometry {
        Geometry {
            thigh: cfg.thigh_length as f64,
            shank: cfg.shank_length as f64,
            hip_width: cfg.hip_width as f64,
            hip_offset: cfg.hip_offset_below_trunk as f64,
            foot_height: cfg.foot_height as f64,
            com_offset: (cfg.com_offset_x as f64, cfg.com_offset_y as f64),
        }
    }

    /// The joint angles of `scene` as the robot would report them (f32, rad), each
    /// mapped through `map`; the joints other than the legs' are 0.
    pub fn joint_angles_with(
        scene: &Scene,
        g: &Geometry,
        map: impl Fn(f64) -> f32,
    ) -> JointArray<f32> {
        let mut q = JointArray::splat(0.0f32);
        for side in [Side::Left, Side::Right] {
            let a = scene.leg_angles(g, side.into()).map(&map);
            q.set_leg(
                side,
                LegJoints {
                    hip_yaw: a[0],
                    hip_roll: a[1],
                    hip_pitch: a[2],
                    knee: a[3],
                    ankle_pitch: a[4],
                    ankle_roll: a[5],
                },
            );
        }
        q
    }

    /// [`joint_angles_with`], rounded to the nearest `f32`.
    pub fn joint_angles(scene: &Scene, g: &Geometry) -> JointArray<f32> {
        joint_angles_with(scene, g, |a| a as f32)
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::poses::{self, Scene};
    use super::*;
    use crate::joints::JointId;
    use proptest::prelude::*;

    const ALL_VALID: JointArray<bool> = JointArray::splat(true);
    use test_std::vec::Vec as List;

    fn flat(x: f64, y: f64, z: f64, yaw: f64) -> ([f64; 3], [[f64; 3]; 3]) {
        ([x, y, z], poses::rz(yaw))
    }

    /// A single-support scene: `support` flat on the ground at the origin with `yaw`,
    /// the hip midpoint above it, the other foot lifted by `lift`.
    fn standing_scene(
        support: Side,
        yaw: f64,
        com: (f64, f64, f64),
        tilt: (f64, f64, f64),
        swing: (f64, f64, f64),
        swing_tilt: (f64, f64),
    ) -> Scene {
        let lambda = support.sign() as f64;
        let hip_midpoint = [com.0, lambda * 0.08 + com.1, com.2];
        let sup = flat(0.0, 0.0, 0.0, yaw);
        let swing_rot = poses::mul(
            &poses::rz(yaw),
            &poses::mul(&poses::ry(swing_tilt.1), &poses::rx(swing_tilt.0)),
        );
        let swing_pos = [
            hip_midpoint[0] + swing.0,
            hip_midpoint[1] - lambda * 0.08 + swing.1,
            swing.2,
        ];
        let feet = match support {
            Side::Left => [sup, (swing_pos, swing_rot)],
            Side::Right => [(swing_pos, swing_rot), sup],
        };
        Scene {
            hip_midpoint,
            trunk_roll: tilt.0,
            trunk_pitch: tilt.1,
            trunk_yaw: tilt.2,
            feet,
        }
    }

    #[test]
    fn default_config_validates_and_errors_name_the_parameter() {
        let cfg = EstimationConfig::default();
        assert_eq!(cfg.validate(), Ok(()));
        assert!(StateEstimator::new(&cfg).is_ok());
        let cases: [(EstimationConfig, &str); 6] = [
            (
                EstimationConfig {
                    thigh_length: 0.0,
                    ..cfg
                },
                "estimation.thigh_length",
            ),
            (
                EstimationConfig {
                    shank_length: f32::NAN,
                    ..cfg
                },
                "estimation.shank_length",
            ),
            (
                EstimationConfig {
                    support_hysteresis: -0.001,
                    ..cfg
                },
                "estimation.support_hysteresis",
            ),
            (EstimationConfig { min_dt: 0.2, ..cfg }, "estimation.min_dt"),
            (
                EstimationConfig {
                    velocity_window: 9,
                    ..cfg
                },
                "estimation.velocity_window",
            ),
            (
                EstimationConfig {
                    joint_angle_limit: f32::INFINITY,
                    ..cfg
                },
                "estimation.joint_angle_limit",
            ),
        ];
        for (bad, name) in cases {
            assert_eq!(bad.validate().map_err(|e| e.parameter), Err(name));
            assert!(StateEstimator::new(&bad).is_err());
        }
    }

    #[test]
    fn faults_bit_flags() {
        let mut f = Faults::NONE;
        assert!(f.is_empty());
        f.set_if(Faults::IMU_STALE, true);
        f.set_if(Faults::TIME_JUMP, false);
        assert!(f.contains(Faults::IMU_STALE) && !f.contains(Faults::TIME_JUMP));
        assert_eq!(f.union(Faults::TIME_JUMP).bits(), 0b10100);
    }

    proptest! {
        /// (a) From a constructed pose (world scene → analytic IK → joint angles, plus
        /// the trunk tilt as the IMU attitude), forward kinematics + tilt recover the
        /// support foot and the CoM position of the construction, whichever foot the
        /// estimator was initialised with.
        #[test]
        fn constructed_pose_is_recovered(
            right in any::<bool>(), init_same in any::<bool>(),
            yaw in -0.5f64..0.5, trunk_yaw in -0.3f64..0.3,
            roll in -0.25f64..0.25, pitch in -0.25f64..0.25,
            cx in -0.05f64..0.05, cy in -0.04f64..0.04, height in 0.56f64..0.64,
            sx in -0.12f64..0.12, sy in -0.03f64..0.03, lift in 0.01f64..0.08,
            swing_roll in -0.2f64..0.2, swing_pitch in -0.2f64..0.2,
        ) {
            let support = if right { Side::Right } else { Side::Left };
            let cfg = EstimationConfig::default();
            let g = poses::geometry(&cfg);
            let scene = standing_scene(support, yaw, (cx, cy, height), (roll, pitch, trunk_yaw + yaw), (sx, sy, lift), (swing_roll, swing_pitch));
            let q = poses::joint_angles(&scene, &g);
            let mut est = StateEstimator::new(&cfg).unwrap();
            est.reset(if init_same { support } else { support.other() });
            let out = est.update(&cfg, &EstimationInput { joint_valid: &ALL_VALID,
                joint_angles: &q,
                imu: ImuReading::Attitude { roll: roll as f32, pitch: pitch as f32 },
                dt: 0.01,
            });
            prop_assert!(out.faults.is_empty(), "{:?}", out.faults);
            prop_assert_eq!(out.support, support);
            prop_assert_eq!(out.support_exchanged, !init_same);
            let (ex, ey) = scene.com_in_footstep_frame(&g, support.into());
            prop_assert!((out.com.x as f64 - ex).abs() < 2e-5, "x {} vs {}", out.com.x, ex);
            prop_assert!((out.com.y as f64 - ey).abs() < 2e-5, "y {} vs {}", out.com.y, ey);
            // Foot height difference = the swing sole height of the construction.
            let swing_z = scene.foot(support.other().into()).0[2];
            prop_assert!((out.foot_height_difference as f64 - swing_z).abs() < 2e-5);
        }
    }

    /// Deterministic pseudo-random numbers in [−1, 1).
    struct XorShift(u32);
    impl XorShift {
        fn next_unit(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 17;
            self.0 ^= self.0 << 5;
            (self.0 >> 8) as f64 / (1u32 << 24) as f64 * 2.0 - 1.0
        }
    }

    const DT: f64 = 0.01;

    /// Standing on the left foot, the trunk sways on a sinusoid (position and tilt).
    fn swaying_scene(t: f64) -> Scene {
        let w = 2.0 * core::f64::consts::PI * 1.0;
        let mut s = standing_scene(
            Side::Left,
            0.2,
            (
                0.04 * libm::sin(w * t),
                0.03 * libm::sin(w * t + 0.7),
                0.6 + 0.01 * libm::sin(2.0 * w * t),
            ),
            (
                0.05 * libm::sin(w * t + 0.3),
                0.1 + 0.04 * libm::sin(w * t),
                0.15,
            ),
            (0.05, 0.0, 0.03),
            (0.0, 0.0),
        );
        // Keep the swing foot still in the world (it is relative to the hip above).
        s.feet[1].0 = [0.05, -0.16, 0.03];
        s
    }

    /// Runs the swaying scene; returns per tick (estimated v, true v at the window centre).
    fn run_sway(quantise: bool, attitude_noise: f64) -> List<([f64; 2], [f64; 2])> {
        let cfg = EstimationConfig::default();
        let g = poses::geometry(&cfg);
        let count = 2.0 * core::f64::consts::PI / 4096.0;
        let mut rng = XorShift(0x9e37_79b9);
        let mut est = StateEstimator::new(&cfg).unwrap();
        let mut out = List::new();
        let lag = (cfg.velocity_window as f64 - 1.0) / 2.0 * DT;
        for k in 0..300 {
            let t = k as f64 * DT;
            let scene = swaying_scene(t);
            let q = if quantise {
                poses::joint_angles_with(&scene, &g, |a| (libm::round(a / count) * count) as f32)
            } else {
                poses::joint_angles(&scene, &g)
            };
            let roll = scene.trunk_roll + attitude_noise * rng.next_unit();
            let pitch = scene.trunk_pitch + attitude_noise * rng.next_unit();
            let e = est.update(
                &cfg,
                &EstimationInput {
                    joint_valid: &ALL_VALID,
                    joint_angles: &q,
                    imu: ImuReading::Attitude {
                        roll: roll as f32,
                        pitch: pitch as f32,
                    },
                    dt: DT as f32,
                },
            );
            assert_eq!(e.support, Side::Left);
            assert!(e.faults.is_empty());
            if k >= cfg.velocity_window {
                let h = 1e-6;
                let tc = t - lag;
                let a = swaying_scene(tc - h).com_in_footstep_frame(&g, Side::Left.into());
                let b = swaying_scene(tc + h).com_in_footstep_frame(&g, Side::Left.into());
                let truth = [(b.0 - a.0) / (2.0 * h), (b.1 - a.1) / (2.0 * h)];
                out.push(([e.com.vx as f64, e.com.vy as f64], truth));
            }
        }
        out
    }

    /// (c) Velocity error under encoder quantisation and IMU noise.
    ///
    /// The least-squares slope over N = 5 samples is v̂ = Σ wᵢ pᵢ with
    /// wᵢ = (tᵢ − t̄)/Σ(tⱼ − t̄)², so Σ|wᵢ| = 6/(10·dt) = 60 s⁻¹ and Σwᵢ² = 1/(10·dt²).
    /// Against the true velocity at the window centre (the documented lag of 2 ticks):
    /// - worst case: |v̂ − v| ≤ Σ|wᵢ|·ε + (17/30)·dt²·max|c⃛| with ε the largest position
    ///   error of one sample; an attitude error δ (per axis) and joint errors ≤ q/2 each
    ///   (q = 2π/4096) rotate a lever of at most L (sole to CoM point) and the heading by
    ///   the same angles, so ε ≤ (L + |c|)·(2δ + 6·q/2);
    /// - statistically (independent noise per tick, uniform ±δ, σ = δ/√3, quantisation
    ///   σ = q/√12 on six joints): rms ≤ L·(δ/√3 + √6·q/√12)/(√10·dt) + the cubic term.
    ///
    /// For 0.5° noise this gives 1.35 m/s worst case and 0.16 m/s rms (measured: 0.26 and
    /// 0.10 m/s; quantisation alone: bounds 0.28 / 0.030, measured 0.031 / 0.009): numerical
    /// differentiation of 100 Hz data is noisy, as the paper says (Section 5.4), which is
    /// why the footstep controller smooths c with its predictive filter (Section 6.3).
    #[test]
    fn velocity_error_is_bounded_under_quantisation_and_imu_noise() {
        let cfg = EstimationConfig::default();
        let lever = (cfg.foot_height + cfg.thigh_length + cfg.shank_length + cfg.hip_width / 2.0)
            as f64
            + (cfg.com_offset_x as f64).abs();
        let horizontal = 0.2;
        let q = 2.0 * core::f64::consts::PI / 4096.0;
        let sum_abs_w = 6.0 / (10.0 * DT);
        let rms_gain = 1.0 / (libm::sqrt(10.0) * DT);
        // |c⃛| ≤ A·ω³ + lever·(tilt rate)³-ish terms; generous: 0.1·(2π)³ + 0.6·(4π)³·0.01.
        let w = 2.0 * core::f64::consts::PI;
        let cubic = 17.0 / 30.0 * DT * DT * (0.1 * w * w * w + 0.6 * 0.1 * w * w * w);
        for (delta, label) in [
            (0.0, "quantisation only"),
            (0.5f64.to_radians(), "quantisation + 0.5° IMU noise"),
        ] {
            let samples = run_sway(true, delta);
            let eps = (lever + horizontal) * (2.0 * delta + 6.0 * q / 2.0);
            let worst_bound = sum_abs_w * eps + cubic;
            let rms_bound = lever
                * (delta / libm::sqrt(3.0) + libm::sqrt(6.0) * q / libm::sqrt(12.0))
                * rms_gain
                + cubic;
            let mut worst = 0.0f64;
            let mut sq = 0.0;
            for (est, truth) in &samples {
                for a in 0..2 {
                    let e = est[a] - truth[a];
                    worst = worst.max(e.abs());
                    sq += e * e;
                }
            }
            let rms = libm::sqrt(sq / (2.0 * samples.len() as f64));
            test_std::println!(
                "{label}: worst {worst:.4} (bound {worst_bound:.4}) rms {rms:.4} (bound {rms_bound:.4}) m/s"
            );
            assert!(
                worst <= worst_bound,
                "{label}: worst {worst} > {worst_bound}"
            );
            assert!(rms <= rms_bound, "{label}: rms {rms} > {rms_bound}");
        }
        // Without quantisation and noise the estimate is essentially exact.
        let exact = run_sway(false, 0.0);
        let worst = exact
            .iter()
            .flat_map(|(e, t)| [(e[0] - t[0]).abs(), (e[1] - t[1]).abs()])
            .fold(0.0, f64::max);
        assert!(worst <= cubic + 2e-3, "noise-free worst {worst}");
    }

    const STEP_TIME: f64 = 0.5;

    fn smoothstep(s: f64) -> f64 {
        let s = s.clamp(0.0, 1.0);
        s * s * (3.0 - 2.0 * s)
    }

    /// Footstep k: side (left for even k), position and yaw (world). A slow left turn
    /// plus alternating toe-out, so consecutive footstep frames differ in yaw.
    fn footstep(k: i64) -> (Side, [f64; 3], f64) {
        let side = if k.rem_euclid(2) == 0 {
            Side::Left
        } else {
            Side::Right
        };
        let heading = 0.04 * k as f64;
        let along = 0.1 * k as f64;
        let lateral = -(side.sign() as f64) * 0.09;
        let (s, c) = (libm::sin(heading), libm::cos(heading));
        let pos = [c * along - s * lateral, s * along + c * lateral, 0.0];
        let toe_out = -(side.sign() as f64) * 0.08;
        (side, pos, heading + toe_out)
    }

    /// A walking scene: during step k, footstep k supports and the other foot swings
    /// from footstep k−1 to k+1 (lift 4 cm); no double support.
    fn walking_scene(t: f64) -> (Scene, Side) {
        let k = libm::floor(t / STEP_TIME) as i64;
        let s = t / STEP_TIME - k as f64;
        let (support, sup_pos, sup_yaw) = footstep(k);
        let (_, from, from_yaw) = footstep(k - 1);
        let (_, to, to_yaw) = footstep(k + 1);
        let m = smoothstep(s);
        let swing_pos = [
            from[0] + (to[0] - from[0]) * m,
            from[1] + (to[1] - from[1]) * m,
            0.04 * libm::sin(core::f64::consts::PI * s),
        ];
        let swing = (swing_pos, poses::rz(from_yaw + (to_yaw - from_yaw) * m));
        let sup = (sup_pos, poses::rz(sup_yaw));
        let heading = 0.04 * (t / STEP_TIME - 0.5);
        let along = 0.2 * t - 0.05;
        let sway = 0.03 * libm::sin(core::f64::consts::PI * t / STEP_TIME);
        let (sh, ch) = (libm::sin(heading), libm::cos(heading));
        let hip_midpoint = [ch * along - sh * sway, sh * along + ch * sway, 0.6];
        let feet = match support {
            Side::Left => [sup, swing],
            Side::Right => [swing, sup],
        };
        let w = core::f64::consts::PI / STEP_TIME;
        let scene = Scene {
            hip_midpoint,
            trunk_roll: 0.03 * libm::sin(w * t),
            trunk_pitch: 0.08 + 0.02 * libm::sin(2.0 * w * t),
            trunk_yaw: heading,
            feet,
        };
        (scene, support)
    }

    /// (b, d) Walking with turning footsteps: exactly one exchange per step, each within
    /// two ticks of touchdown, and no velocity spike: the velocity matches the true one
    /// (in the frame of the reported support foot, at the window centre) on every tick,
    /// exchange ticks included, although the CoM position jumps by ~0.2 m.
    #[test]
    fn no_velocity_spike_across_support_exchanges() {
        let cfg = EstimationConfig::default();
        let g = poses::geometry(&cfg);
        let mut est = StateEstimator::new(&cfg).unwrap();
        est.reset(Side::Left);
        let lag = (cfg.velocity_window as f64 - 1.0) / 2.0 * DT;
        let ticks = 400;
        let mut exchanges = 0;
        let mut previous: Option<Estimate> = None;
        let mut worst = 0.0f64;
        let mut worst_at_exchange = 0.0f64;
        for k in 1..=ticks {
            let t = k as f64 * DT + 1e-9;
            let (scene, world_support) = walking_scene(t);
            let q = poses::joint_angles(&scene, &g);
            let e = est.update(
                &cfg,
                &EstimationInput {
                    joint_valid: &ALL_VALID,
                    joint_angles: &q,
                    imu: ImuReading::Attitude {
                        roll: scene.trunk_roll as f32,
                        pitch: scene.trunk_pitch as f32,
                    },
                    dt: DT as f32,
                },
            );
            assert!(e.faults.is_empty());
            let phase = t / STEP_TIME - libm::floor(t / STEP_TIME);
            if e.support != world_support {
                assert!(phase < 2.5 * DT / STEP_TIME, "late exchange at t={t}");
            }
            if e.support_exchanged {
                exchanges += 1;
                let p = previous.unwrap();
                let jump = libm::hypot((e.com.x - p.com.x) as f64, (e.com.y - p.com.y) as f64);
                assert!(jump > 0.1, "position jumps with the frame: {jump}");
            }
            if k > cfg.velocity_window {
                let h = 1e-6;
                let tc = t - lag;
                let s = e.support;
                let a = walking_scene(tc - h).0;
                let b = walking_scene(tc + h).0;
                // True velocity of the CoM point in the (world-fixed) frame of the
                // current support foot.
                let cur = scene.foot(s.into());
                let (fa, fb) = (
                    Scene {
                        feet: [cur, cur],
                        ..a
                    },
                    Scene {
                        feet: [cur, cur],
                        ..b
                    },
                );
                let pa = fa.com_in_footstep_frame(&g, s.into());
                let pb = fb.com_in_footstep_frame(&g, s.into());
                let truth = [(pb.0 - pa.0) / (2.0 * h), (pb.1 - pa.1) / (2.0 * h)];
                let err = (e.com.vx as f64 - truth[0])
                    .abs()
                    .max((e.com.vy as f64 - truth[1]).abs());
                worst = worst.max(err);
                if e.support_exchanged {
                    worst_at_exchange = worst_at_exchange.max(err);
                }
            }
            previous = Some(e);
        }
        let steps = (ticks as f64 * DT / STEP_TIME) as i32;
        assert!(
            (exchanges - steps).abs() <= 1,
            "{exchanges} exchanges for {steps} steps"
        );
        test_std::println!(
            "walking: worst velocity error {worst:.5} m/s, at exchanges {worst_at_exchange:.5} m/s"
        );
        // The lag-compensated LS slope of a smooth motion: only the cubic term and the
        // brief motion of the just-lifted foot (≤ 2 ticks after touchdown) remain.
        assert!(worst < 0.02, "worst velocity error {worst}");
        assert!(worst_at_exchange < 0.02);
    }

    fn nominal_input_scene() -> (EstimationConfig, JointArray<f32>, ImuReading) {
        let cfg = EstimationConfig::default();
        let g = poses::geometry(&cfg);
        let scene = standing_scene(
            Side::Left,
            0.1,
            (0.02, 0.01, 0.6),
            (0.05, 0.1, 0.0),
            (0.0, 0.0, 0.03),
            (0.0, 0.0),
        );
        (
            cfg,
            poses::joint_angles(&scene, &g),
            ImuReading::Attitude {
                roll: 0.05,
                pitch: 0.1,
            },
        )
    }

    fn assert_finite(e: &Estimate) {
        for v in [
            e.com.x,
            e.com.vx,
            e.com.y,
            e.com.vy,
            e.trunk_roll,
            e.trunk_pitch,
            e.foot_height_difference,
        ] {
            assert!(v.is_finite(), "{e:?}");
        }
    }

    /// Alternates the roll by one ulp so a perfect simulated IMU is not "stale".
    fn wiggle(imu: ImuReading, k: u32) -> ImuReading {
        match imu {
            ImuReading::Attitude { roll, pitch } => ImuReading::Attitude {
                roll: if k & 1 == 0 {
                    roll
                } else {
                    f32::from_bits(roll.to_bits() + 1)
                },
                pitch,
            },
            other => other,
        }
    }

    /// (e) Every bad-input item raises its flag, never panics or yields NaN, and the
    /// estimate recovers when the data is good again.
    #[test]
    fn bad_inputs_are_flagged_and_recovered_from() {
        let (cfg, good_q, good_imu) = nominal_input_scene();
        let mut est = StateEstimator::new(&cfg).unwrap();
        let mut tick = 0u32;
        let mut run = |est: &mut StateEstimator, q: &JointArray<f32>, imu: ImuReading, dt: f32| {
            tick += 1;
            let e = est.update(
                &cfg,
                &EstimationInput {
                    joint_valid: &ALL_VALID,
                    joint_angles: q,
                    imu: wiggle(imu, tick),
                    dt,
                },
            );
            assert_finite(&e);
            e
        };
        let mut nominal = run(&mut est, &good_q, good_imu, 0.01);
        for _ in 0..10 {
            nominal = run(&mut est, &good_q, good_imu, 0.01);
        }
        assert!(nominal.faults.is_empty());
        let close = |a: &Estimate, b: &Estimate| {
            (a.com.x - b.com.x).abs() < 1e-4
                && (a.com.y - b.com.y).abs() < 1e-4
                && a.com.vx.abs() < 0.05
                && a.com.vy.abs() < 0.05
        };

        // Joint angles: NaN, ±inf, 1e30, out of range → last good value.
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 1e30, 3.3, -4.0] {
            let mut q = good_q;
            q[JointId::LeftKnee] = bad;
            q[JointId::RightHipRoll] = bad;
            let e = run(&mut est, &q, good_imu, 0.01);
            assert!(e.faults.contains(Faults::JOINT_ANGLE_INVALID));
            assert!(close(&e, &nominal), "{e:?}");
        }
        let e = run(&mut est, &good_q, good_imu, 0.01);
        assert!(e.faults.is_empty());

        // Arm/head joints are not used and not checked.
        let mut q = good_q;
        q[JointId::HeadYaw] = f32::NAN;
        assert!(run(&mut est, &q, good_imu, 0.01).faults.is_empty());

        // Missing IMU: holds the attitude.
        for _ in 0..5 {
            let e = run(&mut est, &good_q, ImuReading::Missing, 0.01);
            assert!(e.faults.contains(Faults::IMU_MISSING));
            assert!(close(&e, &nominal));
        }
        assert!(run(&mut est, &good_q, good_imu, 0.01).faults.is_empty());

        // Invalid IMU: holds.
        for imu in [
            ImuReading::Attitude {
                roll: f32::NAN,
                pitch: 0.0,
            },
            ImuReading::Attitude {
                roll: 0.0,
                pitch: 1e30,
            },
        ] {
            let e = run(&mut est, &good_q, imu, 0.01);
            assert!(e.faults.contains(Faults::IMU_INVALID));
            assert!(close(&e, &nominal));
        }
        assert!(run(&mut est, &good_q, good_imu, 0.01).faults.is_empty());

        // Stuck IMU: the bit-identical reading for more than stale_tick_limit ticks.
        let limit = cfg.attitude.stale_tick_limit;
        let distinct = ImuReading::Attitude {
            roll: 0.0499999,
            pitch: 0.1,
        };
        assert!(
            est.update(
                &cfg,
                &EstimationInput {
                    joint_valid: &ALL_VALID,
                    joint_angles: &good_q,
                    imu: distinct,
                    dt: 0.01
                }
            )
            .faults
            .is_empty()
        );
        let mut flagged = false;
        for k in 1..=limit + 5 {
            let e = est.update(
                &cfg,
                &EstimationInput {
                    joint_valid: &ALL_VALID,
                    joint_angles: &good_q,
                    imu: good_imu,
                    dt: 0.01,
                },
            );
            assert_finite(&e);
            assert_eq!(e.faults.contains(Faults::IMU_STALE), k > limit, "tick {k}");
            flagged |= e.faults.contains(Faults::IMU_STALE);
        }
        assert!(flagged);
        let moved = ImuReading::Attitude {
            roll: 0.0500001,
            pitch: 0.1,
        };
        assert!(
            est.update(
                &cfg,
                &EstimationInput {
                    joint_valid: &ALL_VALID,
                    joint_angles: &good_q,
                    imu: moved,
                    dt: 0.01
                }
            )
            .faults
            .is_empty()
        );

        // Tick period: NaN, ±inf, 0, negative, huge → TIME_JUMP, history reset.
        for dt in [
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            0.0,
            -0.01,
            5.0,
            1e30,
        ] {
            let e = run(&mut est, &good_q, good_imu, dt);
            assert!(e.faults.contains(Faults::TIME_JUMP), "dt {dt}");
            assert_eq!((e.com.vx, e.com.vy), (0.0, 0.0));
            assert!(close(&e, &nominal));
        }
        let e = run(&mut est, &good_q, good_imu, 0.01);
        assert!(e.faults.is_empty() && close(&e, &nominal));

        // A CoM moving at constant speed after a time jump: the velocity is right
        // again as soon as two samples exist (no huge derivative from the jump).
        let g = poses::geometry(&cfg);
        let mut est = StateEstimator::new(&cfg).unwrap();
        for k in 0..20 {
            let t = k as f64 * 0.01;
            let scene = standing_scene(
                Side::Left,
                0.0,
                (0.1 * t, 0.0, 0.6),
                (0.0, 0.0, 0.0),
                (0.0, 0.0, 0.03),
                (0.0, 0.0),
            );
            let q = poses::joint_angles(&scene, &g);
            let dt = if k == 10 { 0.5 } else { 0.01 };
            let e = est.update(
                &cfg,
                &EstimationInput {
                    joint_valid: &ALL_VALID,
                    joint_angles: &q,
                    imu: ImuReading::Attitude {
                        roll: 0.0,
                        pitch: k as f32 * 1e-7,
                    },
                    dt,
                },
            );
            if k == 10 {
                assert!(e.faults.contains(Faults::TIME_JUMP));
            }
            if k > 11 || (2..10).contains(&k) {
                assert!(
                    (e.com.vx - 0.1).abs() < 2e-3 && e.com.vy.abs() < 2e-3,
                    "k={k}: {:?}",
                    e.com
                );
            }
        }
    }

    #[test]
    fn invalid_configuration_still_gives_finite_output() {
        let (cfg, q, imu) = nominal_input_scene();
        let mut est = StateEstimator::new(&cfg).unwrap();
        let bad = EstimationConfig {
            thigh_length: f32::NAN,
            support_hysteresis: f32::NAN,
            min_dt: f32::NAN,
            velocity_window: 0,
            ..cfg
        };
        for _ in 0..5 {
            assert_finite(&est.update(
                &bad,
                &EstimationInput {
                    joint_valid: &ALL_VALID,
                    joint_angles: &q,
                    imu,
                    dt: 0.01,
                },
            ));
        }
    }

    /// The raw-IMU path end to end: a trunk at a fixed tilt, reported by accelerometer,
    /// gives the same CoM as the reported attitude once the filter has converged.
    #[test]
    fn raw_imu_path_matches_the_attitude_path() {
        let (mut cfg, q, _) = nominal_input_scene();
        let mut reference = StateEstimator::new(&cfg).unwrap();
        let want = reference.update(
            &cfg,
            &EstimationInput {
                joint_valid: &ALL_VALID,
                joint_angles: &q,
                imu: ImuReading::Attitude {
                    roll: 0.05,
                    pitch: 0.1,
                },
                dt: 0.01,
            },
        );
        cfg.attitude.source = AttitudeSource::GyroAccelerometerFilter;
        let up = kinematics::tilt_rotation(0.05, 0.1).transpose()
            * nalgebra::Vector3::new(0.0, 0.0, attitude::STANDARD_GRAVITY);
        let mut est = StateEstimator::new(&cfg).unwrap();
        let mut e = want;
        for k in 0..50u32 {
            let gyro = [if k & 1 == 0 { 0.0 } else { 1e-6 }, 0.0, 0.0];
            e = est.update(
                &cfg,
                &EstimationInput {
                    joint_valid: &ALL_VALID,
                    joint_angles: &q,
                    imu: ImuReading::Raw {
                        gyro,
                        accel: [up.x, up.y, up.z],
                    },
                    dt: 0.01,
                },
            );
            assert!(e.faults.is_empty());
        }
        assert!((e.trunk_roll - 0.05).abs() < 1e-4 && (e.trunk_pitch - 0.1).abs() < 1e-4);
        assert!((e.com.x - want.com.x).abs() < 1e-4 && (e.com.y - want.com.y).abs() < 1e-4);
    }
}
