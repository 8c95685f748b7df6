"""Shared helpers of the side-by-side benchmarks: repeated timing with the
median, and the JSON rows that benches/peers/table.py prints.

Every row: {"bench", "impl", "what", "value", "unit", "repeats", "note"}.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time
from typing import Any, Callable

#: Repeats of every timed measurement; the median is reported.
REPEATS = int(os.environ.get("PEERS_REPEATS", "5"))

#: The clock of every timed measurement: the wall clock (``PEERS_CLOCK``
#: unset or ``wall``), or this process's CPU time (``cpu``), which leaves
#: out the time other processes' load keeps it waiting for a core, as the
#: median of single calls does on the Rust side.
CLOCK = (time.process_time if os.environ.get("PEERS_CLOCK", "wall") == "cpu"
         else time.perf_counter)


def median_seconds(run: Callable[[], Any], setup: Callable[[], Any] | None = None,
                   repeats: int = REPEATS) -> tuple[float, list[float]]:
    """Runs ``setup`` (untimed) then ``run`` (timed) ``repeats`` times after one
    untimed warm-up round; returns the median and all times, s."""
    if setup is not None:
        setup()
    run()
    times = []
    for _ in range(repeats):
        if setup is not None:
            setup()
        t0 = CLOCK()
        run()
        times.append(CLOCK() - t0)
    return statistics.median(times), times


def row(bench: str, impl: str, what: str, value: float, unit: str,
        note: str = "", repeats: int = REPEATS) -> dict[str, Any]:
    r = {"bench": bench, "impl": impl, "what": what, "value": value,
         "unit": unit, "repeats": repeats, "note": note}
    print(f"  {bench:<10} {impl:<34} {what:<34} {value:>14.4g} {unit:<8} {note}",
          file=sys.stderr)
    return r


def write(path: str, rows: list[dict[str, Any]], extra: dict[str, Any]) -> None:
    out = {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "load_average": os.getloadavg(),
        "rows": rows,
        **extra,
    }
    with open(path, "w") as f:
        json.dump(out, f, indent=1)
    print(f"wrote {path}", file=sys.stderr)
