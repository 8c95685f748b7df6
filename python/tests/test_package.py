"""The package itself: exports, stubs, the exception tree, panics, reprs."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import pytest

import perimo
from perimo import _core

EXCEPTIONS = [
    "PerimoError",
    "InvalidParameterError",
    "ShapeError",
    "FileError",
    "TransportError",
    "ConvergenceError",
    "SimulationError",
    "InternalError",
]


#: Public names written in Python on top of the extension.
PYTHON_ONLY = {
    "RhythmicDmp": "perimo.rhythmic",
    "run_sweep_point": "perimo._sweep",
    "sweep": "perimo._sweep",
}


def test_package_reexports_every_public_name_of_the_extension() -> None:
    assert set(_core.__all__) <= set(perimo.__all__)
    assert set(perimo.__all__) - set(_core.__all__) == set(PYTHON_ONLY)
    for name in perimo.__all__:
        if name in PYTHON_ONLY:
            assert getattr(perimo, name).__module__ == PYTHON_ONLY[name]
        else:
            assert getattr(perimo, name) is getattr(_core, name)


def test_the_extension_is_the_installed_abi3_module_not_a_source_tree_copy() -> None:
    path = _core.__file__
    assert path is not None
    assert path.endswith(".abi3.so") or path.endswith(".pyd"), path
    assert perimo.__version__ == _core.__version__
    assert perimo.SKILL_FORMAT == "perimo-skill"


def test_importing_perimo_does_not_import_the_message_mirrors() -> None:
    code = "import sys, perimo; print('perimo._msgs' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_exception_tree() -> None:
    for name in EXCEPTIONS:
        cls = getattr(perimo, name)
        assert issubclass(cls, perimo.PerimoError)
        assert issubclass(cls, Exception)
        assert cls.__module__ == "perimo._core"
    assert issubclass(perimo.InvalidParameterError, ValueError)
    assert issubclass(perimo.ShapeError, perimo.InvalidParameterError)
    assert not issubclass(perimo.FileError, ValueError)


def test_a_rust_panic_arrives_as_internal_error_not_panic_exception() -> None:
    with pytest.raises(perimo.InternalError, match="deliberate panic"):
        _core._panic_for_tests()
    # And it is an ordinary Exception, caught by `except Exception`.
    try:
        _core._panic_for_tests()
    except Exception as e:  # noqa: BLE001 - that is the point
        assert isinstance(e, perimo.PerimoError)


@pytest.mark.skipif(importlib.util.find_spec("mypy") is None, reason="mypy not installed")
def test_stubs_match_the_module() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "perimo._core"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stdout + out.stderr


def test_reprs_show_the_parameters(kuka_urdf: object) -> None:
    cases: list[tuple[object, list[str]]] = [
        (perimo.AdaptiveOscillator(coupling_strength=3.0), ["coupling_strength=3.0", "order=10"]),
        (perimo.PeriodicDmp(2, 10, 6.0, alpha_z=20.0, beta_z=5.0), [
            "dof=2",
            "n_kernels=10",
            "alpha_z=20.0",
            "beta_z=5.0",
            "kernel_width=25.0",
        ]),
        (perimo.Ilwr(2, 10, forgetting_factor=0.99), ["forgetting_factor=0.99", "n_kernels=10"]),
        (perimo.Learner(3, 20), ["dof=3", "n_kernels=20", "largest_amplitude"]),
        (perimo.PeriodicDmp(1, 5, 2.0).to_skill(), ["dof=1", "n_kernels=5", "frequency_rad_s=2.0"]),
        (perimo.Kinematics(str(kuka_urdf)), ["kuka_lwr4.urdf", "dof=7", "tool_tip"]),
        (perimo.Surface.flat(0.2), ["flat(height=0.2)"]),
        (perimo.Demonstrator(frequency_hz=0.8), ["frequency_hz=0.8", "left_right"]),
        (perimo.PushCoach(
            [{"direction": [1, 0, 0], "magnitude_n": 5, "phase_start": 0.1, "phase_end": 0.2}]
        ), ["magnitude_n", "first_period=0"]),
    ]
    for obj, parts in cases:
        r = repr(obj)
        assert r.startswith(type(obj).__name__), r
        for p in parts:
            assert p in r, (p, r)
