//! Grasps for any layout: where on a ball each finger of a chain hand
//! ([`ChainHand`]) can touch it, found by IK over the ball's surface rather than from the bases'
//! azimuths (which assume fingers spread around the ball), so that thumb-opposition hands (the
//! Allegro, the Shadow) get precision grasps.
//!
//! 1. Candidates: `candidates` directions `n` spread evenly over the sphere (Fibonacci). Finger
//!    `f` can take `n` when its semi-ball centre reaches `c + (R + r_f) n` within the joint
//!    ranges (from its rest posture, multi-start) with its other shapes at least `clearance_m`
//!    from the palm and `ball_clearance_m` from the ball, and its pre-grasp point
//!    `pregrasp_clearance_m` further out too.
//! 2. Choice: one candidate per finger, the inward normals balancing (`|sum n_i|` small: the
//!    fingers squeeze without pushing the ball away) with the joints well inside their ranges
//!    (the smallest margin of each, capped at 0.2 of the range, rewarded), the semi-balls apart;
//!    by coordinate descent from several starts.
//! 3. Proof: the best choices by that cost that have every finger clear of every other, a clear
//!    joint-space approach from rest to the pre-grasp (probed at ten postures; the plan's check
//!    is the sound one) and are force closure with the ball's friction; of those, the one whose grip, shared by
//!    [`balanced_shares`], pushes the ball least. Its Ferrari-Canny epsilon and how much of the
//!    ball's weight it balances from any direction are reported.

use glam::DVec3;

use super::quality::{epsilon_l1, force_closure, holding, Contact, WrenchSpaceOptions};
use super::reach::fibonacci_sphere;
use crate::check::chain::ChainScene;
use crate::error::{num, Error, Result};
use crate::plan::chain::{ChainGraspReport, MIN_GRIP_SHARE};
use crate::tree::chain_hand::ChainHand;
use crate::tree::ik::TreeIkOptions;

/// How the grasp is searched.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BallGraspOptions {
    /// Contact directions tried per finger.
    pub candidates: usize,
    /// The Coulomb coefficient of the fingertips on the ball.
    pub friction: f64,
    /// How near (m) a finger's shapes may come to the palm and the other fingers at the grasp.
    pub clearance_m: f64,
    /// How near (m) a finger's shapes other than its semi-ball may come to the ball (a
    /// fingertip's pad is often flush with its link: the Allegro's distal box is wider than
    /// its tip sphere).
    pub ball_clearance_m: f64,
    /// The normal force each finger is assumed to press with for the holding figure (N).
    pub grip_n: f64,
    /// The ball's mass (kg).
    pub mass_kg: f64,
    /// How far (m) each semi-ball stands off its contact, along the normal, before closing: a
    /// contact whose pre-grasp point the finger cannot reach is not a candidate.
    pub pregrasp_clearance_m: f64,
}

impl Default for BallGraspOptions {
    fn default() -> Self {
        BallGraspOptions {
            candidates: 1000,
            friction: 1.0,
            clearance_m: 0.001,
            pregrasp_clearance_m: 0.015,
            ball_clearance_m: 0.0005,
            grip_n: 2.0,
            mass_kg: 0.1,
        }
    }
}

/// One finger's reachable contact.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// The unit direction from the ball's centre to the contact (palm frame).
    pub normal: DVec3,
    /// The finger's chain values there.
    pub values: Vec<f64>,
    /// [`ChainHand::joint_margin`] there.
    pub margin: f64,
}

/// A grasp of a ball.
#[derive(Debug, Clone, PartialEq)]
pub struct BallGrasp {
    /// The whole posture (the fingers' chains at their contacts, the rest at rest).
    pub q: Vec<f64>,
    /// Per finger, its contact.
    pub contacts: Vec<Candidate>,
    /// Quality and reasons.
    pub report: ChainGraspReport,
}

/// The weight of the joint margin against the balance of the normals.
const MARGIN_WEIGHT: f64 = 0.5;

/// Margins above this share of a range earn nothing more.
const MARGIN_CAP: f64 = 0.2;

/// How many starts the coordinate descent makes.
const STARTS: usize = 12;

/// How many postures along the joint-space approach a choice is checked at.
const APPROACH_PROBES: usize = 10;

/// How many of the best choices are proven before giving up.
const PROVE: usize = 64;

/// How deep (m) a fingertip's own collision shape (its pad: the Shadow's distal meshes) may
/// reach into the ball while the semi-ball just touches it: half the plan check's contact depth.
/// Deeper, the pad and not the semi-ball would meet the ball there.
pub const PAD_DEPTH_M: f64 = 2.5e-4;

/// Every contact finger `finger` can make on the ball, and a count of why the others fail
/// (`[out of reach, interferes]`).
pub fn finger_candidates(
    hand: &ChainHand,
    scene: &ChainScene<'_>,
    finger: usize,
    center: DVec3,
    radius_m: f64,
    options: &BallGraspOptions,
) -> (Vec<Candidate>, [usize; 2]) {
    let ik = TreeIkOptions {
        tolerance_m: 1e-9,
        max_starts: 8,
        ..TreeIkOptions::default()
    };
    let tip_radius = hand.fingers[finger].tip_radius_m;
    // A finger with more joints than the point needs reaches a target in many postures, of
    // which the solver finds the one nearest its start: start from the rest posture and from
    // postures across the ranges, and keep the clear solution with the most margin.
    let starts: Vec<Vec<f64>> = [None, Some(0.25), Some(0.5), Some(0.75)]
        .iter()
        .map(|share| {
            let mut q = hand.rest_q.clone();
            if let Some(share) = share {
                for &j in hand.fingers[finger].joints() {
                    if let Some(r) = hand.tree.joints[j].range_rad {
                        q[j] = r.min + share * (r.max - r.min);
                    }
                }
                hand.tree.apply_couplings(&mut q);
            }
            q
        })
        .collect();
    let (mut out, mut fails) = (Vec::new(), [0usize; 2]);
    for n in fibonacci_sphere(options.candidates) {
        let target = center + (radius_m + tip_radius) * n;
        let (mut reached, mut best): (bool, Option<Candidate>) = (false, None);
        for start in &starts {
            let Ok(q) = hand.solve_tip(finger, target, start, &ik) else {
                continue;
            };
            reached = true;
            let clear = scene.posture(&q, center, Some(finger));
            if clear.min_distance_m < options.clearance_m
                || clear.ball_distance_m < options.ball_clearance_m
                || clear.contact_depth_m > PAD_DEPTH_M
            {
                continue;
            }
            let pregrasp = target + options.pregrasp_clearance_m * n;
            if hand.solve_tip(finger, pregrasp, &q, &ik).is_err() {
                continue;
            }
            let margin = hand.joint_margin(finger, &q);
            if best.as_ref().is_none_or(|b| margin > b.margin) {
                best = Some(Candidate {
                    normal: n,
                    values: hand.finger_values(finger, &q),
                    margin,
                });
            }
        }
        match best {
            Some(c) => out.push(c),
            None => fails[usize::from(reached)] += 1,
        }
    }
    (out, fails)
}

/// A grasp of the ball of radius `radius_m` centred at `center` (palm frame) by every finger of
/// `hand`.
///
/// Errors: a radius that is not finite and positive or a centre not finite
/// ([`Error::InvalidTask`]); [`Error::Infeasible`] (phase `grasp_synthesis`) naming a finger that
/// reaches no contact (how many directions were out of reach, how many interfered), or saying
/// that no choice of reachable contacts is clear and force closure.
pub fn ball_grasp(
    hand: &ChainHand,
    center: DVec3,
    radius_m: f64,
    options: &BallGraspOptions,
) -> Result<BallGrasp> {
    ball_grasps(hand, center, radius_m, options).map(|mut grasps| grasps.swap_remove(0))
}

/// Every grasp [`ball_grasp`] proves (clear, with a clear approach, force closure), the
/// least-pushing first (the one [`ball_grasp`] returns): the candidates an operation chooses
/// among ([`crate::planner::chain::plan_chain_turn`] takes the one that turns the ball farthest).
/// Never empty; the errors are [`ball_grasp`]'s.
pub fn ball_grasps(
    hand: &ChainHand,
    center: DVec3,
    radius_m: f64,
    options: &BallGraspOptions,
) -> Result<Vec<BallGrasp>> {
    let invalid = |field: &str, reason: String| Error::InvalidTask {
        source_name: "ball grasp".into(),
        line: None,
        field: field.into(),
        reason,
    };
    if !(radius_m.is_finite() && radius_m > 0.0) {
        return Err(invalid(
            "radius_m",
            format!(
                "is {}; give the ball's radius in metres (> 0)",
                num(radius_m)
            ),
        ));
    }
    if !center.is_finite() {
        return Err(invalid(
            "center_m",
            format!(
                "is [{}, {}, {}]; give finite coordinates (palm frame, m)",
                num(center.x),
                num(center.y),
                num(center.z)
            ),
        ));
    }
    if !(options.friction.is_finite() && options.friction >= 0.0) {
        return Err(invalid(
            "friction",
            format!("is {}; give a coefficient >= 0", num(options.friction)),
        ));
    }
    if hand.fingers.is_empty() {
        return Err(invalid("fingers", "the hand has none".into()));
    }
    let scene = ChainScene::new(hand, radius_m);
    let per_finger: Vec<(Vec<Candidate>, [usize; 2])> = std::thread::scope(|s| {
        let jobs: Vec<_> = (0..hand.fingers.len())
            .map(|f| {
                let scene = &scene;
                s.spawn(move || finger_candidates(hand, scene, f, center, radius_m, options))
            })
            .collect();
        jobs.into_iter()
            .map(|j| j.join().unwrap_or_default())
            .collect()
    });
    for (f, (found, fails)) in per_finger.iter().enumerate() {
        if found.is_empty() {
            return Err(Error::Infeasible {
                phase: "grasp_synthesis".into(),
                finger: hand.fingers[f].name.clone(),
                time_s: 0.0,
                reason: format!(
                    "reaches no point of the {} mm ball at [{}, {}, {}] mm: of {} \
                     contact directions, {} are out of its reach (or their pre-grasp {:.1} mm out is) \
             and {} put its other links \
                     within {:.1} mm of the palm or {:.1} mm of the ball; move the ball towards the finger \
                     or leave the finger out",
                    mm(radius_m),
                    mm(center.x),
                    mm(center.y),
                    mm(center.z),
                    options.candidates,
                    fails[0],
                    options.pregrasp_clearance_m * 1e3,
                    fails[1],
                    options.clearance_m * 1e3,
                    options.ball_clearance_m * 1e3
                ),
            });
        }
    }
    let lists: Vec<&[Candidate]> = per_finger.iter().map(|(c, _)| c.as_slice()).collect();
    let tips: Vec<f64> = hand.fingers.iter().map(|f| f.tip_radius_m).collect();
    let choices = descend(&lists, &tips, center, radius_m, options.clearance_m);
    let wrench = WrenchSpaceOptions::new(center, radius_m);
    let mut refused = (0usize, 0usize, 0usize);
    let mut passed: Vec<(f64, BallGrasp)> = Vec::new();
    for (cost, choice) in choices.iter().take(PROVE) {
        let mut q = hand.rest_q.clone();
        for (f, &k) in choice.iter().enumerate() {
            hand.set_finger_values(f, &lists[f][k].values, &mut q);
        }
        let clear = scene.posture(&q, center, None);
        if clear.min_distance_m < options.clearance_m
            || clear.ball_distance_m < options.ball_clearance_m
            || clear.contact_depth_m > PAD_DEPTH_M
        {
            refused.0 += 1;
            continue;
        }
        // The approach: rest -> pre-grasp in joint space, clear of everything along the way.
        let normals: Vec<DVec3> = choice
            .iter()
            .enumerate()
            .map(|(f, &k)| lists[f][k].normal)
            .collect();
        let clear_path = pregrasp_posture(
            hand,
            &q,
            &normals,
            center,
            radius_m,
            options.pregrasp_clearance_m,
        )
        .is_ok_and(|pre| {
            (1..=APPROACH_PROBES).all(|k| {
                let s = k as f64 / APPROACH_PROBES as f64;
                let at: Vec<f64> = hand
                    .rest_q
                    .iter()
                    .zip(&pre)
                    .map(|(a, b)| a + (b - a) * s)
                    .collect();
                let c = scene.posture(&at, center, None);
                c.min_distance_m > 0.0 && c.ball_distance_m > 0.0
            })
        });
        if !clear_path {
            refused.2 += 1;
            continue;
        }
        let contacts: Vec<Contact> = choice
            .iter()
            .enumerate()
            .map(|(f, &k)| {
                let n = lists[f][k].normal;
                Contact::point(center + radius_m * n, -n, options.friction)
            })
            .collect();
        if !force_closure(&contacts, &wrench)? {
            refused.1 += 1;
            continue;
        }
        let epsilon = epsilon_l1(&contacts, &wrench)?;
        let weight = options.mass_kg * super::holds::GRAVITY_M_S2;
        let grips = vec![options.grip_n; contacts.len()];
        let mut alpha = f64::INFINITY;
        for d in cube_directions() {
            alpha = alpha.min(holding(&contacts, &grips, d * weight, &wrench)?.alpha);
        }
        let picked: Vec<Candidate> = choice
            .iter()
            .enumerate()
            .map(|(f, &k)| lists[f][k].clone())
            .collect();
        let inward: Vec<DVec3> = picked.iter().map(|c| -c.normal).collect();
        let shares = balanced_shares(&inward);
        let residual = inward
            .iter()
            .zip(&shares)
            .map(|(n, s)| *n * *s)
            .sum::<DVec3>()
            .length();
        let notes = vec![format!(
            "contacts chosen over the ball's surface: the inward normals sum to {:.3} and, \
             weighted by the grip's shares, to {residual:.3} (0: the fingers squeeze without \
             pushing); the smallest joint margin is {:.2} of its range (cost {cost:.3})",
            inward.iter().sum::<DVec3>().length(),
            picked
                .iter()
                .map(|c| c.margin)
                .fold(f64::INFINITY, f64::min),
        )];
        passed.push((
            residual,
            BallGrasp {
                q,
                contacts: picked,
                report: ChainGraspReport {
                    force_closure: true,
                    epsilon_l1: epsilon,
                    holding_alpha: alpha,
                    grip_n: options.grip_n,
                    grip_shares: shares,
                    reachable: per_finger
                        .iter()
                        .map(|(c, _)| [c.len(), options.candidates])
                        .collect(),
                    notes,
                },
            },
        ));
    }
    // Of the clear, force-closure choices, the one whose grip pushes the ball least first.
    let tried = passed.len();
    passed.sort_by(|a, b| a.0.total_cmp(&b.0));
    let grasps: Vec<BallGrasp> = passed
        .into_iter()
        .enumerate()
        .map(|(rank, (_, mut grasp))| {
            let which = match rank {
                0 => "the least-pushing".to_string(),
                k => format!("number {} by least pushing", k + 1),
            };
            grasp.report.notes.push(format!(
                "{which} of {tried} clear, force-closure choices; {} others were refused: {} \
                 put two fingers within {:.1} mm (or a link near the ball, or a pad into it), \
                 {} had no clear joint-space approach, {} were not force closure",
                refused.0 + refused.1 + refused.2,
                refused.0,
                options.clearance_m * 1e3,
                refused.2,
                refused.1
            ));
            grasp.report.notes.extend(scene.notes.iter().cloned());
            grasp
        })
        .collect();
    if !grasps.is_empty() {
        return Ok(grasps);
    }
    Err(Error::Infeasible {
        phase: "grasp_synthesis".into(),
        finger: "all".into(),
        time_s: 0.0,
        reason: format!(
            "every finger reaches the ball ({} contacts each at least), but of the {} best \
             choices {} put two fingers within {:.1} mm of each other (or a link near the ball, \
             or a fingertip's pad into it), {} have no clear joint-space approach from rest and \
             {} are not force closure with friction {}; move the ball or give a larger friction",
            lists.iter().map(|l| l.len()).min().unwrap_or(0),
            choices.len().min(PROVE),
            refused.0,
            options.clearance_m * 1e3,
            refused.2,
            refused.1,
            num(options.friction)
        ),
    })
}

/// The pre-grasp posture of the grasp posture `q`: each semi-ball `clearance_m` out from its
/// contact along its normal (`normals`, from the ball's centre), each finger solved from its
/// grasp posture (so that the line between them stays near one IK solution).
///
/// Errors: [`Error::Infeasible`] (phase `ik`) when a finger cannot reach its pre-grasp point.
pub fn pregrasp_posture(
    hand: &ChainHand,
    q: &[f64],
    normals: &[DVec3],
    center: DVec3,
    radius_m: f64,
    clearance_m: f64,
) -> Result<Vec<f64>> {
    let ik = TreeIkOptions {
        tolerance_m: 1e-10,
        ..TreeIkOptions::default()
    };
    let mut pre = q.to_vec();
    for (f, n) in normals.iter().enumerate() {
        let target = center + (radius_m + hand.fingers[f].tip_radius_m + clearance_m) * *n;
        pre = hand.solve_tip(f, target, &pre, &ik)?;
    }
    Ok(pre)
}

/// A length (m) in millimetres to 0.1 mm for a message, in exponent form when huge.
fn mm(metres: f64) -> impl std::fmt::Display {
    num((metres * 1e4).round() / 10.0)
}

/// The 26 directions of a cube's faces, edges and corners.
fn cube_directions() -> Vec<DVec3> {
    let mut out = Vec::with_capacity(26);
    for x in -1..=1 {
        for y in -1..=1 {
            for z in -1..=1 {
                if (x, y, z) != (0, 0, 0) {
                    out.push(DVec3::new(x as f64, y as f64, z as f64).normalize());
                }
            }
        }
    }
    out
}

/// The cost of a choice (lower is better), or `None` where two semi-balls would overlap.
fn cost(
    lists: &[&[Candidate]],
    choice: &[usize],
    tips: &[f64],
    center: DVec3,
    radius_m: f64,
    clearance_m: f64,
) -> Option<f64> {
    let k = choice.len() as f64;
    let mut sum = DVec3::ZERO;
    let mut margin = 0.0;
    for (f, &c) in choice.iter().enumerate() {
        let candidate = &lists[f][c];
        sum += candidate.normal;
        margin += candidate.margin.min(MARGIN_CAP);
        for (g, &d) in choice.iter().enumerate().skip(f + 1) {
            let a = center + (radius_m + tips[f]) * candidate.normal;
            let b = center + (radius_m + tips[g]) * lists[g][d].normal;
            if (a - b).length() < tips[f] + tips[g] + clearance_m {
                return None;
            }
        }
    }
    Some(sum.length() / k - MARGIN_WEIGHT * margin / k)
}

/// Choices of one candidate per finger, by coordinate descent from several starts, the best
/// first (duplicates removed).
fn descend(
    lists: &[&[Candidate]],
    tips: &[f64],
    center: DVec3,
    radius_m: f64,
    clearance_m: f64,
) -> Vec<(f64, Vec<usize>)> {
    let score = |choice: &[usize]| cost(lists, choice, tips, center, radius_m, clearance_m);
    let mut found: Vec<(f64, Vec<usize>)> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for start in 0..STARTS {
        // Spread the first finger's start over its candidates; the others at their best margin.
        let mut choice: Vec<usize> = lists
            .iter()
            .map(|l| {
                (0..l.len())
                    .max_by(|&a, &b| l[a].margin.total_cmp(&l[b].margin))
                    .unwrap_or(0)
            })
            .collect();
        choice[0] = start * lists[0].len() / STARTS;
        let mut current = score(&choice).unwrap_or(f64::INFINITY);
        for _round in 0..12 {
            let mut improved = false;
            for f in 0..lists.len() {
                for c in 0..lists[f].len() {
                    let old = choice[f];
                    choice[f] = c;
                    match score(&choice) {
                        Some(s) if s < current - 1e-12 => {
                            current = s;
                            improved = true;
                        }
                        _ => choice[f] = old,
                    }
                }
            }
            if !improved {
                break;
            }
        }
        if !current.is_finite() {
            continue;
        }
        // The optimum and every single-finger change of it, for the proof to fall back on.
        for f in 0..lists.len() {
            for c in 0..lists[f].len() {
                let mut other = choice.clone();
                other[f] = c;
                if let Some(s) = score(&other) {
                    if seen.insert(other.clone()) {
                        found.push((s, other));
                    }
                }
            }
        }
    }
    found.sort_by(|a, b| a.0.total_cmp(&b.0));
    found
}

/// Shares of the grip (mean 1, each at least [`MIN_GRIP_SHARE`]) that bring the inward normals
/// weighted by them nearest to balance, staying near equal shares: projected gradient descent on
/// `|sum s_i n_i|^2 + SHARE_SPREAD |s - 1|^2` (convex, four or five variables).
pub fn balanced_shares(inward: &[DVec3]) -> Vec<f64> {
    const SHARE_SPREAD: f64 = 0.05;
    let k = inward.len();
    if k == 0 {
        return Vec::new();
    }
    let mut s = vec![1.0; k];
    let step = 0.5 / (k as f64 + SHARE_SPREAD);
    for _ in 0..2000 {
        let net: DVec3 = inward.iter().zip(&s).map(|(n, w)| *n * *w).sum();
        for i in 0..k {
            let gradient = 2.0 * net.dot(inward[i]) + 2.0 * SHARE_SPREAD * (s[i] - 1.0);
            s[i] = (s[i] - step * gradient).max(MIN_GRIP_SHARE);
        }
    }
    let mean = s.iter().sum::<f64>() / k as f64;
    s.iter().map(|w| w / mean).collect()
}
