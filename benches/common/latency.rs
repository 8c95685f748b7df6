//! The latency distribution of single timed calls, shared by the benchmark
//! binaries' worst-case passes.
//!
//! Included with `#[path = "common/latency.rs"] mod samples;`.

/// Latency distribution of single calls, ns, and heap allocations per call.
pub struct Latency {
    pub median: u64,
    pub p99: u64,
    pub p9999: u64,
    pub max: u64,
    pub allocs_per_call: f64,
}

/// The [`Latency`] of the samples `ns` (one per call, ns) and the `allocs`
/// heap allocations counted over those calls.
pub fn summarise(mut ns: Vec<u64>, allocs: u64) -> Latency {
    let calls = ns.len();
    ns.sort_unstable();
    let at = |q: f64| ns[((calls as f64 * q) as usize).min(calls - 1)];
    Latency {
        median: at(0.5),
        p99: at(0.99),
        p9999: at(0.9999),
        max: ns[calls - 1],
        allocs_per_call: allocs as f64 / calls as f64,
    }
}
