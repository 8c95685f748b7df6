#!/usr/bin/env python3
"""Sweeps (issue 19): `perimo sweep` of 36 scenarios (the three preset arms
x flat, tilted:10 x the three methods x seeds 1, 2; `--coach none`) one by
one (`--jobs 1`) and on two threads (`--jobs 2`), then the same grid through
a dask `LocalCluster` (two worker processes of one thread each) with
`perimo.sweep(grid, executor=client.get_executor())`. Prints the wall times,
the speedup, and whether the three tables are equal in every column but the
timing ones (`wall_s`, `deadline_misses`, `control_step_us.*`).

    benches/sweep.py [--bin target/release/perimo] [--periods 5] [--write benches/RESULTS.md]

Run it with a Python that has perimo installed (e.g. .venv-test/bin/python
after scripts/python-test --prepare --install) and dask + distributed.
--write replaces the section "## Sweeps" of the file with the result
(appends it the first time). Exit code 0 whatever it measures.
"""

from __future__ import annotations

import argparse
import csv
import os
import re
import resource
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from wipe_common import default_binary, ensure_binary, machine_line  # noqa: E402

GRID = {
    "robot": ["kuka-lwr4", "armar3", "cbi"],
    "surface": ["flat", "tilted:10"],
    "method": ["change-reference", "direct", "derived"],
    "force": [6.0],
    "seed": [1, 2],
    "coach": "none",
}


def cli_sweep(binary: str, periods: int, jobs: int, out: str) -> tuple[float, float, int]:
    """`perimo sweep` of GRID: (wall s, CPU s (user + system), exit code)."""
    args = [binary, "sweep", "--quiet", "--jobs", str(jobs), "--periods", str(periods), "--out", out]
    for key in ("robot", "surface", "method", "force", "seed"):
        args += [f"--{key}", ",".join(str(v) for v in GRID[key])]
    args += ["--coach", str(GRID["coach"])]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    p = subprocess.run(args, capture_output=True, text=True, stdin=subprocess.DEVNULL)
    wall = time.monotonic() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode not in (0, 1):
        sys.exit(f"perimo sweep failed ({p.returncode}): {p.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, p.returncode


def dask_sweep(periods: int, out: str) -> float:
    """perimo.sweep of GRID through a LocalCluster of 2 processes: wall s."""
    from distributed import Client, LocalCluster

    import perimo

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        client.run(lambda: __import__("perimo"))  # imported before the clock starts
        t0 = time.monotonic()
        perimo.sweep({**GRID, "periods": periods}, executor=client.get_executor(), out=out,
                     progress=False)
        return time.monotonic() - t0


def table(path: str, drop: set[str]) -> list[list[str]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    keep = [i for i, name in enumerate(rows[0]) if name not in drop]
    return [[r[i] for i in keep] for r in rows]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin", default=default_binary())
    ap.add_argument("--periods", type=int, default=5)
    ap.add_argument("--write", metavar="RESULTS_MD")
    a = ap.parse_args()
    binary = ensure_binary(a.bin)
    import perimo

    timing = {name for name, _, t in perimo.sweep_columns() if t}
    n = len(perimo.sweep_points({**GRID, "periods": a.periods}))
    scratch = tempfile.mkdtemp(prefix="perimo-sweep-bench-")
    started = machine_line()
    wall1, cpu1, code1 = cli_sweep(binary, a.periods, 1, os.path.join(scratch, "jobs1"))
    after1 = machine_line()
    wall2, cpu2, code2 = cli_sweep(binary, a.periods, 2, os.path.join(scratch, "jobs2"))
    after2 = machine_line()
    walld = dask_sweep(a.periods, os.path.join(scratch, "dask"))
    ended = machine_line()
    t1, t2, td = (table(os.path.join(scratch, d, "sweep.csv"), timing) for d in ("jobs1", "jobs2", "dask"))
    status = t1[0].index("status")
    failed = sum(r[status] != "ok" for r in t1[1:])
    lines = [
        "## Sweeps",
        "",
        f"`benches/sweep.py` (issue 19): `{os.path.relpath(binary)}`, {n} scenarios (the three preset "
        "arms × flat, tilted:10 × change-reference, direct, derived × seeds 1, 2; 6 N, "
        f"{a.periods} periods of adaptation, `--coach none`, 500 Hz); {failed} of them ended in an "
        f"error row (exit codes {code1}, {code2}).",
        "",
        "| run | wall, s | CPU, s (user + system) | cores used (CPU / wall) | load before → after (1, 5, 15 min) |",
        "| --- | --- | --- | --- | --- |",
        f"| `perimo sweep --jobs 1` | {wall1:.1f} | {cpu1:.1f} | {cpu1 / wall1:.2f} | {started} → {after1} |",
        f"| `perimo sweep --jobs 2` | {wall2:.1f} | {cpu2:.1f} | {cpu2 / wall2:.2f} | → {after2} |",
        f"| `perimo.sweep` on a dask `LocalCluster` (2 processes × 1 thread) | {walld:.1f} | – | – | → {ended} |",
        "",
        f"**Speedup on 2 cores: {wall1 / wall2:.2f}×** (`--jobs 1` / `--jobs 2`; the target is ≥ 1.8×).",
        "",
        f"Tables equal in every column but the timing ones ({', '.join(sorted(timing))}): "
        f"`--jobs 2` = `--jobs 1`: **{'yes' if t2 == t1 else 'NO'}**; dask = `--jobs 1`: "
        f"**{'yes' if td == t1 else 'NO'}** ({len(t1) - 1} rows × {len(t1[0])} columns).",
        "",
    ]
    text = "\n".join(lines)
    print(text)
    if a.write:
        with open(a.write) as f:
            doc = f.read()
        pattern = re.compile(r"^## Sweeps\n.*?(?=^## |\Z)", re.S | re.M)
        doc = pattern.sub(lambda _: text + "\n", doc) if pattern.search(doc) else doc.rstrip("\n") + "\n\n" + text
        with open(a.write, "w") as f:
            f.write(doc)


if __name__ == "__main__":
    main()
