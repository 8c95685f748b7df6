//! Simulated people: a demonstrator for learning and two kinds of coach.

use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};

use crate::error::SimError;
use perimo_adapt::{GestureFrame, GestureKind, Hand};

/// The wiping pattern a demonstrator draws with the sponge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum WipingPattern {
    /// Back and forth along y: `(cx, cy + A_y sin φ, cz)`.
    LeftRight,
    /// An ellipse: `(cx + A_x cos φ, cy + A_y sin φ, cz)`.
    Circle,
    /// A figure eight: `(cx + A_x sin 2φ, cy + A_y sin φ, cz)`.
    FigureEight,
}

/// A person moving the sponge through a periodic pattern, tracked by motion
/// capture (paper §5.2: Optitrack markers on the sponge).
///
/// The frequency drifts slowly, `f(t) = f₀ (1 + δ sin(2π t / T_d))`, so the
/// phase is `φ(t) = 2π f₀ (t + δ T_d (1 − cos(2π t / T_d)) / 2π)` in closed
/// form; samples carry white Gaussian noise.
///
/// # Example
/// ```
/// use perimo_sim::{Demonstrator, WipingPattern};
/// let mut d = Demonstrator::new(WipingPattern::LeftRight, [0.55, 0.0, 0.15], [0.0, 0.1], 1.0).unwrap();
/// let rec = d.record(2.0);
/// assert_eq!(rec.positions.len(), 240); // 120 Hz mocap
/// ```
#[derive(Debug, Clone)]
pub struct Demonstrator {
    /// The pattern.
    pub pattern: WipingPattern,
    /// Centre of the motion (m, base frame).
    pub center: [f64; 3],
    /// Amplitudes (A_x, A_y) (m).
    pub amplitude: [f64; 2],
    /// Mean frequency f₀ (Hz), human: 0.5–1.5.
    pub frequency_hz: f64,
    /// Relative frequency drift δ (0.05 = ±5 %).
    pub frequency_drift: f64,
    /// Period of the drift T_d (s).
    pub drift_period_s: f64,
    /// Standard deviation of the measurement noise per axis (m).
    pub noise_std_m: f64,
    /// Motion-capture sample rate (Hz).
    pub sample_rate_hz: f64,
    rng: StdRng,
    noise: Normal<f64>,
}

/// A recorded demonstration, sampled at the motion-capture rate.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recording {
    /// Sample times (s).
    pub times: Vec<f64>,
    /// Measured sponge positions (m, base frame).
    pub positions: Vec<[f64; 3]>,
    /// True instantaneous frequency at each sample (Hz).
    pub frequencies_hz: Vec<f64>,
}

impl Demonstrator {
    /// A demonstrator with 3 % drift over 20 s, 1 mm noise, 120 Hz mocap, seed 0.
    ///
    /// # Errors
    /// [`SimError::OutOfRange`] if the frequency is not in 0.05–5 Hz or an
    /// amplitude is negative or larger than 1 m, [`SimError::NonFinite`].
    pub fn new(
        pattern: WipingPattern,
        center: [f64; 3],
        amplitude: [f64; 2],
        frequency_hz: f64,
    ) -> Result<Self, SimError> {
        crate::config::finite("demonstrator.center", &center)?;
        for a in amplitude {
            crate::config::range("demonstrator.amplitude", a, 0.0, 1.0)?;
        }
        crate::config::range("demonstrator.frequency_hz", frequency_hz, 0.05, 5.0)?;
        Ok(Self {
            pattern,
            center,
            amplitude,
            frequency_hz,
            frequency_drift: 0.03,
            drift_period_s: 20.0,
            noise_std_m: 0.001,
            sample_rate_hz: 120.0,
            rng: StdRng::seed_from_u64(0),
            noise: Normal::new(0.0, 0.001).expect("0.001 is a valid standard deviation"),
        })
    }

    /// Sets drift δ and its period, noise and sample rate, and reseeds.
    ///
    /// # Errors
    /// [`SimError::OutOfRange`] for δ ∉ [0, 0.5], T_d ≤ 0, noise ∉ [0, 0.1] m,
    /// rate ∉ [10, 1000] Hz.
    pub fn with_imperfections(
        mut self,
        frequency_drift: f64,
        drift_period_s: f64,
        noise_std_m: f64,
        sample_rate_hz: f64,
        seed: u64,
    ) -> Result<Self, SimError> {
        crate::config::range("demonstrator.frequency_drift", frequency_drift, 0.0, 0.5)?;
        crate::config::range("demonstrator.drift_period_s", drift_period_s, 0.1, 1.0e6)?;
        crate::config::range("demonstrator.noise_std_m", noise_std_m, 0.0, 0.1)?;
        crate::config::range("demonstrator.sample_rate_hz", sample_rate_hz, 10.0, 1000.0)?;
        self.frequency_drift = frequency_drift;
        self.drift_period_s = drift_period_s;
        self.noise_std_m = noise_std_m;
        self.sample_rate_hz = sample_rate_hz;
        self.noise = Normal::new(0.0, noise_std_m).expect("checked above: finite and >= 0");
        self.rng = StdRng::seed_from_u64(seed);
        Ok(self)
    }

    /// True instantaneous frequency f(t) (Hz).
    #[must_use]
    pub fn true_frequency_hz(&self, t: f64) -> f64 {
        let w = std::f64::consts::TAU / self.drift_period_s;
        self.frequency_hz * (1.0 + self.frequency_drift * (w * t).sin())
    }

    /// True phase φ(t) (rad, unwrapped), the integral of 2π f.
    #[must_use]
    pub fn true_phase(&self, t: f64) -> f64 {
        let w = std::f64::consts::TAU / self.drift_period_s;
        std::f64::consts::TAU
            * self.frequency_hz
            * (t + self.frequency_drift * (1.0 - (w * t).cos()) / w)
    }

    /// Noise-free sponge position at time `t` (m).
    #[must_use]
    pub fn true_position(&self, t: f64) -> [f64; 3] {
        let phi = self.true_phase(t);
        let [cx, cy, cz] = self.center;
        let [ax, ay] = self.amplitude;
        match self.pattern {
            WipingPattern::LeftRight => [cx, cy + ay * phi.sin(), cz],
            WipingPattern::Circle => [cx + ax * phi.cos(), cy + ay * phi.sin(), cz],
            WipingPattern::FigureEight => [cx + ax * (2.0 * phi).sin(), cy + ay * phi.sin(), cz],
        }
    }

    /// One motion-capture measurement at time `t`: the true position plus noise.
    pub fn sample(&mut self, t: f64) -> [f64; 3] {
        let mut p = self.true_position(t);
        for v in &mut p {
            *v += self.noise.sample(&mut self.rng);
        }
        p
    }

    /// Records `duration_s` seconds at the sample rate, starting at t = 0.
    pub fn record(&mut self, duration_s: f64) -> Recording {
        let n = (duration_s.max(0.0) * self.sample_rate_hz).round() as usize;
        let mut rec = Recording {
            times: Vec::with_capacity(n),
            positions: Vec::with_capacity(n),
            frequencies_hz: Vec::with_capacity(n),
        };
        for i in 0..n {
            let t = i as f64 / self.sample_rate_hz;
            rec.times.push(t);
            let p = self.sample(t);
            rec.positions.push(p);
            rec.frequencies_hz.push(self.true_frequency_hz(t));
        }
        rec
    }
}

/// One force pulse of a [`PushCoach`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PushPulse {
    /// Direction of the push (base frame; normalised when used).
    pub direction: [f64; 3],
    /// Peak force (N).
    pub magnitude_n: f64,
    /// Start of the pulse as a fraction of the period, in [0, 1).
    pub phase_start: f64,
    /// End of the pulse as a fraction of the period (may wrap past 1 when < start).
    pub phase_end: f64,
}

/// A person pushing on the tool at chosen parts of the period (paper §5.3,
/// Fig. 9). Each pulse is a half sine over its phase window, active in
/// periods `first_period ≤ k < last_period`, where `k = ⌊φ / 2π⌋`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PushCoach {
    /// The pulses.
    pub pulses: Vec<PushPulse>,
    /// First period index in which the coach pushes.
    pub first_period: u64,
    /// Period index at which the coach stops.
    pub last_period: u64,
}

impl PushCoach {
    /// A coach with the given pulses active in periods `[first_period, last_period)`.
    ///
    /// # Errors
    /// [`SimError::NonFinite`] / [`SimError::OutOfRange`] for a bad pulse.
    pub fn new(
        pulses: Vec<PushPulse>,
        first_period: u64,
        last_period: u64,
    ) -> Result<Self, SimError> {
        for p in &pulses {
            crate::config::finite("push.direction", &p.direction)?;
            if p.direction.iter().map(|d| d * d).sum::<f64>() < 1e-12 {
                return Err(SimError::OutOfRange {
                    what: "push.direction norm",
                    value: 0.0,
                    min: 1e-6,
                    max: f64::INFINITY,
                });
            }
            crate::config::range("push.magnitude_n", p.magnitude_n, 0.0, 500.0)?;
            crate::config::range("push.phase_start", p.phase_start, 0.0, 1.0)?;
            crate::config::range("push.phase_end", p.phase_end, 0.0, 1.0)?;
        }
        Ok(Self {
            pulses,
            first_period,
            last_period,
        })
    }

    /// The push force (N, base frame) at time `t` and unwrapped phase `phase` (rad).
    /// `t` is unused by the pulses themselves; it is there so scripted coaches
    /// share the signature.
    #[must_use]
    pub fn force_at(&self, _t: f64, phase: f64) -> [f64; 3] {
        let mut f = [0.0; 3];
        if !phase.is_finite() || phase < 0.0 {
            return f;
        }
        let cycles = phase / std::f64::consts::TAU;
        let k = cycles.floor();
        if k < self.first_period as f64 || k >= self.last_period as f64 {
            return f;
        }
        let frac = cycles - k;
        for p in &self.pulses {
            let width = (p.phase_end - p.phase_start).rem_euclid(1.0);
            let into = (frac - p.phase_start).rem_euclid(1.0);
            if width > 0.0 && into < width {
                let s = p.magnitude_n * (std::f64::consts::PI * into / width).sin();
                let norm = p.direction.iter().map(|d| d * d).sum::<f64>().sqrt();
                for (fi, di) in f.iter_mut().zip(p.direction) {
                    *fi += s * di / norm;
                }
            }
        }
        f
    }
}

/// One timed segment of a [`GestureCoach`] script.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GestureSegment {
    /// Start time (s).
    pub start_s: f64,
    /// End time (s).
    pub end_s: f64,
    /// The hand that gestures.
    pub hand: Hand,
    /// The gesture.
    pub gesture: GestureKind,
    /// Wrist position of that hand (m, base frame).
    pub wrist: [f64; 3],
    /// Elbow position of that hand (m, base frame).
    pub elbow: [f64; 3],
    /// The pointed-at target (for [`GestureKind::OneFingerPoint`]).
    pub target: Option<[f64; 3]>,
}

/// A scripted visual coach (paper §5.3 Fig. 10, §5.4 Fig. 12): outside its
/// segments both hands rest at the coach's sides.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GestureCoach {
    /// The script, in any order (the first segment containing `t` wins).
    pub segments: Vec<GestureSegment>,
    /// Resting (wrist, elbow) of the left hand.
    pub rest_left: ([f64; 3], [f64; 3]),
    /// Resting (wrist, elbow) of the right hand.
    pub rest_right: ([f64; 3], [f64; 3]),
    /// How long a hand takes to reach a segment's pose from where it was
    /// (its rest, or the previous segment's pose), and to return to its
    /// rest after the segment, s. While it returns it shows no gesture.
    /// 0 (the default of [`GestureCoach::new`]): the hand is at the pose
    /// throughout the segment.
    #[serde(default)]
    pub move_s: f64,
}

impl GestureCoach {
    /// A coach standing at x ≈ 1.2 m facing the robot (so the coach's left
    /// hand is at −y, the right at +y), hands resting low.
    ///
    /// # Errors
    /// [`SimError::NonFinite`] / [`SimError::OutOfRange`] for a segment with
    /// non-finite positions or `end_s < start_s`.
    pub fn new(segments: Vec<GestureSegment>) -> Result<Self, SimError> {
        for s in &segments {
            crate::config::finite("gesture.wrist", &s.wrist)?;
            crate::config::finite("gesture.elbow", &s.elbow)?;
            crate::config::finite("gesture.time", &[s.start_s, s.end_s])?;
            if let Some(t) = s.target {
                crate::config::finite("gesture.target", &t)?;
            }
            if s.end_s < s.start_s {
                return Err(SimError::OutOfRange {
                    what: "gesture.end_s",
                    value: s.end_s,
                    min: s.start_s,
                    max: f64::INFINITY,
                });
            }
        }
        Ok(Self {
            segments,
            rest_left: ([1.2, -0.25, -0.3], [1.25, -0.25, -0.05]),
            rest_right: ([1.2, 0.25, -0.3], [1.25, 0.25, -0.05]),
            move_s: 0.0,
        })
    }

    /// The same script with hands that take `move_s` to reach each pose
    /// and to return to rest ([`GestureCoach::move_s`]).
    ///
    /// # Errors
    /// [`SimError::OutOfRange`] for a negative or non-finite `move_s`.
    pub fn with_moves(mut self, move_s: f64) -> Result<Self, SimError> {
        if !(move_s.is_finite() && move_s >= 0.0) {
            return Err(SimError::OutOfRange {
                what: "gesture.move_s",
                value: move_s,
                min: 0.0,
                max: f64::INFINITY,
            });
        }
        self.move_s = move_s;
        Ok(self)
    }

    fn rest(&self, hand: Hand) -> ([f64; 3], [f64; 3]) {
        match hand {
            Hand::Left => self.rest_left,
            Hand::Right => self.rest_right,
        }
    }

    /// The segment of `hand` that ends exactly where `s` starts.
    fn before(&self, s: &GestureSegment) -> Option<&GestureSegment> {
        self.segments
            .iter()
            .find(|p| p.hand == s.hand && p.end_s == s.start_s && p.start_s < s.start_s)
    }

    /// Where `hand`'s wrist and elbow are at `t` inside segment `s`: on
    /// their way from the previous pose during the first `move_s`.
    fn pose_in(&self, s: &GestureSegment, t: f64) -> ([f64; 3], [f64; 3]) {
        let from = self
            .before(s)
            .map_or_else(|| self.rest(s.hand), |p| (p.wrist, p.elbow));
        let a = reach(t - s.start_s, self.move_s);
        (lerp(from.0, s.wrist, a), lerp(from.1, s.elbow, a))
    }

    /// The tracker frame at time `t`: the active segment's hand, gesture
    /// and target (the left wrist when it names none), or both hands
    /// resting and no gesture.
    #[must_use]
    pub fn sample(&self, t: f64) -> GestureFrame {
        let mut frame = GestureFrame {
            left_wrist: self.rest_left.0,
            left_elbow: self.rest_left.1,
            right_wrist: self.rest_right.0,
            right_elbow: self.rest_right.1,
            kind: GestureKind::None,
            target: self.rest_left.0,
            hand: None,
        };
        let active = self.segments.iter().find(|s| s.start_s <= t && t < s.end_s);
        // A hand on its way back to rest after a segment nothing follows.
        let leaving = || {
            self.segments.iter().find(|s| {
                s.end_s <= t
                    && t < s.end_s + self.move_s
                    && !self
                        .segments
                        .iter()
                        .any(|n| n.hand == s.hand && n.start_s == s.end_s && n.end_s > n.start_s)
            })
        };
        let (hand, pose) = if let Some(s) = active {
            frame.kind = s.gesture;
            (s.hand, self.pose_in(s, t))
        } else if let Some(s) = leaving() {
            let rest = self.rest(s.hand);
            let a = reach(t - s.end_s, self.move_s);
            (s.hand, (lerp(s.wrist, rest.0, a), lerp(s.elbow, rest.1, a)))
        } else {
            return frame;
        };
        frame.hand = Some(hand);
        match hand {
            Hand::Left => (frame.left_wrist, frame.left_elbow) = pose,
            Hand::Right => (frame.right_wrist, frame.right_elbow) = pose,
        }
        frame.target = active.and_then(|s| s.target).unwrap_or(frame.left_wrist);
        frame
    }
}

/// A coach's hand carrying two motion-capture markers (eq. (27)): from its
/// rest it reaches a pose beside the tool's path over `move_s`, from
/// `start_s`; holds it until `end_s`, and returns to rest over `move_s`.
/// The markers sit at `offsets` from the hand; which is higher decides the
/// field's branch. Times are on the caller's clock (seconds, or, as in
/// `perimo wipe`, periods of the motion).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MarkerHand {
    /// Where the hand rests, m (base frame).
    pub rest: [f64; 3],
    /// Where it is held, m (base frame).
    pub pose: [f64; 3],
    /// The two markers from the hand, m.
    pub offsets: [[f64; 3]; 2],
    /// When it sets off from rest.
    pub start_s: f64,
    /// When it sets off back.
    pub end_s: f64,
    /// How long each way takes.
    pub move_s: f64,
}

impl MarkerHand {
    /// Checks the numbers: finite, `start_s ≤ end_s`, `move_s ≥ 0`.
    ///
    /// # Errors
    /// [`SimError::NonFinite`] / [`SimError::OutOfRange`].
    pub fn validate(&self) -> Result<(), SimError> {
        crate::config::finite("markers.rest", &self.rest)?;
        crate::config::finite("markers.pose", &self.pose)?;
        crate::config::finite("markers.offsets", &self.offsets[0])?;
        crate::config::finite("markers.offsets", &self.offsets[1])?;
        crate::config::finite("markers.time", &[self.start_s, self.end_s, self.move_s])?;
        if self.end_s < self.start_s || self.move_s < 0.0 {
            return Err(SimError::OutOfRange {
                what: "markers.end_s",
                value: self.end_s,
                min: self.start_s,
                max: f64::INFINITY,
            });
        }
        Ok(())
    }

    /// The markers at `t` (m, base frame) while the hand is out, from
    /// `start_s` until it is back at rest; `None` before and after.
    #[must_use]
    pub fn markers_at(&self, t: f64) -> Option<[[f64; 3]; 2]> {
        if t < self.start_s || t >= self.end_s + self.move_s {
            return None;
        }
        let a = if t < self.end_s {
            reach(t - self.start_s, self.move_s)
        } else {
            1.0 - reach(t - self.end_s, self.move_s)
        };
        let hand = lerp(self.rest, self.pose, a);
        Some(
            self.offsets
                .map(|o| [hand[0] + o[0], hand[1] + o[1], hand[2] + o[2]]),
        )
    }
}

/// How far along a hand is, `elapsed` into a move of `move_s`: 0 to 1, a
/// smoothstep (no jerk at either end); 1 when `move_s` is 0.
#[must_use]
fn reach(elapsed: f64, move_s: f64) -> f64 {
    if move_s <= 0.0 {
        return 1.0;
    }
    let a = (elapsed / move_s).clamp(0.0, 1.0);
    a * a * (3.0 - 2.0 * a)
}

/// `a + (b − a) s`; exactly `b` from `s = 1` on.
#[must_use]
fn lerp(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    if s >= 1.0 {
        return b;
    }
    [
        a[0] + (b[0] - a[0]) * s,
        a[1] + (b[1] - a[1]) * s,
        a[2] + (b[2] - a[2]) * s,
    ]
}
