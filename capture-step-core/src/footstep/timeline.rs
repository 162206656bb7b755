//! The commanded past: what footstep control told the motion side over the last few
//! control periods, so that a delayed measurement can be brought up to the present.
//!
//! The paper's predictive filter (Fig. 9) predicts the measured state ahead by the
//! latency l with the ZMP commanded last. Around a support exchange that is not
//! enough: the measurement still describes the old support foot for l seconds after
//! the motion side has put the new one down, and in that window the commanded ZMP and
//! footstep changed. The `Timeline` keeps, for each of the last `CAPACITY` (32) control
//! periods, the support foot it was commanded for, the ZMP offset Z that acted and, if
//! the motion side executed a support exchange inside it, when and with which footstep
//! S'. Integrating the LIPM along it (`Timeline::integrate`) carries a state
//! from any instant of that window to any later one, across exchanges, in the frame
//! of the support foot at the end. The design is in `docs/paper-notes.md`, "Latency
//! and the support exchange".

use super::balance::Offset2;
use super::lipm::{self, PendulumConstants};
use crate::joints::Side;
use crate::math;
use crate::types::{ComState, Zmp};

use super::config::FootstepConfig;
use super::config::TIMELINE_CAPACITY as CAPACITY;

/// Rounding allowance on ages (sums of f32 durations), s.
const AGE_EPSILON: f32 = 1e-6;

/// The step limits a footstep is realised within (the same as the world's or the
/// motion generator's): |F_x| ≤ max sagittal step, λF_y ∈ [min width, max width].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub(crate) struct StepLimits {
    /// Largest sagittal distance between the feet, m.
    pub max_sagittal_step: f32,
    /// Smallest lateral distance between the feet, m.
    pub min_step_width: f32,
    /// Largest lateral distance between the feet, m.
    pub max_step_width: f32,
}

impl StepLimits {
    /// The step limits of a configuration.
    pub(crate) fn of(cfg: &FootstepConfig) -> StepLimits {
        StepLimits {
            max_sagittal_step: cfg.max_sagittal_step,
            min_step_width: cfg.min_step_width,
            max_step_width: cfg.max_step_width,
        }
    }

    /// A foot position F relative to the foot `support` brought within the limits
    /// (NaN maps into them).
    pub(crate) fn clamp(&self, location: &Offset2, support: Side) -> Offset2 {
        self.landing(&ComState::default(), location, support)
    }

    /// Where the new support foot lands, in the frame of the old one (`support`): the
    /// CoM at the exchange plus the footstep S' relative to it, within the step limits.
    /// Bounded whatever the inputs (NaN maps into the limits).
    pub(crate) fn landing(
        &self,
        com_at_exchange: &ComState,
        footstep: &Offset2,
        support: Side,
    ) -> Offset2 {
        let lambda = support.sign();
        let x = com_at_exchange.x + footstep.x;
        let y = lambda * (com_at_exchange.y + footstep.y);
        Offset2 {
            x: math::clamp(
                if x.is_nan() { 0.0 } else { x },
                -self.max_sagittal_step,
                self.max_sagittal_step,
            ),
            y: lambda
                * math::clamp(
                    if y.is_nan() { self.min_step_width } else { y },
                    self.min_step_width,
                    self.max_step_width,
                ),
        }
    }
}

/// One past control period as it was commanded.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub(crate) struct Period {
    /// Its length, s.
    pub duration: f32,
    /// The support foot the period's command was computed for.
    pub support: Side,
    /// The ZMP offset Z commanded for it (frame of `support`).
    pub zmp: Zmp,
    /// The footstep S' (relative to the CoM at the exchange) commanded for it.
    pub footstep: Offset2,
    /// If the motion side executed a support exchange inside the period: the time from
    /// the period's start to it, s. After it the ZMP sits at the new foot (Z = 0).
    pub exchange_after: Option<f32>,
}

/// The last [`CAPACITY`] control periods, newest last; ages are counted back from the
/// end of the newest one ("now").
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub(crate) struct Timeline {
    periods: [Period; CAPACITY],
    /// Index of the newest period.
    newest: usize,
    /// How many periods are held.
    len: usize,
}

impl Default for Timeline {
    fn default() -> Self {
        Timeline {
            periods: [Period::default(); CAPACITY],
            newest: 0,
            len: 0,
        }
    }
}

/// A state carried along the timeline: the CoM state and the support foot whose
/// frame it is expressed in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct FramedState {
    /// The CoM state, frame of `support`.
    pub com: ComState,
    /// The support foot.
    pub support: Side,
}

impl Timeline {
    /// Forgets everything.
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Appends the period that just ended.
    pub fn push(&mut self, period: Period) {
        self.newest = (self.newest + 1) % CAPACITY;
        if let Some(slot) = self.periods.get_mut(self.newest) {
            *slot = period;
        }
        self.len = (self.len + 1).min(CAPACITY);
    }

    /// The `i`-th newest period (0 = newest) and the age of its end, s.
    fn nth_newest(&self, i: usize) -> Option<&Period> {
        if i >= self.len {
            return None;
        }
        let index = (self.newest + CAPACITY - i) % CAPACITY;
        self.periods.get(index)
    }

    /// Records a support exchange the motion side executed `age` seconds ago (s before
    /// the end of the newest period), if a held period covers that instant and was
    /// commanded for the foot that is leaving. Returns whether it was recorded.
    pub fn record_exchange(&mut self, age: f32, leaving: Side) -> bool {
        let mut end_age = 0.0f32;
        for i in 0..self.len {
            let index = (self.newest + CAPACITY - i) % CAPACITY;
            let Some(p) = self.periods.get_mut(index) else {
                return false;
            };
            let start_age = end_age + p.duration;
            if age <= start_age || i + 1 == self.len {
                if p.support != leaving || p.exchange_after.is_some() {
                    return false;
                }
                p.exchange_after = Some(math::clamp(start_age - age, 0.0, p.duration));
                return true;
            }
            end_age = start_age;
        }
        false
    }

    /// Removes the first exchange recorded at an age below `age` (s) that brought
    /// `arriving` into support, and returns its footstep S'. Used when the measurement
    /// shows an exchange earlier than the motion side executed it.
    pub fn take_exchange_younger_than(&mut self, age: f32, arriving: Side) -> Option<Offset2> {
        let mut end_age = 0.0f32;
        // Oldest first: walk to the oldest period younger than `age`.
        let mut found = None;
        for i in 0..self.len {
            let Some(p) = self.nth_newest(i) else { break };
            let start_age = end_age + p.duration;
            if let Some(after) = p.exchange_after {
                let exchange_age = start_age - after;
                if exchange_age < age + AGE_EPSILON && p.support.other() == arriving {
                    found = Some(i);
                }
            }
            end_age = start_age;
        }
        let i = found?;
        let index = (self.newest + CAPACITY - i) % CAPACITY;
        let p = self.periods.get_mut(index)?;
        p.exchange_after = None;
        Some(p.footstep)
    }

    /// The youngest recorded exchange: its age (s before now) and the ZMP offset that
    /// acted before it.
    pub fn latest_exchange(&self) -> Option<(f32, Zmp)> {
        let mut end_age = 0.0f32;
        for i in 0..self.len {
            let p = self.nth_newest(i)?;
            let start_age = end_age + p.duration;
            if let Some(after) = p.exchange_after {
                return Some((start_age - after, p.zmp));
            }
            end_age = start_age;
        }
        None
    }

    /// The footstep S' commanded last for a step off `support`, if a held period was
    /// commanded for that foot.
    pub fn latest_footstep_off(&self, support: Side) -> Option<Offset2> {
        (0..self.len)
            .filter_map(|i| self.nth_newest(i))
            .find(|p| p.support == support)
            .map(|p| p.footstep)
    }

    /// Carries `state` from age `from` to age `to` (s back from now, `from ≥ to ≥ 0`)
    /// along the commanded periods: the LIPM (Eq. 20) under each period's ZMP offset,
    /// relocated at each recorded exchange to where that step's footstep lands
    /// ([`StepLimits::landing`]). A period commanded for the other foot than the state's
    /// (an exchange the state has not seen yet, or saw earlier) acts with Z = 0. The
    /// part older than the timeline acts with Z = 0. Returns the landing of the last
    /// exchange crossed (the new foot in the old foot's frame), if any.
    pub fn integrate(
        &self,
        pendulum_constant: PendulumConstants,
        limits: &StepLimits,
        state: &mut FramedState,
        from: f32,
        to: f32,
    ) -> Option<Offset2> {
        let mut crossed = None;
        if from.is_nan() || to.is_nan() || from <= to {
            return crossed;
        }
        // The newest `count` periods reach back to `from` (or all there are).
        let mut total = 0.0f32;
        let mut count = 0;
        while count < self.len && total + AGE_EPSILON < from {
            if let Some(p) = self.nth_newest(count) {
                total += p.duration;
            }
            count += 1;
        }
        let mut now = from;
        if now > total {
            let t = now - total.max(to);
            state.com = free(pendulum_constant, &state.com, &Zmp::default(), t);
            now -= t;
        }
        let mut start_age = total;
        for i in (0..count).rev() {
            let Some(p) = self.nth_newest(i) else {
                continue;
            };
            let end_age = start_age - p.duration;
            if now > end_age && now <= start_age + AGE_EPSILON {
                // Within this period: from `now` down to max(end_age, to).
                let stop = end_age.max(to);
                let exchange_age = p.exchange_after.map(|after| start_age - after);
                let on_this_foot = state.support == p.support;
                match exchange_age {
                    // An exchange the state has not crossed yet, within [stop, now] (ages
                    // are sums of durations: allow for rounding at the ends).
                    Some(e)
                        if on_this_foot && e <= now + AGE_EPSILON && e >= stop - AGE_EPSILON =>
                    {
                        let before = (now - e).max(0.0);
                        state.com = free(pendulum_constant, &state.com, &p.zmp, before);
                        let landing = limits.landing(&state.com, &p.footstep, p.support);
                        state.com.x -= landing.x;
                        state.com.y -= landing.y;
                        state.support = p.support.other();
                        crossed = Some(landing);
                        let after = (now - before - stop).max(0.0);
                        state.com = free(pendulum_constant, &state.com, &Zmp::default(), after);
                    }
                    // The period's command acts on the foot it was computed for, and only
                    // until its exchange.
                    Some(e) if on_this_foot && e > now => {
                        state.com =
                            free(pendulum_constant, &state.com, &Zmp::default(), now - stop);
                    }
                    _ => {
                        let z = if on_this_foot { p.zmp } else { Zmp::default() };
                        state.com = free(pendulum_constant, &state.com, &z, now - stop);
                    }
                }
                now = stop;
            }
            start_age = end_age;
            if now <= to {
                break;
            }
        }
        crossed
    }
}

/// The LIPM over `t` seconds (Eq. 20), nothing for `t ≤ 0`.
fn free(pendulum_constant: PendulumConstants, com: &ComState, zmp: &Zmp, t: f32) -> ComState {
    if t > 0.0 {
        lipm::predict(pendulum_constant, com, zmp, t)
    } else {
        *com
    }
}
