"""Shared by the `perimo wipe` grids (benches/option_grid.py,
benches/time_to_task.py): the release binary, one run into a scratch
directory with its metrics.json, and the machine line a table starts with.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
import time

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))


def default_binary() -> str:
    """$PERIMO_BIN, or the release binary of this checkout's target dir."""
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(REPO, "target"))
    return os.environ.get("PERIMO_BIN", os.path.join(target, "release", "perimo"))


def ensure_binary(binary: str) -> str:
    """`cargo build --release --bin perimo` when `binary` is the default and
    is missing."""
    if not os.path.exists(binary) and binary == default_binary():
        subprocess.run(["cargo", "build", "--release", "--bin", "perimo", "--quiet"],
                       cwd=REPO, check=True)
    return binary


def machine_line() -> str:
    """Date (UTC), cores and load average: what every number depends on."""
    with open("/proc/loadavg") as f:
        load = " ".join(f.read().split()[:3])
    return f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {os.cpu_count()} cores, load {load}"


def run_wipe(binary: str, args: list[str]) -> dict:
    """`perimo wipe --quiet ARGS --out <scratch>`: {"code", "wall_s",
    "stderr", "metrics" (None without metrics.json), "wrote" (whether the
    run directory exists)}; the scratch directory is removed."""
    out = tempfile.mkdtemp(prefix="perimo-grid-")
    target = os.path.join(out, "run")
    t0 = time.monotonic()
    p = subprocess.run([binary, "wipe", "--quiet", *args, "--out", target],
                       capture_output=True, text=True, stdin=subprocess.DEVNULL)
    rec = {"code": p.returncode, "wall_s": round(time.monotonic() - t0, 1),
           "stderr": p.stderr, "metrics": None, "wrote": os.path.exists(target)}
    try:
        with open(os.path.join(target, "metrics.json")) as f:
            rec["metrics"] = json.load(f)
    except (OSError, ValueError) as e:
        rec["error"] = str(e)
    shutil.rmtree(out, ignore_errors=True)
    return rec
