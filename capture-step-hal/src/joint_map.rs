//! The joint map: which servo drives which joint of the core's generic joint set, and
//! the conversions between the core's joint angles and the servos' counts.
//!
//! # Frames and units
//! - *Generic* angles are the core's ([`capture_step_core::joints`]): rad, right-hand
//!   rotations about the joint axes in the zero pose. [`JointLimits`] are generic.
//! - *Hardware* angles are a servo's own: rad, 0 at the centre count 2048, positive
//!   towards higher counts. `hardware = sign · generic + offset`
//!   ([`JointCalibration`]), per servo.
//! - Counts: Goal / Present Position register values, 4096 per revolution, 0–4095 in
//!   position mode ([`Model::rad_to_counts`], [`Model::counts_to_rad`]).
//!
//! A joint may have a second servo (a paired joint, two servos on one axis): both get
//! the joint's target through their own calibrations; the joint's measured angle is the
//! first servo's, or the second's when the first did not answer.
//!
//! Joints of the core that are not in the map (a robot without a head) are not
//! measured: the board loop reports their last target as their angle, as if an ideal
//! servo followed it. The twelve leg joints must be mapped: state estimation needs them.

use core::fmt;

use capture_step_core::joints::{JOINT_COUNT, LEG_JOINTS};
use capture_step_core::{JointArray, JointCalibration, JointId, JointTargets};
use heapless::Vec;

use crate::dynamixel::bus::{MAX_SERVOS, Servo};
use crate::dynamixel::models::{Model, Protocol};

/// The largest servo ID a joint map accepts (253–255 are reserved or broadcast).
pub const MAX_SERVO_ID: u8 = 252;

/// Default largest disagreement of the two servos of a paired joint before it is
/// flagged, in rad (generic).
pub const DEFAULT_PAIR_TOLERANCE: f32 = 0.1;

/// One servo of a joint.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ServoBinding {
    /// Its ID on the bus (0–252).
    pub id: u8,
    /// Its model.
    pub model: Model,
    /// `hardware = sign · generic + offset` (rad); sign ±1.
    pub calibration: JointCalibration,
}

impl ServoBinding {
    /// A servo with the identity calibration.
    pub const fn new(id: u8, model: Model) -> Self {
        Self {
            id,
            model,
            calibration: JointCalibration {
                sign: 1.0,
                offset: 0.0,
            },
        }
    }

    /// The same servo with calibration `sign`, `offset` (rad).
    pub const fn calibrated(mut self, sign: f32, offset: f32) -> Self {
        self.calibration = JointCalibration { sign, offset };
        self
    }
}

/// A joint's range of motion in the generic frame, rad (`min < max`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct JointLimits {
    /// Lower bound, rad.
    pub min: f32,
    /// Upper bound, rad.
    pub max: f32,
}

impl JointLimits {
    /// `[min, max]`, rad.
    pub const fn new(min: f32, max: f32) -> Self {
        Self { min, max }
    }
}

/// One joint of the map.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct JointBinding {
    /// The core's joint.
    pub joint: JointId,
    /// The servo that drives it and measures it.
    pub servo: ServoBinding,
    /// A second servo on the same axis (driven alike; measures only when the first
    /// does not answer).
    pub second: Option<ServoBinding>,
    /// Range of motion, generic rad: targets are clamped to it before they are sent.
    pub limits: JointLimits,
}

impl JointBinding {
    /// A joint driven by one servo.
    pub const fn new(joint: JointId, servo: ServoBinding, limits: JointLimits) -> Self {
        Self {
            joint,
            servo,
            second: None,
            limits,
        }
    }

    /// The same joint with a second servo.
    pub const fn paired(mut self, second: ServoBinding) -> Self {
        self.second = Some(second);
        self
    }
}

/// Why a joint map was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum JointMapErrorReason {
    /// The joint appears twice.
    DuplicateJoint,
    /// The servo ID is used by another servo of the map.
    DuplicateServoId {
        /// The ID.
        id: u8,
    },
    /// The servo ID is above [`MAX_SERVO_ID`].
    InvalidServoId {
        /// The ID.
        id: u8,
    },
    /// The calibration's sign is not ±1 or its offset is not finite.
    BadCalibration {
        /// The servo.
        id: u8,
    },
    /// The limits are not finite, or `min ≥ max`.
    BadLimits,
    /// Through the servo's calibration the limits reach beyond the angles its Goal
    /// Position can take (counts 0–4095).
    LimitsOutsideModelRange {
        /// The servo.
        id: u8,
    },
    /// The servo speaks another protocol than the map's first servo (one bus, one
    /// protocol).
    ProtocolMismatch {
        /// The servo.
        id: u8,
    },
    /// More servos than one group transaction takes ([`MAX_SERVOS`]).
    TooManyServos,
    /// A leg joint is not in the map (state estimation needs all twelve).
    MissingLegJoint,
}

/// A rejected joint map: the joint and why.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct JointMapError {
    /// The joint concerned.
    pub joint: JointId,
    /// Why.
    pub reason: JointMapErrorReason,
}

impl fmt::Display for JointMapError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use JointMapErrorReason::*;
        write!(f, "{}: ", self.joint)?;
        match self.reason {
            DuplicateJoint => f.write_str("joint mapped twice"),
            DuplicateServoId { id } => write!(f, "servo ID {id} is used twice"),
            InvalidServoId { id } => write!(f, "servo ID {id} is above {MAX_SERVO_ID}"),
            BadCalibration { id } => write!(
                f,
                "servo {id}: calibration sign must be +1 or -1 and offset finite"
            ),
            BadLimits => f.write_str("limits must be finite with min < max"),
            LimitsOutsideModelRange { id } => write!(
                f,
                "servo {id}: limits map outside the model's position range (counts 0-4095)"
            ),
            ProtocolMismatch { id } => write!(
                f,
                "servo {id} speaks another protocol than the first servo of the map"
            ),
            TooManyServos => write!(f, "more than {MAX_SERVOS} servos in the map"),
            MissingLegJoint => f.write_str("leg joint not mapped"),
        }
    }
}

impl core::error::Error for JointMapError {}

/// A set of joints as a bit mask (bit `JointId::index()`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct JointMask(pub u32);

impl JointMask {
    /// No joint.
    pub const EMPTY: JointMask = JointMask(0);

    /// Adds `joint`.
    pub fn insert(&mut self, joint: JointId) {
        self.0 |= 1 << joint.index();
    }
    /// Whether `joint` is in the set.
    pub const fn contains(self, joint: JointId) -> bool {
        self.0 & (1 << joint.index()) != 0
    }
    /// Whether the set is empty.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }
    /// How many joints are in the set.
    pub const fn len(self) -> u32 {
        self.0.count_ones()
    }
    /// The joints in the set, in index order.
    pub fn iter(self) -> impl Iterator<Item = JointId> {
        JointId::ALL.into_iter().filter(move |&j| self.contains(j))
    }
}

/// Goal Positions for every servo of a map, from one set of core targets.
#[derive(Debug, Clone, PartialEq)]
pub struct Goals {
    /// One Goal Position per servo, in the order of [`JointMap::servos`], counts
    /// (0–4095).
    pub counts: Vec<i32, MAX_SERVOS>,
    /// The generic targets actually sent, rad (clamped, non-finite replaced).
    pub targets: JointTargets,
    /// Joints whose target was outside their limits and clamped.
    pub clamped: JointMask,
    /// Joints whose target was not finite and replaced by the hold value.
    pub non_finite: JointMask,
}

/// Joint angles for the core, from one cycle's Present Positions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointReading {
    /// Generic joint angles, rad.
    pub angles: JointArray<f32>,
    /// Which entries are fresh this cycle (for `Sensors::joint_valid`).
    pub valid: JointArray<bool>,
    /// Mapped joints none of whose servos answered (angle = the fallback, invalid).
    pub stale: JointMask,
    /// Paired joints whose two servos disagree by more than the tolerance (the first
    /// servo's angle is used).
    pub pair_mismatch: JointMask,
    /// Paired joints measured by their second servo because the first did not answer.
    pub second_used: JointMask,
}

/// The validated joint map of one bus.
#[derive(Debug, Clone)]
pub struct JointMap {
    protocol: Protocol,
    joints: Vec<JointBinding, JOINT_COUNT>,
    servos: Vec<Servo, MAX_SERVOS>,
    /// Per servo: index into `joints`, whether it is a second servo, its calibration.
    owners: Vec<(u8, bool, JointCalibration), MAX_SERVOS>,
    by_joint: [Option<u8>; JOINT_COUNT],
    pair_tolerance: f32,
}

fn calibration_ok(c: &JointCalibration) -> bool {
    (c.sign == 1.0 || c.sign == -1.0) && c.offset.is_finite()
}

impl JointMap {
    /// Checks `bindings` and builds the map. Servos are numbered in the order given,
    /// each joint's first servo before its second.
    pub fn new(bindings: &[JointBinding]) -> Result<Self, JointMapError> {
        let protocol = bindings
            .first()
            .map(|b| b.servo.model.protocol())
            .ok_or(JointMapError {
                joint: LEG_JOINTS[0],
                reason: JointMapErrorReason::MissingLegJoint,
            })?;
        let mut map = JointMap {
            protocol,
            joints: Vec::new(),
            servos: Vec::new(),
            owners: Vec::new(),
            by_joint: [None; JOINT_COUNT],
            pair_tolerance: DEFAULT_PAIR_TOLERANCE,
        };
        for b in bindings {
            let err = |reason| JointMapError {
                joint: b.joint,
                reason,
            };
            if map.by_joint[b.joint.index()].is_some() {
                return Err(err(JointMapErrorReason::DuplicateJoint));
            }
            let l = b.limits;
            if !(l.min.is_finite() && l.max.is_finite() && l.min < l.max) {
                return Err(err(JointMapErrorReason::BadLimits));
            }
            let index = map.joints.len() as u8;
            for (servo, second) in [(Some(&b.servo), false), (b.second.as_ref(), true)] {
                let Some(s) = servo else { continue };
                if s.id > MAX_SERVO_ID {
                    return Err(err(JointMapErrorReason::InvalidServoId { id: s.id }));
                }
                if map.servos.iter().any(|o| o.id == s.id) {
                    return Err(err(JointMapErrorReason::DuplicateServoId { id: s.id }));
                }
                if s.model.protocol() != protocol {
                    return Err(err(JointMapErrorReason::ProtocolMismatch { id: s.id }));
                }
                if !calibration_ok(&s.calibration) {
                    return Err(err(JointMapErrorReason::BadCalibration { id: s.id }));
                }
                let (lo, hi) = s.model.angle_range();
                let a = s.calibration.to_hardware(l.min);
                let c = s.calibration.to_hardware(l.max);
                if a.min(c) < lo || a.max(c) > hi {
                    return Err(err(JointMapErrorReason::LimitsOutsideModelRange {
                        id: s.id,
                    }));
                }
                let full = err(JointMapErrorReason::TooManyServos);
                map.servos
                    .push(Servo {
                        id: s.id,
                        model: s.model,
                    })
                    .map_err(|_| full)?;
                map.owners
                    .push((index, second, s.calibration))
                    .map_err(|_| full)?;
            }
            // At most JOINT_COUNT joints get here: each is new.
            map.joints
                .push(*b)
                .map_err(|_| err(JointMapErrorReason::DuplicateJoint))?;
            map.by_joint[b.joint.index()] = Some(index);
        }
        if let Some(&joint) = LEG_JOINTS
            .iter()
            .find(|j| map.by_joint[j.index()].is_none())
        {
            return Err(JointMapError {
                joint,
                reason: JointMapErrorReason::MissingLegJoint,
            });
        }
        Ok(map)
    }

    /// The same map with another tolerance for the two servos of a paired joint (rad).
    pub fn with_pair_tolerance(mut self, tolerance_rad: f32) -> Self {
        self.pair_tolerance = tolerance_rad;
        self
    }

    /// The protocol of every servo of the map.
    pub fn protocol(&self) -> Protocol {
        self.protocol
    }

    /// Every servo, in bus order (what the group reads and writes address).
    pub fn servos(&self) -> &[Servo] {
        &self.servos
    }

    /// The joints, in the order given.
    pub fn joints(&self) -> &[JointBinding] {
        &self.joints
    }

    /// The binding of `joint`, if it is mapped.
    pub fn binding(&self, joint: JointId) -> Option<&JointBinding> {
        self.by_joint[joint.index()].map(|i| &self.joints[i as usize])
    }

    /// Whether `joint` has a servo.
    pub fn is_mapped(&self, joint: JointId) -> bool {
        self.by_joint[joint.index()].is_some()
    }

    /// The joint servo `index` (into [`Self::servos`]) belongs to.
    pub fn joint_of(&self, index: usize) -> Option<JointId> {
        let (j, _, _) = self.owners.get(index)?;
        Some(self.joints[*j as usize].joint)
    }

    /// Goal Positions for `targets` (generic rad): each mapped joint's target is
    /// clamped to its limits — a non-finite one is replaced by `hold` (then clamped;
    /// 0 rad, clamped, if `hold` is not finite either) — and converted through each
    /// servo's calibration to counts. No NaN reaches the counts.
    pub fn goals(&self, targets: &JointTargets, hold: &JointArray<f32>) -> Goals {
        let mut out = Goals {
            counts: Vec::new(),
            targets: *targets,
            clamped: JointMask::EMPTY,
            non_finite: JointMask::EMPTY,
        };
        for b in &self.joints {
            let j = b.joint;
            let mut q = targets[j];
            if !q.is_finite() {
                out.non_finite.insert(j);
                q = if hold[j].is_finite() { hold[j] } else { 0.0 };
            }
            let c = q.clamp(b.limits.min, b.limits.max);
            if c != q && !out.non_finite.contains(j) {
                out.clamped.insert(j);
            }
            out.targets[j] = c;
        }
        for ((joint, _, cal), s) in self.owners.iter().zip(&self.servos) {
            let q = out.targets[self.joints[*joint as usize].joint];
            // Every servo has a slot: `owners` and `counts` have the same capacity.
            let _ = out.counts.push(s.model.rad_to_counts(cal.to_hardware(q)));
        }
        out
    }

    /// Joint angles from Present Positions `counts` (one per servo, in the order of
    /// [`Self::servos`]; bit `i` of `received` set when servo `i` answered). A mapped
    /// joint none of whose servos answered, and every unmapped joint, gets its
    /// `fallback` value; the mapped ones are marked invalid (stale).
    pub fn reading(
        &self,
        counts: &[i32],
        received: u64,
        fallback: &JointArray<f32>,
    ) -> JointReading {
        let mut r = JointReading {
            angles: *fallback,
            valid: JointArray::splat(true),
            stale: JointMask::EMPTY,
            pair_mismatch: JointMask::EMPTY,
            second_used: JointMask::EMPTY,
        };
        let mut first: [Option<f32>; JOINT_COUNT] = [None; JOINT_COUNT];
        let mut second: [Option<f32>; JOINT_COUNT] = [None; JOINT_COUNT];
        for (i, ((joint, is_second, cal), s)) in self.owners.iter().zip(&self.servos).enumerate() {
            let Some(&c) = counts.get(i) else { continue };
            if received & (1 << i) == 0 {
                continue;
            }
            let q = cal.to_generic(s.model.counts_to_rad(c));
            let slot = if *is_second { &mut second } else { &mut first };
            slot[*joint as usize] = Some(q);
        }
        for (k, b) in self.joints.iter().enumerate() {
            let j = b.joint;
            match (first[k], second[k]) {
                (Some(a), other) => {
                    r.angles[j] = a;
                    if let Some(o) = other
                        && libm::fabsf(a - o) > self.pair_tolerance
                    {
                        r.pair_mismatch.insert(j);
                    }
                }
                (None, Some(o)) => {
                    r.angles[j] = o;
                    r.second_used.insert(j);
                }
                (None, None) => {
                    r.valid[j] = false;
                    r.stale.insert(j);
                }
            }
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f32::consts::PI;

    fn leg_map(model: Model) -> [JointBinding; 12] {
        let mut out = [JointBinding::new(
            JointId::LeftHipYaw,
            ServoBinding::new(1, model),
            JointLimits::new(-1.0, 1.0),
        ); 12];
        for (k, (b, j)) in out.iter_mut().zip(LEG_JOINTS).enumerate() {
            b.joint = j;
            b.servo.id = k as u8 + 1;
        }
        out
    }

    #[test]
    fn a_valid_map_numbers_servos_in_order() {
        let mut b = leg_map(Model::Xm430W350);
        b[3] = b[3].paired(ServoBinding::new(40, Model::Xm430W350).calibrated(-1.0, 0.0));
        let m = JointMap::new(&b).unwrap();
        let ids: Vec<u8, 32> = m.servos().iter().map(|s| s.id).collect();
        assert_eq!(&ids[..], &[1, 2, 3, 4, 40, 5, 6, 7, 8, 9, 10, 11, 12]);
        assert_eq!(m.joint_of(4), Some(LEG_JOINTS[3]));
        assert_eq!(m.joint_of(5), Some(LEG_JOINTS[4]));
        assert!(!m.is_mapped(JointId::HeadYaw));
        assert_eq!(m.protocol(), Protocol::V2);
    }

    fn reason(b: &[JointBinding]) -> (JointId, JointMapErrorReason) {
        let e = JointMap::new(b).unwrap_err();
        (e.joint, e.reason)
    }

    #[test]
    fn every_rejection_names_the_joint_and_reason() {
        use JointMapErrorReason::*;
        let good = leg_map(Model::Xm430W350);
        let mut b = good;
        b[5].servo.id = 2;
        assert_eq!(reason(&b), (LEG_JOINTS[5], DuplicateServoId { id: 2 }));
        let mut b = good;
        b[2] = b[2].paired(ServoBinding::new(3, Model::Xm430W350));
        assert_eq!(reason(&b), (LEG_JOINTS[2], DuplicateServoId { id: 3 }));
        let mut b = good;
        b[0].servo.id = 253;
        assert_eq!(reason(&b), (LEG_JOINTS[0], InvalidServoId { id: 253 }));
        let mut b = good;
        b[7].joint = LEG_JOINTS[6];
        assert_eq!(reason(&b), (LEG_JOINTS[6], DuplicateJoint));
        let mut b = good;
        b[1].limits = JointLimits::new(0.5, 0.5);
        assert_eq!(reason(&b), (LEG_JOINTS[1], BadLimits));
        b[1].limits = JointLimits::new(f32::NAN, 0.5);
        assert_eq!(reason(&b), (LEG_JOINTS[1], BadLimits));
        let mut b = good;
        // The XM430 reaches −π … π·2047/2048 rad: 3.2 rad is beyond it.
        b[4].limits = JointLimits::new(-1.0, 3.2);
        assert_eq!(
            reason(&b),
            (LEG_JOINTS[4], LimitsOutsideModelRange { id: 5 })
        );
        // An offset pushes an otherwise fine range out.
        let mut b = good;
        b[4].servo = b[4].servo.calibrated(-1.0, 2.5);
        assert_eq!(
            reason(&b),
            (LEG_JOINTS[4], LimitsOutsideModelRange { id: 5 })
        );
        let mut b = good;
        b[8].servo = b[8].servo.calibrated(0.5, 0.0);
        assert_eq!(reason(&b), (LEG_JOINTS[8], BadCalibration { id: 9 }));
        let mut b = good;
        b[9].servo.model = Model::Mx106P1;
        assert_eq!(reason(&b), (LEG_JOINTS[9], ProtocolMismatch { id: 10 }));
        assert_eq!(reason(&good[..11]), (LEG_JOINTS[11], MissingLegJoint));
        // 12 legs paired (24) + 8 more joints paired (16) = 40 > 32 servos.
        let mut all = [good[0]; JOINT_COUNT];
        for (k, (b, j)) in all.iter_mut().zip(JointId::ALL).enumerate() {
            *b = JointBinding::new(
                j,
                ServoBinding::new(k as u8 + 1, Model::Xm430W350),
                JointLimits::new(-1.0, 1.0),
            )
            .paired(ServoBinding::new(k as u8 + 100, Model::Xm430W350));
        }
        assert_eq!(reason(&all), (JointId::ALL[16], TooManyServos));
        let text = test_text(JointMap::new(&b).unwrap_err());
        assert_eq!(
            text.as_str(),
            "right_knee: servo 10 speaks another protocol than the first servo of the map"
        );
    }

    fn test_text(e: JointMapError) -> heapless::String<128> {
        use core::fmt::Write;
        let mut s = heapless::String::new();
        write!(s, "{e}").unwrap();
        s
    }

    #[test]
    fn goals_clamp_calibrate_and_never_carry_nan() {
        let mut b = leg_map(Model::Xm430W350);
        // Knee: mounted reversed, 0.5 rad offset; paired with an identity servo.
        b[3].servo = b[3].servo.calibrated(-1.0, 0.5);
        b[3].limits = JointLimits::new(0.0, 2.0);
        b[3] = b[3].paired(ServoBinding::new(50, Model::Xm430W350));
        let m = JointMap::new(&b).unwrap();
        let mut t = JointArray::splat(0.0f32);
        t[LEG_JOINTS[0]] = 0.5; // inside
        t[LEG_JOINTS[1]] = 7.0; // clamped to 1.0
        t[LEG_JOINTS[2]] = f32::NAN; // replaced by hold 0.25
        t[LEG_JOINTS[3]] = 1.0;
        t[LEG_JOINTS[4]] = f32::INFINITY; // hold NaN → 0
        let mut hold = JointArray::splat(f32::NAN);
        hold[LEG_JOINTS[2]] = 0.25;
        let g = m.goals(&t, &hold);
        // 2048 + round(q · 4096 / 2π): 0.5 rad → 326 counts, 1.0 → 652, 0.25 → 163.
        assert_eq!(g.counts[0], 2048 + 326);
        assert_eq!(g.counts[1], 2048 + 652);
        assert_eq!(g.counts[2], 2048 + 163);
        // Knee servo: −1.0 + 0.5 = −0.5 rad → 2048 − 326; its pair: +1.0 rad.
        assert_eq!(g.counts[3], 2048 - 326);
        assert_eq!(g.counts[4], 2048 + 652);
        assert_eq!(g.counts[5], 2048);
        assert_eq!(g.clamped, JointMask(1 << LEG_JOINTS[1].index()));
        assert_eq!(
            g.non_finite,
            JointMask((1 << LEG_JOINTS[2].index()) | (1 << LEG_JOINTS[4].index()))
        );
        assert!(g.targets.0.iter().all(|q| q.is_finite()));
        assert!(g.counts.iter().all(|&c| (0..4096).contains(&c)));
    }

    #[test]
    fn readings_invert_the_calibration_and_flag_the_missing() {
        let mut b = leg_map(Model::Mx106P1);
        b[0].servo = b[0].servo.calibrated(-1.0, 0.3);
        b[3] = b[3].paired(ServoBinding::new(60, Model::Mx106P1).calibrated(-1.0, 0.0));
        let m = JointMap::new(&b).unwrap();
        let n = m.servos().len();
        assert_eq!(n, 13);
        let mut counts = [2048i32; 13];
        counts[0] = 2048 + 1024; // hardware +π/2 → generic 0.3 − π/2
        counts[3] = 2048 + 512; // knee: +π/4
        counts[4] = 2048 - 512; // its pair, reversed: also +π/4
        let fallback = JointArray::splat(0.125f32);
        let all = (1u64 << n) - 1;
        let r = m.reading(&counts, all, &fallback);
        assert!((r.angles[LEG_JOINTS[0]] - (0.3 - PI / 2.0)).abs() < 1e-6);
        assert!((r.angles[LEG_JOINTS[3]] - PI / 4.0).abs() < 1e-6);
        assert!(r.stale.is_empty() && r.pair_mismatch.is_empty());
        assert!(r.valid.0.iter().all(|&v| v));
        // Unmapped joints: the fallback, valid.
        assert_eq!(r.angles[JointId::HeadYaw], 0.125);
        // Servo 2 (left hip roll) silent; knee's first servo silent → its pair measures.
        let r = m.reading(&counts, all & !(1 << 1) & !(1 << 3), &fallback);
        assert!(!r.valid[LEG_JOINTS[1]]);
        assert_eq!(r.angles[LEG_JOINTS[1]], 0.125);
        assert_eq!(r.stale, JointMask(1 << LEG_JOINTS[1].index()));
        assert!(r.valid[LEG_JOINTS[3]]);
        assert!(r.second_used.contains(LEG_JOINTS[3]));
        assert!((r.angles[LEG_JOINTS[3]] - PI / 4.0).abs() < 1e-6);
        // The pair disagrees by π/4 − (−π/4 … ) : flagged, the first servo wins.
        counts[4] = 2048 + 512;
        let r = m.reading(&counts, all, &fallback);
        assert!(r.pair_mismatch.contains(LEG_JOINTS[3]));
        assert!((r.angles[LEG_JOINTS[3]] - PI / 4.0).abs() < 1e-6);
    }
}
