//! Fig. 10's return to the original pattern, on the controller alone: a
//! point robot wipes an elastic table, a coach pushes part of the motion
//! away, and [`Controller::restore_original`] brings the learned pattern
//! back in the surface's plane while the force adaptation along z keeps
//! what it learned.

use perimo_adapt::Method;
use perimo_controller::{Controller, ControllerConfig, Inputs, Output, Phase};
use perimo_test_support::fixtures::{ElasticTable, wipe_demo};
use std::f64::consts::TAU;

const TABLE: ElasticTable = ElasticTable {
    friction: 0.3,
    ..ElasticTable::at(0.1)
};
const DT: f64 = 0.002;

/// A point robot that is where it is told, on [`TABLE`].
struct Run {
    c: Controller,
    out: Output,
    pos: [f64; 3],
    vel: [f64; 3],
    k: usize,
}

impl Run {
    fn new() -> Self {
        Self {
            c: Controller::new(ControllerConfig::new(Method::Derived, 500.0)).unwrap(),
            out: Output::default(),
            pos: [0.55, 0.0, 0.15],
            vel: [0.0; 3],
            k: 0,
        }
    }

    /// One cycle, the coach pushing along +x with `push(fraction of the period)` N.
    fn step(&mut self, push: &dyn Fn(f64) -> f64) {
        let t = (self.k + 1) as f64 * DT;
        let inputs = Inputs {
            demo: wipe_demo(self.k, DT, 0.13),
            ..Inputs::default()
        };
        let f = push(self.c.dmp().phase() / TAU);
        let fb = TABLE.feedback(t, self.pos, self.vel, f);
        self.c.step(&fb, &inputs, &mut self.out);
        let new = self.out.command.position;
        self.vel = [
            (new[0] - self.pos[0]) / DT,
            (new[1] - self.pos[1]) / DT,
            (new[2] - self.pos[2]) / DT,
        ];
        self.pos = new;
        self.k += 1;
        assert_ne!(self.c.phase(), Phase::Hold, "{:?}", self.c.hold_reason());
        assert!(self.k < 500_000, "the run never got there");
    }

    /// Runs `n` whole DMP periods.
    fn periods(&mut self, n: u64, push: &dyn Fn(f64) -> f64) {
        let end = self.c.dmp().periods() + n;
        while self.c.dmp().periods() < end {
            self.step(push);
        }
    }

    /// Runs until the controller adapts to the table, then `n` periods more.
    fn adapt(&mut self, n: u64) {
        while self.c.phase() != Phase::Adapt {
            self.step(&|_| 0.0);
        }
        self.periods(n, &|_| 0.0);
    }
}

/// The DMP's limit cycle, 200 samples of (x, y, z), settled from phase 0
/// (so that two cycles are sampled at exactly the same phases).
fn cycle(c: &Controller) -> Vec<[f64; 3]> {
    let mut buf = vec![0.0; 3 * 200];
    let mut dmp = c.dmp().clone();
    dmp.set_phase(0.0).unwrap();
    dmp.limit_cycle(3, &mut buf).unwrap();
    buf.chunks(3).map(|r| [r[0], r[1], r[2]]).collect()
}

/// The largest distance between two limit cycles in the table's plane (x, y), m.
fn planar_distance(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
        .fold(0.0, f64::max)
}

/// 15 N along +x at 15–35 % of the period (the push of Fig. 9).
fn push(frac: f64) -> f64 {
    if (0.15..0.35).contains(&frac) {
        15.0
    } else {
        0.0
    }
}

#[test]
fn there_is_nothing_to_restore_before_the_skill_runs() {
    let mut r = Run::new();
    assert!(r.c.original().is_none());
    let w = r.c.dmp().weights().to_vec();
    assert!(!r.c.restore_original());
    assert_eq!(r.c.dmp().weights(), &w[..]);
    // Still demonstrating after a second of it.
    for _ in 0..500 {
        r.step(&|_| 0.0);
    }
    assert_eq!(r.c.phase(), Phase::Demonstrate);
    assert!(!r.c.restore_original());
    assert!(r.c.original().is_none());
}

#[test]
fn a_restore_undoes_the_coaching_and_keeps_the_adaptation() {
    let mut r = Run::new();
    r.adapt(6);
    let before = cycle(&r.c);
    let original = r.c.original().expect("the skill runs").clone();
    // The original is the skill at the first contact: since then nothing but
    // a coach changes x, y.
    assert_eq!(
        &original.weights()[..2 * r.c.dmp().n_kernels()],
        &r.c.dmp().weights()[..2 * r.c.dmp().n_kernels()]
    );
    r.periods(4, &push);
    r.periods(1, &|_| 0.0);
    let coached = cycle(&r.c);
    let change = planar_distance(&before, &coached);
    assert!(change >= 0.010, "the push changed the motion by {change} m");
    let z_weights = r.c.dmp().weights_of(2).to_vec();
    assert!(r.c.restore_original());
    // The force law's DOF keeps its weights, the coached ones are the original's.
    assert_eq!(r.c.dmp().weights_of(2), &z_weights[..]);
    let n = r.c.dmp().n_kernels();
    assert_eq!(&r.c.dmp().weights()[..2 * n], &original.weights()[..2 * n]);
    let restored = cycle(&r.c);
    let now = planar_distance(&before, &restored);
    eprintln!("the push moved the motion {change:.4} m; restored: {now:.1e} m from the original");
    assert!(now < 1e-9, "restored: {now} m from the original");
    // It stays restored while the motion runs on and adapts, and the
    // contact holds.
    r.periods(3, &|_| 0.0);
    let later = planar_distance(&before, &cycle(&r.c));
    assert!(later < 1e-3, "3 periods later: {later} m from the original");
    assert!(matches!(r.c.phase(), Phase::Adapt | Phase::Coach));
    // Restoring twice is restoring once.
    assert!(r.c.restore_original());
    assert!(planar_distance(&before, &cycle(&r.c)) < 1e-3);
}
