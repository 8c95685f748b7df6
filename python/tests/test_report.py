"""read_log and `python -m perimo.report` on the log of a real short run."""

from __future__ import annotations

import json
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import perimo



@pytest.fixture()
def mpl() -> None:
    pytest.importorskip("matplotlib", reason="the report needs the `plot` extra")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("run")
    perimo.run_wipe(periods=2, out_dir=out)  # the default force coach
    return out


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    width, height = struct.unpack(">II", data[16:24])
    return width, height


def test_read_log_gives_numpy_columns_per_topic(run_dir: Path) -> None:
    log = perimo.read_log(run_dir / "run.mcap")
    assert perimo.read_log(run_dir).keys() == log.keys()  # a directory works too
    for topic in ("/force", "/phase", "/tool/pose", "/tool/desired_pose", "/joint_states", "/log"):
        assert topic in log, topic
    force = log["/force"]
    n = len(force["log_time"])
    assert n > 100
    assert force["measured"].shape == (n, 3) and force["measured"].dtype == np.float64
    assert force["desired"].shape == (n, 3)
    assert np.all(np.diff(force["log_time"]) >= 0)
    # The in-message {sec, nsec} timestamp is the log time.
    np.testing.assert_allclose(force["timestamp"], force["log_time"], atol=1e-9)
    pose = log["/tool/pose"]
    assert pose["pose.position"].shape[1] == 3 and pose["pose.orientation"].shape[1] == 4
    np.testing.assert_allclose(np.linalg.norm(pose["pose.orientation"], axis=1), 1.0, atol=1e-9)
    phase = log["/phase"]
    assert set(phase["controller_phase"]) <= set(perimo.PHASE_NAMES)
    assert phase["controller_phase"][0] == "demonstrate"
    # Integers stay integers: the period index is int64, the phase float64.
    assert phase["period_index"].dtype == np.int64 and phase["phi"].dtype == np.float64
    assert np.all(np.diff(phase["period_index"]) >= 0)
    # Transitions in /log are the metrics' transitions.
    with open(run_dir / "metrics.json") as f:
        metrics = json.load(f)
    messages = [m for m in log["/log"]["message"] if m.startswith("phase ")]
    assert len(messages) == len(metrics["transitions"])
    # The desired force in the log is F_0 once the controller is in contact.
    contact = np.isin(phase["controller_phase"], ["adapt", "coach"])
    assert contact.any()
    assert len(force["log_time"]) == len(phase["log_time"])
    assert np.all(force["desired"][contact, 2] == metrics["force_target_n"])


def test_read_log_errors(tmp_path: Path) -> None:
    with pytest.raises(perimo.FileError) as e:
        perimo.read_log(tmp_path / "missing.mcap")
    assert e.value.path is not None
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    with pytest.raises(perimo.FileError, match="MCAP"):
        perimo.read_log(junk)


def test_report_writes_the_figures(mpl: None, run_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "report"
    r = subprocess.run(
        [sys.executable, "-m", "perimo.report", str(run_dir), "--out", str(out),
         "--fig2-periods", "10"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    from perimo.report import FIGURES

    for name in FIGURES:
        path = out / name
        assert path.stat().st_size > 5000, name  # a plot, not an empty canvas
        assert png_size(path) == (800, 450), name
    assert sorted(p.name for p in out.iterdir()) == sorted(FIGURES)


def test_report_fig2_from_metrics_of_runs(mpl: None, run_dir: Path, tmp_path: Path) -> None:
    from perimo.report import make_report

    paths = make_report(run_dir / "run.mcap", tmp_path, runs=[run_dir, run_dir], dpi=50)
    assert [p.name for p in paths] == ["force.png", "z_period.png", "xy_path.png",
                                       "frequency.png", "fig2.png"]
    for p in paths:
        assert png_size(p) == (400, 225)


def test_report_without_matplotlib_says_what_to_install(tmp_path: Path) -> None:
    code = (
        "import sys; sys.modules['matplotlib'] = None\n"
        "from perimo.report import main\n"
        f"sys.exit(main([{str(tmp_path / 'run')!r}, '--out', {str(tmp_path / 'x')!r}]))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 2
    assert "matplotlib" in r.stderr and "perimo[plot]" in r.stderr
    assert not (tmp_path / "x").exists()


def test_report_on_a_missing_log_fails_cleanly(mpl: None, tmp_path: Path) -> None:
    r = subprocess.run(
        [sys.executable, "-m", "perimo.report", str(tmp_path / "nothing"), "--out",
         str(tmp_path / "o")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 1
    assert "error:" in r.stderr and "Traceback" not in r.stderr


def test_report_figures_colour_bar_equal_aspect_and_true_frequency(
    mpl: None, run_dir: Path
) -> None:
    import matplotlib.pyplot as plt

    from perimo.report import make_figures

    figures = make_figures(run_dir, runs=[run_dir])
    try:
        # The period plot: the curves' axes and a colour bar's axes, labelled.
        z_axes = figures["z_period.png"].axes
        assert len(z_axes) == 2
        bar = z_axes[1]
        assert bar.get_ylabel() == "period of contact"
        # The x-y path: one mm is as long on both axes.
        assert figures["xy_path.png"].axes[0].get_aspect() == 1.0
        # The frequency plot: a horizontal line at the demonstrator's frequency.
        with open(run_dir / "metrics.json") as f:
            demo_hz = json.load(f)["demo_frequency_hz"]
        assert demo_hz == pytest.approx(0.8)
        ax = figures["frequency.png"].axes[0]
        refs = [ln for ln in ax.get_lines() if "true frequency" in str(ln.get_label())]
        assert len(refs) == 1
        y = np.asarray(refs[0].get_ydata(), dtype=float)
        assert np.all(y == demo_hz)
    finally:
        for fig in figures.values():
            plt.close(fig)
