//! Finger gaiting: turning the held ball farther than one grasp can roll it, in strokes.
//!
//! Each finger alone can roll along the operation's axis over an interval of the ball's angle,
//! `[lo_i, hi_i]` around its grasped state, until it would leave its joint range, straighten,
//! or touch with its rim ([`crate::grasp::reach`], one finger at a time). Rolling depends only on
//! the ball's motion relative to the finger, and the ball is a sphere turning about its centre,
//! so a finger put back down where it would have been at angle `theta` (its *virtual angle*) can
//! roll on from there as if it had rolled all the way. A gait is then:
//!
//! 1. the fingers whose interval covers the whole rotation roll all the way and are never lifted
//!    (a contact near the axis barely moves);
//! 2. a first stroke from the grasp, as far as every other finger can go (`min hi_i`, with a
//!    margin);
//! 3. a round of re-placements: every such finger put down where the next stroke of length `L`
//!    keeps it inside its interval with the margin at both ends (`start_i`); strokes of `L` and
//!    rounds until the whole angle is turned, the translation (if any) in the last stroke.
//!
//! The order of a round, and any extra moves it needs, come from a search over the fingers'
//! positions (at the end of the stroke, at their start, or at an end of their interval, which
//! spreads them around the ball): the fewest re-placements that bring every finger to its start
//! while every lift leaves the others holding the ball under the task's gravity, at least
//! [`MIN_HOLDING_ALPHA`] times its weight, the highest such margin among equals. On the BH-4 the
//! thumb faces three fingers: lifting it needs the index and the ring spread to the ends of their
//! reach first, so that the three hold the ball between them. Where no order works, the failure
//! names the finger that could not be lifted, and the planner tries the grasp again with that
//! finger touching nearer the axis, where it rolls through the whole turn ([`super::pivot`]).

use std::collections::HashMap;

use glam::{DQuat, DVec3, EulerRot};
use glamx::DPose3;

use super::sampling::{Program, Replacement, Stroke};
use crate::error::{Error, Result};
use crate::finger::FingerJoints;
use crate::grasp::reach::{rotation_reach, Grasped, ReachOptions};
use crate::grasp::GraspTargets;
use crate::hand::Hand;
use crate::motion::CompoundMotion;
use crate::plan::{Phase, PhaseKind};
use crate::rolling::RollingFinger;
use crate::task::{Task, MAX_SAMPLES};
use crate::trajectory::QUINTIC_PEAK_RATE;

/// The share of each finger's interval a gait uses (the rest is kept as margin at both ends).
pub const GAIT_MARGIN: f64 = 0.85;

/// The least multiple of the ball's weight the fingers that stay must hold while one lifts.
pub const MIN_HOLDING_ALPHA: f64 = 1.5;

/// The most strokes a gait may have.
pub const MAX_STROKES: usize = 60;

/// The share of the joint speed limit a gait's phases are sized for (the rest is left for the
/// lift and the touch-down, which the travel between the stroke's ends does not count).
pub const SPEED_SHARE: f64 = 0.7;

/// The share of the joint speed limit a re-placement's transfer is sized for, on the joints'
/// change between its ends (its path around the ball moves them more).
pub const TRANSFER_SPEED_SHARE: f64 = 0.35;

/// The shortest stroke worth a re-placement (deg).
pub const MIN_STROKE_DEG: f64 = 2.0;

/// How well the fingers at the given joints (`None`: not touching) hold the ball under the
/// task's gravity: the multiple of its weight they resist.
pub(crate) type HoldingTest<'a> = dyn Fn(&[Option<FingerJoints>]) -> Result<f64> + 'a;

/// What the gait needs of the grasp and the hand.
pub(crate) struct GaitInput<'a> {
    pub task: &'a Task,
    pub hand: &'a Hand,
    pub targets: &'a GraspTargets,
    pub holds: &'a HoldingTest<'a>,
}

/// Why no gait: the error, and the finger that cannot be lifted where that is what stopped it.
#[derive(Debug)]
pub(crate) struct GaitFailure {
    pub error: Error,
    pub unliftable: Option<usize>,
}

impl From<Error> for GaitFailure {
    fn from(error: Error) -> Self {
        GaitFailure {
            error,
            unliftable: None,
        }
    }
}

/// A gait and why it is so.
pub(crate) struct Gait {
    pub program: Program,
    pub notes: Vec<String>,
}

fn infeasible(finger: &str, reason: String) -> Error {
    Error::Infeasible {
        phase: "gait".into(),
        finger: finger.into(),
        time_s: 0.0,
        reason,
    }
}

/// The rotation of the task's operation as an axis and an angle (deg).
pub(crate) fn rotation_of(task: &Task) -> (DVec3, f64) {
    let (axis, angle) = task.operation.rotation().to_axis_angle();
    (axis, angle.to_degrees())
}

/// Where a finger is in a round.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Spot {
    /// Where the stroke before left it.
    End,
    /// Where the next stroke starts it.
    Start,
    /// At the upper end of its interval along the axis.
    High,
    /// At the lower end.
    Low,
    /// Off its path, spread around the ball: on the grasp's circle, [`SPREAD_DEG`] farther in
    /// azimuth than its grasp (towards positive azimuths).
    SpreadPlus,
    /// Likewise towards negative azimuths.
    SpreadMinus,
}

/// How far around the ball (deg of azimuth on the grasp's contact circle, the farthest of these
/// the finger reaches) a finger may be spread to hold the ball for another one's lift.
pub const SPREAD_DEG: [f64; 4] = [50.0, 40.0, 30.0, 20.0];

/// Where a finger may land: a finger that is re-placed ends the round at its start; one that
/// rolls all the way ends where it was; either may be spread to hold the ball meanwhile.
fn landings(replaced: bool) -> &'static [Spot] {
    if replaced {
        &[
            Spot::Start,
            Spot::High,
            Spot::Low,
            Spot::SpreadPlus,
            Spot::SpreadMinus,
        ]
    } else {
        &[Spot::End, Spot::SpreadPlus, Spot::SpreadMinus]
    }
}

/// One finger's rolling along the axis from its grasped state.
struct Roller<'a> {
    hand: &'a Hand,
    home: FingerJoints,
    index: usize,
    centre: DVec3,
    axis: DVec3,
    radius: f64,
}

impl Roller<'_> {
    /// Its joints at a virtual angle (deg): rolled that far from the grasp.
    fn joints(&self, angle: f64) -> Result<FingerJoints> {
        let rolling = RollingFinger {
            hand: self.hand,
            index: self.index,
            ball_radius_m: self.radius,
            shape: None,
        };
        let from = DPose3::from_translation(self.centre);
        let to = DPose3::from_parts(
            self.centre,
            DQuat::from_axis_angle(self.axis, angle.to_radians()),
        );
        rolling.roll(&self.home, &from, &to)
    }
}

/// The interval of virtual angles (deg, with the margin [`GAIT_MARGIN`]) over which finger
/// `finger`, alone, rolls the ball about `axis` from `joints` (every finger's): searched far enough
/// to tell whether it rolls through a turn of `total_deg`.
pub(crate) fn interval_alone(
    hand: &Hand,
    object: &crate::object::Object,
    joints: &[FingerJoints],
    finger: usize,
    axis: DVec3,
    total_deg: f64,
) -> (f64, f64) {
    let options = ReachOptions {
        check: None,
        max_angle_deg: (total_deg / GAIT_MARGIN + 1.0).max(ReachOptions::default().max_angle_deg),
        ..ReachOptions::default()
    };
    let alone = Grasped {
        joints: joints.to_vec(),
        holding: (0..joints.len()).map(|k| k == finger).collect(),
    };
    let ahead = rotation_reach(hand, object, &alone, axis, &options);
    let behind = rotation_reach(hand, object, &alone, -axis, &options);
    (
        -GAIT_MARGIN * behind.max_angle_deg,
        GAIT_MARGIN * ahead.max_angle_deg,
    )
}

/// The largest joint change between two postures (rad).
fn travel(a: &FingerJoints, b: &FingerJoints) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Plans the gait that turns the ball by the task's rotation with the grasp `targets`.
pub(crate) fn plan_gait(input: &GaitInput<'_>) -> std::result::Result<Gait, GaitFailure> {
    let GaitInput {
        task,
        hand,
        targets,
        holds,
    } = *input;
    let centre = task.object.center();
    let Some(radius_m) = task.object.ball_radius_m() else {
        return Err(GaitFailure::from(infeasible(
            "all",
            format!(
                "a gait turns a ball; a {} is moved by translations only",
                task.object.shape_name()
            ),
        )));
    };
    let pivot = DVec3::from_array(task.operation.base_point_m);
    if pivot.distance(centre) > 1e-9 {
        return Err(GaitFailure::from(infeasible(
            "all",
            format!(
                "a gait turns the ball about its centre; the operation's base point {pivot} is \
                 elsewhere: set operation.base_point_m to the ball's centre, or turn the ball \
                 less (within one grasp's reach)"
            ),
        )));
    }
    let (axis, total) = rotation_of(task);
    let name = |i: usize| hand.fingers[i].finger.name().to_string();
    let home: Vec<FingerJoints> = targets
        .fingers
        .iter()
        .zip(hand.initial_joints())
        .map(|(f, rest)| f.as_ref().map_or(rest, |f| f.contact_joints))
        .collect();
    let holding: Vec<bool> = targets.fingers.iter().map(Option::is_some).collect();
    let rollers: Vec<Roller> = (0..hand.fingers.len())
        .map(|i| Roller {
            hand,
            home: home[i],
            index: i,
            centre,
            axis,
            radius: radius_m,
        })
        .collect();

    // Each finger's interval along the axis, alone, with the margin.
    let mut interval: Vec<(f64, f64)> = vec![(0.0, 0.0); hand.fingers.len()];
    for (i, slot) in interval.iter_mut().enumerate() {
        if holding[i] {
            *slot = interval_alone(hand, &task.object, &home, i, axis, total);
        }
    }
    let (through, replaced): (Vec<usize>, Vec<usize>) = (0..holding.len())
        .filter(|&i| holding[i])
        .partition(|&i| interval[i].1 >= total);
    if replaced.is_empty() {
        return Err(GaitFailure::from(infeasible(
            "all",
            "every finger reaches the whole rotation: the operation is one stroke, not a gait"
                .into(),
        )));
    }
    let (first, first_finger) = replaced
        .iter()
        .map(|&i| (interval[i].1, i))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap_or((0.0, replaced[0]));
    if first < MIN_STROKE_DEG {
        return Err(GaitFailure::from(infeasible(
            &name(first_finger),
            format!(
                "can roll the ball only {first:.1} deg about {axis:.3} from the grasp; a gait \
                 needs strokes of at least {MIN_STROKE_DEG} deg (another grasp, or the other \
                 sense of the axis)"
            ),
        )));
    }
    let (longest, narrowest) = replaced
        .iter()
        .map(|&i| (interval[i].1 - interval[i].0, i))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap_or((0.0, first_finger));
    let rest = total - first;
    let count = (rest / longest).ceil() as usize;
    if longest < MIN_STROKE_DEG || count + 1 > MAX_STROKES {
        return Err(GaitFailure::from(infeasible(
            &name(narrowest),
            format!(
                "rolls over only {longest:.1} deg about {axis:.3}: {total:.1} deg would take more \
                 than {MAX_STROKES} strokes"
            ),
        )));
    }
    let stroke = rest / count as f64;
    // Where each re-placed finger lands for a stroke: its interval's middle less half a stroke,
    // so that the stroke keeps the margin at both ends.
    let start: Vec<f64> = (0..hand.fingers.len())
        .map(|i| {
            let (lo, hi) = interval[i];
            lo + 0.5 * ((hi - lo) - stroke)
        })
        .collect();
    let angle_of = |i: usize, spot: Spot, round: usize| match spot {
        Spot::End if round == 0 => first,
        Spot::End => start[i] + stroke,
        Spot::Start => start[i],
        Spot::High => interval[i].1,
        Spot::Low => interval[i].0,
        // Off the axis: not a virtual angle (the spread postures are looked up, not rolled).
        Spot::SpreadPlus | Spot::SpreadMinus => f64::NAN,
    };

    // The spread spots: on the grasp's contact circle, farther around the ball in azimuth (the
    // farthest of SPREAD_DEG the finger reaches facing the ball), the same in every round.
    let mut spread: HashMap<(usize, Spot), FingerJoints> = HashMap::new();
    for (i, f) in targets.fingers.iter().enumerate() {
        let Some(f) = f else { continue };
        for (spot, sign) in [(Spot::SpreadPlus, 1.0), (Spot::SpreadMinus, -1.0)] {
            if let Some(q) = spread_contact(hand, i, f, centre, sign) {
                spread.insert((i, spot), q);
            }
        }
    }
    // The search over a round's re-placements, on the fingers' postures at their spots.
    let mut cache: HashMap<(usize, u64), FingerJoints> = HashMap::new();
    let mut joints_at = |i: usize, angle: f64| -> Result<FingerJoints> {
        let key = (i, angle.to_bits());
        if let Some(q) = cache.get(&key) {
            return Ok(*q);
        }
        let q = rollers[i].joints(angle)?;
        cache.insert(key, q);
        Ok(q)
    };
    let check = crate::check::CheckOptions::default();
    let clear = |joints: &[FingerJoints]| {
        crate::check::check_posture(hand, &task.object, centre, joints, &holding, true, &check)
            .is_none()
    };
    let mut rounds: Vec<Vec<(usize, Spot, f64, FingerJoints)>> = Vec::new();
    for round in 0..count {
        // The fingers that roll all the way are wherever the ball's turn has taken them.
        let ball = first + round as f64 * stroke;
        let mut posture = |i: usize, spot: Spot| -> Option<FingerJoints> {
            match spot {
                Spot::SpreadPlus | Spot::SpreadMinus => spread.get(&(i, spot)).copied(),
                Spot::End if through.contains(&i) => joints_at(i, ball).ok(),
                _ => joints_at(i, angle_of(i, spot, round)).ok(),
            }
        };
        let search = RoundSearch {
            replaced: &replaced,
            through: &through,
            fingers: hand.fingers.len(),
            rest: &home,
            holds,
            clear: &clear,
        };
        let moves = search
            .run(&mut posture)
            .map_err(|(finger, alpha)| GaitFailure {
                unliftable: Some(finger),
                error: infeasible(
                    &name(finger),
                    format!(
                    "no order of re-placements keeps the ball held in round {} of the gait: the \
                     best lift that fails ({} lifted) leaves the others holding {alpha:.2} times \
                     the ball's weight under the task's gravity, less than {MIN_HOLDING_ALPHA} (0: \
                     their grip cannot balance without friction); turn the palm, grip harder \
                     (grasp.grip_force_n) or raise the friction",
                    round + 1,
                    name(finger)
                ),
                ),
            })?;
        rounds.push(moves);
    }

    // Joint travels size the phases: no joint faster than SPEED_SHARE of the limit (a quintic's
    // peak speed is 1.875 times its mean).
    let speed = SPEED_SHARE * task.timing.max_joint_speed_rad_s / QUINTIC_PEAK_RATE;
    // A transfer around the ball (or back through the initial posture) moves the joints more
    // than the straight line between its ends: sized on a smaller share.
    let transfer_speed =
        TRANSFER_SPEED_SHARE * task.timing.max_joint_speed_rad_s / QUINTIC_PEAK_RATE;
    let fingers_holding: Vec<usize> = (0..holding.len()).filter(|&i| holding[i]).collect();
    let mut first_travel: f64 = 0.0;
    let mut stroke_travel: f64 = 0.0;
    for &i in &fingers_holding {
        first_travel = first_travel.max(travel(&home[i], &rollers[i].joints(first)?));
        if replaced.contains(&i) {
            let (a, b) = (start[i], start[i] + stroke);
            stroke_travel =
                stroke_travel.max(travel(&rollers[i].joints(a)?, &rollers[i].joints(b)?));
        } else {
            stroke_travel = stroke_travel.max(travel(
                &rollers[i].joints(first)?,
                &rollers[i].joints(first + stroke)?,
            ));
        }
    }
    let [_, _, transfer_share, _, _] = crate::plan::schedule::REPLACE_PARTS;

    // The program: phases with times, strokes and re-placements.
    let t = &task.timing;
    let mut phases: Vec<Phase> = Vec::new();
    let mut clock = 0.0;
    // Phase boundaries on the sample grid: every phase starts and ends at a sample.
    let period = 1.0 / t.rate_hz;
    let mut push = |name: String, kind: PhaseKind, duration: f64, finger: Option<String>, note| {
        let duration = (duration / period - 1e-9).ceil().max(1.0) * period;
        phases.push(Phase {
            name,
            start_s: clock,
            end_s: clock + duration,
            kind,
            holding: Vec::new(),
            finger,
            note,
        });
        clock += duration;
    };
    push(
        "approach".into(),
        PhaseKind::Approach,
        t.approach_s,
        None,
        String::new(),
    );
    push(
        "grasp".into(),
        PhaseKind::Grasp,
        t.grasp_s,
        None,
        String::new(),
    );
    let stroke_motion = |deg: f64, last: bool| {
        let (z, y, x) = DQuat::from_axis_angle(axis, deg.to_radians()).to_euler(EulerRot::ZYX);
        Stroke {
            motion: CompoundMotion {
                translation_m: if last {
                    task.operation.translation_m
                } else {
                    [0.0; 3]
                },
                rotation_xyz_rad: [x, y, z],
                base_point_m: centre.to_array(),
            },
        }
    };
    let mut strokes = vec![stroke_motion(first, count == 0)];
    let mut replacements = Vec::new();
    push(
        "operate 1".into(),
        PhaseKind::Operate,
        t.stroke_s.max(first_travel / speed),
        None,
        format!("{first:.1} deg"),
    );
    for (round, moves) in rounds.iter().enumerate() {
        // Where each finger is as the round goes: its joints.
        let ball = first + round as f64 * stroke;
        let mut at: Vec<FingerJoints> = Vec::with_capacity(hand.fingers.len());
        for i in 0..hand.fingers.len() {
            at.push(if replaced.contains(&i) {
                rollers[i].joints(angle_of(i, Spot::End, round))?
            } else if holding[i] {
                rollers[i].joints(ball)?
            } else {
                home[i]
            });
        }
        for &(f, spot, alpha, landing) in moves {
            let why = format!(
                "{} lifted (the others hold {alpha:.2} times the ball's weight), put down {}",
                name(f),
                match spot {
                    Spot::Start => "where the next stroke starts it",
                    Spot::End => "back where it was rolling",
                    Spot::High | Spot::Low =>
                        "at an end of its reach along the axis, to hold the ball for another",
                    Spot::SpreadPlus | Spot::SpreadMinus =>
                        "spread around the ball, to hold it for another",
                }
            );
            let duration = t
                .replace_s
                .max(travel(&at[f], &landing) / transfer_speed / transfer_share);
            at[f] = landing;
            push(
                format!("re-place {}", name(f)),
                PhaseKind::Replace,
                duration,
                Some(name(f)),
                why,
            );
            replacements.push(Replacement { finger: f, landing });
        }
        push(
            format!("operate {}", round + 2),
            PhaseKind::Operate,
            t.stroke_s.max(stroke_travel / speed),
            None,
            format!("{stroke:.1} deg"),
        );
        strokes.push(stroke_motion(stroke, round + 1 == count));
    }
    push(
        "return".into(),
        PhaseKind::Return,
        t.return_s,
        None,
        String::new(),
    );
    if clock * t.rate_hz > MAX_SAMPLES {
        return Err(GaitFailure::from(infeasible(
            "all",
            format!(
                "the gait lasts {clock:.1} s, {:.0} samples at {} Hz, more than the \
                 {MAX_SAMPLES:.0} a plan may hold; lower timing.rate_hz or shorten \
                 timing.stroke_s and timing.replace_s",
                clock * t.rate_hz,
                t.rate_hz
            ),
        )));
    }

    let mut notes = vec![format!(
        "turning {total:.1} deg about [{:.3}, {:.3}, {:.3}] in {} strokes: {first:.1} deg from \
         the grasp (as far as {} can roll, with a {:.0}% margin), then {count} of {stroke:.1} \
         deg, with {} re-placements in all",
        axis.x,
        axis.y,
        axis.z,
        count + 1,
        name(first_finger),
        (1.0 - GAIT_MARGIN) * 100.0,
        replacements.len()
    )];
    for &i in &fingers_holding {
        let (lo, hi) = interval[i];
        notes.push(if replaced.contains(&i) {
            format!(
                "{} rolls over [{lo:.1}, {hi:.1}] deg alone (with the margin): it lands at \
                 {:.1} deg and rolls to {:.1}",
                name(i),
                start[i],
                start[i] + stroke
            )
        } else {
            format!(
                "{} rolls over [{lo:.1}, {hi:.1}] deg alone, the whole turn: it is never lifted",
                name(i)
            )
        });
    }
    for (round, moves) in rounds.iter().enumerate() {
        let order: Vec<String> = moves
            .iter()
            .map(|(f, spot, _, _)| match spot {
                Spot::Start | Spot::End => name(*f),
                _ => format!("{} (to hold for another)", name(*f)),
            })
            .collect();
        notes.push(format!(
            "round {}: {} lifted in turn",
            round + 1,
            order.join(", ")
        ));
    }
    Ok(Gait {
        program: Program {
            phases,
            strokes,
            replacements,
        },
        notes,
    })
}

/// A finger's contact spread around the ball from its grasp: on the grasp's contact circle at
/// `sign` times the farthest of [`SPREAD_DEG`] it reaches in azimuth, facing the ball.
fn spread_contact(
    hand: &Hand,
    index: usize,
    grasp: &crate::grasp::FingerTargets,
    centre: DVec3,
    sign: f64,
) -> Option<FingerJoints> {
    let out = grasp.normal;
    let distance = grasp.contact.distance(centre);
    let (azimuth, elevation) = (out.y.atan2(out.x), out.z.clamp(-1.0, 1.0).asin());
    let finger = &hand.fingers[index];
    for degrees in SPREAD_DEG {
        let a = azimuth + sign * degrees.to_radians();
        let normal = DVec3::new(
            elevation.cos() * a.cos(),
            elevation.cos() * a.sin(),
            elevation.sin(),
        );
        let tip = centre + distance * normal;
        let Ok(solutions) = hand.inverse_in_palm(index, tip, Some(&grasp.contact_joints)) else {
            continue;
        };
        let facing = solutions.iter().find(|s| {
            let p = finger.finger.joint_points(&s.joints);
            let link4 = finger
                .palm_from_base
                .transform_vector((p[3] - p[2]).normalize());
            link4.dot(-normal) >= crate::grasp::MIN_FACING_COS
        });
        if let Some(s) = facing {
            return Some(s.joints);
        }
    }
    None
}

/// The search of one round of re-placements: the fewest lifts that bring every re-placed finger
/// from the end of the stroke to its start (and every other finger back where it rolls), each
/// lift leaving the others holding the ball (at least [`MIN_HOLDING_ALPHA`]) and each landing
/// clear of interference, the highest least margin among equals.
struct RoundSearch<'a> {
    replaced: &'a [usize],
    through: &'a [usize],
    fingers: usize,
    /// The postures of the fingers that do not hold the ball.
    rest: &'a [FingerJoints],
    holds: &'a HoldingTest<'a>,
    clear: &'a dyn Fn(&[FingerJoints]) -> bool,
}

/// One move of a round: the finger, where it lands, the others' holding margin while it is
/// lifted, and its joints at the landing.
type Move = (usize, Spot, f64, FingerJoints);

impl RoundSearch<'_> {
    /// The moves in order; on failure the finger whose failing lift held best, and that margin.
    fn run(
        &self,
        posture: &mut dyn FnMut(usize, Spot) -> Option<FingerJoints>,
    ) -> std::result::Result<Vec<Move>, (usize, f64)> {
        let movers: Vec<(usize, bool)> = self
            .replaced
            .iter()
            .map(|&i| (i, true))
            .chain(self.through.iter().map(|&i| (i, false)))
            .collect();
        let n = movers.len();
        type State = Vec<Spot>;
        let start: State = vec![Spot::End; n];
        let goal: State = movers
            .iter()
            .map(|&(_, replaced)| if replaced { Spot::Start } else { Spot::End })
            .collect();
        let joints_of = |state: &State,
                         without: Option<usize>,
                         posture: &mut dyn FnMut(usize, Spot) -> Option<FingerJoints>|
         -> Option<Vec<Option<FingerJoints>>> {
            let mut all: Vec<Option<FingerJoints>> = vec![None; self.fingers];
            for (k, &(i, _)) in movers.iter().enumerate() {
                if Some(k) != without {
                    all[i] = Some(posture(i, state[k])?);
                }
            }
            Some(all)
        };
        // Per state: the best least margin of the fewest moves reaching it, and how.
        let mut best: HashMap<State, (f64, Option<(State, Move)>)> = HashMap::new();
        best.insert(start.clone(), (f64::INFINITY, None));
        let mut layer = vec![start];
        let mut failure: Option<(usize, f64)> = None;
        for _ in 0..3 * n {
            let mut next: Vec<State> = Vec::new();
            for state in &layer {
                let margin = best[state].0;
                for (k, &(finger, replaced)) in movers.iter().enumerate() {
                    let alpha = match joints_of(state, Some(k), posture) {
                        Some(others) => (self.holds)(&others).unwrap_or(0.0),
                        None => 0.0,
                    };
                    if alpha < MIN_HOLDING_ALPHA {
                        if failure.is_none_or(|(_, b)| alpha > b) {
                            failure = Some((finger, alpha));
                        }
                        continue;
                    }
                    for &spot in landings(replaced) {
                        if spot == state[k] {
                            continue;
                        }
                        let Some(landing) = posture(finger, spot) else {
                            continue;
                        };
                        let mut to = state.clone();
                        to[k] = spot;
                        let least = margin.min(alpha);
                        let better = match best.get(&to) {
                            None => true,
                            Some((m, _)) => next.contains(&to) && least > *m,
                        };
                        if !better {
                            continue;
                        }
                        // The landing must be clear of the other fingers and the palm.
                        let Some(all) = joints_of(&to, None, posture) else {
                            continue;
                        };
                        let all: Vec<FingerJoints> = all
                            .iter()
                            .zip(self.rest)
                            .map(|(q, rest)| q.unwrap_or(*rest))
                            .collect();
                        if !(self.clear)(&all) {
                            continue;
                        }
                        if !best.contains_key(&to) {
                            next.push(to.clone());
                        }
                        best.insert(
                            to.clone(),
                            (least, Some((state.clone(), (finger, spot, alpha, landing)))),
                        );
                    }
                }
            }
            if best.contains_key(&goal) {
                let mut moves = Vec::new();
                let mut at = goal;
                while let Some((_, Some((from, step)))) = best.get(&at).cloned() {
                    moves.push(step);
                    at = from;
                }
                moves.reverse();
                return Ok(moves);
            }
            if next.is_empty() {
                break;
            }
            layer = next;
        }
        Err(failure.unwrap_or((self.replaced[0], 0.0)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::sampling::sample_program;

    fn demo_targets(task: &Task, hand: &Hand) -> GraspTargets {
        let used = vec![true; hand.fingers.len()];
        let azimuths = crate::grasp::azimuths(hand, task.object.center(), &task.grasp).unwrap();
        let mut spec = task.grasp.clone();
        spec.finger_azimuths_rad = Some(azimuths);
        crate::grasp::candidates(hand, &task.object, &spec, &used)
            .unwrap()
            .remove(0)
    }

    /// A gait about the palm normal: strokes that add up to the rotation, every finger re-placed
    /// between strokes, the ball ending where the operation puts it, every posture in range.
    #[test]
    fn a_half_turn_about_the_palm_normal_is_strokes_and_replacements() {
        let hand = Hand::bh4();
        let mut task = Task::ball();
        task.operation.translation_m = [0.0; 3];
        task.operation.rotation_xyz_rad = [0.0, 0.0, std::f64::consts::PI];
        let targets = demo_targets(&task, &hand);
        let always = |_: &[Option<FingerJoints>]| Ok(10.0);
        let gait = plan_gait(&GaitInput {
            task: &task,
            hand: &hand,
            targets: &targets,
            holds: &always,
        })
        .unwrap();
        let p = &gait.program;
        assert!(p.strokes.len() >= 2, "{:?}", gait.notes);
        let turned: f64 = p
            .strokes
            .iter()
            .map(|s| s.motion.rotation().to_axis_angle().1.to_degrees())
            .sum();
        assert!((turned - 180.0).abs() < 1e-9, "{turned}");
        // With any lift allowed, each round re-places each finger once.
        assert_eq!(p.replacements.len(), 4 * (p.strokes.len() - 1));
        let (samples, phases, _) = sample_program(&task, &hand, &targets, p).unwrap();
        // The ball ends turned by the operation.
        let last = samples.last().unwrap();
        let end = crate::hand::pose_from_row_major(&last.object_pose).unwrap();
        let want = task.operation.transform() * DPose3::from_translation(task.object.center());
        assert!(end.rotation.angle_between(want.rotation) < 1e-9);
        assert!(end.translation.distance(want.translation) < 1e-12);
        // Every posture in range.
        for s in &samples {
            for (f, m) in s.fingers.iter().zip(&hand.fingers) {
                assert!(m.finger.within_ranges(&f.joints_rad), "t = {}", s.t);
            }
        }
        assert!(phases.iter().any(|p| p.kind == PhaseKind::Replace));
    }
}
