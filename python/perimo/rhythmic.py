"""``RhythmicDmp``: a periodic DMP in the shape pydmps and movement_primitives use.

The same periodic DMP as ``perimo.PeriodicDmp`` (Gams et al. 2016, eqs. 1-5),
with the calls a user of the peer libraries expects:

- movement_primitives style: ``imitate(T, Y)`` (the frequency found by the
  adaptive oscillator, or given as ``frequency_hz``), ``rollout(T)`` and
  ``open_loop(run_t)``, each returning ``(T, Y, Yd, Ydd)``;
- pydmps style: ``imitate_path(y_des)`` (one period, shape
  ``(n_dims, n_samples)``) and ``rollout_tracks(timesteps)`` returning
  ``(y_track, dy_track, ddy_track)``. (pydmps calls it ``rollout()``; here
  that name is movement_primitives' ``rollout(T)``.)

Every rollout starts at phase 0 at its first time: at ``T[0]`` of the
demonstration the DMP was imitated from, in the state (position, velocity)
of the demonstration's first sample. Row 0 of every result is that start
state. The integration runs in Rust (``PeriodicDmp.integrate``, GIL
released, steps of at most ``max_step_s``); the weights are a least-squares
fit of eq. (12)'s forcing target over the normalised kernels of eq. (3), in
numpy (no per-sample Python loop).

The kernels are wider than ``PeriodicDmp``'s default (``kernel_width`` =
``n_kernels`` instead of 2.5 ``n_kernels``): with the stiff transformation
system of the paper (α_z = 48, β_z = 12), narrow kernels leave a ripple in
the forcing term that shows in the velocities and accelerations (~7 % of
the velocity with 25 kernels; 0.7 % with the wider ones). Pass
``dmp_config={"kernel_width": ...}`` to choose.
"""

from __future__ import annotations

import math
from typing import Any, Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from perimo._core import (
    InvalidParameterError,
    LearnReport,
    PeriodicDmp,
    ShapeError,
    Skill,
    learn_offline,
)

__all__ = ["RhythmicDmp"]

_F64 = NDArray[np.float64]


def _count(value: Any, what: str, minimum: int) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise InvalidParameterError(f"`{what}` must be an integer, got {type(value).__name__}")
    if value < minimum:
        raise InvalidParameterError(f"`{what}` must be >= {minimum}, got {value}")
    return int(value)


def _positive(value: Any, what: str) -> float:
    if isinstance(value, (str, bytes)) or value is None:
        raise InvalidParameterError(f"`{what}` must be a real number, got {type(value).__name__}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(
            f"`{what}` must be a real number, got {type(value).__name__}"
        ) from None
    if not (math.isfinite(v) and v > 0.0):
        raise InvalidParameterError(f"`{what}` must be finite and > 0, got {v}")
    return v


def _array(value: ArrayLike, what: str) -> _F64:
    try:
        a = np.array(value, dtype=np.float64, order="C")
    except (TypeError, ValueError) as e:
        raise InvalidParameterError(f"`{what}` must be a float64 array-like: {e}") from None
    if not np.all(np.isfinite(a)):
        raise InvalidParameterError(f"non-finite value in `{what}`")
    return a


class RhythmicDmp:
    """A periodic DMP of ``n_dims`` dimensions and ``n_kernels`` kernels.

    ``dt`` (s) is the step of ``open_loop`` and ``rollout_tracks`` and the
    sample spacing ``imitate_path`` assumes. ``dmp_config``: the
    ``PeriodicDmp`` keyword arguments (``kernel_width``, ``alpha_z``,
    ``beta_z``, ``modulation_time_constant``); ``learner_config``: the
    ``learn_offline`` keyword arguments used when ``imitate`` has to find the
    frequency (``oscillator``, ``derivatives``, ...).
    """

    def __init__(
        self,
        n_dims: int,
        n_kernels: int = 25,
        dt: float = 0.01,
        *,
        dmp_config: Optional[dict[str, Any]] = None,
        learner_config: Optional[dict[str, Any]] = None,
    ) -> None:
        self.n_dims = _count(n_dims, "n_dims", 1)
        self.n_kernels = _count(n_kernels, "n_kernels", 1)
        self.dt = _positive(dt, "dt")
        self._dmp_config = dict(dmp_config or {})
        self._learner_config = dict(learner_config or {})
        # Checks the configuration now rather than at the first imitation.
        PeriodicDmp(self.n_dims, self.n_kernels, 2.0 * math.pi, **self._dmp_config)
        self._dmp: Optional[PeriodicDmp] = None
        self._duration_s: Optional[float] = None
        self.learn_report: Optional[LearnReport] = None
        """What the oscillator found, when ``imitate`` looked for the frequency."""

    # -- movement_primitives style -------------------------------------------

    def imitate(
        self, T: ArrayLike, Y: ArrayLike, frequency_hz: Optional[float] = None
    ) -> RhythmicDmp:
        """Learns from a demonstration: times ``T`` (N,) in s, strictly
        increasing; positions ``Y`` (N, n_dims) (or (N,) for one dimension).

        Without ``frequency_hz`` the adaptive oscillator finds the frequency
        (``learn_offline``; ``ConvergenceError`` if the demonstration is not
        periodic); ``learn_report`` then holds what it found. The weights are
        then fitted with phase 0 at ``T[0]``. Returns ``self``.
        """
        t = _array(T, "T")
        y = _array(Y, "Y")
        if t.ndim != 1:
            raise ShapeError(f"`T` must have shape (N,), got {t.shape}")
        if y.ndim == 1 and self.n_dims == 1:
            y = y.reshape(-1, 1)
        if y.shape != (t.shape[0], self.n_dims):
            raise ShapeError(f"`Y` must have shape ({t.shape[0]}, {self.n_dims}), got {y.shape}")
        if t.shape[0] < 3:
            raise InvalidParameterError("a demonstration needs at least 3 samples")
        if not np.all(np.diff(t) > 0.0):
            raise InvalidParameterError("`T` must be strictly increasing")
        if frequency_hz is None:
            report = learn_offline(t, y, n_kernels=self.n_kernels, **self._learner_config)
            self.learn_report = report
            f = report.frequency_hz
        else:
            f = _positive(frequency_hz, "frequency_hz")
            self.learn_report = None
        yd = np.gradient(y, t, axis=0, edge_order=2)
        ydd = np.gradient(yd, t, axis=0, edge_order=2)
        self._fit(t, y, yd, ydd, f)
        return self

    def rollout(self, T: ArrayLike) -> tuple[_F64, _F64, _F64, _F64]:
        """The motion at the times ``T`` (N,), s, strictly increasing: phase 0
        and the start state at ``T[0]``. Returns ``(T, Y, Yd, Ydd)``, the last
        three (N, n_dims): position, velocity, acceleration."""
        dmp = self._learned()
        t = _array(T, "T")
        if t.ndim != 1 or t.shape[0] < 1:
            raise ShapeError(f"`T` must have shape (N,) with N >= 1, got {t.shape}")
        y, yd, ydd = dmp.integrate(t)
        return t, y, yd, ydd

    def open_loop(
        self, run_t: Optional[float] = None, dt: Optional[float] = None
    ) -> tuple[_F64, _F64, _F64, _F64]:
        """``rollout`` over ``T = 0, dt, ..., run_t`` (s): by default ``dt`` is
        the constructor's and ``run_t`` the demonstration's duration.
        Returns ``(T, Y, Yd, Ydd)``."""
        self._learned()
        step = self.dt if dt is None else _positive(dt, "dt")
        assert self._duration_s is not None
        run = self._duration_s if run_t is None else _positive(run_t, "run_t")
        t = step * np.arange(int(round(run / step)) + 1, dtype=np.float64)
        return self.rollout(t)

    # -- pydmps style ---------------------------------------------------------

    def imitate_path(self, y_des: ArrayLike, dt: Optional[float] = None) -> RhythmicDmp:
        """Learns one period ``y_des``, shape (n_dims, n_samples) as pydmps
        takes it (or (n_samples,) for one dimension), sampled every ``dt`` s
        (default: the constructor's): the period is ``n_samples * dt`` s, the
        frequency ``1 / (n_samples * dt)`` Hz. Sample k is at phase
        ``2π k / n_samples``. Returns ``self``."""
        step = self.dt if dt is None else _positive(dt, "dt")
        y = _array(y_des, "y_des")
        if y.ndim == 1 and self.n_dims == 1:
            y = y.reshape(1, -1)
        if y.ndim != 2 or y.shape[0] != self.n_dims:
            raise ShapeError(f"`y_des` must have shape ({self.n_dims}, n_samples), got {y.shape}")
        n = y.shape[1]
        if n < 4:
            raise InvalidParameterError("`y_des` needs at least 4 samples")
        path = np.ascontiguousarray(y.T)  # (n, n_dims)
        # One period: periodic central differences (the ends wrap around,
        # no one-sided differences).
        yd = (np.roll(path, -1, axis=0) - np.roll(path, 1, axis=0)) / (2.0 * step)
        ydd = (np.roll(path, -1, axis=0) - 2.0 * path + np.roll(path, 1, axis=0)) / step**2
        t = step * np.arange(n, dtype=np.float64)
        self.learn_report = None
        self._fit(t, path, yd, ydd, 1.0 / (n * step), duration_s=n * step)
        return self

    def rollout_tracks(self, timesteps: Optional[int] = None) -> tuple[_F64, _F64, _F64]:
        """pydmps' ``rollout()``: ``timesteps`` samples (default: one period)
        ``dt`` apart from phase 0. Returns ``(y_track, dy_track, ddy_track)``,
        each (timesteps, n_dims)."""
        self._learned()
        if timesteps is None:
            assert self.frequency_hz is not None
            steps = int(round(1.0 / (self.frequency_hz * self.dt)))
        else:
            steps = _count(timesteps, "timesteps", 1)
        _, y, yd, ydd = self.rollout(self.dt * np.arange(steps, dtype=np.float64))
        return y, yd, ydd

    # -- the learned DMP ------------------------------------------------------

    @property
    def frequency_hz(self) -> Optional[float]:
        """The frequency, Hz (None before imitation)."""
        return None if self._dmp is None else self._dmp.frequency_hz

    @property
    def frequency_rad_s(self) -> Optional[float]:
        """The frequency Ω, rad/s (None before imitation)."""
        return None if self._dmp is None else self._dmp.frequency_rad_s

    @property
    def goal(self) -> Optional[_F64]:
        """The goal g (the centre of the oscillation), (n_dims,)."""
        return None if self._dmp is None else self._dmp.goal

    @property
    def weights(self) -> Optional[_F64]:
        """The weights, (n_dims, n_kernels)."""
        return None if self._dmp is None else self._dmp.weights

    @property
    def dmp(self) -> PeriodicDmp:
        """A copy of the learned ``PeriodicDmp``, at phase 0 in the start state."""
        return self._learned().copy()

    def to_skill(self) -> Skill:
        """The learned DMP as a ``Skill`` (start phase 0), to save or to run
        with ``run_wipe``."""
        return self._learned().to_skill()

    def __repr__(self) -> str:
        f = self.frequency_hz
        learned = "not imitated" if f is None else f"frequency_hz={f:.4g}"
        return (
            f"RhythmicDmp(n_dims={self.n_dims}, n_kernels={self.n_kernels}, "
            f"dt={self.dt}; {learned})"
        )

    # -- internals ------------------------------------------------------------

    def _learned(self) -> PeriodicDmp:
        if self._dmp is None:
            raise InvalidParameterError(
                "the DMP has not learned anything yet: call imitate() or imitate_path() first"
            )
        return self._dmp

    def _fit(
        self,
        t: _F64,
        y: _F64,
        yd: _F64,
        ydd: _F64,
        frequency_hz: float,
        duration_s: Optional[float] = None,
    ) -> None:
        omega = 2.0 * math.pi * frequency_hz
        config = {"kernel_width": float(self.n_kernels), **self._dmp_config}
        dmp = PeriodicDmp(self.n_dims, self.n_kernels, omega, **config)
        c = dmp.config
        # kernel_width None: PeriodicDmp's default, 2.5 N.
        h = c["kernel_width"] if c["kernel_width"] is not None else 2.5 * self.n_kernels
        alpha, beta = c["alpha_z"], c["beta_z"]
        # The goal: the mean over the whole periods the demonstration holds.
        whole = math.floor((t[-1] - t[0]) * frequency_hz + 1e-9)
        mask = (t - t[0]) < whole / frequency_hz if whole >= 1 else np.ones(t.shape, bool)
        goal = y[mask].mean(axis=0)
        dmp.set_goal(goal, immediate=True)
        # Eq. (12): the forcing term that makes the DMP follow the
        # demonstration (amplitude r = 1), at phase Ω (t - t[0]).
        target = ydd / omega**2 - alpha * (beta * (goal - y) - yd / omega)
        phase = np.mod(omega * (t - t[0]), 2.0 * math.pi)
        # Least squares over the normalised kernels of eq. (3), Γ_i / ΣΓ_j with
        # Γ_i = exp(h (cos(φ - c_i) - 1)), c_i = 2π i / N (PeriodicDmp's own:
        # checked against `activations` by the tests), a little ridge for
        # kernels that no sample reaches.
        centres = 2.0 * math.pi * np.arange(self.n_kernels) / self.n_kernels
        basis = np.exp(h * (np.cos(phase[:, None] - centres[None, :]) - 1.0))
        basis /= basis.sum(axis=1, keepdims=True)
        gram = basis.T @ basis
        ridge = 1e-9 * np.trace(gram) / self.n_kernels + 1e-12
        weights = np.linalg.solve(gram + ridge * np.eye(self.n_kernels), basis.T @ target)
        dmp.weights = weights.T
        dmp.phase = 0.0
        dmp.set_state(y[0], yd[0] / omega)
        self._dmp = dmp
        self._duration_s = float(t[-1] - t[0]) if duration_s is None else duration_s
