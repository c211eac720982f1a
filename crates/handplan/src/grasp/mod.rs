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

/// Which fingers a grasp type uses: all for the precision sphere; for the tripod the three whose
/// bases stand most evenly around the object (`centre`, palm frame), so that their contacts oppose
/// each other (on the BH-4: thumb, index and ring, 120 deg apart; thumb, index and middle would
/// leave the index nothing to carry, as the thumb and middle face each other across the ball).
/// Ties go to the hand's order (Cutkosky's thumb, index, middle where they are as even).
pub fn participating_fingers(hand: &Hand, grasp: &GraspType, centre: DVec3) -> Result<Vec<bool>> {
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
    if used == count {
        return Ok(vec![true; count]);
    }
    let base_azimuths: Vec<f64> = hand
        .fingers
        .iter()
        .map(|m| {
            let base = m.palm_from_base.translation - centre;
            base.y.atan2(base.x)
        })
        .collect();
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
