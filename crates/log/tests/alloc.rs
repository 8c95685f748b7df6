//! Formatting a message allocates nothing (issue 19): a counting global
//! allocator watches this test's thread while a warm `McapLogger` writes
//! records of every kind but transitions (whose message is a `String`).
//! What is left is the MCAP writer's own (its message indexes grow, a
//! closed chunk starts new ones): 610 allocations for 18,243 messages,
//! where the `serde_json::Value` builders made 782,047 (43 a message).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use perimo_adapt::{GestureKind, Hand};
use perimo_controller::{MAX_JOINTS, Phase};
use perimo_log::*;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: every call is forwarded to `System`; the counter is a
// thread-local `Cell` of a `Copy` integer, which allocates nothing.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
        // SAFETY: the caller's contract is `System`'s.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

/// One control cycle's records at time `t` (and, every `k % 50 == 0`, the
/// slower ones), as `perimo wipe` pushes them.
fn cycle(k: u64, out: &mut Vec<LogRecord>) {
    let t = k * 1_000_000;
    let x = (k as f64 * 0.01).sin();
    out.push(LogRecord::ToolPose(PoseRecord {
        timestamp_ns: t,
        position: [0.5, x, 0.2],
        orientation: [0.0, 0.0, 0.0, 1.0],
    }));
    out.push(LogRecord::DesiredPose(PoseRecord {
        timestamp_ns: t,
        position: [0.5, x, 0.19],
        orientation: [0.0, 0.0, 0.0, 1.0],
    }));
    out.push(LogRecord::JointState(JointStateRecord {
        timestamp_ns: t,
        dof: 7,
        position: [x; MAX_JOINTS],
        velocity: [0.1; MAX_JOINTS],
    }));
    out.push(LogRecord::Force(ForceRecord {
        timestamp_ns: t,
        measured: [0.0, 0.0, -5.5 - x],
        desired: [0.0, 0.0, -6.0],
    }));
    out.push(LogRecord::Phase(PhaseRecord {
        timestamp_ns: t,
        controller_phase: Phase::Adapt,
        phi: x,
        omega: 6.3,
        period_index: k / 1000,
    }));
    if k.is_multiple_of(50) {
        out.push(LogRecord::Adaptation(AdaptationRecord {
            timestamp_ns: t,
            force_error: x,
            offset: [0.0, 0.0, x],
            feedback_share: 0.5,
        }));
        out.push(LogRecord::Coach(CoachRecord {
            timestamp_ns: t,
            source: CoachSource::Push,
            gesture: GestureKind::None,
            hand: Some(Hand::Left),
            target: [0.6, 0.1, 0.3],
            force: [1.0, 0.0, x],
        }));
        let mut links = [[0.0; 3]; MAX_SCENE_LINKS];
        for (i, l) in links.iter_mut().enumerate() {
            *l = [0.05 * i as f64, x, 0.1 * i as f64];
        }
        out.push(LogRecord::Scene(SceneRecord {
            timestamp_ns: t,
            link_count: 9,
            links,
            surface: Some(SurfaceRecord {
                center: [0.6, 0.0, 0.0],
                orientation: [0.0, 0.0, 0.0, 1.0],
                size: [0.8, 0.8, 0.02],
            }),
        }));
        out.push(LogRecord::DmpWeights(WeightsRecord {
            timestamp_ns: t,
            period_index: k / 1000,
            dof: 1,
            count: 50,
            weights: [x; MAX_LOG_WEIGHTS],
        }));
    }
    if k % 1000 < 100 {
        // A learned path of 100 points, once per simulated second.
        out.push(LogRecord::PathPoint(PathPointRecord {
            timestamp_ns: t,
            index: (k % 1000) as u16,
            count: 100,
            point: [0.5, x, 0.2],
        }));
    }
}

const URDF: &str = r#"<robot name="two">
  <link name="base"/><link name="upper"/><link name="tip"/>
  <joint name="a" type="revolute"><parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="t" type="fixed"><parent link="upper"/><child link="tip"/>
    <origin xyz="0.2 0 0"/></joint>
</robot>"#;

#[test]
fn messages_cost_well_under_one_allocation_each() {
    let dir = std::env::temp_dir().join(format!("perimo-log-alloc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for robot in [false, true] {
        let path = dir.join(format!("alloc-{robot}.mcap"));
        let options = McapLoggerOptions {
            robot: robot.then(|| RobotDescription {
                urdf: URDF.into(),
                file_name: "two.urdf".into(),
            }),
            ..McapLoggerOptions::default()
        };
        let mut logger = McapLogger::create_with_options(&path, options).unwrap();
        let mut records = Vec::with_capacity(4096);
        // Warm up: the first seconds grow the buffers and indexes.
        for k in 0..3000 {
            records.clear();
            cycle(k, &mut records);
            for r in &records {
                logger.write(r).unwrap();
            }
        }
        let before_messages = logger.stats().messages;
        let mut allocated = 0;
        for k in 3000..6000 {
            records.clear();
            cycle(k, &mut records);
            let before = allocations();
            for r in &records {
                logger.write(r).unwrap();
            }
            allocated += allocations() - before;
        }
        let messages = logger.stats().messages - before_messages;
        logger.finish().unwrap();
        std::fs::remove_file(&path).unwrap();
        assert!(messages > 18_000, "{messages} messages");
        // The MCAP writer's own: its indexes, and the chunks the 0.5 s
        // flush closes (6 here).
        assert!(
            allocated * 20 < messages,
            "{allocated} allocations for {messages} messages (robot: {robot})"
        );
    }
}
