#!/usr/bin/env python3
"""Time to task (issue 17): how soon `perimo wipe` (release) goes from the
person's demonstration to holding the force, over the issue's grid: the
three preset arms × flat, tilted 5° and 15°, curved 0.35 m and 1 m, a 1 cm
step × the three methods × seeds, with `--coach none`, and one coached
variant (`--coach force`, the default run's pushes) for the recovery.

    benches/time_to_task.py [--bin target/release/perimo] [--seeds 1,2,3]
                            [--coached-seeds 1] [--robots ...] [--surfaces ...]
                            [--methods ...] [--jobs 2] [--write benches/RESULTS.md]

Per cell (arm, surface, method) the table gives, per seed (a/b/c), the
metrics of metrics.json (README "metrics.json"): demo_periods_to_lock,
periods_to_force_tolerance, time_to_task_s, first_contact_peak_n and
max_peak_after_period_3_n over F0, the final mean |F-F0| (coach none),
recovery_periods_after_coaching (the coached runs), and which of the
issue's targets the cell misses in any seed:

  lock  demonstration locked within 1 % in <= 5 periods
  tol   periods_to_force_tolerance <= 3
  rec   back within the tolerance <= 2 periods after coaching
  peak0 first-contact peak <= 1.5 F0
  peak  no period's peak above 2 F0 after period 3
  acc   final mean <= 0.5 N, RMS <= 1 N, contact >= 99 %
  run   the run ended with exit code 0, not aborted

(The issue's "over 500 periods the error never grows" is not run here.)
--write replaces the section "## Time to task" of the file with the table
(appends it the first time). Exit code 0 whatever the targets: this
measures, it does not gate.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import math
import re
import sys
import time

from wipe_common import default_binary, ensure_binary, machine_line, run_wipe

ROBOTS = "kuka-lwr4,armar3,cbi"
SURFACES = "flat,tilted:5,tilted:15,curved:0.35,curved:1,step:0.01"
METHODS = "change-reference,direct,derived"

# The issue's targets.
LOCK_PERIODS = 5
TOL_PERIODS = 3
RECOVERY_PERIODS = 2
FIRST_PEAK_F0 = 1.5
PEAK_F0 = 2.0
FINAL_MEAN_N, FINAL_RMS_N, FINAL_CONTACT = 0.5, 1.0, 0.99


def num(v, fmt: str) -> str:
    return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)


def misses(r: dict, coached: bool) -> set[str]:
    """The targets run `r` misses."""
    m = r["metrics"]
    if m is None or r["code"] != 0 or m.get("aborted"):
        return {"run"}
    f0 = m["force_target_n"]
    out = set()
    le = lambda v, lim: v is not None and v <= lim  # noqa: E731 (None: never, a miss)
    if coached:
        if not le(m["recovery_periods_after_coaching"], RECOVERY_PERIODS):
            out.add("rec")
        return out
    if not le(m["demo_periods_to_lock"], LOCK_PERIODS):
        out.add("lock")
    if not le(m["periods_to_force_tolerance"], TOL_PERIODS):
        out.add("tol")
    if not le(m["first_contact_peak_n"], FIRST_PEAK_F0 * f0):
        out.add("peak0")
    if not le(m["max_peak_after_period_3_n"], PEAK_F0 * f0):
        out.add("peak")
    fin = m["final"]
    if not (le(fin["force_mean_error_n"], FINAL_MEAN_N) and le(fin["force_rms_error_n"], FINAL_RMS_N)
            and (fin["contact_fraction"] or 0.0) >= FINAL_CONTACT):
        out.add("acc")
    return out


def table(cells: dict, seeds: list[str], coached_seeds: list[str], header: str) -> str:
    lines = [header, "",
             "| arm | surface | method | lock, periods | to tolerance, periods | time to task, s "
             "| first peak / F0 | max peak > 3 / F0 | final mean, N | recovery, periods | targets missed |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    tally: dict[str, int] = {}
    for (robot, surface, method), runs in cells.items():
        free = [runs.get(("none", s)) for s in seeds]
        coach = [runs.get(("force", s)) for s in coached_seeds]
        def col(key, fmt, rs=free, f0=False):
            vals = []
            for r in rs:
                m = r and r["metrics"]
                if not m:
                    vals.append("✗")
                    continue
                v = m[key] if not isinstance(key, tuple) else m[key[0]][key[1]]
                if f0 and v is not None:
                    v = v / m["force_target_n"]
                vals.append(num(v, fmt))
            return "/".join(vals)
        miss = set()
        for r in free:
            miss |= misses(r, False) if r else {"run"}
        for r in coach:
            miss |= misses(r, True) if r else {"run"}
        for k in miss:
            tally[k] = tally.get(k, 0) + 1
        order = ["run", "lock", "tol", "rec", "peak0", "peak", "acc"]
        verdict = ", ".join(k for k in order if k in miss) or "all met"
        lines.append(
            f"| {robot} | {surface} | {method} | {col('demo_periods_to_lock', '.1f')} "
            f"| {col('periods_to_force_tolerance', 'd')} | {col('time_to_task_s', '.1f')} "
            f"| {col('first_contact_peak_n', '.2f', f0=True)} | {col('max_peak_after_period_3_n', '.2f', f0=True)} "
            f"| {col(('final', 'force_mean_error_n'), '.3f')} "
            f"| {col('recovery_periods_after_coaching', 'd', rs=coach)} | {verdict} |")
    n = len(cells)
    lines += ["", "Cells (of %d) missing each target: " % n
              + ", ".join(f"{k} {tally.get(k, 0)}" for k in ["run", "lock", "tol", "rec", "peak0", "peak", "acc"])
              + "."]
    return "\n".join(lines) + "\n"


def write_section(path: str, section: str) -> None:
    try:
        text = open(path).read()
    except OSError:
        text = ""
    pat = re.compile(r"^## Time to task\b.*?(?=^## |\Z)", re.S | re.M)
    if pat.search(text):
        text = pat.sub(lambda _: section + "\n", text, count=1)
    else:
        text = text.rstrip("\n") + "\n\n" + section
    with open(path, "w") as f:
        f.write(text)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=default_binary())
    ap.add_argument("--robots", default=ROBOTS)
    ap.add_argument("--surfaces", default=SURFACES)
    ap.add_argument("--methods", default=METHODS)
    ap.add_argument("--seeds", default="1,2,3", help="seeds of the --coach none runs")
    ap.add_argument("--coached-seeds", default="1", help="seeds of the --coach force runs ('' for none)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--write", help="replace the section '## Time to task' of this file with the table")
    ap.add_argument("--note", default="", help="a line under the section's header (e.g. what grid was reduced)")
    a = ap.parse_args()
    ensure_binary(a.bin)
    seeds = [s for s in a.seeds.split(",") if s]
    coached = [s for s in a.coached_seeds.split(",") if s]
    cells: dict = {}
    points = []
    for robot in a.robots.split(","):
        for surface in a.surfaces.split(","):
            for method in a.methods.split(","):
                cells[(robot, surface, method)] = {}
                points += [(robot, surface, method, "none", s) for s in seeds]
                points += [(robot, surface, method, "force", s) for s in coached]
    start = machine_line()
    t0 = time.monotonic()

    def one(p):
        robot, surface, method, coach, seed = p
        return p, run_wipe(a.bin, ["--robot", robot, "--surface", surface, "--method", method,
                                   "--coach", coach, "--seed", seed])

    with cf.ThreadPoolExecutor(a.jobs) as ex:
        for (robot, surface, method, coach, seed), r in ex.map(one, points):
            cells[(robot, surface, method)][(coach, seed)] = r
            m = r["metrics"] or {}
            print(f"{robot:9} {surface:12} {method:16} {coach:5} seed {seed}: exit {r['code']} "
                  f"{r['wall_s']:5.1f} s lock {m.get('demo_periods_to_lock')} tol "
                  f"{m.get('periods_to_force_tolerance')} tt {m.get('time_to_task_s')} "
                  f"rec {m.get('recovery_periods_after_coaching')} "
                  f"missed {sorted(misses(r, coach == 'force'))}", flush=True)
    wall = time.monotonic() - t0
    header = (f"## Time to task\n\n`benches/time_to_task.py` (issue 17), release binary. Started {start}; "
              f"{len(points)} runs in {wall / 60:.1f} min with {a.jobs} jobs; ended {machine_line()}.\n"
              f"Seeds {'/'.join(seeds)} with `--coach none` (values per seed, a/b/c); the recovery column "
              f"from `--coach force` with seed(s) {'/'.join(coached) or '–'}. "
              f"`–`: never (null). 15 periods of adaptation, 500 Hz, F0 = 6 N.\n"
              + (f"\n{a.note}\n" if a.note else "")
              + "\nTargets (missed in any seed): lock = locked within 1 % in ≤ 5 demonstration periods; "
              "tol = `periods_to_force_tolerance` ≤ 3; rec = back within the tolerance ≤ 2 periods after "
              "coaching; peak0 = first-contact peak ≤ 1.5 F0; peak = no period's peak above 2 F0 after "
              "period 3; acc = final mean ≤ 0.5 N, RMS ≤ 1 N, contact ≥ 99 %; run = exit code 0, not "
              "aborted. The 500-period growth check is not part of this grid.")
    section = table(cells, seeds, coached, header)
    print("\n" + section)
    if a.write:
        write_section(a.write, section)
    return 0


if __name__ == "__main__":
    sys.exit(main())
