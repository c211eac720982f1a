//! Grasp quality on the BH-4's demo grasp (four contacts on the 35 mm ball at azimuths 180, 60,
//! 0, -60 deg, 7.5 deg above the equator, mu = 1, 8-edge pyramids) and on a random four-contact
//! grasp: force closure, the L1 epsilon and volume, leave-one-out, the holding LP, the least
//! friction, the L-infinity epsilon; and where the ball settles on the demo's compliant fingers.
//!
//! `cargo bench -p handplan --bench quality`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use handplan::glam::DVec3;
use handplan::grasp::quality::hull::{convex_hull, Hull};
use handplan::grasp::quality::{
    epsilon_l1, epsilon_linf, force_closure, holding, least_friction, leave_one_out,
    primitive_wrenches, volume_l1, Contact, WrenchSpaceOptions,
};

const RADIUS_M: f64 = 0.035;

/// The demo's ball centre (palm frame, m).
const CENTRE_M: DVec3 = DVec3::new(0.0, 0.0, 0.115);

fn on_ball(azimuth_deg: f64, elevation_deg: f64, friction: f64) -> Contact {
    let (a, e) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
    let out = DVec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin());
    Contact::point(CENTRE_M + RADIUS_M * out, -out, friction)
}

fn demo_grasp() -> Vec<Contact> {
    [180.0, 60.0, 0.0, -60.0]
        .iter()
        .map(|&azimuth| on_ball(azimuth, 7.5, 1.0))
        .collect()
}

/// Four contacts at fixed pseudo-random places on the ball, mu in [0.4, 1.0].
fn random_grasp() -> Vec<Contact> {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut uniform = |low: f64, high: f64| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        low + (high - low) * (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..4)
        .map(|k| {
            let azimuth = 90.0 * k as f64 + uniform(-40.0, 40.0);
            let elevation = uniform(-40.0, 40.0);
            let friction = uniform(0.4, 1.0);
            on_ball(azimuth, elevation, friction)
        })
        .collect()
}

fn quality(c: &mut Criterion) {
    let options = WrenchSpaceOptions::new(CENTRE_M, RADIUS_M);
    let grip = [5.0; 4];
    let weight = DVec3::new(0.0, 0.0, -0.1 * 9.81);
    for (name, contacts) in [("demo", demo_grasp()), ("random", random_grasp())] {
        let wrenches = primitive_wrenches(&contacts, &options).unwrap();
        let facets = match convex_hull(&wrenches).unwrap() {
            Hull::Full(hull) => hull.facets().len(),
            Hull::Degenerate { .. } => 0,
        };
        let held = holding(&contacts, &grip, weight, &options).unwrap();
        println!(
            "{name}: force closure {}, epsilon_l1 {:.6} ({facets} facets), volume_l1 {:.6e}, \
             leave-one-out {:?}, holding alpha {:.4}, least friction {:?}, epsilon_linf {:.6}",
            force_closure(&contacts, &options).unwrap(),
            epsilon_l1(&contacts, &options).unwrap(),
            volume_l1(&contacts, &options).unwrap(),
            leave_one_out(&contacts, &options).unwrap().epsilon_l1,
            held.alpha,
            least_friction(&contacts, &grip, weight, &options).unwrap(),
            epsilon_linf(&contacts, &options).unwrap(),
        );
        let mut group = c.benchmark_group(format!("quality_{name}"));
        group.bench_function("force_closure", |b| {
            b.iter(|| force_closure(black_box(&contacts), &options).unwrap())
        });
        group.bench_function("epsilon_l1", |b| {
            b.iter(|| epsilon_l1(black_box(&contacts), &options).unwrap())
        });
        group.bench_function("volume_l1", |b| {
            b.iter(|| volume_l1(black_box(&contacts), &options).unwrap())
        });
        group.bench_function("leave_one_out", |b| {
            b.iter(|| leave_one_out(black_box(&contacts), &options).unwrap())
        });
        group.bench_function("holding", |b| {
            b.iter(|| holding(black_box(&contacts), &grip, weight, &options).unwrap())
        });
        group.bench_function("least_friction", |b| {
            b.iter(|| least_friction(black_box(&contacts), &grip, weight, &options).unwrap())
        });
        group.sample_size(20);
        group.bench_function("epsilon_linf", |b| {
            b.iter(|| epsilon_linf(black_box(&contacts), &options).unwrap())
        });
        group.finish();
    }
}

/// Where the ball settles on the demo's compliant fingers (grasp stiffness, palm down): what the
/// planner runs at every fifth sample of a stroke or a re-placement.
fn settle(c: &mut Criterion) {
    use handplan::grasp::holds::HoldSetup;
    use handplan::task::Task;
    let hand = handplan::Hand::bh4();
    let task = Task::ball();
    let targets = handplan::grasp::candidates(&hand, &task.object, &task.grasp, &[true; 4])
        .expect("the demo grasp")
        .remove(0);
    let joints: Vec<_> = targets
        .fingers
        .iter()
        .map(|f| f.map(|f| f.contact_joints))
        .collect();
    let setup = HoldSetup::of_task(&task);
    c.bench_function("settle_demo_grasp", |b| {
        b.iter(|| handplan::grasp::settle::settle(black_box(&setup), &hand, black_box(&joints)))
    });
}

criterion_group!(benches, quality, settle);
criterion_main!(benches);
