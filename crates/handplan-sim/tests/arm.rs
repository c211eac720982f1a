//! Physics of a hand on an arm: the PUMA560 picks the ball up from the table, the BH-4 turns it,
//! the arm carries it across and puts it down (`tasks/pick-place.toml`), simulated in the palm's
//! frame (the world's boxes moved, gravity less the palm's acceleration).

use handplan::arm::Arm;
use handplan::plan::Plan;
use handplan::planner::{arm::plan_on_arm, PlanOptions};
use handplan::{task::Task, Hand};
use handplan_sim::{simulate, SimOptions, PLACE_TOLERANCE_M};

fn pick_place() -> (Hand, Plan) {
    let hand = Hand::bh4();
    let plan = plan_on_arm(
        &Task::pick_place(),
        &hand,
        &Arm::puma560(),
        &PlanOptions::default(),
    )
    .expect("the pick-and-place plan");
    (hand, plan)
}

/// Held from the grasp through the lift, the turn in the hand, the carry and the lower; the
/// turn done; put down within 2 mm of the place point; no finger on another, the palm or the
/// table.
#[test]
fn the_ball_is_picked_turned_carried_and_put_down() {
    let (hand, plan) = pick_place();
    let r = simulate(&plan, &hand, &SimOptions::for_plan(&plan)).unwrap();
    println!("{}", r.verdict);
    assert!(r.held, "{}", r.verdict);
    let placed = r.placement_error_mm.expect("a placement");
    assert!(placed < PLACE_TOLERANCE_M * 1e3, "{placed} mm");
    let rotation = r.rotation.as_ref().unwrap();
    assert!((rotation.achieved_deg - 15.0).abs() < 1.0, "{rotation:?}");
    assert!(r.interference.is_empty(), "{:?}", r.interference);
    // Carried: the largest error from the planned pose (in the palm) while held stays small.
    assert!(r.max_position_error_mm < 2.0, "{}", r.max_position_error_mm);
}

/// A negative control: without a grip the fingers only touch the ball, the arm lifts off
/// without it, and the placement says so.
#[test]
fn without_a_grip_the_ball_stays_on_the_table() {
    let (hand, mut plan) = pick_place();
    plan.grip.keys.iter_mut().for_each(|k| k.weights.fill(0.0));
    let r = simulate(&plan, &hand, &SimOptions::for_plan(&plan)).unwrap();
    assert!(!r.held, "{}", r.verdict);
    let placed = r.placement_error_mm.expect("a placement");
    // The ball stays near the pick, 0.45 m from the place.
    assert!(placed > 400.0, "{placed} mm");
    assert!(
        r.held_failures.iter().any(|f| f.contains("place point")),
        "{:?}",
        r.held_failures
    );
}
