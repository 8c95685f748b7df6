"""AdaptiveOscillator, PeriodicDmp, Ilwr: per-step and batch calls, shapes,
dtypes and error mapping."""

from __future__ import annotations

import math

import numpy as np
import pytest

import perimo
from conftest import TAU

DT = 0.002


def sine(f_hz: float, seconds: float, dt: float = DT) -> np.ndarray:
    t = np.arange(0.0, seconds, dt)
    return np.sin(TAU * f_hz * t)


# ---- AdaptiveOscillator ---------------------------------------------------


def test_oscillator_locks_to_the_frequency_of_a_sine() -> None:
    osc = perimo.AdaptiveOscillator()
    phase, freq, est = osc.run(sine(0.8, 20.0), DT)
    for a in (phase, freq, est):
        assert a.dtype == np.float64 and a.shape == (10_000,)
    # The doctest of perimo-dmp: within 1 % after 20 s.
    assert abs(osc.frequency_hz - 0.8) / 0.8 < 0.01
    assert freq[-1] == osc.frequency_rad_s
    assert np.all((phase >= 0.0) & (phase < TAU))
    assert osc.converged
    assert osc.alpha.shape == (11,) and osc.beta.shape == (11,)


def test_oscillator_per_step_and_batch_agree_exactly() -> None:
    y = sine(1.3, 3.0)
    a, b = perimo.AdaptiveOscillator(order=6), perimo.AdaptiveOscillator(order=6)
    phase, freq, est = a.run(y, DT)
    for k, v in enumerate(y):
        b.step(float(v), DT)
        if k % 500 == 0:
            assert b.phase == phase[k] and b.frequency_rad_s == freq[k] and b.estimate == est[k]
    assert (a.phase, a.frequency_rad_s, a.periods) == (b.phase, b.frequency_rad_s, b.periods)


def test_oscillator_config_round_trips_and_reset() -> None:
    osc = perimo.AdaptiveOscillator(coupling_strength=7.5, order=4, bootstrap=False)
    cfg = osc.config
    assert cfg["coupling_strength"] == 7.5 and cfg["order"] == 4 and cfg["bootstrap"] is False
    assert perimo.AdaptiveOscillator(**cfg).config == cfg
    osc.run(sine(1.0, 1.0), DT)
    osc.reset()
    assert osc.phase == 0.0 and osc.periods == 0


def test_oscillator_errors() -> None:
    with pytest.raises(perimo.InvalidParameterError, match="unknown field `coupling`"):
        perimo.AdaptiveOscillator(coupling=1.0)
    with pytest.raises(perimo.InvalidParameterError, match="min_frequency"):
        perimo.AdaptiveOscillator(min_frequency_rad_s=10.0, max_frequency_rad_s=5.0)
    with pytest.raises(perimo.InvalidParameterError, match="order"):
        perimo.AdaptiveOscillator(order="ten")
    osc = perimo.AdaptiveOscillator()
    with pytest.raises(perimo.InvalidParameterError, match="y_demo"):
        osc.step(math.nan, DT)
    with pytest.raises(perimo.InvalidParameterError, match="dt"):
        osc.step(0.0, 0.0)
    with pytest.raises(perimo.ShapeError, match=r"`signal` must have shape \(N,\), got \(2, 2\)"):
        osc.run(np.zeros((2, 2)), DT)


# ---- PeriodicDmp ----------------------------------------------------------


def dmp_with_weights(dof: int = 2, n: int = 15) -> perimo.PeriodicDmp:
    dmp = perimo.PeriodicDmp(dof, n, TAU)
    rng = np.random.default_rng(7)
    dmp.weights = rng.normal(size=(dof, n))
    return dmp


def test_dmp_step_rollout_shapes_and_dtypes() -> None:
    dmp = dmp_with_weights()
    dmp.step(DT)
    dmp.step(DT, np.zeros(2))
    dmp.step(DT, [0.1, -0.1])  # lists work too
    for name in ("y", "z", "velocity", "acceleration", "forcing", "goal", "amplitude"):
        a = getattr(dmp, name)
        assert a.dtype == np.float64 and a.shape == (2,), name
    assert dmp.activations.shape == (15,)
    assert dmp.weights.shape == (2, 15)
    out = dmp.rollout(DT, 250)
    assert out.shape == (250, 2) and out.dtype == np.float64 and out.flags.writeable
    assert dmp.limit_cycle(64).shape == (64, 2)


def test_rollout_is_the_same_as_stepping_and_leaves_the_dmp_unchanged() -> None:
    dmp = dmp_with_weights()
    y0, phase0 = dmp.y.copy(), dmp.phase
    out = dmp.rollout(DT, 300)
    assert np.array_equal(dmp.y, y0) and dmp.phase == phase0
    copy = dmp.copy()
    for k in range(300):
        copy.step(DT)
        assert np.array_equal(copy.y, out[k])


def test_rollout_periods_runs_whole_periods() -> None:
    dmp = perimo.PeriodicDmp(1, 10, TAU)  # 1 Hz
    out = dmp.rollout_periods(3, DT)
    # 3 periods of 1 s at 2 ms: 1500 steps, give or take the last one.
    assert abs(out.shape[0] - 1500) <= 1
    assert dmp.periods == 0


def test_dmp_goal_frequency_amplitude_and_phase_setters() -> None:
    dmp = perimo.PeriodicDmp(3, 10, 5.0)
    dmp.set_goal([1.0, 2.0, 3.0], immediate=True)
    assert np.array_equal(dmp.goal, [1.0, 2.0, 3.0])
    dmp.set_frequency(7.0, immediate=True)
    assert dmp.frequency_rad_s == 7.0
    dmp.set_amplitude(np.full(3, 2.0), immediate=True)
    assert np.array_equal(dmp.amplitude, [2.0, 2.0, 2.0])
    dmp.phase = 3 * TAU + 1.0
    assert dmp.phase == pytest.approx(1.0)
    dmp.set_state(np.ones(3), np.zeros(3))
    assert np.array_equal(dmp.y, np.ones(3))
    # Smooth modulation: the target is approached, not jumped to.
    dmp.set_goal([0.0, 0.0, 0.0])
    dmp.step(DT)
    assert 0.9 < dmp.goal[0] < 1.0


def test_dmp_input_conversion_and_shape_errors() -> None:
    dmp = perimo.PeriodicDmp(2, 10, TAU)
    dmp.set_goal(np.array([1, 2], dtype=np.int64), immediate=True)  # ints convert
    assert dmp.goal.dtype == np.float64
    dmp.set_goal(np.arange(4.0)[::2], immediate=True)  # non-contiguous views too
    assert np.array_equal(dmp.goal, [0.0, 2.0])
    with pytest.raises(perimo.ShapeError, match=r"`goal` must have shape \(2,\), got \(3,\)"):
        dmp.set_goal([1.0, 2.0, 3.0])
    with pytest.raises(perimo.ShapeError, match=r"`coupling` must have shape \(2,\)"):
        dmp.step(DT, np.zeros((2, 1)))
    with pytest.raises(perimo.ShapeError, match=r"`weights` must have shape \(2, 10\)"):
        dmp.weights = np.zeros(20)
    with pytest.raises(perimo.InvalidParameterError, match="complex"):
        dmp.set_goal(np.array([1j, 2j]))
    with pytest.raises(perimo.InvalidParameterError, match="float64 array-like"):
        dmp.set_goal(["a", "b"])
    with pytest.raises(perimo.InvalidParameterError, match="non-finite"):
        dmp.set_goal([math.inf, 0.0])
    with pytest.raises(perimo.InvalidParameterError, match="amplitude"):
        dmp.set_amplitude([1.0, -1.0])
    with pytest.raises(perimo.InvalidParameterError, match="dt"):
        dmp.rollout(-1.0, 10)
    with pytest.raises(perimo.InvalidParameterError, match="n_kernels"):
        perimo.PeriodicDmp(2, 0, TAU)
    with pytest.raises(perimo.InvalidParameterError, match="frequency_rad_s"):
        perimo.PeriodicDmp(2, 10, 0.0)
    with pytest.raises(perimo.InvalidParameterError, match="unknown field `alpha`"):
        perimo.PeriodicDmp(2, 10, TAU, alpha=1.0)
    with pytest.raises(perimo.InvalidParameterError, match="DOF 5"):
        dmp.forcing_at(5, 0.0)
    # Errors leave the state unchanged.
    assert np.array_equal(dmp.goal, [0.0, 2.0])


def test_dmp_config_and_copy() -> None:
    dmp = perimo.PeriodicDmp(2, 12, TAU, kernel_width=10.0, alpha_z=16.0, beta_z=4.0)
    cfg = dmp.config
    assert cfg["kernel_width"] == 10.0 and cfg["alpha_z"] == 16.0 and cfg["dof"] == 2
    import copy

    c = copy.deepcopy(dmp)
    c.step(DT, [1.0, 1.0])
    assert not np.array_equal(c.y, dmp.y)


# ---- Ilwr -----------------------------------------------------------------


def test_ilwr_fit_learns_a_forcing_term_and_matches_per_step_updates() -> None:
    """Batch `fit` equals per-step `update_imitation`; the learned DMP
    reproduces the demonstrated trajectory y = sin(φ)."""
    n = 25
    omega = TAU
    phase = np.tile(np.linspace(0.0, TAU, 400, endpoint=False), 30)
    y = np.sin(phase)[:, None]
    yd = omega * np.cos(phase)[:, None]
    ydd = -(omega**2) * np.sin(phase)[:, None]

    a, b = perimo.PeriodicDmp(1, n, omega), perimo.PeriodicDmp(1, n, omega)
    la, lb = perimo.Ilwr.for_dmp(a, forgetting_factor=1.0), perimo.Ilwr(1, n, forgetting_factor=1.0)
    la.fit(a, phase, y, yd, ydd)
    for k in range(len(phase)):
        b.phase = float(phase[k])
        lb.update_imitation(b, y[k], yd[k], ydd[k])
    assert np.array_equal(a.weights, b.weights)
    assert np.array_equal(la.p, lb.p)
    assert la.p.shape == (1, n)

    # Start on the demonstrated orbit and replay: the error stays small.
    a.phase = 0.0
    a.set_state([0.0], [1.0])  # y = sin 0, z = ẏ/Ω = cos 0
    out = a.rollout(DT, 2000)  # 4 s
    t = DT * np.arange(1, 2001)
    err = np.abs(out[:, 0] - np.sin(omega * t))
    # 25 kernels fit a sine to well under 1 % of its amplitude.
    assert err.max() < 0.02, err.max()


def test_ilwr_update_with_zero_error_does_not_change_weights() -> None:
    dmp = dmp_with_weights(2, 10)
    ilwr = perimo.Ilwr.for_dmp(dmp)
    w0 = dmp.weights
    ilwr.update_with_error(dmp, 1, 0.0)
    assert np.array_equal(dmp.weights, w0)
    ilwr.update_with_error(dmp, 1, 1.0)
    w1 = dmp.weights
    assert np.array_equal(w1[0], w0[0]) and not np.array_equal(w1[1], w0[1])
    ilwr.update_imitation_dof(dmp, 0, 0.1, 0.0, 0.0)
    ilwr.reset()
    assert np.all(ilwr.p == ilwr.config["initial_p"])
    target = perimo.Ilwr.forcing_target(dmp, 0, 0.0, 0.0, 0.0)
    assert target == 0.0  # at the goal, at rest, no acceleration


def test_ilwr_errors() -> None:
    with pytest.raises(perimo.InvalidParameterError, match="forgetting_factor"):
        perimo.Ilwr(2, 10, forgetting_factor=1.5)
    ilwr = perimo.Ilwr(2, 10)
    small = perimo.PeriodicDmp(1, 10, TAU)
    with pytest.raises(perimo.ShapeError, match="dmp dof"):
        ilwr.update_with_error(small, 0, 1.0)
    with pytest.raises(perimo.InvalidParameterError, match="DOF 2"):
        ilwr.update_with_error(perimo.PeriodicDmp(2, 10, TAU), 2, 1.0)
    with pytest.raises(perimo.ShapeError, match=r"`yd` must have shape \(3, 2\)"):
        ilwr.fit(perimo.PeriodicDmp(2, 10, TAU), np.zeros(3), np.zeros((3, 2)), np.zeros((2, 2)), np.zeros((3, 2)))


def test_batch_calls_check_the_whole_input_first() -> None:
    """A bad sample anywhere in a batch raises before anything changes."""
    dmp = dmp_with_weights(1, 10)
    ilwr = perimo.Ilwr.for_dmp(dmp)
    w0, p0, phase0 = dmp.weights, ilwr.p, dmp.phase
    ydd = np.zeros((50, 1))
    ydd[40, 0] = np.nan
    with pytest.raises(perimo.InvalidParameterError, match="non-finite value in `ydd`"):
        ilwr.fit(dmp, np.linspace(0, 1, 50), np.zeros((50, 1)), np.zeros((50, 1)), ydd)
    assert np.array_equal(dmp.weights, w0) and np.array_equal(ilwr.p, p0) and dmp.phase == phase0

    learner = perimo.Learner(2, 10)
    pos = np.zeros((100, 2))
    pos[99, 1] = np.inf
    with pytest.raises(perimo.InvalidParameterError, match="positions"):
        learner.learn(pos, 0.01)
    assert learner.time == 0.0

    osc = perimo.AdaptiveOscillator()
    with pytest.raises(perimo.InvalidParameterError, match="signal"):
        osc.run([0.0, 1.0, np.nan], 0.01)
    assert osc.phase == 0.0
