//! What physics needs beyond the geometry: the object's material (`[object]` `mass_kg`,
//! `friction`, `restitution`) and the palm's pose in the world (`[world]`), so that a plan says
//! under which conditions it must hold.

use serde::{Deserialize, Serialize};
use toml::Spanned;

use crate::toml_path::Triple;

use super::Context;
use crate::error::Result;
use crate::hand::RowMajor4;

/// The object's material and the palm's pose in the world: the conditions a physics check
/// (handplan-sim) holds the plan to. [`PhysicsSetup::default`] is the demo's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicsSetup {
    /// The object's mass (kg). Default 0.1.
    pub object_mass_kg: f64,
    /// The object's Coulomb friction coefficient (a contact uses the smaller of the object's and
    /// the finger's). Default 1.0.
    pub object_friction: f64,
    /// The object's restitution (0: no bounce). Default 0.
    pub object_restitution: f64,
    /// The palm's pose in the world, row-major 4x4. The world's z is up: gravity pulls along -z.
    /// Default: the palm facing down (180 deg about x), so that the object must really be held.
    pub world_from_palm: RowMajor4,
}

/// The palm facing down: 180 deg about the world's x.
pub const PALM_DOWN: RowMajor4 = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, -1.0, 0.0, 0.0],
    [0.0, 0.0, -1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

impl Default for PhysicsSetup {
    fn default() -> Self {
        PhysicsSetup {
            object_mass_kg: 0.1,
            object_friction: 1.0,
            object_restitution: 0.0,
            world_from_palm: PALM_DOWN,
        }
    }
}

/// The `[world]` section.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct WorldFile {
    pub(super) palm_xyz_m: Option<Spanned<Triple>>,
    pub(super) palm_rpy_deg: Option<Spanned<Triple>>,
    pub(super) palm_rpy_rad: Option<Spanned<Triple>>,
    /// The table and the obstacles.
    #[serde(default)]
    pub(super) boxes: Vec<Spanned<super::arm::BoxFile>>,
}

/// The material fields of `[object]`.
pub(super) struct Material<'a> {
    pub mass_kg: Option<&'a Spanned<f64>>,
    pub friction: Option<&'a Spanned<f64>>,
    pub restitution: Option<&'a Spanned<f64>>,
}

pub(super) fn parse(
    cx: &Context<'_>,
    material: Material<'_>,
    world: Option<&Spanned<WorldFile>>,
) -> Result<PhysicsSetup> {
    let defaults = PhysicsSetup::default();
    let object_mass_kg = cx.number(
        material.mass_kg,
        "object.mass_kg",
        defaults.object_mass_kg,
        |m| m > 0.0 && m <= 1000.0,
        "give a mass in kg, > 0 and at most 1000",
    )?;
    let object_friction = cx.number(
        material.friction,
        "object.friction",
        defaults.object_friction,
        |f| (0.0..=10.0).contains(&f),
        "give a Coulomb coefficient between 0 and 10 (1.0 for rubber on rubber)",
    )?;
    let object_restitution = cx.number(
        material.restitution,
        "object.restitution",
        defaults.object_restitution,
        |e| (0.0..=1.0).contains(&e),
        "give a restitution between 0 (no bounce) and 1",
    )?;
    let world_from_palm = match world {
        None => defaults.world_from_palm,
        Some(w) => palm_pose(cx, w.get_ref())?,
    };
    Ok(PhysicsSetup {
        object_mass_kg,
        object_friction,
        object_restitution,
        world_from_palm,
    })
}

fn palm_pose(cx: &Context<'_>, w: &WorldFile) -> Result<RowMajor4> {
    let xyz = match &w.palm_xyz_m {
        Some(v) => cx.vector(v, "world.palm_xyz_m", super::MAX_WORLD_EXTENT_M)?,
        None => [0.0; 3],
    };
    let sin_cos = match (&w.palm_rpy_rad, &w.palm_rpy_deg) {
        (Some(_), Some(deg)) => {
            return Err(cx.error(
                Some(deg.span()),
                "world.palm_rpy_deg",
                "both palm_rpy_rad and palm_rpy_deg are given; keep one".to_string(),
            ))
        }
        (Some(rad), None) => cx
            .vector(rad, "world.palm_rpy_rad", 4.0 * std::f64::consts::PI)?
            .map(f64::sin_cos),
        (None, Some(deg)) => cx
            .vector(deg, "world.palm_rpy_deg", 720.0)?
            .map(sin_cos_deg),
        // Only a position given: the default orientation (palm down).
        (None, None) => [(0.0, -1.0), (0.0, 1.0), (0.0, 1.0)],
    };
    // The hand file's (URDF's) convention: R = Rz(yaw) Ry(pitch) Rx(roll), written out so that
    // right angles in degrees give exact matrices (the default palm down is PALM_DOWN itself).
    let [(sr, cr), (sp, cp), (sy, cy)] = sin_cos;
    let r = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ];
    let [x, y, z] = xyz;
    Ok([
        [r[0][0], r[0][1], r[0][2], x],
        [r[1][0], r[1][1], r[1][2], y],
        [r[2][0], r[2][1], r[2][2], z],
        [0.0, 0.0, 0.0, 1.0],
    ])
}

/// `(sin, cos)` of an angle in degrees, exact at multiples of 90 deg.
fn sin_cos_deg(degrees: f64) -> (f64, f64) {
    let quarter = degrees / 90.0;
    if quarter == quarter.round() {
        match quarter.rem_euclid(4.0) as u8 {
            0 => (0.0, 1.0),
            1 => (1.0, 0.0),
            2 => (0.0, -1.0),
            _ => (-1.0, 0.0),
        }
    } else {
        degrees.to_radians().sin_cos()
    }
}
