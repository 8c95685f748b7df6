"""The Python examples of docs/from-pydmps-and-movement-primitives.md run as
written, and the page is linked from the README's Python section.

Blocks fenced as ```python run, in order, in one namespace per page (their
asserts are part of the test). Blocks fenced as ```python no-run show the
peer libraries' calls (pydmps, movement_primitives): they are only compiled,
and run as well when the peer package is installed.
"""

from __future__ import annotations

import importlib.util
import os
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PAGE = REPO / "docs" / "from-pydmps-and-movement-primitives.md"

FENCE = re.compile(r"```python( no-run)?\n(.*?)```", flags=re.S)


def blocks(text: str) -> list[tuple[bool, str]]:
    """(runnable, code) of each Python block."""
    return [(flag is None or flag == "", code) for flag, code in FENCE.findall(text)]


def test_the_page_has_runnable_perimo_blocks_and_the_peers_calls() -> None:
    found = blocks(PAGE.read_text())
    runnable = [code for run, code in found if run]
    peers = [code for run, code in found if not run]
    assert len(runnable) >= 4
    assert any("movement_primitives" in c for c in peers)
    assert any("pydmps" in c for c in peers)
    for code in runnable:
        assert "perimo" in code


def test_the_page_is_linked_from_the_readme_python_section() -> None:
    readme = (REPO / "README.md").read_text()
    section = readme[readme.index("## Python"):]
    section = section[: section.index("\n## ", 1)]
    assert "docs/from-pydmps-and-movement-primitives.md" in section
    assert "RhythmicDmp" in section and "imitate(" in section


def test_the_mapping_table_names_every_call_it_maps() -> None:
    import perimo

    text = PAGE.read_text()
    table = [ln for ln in text.splitlines() if ln.startswith("| ")]
    assert len(table) >= 8
    for name in ("imitate", "imitate_path", "rollout", "rollout_tracks", "open_loop",
                 "goal", "weights", "to_skill", "frequency_hz"):
        assert hasattr(perimo.RhythmicDmp, name), name
        assert f"`{name}" in text or f".{name}" in text or f" {name}(" in text, name


def test_the_page_examples_run(tmp_path: Path) -> None:
    found = blocks(PAGE.read_text())
    cwd = os.getcwd()
    os.chdir(tmp_path)  # an example saves a skill file in the working directory
    try:
        scope: dict[str, object] = {}
        for k, (run, code) in enumerate(found):
            compiled = compile(code, f"{PAGE.name}[block {k}]", "exec")
            if run:
                exec(compiled, scope)
        assert (tmp_path / "rhythmic-skill.json").is_file()
    finally:
        os.chdir(cwd)


@pytest.mark.parametrize("package", ["pydmps", "movement_primitives"])
def test_the_peer_blocks_run_when_the_peer_is_installed(package: str, tmp_path: Path) -> None:
    if importlib.util.find_spec(package) is None:
        pytest.skip(f"{package} is not installed (its calls are only compiled)")
    import numpy as np

    n = 200
    phase = 2 * np.pi * np.arange(n) / n
    T = np.arange(0.0, 20.0, 0.01)
    scope: dict[str, object] = {
        "np": np,
        "T": T,
        "Y": np.stack([np.sin(2 * np.pi * 0.8 * T), np.cos(2 * np.pi * 0.8 * T)], axis=1),
        "y_des": np.stack([np.sin(phase), np.cos(phase)]),
    }
    for run, code in blocks(PAGE.read_text()):
        if not run and package in code:
            exec(compile(code, PAGE.name, "exec"), scope)


def test_the_shapes_are_the_peers_shapes() -> None:
    """Where the peers are installed: the same demonstration through
    movement_primitives' DMP and pydmps' DMPs_rhythmic gives results of the
    shapes (and movement_primitives' time axis) that RhythmicDmp gives."""
    import warnings

    import numpy as np

    import perimo

    have_mp = importlib.util.find_spec("movement_primitives") is not None
    have_pydmps = importlib.util.find_spec("pydmps") is not None
    if not (have_mp or have_pydmps):
        pytest.skip("neither pydmps nor movement_primitives is installed")
    T = np.arange(0.0, 4.0, 0.01)
    Y = np.stack([np.sin(np.pi * T), np.cos(np.pi * T)], axis=1)
    ours = perimo.RhythmicDmp(2, 25, dt=0.01).imitate(T, Y, frequency_hz=0.5)
    T_ours, Y_ours, _, _ = ours.open_loop()
    if have_mp:
        from movement_primitives.dmp import DMP

        theirs = DMP(n_dims=2, execution_time=T[-1], dt=0.01, n_weights_per_dim=25)
        theirs.imitate(T, Y)
        T_mp, Y_mp = theirs.open_loop()
        assert T_ours.shape == T_mp.shape and Y_ours.shape == Y_mp.shape
        np.testing.assert_allclose(T_ours, T_mp, atol=1e-9)
    if have_pydmps:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import pydmps.dmp_rhythmic

            n = 200
            phase = 2 * np.pi * np.arange(n) / n
            y_des = np.stack([np.sin(phase), np.cos(phase)])
            pd = pydmps.dmp_rhythmic.DMPs_rhythmic(n_dmps=2, n_bfs=50, dt=0.01)
            pd.imitate_path(y_des=y_des)
            y_pd, dy_pd, ddy_pd = pd.rollout()
        y, dy, ddy = perimo.RhythmicDmp(2, 50, dt=0.01).imitate_path(y_des).rollout_tracks(
            timesteps=pd.timesteps
        )
        assert y.shape == y_pd.shape == dy.shape == dy_pd.shape == ddy.shape == ddy_pd.shape
