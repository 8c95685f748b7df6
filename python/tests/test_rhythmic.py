"""The peer-shaped API (``RhythmicDmp``) and the rollout conventions of
``PeriodicDmp``: where a rollout starts and how many rows it has."""

from __future__ import annotations

import math

import numpy as np
import pytest

import perimo

TAU = 2.0 * math.pi


def readme_demo() -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0, 20, 0.01)
    y = np.stack(
        [0.5 + 0.1 * np.sin(2 * np.pi * 0.8 * t), 0.02 * np.sin(4 * np.pi * 0.8 * t)], axis=1
    )
    return t, y


@pytest.fixture(scope="module")
def learned() -> perimo.RhythmicDmp:
    t, y = readme_demo()
    return perimo.RhythmicDmp(2, 25).imitate(t, y)


def test_imitate_finds_the_frequency_and_reproduces_the_demonstration_from_t0(
    learned: perimo.RhythmicDmp,
) -> None:
    t, y = readme_demo()
    assert learned.frequency_hz == pytest.approx(0.8, abs=0.005)
    assert learned.frequency_rad_s == pytest.approx(TAU * 0.8, abs=0.03)
    assert learned.learn_report is not None
    assert learned.learn_report.frequency_hz == pytest.approx(learned.frequency_hz, rel=1e-12)
    T, Y, Yd, Ydd = learned.rollout(t[:500])
    assert T.shape == (500,) and Y.shape == Yd.shape == Ydd.shape == (500, 2)
    # Row 0 is the start: the demonstration's first sample, at phase 0.
    np.testing.assert_array_equal(Y[0], y[0])
    assert learned.dmp.phase == 0.0
    # 5 s of replay follow the demonstration (learnt at 0.8 +- 0.005 Hz, so
    # the phase drifts by at most 0.025 periods by then): errors in mm.
    err = np.abs(Y - y[:500])
    assert err[:, 0].max() < 0.012, err[:, 0].max()  # of a 0.1 m amplitude
    assert err[:, 1].max() < 0.004, err[:, 1].max()  # of a 0.02 m amplitude
    # Over the first period the fit itself shows: closer than learn_offline's
    # own limit cycle is to the demonstration (its reconstruction_rms, 2.4 and
    # 1.1 mm here; the least-squares fit and the wider kernels do better).
    assert err[:125].max() < 0.001, err[:125].max()
    rms = np.sqrt(((Y[:125] - y[:125]) ** 2).mean(axis=0))
    reference = learned.learn_report.reconstruction_rms
    assert np.all(reference > 0.0005)
    assert np.all(rms < 0.5 * reference), (rms, reference)


def test_imitate_with_a_given_frequency_fits_the_phase_of_t0() -> None:
    t = np.arange(0.0, 6.0, 0.005)
    y = np.stack([np.cos(TAU * 0.5 * t), 0.3 + 0.1 * np.sin(TAU * 0.5 * t)], axis=1)
    r = perimo.RhythmicDmp(2, 30).imitate(t + 7.0, y, frequency_hz=0.5)
    assert r.learn_report is None
    assert r.frequency_hz == pytest.approx(0.5, rel=1e-12)
    np.testing.assert_allclose(r.goal, [0.0, 0.3], atol=1e-3)
    _, Y, Yd, _ = r.rollout(t)
    # Within 0.5 % of the amplitude (1 and 0.1), the demonstration's phase
    # kept for 3 periods: the frequency is exact.
    assert np.abs(Y[:, 0] - y[:, 0]).max() < 0.005
    assert np.abs(Y[:, 1] - y[:, 1]).max() < 0.0005
    # The velocity of a cosine of amplitude 1 at 0.5 Hz: -π sin(π t).
    assert np.abs(Yd[:, 0] - (-np.pi * np.sin(np.pi * t))).max() < 0.01 * np.pi
    # An amplitude 25 % off would fail that.
    assert np.abs(1.25 * Y[:, 0] - y[:, 0]).max() > 0.2


@pytest.mark.parametrize("dt,vel_tol,acc_tol", [(0.01, 0.01, 0.2), (0.002, 0.002, 0.03)])
def test_velocities_and_accelerations_agree_with_the_positions(
    learned: perimo.RhythmicDmp, dt: float, vel_tol: float, acc_tol: float
) -> None:
    T, Y, Yd, Ydd = learned.open_loop(run_t=3.0, dt=dt)
    assert T[0] == 0.0 and T[-1] == pytest.approx(3.0) and np.allclose(np.diff(T), dt)
    # Central differences of the positions (O(dt^2)) against the velocities,
    # and of the velocities against the accelerations, relative to the
    # largest value. (The accelerations keep a ripple at the rate the
    # kernels pass, 20 Hz here, which differences 10 ms apart cannot follow.)
    fd_v = (Y[2:] - Y[:-2]) / (2 * dt)
    fd_a = (Yd[2:] - Yd[:-2]) / (2 * dt)
    vmax, amax = np.abs(Yd).max(), np.abs(Ydd).max()
    assert vmax > 0.4 and amax > 2.0  # a real motion: 0.1 m at 0.8 Hz is 0.5 m/s, 2.5 m/s^2
    assert np.abs(fd_v - Yd[1:-1]).max() < vel_tol * vmax
    assert np.abs(fd_a - Ydd[1:-1]).max() < acc_tol * amax
    # The samples do not change the motion: the same instants agree.
    T2, Y2, Yd2, Ydd2 = learned.open_loop(run_t=3.0, dt=0.0005)
    step = int(round(dt / 0.0005))
    np.testing.assert_allclose(Y2[::step], Y, atol=1e-9)
    np.testing.assert_allclose(Ydd2[::step], Ydd, atol=1e-4 * amax)


def test_open_loop_defaults_to_the_demonstration_and_the_constructor_dt(
    learned: perimo.RhythmicDmp,
) -> None:
    T, Y, _, _ = learned.open_loop()
    assert T.shape == (2000,) and Y.shape == (2000, 2)  # 0 .. 19.99 s at 0.01 s
    assert T[-1] == pytest.approx(19.99)


def test_rollout_is_independent_of_earlier_calls(learned: perimo.RhythmicDmp) -> None:
    a = learned.open_loop(run_t=1.0)
    learned.open_loop(run_t=2.0)
    b = learned.open_loop(run_t=1.0)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


def test_pydmps_style_imitate_path_and_rollout_tracks() -> None:
    # pydmps' shape: (n_dims, n_samples), one period.
    n, dt = 200, 0.01  # a 2 s period: 0.5 Hz
    phase = TAU * np.arange(n) / n
    y_des = np.stack([np.sin(phase), 0.5 * np.cos(2 * phase)])
    r = perimo.RhythmicDmp(2, 30, dt=dt).imitate_path(y_des)
    assert r.frequency_hz == pytest.approx(0.5)
    y, dy, ddy = r.rollout_tracks()
    assert y.shape == dy.shape == ddy.shape == (n, 2)  # one period by default
    assert np.abs(y - y_des.T).max() < 0.005
    # The analytic velocity of the first dimension: Ω cos(phase).
    omega = TAU * 0.5
    assert np.abs(dy[:, 0] - omega * np.cos(phase)).max() < 0.01 * omega
    y3, _, _ = r.rollout_tracks(timesteps=3 * n)
    assert y3.shape == (3 * n, 2)
    assert np.abs(y3[2 * n:] - y_des.T).max() < 0.005  # still on the cycle two periods later


def test_a_one_dimensional_demonstration_may_be_a_vector() -> None:
    t = np.arange(0.0, 5.0, 0.01)
    r = perimo.RhythmicDmp(1, 20).imitate(t, np.sin(TAU * t), frequency_hz=1.0)
    _, Y, _, _ = r.rollout(t[:100])
    assert Y.shape == (100, 1)
    assert np.abs(Y[:, 0] - np.sin(TAU * t[:100])).max() < 0.005


def test_rhythmic_dmp_errors() -> None:
    r = perimo.RhythmicDmp(2, 10)
    with pytest.raises(perimo.InvalidParameterError, match="imitate"):
        r.open_loop()
    t = np.arange(0.0, 2.0, 0.01)
    with pytest.raises(perimo.ShapeError):
        r.imitate(t, np.zeros((len(t), 3)), frequency_hz=1.0)
    with pytest.raises(perimo.InvalidParameterError, match="increasing"):
        r.imitate(t[::-1], np.zeros((len(t), 2)), frequency_hz=1.0)
    with pytest.raises(perimo.InvalidParameterError, match="frequency_hz"):
        r.imitate(t, np.zeros((len(t), 2)), frequency_hz=-1.0)
    with pytest.raises(perimo.InvalidParameterError, match="n_dims"):
        perimo.RhythmicDmp(0, 10)
    with pytest.raises(perimo.InvalidParameterError, match="alpha"):
        perimo.RhythmicDmp(2, 10, dmp_config={"alpha": 1.0})
    r.imitate(t, np.zeros((len(t), 2)), frequency_hz=1.0)
    with pytest.raises(perimo.InvalidParameterError, match="increasing"):
        r.rollout([0.0, 0.1, 0.1])


def test_to_skill_starts_at_phase_0(learned: perimo.RhythmicDmp) -> None:
    skill = learned.to_skill()
    assert skill.start_phase == 0.0
    assert skill.frequency_hz == pytest.approx(learned.frequency_hz)
    y_skill = skill.to_dmp().integrate(np.arange(50) * 0.01)[0]
    np.testing.assert_array_equal(y_skill, learned.open_loop(run_t=0.49)[1])


# ---- PeriodicDmp's own conventions ---------------------------------------------


def test_rollout_periods_counts_periods_of_time_from_any_phase() -> None:
    """The issue: a learned skill starts where learning ended (phase 4.69
    rad for the README's example) and rollout_periods(2, 0.01) returned 157
    rows (until the phase had wrapped twice). Now: the steps of 2 periods."""
    t, y = readme_demo()
    report = perimo.learn_offline(t, y, n_kernels=25)
    dmp = report.skill.to_dmp()
    assert dmp.phase == report.skill.start_phase
    assert dmp.phase > 1.0  # mid-period, not at 0
    rows = dmp.rollout_periods(2, 0.01)
    expected = round(2 * TAU / (dmp.frequency_rad_s * 0.01))
    assert rows.shape == (expected, 2)
    assert abs(expected - 250) <= 2  # 2 periods of 1.25 s at 0.8 Hz
    # ... and the same from phase 0.
    dmp.phase = 0.0
    assert dmp.rollout_periods(2, 0.01).shape == (expected, 2)
    # The rows are rollout's rows.
    np.testing.assert_array_equal(rows[:10], report.skill.to_dmp().rollout(0.01, 10))


def test_rollout_rows_start_one_step_after_the_current_state_integrate_with_it() -> None:
    dmp = perimo.PeriodicDmp(2, 10, TAU)
    dmp.weights = np.sin(np.arange(20.0)).reshape(2, 10)
    dmp.set_state([0.3, -0.2], [0.1, 0.0])
    out = dmp.rollout(0.002, 5)
    copy = dmp.copy()
    copy.step(0.002)
    np.testing.assert_array_equal(out[0], copy.y)  # row 0: after one step
    y, yd, ydd = dmp.integrate(0.002 * np.arange(6))
    np.testing.assert_array_equal(y[0], [0.3, -0.2])  # row 0: the current state
    np.testing.assert_allclose(yd[0], TAU * np.array([0.1, 0.0]))  # Ω z
    # Row 0's acceleration is eq. (1) at the current state: Ω² (α (β (g - y) - z) + f).
    f = np.array([dmp.forcing_at(j, 0.0) for j in range(2)])
    expected = TAU**2 * (48.0 * (12.0 * (0.0 - np.array([0.3, -0.2])) - [0.1, 0.0]) + f)
    np.testing.assert_allclose(ydd[0], expected, rtol=1e-12)
    assert dmp.phase == 0.0 and np.array_equal(dmp.y, [0.3, -0.2])  # unchanged


def test_integrate_and_rollout_are_the_same_motion_on_a_learned_cycle() -> None:
    """integrate solves the ODE (RK4, 1 ms sub-steps); rollout is the
    controller's discretisation (the forcing term held over a 2 ms cycle):
    on a learned cycle they agree to a fraction of a millimetre, and
    integrate is the one on the demonstration."""
    t = np.arange(0.0, 8.0, 0.01)
    y = np.stack([0.5 + 0.1 * np.sin(TAU * t), 0.1 * np.cos(TAU * t)], axis=1)
    dmp = perimo.RhythmicDmp(2, 25).imitate(t, y, frequency_hz=1.0).dmp
    rows = dmp.rollout(0.002, 500)
    y_ode, _, _ = dmp.integrate(0.002 * np.arange(501))
    tt = 0.002 * np.arange(1, 501)
    truth = np.stack([0.5 + 0.1 * np.sin(TAU * tt), 0.1 * np.cos(TAU * tt)], axis=1)
    assert np.abs(y_ode[1:] - rows).max() < 1e-3
    assert np.abs(y_ode[1:] - truth).max() < 2e-5
    assert np.abs(rows - truth).max() > 10 * np.abs(y_ode[1:] - truth).max()


def test_frequencies_name_their_unit() -> None:
    dmp = perimo.PeriodicDmp(1, 5, 3.0)
    assert dmp.frequency_rad_s == 3.0 and dmp.frequency_hz == pytest.approx(3.0 / TAU)
    skill = dmp.to_skill()
    assert skill.frequency_rad_s == 3.0 and skill.frequency_hz == pytest.approx(3.0 / TAU)
    osc = perimo.AdaptiveOscillator(initial_frequency_rad_s=4.0, bootstrap=False)
    assert osc.frequency_rad_s == 4.0 and osc.frequency_hz == pytest.approx(4.0 / TAU)
    assert osc.config["initial_frequency_rad_s"] == 4.0
    assert "initial_frequency" not in osc.config
    learner = perimo.Learner(1, 5, oscillator={"max_frequency_rad_s": 30.0})
    assert learner.config["oscillator"]["max_frequency_rad_s"] == 30.0
    assert learner.frequency_hz == pytest.approx(learner.frequency_rad_s / TAU)
    for obj in (dmp, skill, osc, learner):
        assert not hasattr(obj, "frequency")  # no unit-less alias
    with pytest.raises(perimo.InvalidParameterError, match="initial_frequency_rad_s"):
        perimo.AdaptiveOscillator(initial_frequency=4.0)
    with pytest.raises(perimo.InvalidParameterError, match="max_frequency_rad_s"):
        perimo.Learner(1, 5, oscillator={"max_frequency": 30.0})
    dmp.set_frequency(frequency_rad_s=5.0, immediate=True)
    assert dmp.frequency_rad_s == 5.0


@pytest.mark.parametrize("width", [None, 7.0])
def test_the_fit_uses_periodic_dmps_own_kernels(width: object) -> None:
    """RhythmicDmp fits over Γ_i = exp(h (cos(φ - 2π i / N) - 1)), normalised:
    the kernels PeriodicDmp evaluates (its `activations`), for the default
    width 2.5 N (kernel_width None) and a given one."""
    n = 12
    r = perimo.RhythmicDmp(1, n, dmp_config={"kernel_width": width})
    t = np.arange(0.0, 3.0, 0.005)
    r.imitate(t, np.sin(TAU * t) + 0.3 * np.cos(2 * TAU * t), frequency_hz=1.0)
    dmp = r.dmp
    h = 2.5 * n if width is None else width
    assert dmp.config["kernel_width"] == width
    centres = TAU * np.arange(n) / n
    for phase in np.linspace(0.0, TAU, 17)[:-1] + 0.1:
        dmp.phase = phase
        ours = np.exp(h * (np.cos(phase - centres) - 1.0))
        np.testing.assert_allclose(dmp.activations / dmp.activations.sum(),
                                   ours / ours.sum(), atol=1e-12)
    # And the fit through them reproduces the motion; with 12 narrow
    # kernels (2.5 N) the forcing term's ripple shows (~9 % of the
    # amplitude), with wider ones (7 < N) not (the reason for RhythmicDmp's
    # default width N).
    _, y, _, _ = r.rollout(t[:200])
    target = np.sin(TAU * t[:200]) + 0.3 * np.cos(2 * TAU * t[:200])
    err = np.abs(y[:, 0] - target).max()
    assert err < (0.12 if width is None else 0.01), err
