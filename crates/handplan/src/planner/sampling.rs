//! Sampling a program of phases at the control rate, finger by finger: the paper's four
//! sub-processes, or a gait (strokes of the ball with every finger rolling, and between them one
//! finger at a time lifted and put down elsewhere while the others hold the ball).

use glam::DVec3;
use glamx::DPose3;

use super::clearway::{clear_way, Keepout};
use super::release::{self, along, Release};
use super::summarise;
use crate::error::{Error, Result};
use crate::finger::{Branch, FingerJoints, IkSolution};
use crate::grasp::{FingerTargets, GraspTargets};
use crate::hand::{pose_to_row_major, Hand};
use crate::motion::{CompoundMotion, ContactModel};
use crate::plan::schedule::REPLACE_PARTS;
use crate::plan::{FingerSample, Phase, PhaseKind, PhaseSummary, Sample, RELEASE_SHARE};
use crate::rolling::{RollState, RollingFinger};
use crate::task::Task;
use crate::trajectory::{lerp4, quintic, sample_times};

/// One stroke of the ball: the compound motion (about its pivot, palm frame) that takes the ball
/// from the pose it has when the stroke starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Stroke {
    /// The motion, applied to the ball's pose at the start of the stroke.
    pub motion: CompoundMotion,
}

/// One finger lifted off the ball and put down elsewhere while the others hold it still.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Replacement {
    /// The finger.
    pub finger: usize,
    /// Its joints in contact where it lands.
    pub landing: FingerJoints,
}

/// What the samples follow: the phases in order, the stroke of each operating phase (in order)
/// and the re-placement of each re-placing phase (in order).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Program {
    /// Every phase, with its kind and times.
    pub phases: Vec<Phase>,
    /// One per `operate` phase, in order.
    pub strokes: Vec<Stroke>,
    /// One per `replace` phase, in order.
    pub replacements: Vec<Replacement>,
}

/// The part of a re-placement (shares of its phase in [`REPLACE_PARTS`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Part {
    /// The finger's grip ramps down; nothing moves.
    Unload,
    /// Its tip leaves the ball (along the normal, or escaping in joint space).
    Lift,
    /// Joint space to above where it lands.
    Transfer,
    /// Its tip comes down onto the ball.
    Touch,
    /// Its grip ramps up; nothing moves.
    Load,
}

const PARTS: [Part; 5] = [
    Part::Unload,
    Part::Lift,
    Part::Transfer,
    Part::Touch,
    Part::Load,
];

/// What a sample time belongs to.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Segment {
    /// Joint space, initial -> pre-grasp.
    Approach,
    /// Straight tip lines, pre-grasp -> contact.
    Grasp,
    /// Stroke `k` of the ball.
    Roll(usize),
    /// Re-placement `r`, one of its parts; `stroke` strokes are done.
    Replace {
        r: usize,
        part: Part,
        strokes_done: usize,
    },
    /// Backing off the ball.
    Release,
    /// Joint space, released -> initial.
    Home,
}

/// Sample times with their segment and path parameter `s` (quintic in the segment's time).
fn timeline(phases: &[Phase], rate: f64) -> Vec<(f64, Segment, f64)> {
    let mut segments: Vec<(Segment, f64, f64)> = Vec::new();
    let (mut stroke, mut replacement) = (0, 0);
    for phase in phases {
        let (a, b) = (phase.start_s, phase.end_s);
        match phase.kind {
            PhaseKind::Approach => segments.push((Segment::Approach, a, b)),
            PhaseKind::Grasp => segments.push((Segment::Grasp, a, b)),
            PhaseKind::Operate => {
                segments.push((Segment::Roll(stroke), a, b));
                stroke += 1;
            }
            PhaseKind::Replace => {
                let mut start = a;
                for (part, share) in PARTS.iter().zip(REPLACE_PARTS) {
                    let end = start + share * (b - a);
                    let segment = Segment::Replace {
                        r: replacement,
                        part: *part,
                        strokes_done: stroke,
                    };
                    segments.push((segment, start, end));
                    start = end;
                }
                replacement += 1;
            }
            PhaseKind::Return => {
                let release_end = a + RELEASE_SHARE * (b - a);
                segments.push((Segment::Release, a, release_end));
                segments.push((Segment::Home, release_end, b));
            }
            // The hand's planner makes no arm phases; the arm's planner adds them around these.
            PhaseKind::Arm => {}
        }
    }
    let mut times = Vec::new();
    let last = segments.len().saturating_sub(1);
    for (k, (segment, start, end)) in segments.into_iter().enumerate() {
        for t in sample_times(start, end, rate, k == last) {
            times.push((t, segment, quintic((t - start) / (end - start))));
        }
    }
    times
}

fn phase_name(segment: Segment) -> &'static str {
    match segment {
        Segment::Approach => "approach",
        Segment::Grasp => "grasp",
        Segment::Roll(_) => "operate",
        Segment::Replace { .. } => "replace",
        Segment::Release | Segment::Home => "return",
    }
}

/// The ball's pose at every stroke boundary: before the first stroke, after each.
fn stroke_poses(held: DPose3, strokes: &[Stroke]) -> Vec<DPose3> {
    let mut poses = vec![held];
    for stroke in strokes {
        let last = poses[poses.len() - 1];
        poses.push(stroke.motion.transform() * last);
    }
    poses
}

/// Everything a finger's samples need that does not change along the plan.
struct FingerPath<'a> {
    hand: &'a Hand,
    index: usize,
    targets: &'a FingerTargets,
    program: &'a Program,
    /// The ball's pose before the first stroke and after each.
    poses: &'a [DPose3],
    clearance: f64,
    contact: ContactModel,
    /// The object (the ball, or a cylinder or a box translated only).
    shape: crate::object::Object,
}

impl FingerPath<'_> {
    /// The ball's radius; a cylinder's or box's bounding ball's (transfers, gaits, turn the ball
    /// only; elsewhere the bounding ball keeps a transfer clear).
    fn ball_radius_m(&self) -> f64 {
        self.shape
            .ball_radius_m()
            .unwrap_or_else(|| self.shape.bounding_radius_m())
    }
}

/// A finger walking the timeline: its path and what the samples so far left it with, so that
/// the timeline can be sampled a block of samples at a time (the memory of a long plan is its
/// samples, not its samples twice).
struct FingerCursor<'a> {
    path: FingerPath<'a>,
    initial: FingerJoints,
    /// The last posture solved (the reference of the next IK).
    previous: FingerJoints,
    buffer: Vec<IkSolution>,
    /// Where the tip left the last stroke and the ball's normal there: a release or a lift backs
    /// off along it. Rigidly carried contacts end at `T contact`; rolling ones wherever they
    /// rolled to.
    last_tip: (DVec3, DVec3),
    /// The rolling finger, from the grasped state (`grasp`'s samples stop short of its end).
    rolled: RollState,
    /// The IK branch being tracked.
    branch: Branch,
    /// How the finger leaves the ball in the current re-placement or the release, once decided.
    leave: Option<(usize, Release)>,
    /// How it comes down in the current re-placement, once decided (walked backwards).
    land: Option<(usize, Release)>,
    /// The current re-placement's transfer: its start (lifted), its end (above the landing) and
    /// the way between.
    transfer: Option<(usize, FingerJoints, FingerJoints, Transfer)>,
    /// The way home from the released posture, once the back-off is done.
    home: Option<Vec<FingerJoints>>,
}

/// Which re-placement (`usize::MAX`: the final release) a decided leave or landing belongs to.
const FINAL_RELEASE: usize = usize::MAX;

impl<'a> FingerCursor<'a> {
    fn new(path: FingerPath<'a>) -> FingerCursor<'a> {
        let f = path.targets;
        let held = path.poses[0];
        let last_tip = (f.contact, f.normal);
        FingerCursor {
            initial: path.hand.fingers[path.index].finger.initial_joints(),
            previous: f.pregrasp_joints,
            buffer: Vec::with_capacity(4),
            last_tip,
            rolled: RollState::new(f.contact_joints, held),
            branch: f.branch,
            leave: None,
            land: None,
            transfer: None,
            home: None,
            path,
        }
    }

    /// The object's outward normal nearest the semi-ball centre `tip` with the object at `pose`.
    fn outward_at(&self, tip: DVec3, pose: DPose3) -> DVec3 {
        if self.path.shape.is_sphere() {
            (tip - pose.translation).normalize()
        } else {
            self.path.shape.surface_normal(&pose, tip)
        }
    }

    fn name(&self) -> &str {
        self.path.hand.fingers[self.path.index].finger.name()
    }

    /// Rolls on the ball to the pose `to`; the tip (palm frame).
    fn roll_to(&mut self, to: DPose3, t: f64) -> Result<DVec3> {
        let rolling = RollingFinger {
            hand: self.path.hand,
            index: self.path.index,
            ball_radius_m: self.path.ball_radius_m(),
            // Cylinders and boxes are translated only: the semi-balls roll on their faces.
            shape: (!self.path.shape.is_sphere()).then_some(self.path.shape),
        };
        rolling
            .advance(&mut self.rolled, &to)
            .map_err(|e| Error::Infeasible {
                phase: "operate".into(),
                finger: self.name().into(),
                time_s: t,
                reason: match e {
                    Error::Infeasible { reason, .. } => reason,
                    Error::RollStopped { stop, .. } => format!("rolling on the ball: {stop}"),
                    other => format!("rolling on the ball: {other}"),
                },
            })
    }

    /// A stroke's samples stop short of its end: what follows starts with the rest of the roll
    /// to `to`.
    fn finish_roll(&mut self, to: DPose3, t: f64) -> Result<()> {
        match self.path.contact {
            ContactModel::Rolling if self.rolled.ball != to => {
                let tip = self.roll_to(to, t)?;
                self.previous = self.rolled.joints;
                self.last_tip = (tip, self.outward_at(tip, to));
            }
            ContactModel::Rolling => {}
            // Carried rigidly: the contact moved with the ball.
            ContactModel::Fixed => {
                let f = self.path.targets;
                let moved = to * self.path.poses[0].inverse();
                self.last_tip = (moved * f.contact, moved.transform_vector(f.normal));
            }
        }
        Ok(())
    }

    /// Exact IK on the finger's branch; where the path leaves that branch's piece (it can cross
    /// full extension into the neighbouring one) the nearest solution of any branch, and the
    /// speed check catches a jump.
    fn solve(&mut self, target: DVec3, segment: Segment, t: f64) -> Result<FingerSample> {
        let mounted = &self.path.hand.fingers[self.path.index];
        let finger = &mounted.finger;
        let in_base = mounted.palm_from_base.inverse_transform_point(target);
        let solution = match finger.inverse_on_branch(
            in_base,
            self.branch,
            Some(&self.previous),
            &mut self.buffer,
        ) {
            Ok(solution) => solution,
            Err(_) => {
                finger
                    .inverse_into(in_base, Some(&self.previous), &mut self.buffer)
                    .map_err(|e| Error::Infeasible {
                        phase: phase_name(segment).into(),
                        finger: finger.name().into(),
                        time_s: t,
                        reason: format!("the tip path leaves the workspace: {e}"),
                    })?;
                self.branch = self.buffer[0].branch;
                self.buffer[0]
            }
        };
        self.previous = solution.joints;
        Ok(FingerSample {
            joints_rad: solution.joints,
            tip_m: target.to_array(),
        })
    }

    /// How the finger at `from` (tip and outward normal, palm frame) gets `clearance` off a ball
    /// centred at `centre`: backing off along the normal where it reaches that line on
    /// `branch`, else escaping in joint space ([`release::escape`]).
    #[allow(clippy::too_many_arguments)]
    fn way_off(
        &mut self,
        joints: FingerJoints,
        branch: Branch,
        (tip, normal): (DVec3, DVec3),
        centre: DVec3,
        t: f64,
        phase: &str,
    ) -> Result<Release> {
        let end = tip + self.path.clearance * normal;
        let mounted = &self.path.hand.fingers[self.path.index];
        let finger = &mounted.finger;
        let reachable = [0.25, 0.5, 0.75, 1.0].iter().all(|&s| {
            let in_base = mounted
                .palm_from_base
                .inverse_transform_point(tip.lerp(end, s));
            finger
                .inverse_on_branch(in_base, branch, Some(&joints), &mut self.buffer)
                .is_ok()
        });
        if reachable {
            return Ok(Release::Line(tip, end));
        }
        let centre = mounted.palm_from_base.inverse_transform_point(centre);
        let path =
            release::escape(finger, &joints, centre, self.path.clearance).map_err(|e| match e {
                Error::Infeasible { reason, .. } => Error::Infeasible {
                    phase: phase.into(),
                    finger: finger.name().into(),
                    time_s: t,
                    reason,
                },
                other => other,
            })?;
        Ok(Release::Path(path))
    }

    /// How the finger leaves the ball at re-placement `r` (or the final release), decided once,
    /// when the stroke before is done.
    fn leave(&mut self, r: usize, ball: DPose3, t: f64) -> Result<Release> {
        if let Some((at, release)) = &self.leave {
            if *at == r {
                return Ok(release.clone());
            }
        }
        self.finish_roll(ball, t)?;
        let phase = if r == FINAL_RELEASE {
            "return"
        } else {
            "replace"
        };
        let release = self.way_off(
            self.previous,
            self.branch,
            self.last_tip,
            ball.translation,
            t,
            phase,
        )?;
        self.leave = Some((r, release.clone()));
        Ok(release)
    }

    /// How the finger comes down at re-placement `r`: the way off the ball from where it lands,
    /// walked backwards. Sets the branch to the landing's.
    fn land(&mut self, r: usize, ball: DPose3, t: f64) -> Result<Release> {
        if let Some((at, release)) = &self.land {
            if *at == r {
                return Ok(release.clone());
            }
        }
        let landing = self.path.program.replacements[r].landing;
        let mounted = &self.path.hand.fingers[self.path.index];
        let tip_base = mounted.finger.forward(&landing);
        // The landing's branch: the IK solution that is the landing posture.
        mounted
            .finger
            .inverse_into(tip_base, Some(&landing), &mut self.buffer)
            .map_err(|e| Error::Infeasible {
                phase: "replace".into(),
                finger: mounted.finger.name().into(),
                time_s: t,
                reason: format!("the landing is not reachable: {e}"),
            })?;
        let branch = self.buffer[0].branch;
        let tip = mounted.palm_from_base * tip_base;
        let normal = (tip - ball.translation).normalize();
        let release = self.way_off(
            landing,
            branch,
            (tip, normal),
            ball.translation,
            t,
            "replace",
        )?;
        self.branch = branch;
        self.land = Some((r, release.clone()));
        Ok(release)
    }

    fn joint_sample(&self, joints: FingerJoints) -> FingerSample {
        FingerSample {
            joints_rad: joints,
            tip_m: self
                .path
                .hand
                .tip_in_palm(self.path.index, &joints)
                .to_array(),
        }
    }

    /// Where a way off the ball ends.
    fn end_of(&mut self, release: &Release, segment: Segment, t: f64) -> Result<FingerJoints> {
        Ok(match release {
            Release::Line(_, to) => self.solve(*to, segment, t)?.joints_rad,
            Release::Path(path) => path[path.len() - 1],
        })
    }

    /// The finger's sample at time `t` of `segment`, path parameter `s`. Joint-space segments
    /// are interpolated, the Cartesian ones solved by exact IK on the finger's branch (the
    /// nearest solution to the previous sample), so that a branch change shows as a speed spike
    /// and fails the check.
    fn sample(&mut self, t: f64, segment: Segment, s: f64) -> Result<FingerSample> {
        let f = self.path.targets;
        let poses = self.path.poses;
        match segment {
            Segment::Approach => Ok(self.joint_sample(lerp4(&self.initial, &f.pregrasp_joints, s))),
            Segment::Grasp => self.solve(f.pregrasp.lerp(f.contact, s), segment, t),
            Segment::Roll(k) => {
                let to = self.path.program.strokes[k].motion.transform_at(s) * poses[k];
                if self.path.contact == ContactModel::Fixed {
                    let moved = to * poses[0].inverse();
                    let target = moved * f.contact;
                    self.last_tip = (target, moved.transform_vector(f.normal));
                    return self.solve(target, segment, t);
                }
                let tip = self.roll_to(to, t)?;
                self.previous = self.rolled.joints;
                self.last_tip = (tip, self.outward_at(tip, to));
                Ok(FingerSample {
                    joints_rad: self.rolled.joints,
                    tip_m: tip.to_array(),
                })
            }
            Segment::Replace {
                r,
                part,
                strokes_done,
            } => {
                let ball = poses[strokes_done];
                if self.path.program.replacements[r].finger != self.path.index {
                    // Another finger is re-placed: this one holds the ball still.
                    self.finish_roll(ball, t)?;
                    return Ok(self.joint_sample(self.rolled.joints));
                }
                self.replace(r, part, s, ball, segment, t)
            }
            Segment::Release => match self.leave(FINAL_RELEASE, poses[poses.len() - 1], t)? {
                Release::Line(from, to) => self.solve(from.lerp(to, s), segment, t),
                Release::Path(path) => {
                    let joints = along(&path, s);
                    self.previous = joints;
                    Ok(self.joint_sample(joints))
                }
            },
            Segment::Home => {
                if self.home.is_none() {
                    let ball = poses[poses.len() - 1];
                    let release = self.leave(FINAL_RELEASE, ball, t)?;
                    // The released posture: where the back-off ends.
                    let released = self.end_of(&release, segment, t)?;
                    let hand = self.path.hand;
                    let ends = Arc {
                        centre: ball.translation,
                        from: hand.tip_in_palm(self.path.index, &released),
                        to: hand.tip_in_palm(self.path.index, &self.initial),
                    };
                    self.home = Some(self.way_clear_of(&released, &self.initial, &ends));
                }
                let Some(home) = &self.home else {
                    unreachable!("decided just above");
                };
                Ok(self.joint_sample(along(home, s)))
            }
        }
    }

    /// This finger's sample in its own re-placement `r`.
    fn replace(
        &mut self,
        r: usize,
        part: Part,
        s: f64,
        ball: DPose3,
        segment: Segment,
        t: f64,
    ) -> Result<FingerSample> {
        let landing = self.path.program.replacements[r].landing;
        match part {
            Part::Unload => {
                self.finish_roll(ball, t)?;
                Ok(self.joint_sample(self.rolled.joints))
            }
            Part::Lift => match self.leave(r, ball, t)? {
                Release::Line(from, to) => self.solve(from.lerp(to, s), segment, t),
                Release::Path(path) => {
                    let joints = along(&path, s);
                    self.previous = joints;
                    Ok(self.joint_sample(joints))
                }
            },
            Part::Transfer => {
                self.decide_transfer(r, ball, segment, t)?;
                let Some((_, lifted, above, way)) = &self.transfer else {
                    unreachable!("decided just above");
                };
                let joints = match way {
                    Transfer::Arc(arc) => {
                        let (arc, lifted, above) = (*arc, *lifted, *above);
                        match self.arc_sample(&arc, s) {
                            Some(sample) => return Ok(sample),
                            None => lerp4(&lifted, &above, s),
                        }
                    }
                    Transfer::Way(way) => along(way, s),
                };
                self.previous = joints;
                Ok(self.joint_sample(joints))
            }
            Part::Touch => match self.land(r, ball, t)? {
                Release::Line(contact, above) => self.solve(above.lerp(contact, s), segment, t),
                Release::Path(path) => {
                    let joints = along(&path, 1.0 - s);
                    self.previous = joints;
                    Ok(self.joint_sample(joints))
                }
            },
            Part::Load => {
                if self.rolled.joints != landing || self.rolled.ball != ball {
                    // Down at the landing: from here the finger rolls again.
                    self.rolled = RollState::new(landing, ball);
                    self.previous = landing;
                    let tip = self.path.hand.tip_in_palm(self.path.index, &landing);
                    self.last_tip = (tip, (tip - ball.translation).normalize());
                }
                Ok(self.joint_sample(landing))
            }
        }
    }

    /// Re-placement `r`'s transfer: the lifted posture, the one above the landing and the way
    /// between (decided once).
    fn decide_transfer(&mut self, r: usize, ball: DPose3, segment: Segment, t: f64) -> Result<()> {
        if matches!(self.transfer, Some((at, ..)) if at == r) {
            return Ok(());
        }
        let landing = self.path.program.replacements[r].landing;
        let leave = self.leave(r, ball, t)?;
        let lifted = self.end_of(&leave, segment, t)?;
        let land = self.land(r, ball, t)?;
        let above = match &land {
            Release::Line(_, to) => {
                let mounted = &self.path.hand.fingers[self.path.index];
                let in_base = mounted.palm_from_base.inverse_transform_point(*to);
                mounted
                    .finger
                    .inverse_on_branch(in_base, self.branch, Some(&landing), &mut self.buffer)
                    .map_err(|e| Error::Infeasible {
                        phase: "replace".into(),
                        finger: mounted.finger.name().into(),
                        time_s: t,
                        reason: format!("above the landing: {e}"),
                    })?
                    .joints
            }
            Release::Path(path) => path[path.len() - 1],
        };
        let hand = self.path.hand;
        let arc = Arc {
            centre: ball.translation,
            from: hand.tip_in_palm(self.path.index, &lifted),
            to: hand.tip_in_palm(self.path.index, &above),
        };
        // The arc around the ball when the finger can follow it smoothly: walked in
        // ARC_CHECKS steps, no joint moving more than ARC_MAX_STEP_RAD in one (a bigger step is a
        // flip through a singular posture, e.g. the tip over the abduction axis).
        let previous = self.previous;
        self.previous = lifted;
        let mut last = lifted;
        let followed = (1..=ARC_CHECKS).all(|k| {
            let s = k as f64 / ARC_CHECKS as f64;
            let Some(sample) = self.arc_sample(&arc, s) else {
                return false;
            };
            let step = sample
                .joints_rad
                .iter()
                .zip(&last)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            last = sample.joints_rad;
            step <= ARC_MAX_STEP_RAD
        }) && last
            .iter()
            .zip(&above)
            .all(|(a, b)| (a - b).abs() <= ARC_MAX_STEP_RAD);
        self.previous = previous;
        // Else the shortest joint-space way that keeps the tip off the ball.
        let way = if followed {
            Transfer::Arc(arc)
        } else {
            Transfer::Way(self.way_clear_of(&lifted, &above, &arc))
        };
        self.transfer = Some((r, lifted, above, way));
        Ok(())
    }

    /// The joint-space way from `from` to `to` that keeps the tip off the ball at `arc.centre`
    /// (no nearer than [`TRANSFER_SLACK_M`] inside the nearer end where a way keeps that, and
    /// never nearer than [`TRANSFER_GAP_M`] off its surface); back through the initial posture
    /// when no way found keeps off (the check then says where it does not).
    fn way_clear_of(&self, from: &FingerJoints, to: &FingerJoints, arc: &Arc) -> Vec<FingerJoints> {
        let hand = self.path.hand;
        let touching = self.path.ball_radius_m()
            + hand.fingers[self.path.index].finger.geometry().tip_radius_m;
        let floor_m = ((arc.from - arc.centre)
            .length()
            .min((arc.to - arc.centre).length())
            - TRANSFER_SLACK_M)
            .max(touching + TRANSFER_GAP_M);
        let keepout = Keepout {
            centre: arc.centre,
            floor_m,
        };
        // The strict floor where a way keeps it, else only the gap off the surface.
        let slack = Keepout {
            centre: arc.centre,
            floor_m: touching + TRANSFER_GAP_M,
        };
        clear_way(hand, self.path.index, from, to, &self.initial, keepout)
            .or_else(|| clear_way(hand, self.path.index, from, to, &self.initial, slack))
            .unwrap_or_else(|| vec![*from, self.initial, *to])
    }

    /// The finger's sample a fraction `s` along a transfer arc: exact IK, the solution nearest
    /// the previous sample; `None` where the arc leaves the finger's workspace.
    fn arc_sample(&mut self, arc: &Arc, s: f64) -> Option<FingerSample> {
        let target = arc.at(s);
        let mounted = &self.path.hand.fingers[self.path.index];
        let in_base = mounted.palm_from_base.inverse_transform_point(target);
        mounted
            .finger
            .inverse_into(in_base, Some(&self.previous), &mut self.buffer)
            .ok()?;
        let joints = self.buffer[0].joints;
        self.previous = joints;
        Some(FingerSample {
            joints_rad: joints,
            tip_m: target.to_array(),
        })
    }
}

/// How many steps a transfer arc is walked in before it is taken.
const ARC_CHECKS: usize = 32;

/// The most (rad) a joint may move in one of those steps.
const ARC_MAX_STEP_RAD: f64 = 0.15;

/// How much farther from the ball (m) a transferred tip passes at the middle of its arc.
const TRANSFER_BULGE_M: f64 = 0.01;

/// How much nearer the ball (m) than at its ends a transfer along the joints' straight line may
/// bring the tip.
const TRANSFER_SLACK_M: f64 = 0.005;

/// The least gap (m) between the ball and a tip on a transfer along the joints' straight line.
const TRANSFER_GAP_M: f64 = 0.002;

/// The way a lifted finger goes to above where it lands.
#[derive(Debug, Clone, PartialEq)]
enum Transfer {
    /// Around the ball, its tip on an arc (exact IK).
    Arc(Arc),
    /// Straight legs in joint space, which keep the tip off the ball ([`clear_way`]).
    Way(Vec<FingerJoints>),
}

/// A tip's way around the ball from where it lifted to above where it lands: the directions from
/// the centre turned evenly (the great circle), the distance from the centre between the ends'
/// plus [`TRANSFER_BULGE_M`] at the middle, so that the tip never comes nearer the ball than at
/// the ends.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Arc {
    centre: DVec3,
    from: DVec3,
    to: DVec3,
}

impl Arc {
    fn at(&self, s: f64) -> DVec3 {
        let (a, b) = (self.from - self.centre, self.to - self.centre);
        let turn = glam::DQuat::from_rotation_arc(a.normalize(), b.normalize());
        let direction = glam::DQuat::IDENTITY.slerp(turn, s) * a.normalize();
        let radius =
            a.length() + (b.length() - a.length()) * s + TRANSFER_BULGE_M * 4.0 * s * (1.0 - s);
        self.centre + radius * direction
    }
}

/// A finger along the plan: walking it, or resting at its initial pose (a finger that does not
/// grasp).
enum FingerTrack<'a> {
    Moving(Box<FingerCursor<'a>>),
    Resting(FingerSample),
}

impl FingerTrack<'_> {
    /// The samples of one block of the timeline, or the first failure.
    fn block(&mut self, times: &[(f64, Segment, f64)]) -> Result<Vec<FingerSample>> {
        match self {
            FingerTrack::Resting(rest) => Ok(vec![*rest; times.len()]),
            FingerTrack::Moving(cursor) => times
                .iter()
                .map(|&(t, segment, s)| cursor.sample(t, segment, s))
                .collect(),
        }
    }
}

/// How many samples are made at a time: the fingers' samples of one block wait for their
/// assembly into [`Sample`]s, so that a long plan is held once, not twice.
const BLOCK_SAMPLES: usize = 1 << 16;

pub(crate) type Sampled = (Vec<Sample>, Vec<Phase>, Vec<PhaseSummary>);

/// The program of the paper's four sub-processes: the task's phases and its one operation.
pub(crate) fn four_phases(task: &Task) -> Program {
    Program {
        phases: super::phase_bounds(task),
        strokes: vec![Stroke {
            motion: task.operation,
        }],
        replacements: Vec::new(),
    }
}

/// Samples the paper's four sub-processes for `task` with the grasp `targets`.
#[cfg(test)]
pub(crate) fn sample_plan(task: &Task, hand: &Hand, targets: &GraspTargets) -> Result<Sampled> {
    sample_program(task, hand, targets, &four_phases(task))
}

/// Samples `program` for `task` with the grasp `targets`, every joint speed checked.
pub(crate) fn sample_program(
    task: &Task,
    hand: &Hand,
    targets: &GraspTargets,
    program: &Program,
) -> Result<Sampled> {
    let (samples, phases) = sample_unchecked(task, hand, targets, program)?;
    let summary = summarise(task, hand, &samples, &phases)?;
    Ok((samples, phases, summary))
}

/// Samples `program` without the speed check.
fn sample_unchecked(
    task: &Task,
    hand: &Hand,
    targets: &GraspTargets,
    program: &Program,
) -> Result<(Vec<Sample>, Vec<Phase>)> {
    let phases = program.phases.clone();
    let times = timeline(&phases, task.timing.rate_hz);
    let held_pose = DPose3::from_translation(task.object.center());
    let poses = stroke_poses(held_pose, &program.strokes);
    let mut tracks: Vec<FingerTrack> = (0..hand.fingers.len())
        .map(|i| match &targets.fingers[i] {
            None => {
                let rest = hand.fingers[i].finger.initial_joints();
                FingerTrack::Resting(FingerSample {
                    joints_rad: rest,
                    tip_m: hand.tip_in_palm(i, &rest).to_array(),
                })
            }
            Some(f) => FingerTrack::Moving(Box::new(FingerCursor::new(FingerPath {
                hand,
                index: i,
                targets: f,
                program,
                poses: &poses,
                clearance: task.grasp.pregrasp_clearance_m,
                contact: task.contact,
                shape: task.object,
            }))),
        })
        .collect();
    // The ball rests between strokes: its pose there computed once.
    let resting_rows: Vec<_> = poses.iter().map(pose_to_row_major).collect();
    let split = tracks.len() / 2;
    let mut samples = Vec::with_capacity(times.len());
    for block in times.chunks(BLOCK_SAMPLES) {
        // Fingers are independent: half of them on a second thread.
        let (first, second) = tracks.split_at_mut(split);
        let columns: Vec<Result<Vec<FingerSample>>> = std::thread::scope(|scope| {
            let helper = scope.spawn(|| {
                second
                    .iter_mut()
                    .map(|track| track.block(block))
                    .collect::<Vec<_>>()
            });
            let mut columns: Vec<_> = first.iter_mut().map(|track| track.block(block)).collect();
            // A panic in the helper thread is a bug; re-raise it here.
            columns.extend(
                helper
                    .join()
                    .unwrap_or_else(|e| std::panic::resume_unwind(e)),
            );
            columns
        });
        // Every earlier block succeeded: the earliest failure of this one is the plan's.
        let mut earliest: Option<Error> = None;
        let mut ok_columns = Vec::with_capacity(columns.len());
        for c in columns {
            match c {
                Ok(c) => ok_columns.push(c),
                Err(e) => {
                    let time = |e: &Error| match e {
                        Error::Infeasible { time_s, .. } => *time_s,
                        _ => f64::INFINITY,
                    };
                    if earliest.as_ref().is_none_or(|best| time(&e) < time(best)) {
                        earliest = Some(e);
                    }
                }
            }
        }
        if let Some(e) = earliest {
            return Err(e);
        }
        samples.extend(
            block
                .iter()
                .enumerate()
                .map(|(k, &(t, segment, s))| Sample {
                    t,
                    fingers: ok_columns.iter().map(|c| c[k]).collect(),
                    object_pose: match segment {
                        Segment::Approach | Segment::Grasp => resting_rows[0],
                        Segment::Roll(j) => pose_to_row_major(
                            &(program.strokes[j].motion.transform_at(s) * poses[j]),
                        ),
                        Segment::Replace { strokes_done, .. } => resting_rows[strokes_done],
                        Segment::Release | Segment::Home => resting_rows[poses.len() - 1],
                    },
                    arm_rad: None,
                }),
        );
    }
    Ok((samples, phases))
}

/// Samples a gait's `program`, first stretching every phase whose joints the sampling finds
/// faster than [`SPEED_HEADROOM`] of the task's limit (the phases are sized on the joints'
/// straight-line travel; a transfer around the ball or a release's escape can take longer
/// ways), by as much as it needs, up to [`MAX_STRETCH`] times at once; a faster phase is a branch
/// jump, which stretching does not mend, and fails as [`sample_program`] does.
pub(crate) fn sample_gait(
    task: &Task,
    hand: &Hand,
    targets: &GraspTargets,
    program: &mut Program,
) -> Result<Sampled> {
    let mut stretched = 0;
    loop {
        let (samples, phases) = sample_unchecked(task, hand, targets, program)?;
        match summarise(task, hand, &samples, &phases) {
            Ok(summary) => return Ok((samples, phases, summary)),
            Err(e) => {
                // Which phases are too fast, and by how much.
                let peaks = phase_peak_speeds(&samples, &program.phases);
                stretched += 1;
                if stretched > STRETCH_ROUNDS
                    || !stretch(
                        program,
                        &peaks,
                        task.timing.max_joint_speed_rad_s,
                        task.timing.rate_hz,
                    )
                {
                    return Err(e);
                }
            }
        }
    }
}

/// The share of the joint speed limit a stretched phase is sized to.
pub(crate) const SPEED_HEADROOM: f64 = 0.9;

/// The most one stretch lengthens a phase: beyond it the speed is a branch jump.
pub(crate) const MAX_STRETCH: f64 = 3.0;

/// How many times a gait is stretched and sampled again.
const STRETCH_ROUNDS: usize = 3;

/// The fastest joint speed (rad/s) between two consecutive samples inside each phase.
fn phase_peak_speeds(samples: &[Sample], phases: &[Phase]) -> Vec<f64> {
    let mut peaks = vec![0.0f64; phases.len()];
    for pair in samples.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        let dt = b.t - a.t;
        if dt <= 0.0 {
            continue;
        }
        let speed = a
            .fingers
            .iter()
            .zip(&b.fingers)
            .flat_map(|(fa, fb)| fa.joints_rad.iter().zip(&fb.joints_rad))
            .map(|(qa, qb)| (qb - qa).abs() / dt)
            .fold(0.0, f64::max);
        let mid = 0.5 * (a.t + b.t);
        if let Some(k) = phases
            .iter()
            .position(|p| mid >= p.start_s && mid < p.end_s)
        {
            peaks[k] = peaks[k].max(speed);
        }
    }
    peaks
}

/// Lengthens every phase whose `peaks` exceed [`SPEED_HEADROOM`] of `limit` (by at most
/// [`MAX_STRETCH`]), on the sample grid, the later phases shifted. Whether any was.
fn stretch(program: &mut Program, peaks: &[f64], limit: f64, rate_hz: f64) -> bool {
    let period = 1.0 / rate_hz;
    let mut shift = 0.0;
    let mut stretched = false;
    for (phase, &peak) in program.phases.iter_mut().zip(peaks) {
        phase.start_s += shift;
        phase.end_s += shift;
        let factor = peak / (SPEED_HEADROOM * limit);
        if factor > 1.0 && factor <= MAX_STRETCH {
            let duration = phase.end_s - phase.start_s;
            let longer = (duration * factor / period - 1e-9).ceil() * period;
            shift += longer - duration;
            phase.end_s = phase.start_s + longer;
            stretched = true;
        }
    }
    stretched
}
