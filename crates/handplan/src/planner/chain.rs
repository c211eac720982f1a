//! The paper's four sub-processes for a hand of chain fingers ([`ChainHand`]), with the ball
//! held still in place of the operation: approach (rest -> pre-grasp in joint space), grasp
//! (each semi-ball along the straight line to its contact, the chain's IK tracked from sample
//! to sample), hold, and return (back along the lines, then to rest in joint space). The grasp
//! is [`ball_grasp`]'s; the whole motion is checked on the model's collision shapes
//! ([`check_chain_plan`]) and re-planned with a larger pre-grasp clearance until it is clean.

use glam::DVec3;

use crate::check::chain::check_chain_plan;
use crate::check::chain::ChainScene;
use crate::error::{Error, Result};
use crate::grasp::surface::{
    ball_grasp, ball_grasps, pregrasp_posture, BallGrasp, BallGraspOptions,
};
use crate::plan::chain::{
    ChainBall, ChainPlan, ChainPlanFinger, ChainSample, ChainTurn, CHAIN_PLAN_FORMAT,
};
use crate::plan::{CheckOptions, Phase, PhaseKind, RELEASE_SHARE};
use crate::planner::chain_choice::{rank_for_turn, reach_words};
use crate::planner::chain_roll::{roll_ball, HeldBall, RollSetup};
use crate::trajectory::{quintic, sample_times};
use crate::tree::chain_hand::ChainHand;
use crate::tree::ik::TreeIkOptions;

/// The phases' durations and the sampling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainTiming {
    /// Rest -> pre-grasp (s).
    pub approach_s: f64,
    /// Pre-grasp -> grasped (s).
    pub grasp_s: f64,
    /// Held still (s).
    pub hold_s: f64,
    /// Release and back to rest (s).
    pub return_s: f64,
    /// Samples per second.
    pub rate_hz: f64,
    /// How far (m) the semi-balls stand off the ball at the pre-grasp, at first.
    pub pregrasp_clearance_m: f64,
}

impl Default for ChainTiming {
    fn default() -> Self {
        ChainTiming {
            approach_s: 1.0,
            grasp_s: 0.5,
            hold_s: 1.0,
            return_s: 1.0,
            rate_hz: 100.0,
            pregrasp_clearance_m: 0.015,
        }
    }
}

/// The largest joint step (rad) between two samples of a Cartesian line: more is a jump to
/// another IK solution, which the hand could not follow.
const MAX_LINE_STEP_RAD: f64 = 0.2;

/// Pre-grasp clearances tried, as multiples of the timing's, until the motion is clean.
const CLEARANCE_TRIES: [f64; 3] = [1.0, 0.5, 2.0];

/// Plans the grasp, hold and release of `ball` by every finger of `hand`, checked.
///
/// Errors: what [`ball_grasp`] refuses; a timing that is not positive and finite
/// ([`Error::InvalidTask`]); [`Error::Infeasible`] where a finger cannot follow its line to the
/// contact. A plan whose motion interferes at every pre-grasp clearance tried is returned with
/// its check (`checks.clean` false) for the caller to report.
pub fn plan_chain_grasp(
    hand: &ChainHand,
    ball: ChainBall,
    options: &BallGraspOptions,
    timing: &ChainTiming,
) -> Result<ChainPlan> {
    plan_chain(hand, ball, options, timing, None)
}

/// [`plan_chain_grasp`] with the ball turned in the hand once it is grasped: about `turn.axis`
/// (palm frame, through its centre) by `turn.angle_rad` over `turn_s` seconds, every fingertip
/// rolling on it ([`crate::planner::chain_roll`]), then held still and let go from where the
/// turn left the fingers: along the normals there, or, where that motion interferes, back
/// through the pre-grasp posture (the plan's notes say which). The phases: `approach`, `grasp`,
/// `turn`, `hold`, `return`.
///
/// The grasp is chosen for the turn: of the grasps the synthesis proves
/// ([`ball_grasps`]), those whose fingers roll the ball as far about the axis
/// ([`rank_for_turn`]), the farthest-turning first, until one's motion is clean; the plan's
/// notes say how far it and the least-pushing grasp turn the ball.
///
/// Errors: those of [`plan_chain_grasp`]; a turn that is not a finite non-zero axis and a
/// finite angle, or a `turn_s` that is not positive ([`Error::InvalidTask`]);
/// [`Error::Infeasible`] (phase `turn`) naming what stops the fingers and where, when they
/// cannot roll the ball that far (`handplan grasp --reach-axes` tells how far they can).
pub fn plan_chain_turn(
    hand: &ChainHand,
    ball: ChainBall,
    options: &BallGraspOptions,
    timing: &ChainTiming,
    turn: ChainTurn,
    turn_s: f64,
) -> Result<ChainPlan> {
    let axis = DVec3::from_array(turn.axis);
    let invalid = |field: &str, reason: String| Error::InvalidTask {
        source_name: "chain turn".into(),
        line: None,
        field: field.into(),
        reason,
    };
    let Some(axis) = axis.try_normalize().filter(|a| a.is_finite()) else {
        return Err(invalid(
            "turn.axis",
            format!("is {axis}; give a finite non-zero vector"),
        ));
    };
    if !turn.angle_rad.is_finite() {
        return Err(invalid(
            "turn.angle_rad",
            format!(
                "is {}; give a finite angle",
                crate::error::num(turn.angle_rad)
            ),
        ));
    }
    if !(turn_s.is_finite() && turn_s > 0.0) {
        return Err(invalid(
            "turn_s",
            format!("is {}; give a positive duration", crate::error::num(turn_s)),
        ));
    }
    let turn = ChainTurn {
        axis: axis.to_array(),
        angle_rad: turn.angle_rad,
    };
    plan_chain(hand, ball, options, timing, Some((turn, turn_s)))
}

fn plan_chain(
    hand: &ChainHand,
    ball: ChainBall,
    options: &BallGraspOptions,
    timing: &ChainTiming,
    turn: Option<(ChainTurn, f64)>,
) -> Result<ChainPlan> {
    validate_timing(timing)?;
    let center = DVec3::from_array(ball.center_m);
    let options = BallGraspOptions {
        friction: ball.friction,
        mass_kg: ball.mass_kg,
        pregrasp_clearance_m: timing.pregrasp_clearance_m,
        ..*options
    };
    let grasps = match turn {
        None => vec![(ball_grasp(hand, center, ball.radius_m, &options)?, None)],
        Some((turn, _)) => grasps_for_turn(hand, &ball, &options, turn)?,
    };
    let (mut last, mut first_error) = (None, None);
    for (tried, (grasp, why)) in grasps.iter().enumerate() {
        match plan_grasp(hand, &ball, grasp, timing, turn) {
            Ok(mut plan) => {
                if let Some(why) = why {
                    let earlier = if tried > 0 {
                        format!(
                            " ({tried} that turn it farther were tried first and did not \
                             plan clean)"
                        )
                    } else {
                        String::new()
                    };
                    plan.grasp.notes.insert(0, format!("{why}{earlier}"));
                }
                if plan.checks.as_ref().is_some_and(|c| c.clean) {
                    return Ok(plan);
                }
                last.get_or_insert(plan);
            }
            Err(mut e) => {
                // Where no grasp reaches, the farthest-turning one was tried: say so.
                if let (Error::Infeasible { phase, reason, .. }, Some(why)) = (&mut e, why) {
                    if phase == "turn" {
                        reason.push_str(&format!("; the grasp was {why}"));
                    }
                }
                first_error.get_or_insert(e);
            }
        }
    }
    last_or_first_error(last, first_error, "grasp_synthesis", "no grasp was tried")
}

/// The last plan tried (checked and not clean) for the caller to report, else the first error,
/// else an error in `phase` saying `nothing`.
fn last_or_first_error(
    last: Option<ChainPlan>,
    first_error: Option<Error>,
    phase: &str,
    nothing: &str,
) -> Result<ChainPlan> {
    match (last, first_error) {
        (Some(plan), _) => Ok(plan),
        (None, Some(e)) => Err(e),
        (None, None) => Err(Error::Infeasible {
            phase: phase.into(),
            finger: "all".into(),
            time_s: 0.0,
            reason: nothing.into(),
        }),
    }
}

/// How many of the grasps that reach a turn are planned, the farthest-turning first, until one's
/// motion is clean.
const TURN_GRASP_TRIES: usize = 3;

/// The grasps to try for `turn`, the farthest-turning first ([`rank_for_turn`]), each with the
/// note that says why it was chosen: those that turn the ball as far as asked (at most
/// [`TURN_GRASP_TRIES`]), else the one that turns it farthest, whose plan then says where it stops.
fn grasps_for_turn(
    hand: &ChainHand,
    ball: &ChainBall,
    options: &BallGraspOptions,
    turn: ChainTurn,
) -> Result<Vec<(BallGrasp, Option<String>)>> {
    let center = DVec3::from_array(ball.center_m);
    let grasps = ball_grasps(hand, center, ball.radius_m, options)?;
    let proven = grasps.len();
    let angle = turn.angle_rad.abs();
    let axis = DVec3::from_array(turn.axis) * if turn.angle_rad < 0.0 { -1.0 } else { 1.0 };
    let held = HeldBall {
        center_m: center,
        radius_m: ball.radius_m,
    };
    let ranked = rank_for_turn(hand, held, grasps, axis, angle)?;
    let least_pushing = ranked
        .iter()
        .find(|c| c.pushing_rank == 0)
        .map(reach_words)
        .unwrap_or_default();
    let reaching = ranked
        .iter()
        .filter(|c| c.reach_rad + 1e-12 >= angle)
        .count();
    let [x, y, z] = turn.axis;
    let keep = reaching.clamp(1, TURN_GRASP_TRIES);
    Ok(ranked
        .into_iter()
        .take(keep)
        .map(|choice| {
            let this = if choice.pushing_rank == 0 {
                "it is also the least-pushing grasp".to_string()
            } else {
                format!("the least-pushing grasp turns it {least_pushing}")
            };
            let why = format!(
                "chosen for the turn: of {proven} proven grasps, {reaching} turn the ball \
                 {:.1} deg about [{x:.3}, {y:.3}, {z:.3}]; this one turns it {} ({this})",
                turn.angle_rad.to_degrees(),
                reach_words(&choice)
            );
            (choice.grasp, Some(why))
        })
        .collect())
}

/// The motion of one grasp, re-planned with other pre-grasp clearances (and, after a turn, a
/// release back through the pre-grasp posture) until it is clean; the last plan tried, checked,
/// where none is.
fn plan_grasp(
    hand: &ChainHand,
    ball: &ChainBall,
    grasp: &BallGrasp,
    timing: &ChainTiming,
    turn: Option<(ChainTurn, f64)>,
) -> Result<ChainPlan> {
    let (mut last, mut first_error) = (None, None);
    // After a turn the fingers leave the ball where it took them: along the normals there, or
    // else back through the pre-grasp posture the approach came by.
    let releases: &[bool] = if turn.is_some() {
        &[false, true]
    } else {
        &[false]
    };
    let tries = releases
        .iter()
        .flat_map(|&via| CLEARANCE_TRIES.iter().map(move |&f| (via, f)));
    for (via_pregrasp, factor) in tries {
        let clearance = timing.pregrasp_clearance_m * factor;
        // A farther pre-grasp than the synthesis proved may be out of reach: try the next.
        let mut plan = match motion(hand, ball, grasp, timing, clearance, turn, via_pregrasp) {
            Ok(plan) => plan,
            Err(e) => {
                first_error.get_or_insert(e);
                continue;
            }
        };
        let report = check_chain_plan(&plan, hand, &CheckOptions::default());
        let clean = report.clean;
        plan.checks = Some(report);
        if clean {
            if via_pregrasp {
                plan.grasp.notes.push(
                    "released back through the pre-grasp posture: along the normals where the \
                     turn left the fingers, their links met the ball"
                        .into(),
                );
            }
            if factor != 1.0 {
                plan.grasp.notes.push(format!(
                    "re-planned: the pre-grasp stands {:.1} mm off the ball (at {:.1} mm the \
                     motion interfered)",
                    clearance * 1e3,
                    timing.pregrasp_clearance_m * 1e3
                ));
            }
            return Ok(plan);
        }
        last = Some(plan);
    }
    last_or_first_error(
        last,
        first_error,
        "approach",
        "no pre-grasp clearance was tried",
    )
}

fn validate_timing(timing: &ChainTiming) -> Result<()> {
    let fields = [
        ("timing.approach_s", timing.approach_s),
        ("timing.grasp_s", timing.grasp_s),
        ("timing.hold_s", timing.hold_s),
        ("timing.return_s", timing.return_s),
        ("timing.rate_hz", timing.rate_hz),
        ("grasp.pregrasp_clearance_m", timing.pregrasp_clearance_m),
    ];
    for (field, value) in fields {
        if !(value.is_finite() && value > 0.0) {
            return Err(Error::InvalidTask {
                source_name: "chain grasp".into(),
                line: None,
                field: field.into(),
                reason: format!("is {value}; give a positive number"),
            });
        }
    }
    Ok(())
}

/// The samples of the four phases for one pre-grasp clearance.
fn motion(
    hand: &ChainHand,
    ball: &ChainBall,
    grasp: &BallGrasp,
    timing: &ChainTiming,
    clearance_m: f64,
    turn: Option<(ChainTurn, f64)>,
    release_via_pregrasp: bool,
) -> Result<ChainPlan> {
    let center = DVec3::from_array(ball.center_m);
    let ik = TreeIkOptions {
        tolerance_m: 1e-10,
        ..TreeIkOptions::default()
    };
    let fingers = hand.fingers.len();
    let normals: Vec<DVec3> = grasp.contacts.iter().map(|c| c.normal).collect();
    let contact_at =
        |f: usize, n: DVec3| center + (ball.radius_m + hand.fingers[f].tip_radius_m) * n;
    let contact_tip = |f: usize| contact_at(f, normals[f]);
    let pre = pregrasp_posture(hand, &grasp.q, &normals, center, ball.radius_m, clearance_m)
        .map_err(|e| infeasible("approach", "all", 0.0, e))?;
    let t_grasp = timing.approach_s;
    let t_turn = t_grasp + timing.grasp_s;
    let t_hold = t_turn + turn.map_or(0.0, |(_, s)| s);
    let t_return = t_hold + timing.hold_s;
    let t_end = t_return + timing.return_s;
    let t_release = t_return + RELEASE_SHARE * timing.return_s;
    let mut samples = Vec::new();
    let mut push = |t: f64, q: Vec<f64>| -> Result<()> {
        let tips = (0..fingers)
            .map(|f| hand.tip_in_palm(f, &q).map(|p| p.to_array()))
            .collect::<Result<Vec<_>>>()?;
        samples.push(ChainSample {
            t,
            q_rad: q,
            tips_m: tips,
        });
        Ok(())
    };
    let blend = |a: &[f64], b: &[f64], s: f64| -> Vec<f64> {
        a.iter().zip(b).map(|(x, y)| x + (y - x) * s).collect()
    };
    for t in sample_times(0.0, t_grasp, timing.rate_hz, false) {
        push(t, blend(&hand.rest_q, &pre, quintic(t / timing.approach_s)))?;
    }
    // Along the lines: pre-grasp -> contact (or back), tracked, the contacts' normals given.
    let line = |from: &[f64],
                normals: &[DVec3],
                start: f64,
                duration: f64,
                inward: bool,
                times: Vec<f64>| {
        let mut q = from.to_vec();
        let mut out = Vec::with_capacity(times.len());
        for t in times {
            let s = quintic((t - start) / duration);
            let s = if inward { s } else { 1.0 - s };
            let previous = q.clone();
            let phase = if inward { "grasp" } else { "return" };
            for (f, &normal) in normals.iter().enumerate() {
                let target = contact_at(f, normal) + clearance_m * normal * (1.0 - s);
                q = hand
                    .solve_tip(f, target, &q, &ik)
                    .map_err(|e| infeasible(phase, &hand.fingers[f].name, t, e))?;
            }
            let step = q
                .iter()
                .zip(&previous)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            if step > MAX_LINE_STEP_RAD {
                return Err(Error::Infeasible {
                    phase: phase.into(),
                    finger: "all".into(),
                    time_s: t,
                    reason: format!(
                        "a joint jumps {step:.3} rad between two samples of the straight line \
                         to the contact (the IK changed solution); move the ball or give a \
                         smaller pre-grasp clearance"
                    ),
                });
            }
            out.push((t, q.clone()));
        }
        Ok::<_, Error>(out)
    };
    let closing = line(
        &pre,
        &normals,
        t_grasp,
        timing.grasp_s,
        true,
        sample_times(t_grasp, t_turn, timing.rate_hz, false),
    )?;
    // The line's samples stop short of its end: the grasped posture is solved at the contacts,
    // from the last of them.
    let mut grasped = closing
        .last()
        .map_or_else(|| pre.clone(), |(_, q)| q.clone());
    for f in 0..fingers {
        grasped = hand
            .solve_tip(f, contact_tip(f), &grasped, &ik)
            .map_err(|e| infeasible("grasp", &hand.fingers[f].name, t_turn, e))?;
    }
    for (t, q) in closing {
        push(t, q)?;
    }
    // The turn: the ball rolled by the time law's share of the angle from sample to sample.
    if let Some((turn, turn_s)) = turn {
        let scene = ChainScene::new(hand, ball.radius_m);
        let setup = RollSetup {
            hand,
            scene: &scene,
            ball: HeldBall {
                center_m: center,
                radius_m: ball.radius_m,
            },
            clearance_m: 0.0,
        };
        let axis = DVec3::from_array(turn.axis);
        let mut turned = 0.0;
        // The last time is the end of the turn, not sampled here (the hold's first sample).
        let mut times = sample_times(t_turn, t_hold, timing.rate_hz, false);
        times.push(t_hold);
        for t in times {
            let angle = turn.angle_rad * quintic((t - t_turn) / turn_s);
            match roll_ball(&setup, &grasped, axis, angle - turned)? {
                Ok(q) => grasped = q,
                Err((stop, _)) => {
                    return Err(Error::Infeasible {
                        phase: "turn".into(),
                        finger: "all".into(),
                        time_s: t,
                        reason: format!(
                            "the fingers cannot roll the ball past {:.2} deg of the {:.2} deg \
                             turn: {stop}; turn it less, or about another axis (`handplan \
                             grasp --reach-axes` tells how far this grasp turns it)",
                            turned.to_degrees(),
                            turn.angle_rad.to_degrees()
                        ),
                    })
                }
            }
            turned = angle;
            if t < t_hold {
                push(t, grasped.clone())?;
            }
        }
    }
    for t in sample_times(t_hold, t_return, timing.rate_hz, false) {
        push(t, grasped.clone())?;
    }
    // Back along the normals where the fingers are now.
    let release_normals = (0..fingers)
        .map(|f| {
            let tip = hand.tip_in_palm(f, &grasped)?;
            Ok((tip - center).normalize_or_zero())
        })
        .collect::<Result<Vec<DVec3>>>()?;
    let opening = if release_via_pregrasp {
        sample_times(t_return, t_release, timing.rate_hz, false)
            .into_iter()
            .map(|t| {
                let s = quintic((t - t_return) / (t_release - t_return));
                (t, blend(&grasped, &pre, s))
            })
            .collect()
    } else {
        line(
            &grasped,
            &release_normals,
            t_return,
            t_release - t_return,
            false,
            sample_times(t_return, t_release, timing.rate_hz, false),
        )?
    };
    let released = opening
        .last()
        .map_or_else(|| grasped.clone(), |(_, q)| q.clone());
    for (t, q) in opening {
        push(t, q)?;
    }
    for t in sample_times(t_release, t_end, timing.rate_hz, true) {
        let s = quintic((t - t_release) / (t_end - t_release));
        push(t, blend(&released, &hand.rest_q, s))?;
    }
    let phase =
        |name: &str, kind: PhaseKind, start: f64, end: f64, holding: bool, note: &str| Phase {
            name: name.into(),
            start_s: start,
            end_s: end,
            kind,
            holding: vec![holding; fingers],
            finger: None,
            note: note.into(),
        };
    let turn_note = turn.map(|(turn, _)| {
        let [x, y, z] = turn.axis;
        format!(
            "the ball turned {:.1} deg about [{x:.3}, {y:.3}, {z:.3}] (palm frame), every \
             fingertip rolling on it",
            turn.angle_rad.to_degrees()
        )
    });
    let mut phases = vec![
        phase(
            "approach",
            PhaseKind::Approach,
            0.0,
            t_grasp,
            false,
            "rest -> pre-grasp in joint space",
        ),
        phase(
            "grasp",
            PhaseKind::Grasp,
            t_grasp,
            t_turn,
            false,
            "each semi-ball along the straight line to its contact",
        ),
    ];
    if let Some(note) = &turn_note {
        phases.push(phase(
            "turn",
            PhaseKind::Operate,
            t_turn,
            t_hold,
            true,
            note,
        ));
    }
    phases.extend([
        phase(
            "hold",
            PhaseKind::Operate,
            t_hold,
            t_return,
            true,
            "the ball held still",
        ),
        phase(
            "return",
            PhaseKind::Return,
            t_return,
            t_end,
            false,
            "back along the lines, then to rest in joint space",
        ),
    ]);
    let tree = &hand.tree;
    Ok(ChainPlan {
        format: CHAIN_PLAN_FORMAT.into(),
        hand: hand.name.clone(),
        palm_body: tree.bodies[hand.palm_body].name.clone(),
        model_mjcf: tree.to_mjcf(&hand.name),
        palm_normal: palm_normal(hand, center).to_array(),
        joint_names: tree.joints.iter().map(|j| j.name.clone()).collect(),
        fingers: hand
            .fingers
            .iter()
            .zip(&grasp.contacts)
            .map(|(f, c)| ChainPlanFinger {
                name: f.name.clone(),
                tip_body: tree.bodies[f.tip_body].name.clone(),
                tip_point_m: f.tip_point_m.to_array(),
                tip_radius_m: f.tip_radius_m,
                joints: f
                    .joints()
                    .iter()
                    .map(|&j| tree.joints[j].name.clone())
                    .collect(),
                contact_normal: c.normal.to_array(),
                joint_margin: c.margin,
            })
            .collect(),
        ball: *ball,
        phases,
        samples,
        grasp: grasp.report.clone(),
        checks: None,
        turn: turn.map(|(turn, _)| turn),
    })
}

/// The palm's normal: the hand file's, else the palm box's thinnest axis on the side of
/// `ball_center` (see [`ChainPlan::palm_normal`]).
fn palm_normal(hand: &ChainHand, ball_center: DVec3) -> DVec3 {
    if let Some(normal) = hand.palm_normal {
        return normal;
    }
    let from_box = hand.tree.palm_box(hand.palm_body).map(|palm| {
        let crate::hand::Palm::Box {
            half_extents_m,
            center_m,
        } = palm;
        let h = DVec3::from_array(half_extents_m);
        let axis = if h.x <= h.y && h.x <= h.z {
            DVec3::X
        } else if h.y <= h.z {
            DVec3::Y
        } else {
            DVec3::Z
        };
        let side = (ball_center - DVec3::from_array(center_m)).dot(axis);
        if side < 0.0 {
            -axis
        } else {
            axis
        }
    });
    from_box
        .or_else(|| ball_center.try_normalize())
        .unwrap_or(DVec3::Z)
}

fn infeasible(phase: &str, finger: &str, t: f64, e: Error) -> Error {
    Error::Infeasible {
        phase: phase.into(),
        finger: finger.into(),
        time_s: t,
        reason: format!("its semi-ball cannot follow the line to its contact: {e}"),
    }
}
