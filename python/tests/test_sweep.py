"""perimo.sweep: a grid of scenarios on threads (the GIL released) or any
concurrent.futures.Executor (dask.distributed), one table in grid order,
the same as `perimo sweep`'s; a failed scenario is a row with its error."""

from __future__ import annotations

import concurrent.futures as cf
import csv
import importlib.util
import pickle
import subprocess
from pathlib import Path
from typing import Any, Callable

import pytest

import perimo
from conftest import perimo_bin
from test_gil import assert_released

# Two real scenarios (one adaptation period each) and two whose URDF arm is
# missing: they fail at once, each a row with its error.
MISSING = "/nonexistent/perimo-test/arm.urdf"
GRID: dict[str, Any] = {
    "robot": ["kuka-lwr4", MISSING],
    "base_link": "base",
    "flange_link": "tool0",
    "surface": "flat",
    "seed": [1, 2],
    "periods": 1,
}
TIMING = {name for name, _, timing in perimo.sweep_columns() if timing}


def measured(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows without the columns that measure the machine (wall and step times)."""
    return [{k: v for k, v in r.items() if k not in TIMING} for r in rows]


@pytest.fixture(scope="module")
def threaded(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[dict[str, Any]], Path]:
    """The grid on the default executor (2 threads), its table in a directory."""
    out = tmp_path_factory.mktemp("sweep") / "threads"
    lines: list[tuple[int, int, str]] = []
    rows = perimo.sweep(GRID, jobs=2, out=out,
                        progress=lambda done, total, row: lines.append((done, total, row["status"])))
    assert [(d, t) for d, t, _ in lines] == [(1, 4), (2, 4), (3, 4), (4, 4)]
    assert sorted(s for _, _, s in lines) == ["error", "error", "ok", "ok"]
    return rows, out


def test_a_grid_file_gives_the_same_points(tmp_path: Path) -> None:
    file = tmp_path / "grid.toml"
    file.write_text(
        f'robot = ["kuka-lwr4", "{MISSING}"]\nbase_link = "base"\nflange_link = "tool0"\n'
        'surface = "flat"\nseed = [1, 2]\nperiods = 1\n'
    )
    assert perimo.sweep_points(file) == perimo.sweep_points(str(file)) == perimo.sweep_points(GRID)
    file.write_text("surfaces = 1\n")
    with pytest.raises(perimo.FileError, match="surfaces"):
        perimo.sweep_points(file)


def test_the_grid_is_expanded_in_rust_in_grid_order() -> None:
    points = perimo.sweep_points(GRID)
    assert [(p["index"], p["robot"], p["seed"]) for p in points] == [
        (0, "kuka-lwr4", 1), (1, "kuka-lwr4", 2), (2, MISSING, 1), (3, MISSING, 2)]
    assert all(p["surface"] == "flat" and p["coach"] == "none" and p["force"] == 6.0 for p in points)
    for grid, says in [
        ({"surface": ["flat", "wavy"]}, "`surface` wavy"),
        ({"method": "fast"}, "`method` fast"),
        ({"force": [6, 90]}, "`force` 90"),
        ({"surfaces": "flat"}, "surfaces"),
        ({"seed": 1.5}, "seed|u64|float"),
    ]:
        with pytest.raises(perimo.InvalidParameterError, match=says):
            perimo.sweep_points(grid)


def test_threads_give_one_table_in_grid_order_with_the_failures_as_rows(
    threaded: tuple[list[dict[str, Any]], Path],
) -> None:
    rows, out = threaded
    names = [name for name, _, _ in perimo.sweep_columns()]
    assert [list(r) for r in rows] == [names] * 4
    assert [(r["index"], r["status"]) for r in rows] == [(0, "ok"), (1, "ok"), (2, "error"), (3, "error")]
    for r in rows[:2]:
        assert r["error"] is None and 0 <= r["final.force_rms_error_n"] < 6.0
        assert r["learned_frequency_hz"] == pytest.approx(0.8, abs=0.05)
    for r in rows[2:]:
        assert "arm.urdf" in r["error"] and r["final.force_rms_error_n"] is None
    # Seeds differ, so do their runs.
    assert rows[0]["final.force_rms_error_n"] != rows[1]["final.force_rms_error_n"]
    with open(out / "sweep.csv", newline="") as f:
        table = list(csv.reader(f))
    assert table[0] == names and len(table) == 5
    # A directory that holds a sweep is not overwritten silently.
    with pytest.raises(perimo.PerimoError, match="earlier run"):
        perimo.sweep(GRID, out=out, progress=False)


def test_the_cli_writes_the_same_table(threaded: tuple[list[dict[str, Any]], Path], tmp_path: Path) -> None:
    rows, out = threaded
    cli = tmp_path / "cli"
    p = subprocess.run(
        [str(perimo_bin()), "sweep", "--robot", f"kuka-lwr4,{MISSING}", "--base-link", "base",
         "--flange-link", "tool0", "--surface", "flat", "--seed", "1,2", "--periods", "1",
         "--jobs", "2", "--quiet", "--out", str(cli)],
        capture_output=True, text=True, stdin=subprocess.DEVNULL,
    )
    assert p.returncode == 1, p.stdout + p.stderr  # a scenario failed
    timing = [i for i, (_, _, t) in enumerate(perimo.sweep_columns()) if t]

    def cells(path: Path) -> list[list[str]]:
        with open(path, newline="") as f:
            return [[c for i, c in enumerate(r) if i not in timing] for r in csv.reader(f)]

    assert cells(cli / "sweep.csv") == cells(out / "sweep.csv")


def test_one_scenario_releases_the_gil(threaded: tuple[list[dict[str, Any]], Path]) -> None:
    rows, _ = threaded
    point = perimo.sweep_points(GRID)[1]
    got: list[dict[str, Any]] = []
    assert_released(lambda: got.append(perimo.run_sweep_point(point)))
    # The same row as on the pool's threads: a run depends only on its point.
    assert measured(got) == measured(rows[1:2])


def test_what_an_executor_runs_is_picklable() -> None:
    assert pickle.loads(pickle.dumps(perimo.run_sweep_point)) is perimo.run_sweep_point
    assert pickle.loads(pickle.dumps(perimo.sweep_points(GRID))) == perimo.sweep_points(GRID)


def test_an_executor_that_fails_a_scenario_gives_a_row_not_a_lost_sweep() -> None:
    class Broken(cf.Executor):
        """Loses every scenario of seed 2."""

        def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future[Any]:
            f: cf.Future[Any] = cf.Future()
            if args[0]["seed"] == 2:
                f.set_exception(RuntimeError("worker lost"))
            else:
                f.set_result(perimo._core._sweep_failed_row(args[0], "skipped"))
            return f

    rows = perimo.sweep({"seed": [1, 2]}, executor=Broken(), progress=False)
    assert [r["error"] for r in rows] == ["skipped", "not run: RuntimeError: worker lost"]
    with pytest.raises(perimo.InvalidParameterError, match="jobs"):
        perimo.sweep({}, executor=Broken(), jobs=2)


@pytest.mark.skipif(importlib.util.find_spec("distributed") is None, reason="dask.distributed not installed")
def test_a_dask_local_cluster_gives_the_same_table(threaded: tuple[list[dict[str, Any]], Path],
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    from distributed import Client, LocalCluster

    rows, _ = threaded
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        got = perimo.sweep(GRID, executor=client.get_executor())
    assert measured(got) == measured(rows)
    # A line of progress per scenario on stderr, as `perimo sweep` prints it.
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("[")]
    assert len(err) == 4 and all("/4] #" in line for line in err), err


@pytest.mark.skipif(importlib.util.find_spec("pyarrow") is None, reason="pyarrow not installed")
def test_the_table_is_written_as_parquet_too(threaded: tuple[list[dict[str, Any]], Path]) -> None:
    import pyarrow.parquet as pq

    rows, out = threaded
    assert pq.read_table(out / "sweep.parquet").to_pylist() == rows


def test_ctrl_c_keeps_the_table_so_far(tmp_path: Path) -> None:
    """A KeyboardInterrupt at the first finished scenario: it is raised
    again with the whole table as `rows` (the finished scenarios as they
    ran, those not run saying so), and `out` holds that table."""
    grid = {**GRID, "seed": [1, 2, 3]}
    points = perimo.sweep_points(grid)
    real = [p["index"] for p in points if p["robot"] == "kuka-lwr4"]
    assert len(real) == 3

    def interrupt(done: int, total: int, row: dict[str, Any]) -> None:
        if done == 1:
            raise KeyboardInterrupt

    out = tmp_path / "stopped"
    with pytest.raises(KeyboardInterrupt) as caught:
        perimo.sweep(grid, jobs=1, out=out, progress=interrupt)
    rows = caught.value.rows  # type: ignore[attr-defined]
    stopped = "not run: the sweep was stopped (KeyboardInterrupt)"
    assert [r["index"] for r in rows] == list(range(len(points)))
    for r in rows:
        if r["error"] == stopped:
            assert r["status"] == "error" and r["final.force_rms_error_n"] is None
        elif r["robot"] == MISSING:
            assert "arm.urdf" in r["error"]
        else:
            assert r["status"] == "ok"
    # One thread runs the grid in order: the interrupt comes while the first
    # real scenario runs, so the two after it never start.
    assert [rows[i]["error"] for i in real[1:]] == [stopped, stopped]
    with open(out / "sweep.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert [int(r["index"]) for r in table] == list(range(len(points)))
    assert [r["error"] or None for r in table] == [r["error"] for r in rows]

    # An error of the caller's own is raised as it is.
    def broken(done: int, total: int, row: dict[str, Any]) -> None:
        raise ValueError("my callback")

    with pytest.raises(ValueError, match="my callback"):
        perimo.sweep({**GRID, "robot": MISSING}, jobs=1, progress=broken)
