//! The interference check of the whole demo plan at 1 kHz, and the re-planning of a task whose
//! first candidates interfere (an 18 mm ball: neighbouring fingertips meet at the best-margin
//! contact plane).
//!
//! `cargo bench -p handplan --bench check`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use handplan::check::{check_plan, CheckOptions};
use handplan::planner::{plan, plan_with, PlanOptions};
use handplan::task::{Task, BALL_TASK_TOML};
use handplan::Hand;

fn checks(c: &mut Criterion) {
    let hand = Hand::bh4();
    let mut task = Task::ball();
    task.timing.rate_hz = 1000.0;
    let demo = plan_with(
        &task,
        &hand,
        &PlanOptions {
            check: None,
            ..Default::default()
        },
    )
    .expect("the demo plans");
    let options = CheckOptions::default();
    let report = check_plan(&demo, &hand, &options);
    println!(
        "demo at 1 kHz: {} samples, clean {}, {} exact queries, {} refinements",
        demo.samples.len(),
        report.clean,
        report.queries,
        report.refinements
    );
    c.bench_function("check_demo_1khz", |b| {
        b.iter(|| black_box(check_plan(black_box(&demo), &hand, &options)))
    });

    let small = Task::from_toml_str(
        // As the re-planning test: 75 mm over the palm, where the small ball is in reach and
        // the tips of the first candidates collide.
        &BALL_TASK_TOML
            .replace("radius_m = 0.035", "radius_m = 0.018")
            .replace(
                "center_m = [0.0, 0.0, 0.115]",
                "center_m = [0.0, 0.0, 0.075]",
            ),
        "small ball",
    )
    .expect("valid task");
    let repaired = plan(&small, &hand).expect("re-planning repairs it");
    let notes = repaired
        .checks
        .as_ref()
        .map_or(&[][..], |c| &c.replanning[..]);
    println!("re-planning: {} candidates noted", notes.len());
    assert!(
        notes.iter().any(|n| n.contains("rejected, interference")),
        "the benchmark's task must need re-planning: {notes:?}"
    );
    c.bench_function("replan_small_ball", |b| {
        b.iter(|| black_box(plan(black_box(&small), &hand).expect("plans")))
    });
}

criterion_group!(benches, checks);
criterion_main!(benches);
