//! Times `PeriodicDmp::step` for 6 DOF × 50 kernels at 0.8 Hz (the setup of
//! `dmp_step/6dof_50kernels` in benches/dmp.rs) by the thread's own CPU time,
//! so that other processes on a loaded machine count less than in wall time.
//!
//! ```text
//! cargo run --release -p perimo-dmp --example step_timing              # 7 rounds of 2·10⁶ steps
//! cargo run --release -p perimo-dmp --example step_timing -- 11 4000000
//! cargo run --release -p perimo-dmp --example step_timing -- count 100000   # for callgrind
//! ```
//!
//! Prints the minimum and median over rounds of the CPU time per step (ns,
//! from `/proc/thread-self/schedstat`; wall time where that is missing), and
//! the final state (to compare two builds' results).

use perimo_dmp::{DmpConfig, PeriodicDmp};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::f64::consts::TAU;
use std::hint::black_box;
use std::time::Instant;

const DT: f64 = 0.002;

/// The thread's CPU time so far, ns, if the kernel reports it.
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

fn setup() -> (PeriodicDmp, Vec<f64>) {
    let (dof, n) = (6, 50);
    let mut r = StdRng::seed_from_u64(0x7065_7269_6d6f ^ 1);
    let mut dmp = PeriodicDmp::new(DmpConfig::new(dof, n), TAU * 0.8).expect("valid");
    for w in dmp.weights_mut() {
        *w = r.random_range(-50.0..50.0);
    }
    let goal: Vec<f64> = (0..dof).map(|_| r.random_range(-0.5..0.5)).collect();
    let amp: Vec<f64> = (0..dof).map(|_| r.random_range(0.5..1.5)).collect();
    dmp.set_goal_immediate(&goal).expect("goal");
    dmp.set_amplitude_immediate(&amp).expect("amplitude");
    for _ in 0..(2.0 * 1.25 / DT) as usize {
        dmp.step(DT, &[]).expect("finite");
    }
    let coupling: Vec<f64> = (0..1024 * dof).map(|_| r.random_range(-5.0..5.0)).collect();
    (dmp, coupling)
}

fn run(dmp: &mut PeriodicDmp, coupling: &[f64], steps: usize) {
    for k in 0..steps {
        let cpl = &coupling[(k & 1023) * 6..][..6];
        dmp.step(black_box(DT), black_box(cpl)).expect("finite");
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (mut dmp, coupling) = setup();
    if args.first().map(String::as_str) == Some("count") {
        let steps = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(100_000);
        run(&mut dmp, &coupling, steps);
        println!("y {:?}", dmp.y());
        return;
    }
    let rounds: usize = args.first().and_then(|s| s.parse().ok()).unwrap_or(7);
    let steps: usize = args
        .get(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2_000_000);
    let mut per_step = Vec::with_capacity(rounds);
    for _ in 0..rounds {
        let (c0, t0) = (thread_cpu_ns(), Instant::now());
        run(&mut dmp, &coupling, steps);
        let ns = match (c0, thread_cpu_ns()) {
            (Some(a), Some(b)) => (b - a) as f64,
            _ => t0.elapsed().as_nanos() as f64,
        };
        per_step.push(ns / steps as f64);
    }
    per_step.sort_by(f64::total_cmp);
    println!(
        "step 6x50: min {:.1} ns, median {:.1} ns over {rounds} rounds of {steps} (thread CPU time)",
        per_step[0],
        per_step[rounds / 2]
    );
    println!("y {:?}", dmp.y());
}
