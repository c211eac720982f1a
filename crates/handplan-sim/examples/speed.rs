//! Simulates the demo plan (tasks/ball.toml on the BH-4) at a 1 ms step and prints the speed
//! (wall seconds per simulated second) and the report's verdict.
//!
//! `cargo run --release --example speed [-- --json]`
use handplan::{planner::plan, task::Task, Hand};
use handplan_sim::{simulate, SimOptions};

fn main() {
    let hand = Hand::bh4();
    let plan = plan(&Task::ball(), &hand).expect("the demo plan");
    let options = SimOptions::default();
    let report = simulate(&plan, &hand, &options).expect("simulation");
    if std::env::args().any(|a| a == "--json") {
        println!("{}", serde_json::to_string_pretty(&report).unwrap());
    }
    println!("verdict: {}", report.verdict);
    println!(
        "speed: {:.3} s wall for {:.3} s simulated at dt = {} ms: {:.3} wall s per simulated s",
        report.wall_time_s,
        report.simulated_s,
        options.dt_s * 1e3,
        report.wall_time_s / report.simulated_s
    );
}
