//! The PUMA560's kinematics (issue 14's figures: FK at most 100 ns, all IK solutions at most
//! 1 us): forward kinematics of the tool pose, the Jacobian, and all eight analytic IK
//! configurations, over 1,000 random postures within the joint limits.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use handplan::arm::{Arm, ArmJoints};

fn postures(arm: &Arm) -> Vec<ArmJoints> {
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let r = arm.joint_ranges_rad();
    (0..1000)
        .map(|_| std::array::from_fn(|j| r[j].min + next() * (r[j].max - r[j].min)))
        .collect()
}

fn arm_kinematics(c: &mut Criterion) {
    let puma = Arm::puma560();
    let qs = postures(&puma);
    let poses: Vec<_> = qs.iter().map(|q| puma.forward(q)).collect();
    let mut k = 0;
    c.bench_function("puma560_fk", |b| {
        b.iter(|| {
            k = (k + 1) % qs.len();
            black_box(puma.forward(black_box(&qs[k])))
        })
    });
    c.bench_function("puma560_jacobian", |b| {
        b.iter(|| {
            k = (k + 1) % qs.len();
            black_box(puma.jacobian(black_box(&qs[k])))
        })
    });
    c.bench_function("puma560_ik_all_configurations", |b| {
        b.iter(|| {
            k = (k + 1) % poses.len();
            black_box(puma.inverse(black_box(&poses[k])).expect("reachable"))
        })
    });
}

/// The arm's part of a pick-and-place of the demo ball (24 palm yaws, every configuration, the
/// Cartesian lines at 5 mm / 0.02 rad steps): issue 14's whole pick-operate-place plan has a
/// 20 ms budget at 100 Hz.
fn arm_pick_place(c: &mut Criterion) {
    use handplan::arm::path::LineLimits;
    use handplan::arm::pick::{plan_pick_place, PickPlace};
    use handplan::glam::DVec3;
    use std::f64::consts::{FRAC_PI_4, PI};
    let arm = Arm::puma560().with_mounts(Default::default(), handplan::arm::bh4_on_puma560());
    let task = PickPlace {
        pick_m: DVec3::new(0.45, -0.25, 0.1),
        place_m: DVec3::new(0.45, 0.2, 0.1),
        approach_m: 0.08,
        lift_m: 0.1,
        home: [0.0, FRAC_PI_4, -PI, 0.0, FRAC_PI_4, 0.0],
        yaws: 24,
        carry: handplan::arm::pick::Carry::Line,
    };
    let object = DVec3::new(0.0, 0.0, 0.115);
    c.bench_function("puma560_pick_place_arm_plan", |b| {
        b.iter(|| {
            black_box(plan_pick_place(
                &arm,
                object,
                black_box(&task),
                &LineLimits::default(),
            ))
            .expect("planned")
        })
    });
}

/// The whole pick-operate-place of `tasks/pick-place.toml` at 100 Hz, without physics: the
/// hand's plan, the arm's, woven into one; without the check (issue 14's 20 ms budget) and with
/// the check of the whole system (hand, arm, table).
fn pick_place_plan(c: &mut Criterion) {
    use handplan::planner::{arm::plan_on_arm, PlanOptions};
    let (task, hand, arm) = (
        handplan::task::Task::pick_place(),
        handplan::Hand::bh4(),
        Arm::puma560(),
    );
    let kinematic = PlanOptions {
        check: None,
        ..Default::default()
    };
    let mut group = c.benchmark_group("pick_place_plan");
    group.sample_size(20);
    group.bench_function("kinematic", |b| {
        b.iter(|| black_box(plan_on_arm(&task, &hand, &arm, &kinematic)).expect("planned"))
    });
    group.bench_function("with_check", |b| {
        b.iter(|| {
            black_box(plan_on_arm(&task, &hand, &arm, &PlanOptions::default())).expect("planned")
        })
    });
    group.finish();
}

criterion_group!(benches, arm_kinematics, arm_pick_place, pick_place_plan);
criterion_main!(benches);
