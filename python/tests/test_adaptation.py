"""ForceAdaptation: the three laws of Table 1 hold 6 N on a 1-D elastic
surface (the §5.1 set-up, in Python), per-step and batch calls agree."""

from __future__ import annotations

import numpy as np
import pytest

import perimo

DT = 0.002
K_ENV = 2000.0  # N/m, the default sponge
SURFACE = -0.005  # m below the DMP's start
F0 = 6.0  # N


def run_closed_loop(method: str, steps: int) -> tuple[np.ndarray, perimo.ForceAdaptation]:
    dmp = perimo.PeriodicDmp(3, 25, 2 * np.pi)
    ilwr = perimo.Ilwr.for_dmp(dmp)
    law = perimo.ForceAdaptation(3, method)
    forces = np.empty(steps)
    for k in range(steps):
        f = K_ENV * max(0.0, SURFACE - law.command[2])
        status = law.update(dmp, ilwr, [0.0, 0.0, f], [0.0, 0.0, F0], DT)
        assert set(status) == {"in_contact", "force_error", "learning_error", "clamped"}
        forces[k] = f
    return forces, law


@pytest.mark.parametrize("method", ["change_reference", "direct", "derived"])
def test_every_law_finds_contact_and_holds_the_desired_force(method: str) -> None:
    forces, law = run_closed_loop(method, 5000)  # 10 s
    assert forces[0] == 0.0  # starts out of contact, approaches at limited speed
    # Steady state: within 1 N of 6 N over the last second (the paper's
    # Fig. 2 shows all three methods reducing the error).
    assert np.abs(forces[-500:] - F0).max() < 1.0, (method, np.abs(forces[-500:] - F0).max())
    assert law.command.shape == (3,) and law.feedback.shape == (3,)
    assert law.method == method.replace("_", "-")


def test_batch_run_equals_per_step_updates() -> None:
    rng = np.random.default_rng(4)
    measured = np.zeros((300, 3))
    measured[:, 2] = 6.0 + rng.normal(0.0, 0.5, 300)
    results = []
    for batch in (True, False):
        dmp = perimo.PeriodicDmp(3, 15, 6.0)
        ilwr = perimo.Ilwr.for_dmp(dmp)
        law = perimo.ForceAdaptation(3, "derived")
        if batch:
            cmd, fb = law.run(dmp, ilwr, measured, [0.0, 0.0, 5.0], DT)
            assert cmd.shape == fb.shape == (300, 3)
        else:
            rows = []
            for k in range(300):
                law.update(dmp, ilwr, measured[k], [0.0, 0.0, 5.0], DT)
                rows.append(law.command)
            cmd = np.array(rows)
        results.append((cmd, dmp.weights))
    assert np.array_equal(results[0][0], results[1][0])
    assert np.array_equal(results[0][1], results[1][1])


def test_adaptation_config_and_errors() -> None:
    law = perimo.ForceAdaptation(3, "direct", k_fb=0.5, selection=[False, False, True])
    assert law.config["k_fb"] == 0.5 and law.dof == 3
    assert "k_fb=0.5" in repr(law)
    law.set_enabled(False, False)
    law.reset()
    with pytest.raises(perimo.InvalidParameterError, match="method"):
        perimo.ForceAdaptation(3, "magic")
    with pytest.raises(perimo.InvalidParameterError, match="unknown field `gain`"):
        perimo.ForceAdaptation(3, gain=1.0)
    with pytest.raises(perimo.ShapeError, match="selection"):
        perimo.ForceAdaptation(3, selection=[True])
    dmp = perimo.PeriodicDmp(3, 10, 6.0)
    ilwr = perimo.Ilwr.for_dmp(dmp)
    with pytest.raises(perimo.ShapeError, match=r"`measured` must have shape \(3,\)"):
        law.update(dmp, ilwr, [0.0, 1.0], [0.0, 0.0, 6.0], DT)
    with pytest.raises(perimo.InvalidParameterError, match="3 DOFs"):
        law.run(perimo.PeriodicDmp(2, 10, 6.0), perimo.Ilwr(2, 10), np.zeros((5, 3)), np.zeros(3), DT)
