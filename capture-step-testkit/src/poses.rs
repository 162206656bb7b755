//! Robot poses for tests, built in `f64` independently of the core: rotations, a
//! generic forward kinematics of the leg chain, an analytic inverse kinematics and a
//! world scene (a robot placed on the ground) that yields its joint angles and the
//! point state estimation tracks.
//!
//! # Why a second, `f64` derivation
//! It is what the core's own kinematics (`capture_step_core::estimation::kinematics`,
//! `f32`, nalgebra, the three parallel pitch joints folded into cumulative angles) is
//! tested against, so it shares nothing with it:
//! - [`leg_fk`] is the textbook chain — one elementary rotation per joint, one link
//!   translation at a time — so an agreement with the core's fast forward kinematics
//!   checks the core's folding, not a copy of it;
//! - [`leg_ik`] inverts that chain in closed form, so a test can start from where the
//!   feet and the trunk *are* in the world ([`Scene`]) and derive the joint angles a
//!   robot in that pose reports, instead of starting from joint angles;
//! - `f64` (and `libm`'s `f64` functions) keeps its own rounding error orders of
//!   magnitude below the core's `f32`, so the tolerances of the tests measure the core.
//!
//! # Plain data
//! The API speaks arrays ([`V3`], [`M3`], leg angles as `[f64; 6]`), its own [`Leg`]
//! and its own [`Geometry`], no core type: the core's unit tests use this module as a
//! dev-dependency, and there the core types seen through this crate are a different
//! copy from the core's own (they do not unify). A test turns its configuration into a
//! [`Geometry`] and the `[f64; 6]` of each leg into its joint array itself.
//!
//! # Conventions (those of `capture_step_core::joints` and `…::estimation::kinematics`)
//! Trunk frame: x forward, y left, z up; the hip joints sit at `y = −λ·hip_width/2`
//! (left `+`, right `−`; λ is [`Leg::sign`]) and `hip_offset` below the trunk origin.
//! Chain: hip yaw (z) → hip roll (x) → hip pitch (y) → thigh → knee (y) → shank → ankle
//! pitch (y) → ankle roll (x) → `foot_height` straight down in the foot frame to the
//! sole centre; every angle is a right-hand rotation about its axis. World of a
//! [`Scene`]: z up, ground at z = 0.
//!
//! `no_std`; every transcendental and square root goes through `libm`.

/// A point or direction, m.
pub type V3 = [f64; 3];
/// A rotation matrix, row-major (`m[row][column]`).
pub type M3 = [[f64; 3]; 3];

/// Rotation by `a` (rad) about x.
pub fn rx(a: f64) -> M3 {
    let (s, c) = (libm::sin(a), libm::cos(a));
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}

/// Rotation by `a` (rad) about y.
pub fn ry(a: f64) -> M3 {
    let (s, c) = (libm::sin(a), libm::cos(a));
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}

/// Rotation by `a` (rad) about z.
pub fn rz(a: f64) -> M3 {
    let (s, c) = (libm::sin(a), libm::cos(a));
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}

/// The matrix product `a·b`.
pub fn mul(a: &M3, b: &M3) -> M3 {
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    r
}

/// The matrix-vector product `a·v`.
pub fn mulv(a: &M3, v: V3) -> V3 {
    [0, 1, 2].map(|i| a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2])
}

/// The transpose of `a` (the inverse of a rotation).
pub fn transpose(a: &M3) -> M3 {
    [
        [a[0][0], a[1][0], a[2][0]],
        [a[0][1], a[1][1], a[2][1]],
        [a[0][2], a[1][2], a[2][2]],
    ]
}

/// `a + b`.
pub fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `a − b`.
pub fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// A leg (the core's `joints::Side`, as plain data of this module).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Leg {
    /// The left leg, λ = −1.
    Left,
    /// The right leg, λ = +1.
    Right,
}

impl Leg {
    /// λ: −1 for the left leg, +1 for the right one.
    pub fn sign(self) -> f64 {
        match self {
            Leg::Left => -1.0,
            Leg::Right => 1.0,
        }
    }
}

/// The robot's dimensions, m (the geometry part of the core's `EstimationConfig`).
#[derive(Clone, Copy, Debug)]
pub struct Geometry {
    /// Hip to knee.
    pub thigh: f64,
    /// Knee to ankle.
    pub shank: f64,
    /// Distance between the two hip joints.
    pub hip_width: f64,
    /// Hip joints below the trunk origin.
    pub hip_offset: f64,
    /// Ankle above the sole centre.
    pub foot_height: f64,
    /// The tracked point's offset from the hip midpoint in the trunk frame, (x, y).
    pub com_offset: (f64, f64),
}

impl Geometry {
    /// `leg`'s hip joint in the trunk frame.
    pub fn hip(&self, leg: Leg) -> V3 {
        [0.0, -leg.sign() * 0.5 * self.hip_width, -self.hip_offset]
    }
}

/// Forward kinematics of `leg` with the angles `q` (hip yaw, hip roll, hip pitch, knee,
/// ankle pitch, ankle roll; rad): the sole centre and the foot orientation (foot →
/// trunk) in the trunk frame. The generic chain: one joint rotation and one link
/// translation at a time.
pub fn leg_fk(g: &Geometry, leg: Leg, q: &[f64; 6]) -> (V3, M3) {
    let mut r = rz(q[0]);
    r = mul(&r, &rx(q[1]));
    r = mul(&r, &ry(q[2]));
    let mut p = add(g.hip(leg), mulv(&r, [0.0, 0.0, -g.thigh]));
    r = mul(&r, &ry(q[3]));
    p = add(p, mulv(&r, [0.0, 0.0, -g.shank]));
    r = mul(&r, &ry(q[4]));
    r = mul(&r, &rx(q[5]));
    p = add(p, mulv(&r, [0.0, 0.0, -g.foot_height]));
    (p, r)
}

/// Analytic inverse kinematics of the yaw-roll-pitch / knee / pitch-roll leg (knee bent
/// backward): the angles (in [`leg_fk`]'s order) that put `leg`'s sole centre at `sole`
/// with the orientation `rot` (foot → trunk), both in the trunk frame.
pub fn leg_ik(g: &Geometry, leg: Leg, sole: V3, rot: &M3) -> [f64; 6] {
    let ankle = add(sole, mulv(rot, [0.0, 0.0, g.foot_height]));
    let r = mulv(&transpose(rot), sub(g.hip(leg), ankle));
    let rr = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    let cos_knee =
        ((rr - g.thigh * g.thigh - g.shank * g.shank) / (2.0 * g.thigh * g.shank)).clamp(-1.0, 1.0);
    let knee = libm::acos(cos_knee);
    let ankle_roll = libm::atan2(r[1], r[2]);
    let ux = r[0];
    let uz = libm::sqrt(r[1] * r[1] + r[2] * r[2]);
    let a = g.thigh * libm::cos(knee) + g.shank;
    let b = g.thigh * libm::sin(knee);
    let ankle_pitch = libm::atan2(-ux, uz) - libm::atan2(b, a);
    let hip = mul(&mul(rot, &rx(-ankle_roll)), &ry(-(knee + ankle_pitch)));
    let hip_roll = libm::asin(hip[2][1].clamp(-1.0, 1.0));
    let hip_pitch = libm::atan2(-hip[2][0], hip[2][2]);
    let hip_yaw = libm::atan2(-hip[0][1], hip[1][1]);
    [hip_yaw, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll]
}

/// A robot placed in the world (z up, ground z = 0).
#[derive(Clone, Copy, Debug)]
pub struct Scene {
    /// Hip midpoint, world, m.
    pub hip_midpoint: V3,
    /// Trunk roll, rad.
    pub trunk_roll: f64,
    /// Trunk pitch, rad.
    pub trunk_pitch: f64,
    /// Trunk yaw, rad.
    pub trunk_yaw: f64,
    /// Left and right sole centre (world, m) and orientation (foot → world).
    pub feet: [(V3, M3); 2],
}

impl Scene {
    /// The trunk orientation (trunk → world): `rz(yaw)·ry(pitch)·rx(roll)`.
    pub fn trunk_rotation(&self) -> M3 {
        mul(
            &rz(self.trunk_yaw),
            &mul(&ry(self.trunk_pitch), &rx(self.trunk_roll)),
        )
    }

    fn trunk_origin(&self, g: &Geometry) -> V3 {
        sub(
            self.hip_midpoint,
            mulv(&self.trunk_rotation(), [0.0, 0.0, -g.hip_offset]),
        )
    }

    /// `leg`'s sole centre and foot orientation, world.
    pub fn foot(&self, leg: Leg) -> (V3, M3) {
        match leg {
            Leg::Left => self.feet[0],
            Leg::Right => self.feet[1],
        }
    }

    /// The joint angles of `leg` that realise this scene, from the analytic IK (in
    /// [`leg_fk`]'s order: hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll).
    pub fn leg_angles(&self, g: &Geometry, leg: Leg) -> [f64; 6] {
        let rt = transpose(&self.trunk_rotation());
        let (sole, rot) = self.foot(leg);
        let sole_t = mulv(&rt, sub(sole, self.trunk_origin(g)));
        let rot_t = mul(&rt, &rot);
        leg_ik(g, leg, sole_t, &rot_t)
    }

    /// The tracked point (hip midpoint + trunk-frame offset), world.
    pub fn com_reference(&self, g: &Geometry) -> V3 {
        add(
            self.hip_midpoint,
            mulv(
                &self.trunk_rotation(),
                [g.com_offset.0, g.com_offset.1, 0.0],
            ),
        )
    }

    /// Ground projection of the tracked point in the footstep frame of `leg`'s foot
    /// (its ground-projected sole centre and horizontal heading).
    pub fn com_in_footstep_frame(&self, g: &Geometry, leg: Leg) -> (f64, f64) {
        let (sole, rot) = self.foot(leg);
        let d = sub(self.com_reference(g), sole);
        let n = libm::sqrt(rot[0][0] * rot[0][0] + rot[1][0] * rot[1][0]);
        let (c, s) = (rot[0][0] / n, rot[1][0] / n);
        (c * d[0] + s * d[1], -s * d[0] + c * d[1])
    }
}
