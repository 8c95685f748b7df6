#!/usr/bin/env bash
# Gesture latency over iceoryx2 shared memory, from a Python publisher
# (`python -m perimo.coach --script steady`: a GestureMsg at RATE Hz, each
# stamped with time.monotonic_ns() just before it is sent) to:
#
#   1. receipt: `perimo gesture-probe` busy-polls the gesture service and
#      records CLOCK_MONOTONIC at receipt minus the stamp (the transport);
#   2. use: `perimo run` (built-in simulator, control loop at RATE Hz)
#      records the age of each new gesture when the loop takes it for the
#      controller step (`gesture_age_at_use` in summary.json): the transport
#      plus the wait for the next control cycle, which is up to one period.
#
#   benches/gesture_latency.sh            # 1 kHz, 20 s each
#   RATE=500 SECONDS_EACH=10 benches/gesture_latency.sh
#
# Needs a Python with perimo[coach] (PYTHON=...), else it makes
# .venv-bench (maturin, numpy, iceoryx2, `pip install .`). PERIMO_BIN
# chooses the binary (default: `cargo build --release --bin perimo`).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"
. benches/common/bench.sh
rate="${RATE:-1000}"
secs="${SECONDS_EACH:-20}"
out="$repo/target/gesture-latency"
mkdir -p "$out"

python="${PYTHON:-}"
if [ -z "$python" ]; then
    venv="$repo/.venv-bench"
    python="$venv/bin/python"
    if ! "$python" -c "import perimo.coach, iceoryx2" 2>/dev/null; then
        echo "==> making $venv (perimo[coach])"
        python3 -m venv "$venv"
        "$python" -m pip install --quiet --upgrade pip
        "$python" -m pip install --quiet "maturin>=1.9.4,<2" numpy "iceoryx2>=0.10,<0.11"
        VIRTUAL_ENV="$venv" PATH="$venv/bin:$PATH" \
            "$python" -m pip install --quiet --no-build-isolation "$repo"
    fi
fi
bin="$(perimo_release_bin)"

echo "==> $(machine_line), $rate Hz, $secs s each"
prefix="perimo/latency-$$"

# 1. Send to receipt.
"$bin" gesture-probe --prefix "$prefix-probe" --duration "$((secs + 3))" >"$out/probe.json" &
probe=$!
sleep 1
"$python" -m perimo.coach --prefix "$prefix-probe" --script steady --rate "$rate" --duration "$secs" 2>/dev/null
wait "$probe"

# 2. Send to use, by the daemon's control loop at the same rate.
"$bin" config --default \
    | sed -e "s|^prefix = .*|prefix = \"$prefix-run\"|" \
          -e "s|^rate_hz = .*|rate_hz = $rate.0|" \
          -e "s|^out_dir = .*|out_dir = \"$out/run\"|" \
          -e "s|^save = .*|# save: not saved|" \
          -e "s|^mcap = .*|mcap = false|" >"$out/perimo.toml"
"$bin" run --config "$out/perimo.toml" --duration "$((secs + 3))" --quiet >"$out/run.txt" 2>&1 &
daemon=$!
sleep 1
"$python" -m perimo.coach --prefix "$prefix-run" --script steady --rate "$rate" --duration "$secs" 2>/dev/null
wait "$daemon"

"$python" - "$out" "$rate" <<'EOF'
import json, sys
out, rate = sys.argv[1], float(sys.argv[2])
probe = json.load(open(f"{out}/probe.json"))
run = json.load(open(f"{out}/run/summary.json"))
p, u = probe["latency_us"], run["gesture_age_at_use"]
print(f"| path | messages | p50 µs | p99 µs | max µs |")
print(f"| --- | ---: | ---: | ---: | ---: |")
print(f"| Python send → Rust receipt (busy-polling probe) | {p['count']} | {p['p50_us']:.0f} | {p['p99_us']:.0f} | {p['max_us']:.0f} |")
print(f"| Python send → use by the {rate:.0f} Hz control loop | {u['count']} | {u['p50_us']:.0f} | {u['p99_us']:.0f} | {u['max_us']:.0f} |")
print(f"probe: {probe['received']} received, {probe['superseded']} superseded, rejected {probe['rejected']};"
      f" daemon: {run['deadline_misses']} deadline misses in {run['cycles']} cycles")
EOF
