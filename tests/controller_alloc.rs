//! The controller's step allocates nothing, in every phase: a counting global
//! allocator (installed in `main.rs`) watches, on this test's thread, the demonstration, the reproduction, seeking, adapting
//! and coaching (gestures, pushes, markers) against a simple elastic table,
//! and so does a restore of the original pattern between two steps.

use perimo_adapt::{GestureFrame, GestureKind, Method};
use perimo_controller::{Controller, ControllerConfig, Feedback, Inputs, Output, Phase};
use perimo_test_support::alloc::count;
use perimo_test_support::fixtures::ElasticTable;
use std::f64::consts::TAU;

/// A point robot that follows the command exactly, over an elastic table
/// (1000 N/m) at z = 0.1, with a little friction.
const TABLE: ElasticTable = ElasticTable {
    friction: 0.3,
    ..ElasticTable::at(0.1)
};

#[test]
fn every_phase_of_the_control_step_allocates_nothing() {
    let cfg = ControllerConfig::new(Method::Derived, 500.0);
    let mut c = Controller::new(cfg).unwrap();
    let mut out = Output::default();
    let dt = 0.002;
    let mut pos = [0.55, 0.0, 0.15];
    let mut vel = [0.0; 3];
    let gesture = GestureFrame {
        left_wrist: [0.85, 0.0, 0.15],
        left_elbow: [1.1, 0.0, 0.25],
        right_wrist: [2.0, 0.5, 0.0],
        right_elbow: [2.2, 0.5, 0.0],
        kind: GestureKind::TwoFingerPull,
        target: [0.55, 0.05, 0.1],
        hand: None,
    };
    let markers = [[0.53, 0.0, 0.13], [0.53, 0.0, 0.1]];
    let mut seen = std::collections::BTreeSet::new();
    let mut alloc_in = std::collections::BTreeMap::new();
    let mut step = |k: usize, c: &mut Controller, out: &mut Output| {
        let t = (k + 1) as f64 * dt;
        let demo = if k.is_multiple_of(4) {
            Some(([0.55, 0.0 + 0.08 * (TAU * 0.8 * t).sin(), 0.13], 4.0 * dt))
        } else {
            None
        };
        let coach = c.phase() == Phase::Adapt || c.phase() == Phase::Coach;
        let cycle = (k / 500) % 6;
        let g = (coach && cycle == 1).then_some(&gesture);
        let m = (coach && cycle == 3).then_some(&markers[..]);
        let push = if coach && cycle == 5 { 15.0 } else { 0.0 };
        let inputs = Inputs {
            demo,
            gesture: g,
            markers: m,
        };
        let fb = TABLE.feedback(t, pos, vel, push);
        c.step(&fb, &inputs, out);
        let new = out.command.position;
        vel = [
            (new[0] - pos[0]) / dt,
            (new[1] - pos[1]) / dt,
            (new[2] - pos[2]) / dt,
        ];
        pos = new;
    };
    // Every step is counted, from the first one of a fresh controller
    // (construction allocates; stepping must not, in any phase).
    let mut restores = 0;
    for k in 0..200_000 {
        let ((), n) = count(|| step(k, &mut c, &mut out));
        seen.insert(c.phase());
        if n > 0 {
            *alloc_in.entry(c.phase()).or_insert(0u64) += n;
        }
        // The coach restores the original pattern now and then (Fig. 10),
        // between two steps as a daemon does.
        if matches!(c.phase(), Phase::Adapt | Phase::Coach) && k % 1700 == 0 {
            let (restored, n) = count(|| c.restore_original());
            assert!(restored);
            restores += 1;
            if n > 0 {
                *alloc_in.entry(c.phase()).or_insert(0u64) += n;
            }
        }
        if c.adapted_periods() > 12 {
            break;
        }
    }
    assert!(
        seen.contains(&Phase::Demonstrate)
            && seen.contains(&Phase::Reproduce)
            && seen.contains(&Phase::Adapt),
        "{seen:?}"
    );
    assert!(seen.contains(&Phase::Coach), "coaching never ran: {seen:?}");
    assert!(restores >= 2, "restored {restores} times");
    assert!(alloc_in.is_empty(), "allocations per phase: {alloc_in:?}");
}

/// The joint-space mode (eq. (37)) allocates nothing either: IK of every
/// demonstration sample, the 7-DOF DMP, forward kinematics of the command,
/// `J†` of the coaching terms, pointing (IK of the goal) and the open hand.
/// The arm is a perfect position-controlled LWR-4: it is where it is told.
#[test]
fn the_joint_space_step_allocates_nothing() {
    use perimo_adapt::Chain;
    use perimo_controller::MotionSpace;
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/kuka_lwr4.urdf");
    let chain = Chain::from_urdf_file(urdf, "base_link", "tool_tip").unwrap();
    let mut ws = chain.workspace();
    let mut cfg = ControllerConfig::new(Method::ChangeReference, 500.0);
    cfg.space = MotionSpace::Joint;
    let mut c = Controller::new(cfg)
        .unwrap()
        .with_kinematics(chain.clone())
        .unwrap();
    let mut out = Output::default();
    let dt = 0.002;
    // A configuration with the tool pointing down near the wiping centre.
    let mut q = [0.0, 0.6, 0.0, -1.4, 0.0, 0.9, 0.0];
    let tip = |q: &[f64; 7], ws: &mut perimo_adapt::ChainWorkspace| {
        let t = chain.forward_kinematics(q, ws).unwrap();
        let r = t.rotation.quaternion();
        (
            [t.translation.x, t.translation.y, t.translation.z],
            [r.i, r.j, r.k, r.w],
        )
    };
    let (p0, o0) = tip(&q, &mut ws);
    let gesture = |kind| GestureFrame {
        left_wrist: [p0[0] + 0.3, p0[1], p0[2] + 0.05],
        left_elbow: [p0[0] + 0.55, p0[1], p0[2] + 0.15],
        right_wrist: [2.0, 2.0, 0.0],
        right_elbow: [2.2, 2.0, 0.0],
        kind,
        target: [p0[0], p0[1] + 0.03, p0[2]],
        hand: None,
    };
    let kinds = [
        GestureKind::TwoFingerPull,
        GestureKind::FistPush,
        GestureKind::OneFingerPoint,
        GestureKind::OpenHand,
    ];
    let frames = kinds.map(gesture);
    let mut prev = p0;
    let mut seen = std::collections::BTreeSet::new();
    let mut allocs = 0u64;
    let mut restores = 0;
    for k in 0..40_000usize {
        let t = (k + 1) as f64 * dt;
        let (p, o) = tip(&q, &mut ws);
        let fb = Feedback {
            time: t,
            tool_position: p,
            tool_orientation: if k == 0 { o0 } else { o },
            tool_velocity: [
                (p[0] - prev[0]) / dt,
                (p[1] - prev[1]) / dt,
                (p[2] - prev[2]) / dt,
            ],
            wrench: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            q,
        };
        prev = p;
        let demo = k.is_multiple_of(4).then(|| {
            (
                [p0[0], p0[1] + 0.06 * (TAU * 0.8 * t).sin(), p0[2]],
                4.0 * dt,
            )
        });
        let coach = matches!(c.phase(), Phase::Reproduce | Phase::Coach) && t > 30.0;
        let g = coach.then(|| &frames[(k / 700) % 4]);
        let inputs = Inputs {
            demo,
            gesture: g,
            markers: None,
        };
        allocs += count(|| c.step(&fb, &inputs, &mut out)).1;
        seen.insert(c.phase());
        if coach && k % 1900 == 0 {
            let (restored, n) = count(|| c.restore_original());
            assert!(restored);
            restores += 1;
            allocs += n;
            // In joint space every joint is the coach's: all weights are back.
            assert_eq!(c.dmp().weights(), c.original().unwrap().weights());
        }
        if let Some(qc) = out.joint_position {
            q = qc;
        }
        assert_ne!(c.phase(), Phase::Hold, "{:?}", c.hold_reason());
    }
    assert!(
        seen.contains(&Phase::Demonstrate)
            && seen.contains(&Phase::Reproduce)
            && seen.contains(&Phase::Coach),
        "{seen:?}"
    );
    assert!(restores >= 2, "restored {restores} times");
    assert_eq!(
        allocs, 0,
        "allocations in the joint-space steps and restores"
    );
}
