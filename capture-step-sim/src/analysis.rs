//! What a run's log says beyond the summary: the footsteps footstep control commanded
//! against the ones the robot made, how well footstep control knew the CoM state
//! ([`state_error`]), how much of its ZMP offset the robot made ([`zmp_realisation`]),
//! and the support exchanges.
//!
//! **Commanded footstep** of a step (support frame of that step, m): footstep control's
//! `c' + S'` — c' the LIPM prediction of the latency-compensated CoM state (telemetry
//! `com_predicted`) over the step time left T with the ZMP offset Z (telemetry
//! `step_time`, `zmp`; Z = 0 in the open loop), S' the footstep the amplitude A
//! realises by the controller's own model (`balance::footstep_from_amplitude`, the
//! inverse of Eqs. 32–33; in the open loop A = V̌, the nominal footstep), brought within
//! the step limits as the controller brings it (`|x| ≤ max_sagittal_step`, `λy` within
//! [`min_step_width`, `max_step_width`]: a prediction over a long T — 2 s when the
//! lateral tipping guard holds the step — grows as cosh(C·T), the landing does not,
//! and the unclamped figure once averaged 216 m). Evaluated on
//! the step's last tick before state estimation reports the exchange (usually T = 0
//! there; where the exchange is reported early, c' is the prediction over the T left).
//!
//! **Realised footstep**: on the first tick after the exchange, the old support foot
//! (now the swing foot, still planted) in the new support frame is (a, b, ψ_o) (log
//! columns `foot_x, foot_y, foot_yaw`, true poses); the new foot in the old support
//! frame is ψ = −ψ_o, (x, y) = −R(ψ)(a, b) (as `capture-step-fit` computes it).
//!
//! Only steps whose last and first ticks are both in mode `walking` count.

use crate::log::LogRow;
use capture_step_core::Mode;
use capture_step_core::Side;
use capture_step_core::footstep::{FootstepConfig, balance, lipm, reference};
use capture_step_core::types::{Amplitude, Command};
use serde::Serialize;

/// One step's commanded and realised footstep (support frame of the step, m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Footstep {
    /// Time of the exchange tick, s.
    pub time: f64,
    /// The step's support foot: +1 right, −1 left.
    pub support: f32,
    /// Commanded `c' + S'`, (x, y), m.
    pub commanded: [f64; 2],
    /// Realised, (x, y), m.
    pub realised: [f64; 2],
}

/// Commanded vs realised footsteps over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct FootstepError {
    /// Steps compared.
    pub steps: usize,
    /// Mean Euclidean distance realised − commanded, m.
    pub mean_m: f64,
    /// Mean |realised − commanded| along x, m.
    pub mean_abs_x_m: f64,
    /// Mean |realised − commanded| along y, m.
    pub mean_abs_y_m: f64,
}

/// The footsteps of a log (see the module documentation).
pub fn footsteps(log: &[LogRow], config: &FootstepConfig) -> Vec<Footstep> {
    let shape = &config.shape();
    let mut out = Vec::new();
    for pair in log.windows(2) {
        let (last, first) = (&pair[0], &pair[1]);
        let (a, b) = (&last.telemetry, &first.telemetry);
        if a.support == b.support || a.mode != Mode::Walking || b.mode != Mode::Walking {
            continue;
        }
        let achievable = lipm::predict(shape.constants(), &a.com_predicted, &a.zmp, a.step_time);
        let command: Command = a.command;
        let amplitude: Amplitude = a.amplitude;
        let nominal = reference::reference_trajectory(shape, &command, a.support);
        let s = balance::footstep_from_amplitude(shape, &command, &nominal, &amplitude);
        let commanded = within_step_limits(
            config,
            [f64::from(achievable.x + s.x), f64::from(achievable.y + s.y)],
            f64::from(a.support.sign()),
        );
        let [fa, fb, psi_o] = first.truth.swing_foot;
        let psi = -psi_o;
        let (sn, cs) = (libm::sin(psi), libm::cos(psi));
        let realised = [-(cs * fa - sn * fb), -(sn * fa + cs * fb)];
        if commanded
            .iter()
            .chain(realised.iter())
            .all(|v| v.is_finite())
        {
            out.push(Footstep {
                time: first.time,
                support: a.support.sign(),
                commanded,
                realised,
            });
        }
    }
    out
}

/// A landing (x, y) relative to the support foot λ brought within the step limits:
/// |x| ≤ `max_sagittal_step`, λy ∈ [`min_step_width`, `max_step_width`] (what the
/// controller does to the footstep it commands). Non-finite input stays non-finite (the
/// caller drops it).
fn within_step_limits(config: &FootstepConfig, landing: [f64; 2], lambda: f64) -> [f64; 2] {
    let max_x = f64::from(config.max_sagittal_step);
    let (min_w, max_w) = (
        f64::from(config.min_step_width),
        f64::from(config.max_step_width),
    );
    let [x, y] = landing;
    if !(x.is_finite() && y.is_finite()) {
        return landing;
    }
    [
        x.clamp(-max_x, max_x),
        lambda * (lambda * y).clamp(min_w, max_w),
    ]
}

/// The mean error of `steps`, realised − commanded.
pub fn footstep_error(steps: &[Footstep]) -> FootstepError {
    if steps.is_empty() {
        return FootstepError::default();
    }
    let n = steps.len() as f64;
    let (mut d, mut ex, mut ey) = (0.0, 0.0, 0.0);
    for s in steps {
        let dx = s.realised[0] - s.commanded[0];
        let dy = s.realised[1] - s.commanded[1];
        d += libm::sqrt(dx * dx + dy * dy);
        ex += dx.abs();
        ey += dy.abs();
    }
    FootstepError {
        steps: steps.len(),
        mean_m: d / n,
        mean_abs_x_m: ex / n,
        mean_abs_y_m: ey / n,
    }
}

/// Bias, spread and root mean square of an estimate's error (estimate − truth).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ErrorStats {
    /// Mean error.
    pub bias: f64,
    /// Standard deviation of the error (population).
    pub sd: f64,
    /// Root mean square of the error.
    pub rms: f64,
}

impl ErrorStats {
    fn of(errors: &[f64]) -> ErrorStats {
        if errors.is_empty() {
            return ErrorStats::default();
        }
        let n = errors.len() as f64;
        let bias = errors.iter().sum::<f64>() / n;
        let square = errors.iter().map(|e| e * e).sum::<f64>() / n;
        ErrorStats {
            bias,
            sd: libm::sqrt((square - bias * bias).max(0.0)),
            rms: libm::sqrt(square),
        }
    }
}

/// The error of one CoM state estimate, per component (support-foot frame).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ComStateError {
    /// Sagittal position, m.
    pub x_m: ErrorStats,
    /// Sagittal velocity, m/s.
    pub vx_mps: ErrorStats,
    /// Lateral position, m.
    pub y_m: ErrorStats,
    /// Lateral velocity, m/s.
    pub vy_mps: ErrorStats,
}

impl ComStateError {
    /// The rms of each component: x, ẋ, y, ẏ.
    pub fn rms(&self) -> [f64; 4] {
        [self.x_m.rms, self.vx_mps.rms, self.y_m.rms, self.vy_mps.rms]
    }
}

/// How well footstep control knew the CoM state over a run: its three states against
/// the ground truth of the instant each describes (see [`state_error`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct StateError {
    /// Ticks compared.
    pub samples: usize,
    /// State estimation's measurement rx (telemetry `com_measured`) against the truth
    /// `observation_delay` before the tick (the instant its sensor readings describe).
    pub measured: ComStateError,
    /// The predictive filter's model mx (telemetry `com_filtered`), which lives at the
    /// measurement's instant, against the same truth.
    pub filtered: ComStateError,
    /// The latency-compensated state tx (telemetry `com_predicted`), on which balance
    /// control acts, against the truth `actuation_delay` after the tick (when the
    /// tick's joint targets reach the servos).
    pub predicted: ComStateError,
    /// The measurement rx taken as that instant's state (no latency compensation)
    /// against the same truth as `predicted`: what compensating the latency must beat.
    pub measured_uncompensated: ComStateError,
    /// The delays used, s: (observation, actuation).
    pub delays_s: [f64; 2],
}

/// The state-estimate errors of a log: every tick in mode `walking` whose target
/// instants (t − `observation_delay`, t + `actuation_delay`) fall between two logged
/// ticks that are also walking and report the same support foot as it (so the truth
/// is in the same foot's frame). The truth is interpolated linearly between ticks: its
/// position at the tick's time, its velocity (a difference over the last period) half
/// a period before.
pub fn state_error(log: &[LogRow], observation_delay: f64, actuation_delay: f64) -> StateError {
    let mut errors: [[Vec<f64>; 4]; 4] = Default::default();
    // When each logged truth sample holds: positions at the tick, velocities (a
    // difference over the last period) half a period before it.
    let position_times: Vec<f64> = log.iter().map(|r| r.time).collect();
    let velocity_times: Vec<f64> = log
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let period = if k > 0 { r.time - log[k - 1].time } else { 0.0 };
            r.time - 0.5 * period
        })
        .collect();
    // Truth component `c` (0 x, 1 ẋ, 2 y, 3 ẏ) at `at`, in the frame of `support`.
    let truth_at = |at: f64, c: usize, support: Side| -> Option<f64> {
        let times = if c % 2 == 0 {
            &position_times
        } else {
            &velocity_times
        };
        let hi = times.partition_point(|&t| t < at);
        if hi == 0 || hi >= times.len() {
            return None;
        }
        let lo = hi - 1;
        let usable = |k: usize| {
            log[k].telemetry.mode == Mode::Walking && log[k].telemetry.support == support
        };
        if !(usable(lo) && usable(hi)) {
            return None;
        }
        let (t0, t1) = (times[lo], times[hi]);
        let w = if t1 > t0 { (at - t0) / (t1 - t0) } else { 1.0 };
        let (v0, v1) = (
            log[lo].truth.com_in_support[c],
            log[hi].truth.com_in_support[c],
        );
        Some(v0 + w * (v1 - v0))
    };
    let mut samples = 0;
    for row in log {
        let tm = &row.telemetry;
        if tm.mode != Mode::Walking {
            continue;
        }
        let mut truth = [[0.0; 4]; 2];
        let mut complete = true;
        for (k, at) in [row.time - observation_delay, row.time + actuation_delay]
            .into_iter()
            .enumerate()
        {
            for (c, slot) in truth[k].iter_mut().enumerate() {
                match truth_at(at, c, tm.support) {
                    Some(v) => *slot = v,
                    None => complete = false,
                }
            }
        }
        // Each estimate with the truth of the instant it is judged at.
        let estimates = [
            (tm.com_measured, &truth[0]),
            (tm.com_filtered, &truth[0]),
            (tm.com_predicted, &truth[1]),
            (tm.com_measured, &truth[1]),
        ];
        if !complete || !estimates.iter().all(|(s, _)| s.is_finite()) {
            continue;
        }
        samples += 1;
        for (errors, (estimate, against)) in errors.iter_mut().zip(estimates) {
            let values = [estimate.x, estimate.vx, estimate.y, estimate.vy];
            for ((list, value), truth) in errors.iter_mut().zip(values).zip(against) {
                list.push(f64::from(value) - truth);
            }
        }
    }
    let summary = |e: &[Vec<f64>; 4]| ComStateError {
        x_m: ErrorStats::of(&e[0]),
        vx_mps: ErrorStats::of(&e[1]),
        y_m: ErrorStats::of(&e[2]),
        vy_mps: ErrorStats::of(&e[3]),
    };
    StateError {
        samples,
        measured: summary(&errors[0]),
        filtered: summary(&errors[1]),
        predicted: summary(&errors[2]),
        measured_uncompensated: summary(&errors[3]),
        delays_s: [observation_delay, actuation_delay],
    }
}

/// One axis of [`ZmpRealisation`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct AxisRealisation {
    /// Least-squares slope of the true centre of pressure on Z (dimensionless): 1 when
    /// the CoP moves with Z as the LIPM assumes, 0 when it ignores Z. A correlation,
    /// not a cause: a CoP that follows the CoM state Z is computed from counts too.
    pub slope: f64,
    /// Pearson correlation of the CoP with Z.
    pub correlation: f64,
    /// Mean Z, m.
    pub mean_zmp_m: f64,
    /// Mean true CoP, m.
    pub mean_cop_m: f64,
}

/// The ZMP offset Z footstep control counted on against the centre of pressure the
/// robot made (docs/paper-notes.md N15).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ZmpRealisation {
    /// Ticks compared.
    pub samples: usize,
    /// Sagittal.
    pub x: AxisRealisation,
    /// Lateral.
    pub y: AxisRealisation,
}

/// Z (telemetry `zmp`) against the true CoP (`true_cop_x/y`), both in the frame of the
/// support foot state estimation reports, at the same tick, over the ticks in mode
/// `walking`, closed loop, with the feet loaded and Z and the CoP finite. No such tick,
/// or a constant Z (zero ZMP bounds), gives slope and correlation 0; `samples` says how
/// many ticks there were.
pub fn zmp_realisation(log: &[LogRow]) -> ZmpRealisation {
    let rows: Vec<[f64; 4]> = log
        .iter()
        .filter(|r| r.telemetry.mode == Mode::Walking && r.telemetry.closed_loop)
        .filter_map(|r| {
            let z = r.telemetry.zmp;
            let cop = r.truth.cop_in_support?;
            Some([f64::from(z.x), cop[0], f64::from(z.y), cop[1]])
        })
        .filter(|v| v.iter().all(|x| x.is_finite()))
        .collect();
    let axis = |zi: usize, ci: usize| {
        let n = rows.len() as f64;
        if rows.is_empty() {
            return AxisRealisation::default();
        }
        let mz = rows.iter().map(|v| v[zi]).sum::<f64>() / n;
        let mc = rows.iter().map(|v| v[ci]).sum::<f64>() / n;
        let (mut szz, mut scc, mut szc) = (0.0, 0.0, 0.0);
        for v in &rows {
            let (dz, dc) = (v[zi] - mz, v[ci] - mc);
            szz += dz * dz;
            scc += dc * dc;
            szc += dz * dc;
        }
        let ratio = |num: f64, den: f64| if den > 0.0 { num / den } else { 0.0 };
        AxisRealisation {
            slope: ratio(szc, szz),
            correlation: ratio(szc, libm::sqrt(szz * scc)),
            mean_zmp_m: mz,
            mean_cop_m: mc,
        }
    };
    ZmpRealisation {
        samples: rows.len(),
        x: axis(0, 1),
        y: axis(2, 3),
    }
}

/// Ground-truth support exchanges: the indices of the log rows where `true_support`
/// changes.
pub fn true_exchanges(log: &[LogRow]) -> Vec<usize> {
    log.windows(2)
        .enumerate()
        .filter(|(_, p)| p[0].truth.support != p[1].truth.support)
        .map(|(i, _)| i + 1)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::{state_error, within_step_limits, zmp_realisation};
    use crate::log::{LogRow, TruthState};
    use capture_step_core::footstep::FootstepConfig;
    use capture_step_core::types::ComState;
    use capture_step_core::{ImuReading, JointArray, Mode, Sensors, Side, Telemetry};

    const PERIOD: f64 = 0.01;
    const OBSERVATION: f64 = 0.015;
    const ACTUATION: f64 = 0.01;

    /// The true CoM (x, ẋ, y, ẏ) at time t: positions quadratic in t, so the
    /// velocities are linear and their exact value at any instant is known.
    fn truth(t: f64) -> [f64; 4] {
        [
            0.02 + 0.1 * t + 0.3 * t * t,
            0.1 + 0.6 * t,
            -0.05 + 0.2 * t - 0.1 * t * t,
            0.2 - 0.2 * t,
        ]
    }

    /// A log whose every tick holds what the simulator records: the truth position at
    /// the tick and the velocity as the difference over the last period (the
    /// quadratic's exact mean velocity over it, i.e. its velocity half a period
    /// before), and estimates = the truth of the instant each describes + `offset`.
    fn log(n: usize, offset: [f32; 4], support: impl Fn(usize) -> Side) -> Vec<LogRow> {
        let state = |v: [f64; 4], o: [f32; 4]| ComState {
            x: v[0] as f32 + o[0],
            vx: v[1] as f32 + o[1],
            y: v[2] as f32 + o[2],
            vy: v[3] as f32 + o[3],
        };
        (0..n)
            .map(|k| {
                let t = k as f64 * PERIOD;
                let position = truth(t);
                let velocity = truth(t - 0.5 * PERIOD);
                let truth_row = TruthState {
                    com_in_support: [position[0], velocity[1], position[2], velocity[3]],
                    ..TruthState::default()
                };
                let telemetry = Telemetry {
                    mode: Mode::Walking,
                    support: support(k),
                    com_measured: state(truth(t - OBSERVATION), offset),
                    com_filtered: state(truth(t - OBSERVATION), [0.0; 4]),
                    com_predicted: state(truth(t + ACTUATION), [-offset[0], 0.0, 0.0, 0.0]),
                    ..Telemetry::default()
                };
                LogRow::new(
                    t,
                    &telemetry,
                    &Sensors {
                        joint_angles: JointArray::splat(0.0),
                        imu: ImuReading::Missing,
                        dt: PERIOD as f32,
                        joint_valid: JointArray::splat(true),
                    },
                    &JointArray::splat(0.0),
                    &truth_row,
                )
            })
            .collect()
    }

    #[test]
    fn zmp_realisation_is_the_least_squares_line_of_the_cop_on_z() {
        use capture_step_core::types::Zmp;
        // CoP_x = 0.06 + 0.7·Z_x exactly; CoP_y = −0.5·Z_y + a term uncorrelated with
        // Z_y (±0.01 in the pattern + + − −, against Z_y's + −: their products cancel
        // over every four ticks): slope −0.5, and correlation −0.5·sd(Z) / sd(CoP).
        let mut rows = log(400, [0.0; 4], |_| Side::Right);
        for (k, row) in rows.iter_mut().enumerate() {
            let zx = 0.04 * ((k % 7) as f64 - 3.0) / 3.0;
            let zy = if k % 2 == 0 { 0.02 } else { -0.02 };
            let other = if (k / 2) % 2 == 0 { 0.01 } else { -0.01 };
            row.telemetry.closed_loop = true;
            row.telemetry.zmp = Zmp {
                x: zx as f32,
                y: zy as f32,
            };
            row.truth.cop_in_support = Some([
                0.06 + 0.7 * f64::from(zx as f32),
                -0.5 * f64::from(zy as f32) + other,
            ]);
        }
        // Ticks the comparison must skip: unloaded feet, the open loop, not walking.
        rows[10].truth.cop_in_support = None;
        rows[11].telemetry.closed_loop = false;
        rows[12].telemetry.mode = Mode::Stopping;
        rows[12].truth.cop_in_support = Some([9.0, 9.0]);
        let r = zmp_realisation(&rows);
        assert_eq!(r.samples, 397);
        assert!((r.x.slope - 0.7).abs() < 1e-9, "{r:?}");
        assert!((r.x.correlation - 1.0).abs() < 1e-9, "{r:?}");
        assert!((r.x.mean_cop_m - (0.06 + 0.7 * r.x.mean_zmp_m)).abs() < 1e-9);
        assert!((r.y.slope + 0.5).abs() < 2e-3, "{r:?}");
        // sd(Z_y) = 0.02, sd(CoP_y) = sqrt(0.01² + 0.01²).
        let expected = -0.5 * 0.02 / libm::sqrt(2.0e-4);
        assert!((r.y.correlation - expected).abs() < 5e-3, "{r:?}");
        // No closed-loop tick: zeros, not NaN.
        for row in rows.iter_mut() {
            row.telemetry.closed_loop = false;
        }
        let open = zmp_realisation(&rows);
        assert_eq!(open.samples, 0);
        assert_eq!((open.x.slope, open.y.correlation), (0.0, 0.0));
    }

    #[test]
    fn state_errors_are_taken_against_the_truth_of_the_instant_each_state_describes() {
        let offset = [0.004, -0.03, 0.002, 0.05];
        let rows = log(200, offset, |_| Side::Right);
        let e = state_error(&rows, OBSERVATION, ACTUATION);
        // Every tick but those whose instants fall outside the log: t − 15 ms needs two
        // earlier ticks, t + 10 ms one later (a velocity half a period back: one more).
        assert!((195..=198).contains(&e.samples), "{}", e.samples);
        // Linear interpolation of the quadratic positions errs by at most
        // max|ẍ|·period²/8 = 0.6 · 1e-4 / 8 = 7.5e-6 m (halfway between ticks, as
        // t − 15 ms is); the velocities are linear, so exact up to f32 rounding.
        let tolerance = [1e-5, 2e-6, 1e-5, 2e-6];
        let m = &e.measured;
        for ((stat, o), tol) in [m.x_m, m.vx_mps, m.y_m, m.vy_mps]
            .iter()
            .zip(offset)
            .zip(tolerance)
        {
            assert!((stat.bias - f64::from(o)).abs() < tol, "{stat:?} vs {o}");
            assert!(stat.sd < tol, "{stat:?}");
            assert!((stat.rms - f64::from(o.abs())).abs() < tol, "{stat:?}");
        }
        let f = &e.filtered;
        for (stat, tol) in [f.x_m, f.vx_mps, f.y_m, f.vy_mps].iter().zip(tolerance) {
            assert!(stat.rms < tol, "{stat:?}");
        }
        // The prediction is compared 10 ms *ahead* (on a tick: exact); against the
        // measured instant it would be off by the motion over 25 ms.
        assert!(
            (e.predicted.x_m.bias + f64::from(offset[0])).abs() < 2e-6,
            "{:?}",
            e.predicted.x_m
        );
        assert!(e.predicted.vx_mps.rms < 2e-6 && e.predicted.vy_mps.rms < 2e-6);
        // Uncompensated, the measurement lags the truth when the targets act by 25 ms:
        // x(t − 15 ms) − x(t + 10 ms) = −0.025·(0.1 + 0.6·t̄) (t̄ the midpoint), so its
        // mean over the log is that at the mean t̄, its spread that of a linear ramp.
        let u = &e.measured_uncompensated;
        assert!(u.x_m.bias < f64::from(offset[0]) - 0.0025, "{:?}", u.x_m);
        assert!(u.x_m.sd > 1e-3, "{:?}", u.x_m);
        assert!(
            (u.vx_mps.bias - (f64::from(offset[1]) - 0.6 * 0.025)).abs() < 2e-6,
            "{:?}",
            u.vx_mps
        );
        assert_eq!(e.delays_s, [OBSERVATION, ACTUATION]);
    }

    #[test]
    fn ticks_whose_truth_lies_in_another_foot_frame_or_outside_walking_are_left_out() {
        // The estimated support changes at tick 50: a tick's measured instant lies
        // 15 ms back, so ticks 50–52 would need truth from the old foot's frame.
        let rows = log(
            100,
            [0.0; 4],
            |k| if k < 50 { Side::Right } else { Side::Left },
        );
        let all = state_error(&log(100, [0.0; 4], |_| Side::Right), OBSERVATION, ACTUATION);
        let split = state_error(&rows, OBSERVATION, ACTUATION);
        assert!(split.samples < all.samples);
        assert!(
            split.samples >= all.samples - 5,
            "{} vs {}",
            split.samples,
            all.samples
        );
        let mut standing = log(100, [0.0; 4], |_| Side::Right);
        for row in standing.iter_mut().take(60) {
            row.telemetry.mode = Mode::Halt;
        }
        let e = state_error(&standing, OBSERVATION, ACTUATION);
        assert!(e.samples < 40 && e.samples > 30, "{}", e.samples);
        // Nothing to compare: zeros, not NaN.
        let none = state_error(&[], OBSERVATION, ACTUATION);
        assert_eq!(none.samples, 0);
        assert!(none.predicted.vy_mps.rms == 0.0 && none.measured.x_m.bias == 0.0);
    }

    #[test]
    fn the_commanded_landing_is_limited_as_the_controller_limits_it() {
        let cfg = FootstepConfig::default();
        let (mx, wmin, wmax) = (
            f64::from(cfg.max_sagittal_step),
            f64::from(cfg.min_step_width),
            f64::from(cfg.max_step_width),
        );
        // A 2 s prediction's landing, hundreds of metres away, lands at the limits.
        assert_eq!(within_step_limits(&cfg, [216.0, -300.0], 1.0), [mx, wmin]);
        assert_eq!(within_step_limits(&cfg, [-216.0, 300.0], 1.0), [-mx, wmax]);
        // Left support (λ = −1): the new foot lies at −y.
        assert_eq!(within_step_limits(&cfg, [0.0, 300.0], -1.0), [0.0, -wmin]);
        assert_eq!(within_step_limits(&cfg, [0.0, -300.0], -1.0), [0.0, -wmax]);
        // Inside the limits nothing changes.
        let inside = [0.5 * mx, 0.5 * (wmin + wmax)];
        assert_eq!(within_step_limits(&cfg, inside, 1.0), inside);
        assert!(within_step_limits(&cfg, [f64::NAN, 0.0], 1.0)[0].is_nan());
    }
}
