//! Allocation-free statistics of the daemon's loop: the force error per DMP
//! period ([`ForcePeriods`], the figures of `metrics.json`'s `periods`) and
//! latency quantiles ([`LatencyHistogram`]); and what is read from the
//! periods of both (`perimo wipe` and `perimo run`): when a period holds
//! the task ([`PeriodMetrics::within_force_tolerance`]) and from which period
//! on that stays so ([`Settling`]).

use crate::wipe::PeriodMetrics;
use serde::Serialize;

/// A period holds the task when its mean |F − F_0| is at most this, N
/// (issue 17's tolerance)...
pub const FORCE_TOLERANCE_N: f64 = 0.5;
/// ...and it is in contact for at least this fraction of it.
pub const CONTACT_TOLERANCE: f64 = 0.99;
/// The periods from first contact (index 0 to 3) that
/// [`PeriodWatch::max_peak_after_period_3_n`] leaves out: the first
/// contact's transient.
pub const PEAK_AFTER_PERIOD: usize = 3;

impl PeriodMetrics {
    /// Mean |F − F_0| ≤ [`FORCE_TOLERANCE_N`] and contact ≥
    /// [`CONTACT_TOLERANCE`] (a NaN is never within).
    #[must_use]
    pub fn within_force_tolerance(&self) -> bool {
        self.force_mean_error_n <= FORCE_TOLERANCE_N && self.contact_fraction >= CONTACT_TOLERANCE
    }
}

/// Where a series of yes/no (a period within the tolerance, a frequency
/// within 1 %) turns yes and stays yes to its end: fed one item at a time
/// (allocation-free), it knows the index of the first item of the final
/// run of yeses.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Settling {
    next: usize,
    from: Option<usize>,
}

impl Settling {
    /// The next item.
    pub fn push(&mut self, yes: bool) {
        if !yes {
            self.from = None;
        } else if self.from.is_none() {
            self.from = Some(self.next);
        }
        self.next += 1;
    }

    /// The index of the first item from which every item is yes; `None`
    /// if the last is no, or there is none.
    #[must_use]
    pub fn from(&self) -> Option<usize> {
        self.from
    }

    /// [`Settling::from`] of a whole series.
    #[must_use]
    pub fn of(series: impl IntoIterator<Item = bool>) -> Option<usize> {
        let mut s = Self::default();
        series.into_iter().for_each(|y| s.push(y));
        s.from()
    }
}

/// What is read from a series of periods, fed one at a time
/// (allocation-free; the daemon's loop) or at once ([`PeriodWatch::of`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PeriodWatch {
    tolerance: Settling,
    max_peak_after_3: Option<f64>,
}

impl PeriodWatch {
    /// The next period.
    pub fn push(&mut self, p: &PeriodMetrics) {
        self.tolerance.push(p.within_force_tolerance());
        if p.index > PEAK_AFTER_PERIOD {
            let m = self.max_peak_after_3.unwrap_or(f64::NEG_INFINITY);
            self.max_peak_after_3 = Some(m.max(p.peak_force_n));
        }
    }

    /// The periods at once.
    #[must_use]
    pub fn of<'a>(periods: impl IntoIterator<Item = &'a PeriodMetrics>) -> Self {
        let mut w = Self::default();
        periods.into_iter().for_each(|p| w.push(p));
        w
    }

    /// The position (among the periods pushed) of the first period from
    /// which every one is within the force tolerance
    /// ([`PeriodMetrics::within_force_tolerance`]); `None` if the last is not.
    #[must_use]
    pub fn periods_to_force_tolerance(&self) -> Option<usize> {
        self.tolerance.from()
    }

    /// The largest `peak_force_n` of the periods pushed whose index is
    /// above [`PEAK_AFTER_PERIOD`]; `None` without one.
    #[must_use]
    pub fn max_peak_after_period_3_n(&self) -> Option<f64> {
        self.max_peak_after_3
    }
}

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
    /// Over every completed period, kept or not.
    watch: PeriodWatch,
}

#[derive(Debug, Clone, Copy, Default)]
struct Acc {
    start_s: f64,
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
            watch: PeriodWatch::default(),
        }
    }

    /// One sample of a period of contact at `time_s` (the controller's clock).
    pub fn sample(&mut self, time_s: f64, force_n: f64, desired_n: f64) {
        if !(force_n.is_finite() && desired_n.is_finite()) {
            return;
        }
        let e = force_n - desired_n;
        let a = &mut self.current;
        if a.n == 0 {
            a.start_s = time_s;
        }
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
            start_s: a.start_s,
            phase: String::new(),
            force_mean_error_n: a.abs / n,
            force_rms_error_n: (a.sq / n).sqrt(),
            contact_fraction: a.contact as f64 / n,
            peak_force_n: a.peak,
        };
        self.completed += 1;
        self.watch.push(&m);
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
            periods_to_force_tolerance: self.watch.periods_to_force_tolerance(),
            max_peak_after_period_3_n: self.watch.max_peak_after_period_3_n(),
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
    /// The first period (index from first contact) from which every
    /// completed period of the run, kept in `periods` or not, has mean
    /// |F − F_0| ≤ [`FORCE_TOLERANCE_N`] with contact ≥
    /// [`CONTACT_TOLERANCE`]; `None` if the last did not.
    pub periods_to_force_tolerance: Option<usize>,
    /// The largest peak force of the periods after period 3 (index ≥ 4), N.
    pub max_peak_after_period_3_n: Option<f64>,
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
                f.sample(f64::from(k * 100 + i), 6.0 + e + k as f64, 6.0);
            }
            f.end_period("adapt");
        }
        f.sample(300.0, f64::NAN, 6.0);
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

    fn period(index: usize, mean: f64, contact: f64, peak: f64) -> PeriodMetrics {
        PeriodMetrics {
            index,
            start_s: index as f64,
            phase: "adapt".into(),
            force_mean_error_n: mean,
            force_rms_error_n: mean,
            contact_fraction: contact,
            peak_force_n: peak,
        }
    }

    #[test]
    fn the_tolerance_is_inclusive_and_needs_both() {
        assert!(period(0, FORCE_TOLERANCE_N, CONTACT_TOLERANCE, 6.0).within_force_tolerance());
        assert!(!period(0, FORCE_TOLERANCE_N + 1e-9, 1.0, 6.0).within_force_tolerance());
        assert!(!period(0, 0.0, CONTACT_TOLERANCE - 1e-9, 6.0).within_force_tolerance());
        assert!(!period(0, f64::NAN, 1.0, 6.0).within_force_tolerance());
    }

    #[test]
    fn settling_is_the_start_of_the_last_run_of_yes() {
        assert_eq!(Settling::of([]), None);
        assert_eq!(Settling::of([true, true]), Some(0));
        assert_eq!(Settling::of([false, false, true]), Some(2));
        // Entering at 1, leaving at 3, entering again at 4.
        assert_eq!(
            Settling::of([false, true, true, false, true, true]),
            Some(4)
        );
        assert_eq!(Settling::of([true, true, false]), None);
    }

    /// A series entering the tolerance at period 2, leaving it at 4 (the
    /// force, then the contact), and back from 6 on; peaks known.
    #[test]
    fn periods_to_force_tolerance_and_peaks_of_a_known_series() {
        let series = [
            period(0, 3.0, 0.2, 9.0),
            period(1, 0.8, 1.0, 14.0),
            period(2, 0.4, 1.0, 7.0),
            period(3, 0.3, 1.0, 13.0), // the last the peak leaves out
            period(4, 0.6, 1.0, 8.0),
            period(5, 0.2, 0.98, 10.5),
            period(6, 0.45, 0.995, 7.5),
            period(7, 0.1, 1.0, 6.5),
        ];
        let w = PeriodWatch::of(&series);
        assert_eq!(w.periods_to_force_tolerance(), Some(6));
        assert_eq!(w.max_peak_after_period_3_n(), Some(10.5));
        assert_eq!(
            PeriodWatch::of(&series[..4]).periods_to_force_tolerance(),
            Some(2)
        );
        assert_eq!(
            PeriodWatch::of(&series[..4]).max_peak_after_period_3_n(),
            None
        );
        assert_eq!(
            PeriodWatch::of(&series[..5]).periods_to_force_tolerance(),
            None
        );
        // The daemon's, streamed over every period (2 of them kept): in
        // contact throughout, |e| = e_k, peak 6 + e_k.
        let mut f = ForcePeriods::new(2, 1.0);
        for (k, e) in [3.0, 0.8, 0.4, 0.3, 0.6, 0.2, 0.45, 0.1]
            .into_iter()
            .enumerate()
        {
            f.sample(k as f64, 6.0 + e, 6.0);
            f.sample(k as f64 + 0.5, 6.0 - e, 6.0);
            f.end_period("adapt");
        }
        let s = f.summary();
        assert_eq!(s.periods.len(), 2);
        assert_eq!(s.periods[1].start_s, 1.0);
        assert_eq!(s.periods_to_force_tolerance, Some(5));
        assert!((s.max_peak_after_period_3_n.unwrap() - 6.6).abs() < 1e-12);
    }
}
