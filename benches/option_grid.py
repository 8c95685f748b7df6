#!/usr/bin/env python3
"""Every documented `perimo wipe` option across its range, on each preset arm.

Each run must either end with exit code 0 and final metrics (a number for
the final force error, no `aborted`), or be refused before the first step
(exit code 2, nothing written). One option is varied at a time from the
defaults; the edges of each documented range are included.

    benches/option_grid.py [--bin target/release/perimo] [--robots kuka-lwr4,armar3,cbi]
                           [--long] [--jobs 2] [--sample N]

--long adds the slow points (--periods at its maximum). --sample N runs
only every N-th point (CI runs a sample in tests/cli_exits.rs instead).
Prints one line per run and a table at the end; exits 1 if any run broke
the rule above.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import sys

from wipe_common import default_binary, ensure_binary, run_wipe

# (flag, values that must run, values that must be refused up front)
GRID = [
    ("--surface", ["flat", "tilted:-15", "tilted:10", "tilted:15", "curved:0.2",
                   "curved:1", "curved:5", "curved:10", "step:0.01", "step:-0.01",
                   "step:0.02", "step:-0.02", "step:-0.05"],
     ["tilted:16", "tilted:-30", "curved:0.1", "curved:11", "step:0.03", "step:-0.06", "bumpy"]),
    ("--method", ["change-reference", "direct", "derived"], ["pid"]),
    ("--force", ["1", "3", "6", "12", "20", "35"], ["0", "0.5", "1e-9", "36", "50", "nan"]),
    ("--periods", ["1", "2", "5", "15", "40"], ["0", "1001"]),
    ("--rate", ["100", "150", "199", "250", "1000", "2000"], ["99", "2001", "inf"]),
    ("--coach", ["none", "force", "gesture", "markers"], ["shout"]),
    ("--seed", ["0", "7", "123456789"], ["-1"]),
]
LONG = [("--periods", ["1000"], [])]


def run(binary: str, robot: str, flag: str, value: str, must_run: bool) -> dict:
    r = run_wipe(binary, ["--robot", robot, flag, value])
    rec = {"robot": robot, "flag": flag, "value": value, "expect": "run" if must_run else "refuse",
           "code": r["code"], "wall_s": r["wall_s"], "ok": False, "note": ""}
    if must_run:
        try:
            m = r["metrics"]
            if m is None:
                raise ValueError(r.get("error"))
            fin = m["final"]
            rec["mean_n"] = fin["force_mean_error_n"]
            rec["rms_n"] = fin["force_rms_error_n"]
            rec["contact"] = fin["contact_fraction"]
            rec["ok"] = r["code"] == 0 and m.get("aborted") is None and isinstance(rec["mean_n"], float)
            if not rec["ok"]:
                rec["note"] = f"aborted={m.get('aborted')}"
        except (KeyError, ValueError) as e:
            rec["note"] = f"no metrics ({e}); {r['stderr'].strip().splitlines()[-1:] }"
    else:
        rec["ok"] = r["code"] == 2 and not r["wrote"]
        rec["note"] = (r["stderr"].strip().splitlines() or [""])[-1][:100]
    if "panicked" in r["stderr"]:
        rec["ok"] = False
        rec["note"] = "PANIC " + rec["note"]
    return rec


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=default_binary())
    ap.add_argument("--robots", default="kuka-lwr4,armar3,cbi")
    ap.add_argument("--long", action="store_true")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--sample", type=int, default=1)
    ap.add_argument("--json", help="write every record here")
    ap.add_argument("--flags", help="only these options, comma-separated (e.g. --force,--rate)")
    a = ap.parse_args()
    points = []
    for robot in a.robots.split(","):
        for flag, good, bad in GRID + (LONG if a.long else []):
            if a.flags and flag not in a.flags.split(","):
                continue
            points += [(robot, flag, v, True) for v in good]
            points += [(robot, flag, v, False) for v in bad]
    points = points[:: a.sample]
    ensure_binary(a.bin)
    recs = []
    with cf.ThreadPoolExecutor(a.jobs) as ex:
        for rec in ex.map(lambda p: run(a.bin, *p), points):
            recs.append(rec)
            extra = ""
            if isinstance(rec.get("mean_n"), float):
                extra = (f"mean {rec['mean_n']:.3f} N rms {rec['rms_n']:.3f} N "
                         f"contact {100 * rec['contact']:.1f} %")
            print(f"{'ok  ' if rec['ok'] else 'FAIL'} {rec['robot']:9} {rec['flag']:9} {rec['value']:12} "
                  f"exit {rec['code']:3} {rec['wall_s']:6.1f} s  {extra} {rec['note']}", flush=True)
    bad = [r for r in recs if not r["ok"]]
    print(f"\n{len(recs) - len(bad)}/{len(recs)} as documented")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(recs, f, indent=1)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
