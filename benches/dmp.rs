//! Per-cycle cost of the control step: the periodic DMP, its regression, the
//! adaptive oscillator, the streaming learner and the arm's kinematics.
//!
//! ```text
//! cargo bench --bench dmp                      # everything
//! cargo bench --bench dmp -- dmp_step          # one group (criterion filter)
//! ```
//!
//! Criterion reports the mean and median of batches of calls. A control loop
//! at 500 Hz cares about the slowest single call, so after the criterion
//! groups [`worst_case`] times 100 000 individual calls of each operation with
//! `std::time::Instant` and prints median, p99, p99.99 and max (ns) to stderr.
//! Those numbers include one `Instant::now()` pair, whose own cost is printed
//! in the table's header.
//!
//! All inputs are seeded (`StdRng::seed_from_u64`), so every run measures the
//! same work. Each state is warmed up before timing (the learner and the
//! oscillator past their bootstrap, so the timed call is the steady-state one).

use std::f64::consts::TAU;
use std::hint::black_box;
use std::time::Instant;

use perimo_test_support::alloc;
#[path = "common/latency.rs"]
mod samples;
use samples::{Latency, summarise};

#[global_allocator]
static A: alloc::Counting = alloc::Counting;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use perimo_adapt::Chain;
use perimo_dmp::{
    AdaptiveOscillator, DmpConfig, Ilwr, IlwrConfig, Learner, LearnerConfig, OscillatorConfig,
    PeriodicDmp,
};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Control period of the paper's KUKA LWR-4 experiments (500 Hz), s.
const DT: f64 = 0.002;
/// Precomputed inputs are cycled through; a power of two so the index is a mask.
const TABLE: usize = 1024;
/// Individual calls timed per operation by [`worst_case`].
const WORST_CASE_CALLS: usize = 100_000;
/// Damping of J† (m): small, as near-but-not-at singularities in the control loop.
const DAMPING: f64 = 0.01;

fn rng(stream: u64) -> StdRng {
    StdRng::seed_from_u64(0x7065_7269_6d6f ^ stream)
}

/// A DMP with random weights, goal and amplitude, run for two periods so the
/// state is on its limit cycle, not at rest.
fn warm_dmp(dof: usize, n_kernels: usize, seed: u64) -> PeriodicDmp {
    let mut r = rng(seed);
    let mut dmp = PeriodicDmp::new(DmpConfig::new(dof, n_kernels), TAU * 0.8)
        .expect("valid benchmark configuration");
    for w in dmp.weights_mut() {
        *w = r.random_range(-50.0..50.0);
    }
    let goal: Vec<f64> = (0..dof).map(|_| r.random_range(-0.5..0.5)).collect();
    let amp: Vec<f64> = (0..dof).map(|_| r.random_range(0.5..1.5)).collect();
    dmp.set_goal_immediate(&goal).expect("dof-sized goal");
    dmp.set_amplitude_immediate(&amp)
        .expect("dof-sized amplitude");
    for _ in 0..(2.0 * 1.25 / DT) as usize {
        dmp.step(DT, &[]).expect("finite state");
    }
    dmp
}

/// `TABLE` rows of `width` uniform values in `range`, row-major.
fn table(width: usize, range: std::ops::Range<f64>, seed: u64) -> Vec<f64> {
    let mut r = rng(seed);
    (0..TABLE * width)
        .map(|_| r.random_range(range.clone()))
        .collect()
}

/// One period of a noisy two-harmonic 1 Hz signal sampled at `DT`, for `dof`
/// channels (row-major). One period is exactly 500 samples, so cycling
/// through it is seamless.
fn periodic_signal(dof: usize, seed: u64) -> Vec<f64> {
    let f = 1.0;
    let samples = (1.0 / (f * DT)).round() as usize;
    let mut r = rng(seed);
    let mut out = Vec::with_capacity(samples * dof);
    for k in 0..samples {
        let ph = TAU * f * k as f64 * DT;
        for d in 0..dof {
            let a = 0.2 / (d + 1) as f64;
            out.push(
                0.1 * d as f64
                    + a * ph.sin()
                    + 0.3 * a * (2.0 * ph + d as f64).sin()
                    + r.random_range(-1e-3..1e-3),
            );
        }
    }
    out
}

/// [`warm_dmp`] at `omega` rad/s instead of 0.8 Hz.
fn warm_dmp_at(dof: usize, n_kernels: usize, seed: u64, omega: f64) -> PeriodicDmp {
    let mut dmp = warm_dmp(dof, n_kernels, seed);
    dmp.set_frequency_immediate(omega)
        .expect("positive frequency");
    dmp
}

/// The `dmp_step` variants: name, DOFs, kernels, Ω. At 0.8 Hz the linear part
/// is integrated in 5 sub-steps per cycle (Ω α_z dt / 0.1 = 4.8); at
/// Ω = 1 rad/s (pydmps' rhythmic canonical system, benches/peers) in one, as
/// pydmps' single Euler step.
const DMP_STEPS: [(&str, usize, usize, f64); 3] = [
    ("3dof_25kernels", 3, 25, TAU * 0.8),
    ("6dof_50kernels", 6, 50, TAU * 0.8),
    ("6dof_50kernels_omega1", 6, 50, 1.0),
];

fn bench_dmp_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("dmp_step");
    for (name, dof, n, omega) in DMP_STEPS {
        let mut dmp = warm_dmp_at(dof, n, 1, omega);
        let coupling = table(dof, -5.0..5.0, 2);
        let mut k = 0usize;
        g.bench_function(name, |b| {
            b.iter(|| {
                let cpl = &coupling[(k & (TABLE - 1)) * dof..][..dof];
                k = k.wrapping_add(1);
                dmp.step(black_box(DT), black_box(cpl))
                    .expect("finite coupling");
            });
        });
    }
    g.finish();

    // Profile: the kernel activations alone (eq. (4), 50 kernels, h = 2.5 N),
    // which every DMP step evaluates once and the Derived law once more.
    let dmp = warm_dmp(6, 50, 1);
    let mut psi = vec![0.0; 50];
    let phases = table(1, 0.0..TAU, 9);
    let mut k = 0usize;
    c.bench_function("kernels/activations_50", |b| {
        b.iter(|| {
            let p = phases[k & (TABLE - 1)];
            k = k.wrapping_add(1);
            black_box(dmp.kernels().activations(black_box(p), &mut psi))
        });
    });
}

fn bench_ilwr(c: &mut Criterion) {
    let (dof, n) = (6, 50);
    let dmp = warm_dmp(dof, n, 3);
    let ilwr = Ilwr::for_dmp(&dmp, IlwrConfig::default()).expect("sized for the DMP");
    let demo = table(3 * dof, -1.0..1.0, 4);
    let errors = table(1, -0.1..0.1, 5);
    let mut g = c.benchmark_group("ilwr");
    // Each call starts from the same regression state (a fresh clone, made
    // outside the timing): the update of eqs. (13)-(15) changes P_i and w_i.
    let mut k = 0usize;
    g.bench_function("update_imitation_6dof_50kernels", |b| {
        b.iter_batched_ref(
            || {
                k = k.wrapping_add(1);
                (dmp.clone(), ilwr.clone(), k & (TABLE - 1))
            },
            |(dmp, ilwr, row)| {
                let s = &demo[*row * 3 * dof..][..3 * dof];
                ilwr.update_imitation(dmp, &s[..dof], &s[dof..2 * dof], &s[2 * dof..])
                    .expect("finite demonstration")
            },
            BatchSize::SmallInput,
        );
    });
    let mut k = 0usize;
    g.bench_function("update_with_error_6dof_50kernels", |b| {
        b.iter_batched_ref(
            || {
                k = k.wrapping_add(1);
                (dmp.clone(), ilwr.clone(), k & (TABLE - 1))
            },
            |(dmp, ilwr, row)| {
                ilwr.update_with_error(dmp, *row % dof, black_box(errors[*row]))
                    .expect("dof in range, finite error")
            },
            BatchSize::SmallInput,
        );
    });
    g.finish();
}

/// An oscillator locked to `signal` (1 Hz, 1 DOF).
fn warm_oscillator(signal: &[f64]) -> AdaptiveOscillator {
    let mut osc = AdaptiveOscillator::new(OscillatorConfig::default()).expect("default config");
    for &y in signal.iter().cycle().take(20 * signal.len()) {
        osc.step(y, DT).expect("finite signal");
    }
    assert!(osc.converged(), "oscillator did not lock in 20 s");
    osc
}

fn bench_oscillator(c: &mut Criterion) {
    let signal = periodic_signal(1, 6);
    let mut osc = warm_oscillator(&signal);
    let mut k = 0usize;
    c.bench_function("oscillator_step_dt0.002", |b| {
        b.iter(|| {
            let y = signal[k % signal.len()];
            k = k.wrapping_add(1);
            osc.step(black_box(y), black_box(DT)).expect("finite input");
        });
    });
}

/// A learner fed `signal` until its frequency has converged and it encodes.
fn warm_learner(dof: usize, n: usize, signal: &[f64]) -> Learner {
    let mut learner = Learner::new(LearnerConfig::new(dof, n)).expect("valid configuration");
    for s in signal
        .chunks_exact(dof)
        .cycle()
        .take(20 * signal.len() / dof)
    {
        learner.update(s, DT).expect("finite sample");
    }
    assert!(learner.ready(), "learner not ready after 20 s");
    learner
}

fn bench_learner(c: &mut Criterion) {
    let (dof, n) = (3, 25);
    let signal = periodic_signal(dof, 7);
    let rows = signal.len() / dof;
    let mut learner = warm_learner(dof, n, &signal);
    let mut k = 0usize;
    c.bench_function("learner_update_3dof_25kernels", |b| {
        b.iter(|| {
            let s = &signal[(k % rows) * dof..][..dof];
            k = k.wrapping_add(1);
            learner
                .update(black_box(s), black_box(DT))
                .expect("finite sample");
        });
    });
}

fn kuka() -> Chain {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/kuka_lwr4.urdf");
    Chain::from_urdf_file(path, "base_link", "tool_tip").expect("robots/kuka_lwr4.urdf loads")
}

/// `TABLE` joint configurations, uniform within 90 % of the joint limits.
fn joint_table(chain: &Chain, seed: u64) -> Vec<f64> {
    let mut r = rng(seed);
    (0..TABLE)
        .flat_map(|_| chain.joint_limits().to_vec())
        .map(|(lo, hi)| 0.9 * r.random_range(lo..hi))
        .collect()
}

fn bench_kinematics(c: &mut Criterion) {
    let chain = kuka();
    let n = chain.dof();
    let qs = joint_table(&chain, 8);
    let mut ws = chain.workspace();
    let mut g = c.benchmark_group("kuka_lwr4_7dof");
    let mut k = 0usize;
    g.bench_function("forward_kinematics", |b| {
        b.iter(|| {
            let q = &qs[(k & (TABLE - 1)) * n..][..n];
            k = k.wrapping_add(1);
            black_box(
                chain
                    .forward_kinematics(black_box(q), &mut ws)
                    .expect("valid q"),
            );
        });
    });
    g.bench_function("fk_jacobian", |b| {
        b.iter(|| {
            let q = &qs[(k & (TABLE - 1)) * n..][..n];
            k = k.wrapping_add(1);
            black_box(chain.jacobian(black_box(q), &mut ws).expect("valid q")[(0, 0)]);
        });
    });
    g.bench_function("fk_jacobian_damped_pinv", |b| {
        b.iter(|| {
            let q = &qs[(k & (TABLE - 1)) * n..][..n];
            k = k.wrapping_add(1);
            black_box(
                chain
                    .damped_pseudo_inverse(black_box(q), DAMPING, &mut ws)
                    .expect("valid q")[(0, 0)],
            );
        });
    });
    g.finish();
}

// ---------------------------------------------------------------------------
// Worst case: individual calls timed with Instant.

/// Times `calls` individual calls of `op` (after `calls / 10` untimed warm-up
/// calls). The sample buffer is allocated before timing.
fn latency(calls: usize, mut op: impl FnMut(usize)) -> Latency {
    for i in 0..calls / 10 {
        op(i);
    }
    let mut ns = vec![0u64; calls];
    let a0 = alloc::total_allocations();
    for (i, slot) in ns.iter_mut().enumerate() {
        let t0 = Instant::now();
        op(i);
        *slot = t0.elapsed().as_nanos() as u64;
    }
    summarise(ns, alloc::total_allocations() - a0)
}

/// Prints median, p99, p99.99 and max of single calls of every benchmarked
/// operation to stderr. Runs after the criterion groups, whatever the filter.
fn worst_case(_: &mut Criterion) {
    // `cargo bench -- --test` (and `cargo test --benches`) only check that the
    // benchmarks run: a short pass is enough there.
    let args: Vec<String> = std::env::args().collect();
    if args.iter().any(|a| a == "--list") {
        return;
    }
    let calls = if args.iter().any(|a| a == "--test") {
        1_000
    } else {
        WORST_CASE_CALLS
    };
    let timer = latency(calls, |i| {
        black_box(i);
    });
    eprintln!();
    eprintln!(
        "worst case: {calls} single calls each, ns (incl. Instant::now pair: median {} ns)",
        timer.median
    );
    eprintln!(
        "{:<44} {:>8} {:>8} {:>8} {:>8} {:>7}",
        "operation", "median", "p99", "p99.99", "max", "allocs"
    );
    let report = |name: &str, l: Latency| {
        eprintln!(
            "{name:<44} {:>8} {:>8} {:>8} {:>8} {:>7.2}",
            l.median, l.p99, l.p9999, l.max, l.allocs_per_call
        );
    };

    for (name, dof, n, omega) in DMP_STEPS {
        let mut dmp = warm_dmp_at(dof, n, 1, omega);
        let coupling = table(dof, -5.0..5.0, 2);
        report(
            &format!("dmp_step/{name}"),
            latency(calls, |i| {
                let cpl = &coupling[(i & (TABLE - 1)) * dof..][..dof];
                dmp.step(black_box(DT), black_box(cpl))
                    .expect("finite coupling");
            }),
        );
    }

    // The regression is timed in place (state evolving), like in the control
    // loop; the DMP is stepped between calls, untimed, so the phase moves.
    let (dof, n) = (6, 50);
    let mut dmp = warm_dmp(dof, n, 3);
    let mut ilwr = Ilwr::for_dmp(&dmp, IlwrConfig::default()).expect("sized for the DMP");
    let demo = table(3 * dof, -1.0..1.0, 4);
    let errors = table(1, -0.1..0.1, 5);
    let mut ns = vec![0u64; calls];
    // Allocations are counted over the whole loop, the untimed DMP steps
    // included (they allocate nothing either: tests/alloc_free.rs).
    let a0 = alloc::total_allocations();
    for (i, slot) in ns.iter_mut().enumerate() {
        let s = &demo[(i & (TABLE - 1)) * 3 * dof..][..3 * dof];
        let t0 = Instant::now();
        ilwr.update_imitation(&mut dmp, &s[..dof], &s[dof..2 * dof], &s[2 * dof..])
            .expect("finite demonstration");
        *slot = t0.elapsed().as_nanos() as u64;
        dmp.step(DT, &[]).expect("finite state");
    }
    report(
        "ilwr/update_imitation_6dof_50kernels",
        summarise(ns, alloc::total_allocations() - a0),
    );
    let mut ns = vec![0u64; calls];
    let a0 = alloc::total_allocations();
    for (i, slot) in ns.iter_mut().enumerate() {
        let e = errors[i & (TABLE - 1)];
        let t0 = Instant::now();
        ilwr.update_with_error(&mut dmp, i % dof, black_box(e))
            .expect("dof in range, finite error");
        *slot = t0.elapsed().as_nanos() as u64;
        dmp.step(DT, &[]).expect("finite state");
    }
    report(
        "ilwr/update_with_error_6dof_50kernels",
        summarise(ns, alloc::total_allocations() - a0),
    );

    let signal = periodic_signal(1, 6);
    let mut osc = warm_oscillator(&signal);
    report(
        "oscillator_step_dt0.002",
        latency(calls, |i| {
            osc.step(black_box(signal[i % signal.len()]), DT)
                .expect("finite input");
        }),
    );

    let (dof, n) = (3, 25);
    let signal = periodic_signal(dof, 7);
    let rows = signal.len() / dof;
    let mut learner = warm_learner(dof, n, &signal);
    report(
        "learner_update_3dof_25kernels",
        latency(calls, |i| {
            let s = &signal[(i % rows) * dof..][..dof];
            learner.update(black_box(s), DT).expect("finite sample");
        }),
    );

    let chain = kuka();
    let n = chain.dof();
    let qs = joint_table(&chain, 8);
    let mut ws = chain.workspace();
    report(
        "kuka_lwr4_7dof/forward_kinematics",
        latency(calls, |i| {
            let q = &qs[(i & (TABLE - 1)) * n..][..n];
            black_box(chain.forward_kinematics(q, &mut ws).expect("valid q"));
        }),
    );
    report(
        "kuka_lwr4_7dof/fk_jacobian",
        latency(calls, |i| {
            let q = &qs[(i & (TABLE - 1)) * n..][..n];
            black_box(chain.jacobian(q, &mut ws).expect("valid q")[(0, 0)]);
        }),
    );
    report(
        "kuka_lwr4_7dof/fk_jacobian_damped_pinv",
        latency(calls, |i| {
            let q = &qs[(i & (TABLE - 1)) * n..][..n];
            black_box(
                chain
                    .damped_pseudo_inverse(q, DAMPING, &mut ws)
                    .expect("valid q")[(0, 0)],
            );
        }),
    );
}

criterion_group!(
    benches,
    bench_dmp_step,
    bench_ilwr,
    bench_oscillator,
    bench_learner,
    bench_kinematics,
    worst_case
);
criterion_main!(benches);
