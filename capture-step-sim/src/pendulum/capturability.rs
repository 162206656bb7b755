//! N-step capturability of the pendulum biped (Koolen, De Boer, Smith, Pratt, Pratt,
//! "Capturability-based analysis and control of legged locomotion, Part 1", IJRR 2012),
//! with the world's foot, step limits and minimum step time.
//!
//! Per axis the LIPM's divergent component is the capture point ξ = x + ẋ/C (relative
//! to the support foot), and ξ̇ = C(ξ − p) for a ZMP p within the foot, |p| ≤ r. A state
//! is *0-step capturable* if |ξ| ≤ r. It is *N-step capturable* if, stepping no earlier
//! than the first-step delay t₁ (and every later step no earlier than the minimum step
//! duration after the one before), some footstep within the limits puts ξ into the
//! (N−1)-step region of the new foot. Koolen et al. derive
//! d_N = (d_{N−1} + ℓ − r)·e^{−CΔt} + r for a symmetric circle of step length ℓ; here the
//! step set is an interval per axis and side (sagittal: [−ℓ, ℓ]; lateral: the new foot on
//! the CoM side of the old one, at a width in [w_min, w_max], so the regions alternate
//! between the feet), and the recursion is the interval version of the same formula:
//!
//! with e = e^{Ct}, the capture point reachable at time t from ξ spans
//! [r + (ξ − r)e, −r + (ξ + r)e]; it meets a target interval [L, H] iff
//! ξ ∈ [−r + (L + r)/e, r + (H − r)/e]. Waiting longer only shrinks this towards the
//! 0-step region [−r, r], so the region for a first step at t₁ is the hull of [−r, r]
//! and the interval at e₁ = e^{Ct₁}.
//!
//! Each axis is treated on its own (they share the step times in reality), so this is
//! an *upper bound* on what any controller can recover — the right yardstick for the
//! controllers, and the world's fall criterion: outside it, a fall is certain.

use super::WorldLimits;
use capture_step_core::joints::Side;

/// A closed interval [lo, hi] of capture-point positions relative to a foot, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// Lower end, m.
    pub lo: f64,
    /// Upper end, m.
    pub hi: f64,
}

impl Interval {
    /// Whether `x` lies in the interval (with a 1 µm tolerance).
    pub fn contains(&self, x: f64) -> bool {
        x >= self.lo - 1e-6 && x <= self.hi + 1e-6
    }
}

/// One axis: ZMP half-range and the footstep interval for each support side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisModel {
    /// C, 1/s.
    pub pendulum_constant: f64,
    /// r: the ZMP stays within [−r, r] of the foot, m.
    pub zmp_half_range: f64,
    /// Where the next foot may go relative to the current one when the right foot
    /// (λ = +1) supports, m.
    pub step_on_right_support: Interval,
    /// The same when the left foot (λ = −1) supports, m.
    pub step_on_left_support: Interval,
    /// Minimum time between two exchanges, s.
    pub min_step_duration: f64,
}

impl AxisModel {
    /// The sagittal axis of `limits`.
    pub fn sagittal(limits: &WorldLimits) -> Self {
        let step = Interval {
            lo: -limits.max_sagittal_step,
            hi: limits.max_sagittal_step,
        };
        AxisModel {
            pendulum_constant: limits.pendulum_constant,
            zmp_half_range: limits.foot_half_length,
            step_on_right_support: step,
            step_on_left_support: step,
            min_step_duration: limits.min_step_duration,
        }
    }

    /// The lateral axis of `limits`: on right support the left foot steps to +y.
    pub fn lateral(limits: &WorldLimits) -> Self {
        AxisModel {
            pendulum_constant: limits.pendulum_constant,
            zmp_half_range: limits.foot_half_width,
            step_on_right_support: Interval {
                lo: limits.min_step_width,
                hi: limits.max_step_width,
            },
            step_on_left_support: Interval {
                lo: -limits.max_step_width,
                hi: -limits.min_step_width,
            },
            min_step_duration: limits.min_step_duration,
        }
    }

    fn steps(&self, support: Side) -> Interval {
        match support {
            Side::Right => self.step_on_right_support,
            Side::Left => self.step_on_left_support,
        }
    }

    /// The region capturable with one more step taken no earlier than `first_step_delay`
    /// from support `support`, given the region `next` of the following support foot.
    pub fn one_step_region(
        &self,
        support: Side,
        first_step_delay: f64,
        next: Interval,
    ) -> Interval {
        let r = self.zmp_half_range;
        let steps = self.steps(support);
        let target = Interval {
            lo: steps.lo + next.lo,
            hi: steps.hi + next.hi,
        };
        let e = libm::exp(self.pendulum_constant * first_step_delay.max(0.0));
        let reach = Interval {
            lo: -r + (target.lo + r) / e,
            hi: r + (target.hi - r) / e,
        };
        if reach.lo > reach.hi {
            return Interval { lo: -r, hi: r };
        }
        Interval {
            lo: reach.lo.min(-r),
            hi: reach.hi.max(r),
        }
    }

    /// The N-step regions for both supports, with every step at the minimum duration
    /// after the previous exchange: `[right, left]`.
    pub fn n_step_regions(&self, steps: usize) -> [Interval; 2] {
        let r = self.zmp_half_range;
        let mut right = Interval { lo: -r, hi: r };
        let mut left = right;
        for _ in 0..steps {
            let new_right = self.one_step_region(Side::Right, self.min_step_duration, left);
            let new_left = self.one_step_region(Side::Left, self.min_step_duration, right);
            right = new_right;
            left = new_left;
        }
        [right, left]
    }
}

/// Number of steps that stands in for N = ∞ (the regions converge geometrically; at the
/// reference numbers they change by < 1 µm after 30 steps).
pub const STEPS_FOR_INFINITY: usize = 60;

/// Precomputed ∞-step regions of both axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CaptureRegions {
    /// The sagittal model.
    pub sagittal: AxisModel,
    /// The lateral model.
    pub lateral: AxisModel,
    /// ∞-step regions after an exchange, sagittal, `[right, left]`.
    sagittal_tail: [Interval; 2],
    /// ∞-step regions after an exchange, lateral, `[right, left]`.
    lateral_tail: [Interval; 2],
}

fn tail(regions: &[Interval; 2], support: Side) -> Interval {
    match support {
        Side::Right => regions[0],
        Side::Left => regions[1],
    }
}

impl CaptureRegions {
    /// The regions of `limits`.
    pub fn new(limits: &WorldLimits) -> Self {
        let sagittal = AxisModel::sagittal(limits);
        let lateral = AxisModel::lateral(limits);
        CaptureRegions {
            sagittal,
            lateral,
            sagittal_tail: sagittal.n_step_regions(STEPS_FOR_INFINITY),
            lateral_tail: lateral.n_step_regions(STEPS_FOR_INFINITY),
        }
    }

    /// The ∞-step capture region of each axis for the current support and the delay
    /// until the first step may happen: `[sagittal, lateral]`.
    pub fn regions(&self, support: Side, first_step_delay: f64) -> [Interval; 2] {
        let next = support.other();
        [
            self.sagittal.one_step_region(
                support,
                first_step_delay,
                tail(&self.sagittal_tail, next),
            ),
            self.lateral
                .one_step_region(support, first_step_delay, tail(&self.lateral_tail, next)),
        ]
    }

    /// Whether the capture point `capture_point` (relative to the support foot, m) is
    /// ∞-step capturable in both axes.
    pub fn capturable(
        &self,
        capture_point: [f64; 2],
        support: Side,
        first_step_delay: f64,
    ) -> bool {
        let [sag, lat] = self.regions(support, first_step_delay);
        sag.contains(capture_point[0]) && lat.contains(capture_point[1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn symmetric_axis_matches_koolen_closed_form() {
        // d_N = (d_{N-1} + l - r) e^{-CΔt} + r, d_0 = r.
        let limits = WorldLimits::reference();
        let axis = AxisModel::sagittal(&limits);
        let (r, l, c, dt) = (
            axis.zmp_half_range,
            limits.max_sagittal_step,
            limits.pendulum_constant,
            limits.min_step_duration,
        );
        let mut d = r;
        for n in 1..10 {
            d = (d + l - r) * libm::exp(-c * dt) + r;
            let [right, left] = axis.n_step_regions(n);
            assert!(
                (right.hi - d).abs() < 1e-12 && (right.lo + d).abs() < 1e-12,
                "n={n}"
            );
            assert_eq!(right, left);
        }
    }

    #[test]
    fn simulated_capture_point_step_confirms_the_region_edge() {
        // A state just inside the one-step region is captured by stepping at t1 onto the
        // capture point's reach; just outside, even the best single step fails.
        let limits = WorldLimits::reference();
        let axis = AxisModel::sagittal(&limits);
        let r = axis.zmp_half_range;
        let zero = Interval { lo: -r, hi: r };
        let t1 = 0.2;
        let region = axis.one_step_region(Side::Right, t1, zero);
        let e = libm::exp(limits.pendulum_constant * t1);
        for (xi, ok) in [(region.hi - 1e-4, true), (region.hi + 1e-4, false)] {
            // Best effort: ZMP at the far edge (+r), then step as far as allowed.
            let xi_at_step = r + (xi - r) * e;
            let relative_to_new_foot = xi_at_step - limits.max_sagittal_step;
            assert_eq!(relative_to_new_foot <= r, ok);
        }
    }

    #[test]
    fn lateral_regions_alternate_and_cover_the_nominal_gait() {
        let limits = WorldLimits::reference();
        let regions = CaptureRegions::new(&limits);
        let [_, right] = regions.regions(Side::Right, 0.0);
        let [_, left] = regions.regions(Side::Left, 0.0);
        // Mirror images.
        assert!((right.lo + left.hi).abs() < 1e-12 && (right.hi + left.lo).abs() < 1e-12);
        // On right support the CoM side is +y: more room there than over the foot.
        assert!(right.hi > -right.lo);
        // The nominal in-place exchange state (δ, moving outward) is capturable.
        let cfg = capture_step_core::footstep::FootstepConfig::default();
        let (c, a, d) = (
            cfg.pendulum_constant as f64,
            cfg.lateral_apex_distance as f64,
            cfg.min_lateral_exchange as f64,
        );
        let xi = d + libm::sqrt(d * d - a * a);
        let _ = c;
        assert!(right.contains(xi));
    }

    #[test]
    fn delays_shrink_the_region() {
        let limits = WorldLimits::reference();
        let regions = CaptureRegions::new(&limits);
        let [s0, l0] = regions.regions(Side::Right, 0.0);
        let [s1, l1] = regions.regions(Side::Right, 0.3);
        assert!(s1.hi < s0.hi && s1.lo > s0.lo);
        assert!(l1.hi < l0.hi);
    }
}
