//! The daemon's inputs besides the robot: the coach's gestures, markers and
//! requests for the original pattern, and the demonstration (a `demo/pose`
//! stream or the built-in person).

use perimo_adapt::GestureFrame;
use perimo_ipc::msg::{
    DemoPoseMsg, GestureMsg, MAX_MARKERS, MarkersMsg, RestoreMsg, monotonic_now_ns,
};
use perimo_ipc::transport::Subscriber;
use perimo_sim::Demonstrator;

use crate::config::{DemoSection, DemoSource};
use crate::stats::LatencyHistogram;

/// Where the demonstration samples come from (decided at run time for
/// [`DemoSource::Auto`]: the first of a `demo/pose` sample or `demo.wait_s`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum DemoFrom {
    /// Not decided yet (waiting for a publisher).
    Nothing,
    /// `{prefix}/demo/pose`.
    External,
    /// The built-in demonstrator.
    Simulator,
    /// No demonstration: a skill was loaded.
    Skill,
}

impl DemoFrom {
    pub(crate) fn name(self) -> &'static str {
        match self {
            DemoFrom::Nothing => "none",
            DemoFrom::External => "external",
            DemoFrom::Simulator => "simulator",
            DemoFrom::Skill => "skill",
        }
    }
}

/// The coach's newest gesture and markers, while younger than their
/// maximum ages, and whether the coach asked for the original pattern.
pub(crate) struct CoachFeed {
    pub(crate) gestures: Subscriber<GestureMsg>,
    pub(crate) markers_sub: Subscriber<MarkersMsg>,
    pub(crate) restores: Subscriber<RestoreMsg>,
    /// A valid restore request arrived and was not taken yet.
    restore_asked: bool,
    /// Cycles in which a valid restore request arrived (several in one
    /// cycle are one request).
    pub(crate) restore_requests: u64,
    gesture: Option<(GestureFrame, u64)>,
    markers: [[f64; 3]; MAX_MARKERS],
    markers_n: usize,
    markers_ns: u64,
    gesture_age_ns: u64,
    markers_age_ns: u64,
    pub(crate) gestures_received: u64,
    pub(crate) markers_received: u64,
    pub(crate) gesture_age: LatencyHistogram,
}

impl CoachFeed {
    pub(crate) fn new(
        gestures: Subscriber<GestureMsg>,
        markers_sub: Subscriber<MarkersMsg>,
        restores: Subscriber<RestoreMsg>,
        gesture_age_ns: u64,
        markers_age_ns: u64,
    ) -> Self {
        Self {
            gestures,
            markers_sub,
            restores,
            restore_asked: false,
            restore_requests: 0,
            gesture: None,
            markers: [[0.0; 3]; MAX_MARKERS],
            markers_n: 0,
            markers_ns: 0,
            gesture_age_ns,
            markers_age_ns,
            gestures_received: 0,
            markers_received: 0,
            gesture_age: LatencyHistogram::default(),
        }
    }

    /// Takes the newest messages at `now` (CLOCK_MONOTONIC, ns).
    pub(crate) fn receive(&mut self, now: u64) {
        if let Some(m) = self.gestures.latest(now) {
            self.gesture = Some((GestureFrame::from(&m), m.timestamp_ns));
            self.gestures_received += 1;
            self.gesture_age
                .record(monotonic_now_ns().saturating_sub(m.timestamp_ns));
        }
        if let Some(m) = self.markers_sub.latest(now) {
            let n = m.markers().len();
            self.markers[..n].copy_from_slice(m.markers());
            self.markers_n = n;
            self.markers_ns = m.timestamp_ns;
            self.markers_received += 1;
        }
        if self.restores.latest(now).is_some() {
            self.restore_asked = true;
            self.restore_requests += 1;
        }
    }

    /// Whether the coach asked for the original pattern since the last call.
    pub(crate) fn take_restore(&mut self) -> bool {
        std::mem::take(&mut self.restore_asked)
    }

    /// Restore requests refused as invalid or stale.
    pub(crate) fn restores_rejected(&self) -> u64 {
        let c = self.restores.counters();
        c.rejected + c.stale
    }

    /// The gesture, if young enough at `now`.
    pub(crate) fn gesture(&self, now: u64) -> Option<&GestureFrame> {
        self.gesture
            .as_ref()
            .filter(|(_, ts)| now.saturating_sub(*ts) <= self.gesture_age_ns)
            .map(|(f, _)| f)
    }

    /// The markers, if young enough at `now`.
    pub(crate) fn markers(&self, now: u64) -> Option<&[[f64; 3]]> {
        (self.markers_n > 0 && now.saturating_sub(self.markers_ns) <= self.markers_age_ns)
            .then_some(&self.markers[..self.markers_n])
    }
}

/// The demonstration: `demo/pose` samples or the built-in demonstrator.
pub(crate) struct DemoFeed {
    pub(crate) sub: Subscriber<DemoPoseMsg>,
    pub(crate) demonstrator: Demonstrator,
    pub(crate) mode: DemoFrom,
    t0: f64,
    next: f64,
    last_t: Option<f64>,
    last_ext_ns: Option<u64>,
    pub(crate) samples: u64,
}

impl DemoFeed {
    pub(crate) fn new(
        sub: Subscriber<DemoPoseMsg>,
        demonstrator: Demonstrator,
        mode: DemoFrom,
    ) -> Self {
        Self {
            sub,
            demonstrator,
            mode,
            t0: 0.0,
            next: 0.0,
            last_t: None,
            last_ext_ns: None,
            samples: 0,
        }
    }

    /// The demonstration sample of this cycle at controller time `t`, and
    /// the time since the previous one: an external pose if one arrives
    /// (unless the source is the simulator), else the built-in person once
    /// `wait_s` has passed (`auto`) or from the start (`simulator`).
    pub(crate) fn sample(
        &mut self,
        cfg: &DemoSection,
        now: u64,
        t: f64,
    ) -> Option<([f64; 3], f64)> {
        let mut demo_in = None;
        if self.mode != DemoFrom::Simulator
            && cfg.source != DemoSource::Simulator
            && let Some(m) = self.sub.latest(now)
        {
            self.mode = DemoFrom::External;
            let gap = match self.last_ext_ns {
                Some(p) if m.timestamp_ns > p => Some((m.timestamp_ns - p) as f64 * 1e-9),
                Some(_) => None,
                None => Some(1.0 / cfg.sample_rate_hz),
            };
            if let Some(gap) = gap {
                self.last_ext_ns = Some(m.timestamp_ns);
                demo_in = Some((m.position, gap.min(0.1)));
            }
        }
        if self.mode == DemoFrom::Nothing && cfg.source == DemoSource::Auto && t >= cfg.wait_s {
            self.mode = DemoFrom::Simulator;
            self.t0 = t;
            self.next = t;
        }
        if self.mode == DemoFrom::Simulator && t >= self.next {
            let s = self.demonstrator.sample(t - self.t0);
            let gap = self.last_t.map_or(1.0 / cfg.sample_rate_hz, |p| t - p);
            demo_in = Some((s, gap));
            self.last_t = Some(t);
            self.next += 1.0 / cfg.sample_rate_hz;
        }
        if demo_in.is_some() {
            self.samples += 1;
        }
        demo_in
    }
}
