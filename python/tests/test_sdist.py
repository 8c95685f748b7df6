"""The source distribution holds what a build from it needs.

A full build of the sdist (a cold cargo build, minutes) is the opt-in step
`PERIMO_CHECK_SDIST=1 scripts/python-test`; this test checks, in about a
second, that `maturin sdist` works and packs every file the build reads.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tarfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def test_maturin_sdist_packs_everything_the_build_reads(tmp_path: Path) -> None:
    beside = Path(sys.executable).parent / "maturin"  # the venv's, even if not on PATH
    maturin = str(beside) if beside.is_file() else shutil.which("maturin")
    if maturin is None:
        pytest.skip("maturin is not installed (scripts/python-test installs it)")
    subprocess.run(
        [maturin, "sdist", "--out", str(tmp_path)], cwd=REPO, check=True, capture_output=True
    )
    (sdist,) = tmp_path.glob("perimo-*.tar.gz")
    with tarfile.open(sdist) as tar:
        names = {n.split("/", 1)[1] for n in tar.getnames() if "/" in n}
    # The workspace: every member's manifest and sources, and the lock file.
    root = (REPO / "Cargo.toml").read_text()
    members = re.search(r"members\s*=\s*\[(.*?)\]", root, flags=re.S)
    assert members
    for member in re.findall(r'"([^"]+)"', members.group(1)):
        manifest = "Cargo.toml" if member == "." else f"{member}/Cargo.toml"
        assert manifest in names, manifest
        src = "src" if member == "." else f"{member}/src"
        for f in (REPO / src).rglob("*.rs"):
            assert str(f.relative_to(REPO)) in names, f
    assert "Cargo.lock" in names
    # The patched crates that [patch.crates-io] points to (outside the
    # members): without them cargo cannot even resolve the workspace.
    patch = re.search(r"^\[patch\.crates-io\](.*?)(?:^\[|\Z)", root, flags=re.S | re.M)
    assert patch
    paths = re.findall(r'path\s*=\s*"([^"]+)"', patch.group(1))
    assert paths, "no [patch.crates-io] path found"
    for path in paths:
        assert f"{path}/Cargo.toml" in names, path
        for f in (REPO / path / "src").rglob("*.rs"):
            assert str(f.relative_to(REPO)) in names, f
    # Files cargo reads to build: the root package's benches, and the URDFs
    # the extension embeds with include_str!.
    for bench in re.findall(r'path\s*=\s*"(benches/[^"]+)"', root):
        assert bench in names, bench
    for rs in (REPO / "crates").rglob("*.rs"):
        for inc in re.findall(r'include_str!\("([^"]+)"\)', rs.read_text()):
            target = (rs.parent / inc).resolve().relative_to(REPO)
            assert str(target) in names, (rs, inc)
    # The Python package, and no compiled extension from a develop build.
    for f in ("__init__.py", "_core.pyi", "py.typed", "report.py"):
        assert f"python/perimo/{f}" in names, f
    assert not any(n.endswith((".so", ".pyd")) for n in names), "a built extension in the sdist"
    assert "pyproject.toml" in names and "README.md" in names
