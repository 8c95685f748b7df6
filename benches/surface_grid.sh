#!/usr/bin/env bash
# Every documented surface on every preset arm: `perimo wipe` (release) over
# a grid of surfaces × robots, each run checked for exit code 0, a run that
# was not aborted (no hold), and the `final` block of metrics.json (the
# last adaptation period) against the force targets:
#
#   mean |F−F0| ≤ MAX_MEAN (0.5 N), RMS ≤ MAX_RMS (1 N), contact ≥ MIN_CONTACT (0.99)
#
# Tilted tables get MAX_MEAN_TILTED (1 N) and MAX_RMS_TILTED (1.5 N): 15
# periods of adaptation leave more than 0.5 N on a tilt of more than 10°
# (see the README's known limits).
#
# The grid: flat; tilted at ±10° and the ±15° edge; curved from the 0.2 m
# edge to the 10 m edge; steps of 0, ±1, ±2 cm and the −5 cm edge. Then
# the values just outside each documented range, which must be refused up
# front (exit code 2).
#
#   benches/surface_grid.sh                      # 54 runs, ~5 min on 2 free cores
#   ROBOTS=kuka-lwr4 SURFACES="step:0.02 curved:10" REFUSED= benches/surface_grid.sh
#   RATE=1000 SEED=7 benches/surface_grid.sh     # other rates and seeds
#
# PERIMO_BIN chooses the binary (default: `cargo build --release --bin
# perimo`). Runs go to $CARGO_TARGET_DIR/surface-grid/<robot>-<surface>/ (default
# target/), the table to surface-grid/summary.txt. Exit code 1 if any check
# fails. Needs python3 (to read metrics.json).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"
. benches/common/bench.sh
robots="${ROBOTS:-kuka-lwr4 armar3 cbi}"
surfaces="${SURFACES:-flat tilted:-15 tilted:-10 tilted:10 tilted:15 curved:0.2 curved:0.5 curved:1 curved:2 curved:5 curved:8 curved:10 step:-0.05 step:-0.02 step:-0.01 step:0 step:0.01 step:0.02}"
refused="${REFUSED-tilted:15.5 tilted:-30 curved:0.19 curved:10.5 step:0.021 step:0.05 step:-0.051}"
rate="${RATE:-500}"
seed="${SEED:-1}"
max_mean="${MAX_MEAN:-0.5}"
max_rms="${MAX_RMS:-1.0}"
max_mean_tilted="${MAX_MEAN_TILTED:-1.0}"
max_rms_tilted="${MAX_RMS_TILTED:-1.5}"
min_contact="${MIN_CONTACT:-0.99}"
out="${CARGO_TARGET_DIR:-$repo/target}/surface-grid"
mkdir -p "$out"

bin="$(perimo_release_bin)"

summary="$out/summary.txt"
echo "==> $(machine_line), $rate Hz, seed $seed" | tee "$summary"
printf '%-10s %-13s %4s %8s %8s %8s %8s %7s  %s\n' robot surface rc mean_N rms_N contact ff_rms_N wall_s result | tee -a "$summary"
failed=0
for robot in $robots; do
    for surface in $surfaces; do
        dir="$out/$robot-$surface"
        rm -rf "$dir"
        set +e
        "$bin" wipe --robot "$robot" --surface "$surface" --rate "$rate" --seed "$seed" \
            --out "$dir" --quiet >"$dir.log" 2>&1
        rc=$?
        set -e
        case "$surface" in
            tilted:*) lim_mean="$max_mean_tilted" lim_rms="$max_rms_tilted" ;;
            *) lim_mean="$max_mean" lim_rms="$max_rms" ;;
        esac
        line="$(python3 - "$dir/metrics.json" "$rc" "$lim_mean" "$lim_rms" "$min_contact" <<'PY'
import json, math, sys
path, rc, max_mean, max_rms, min_contact = sys.argv[1], int(sys.argv[2]), *map(float, sys.argv[3:])
try:
    m = json.load(open(path))
except OSError:
    print(f"{rc:4d} {'-':>8} {'-':>8} {'-':>8} {'-':>8} {'-':>7}  FAIL (no metrics.json)")
    sys.exit(0)
# NaN (no adaptation period was reached) is written as null.
f = {k: math.nan if v is None else v for k, v in m["final"].items()}
mean, rms, contact = f["force_mean_error_n"], f["force_rms_error_n"], f["contact_fraction"]
why = []
if rc != 0:
    why.append(f"exit code {rc}")
if m.get("aborted"):
    why.append(f"aborted: {m['aborted']}")
if not mean <= max_mean:
    why.append(f"mean > {max_mean}")
if not rms <= max_rms:
    why.append(f"rms > {max_rms}")
if not contact >= min_contact:
    why.append(f"contact < {min_contact}")
ff = f["feedforward_only_force_rms_error_n"]
ff = "-" if math.isnan(ff) else f"{ff:.3f}"
verdict = "ok" if not why else "FAIL (" + ", ".join(why) + ")"
print(f"{rc:4d} {mean:8.3f} {rms:8.3f} {contact:8.3f} {ff:>8} {m['wall_s']:7.1f}  {verdict}")
PY
)"
        case "$line" in *FAIL*) failed=$((failed + 1)) ;; esac
        printf '%-10s %-13s %s\n' "$robot" "$surface" "$line" | tee -a "$summary"
        case "$line" in *FAIL*) tail -n 2 "$dir.log" | sed 's/^/    /' | tee -a "$summary" ;; esac
    done
done

echo "==> out of range: refused before anything runs (exit code 2)" | tee -a "$summary"
for surface in $refused; do
    set +e
    # A refused surface stops clap before anything runs; one that is
    # accepted would run a whole scenario (into a scratch directory).
    msg="$("$bin" wipe --surface "$surface" --quiet --out "$out/refused" 2>&1 >/dev/null)"
    rc=$?
    set -e
    msg="$(printf '%s\n' "$msg" | head -n 1)"
    if [ "$rc" -eq 2 ]; then verdict=ok; else verdict="FAIL (exit code $rc, want 2)"; failed=$((failed + 1)); fi
    printf '%-13s %4s  %s  %s\n' "$surface" "$rc" "$verdict" "$msg" | tee -a "$summary"
done

if [ "$failed" -gt 0 ]; then
    echo "==> $failed check(s) failed" | tee -a "$summary"
    exit 1
fi
echo "==> all passed" | tee -a "$summary"
