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
pub mod placement;
pub mod quality;
pub mod reach;
pub mod settle;
pub mod surface;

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
    /// The elevation (rad) of the contacts above the ball's equator (the plane's offset); 0 for
    /// a cylinder or a box.
    pub elevation_rad: f64,
    /// The height of the contact plane (palm z, m).
    pub plane_height_m: f64,
    /// The smallest distance (rad) of any joint from a limit at the key states.
    pub joint_margin_rad: f64,
}

/// Which fingers a grasp type uses: all for the precision sphere; for the tripod (and the
/// precision prismatic types with fewer fingers than the hand has) the three (as many as the type
/// has) whose bases stand most evenly around the object (`centre`, palm frame), so that their contacts oppose
/// each other (on the BH-4: thumb, index and ring, 120 deg apart; thumb, index and middle would
/// leave the index nothing to carry, as the thumb and middle face each other across the ball).
/// Ties go to the hand's order (Cutkosky's thumb, index, middle where they are as even).
pub fn participating_fingers(hand: &Hand, grasp: &GraspType, centre: DVec3) -> Result<Vec<bool>> {
    let count = hand.fingers.len();
    let used = match grasp.id {
        13 => count,
        // The tripod and the precision prismatic types (the thumb opposing 4, 3, 2 fingers or
        // the index): the taxonomy's finger count.
        6..=9 | 14 => grasp.fingers as usize,
        other => {
            return Err(Error::Infeasible {
                phase: "grasp_synthesis".into(),
                finger: "all".into(),
                time_s: 0.0,
                reason: format!(
                    "grasp type {other} ({}) is not planned (handplan plans fingertip grasps); \
                     use 13 (precision sphere), 14 (tripod) or 6-9 (precision prismatic)",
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
    if used == count {
        return Ok(vec![true; count]);
    }
    let base_azimuths = base_azimuths(hand, centre);
    let mut best: Option<(f64, Vec<usize>)> = None;
    for subset in subsets(count, used) {
        let azimuths: Vec<f64> = subset.iter().map(|&i| base_azimuths[i]).collect();
        let gap = smallest_gap(&azimuths);
        // A strict improvement only (by more than rounding), so that ties keep the hand's order.
        if best.as_ref().is_none_or(|(g, _)| gap > g + 1e-9) {
            best = Some((gap, subset));
        }
    }
    let mut chosen = vec![false; count];
    if let Some((_, subset)) = best {
        subset.into_iter().for_each(|i| chosen[i] = true);
    }
    Ok(chosen)
}

/// Every `k`-subset of `0..n`, in lexicographic order.
fn subsets(n: usize, k: usize) -> Vec<Vec<usize>> {
    let mut all = Vec::new();
    let mut current: Vec<usize> = (0..k).collect();
    if k == 0 || k > n {
        return all;
    }
    loop {
        all.push(current.clone());
        // The rightmost index that can still move up.
        let Some(i) = (0..k).rev().find(|&i| current[i] < n - k + i) else {
            return all;
        };
        current[i] += 1;
        for j in i + 1..k {
            current[j] = current[j - 1] + 1;
        }
    }
}

/// The smallest angle (rad) between neighbouring directions around a circle. The gaps sum to
/// `2 pi`, so this is at most `2 pi / k`, reached only by `k` evenly spread directions; it is
/// small when two directions nearly coincide or when all crowd on one side.
fn smallest_gap(azimuths: &[f64]) -> f64 {
    use std::f64::consts::TAU;
    let mut sorted: Vec<f64> = azimuths.iter().map(|a| a.rem_euclid(TAU)).collect();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    (0..n)
        .map(|i| {
            let next = if i + 1 < n {
                sorted[i + 1]
            } else {
                sorted[0] + TAU
            };
            next - sorted[i]
        })
        .fold(f64::INFINITY, f64::min)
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
    let centre = object.center();
    let azimuths = azimuths(hand, centre, spec)?;
    let Some(radius_m) = object.ball_radius_m() else {
        return surface_candidates(hand, object, spec, used, &azimuths);
    };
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
    // The reason given when no plane works: that of the plane nearest the equator (the last one
    // tried, 45 deg up, would name a finger that fails there only for the steep plane).
    let mut equator_failure: Option<(f64, Error)> = None;
    for elevation in elevations {
        match synthesise(hand, object, spec, used, &azimuths, elevation) {
            Ok(targets) => found.push(targets),
            Err(e) => {
                if equator_failure
                    .as_ref()
                    .is_none_or(|(el, _)| elevation.abs() < el.abs())
                {
                    equator_failure = Some((elevation, e));
                }
            }
        }
    }
    if found.is_empty() {
        return Err(equator_failure
            .map(|(_, e)| e)
            .unwrap_or_else(|| Error::Infeasible {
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

/// How far (m) a contact on a cylinder or a box keeps from an edge of the face it is on.
pub const EDGE_MARGIN_M: f64 = 0.004;

/// The steepest turn of the surface normal within [`EDGE_MARGIN_M`] of a contact: more means
/// the contact is on or next to an edge.
const EDGE_NORMAL_COS: f64 = 0.866;

/// Planar grasps of a cylinder or a box (thumb opposing the fingers for the prismatic types):
/// in each plane of constant palm z through the object (2.5 mm apart, or the task's
/// `plane_height_m`), finger `i`'s contact is where the ray from the plane's point above the
/// centre along azimuth `a_i` leaves the surface; the semi-ball's centre is one tip radius out
/// along the surface normal there, and the pre-grasp the clearance farther. Contacts within
/// [`EDGE_MARGIN_M`] of an edge are refused. Best margin first; among equals, the plane nearest
/// the centre.
fn surface_candidates(
    hand: &Hand,
    object: &Object,
    spec: &GraspSpec,
    used: &[bool],
    azimuths: &[f64],
) -> Result<Vec<GraspTargets>> {
    let centre = object.center();
    let palm_from_object = object.palm_from_object();
    let to_object = |v: DVec3| palm_from_object.rotation.inverse() * v;
    let extent = |up: DVec3| object.ray_exit(DVec3::ZERO, to_object(up)).unwrap_or(0.0);
    let margin = max_tip_radius(hand, used).max(EDGE_MARGIN_M);
    let (below, above) = (extent(-DVec3::Z) - margin, extent(DVec3::Z) - margin);
    let heights: Vec<f64> = match spec.plane_height_m {
        Some(height) => {
            let offset = height - centre.z;
            if !(offset > -below && offset < above) {
                return Err(Error::Infeasible {
                    phase: "grasp_synthesis".into(),
                    finger: "all".into(),
                    time_s: 0.0,
                    reason: format!(
                        "grasp.plane_height_m = {height} m does not cut the {} with room for the \
                         fingertips (give a height between {:.4} and {:.4} m)",
                        object.shape_name(),
                        centre.z - below,
                        centre.z + above
                    ),
                });
            }
            vec![height]
        }
        None => {
            let step = 0.0025;
            let low = -(below / step).floor() as i64;
            let high = (above / step).floor() as i64;
            (low..=high).map(|k| centre.z + k as f64 * step).collect()
        }
    };
    let mut found = Vec::new();
    let mut central_failure: Option<(f64, Error)> = None;
    for height in heights {
        let label = format!("in the plane z = {height:.4} m");
        let attempt = synthesise_with(hand, used, 0.0, &label, |i, name| {
            let tip = hand.fingers[i].finger.geometry().tip_radius_m;
            let (sa, ca) = azimuths[i].sin_cos();
            let origin = to_object(DVec3::new(0.0, 0.0, height - centre.z));
            let direction = to_object(DVec3::new(ca, sa, 0.0));
            let refuse = |reason: String| Error::Infeasible {
                phase: "grasp_synthesis".into(),
                finger: name.to_string(),
                time_s: 0.0,
                reason,
            };
            let t = object.ray_exit(origin, direction).ok_or_else(|| {
                refuse(format!(
                    "{label} does not pass through the {}",
                    object.shape_name()
                ))
            })?;
            let surface = origin + t * direction;
            let normal = object.outward_normal(surface);
            if !away_from_edges(object, surface, normal) {
                return Err(refuse(format!(
                    "{label} the contact at azimuth {:.1} deg lies within {} mm of an edge of \
                     the {}",
                    azimuths[i].to_degrees(),
                    EDGE_MARGIN_M * 1e3,
                    object.shape_name()
                )));
            }
            let normal_palm = palm_from_object.rotation * normal;
            let surface_palm = palm_from_object.transform_point(surface);
            Ok(Placement {
                contact: surface_palm + tip * normal_palm,
                pregrasp: surface_palm + (tip + spec.pregrasp_clearance_m) * normal_palm,
                normal: normal_palm,
            })
        });
        match attempt {
            Ok(mut targets) => {
                targets.plane_height_m = height;
                found.push(targets);
            }
            Err(e) => {
                let off = (height - centre.z).abs();
                if central_failure.as_ref().is_none_or(|(o, _)| off < *o) {
                    central_failure = Some((off, e));
                }
            }
        }
    }
    if found.is_empty() {
        return Err(central_failure
            .map(|(_, e)| e)
            .unwrap_or_else(|| Error::Infeasible {
                phase: "grasp_synthesis".into(),
                finger: "all".into(),
                time_s: 0.0,
                reason: format!(
                "the {} is too thin along the palm normal for a contact plane clear of its edges",
                object.shape_name()
            ),
            }));
    }
    found.sort_by(|a, b| {
        b.joint_margin_rad.total_cmp(&a.joint_margin_rad).then(
            (a.plane_height_m - centre.z)
                .abs()
                .total_cmp(&(b.plane_height_m - centre.z).abs()),
        )
    });
    Ok(found)
}

/// Whether the surface around `surface` (object frame, outward `normal`) stays within
/// [`EDGE_NORMAL_COS`] of `normal` for [`EDGE_MARGIN_M`] every way along it.
fn away_from_edges(object: &Object, surface: DVec3, normal: DVec3) -> bool {
    let first = normal.any_orthonormal_vector();
    let second = normal.cross(first);
    [first, -first, second, -second].iter().all(|&t| {
        let probe = surface + EDGE_MARGIN_M * t;
        let near = object.outward_normal(probe);
        // The surface point nearest the probe, and the normal there.
        let foot = probe - object.signed_distance(probe) * near;
        object.outward_normal(foot).dot(normal) >= EDGE_NORMAL_COS
    })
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
        None => Ok(base_azimuths(hand, centre)),
    }
}

/// Each finger base's direction (rad, about the palm's z) seen from `centre`.
fn base_azimuths(hand: &Hand, centre: DVec3) -> Vec<f64> {
    hand.fingers
        .iter()
        .map(|m| {
            let base = m.palm_from_base.translation - centre;
            base.y.atan2(base.x)
        })
        .collect()
}

/// A planar grasp of the ball in the plane `elevation` above its equator.
fn synthesise(
    hand: &Hand,
    object: &Object,
    spec: &GraspSpec,
    used: &[bool],
    azimuths: &[f64],
    elevation: f64,
) -> Result<GraspTargets> {
    let radius_m = object.ball_radius_m().unwrap_or(0.0);
    let centre = object.center();
    let (se, ce) = elevation.sin_cos();
    let label = format!("at {:.1} deg above the equator", elevation.to_degrees());
    let mut targets = synthesise_with(hand, used, elevation, &label, |i, _| {
        let tip = hand.fingers[i].finger.geometry().tip_radius_m;
        let (sa, ca) = azimuths[i].sin_cos();
        let normal = DVec3::new(ce * ca, ce * sa, se);
        Ok(Placement {
            contact: centre + (radius_m + tip) * normal,
            pregrasp: centre + (radius_m + tip + spec.pregrasp_clearance_m) * normal,
            normal,
        })
    })?;
    if let Some(f) = targets.fingers.iter().flatten().last() {
        targets.plane_height_m = f.contact.z;
    }
    Ok(targets)
}

/// Where one finger's semi-ball goes: its centre at the contact and at the pre-grasp, and the
/// object's outward normal at the contact (palm frame).
struct Placement {
    contact: DVec3,
    pregrasp: DVec3,
    normal: DVec3,
}

/// The targets of the fingers `used`, each placed by `place(finger, name)`: IK at the contact
/// and the pre-grasp, the branch that reaches both, faces the object and keeps the most margin.
fn synthesise_with(
    hand: &Hand,
    used: &[bool],
    elevation: f64,
    plane_label: &str,
    place: impl Fn(usize, &str) -> Result<Placement>,
) -> Result<GraspTargets> {
    let mut fingers = Vec::with_capacity(hand.fingers.len());
    let mut margin = f64::INFINITY;
    for (i, mounted) in hand.fingers.iter().enumerate() {
        if !used[i] {
            fingers.push(None);
            continue;
        }
        let finger = &mounted.finger;
        let name = finger.name();
        let Placement {
            contact,
            pregrasp,
            normal,
        } = place(i, name)?;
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
                    "{plane_label} no posture reaching contact and pre-grasp faces the object \
                     with the semi-ball (link 4 within 60 deg of the contact normal)"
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
        plane_height_m: 0.0,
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

    #[test]
    fn subsets_are_all_the_combinations_in_order() {
        let all = subsets(4, 3);
        assert_eq!(all, [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]]);
        assert_eq!(subsets(5, 2).len(), 10);
        assert_eq!(subsets(3, 3), [[0, 1, 2]]);
        assert!(subsets(2, 3).is_empty());
    }

    #[test]
    fn the_smallest_gap_is_largest_for_an_even_spread() {
        let even = smallest_gap(&[0.0, TAU / 3.0, -TAU / 3.0]);
        assert!((even - TAU / 3.0).abs() < 1e-12);
        // The BH-4's thumb, index and middle: the index 60 deg from the middle.
        let bh4 = smallest_gap(&[PI, PI / 3.0, 0.0]);
        assert!((bh4 - PI / 3.0).abs() < 1e-12);
        assert!(smallest_gap(&[0.1, 0.1, 2.0]) < 1e-12);
        // Wrapping: -179 and 179 deg are 2 deg apart.
        let wrapped = smallest_gap(&[(-179f64).to_radians(), 179f64.to_radians(), 0.0]);
        assert!((wrapped - 2f64.to_radians()).abs() < 1e-12);
    }

    #[test]
    fn the_tripod_takes_the_three_fingers_most_evenly_around_the_ball() {
        let hand = Hand::bh4();
        let tripod = crate::taxonomy::find("tripod").unwrap();
        let used = participating_fingers(&hand, &tripod, DVec3::new(0.0, 0.0, 0.1)).unwrap();
        let names: Vec<&str> = hand
            .fingers
            .iter()
            .zip(&used)
            .filter(|(_, &u)| u)
            .map(|(m, _)| m.finger.name())
            .collect();
        assert_eq!(names, ["thumb", "index", "ring"]);
        let sphere = crate::taxonomy::find("precision sphere").unwrap();
        let all = participating_fingers(&hand, &sphere, DVec3::ZERO).unwrap();
        assert_eq!(all, [true; 4]);
    }
}
