//! Grasps for any layout (issue 13): the Allegro hand, read from Wonik's URDF with its real
//! thumb (a joint before its abduction, two flexions), the Shadow (the Menagerie's MJCF, its
//! five-joint thumb) and the LEAP (its abduction second) grasp a ball by contacts found over the
//! ball's surface, and the whole motion is checked on the model's own collision boxes and held
//! in MuJoCo (`-- --ignored`: `tools/mujoco_chain_hold.py`, run by scripts/test-all).

mod common {
    pub mod chain_hands;
    pub mod real_hands;
}

use common::chain_hands::{chain_hand, left_open, planned_clean, turned_clean};
use handplan::check::chain::check_chain_plan;
use handplan::glam::DVec3;
use handplan::grasp::surface::{ball_grasp, BallGraspOptions};
use handplan::plan::chain::{ChainBall, ChainPlan};
use handplan::plan::CheckOptions;
use handplan::planner::chain::{plan_chain_grasp, ChainTiming};
use handplan::tree::chain_hand::ChainHand;
use handplan::tree::GeomShape;

fn allegro() -> ChainHand {
    chain_hand("allegro_hand/allegro.toml")
}

fn ball() -> ChainBall {
    ChainBall {
        center_m: [0.05, 0.01, 0.045],
        radius_m: 0.03,
        mass_kg: 0.1,
        friction: 1.0,
    }
}

#[test]
fn the_allegro_grasps_a_ball_with_its_real_thumb_clean_on_its_boxes() {
    let hand = allegro();
    assert_eq!(hand.fingers[3].joints().len(), 4, "the thumb's four joints");
    let plan = plan_chain_grasp(
        &hand,
        ball(),
        &BallGraspOptions::default(),
        &ChainTiming::default(),
    )
    .unwrap();
    let checks = plan.checks.as_ref().unwrap();
    assert!(checks.clean, "{:?}", checks.interference);
    assert!(plan.grasp.force_closure && plan.grasp.epsilon_l1 > 0.0);
    assert!(
        plan.grasp.holding_alpha >= 1.0,
        "{}",
        plan.grasp.holding_alpha
    );
    let center = DVec3::from_array(ball().center_m);
    let hold = plan.phases.iter().find(|p| p.name == "hold").unwrap();
    for s in plan
        .samples
        .iter()
        .filter(|s| s.t >= hold.start_s && s.t < hold.end_s)
    {
        for (f, finger) in plan.fingers.iter().enumerate() {
            // Each semi-ball on the ball at its chosen contact, by the model's own FK.
            let tip = hand.tip_in_palm(f, &s.q_rad).unwrap();
            let want = center
                + (ball().radius_m + finger.tip_radius_m)
                    * DVec3::from_array(finger.contact_normal);
            assert!(
                (tip - want).length() < 1e-9,
                "{} off by {}",
                finger.name,
                (tip - want).length()
            );
        }
    }
    // Within the joint ranges throughout, and no jump between samples.
    for s in &plan.samples {
        for (j, joint) in hand.tree.joints.iter().enumerate() {
            if let Some(r) = joint.range_rad {
                assert!(
                    s.q_rad[j] >= r.min - 1e-9 && s.q_rad[j] <= r.max + 1e-9,
                    "{}",
                    joint.name
                );
            }
        }
    }
    for w in plan.samples.windows(2) {
        let step = w[0]
            .q_rad
            .iter()
            .zip(&w[1].q_rad)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(step < 0.2, "a jump of {step} rad at t = {}", w[1].t);
    }
    // The plan file round-trips, and carries its hand: rebuilt from the file alone it puts
    // every fingertip where the plan does and checks the same.
    let text = serde_json::to_string(&plan).unwrap();
    let read = ChainPlan::from_json_str(&text, "plan.json").unwrap();
    assert_eq!(read, plan);
    let (read, rebuilt) = read.with_hand().unwrap();
    for s in read.samples.iter().step_by(25) {
        for (f, tip) in s.tips_m.iter().enumerate() {
            let at = rebuilt.tip_in_palm(f, &s.q_rad).unwrap();
            assert!((at - DVec3::from_array(*tip)).length() < 1e-12);
        }
    }
    let again = check_chain_plan(&read, &rebuilt, &CheckOptions::default());
    assert_eq!(again.clean, checks.clean);
    assert!((again.min_clearance_m - checks.min_clearance_m).abs() < 1e-12);
    // The grip's shares balance the inward normals better than equal shares do.
    let inward: Vec<DVec3> = plan
        .fingers
        .iter()
        .map(|f| -DVec3::from_array(f.contact_normal))
        .collect();
    let push = |w: &[f64]| {
        inward
            .iter()
            .zip(w)
            .map(|(n, s)| *n * *s)
            .sum::<DVec3>()
            .length()
    };
    assert!(push(&plan.grasp.grip_shares) < push(&[1.0; 4]));
}

#[test]
fn the_check_sees_fingers_in_a_larger_ball() {
    // The negative control: the same motion around a ball 3 mm larger presses every semi-ball
    // 3 mm in (more than the contact depth allowed) and the distal boxes into it.
    let hand = allegro();
    let mut plan = plan_chain_grasp(
        &hand,
        ball(),
        &BallGraspOptions::default(),
        &ChainTiming::default(),
    )
    .unwrap();
    plan.ball.radius_m += 0.003;
    let report = check_chain_plan(&plan, &hand, &CheckOptions::default());
    assert!(!report.clean);
    assert!(
        report.max_contact_depth_m > 0.0029,
        "{}",
        report.max_contact_depth_m
    );
    assert!(report
        .interference
        .iter()
        .any(|e| e.a.ends_with(".tip") && e.b == "object" && e.depth_m > 0.0029));
}

#[test]
fn a_ball_out_of_reach_names_the_finger_and_why() {
    let hand = allegro();
    let err = ball_grasp(
        &hand,
        DVec3::new(0.3, 0.0, 0.0),
        0.03,
        &BallGraspOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("grasp_synthesis") && err.contains("out of its reach"),
        "{err}"
    );
    let err = ball_grasp(&hand, DVec3::ZERO, -1.0, &BallGraspOptions::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("radius_m"), "{err}");
}

/// The MuJoCo replay of a chain plan on the hand's own model (`tools/mujoco_chain_hold.py`):
/// its JSON report.
fn mujoco_hold(hand: &ChainHand, plan: &ChainPlan, tag: &str, extra: &[&str]) -> serde_json::Value {
    // A folder of its own (tests run side by side), removed when it goes out of scope.
    let dir = tempfile::Builder::new()
        .prefix(&format!("handplan-chain-{tag}-"))
        .tempdir()
        .unwrap();
    let (model, plan_file) = (dir.path().join("model.xml"), dir.path().join("plan.json"));
    std::fs::write(&model, hand.tree.to_mjcf(&hand.name)).unwrap();
    std::fs::write(&plan_file, serde_json::to_string(plan).unwrap()).unwrap();
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tools/mujoco_chain_hold.py"
    );
    let python = std::env::var("HANDPLAN_PYTHON").unwrap_or_else(|_| "python3".into());
    let out = std::process::Command::new(python)
        .arg(script)
        .arg(&model)
        .arg(&plan_file)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The plan of `ball` by `hand`, with the default options, asserted clean, force closure and
/// holding the ball's weight from every direction.
fn clean_plan(hand: &ChainHand, ball: ChainBall) -> ChainPlan {
    let plan = planned_clean(hand, ball);
    assert!(plan.grasp.force_closure && plan.grasp.holding_alpha >= 1.0);
    plan
}

/// MuJoCo holds the plan's ball within 1 mm palm up, down and sideways.
fn held_in_mujoco_every_way(hand: &ChainHand, plan: &ChainPlan) {
    for palm in ["up", "down", "sideways"] {
        let report = mujoco_hold(
            hand,
            plan,
            &format!("{}-{palm}", hand.name),
            &["--palm", palm],
        );
        assert_eq!(report["held"], true, "palm {palm}: {report}");
        assert!(
            report["max_offset_mm"].as_f64().unwrap() < 1.0,
            "palm {palm}: {report}"
        );
    }
}

#[test]
#[ignore = "needs MuJoCo (pip install mujoco; HANDPLAN_PYTHON names the interpreter); run by scripts/test-all"]
fn the_allegro_holds_the_ball_in_mujoco_whichever_way_the_palm_faces() {
    let hand = allegro();
    let plan = clean_plan(&hand, ball());
    held_in_mujoco_every_way(&hand, &plan);
    // The negative control: the same plan with the fingers left at the pre-grasp, 15 mm off
    // the ball, drops it.
    let open = left_open(&plan);
    let report = mujoco_hold(&hand, &open, "open", &["--palm", "down"]);
    assert_eq!(report["held"], false, "{report}");
}

/// MuJoCo turns the ball as the chain plan does: the Allegro's 10 deg about the palm's y axis,
/// fingertips rolling, held palm up, down and sideways and ending within 1 deg of the turned
/// orientation (rapier's test: `handplan-sim`'s chain_hold). The negative control: the same
/// motion said to turn the other way is not held.
#[test]
#[ignore = "needs MuJoCo (pip install mujoco; HANDPLAN_PYTHON names the interpreter); run by scripts/test-all"]
fn mujoco_turns_the_allegros_ball_as_planned() {
    use handplan::plan::chain::ChainTurn;
    let hand = allegro();
    let plan = turned_clean(&hand, ball(), [0.0, 1.0, 0.0], 10.0);
    let turn = plan.turn.unwrap();
    // Its own temporary folders (tags): the tests run side by side.
    for palm in ["up", "down", "sideways"] {
        let report = mujoco_hold(&hand, &plan, &format!("turn-{palm}"), &["--palm", palm]);
        assert_eq!(report["held"], true, "palm {palm}: {report}");
        assert!(
            report["max_offset_mm"].as_f64().unwrap() < 1.0,
            "palm {palm}: {report}"
        );
        let error = report["turn_error_deg"].as_f64().unwrap();
        let turned = report["turn_deg"].as_f64().unwrap();
        assert!(
            error <= 1.0 && (turned - 10.0).abs() < 1.0,
            "palm {palm}: {report}"
        );
    }
    let mut claimed = plan.clone();
    claimed.turn = Some(ChainTurn {
        angle_rad: -turn.angle_rad,
        ..turn
    });
    let report = mujoco_hold(&hand, &claimed, "turn-claimed", &["--palm", "up"]);
    assert_eq!(report["held"], false, "{report}");
}

fn shadow() -> ChainHand {
    chain_hand("shadow_hand/shadow.toml")
}

fn shadow_ball() -> ChainBall {
    ChainBall {
        center_m: [0.01, -0.05, 0.1],
        ..ball()
    }
}

#[test]
fn the_shadow_grasps_a_ball_with_its_thumb_opposed_clean() {
    // A human layout: fingers side by side, the five-joint thumb opposite.
    let hand = shadow();
    assert_eq!(hand.fingers[3].joints().len(), 5, "the thumb's five joints");
    let plan = clean_plan(&hand, shadow_ball());
    // The J0 tendon's equal split holds throughout: J1 = J2 on first, middle and ring.
    for f in ["FF", "MF", "RF"] {
        let j1 = hand.tree.joint(&format!("rh_{f}J1")).unwrap();
        let j2 = hand.tree.joint(&format!("rh_{f}J2")).unwrap();
        for s in &plan.samples {
            assert!((s.q_rad[j1] - s.q_rad[j2]).abs() < 1e-12, "{f} at {}", s.t);
        }
    }
    // The thumb opposes the fingers: its contact on the far side of the ball from theirs.
    let n = |f: usize| DVec3::from_array(plan.fingers[f].contact_normal);
    let fingers = (n(0) + n(1) + n(2)).normalize();
    assert!(n(3).dot(fingers) < -0.3, "{} vs {}", n(3), fingers);
    // Checked on its real collision shapes: the distal phalanges' and the forearm's meshes as
    // their convex hulls, none left out.
    let hulls = hand
        .tree
        .geoms
        .iter()
        .filter(|g| matches!(g.shape, GeomShape::Hull { .. }))
        .count();
    assert_eq!(hulls, 6);
    let scene = handplan::check::chain::ChainScene::new(&hand, shadow_ball().radius_m);
    assert!(
        scene.notes.iter().all(|n| !n.contains("mesh")),
        "{:?}",
        scene.notes
    );
    // Negative control: the same plan on pads 10% larger (about their phalanx's origin) sinks
    // them into the ball.
    let mut fat = hand.clone();
    for geom in fat.tree.geoms.iter_mut() {
        if let GeomShape::Hull { name, points_m } = &geom.shape {
            if name.contains("distal") {
                let points: Vec<DVec3> = points_m.iter().map(|p| *p * 1.1).collect();
                geom.shape = GeomShape::Hull {
                    name: name.clone(),
                    points_m: points.into(),
                };
            }
        }
    }
    let report = check_chain_plan(&plan, &fat, &CheckOptions::default());
    assert!(
        !report.clean && report.max_contact_depth_m > 0.001,
        "{report:?}"
    );
}

#[test]
#[ignore = "needs MuJoCo (pip install mujoco; HANDPLAN_PYTHON names the interpreter); run by scripts/test-all"]
fn the_shadow_holds_the_ball_in_mujoco_whichever_way_the_palm_faces() {
    let hand = shadow();
    held_in_mujoco_every_way(&hand, &clean_plan(&hand, shadow_ball()));
}

fn leap() -> ChainHand {
    chain_hand("leap_hand/leap.toml")
}

fn leap_ball() -> ChainBall {
    ChainBall {
        center_m: [-0.04, -0.035, -0.08],
        ..ball()
    }
}

#[test]
fn the_leap_grasps_a_ball_clean() {
    // Its first joint a flexion, the abduction second, links bent at zero.
    let hand = leap();
    let plan = clean_plan(&hand, leap_ball());
    // The hand file's palm normal, not the palm box's thinnest axis.
    assert_eq!(plan.palm_normal, [0.0, 0.0, -1.0]);
}

#[test]
#[ignore = "needs MuJoCo (pip install mujoco; HANDPLAN_PYTHON names the interpreter); run by scripts/test-all"]
fn the_leap_holds_the_ball_in_mujoco_whichever_way_the_palm_faces() {
    let hand = leap();
    held_in_mujoco_every_way(&hand, &clean_plan(&hand, leap_ball()));
}
