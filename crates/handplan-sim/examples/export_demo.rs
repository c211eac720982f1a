//! Writes the demo plan (tasks/ball.toml on the BH-4) as JSON and the hand + ball as MJCF, for
//! `tools/mujoco_replay.py`; prints rapier's report of the same plan as JSON on stdout.
//!
//! `cargo run --release --example export_demo -- PLAN.json MODEL.xml [RAPIER_REPORT.json]`
use handplan::{planner::plan, task::Task, Hand};
use handplan_sim::{mjcf, simulate, SimOptions};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        eprintln!("usage: export_demo PLAN.json MODEL.xml [RAPIER_REPORT.json]");
        std::process::exit(2);
    }
    let hand = Hand::bh4();
    let plan = plan(&Task::ball(), &hand).expect("the demo plan");
    let o = SimOptions::default();
    std::fs::write(&args[0], serde_json::to_string(&plan).unwrap()).expect("write the plan");
    let xml = mjcf::export(
        &hand,
        Some((plan.object, o.ball_mass_kg, o.ball_friction)),
        &o.drives(&hand),
    );
    std::fs::write(&args[1], xml).expect("write the model");
    if let Some(path) = args.get(2) {
        let report = simulate(
            &plan,
            &hand,
            &SimOptions {
                until_phase: "operate".into(),
                keep_series: false,
                ..o
            },
        )
        .expect("simulation");
        std::fs::write(path, serde_json::to_string_pretty(&report).unwrap()).expect("write");
    }
}
