//! Grasp synthesis (paper Fig. 3): the semi-ball centres of the grasping fingers in one plane
//! around the ball, at `R + r_tip` from its centre when grasped and further out by the clearance
//! before closing; the plane, the azimuths and each finger's IK branch chosen so that every target
//! is reachable inside the joint ranges with margin, and each semi-ball faces the ball.

use glam::DVec3;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::finger::{Branch, FingerJoints, IkSolution};
use crate::hand::Hand;
use crate::object::Object;
use crate::task::GraspSpec;
use crate::taxonomy::GraspType;

pub mod grip;
pub mod holds;
pub mod quality;
pub mod reach;

/// The link-4 axis must point within this angle's cosine of the inward contact normal: the
/// contact lies on the semi-ball's face, not on its rim.
pub const MIN_FACING_COS: f64 = 0.5;

/// One finger's targets.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FingerTargets {
    /// The semi-ball centre at the grasped state (palm frame, m).
    pub contact: DVec3,
    /// The semi-ball centre at the pre-grasp state (palm frame, m).
    pub pregrasp: DVec3,
    /// The outward surface normal at the contact (unit, palm frame).
    pub normal: DVec3,
    /// Joints at the contact.
    pub contact_joints: FingerJoints,
    /// Joints at the pre-grasp.
    pub pregrasp_joints: FingerJoints,
    /// The IK branch, kept for the whole plan.
    pub branch: Branch,
}

/// A synthesised grasp: targets for the fingers that take part (`None` for the others, which stay
/// at their initial pose).
#[derive(Debug, Clone, PartialEq)]
pub struct GraspTargets {
    /// Per finger, in the hand's order.
    pub fingers: Vec<Option<FingerTargets>>,
    /// The elevation (rad) of the contacts above the ball's equator (the plane's offset).
    pub elevation_rad: f64,
    /// The height of the contact plane (palm z, m).
    pub plane_height_m: f64,
    /// The smallest distance (rad) of any joint from a limit at the key states.
    pub joint_margin_rad: f64,
}

/// Which fingers a grasp type uses: all for the precision sphere; for the tripod the first three
/// (on the BH-4: thumb, index, middle).
pub fn participating_fingers(hand: &Hand, grasp: &GraspType) -> Result<Vec<bool>> {
    let count = hand.fingers.len();
    let used = match grasp.id {
        13 => count,
        14 => 3,
        other => {
            return Err(Error::Infeasible {
                phase: "grasp_synthesis".into(),
                finger: "all".into(),
                time_s: 0.0,
                reason: format!(
                    "grasp type {other} ({}) is not planned for a sphere; use 13 (precision \
                     sphere) or 14 (tripod)",
                    grasp.name
                ),
            })
        }
    };
    if count < used {
        return Err(Error::Infeasible {
            phase: "grasp_synthesis".into(),
            finger: "all".into(),
            time_s: 0.0,
            reason: format!(
                "grasp type {} ({}) needs {used} fingers; the hand has {count}",
                grasp.id, grasp.name
            ),
        });
    }
    Ok((0..count).map(|i| i < used).collect())
}

/// Candidate grasps, best first: one per contact-plane elevation that every finger reaches.
///
/// Each candidate is a planar grasp: contacts at `c + (R + r_tip) n_i` with
/// `n_i = (cos e cos a_i, cos e sin a_i, sin e)` for the plane's elevation `e` and finger `i`'s
/// azimuth `a_i`. Candidates are ordered by joint margin (the planner takes the first that also
/// carries the operation through).
pub fn candidates(
    hand: &Hand,
    object: &Object,
    spec: &GraspSpec,
    used: &[bool],
) -> Result<Vec<GraspTargets>> {
    let Object::Sphere { radius_m, .. } = *object;
    let centre = object.center();
    let azimuths = azimuths(hand, centre, spec)?;
    let elevations: Vec<f64> = match spec.plane_height_m {
        Some(height) => {
            let tip = max_tip_radius(hand, used);
            let offset = (height - centre.z) / (radius_m + tip);
            if offset.abs() >= 1.0 {
                return Err(Error::Infeasible {
                    phase: "grasp_synthesis".into(),
                    finger: "all".into(),
                    time_s: 0.0,
                    reason: format!(
                        "grasp.plane_height_m = {height} m does not cut the ball's contact sphere \
                         (its centre is at z = {} m, radius R + r_tip = {} m)",
                        centre.z,
                        radius_m + tip
                    ),
                });
            }
            vec![offset.asin()]
        }
        None => (-12..=18)
            .map(|k| (k as f64 * 2.5f64).to_radians())
            .collect(),
    };

    let mut found = Vec::new();
    let mut last_failure: Option<Error> = None;
    for elevation in elevations {
        match synthesise(hand, object, spec, used, &azimuths, elevation) {
            Ok(targets) => found.push(targets),
            Err(e) => last_failure = Some(e),
        }
    }
    if found.is_empty() {
        return Err(last_failure.unwrap_or_else(|| Error::Infeasible {
            phase: "grasp_synthesis".into(),
            finger: "all".into(),
            time_s: 0.0,
            reason: "no contact plane is reachable".into(),
        }));
    }
    // Best margin first; among equals, the plane nearest the equator.
    found.sort_by(|a, b| {
        b.joint_margin_rad
            .total_cmp(&a.joint_margin_rad)
            .then(a.elevation_rad.abs().total_cmp(&b.elevation_rad.abs()))
    });
    Ok(found)
}

fn max_tip_radius(hand: &Hand, used: &[bool]) -> f64 {
    hand.fingers
        .iter()
        .zip(used)
        .filter(|(_, &u)| u)
        .map(|(m, _)| m.finger.geometry().tip_radius_m)
        .fold(0.0, f64::max)
}

/// The contact azimuth of every finger: the task's, or each base's direction from the object.
pub fn azimuths(hand: &Hand, centre: DVec3, spec: &GraspSpec) -> Result<Vec<f64>> {
    match &spec.finger_azimuths_rad {
        Some(given) if given.len() != hand.fingers.len() => Err(Error::Infeasible {
            phase: "grasp_synthesis".into(),
            finger: "all".into(),
            time_s: 0.0,
            reason: format!(
                "grasp.finger_azimuths has {} values; the hand has {} fingers (give one each)",
                given.len(),
                hand.fingers.len()
            ),
        }),
        Some(given) => Ok(given.clone()),
        // Each finger meets the ball on the side facing its base.
        None => Ok(hand
            .fingers
            .iter()
            .map(|m| {
                let base = m.palm_from_base.translation - centre;
                base.y.atan2(base.x)
            })
            .collect()),
    }
}

fn synthesise(
    hand: &Hand,
    object: &Object,
    spec: &GraspSpec,
    used: &[bool],
    azimuths: &[f64],
    elevation: f64,
) -> Result<GraspTargets> {
    let Object::Sphere { radius_m, .. } = *object;
    let centre = object.center();
    let mut fingers = Vec::with_capacity(hand.fingers.len());
    let mut margin = f64::INFINITY;
    let mut plane_height = centre.z;
    for (i, mounted) in hand.fingers.iter().enumerate() {
        if !used[i] {
            fingers.push(None);
            continue;
        }
        let finger = &mounted.finger;
        let name = finger.name();
        let tip = finger.geometry().tip_radius_m;
        let (sa, ca) = azimuths[i].sin_cos();
        let (se, ce) = elevation.sin_cos();
        let normal = DVec3::new(ce * ca, ce * sa, se);
        let contact = centre + (radius_m + tip) * normal;
        let pregrasp = centre + (radius_m + tip + spec.pregrasp_clearance_m) * normal;
        plane_height = contact.z;
        let at_contact = hand
            .inverse_in_palm(i, contact, None)
            .map_err(|e| infeasible(name, "contact", e))?;
        let at_pregrasp = hand
            .inverse_in_palm(i, pregrasp, None)
            .map_err(|e| infeasible(name, "pre-grasp", e))?;
        // The branch that reaches both, faces the ball and keeps the most margin.
        let mut best: Option<(f64, &IkSolution, &IkSolution)> = None;
        for c in &at_contact {
            let Some(p) = at_pregrasp.iter().find(|p| p.branch == c.branch) else {
                continue;
            };
            let points = finger.joint_points(&c.joints);
            let link4 = mounted
                .palm_from_base
                .transform_vector((points[3] - points[2]).normalize());
            if link4.dot(-normal) < MIN_FACING_COS {
                continue;
            }
            let m = joint_margin(hand, i, &c.joints).min(joint_margin(hand, i, &p.joints));
            if best.is_none_or(|(bm, _, _)| m > bm) {
                best = Some((m, c, p));
            }
        }
        let Some((m, c, p)) = best else {
            return Err(Error::Infeasible {
                phase: "grasp_synthesis".into(),
                finger: name.to_string(),
                time_s: 0.0,
                reason: format!(
                    "at {:.1} deg above the equator no posture reaching contact and pre-grasp faces \
                     the ball with the semi-ball (link 4 within 60 deg of the contact normal)",
                    elevation.to_degrees()
                ),
            });
        };
        margin = margin.min(m);
        fingers.push(Some(FingerTargets {
            contact,
            pregrasp,
            normal,
            contact_joints: c.joints,
            pregrasp_joints: p.joints,
            branch: c.branch,
        }));
    }
    Ok(GraspTargets {
        fingers,
        elevation_rad: elevation,
        plane_height_m: plane_height,
        joint_margin_rad: margin,
    })
}

/// The smallest distance of the actuated joints (and the coupled fourth) from their limits.
pub fn joint_margin(hand: &Hand, finger: usize, joints: &FingerJoints) -> f64 {
    hand.fingers[finger]
        .finger
        .geometry()
        .joint_ranges_rad
        .iter()
        .zip(joints)
        // A joint with a fixed (zero-width) range has no margin to lose.
        .filter(|(r, _)| r.width() > 0.0)
        .map(|(r, &q)| (q - r.min).min(r.max - q))
        .fold(f64::INFINITY, f64::min)
}

fn infeasible(finger: &str, which: &str, error: Error) -> Error {
    Error::Infeasible {
        phase: "grasp_synthesis".into(),
        finger: finger.to_string(),
        time_s: 0.0,
        reason: format!("the {which} target: {error}"),
    }
}
