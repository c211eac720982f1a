//! The whole demo plan (the paper's ball task on the BH-4), all four phases, sampled at 1 kHz,
//! without and with the interference check.
//!
//! `cargo bench -p handplan --bench plan`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use handplan::planner::{plan, plan_with, PlanOptions};
use handplan::task::Task;
use handplan::Hand;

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

criterion_group!(benches, demo_plan);
criterion_main!(benches);
