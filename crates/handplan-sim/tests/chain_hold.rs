//! Rapier holds the balls the chain planner grasps with real hands (issue 13): the Allegro
//! (Wonik's URDF, its real thumb), the Shadow (the Menagerie's MJCF) and the LEAP, palm up,
//! down and sideways; a plan whose fingers stay open drops the ball.

#[path = "../../handplan/tests/common/chain_hands.rs"]
mod chain_hands;
#[path = "../../handplan/tests/common/real_hands.rs"]
mod real_hands;

use chain_hands::{chain_hand, left_open, planned_clean, turned_clean};
use handplan::plan::chain::{ChainBall, ChainPlan};
use handplan::tree::chain_hand::ChainHand;
use handplan_sim::chain::{simulate_chain, ChainSimOptions, PalmFacing};

fn hand(file: &str) -> ChainHand {
    chain_hand(file)
}

fn plan(hand: &ChainHand, center_m: [f64; 3]) -> ChainPlan {
    let ball = ChainBall {
        center_m,
        radius_m: 0.03,
        mass_kg: 0.1,
        friction: 1.0,
    };
    planned_clean(hand, ball)
}

fn held_every_way(hand: &ChainHand, plan: &ChainPlan) {
    for palm in [PalmFacing::Up, PalmFacing::Down, PalmFacing::Sideways] {
        let options = ChainSimOptions {
            palm,
            ..Default::default()
        };
        let report = simulate_chain(plan, hand, &options).unwrap();
        assert!(report.held, "palm {palm:?}: {report:?}");
        assert!(report.max_offset_mm < 1.0, "palm {palm:?}: {report:?}");
        // The simulated fingertips are where the plan puts them, less the servos' give.
        assert!(report.tip_error_mm < 3.0, "palm {palm:?}: {report:?}");
    }
}

#[test]
fn rapier_holds_the_allegros_ball_whichever_way_the_palm_faces() {
    let hand = hand("allegro_hand/allegro.toml");
    let plan = plan(&hand, [0.05, 0.01, 0.045]);
    held_every_way(&hand, &plan);
    let options = ChainSimOptions {
        palm: PalmFacing::Down,
        ..Default::default()
    };
    let open = simulate_chain(&left_open(&plan), &hand, &options).unwrap();
    assert!(!open.held, "{open:?}");
}

/// The Allegro turns the held ball 20 deg about [0.086, -0.982, 0.167] (palm frame; the grasp
/// reaches 22 deg about it), its fingertips rolling: rapier
/// holds it palm up, down and sideways and it ends within 1 deg of the turned orientation. The
/// negative control: the same motion said to turn it twice as far is not where it ends.
#[test]
fn rapier_turns_the_allegros_ball_as_planned_whichever_way_the_palm_faces() {
    use handplan::plan::chain::ChainTurn;
    let hand = hand("allegro_hand/allegro.toml");
    let ball = ChainBall {
        center_m: [0.05, 0.01, 0.045],
        radius_m: 0.03,
        mass_kg: 0.1,
        friction: 1.0,
    };
    let axis = handplan::glam::DVec3::new(0.086, -0.982, 0.167)
        .normalize()
        .to_array();
    let plan = turned_clean(&hand, ball, axis, 20.0);
    let turn = plan.turn.unwrap();
    held_every_way(&hand, &plan);
    for palm in [PalmFacing::Up, PalmFacing::Down, PalmFacing::Sideways] {
        let options = ChainSimOptions {
            palm,
            ..Default::default()
        };
        let report = simulate_chain(&plan, &hand, &options).unwrap();
        let error = report.turn_error_deg.unwrap();
        assert!(error <= 1.0, "palm {palm:?}: {report:?}");
        assert!(report.turn_deg > 19.0, "palm {palm:?}: {report:?}");
    }
    let mut claimed = plan.clone();
    claimed.turn = Some(ChainTurn {
        angle_rad: 2.0 * turn.angle_rad,
        ..turn
    });
    let report = simulate_chain(&claimed, &hand, &ChainSimOptions::default()).unwrap();
    assert!(
        !report.held && report.why.contains("turned orientation"),
        "{report:?}"
    );
    assert!(report.turn_error_deg.unwrap() > 10.0, "{report:?}");
}

#[test]
fn rapier_holds_the_shadows_ball_whichever_way_the_palm_faces() {
    let hand = hand("shadow_hand/shadow.toml");
    let plan = plan(&hand, [0.01, -0.05, 0.1]);
    held_every_way(&hand, &plan);
}

#[test]
fn rapier_holds_the_leaps_ball_whichever_way_the_palm_faces() {
    let hand = hand("leap_hand/leap.toml");
    let plan = plan(&hand, [-0.04, -0.035, -0.08]);
    held_every_way(&hand, &plan);
}

#[test]
fn bad_options_are_refused_naming_them() {
    let allegro = hand("allegro_hand/allegro.toml");
    let plan = plan(&allegro, [0.05, 0.01, 0.045]);
    for (options, field) in [
        (
            ChainSimOptions {
                dt_s: 0.0,
                ..Default::default()
            },
            "dt_s",
        ),
        (
            ChainSimOptions {
                kp_nm_per_rad: f64::NAN,
                ..Default::default()
            },
            "kp_nm_per_rad",
        ),
        (
            ChainSimOptions {
                grip_n: -1.0,
                ..Default::default()
            },
            "grip_n",
        ),
    ] {
        let err = simulate_chain(&plan, &allegro, &options).unwrap_err();
        assert!(err.to_string().contains(field), "{err}");
    }
}

#[test]
fn a_plan_of_another_hand_is_refused() {
    let allegro = hand("allegro_hand/allegro.toml");
    let shadow = hand("shadow_hand/shadow.toml");
    let plan = plan(&allegro, [0.05, 0.01, 0.045]);
    let err = simulate_chain(&plan, &shadow, &ChainSimOptions::default()).unwrap_err();
    assert!(err.to_string().contains("allegro-right"), "{err}");
}
