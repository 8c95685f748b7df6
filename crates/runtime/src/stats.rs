//! Allocation-free statistics of the daemon's loop: the force error per DMP
//! period ([`ForcePeriods`], the figures of `metrics.json`'s `periods`) and
//! latency quantiles ([`LatencyHistogram`]).

use crate::wipe::PeriodMetrics;
use serde::Serialize;

/// Force error per period of contact (Adapt and Coach), from the measured
/// force: `F − F_0` along z, contact where `|F|` exceeds the threshold.
/// Room for the periods is reserved once; beyond it only the last period is
/// kept (and counted).
#[derive(Debug, Clone)]
pub struct ForcePeriods {
    threshold_n: f64,
    periods: Vec<PeriodMetrics>,
    /// The controller phase at each kept period's end (named in `summary`).
    phases: Vec<&'static str>,
    current: Acc,
    completed: u64,
    last: Option<(PeriodMetrics, &'static str)>,
}

#[derive(Debug, Clone, Copy, Default)]
struct Acc {
    n: u64,
    abs: f64,
    sq: f64,
    contact: u64,
    peak: f64,
}

impl ForcePeriods {
    /// Keeps up to `capacity` periods; contact above `threshold_n`.
    #[must_use]
    pub fn new(capacity: usize, threshold_n: f64) -> Self {
        Self {
            threshold_n,
            periods: Vec::with_capacity(capacity),
            phases: Vec::with_capacity(capacity),
            current: Acc::default(),
            completed: 0,
            last: None,
        }
    }

    /// One sample of a period of contact.
    pub fn sample(&mut self, force_n: f64, desired_n: f64) {
        if !(force_n.is_finite() && desired_n.is_finite()) {
            return;
        }
        let e = force_n - desired_n;
        let a = &mut self.current;
        a.n += 1;
        a.abs += e.abs();
        a.sq += e * e;
        a.contact += u64::from(force_n.abs() > self.threshold_n);
        a.peak = a.peak.max(force_n);
    }

    /// Ends the period (the DMP's phase wrapped); `phase` is the controller's.
    pub fn end_period(&mut self, phase: &'static str) {
        let a = std::mem::take(&mut self.current);
        if a.n == 0 {
            return;
        }
        let n = a.n as f64;
        let m = PeriodMetrics {
            index: self.completed as usize,
            phase: String::new(),
            force_mean_error_n: a.abs / n,
            force_rms_error_n: (a.sq / n).sqrt(),
            contact_fraction: a.contact as f64 / n,
            peak_force_n: a.peak,
        };
        self.completed += 1;
        // `m.phase` stays empty (a String would allocate here); `summary`
        // fills it in.
        if self.periods.len() < self.periods.capacity() {
            self.periods.push(m);
            self.phases.push(phase);
        } else {
            self.last = Some((m, phase));
        }
    }

    /// Drops the samples of an unfinished period (contact was left).
    pub fn discard_current(&mut self) {
        self.current = Acc::default();
    }

    /// Periods completed.
    #[must_use]
    pub fn completed(&self) -> u64 {
        self.completed
    }

    /// The summary (allocates; after the loop).
    #[must_use]
    pub fn summary(&self) -> ForceSummary {
        let named = |m: &PeriodMetrics, phase: &str| PeriodMetrics {
            phase: phase.to_string(),
            ..m.clone()
        };
        let periods: Vec<PeriodMetrics> = self
            .periods
            .iter()
            .zip(&self.phases)
            .map(|(m, p)| named(m, p))
            .collect();
        let last = match &self.last {
            Some((m, p)) => Some(named(m, p)),
            None => periods.last().cloned(),
        };
        ForceSummary {
            periods_completed: self.completed,
            last_period: last,
            periods,
        }
    }
}

/// The force figures of a daemon run (`summary.json`, `force`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ForceSummary {
    /// Periods of contact completed.
    pub periods_completed: u64,
    /// The last complete period.
    pub last_period: Option<PeriodMetrics>,
    /// The first periods (up to the reserved room).
    pub periods: Vec<PeriodMetrics>,
}

/// A histogram of durations with relative resolution of 1/16 (4 bits of
/// mantissa per power of two) from 1 ns to about 70 s: recording is a few
/// integer operations and never allocates.
#[derive(Debug, Clone)]
pub struct LatencyHistogram {
    counts: Box<[u64; BUCKETS]>,
    n: u64,
    max: u64,
}

const SUB: u32 = 4;
const BUCKETS: usize = 37 << SUB;

impl Default for LatencyHistogram {
    fn default() -> Self {
        Self {
            counts: Box::new([0; BUCKETS]),
            n: 0,
            max: 0,
        }
    }
}

impl LatencyHistogram {
    fn bucket(ns: u64) -> usize {
        if ns < (1 << SUB) {
            return ns as usize;
        }
        let msb = 63 - ns.leading_zeros();
        let shift = msb - SUB;
        let mantissa = (ns >> shift) & ((1 << SUB) - 1);
        (((shift + 1) << SUB) as usize + mantissa as usize).min(BUCKETS - 1)
    }

    /// The smallest value of bucket `b` (its lower edge).
    fn lower(b: usize) -> u64 {
        if b < (1 << SUB) {
            return b as u64;
        }
        let shift = (b >> SUB) as u32 - 1;
        let mantissa = (b & ((1 << SUB) - 1)) as u64;
        ((1 << SUB) | mantissa) << shift
    }

    /// Records one duration, ns.
    pub fn record(&mut self, ns: u64) {
        self.counts[Self::bucket(ns)] += 1;
        self.n += 1;
        self.max = self.max.max(ns);
    }

    /// Samples recorded.
    #[must_use]
    pub fn count(&self) -> u64 {
        self.n
    }

    /// The `q`-quantile (0..=1), ns: the lower edge of its bucket (at most
    /// 1/16 below the true value), the largest sample for `q = 1`; 0
    /// without samples.
    #[must_use]
    pub fn quantile(&self, q: f64) -> u64 {
        if self.n == 0 {
            return 0;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.n as f64).ceil() as u64).max(1);
        if rank >= self.n {
            return self.max;
        }
        let mut seen = 0;
        for (b, c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return Self::lower(b).min(self.max);
            }
        }
        self.max
    }

    /// Count, p50, p99 and max in µs.
    #[must_use]
    pub fn summary(&self) -> LatencySummary {
        LatencySummary {
            count: self.n,
            p50_us: self.quantile(0.5) as f64 / 1e3,
            p99_us: self.quantile(0.99) as f64 / 1e3,
            max_us: self.max as f64 / 1e3,
        }
    }
}

/// Quantiles of a latency (`summary.json`).
#[derive(Debug, Clone, Copy, Serialize, PartialEq, Default)]
pub struct LatencySummary {
    /// Samples.
    pub count: u64,
    /// Median, µs.
    pub p50_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// Largest, µs.
    pub max_us: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_quantiles_are_within_one_sixteenth() {
        let mut h = LatencyHistogram::default();
        for v in 1..=10_000u64 {
            h.record(v * 100);
        }
        for (q, exact) in [(0.5, 500_000.0), (0.99, 990_000.0), (0.01, 10_000.0)] {
            let got = h.quantile(q) as f64;
            assert!(
                got <= exact && got >= exact * (1.0 - 1.0 / 16.0),
                "{q}: {got} vs {exact}"
            );
        }
        assert_eq!(h.quantile(1.0), 1_000_000);
        assert_eq!(h.count(), 10_000);
        for ns in [0u64, 1, 15, 16, 17, 1000, 1 << 40, u64::MAX] {
            let b = LatencyHistogram::bucket(ns);
            assert!(LatencyHistogram::lower(b) <= ns, "{ns}");
        }
        assert_eq!(LatencyHistogram::default().quantile(0.5), 0);
    }

    #[test]
    fn force_periods_average_and_keep_the_last() {
        let mut f = ForcePeriods::new(2, 1.0);
        for k in 0..3 {
            for i in 0..100 {
                let e = if i % 2 == 0 { 0.5 } else { -0.5 };
                f.sample(6.0 + e + k as f64, 6.0);
            }
            f.end_period("adapt");
        }
        f.sample(f64::NAN, 6.0);
        f.end_period("adapt"); // nothing valid in it: not a period
        let s = f.summary();
        assert_eq!(s.periods_completed, 3);
        assert_eq!(s.periods.len(), 2);
        let last = s.last_period.unwrap();
        assert_eq!(last.index, 2);
        assert!((last.force_mean_error_n - 2.0).abs() < 1e-9);
        assert!((last.contact_fraction - 1.0).abs() < 1e-12);
        assert!((s.periods[0].force_rms_error_n - 0.5).abs() < 1e-12);
        assert_eq!(last.phase, "adapt");
    }
}
