"""Sweeps: a grid of ``perimo wipe`` scenarios (robots x surfaces x methods
x forces x seeds) on every core or on any ``concurrent.futures.Executor``
(a ``dask.distributed`` client's ``get_executor()``, Ray through
``ObjectRef.future()``), and one table of their metrics.

The grid is expanded and checked in Rust (``sweep_points``), the same way
``perimo sweep`` expands it; each scenario is a plain dict, run by
``run_sweep_point`` (a top-level function: picklable) with the GIL
released. Rows come back in grid order whatever order they finished in.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import sys
from typing import Any, Callable, Mapping, Union

from perimo import _core
from perimo._core import InvalidParameterError, sweep_columns, sweep_points

Row = dict[str, Any]
Progress = Union[bool, Callable[[int, int, Row], object]]

__all__ = ["Row", "run_sweep_point", "sweep"]


def run_sweep_point(point: Mapping[str, Any]) -> Row:
    """Runs one scenario of ``sweep_points`` (a plain dict), GIL released, and
    returns its row; a scenario that fails is a row with ``status`` "error"
    and its ``error``. What ``sweep`` submits to an executor: a module-level
    function, pickled by reference, so a worker process or machine with
    perimo installed can run it."""
    return _core._run_sweep_point(dict(point))


def _plain(value: Any) -> Any:
    """A grid value as plain data: paths as str, tuples as lists."""
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _grid(grid: Mapping[str, Any] | str | os.PathLike[str]) -> dict[str, Any] | str:
    """`grid` as ``sweep_points`` takes it: a grid file's path as it is; in a
    dict, ``tool_mount`` as ``run_wipe`` takes it (six numbers) becomes the
    CLI's "x y z roll pitch yaw"."""
    if isinstance(grid, (str, os.PathLike)):
        return os.fspath(grid)
    if not isinstance(grid, Mapping):
        raise InvalidParameterError(f"`grid` must be a dict or a path, got {type(grid).__name__}")
    plain = {k: _plain(v) for k, v in grid.items()}
    mount = plain.get("tool_mount")
    if isinstance(mount, list) and all(isinstance(v, (int, float)) for v in mount):
        plain["tool_mount"] = " ".join(repr(float(v)) for v in mount)
    return plain


def _parquet(rows: list[Row], path: str) -> bool:
    """Writes `rows` to `path` as Parquet, typed by ``sweep_columns()``;
    False when pyarrow is not installed."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return False
    types = {"int": pa.int64(), "float": pa.float64(), "str": pa.string()}
    schema = pa.schema([(name, types[kind]) for name, kind, _ in sweep_columns()])
    pq.write_table(pa.Table.from_pylist(rows, schema=schema), path)
    return True


def sweep(
    grid: Mapping[str, Any] | str | os.PathLike[str],
    executor: cf.Executor | None = None,
    *,
    jobs: int | None = None,
    out: str | os.PathLike[str] | None = None,
    overwrite: bool = False,
    progress: Progress = True,
) -> list[Row]:
    """Runs every scenario of `grid` and returns the table: one dict per
    scenario, in grid order, with every column of ``sweep_columns()`` (the
    point, ``status`` "ok" or "error", ``error``, ``wall_s`` and the
    metrics; ``None`` where nothing was measured).

    `grid` is a dict of ``run_wipe``'s arguments ``robot``, ``surface``,
    ``method``, ``force``, ``seed`` (each one value or a list), ``periods``,
    ``coach``, ``rate`` and the URDF options (``base_link``, ``flange_link``,
    ``tool_mount``, ``package_dirs``, ``control``: for every URDF arm of ``robot``)
    and ``config`` (a ``perimo run`` configuration file whose ``[controller]``
    table every scenario starts from, as ``perimo sweep --config``; without
    ``method`` its law runs); missing keys take ``perimo sweep``'s defaults. A bad value raises InvalidParameterError before
    anything runs.

    Without `executor` the scenarios run on `jobs` threads (default: the
    cores), the GIL released. With one (anything with ``submit`` returning
    ``concurrent.futures.Future``: ``dask.distributed.Client(...)
    .get_executor()``, a ``ProcessPoolExecutor``, ...) each scenario is
    ``executor.submit(run_sweep_point, point)``, `point` a plain dict; the
    executor is not shut down. A scenario that fails, or whose executor
    fails it, is a row with its error; the sweep goes on.

    `out`: a directory that gets ``sweep.csv`` (and ``sweep.parquet`` when
    pyarrow is installed), held from before the first scenario; refused if
    it holds an earlier run or sweep, unless `overwrite`. `progress`: True
    prints a line per finished scenario to stderr (as ``perimo sweep``), a
    callable is called ``progress(done, total, row)`` instead, False is
    quiet.

    Ctrl-C (a KeyboardInterrupt, or any other BaseException) stops the
    sweep: the scenarios not started are cancelled, and the exception is
    raised again carrying the whole table as its ``rows`` attribute, the
    scenarios that did not finish as rows whose ``error`` is ``not run: the
    sweep was stopped (KeyboardInterrupt)``; with `out` the table is written
    first, as ``perimo sweep`` writes it. (Scenarios already running on the
    default threads finish in the background: a thread cannot be stopped.)
    """
    points = sweep_points(_grid(grid))
    if jobs is not None:
        if executor is not None:
            raise InvalidParameterError("`jobs` is for the default executor; size yours yourself")
        if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
            raise InvalidParameterError(f"`jobs` must be an integer >= 1, got {jobs!r}")
    held = _core._SweepOut(out, overwrite) if out is not None else None
    try:
        try:
            rows = _run(points, executor, jobs, progress)
        except _Interrupted as stop:
            # Ctrl-C (or another BaseException): the table so far is kept, as
            # `perimo sweep` keeps it, and the exception goes on with it.
            if held is not None:
                _write(held, stop.rows)
            stop.cause.rows = stop.rows  # type: ignore[attr-defined]
            raise stop.cause from None
        if held is not None:
            _write(held, rows)
    finally:
        if held is not None:
            held.close()
    return rows


def _write(held: Any, rows: list[Row]) -> None:
    """`sweep.csv` (and `sweep.parquet`) of `rows` into the held directory."""
    _parquet(rows, os.path.join(os.path.dirname(held.write_csv(rows)), "sweep.parquet"))


class _Interrupted(Exception):
    """`_run` stopped by `cause` (a KeyboardInterrupt, ...), with the rows so far."""

    def __init__(self, cause: BaseException, rows: list[Row]) -> None:
        super().__init__(str(cause))
        self.cause = cause
        self.rows = rows


def _run(
    points: list[dict[str, Any]],
    executor: cf.Executor | None,
    jobs: int | None,
    progress: Progress,
) -> list[Row]:
    """The rows of `points`, in their order."""
    own = executor is None
    ex = executor or cf.ThreadPoolExecutor(
        max_workers=jobs or os.cpu_count() or 1, thread_name_prefix="perimo-sweep"
    )
    rows: list[Row | None] = [None] * len(points)
    futures: dict[cf.Future[Row], dict[str, Any]] = {}
    try:
        for p in points:
            futures[ex.submit(run_sweep_point, p)] = p
        for done, fut in enumerate(cf.as_completed(futures), 1):
            p = futures[fut]
            try:
                row = fut.result()
            except Exception as e:  # the executor's failure, not the scenario's
                row = _core._sweep_failed_row(p, f"not run: {type(e).__name__}: {e}")
            rows[p["index"]] = row
            if callable(progress):
                progress(done, len(points), row)
            elif progress:
                print(_core._sweep_progress(done, len(points), row), file=sys.stderr, flush=True)
    except BaseException as e:
        for f in futures:
            f.cancel()
        if own:
            # The scenarios already running finish in their threads (a
            # thread cannot be stopped); their rows are taken if done by now.
            ex.shutdown(wait=False, cancel_futures=True)
        if isinstance(e, Exception):
            raise
        for fut, p in futures.items():
            if rows[p["index"]] is None and fut.done() and not fut.cancelled() and fut.exception() is None:
                rows[p["index"]] = fut.result()
        stopped = f"not run: the sweep was stopped ({type(e).__name__})"
        raise _Interrupted(e, [r if r is not None else _core._sweep_failed_row(p, stopped)
                               for r, p in zip(rows, points)]) from None
    if own:
        ex.shutdown()
    return [r if r is not None else _core._sweep_failed_row(p, "not run") for r, p in zip(rows, points)]
