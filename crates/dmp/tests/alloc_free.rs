//! The per-cycle calls of `perimo-dmp` allocate nothing after warm-up: a
//! counting global allocator (`perimo_test_support::alloc`, installed in
//! `main.rs`) watches 10 000 steps of each on this test's thread.
#![allow(clippy::needless_range_loop)]

use perimo_dmp::*;
use perimo_test_support::alloc::count;

#[test]
fn control_step_and_regression_allocate_nothing() {
    let mut dmp = PeriodicDmp::new(DmpConfig::new(6, 50), 6.0).unwrap();
    let mut ilwr = Ilwr::for_dmp(&dmp, IlwrConfig::default()).unwrap();
    let mut osc = AdaptiveOscillator::new(OscillatorConfig::default()).unwrap();
    let mut learner = Learner::new(LearnerConfig::new(3, 25)).unwrap();
    let coupling = [0.1; 6];
    let y = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
    let mut sample = [0.0; 3];
    let mut step = |k: usize| {
        let t = k as f64 * 0.002;
        dmp.step(0.002, &coupling).unwrap();
        ilwr.update_imitation(&mut dmp, &y, &y, &y).unwrap();
        for d in 0..6 {
            ilwr.update_with_error(&mut dmp, d, 0.01).unwrap();
        }
        osc.step((6.0 * t).sin(), 0.002).unwrap();
        for (d, s) in sample.iter_mut().enumerate() {
            *s = (5.0 * t + d as f64).sin();
        }
        learner.update(&sample, 0.002).unwrap();
        // Rejected input must not allocate either (errors carry no strings here).
        assert!(dmp.step(0.002, &[f64::NAN; 6]).is_err());
    };
    for k in 0..2000 {
        step(k);
    }
    let ((), n) = count(|| {
        for k in 2000..12_000 {
            step(k);
        }
    });
    assert_eq!(n, 0, "{n} allocations in 10 000 control steps");
}
