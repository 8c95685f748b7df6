# Sourced by the shell benchmarks (benches/*.sh); the Python ones use
# benches/wipe_common.py for the same two things.

# The perimo CLI the benchmark runs: $PERIMO_BIN, else this checkout's
# release binary, built first (`cargo build --release --bin perimo`).
perimo_release_bin() {
    if [ -n "${PERIMO_BIN:-}" ]; then
        echo "$PERIMO_BIN"
        return
    fi
    cargo build --release --bin perimo --quiet >&2
    echo "${CARGO_TARGET_DIR:-$repo/target}/release/perimo"
}

# Date (UTC), cores and load average: what every number depends on.
machine_line() {
    echo "$(date -u '+%Y-%m-%d %H:%M UTC'), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
}
