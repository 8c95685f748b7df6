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
