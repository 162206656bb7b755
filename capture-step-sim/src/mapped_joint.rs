//! One generic joint of the core resolved in a MuJoCo model: where its angle and speed
//! live and which actuators drive it. Its own room below `robot` (which builds the map)
//! and `sensors` (which reads the encoders through it), so neither imports the other
//! for it.

use capture_step_core::JointId;

/// One generic joint, resolved in the MuJoCo model.
#[derive(Clone, Debug, PartialEq)]
pub struct MappedJoint {
    /// The generic joint.
    pub id: JointId,
    /// The MJCF joint's name.
    pub mjcf_name: String,
    /// Its index into `qpos`.
    pub qpos_adr: usize,
    /// Its index into `qvel`.
    pub dof_adr: usize,
    /// The actuators (indices into `ctrl`) that drive it, at least one.
    pub actuators: Vec<usize>,
    /// `mjcf = sign · core + offset`: the sign, ±1.
    pub sign: f64,
    /// `mjcf = sign · core + offset`: the offset, rad.
    pub offset: f64,
}

impl MappedJoint {
    /// The core's angle for an MJCF angle, rad.
    #[inline]
    pub fn to_core(&self, mjcf: f64) -> f64 {
        self.sign * (mjcf - self.offset)
    }

    /// The MJCF angle for a core angle, rad.
    #[inline]
    pub fn to_mjcf(&self, core: f64) -> f64 {
        self.sign * core + self.offset
    }
}
