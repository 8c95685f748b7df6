"""Hypothesis property tests of numerical invariants (seeded: see conftest)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st

import perimo
from conftest import KUKA_URDF, TAU

finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)
phases = st.floats(min_value=-100.0, max_value=100.0, allow_nan=False)
small = st.floats(min_value=-5.0, max_value=5.0, allow_nan=False)


@given(phase=phases, n=st.integers(1, 40))
def test_phase_wraps_and_activations_are_in_0_1(phase: float, n: int) -> None:
    # Python's own `%` rounds a tiny negative phase up to exactly 2π; that
    # case is the regression test below.
    assume(phase % TAU < TAU)
    dmp = perimo.PeriodicDmp(1, n, TAU)
    dmp.phase = phase
    assert 0.0 <= dmp.phase < TAU
    assert math.isclose(dmp.phase, phase % TAU, abs_tol=1e-9) or math.isclose(
        abs(dmp.phase - phase % TAU), TAU, abs_tol=1e-9
    )
    a = dmp.activations
    assert a.shape == (n,)
    # Kernels far (e^-40) below the largest are exactly 0 (Kernels::activations
    # skips their exponential); the largest is e^0 = 1 within the rounding
    # of cos(phi - c_i) - 1 at the nearest centre.
    assert np.all(a >= 0.0) and np.all(a <= 1.0)
    assert a.max() > math.exp(-2.5 * n * (1 - math.cos(math.pi / n))) * (1 - 1e-12)


# Regression (found by the property test above): PeriodicDmp::set_phase used
# phase.rem_euclid(2π), which rounds a tiny negative phase to exactly 2π.
def test_regression_set_phase_of_a_tiny_negative_phase_stays_below_two_pi() -> None:
    dmp = perimo.PeriodicDmp(1, 1, TAU)
    dmp.phase = -1.7969663124180454e-140
    assert 0.0 <= dmp.phase < TAU


@given(
    weights=st.lists(small, min_size=8, max_size=8),
    scale=st.floats(min_value=-10.0, max_value=10.0, allow_nan=False),
    phase=phases,
)
def test_forcing_term_is_linear_in_the_weights(weights: list[float], scale: float, phase: float) -> None:
    """Eq. (3): f = r Σ w_i Γ_i / Σ Γ_i is linear in w."""
    dmp = perimo.PeriodicDmp(1, 8, TAU)
    dmp.weights = np.array([weights])
    f1 = dmp.forcing_at(0, phase)
    dmp.weights = scale * np.array([weights])
    f2 = dmp.forcing_at(0, phase)
    assert math.isclose(f2, scale * f1, rel_tol=1e-9, abs_tol=1e-9)
    # A weighted mean of the weights: bounded by them.
    assert min(weights) - 1e-9 <= f1 <= max(weights) + 1e-9


@given(goal=st.lists(finite, min_size=3, max_size=3), omega=st.floats(0.5, 30.0))
def test_the_goal_is_an_equilibrium_without_forcing(goal: list[float], omega: float) -> None:
    """Eqs. (1)-(2) with w = 0, y = g, z = 0: nothing moves."""
    dmp = perimo.PeriodicDmp(3, 10, omega)
    dmp.set_goal(goal, immediate=True)
    dmp.set_state(goal, [0.0, 0.0, 0.0])
    out = dmp.rollout(0.002, 50)
    assert np.array_equal(out, np.tile(goal, (50, 1)))


@given(weights=st.lists(small, min_size=6, max_size=6), steps=st.integers(1, 200))
def test_rollout_is_pure_and_deterministic(weights: list[float], steps: int) -> None:
    dmp = perimo.PeriodicDmp(2, 3, TAU)
    dmp.weights = np.reshape(weights, (2, 3))
    a = dmp.rollout(0.002, steps)
    b = dmp.rollout(0.002, steps)
    assert np.array_equal(a, b)
    assert dmp.periods == 0 and dmp.phase == 0.0


@given(
    weights=st.lists(st.floats(allow_nan=False, allow_infinity=False, width=64), min_size=4, max_size=4),
    phase=st.floats(0.0, 6.28),
)
def test_skill_json_round_trip_is_exact(weights: list[float], phase: float) -> None:
    dmp = perimo.PeriodicDmp(2, 2, 3.3)
    dmp.weights = np.reshape(weights, (2, 2))
    dmp.phase = phase
    skill = dmp.to_skill()
    back = perimo.Skill.from_json(skill.to_json())
    assert back == skill
    assert np.array_equal(back.weights, skill.weights)


@given(
    errors=st.lists(st.floats(-100.0, 100.0), min_size=1, max_size=60),
    lam=st.floats(0.9, 1.0),
)
def test_ilwr_p_stays_within_floor_and_ceiling(errors: list[float], lam: float) -> None:
    dmp = perimo.PeriodicDmp(1, 5, TAU)
    ilwr = perimo.Ilwr.for_dmp(dmp, forgetting_factor=lam, p_floor=1e-2, p_ceiling=10.0)
    for k, e in enumerate(errors):
        dmp.phase = 0.37 * k
        ilwr.update_with_error(dmp, 0, e)
    p = ilwr.p
    assert np.all(p >= 1e-2) and np.all(p <= 10.0)
    assert np.all(np.isfinite(dmp.weights))


_kuka = perimo.Kinematics(KUKA_URDF) if Path(KUKA_URDF).is_file() else None


@given(u=st.lists(st.floats(0.0, 1.0), min_size=7, max_size=7))
def test_forward_kinematics_gives_rigid_transforms(u: list[float]) -> None:
    assert _kuka is not None
    lim = _kuka.joint_limits
    q = lim[:, 0] + np.array(u) * (lim[:, 1] - lim[:, 0])
    t = _kuka.forward_kinematics(q)
    r = t[:3, :3]
    assert np.allclose(r.T @ r, np.eye(3), atol=1e-12)
    assert math.isclose(np.linalg.det(r), 1.0, abs_tol=1e-12)
    # The tool tip is within the arm's reach: 1.263 m straight up.
    assert np.linalg.norm(t[:3, 3] - [0.0, 0.0, 0.31]) <= 1.263 - 0.31 + 1e-9


@given(x=finite, y=finite, h=st.floats(-5.0, 5.0))
def test_flat_surface_height_is_constant(x: float, y: float, h: float) -> None:
    s = perimo.Surface.flat(h)
    assert s.height_at(x, y) == h
    n = s.normal_at(x, y)
    assert n is not None and np.array_equal(n, [0.0, 0.0, 1.0])
