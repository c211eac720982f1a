//! The kinematic tree read from MJCF: forward kinematics of every body and the numerical
//! position IK of a fingertip (issue 13: be faster than Pinocchio's DLS, about 1.6 us for a
//! 3-joint finger), on the feature model's three-joint finger, targets from random postures.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use handplan::glam::DVec3;
use handplan::tree::{ik::TreeIkOptions, mjcf::from_mjcf_str};

fn tree_kinematics(c: &mut Criterion) {
    let text = include_str!("../tests/data/mjcf_features.xml");
    let tree = from_mjcf_str(text, "mjcf_features.xml").expect("the model");
    let tip = tree.body("a_tip").expect("a_tip");
    let chain = tree.chain_of(tip);
    let mut seed = 7u64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let postures: Vec<Vec<f64>> = (0..1000)
        .map(|_| {
            let mut q = vec![0.0; tree.joints.len()];
            for &j in &chain {
                let r = tree.joints[j].range_rad.expect("limited");
                q[j] = r.min + next() * (r.max - r.min);
            }
            q
        })
        .collect();
    let targets: Vec<DVec3> = postures
        .iter()
        .map(|q| tree.body_poses(q).expect("fk")[tip].translation)
        .collect();
    let start = vec![0.0; tree.joints.len()];
    let options = TreeIkOptions::default();
    let mut k = 0;
    c.bench_function("tree_fk_all_bodies", |b| {
        b.iter(|| {
            k = (k + 1) % postures.len();
            black_box(tree.body_poses(black_box(&postures[k])).expect("fk"))
        })
    });
    c.bench_function("tree_point_ik_3_joints", |b| {
        b.iter(|| {
            k = (k + 1) % targets.len();
            black_box(tree.point_ik(tip, DVec3::ZERO, black_box(targets[k]), &start, &options))
        })
    });
}

criterion_group!(benches, tree_kinematics);
criterion_main!(benches);
