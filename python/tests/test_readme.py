"""The README's Python example runs as written (so the README cannot drift)."""

from __future__ import annotations

import os
import re
from pathlib import Path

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
    report = scope["report"]
    assert abs(report.frequency_hz - 0.8) < 0.01  # type: ignore[attr-defined]
    assert scope["path"].shape == (2000, 2)  # type: ignore[attr-defined]
    assert (tmp_path / "skill.json").is_file()
