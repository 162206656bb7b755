//! Footstep frame and CoM state c = (c_x, ċ_x, c_y, ċ_y) (paper, Section 5.2).
//!
//! # Footstep frame
//! Origin: the ground projection of the support foot's sole centre; x axis: the
//! horizontal heading of the support foot (its yaw is kept, roll and pitch are not:
//! "horizontally aligned with the floor, but preserves the yaw orientation"). It is
//! anchored to the support foot, which the paper assumes fixed on the floor during a
//! step, so it stays fixed in the world until the next support exchange. (It is
//! re-derived from the support foot every tick rather than frozen as numbers, because
//! the tilted frame itself turns with the trunk: the IMU yaw is not used.)
//!
//! # Velocity
//! ċ is the slope of a least-squares line through the last `velocity_window` positions
//! with their actual time stamps (irregular `dt` is fine). For a uniform `dt` and a
//! window of 5 this is exactly the 5-point Savitzky–Golay first derivative
//! `(−2, −1, 0, 1, 2)/(10·dt)` that the reference implementation uses. It estimates the
//! velocity at the window's mean time, i.e. it lags by `(N−1)/2` ticks (20 ms for N = 5
//! at 100 Hz); it is exact for a CoM moving on a straight line at constant speed.
//!
//! The history is stored in footstep-frame coordinates; at a support exchange every
//! stored position is re-expressed in the new footstep frame (translated and rotated by
//! the yaw between the two frames, both measured in the same tick's pose), so the
//! exchange itself creates no velocity spike. An invalid `dt` (≤ min, > max, NaN)
//! clears the history; the velocity is then 0 until two samples exist again.

use super::config::MAX_VELOCITY_WINDOW;
use crate::estimation::kinematics::TiltedPose;
use crate::joints::Side;
use crate::math;
use nalgebra::Vector3;

/// A horizontal frame in the ground plane of a tilted pose: origin and x-axis heading,
/// expressed in the tilted frame `W` of [`crate::estimation::kinematics`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FootstepFrame {
    /// Origin x, m, tilted frame.
    pub origin_x: f32,
    /// Origin y, m, tilted frame.
    pub origin_y: f32,
    /// cos of the frame's yaw relative to the tilted frame.
    pub heading_cos: f32,
    /// sin of the frame's yaw relative to the tilted frame.
    pub heading_sin: f32,
}

impl FootstepFrame {
    /// The footstep frame of `side` in `pose` (paper, Section 5.2): the ground
    /// projection of the sole centre, with the horizontal heading of the foot's x axis.
    /// If that axis is (nearly) vertical the heading of the tilted frame is used.
    pub fn of_foot(pose: &TiltedPose, side: Side) -> FootstepFrame {
        let sole = pose.sole(side);
        let forward = pose.forward(side);
        let n = math::sqrt(forward.x * forward.x + forward.y * forward.y);
        let (heading_cos, heading_sin) = if n.is_finite() && n > 1e-3 {
            (forward.x / n, forward.y / n)
        } else {
            (1.0, 0.0)
        };
        FootstepFrame {
            origin_x: sole.x,
            origin_y: sole.y,
            heading_cos,
            heading_sin,
        }
    }

    /// Ground projection of tilted-frame point `p` in this frame, m.
    #[inline]
    pub fn project(&self, p: Vector3<f32>) -> (f32, f32) {
        self.to_local(p.x, p.y)
    }

    /// Tilted-frame horizontal coordinates → this frame.
    #[inline]
    pub fn to_local(&self, x: f32, y: f32) -> (f32, f32) {
        let dx = x - self.origin_x;
        let dy = y - self.origin_y;
        (
            self.heading_cos * dx + self.heading_sin * dy,
            -self.heading_sin * dx + self.heading_cos * dy,
        )
    }

    /// This frame → tilted-frame horizontal coordinates.
    #[inline]
    pub fn to_parent(&self, x: f32, y: f32) -> (f32, f32) {
        (
            self.origin_x + self.heading_cos * x - self.heading_sin * y,
            self.origin_y + self.heading_sin * x + self.heading_cos * y,
        )
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
struct Sample {
    /// Time before the newest sample, s (≥ 0).
    age: f32,
    /// Position, m, footstep frame.
    x: f32,
    /// Position, m, footstep frame.
    y: f32,
}

/// Numerical differentiator of the CoM position (paper, Section 5.2: "the derivatives
/// have to be determined by numerical differentiation"), see the module docs.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub(crate) struct ComVelocityEstimator {
    samples: [Sample; MAX_VELOCITY_WINDOW],
    len: usize,
}

impl Default for ComVelocityEstimator {
    fn default() -> Self {
        Self::new()
    }
}

impl ComVelocityEstimator {
    /// Empty history.
    pub const fn new() -> Self {
        ComVelocityEstimator {
            samples: [Sample {
                age: 0.0,
                x: 0.0,
                y: 0.0,
            }; MAX_VELOCITY_WINDOW],
            len: 0,
        }
    }

    /// Forgets the history.
    pub(crate) fn clear(&mut self) {
        self.len = 0;
    }

    /// Whether no sample is stored.
    #[cfg(test)]
    pub(crate) fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Appends a position (m, footstep frame) taken `dt` s after the previous one
    /// (ignored for the first sample), keeping the newest `window` samples
    /// (clamped to `2..=MAX_VELOCITY_WINDOW`). The caller guarantees a valid `dt`.
    pub(crate) fn push(&mut self, x: f32, y: f32, dt: f32, window: usize) {
        let window = window.clamp(2, MAX_VELOCITY_WINDOW);
        for s in self.samples.iter_mut() {
            s.age += dt;
        }
        self.samples.rotate_right(1);
        if let Some(newest) = self.samples.first_mut() {
            *newest = Sample { age: 0.0, x, y };
        }
        self.len = (self.len + 1).min(window);
    }

    /// Re-expresses the stored history from footstep frame `old` into `new` (both given
    /// in the same tilted frame), so the velocity is continuous across a support exchange.
    pub(crate) fn reexpress(&mut self, old: &FootstepFrame, new: &FootstepFrame) {
        for s in self.samples.iter_mut().take(self.len) {
            let (px, py) = old.to_parent(s.x, s.y);
            let (x, y) = new.to_local(px, py);
            s.x = x;
            s.y = y;
        }
    }

    /// The least-squares slope (ċ_x, ċ_y) of the stored history, m/s; (0, 0) with
    /// fewer than two samples or a degenerate time spread.
    pub(crate) fn velocity(&self) -> (f32, f32) {
        if self.len < 2 {
            return (0.0, 0.0);
        }
        let used = || self.samples.iter().take(self.len);
        let n = self.len as f32;
        let (mut sa, mut sx, mut sy) = (0.0f32, 0.0f32, 0.0f32);
        for s in used() {
            sa += s.age;
            sx += s.x;
            sy += s.y;
        }
        let (ma, mx, my) = (sa / n, sx / n, sy / n);
        let (mut saa, mut sax, mut say) = (0.0f32, 0.0f32, 0.0f32);
        for s in used() {
            let da = s.age - ma;
            saa += da * da;
            sax += da * (s.x - mx);
            say += da * (s.y - my);
        }
        if saa.is_nan() || saa <= 1e-12 {
            return (0.0, 0.0);
        }
        // Time runs opposite to age.
        let vx = -sax / saa;
        let vy = -say / saa;
        (math::finite_or(vx, 0.0), math::finite_or(vy, 0.0))
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn uniform_five_point_window_is_savitzky_golay() {
        let mut d = ComVelocityEstimator::new();
        let xs = [0.3f32, -0.1, 0.25, 0.7, 0.05];
        for x in xs {
            d.push(x, 0.0, 0.01, 5);
        }
        let sg = (-2.0 * xs[0] - xs[1] + xs[3] + 2.0 * xs[4]) / (10.0 * 0.01);
        assert!((d.velocity().0 - sg).abs() < 1e-3 * sg.abs().max(1.0));
    }

    proptest! {
        #[test]
        fn exact_for_constant_velocity_with_irregular_dt(
            dts in proptest::collection::vec(0.002f32..0.05, 8..30),
            vx in -2.0f32..2.0, vy in -2.0f32..2.0, window in 2usize..=8,
        ) {
            let mut d = ComVelocityEstimator::new();
            let mut t = 0.0f32;
            d.push(0.1, -0.2, 0.0, window);
            for dt in dts {
                t += dt;
                d.push(0.1 + vx * t, -0.2 + vy * t, dt, window);
            }
            let (ex, ey) = d.velocity();
            prop_assert!((ex - vx).abs() < 2e-3 && (ey - vy).abs() < 2e-3, "{ex} {ey}");
        }

        /// Re-expressing the history in another frame rotates the velocity by the yaw
        /// between the frames and does not otherwise change it.
        #[test]
        fn reexpression_rotates_the_velocity(
            yaw in -1.0f32..1.0, ox in -0.3f32..0.3, oy in -0.3f32..0.3,
            vx in -1.0f32..1.0, vy in -1.0f32..1.0,
        ) {
            let old = FootstepFrame { origin_x: 0.0, origin_y: 0.0, heading_cos: 1.0, heading_sin: 0.0 };
            let (s, c) = math::sin_cos(yaw);
            let new = FootstepFrame { origin_x: ox, origin_y: oy, heading_cos: c, heading_sin: s };
            let mut d = ComVelocityEstimator::new();
            for k in 0..5 {
                let t = 0.01 * k as f32;
                d.push(vx * t, vy * t, 0.01, 5);
            }
            d.reexpress(&old, &new);
            let (ex, ey) = d.velocity();
            prop_assert!((ex - (c * vx + s * vy)).abs() < 1e-3);
            prop_assert!((ey - (-s * vx + c * vy)).abs() < 1e-3);
        }
    }

    #[test]
    fn frame_round_trip() {
        let (s, c) = math::sin_cos(0.7);
        let f = FootstepFrame {
            origin_x: 0.2,
            origin_y: -0.1,
            heading_cos: c,
            heading_sin: s,
        };
        let (x, y) = f.to_local(0.5, 0.4);
        let (px, py) = f.to_parent(x, y);
        assert!((px - 0.5).abs() < 1e-6 && (py - 0.4).abs() < 1e-6);
    }

    #[test]
    fn too_few_samples_give_zero_velocity() {
        let mut d = ComVelocityEstimator::new();
        assert_eq!(d.velocity(), (0.0, 0.0));
        d.push(1.0, 1.0, 0.01, 5);
        assert_eq!(d.velocity(), (0.0, 0.0));
        d.clear();
        assert!(d.is_empty());
    }
}
