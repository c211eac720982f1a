//! Where to put a ball so that every finger of a chain hand can touch it: the places where the
//! fingertips' workspaces overlap on a shell of the ball's radius, for hands whose user does not
//! know where the grasp lies (a layout nobody has planned on before).
//!
//! Each finger's semi-ball centre is sampled over its joint ranges (forward kinematics of
//! `samples` postures, a fixed seed: the same hand gives the same places). A candidate centre `c`
//! on a grid over the samples' bounding box scores, per finger, the samples within
//! `SHELL_M` of the sphere of radius `R + r_tip` about `c` (where the semi-ball touches the
//! ball); its score is the least over the fingers. Centres whose ball would cut the palm are
//! left out. The best, at least a radius apart, come first.

use glam::DVec3;

use crate::check::chain::ChainScene;
use crate::tree::chain_hand::ChainHand;

/// How far (m) a sampled semi-ball centre may be from the touching shell and count.
pub const SHELL_M: f64 = 0.004;

/// A place for the ball and how well the fingers reach it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BallPlace {
    /// The ball's centre (palm frame, m).
    pub center_m: DVec3,
    /// The least, over the fingers, of the sampled postures whose semi-ball touches the ball.
    pub score: usize,
}

/// Up to `count` places for a ball of radius `radius_m`, the best first, from `samples`
/// postures per finger on a grid of `step_m`.
///
/// ```
/// # fn main() -> handplan::Result<()> {
/// use handplan::tree::{chain_hand::ChainHand, mjcf::from_mjcf_str, paper_finger::TreeFingerSpec};
/// // Two fingers facing each other across the palm: the ball goes between them.
/// let finger = |name: &str, x: f64, turn: &str| format!(r#"
///   <body name="{name}1" pos="{x} 0 0" euler="0 0 {turn}"><joint name="{name}j1" axis="0 1 0" range="-1.5 1.5"/>
///     <body name="{name}2" pos="0 0 0.05"><joint name="{name}j2" axis="0 1 0" range="-1.5 1.5"/>
///       <body name="{name}tip" pos="0 0 0.04"/></body></body>"#);
/// let xml = format!(r#"<mujoco><compiler angle="radian"/><worldbody><body name="palm">{}{}</body>
///   </worldbody></mujoco>"#, finger("a", -0.04, "0"), finger("b", 0.04, "3.14159265"));
/// let tree = from_mjcf_str(&xml, "pinch.xml")?;
/// let spec = |n: &str| TreeFingerSpec { name: n.into(), tip_body: format!("{n}tip"),
///     tip_point_m: Default::default(), tip_radius_m: 0.008, coupling: None, link_radii_m: [0.0; 3] };
/// let hand = ChainHand::new(tree, "pinch", "palm", &[spec("a"), spec("b")])?;
/// let places = handplan::grasp::placement::ball_places(&hand, 0.02, 3, 2000, 0.005);
/// assert!(places[0].score > 0);
/// assert!(places[0].center_m.x.abs() < 0.02, "between the fingers: {:?}", places[0]);
/// # Ok(()) }
/// ```
pub fn ball_places(
    hand: &ChainHand,
    radius_m: f64,
    count: usize,
    samples: usize,
    step_m: f64,
) -> Vec<BallPlace> {
    if hand.fingers.is_empty() || !(radius_m > 0.0 && step_m > 0.0) || !radius_m.is_finite() {
        return Vec::new();
    }
    let tips = sample_tips(hand, samples);
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for p in tips.iter().flatten() {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return Vec::new();
    }
    let cells = ((hi - lo) / step_m).ceil().as_uvec3();
    // A grid of tens of thousands of centres at most.
    if u64::from(cells.x + 1) * u64::from(cells.y + 1) * u64::from(cells.z + 1) > 200_000 {
        return Vec::new();
    }
    let scene = ChainScene::new(hand, radius_m);
    let mut scored = Vec::new();
    for i in 0..=cells.x {
        for j in 0..=cells.y {
            for k in 0..=cells.z {
                let c = lo + DVec3::new(f64::from(i), f64::from(j), f64::from(k)) * step_m;
                let score = hand
                    .fingers
                    .iter()
                    .zip(&tips)
                    .map(|(f, points)| {
                        let shell = radius_m + f.tip_radius_m;
                        points
                            .iter()
                            .filter(|p| ((**p - c).length() - shell).abs() < SHELL_M)
                            .count()
                    })
                    .min()
                    .unwrap_or(0);
                if score > 0 {
                    scored.push(BallPlace { center_m: c, score });
                }
            }
        }
    }
    scored.sort_by_key(|p| std::cmp::Reverse(p.score));
    let mut out: Vec<BallPlace> = Vec::new();
    for place in scored {
        if out.len() >= count {
            break;
        }
        if out
            .iter()
            .any(|o| (o.center_m - place.center_m).length() < radius_m)
        {
            continue;
        }
        if scene.palm_distance(place.center_m) <= 0.0 {
            continue;
        }
        out.push(place);
    }
    out
}

/// Each finger's semi-ball centres (palm frame) over `samples` postures spread over its ranges.
fn sample_tips(hand: &ChainHand, samples: usize) -> Vec<Vec<DVec3>> {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut unit = move || {
        // xorshift64*: a fixed sequence, the same places every run.
        seed ^= seed >> 12;
        seed ^= seed << 25;
        seed ^= seed >> 27;
        (seed.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut out = vec![Vec::with_capacity(samples); hand.fingers.len()];
    for _ in 0..samples {
        let mut q = hand.rest_q.clone();
        for f in &hand.fingers {
            for &j in f.joints() {
                if let Some(r) = hand.tree.joints[j].range_rad {
                    q[j] = r.min + (r.max - r.min) * unit();
                }
            }
        }
        hand.tree.apply_couplings(&mut q);
        let Ok(poses) = hand.body_poses_in_palm(&q) else {
            continue;
        };
        for (points, f) in out.iter_mut().zip(&hand.fingers) {
            points.push(poses[f.tip_body].transform_point(f.tip_point_m));
        }
    }
    out
}
