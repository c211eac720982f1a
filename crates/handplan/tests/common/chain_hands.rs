//! The real hands of `examples/hands` as chain hands, from their MJCF hand files, their plans
//! of a ball asserted clean, and the plan of a grasp with its fingers left open (the physics tests' negative control). Shared by the
//! tests of `handplan` and `handplan-sim`.

use handplan::grasp::surface::BallGraspOptions;
use handplan::plan::chain::{ChainBall, ChainPlan};
use handplan::planner::chain::{plan_chain_grasp, ChainTiming};
use handplan::tree::chain_hand::ChainHand;
use handplan::tree::sidecar::parse_mjcf_hand;

use super::real_hands::real_hand;

/// The chain hand of the MJCF hand file `relative` (in `examples/hands`), as the CLI loads it.
pub fn chain_hand(relative: &str) -> ChainHand {
    let file = real_hand(relative);
    let spec = parse_mjcf_hand(&std::fs::read_to_string(&file).unwrap(), relative).unwrap();
    let model = file.parent().unwrap().join(&spec.mjcf);
    let xml = std::fs::read_to_string(&model).unwrap();
    let mut tree = if spec.urdf {
        handplan::tree::urdf::from_urdf_str(&xml, &spec.mjcf).unwrap()
    } else {
        handplan::tree::mjcf::from_mjcf_str(&xml, &spec.mjcf).unwrap()
    };
    handplan::tree::mesh::resolve_meshes(&mut tree, model.parent().unwrap(), &spec.mjcf).unwrap();
    let mut hand = ChainHand::new(tree, &spec.name, &spec.palm_body, &spec.fingers).unwrap();
    hand.palm_normal = spec.palm_normal;
    hand
}

/// The plan with every finger left at its pre-grasp from the start of `grasp` on.
pub fn left_open(plan: &ChainPlan) -> ChainPlan {
    let grasp_start = plan
        .phases
        .iter()
        .find(|p| p.name == "grasp")
        .unwrap()
        .start_s;
    let pregrasp = plan
        .samples
        .iter()
        .rfind(|s| s.t < grasp_start)
        .unwrap()
        .clone();
    let mut open = plan.clone();
    for s in open.samples.iter_mut().filter(|s| s.t >= grasp_start) {
        s.q_rad = pregrasp.q_rad.clone();
    }
    open
}

/// The plan of `ball` by `hand` with the default options, asserted clean.
pub fn planned_clean(hand: &ChainHand, ball: ChainBall) -> ChainPlan {
    let plan = plan_chain_grasp(
        hand,
        ball,
        &BallGraspOptions::default(),
        &ChainTiming::default(),
    )
    .unwrap();
    let checks = plan.checks.as_ref().unwrap();
    assert!(checks.clean, "{:?}", checks.interference);
    plan
}

/// The plan of `ball` by `hand` turned `deg` about `axis` (palm frame) over 1 s, the
/// fingertips rolling, with the default options, asserted clean.
pub fn turned_clean(hand: &ChainHand, ball: ChainBall, axis: [f64; 3], deg: f64) -> ChainPlan {
    let turn = handplan::plan::chain::ChainTurn {
        axis,
        angle_rad: deg.to_radians(),
    };
    let plan = handplan::planner::chain::plan_chain_turn(
        hand,
        ball,
        &BallGraspOptions::default(),
        &ChainTiming::default(),
        turn,
        1.0,
    )
    .unwrap();
    let checks = plan.checks.as_ref().unwrap();
    assert!(checks.clean, "{:?}", checks.interference);
    plan
}
