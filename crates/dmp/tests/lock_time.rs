//! How soon the streaming learner locks to a drifting person and ends the
//! demonstration (issue 17): the oscillator's frequency within 1 % of the
//! person's instantaneous one from then to the end of the demonstration,
//! counted in the person's periods from the first sample, as
//! `demo_periods_to_lock` of `perimo wipe`'s metrics.json. The person is
//! the simulator's (3 % drift over 20 s, 1 mm noise, 120 Hz motion
//! capture, a ±8 cm left–right stroke), at other frequencies, drift phases
//! and stroke shapes too. The benchmark (benches/time_to_task.py) holds the
//! issue's target, 5 periods at 0.8 Hz; these bounds are a little looser.

use crate::common::Noise;
use perimo_dmp::{Learner, LearnerConfig};
use std::f64::consts::TAU;

struct Person {
    f0: f64,
    drift_phase: f64,
    /// Second-harmonic share of the stroke (0: a sine).
    second: f64,
}

impl Person {
    const DRIFT: f64 = 0.03;
    const DRIFT_PERIOD_S: f64 = 20.0;

    fn frequency(&self, t: f64) -> f64 {
        let w = TAU / Self::DRIFT_PERIOD_S;
        self.f0 * (1.0 + Self::DRIFT * (w * t + self.drift_phase).sin())
    }

    /// Unwrapped phase, rad, 0 at t = 0.
    fn phase(&self, t: f64) -> f64 {
        let w = TAU / Self::DRIFT_PERIOD_S;
        let p = self.drift_phase;
        TAU * self.f0 * (t + Self::DRIFT * (p.cos() - (w * t + p).cos()) / w)
    }

    fn stroke(&self, t: f64) -> f64 {
        let th = self.phase(t);
        0.08 * (th.sin() + self.second * (2.0 * th).sin()) / (1.0 + self.second)
    }
}

/// (periods to lock, periods until the learner was ready), the person's.
fn lock_and_ready(person: &Person, seed: u64) -> (Option<f64>, Option<f64>) {
    let mut cfg = LearnerConfig::new(3, 40);
    cfg.ilwr.forgetting_factor = 0.995; // the controller's
    let mut learner = Learner::new(cfg).unwrap();
    let mut noise = Noise::new(seed, 0.001);
    let dt = 1.0 / 120.0;
    let mut locked_since: Option<f64> = None;
    for k in 0..(60.0 / dt) as usize {
        let t = k as f64 * dt;
        let y = [
            0.55 + noise.sample(),
            person.stroke(t) + noise.sample(),
            0.18 + noise.sample(),
        ];
        learner.update(&y, dt).unwrap();
        let truth = person.frequency(t);
        let within = (learner.frequency() / TAU - truth).abs() <= 0.01 * truth;
        let periods = person.phase(t) / TAU;
        match (within, locked_since) {
            (true, None) => locked_since = Some(periods),
            (false, _) => locked_since = None,
            _ => {}
        }
        if learner.ready() {
            return (locked_since, Some(periods));
        }
    }
    (locked_since, None)
}

#[test]
fn locks_to_a_drifting_person_within_a_few_periods() {
    // (frequency, bounds on the lock for a sine and for a stroke with a
    // second harmonic, bound on the end of the demonstration), periods.
    // Measured: 0.8 Hz 2.0–4.0 (sine), 5.0–6.9 (harmonic), ready after
    // 6.2–8.2; 1.2 Hz 2.1–3.1, 4.6–5.3, 4.2–8.2; 0.5 Hz 3.0–5.4, 6.3–8.9,
    // 4.2–11.2. At 0.5 Hz the 3 % drift over 20 s changes the frequency by
    // up to 1.9 % a period, which the 1 % takes longer to hold.
    for &(f0, sine_bound, harmonic_bound, ready_bound) in &[
        (0.8, 5.0, 7.5, 9.5),
        (1.2, 5.0, 7.5, 9.5),
        (0.5, 6.5, 9.5, 12.5),
    ] {
        for (i, &drift_phase) in [0.0, 1.5, 3.0, 4.5].iter().enumerate() {
            for &second in &[0.0, 0.3] {
                let person = Person {
                    f0,
                    drift_phase,
                    second,
                };
                let seed = 1 + i as u64;
                let (lock, ready) = lock_and_ready(&person, seed);
                let tag = format!(
                    "{f0} Hz, drift phase {drift_phase}, second harmonic {second}: lock {lock:?}, ready {ready:?}"
                );
                eprintln!("{tag}");
                assert!(ready.is_some_and(|r| r <= ready_bound), "{tag}");
                let bound = if second == 0.0 {
                    sine_bound
                } else {
                    harmonic_bound
                };
                assert!(lock.is_some_and(|l| l <= bound), "{tag}");
            }
        }
    }
}
