//! Rolling a held ball with a chain hand's fingers (`planner::chain_roll`): the Allegro, read
//! from Wonik's URDF, holds a ball at its synthesised grasp and turns it, its semi-balls rolling.

mod common {
    // Shared with the other tests, which use the rest of it.
    #[allow(dead_code)]
    pub mod chain_hands;
    pub mod real_hands;
}

use common::chain_hands::chain_hand;
use handplan::check::chain::ChainScene;
use handplan::glam::{DQuat, DVec3};
use handplan::grasp::surface::{ball_grasp, BallGraspOptions};
use handplan::planner::chain_roll::{chain_reach, roll_ball, ChainRollStop, HeldBall, RollSetup};
use handplan::tree::chain_hand::ChainHand;

const CLEARANCE_M: f64 = 0.0;

fn held() -> (ChainHand, HeldBall, Vec<f64>) {
    let hand = chain_hand("allegro_hand/allegro.toml");
    let ball = HeldBall {
        center_m: DVec3::new(0.05, 0.01, 0.045),
        radius_m: 0.03,
    };
    let grasp = ball_grasp(
        &hand,
        ball.center_m,
        ball.radius_m,
        &BallGraspOptions::default(),
    )
    .unwrap();
    (hand, ball, grasp.q)
}

/// The rolling of `ball` held by `hand`, stopping where bodies touch.
fn roller<'a>(hand: &'a ChainHand, scene: &'a ChainScene<'a>, ball: HeldBall) -> RollSetup<'a> {
    RollSetup {
        hand,
        scene,
        ball,
        clearance_m: CLEARANCE_M,
    }
}

/// No slip: over a small turn each finger's material point at the contact moves with the ball's
/// (to second order in the turn), and every semi-ball stays on its sphere about the ball.
#[test]
fn the_semi_balls_roll_without_slipping() {
    let (hand, ball, q) = held();
    let scene = ChainScene::new(&hand, ball.radius_m);
    let setup = roller(&hand, &scene, ball);
    let axis = DVec3::new(0.3, -0.5, 0.8).normalize();
    let poses = hand.body_poses_in_palm(&q).unwrap();
    let mut slips = Vec::new();
    for turn in [0.2f64.to_radians(), 0.1f64.to_radians()] {
        let rolled = roll_ball(&setup, &q, axis, turn)
            .unwrap()
            .expect("a small turn rolls");
        let after = hand.body_poses_in_palm(&rolled).unwrap();
        let rotation = DQuat::from_axis_angle(axis, turn);
        for (f, finger) in hand.fingers.iter().enumerate() {
            let centre = hand.tip_in_palm(f, &q).unwrap();
            let n = (centre - ball.center_m).normalize();
            let contact = centre - finger.tip_radius_m * n;
            // The finger's material point there, and where the ball carries its own.
            let in_body = poses[finger.tip_body].inverse().transform_point(contact);
            let finger_moved = after[finger.tip_body].transform_point(in_body);
            let ball_moved = ball.center_m + rotation * (contact - ball.center_m);
            let slip = (finger_moved - ball_moved).length();
            assert!(
                slip < ball.radius_m * turn * turn,
                "{}: slip {slip:.3e} m over {turn} rad",
                finger.name
            );
            slips.push(slip);
            // It moved at all (the contact rolls).
            assert!((finger_moved - contact).length() > 0.5 * ball.radius_m * turn * 0.01);
            let gap = (hand.tip_in_palm(f, &rolled).unwrap() - ball.center_m).length()
                - ball.radius_m
                - finger.tip_radius_m;
            assert!(gap.abs() < 1e-9, "{}: {gap:.3e} m off", finger.name);
        }
    }
    // Second order: half the turn, a quarter of the slip (a first-order error would halve).
    let fingers = hand.fingers.len();
    for f in 0..fingers {
        let (whole, half) = (slips[f], slips[fingers + f]);
        assert!(
            half < 0.35 * whole,
            "{}: {whole:.3e} -> {half:.3e}",
            hand.fingers[f].name
        );
    }
}

/// The reach about an axis is the largest turn that rolls: by the angle found the ball rolls,
/// by a little more it stops, for the reason reported.
#[test]
fn the_reach_is_the_largest_turn_that_rolls() {
    let (hand, ball, q) = held();
    let scene = ChainScene::new(&hand, ball.radius_m);
    let setup = roller(&hand, &scene, ball);
    let resolution = 0.05f64.to_radians();
    let mut stopped = 0;
    for axis in [
        DVec3::X,
        DVec3::Y,
        DVec3::Z,
        -DVec3::Z,
        DVec3::new(0.6, 0.0, -0.8),
    ] {
        let (angle, stop) =
            chain_reach(&setup, &q, axis, std::f64::consts::PI, resolution).unwrap();
        println!("{axis}: {:.2} deg, {stop:?}", angle.to_degrees());
        assert!(angle > 0.0, "{axis}: {stop:?}");
        roll_ball(&setup, &q, axis, angle)
            .unwrap()
            .expect("the angle found rolls");
        if let Some(stop) = stop {
            stopped += 1;
            let (why, _) = roll_ball(&setup, &q, axis, angle + resolution)
                .unwrap()
                .expect_err("a resolution more stops");
            assert_eq!(
                std::mem::discriminant(&why),
                std::mem::discriminant(&stop),
                "{why} / {stop}"
            );
            assert!(!stop.to_string().is_empty());
        }
    }
    assert!(stopped > 0);
}

/// A bad axis or angle is an error, not a panic (nor a loop without end).
#[test]
fn bad_axes_and_angles_are_refused() {
    let (hand, ball, q) = held();
    let scene = ChainScene::new(&hand, ball.radius_m);
    let setup = roller(&hand, &scene, ball);
    let error = roll_ball(&setup, &q, DVec3::ZERO, 0.1).unwrap_err();
    assert!(error.to_string().contains("axis"), "{error}");
    let error = roll_ball(&setup, &q, DVec3::Z, f64::NAN).unwrap_err();
    assert!(error.to_string().contains("angle_rad"), "{error}");
    // A resolution of zero would bisect for ever.
    for (max, resolution, field) in [
        (1.0, 0.0, "resolution_rad"),
        (f64::INFINITY, 1e-3, "max_rad"),
    ] {
        let error = chain_reach(&setup, &q, DVec3::Z, max, resolution).unwrap_err();
        assert!(error.to_string().contains(field), "{error}");
    }
    let _ = ChainRollStop::ContactLost {
        finger: String::new(),
    };
}

/// A plan that turns the ball: `approach`, `grasp`, `turn`, `hold`, `return`, clean, every
/// semi-ball on the ball throughout the turn, ending where rolling the grasp by the angle does;
/// the file reads back (version 2) and a version 1 file still reads; a turn past the grasp's
/// reach is refused naming the turn and what stops it.
#[test]
fn a_chain_plan_turns_the_ball_with_its_fingers_rolling() {
    use handplan::plan::chain::{ChainBall, ChainPlan, ChainTurn, CHAIN_PLAN_FORMAT};
    use handplan::planner::chain::{plan_chain_turn, ChainTiming};
    let (hand, ball, _) = held();
    let chain_ball = ChainBall {
        center_m: ball.center_m.to_array(),
        radius_m: ball.radius_m,
        mass_kg: 0.1,
        friction: 1.0,
    };
    let turn = ChainTurn {
        axis: [0.0, 1.0, 0.0],
        angle_rad: 10f64.to_radians(),
    };
    let options = BallGraspOptions::default();
    let plan = plan_chain_turn(
        &hand,
        chain_ball,
        &options,
        &ChainTiming::default(),
        turn,
        1.0,
    )
    .unwrap();
    assert!(plan.checks.as_ref().unwrap().clean);
    let names: Vec<&str> = plan.phases.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["approach", "grasp", "turn", "hold", "return"]);
    let (t0, t1) = {
        let p = plan.phases.iter().find(|p| p.name == "turn").unwrap();
        (p.start_s, p.end_s)
    };
    let during: Vec<_> = plan
        .samples
        .iter()
        .filter(|s| s.t >= t0 && s.t <= t1)
        .collect();
    assert!(during.len() > 50);
    for s in &during {
        for (f, finger) in hand.fingers.iter().enumerate() {
            let gap = (hand.tip_in_palm(f, &s.q_rad).unwrap() - ball.center_m).length()
                - ball.radius_m
                - finger.tip_radius_m;
            assert!(gap.abs() < 1e-9, "t = {}: {} {gap:.3e}", s.t, finger.name);
        }
    }
    // The fingers moved, and where rolling the grasp by the whole angle puts them.
    let first = during[0];
    let scene = ChainScene::new(&hand, ball.radius_m);
    let setup = roller(&hand, &scene, ball);
    let rolled = roll_ball(&setup, &first.q_rad, DVec3::Y, turn.angle_rad)
        .unwrap()
        .unwrap();
    let hold = plan.samples.iter().find(|s| s.t >= t1).unwrap();
    let moved = (0..hand.fingers.len())
        .map(|f| {
            (hand.tip_in_palm(f, &hold.q_rad).unwrap() - hand.tip_in_palm(f, &first.q_rad).unwrap())
                .length()
        })
        .fold(0.0, f64::max);
    assert!(moved > 1e-3, "{moved}");
    for f in 0..hand.fingers.len() {
        let a = hand.tip_in_palm(f, &hold.q_rad).unwrap();
        let b = hand.tip_in_palm(f, &rolled).unwrap();
        assert!((a - b).length() < 1e-4, "{}: {a} {b}", hand.fingers[f].name);
    }
    // Version 2 round trip; a version 1 plan (no turn) still reads.
    let text = serde_json::to_string(&plan).unwrap();
    assert!(text.contains(CHAIN_PLAN_FORMAT) && CHAIN_PLAN_FORMAT.ends_with("/2"));
    assert_eq!(ChainPlan::from_json_str(&text, "turn.json").unwrap(), plan);
    let mut old = plan.clone();
    old.turn = None;
    old.format = "handplan.chain-plan/1".into();
    let old_text = serde_json::to_string(&old).unwrap();
    assert!(ChainPlan::from_json_str(&old_text, "old.json").is_ok());
    // 15 deg about y: along the normals where the turn leaves them the middle finger's links
    // would sweep through the ball; back through the pre-grasp posture they do not.
    let further = ChainTurn {
        angle_rad: 15f64.to_radians(),
        ..turn
    };
    let plan = plan_chain_turn(
        &hand,
        chain_ball,
        &options,
        &ChainTiming::default(),
        further,
        1.0,
    )
    .unwrap();
    assert!(plan.checks.as_ref().unwrap().clean, "{:?}", plan.checks);
    assert!(
        plan.grasp
            .notes
            .iter()
            .any(|n| n.contains("back through the pre-grasp")),
        "{:?}",
        plan.grasp.notes
    );
    // A turn the fingers cannot roll.
    let far = ChainTurn {
        axis: [0.0, 0.0, 1.0],
        angle_rad: 60f64.to_radians(),
    };
    let error = plan_chain_turn(
        &hand,
        chain_ball,
        &options,
        &ChainTiming::default(),
        far,
        1.0,
    )
    .unwrap_err()
    .to_string();
    assert!(
        error.contains("turn") && error.contains("cannot roll"),
        "{error}"
    );
}

/// A turn takes the grasp that turns the ball farthest about its axis: at this place the
/// least-pushing grasp (the one a grasp without a turn takes) stops short of 10 deg about this
/// axis; the grasps are ranked by their reach, the plan takes one that reaches and says why.
#[test]
fn a_turn_takes_a_grasp_that_turns_the_ball_that_far() {
    use handplan::grasp::surface::ball_grasps;
    use handplan::plan::chain::{ChainBall, ChainTurn};
    use handplan::planner::chain::{plan_chain_turn, ChainTiming};
    use handplan::planner::chain_choice::{rank_for_turn, REACH_RESOLUTION_RAD, TURN_MARGIN_RAD};

    let hand = chain_hand("allegro_hand/allegro.toml");
    let ball = HeldBall {
        center_m: DVec3::new(0.0815, 0.0236, 0.0338),
        radius_m: 0.03,
    };
    let axis = DVec3::new(0.309, 0.206, 0.928).normalize();
    let angle = 10f64.to_radians();
    let options = BallGraspOptions::default();
    let grasps = ball_grasps(&hand, ball.center_m, ball.radius_m, &options).unwrap();
    let ranked = rank_for_turn(&hand, ball, grasps.clone(), axis, angle).unwrap();
    assert_eq!(ranked.len(), grasps.len());
    for pair in ranked.windows(2) {
        assert!(pair[0].reach_rad >= pair[1].reach_rad);
        if pair[0].reach_rad == pair[1].reach_rad {
            assert!(pair[0].pushing_rank < pair[1].pushing_rank);
        }
    }
    // Each reach is what rolling that grasp gives, never past the measure's end.
    let scene = ChainScene::new(&hand, ball.radius_m);
    let setup = roller(&hand, &scene, ball);
    for choice in ranked.iter().take(4) {
        assert_eq!(choice.grasp, grasps[choice.pushing_rank]);
        let (alone, _) = chain_reach(
            &setup,
            &choice.grasp.q,
            axis,
            angle + TURN_MARGIN_RAD,
            REACH_RESOLUTION_RAD,
        )
        .unwrap();
        assert_eq!(alone, choice.reach_rad);
    }
    // The control: the least-pushing grasp cannot make the turn.
    let least_pushing = ranked.iter().find(|c| c.pushing_rank == 0).unwrap();
    assert!(
        least_pushing.reach_rad < angle,
        "{:.2} deg",
        least_pushing.reach_rad.to_degrees()
    );
    assert!(ranked[0].reach_rad >= angle);
    let plan = plan_chain_turn(
        &hand,
        ChainBall {
            center_m: ball.center_m.to_array(),
            radius_m: ball.radius_m,
            mass_kg: options.mass_kg,
            friction: options.friction,
        },
        &options,
        &ChainTiming::default(),
        ChainTurn {
            axis: axis.to_array(),
            angle_rad: angle,
        },
        1.0,
    )
    .unwrap();
    assert!(plan.checks.as_ref().unwrap().clean);
    let normals: Vec<[f64; 3]> = plan.fingers.iter().map(|f| f.contact_normal).collect();
    let taken = ranked
        .iter()
        .find(|c| {
            c.grasp
                .contacts
                .iter()
                .zip(&normals)
                .all(|(c, n)| c.normal.to_array() == *n)
        })
        .expect("the plan's grasp is one of the ranked");
    assert!(taken.reach_rad >= angle && taken.pushing_rank != 0);
    assert!(
        plan.grasp.notes[0].starts_with("chosen for the turn"),
        "{:?}",
        plan.grasp.notes
    );
}
