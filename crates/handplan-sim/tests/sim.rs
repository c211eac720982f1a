//! Physics validation of the demo plan and negative controls.
//!
//! Run in release: `cargo test --release` (debug builds of rapier are ~20x slower).

use handplan::motion::ContactModel;
use handplan::object::Object;
use handplan::plan::Plan;
use handplan::planner::plan;
use handplan::{task::Task, Hand};
use handplan_sim::{simulate, SimOptions, SimReport, PALM_DOWN, PALM_SIDEWAYS, PALM_UP};

fn demo() -> (Hand, Plan) {
    let hand = Hand::bh4();
    let plan = plan(&Task::ball(), &hand).expect("the demo plan");
    (hand, plan)
}

fn phase(plan: &Plan, name: &str) -> (f64, f64) {
    let p = plan.phases.iter().find(|p| p.name == name).unwrap();
    (p.start_s, p.end_s)
}

fn until_operate() -> SimOptions {
    SimOptions {
        until_phase: "operate".into(),
        ..Default::default()
    }
}

/// The demo plan, palm down: the ball stays in the hand, every tip stays on it, it ends operate
/// within 3 mm of its planned position, and no finger touches another finger or the palm.
#[test]
fn demo_plan_is_held_without_interference() {
    let (hand, plan) = demo();
    let r = simulate(&plan, &hand, &SimOptions::default()).unwrap();
    println!("{}", r.verdict);
    assert!(r.held, "{}", r.verdict);
    assert!(
        r.final_position_error_mm < 3.0,
        "{}",
        r.final_position_error_mm
    );
    assert!(r.interference.is_empty(), "{:?}", r.interference);
    assert!(r.max_tip_gap_mm < 1.0, "{}", r.max_tip_gap_mm);
    // Every grasping finger carries load in operate, within its friction cone.
    for f in &r.forces[1].fingers {
        assert!(f.normal_n > 0.1 && f.contact_share > 0.9, "{f:?}");
        assert!(f.friction_ratio <= 1.0 + 1e-3, "Coulomb bound: {f:?}");
    }
}

/// A friction grip holds whichever way the palm faces: palm up (gravity pushes the ball into
/// the hand) and palm sideways (gravity along the contact plane) as well as palm down.
#[test]
fn demo_plan_is_held_palm_up_and_sideways() {
    let (hand, plan) = demo();
    for (name, pose) in [("up", PALM_UP), ("sideways", PALM_SIDEWAYS)] {
        let r = simulate(
            &plan,
            &hand,
            &SimOptions {
                world_from_palm: pose,
                ..until_operate()
            },
        )
        .unwrap();
        println!("palm {name}: {}", r.verdict);
        assert!(r.held, "palm {name}: {}", r.verdict);
    }
}

/// The tripod (Cutkosky #14) on three fingers 120 deg apart: every one of them carries its share
/// of the grip, and the ball is held and turned as commanded palm down, up and sideways.
#[test]
fn the_tripod_is_held_whichever_way_the_palm_faces() {
    let hand = Hand::bh4();
    let mut task = Task::ball();
    task.grasp.selection = handplan::task::GraspSelection::Given(
        handplan::taxonomy::find("tripod").expect("the tripod"),
    );
    let plan = plan(&task, &hand).expect("the tripod plan");
    assert_eq!(plan.grasp.fingers, ["thumb", "index", "ring"]);
    for (name, pose) in [
        ("down", SimOptions::default().world_from_palm),
        ("up", PALM_UP),
        ("sideways", PALM_SIDEWAYS),
    ] {
        let r = simulate(
            &plan,
            &hand,
            &SimOptions {
                world_from_palm: pose,
                ..Default::default()
            },
        )
        .unwrap();
        println!("tripod, palm {name}: {}", r.verdict);
        assert!(r.held, "palm {name}: {}", r.verdict);
        let operate = &r.forces[1].fingers;
        for finger in ["thumb", "index", "ring"] {
            let f = operate.iter().find(|f| f.finger == finger).unwrap();
            assert!(f.normal_n > 0.3, "palm {name}: {f:?}");
        }
    }
}

/// The box and the cylinder demos (`tasks/box.toml`, `tasks/cylinder.toml`): lifted and
/// shifted with the semi-balls rolling on their faces, held palm down and up, within 1 mm of the
/// planned pose, every finger pressing, no finger touching another or the palm.
#[test]
fn the_box_and_the_cylinder_are_held_and_moved_as_planned() {
    let hand = Hand::bh4();
    for name in ["box", "cylinder"] {
        let path = format!("{}/../../tasks/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let task = Task::from_toml_str(&std::fs::read_to_string(&path).unwrap(), &path).unwrap();
        let plan = plan(&task, &hand).expect("the plan");
        assert!(!plan.object.is_sphere());
        for (palm, pose) in [
            ("down", SimOptions::for_plan(&plan).world_from_palm),
            ("up", PALM_UP),
        ] {
            let r = simulate(
                &plan,
                &hand,
                &SimOptions {
                    world_from_palm: pose,
                    ..SimOptions::for_plan(&plan)
                },
            )
            .unwrap();
            println!("{name}, palm {palm}: {}", r.verdict);
            assert!(r.held, "{name}, palm {palm}: {}", r.verdict);
            assert!(r.final_position_error_mm < 1.0, "{name}: {}", r.verdict);
            assert!(r.interference.is_empty(), "{name}: {:?}", r.interference);
            for f in &r.forces[1].fingers {
                assert!(f.normal_n > 0.2, "{name}, palm {palm}: {f:?}");
            }
        }
    }
}

/// Rolling contact (the default) turns the ball by the commanded angle; the paper's rigidly
/// carried contacts (eq. 11) make the round tips roll the ball further, and miss the pose.
#[test]
fn rolling_contacts_turn_the_ball_as_commanded_and_fixed_ones_do_not() {
    let (hand, plan) = demo();
    let r = simulate(&plan, &hand, &until_operate()).unwrap();
    let rotation = r.rotation.unwrap();
    println!("rolling: {rotation:?}");
    assert!(rotation.gap_deg.abs() < 0.5, "{rotation:?}");

    let mut task = Task::ball();
    task.contact = ContactModel::Fixed;
    let fixed = handplan::planner::plan(&task, &hand).unwrap();
    let r = simulate(&fixed, &hand, &until_operate()).unwrap();
    let rotation = r.rotation.unwrap();
    println!("fixed: {rotation:?}; {}", r.verdict);
    assert!(rotation.gap_deg.abs() > 2.0, "{rotation:?}");
    // Held means done: the ball is still in the hand, but the operation was not done.
    assert!(!r.held, "{}", r.verdict);
    assert!(
        r.held_failures
            .iter()
            .any(|f| f.contains("planned orientation")),
        "{:?}",
        r.held_failures
    );
}

/// Negative control: fingers that stop at the pre-grasp (no closing): the ball falls when the
/// support goes.
#[test]
fn fingers_stopping_short_drop_the_ball() {
    let (hand, mut plan) = demo();
    let (grasp_start, _) = phase(&plan, "grasp");
    let pregrasp = plan
        .samples
        .iter()
        .rev()
        .find(|s| s.t <= grasp_start + 1e-9)
        .unwrap()
        .fingers
        .clone();
    for s in plan.samples.iter_mut().filter(|s| s.t > grasp_start) {
        for (f, p) in s.fingers.iter_mut().zip(&pregrasp) {
            f.joints_rad = p.joints_rad;
            f.tip_m = p.tip_m;
        }
    }
    let r = simulate(&plan, &hand, &until_operate()).unwrap();
    println!("{}", r.verdict);
    assert!(!r.held);
    assert!(
        r.held_failures.iter().any(|f| f.contains("fell")),
        "{:?}",
        r.held_failures
    );
}

/// Negative control: friction 0.05 (the grip's 4 x 1 N can carry 0.2 N of the 0.98 N weight):
/// the ball slides out of the fingers.
#[test]
fn low_friction_drops_the_ball() {
    let (hand, plan) = demo();
    let r = simulate(
        &plan,
        &hand,
        &SimOptions {
            ball_friction: 0.05,
            ..until_operate()
        },
    )
    .unwrap();
    println!("{}", r.verdict);
    assert!(!r.held);
    assert!(
        r.held_failures.iter().any(|f| f.contains("fell")),
        "{:?}",
        r.held_failures
    );
}

/// Negative control: no grip force (position servos only, their targets exactly on the ball's
/// surface): nothing presses, the ball slides out.
#[test]
fn no_grip_force_drops_the_ball() {
    let (hand, plan) = demo();
    let r = simulate(
        &plan,
        &hand,
        &SimOptions {
            grip_force_n: 0.0,
            ..until_operate()
        },
    )
    .unwrap();
    println!("{}", r.verdict);
    assert!(!r.held);
}

/// Negative control: no ball, and the fingers driven on through the contact posture to the
/// ball's centre: they collide with each other, and that is reported as interference.
#[test]
fn fingers_closing_on_each_other_are_reported() {
    // Nearer the palm, where every finger reaches the ball's centre.
    let hand = Hand::bh4();
    let mut task = Task::ball();
    task.object = Object::Sphere {
        radius_m: 0.035,
        center_m: [0.0, 0.0, 0.075],
    };
    let mut plan = handplan::planner::plan(&task, &hand).unwrap();
    let (grasp_start, grasp_end) = phase(&plan, "grasp");
    let centre = plan.object.center();
    let mut reference: Vec<[f64; 4]> = Vec::new();
    for s in plan.samples.iter_mut() {
        if s.t <= grasp_start {
            reference = s.fingers.iter().map(|f| f.joints_rad).collect();
            continue;
        }
        let w = ((s.t - grasp_start) / (grasp_end - grasp_start)).min(1.0);
        for (i, f) in s.fingers.iter_mut().enumerate() {
            let Some(contact) = plan.contacts_m[i] else {
                continue;
            };
            let contact = handplan::glam::DVec3::from_array(contact);
            let r_tip = hand.fingers[i].finger.geometry().tip_radius_m;
            // Past the contact, to half a tip radius from the centre.
            let deep = centre + (contact - centre).normalize() * (0.5 * r_tip);
            let pregrasp = handplan::glam::DVec3::from_array(plan.pregrasp_m[i].unwrap());
            let target = pregrasp.lerp(deep, w);
            let sol = hand
                .inverse_in_palm(i, target, Some(&reference[i]))
                .expect("reachable");
            f.joints_rad = sol[0].joints;
            reference[i] = sol[0].joints;
        }
    }
    let r = simulate(
        &plan,
        &hand,
        &SimOptions {
            with_ball: false,
            ..until_operate()
        },
    )
    .unwrap();
    println!("{}", r.verdict);
    for i in &r.interference {
        println!("{i:?}");
    }
    assert!(!r.held);
    assert!(r.interference.iter().any(|i| i.kind == "finger-finger"));
    // Neighbouring tips meet, with real penetration.
    assert!(r.interference.iter().any(|i| i.pair
        == ["index/tip".to_string(), "middle/tip".to_string()]
        && i.max_depth_mm > 0.5));
}

fn strip_wall(mut r: SimReport) -> SimReport {
    r.wall_time_s = 0.0;
    r
}

/// The same plan twice gives the same report (every number equal).
#[test]
fn simulation_is_deterministic() {
    let (hand, plan) = demo();
    let o = until_operate();
    let a = strip_wall(simulate(&plan, &hand, &o).unwrap());
    let b = strip_wall(simulate(&plan, &hand, &o).unwrap());
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
}

/// The demo ball turned `deg` about `axis`, palm up, planned with `lift_test` before every lift.
fn turn(axis: [f64; 3], deg: f64, lift_test: handplan::planner::LiftTest) -> (Hand, Plan) {
    use handplan::glam::{DQuat, DVec3, EulerRot};
    let hand = Hand::bh4();
    let mut task = Task::ball();
    task.operation.translation_m = [0.0; 3];
    let rotation = DQuat::from_axis_angle(DVec3::from_array(axis).normalize(), deg.to_radians());
    let (z, y, x) = rotation.to_euler(EulerRot::ZYX);
    task.operation.rotation_xyz_rad = [x, y, z];
    task.physics.world_from_palm = PALM_UP;
    let options = handplan::planner::PlanOptions {
        lift_test,
        ..Default::default()
    };
    let plan = handplan::planner::plan_with(&task, &hand, &options).expect("plans");
    (hand, plan)
}

fn replacements(plan: &Plan) -> usize {
    plan.phases
        .iter()
        .filter(|p| p.kind == handplan::plan::PhaseKind::Replace)
        .count()
}

/// 90 deg about the palm normal is beyond the synthesised grasp's 54.5 deg, but within its reach
/// both ways: one stroke from the grasp rolled back 45 deg, held, on the commanded pose.
#[test]
fn a_90_deg_turn_is_one_stroke_from_a_rolled_back_grasp() {
    let (hand, plan) = turn([0.0, 0.0, 1.0], 90.0, Default::default());
    assert_eq!(replacements(&plan), 0);
    let back = plan.grasp.rolled_back_deg.expect("rolled back");
    assert!((back - 45.0).abs() < 1.0, "{back}");
    let r = simulate(&plan, &hand, &SimOptions::for_plan(&plan)).unwrap();
    println!("{}", r.verdict);
    assert!(r.held, "{}", r.verdict);
    assert!(r.final_position_error_mm <= 1.0 && r.final_rotation_error_deg <= 1.0);
}

/// A gait (strokes and re-placements) is held throughout and ends within 1 mm and 1 deg of the
/// commanded pose.
#[test]
fn a_gait_is_held_and_ends_on_the_commanded_pose() {
    let (hand, plan) = turn(GAIT_AXIS, GAIT_DEG, Default::default());
    assert!(replacements(&plan) >= 1, "a gait");
    let r = simulate(&plan, &hand, &SimOptions::for_plan(&plan)).unwrap();
    println!("{}", r.verdict);
    assert!(r.held, "{}", r.verdict);
    assert!(r.final_position_error_mm <= 1.0 && r.final_rotation_error_deg <= 1.0);
}

/// 90 deg about the palm's x axis (horizontal, palm up; `tasks/ball-turn-90-x.toml`): a gait
/// whose re-placed finger swings around the ball, held and on the commanded pose.
#[test]
fn a_90_deg_turn_about_a_horizontal_axis_is_held() {
    let (hand, plan) = turn([1.0, 0.0, 0.0], 90.0, Default::default());
    assert!(replacements(&plan) >= 1, "a gait");
    let r = simulate(&plan, &hand, &SimOptions::for_plan(&plan)).unwrap();
    println!("{}", r.verdict);
    assert!(r.held, "{}", r.verdict);
    assert!(r.final_position_error_mm <= 1.0 && r.final_rotation_error_deg <= 1.0);
}

/// The half turn about the palm normal (`tasks/ball-turn.toml`): open loop the re-placements'
/// drift leaves the ball several degrees off; with ball-pose feedback (every stroke rolled from
/// the measured ball) it ends within 1 mm and 1 deg of the commanded pose, never dropped.
#[test]
fn pose_feedback_brings_the_half_turn_onto_the_commanded_pose() {
    let (hand, plan) = turn([0.0, 0.0, 1.0], 180.0, Default::default());
    assert!(replacements(&plan) >= 2, "a gait");
    let open_loop = simulate(&plan, &hand, &SimOptions::for_plan(&plan)).unwrap();
    println!("open loop: {}", open_loop.verdict);
    assert!(open_loop.final_rotation_error_deg > 2.0);
    let options = SimOptions {
        pose_feedback: true,
        ..SimOptions::for_plan(&plan)
    };
    let r = simulate(&plan, &hand, &options).unwrap();
    println!("feedback: {}", r.verdict);
    assert_eq!(r.feedback_strokes, 2);
    assert!(r.held, "{}", r.verdict);
    assert!(r.final_position_error_mm <= 1.0 && r.final_rotation_error_deg <= 1.0);
}

/// The gait case: 90 deg about an axis 32 deg from the palm normal.
const GAIT_AXIS: [f64; 3] = [0.50, -0.14, 0.85];
const GAIT_DEG: f64 = 90.0;

/// The negative control: a turn the planner refuses because no order of re-placements keeps the
/// ball held (the thumb cannot lift: the three fingers facing it cannot balance their grip
/// alone); without the holding test before each lift it plans, and physics drops the ball.
#[test]
fn lifting_without_the_holding_test_drops_the_ball() {
    use handplan::glam::{DQuat, DVec3, EulerRot};
    let axis = [-0.26, 0.90, -0.36];
    let mut task = Task::ball();
    task.operation.translation_m = [0.0; 3];
    let rotation = DQuat::from_axis_angle(DVec3::from_array(axis).normalize(), 90f64.to_radians());
    let (z, y, x) = rotation.to_euler(EulerRot::ZYX);
    task.operation.rotation_xyz_rad = [x, y, z];
    task.physics.world_from_palm = PALM_UP;
    let refused = plan(&task, &Hand::bh4()).expect_err("the holding test refuses it");
    assert!(
        refused.to_string().contains("keeps the ball held"),
        "{refused}"
    );

    let (hand, unchecked) = turn(axis, 90.0, handplan::planner::LiftTest::Unchecked);
    assert!(replacements(&unchecked) >= 1);
    let r = simulate(&unchecked, &hand, &SimOptions::for_plan(&unchecked)).unwrap();
    println!("{}", r.verdict);
    assert!(!r.held, "{}", r.verdict);
}

/// Palm down, the ball hangs from the fingers: the planner knows before physics where it will
/// not stay. 45 deg about [0.68, -0.73, -0.07] is a gait whose re-placements leave two fingers
/// pinching the ball (the third slides or lets go): the plan says where it is not held still,
/// and rapier drops it. 45 deg about [-0.75, 0.44, -0.49] is one stroke on four fingers: no
/// warning, and rapier holds it.
#[test]
fn the_planner_warns_before_physics_drops_the_ball_palm_down() {
    use handplan::glam::{DQuat, DVec3, EulerRot};
    let hand = Hand::bh4();
    for (axis, warned) in [([0.68, -0.73, -0.07], true), ([-0.75, 0.44, -0.49], false)] {
        let mut task = Task::ball();
        task.operation.translation_m = [0.0; 3];
        let rotation =
            DQuat::from_axis_angle(DVec3::from_array(axis).normalize(), 45f64.to_radians());
        let (z, y, x) = rotation.to_euler(EulerRot::ZYX);
        task.operation.rotation_xyz_rad = [x, y, z];
        task.physics.world_from_palm = PALM_DOWN;
        let plan = handplan::planner::plan(&task, &hand).expect("plans");
        assert_eq!(
            !plan.unsettled.is_empty(),
            warned,
            "{axis:?}: {:?}",
            plan.unsettled
        );
        let r = simulate(&plan, &hand, &SimOptions::for_plan(&plan)).unwrap();
        println!("{axis:?}: {}", r.verdict);
        if warned {
            assert!(replacements(&plan) >= 1);
            assert!(!r.held && r.verdict.contains("fell"), "{}", r.verdict);
            // The warning comes before the fall.
            let fell_at: f64 = r
                .verdict
                .split("planned position at t = ")
                .nth(1)
                .and_then(|rest| rest.split(' ').next())
                .and_then(|t| t.parse().ok())
                .expect("the fall's time");
            assert!(
                plan.unsettled[0].t <= fell_at,
                "{:?} {fell_at}",
                plan.unsettled
            );
        } else {
            assert!(r.held, "{}", r.verdict);
        }
    }
}

/// Palm down, the gait the planner warns of and open loop rapier drops (above) is held when the
/// grip follows the measured contact forces: open loop, a finger whose contact drifts a few
/// tenths of a millimetre away stops pressing (its servo's stiffness takes the grip away), and
/// the two left pinch the ball until it rolls out between them. Ball-pose feedback alone does
/// not hold it; with grip force feedback too it ends within 1 mm and 1 deg.
#[test]
fn grip_force_feedback_holds_palm_down_what_open_loop_drops() {
    use handplan::glam::{DQuat, DVec3, EulerRot};
    let hand = Hand::bh4();
    let mut task = Task::ball();
    task.operation.translation_m = [0.0; 3];
    let axis = DVec3::new(0.68, -0.73, -0.07).normalize();
    let (z, y, x) = DQuat::from_axis_angle(axis, 45f64.to_radians()).to_euler(EulerRot::ZYX);
    task.operation.rotation_xyz_rad = [x, y, z];
    task.physics.world_from_palm = PALM_DOWN;
    let plan = handplan::planner::plan(&task, &hand).expect("plans");
    assert!(replacements(&plan) >= 1 && !plan.unsettled.is_empty());
    let run = |pose_feedback: bool, grip_feedback: bool| {
        let options = SimOptions {
            pose_feedback,
            grip_feedback,
            ..SimOptions::for_plan(&plan)
        };
        let r = simulate(&plan, &hand, &options).unwrap();
        println!("pose {pose_feedback}, grip {grip_feedback}: {}", r.verdict);
        r
    };
    assert!(!run(false, false).held);
    assert!(!run(true, false).held);
    let r = run(true, true);
    assert!(r.held, "{}", r.verdict);
    assert!(r.final_position_error_mm <= 1.0 && r.final_rotation_error_deg <= 1.0);
}

/// The BH-4 with `shapes` on its index finger's links.
fn index_with_shapes(shapes: Vec<handplan::hand::LinkShape>) -> Hand {
    let mut model = Hand::bh4().to_model();
    model.fingers[1].link_shapes = shapes;
    Hand::from_model(&model, "with shapes").unwrap()
}

/// A shape in link `link` of the index, at `link_from_shape`.
fn index_shape(
    link: usize,
    shape: handplan::hand::ShapeModel,
    link_from_shape: handplan::glamx::DPose3,
) -> handplan::hand::LinkShape {
    handplan::hand::LinkShape {
        link,
        shape,
        link_from_shape: handplan::hand::pose_to_row_major(&link_from_shape),
    }
}

/// rapier puts the model's shapes where the check does: the index's own capsules given as
/// shapes simulate the demo as its capsules do, and a plate on its distal link, reaching into
/// the ball the semi-ball holds (the check finds it there), pushes the ball off its plan.
#[test]
fn model_shapes_are_the_fingers_colliders_in_physics() {
    use handplan::glam::{DQuat, DVec3};
    use handplan::glamx::DPose3;
    use handplan::hand::ShapeModel;
    let (hand, plan) = demo();
    let options = SimOptions {
        until_phase: "operate".into(),
        ..SimOptions::for_plan(&plan)
    };
    let reference = simulate(&plan, &hand, &options).unwrap();
    let g = hand.fingers[1].finger.geometry();
    let capsules: Vec<_> = (0..3)
        .map(|k| {
            let length = g.link_lengths_m[k];
            index_shape(
                k + 2,
                ShapeModel::Capsule {
                    radius_m: g.link_radii_m[k],
                    half_length_m: length / 2.0,
                },
                DPose3::from_parts(
                    DVec3::new(length / 2.0, 0.0, 0.0),
                    DQuat::from_rotation_y(std::f64::consts::FRAC_PI_2),
                ),
            )
        })
        .collect();
    let same = simulate(&plan, &index_with_shapes(capsules), &options).unwrap();
    println!(
        "capsules: {}\nas shapes: {}",
        reference.verdict, same.verdict
    );
    assert!(same.held);
    assert!((same.max_position_error_mm - reference.max_position_error_mm).abs() < 0.02);
    let a4 = g.link_lengths_m[2];
    let plate = index_shape(
        4,
        ShapeModel::Box {
            half_extents_m: [a4 / 2.0, 0.004, 0.02],
        },
        DPose3::from_translation(DVec3::new(a4 / 2.0, 0.0, 0.0)),
    );
    let pushed = simulate(&plan, &index_with_shapes(vec![plate]), &options).unwrap();
    println!("plate: {}", pushed.verdict);
    assert!(
        pushed.max_position_error_mm > reference.max_position_error_mm + 1.0,
        "{}",
        pushed.verdict
    );
}
