//! One control cycle of every adaptation and coaching law allocates nothing
//! after warm-up (a counting global allocator, installed in `main.rs`, over
//! 10 000 cycles of this test's thread).

use perimo_adapt::*;
use perimo_dmp::{DmpConfig, Ilwr, IlwrConfig, PeriodicDmp};
use perimo_test_support::alloc::count;

#[test]
fn every_law_cycle_allocates_nothing() {
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/kuka_lwr4.urdf");
    let chain = Chain::from_urdf_file(urdf, "base_link", "tool_tip").unwrap();
    let mut jmap = JointSpaceMap::new(chain, 0.01).unwrap();
    let mut setups: Vec<_> = Method::ALL
        .iter()
        .map(|&m| {
            let dmp = PeriodicDmp::new(DmpConfig::new(3, 50), 3.0).unwrap();
            let ilwr = Ilwr::for_dmp(&dmp, IlwrConfig::default()).unwrap();
            let law = ForceAdaptation::new(AdaptationConfig::new(3, m), 3).unwrap();
            (dmp, ilwr, law)
        })
        .collect();
    let force_coach = ForceCoaching::new(3);
    let pos_coach = PositionErrorCoaching::new(3);
    let markers = MarkerField::default();
    let mut gesture = GestureCoach::new(GestureConfig::new(3), 3).unwrap();
    let frames: Vec<GestureFrame> = [
        GestureKind::None,
        GestureKind::TwoFingerPull,
        GestureKind::FistPush,
        GestureKind::OneFingerPoint,
        GestureKind::OpenHand,
    ]
    .iter()
    .map(|&kind| GestureFrame {
        left_wrist: [0.5, 0.3, 0.1],
        left_elbow: [0.5, 0.6, 0.1],
        right_wrist: [0.8, 0.3, 0.1],
        right_elbow: [0.8, 0.6, 0.1],
        kind,
        target: [0.55, 0.05, 0.1],
        hand: None,
    })
    .collect();
    let mut e = [0.0; 3];
    let mut c_q = [0.0; 7];
    let q = [0.1, 0.6, -0.2, -1.2, 0.1, 0.9, 0.2];
    let mut cycle = |k: usize| {
        let fz = 3.0 + 6.0 * ((k as f64) * 0.01).sin().abs(); // in and out of the desired force
        let fz = if k % 500 < 20 { 0.0 } else { fz }; // and contact lost now and then
        for (dmp, ilwr, law) in setups.iter_mut() {
            let force = ForceSample {
                measured: &[5.0, -1.0, fz],
                desired: &[0.0, 0.0, 6.0],
            };
            let y = [dmp.y()[0], dmp.y()[1], dmp.y()[2]];
            let yd = [dmp.velocity(0), dmp.velocity(1), dmp.velocity(2)];
            let frame = &frames[(k / 300) % frames.len()];
            gesture
                .update(
                    dmp,
                    if k % 1000 < 700 { Some(frame) } else { None },
                    &y,
                    &yd,
                )
                .unwrap();
            let coupling = [
                gesture.coupling()[0],
                gesture.coupling()[1],
                gesture.coupling()[2],
            ];
            law.update(dmp, ilwr, &force, &coupling, 0.002).unwrap();
            force_coach.error(force.measured, &mut e).unwrap();
            apply_coaching(dmp, ilwr, &e).unwrap();
            pos_coach.error(&y, law.command(), &mut e).unwrap();
            apply_coaching(dmp, ilwr, &e).unwrap();
            let _ = markers
                .error(&y, &[[0.5, 0.02, 0.12], [0.5, 0.03, 0.1]])
                .unwrap();
            jmap.map(&q, &coupling, &mut c_q).unwrap();
        }
    };
    for k in 0..2000 {
        cycle(k);
    }
    let ((), n) = count(|| {
        for k in 2000..12_000 {
            cycle(k);
        }
    });
    assert_eq!(
        n, 0,
        "{n} allocations in 10 000 cycles of the three laws and the coaching laws"
    );
}
