//! The whole demo plan (the paper's ball task on the BH-4), all four phases, sampled at 1 kHz,
//! without and with the interference check; the turning demos likewise; and real hands' ball
//! grasps planned as chain hands (synthesis over the ball's surface, motion, check): the Allegro
//! on its boxes, the Shadow on its distal meshes' convex hulls.
//!
//! `cargo bench -p handplan --bench plan`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use handplan::planner::{plan, plan_with, PlanOptions};
use handplan::task::Task;
use handplan::Hand;

#[path = "../tests/common/real_hands.rs"]
mod real_hands;
// Shared with the tests, which use the rest of it.
#[allow(dead_code)]
#[path = "../tests/common/chain_hands.rs"]
mod chain_hands;

fn demo_plan(c: &mut Criterion) {
    let hand = Hand::bh4();
    let mut task = Task::ball();
    task.timing.rate_hz = 1000.0;
    let samples = plan(&task, &hand).expect("the demo plans").samples.len();
    println!("demo plan at 1 kHz: {samples} samples");
    // The paper's four sub-processes, sampled and checked against ranges and speed (issue 3's
    // figure), then the same with the interference check of the whole motion (the default).
    let kinematic = PlanOptions {
        check: None,
        ..Default::default()
    };
    c.bench_function("demo_plan_1khz", |b| {
        b.iter(|| black_box(plan_with(black_box(&task), &hand, &kinematic).expect("plans")))
    });
    // The paper's eq. 11 (contacts carried rigidly) instead of rolling, for comparison, on the
    // ball 75 mm over the palm (at the demo's height the first candidate fails in operate there).
    let fixed = Task {
        contact: handplan::motion::ContactModel::Fixed,
        object: handplan::object::Object::Sphere {
            radius_m: 0.035,
            center_m: [0.0, 0.0, 0.075],
        },
        ..task.clone()
    };
    c.bench_function("demo_plan_1khz_fixed_contact", |b| {
        b.iter(|| black_box(plan_with(black_box(&fixed), &hand, &kinematic).expect("plans")))
    });
    c.bench_function("demo_plan_1khz_with_check", |b| {
        b.iter(|| black_box(plan(black_box(&task), &hand).expect("plans")))
    });
}

/// The turning demos (issue 12's figure: a 180 deg gait planned in at most 50 ms, no physics):
/// tasks/ball-turn-90.toml (one stroke from a rolled-back grasp), tasks/ball-turn-90-x.toml (90
/// deg about a horizontal axis, one re-placement) and tasks/ball-turn.toml (half a turn in a
/// gait), at their own 100 Hz, kinematic only and with the interference check.
fn turning_plans(c: &mut Criterion) {
    let hand = Hand::bh4();
    let kinematic = PlanOptions {
        check: None,
        ..Default::default()
    };
    for name in ["ball-turn-90", "ball-turn-90-x", "ball-turn"] {
        let path = format!("{}/../../tasks/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(&path).expect("the task file");
        let task = Task::from_toml_str(&text, &path).expect("the task parses");
        c.bench_function(&format!("{name}_plan"), |b| {
            b.iter(|| black_box(plan_with(black_box(&task), &hand, &kinematic).expect("plans")))
        });
        c.bench_function(&format!("{name}_plan_with_check"), |b| {
            b.iter(|| black_box(plan(black_box(&task), &hand).expect("plans")))
        });
    }
}

fn chain_grasp(c: &mut Criterion) {
    use handplan::grasp::surface::BallGraspOptions;
    use handplan::plan::chain::ChainBall;
    use handplan::planner::chain::{plan_chain_grasp, ChainTiming};
    let ball = |center_m: [f64; 3]| ChainBall {
        center_m,
        radius_m: 0.03,
        mass_kg: 0.1,
        friction: 1.0,
    };
    let mut group = c.benchmark_group("chain");
    group.sample_size(10);
    for (name, file, at) in [
        (
            "allegro_ball_grasp_with_check",
            "allegro_hand/allegro.toml",
            [0.05, 0.01, 0.045],
        ),
        (
            "shadow_ball_grasp_with_check",
            "shadow_hand/shadow.toml",
            [0.01, -0.05, 0.1],
        ),
    ] {
        let hand = chain_hands::chain_hand(file);
        group.bench_function(name, |b| {
            b.iter(|| {
                black_box(
                    plan_chain_grasp(
                        &hand,
                        ball(at),
                        &BallGraspOptions::default(),
                        &ChainTiming::default(),
                    )
                    .expect("plans"),
                )
            })
        });
    }
    // How far the Allegro's grasp rolls the ball about 200 even axes, on one core (the CLI's
    // `grasp --reach-axes` spreads them over both).
    let hand = chain_hands::chain_hand("allegro_hand/allegro.toml");
    let at = [0.05, 0.01, 0.045];
    let grasp = handplan::grasp::surface::ball_grasp(
        &hand,
        handplan::glam::DVec3::from_array(at),
        0.03,
        &BallGraspOptions::default(),
    )
    .expect("grasps");
    let held = handplan::planner::chain_roll::HeldBall {
        center_m: handplan::glam::DVec3::from_array(at),
        radius_m: 0.03,
    };
    let scene = handplan::check::chain::ChainScene::new(&hand, 0.03);
    let setup = handplan::planner::chain_roll::RollSetup {
        hand: &hand,
        scene: &scene,
        ball: held,
        clearance_m: 0.0,
    };
    let axes = handplan::grasp::reach::fibonacci_sphere(200);
    group.bench_function("allegro_reach_200_axes", |b| {
        b.iter(|| {
            for &axis in &axes {
                black_box(
                    handplan::planner::chain_roll::chain_reach(
                        &setup,
                        &grasp.q,
                        axis,
                        std::f64::consts::PI,
                        0.05f64.to_radians(),
                    )
                    .expect("rolls"),
                );
            }
        })
    });
    group.finish();
}

criterion_group!(benches, demo_plan, turning_plans, chain_grasp);
criterion_main!(benches);
