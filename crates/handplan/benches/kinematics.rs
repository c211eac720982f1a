//! Kinematics hot paths: FK, IK with every solution, the Jacobian step.
//!
//! `cargo bench -p handplan --bench kinematics`. The IK figure is per solve: each iteration solves
//! the same 10,000 random reachable targets (joints uniform in the BH-4 ranges), so divide the
//! reported time by 10,000 (criterion's throughput line gives it as elements/s).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use handplan::glam::DVec3;
use handplan::Hand;

#[path = "targets.rs"]
mod targets;
use targets::targets;

fn kinematics(c: &mut Criterion) {
    let hand = Hand::bh4();
    let finger = &hand.fingers[1].finger;
    let cases = targets(&hand);

    // The figures mean nothing unless every target is solved and its joints recovered.
    let mut recovered = 0;
    let mut worst_tip = 0.0f64;
    for (joints, tip) in &cases {
        let solutions = finger.inverse(*tip, None).expect("reachable target");
        worst_tip = solutions.iter().fold(worst_tip, |w, s| w.max(s.error_m));
        let found = solutions.iter().any(|s| {
            s.joints
                .iter()
                .zip(joints)
                .all(|(a, b)| (a - b).abs() < 1e-9)
        });
        recovered += usize::from(found);
    }
    println!(
        "IK check: {} / {} targets solved with the original joints among the solutions (1e-9 rad); worst tip error {worst_tip:.1e} m",
        recovered,
        cases.len()
    );

    c.bench_function("fk", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % cases.len();
            black_box(finger.forward(black_box(&cases[i].0)))
        })
    });

    let mut group = c.benchmark_group("ik_all_solutions");
    group.throughput(Throughput::Elements(cases.len() as u64));
    group.bench_function("10k_targets", |b| {
        let mut buffer = Vec::with_capacity(4);
        b.iter(|| {
            let mut count = 0;
            for (_, tip) in &cases {
                finger
                    .inverse_into(black_box(*tip), None, &mut buffer)
                    .expect("reachable");
                count += buffer.len();
            }
            black_box(count)
        })
    });
    group.finish();

    c.bench_function("jacobian_increment", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % cases.len();
            black_box(finger.increment(&cases[i].0, black_box(DVec3::new(1e-6, 0.0, -1e-6))))
        })
    });
}

criterion_group!(benches, kinematics);
criterion_main!(benches);
