//! Support foot estimation with hysteresis (paper, Section 5.3).
//!
//! The lower foot of the tilted, gravity-aligned pose is the support foot. After every
//! change of the support role (and after initialisation, which counts as one) the
//! detector is *locked*: no exchange is allowed until the vertical distance between the
//! feet has exceeded the hysteresis (5 mm in the paper). Once it has, the next time the
//! swing foot is lower than the support foot the roles are exchanged. The unlock test and
//! the exchange test use the same tick's heights, so a swing foot that is already more
//! than the hysteresis below the support foot exchanges at once.
//!
//! Assumes, like the paper, a flat horizontal floor and at least one foot on it.

use crate::joints::Side;
use crate::math;

/// The support-foot detector of Section 5.3.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct SupportDetector {
    support: Side,
    locked: bool,
}

impl SupportDetector {
    /// Starts with `initial` as the support foot, locked (paper: "can be initialized
    /// with either the right or the left foot"). Locking at start keeps a robot that
    /// stands on both feet from switching on sub-hysteresis height noise.
    pub const fn new(initial: Side) -> Self {
        SupportDetector {
            support: initial,
            locked: true,
        }
    }

    /// The current support foot (its sign is the paper's λ).
    #[inline]
    pub const fn support(&self) -> Side {
        self.support
    }

    /// Whether exchanges are currently blocked by the hysteresis.
    #[inline]
    pub const fn is_locked(&self) -> bool {
        self.locked
    }

    /// One tick of the support foot estimation (paper, Section 5.3). `left_height` and
    /// `right_height` are the sole heights in the gravity-aligned tilted pose, m (any
    /// common origin); `hysteresis` in m. Returns whether the support role changed this
    /// tick. Non-finite heights change nothing.
    pub fn update(&mut self, left_height: f32, right_height: f32, hysteresis: f32) -> bool {
        let (support_height, swing_height) = match self.support {
            Side::Left => (left_height, right_height),
            Side::Right => (right_height, left_height),
        };
        let swing_above_support = swing_height - support_height;
        if !swing_above_support.is_finite() {
            return false;
        }
        if self.locked && math::abs(swing_above_support) > hysteresis {
            self.locked = false;
        }
        if !self.locked && swing_above_support < 0.0 {
            self.support = self.support.other();
            self.locked = true;
            return true;
        }
        false
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Tiny deterministic xorshift for chatter.
    struct XorShift(u32);
    impl XorShift {
        fn next_unit(&mut self) -> f32 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 17;
            self.0 ^= self.0 << 5;
            (self.0 >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0
        }
    }

    /// A synthetic stepping sequence: the swing foot lifts 4 cm in a half-sine and lands;
    /// during double support both heights chatter by up to ±2 mm (difference < 5 mm).
    #[test]
    fn stepping_sequence_exchanges_once_per_step_despite_chatter() {
        let hysteresis = 0.005;
        let mut rng = XorShift(0x1234_5678);
        let mut detector = SupportDetector::new(Side::Left);
        let mut exchanges = 0;
        let steps = 10;
        let ticks_per_phase = 25;
        // Left supports first: the right foot swings.
        let mut swing = Side::Right;
        for _ in 0..steps {
            // Swing phase.
            for k in 0..ticks_per_phase {
                let lift = 0.04 * math::sin(math::PI * k as f32 / ticks_per_phase as f32);
                let (l, r) = match swing {
                    Side::Left => (lift, 0.0),
                    Side::Right => (0.0, lift),
                };
                let ex = detector.update(
                    l + 0.0005 * rng.next_unit(),
                    r + 0.0005 * rng.next_unit(),
                    hysteresis,
                );
                if ex {
                    exchanges += 1;
                    // The exchange happens at touchdown: when the swing foot comes down.
                    assert!(
                        k > ticks_per_phase / 2,
                        "exchange while the swing foot rises"
                    );
                    assert_eq!(detector.support(), swing);
                }
            }
            // Double support with chatter below the hysteresis: the landed foot may go
            // below or above the other one arbitrarily, but no exchange may happen
            // except the one at touchdown.
            let before = exchanges;
            for _ in 0..ticks_per_phase {
                let l = 0.002 * rng.next_unit();
                let r = 0.002 * rng.next_unit();
                if detector.update(l, r, hysteresis) {
                    exchanges += 1;
                }
            }
            assert!(exchanges - before <= 1);
            // Whatever happened at touchdown, after this step the landed foot supports.
            assert_eq!(detector.support(), swing, "landed foot must be support");
            swing = swing.other();
        }
        assert_eq!(exchanges, steps, "exactly one exchange per step");
    }

    #[test]
    fn locked_until_the_difference_exceeds_the_hysteresis() {
        let mut d = SupportDetector::new(Side::Right);
        // Left 4 mm lower: locked, no exchange.
        assert!(!d.update(-0.004, 0.0, 0.005));
        assert_eq!(d.support(), Side::Right);
        // Left 6 mm lower: unlocks and exchanges in the same tick.
        assert!(d.update(-0.006, 0.0, 0.005));
        assert_eq!(d.support(), Side::Left);
        assert!(d.is_locked());
        // Right now 1 mm lower, 3 mm lower: still locked.
        assert!(!d.update(0.0, -0.001, 0.005));
        assert!(!d.update(0.0, -0.003, 0.005));
        // Right lifts 1 cm: unlocks, no exchange (left still lower).
        assert!(!d.update(0.0, 0.01, 0.005));
        assert!(!d.is_locked());
        // Right comes down to 0.1 mm below: exchange.
        assert!(d.update(0.0, -0.0001, 0.005));
        assert_eq!(d.support(), Side::Right);
    }

    #[test]
    fn initialisable_with_either_foot_and_ignores_non_finite_heights() {
        for side in [Side::Left, Side::Right] {
            let mut d = SupportDetector::new(side);
            assert_eq!(d.support(), side);
            assert!(!d.update(f32::NAN, 0.0, 0.005));
            assert!(!d.update(f32::INFINITY, f32::INFINITY, 0.005));
            assert_eq!(d.support(), side);
        }
    }

    proptest! {
        /// An exchange only happens when unlocked or when the feet are more than the
        /// hysteresis apart, and after every update the support foot is never more
        /// than the hysteresis above the swing foot.
        #[test]
        fn hysteresis_invariants(heights in proptest::collection::vec((-0.02f32..0.02, -0.02f32..0.02), 1..200)) {
            let h = 0.005;
            let mut d = SupportDetector::new(Side::Left);
            for (l, r) in heights {
                let was_locked = d.is_locked();
                let apart = (l - r).abs() > h;
                if d.update(l, r, h) {
                    prop_assert!(!was_locked || apart);
                    prop_assert!(d.is_locked());
                }
                let (sup, swing) = match d.support() { Side::Left => (l, r), Side::Right => (r, l) };
                prop_assert!(sup - swing <= h);
            }
        }
    }
}
