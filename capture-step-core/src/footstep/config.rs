//! Footstep Control's parameters (`footstep.*` in a configuration file): SI units, the
//! paper's conventions, validated once.

use super::reference::{self, ReferenceShape};
use crate::config_error::{ConfigError, check};
use crate::math;

/// How many control periods the timeline of the commanded past remembers (at
/// ρ = 10 ms, 0.32 s; `timeline.rs`). The configured latency must fit inside it with
/// room to spare (validated in [`FootstepConfig::validate`]).
pub(crate) const TIMELINE_CAPACITY: usize = 32;

/// The rectangle the ZMP offset is bounded to (support-foot frame, m).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ZmpBounds {
    /// Z_x^min, m (≤ 0).
    pub x_min: f32,
    /// Z_x^max, m (≥ 0).
    pub x_max: f32,
    /// Z_y^min, m (≤ 0).
    pub y_min: f32,
    /// Z_y^max, m (≥ 0).
    pub y_max: f32,
}

/// How the sagittal footstep is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum SagittalStepStrategy {
    /// Eq. (30) as printed: S'_x = c'_x, the step-symmetry assumption. The default.
    Symmetric,
    /// Extension (off by default, see `docs/paper-notes.md`): place the foot so that the
    /// *next* step, with zero ZMP offset, ends at the nominal exchange location after
    /// the nominal step duration. Identical to `Symmetric` on the nominal orbit; after
    /// a push it removes the excess sagittal momentum in one step instead of leaving it
    /// to the bounded ZMP.
    NextStepDeadbeat,
}

/// Every parameter of Footstep Control, SI units, the paper's conventions.
///
/// Defaults: the reference robot (NimbRo-OP2, `cap_gait` `config_xs1.yaml`) converted to
/// the paper's conventions (`docs/paper-notes.md`): C = √3.98, σ from `cap_gait`'s apex
/// velocity 0.25 m/s. Departures, explained there: c_x^max = 0.15 m (E13), a smallest
/// step width of 0.30 m (E13b), the filter's blend floor (N1) and the tipping guard (N4).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FootstepConfig {
    /// C: pendulum constant of ẍ = C²x (Eq. 13), 1/s. Fitted, not √(g/h). The
    /// lateral axis's; the sagittal axis has its own, `sagittal_pendulum_constant`.
    pub pendulum_constant: f32,
    /// C_x: the sagittal axis's own pendulum constant, 1/s, or 0 for none. The paper
    /// fits one C for both axes: 0 (the default) uses `pendulum_constant` for both. A
    /// robot whose sagittal dynamics differ from its lateral ones fits its own
    /// (`docs/paper-notes.md`, N12); then it must lie within [0.5, 20].
    pub sagittal_pendulum_constant: f32,
    /// α: lateral apex distance of the reference trajectory (Fig. 7b), m.
    pub lateral_apex_distance: f32,
    /// δ: minimal lateral support-exchange distance, m. Must exceed α.
    pub min_lateral_exchange: f32,
    /// ω: maximal lateral support-exchange distance (at |V̌_y| = 1), m. ≥ δ.
    pub max_lateral_exchange: f32,
    /// σ: sagittal support-exchange displacement at V̌_x = 1 (Fig. 7a), m.
    pub sagittal_exchange: f32,
    /// g_y: how far (m) the motion generator moves the lateral footstep S'_y per unit
    /// of lateral amplitude A_y, the divisor of Eq. (33), or 0 for none. The paper
    /// divides by ω − δ, the widening of the nominal exchange per unit V̌_y: 0 (the
    /// default) does that. A gait whose nominal exchange widens much less per unit A_y
    /// than its swing foot moves within a step gets a lateral gain 1/(ω − δ) too large
    /// by that ratio (`docs/paper-notes.md`, N16); then set the foot's own gain, within
    /// [0.005, 0.5] m.
    pub lateral_footstep_gain: f32,
    /// g_x: how far (m) the motion generator moves the sagittal footstep S'_x per unit
    /// of sagittal amplitude A_x, the divisor of Eq. (32), or 0 for none. The paper
    /// divides S'_x by σ, the nominal exchange displacement per unit V̌_x: 0 (the
    /// default) does that, A_x = S'_x/σ. Set (within [0.005, 0.5] m), A_x =
    /// V̌_x + (S'_x − V̌_x·σ)/g_x: the nominal step still maps to A_x = V̌_x, a deviation
    /// from it by the foot's own gain (`docs/paper-notes.md`, N16).
    pub sagittal_footstep_gain: f32,
    /// ρ: control period, s.
    pub control_period: f32,
    /// l: latency compensated by the predictive filter, s.
    pub latency: f32,
    /// k: gain of the deviation factor f_d (Eq. 26), per unit of ‖rx − mx‖.
    pub filter_gain: f32,
    /// ε: step-noise suppression time (Eq. 25), s.
    pub step_noise_time: f32,
    /// b_min: floor of the deviation factor f_d in the blend b = f_s·clamp(f_d, b_min, 1)
    /// (extension: keeps the unstable LIPM model from drifting off a noise-free
    /// measurement; 0 gives the printed filter). See [`blend_factor`](super::filter::blend_factor).
    pub filter_min_blend: f32,
    /// Bounds of the ZMP offset Z (support frame), m.
    pub zmp_bounds: ZmpBounds,
    /// Horizon floor h of Eqs. (27) and (29), s: within the last h of a step the ZMP
    /// aims at the nominal trajectory h ahead instead of at the exchange, which bounds
    /// its gain on an error (see [`zmp_offset_to_reach`](super::balance::zmp_offset_to_reach)).
    pub zmp_horizon_floor: f32,
    /// c_x^max: sagittal CoM distance at which a step is due (Fig. 10b), m (±).
    pub sagittal_com_limit: f32,
    /// Guard Eq. (27) against tipping (Fig. 10d tested about the foot's far edge, and a
    /// lateral ZMP that would itself tip the CoM limited): see
    /// `footstep::balance::tipping_guarded_lateral_zmp`. `false` gives Eq. (27) as printed.
    pub lateral_tipping_guard: bool,
    /// The guard's margin: how far (m) the lateral capture point must stay on the CoM's
    /// side of the lateral ZMP.
    pub tipping_guard_margin: f32,
    /// Step time when the CoM tips over the support foot (Fig. 10d), s.
    pub tipping_step_time: f32,
    /// T_max: the largest step time ever returned, s (≥ tipping step time).
    pub max_step_time: f32,
    /// Largest sagittal distance between the feet, m.
    pub max_sagittal_step: f32,
    /// Smallest lateral distance between the feet (no leg crossing), m.
    pub min_step_width: f32,
    /// Largest lateral distance between the feet, m.
    pub max_step_width: f32,
    /// How the sagittal footstep is chosen (Eq. 30 or the deadbeat extension).
    pub sagittal_step: SagittalStepStrategy,
    /// How long (s) the filter's model may stand on the foot of an executed support
    /// exchange that the measured support foot does not show yet, before the
    /// measurement is believed (the model is reset to it, flagged). Covers a support
    /// detection slower than the configured latency.
    pub exchange_tolerance: f32,
    /// How far (0 = not at all, 1 = fully) the filter's model is moved, at each support
    /// exchange the measurement shows, from where the commanded footstep lands to where
    /// the measurement says the new foot is (the jump of the measured state between the
    /// two frames). 0 trusts the motion side to realise the footstep exactly (a world
    /// that does); on a robot whose gait realises steps only approximately, the
    /// measurement knows better, at the price of its noise.
    pub measured_landing_weight: f32,
    /// Closed loop (capture steps) if true; open loop (A = V̌, T = Ť) if false: the
    /// [`Controller`](crate::Controller)'s initial choice, switched at run time by
    /// `Controller::set_closed_loop` and passed to each update as
    /// `FootstepInput::closed_loop`.
    pub closed_loop: bool,
}

impl Default for FootstepConfig {
    fn default() -> Self {
        let pendulum_constant = math::sqrt(3.98);
        let (alpha, delta) = (0.1746, 0.1969);
        // cap_gait's Sigma is the sagittal apex velocity at V̌_x = 1 (0.25 m/s); the
        // exchange displacement of that symmetric step is v·sinh(Cτ)/C.
        let tau = math::acosh(delta / alpha) / pendulum_constant;
        let sagittal_exchange = 0.25 * math::sinh(pendulum_constant * tau) / pendulum_constant;
        FootstepConfig {
            pendulum_constant,
            sagittal_pendulum_constant: 0.0,
            lateral_apex_distance: alpha,
            min_lateral_exchange: delta,
            max_lateral_exchange: 0.225,
            sagittal_exchange,
            lateral_footstep_gain: 0.0,
            sagittal_footstep_gain: 0.0,
            control_period: 0.01,
            latency: 0.01,
            filter_gain: 0.5,
            step_noise_time: 0.07,
            filter_min_blend: 0.1,
            zmp_bounds: ZmpBounds {
                x_min: -0.06,
                x_max: 0.06,
                y_min: -0.03,
                y_max: 0.03,
            },
            zmp_horizon_floor: 0.1,
            sagittal_com_limit: 0.15,
            lateral_tipping_guard: true,
            tipping_guard_margin: 0.01,
            tipping_step_time: 2.0,
            max_step_time: 2.0,
            max_sagittal_step: 0.30,
            min_step_width: 0.30,
            max_step_width: 0.50,
            sagittal_step: SagittalStepStrategy::Symmetric,
            exchange_tolerance: 0.1,
            measured_landing_weight: 0.0,
            closed_loop: true,
        }
    }
}

impl FootstepConfig {
    /// Checks every parameter and every relation between them; the error names the
    /// first offending parameter and why.
    pub fn validate(&self) -> Result<(), ConfigError> {
        // C = √(g/h): a CoM height between 2.5 cm and 39 m.
        check::range(
            "footstep.pendulum_constant",
            self.pendulum_constant,
            0.5,
            20.0,
        )?;
        if self.sagittal_pendulum_constant != 0.0 {
            check::range(
                "footstep.sagittal_pendulum_constant",
                self.sagittal_pendulum_constant,
                0.5,
                20.0,
            )?;
        }
        check::range(
            "footstep.lateral_apex_distance",
            self.lateral_apex_distance,
            0.005,
            1.0,
        )?;
        check::range(
            "footstep.min_lateral_exchange",
            self.min_lateral_exchange,
            0.005,
            1.0,
        )?;
        check::exceeds(
            "footstep.min_lateral_exchange",
            self.min_lateral_exchange,
            "footstep.lateral_apex_distance",
            self.lateral_apex_distance,
        )?;
        check::range(
            "footstep.max_lateral_exchange",
            self.max_lateral_exchange,
            0.005,
            1.0,
        )?;
        check::exceeds(
            "footstep.max_lateral_exchange",
            self.max_lateral_exchange,
            "footstep.min_lateral_exchange",
            self.min_lateral_exchange,
        )?;
        // ω − δ divides the lateral amplitude (Eq. 33): 1 mm of it at least.
        if self.max_lateral_exchange - self.min_lateral_exchange < 1e-3 {
            return Err(check::invalid(
                "footstep.max_lateral_exchange",
                self.max_lateral_exchange,
                "must exceed footstep.min_lateral_exchange by at least 1 mm (Eq. 33 divides by ω − δ)",
            ));
        }
        if self.lateral_footstep_gain != 0.0 {
            check::range(
                "footstep.lateral_footstep_gain",
                self.lateral_footstep_gain,
                0.005,
                0.5,
            )?;
        }
        if self.sagittal_footstep_gain != 0.0 {
            check::range(
                "footstep.sagittal_footstep_gain",
                self.sagittal_footstep_gain,
                0.005,
                0.5,
            )?;
        }
        // σ divides the sagittal amplitude (Eq. 32).
        check::range(
            "footstep.sagittal_exchange",
            self.sagittal_exchange,
            0.001,
            1.0,
        )?;
        check::range("footstep.control_period", self.control_period, 1e-4, 0.1)?;
        check::range("footstep.latency", self.latency, 0.0, 0.5)?;
        let longest_latency = (TIMELINE_CAPACITY - 4) as f32 * self.control_period;
        if self.latency > longest_latency {
            return Err(check::invalid(
                "footstep.latency",
                self.latency,
                "must not exceed 28·footstep.control_period (the commanded past footstep control keeps)",
            ));
        }
        check::range(
            "footstep.exchange_tolerance",
            self.exchange_tolerance,
            self.control_period,
            1.0,
        )?;
        check::range(
            "footstep.measured_landing_weight",
            self.measured_landing_weight,
            0.0,
            1.0,
        )?;
        // k per unit of ‖rx − mx‖ (m, m/s): f_d reaches 1 at 1 cm for k = 100.
        check::range("footstep.filter_gain", self.filter_gain, 0.0, 100.0)?;
        check::range("footstep.step_noise_time", self.step_noise_time, 1e-3, 1.0)?;
        check::range("footstep.filter_min_blend", self.filter_min_blend, 0.0, 1.0)?;
        // A foot of at most 1 m by 1 m.
        let z = &self.zmp_bounds;
        check::range("footstep.zmp_bounds.x_min", z.x_min, -0.5, 0.0)?;
        check::range("footstep.zmp_bounds.x_max", z.x_max, 0.0, 0.5)?;
        check::range("footstep.zmp_bounds.y_min", z.y_min, -0.5, 0.0)?;
        check::range("footstep.zmp_bounds.y_max", z.y_max, 0.0, 0.5)?;
        check::range(
            "footstep.zmp_horizon_floor",
            self.zmp_horizon_floor,
            self.control_period,
            1.0,
        )?;
        check::range(
            "footstep.sagittal_com_limit",
            self.sagittal_com_limit,
            0.01,
            1.0,
        )?;
        check::range(
            "footstep.tipping_guard_margin",
            self.tipping_guard_margin,
            0.0,
            0.2,
        )?;
        check::range("footstep.max_step_time", self.max_step_time, 0.05, 10.0)?;
        check::range(
            "footstep.tipping_step_time",
            self.tipping_step_time,
            self.control_period,
            10.0,
        )?;
        check::not_above(
            "footstep.tipping_step_time",
            self.tipping_step_time,
            "footstep.max_step_time",
            self.max_step_time,
        )?;
        check::range(
            "footstep.max_sagittal_step",
            self.max_sagittal_step,
            0.01,
            2.0,
        )?;
        check::range("footstep.min_step_width", self.min_step_width, 0.01, 2.0)?;
        check::range("footstep.max_step_width", self.max_step_width, 0.01, 2.0)?;
        check::not_above(
            "footstep.min_step_width",
            self.min_step_width,
            "footstep.max_step_width",
            self.max_step_width,
        )?;
        // The nominal step (walking in place, 2τ_δ) must last at least two control
        // periods and at most T_max: a shorter one cannot be realised by a sampled loop,
        // a longer one is never commanded.
        let in_place = self.in_place_step_duration();
        if !(in_place >= 2.0 * self.control_period && in_place <= self.max_step_time) {
            return Err(check::invalid(
                "footstep.min_lateral_exchange",
                self.min_lateral_exchange,
                "with footstep.lateral_apex_distance and footstep.pendulum_constant gives a nominal step 2·acosh(δ/α)/C outside [2·footstep.control_period, footstep.max_step_time]",
            ));
        }
        // The nominal gait must fit inside the step limits, or A = V̌ could not be realised.
        if 2.0 * self.sagittal_exchange > self.max_sagittal_step {
            return Err(check::invalid(
                "footstep.max_sagittal_step",
                self.max_sagittal_step,
                "must be at least 2·footstep.sagittal_exchange (the nominal full step)",
            ));
        }
        if 2.0 * self.min_lateral_exchange < self.min_step_width {
            return Err(check::invalid(
                "footstep.min_step_width",
                self.min_step_width,
                "must not exceed 2·footstep.min_lateral_exchange (the nominal step width)",
            ));
        }
        if 2.0 * self.max_lateral_exchange > self.max_step_width {
            return Err(check::invalid(
                "footstep.max_step_width",
                self.max_step_width,
                "must be at least 2·footstep.max_lateral_exchange (the widest nominal step)",
            ));
        }
        Ok(())
    }

    /// The reference-trajectory shape (C, α, δ, ω, σ).
    pub fn shape(&self) -> ReferenceShape {
        ReferenceShape {
            pendulum_constant: self.pendulum_constant,
            sagittal_pendulum_constant: if self.sagittal_pendulum_constant == 0.0 {
                self.pendulum_constant
            } else {
                self.sagittal_pendulum_constant
            },
            lateral_apex_distance: self.lateral_apex_distance,
            min_lateral_exchange: self.min_lateral_exchange,
            max_lateral_exchange: self.max_lateral_exchange,
            sagittal_exchange: self.sagittal_exchange,
            lateral_footstep_gain: if self.lateral_footstep_gain == 0.0 {
                self.max_lateral_exchange - self.min_lateral_exchange
            } else {
                self.lateral_footstep_gain
            },
            sagittal_footstep_gain: self.sagittal_footstep_gain,
        }
    }

    /// The nominal duration of a step in place, 2τ_δ (s): τ of Eq. (23) at ξ_y = δ,
    /// twice, acosh(δ/α)/C each (the shortest nominal step).
    pub(crate) fn in_place_step_duration(&self) -> f32 {
        let shape = self.shape();
        2.0 * reference::time_from_apex(&shape, shape.min_lateral_exchange)
    }

    /// The largest |A_x| balance control can return (the sagittal step limit), 1:
    /// max step/σ on the printed Eq. (32), 1 + (max step + σ)/g_x with a sagittal
    /// footstep gain.
    pub fn max_sagittal_amplitude(&self) -> f32 {
        if self.sagittal_footstep_gain == 0.0 {
            self.max_sagittal_step / self.sagittal_exchange
        } else {
            1.0 + (self.max_sagittal_step + self.sagittal_exchange) / self.sagittal_footstep_gain
        }
    }
}
