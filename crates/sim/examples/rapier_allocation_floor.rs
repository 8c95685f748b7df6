//! Heap allocations per `PhysicsWorld::step` of plain rapier3d scenes, with
//! no perimo code in the loop: the floor under `World::step`.
//!
//! Run: `cargo run --release -p perimo-sim --example rapier_allocation_floor`
//! (a dev build runs rapier's `debug_validate_*` checks too; with the patched
//! copy they allocate nothing either).
//!
//! Measured with rapier3d 0.36.1, release, upstream and as patched in
//! `third_party/rapier3d` (`PERIMO_PATCHES.md`), which the workspace uses:
//!
//! | scene | upstream | patched |
//! | --- | --- | --- |
//! | one free dynamic box | 1 (`StageSync::new`) | 0 |
//! | 7-link impulse-joint chain with motors | 1 (up to 4 while CCD sweeps run) | 0 (up to 3 while CCD sweeps run) |
//! | LWR-4 URDF on impulse joints, sponge on a table | 1 | 0 |
//! | `World` (LWR-4 multibody, 2 solver iterations), for comparison | 11 | 0 |
//!
//! Upstream, every step with an awake island built a fresh `StageSync` (a
//! `Vec` of one cache-padded cursor per worker,
//! `staged_island_solver/sync.rs`), so no articulation — multibody or impulse
//! joints — stepped without allocating; the patch resets it instead. What
//! is left is CCD: on the steps where the swinging chain's links move fast
//! enough for continuous collision detection, `CCDSolver::solve_continuous`
//! collects into fresh `Vec`s (not patched: no perimo body triggers CCD,
//! `World::step` measures 0). Set `TRACE=1` to print the backtrace of every
//! allocation of one more step per scene on stderr.

use perimo_test_support::alloc::{Counting, set_tracing, total_allocations};
use rapier3d::prelude::*;

#[global_allocator]
static A: Counting = Counting;

/// Warms up 1000 steps, then prints the min..max allocations over 200 steps.
fn count(name: &str, w: &mut PhysicsWorld) {
    for _ in 0..1000 {
        w.step();
    }
    let mut min = u64::MAX;
    let mut max = 0;
    for _ in 0..200 {
        let a = total_allocations();
        w.step();
        let d = total_allocations() - a;
        min = min.min(d);
        max = max.max(d);
    }
    println!("{name:<44} allocations per step {min}..{max}");
    if std::env::var_os("TRACE").is_some() {
        eprintln!("##### {name}");
        set_tracing(true);
        w.step();
        set_tracing(false);
    }
}

/// Arm colliders in group 2 touch only group 1 (the table): no self-contacts.
fn arm_groups() -> InteractionGroups {
    InteractionGroups::new(Group::GROUP_2, Group::GROUP_1, InteractionTestMode::And)
}

fn main() {
    // 1. One dynamic box in free space.
    let mut w = PhysicsWorld {
        gravity: Vector::ZERO,
        ..PhysicsWorld::default()
    };
    let b = w.bodies.insert(
        RigidBodyBuilder::dynamic()
            .can_sleep(false)
            .angvel(Vector::new(0.1, 0.0, 0.0)),
    );
    w.colliders
        .insert_with_parent(ColliderBuilder::cuboid(0.05, 0.05, 0.05), b, &mut w.bodies);
    count("one free dynamic box", &mut w);

    // 2. A chain of 7 revolute impulse joints with position motors, under gravity.
    let mut w = PhysicsWorld::default();
    let mut parent = w
        .bodies
        .insert(RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, 1.0)));
    for i in 0..7u8 {
        let child = w.bodies.insert(
            RigidBodyBuilder::dynamic()
                .can_sleep(false)
                .translation(Vector::new(0.1 * f32::from(i + 1), 0.0, 1.0)),
        );
        w.colliders.insert_with_parent(
            ColliderBuilder::cuboid(0.04, 0.04, 0.04).collision_groups(arm_groups()),
            child,
            &mut w.bodies,
        );
        let axis = if i % 2 == 0 { Vector::Y } else { Vector::Z };
        let j = RevoluteJointBuilder::new(axis)
            .local_anchor1(Vector::new(0.1, 0.0, 0.0))
            .motor_position(0.0, 100.0, 10.0);
        w.impulse_joints.insert(parent, child, j, true);
        parent = child;
    }
    count("7-link impulse-joint chain", &mut w);

    // 3. The LWR-4 URDF as rigid bodies on impulse joints held by position
    //    motors, no gravity, the sponge pressed 2 mm into a table.
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/kuka_lwr4.urdf");
    let options = rapier3d_urdf::UrdfLoaderOptions {
        make_roots_fixed: true,
        rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
        collider_blueprint: ColliderBuilder::default().collision_groups(arm_groups()),
        ..Default::default()
    };
    let (robot, _) = rapier3d_urdf::UrdfRobot::from_file(urdf, options, None).expect("LWR-4 URDF");
    let mut w = PhysicsWorld {
        gravity: Vector::ZERO,
        ..PhysicsWorld::default()
    };
    let handles =
        robot.insert_using_impulse_joints(&mut w.bodies, &mut w.colliders, &mut w.impulse_joints);
    // The URDF zero pose points the arm straight up: the sponge is on top.
    let top = w
        .colliders
        .iter()
        .map(|(_, c)| c.compute_aabb().maxs.z)
        .fold(f32::MIN, f32::max);
    for j in &handles.joints {
        if let Some(joint) = w.impulse_joints.get_mut(j.joint, false) {
            joint.data.contacts_enabled = false;
            joint
                .data
                .set_motor_position(JointAxis::AngX, 0.0, 5000.0, 100.0);
        }
    }
    let table = w
        .bodies
        .insert(RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, top - 0.002 + 0.05)));
    w.colliders.insert_with_parent(
        ColliderBuilder::cuboid(2.0, 2.0, 0.05),
        table,
        &mut w.bodies,
    );
    count("LWR-4 on impulse joints, sponge on a table", &mut w);
    let touching = w
        .narrow_phase
        .contact_pairs()
        .filter(|p| p.has_any_active_contact())
        .count();
    println!("  (contact pairs touching: {touching})");
}
