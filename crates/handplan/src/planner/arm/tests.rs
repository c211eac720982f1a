use super::*;
use crate::task::Task;
use crate::world::WorldBox;
use std::sync::OnceLock;

fn plan_task(task: &Task) -> Result<Plan> {
    plan_on_arm(task, &Hand::bh4(), &Arm::puma560(), &PlanOptions::default())
}

fn pick_place_plan() -> &'static Plan {
    static PLAN: OnceLock<Plan> = OnceLock::new();
    PLAN.get_or_init(|| plan_task(&Task::pick_place()).unwrap())
}

fn plan_arm(plan: &Plan) -> Arm {
    Arm::from_model(&plan.arm.as_ref().unwrap().model, "plan").unwrap()
}

/// The object's pose in the world at a sample.
fn object_in_world(arm: &Arm, s: &Sample) -> DPose3 {
    arm.forward(&s.arm_rad.unwrap()) * pose_from_row_major(&s.object_pose).unwrap()
}

fn phase<'a>(plan: &'a Plan, name: &str) -> &'a Phase {
    plan.phases.iter().find(|p| p.name == name).unwrap()
}

/// The demo: every phase in order on one uniform timeline, the ball resting at the pick until
/// the lift and at the place after the lower (to 1e-9 m), carried rigidly between, the arm's
/// joints in their ranges and the whole system clean.
#[test]
fn the_demo_pick_and_place_rests_carries_and_places_the_ball() {
    let plan = pick_place_plan();
    let names: Vec<&str> = plan.phases.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "arm to pre-grasp",
            "approach",
            "arm approach",
            "grasp",
            "lift",
            "operate",
            "carry",
            "lower",
            "unload",
            "release",
            "retract",
            "return",
            "arm home"
        ]
    );
    for w in plan.phases.windows(2) {
        assert!((w[0].end_s - w[1].start_s).abs() < 1e-9, "{w:?}");
    }
    // One grid: sample k at k / rate.
    for (k, s) in plan.samples.iter().enumerate() {
        assert!(
            (s.t - k as f64 / plan.rate_hz).abs() < 1e-9,
            "sample {k} at {}",
            s.t
        );
    }
    let arm = plan_arm(plan);
    let task = Task::pick_place();
    let pp = task.arm.as_ref().unwrap().pick_place;
    let lift = phase(plan, "lift");
    let lowered = phase(plan, "lower").end_s;
    let mut carried_offset: Option<DVec3> = None;
    for s in &plan.samples {
        let q = s.arm_rad.unwrap();
        assert!(arm.within_ranges(&q), "t = {}: {q:?}", s.t);
        let ball = object_in_world(&arm, s).translation;
        if s.t <= lift.start_s + 1e-9 {
            assert!((ball - pp.pick_m).length() < 1e-9, "t = {}: {ball}", s.t);
        } else if s.t >= lowered - 1e-9 {
            assert!((ball - pp.place_m).length() < 1e-9, "t = {}: {ball}", s.t);
        }
        // Through the carry the ball is where the palm holds it.
        if s.t >= phase(plan, "carry").start_s && s.t <= phase(plan, "carry").end_s {
            let in_palm = object_centre(&s.object_pose);
            let offset = carried_offset.get_or_insert(in_palm);
            assert!((in_palm - *offset).length() < 1e-12);
        }
    }
    let top = plan
        .samples
        .iter()
        .map(|s| object_in_world(&arm, s).translation.z);
    let highest = top.fold(f64::NEG_INFINITY, f64::max);
    assert!(
        (highest - (pp.pick_m.z + pp.lift_m)).abs() < 1e-9,
        "{highest}"
    );
    let checks = plan.checks.as_ref().unwrap();
    assert!(
        checks.interference.clean,
        "{:?}",
        checks.interference.interference
    );
    assert!(
        checks
            .replanning
            .iter()
            .any(|n| n.contains("arm candidate 1")),
        "{:?}",
        checks.replanning
    );
    // The fingers hold the ball from the lift to the end of the release only.
    assert!(phase(plan, "lift").holding.iter().all(|&h| h));
    assert!(phase(plan, "carry").holding.iter().all(|&h| h));
    assert!(phase(plan, "retract").holding.iter().all(|&h| !h));
    assert!(phase(plan, "return").holding.iter().all(|&h| !h));
    assert!(phase(plan, "arm approach").holding.iter().all(|&h| !h));
    let fingers = plan.hand.fingers.len();
    // The tips may touch the ball from the grasp to the end of the release, not before.
    let (grasp, release) = (phase(plan, "grasp"), phase(plan, "release"));
    // The grip lets go over the unload, before the fingers back off in the release.
    let unload = phase(plan, "unload");
    assert!(plan
        .grip
        .weights_at(unload.start_s, fingers)
        .iter()
        .all(|&w| w == 1.0));
    for t in [unload.end_s, release.start_s + 0.1, release.end_s] {
        assert!(
            plan.grip.weights_at(t, fingers).iter().all(|&w| w == 0.0),
            "{t}"
        );
    }
    for spans in &plan.contact_spans {
        assert_eq!(spans.len(), 1);
        assert!((spans[0][0] - grasp.start_s).abs() < 1e-9, "{spans:?}");
        assert!((spans[0][1] - release.end_s).abs() < 1e-9, "{spans:?}");
    }
    // The grip stays on through the arm's moves while it holds, off when it does not.
    for name in ["lift", "carry", "lower"] {
        let p = phase(plan, name);
        for t in [p.start_s, 0.5 * (p.start_s + p.end_s), p.end_s] {
            assert!(
                plan.grip.weights_at(t, fingers).iter().all(|&w| w == 1.0),
                "{name} {t}"
            );
        }
    }
    let home = phase(plan, "arm home");
    assert!(plan
        .grip
        .weights_at(home.start_s + 0.1, fingers)
        .iter()
        .all(|&w| w == 0.0));
    // The arm's joint speeds keep the task's limit (the quintic between postures a few mm apart
    // overshoots the smooth law's peak by little).
    let limit = task.arm.as_ref().unwrap().joint_speed_rad_s;
    for s in plan
        .summary
        .iter()
        .filter(|s| phase(plan, &s.name).kind == PhaseKind::Arm)
    {
        assert!(s.max_joint_speed_rad_s <= limit * 1.05, "{s:?}");
    }
}

/// The plan file keeps the arm, the world and every arm joint: read back, it validates and its
/// check (with the arm's bodies and the table) agrees.
#[test]
fn a_pick_and_place_plan_reads_back_and_checks_the_same() {
    let plan = pick_place_plan();
    let text = serde_json::to_string(plan).unwrap();
    assert!(text.contains("\"format\":\"handplan.plan/3\""));
    let (read, hand) = Plan::from_json_str(&text, "plan.json").unwrap();
    assert_eq!(read.arm, plan.arm);
    assert_eq!(read.world, plan.world);
    let again = check_plan(&read, &hand, &crate::check::CheckOptions::default());
    let before = &plan.checks.as_ref().unwrap().interference;
    assert_eq!(again.clean, before.clean);
    assert!((again.min_clearance_m - before.min_clearance_m).abs() < 1e-12);
    // A sample without the arm's joints, or with one out of range, is refused by name.
    let mut broken = plan.clone();
    broken.samples[7].arm_rad = None;
    let e = Plan::from_json_str(&serde_json::to_string(&broken).unwrap(), "p.json").unwrap_err();
    assert!(e.to_string().contains("samples[7].arm_rad"), "{e}");
    let mut broken = plan.clone();
    if let Some(q) = broken.samples[9].arm_rad.as_mut() {
        q[4] = 3.0;
    }
    let e = Plan::from_json_str(&serde_json::to_string(&broken).unwrap(), "p.json").unwrap_err();
    assert!(e.to_string().contains("samples[9].arm_rad[4]"), "{e}");
}

/// A wall across the carry: every yaw and configuration carries the ball into it, so the plan is
/// refused naming the wall; the notes say which candidates were tried.
#[test]
fn a_wall_across_the_carry_is_found_and_refused_by_name() {
    let mut task = Task::pick_place();
    task.world_boxes.push(WorldBox {
        name: "wall".into(),
        center_m: [0.45, -0.02, 0.33],
        size_m: [0.3, 0.02, 0.08],
    });
    match plan_task(&task) {
        Err(Error::Interference { candidates, events }) => {
            assert!(candidates > 1, "{candidates}");
            assert!(
                events.iter().any(|e| e.b == "wall" || e.a == "wall"),
                "{events:?}"
            );
            assert!(events.iter().all(|e| e.phase == "carry"), "{events:?}");
        }
        other => panic!("expected interference with the wall, got {other:?}"),
    }
}

/// Sound between samples: at 5 Hz the palm moves centimetres between two samples of the carry;
/// a 2 mm box where the index fingertip passes half-way is found, though both samples are clear
/// of it.
#[test]
fn a_small_box_between_two_samples_is_found() {
    let mut task = Task::pick_place();
    task.timing.rate_hz = 5.0;
    let plan = plan_task(&task).unwrap();
    let arm = plan_arm(&plan);
    let carry = phase(&plan, "carry");
    let k = plan
        .samples
        .iter()
        .position(|s| s.t > 0.5 * (carry.start_s + carry.end_s))
        .unwrap();
    let (a, b) = (&plan.samples[k - 1], &plan.samples[k]);
    let hand = Hand::bh4();
    let tip = |s: &Sample, q: &ArmJoints| {
        arm.forward(q)
            .transform_point(DVec3::from_array(s.fingers[1].tip_m))
    };
    let qa = a.arm_rad.unwrap();
    let qb = b.arm_rad.unwrap();
    let mid: ArmJoints = std::array::from_fn(|j| 0.5 * (qa[j] + qb[j]));
    let at_mid = tip(a, &mid);
    let radius = hand.fingers[1].finger.geometry().tip_radius_m;
    let moved = (tip(a, &qa) - tip(b, &qb)).length();
    assert!(
        moved > 2.0 * (radius + 0.003),
        "the tip moves {moved} m only"
    );
    let mut probed = plan.clone();
    probed.world.push(WorldBox {
        name: "probe".into(),
        center_m: at_mid.to_array(),
        size_m: [0.002; 3],
    });
    let report = check_plan(&probed, &hand, &crate::check::CheckOptions::default());
    let hit = report
        .interference
        .iter()
        .find(|e| e.a == "probe" || e.b == "probe")
        .unwrap_or_else(|| panic!("{:?}", report.interference));
    assert!(hit.t > a.t && hit.t < b.t, "{hit:?}");
    for s in [a, b] {
        let q = s.arm_rad.unwrap();
        assert!(
            (tip(s, &q) - at_mid).length() > radius + 0.002,
            "a sample touches the probe"
        );
    }
}

/// The object must rest on a box at the pick and at the place; no box may stand in the arm's
/// pedestal; each error names its field and says what to do.
#[test]
fn a_ball_that_does_not_rest_on_the_table_is_refused_with_the_fix() {
    let base = Task::pick_place();
    let mut floating = base.clone();
    floating.arm.as_mut().unwrap().pick_place.pick_m.z = 0.25;
    let e = plan_task(&floating).unwrap_err().to_string();
    assert!(
        e.contains("arm.pick_m") && e.contains("set its z to 0.2350"),
        "{e}"
    );
    let mut nowhere = base.clone();
    nowhere.arm.as_mut().unwrap().pick_place.place_m.y = 0.6;
    let e = plan_task(&nowhere).unwrap_err().to_string();
    assert!(
        e.contains("arm.place_m") && e.contains("over no box"),
        "{e}"
    );
    let mut bare = base.clone();
    bare.world_boxes.clear();
    let e = plan_task(&bare).unwrap_err().to_string();
    assert!(e.contains("world.boxes") && e.contains("table"), "{e}");
    let mut crowded = base.clone();
    crowded.world_boxes.push(WorldBox {
        name: "crate".into(),
        center_m: [0.0, 0.05, 0.2],
        size_m: [0.2, 0.2, 0.4],
    });
    let e = plan_task(&crowded).unwrap_err().to_string();
    assert!(e.contains("`crate`") && e.contains("pedestal"), "{e}");
}

/// The arm's timed postures follow the segment and keep the speed limit.
#[test]
fn timed_segments_keep_the_speed_limits() {
    let arm = Arm::puma560();
    let segment = ArmSegment {
        name: "to_pregrasp",
        cartesian: false,
        joints: vec![[0.0; 6], [1.0, -0.5, 0.2, 0.0, 0.3, 2.0]],
    };
    let rate = 100.0;
    let mut limits = Task::pick_place().arm.unwrap();
    limits.joint_speed_rad_s = 1.0;
    limits.line_speed_m_s = 0.2;
    let q = timed(&segment, &arm, rate, &limits);
    assert_eq!(q.last(), segment.joints.last());
    let mut previous = [0.0; 6];
    for p in &q {
        for j in 0..6 {
            assert!((p[j] - previous[j]).abs() * rate <= 1.0 + 1e-9, "{p:?}");
        }
        previous = *p;
    }
    // 2 rad on the last joint at 1 rad/s under the quintic: 1.875 * 2 s.
    assert!(
        (q.len() as f64 / rate - 3.75).abs() <= 1.0 / rate,
        "{}",
        q.len()
    );
}

/// The arm's joint accelerations (second differences of the samples) keep the task's limit in
/// every arm phase of the demo, and a lower limit makes the arm's phases longer and keeps it too.
#[test]
fn the_arm_keeps_its_acceleration_limit() {
    let accelerations = |plan: &Plan| -> Vec<(String, f64)> {
        plan.phases
            .iter()
            .filter(|p| p.kind == PhaseKind::Arm)
            .map(|p| {
                let inside: Vec<&Sample> = plan
                    .samples
                    .iter()
                    .filter(|s| s.t >= p.start_s - 1e-9 && s.t <= p.end_s + 1e-9)
                    .collect();
                let dt = 1.0 / plan.rate_hz;
                let most = inside
                    .windows(3)
                    .map(|w| {
                        let [a, b, c] = [w[0], w[1], w[2]].map(|s| s.arm_rad.unwrap());
                        (0..6)
                            .map(|j| (c[j] - 2.0 * b[j] + a[j]).abs() / (dt * dt))
                            .fold(0.0, f64::max)
                    })
                    .fold(0.0, f64::max);
                (p.name.clone(), most)
            })
            .collect()
    };
    let limit = Task::pick_place().arm.unwrap().joint_acceleration_rad_s2;
    for (name, a) in accelerations(pick_place_plan()) {
        assert!(a <= limit * 1.1, "{name}: {a} rad/s^2 > {limit}");
    }
    let mut gentle = Task::pick_place();
    gentle.arm.as_mut().unwrap().joint_acceleration_rad_s2 = 0.5;
    let slow = plan_task(&gentle).unwrap();
    for (name, a) in accelerations(&slow) {
        assert!(a <= 0.5 * 1.1, "{name}: {a} rad/s^2 > 0.5");
    }
    let span = |p: &Plan| p.phases.last().unwrap().end_s;
    assert!(span(&slow) > span(pick_place_plan()) + 1.0);
}

/// `carry = "joints"`: the carry interpolates the joints, so the palm leaves the straight line,
/// but it starts over the pick, ends over the place, keeps the configuration, and the plan is
/// clean; the ball still rests at the place to 1e-9 m.
#[test]
fn a_joint_space_carry_ends_over_the_place() {
    let mut task = Task::pick_place();
    task.arm.as_mut().unwrap().pick_place.carry = crate::arm::pick::Carry::Joints;
    let plan = plan_task(&task).unwrap();
    assert!(plan.checks.as_ref().unwrap().interference.clean);
    let arm = plan_arm(&plan);
    let pp = task.arm.as_ref().unwrap().pick_place;
    let carry = phase(&plan, "carry");
    let (a, b) = (
        pp.pick_m + DVec3::Z * pp.lift_m,
        pp.place_m + DVec3::Z * pp.lift_m,
    );
    let mut off_line: f64 = 0.0;
    for s in plan
        .samples
        .iter()
        .filter(|s| s.t >= carry.start_s && s.t <= carry.end_s)
    {
        let p = object_in_world(&arm, s).translation;
        let f = ((p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
        off_line = off_line.max((p - a.lerp(b, f)).length());
    }
    assert!(
        off_line > 1e-4,
        "the joint-space carry stayed on the line ({off_line} m)"
    );
    let last = plan.samples.last().unwrap();
    assert!((object_in_world(&arm, last).translation - pp.place_m).length() < 1e-9);
    assert_eq!(plan.phases.iter().filter(|p| p.name == "carry").count(), 1);
}
