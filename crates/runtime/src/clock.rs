//! The daemon's and the sim-server's clocks and names: sleeping until a
//! deadline on CLOCK_MONOTONIC, a fixed-rate schedule, wall-clock time,
//! per-process iceoryx2 node names.

use perimo_ipc::msg::monotonic_now_ns;
use std::time::Duration;

/// Sleeps until `deadline_ns` (CLOCK_MONOTONIC): `thread::sleep` until about
/// 100 µs before, then spins.
pub(crate) fn sleep_until(deadline_ns: u64) {
    loop {
        let now = monotonic_now_ns();
        if now >= deadline_ns {
            return;
        }
        let rem = deadline_ns - now;
        if rem > 200_000 {
            std::thread::sleep(Duration::from_nanos(rem - 100_000));
        } else {
            std::hint::spin_loop();
        }
    }
}

/// A fixed-rate schedule: one deadline every `period_ns`; a cycle that ends
/// after the next deadline is a miss, and the missed deadlines are skipped
/// (the loop keeps its phase on the clock).
pub(crate) struct Pacer {
    period_ns: u64,
    next_ns: u64,
    /// Cycles that ended after their deadline.
    pub(crate) misses: u64,
}

impl Pacer {
    /// A schedule of `period_ns` from `start_ns`.
    pub(crate) fn new(period_ns: u64, start_ns: u64) -> Self {
        Self {
            period_ns,
            next_ns: start_ns,
            misses: 0,
        }
    }

    /// The cycle's work ended at `done_ns`: count a miss, and sleep until
    /// the next deadline.
    pub(crate) fn wait(&mut self, done_ns: u64) {
        self.next_ns += self.period_ns;
        if done_ns > self.next_ns {
            self.misses += 1;
            let behind = done_ns - self.next_ns;
            self.next_ns += behind.div_ceil(self.period_ns) * self.period_ns;
        }
        sleep_until(self.next_ns);
    }
}

/// Unique per process: iceoryx2 node names.
pub(crate) fn node_name(what: &str) -> String {
    format!("perimo-{what}-{}", std::process::id())
}

/// UNIX time, ns (0 if the clock is before 1970).
pub(crate) fn unix_now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// UNIX time `ns` as RFC 3339 in UTC, e.g. `2026-12-17T16:39:17.123Z`
/// (the log's `wall_clock_start`).
pub(crate) fn rfc3339_utc(ns: u64) -> String {
    let secs = ns / 1_000_000_000;
    let millis = (ns % 1_000_000_000) / 1_000_000;
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{millis:03}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod rfc3339_tests {
    use super::rfc3339_utc;

    #[test]
    fn unix_times_are_utc_dates() {
        assert_eq!(rfc3339_utc(0), "1970-01-01T00:00:00.000Z");
        // 2000-02-29 (a leap day of a century leap year), 12:34:56.789.
        assert_eq!(
            rfc3339_utc(951_827_696_789_000_000),
            "2000-02-29T12:34:56.789Z"
        );
        assert_eq!(
            rfc3339_utc(1_798_130_357_000_000_000),
            "2026-12-24T16:39:17.000Z"
        );
    }
}
