"""run_wipe: the `perimo wipe` scenario from Python.

The scenario is deterministic for a seed, so the metrics of a run from
Python must be the CLI's, number for number (except the wall-clock timings).
The CLI binary is PERIMO_BIN (scripts/python-test builds and exports it), or
target/debug/perimo, built here with cargo when it is missing.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_gil import assert_released

import perimo

REPO = Path(__file__).resolve().parents[2]

# Fields of metrics.json that measure the machine, not the scenario.
TIMING_FIELDS = {"wall_s", "control_step_us", "deadline_misses", "log_records_dropped"}


def perimo_bin() -> Path:
    env = os.environ.get("PERIMO_BIN")
    if env:
        path = Path(env)
        assert path.is_file(), f"PERIMO_BIN={env} does not exist"
        return path
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    path = target / "debug" / "perimo"
    if not path.is_file():
        cargo = shutil.which("cargo")
        if cargo is None:
            pytest.fail(
                f"the perimo CLI is needed to compare metrics: {path} is missing and there is "
                "no cargo to build it; set PERIMO_BIN or run `cargo build --bin perimo`"
            )
        subprocess.run([cargo, "build", "--bin", "perimo"], cwd=REPO, check=True)
    assert path.is_file(), f"`cargo build --bin perimo` did not produce {path}"
    return path


def cli_metrics(args: list[str], out: Path) -> dict[str, object]:
    subprocess.run(
        [str(perimo_bin()), "wipe", *args, "--out", str(out), "--quiet"],
        check=True,
        capture_output=True,
        text=True,
    )
    with open(out / "metrics.json") as f:
        m: dict[str, object] = json.load(f)
    return m


def without_timing(m: dict[str, object]) -> dict[str, object]:
    return {k: v for k, v in m.items() if k not in TIMING_FIELDS}


@pytest.fixture(scope="module")
def short_run(tmp_path_factory: pytest.TempPathFactory) -> perimo.WipeResult:
    """The default scenario (force coach) with 2 periods of adaptation, logged."""
    return perimo.run_wipe(periods=2, out_dir=tmp_path_factory.mktemp("wipe"))


@pytest.mark.parametrize(
    ("kwargs", "args"),
    [
        # The defaults must be the CLI's: only the periods are given.
        ({"periods": 2}, ["--periods", "2"]),
        (
            {
                "robot": "armar3",
                "surface": "flat",
                "method": "direct",
                "force": 5.0,
                "periods": 2,
                "coach": "none",
                "rate": 400.0,
                "seed": 3,
            },
            [
                "--robot", "armar3", "--surface", "flat", "--method", "direct",
                "--force", "5", "--periods", "2", "--coach", "none", "--rate", "400",
                "--seed", "3",
            ],
        ),
        (
            {"periods": 2, "restore_after_coaching": True},
            ["--periods", "2", "--restore-after-coaching"],
        ),
    ],
    ids=["defaults", "armar3-flat-direct", "restore-after-coaching"],
)
def test_metrics_equal_the_cli(
    tmp_path: Path, kwargs: dict[str, object], args: list[str]
) -> None:
    r = perimo.run_wipe(out_dir=tmp_path / "py", **kwargs)  # type: ignore[arg-type]
    cli = cli_metrics(args, tmp_path / "cli")
    py = r.metrics
    assert without_timing(py) == without_timing(cli)
    assert set(py) == set(cli)
    # The metrics.json the Python run wrote is the returned dict, exactly.
    with open(tmp_path / "py" / "metrics.json") as f:
        assert json.load(f) == py
    # A comparison that cannot fail is no test: the runs adapted over periods.
    assert len(py["periods"]) >= 2  # type: ignore[arg-type]


def test_the_run_writes_log_skill_and_metrics(short_run: perimo.WipeResult) -> None:
    assert short_run.out_dir is not None
    out = Path(short_run.out_dir)
    for name in ("run.mcap", "metrics.json", "skill.json"):
        assert (out / name).stat().st_size > 0, name
    saved = perimo.Skill.load(out / "skill.json")
    assert saved.to_dict() == short_run.skill.to_dict()


def test_traces(short_run: perimo.WipeResult) -> None:
    r = short_run
    m = r.metrics
    n = len(r)
    assert n > 1000
    for name in ("time", "force", "desired_force", "phi", "frequency_hz"):
        a = getattr(r, name)
        assert a.shape == (n,) and a.dtype == np.float64, name
    assert r.position.shape == (n, 3)
    assert r.phase.dtype == np.uint8 and r.phase.shape == (n,)
    # One sample per control step at the control rate.
    dt = np.diff(r.time)
    assert np.allclose(dt, 1.0 / m["rate_hz"], atol=1e-9)
    assert math.isclose(r.time[-1], m["simulated_s"], rel_tol=1e-12)
    # The phases run in the order of section 5: demonstrate first, contact last.
    names = [perimo.PHASE_NAMES[c] for c in r.phase]
    assert names[0] == "demonstrate"
    assert names[-1] in ("adapt", "coach")
    seen = list(dict.fromkeys(names))
    assert seen[:3] == ["demonstrate", "reproduce", "seek-contact"], seen
    # The desired force is F_0 once the arm looks for the surface.
    contact = np.isin(r.phase, [4, 5])
    assert np.all(r.desired_force[contact] == m["force_target_n"])
    # The frequency at the end is the learned one (0.8 Hz demonstrated).
    assert math.isclose(r.frequency_hz[-1], m["learned_frequency_hz"], rel_tol=1e-9)
    assert abs(m["learned_frequency_hz"] - 0.8) < 0.02
    assert math.isclose(r.skill.frequency_hz, m["learned_frequency_hz"], rel_tol=1e-9)
    # The phase stays in [0, 2 pi).
    assert r.phi.min() >= 0.0 and r.phi.max() < 2 * math.pi
    # The traces are new arrays each time (the result stays unchanged).
    r.force[:] = 0.0
    assert r.force.any()


def test_repr_shows_the_arguments(short_run: perimo.WipeResult) -> None:
    text = repr(short_run)
    for part in ['robot="kuka-lwr4"', 'surface="tilted:10"', 'method="change-reference"',
                 "force=6.0", "periods=2", 'coach="force"', "rate=500.0", "seed=1"]:
        assert part in text, (part, text)


def test_run_wipe_releases_the_gil() -> None:
    assert_released(lambda: perimo.run_wipe(periods=1, coach="none"))


def test_starting_from_a_skill_skips_the_demonstration(short_run: perimo.WipeResult) -> None:
    r = perimo.run_wipe(periods=1, coach="none", skill=short_run.skill)
    assert 1 not in r.phase  # no "demonstrate"
    assert math.isclose(r.frequency_hz[0], short_run.skill.frequency_hz)


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"robot": "ur5"}, "robot"),
        ({"surface": "bumpy"}, "surface"),
        ({"surface": "tilted:45"}, "surface"),
        ({"surface": "tilted:x"}, "surface"),
        ({"method": "pid"}, "method"),
        ({"coach": "dance"}, "coach"),
        ({"force": 0.0}, "force"),
        ({"force": -1.0}, "force"),
        ({"force": 51.0}, "force"),
        ({"force": 36.0}, "force"),
        ({"force": 0.5}, "force"),
        ({"force": float("nan")}, "force"),
        ({"rate": 50.0}, "rate"),
        ({"rate": float("inf")}, "rate"),
        ({"periods": 0}, "periods"),
        ({"periods": -1}, "periods"),
        ({"periods": 1001}, "periods"),
        ({"seed": -1}, "seed"),
        ({"skill": 42}, "skill"),
        ({"force_modulation": 1.0}, "force_modulation"),
        ({"force_modulation": -0.1}, "force_modulation"),
        ({"overwrite": "yes"}, "overwrite"),
    ],
)
def test_bad_arguments_raise_invalid_parameter_naming_them(
    kwargs: dict[str, object], argument: str
) -> None:
    with pytest.raises(perimo.InvalidParameterError, match=f"`{argument}`"):
        perimo.run_wipe(**kwargs)  # type: ignore[arg-type]


def test_an_unwritable_out_dir_raises_file_error(tmp_path: Path) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    with pytest.raises(perimo.FileError) as e:
        perimo.run_wipe(periods=1, coach="none", out_dir=blocker / "run")
    assert e.value.path is not None and "a-file" in e.value.path


def test_an_earlier_run_is_replaced_only_with_overwrite(tmp_path: Path) -> None:
    """As `perimo wipe --out`: a directory that holds a run is refused, with
    nothing changed, unless overwrite=True."""
    out = tmp_path / "run"
    perimo.run_wipe(periods=1, coach="none", out_dir=out)
    before = (out / "metrics.json").read_bytes()
    with pytest.raises(perimo.PerimoError, match="earlier run"):
        perimo.run_wipe(periods=1, coach="none", seed=2, out_dir=out)
    assert (out / "metrics.json").read_bytes() == before
    again = perimo.run_wipe(periods=1, coach="none", seed=2, out_dir=out, overwrite=True)
    written = (out / "metrics.json").read_bytes()
    assert written != before  # another seed: another demonstration
    assert json.loads(written)["learned_frequency_hz"] == again.metrics["learned_frequency_hz"]


def test_wall_clock_stamps_the_log_with_unix_time(tmp_path: Path) -> None:
    """As `perimo wipe --wall-clock`: the log's times are UNIX time, not the
    simulated time from 0."""
    import time

    start = time.time()
    perimo.run_wipe(periods=1, coach="none", out_dir=tmp_path / "wall", wall_clock=True)
    perimo.run_wipe(periods=1, coach="none", out_dir=tmp_path / "sim")
    wall = perimo.read_log(tmp_path / "wall")["/force"]["log_time"]
    sim = perimo.read_log(tmp_path / "sim")["/force"]["log_time"]
    assert start - 1.0 <= wall.min() and wall.max() <= time.time() + 1.0
    assert sim.min() < 60.0


def test_force_modulation_makes_the_reference_force_follow_the_phase() -> None:
    """Fig. 7: the desired force swings force (1 ± M) over the period."""
    run = perimo.run_wipe(periods=2, coach="none", method="direct", force_modulation=0.3)
    adapt = run.phase == perimo.PHASE_NAMES.index("adapt")
    desired, phi = run.desired_force[adapt], run.phi[adapt]
    assert desired.max() == pytest.approx(6.0 * 1.3, rel=0.02)
    assert desired.min() == pytest.approx(6.0 * 0.7, rel=0.02)
    np.testing.assert_allclose(desired, 6.0 * (1.0 + 0.3 * np.sin(phi)), rtol=0.02)


def test_a_skill_that_does_not_say_its_arm_is_refused_unless_allowed() -> None:
    """A skill from the Python API records no arm: run_wipe refuses it up
    front, as `perimo wipe --skill` does, unless allow_foreign_skill."""
    learned = perimo.Skill.from_dmp(perimo.PeriodicDmp(3, 40, 5.0))
    with pytest.raises(perimo.InvalidParameterError, match="does not say which arm"):
        perimo.run_wipe(periods=1, coach="none", skill=learned)


def test_a_missing_skill_file_raises_file_error(tmp_path: Path) -> None:
    with pytest.raises(perimo.FileError):
        perimo.run_wipe(periods=1, skill=tmp_path / "missing.json")


def test_robot_names_are_accepted() -> None:
    assert perimo.robot_names() == ["kuka-lwr4", "armar3", "cbi"]
    assert perimo.PHASE_NAMES[4] == "adapt"


def test_ctrl_c_stops_run_wipe_and_finishes_the_log(tmp_path: Path) -> None:
    """SIGINT during run_wipe raises KeyboardInterrupt within a fraction of a
    second (the Rust loop is told to stop), and the log it wrote is whole."""
    code = (
        "import os, signal, sys, threading, time, perimo\n"
        # A shell's background job starts with SIGINT ignored, and Python
        # then installs no handler: restore the default one.
        "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
        "threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT)).start()\n"
        "t = time.perf_counter()\n"
        "try:\n"
        "    r = perimo.run_wipe(periods=1000, coach='none', out_dir=sys.argv[1])\n"
        "    print('returned', repr(r.metrics['aborted']).replace(' ', '_'))\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', time.perf_counter() - t)\n"
    )
    r = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0, r.stderr
    word, seconds = r.stdout.split()
    assert word == "interrupted", (r.stdout, r.stderr)
    assert float(seconds) < 3.0  # 1000 periods would take minutes
    log = perimo.read_log(tmp_path / "run.mcap")
    assert len(log["/force"]["log_time"]) > 10


def test_restore_after_coaching_returns_to_the_original_pattern() -> None:
    """Fig. 10: the force coach changes the motion, then it is switched back
    to the original pattern; over the whole period the restored motion is
    within 1 mm of the one before coaching (in the table's plane)."""
    r = perimo.run_wipe(periods=6, restore_after_coaching=True)
    c = r.metrics["coaching"]
    assert c["coached_distance_m"] >= 0.010, c
    assert c["restored_distance_m"] <= 0.001, c
    assert c["restored_at_s"] > 0.0, c
    # Without the flag the metrics do not have these keys.
    assert "restored_distance_m" not in perimo.run_wipe(periods=1, coach="none").metrics["coaching"]
