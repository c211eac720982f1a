//! Joint-space moves of a finger that keep its tip off the ball.
//!
//! A lifted finger's transfer and the final way home are moves in joint space, and the joints'
//! straight line between two postures near the ball can cut a corner through it (a finger
//! swinging past the ball's side grazes it by a fraction of a millimetre, which the check
//! rightly calls interference). The way taken is the shortest (in joint space) of a few that
//! keep the tip at least a floor distance from the ball's centre: the straight line; backing
//! off the ball first at one or both ends (the escape of [`release::escape`], which never
//! brings the tip nearer); back through the initial posture, which stands clear; or through a
//! corner of the box the two postures span (each joint first where one end has it, or at the
//! initial posture's or a range end's value: e.g. the finger curled before it swings in).

use glam::DVec3;

use crate::finger::FingerJoints;
use crate::hand::Hand;
use crate::trajectory::lerp4;

use super::release;

/// How far (m) a way may back off the ball at an end before it swings, tried in turn.
const BACK_OFFS_M: [f64; 3] = [0.01, 0.02, 0.04];

/// The points walked on each straight leg to test its distance from the ball.
const LEG_CHECKS: usize = 32;

/// A ball a finger's tip must keep off: its centre (palm frame) and the least distance of the
/// tip's centre from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Keepout {
    pub centre: DVec3,
    pub floor_m: f64,
}

/// The joint-space way of finger `index` from `from` to `to` that keeps its tip outside
/// `keepout`: the postures to walk in straight legs, the shortest of the candidates that
/// keep off; `None` when none does.
pub(crate) fn clear_way(
    hand: &Hand,
    index: usize,
    from: &FingerJoints,
    to: &FingerJoints,
    initial: &FingerJoints,
    keepout: Keepout,
) -> Option<Vec<FingerJoints>> {
    // The joints' straight line is the shortest way of all: taken when it keeps off.
    let straight = vec![*from, *to];
    if keeps_off(hand, index, &straight, keepout) {
        return Some(straight);
    }
    let finger = &hand.fingers[index].finger;
    let centre_in_base = hand.palm_to_base(index, keepout.centre);
    let backed_off =
        |start: &FingerJoints, by: f64| release::escape(finger, start, centre_in_base, by).ok();
    let mut candidates: Vec<Vec<FingerJoints>> = vec![vec![*from, *initial, *to]];
    let ranges = finger.geometry().joint_ranges_rad;
    let values = |j: usize| {
        let mut v = vec![from[j], to[j], initial[j]];
        if j == 1 {
            v.extend([ranges[j].min, ranges[j].max]);
        }
        v
    };
    for a in values(0) {
        for b in values(1) {
            for c in values(2) {
                let corner = finger.coupled([a, b, c]);
                if corner != *from && corner != *to && finger.within_ranges(&corner) {
                    candidates.push(vec![*from, corner, *to]);
                }
            }
        }
    }
    for by in BACK_OFFS_M {
        let off_from = backed_off(from, by);
        let off_to = backed_off(to, by).map(|mut path| {
            path.reverse();
            path
        });
        if let Some(off_from) = &off_from {
            candidates.push([off_from.as_slice(), &[*to]].concat());
            candidates.push([off_from.as_slice(), &[*initial, *to]].concat());
        }
        if let Some(off_to) = &off_to {
            candidates.push([&[*from], off_to.as_slice()].concat());
            candidates.push([&[*from, *initial], off_to.as_slice()].concat());
        }
        if let (Some(off_from), Some(off_to)) = (&off_from, &off_to) {
            candidates.push([off_from.as_slice(), off_to.as_slice()].concat());
        }
    }
    candidates
        .into_iter()
        .filter(|way| keeps_off(hand, index, way, keepout))
        .min_by(|a, b| joint_length(a).total_cmp(&joint_length(b)))
}

/// Whether every straight leg of `way` keeps finger `index`'s tip outside `keepout`.
pub(crate) fn keeps_off(hand: &Hand, index: usize, way: &[FingerJoints], keepout: Keepout) -> bool {
    way.windows(2).all(|leg| {
        (0..=LEG_CHECKS).all(|k| {
            let q = lerp4(&leg[0], &leg[1], k as f64 / LEG_CHECKS as f64);
            (hand.tip_in_palm(index, &q) - keepout.centre).length() >= keepout.floor_m
        })
    })
}

/// The joint-space length of a polyline of postures.
fn joint_length(way: &[FingerJoints]) -> f64 {
    way.windows(2)
        .map(|w| release::joint_distance(&w[0], &w[1]))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The BH-4's index, two postures either side of a ball placed where the joints' straight
    /// line between them passes: the way found keeps off, and is the straight line when that
    /// already does.
    #[test]
    fn a_way_around_the_ball_keeps_the_tip_off_it() {
        let hand = Hand::bh4();
        let index = 1;
        let finger = &hand.fingers[index].finger;
        let initial = finger.initial_joints();
        let a = finger.coupled([-0.3, 1.45, 0.6]);
        let b = finger.coupled([0.3, 1.45, 0.6]);
        assert!(finger.within_ranges(&a) && finger.within_ranges(&b));
        let middle = lerp4(&a, &b, 0.5);
        let (tip_a, tip_b) = (hand.tip_in_palm(index, &a), hand.tip_in_palm(index, &b));
        let tip_middle = hand.tip_in_palm(index, &middle);
        // A keep-out centred where the straight line's middle passes, reaching to 1 mm short of
        // the nearer end.
        let centre = tip_middle;
        let floor = (tip_a - centre).length().min((tip_b - centre).length()) - 0.001;
        let keepout = Keepout {
            centre,
            floor_m: floor,
        };
        assert!(!keeps_off(&hand, index, &[a, b], keepout));
        let way = clear_way(&hand, index, &a, &b, &initial, keepout).expect("a way around");
        assert!(keeps_off(&hand, index, &way, keepout));
        // Walked as the sampler walks it, densely: never inside the keep-out.
        let nearest = (0..=1000)
            .map(|k| release::along(&way, k as f64 / 1000.0))
            .map(|q| (hand.tip_in_palm(index, &q) - centre).length())
            .fold(f64::INFINITY, f64::min);
        assert!(nearest >= floor - 1e-4, "{nearest} < {floor}");
        assert_eq!((way[0], way[way.len() - 1]), (a, b));
        assert!(way.iter().all(|q| finger.within_ranges(q)));
        // Far from the ball the straight line is the way.
        let far = Keepout {
            centre: centre + DVec3::new(0.0, 0.0, 1.0),
            floor_m: floor,
        };
        assert_eq!(
            clear_way(&hand, index, &a, &b, &initial, far),
            Some(vec![a, b])
        );
    }
}
