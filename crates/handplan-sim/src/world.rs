//! The rapier world of one simulation: the palm, the fingers as one multibody, the ball.

use std::f64::consts::FRAC_PI_2;

use glam::{DQuat, DVec3};
use handplan::hand::{pose_from_row_major, LinkShape, Palm, ShapeModel};
use handplan::object::Object;
use handplan::plan::Plan;
use handplan::{Hand, JointDrive};
use rapier3d_f64::glamx::DPose3;
use rapier3d_f64::prelude::*;

use crate::{SimError, SimOptions};

/// What a collider is, stored in its `user_data`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyRole {
    /// The palm box.
    Palm,
    /// The ball.
    Ball,
    /// A box of the world (the table, an obstacle).
    World,
    /// Finger `finger`'s link `link` (2, 3 or 4; the tip sphere belongs to link 4).
    Link {
        /// Finger index.
        finger: usize,
        /// 2, 3, 4.
        link: usize,
        /// Whether this is the tip's sphere.
        tip: bool,
    },
}

impl BodyRole {
    fn encode(self) -> u128 {
        match self {
            BodyRole::Palm => 1,
            BodyRole::Ball => 2,
            BodyRole::World => 3,
            BodyRole::Link { finger, link, tip } => {
                1000 + 100 * finger as u128 + 10 * link as u128 + tip as u128
            }
        }
    }

    fn decode(code: u128) -> Option<BodyRole> {
        match code {
            1 => Some(BodyRole::Palm),
            2 => Some(BodyRole::Ball),
            3 => Some(BodyRole::World),
            c if c >= 1000 => {
                let c = c - 1000;
                Some(BodyRole::Link {
                    finger: (c / 100) as usize,
                    link: ((c % 100) / 10) as usize,
                    tip: c % 10 == 1,
                })
            }
            _ => None,
        }
    }
}

/// One step's contacts, digested.
pub struct StepContacts {
    /// Per finger: the sum of normal contact forces on the ball (N).
    pub ball_normal: Vec<f64>,
    /// Per finger: the sum of friction force magnitudes on the ball (N).
    pub ball_friction: Vec<f64>,
    /// Finger-finger, finger-palm and finger-world-box contacts in this step.
    pub interference: Vec<StepInterference>,
}

/// One interference contact pair in one step.
pub struct StepInterference {
    /// `finger-finger`, `finger-palm` or `finger-world` (a box of the world).
    pub kind: &'static str,
    /// Body names, sorted.
    pub pair: [String; 2],
    /// Deepest penetration (m, >= 0; 0 for a touching or speculative contact with impulse).
    pub depth_m: f64,
}

/// The simulated scene.
pub struct SimWorld {
    world: PhysicsWorld,
    /// The world's boxes: their bodies and their poses in the real world.
    boxes: Vec<(RigidBodyHandle, DPose3)>,
    /// Where the real world is in the simulation's frame now (identity without an arm).
    sim_from_world: DPose3,
    world_from_palm: DPose3,
    palm_from_world: DPose3,
    ball: Option<RigidBodyHandle>,
    /// Per finger, the four link bodies (theta1..theta4).
    links: Vec<[RigidBodyHandle; 4]>,
    /// Per finger, the four joint handles.
    joints: Vec<[MultibodyJointHandle; 4]>,
    names: Vec<String>,
    couplings: Vec<f64>,
    tip_offsets: Vec<f64>,
    /// Per finger, the joint drives.
    drives: Vec<JointDrive>,
}

fn body_name(names: &[String], role: BodyRole) -> String {
    match role {
        BodyRole::Palm => "palm".into(),
        BodyRole::Ball => "ball".into(),
        BodyRole::World => "world box".into(),
        BodyRole::Link { finger, link, tip } => {
            let n = names.get(finger).map_or("?", |s| s.as_str());
            if tip {
                format!("{n}/tip")
            } else {
                format!("{n}/link{link}")
            }
        }
    }
}

/// The frame whose x axis is the base's z axis (theta1) and the one whose x axis is the finger
/// plane's -y (theta2..theta4: positive angles turn +x towards +z).
/// A model shape as a collider at its place in its link's frame.
fn shape_collider(shape: &LinkShape) -> ColliderBuilder {
    placed_collider(&shape.shape, shape.pose())
}

/// A shape (in its own frame: capsules and cylinders along its `z`) as a collider at `pose` in
/// its body's frame.
pub(crate) fn placed_collider(shape: &ShapeModel, pose: DPose3) -> ColliderBuilder {
    match *shape {
        ShapeModel::Sphere { radius_m } => ColliderBuilder::ball(radius_m),
        ShapeModel::Capsule {
            radius_m,
            half_length_m,
        } => ColliderBuilder::capsule_z(half_length_m, radius_m),
        ShapeModel::Cylinder {
            radius_m,
            half_length_m,
        } => {
            // parry's cylinder stands along its y axis; the shape's along its z.
            return ColliderBuilder::cylinder(half_length_m, radius_m)
                .position(pose * DPose3::from_rotation(DQuat::from_rotation_x(FRAC_PI_2)));
        }
        ShapeModel::Box { half_extents_m: h } => ColliderBuilder::cuboid(h[0], h[1], h[2]),
    }
    .position(pose)
}

fn abduction_frame() -> DQuat {
    DQuat::from_rotation_y(-FRAC_PI_2)
}

fn flexion_frame() -> DQuat {
    DQuat::from_rotation_z(-FRAC_PI_2)
}

impl SimWorld {
    /// Builds the scene at the plan's first sample.
    pub fn build(plan: &Plan, hand: &Hand, o: &SimOptions) -> Result<SimWorld, SimError> {
        let world_from_palm =
            pose_from_row_major(&o.world_from_palm).ok_or_else(|| SimError::InvalidOption {
                field: "world_from_palm".into(),
                reason: "not a rigid transform".into(),
            })?;
        // A hand on an arm is simulated in the palm's frame (see `SimWorld::move_world`): the
        // world's boxes start where the arm's first posture puts them relative to the palm.
        let sim_from_world = crate::arm_frame(plan, world_from_palm, plan.samples[0].t)?;
        let mut world = PhysicsWorld::new();
        world.gravity = DVec3::new(0.0, 0.0, -o.gravity_m_s2);
        let p = &mut world.integration_parameters;
        p.dt = o.dt_s;
        p.length_unit = o.length_unit;
        p.contact_recycling = false;
        p.friction_model = FrictionModel::Coulomb;
        p.num_solver_iterations = o.solver_iterations;
        p.contact_softness =
            SpringCoefficients::new(o.contact_frequency_hz, o.contact_damping_ratio);
        p.static_contact_softness =
            SpringCoefficients::new(2.0 * o.contact_frequency_hz, o.contact_damping_ratio);

        let finger_count = hand.fingers.len();
        if finger_count > 4 * 6 {
            return Err(SimError::InvalidPlan("at most 24 fingers".into()));
        }
        let palm_group = Group::from_bits_truncate(1 << 30);
        let ball_group = Group::from_bits_truncate(1 << 31);
        let finger_group = |i: usize| Group::from_bits_truncate(1 << i);

        // The palm: fixed, the multibody's root.
        let palm = world.insert_body(
            RigidBodyBuilder::fixed()
                .pose(world_from_palm)
                .can_sleep(false),
        );
        // The world's boxes (the table, the obstacles): kinematic, moved as the arm moves the
        // palm through the world.
        let mut boxes = Vec::new();
        for b in &plan.world {
            let in_world = DPose3::from_translation(DVec3::from_array(b.center_m));
            let body = world.insert_body(
                RigidBodyBuilder::kinematic_position_based()
                    .pose(sim_from_world * in_world)
                    .can_sleep(false),
            );
            let h = b.half_extents_m();
            world.insert_collider(
                ColliderBuilder::cuboid(h.x, h.y, h.z)
                    .friction(o.finger_friction)
                    .collision_groups(InteractionGroups::new(
                        palm_group,
                        Group::ALL,
                        InteractionTestMode::And,
                    ))
                    .user_data(BodyRole::World.encode()),
                Some(body),
            );
            boxes.push((body, in_world));
        }
        let Palm::Box {
            half_extents_m: h,
            center_m: c,
        } = hand.palm;
        world.insert_collider(
            ColliderBuilder::cuboid(h[0], h[1], h[2])
                .translation(DVec3::from_array(c))
                .friction(o.finger_friction)
                .collision_groups(InteractionGroups::new(
                    palm_group,
                    Group::ALL,
                    InteractionTestMode::And,
                ))
                .user_data(BodyRole::Palm.encode()),
            Some(palm),
        );

        // The fingers.
        let initial = &plan.samples[0];
        let mut links = Vec::with_capacity(finger_count);
        let mut joints = Vec::with_capacity(finger_count);
        let mut couplings = Vec::with_capacity(finger_count);
        let mut tip_offsets = Vec::with_capacity(finger_count);
        let max_force = o.max_torque_nm.unwrap_or(Real::MAX);
        let drives = o.drives(hand);
        for (i, mounted) in hand.fingers.iter().enumerate() {
            let g = mounted.finger.geometry();
            couplings.push(g.coupling);
            tip_offsets.push(g.link_lengths_m[2]);
            let groups = InteractionGroups::new(
                finger_group(i),
                Group::ALL.difference(finger_group(i)),
                InteractionTestMode::And,
            );
            let base_in_world = world_from_palm * mounted.palm_from_base;
            let mut handles = [palm; 4];
            // link 1: the abduction body, no collider.
            handles[0] = world.insert_body(
                RigidBodyBuilder::dynamic()
                    .pose(base_in_world)
                    .can_sleep(false)
                    .additional_mass_properties(MassProperties::new(
                        DVec3::ZERO,
                        0.01,
                        DVec3::splat(1e-6),
                    )),
            );
            // A collider of the finger: its material, its group, and which part it is.
            let finger_part = |collider: ColliderBuilder, link: usize, tip: bool| {
                collider
                    .density(o.link_density_kg_m3)
                    .friction(o.finger_friction)
                    .friction_combine_rule(CoefficientCombineRule::Min)
                    .collision_groups(groups)
                    .user_data(
                        BodyRole::Link {
                            finger: i,
                            link,
                            tip,
                        }
                        .encode(),
                    )
            };
            for k in 0..3 {
                let body = world.insert_body(
                    RigidBodyBuilder::dynamic()
                        .pose(base_in_world)
                        .can_sleep(false),
                );
                let length = g.link_lengths_m[k];
                let radius = g.link_radii_m[k];
                // A link with the model's shapes has them in place of its capsule (below).
                let shaped = mounted.link_shapes.iter().any(|s| s.link == k + 2);
                let collider = if radius > 0.0 {
                    ColliderBuilder::capsule_from_endpoints(
                        DVec3::ZERO,
                        DVec3::new(length, 0.0, 0.0),
                        radius,
                    )
                } else {
                    ColliderBuilder::ball(1e-4).translation(DVec3::new(0.5 * length, 0.0, 0.0))
                };
                if !shaped {
                    world.insert_collider(finger_part(collider, k + 2, false), Some(body));
                }
                if k == 2 {
                    let tip = ColliderBuilder::ball(g.tip_radius_m.max(1e-4))
                        .translation(DVec3::new(length, 0.0, 0.0));
                    world.insert_collider(finger_part(tip, 4, true), Some(body));
                }
                handles[k + 1] = body;
            }
            // The model's shapes, each on its link's body (whose frame is the link's frame of
            // `Finger::link_frames`: the joints below turn it as the paper's angles do).
            for shape in &mounted.link_shapes {
                world.insert_collider(
                    finger_part(shape_collider(shape), shape.link, false),
                    Some(handles[shape.link - 1]),
                );
            }
            let q0 = initial.fingers[i].joints_rad;
            let mut jh = Vec::with_capacity(4);
            for j in 0..4 {
                let (parent, frame1, frame2) = match j {
                    0 => (
                        palm,
                        DPose3::from_parts(
                            mounted.palm_from_base.translation,
                            mounted.palm_from_base.rotation * abduction_frame(),
                        ),
                        DPose3::from_rotation(abduction_frame()),
                    ),
                    1 => (
                        handles[0],
                        DPose3::from_rotation(flexion_frame()),
                        DPose3::from_rotation(flexion_frame()),
                    ),
                    _ => (
                        handles[j - 1],
                        DPose3::from_parts(
                            DVec3::new(g.link_lengths_m[j - 2], 0.0, 0.0),
                            flexion_frame(),
                        ),
                        DPose3::from_rotation(flexion_frame()),
                    ),
                };
                let range = g.joint_ranges_rad[j];
                let target = if j == 3 { g.coupling * q0[2] } else { q0[j] };
                let joint = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                    .local_frame1(frame1)
                    .local_frame2(frame2)
                    .limits(JointAxis::AngX, [range.min, range.max])
                    .motor_model(JointAxis::AngX, MotorModel::ForceBased)
                    .motor_position(
                        JointAxis::AngX,
                        target,
                        drives[i].stiffness_nm_per_rad[j],
                        drives[i].damping_nms_per_rad[j],
                    )
                    .motor_max_force(JointAxis::AngX, max_force)
                    .contacts_enabled(false)
                    .build();
                let h = world
                    .multibody_joints
                    .insert(parent, handles[j], joint, true)
                    .ok_or_else(|| SimError::InvalidPlan("multibody joint refused".into()))?;
                jh.push(h);
            }
            links.push(handles);
            joints.push([jh[0], jh[1], jh[2], jh[3]]);
        }

        // Initial joint coordinates, before the first step.
        if let Some(first) = joints.first().map(|j| j[0]) {
            {
                let (mb, _) = world
                    .multibody_joints
                    .get_mut(first)
                    .expect("the joint just inserted");
                mb.set_self_contacts_enabled(true);
                // Settle the root type (fixed palm: no root DoFs) so that assembly ids are final.
                mb.forward_kinematics(&world.bodies, true);
            }
            let link_ids: Vec<[usize; 4]> = links
                .iter()
                .map(|l| {
                    let mut ids = [0; 4];
                    for j in 0..4 {
                        ids[j] = world
                            .multibody_joints
                            .rigid_body_link(l[j])
                            .expect("a link of the hand")
                            .id;
                    }
                    ids
                })
                .collect();
            let (mb, _) = world.multibody_joints.get_mut(first).expect("joint");
            let mut disp = vec![0.0; mb.ndofs()];
            for (i, ids) in link_ids.iter().enumerate() {
                let q0 = initial.fingers[i].joints_rad;
                for j in 0..4 {
                    let link = mb.link(ids[j]).expect("link");
                    let value = if j == 3 { couplings[i] * q0[2] } else { q0[j] };
                    disp[link.assembly_id()] = value;
                }
            }
            mb.apply_displacements(&disp);
            mb.forward_kinematics(&world.bodies, true);
            mb.update_rigid_bodies(&mut world.bodies, true);
        }

        // The ball: kinematic (held by the support) until released.
        let ball = if o.with_ball {
            let (q, p) = crate::split_pose(&initial.object_pose);
            let pose = world_from_palm * DPose3::from_parts(p, q);
            let body = world.insert_body(
                RigidBodyBuilder::kinematic_position_based()
                    .pose(pose)
                    .can_sleep(false),
            );
            world.insert_collider(
                object_collider(&plan.object)
                    .mass(o.ball_mass_kg)
                    .friction(o.ball_friction)
                    .friction_combine_rule(CoefficientCombineRule::Min)
                    .restitution(o.ball_restitution)
                    .restitution_combine_rule(CoefficientCombineRule::Min)
                    .collision_groups(InteractionGroups::new(
                        ball_group,
                        Group::ALL,
                        InteractionTestMode::And,
                    ))
                    .user_data(BodyRole::Ball.encode()),
                Some(body),
            );
            Some(body)
        } else {
            None
        };

        Ok(SimWorld {
            world,
            boxes,
            sim_from_world,
            world_from_palm,
            palm_from_world: world_from_palm.inverse(),
            ball,
            links,
            joints,
            names: hand
                .fingers
                .iter()
                .map(|m| m.finger.name().to_string())
                .collect(),
            couplings,
            tip_offsets,
            drives,
        })
    }

    /// Sets the motor targets: `theta1..theta3` from `targets` (and the velocity targets from
    /// `rates`), `theta4 = coupling * theta3`.
    pub fn set_targets(&mut self, targets: &[[f64; 4]], rates: &[[f64; 4]]) {
        for (i, (q, v)) in targets.iter().zip(rates).enumerate() {
            for j in 0..4 {
                let value = if j == 3 {
                    self.couplings[i] * q[2]
                } else {
                    q[j]
                };
                let rate = if j == 3 {
                    self.couplings[i] * v[2]
                } else {
                    v[j]
                };
                if let Some((mb, link_id)) = self.world.multibody_joints.get_mut(self.joints[i][j])
                {
                    if let Some(link) = mb.link_mut(link_id) {
                        link.joint.data.set_motor(
                            JointAxis::AngX,
                            value,
                            rate,
                            self.drives[i].stiffness_nm_per_rad[j],
                            self.drives[i].damping_nms_per_rad[j],
                        );
                    }
                }
            }
        }
    }

    /// Sets every finger's grip force (N, palm frame), applied at its semi-ball centre until the
    /// next call: on the multibody that is the joint torque `J^T f` a grasp controller adds to its
    /// position servo. A zero vector clears it.
    pub fn set_grip_forces(&mut self, forces: &[DVec3]) {
        for (i, f) in forces.iter().enumerate() {
            let Some(&tip_body) = self.links.get(i).map(|l| &l[3]) else {
                continue;
            };
            let a4 = self.tip_offsets[i];
            let world_force = self.world_from_palm.rotation * *f;
            if let Some(body) = self.world.bodies.get_mut(tip_body) {
                // reset_forces clears only the force; the torque of add_force_at_point stays.
                body.reset_forces(false);
                body.reset_torques(false);
                if *f != DVec3::ZERO {
                    let point = *body.position() * DVec3::new(a4, 0.0, 0.0);
                    body.add_force_at_point(world_force, point, true);
                }
            }
        }
    }

    /// Lets the ball go: kinematic -> dynamic, at rest.
    pub fn release_ball(&mut self) {
        if let Some(h) = self.ball {
            if let Some(b) = self.world.bodies.get_mut(h) {
                b.set_body_type(RigidBodyType::Dynamic, true);
                b.set_linvel(DVec3::ZERO, true);
                b.set_angvel(DVec3::ZERO, true);
            }
        }
    }

    /// A hand on an arm, simulated in the palm's frame: the palm stays put, the real world
    /// moves. `sim_from_world` is where the world will be at the end of the next step (the
    /// world's boxes follow it kinematically), `gravity` the acceleration every body feels
    /// in the simulation's frame then: gravity less the palm's acceleration (the frame's
    /// fictitious force; the terms of its rotation are left out: the palm does not turn while
    /// the arm carries the object).
    pub fn move_world(&mut self, sim_from_world: DPose3, gravity: DVec3) {
        for (body, in_world) in &self.boxes {
            if let Some(b) = self.world.bodies.get_mut(*body) {
                b.set_next_kinematic_position(sim_from_world * *in_world);
            }
        }
        // The ball, while it is supported, stays where it rests in the world.
        if let Some(b) = self.ball.and_then(|h| self.world.bodies.get_mut(h)) {
            if b.body_type() == RigidBodyType::KinematicPositionBased {
                let in_world = self.sim_from_world.inverse() * *b.position();
                b.set_next_kinematic_position(sim_from_world * in_world);
            }
        }
        self.sim_from_world = sim_from_world;
        self.world.gravity = gravity;
    }

    /// One physics step.
    pub fn step(&mut self) {
        self.world.step();
    }

    /// The ball's pose in the real world (with an arm: through [`SimWorld::move_world`]'s
    /// last frame).
    pub fn ball_pose_in_world(&self) -> Option<DPose3> {
        self.ball
            .and_then(|h| self.world.bodies.get(h))
            .map(|b| self.sim_from_world.inverse() * *b.position())
    }

    /// The ball's orientation and centre in the palm frame (the planned pose when there is no ball).
    pub fn ball_pose_in_palm(&self) -> (DQuat, DVec3) {
        match self.ball.and_then(|h| self.world.bodies.get(h)) {
            Some(b) => {
                let pose = self.palm_from_world * *b.position();
                (pose.rotation, pose.translation)
            }
            None => (DQuat::IDENTITY, DVec3::ZERO),
        }
    }

    /// Whether there is a ball.
    pub fn has_ball(&self) -> bool {
        self.ball.is_some()
    }

    /// The achieved joint angles of every finger.
    pub fn joint_angles(&self) -> Vec<[f64; 4]> {
        self.joints
            .iter()
            .map(|fj| {
                let mut q = [0.0; 4];
                for j in 0..4 {
                    if let Some((mb, id)) = self.world.multibody_joints.get(fj[j]) {
                        q[j] = mb.link(id).map_or(0.0, |l| l.joint.coords()[3]);
                    }
                }
                q
            })
            .collect()
    }

    /// The semi-ball centre of every finger, palm frame.
    pub fn tip_centres_in_palm(&self) -> Vec<DVec3> {
        self.links
            .iter()
            .zip(&self.tip_offsets)
            .map(|(l, &a4)| {
                let body = &self.world.bodies[l[3]];
                self.palm_from_world * (*body.position() * DVec3::new(a4, 0.0, 0.0))
            })
            .collect()
    }

    /// The pose of a finger's link body (`link` 1..4) in the palm frame.
    pub fn link_pose_in_palm(&self, finger: usize, link: usize) -> DPose3 {
        self.palm_from_world * *self.world.bodies[self.links[finger][link - 1]].position()
    }

    /// The world pose of the palm.
    pub fn world_from_palm(&self) -> DPose3 {
        self.world_from_palm
    }

    /// The contacts of the last step.
    pub fn contacts(&self) -> StepContacts {
        let n = self.links.len();
        let mut out = StepContacts {
            ball_normal: vec![0.0; n],
            ball_friction: vec![0.0; n],
            interference: Vec::new(),
        };
        let inv_dt = 1.0 / self.world.integration_parameters.dt;
        for pair in self.world.narrow_phase.contact_pairs() {
            let role = |h: ColliderHandle| {
                self.world
                    .colliders
                    .get(h)
                    .and_then(|c| BodyRole::decode(c.user_data))
            };
            let (Some(r1), Some(r2)) = (role(pair.collider1), role(pair.collider2)) else {
                continue;
            };
            let mut normal = 0.0;
            let mut friction = 0.0;
            let mut depth = f64::NEG_INFINITY;
            for m in pair.solver_manifolds() {
                for p in &m.points {
                    normal += p.data.impulse;
                    friction += p.data.tangent_impulse.norm();
                    depth = depth.max(-p.dist);
                }
            }
            let touching = depth >= 0.0 || normal > 0.0;
            if !touching {
                continue;
            }
            match (r1, r2) {
                (BodyRole::Ball, BodyRole::Link { finger, .. })
                | (BodyRole::Link { finger, .. }, BodyRole::Ball) => {
                    out.ball_normal[finger] += normal * inv_dt;
                    out.ball_friction[finger] += friction * inv_dt;
                }
                (BodyRole::Link { finger: f1, .. }, BodyRole::Link { finger: f2, .. })
                    if f1 != f2 =>
                {
                    let mut pair = [body_name(&self.names, r1), body_name(&self.names, r2)];
                    pair.sort();
                    out.interference.push(StepInterference {
                        kind: "finger-finger",
                        pair,
                        depth_m: depth.max(0.0),
                    });
                }
                (BodyRole::World, BodyRole::Link { .. })
                | (BodyRole::Link { .. }, BodyRole::World) => {
                    let mut pair = [body_name(&self.names, r1), body_name(&self.names, r2)];
                    pair.sort();
                    out.interference.push(StepInterference {
                        kind: "finger-world",
                        pair,
                        depth_m: depth.max(0.0),
                    });
                }
                (BodyRole::Palm, BodyRole::Link { .. })
                | (BodyRole::Link { .. }, BodyRole::Palm) => {
                    let mut pair = [body_name(&self.names, r1), body_name(&self.names, r2)];
                    pair.sort();
                    out.interference.push(StepInterference {
                        kind: "finger-palm",
                        pair,
                        depth_m: depth.max(0.0),
                    });
                }
                _ => {}
            }
        }
        out
    }
}

/// The object's collider on its body: the body follows the plan's `object_pose` (the identity
/// rotation at the start), and the collider carries the object's own orientation on top (a
/// cylinder stands along rapier's y axis, the object's along its z).
fn object_collider(object: &Object) -> ColliderBuilder {
    let rotation = object.orientation();
    match *object {
        Object::Sphere { radius_m, .. } => ColliderBuilder::ball(radius_m),
        Object::Cylinder {
            radius_m, length_m, ..
        } => ColliderBuilder::cylinder(length_m / 2.0, radius_m).position(DPose3::from_parts(
            DVec3::ZERO,
            rotation * DQuat::from_rotation_x(FRAC_PI_2),
        )),
        Object::Box { size_m, .. } => {
            ColliderBuilder::cuboid(size_m[0] / 2.0, size_m[1] / 2.0, size_m[2] / 2.0)
                .position(DPose3::from_parts(DVec3::ZERO, rotation))
        }
    }
}
