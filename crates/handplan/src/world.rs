//! What stands around the hand and its arm: a table and obstacles, as boxes in the world frame
//! (z up, gravity along -z). The task's `[[world.boxes]]`; the plan keeps them (`plan.world`) so
//! that its checks and its viewer see them.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// A box standing in the world, its faces along the world's axes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldBox {
    /// What it is (`table`, `shelf`, ...), unique in the world: checks name it.
    pub name: String,
    /// Its centre (world frame, m).
    pub center_m: [f64; 3],
    /// Its size along x, y, z (m).
    pub size_m: [f64; 3],
}

impl WorldBox {
    /// The height (m) of its top face.
    pub fn top_m(&self) -> f64 {
        self.center_m[2] + self.size_m[2] / 2.0
    }

    /// Its half extents (m).
    pub fn half_extents_m(&self) -> DVec3 {
        DVec3::from_array(self.size_m) / 2.0
    }

    /// Whether the point `p` (world, m) lies over (or under) its top face, within `margin_m`.
    pub fn covers(&self, p: DVec3, margin_m: f64) -> bool {
        let h = self.half_extents_m();
        (p.x - self.center_m[0]).abs() <= h.x + margin_m
            && (p.y - self.center_m[1]).abs() <= h.y + margin_m
    }
}

/// How far (m) an object's lowest point may be from the top of the box it rests on.
pub const RESTING_TOLERANCE_M: f64 = 1e-3;

/// The index among `boxes` of the one whose top face the lowest point `bottom` (world, m) of an
/// object rests on, within `tolerance_m`.
pub fn resting_on(boxes: &[WorldBox], bottom: DVec3, tolerance_m: f64) -> Option<usize> {
    boxes
        .iter()
        .position(|b| b.covers(bottom, 0.0) && (bottom.z - b.top_m()).abs() <= tolerance_m)
}
