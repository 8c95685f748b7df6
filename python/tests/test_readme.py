"""The README's Python example runs as written (so the README cannot drift)."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

import perimo

REPO = Path(__file__).resolve().parents[2]


def test_readme_python_example_runs(tmp_path: Path) -> None:
    text = (REPO / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "the README has no Python example"
    cwd = os.getcwd()
    os.chdir(tmp_path)  # the example saves skill.json in the working directory
    try:
        scope: dict[str, object] = {}
        exec(compile(blocks[0], "README.md", "exec"), scope)
    finally:
        os.chdir(cwd)
    dmp = scope["dmp"]
    assert isinstance(dmp, perimo.RhythmicDmp)
    assert abs(dmp.frequency_hz - 0.8) < 0.005  # type: ignore[operator]
    report = scope["report"]
    assert abs(report.frequency_hz - dmp.frequency_hz) < 1e-12  # type: ignore[attr-defined]
    assert scope["T"].shape == (401,)  # type: ignore[attr-defined]
    for name in ("Y", "Yd", "Ydd"):
        assert scope[name].shape == (401, 2), name  # type: ignore[attr-defined]
    demo = scope["demo"]
    assert np.abs(scope["Y"] - demo[:401]).max() < 0.012  # type: ignore[index, operator]
    skill = perimo.Skill.load(tmp_path / "skill.json")
    assert skill.start_phase == 0.0
    assert abs(skill.frequency_hz - dmp.frequency_hz) < 1e-12  # type: ignore[operator]


def test_readme_run_wipe_example_runs_and_the_report_command_works(tmp_path: Path) -> None:
    text = (REPO / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 2, "the README has no run_wipe example"
    assert "run_wipe" in blocks[1]
    cwd = os.getcwd()
    os.chdir(tmp_path)  # the example writes runs/py/ in the working directory
    try:
        scope: dict[str, object] = {}
        exec(compile(blocks[1], "README.md", "exec"), scope)
        run = scope["run"]
        assert len(run.metrics["periods"]) >= 5  # type: ignore[attr-defined]
        for name in ("run.mcap", "metrics.json", "skill.json", "skill-copy.json"):
            assert (tmp_path / "runs" / "py" / name).is_file(), name
        command = re.search(r"`(python -m perimo\.report [^`]*)`", text)
        assert command, "the README does not show the report command"
        import importlib.util

        if importlib.util.find_spec("matplotlib") is not None:
            import subprocess
            import sys

            args = command.group(1).split()[1:]
            subprocess.run([sys.executable, *args], check=True, capture_output=True)
            assert (tmp_path / "runs" / "py" / "figures" / "force.png").is_file()
    finally:
        os.chdir(cwd)
