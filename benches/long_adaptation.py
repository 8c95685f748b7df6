#!/usr/bin/env python3
"""Long adaptation (issue 17, "over 500 periods the error never grows"):
`perimo wipe --coach none --periods N` (release) over a grid of arms,
surfaces and methods, and per run the mean |F-F0| of each window of W
adaptation periods after the first 15.

    benches/long_adaptation.py [--bin target/release/perimo] [--periods 500]
                               [--window 50] [--robots ...] [--surfaces ...]
                               [--methods ...] [--seed 1] [--jobs 2]

A run misses the target ("grows") when a later window's mean exceeds the
smallest earlier one by more than --tolerance-n (0.05 N), when any
window's mean is above 0.5 N, when a period's peak after period 3 is
above 2 F0, or when it does not end normally. Exit code 0 whatever the
targets: this measures, it does not gate (the test
`wipe_scenarios::the_error_does_not_grow_over_long_adaptation` asserts a
looser bound on fewer periods).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import sys
import time

from wipe_common import default_binary, ensure_binary, machine_line, run_wipe

ROBOTS = "kuka-lwr4,armar3,cbi"
SURFACES = "flat,tilted:15,curved:0.35,step:0.01"
METHODS = "change-reference,direct,derived"


def windows(m: dict, periods: int, width: int) -> list[float]:
    """Mean |F-F0| per window of `width` adaptation periods from period 15."""
    p = [q["force_mean_error_n"] for q in m["periods"][:periods]]
    return [sum(p[a:a + width]) / len(p[a:a + width]) for a in range(15, len(p), width) if p[a:a + width]]


def verdict(r: dict, periods: int, width: int, tol: float) -> tuple[str, list[float]]:
    m = r["metrics"]
    if m is None or r["code"] != 0 or m.get("aborted"):
        return "run", []
    w = windows(m, periods, width)
    grew = any(w[i] > min(w[:i]) + tol for i in range(1, len(w)))
    peak = m.get("max_peak_after_period_3_n")
    bad = []
    if grew:
        bad.append("grows")
    if any(v > 0.5 for v in w):
        bad.append("acc")
    if peak is None or peak > 2.0 * m["force_target_n"]:
        bad.append("peak")
    if len(m["periods"]) < periods:
        bad.append("short")
    return ", ".join(bad) or "met", w


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=default_binary())
    ap.add_argument("--periods", type=int, default=500)
    ap.add_argument("--window", type=int, default=50)
    ap.add_argument("--tolerance-n", type=float, default=0.05)
    ap.add_argument("--robots", default=ROBOTS)
    ap.add_argument("--surfaces", default=SURFACES)
    ap.add_argument("--methods", default=METHODS)
    ap.add_argument("--seed", default="1")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    ensure_binary(a.bin)
    points = [(r, s, m) for r in a.robots.split(",") for s in a.surfaces.split(",")
              for m in a.methods.split(",")]
    start = machine_line()
    t0 = time.monotonic()

    def one(p):
        robot, surface, method = p
        return p, run_wipe(a.bin, ["--robot", robot, "--surface", surface, "--method", method,
                                   "--coach", "none", "--seed", a.seed, "--periods", str(a.periods)])

    rows = []
    with cf.ThreadPoolExecutor(a.jobs) as ex:
        for (robot, surface, method), r in ex.map(one, points):
            v, w = verdict(r, a.periods, a.window, a.tolerance_n)
            m = r["metrics"] or {}
            peak = m.get("max_peak_after_period_3_n")
            f0 = m.get("force_target_n", 6.0)
            rows.append(f"| {robot} | {surface} | {method} | "
                        + " ".join(f"{x:.3f}" for x in w)
                        + f" | {'–' if peak is None else format(peak / f0, '.2f')} | {v} |")
            print(rows[-1], flush=True)
    missed = sum(1 for r in rows if not r.endswith("| met |"))
    print(f"\n`benches/long_adaptation.py`: {len(points)} runs of {a.periods} periods, seed {a.seed}, "
          f"started {start}, {(time.monotonic() - t0) / 60:.1f} min with {a.jobs} jobs.\n")
    print(f"| arm | surface | method | mean \\|F-F0\\| per {a.window} periods from period 15, N "
          "| max peak > 3 / F0 | verdict |")
    print("| --- | --- | --- | --- | --- | --- |")
    print("\n".join(rows))
    print(f"\nRuns (of {len(points)}) missing the target: {missed}.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
