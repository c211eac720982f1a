use super::*;
use crate::check::CheckOptions;
use crate::motion::eq10_rotation_matrix;
use crate::motion::ContactModel;
use crate::object::Object;
use crate::task::BALL_TASK_TOML;
use glam::{DMat3, DMat4, DVec3};
use proptest::prelude::*;
use std::sync::LazyLock;

static HAND: LazyLock<Hand> = LazyLock::new(Hand::bh4);

fn ball_plan() -> &'static Plan {
    static PLAN: LazyLock<Plan> = LazyLock::new(|| plan(&Task::ball(), &HAND).unwrap());
    &PLAN
}

fn task_with(edit: impl Fn(&str) -> String) -> Task {
    Task::from_toml_str(&edit(BALL_TASK_TOML), "edited.toml").unwrap()
}

fn phase(plan: &Plan, name: &str) -> Phase {
    plan.phases.iter().find(|p| p.name == name).unwrap().clone()
}

fn samples_in<'a>(plan: &'a Plan, name: &str) -> Vec<&'a Sample> {
    let p = phase(plan, name);
    plan.samples
        .iter()
        .filter(|s| s.t >= p.start_s - 1e-12 && s.t <= p.end_s + 1e-12)
        .collect()
}

fn v(a: [f64; 3]) -> DVec3 {
    DVec3::from_array(a)
}

#[test]
fn contacts_pregrasps_and_the_grasp_plane() {
    let plan = ball_plan();
    let Object::Sphere { radius_m, center_m } = plan.object else {
        panic!("a ball")
    };
    let centre = v(center_m);
    assert_eq!(plan.grasp.id, 13);
    assert_eq!(plan.grasp.chosen_by, "auto");
    assert_eq!(plan.grasp.fingers.len(), 4);
    let z0 = plan.contacts_m[0].unwrap()[2];
    for (i, (c, p)) in plan.contacts_m.iter().zip(&plan.pregrasp_m).enumerate() {
        let (c, p) = (v(c.unwrap()), v(p.unwrap()));
        let tip = plan.hand.fingers[i].tip_radius_m;
        assert!(((c - centre).length() - (radius_m + tip)).abs() < 1e-9);
        assert!(((p - centre).length() - (radius_m + tip + 0.015)).abs() < 1e-9);
        // The pre-grasp is straight out from the contact along the normal.
        assert!((p - c).normalize().dot((c - centre).normalize()) > 1.0 - 1e-12);
        assert!((c.z - z0).abs() < 1e-9, "contacts not coplanar");
    }
}

fn fixed_contact_plan() -> &'static Plan {
    static PLAN: LazyLock<Plan> = LazyLock::new(|| {
        let task = task_with(|t| t.replace("contact = \"rolling\"", "contact = \"fixed\""));
        assert_eq!(task.contact, ContactModel::Fixed);
        plan(&task, &HAND).unwrap()
    });
    &PLAN
}

/// The paper's eq. 11 (`contact = "fixed"`): the semi-ball centres move rigidly with the ball.
#[test]
fn operated_contacts_are_t_applied_to_the_grasped_ones() {
    let plan = fixed_contact_plan();
    assert_eq!(plan.operation.contact, ContactModel::Fixed);
    let op = &plan.operation;
    let t = DMat4::from_cols_array_2d(&op.matrix).transpose();
    let r = DMat3::from_mat4(t);
    let [x, y, z] = op.rotation_xyz_rad;
    let independent = eq10_rotation_matrix(x, y, z);
    for (a, b) in r.to_cols_array().iter().zip(independent.to_cols_array()) {
        assert!((a - b).abs() < 1e-14);
    }
    assert!((r.transpose() * r - DMat3::IDENTITY)
        .to_cols_array()
        .iter()
        .all(|e| e.abs() < 1e-14));
    let operate = samples_in(plan, "operate");
    let last = samples_in(plan, "return")[0];
    for (i, c) in plan.contacts_m.iter().enumerate() {
        let expected = t.transform_point3(v(c.unwrap()));
        // The first return sample is the operated state; check it through FK of the joints.
        let tip = HAND.tip_in_palm(i, &last.fingers[i].joints_rad);
        assert!(
            (tip - expected).length() < 1e-9,
            "finger {i}: {tip} vs {expected}"
        );
    }
    // Pairwise distances constant all along `operate` (rigid motion, no squeeze, no drop).
    let tips = |s: &Sample| -> Vec<DVec3> {
        (0..4)
            .map(|i| HAND.tip_in_palm(i, &s.fingers[i].joints_rad))
            .collect()
    };
    let reference = tips(operate[0]);
    for s in &operate {
        let now = tips(s);
        for a in 0..4 {
            for b in a + 1..4 {
                let d0 = (reference[a] - reference[b]).length();
                let d = (now[a] - now[b]).length();
                assert!((d - d0).abs() < 1e-9, "t = {}: {a}-{b} {d} vs {d0}", s.t);
            }
        }
        // And each tip at R + r_tip from the moved centre.
        let pose = DMat4::from_cols_array_2d(&s.object_pose).transpose();
        let centre = pose.w_axis.truncate();
        for (i, tip) in now.iter().enumerate() {
            let expected = 0.035 + plan.hand.fingers[i].tip_radius_m;
            assert!(((*tip - centre).length() - expected).abs() < 1e-9);
        }
    }
}

/// The default rolling contact: every tip stays on the ball all along `operate`, the contacts
/// travel over it (unlike the rigid carry), and the release backs off from where they rolled to.
#[test]
fn rolling_contacts_stay_on_the_ball_and_travel() {
    let plan = ball_plan();
    assert_eq!(plan.operation.contact, ContactModel::Rolling);
    let operate = samples_in(plan, "operate");
    let centre_of = |s: &Sample| {
        DMat4::from_cols_array_2d(&s.object_pose)
            .transpose()
            .w_axis
            .truncate()
    };
    for s in &operate {
        let centre = centre_of(s);
        for i in 0..4 {
            let tip = HAND.tip_in_palm(i, &s.fingers[i].joints_rad);
            assert!((tip - v(s.fingers[i].tip_m)).length() < 1e-12);
            let expected = 0.035 + plan.hand.fingers[i].tip_radius_m;
            assert!(
                ((tip - centre).length() - expected).abs() < 1e-9,
                "t = {}",
                s.t
            );
        }
    }
    let end = operate.last().unwrap();
    let fixed_end = samples_in(fixed_contact_plan(), "operate")
        .last()
        .unwrap()
        .fingers
        .clone();
    let travelled = (0..4)
        .map(|i| (v(end.fingers[i].tip_m) - v(fixed_end[i].tip_m)).length())
        .fold(0.0, f64::max);
    assert!(
        travelled > 1e-3,
        "rolling ends {travelled} m from the rigid carry"
    );
    // The first release sample leaves from the rolled contact along the ball's normal there.
    let released = samples_in(plan, "return")[1];
    let centre = centre_of(end);
    for i in 0..4 {
        let from = v(end.fingers[i].tip_m);
        let step = v(released.fingers[i].tip_m) - from;
        assert!(step.length() > 0.0);
        assert!(step.normalize().dot((from - centre).normalize()) > 1.0 - 1e-9);
    }
}

#[test]
fn grasp_phase_tips_run_on_straight_lines_with_jacobian_steps() {
    let plan = ball_plan();
    let grasp = samples_in(plan, "grasp");
    assert!(grasp.len() > 10);
    for i in 0..4 {
        let (c, p) = (
            v(plan.contacts_m[i].unwrap()),
            v(plan.pregrasp_m[i].unwrap()),
        );
        let direction = (c - p).normalize();
        for s in &grasp {
            let tip = HAND.tip_in_palm(i, &s.fingers[i].joints_rad);
            let off_line = (tip - p) - (tip - p).dot(direction) * direction;
            assert!(
                off_line.length() < 1e-9,
                "finger {i} at t = {} is {} off",
                s.t,
                off_line.length()
            );
        }
        // The joint increments between samples are the Jacobian step of the tip increment.
        let finger = &HAND.fingers[i].finger;
        for pair in grasp.windows(2) {
            let (a, b) = (pair[0].fingers[i].joints_rad, pair[1].fingers[i].joints_rad);
            let step_palm = v(pair[1].fingers[i].tip_m) - v(pair[0].fingers[i].tip_m);
            let step = HAND.fingers[i]
                .palm_from_base
                .inverse_transform_vector(step_palm);
            let increment = finger.increment(&a, step).unwrap();
            let scale = increment.iter().fold(1e-12f64, |m, d| m.max(d.abs()));
            for j in 0..3 {
                assert!(
                    ((b[j] - a[j]) - increment[j]).abs() <= 0.05 * scale + 1e-9,
                    "finger {i} joint {j}"
                );
            }
        }
    }
}

#[test]
fn samples_are_continuous_and_at_rest_at_phase_boundaries() {
    let plan = ball_plan();
    let dt = 1.0 / plan.rate_hz;
    for pair in plan.samples.windows(2) {
        assert!(
            (pair[1].t - pair[0].t - dt).abs() < 1e-9,
            "grid at t = {}",
            pair[0].t
        );
        for (a, b) in pair[0].fingers.iter().zip(&pair[1].fingers) {
            for j in 0..4 {
                assert!((b.joints_rad[j] - a.joints_rad[j]).abs() / dt <= 4.0);
            }
        }
    }
    // At each boundary the quintic law gives zero velocity: the step into and out of it is
    // O(dt^3) of the phase's travel, far below the peak step.
    let peak = plan
        .summary
        .iter()
        .map(|s| s.max_joint_speed_rad_s)
        .fold(0.0, f64::max);
    for p in &plan.phases {
        let k = plan
            .samples
            .iter()
            .position(|s| (s.t - p.start_s).abs() < 1e-9)
            .unwrap();
        for w in [k.saturating_sub(1), k] {
            if w + 1 >= plan.samples.len() {
                continue;
            }
            let (a, b) = (&plan.samples[w], &plan.samples[w + 1]);
            for (fa, fb) in a.fingers.iter().zip(&b.fingers) {
                for j in 0..4 {
                    let speed = (fb.joints_rad[j] - fa.joints_rad[j]).abs() / dt;
                    assert!(
                        speed < 0.02 * peak.max(1e-9),
                        "phase {} starts moving at {speed} rad/s",
                        p.name
                    );
                }
            }
        }
    }
    let first = &plan.samples[0];
    let last = plan.samples.last().unwrap();
    assert_eq!(first.t, 0.0);
    assert!((last.t - plan.phases[3].end_s).abs() < 1e-9);
    for (i, (a, b)) in first.fingers.iter().zip(&last.fingers).enumerate() {
        assert_eq!(a.joints_rad, HAND.fingers[i].finger.initial_joints());
        for j in 0..4 {
            assert!((a.joints_rad[j] - b.joints_rad[j]).abs() < 1e-12);
        }
    }
}

#[test]
fn every_sample_is_inside_the_joint_ranges() {
    for s in &ball_plan().samples {
        for (i, f) in s.fingers.iter().enumerate() {
            assert!(
                HAND.fingers[i].finger.within_ranges(&f.joints_rad),
                "t = {}",
                s.t
            );
            let tip = HAND.tip_in_palm(i, &f.joints_rad);
            assert!((tip - v(f.tip_m)).length() < 1e-9);
        }
    }
}

#[test]
fn the_plan_round_trips_through_json() {
    let plan = ball_plan();
    let text = serde_json::to_string(plan).unwrap();
    let back: Plan = serde_json::from_str(&text).unwrap();
    assert_eq!(&back, plan);
    let value: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(value["format"], "handplan.plan/2");
    let names: Vec<&str> = value["phases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, PHASE_NAMES);
}

#[test]
fn the_tripod_uses_three_opposing_fingers_and_leaves_the_fourth_at_rest() {
    let task = task_with(|t| t.replace("type = \"auto\"", "type = 14"));
    let plan = plan(&task, &HAND).unwrap();
    assert_eq!(plan.grasp.name, "tripod");
    // The three bases most evenly around the ball: 120 deg apart.
    assert_eq!(plan.grasp.fingers, ["thumb", "index", "ring"]);
    assert!(plan.contacts_m[2].is_none());
    let middle = HAND.fingers[2].finger.initial_joints();
    assert!(plan
        .samples
        .iter()
        .all(|s| s.fingers[2].joints_rad == middle));
}

#[track_caller]
fn infeasible_phase(task: &Task) -> (String, String) {
    match plan(task, &HAND) {
        Err(Error::Infeasible { phase, reason, .. }) => (phase, reason),
        Ok(p) => panic!("expected infeasible, got a plan with grasp {:?}", p.grasp),
        Err(e) => panic!("expected infeasible, got {e}"),
    }
}

#[test]
fn infeasible_tasks_say_why() {
    let too_big = task_with(|t| t.replace("radius_m = 0.035", "radius_m = 0.2"));
    let (phase, reason) = infeasible_phase(&too_big);
    assert_eq!(phase, "grasp_synthesis");
    assert!(
        reason.contains("reach") || reason.contains("range"),
        "{reason}"
    );

    let too_far =
        task_with(|t| t.replace("center_m = [0.0, 0.0, 0.115]", "center_m = [0.0, 0.0, 0.4]"));
    let (phase, reason) = infeasible_phase(&too_far);
    assert_eq!(phase, "grasp_synthesis");
    assert!(reason.contains("reach"), "{reason}");

    // Too small: the fingertips meet at every candidate; the interference check says where.
    let too_small = task_with(|t| {
        t.replace("radius_m = 0.035", "radius_m = 0.004").replace(
            "center_m = [0.0, 0.0, 0.115]",
            "center_m = [0.0, 0.0, 0.075]",
        )
    });
    match plan(&too_small, &HAND) {
        Err(Error::Interference { events, candidates }) => {
            assert!(candidates > 1);
            assert!(
                events
                    .iter()
                    .any(|e| e.a.ends_with(".tip") && e.b.ends_with(".tip")),
                "{events:?}"
            );
        }
        other => panic!("expected interference, got {:?}", other.map(|p| p.grasp)),
    }

    // Pushed 60 mm out of the hand: rolling fingers run out of joint range, rigidly carried ones
    // out of reach.
    let pushed_away = task_with(|t| t.replace("[0.0, 0.0, 0.005]", "[0.0, 0.0, 0.06]"));
    let (phase, reason) = infeasible_phase(&pushed_away);
    assert_eq!(phase, "operate");
    // Named: the finger straightens to full extension as the ball moves away.
    assert!(reason.contains("full extension"), "{reason}");
    let pushed_fixed = Task {
        contact: ContactModel::Fixed,
        ..pushed_away
    };
    let (phase, reason) = infeasible_phase(&pushed_fixed);
    assert_eq!(phase, "operate");
    assert!(reason.contains("reach"), "{reason}");

    // Turned beyond one grasp's reach with rigidly carried contacts (gaits need rolling ones).
    let over_turned = Task {
        contact: ContactModel::Fixed,
        ..task_with(|t| t.replace("[0.0, 0.0, 10.0]", "[70.0, 0.0, 0.0]"))
    };
    let (phase, reason) = infeasible_phase(&over_turned);
    assert_eq!(phase, "operate");
    assert!(
        reason.contains("theta") || reason.contains("reach"),
        "{reason}"
    );

    let too_fast = task_with(|t| t.replace("approach_s = 1.0", "approach_s = 0.05"));
    let (phase, reason) = infeasible_phase(&too_fast);
    assert_eq!(phase, "approach");
    assert!(reason.contains("rad/s"), "{reason}");
}

#[test]
fn fingertips_that_would_meet_are_repaired_by_re_planning() {
    // An 18 mm ball: at the best-margin contact plane the tips of neighbouring fingers collide;
    // the re-planner lowers the plane until the contact circle is wide enough.
    // (At the demo's height the small ball is out of reach; 75 mm over the palm it is not.)
    let task = task_with(|t| {
        t.replace("radius_m = 0.035", "radius_m = 0.018").replace(
            "center_m = [0.0, 0.0, 0.115]",
            "center_m = [0.0, 0.0, 0.075]",
        )
    });
    let first =
        grasp::candidates(&HAND, &task.object, &task.grasp, &[true; 4]).unwrap()[0].elevation_rad;
    let plan = plan(&task, &HAND).unwrap();
    let checks = plan.checks.as_ref().unwrap();
    assert!(checks.interference.clean);
    assert!(
        plan.grasp.plane_elevation_rad < first,
        "the plane was not changed"
    );
    let rejected: Vec<&String> = checks
        .replanning
        .iter()
        .filter(|n| n.contains("rejected, interference"))
        .collect();
    assert!(!rejected.is_empty(), "{:?}", checks.replanning);
    assert!(
        rejected[0].contains(".tip - ") && rejected[0].contains(" m"),
        "{}",
        rejected[0]
    );
    assert!(checks.replanning.last().unwrap().ends_with("taken, clean"));
    // And the same task planned without the check keeps the colliding first candidate.
    let unchecked = plan_with(
        &task,
        &HAND,
        &PlanOptions {
            check: None,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(unchecked.grasp.plane_elevation_rad, first);
    let report = crate::check::check_plan(&unchecked, &HAND, &CheckOptions::default());
    assert!(!report.clean);
}

#[test]
fn a_ball_sunk_into_the_palm_cannot_be_repaired() {
    let task = task_with(|t| {
        t.replace(
            "center_m = [0.0, 0.0, 0.115]",
            "center_m = [0.0, 0.0, 0.03]",
        )
    });
    match plan(&task, &HAND) {
        Err(Error::Interference { events, .. }) => {
            let palm = events
                .iter()
                .find(|e| e.a == "palm" && e.b == "object")
                .expect("palm-object");
            assert!((palm.depth_m - 0.005).abs() < 1e-6, "{palm:?}");
            let message = Error::Interference {
                candidates: 1,
                events: events.clone(),
            }
            .to_string();
            assert!(
                message.contains("palm - object") && message.contains("t = "),
                "{message}"
            );
        }
        other => panic!("expected interference, got {:?}", other.map(|p| p.grasp)),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn arbitrary_tasks_end_in_a_plan_or_a_typed_error(
        radius in prop_oneof![0.001f64..0.3, Just(0.035)],
        height in prop_oneof![-0.2f64..0.5, Just(0.12)],
        offset in -0.05f64..0.05,
        turn in -40.0f64..40.0,
        shift in -0.03f64..0.03,
        rate in prop_oneof![Just(1.0), 1.0f64..400.0],
        clearance in 0.0f64..0.05,
    ) {
        let text = format!(
            "format = \"handplan.task/1\"\n[object]\nshape = \"sphere\"\nradius_m = {radius}\ncenter_m = [{offset}, 0.0, {height}]\n[grasp]\npregrasp_clearance_m = {clearance}\n[operation]\ntranslation_m = [{shift}, 0.0, 0.0]\nrotation_xyz_deg = [{turn}, 0.0, {turn}]\n[timing]\nrate_hz = {rate}\n"
        );
        let task = Task::from_toml_str(&text, "p.toml").unwrap();
        match plan(&task, &HAND) {
            Ok(plan) => {
                prop_assert!(plan.samples.windows(2).all(|w| w[0].t < w[1].t));
                for s in &plan.samples {
                    for (i, f) in s.fingers.iter().enumerate() {
                        prop_assert!(HAND.fingers[i].finger.within_ranges(&f.joints_rad));
                    }
                }
            }
            Err(e) => prop_assert!(matches!(e, Error::Infeasible { .. } | Error::Interference { .. }), "{e:?}"),
        }
    }
}

/// Link 4's orientation in the palm frame (x along the link): `Rz(theta1) R(-y, theta2+3+4)`.
fn link4_rotation(finger: usize, q: &crate::finger::FingerJoints) -> glam::DQuat {
    HAND.fingers[finger].palm_from_base.rotation
        * glam::DQuat::from_rotation_z(q[0])
        * glam::DQuat::from_axis_angle(-DVec3::Y, q[1] + q[2] + q[3])
}

/// The largest slip between consecutive samples of every rolling stroke (`operate` phases; the
/// fingers holding the ball in each): how far the semi-ball's material point at the contact ends
/// from the ball's surface point it touched (m), and the largest surface displacement, for scale.
fn operate_slip(plan: &Plan) -> (f64, f64) {
    let Object::Sphere { radius_m, .. } = plan.object else {
        panic!("a ball")
    };
    let pose = |s: &Sample| DMat4::from_cols_array_2d(&s.object_pose).transpose();
    let (mut slip, mut travel) = (0.0f64, 0.0f64);
    for phase in plan.phases.iter().filter(|p| p.kind == PhaseKind::Operate) {
        // The samples of the rolling itself: the one at the phase's end is the next phase's first
        // (a release by IK may take a finger near full extension through it to the other sign of
        // theta3).
        let stroke: Vec<&Sample> = plan
            .samples
            .iter()
            .filter(|s| s.t >= phase.start_s - 1e-12 && s.t < phase.end_s - 1e-12)
            .collect();
        for w in stroke.windows(2) {
            let (a, b) = (w[0], w[1]);
            let (pa, pb) = (pose(a), pose(b));
            let moved = pb * pa.inverse();
            let centre = pa.w_axis.truncate();
            for i in (0..plan.contacts_m.len()).filter(|&i| phase.holding[i]) {
                let (qa, qb) = (a.fingers[i].joints_rad, b.fingers[i].joints_rad);
                let (tip_a, tip_b) = (v(a.fingers[i].tip_m), v(b.fingers[i].tip_m));
                let contact = centre + radius_m * (tip_a - centre).normalize();
                let finger_point = tip_b
                    + link4_rotation(i, &qb) * link4_rotation(i, &qa).inverse() * (contact - tip_a);
                let ball_point = moved.transform_point3(contact);
                slip = slip.max((finger_point - ball_point).length());
                travel = travel.max((ball_point - contact).length());
            }
        }
    }
    (slip, travel)
}

/// Second order in a step that moves the ball's surface by `travel` (m): what rolling without
/// slip leaves in [`operate_slip`] (the two material points leave the contact along arcs of the
/// step's rotation), a slipping contact being off by a fraction of `travel` itself.
fn second_order(travel: f64) -> f64 {
    2.0 * travel * travel / 0.035
}

/// Rolling contacts do not slip: between samples the semi-ball's material point at the contact
/// moves with the ball's surface point, to second order in the step; eq. 11's fixed contacts slip
/// by a first-order amount.
#[test]
fn rolling_contacts_do_not_slip_between_samples() {
    let (slip, travel) = operate_slip(ball_plan());
    let (fixed_slip, _) = operate_slip(fixed_contact_plan());
    println!("rolling slip {slip:e} m, fixed {fixed_slip:e} m, per-sample travel {travel:e} m");
    assert!(
        slip < second_order(travel),
        "rolling slips {slip} m per step of {travel} m"
    );
    assert!(
        fixed_slip > 0.1 * travel,
        "fixed contacts slip {fixed_slip} m"
    );
}

/// Every stroke of a gait rolls without slip too, from the grasp rolled back, through the
/// re-placements: tasks/ball-turn.toml (half a turn, 2 strokes) and a 90 deg turn from a
/// rolled-back grasp in one stroke.
#[test]
fn gait_strokes_do_not_slip_between_samples() {
    for (rotation, strokes) in [("[0.0, 0.0, 180.0]", 2), ("[0.0, 0.0, 90.0]", 1)] {
        let task = task_with(|t| {
            t.replace(
                "translation_m = [0.0, 0.0, 0.005]",
                "translation_m = [0.0, 0.0, 0.0]",
            )
            .replace(
                "rotation_xyz_deg = [0.0, 0.0, 10.0]",
                &format!("rotation_xyz_deg = {rotation}"),
            )
            .replace(
                "palm_rpy_deg = [180.0, 0.0, 0.0]",
                "palm_rpy_deg = [0.0, 0.0, 0.0]",
            )
        });
        let plan = plan_with(
            &task,
            &HAND,
            &PlanOptions {
                check: None,
                ..Default::default()
            },
        )
        .unwrap();
        let operates = plan
            .phases
            .iter()
            .filter(|p| p.kind == PhaseKind::Operate)
            .count();
        assert_eq!(operates, strokes, "{rotation}");
        let (slip, travel) = operate_slip(&plan);
        println!("{rotation}: slip {slip:e} m per step of {travel:e} m");
        assert!(travel > 1e-5, "the strokes roll the ball");
        assert!(
            slip < second_order(travel),
            "{rotation}: slips {slip} m per step of {travel} m"
        );
    }
}

/// The demo ball, palm up, turned `angle_deg` about `axis` (palm frame), planned with the check.
fn turned(axis: [f64; 3], angle_deg: f64) -> Plan {
    let mut task = task_with(|t| {
        t.replace(
            "translation_m = [0.0, 0.0, 0.005]",
            "translation_m = [0.0, 0.0, 0.0]",
        )
        .replace(
            "palm_rpy_deg = [180.0, 0.0, 0.0]",
            "palm_rpy_deg = [0.0, 0.0, 0.0]",
        )
    });
    let rotation = glam::DQuat::from_axis_angle(v(axis).normalize(), angle_deg.to_radians());
    let (z, y, x) = rotation.to_euler(glam::EulerRot::ZYX);
    task.operation.rotation_xyz_rad = [x, y, z];
    plan(&task, &HAND).unwrap_or_else(|e| panic!("{angle_deg} deg about {axis:?}: {e}"))
}

fn lifted(plan: &Plan, finger: &str) -> bool {
    plan.phases
        .iter()
        .any(|p| p.kind == PhaseKind::Replace && p.finger.as_deref() == Some(finger))
}

fn replanning_notes(plan: &Plan) -> &[String] {
    &plan
        .checks
        .as_ref()
        .expect("planned with the check")
        .replanning
}

/// A finger that cannot be lifted (the BH-4's thumb: the three fingers facing it cannot balance
/// the grip alone) must roll through the whole turn. Half a turn about the palm's x axis: the
/// thumb touches near the axis, rolls through (the reach searched past 180 deg) and is never
/// lifted, while index and ring are re-placed. 90 deg about an axis whose end the synthesised
/// thumb contact is far from: the planner moves the thumb towards the axis first (then the
/// ring, which the gait could not lift either) and says so; it becomes one stroke. Both clean,
/// without slip, the ball turned by the operation.
#[test]
fn a_finger_that_cannot_lift_rolls_through_near_the_axis() {
    for (axis, angle, gait) in [
        ([1.0, 0.0, 0.0], 180.0, true),
        ([-0.75, 0.44, -0.49], 90.0, false),
    ] {
        let plan = turned(axis, angle);
        let notes = replanning_notes(&plan);
        assert!(!lifted(&plan, "thumb"), "{axis:?}: {notes:#?}");
        let taken = notes.iter().find(|n| n.contains("taken")).unwrap();
        let moved = &plan.grasp.moved_to_axis;
        for finger in moved {
            assert!(
                taken.contains(&format!("{finger} moved towards the axis")),
                "{taken}"
            );
        }
        if gait {
            assert!(
                lifted(&plan, "index") && lifted(&plan, "ring"),
                "{notes:#?}"
            );
            assert!(
                notes
                    .iter()
                    .any(|n| n.starts_with("thumb rolls over") && n.ends_with("never lifted")),
                "{notes:#?}"
            );
        } else {
            assert_eq!(moved.first().map(String::as_str), Some("thumb"), "{taken}");
            let operates = plan.phases.iter().filter(|p| p.kind == PhaseKind::Operate);
            assert_eq!(operates.count(), 1, "{taken}");
        }
        assert!(plan.checks.as_ref().unwrap().interference.clean);
        let (slip, travel) = operate_slip(&plan);
        assert!(slip < second_order(travel), "{axis:?}: slips {slip} m");
        let end =
            crate::hand::pose_from_row_major(&plan.samples.last().unwrap().object_pose).unwrap();
        let want = glam::DQuat::from_axis_angle(v(axis).normalize(), angle.to_radians());
        assert!(end.rotation.angle_between(want) < 1e-9);
    }
}

/// The half turn about the palm normal (`tasks/ball-turn.toml`'s) leaves the ball free to turn
/// between two fingers during three of its re-placements: the plan records each, inside its
/// phase, and the records survive the plan file (JSON round trip). The demo's plan has none.
#[test]
fn a_plan_records_where_the_ball_is_not_held_still() {
    let plan = turned([0.0, 0.0, 1.0], 180.0);
    assert!(!plan.unsettled.is_empty(), "{:?}", plan.phases);
    for u in &plan.unsettled {
        let phase = plan.phases.iter().find(|p| p.name == u.phase).unwrap();
        assert_eq!(phase.kind, PhaseKind::Replace, "{u:?}");
        assert!(
            u.t >= phase.start_s - 1e-9 && u.t <= phase.end_s + 1e-9,
            "{u:?}"
        );
        assert!(u.reason.contains("free to turn"), "{u:?}");
    }
    let back: Plan = serde_json::from_str(&serde_json::to_string(&plan).unwrap()).unwrap();
    assert_eq!(back.unsettled, plan.unsettled);
    assert!(ball_plan().unsettled.is_empty());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Any compound motion the planner accepts rolls without slip and keeps every tip on the ball.
    #[test]
    fn rolling_holds_for_arbitrary_operations(
        turn in prop::array::uniform3(-12.0f64..12.0),
        shift in prop::array::uniform3(-0.004f64..0.004),
    ) {
        let task = task_with(|t| {
            t.replace("translation_m = [0.0, 0.0, 0.005]", &format!("translation_m = {shift:?}"))
                .replace("rotation_xyz_deg = [0.0, 0.0, 10.0]", &format!("rotation_xyz_deg = {turn:?}"))
        });
        let Ok(plan) = plan_with(&task, &HAND, &PlanOptions { check: None, ..Default::default() }) else {
            return Ok(());
        };
        let (slip, travel) = operate_slip(&plan);
        prop_assert!(slip <= second_order(travel) + 1e-12, "slip {slip} per step {travel}");
        let Object::Sphere { radius_m, .. } = plan.object else {
        panic!("a ball")
    };
        // Every stroke (a turn beyond one grasp's reach is a gait of several).
        let strokes: Vec<&Phase> = plan.phases.iter().filter(|p| p.kind == PhaseKind::Operate).collect();
        prop_assert!(!strokes.is_empty());
        let in_strokes = plan.samples.iter().filter(|s| {
            strokes.iter().any(|p| s.t >= p.start_s - 1e-12 && s.t <= p.end_s + 1e-12)
        });
        for s in in_strokes {
            let centre = DMat4::from_cols_array_2d(&s.object_pose).transpose().w_axis.truncate();
            for (i, f) in s.fingers.iter().enumerate() {
                let r = radius_m + plan.hand.fingers[i].tip_radius_m;
                prop_assert!(((v(f.tip_m) - centre).length() - r).abs() < 1e-9);
                let fk = (HAND.tip_in_palm(i, &f.joints_rad) - v(f.tip_m)).length();
                prop_assert!(fk < 1e-12, "FK {fk:e} at t = {}", s.t);
            }
        }
    }
}

/// A `handplan.plan/1` file (no phase kinds, holding sets, contact spans or grip schedule) reads
/// back as the same plan the planner makes now: the four-phase schedule is derived as the
/// planner derives it.
#[test]
fn a_version_1_plan_file_reads_as_the_plan_of_today() {
    let plan = ball_plan();
    let mut value = serde_json::to_value(plan).unwrap();
    value["format"] = serde_json::json!("handplan.plan/1");
    let object = value.as_object_mut().unwrap();
    object.remove("contact_spans");
    object.remove("grip");
    for phase in value["phases"].as_array_mut().unwrap() {
        let phase = phase.as_object_mut().unwrap();
        phase.remove("kind");
        phase.remove("holding");
    }
    let (back, _) = Plan::from_json_str(&value.to_string(), "v1.json").unwrap();
    assert_eq!(&back, plan);
    // The schedule: contact from the start of grasp to the end of the release, the grip
    // ramped in over the last fifth of grasp.
    let grasp = plan.span_of(PhaseKind::Grasp).unwrap();
    assert_eq!(back.contact_spans[0][0][0], grasp.0);
    let w = back.grip.weights_at(grasp.1 - 0.1 * (grasp.1 - grasp.0), 4);
    assert!(w.iter().all(|x| (x - 0.5).abs() < 1e-9), "{w:?}");
}

/// A cylinder or a box is moved by translations; a rotation is refused with the reason, before
/// any grasp is tried.
#[test]
fn a_box_plans_its_translation_and_refuses_a_rotation() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tasks/box.toml");
    let task = Task::from_toml_str(&std::fs::read_to_string(path).unwrap(), path).unwrap();
    let planned = plan(&task, &HAND).unwrap();
    assert_eq!(planned.grasp.name, "thumb-3 finger");
    assert_eq!(planned.operation.contact, ContactModel::Rolling);
    // Every holding tip stays on the box's surface (one tip radius off it) through operate.
    let (start, end) = planned.manipulation_span().unwrap();
    for s in planned
        .samples
        .iter()
        .filter(|s| s.t >= start && s.t <= end)
    {
        let pose = crate::hand::pose_from_row_major(&s.object_pose).unwrap();
        for (i, f) in s.fingers.iter().enumerate() {
            let r = HAND.fingers[i].finger.geometry().tip_radius_m;
            let gap = planned
                .object
                .surface_distance(&pose, DVec3::from_array(f.tip_m))
                - r;
            assert!(gap.abs() < 1e-6, "t = {}: finger {i} off by {gap}", s.t);
        }
    }
    let mut turned = task.clone();
    turned.operation.rotation_xyz_rad = [0.0, 0.0, 0.1];
    let (phase, reason) = infeasible_phase(&turned);
    assert_eq!(phase, "operation");
    assert!(reason.contains("translations only"), "{reason}");
}
