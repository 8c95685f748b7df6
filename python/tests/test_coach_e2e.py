"""End to end: `perimo run` wipes on the built-in simulator (ARMAR-III, as
the paper's Fig. 12) in one process; `python -m perimo.coach` plays the
scripted visual-coaching session in another, over real iceoryx2 shared
memory. The recorded controller states must show the four gestures'
effects: a pull moves the motion towards the hand in the coached part of the
period, a push away from it, pointing moves the centre of wiping to the
target, and the open hand lowers the frequency (and it comes back).

The daemon binary is `$PERIMO_BIN`, else `$CARGO_TARGET_DIR/debug/perimo`
(or the repository's `target/debug/perimo`), which `cargo test` builds
before the Python tests in `scripts/test`.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import IO, Iterator

import numpy as np
import pytest

import iceoryx2  # noqa: F401  (the publisher needs it: `pip install .[coach]`)

import perimo
from perimo.coach import Coach, Geometry, GestureKind, Step, fig12_session, play

from conftest import edited_config, perimo_bin



def start_daemon(
    exe: Path, tmp: Path, prefix: str, edits: dict, duration_s: float
) -> tuple[subprocess.Popen, IO[str]]:
    """`perimo run` on `perimo config --default` with `edits`, on `prefix`,
    writing into `tmp/out`, its output in `tmp/daemon.txt` (the open file is
    returned to be closed)."""
    default = subprocess.run(
        [str(exe), "config", "--default"], check=True, capture_output=True, text=True
    ).stdout
    cfg = tmp / "perimo.toml"
    cfg.write_text(
        edited_config(
            default,
            {
                "prefix": f'"{prefix}"',
                "out_dir": f'"{tmp / "out"}"',
                "save": f'"{tmp / "out" / "skill.json"}"',
                **edits,
            },
        )
    )
    log = open(tmp / "daemon.txt", "w")
    daemon = subprocess.Popen(
        [str(exe), "run", "--config", str(cfg), "--duration", str(duration_s)],
        stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
    )
    return daemon, log


@contextlib.contextmanager
def running_daemon(
    exe: Path, tmp: Path, prefix: str, edits: dict, duration_s: float, stop_timeout_s: float
) -> Iterator[subprocess.Popen]:
    """`start_daemon`'s daemon while the block runs; then SIGINT, and it
    must stop within `stop_timeout_s`. Killed if the block failed or it did
    not stop; its output file is closed either way."""
    daemon, log = start_daemon(exe, tmp, prefix, edits, duration_s)
    try:
        yield daemon
        daemon.send_signal(signal.SIGINT)
        daemon.wait(timeout=stop_timeout_s)
    finally:
        if daemon.poll() is None:
            daemon.kill()
            daemon.wait()
        log.close()


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict]:
    tmp = tmp_path_factory.mktemp("coach-e2e")
    exe = perimo_bin()
    # A skill first (so the daemon skips the demonstration): `perimo wipe`
    # runs a short scenario faster than real time.
    subprocess.run(
        [str(exe), "wipe", "--robot", "armar3", "--surface", "flat", "--periods", "2",
         "--coach", "none", "--out", str(tmp / "wipe")],
        check=True, capture_output=True, timeout=300,
    )
    prefix = f"perimo/pytest-coach-{os.getpid()}"
    edits = {
        "model": '"armar3"',
        "surface": '"flat"',
        "load": f'"{tmp / "wipe" / "skill.json"}"',
    }
    rec_path = tmp / "session.npz"
    with running_daemon(exe, tmp, prefix, edits, 180, stop_timeout_s=60) as daemon:
        coach = subprocess.run(
            [sys.executable, "-m", "perimo.coach", "--prefix", prefix, "--script", "fig12",
             "--record", str(rec_path), "--timeout", "90"],
            capture_output=True, text=True, timeout=240,
        )
    daemon_out = (tmp / "daemon.txt").read_text()
    assert coach.returncode == 0, f"coach:\n{coach.stdout}\n{coach.stderr}\ndaemon:\n{daemon_out}"
    assert daemon.returncode == 0, daemon_out
    summary = json.loads((tmp / "out" / "summary.json").read_text())
    yield {"rec": dict(np.load(rec_path)), "summary": summary, "daemon": daemon_out}


BINS = 40


def path(rec: dict, name: str, dims: int = 2) -> np.ndarray:
    phi = rec[f"{name}.phi"]
    des = rec[f"{name}.desired"]
    assert len(phi) > 200, f"{name}: only {len(phi)} states"
    k = np.clip(np.floor(np.mod(phi, 2 * math.pi) / (2 * math.pi) * BINS).astype(int), 0, BINS - 1)
    out = np.full((BINS, dims), np.nan)
    for b in range(BINS):
        if (k == b).any():
            out[b] = des[k == b, :dims].mean(axis=0)
    assert not np.isnan(out).any(), f"{name}: a part of the period was not seen"
    return out


def closer_to_hand(rec: dict, before: str, after: str, gesture: str) -> np.ndarray:
    """Per part of the period: how much nearer the hand of step `gesture`
    (x-y plane) the motion of `after` is than that of `before`, m."""
    w = rec[f"{gesture}.wrist"][:2]
    return np.linalg.norm(path(rec, before) - w, axis=1) - np.linalg.norm(path(rec, after) - w, axis=1)


FRAC = (np.arange(BINS) + 0.5) / BINS
COACHED = (FRAC >= 0.1) & (FRAC < 0.4)  # the window of fig12_session
OPPOSITE = FRAC >= 0.7  # well away from the coached part


def test_the_daemon_received_the_gestures(session: dict) -> None:
    s = session["summary"]
    assert s["gestures_received"] > 500, s
    assert s["stopped_by"] == "signal"
    assert s["final_phase"] in ("adapt", "coach"), s
    assert any(t[2] == "coach" for t in s["transitions"]), s["transitions"]


def test_a_pull_draws_the_coached_part_towards_the_hand(session: dict) -> None:
    d = closer_to_hand(session["rec"], "before", "after_pull", "pull")
    assert d[COACHED].mean() > 0.005, np.round(d * 1e3, 1)
    assert np.abs(d[OPPOSITE]).max() < 0.002, np.round(d * 1e3, 1)


def test_a_push_moves_the_coached_part_away_from_the_hand(session: dict) -> None:
    d = closer_to_hand(session["rec"], "after_pull", "after_push", "push")
    assert d[COACHED].mean() < -0.005, np.round(d * 1e3, 1)
    assert np.abs(d[OPPOSITE]).max() < 0.002, np.round(d * 1e3, 1)


def test_pointing_moves_the_centre_of_wiping_to_the_target(session: dict) -> None:
    rec = session["rec"]
    # The centre of a step's motion: the mean over the parts of the period
    # (a step of 2.2 periods has 0.2 of one twice in a plain mean, which
    # moved it by up to 5 mm along y).
    shift = path(rec, "after_point", 3).mean(axis=0) - path(rec, "after_push", 3).mean(axis=0)
    # The target lies 5 cm along +y from the centre the coach saw.
    assert 0.035 < shift[1] < 0.065, shift
    assert abs(shift[0]) < 0.01, shift
    assert abs(shift[2]) < 0.002, shift


def test_the_open_hand_slows_the_motion_down_and_it_recovers(session: dict) -> None:
    rec = session["rec"]
    learned = np.median(rec["before.omega"])
    slowest = rec["open_hand.omega"].min()
    assert 0.45 < slowest / learned < 0.6, (slowest, learned)
    # The configured slow_down_factor is 0.5; after the hand is gone the
    # frequency returns with the modulation time constant (0.5 s).
    end = rec["after_open_hand.omega"][-50:].mean()
    assert abs(end / learned - 1.0) < 0.03, (end, learned)


def test_bad_sessions_are_refused_before_anything_is_sent() -> None:
    with pytest.raises(perimo.InvalidParameterError):
        Step("x", -1.0)
    with pytest.raises(perimo.InvalidParameterError):
        Step("x", 1.0, GestureKind.TWO_FINGER_PULL, window=(0.5, 0.2))
    with pytest.raises(perimo.InvalidParameterError):
        Step("x", 1.0, GestureKind.ONE_FINGER_POINT)
    prefix = f"perimo/pytest-coach-idle-{os.getpid()}"
    with Coach(prefix) as coach:
        with pytest.raises(perimo.InvalidParameterError):
            coach.send(GestureKind.FIST_PUSH, wrist=(0.0, float("nan"), 0.0))
        with pytest.raises(perimo.InvalidParameterError):
            play(coach, fig12_session(), rate_hz=0.0)
        with pytest.raises(perimo.InvalidParameterError):
            play(coach, [Step("a", 1.0), Step("a", 1.0)])
        assert coach.sent == 0
        # No daemon on this prefix: waiting for it times out with a clear error.
        with pytest.raises(perimo.TransportError, match="did not reach"):
            play(coach, [Step("a", 1.0)], timeout_s=0.2, geometry=Geometry())


def _resting_skill(path: Path) -> None:
    """A learned LWR-4 task-space skill resting 1 cm above the default
    wiping centre (weights 0): the daemon runs it from its first cycle."""
    n = 25
    skill = {
        "format": "perimo-skill",
        "version": 1,
        "dmp": {
            "dof": 3,
            "n_kernels": n,
            "kernel_width": None,
            "alpha_z": 48.0,
            "beta_z": 12.0,
            "modulation_time_constant": 0.5,
        },
        "frequency": 0.8 * 2 * math.pi,
        "goal": [0.5, 0.0, 0.33],
        "amplitude": [1.0, 1.0, 1.0],
        "weights": [[0.0] * n for _ in range(3)],
        "start_phase": 0.0,
        "start_y": [0.5, 0.0, 0.33],
        "start_z": [0.0, 0.0, 0.0],
        "origin": {"robot": "kuka-lwr4", "space": "task", "learned": True},
    }
    path.write_text(json.dumps(skill))


def test_a_coach_restores_the_original_pattern(tmp_path: Path) -> None:
    """`Coach.restore()` publishes a RestoreMsg on `{prefix}/coach/restore`;
    the daemon switches back to the original pattern (Fig. 10) and logs it
    on /coach and in summary.json."""
    from perimo._msgs import ControllerPhase, RestoreMsg
    from perimo.coach import wait_for_phase

    exe = perimo_bin()
    _resting_skill(tmp_path / "resting.json")
    prefix = f"perimo/pytest-restore-{os.getpid()}"
    load = {"load": f'"{tmp_path / "resting.json"}"'}
    with running_daemon(exe, tmp_path, prefix, load, 60, stop_timeout_s=30) as daemon:
        # The daemon creates its services (with its buffer sizes) before it
        # opens its log: open the coach's ports after that.
        deadline = time.monotonic() + 30.0
        while not (tmp_path / "out" / "run.mcap").exists():
            assert daemon.poll() is None and time.monotonic() < deadline, (
                tmp_path / "daemon.txt"
            ).read_text()
            time.sleep(0.02)
        with Coach(prefix) as coach:
            running = (ControllerPhase.REPRODUCE, ControllerPhase.SEEK_CONTACT,
                       ControllerPhase.ADAPT, ControllerPhase.COACH)
            wait_for_phase(coach, running, timeout_s=30)
            msg = coach.restore()
            assert isinstance(msg, RestoreMsg)
            assert (msg.version, msg.sequence, msg.reserved0) == (1, 1, 0)
            assert coach.restores_sent == 1
            deadline = time.monotonic() + 1.0
            while time.monotonic() < deadline:
                coach.states()
                time.sleep(0.01)
    out = (tmp_path / "daemon.txt").read_text()
    assert daemon.returncode == 0, out
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["restore_requests"] == 1, s
    assert len(s["restores"]) == 1 and s["restores_refused"] == 0, s
    assert "original pattern" in out, out
    coach_log = perimo.read_log(tmp_path / "out" / "run.mcap")["/coach"]
    assert list(coach_log["source"]) == ["restore"], coach_log
