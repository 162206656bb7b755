//! Trunk attitude θ̂ = (θ̂_roll, θ̂_pitch) from the IMU (paper, Section 5: "the angle θ̂
//! of the trunk as reported by the IMU").
//!
//! Two sources, chosen by [`AttitudeConfig::source`]:
//! - [`ImuReading::Attitude`]: the IMU reports roll and pitch itself (the paper's case);
//! - [`ImuReading::Raw`]: gyro and accelerometer, fused here by a deterministic Mahony
//!   filter (explicit complementary filter on the gravity direction, Mahony et al. 2008)
//!   with proportional and integral (gyro-bias) gains. The [`Controller`] runs it on
//!   `filter_*` standing and on those gains scaled by `stepping_*_gain_scale` while the
//!   gait steps ([`AttitudeConfig::while_stepping`]): walking, and under a push, the
//!   accelerometer measures the CoM's acceleration besides gravity (a 4.6 m/s² lateral
//!   reading during a simulated push is an apparent roll of 0.47 rad), and k_P sets how
//!   far the estimate follows it.
//!
//! [`Controller`]: crate::Controller
//!
//! # Angle convention
//! Z-Y-X Euler angles of the trunk in a gravity-aligned frame: trunk orientation
//! `R = Rz(yaw)·Ry(pitch)·Rx(roll)`; positive roll = right side down, positive pitch =
//! forward (nose down). At rest an accelerometer reads the specific force
//! `a = g·Rᵀ·e_z = g·(−sin θ_p, sin θ_r cos θ_p, cos θ_r cos θ_p)` (trunk frame).
//!
//! # Bad-data policy (never panics, outputs always finite)
//! - A reading whose kind does not match the configured source, a non-finite value,
//!   |roll| > π, |pitch| > π/2, a gyro component beyond `gyro_rate_limit`, or an
//!   accelerometer norm outside `[accel_norm_min_g, accel_norm_max_g]·g` is rejected
//!   and flags *invalid*. With a bad accelerometer and a good gyro the filter coasts on
//!   the gyro; with a bad gyro and a good accelerometer it only corrects; otherwise (and
//!   for a bad attitude reading) it holds the last estimate.
//! - [`ImuReading::Missing`] flags *missing* and holds.
//! - The bit-identical reading received on more than `stale_tick_limit` consecutive
//!   ticks flags *stale* and is not used (hold: a frozen gyro must not be integrated).
//! - Without a usable tick period (`dt` rejected by the estimator), the gyro is not
//!   integrated and a good accelerometer re-initialises the filter.
//! - Until the first good accelerometer sample the filter holds the upright attitude.
//!
//! Every flag clears on the first tick whose data is good again.
//!
//! # Geometry types
//! The filter state (the up direction and the gyro bias) is nalgebra's `Vector3<f32>`.
//! It stays a gravity direction, not a `UnitQuaternion`: roll and pitch are all this
//! estimator reports (the yaw is unobservable from an accelerometer and never used), and
//! a quaternion filter would add a fourth component, its own normalisation and the
//! conversion back to angles on every tick of a Cortex-M4F. Normalisation multiplies by
//! the reciprocal of the norm (see `normalised`), not nalgebra's per-component division;
//! nalgebra's `norm` is libm's `sqrtf` of the squared norm (feature `libm-force`), as
//! [`math::sqrt`] is.

use super::config::{AttitudeConfig, AttitudeSource};
use crate::math;
use crate::types::ImuReading;
use nalgebra::Vector3;

/// Standard gravity, m/s², the unit of the accelerometer plausibility band.
pub const STANDARD_GRAVITY: f32 = 9.806_65;

/// Which faults the IMU showed this tick.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub(crate) struct AttitudeFaults {
    /// The reading (or part of it) was rejected.
    pub(crate) invalid: bool,
    /// The reading repeated bit-identically for too long.
    pub(crate) stale: bool,
    /// No reading.
    pub(crate) missing: bool,
}

/// Attitude output of one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub(crate) struct AttitudeEstimate {
    /// Trunk roll, rad (always finite).
    pub(crate) roll: f32,
    /// Trunk pitch, rad (always finite).
    pub(crate) pitch: f32,
    /// Faults of this tick.
    pub(crate) faults: AttitudeFaults,
}

/// The attitude estimator: pass-through of a reported attitude or the Mahony filter.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub(crate) struct AttitudeEstimator {
    /// Estimated "up" direction (−gravity), unit, trunk frame: the filter state.
    #[cfg_attr(feature = "defmt", defmt(Debug2Format))]
    up_in_trunk: Vector3<f32>,
    /// Estimated gyro bias, rad/s, trunk frame.
    #[cfg_attr(feature = "defmt", defmt(Debug2Format))]
    gyro_bias: Vector3<f32>,
    /// Whether the filter has seen a good accelerometer sample.
    filter_initialised: bool,
    /// Last output roll, rad.
    roll: f32,
    /// Last output pitch, rad.
    pitch: f32,
    /// Bit pattern of the previous reading (kind tag + six words) for the stale check.
    previous_reading: Option<[u32; 7]>,
    /// Consecutive ticks with that exact reading.
    identical_ticks: u32,
}

impl Default for AttitudeEstimator {
    fn default() -> Self {
        Self::new()
    }
}

fn reading_bits(reading: &ImuReading) -> Option<[u32; 7]> {
    match *reading {
        ImuReading::Attitude { roll, pitch } => {
            Some([1, roll.to_bits(), pitch.to_bits(), 0, 0, 0, 0])
        }
        ImuReading::Raw {
            gyro: [gx, gy, gz],
            accel: [ax, ay, az],
        } => Some([
            2,
            gx.to_bits(),
            gy.to_bits(),
            gz.to_bits(),
            ax.to_bits(),
            ay.to_bits(),
            az.to_bits(),
        ]),
        ImuReading::Missing => None,
    }
}

/// Roll and pitch of the trunk from the up direction in the trunk frame.
fn angles_from_up(up: Vector3<f32>) -> (f32, f32) {
    let roll = math::atan2(up.y, up.z);
    let pitch = math::atan2(-up.x, math::sqrt(up.y * up.y + up.z * up.z));
    (math::finite_or(roll, 0.0), math::finite_or(pitch, 0.0))
}

/// Normalised `v`, or `None` if its norm is not a usable positive finite number.
///
/// Not nalgebra's `try_normalize`: that divides each component by the norm, this
/// multiplies by its reciprocal (one division instead of three, and the rounding the
/// golden trace was recorded with).
fn normalised(v: Vector3<f32>) -> Option<(Vector3<f32>, f32)> {
    let n = v.norm();
    if n.is_finite() && n > 1e-6 {
        Some((v * (1.0 / n), n))
    } else {
        None
    }
}

/// Whether every component of `v` is finite.
fn all_finite(v: &Vector3<f32>) -> bool {
    v.iter().all(|c| c.is_finite())
}

fn clamp_vec(v: Vector3<f32>, limit: f32) -> Vector3<f32> {
    v.map(|c| math::clamp(c, -limit, limit))
}

impl AttitudeEstimator {
    /// Upright, uninitialised filter.
    pub const fn new() -> Self {
        AttitudeEstimator {
            up_in_trunk: Vector3::new(0.0, 0.0, 1.0),
            gyro_bias: Vector3::new(0.0, 0.0, 0.0),
            filter_initialised: false,
            roll: 0.0,
            pitch: 0.0,
            previous_reading: None,
            identical_ticks: 0,
        }
    }

    /// Current estimate (roll, pitch), rad.
    #[cfg(test)]
    pub(crate) fn angles(&self) -> (f32, f32) {
        (self.roll, self.pitch)
    }

    /// Current gyro-bias estimate, rad/s, trunk frame.
    #[cfg(test)]
    pub(crate) fn gyro_bias(&self) -> Vector3<f32> {
        self.gyro_bias
    }

    /// One tick: the trunk attitude θ̂ of the paper (Section 5) from this tick's
    /// reading. `dt` is the tick period in s, or `None` if the estimator rejected it
    /// (see the module docs for the bad-data policy).
    pub(crate) fn update(
        &mut self,
        cfg: &AttitudeConfig,
        reading: &ImuReading,
        dt: Option<f32>,
    ) -> AttitudeEstimate {
        let mut faults = AttitudeFaults::default();

        // Stale detector: bit-identical consecutive readings.
        let bits = reading_bits(reading);
        match bits {
            Some(b) if self.previous_reading == Some(b) => {
                self.identical_ticks = self.identical_ticks.saturating_add(1);
            }
            _ => self.identical_ticks = 1,
        }
        self.previous_reading = bits;
        if bits.is_some() && cfg.stale_tick_limit > 0 && self.identical_ticks > cfg.stale_tick_limit
        {
            faults.stale = true;
        }

        match (*reading, cfg.source) {
            (ImuReading::Missing, _) => faults.missing = true,
            (ImuReading::Attitude { roll, pitch }, AttitudeSource::ImuAttitude) => {
                let plausible = roll.is_finite()
                    && pitch.is_finite()
                    && math::abs(roll) <= math::PI
                    && math::abs(pitch) <= 0.5 * math::PI;
                if !plausible {
                    faults.invalid = true;
                } else if !faults.stale {
                    self.roll = roll;
                    self.pitch = pitch;
                }
            }
            (ImuReading::Raw { gyro, accel }, AttitudeSource::GyroAccelerometerFilter) => {
                let (invalid, ok) = self.filter_step(cfg, gyro, accel, dt, faults.stale);
                faults.invalid = invalid;
                if ok {
                    let (r, p) = angles_from_up(self.up_in_trunk);
                    self.roll = r;
                    self.pitch = p;
                }
            }
            // A reading of the kind the configuration does not expect.
            _ => faults.invalid = true,
        }
        AttitudeEstimate {
            roll: self.roll,
            pitch: self.pitch,
            faults,
        }
    }

    /// The Mahony filter step. Returns (some part rejected, state changed).
    fn filter_step(
        &mut self,
        cfg: &AttitudeConfig,
        gyro: [f32; 3],
        accel: [f32; 3],
        dt: Option<f32>,
        stale: bool,
    ) -> (bool, bool) {
        let gyro = Vector3::from(gyro);
        let accel = Vector3::from(accel);
        let lim = cfg.gyro_rate_limit;
        let gyro_ok = all_finite(&gyro) && gyro.iter().all(|&c| math::abs(c) <= lim);
        let accel_dir = if all_finite(&accel) {
            normalised(accel).and_then(|(dir, n)| {
                let g = n / STANDARD_GRAVITY;
                (g >= cfg.accel_norm_min_g && g <= cfg.accel_norm_max_g).then_some(dir)
            })
        } else {
            None
        };
        let invalid = !gyro_ok || accel_dir.is_none();
        if stale {
            return (invalid, false);
        }
        let dt = match dt {
            Some(dt) if self.filter_initialised => dt,
            _ => {
                // (Re-)initialise from a good accelerometer sample, else hold.
                return match accel_dir {
                    Some(dir) => {
                        self.up_in_trunk = dir;
                        self.filter_initialised = true;
                        (invalid, true)
                    }
                    None => (invalid, false),
                };
            }
        };
        // Mahony, predict-then-correct: v̂ = Rᵀe_z evolves as dv̂/dt = v̂ × ω (Ṙ = R[ω]×).
        // 1. Predict with the bias-corrected gyro (first-order step, renormalised).
        if gyro_ok {
            let omega = gyro - self.gyro_bias;
            if let Some((up, _)) =
                normalised(self.up_in_trunk + self.up_in_trunk.cross(&omega) * dt)
            {
                self.up_in_trunk = up;
            }
        }
        // 2. Correct toward the measured gravity direction: e = â × v̂ rotates v̂ toward
        //    â at rate k_P (k_P·dt capped at 1); the bias integrates ḃ = −k_I·e.
        if let Some(dir) = accel_dir {
            let error = dir.cross(&self.up_in_trunk);
            let kp_dt = math::clamp(cfg.filter_proportional_gain * dt, 0.0, 1.0);
            if let Some((up, _)) =
                normalised(self.up_in_trunk + self.up_in_trunk.cross(&error) * kp_dt)
            {
                self.up_in_trunk = up;
            }
            if gyro_ok && cfg.filter_integral_gain > 0.0 {
                let bias = self.gyro_bias - error * (cfg.filter_integral_gain * dt);
                self.gyro_bias = clamp_vec(bias, cfg.gyro_bias_limit);
            }
        }
        (invalid, gyro_ok || accel_dir.is_some())
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use crate::estimation::kinematics::tilt_rotation;

    fn raw_cfg() -> AttitudeConfig {
        AttitudeConfig {
            source: AttitudeSource::GyroAccelerometerFilter,
            ..AttitudeConfig::default()
        }
    }

    /// Accelerometer reading of a trunk at rest with the given roll/pitch.
    fn accel_at(roll: f32, pitch: f32) -> [f32; 3] {
        let up = tilt_rotation(roll, pitch).transpose() * Vector3::new(0.0, 0.0, STANDARD_GRAVITY);
        [up.x, up.y, up.z]
    }

    #[test]
    fn default_config_is_valid_and_bad_values_are_named() {
        assert_eq!(AttitudeConfig::default().validate(), Ok(()));
        let bad = AttitudeConfig {
            accel_norm_max_g: 0.5,
            ..AttitudeConfig::default()
        };
        assert_eq!(
            bad.validate().unwrap_err().parameter,
            "estimation.attitude.accel_norm_max_g"
        );
        let bad = AttitudeConfig {
            filter_proportional_gain: f32::NAN,
            ..AttitudeConfig::default()
        };
        assert_eq!(
            bad.validate().unwrap_err().parameter,
            "estimation.attitude.filter_proportional_gain"
        );
    }

    #[test]
    fn filter_converges_to_the_true_attitude_from_accelerometer_data() {
        // Pure proportional filter: first-order convergence with time constant 1/k_P.
        let cfg = AttitudeConfig {
            filter_integral_gain: 0.0,
            ..raw_cfg()
        };
        let mut est = AttitudeEstimator::new();
        // Initialise upright, then the trunk is (statically) at a different tilt.
        est.update(
            &cfg,
            &ImuReading::Raw {
                gyro: [0.0; 3],
                accel: accel_at(0.0, 0.0),
            },
            Some(0.01),
        );
        let (roll, pitch) = (0.15f32, -0.25f32);
        let mut errors = [0.0f32; 3];
        for tick in 0..600 {
            // Tiny alternation so the stale detector does not trip on a perfect sensor.
            let wiggle = if tick & 1 == 0 { 1e-6 } else { -1e-6 };
            let r = ImuReading::Raw {
                gyro: [wiggle, 0.0, 0.0],
                accel: accel_at(roll, pitch),
            };
            let out = est.update(&cfg, &r, Some(0.01));
            assert_eq!(out.faults, AttitudeFaults::default());
            let e = (out.roll - roll).abs().max((out.pitch - pitch).abs());
            match tick {
                99 => errors[0] = e,
                299 => errors[1] = e,
                599 => errors[2] = e,
                _ => {}
            }
        }
        // Time constant 1/k_P = 1 s: after 1 s about e^-1, after 6 s essentially zero.
        assert!(
            errors[0] < 0.25 * 0.5 && errors[1] < errors[0] && errors[2] < 2e-3,
            "{errors:?}"
        );
    }

    #[test]
    fn filter_tracks_a_gyro_rotation_with_and_without_the_accelerometer() {
        let cfg = raw_cfg();
        for use_accel in [true, false] {
            let mut est = AttitudeEstimator::new();
            est.update(
                &cfg,
                &ImuReading::Raw {
                    gyro: [0.0; 3],
                    accel: accel_at(0.0, 0.0),
                },
                Some(0.01),
            );
            // Roll at 0.5 rad/s for 0.6 s (about the trunk x axis; roll is the first
            // rotation applied, so the body rate about x is exactly the roll rate).
            let dt = 0.01;
            let mut worst = 0.0f32;
            for tick in 1..=60 {
                let roll = 0.5 * dt * tick as f32;
                let accel = if use_accel {
                    accel_at(roll, 0.0)
                } else {
                    [f32::NAN; 3]
                };
                // Sensor-like ±1e-6 rad/s jitter keeps the stale detector quiet.
                let jitter = if tick & 1 == 0 { 1e-6 } else { -1e-6 };
                let out = est.update(
                    &cfg,
                    &ImuReading::Raw {
                        gyro: [0.5 + jitter, 0.0, 0.0],
                        accel,
                    },
                    Some(dt),
                );
                assert!(!out.faults.stale);
                assert_eq!(out.faults.invalid, !use_accel);
                worst = worst.max((out.roll - roll).abs()).max(out.pitch.abs());
            }
            assert!(worst < 2e-3, "use_accel={use_accel}: worst {worst}");
        }
    }

    #[test]
    fn default_filter_converges_too() {
        let cfg = raw_cfg();
        let mut est = AttitudeEstimator::new();
        est.update(
            &cfg,
            &ImuReading::Raw {
                gyro: [0.0; 3],
                accel: accel_at(0.0, 0.0),
            },
            Some(0.01),
        );
        for tick in 0..1000 {
            let wiggle = if tick & 1 == 0 { 1e-6 } else { 0.0 };
            est.update(
                &cfg,
                &ImuReading::Raw {
                    gyro: [wiggle, 0.0, 0.0],
                    accel: accel_at(-0.2, 0.3),
                },
                Some(0.01),
            );
        }
        // The integral (bias) loop leaves a slow tail of about k_I·∫e/k_P.
        let (roll, pitch) = est.angles();
        assert!(
            (roll + 0.2).abs() < 1e-2 && (pitch - 0.3).abs() < 1e-2,
            "{roll} {pitch}"
        );
    }

    #[test]
    fn filter_estimates_a_constant_gyro_bias() {
        let cfg = AttitudeConfig {
            filter_integral_gain: 0.5,
            ..raw_cfg()
        };
        let mut est = AttitudeEstimator::new();
        let bias = 0.02f32;
        for tick in 0..3000 {
            let wiggle = if tick & 1 == 0 { 1e-6 } else { 0.0 };
            est.update(
                &cfg,
                &ImuReading::Raw {
                    gyro: [bias + wiggle, -bias, 0.0],
                    accel: accel_at(0.1, 0.0),
                },
                Some(0.01),
            );
        }
        let b = est.gyro_bias();
        assert!(
            (b.x - bias).abs() < 2e-3 && (b.y + bias).abs() < 2e-3,
            "{b:?}"
        );
        let (roll, pitch) = est.angles();
        assert!((roll - 0.1).abs() < 2e-3 && pitch.abs() < 2e-3);
    }

    #[test]
    fn absurd_accelerometer_is_rejected_then_recovers() {
        let cfg = raw_cfg();
        let mut est = AttitudeEstimator::new();
        est.update(
            &cfg,
            &ImuReading::Raw {
                gyro: [0.0; 3],
                accel: accel_at(0.1, 0.05),
            },
            Some(0.01),
        );
        let before = est.angles();
        for accel in [
            [0.0, 0.0, 1.0],
            [0.0, 0.0, 40.0],
            [1e30, 0.0, 0.0],
            [f32::INFINITY, 0.0, 0.0],
        ] {
            let out = est.update(
                &cfg,
                &ImuReading::Raw {
                    gyro: [0.0; 3],
                    accel,
                },
                Some(0.01),
            );
            assert!(out.faults.invalid);
            let moved = (out.roll - before.0)
                .abs()
                .max((out.pitch - before.1).abs());
            assert!(moved < 1e-6, "coasting on a zero gyro holds");
        }
        let out = est.update(
            &cfg,
            &ImuReading::Raw {
                gyro: [0.0, 1e-7, 0.0],
                accel: accel_at(0.1, 0.05),
            },
            Some(0.01),
        );
        assert_eq!(out.faults, AttitudeFaults::default());
    }

    #[test]
    fn stale_missing_and_wrong_kind_are_flagged_and_recover() {
        let cfg = AttitudeConfig {
            stale_tick_limit: 5,
            ..AttitudeConfig::default()
        };
        let mut est = AttitudeEstimator::new();
        let r = ImuReading::Attitude {
            roll: 0.1,
            pitch: 0.2,
        };
        for tick in 1..=8u32 {
            let out = est.update(&cfg, &r, Some(0.01));
            assert_eq!(out.faults.stale, tick > 5, "tick {tick}");
            assert_eq!((out.roll, out.pitch), (0.1, 0.2));
        }
        let out = est.update(
            &cfg,
            &ImuReading::Attitude {
                roll: 0.11,
                pitch: 0.2,
            },
            Some(0.01),
        );
        assert_eq!(out.faults, AttitudeFaults::default());
        assert_eq!(out.roll, 0.11);
        let out = est.update(&cfg, &ImuReading::Missing, Some(0.01));
        assert!(out.faults.missing && !out.faults.stale);
        assert_eq!(out.roll, 0.11);
        let out = est.update(
            &cfg,
            &ImuReading::Raw {
                gyro: [0.0; 3],
                accel: accel_at(0.0, 0.0),
            },
            Some(0.01),
        );
        assert!(
            out.faults.invalid,
            "raw data while configured for attitude readings"
        );
        for bad in [f32::NAN, 4.0, -f32::INFINITY] {
            let out = est.update(
                &cfg,
                &ImuReading::Attitude {
                    roll: bad,
                    pitch: 0.0,
                },
                Some(0.01),
            );
            assert!(out.faults.invalid && out.roll == 0.11);
        }
    }

    #[test]
    fn a_stuck_raw_imu_is_not_integrated() {
        let cfg = AttitudeConfig {
            stale_tick_limit: 3,
            ..raw_cfg()
        };
        let mut est = AttitudeEstimator::new();
        est.update(
            &cfg,
            &ImuReading::Raw {
                gyro: [0.0; 3],
                accel: accel_at(0.0, 0.0),
            },
            Some(0.01),
        );
        // A frozen sensor reporting a rate: after the limit, it is no longer integrated.
        let stuck = ImuReading::Raw {
            gyro: [1.0, 0.0, 0.0],
            accel: [f32::NAN; 3],
        };
        let mut last = 0.0;
        for tick in 1..=20 {
            let out = est.update(&cfg, &stuck, Some(0.01));
            if tick > 3 {
                assert!(out.faults.stale);
                assert_eq!(out.roll, last);
            }
            last = out.roll;
        }
        assert!(last < 0.04);
    }
}
