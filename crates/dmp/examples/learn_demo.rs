//! Learns a wiping motion online from a synthetic motion-capture demonstration.
//!
//! ```text
//! cargo run --release -p perimo-dmp --example learn_demo
//! ```
//!
//! The demonstration is a 3-DOF tool position sampled at 100 Hz with 1 mm
//! (σ) Gaussian noise: a left–right sweep along x at about 0.8 Hz with a
//! second harmonic, a little y motion, z nearly constant; the frequency drifts
//! by +4 % over the recording, as a person's does. A [`Learner`] streams it
//! sample by sample (the adaptive oscillator of eqs. (6)–(11) finds Ω and φ,
//! the incremental regression of eqs. (12)–(15) fits the DMP weights).
//!
//! The report: the frequency estimate at each period until it converged, the
//! true and found frequency, the time to converge, the reconstruction error per
//! DOF (the learned DMP's limit cycle against the noise-free motion over the
//! last period, at the oscillator's phase) and a save/load round trip of the
//! skill file.

use std::error::Error;
use std::f64::consts::TAU;

use perimo_dmp::{Learner, LearnerConfig, Skill};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};

/// Motion-capture sample period, s (100 Hz).
const DT: f64 = 0.01;
/// Length of the demonstration, s.
const DURATION: f64 = 30.0;
/// Frequency at the start, Hz; it drifts linearly by `DRIFT` (relative) to the end.
const F0: f64 = 0.8;
const DRIFT: f64 = 0.04;
/// Motion-capture noise, m (standard deviation, each axis).
const NOISE: f64 = 0.001;
/// Kernels per DOF.
const KERNELS: usize = 25;
const AXES: [&str; 3] = ["x", "y", "z"];

/// True frequency at time `t`, Hz.
fn frequency(t: f64) -> f64 {
    F0 * (1.0 + DRIFT * t / DURATION)
}

/// True phase at time `t`, rad: the integral of `2π f`.
fn phase(t: f64) -> f64 {
    TAU * F0 * (t + DRIFT * t * t / (2.0 * DURATION))
}

/// Noise-free tool position at phase `p`, m: a 30 cm sweep along x with a
/// second harmonic, ±2 cm along y (a flat figure eight), ±2 mm along z.
fn wipe(p: f64) -> [f64; 3] {
    [
        0.55 + 0.15 * p.sin() + 0.03 * (2.0 * p + 0.5).sin(),
        0.02 * (2.0 * p).sin(),
        0.30 + 0.002 * (p + 1.0).sin(),
    ]
}

fn main() -> Result<(), Box<dyn Error>> {
    let mut rng = StdRng::seed_from_u64(2016);
    let noise = Normal::new(0.0, NOISE)?;
    let samples = (DURATION / DT).round() as usize;

    let mut learner = Learner::new(LearnerConfig::new(3, KERNELS))?;
    // Per sample: the time, the noise-free position and the oscillator's phase
    // at which it was learned (for the reconstruction below).
    let mut record = Vec::with_capacity(samples);
    println!(
        "perimo learn_demo: wiping, 3 DOF, {DURATION} s at {:.0} Hz, {:.0} mm noise, \
         f {F0:.3} -> {:.3} Hz",
        1.0 / DT,
        NOISE * 1e3,
        frequency(DURATION)
    );
    println!("  period  t [s]  estimate [Hz]  true [Hz]");
    let mut periods_seen = 0;
    let mut reported_converged = false;
    for k in 1..=samples {
        let t = k as f64 * DT;
        let truth = wipe(phase(t));
        let sample = truth.map(|v| v + noise.sample(&mut rng));
        record.push((t, truth, learner.oscillator().phase()));
        learner.update(&sample, DT)?;
        let periods = learner.oscillator().periods();
        if periods > periods_seen && !reported_converged {
            periods_seen = periods;
            let status = if learner.converged() {
                reported_converged = true;
                "  converged"
            } else if learner.oscillator().bootstrapping() {
                "  (bootstrap)"
            } else {
                ""
            };
            println!(
                "  {periods:>6} {t:>6.2} {:>14.4} {:>10.4}{status}",
                learner.oscillator().frequency_hz(),
                frequency(t)
            );
        }
    }

    let f_found = learner.oscillator().frequency_hz();
    let f_true = frequency(DURATION);
    println!(
        "frequency      true {f_true:.4} Hz at the end, found {f_found:.4} Hz (error {:+.2} %)",
        100.0 * (f_found - f_true) / f_true
    );
    match learner.converged_at() {
        Some(tc) => println!(
            "converged      after {tc:.2} s = {:.1} periods of the demonstration \
             (drive DOF {})",
            phase(tc) / TAU,
            learner.drive_dof().map_or("?", |d| AXES[d])
        ),
        None => println!("converged      NOT within {DURATION} s"),
    }

    // Reconstruction: the learned DMP's limit cycle, sampled at the phase the
    // oscillator had at each sample of the last period, against the truth.
    let skill = learner.skill();
    let dmp = skill.to_dmp()?;
    let n_cycle = 1000;
    let mut cycle = vec![0.0; n_cycle * 3];
    dmp.limit_cycle(3, &mut cycle)?;
    let last_period = 1.0 / f_true;
    let (mut sq, mut lo, mut hi) = ([0.0; 3], [f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    let mut count = 0;
    for &(t, truth, phi) in record.iter().filter(|r| DURATION - r.0 < last_period) {
        debug_assert!(t <= DURATION);
        let pos = phi / TAU * n_cycle as f64;
        let i0 = pos.floor() as usize % n_cycle;
        let i1 = (i0 + 1) % n_cycle;
        let frac = pos - pos.floor();
        for d in 0..3 {
            let y = cycle[i0 * 3 + d] * (1.0 - frac) + cycle[i1 * 3 + d] * frac;
            sq[d] += (y - truth[d]).powi(2);
            lo[d] = lo[d].min(truth[d]);
            hi[d] = hi[d].max(truth[d]);
        }
        count += 1;
    }
    println!("reconstruction over the last period (DMP limit cycle vs. noise-free motion):");
    println!("  DOF  amplitude [mm]  RMS error [mm]  RMS error [% of amplitude]");
    for d in 0..3 {
        let amp = 0.5 * (hi[d] - lo[d]);
        let rms = (sq[d] / f64::from(count)).sqrt();
        println!(
            "  {:<3}  {:>14.1}  {:>14.2}  {:>26.1}",
            AXES[d],
            amp * 1e3,
            rms * 1e3,
            100.0 * rms / amp
        );
    }

    let path = std::env::temp_dir().join(format!("perimo_learn_demo_{}.json", std::process::id()));
    skill.save(&path)?;
    let bytes = std::fs::metadata(&path)?.len();
    let loaded = Skill::load(&path)?;
    std::fs::remove_file(&path)?;
    println!(
        "skill          {} DOF x {} kernels, saved {bytes} bytes to {}, loaded back: {}",
        skill.dmp.dof,
        skill.dmp.n_kernels,
        path.display(),
        if loaded == skill {
            "identical"
        } else {
            "DIFFERENT"
        }
    );
    if loaded != skill {
        return Err("the skill loaded back differs from the one saved".into());
    }
    Ok(())
}
