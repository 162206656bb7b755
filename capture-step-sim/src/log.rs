//! The per-tick log: the controller's telemetry, its input, its output and the ground
//! truth, as one CSV row per control tick (PlotJuggler and pandas read it).
//!
//! The first nine columns are fixed for the fitting tool: `time, com_x, com_vx, com_y,
//! com_vy, support, cmd_x, cmd_y, cmd_yaw` — the CoM state as state estimation measured
//! it (telemetry `com_measured`, support-foot frame), the support foot (+1 right, −1
//! left) and the acceleration-limited command. Columns prefixed `true_` are ground truth
//! (world frame unless stated), which the controller never sees. For the fitting tool's
//! optional groups: `amp_x, amp_y, amp_yaw` is footstep control's swing amplitude A (the
//! command in open loop), and `foot_x, foot_y, foot_yaw` the *realised* swing foot (true
//! sole centre and heading) in the frame of the support foot state estimation reports.

use crate::error::SimError;
use capture_step_core::joints::JOINT_COUNT;
use capture_step_core::{ImuReading, JointArray, JointId, Mode, Sensors, Telemetry};
use std::path::Path;

/// One control tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LogRow {
    /// Simulated time of the tick, s.
    pub time: f64,
    /// The controller's telemetry after the tick.
    pub telemetry: Telemetry,
    /// The controller's input.
    pub sensors: Sensors,
    /// The controller's output (core convention), rad.
    pub targets: JointArray<f32>,
    /// Ground truth at the tick.
    pub truth: TruthState,
}

impl LogRow {
    /// A test row at `time` with `truth` and nothing else: default telemetry, zero joint
    /// angles and targets, no IMU reading, a 10 ms period.
    #[cfg(test)]
    pub(crate) fn with_truth(time: f64, truth: &TruthState) -> LogRow {
        LogRow::new(
            time,
            &Telemetry::default(),
            &Sensors {
                joint_angles: JointArray::splat(0.0),
                imu: ImuReading::Missing,
                dt: 0.01,
                joint_valid: JointArray::splat(true),
            },
            &JointArray::splat(0.0),
            truth,
        )
    }

    /// A row.
    pub fn new(
        time: f64,
        telemetry: &Telemetry,
        sensors: &Sensors,
        targets: &JointArray<f32>,
        truth: &TruthState,
    ) -> LogRow {
        LogRow {
            time,
            telemetry: *telemetry,
            sensors: *sensors,
            targets: *targets,
            truth: *truth,
        }
    }

    /// The column names, in order.
    pub fn header() -> Vec<String> {
        let mut h: Vec<String> = [
            "time",
            "com_x",
            "com_vx",
            "com_y",
            "com_vy",
            "support",
            "cmd_x",
            "cmd_y",
            "cmd_yaw",
            "controller_time",
            "mode",
            "faults",
            "closed_loop",
            "support_exchanged",
            "phase",
            "gait_weight",
            "step_time",
            "motion_step_time",
            "nominal_step_time",
            "trunk_roll",
            "trunk_pitch",
            "foot_height_difference",
            "foot_correction_roll",
            "foot_correction_pitch",
            "filtered_x",
            "filtered_vx",
            "filtered_y",
            "filtered_vy",
            "predicted_x",
            "predicted_vx",
            "predicted_y",
            "predicted_vy",
            "nominal_x",
            "nominal_vx",
            "nominal_y",
            "nominal_vy",
            "zmp_x",
            "zmp_y",
            "amp_x",
            "amp_y",
            "amp_yaw",
            "foot_x",
            "foot_y",
            "foot_yaw",
            "imu_0",
            "imu_1",
            "imu_2",
            "imu_3",
            "imu_4",
            "imu_5",
            "true_com_x",
            "true_com_y",
            "true_com_z",
            "true_com_vx",
            "true_com_vy",
            "true_com_vz",
            "true_trunk_x",
            "true_trunk_y",
            "true_trunk_z",
            "true_roll",
            "true_pitch",
            "true_yaw",
            "true_yaw_unwrapped",
            "true_tilt",
            "true_left_foot_z",
            "true_right_foot_z",
            "true_left_foot_x",
            "true_left_foot_y",
            "true_right_foot_x",
            "true_right_foot_y",
            "true_support",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        for prefix in ["target", "measured", "true"] {
            for j in JointId::ALL {
                h.push(format!("{prefix}_{}", j.name()));
            }
        }
        h.push("true_cop_x".to_string());
        h.push("true_cop_y".to_string());
        h
    }

    /// The values, in the order of [`LogRow::header`] (shortest round-trip decimal
    /// text, so equal runs give byte-identical files).
    pub fn record(&self) -> Vec<String> {
        let t = &self.telemetry;
        let mut r: Vec<String> = Vec::with_capacity(160);
        let mut f = |v: f64| r.push(format!("{v}"));
        f(self.time);
        for v in [
            t.com_measured.x,
            t.com_measured.vx,
            t.com_measured.y,
            t.com_measured.vy,
            t.support.sign(),
        ] {
            f(f64::from(v));
        }
        for v in [t.command.x, t.command.y, t.command.yaw, t.time] {
            f(f64::from(v));
        }
        r.push(mode_name(t.mode).to_string());
        r.push(t.faults.bits().to_string());
        r.push(u8::from(t.closed_loop).to_string());
        r.push(u8::from(t.support_exchanged).to_string());
        let mut f = |v: f32| r.push(format!("{v}"));
        for v in [
            t.phase,
            t.gait_weight,
            t.step_time,
            t.motion_step_time,
            t.nominal_step_time,
            t.trunk_roll,
            t.trunk_pitch,
            t.foot_height_difference,
            t.foot_correction_roll,
            t.foot_correction_pitch,
        ] {
            f(v);
        }
        for c in [t.com_filtered, t.com_predicted, t.nominal] {
            for v in [c.x, c.vx, c.y, c.vy] {
                f(v);
            }
        }
        for v in [
            t.zmp.x,
            t.zmp.y,
            t.amplitude.x,
            t.amplitude.y,
            t.amplitude.yaw,
        ] {
            f(v);
        }
        for v in self.truth.swing_foot {
            r.push(format!("{v}"));
        }
        let mut f = |v: f32| r.push(format!("{v}"));
        let imu = match self.sensors.imu {
            ImuReading::Raw { gyro, accel } => {
                [gyro[0], gyro[1], gyro[2], accel[0], accel[1], accel[2]]
            }
            ImuReading::Attitude { roll, pitch } => {
                [roll, pitch, f32::NAN, f32::NAN, f32::NAN, f32::NAN]
            }
            ImuReading::Missing => [f32::NAN; 6],
        };
        for v in imu {
            f(v);
        }
        let s = &self.truth;
        let mut f = |v: f64| r.push(format!("{v}"));
        for v in s
            .com
            .iter()
            .chain(s.com_velocity.iter())
            .chain(s.trunk.iter())
            .chain(s.trunk_rpy.iter())
        {
            f(*v);
        }
        f(s.yaw_unwrapped);
        f(s.tilt);
        f(s.foot_z[0]);
        f(s.foot_z[1]);
        for v in s.foot_xy.iter().flatten() {
            f(*v);
        }
        f(f64::from(s.support));
        for v in self
            .targets
            .0
            .iter()
            .chain(self.sensors.joint_angles.0.iter())
        {
            f(f64::from(*v));
        }
        for v in s.joints {
            f(v);
        }
        for v in s.cop_in_support.unwrap_or([f64::NAN; 2]) {
            f(v);
        }
        r
    }
}

fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::Halt => "halt",
        Mode::Starting => "starting",
        Mode::Walking => "walking",
        Mode::Stopping => "stopping",
        Mode::Fallen => "fallen",
    }
}

/// Writes `rows` as CSV to `path`.
pub fn write_csv(path: &Path, rows: &[LogRow]) -> Result<(), SimError> {
    let io = |e: csv::Error| SimError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e.to_string()),
    };
    let mut w = csv::Writer::from_path(path).map_err(io)?;
    w.write_record(LogRow::header()).map_err(io)?;
    for row in rows {
        w.write_record(row.record()).map_err(io)?;
    }
    w.flush().map_err(|source| SimError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Ground truth of one tick (goes to the log, never to the controller).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TruthState {
    /// Whole-robot CoM, world, m.
    pub com: [f64; 3],
    /// CoM velocity (finite difference over the last control period), world, m/s.
    pub com_velocity: [f64; 3],
    /// Trunk origin, world, m.
    pub trunk: [f64; 3],
    /// Trunk roll, pitch, yaw (Z-Y-X), rad.
    pub trunk_rpy: [f64; 3],
    /// Unwrapped trunk yaw, rad.
    pub yaw_unwrapped: f64,
    /// Trunk tilt from vertical, rad.
    pub tilt: f64,
    /// Left and right foot (ankle body origin) heights, m.
    pub foot_z: [f64; 2],
    /// Left and right foot (ankle body origin) x and y, world, m.
    pub foot_xy: [[f64; 2]; 2],
    /// Support foot from the true foot heights (5 mm hysteresis): +1 right, −1 left.
    pub support: f32,
    /// The realised position of the swing foot: its sole centre (x, y, m) and heading
    /// (yaw, rad) in the frame of the support foot that *state estimation* reports
    /// (origin at that foot's sole centre, x along its heading), from the true poses.
    pub swing_foot: [f64; 3],
    /// The whole-robot CoM in the frame state estimation's CoM is expressed in: origin at
    /// the sole centre of the support foot that *state estimation* reports, x along that
    /// foot's heading, as (x, ẋ, y, ẏ) (m, m/s; the velocity is `com_velocity` rotated
    /// into the frame: the support foot is taken to stand still).
    pub com_in_support: [f64; 4],
    /// True joint angles in the core's convention, rad.
    pub joints: [f64; JOINT_COUNT],
    /// The centre of pressure of the ground reaction (x, y, m) in the frame of
    /// `com_in_support`, the frame footstep control's ZMP offset Z is expressed in: the
    /// floor contacts weighted by their normal force. `None` while the feet carry less
    /// than 1 N (in flight, or fallen on the trunk); NaN in the CSV.
    pub cop_in_support: Option<[f64; 2]>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fitting_columns_come_first() {
        let h = LogRow::header();
        let first: Vec<&str> = h.iter().take(9).map(String::as_str).collect();
        assert_eq!(
            first,
            [
                "time", "com_x", "com_vx", "com_y", "com_vy", "support", "cmd_x", "cmd_y",
                "cmd_yaw"
            ]
        );
        assert!(h.contains(&"true_right_ankle_roll".to_string()));
    }

    #[test]
    fn header_and_record_have_the_same_length() {
        let row = LogRow::with_truth(0.0, &TruthState::default());
        assert_eq!(LogRow::header().len(), row.record().len());
    }
}
