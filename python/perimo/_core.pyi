"""Type stubs of ``perimo._core``, the Rust extension (crates/pybind).

Kept true by ``python -m mypy.stubtest perimo._core`` in scripts/python-test.
Arrays are returned as new float64 ``numpy`` arrays; array arguments take
anything ``numpy.asarray`` turns into a real float array. Batch calls
(``run*``, ``rollout*``, ``fit``, ``learn``, ``learn_offline``, ``run_wipe``,
``run_fig2``, ``read_log``) release the GIL; another thread touching the same
object meanwhile gets ``RuntimeError``. Sizes, counts and seeds must be
non-negative ints (else ``InvalidParameterError``). Arrays of any memory
layout (C, Fortran, strided, fancy-indexed views) are read by their values.
A wrong-typed argument (``n_kernels=25.0``, a string for a number) is an
``InvalidParameterError`` naming the argument. Frequencies carry their unit
in their name: ``*_hz`` or ``*_rad_s``.
"""

from os import PathLike
from collections.abc import Sequence
from typing import Any, ClassVar, Optional, Union, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

_F64 = NDArray[np.float64]
_Path = Union[str, PathLike[str]]

__all__ = [
    "PerimoError",
    "InvalidParameterError",
    "ShapeError",
    "FileError",
    "TransportError",
    "ConvergenceError",
    "SimulationError",
    "InternalError",
    "__version__",
    "SKILL_FORMAT",
    "SKILL_VERSION",
    "AdaptiveOscillator",
    "PeriodicDmp",
    "Ilwr",
    "Learner",
    "LearnReport",
    "Skill",
    "learn_offline",
    "read_demonstration_csv",
    "Kinematics",
    "ForceAdaptation",
    "ForceCoaching",
    "PositionErrorCoaching",
    "MarkerField",
    "GestureKind",
    "Hand",
    "GestureFrame",
    "GestureConfig",
    "GestureCoupling",
    "JointSpaceMap",
    "gesture_coupling",
    "apply_coaching",
    "run_fig2",
    "Surface",
    "RobotState",
    "World",
    "Demonstrator",
    "PushCoach",
    "GestureCoach",
    "robot_urdf_path",
    "WipeResult",
    "run_wipe",
    "read_log",
    "robot_names",
    "sweep_points",
    "sweep_columns",
    "PHASE_NAMES",
]

__version__: str
SKILL_FORMAT: str
SKILL_VERSION: int

# ---- exceptions -----------------------------------------------------------

class PerimoError(Exception):
    """Base class of every error perimo raises."""

    path: Optional[str]

class InvalidParameterError(PerimoError, ValueError):
    """A parameter or input is invalid (range, non-finite, unknown name, ...)."""

class ShapeError(InvalidParameterError):
    """An array has the wrong shape or length."""

class FileError(PerimoError):
    """A file could not be read or written, or is malformed; see ``path``."""

class TransportError(PerimoError):
    """An iceoryx2 transport error (raised by the controller bindings)."""

class ConvergenceError(PerimoError):
    """An iterative process did not converge: inverse kinematics (then with the
    attributes below), or the frequency of a demonstration that is not periodic
    (``learn_offline``, ``RhythmicDmp.imitate``, ``run_wipe``)."""

    position_error: float
    orientation_error: float
    iterations: int

class SimulationError(PerimoError):
    """The simulation diverged, or a numerical routine failed."""

class InternalError(PerimoError):
    """A Rust panic caught at the boundary: a bug in perimo."""

# ---- perimo-dmp -----------------------------------------------------------

@final
class AdaptiveOscillator:
    """Adaptive frequency oscillator with an adaptive Fourier series, eqs. (6)-(11)."""

    def __new__(
        cls,
        *,
        coupling_strength: float = ...,
        learning_rate: float = ...,
        order: int = ...,
        initial_frequency_rad_s: float = ...,
        min_frequency_rad_s: float = ...,
        max_frequency_rad_s: float = ...,
        max_substep: float = ...,
        convergence_tolerance: float = ...,
        convergence_periods: int = ...,
        normalise: bool = ...,
        bootstrap: bool = ...,
    ) -> AdaptiveOscillator:
        """Keyword arguments are the fields of the oscillator's configuration (see ``config``);
        frequencies in rad/s (``*_rad_s``).
        """
    def step(self, y_demo: float, dt: float) -> None:
        """Advances by ``dt`` s (> 0) with the demonstration sample ``y_demo``."""
    def run(self, signal: ArrayLike, dt: float) -> tuple[_F64, _F64, _F64]:
        """Runs over a signal (N,) sampled every ``dt`` s, GIL released; returns ``(phase rad,
        frequency rad/s, estimate)``, each (N,), after each sample.
        """
    def reset(self) -> None:
        """Back to the initial state."""
    @property
    def phase(self) -> float:
        """Phase φ in [0, 2π), rad."""
    @property
    def frequency_rad_s(self) -> float:
        """Frequency estimate Ω, rad/s."""
    @property
    def frequency_hz(self) -> float:
        """Frequency estimate Ω / 2π, Hz."""
    @property
    def estimate(self) -> float:
        """The Fourier series' estimate ŷ at the last step, eq. (9), in the signal's units."""
    @property
    def error(self) -> float:
        """The error e_o = y_demo − ŷ at the last step, eq. (8)."""
    @property
    def alpha(self) -> _F64:
        """Fourier coefficients α_a, a = 0..M, shape (M+1,)."""
    @property
    def beta(self) -> _F64:
        """Fourier coefficients β_a, a = 0..M, shape (M+1,)."""
    @property
    def periods(self) -> int:
        """Completed periods of the phase."""
    @property
    def converged(self) -> bool:
        """True once the frequency has converged."""
    @property
    def bootstrapping(self) -> bool:
        """True while the bootstrap still looks for the first periods."""
    @property
    def config(self) -> dict[str, Any]:
        """The parameters, as keyword arguments of the constructor (frequencies ``*_rad_s``)."""

@final
class PeriodicDmp:
    """A multi-DOF periodic DMP sharing one phase, eqs. (1)-(5)."""

    def __new__(
        cls,
        dof: int,
        n_kernels: int,
        frequency_rad_s: float,
        *,
        kernel_width: Optional[float] = ...,
        alpha_z: float = ...,
        beta_z: float = ...,
        modulation_time_constant: float = ...,
    ) -> PeriodicDmp:
        """``dof`` DOFs, ``n_kernels`` kernels, frequency Ω = ``frequency_rad_s`` (rad/s, > 0);
        weights 0, goal 0, amplitude 1, at rest at phase 0.
        """
    def step(self, dt: float, coupling: Optional[ArrayLike] = None) -> None:
        """Advances one control cycle of ``dt`` s; ``coupling`` (dof,) is the term C added inside eq.
        (1), or None.
        """
    def rollout(self, dt: float, steps: int) -> _F64:
        """``steps`` steps of ``dt`` s from a copy of the current state (self unchanged): shape
        (steps, dof); row k is the position after k + 1 steps. GIL released.
        """
    def rollout_periods(self, periods: int, dt: float) -> _F64:
        """``round(periods · 2π / (Ω dt))`` steps of ``dt`` s (``periods`` periods of time at the
        current Ω, from any phase), rows as ``rollout``: (steps, dof).
        """
    def integrate(
        self, times: ArrayLike, max_step_s: float = 0.001
    ) -> tuple[_F64, _F64, _F64]:
        """Solves eqs. (1), (2), (5) from the current state (RK4, sub-steps <= ``max_step_s`` s)
        at ``times`` (N,), s, increasing; row 0 is the current state. Returns ``(y, yd, ydd)``,
        each (N, dof): position, velocity Ω z, acceleration Ω ż.
        """
    def limit_cycle(self, samples: int = 100, settle_periods: int = 3) -> _F64:
        """One period of the limit cycle after ``settle_periods`` periods: (samples, dof), sample k at
        phase 2π k / samples.
        """
    def forcing_at(self, dof: int, phase: float) -> float:
        """The forcing term f of DOF ``dof`` at ``phase`` (rad), eq. (3)."""
    def set_state(self, y: ArrayLike, z: ArrayLike) -> None:
        """Sets the positions y and the scaled velocities z (velocity / Ω), each (dof,)."""
    def set_frequency(self, frequency_rad_s: float, immediate: bool = False) -> None:
        """Sets the frequency target Ω, rad/s (> 0), reached with the modulation time constant unless
        ``immediate``.
        """
    def set_goal(self, goal: ArrayLike, immediate: bool = False) -> None:
        """Sets the goal g (dof,) (the centre of the oscillation), reached smoothly unless
        ``immediate``.
        """
    def set_amplitude(self, amplitude: ArrayLike, immediate: bool = False) -> None:
        """Sets the amplitude r (dof,), > 0, reached smoothly unless ``immediate``."""
    def to_skill(self) -> Skill:
        """The skill of this DMP; its current state (phase, y, z) becomes the start state."""
    def copy(self) -> PeriodicDmp:
        """An independent copy."""
    def __copy__(self) -> PeriodicDmp:
        """An independent copy."""
    def __deepcopy__(self, _memo: Optional[Any] = None) -> PeriodicDmp:
        """An independent copy."""
    @property
    def dof(self) -> int:
        """Number of DOFs."""
    @property
    def n_kernels(self) -> int:
        """Number of kernels N."""
    @property
    def y(self) -> _F64:
        """Positions y, shape (dof,)."""
    @property
    def z(self) -> _F64:
        """Scaled velocities z, shape (dof,) (the velocity is Ω z)."""
    @property
    def velocity(self) -> _F64:
        """Velocities ẏ = Ω z, shape (dof,)."""
    @property
    def acceleration(self) -> _F64:
        """Accelerations ÿ = Ω ż at the last step, shape (dof,)."""
    @property
    def forcing(self) -> _F64:
        """The forcing term f of each DOF at the last step, shape (dof,)."""
    @property
    def phase(self) -> float:
        """Phase φ in [0, 2π), rad; setting it wraps."""
    @phase.setter
    def phase(self, phase: float) -> None: ...
    @property
    def periods(self) -> int:
        """Completed periods of the phase."""
    @property
    def frequency_rad_s(self) -> float:
        """Current frequency Ω, rad/s."""
    @property
    def frequency_hz(self) -> float:
        """Current frequency Ω / 2π, Hz."""
    @property
    def goal(self) -> _F64:
        """Current goal g, shape (dof,)."""
    @property
    def amplitude(self) -> _F64:
        """Current amplitude r, shape (dof,)."""
    @property
    def activations(self) -> _F64:
        """Kernel activations Γ_i at the current phase, shape (N,)."""
    @property
    def weights(self) -> _F64:
        """Weights w_i, shape (dof, N) (a copy; assign an array of that shape to change them)."""
    @weights.setter
    def weights(self, w: ArrayLike) -> None: ...
    @property
    def config(self) -> dict[str, Any]:
        """The parameters: dof, n_kernels, kernel_width, alpha_z, beta_z, modulation_time_constant
        (s).
        """

@final
class Ilwr:
    """Incremental locally weighted regression of DMP weights, eqs. (12)-(15)."""

    def __new__(
        cls,
        dof: int,
        n_kernels: int,
        *,
        forgetting_factor: float = ...,
        initial_p: float = ...,
        p_floor: float = ...,
        p_ceiling: float = ...,
    ) -> Ilwr:
        """Regression state for ``dof`` DOFs and ``n_kernels`` kernels; keyword arguments
        ``forgetting_factor`` (0, 1], ``initial_p``, ``p_floor``, ``p_ceiling``.
        """
    @staticmethod
    def for_dmp(
        dmp: PeriodicDmp,
        *,
        forgetting_factor: float = ...,
        initial_p: float = ...,
        p_floor: float = ...,
        p_ceiling: float = ...,
    ) -> Ilwr:
        """Regression state sized for ``dmp``."""
    def update_imitation(
        self, dmp: PeriodicDmp, y: ArrayLike, yd: ArrayLike, ydd: ArrayLike
    ) -> None:
        """Eqs. (12)-(15) for every DOF at the DMP's current phase, from the demonstrated ``y``,
        ``yd``, ``ydd``, each (dof,).
        """
    def update_imitation_dof(
        self, dmp: PeriodicDmp, dof: int, y: float, yd: float, ydd: float
    ) -> None:
        """Eqs. (12)-(15) for DOF ``dof`` only (scalars y, yd, ydd)."""
    def update_with_error(self, dmp: PeriodicDmp, dof: int, e: float) -> None:
        """Eqs. (13)-(14) with the error signal ``e`` in place of (15), for DOF ``dof``."""
    def fit(
        self,
        dmp: PeriodicDmp,
        phase: ArrayLike,
        y: ArrayLike,
        yd: ArrayLike,
        ydd: ArrayLike,
    ) -> None:
        """Batch imitation, GIL released: for each sample k the DMP's phase is set to ``phase[k]``
        (rad) and (12)-(15) run with ``y[k]``, ``yd[k]``, ``ydd[k]``; ``phase`` (N,), the others
        (N, dof).
        """
    @staticmethod
    def forcing_target(dmp: PeriodicDmp, dof: int, y: float, yd: float, ydd: float) -> float:
        """The forcing target of eq. (12) for DOF ``dof`` of ``dmp`` from y, yd, ydd."""
    def reset(self) -> None:
        """Restarts the regression (P_i back to ``initial_p``)."""
    @property
    def p(self) -> _F64:
        """Inverse covariances P_i, shape (dof, N)."""
    @property
    def config(self) -> dict[str, Any]:
        """The parameters."""

@final
class Learner:
    """Streaming learner (section 2): oscillator and regression together."""

    def __new__(
        cls,
        dof: int,
        n_kernels: int,
        *,
        dmp: dict[str, Any] = ...,
        oscillator: dict[str, Any] = ...,
        ilwr: dict[str, Any] = ...,
        drive: Union[int, str, dict[str, int]] = ...,
        derivatives: Union[str, dict[str, Any]] = ...,
        drive_selection_s: float = ...,
        min_learned_periods: int = ...,
    ) -> Learner:
        """A streaming learner for ``dof`` DOFs and ``n_kernels`` kernels.
        ``dmp``/``oscillator``/``ilwr``: dicts merged with the defaults (oscillator frequencies
        ``*_rad_s``).
        """
    def update(self, y: ArrayLike, dt: float) -> None:
        """Feeds one sample ``y`` (dof,) taken ``dt`` s after the previous one."""
    def learn(self, positions: ArrayLike, dt: float) -> None:
        """Feeds a whole recording ``positions`` (N, dof) sampled every ``dt`` s, GIL released."""
    def skill(self) -> Skill:
        """The skill learned so far (start state: the current phase and estimate)."""
    def dmp(self) -> PeriodicDmp:
        """A copy of the DMP being learned."""
    def estimate(self) -> tuple[_F64, _F64, _F64]:
        """The filtered demonstration at the last sample: ``(y, yd, ydd)``, each (dof,)."""
    @property
    def phase(self) -> float:
        """The oscillator's phase φ, rad."""
    @property
    def frequency_rad_s(self) -> float:
        """Frequency estimate Ω, rad/s."""
    @property
    def frequency_hz(self) -> float:
        """Frequency estimate Ω / 2π, Hz."""
    @property
    def converged(self) -> bool:
        """True once the frequency has converged."""
    @property
    def converged_at(self) -> Optional[float]:
        """Seconds of demonstration until the frequency converged, or None."""
    @property
    def learned_periods(self) -> int:
        """Periods encoded since the frequency converged."""
    @property
    def ready(self) -> bool:
        """True when converged and ``min_learned_periods`` periods were encoded."""
    @property
    def time(self) -> float:
        """Seconds of demonstration seen."""
    @property
    def drive_dof(self) -> Optional[int]:
        """The DOF that drives the oscillator, once chosen (else None)."""
    @property
    def config(self) -> dict[str, Any]:
        """The parameters (nested dicts; oscillator frequencies ``*_rad_s``)."""

@final
class LearnReport:
    """What offline learning found."""

    @property
    def skill(self) -> Skill:
        """The learned skill (its start state: where the demonstration ended)."""
    @property
    def frequency_hz(self) -> float:
        """The frequency found, Hz."""
    @property
    def converged_at_s(self) -> float:
        """Seconds of demonstration until the frequency converged."""
    @property
    def drive_dof(self) -> int:
        """The DOF that drove the oscillator."""
    @property
    def reconstruction_rms(self) -> _F64:
        """RMS error per DOF between the last demonstrated period and the learned limit cycle, (dof,),
        in the demonstration's units.
        """

def learn_offline(
    times: ArrayLike,
    positions: ArrayLike,
    n_kernels: int = 25,
    *,
    dmp: dict[str, Any] = ...,
    oscillator: dict[str, Any] = ...,
    ilwr: dict[str, Any] = ...,
    drive: Union[int, str, dict[str, int]] = ...,
    derivatives: Union[str, dict[str, Any]] = ...,
    drive_selection_s: float = ...,
    min_learned_periods: int = ...,
) -> LearnReport:
    """Learns a skill from a recording, GIL released: ``times`` (N,) s, strictly increasing;
    ``positions`` (N, dof). ``ConvergenceError`` when the frequency does not converge (not
    periodic).
    """
def read_demonstration_csv(path: _Path) -> tuple[_F64, _F64, list[str]]:
    """Reads a CSV demonstration (time column in s, then one column per DOF): ``(times (N,), positions
    (N, dof), labels)``.
    """

@final
class Skill:
    """A learned skill; saved as versioned JSON, picklable."""

    @staticmethod
    def load(path: _Path) -> Skill:
        """Loads and validates a skill file (JSON)."""
    def save(self, path: _Path) -> None:
        """Saves atomically (a crash leaves the old file or the new one)."""
    def to_json(self) -> str:
        """The skill as JSON text (the file format; its ``frequency`` field is rad/s)."""
    @staticmethod
    def from_json(text: str) -> Skill:
        """Parses and validates JSON text."""
    def to_dict(self) -> dict[str, Any]:
        """The skill as a dict of plain Python values (the JSON fields)."""
    @staticmethod
    def from_dict(d: dict[str, Any]) -> Skill:
        """A skill from a dict as ``to_dict`` makes (validated like a file)."""
    @staticmethod
    def from_dmp(dmp: PeriodicDmp) -> Skill:
        """The skill of a DMP (its current state becomes the start state)."""
    def to_dmp(self) -> PeriodicDmp:
        """A DMP that replays this skill from its start state (phase ``start_phase``)."""
    def __reduce__(self) -> tuple[Any, tuple[str]]:
        """Pickling, through the JSON text."""
    def __copy__(self) -> Skill:
        """A copy."""
    def __deepcopy__(self, _memo: Optional[Any] = None) -> Skill:
        """A copy."""
    def __eq__(self, other: object, /) -> bool:
        """Equal parameters, weights and start state."""
    def __ne__(self, other: object, /) -> bool:
        """Not ``==``."""
    @property
    def dof(self) -> int:
        """Number of DOFs."""
    @property
    def n_kernels(self) -> int:
        """Number of kernels N."""
    @property
    def frequency_rad_s(self) -> float:
        """Frequency Ω, rad/s."""
    @property
    def frequency_hz(self) -> float:
        """Frequency Ω / 2π, Hz."""
    @property
    def goal(self) -> _F64:
        """Goal g, shape (dof,)."""
    @property
    def amplitude(self) -> _F64:
        """Amplitude r, shape (dof,)."""
    @property
    def weights(self) -> _F64:
        """Weights, shape (dof, N)."""
    @property
    def start_phase(self) -> float:
        """Phase to start from, rad (where learning ended, for a learned skill)."""
    @property
    def start_y(self) -> _F64:
        """Position to start from, shape (dof,)."""
    @property
    def start_z(self) -> _F64:
        """Scaled velocity to start from (velocity / Ω), shape (dof,)."""
    @property
    def labels(self) -> list[str]:
        """DOF names: empty, or one per DOF."""
    @labels.setter
    def labels(self, labels: list[str]) -> None: ...
    @property
    def dmp_config(self) -> dict[str, Any]:
        """The DMP parameters, as a dict."""

# ---- perimo-adapt: force adaptation (Table 1) ------------------------------

@final
class ForceAdaptation:
    """A force adaptation law: "change_reference" (16)-(21), "direct" (22)-(23),
    "derived" (24). Forces: the environment on the tool, base frame, z up."""

    def __new__(
        cls,
        dof: int,
        method: str = "direct",
        *,
        selection: list[bool] = ...,
        max_force_error: float = ...,
        k_i: list[float] = ...,
        k_p: list[float] = ...,
        approach_speed: float = ...,
        contact_threshold_n: float = ...,
        k_l: float = ...,
        k_fb: float = ...,
        derivative_cutoff_hz: float = ...,
    ) -> ForceAdaptation:
        """A law for a ``dof``-DOF DMP; ``method`` "change_reference", "direct" or "derived"; keyword
        arguments: the fields of ``config`` (forces N, gains per N).
        """
    def update(
        self,
        dmp: PeriodicDmp,
        ilwr: Ilwr,
        measured: ArrayLike,
        desired: ArrayLike,
        dt: float,
        coupling: Optional[ArrayLike] = None,
    ) -> dict[str, Any]:
        """One control cycle: steps ``dmp`` (``coupling`` (dof,) inside eq. (1)), applies the law to
        ``measured`` and ``desired`` forces (dof,) N, updates the weights via ``ilwr``; returns a
        status dict.
        """
    def run(
        self, dmp: PeriodicDmp, ilwr: Ilwr, measured: ArrayLike, desired: ArrayLike, dt: float
    ) -> tuple[_F64, _F64]:
        """N cycles from recorded forces, GIL released: ``measured`` (N, dof) N, ``desired`` (dof,) or
        (N, dof); returns ``(command, feedback)``, each (N, dof).
        """
    def set_enabled(self, feedback: bool, learning: bool) -> None:
        """Switches the force feedback and the learning on or off."""
    def reset(self) -> None:
        """Forgets the feedback state (the DMP's weights stay)."""
    @property
    def command(self) -> _F64:
        """The position to command per DOF, shape (dof,)."""
    @property
    def feedback(self) -> _F64:
        """The feedback share of the command per DOF, m, shape (dof,)."""
    @property
    def method(self) -> str:
        """The law: "change-reference", "direct" or "derived"."""
    @property
    def dof(self) -> int:
        """Number of DOFs."""
    @property
    def config(self) -> dict[str, Any]:
        """The parameters."""

# ---- perimo-adapt: coaching (section 4) ------------------------------------

@final
class ForceCoaching:
    """Force coaching, eq. (26): ``e_j = k_l F_j`` on the coached DOFs, outside
    a dead band ``deadband_n + friction_coefficient * |F_contact|``."""

    def __new__(
        cls,
        dof: int = 3,
        *,
        selection: list[bool] = ...,
        k_l: float = ...,
        deadband_n: float = ...,
        friction_coefficient: float = ...,
    ) -> ForceCoaching:
        """``dof`` DOFs (positions first); keyword arguments: ``selection``, ``k_l`` (1/N),
        ``deadband_n`` (N), ``friction_coefficient``.
        """
    def error(self, force: ArrayLike) -> _F64:
        """The error e of eq. (26) for the coach's ``force`` (dof,) N, or (N, dof): same shape; 0
        where nothing is coached.
        """
    @property
    def dof(self) -> int:
        """Number of DOFs."""
    @property
    def config(self) -> dict[str, Any]:
        """The parameters."""

@final
class PositionErrorCoaching:
    """Position-error coaching, eq. (32): ``e_j = gain (x_act - x_des)``
    beyond ``deadband_m`` on the coached (compliant) DOFs."""

    def __new__(
        cls,
        dof: int = 3,
        *,
        selection: list[bool] = ...,
        gain: float = ...,
        deadband_m: float = ...,
    ) -> PositionErrorCoaching:
        """``dof`` DOFs; keyword arguments ``selection``, ``gain``, ``deadband_m`` (m)."""
    def error(self, desired: ArrayLike, actual: ArrayLike) -> _F64:
        """The error of eq. (32) from the ``desired`` and ``actual`` positions (m), (dof,) or (N, dof)
        both.
        """
    @property
    def dof(self) -> int:
        """Number of DOFs."""
    @property
    def config(self) -> dict[str, Any]:
        """The parameters."""

@final
class MarkerField:
    """The marker field of eq. (27) (``gain=1``: the equation as printed)."""

    def __new__(
        cls,
        *,
        range: float = ...,
        strength: float = ...,
        offset: float = ...,
        divisor: float = ...,
        min_distance: float = ...,
        gain: float = ...,
    ) -> MarkerField:
        """Keyword arguments: ``range`` (m), ``strength``, ``offset``, ``divisor``, ``min_distance``
        (m), ``gain``; defaults: the paper's constants.
        """
    def error(self, tool: ArrayLike, markers: ArrayLike) -> float:
        """The error of eq. (27) for the tool at ``tool`` (3,) m and the coach's ``markers`` (M, 3) m.
        """
    @property
    def config(self) -> dict[str, Any]:
        """The parameters."""

@final
class GestureKind:
    """The coach's gesture (section 5.4, Fig. 11). ``NONE``: no gesture recognised, no coaching."""

    NONE: ClassVar[GestureKind]
    ONE_FINGER_POINT: ClassVar[GestureKind]
    TWO_FINGER_PULL: ClassVar[GestureKind]
    FIST_PUSH: ClassVar[GestureKind]
    OPEN_HAND: ClassVar[GestureKind]
    def __int__(self) -> int:
        """The gesture's code."""

@final
class Hand:
    """Which hand."""

    LEFT: ClassVar[Hand]
    RIGHT: ClassVar[Hand]
    def __int__(self) -> int:
        """The hand's code."""

@final
class GestureFrame:
    """What the body tracker sees (base frame, m): wrists, elbows, gesture,
    pointed target (default: the left wrist), and the hand making the
    gesture if the recogniser says (else the hand nearer the tool)."""

    def __new__(
        cls,
        left_wrist: ArrayLike,
        left_elbow: ArrayLike,
        right_wrist: ArrayLike,
        right_elbow: ArrayLike,
        kind: Union[GestureKind, str, None] = None,
        target: Optional[ArrayLike] = None,
        hand: Union[Hand, str, None] = None,
    ) -> GestureFrame:
        """Wrists and elbows (3,) each, m, base frame; ``kind`` a GestureKind or its name; ``target``
        (3,) or None; ``hand`` a Hand, "left"/"right" or None.
        """
    @property
    def left_wrist(self) -> _F64:
        """Left wrist x_w,L, m, shape (3,)."""
    @property
    def left_elbow(self) -> _F64:
        """Left elbow x_e,L, m, shape (3,)."""
    @property
    def right_wrist(self) -> _F64:
        """Right wrist x_w,R, m, shape (3,)."""
    @property
    def right_elbow(self) -> _F64:
        """Right elbow x_e,R, m, shape (3,)."""
    @property
    def kind(self) -> GestureKind:
        """The gesture."""
    @property
    def target(self) -> _F64:
        """The pointed target, m, shape (3,) (the left wrist when none was given)."""
    @property
    def hand(self) -> Optional[Hand]:
        """The hand making the gesture, or None if the frame does not say."""

@final
class GestureConfig:
    """Parameters of the gesture coupling, eqs. (28)-(31), (33)-(36)."""

    def __new__(
        cls,
        dof: int = 3,
        *,
        gamma: float = ...,
        eta: float = ...,
        r_m: float = ...,
        beta: float = ...,
        xi_left: float = ...,
        xi_right: float = ...,
        max_coupling: float = ...,
        slow_down_factor: float = ...,
        goal_selection: list[bool] = ...,
    ) -> GestureConfig:
        """Parameters for a ``dof``-DOF DMP (>= 3, positions first); keyword arguments as ``config``
        (``eta`` 1/m, ``r_m`` and ``xi_*`` m). ``max_coupling`` is a safety limit on ``||C_y||``
        (default 10 = ``gamma``); the normalised field stays below ``gamma s(0) < gamma``, so the
        default never binds.
        """
    @property
    def dof(self) -> int:
        """Number of DOFs of the DMP."""
    @property
    def config(self) -> dict[str, Any]:
        """The parameters."""

@final
class GestureCoupling:
    """The coupling term of eqs. (29)-(31) and how it was found."""

    @property
    def c_y(self) -> _F64:
        """C_y of eq. (29), normalised (see ``gesture_coupling``), shape (3,)."""
    @property
    def hand(self) -> Hand:
        """The active hand."""
    @property
    def pull(self) -> bool:
        """True for a pull (towards the hand), False for a push."""
    @property
    def distance(self) -> float:
        """Distance from the tool to the field centre ||o − x||, m."""
    @property
    def angle(self) -> float:
        """The angle φ of eq. (30), rad."""

def gesture_coupling(
    config: GestureConfig, frame: GestureFrame, x: ArrayLike, xdot: ArrayLike
) -> Optional[GestureCoupling]:
    """The coupling of eqs. (29)-(31), (33)-(36) for the tool at ``x`` (3,) m moving at ``xdot`` (3,)
    m/s: ``gamma s(||o - x||) exp(-beta phi) / exp(max(0, -beta pi)) d``, the printed field divided
    by the angle term's largest value over phi in [0, pi] (e^10 for beta = -10/pi), so every ratio
    of (29)-(31) is kept and ``||C_y|| <= gamma s(0) < gamma``. None without a recognised gesture
    (``NONE``), for gestures that are no field, and when the active forearm has no direction.
    """

@final
class JointSpaceMap:
    """Eq. (37): ``C_q = J^+(q) C_y`` with a damped pseudo-inverse."""

    def __new__(cls, kinematics: Kinematics, damping: float = 0.0) -> JointSpaceMap:
        """Eq. (37) for the chain of ``kinematics``, with the pseudo-inverse's ``damping`` (m)."""
    def map(self, q: ArrayLike, c_y: ArrayLike) -> _F64:
        """C_q (dof,) at joint angles ``q`` (dof,) rad for a Cartesian coupling ``c_y`` (3,)."""
    @property
    def dof(self) -> int:
        """Number of joints."""
    @property
    def damping(self) -> float:
        """Damping of the pseudo-inverse, m."""

def apply_coaching(dmp: PeriodicDmp, ilwr: Ilwr, errors: ArrayLike) -> None:
    """Feeds a coaching error per DOF (``errors`` (dof,), eq. (25)) to ``dmp``'s weights through
    ``ilwr``, eqs. (13)-(14); DOFs with error 0 are left alone.
    """
def run_fig2(
    method: Optional[str] = None,
    periods: int = 30,
    frequency_hz: float = 0.5,
    rate_hz: float = 500.0,
    saw_amplitude: float = 0.02,
    k_env: float = 2000.0,
    force: float = 6.0,
    n_kernels: int = 50,
    force_noise_std: float = 0.0,
    seed: int = 1,
) -> dict[str, Any]:
    """The paper's 1-DOF experiment of section 5.1 (Fig. 2) for one ``method`` (None: no adaptation);
    frequencies in Hz, forces in N; returns a dict of arrays per period.
    """

# ---- perimo-adapt: kinematics ---------------------------------------------

@final
class Kinematics:
    """Serial-chain kinematics from a URDF: FK, Jacobian, J† (eq. 37), IK."""

    def __new__(
        cls, urdf_path: _Path, base_link: str = "base_link", tip_link: str = "tool_tip"
    ) -> Kinematics:
        """The chain ``base_link`` → ``tip_link`` of a URDF file."""
    @staticmethod
    def from_urdf_string(xml: str, base_link: str, tip_link: str) -> Kinematics:
        """The chain ``base_link`` → ``tip_link`` of URDF text."""
    def forward_kinematics(self, q: ArrayLike) -> _F64:
        """Pose of the tip link at joint angles ``q`` (dof,) rad: a 4x4 homogeneous transform, m.
        """
    def forward_kinematics_batch(self, qs: ArrayLike) -> _F64:
        """Forward kinematics of ``qs`` (N, dof) rad: (N, 4, 4). GIL released."""
    def jacobian(self, q: ArrayLike) -> _F64:
        """Geometric Jacobian at ``q`` (dof,): (6, dof), rows 0-2 linear (m/rad), 3-5 angular."""
    def damped_pseudo_inverse(self, q: ArrayLike, damping: float = 0.0) -> _F64:
        """J† = Jᵀ (J Jᵀ + damping² I)⁻¹ at ``q``: (dof, 6)."""
    def map_task_to_joint(self, q: ArrayLike, task: ArrayLike, damping: float = 0.0) -> _F64:
        """Eq. (37), J† ``task``: ``task`` (3,) (position rows only) or (6,) (a twist); returns
        (dof,).
        """
    def inverse_kinematics(
        self,
        target: ArrayLike,
        q_init: ArrayLike,
        *,
        max_iterations: int = ...,
        position_tolerance: float = ...,
        orientation_tolerance: float = ...,
        damping: float = ...,
        position_only: bool = ...,
        orientation_weight: float = ...,
    ) -> tuple[_F64, dict[str, Any]]:
        """Damped least squares from ``q_init`` (dof,) rad to ``target`` (4x4); returns ``(q,
        report)``. ``ConvergenceError`` when the budget runs out.
        """
    def within_limits(self, q: ArrayLike) -> bool:
        """Whether every q_i (rad) is within its limits."""
    def clamp_to_limits(self, q: ArrayLike) -> _F64:
        """``q`` (dof,) clamped into the joint limits (a new array)."""
    @property
    def dof(self) -> int:
        """Number of movable joints."""
    @property
    def joint_names(self) -> list[str]:
        """Names of the movable joints, base to tip."""
    @property
    def joint_limits(self) -> _F64:
        """(lower, upper) limits, rad, shape (dof, 2); continuous joints ±inf."""
    @property
    def base_link(self) -> str:
        """The base link (poses are in its frame)."""
    @property
    def tip_link(self) -> str:
        """The tip link."""

# ---- perimo-sim -------------------------------------------------------------

@final
class Surface:
    """A rigid surface in the robot's base frame (z up)."""

    @staticmethod
    def none() -> Surface:
        """No surface (free space)."""
    @staticmethod
    def flat(height: float) -> Surface:
        """A horizontal table whose top is at ``height`` m."""
    @staticmethod
    def tilted(
        height: float,
        angle_x_rad: float = 0.0,
        angle_y_rad: float = 0.0,
        center: tuple[float, float] = ...,
    ) -> Surface:
        """A plane through (``center``, ``height``) m, tilted by ``angle_x_rad`` and ``angle_y_rad``.
        """
    @staticmethod
    def cylinder(
        radius: float,
        top_height: float,
        center: tuple[float, float] = ...,
        axis_yaw_rad: float = 0.0,
    ) -> Surface:
        """A horizontal cylinder of ``radius`` m whose highest line is at ``top_height`` m."""
    @staticmethod
    def sphere(
        radius: float, top_height: float, center: tuple[float, float] = ...
    ) -> Surface:
        """A sphere of ``radius`` m whose top is at (``center``, ``top_height``) m."""
    @staticmethod
    def step(height: float, step_height: float, edge_x: float) -> Surface:
        """A table at ``height`` m for x < ``edge_x``, ``height + step_height`` beyond."""
    @staticmethod
    def moving(height: float, amplitude: float, period_s: float) -> Surface:
        """A flat table at ``height + amplitude sin(2π t / period_s)`` m."""
    def height_at(self, x: float, y: float, t: float = 0.0) -> Optional[float]:
        """Height (m) of the surface at (x, y) m at time t s, or None where there is none."""
    def normal_at(self, x: float, y: float, t: float = 0.0) -> Optional[_F64]:
        """Outward unit normal (3,) at (x, y) m, time t s, or None."""
    def to_dict(self) -> Any:
        """The surface as a dict (the configuration's form)."""
    def __eq__(self, other: object, /) -> bool:
        """The same surface."""
    def __ne__(self, other: object, /) -> bool:
        """Not ``==``."""

@final
class RobotState:
    """What the robot reports after a step."""

    @property
    def time(self) -> float:
        """Simulation time, s."""
    @property
    def q(self) -> _F64:
        """Joint angles, rad, shape (7,)."""
    @property
    def qd(self) -> _F64:
        """Joint velocities, rad/s, shape (7,)."""
    @property
    def tool_position(self) -> _F64:
        """Tool tip position, m, base frame, shape (3,)."""
    @property
    def tool_orientation(self) -> _F64:
        """Tool tip orientation, a unit quaternion (x, y, z, w), shape (4,): the order of ROS,
        Foxglove, scipy and ``read_log``."""
    @property
    def tool_velocity(self) -> _F64:
        """Tool tip twist, shape (6,): linear m/s, then angular rad/s."""
    @property
    def wrench_base(self) -> _F64:
        """Measured wrench on the tool, base axes, shape (6,): force N, torque N m."""
    @property
    def wrench_sensor(self) -> _F64:
        """The measured wrench in the force sensor's axes, shape (6,)."""
    @property
    def wrench_true_base(self) -> _F64:
        """The noise-free wrench in base axes, shape (6,)."""
    @property
    def sponge_compression_m(self) -> float:
        """Sponge compression, m."""
    @property
    def in_contact(self) -> bool:
        """Whether the sponge touches the surface."""
    def to_dict(self) -> dict[str, Any]:
        """The state as a dict of floats, lists and bools."""

@final
class World:
    """The simulated robot and its environment (rapier3d)."""

    def __new__(
        cls,
        robot: str = "kuka-lwr4",
        surface: Optional[Surface] = None,
        rate_hz: float = 500.0,
        *,
        control: Union[str, dict[str, Any], None] = None,
        substeps: int = 1,
        solver_iterations: int = 1,
        initial_q: Optional[ArrayLike] = None,
        urdf_path: Optional[_Path] = None,
        sponge: Optional[dict[str, Any]] = None,
        sensor: Optional[dict[str, Any]] = None,
        seed: int = 0,
        base_link: Optional[str] = None,
        flange_link: Optional[str] = None,
        tool_mount: Optional[ArrayLike] = None,
        package_dirs: Sequence[_Path] = ...,
    ) -> World:
        """A simulated ``robot`` on ``surface``, controlled at ``rate_hz`` Hz; keyword arguments: the
        configuration's fields. ``urdf_path`` with ``base_link`` and ``flange_link``: any serial
        arm from its URDF, the sensor and sponge mounted at the flange (``tool_mount`` = x y z
        roll pitch yaw from it; ``package_dirs`` resolve ``package://`` meshes), placed over the
        table by inverse kinematics (``surface`` defaults to a flat table at its wiping centre);
        ``urdf_path`` alone: a file with the presets' link names, placed as ``robot``.
        """
    @staticmethod
    def from_config(config: dict[str, Any]) -> World:
        """A world from a full configuration dict (the form ``config`` returns)."""
    def step_joint_position(self, q: ArrayLike) -> None:
        """One control period (1 / rate_hz s) with joint position targets ``q`` (7,) rad."""
    def step_impedance(
        self,
        position: ArrayLike,
        orientation: ArrayLike,
        stiffness: Optional[ArrayLike] = None,
        damping_ratio: float = 0.7,
        feedforward_wrench: Optional[ArrayLike] = None,
    ) -> None:
        """One control period with a Cartesian impedance target: ``position`` (3,) m, ``orientation``
        (4,) unit quaternion (x, y, z, w), ``stiffness`` (6,) N/m and N m/rad, ``feedforward_wrench`` (6,) N, N
        m.
        """
    def run_joint_position(self, steps: int, q: ArrayLike) -> dict[str, NDArray[Any]]:
        """``steps`` control periods with joint targets ``q`` (7,) held or (steps, 7), GIL released; a
        dict of arrays, one row per step.
        """
    def run_impedance(
        self,
        steps: int,
        position: ArrayLike,
        orientation: ArrayLike,
        stiffness: Optional[ArrayLike] = None,
        damping_ratio: float = 0.7,
        feedforward_wrench: Optional[ArrayLike] = None,
    ) -> dict[str, NDArray[Any]]:
        """``steps`` control periods under impedance targets (each one row held or one row per step),
        GIL released; a dict of arrays.
        """
    def set_configuration(self, q: ArrayLike) -> None:
        """Teleports the arm to joint angles ``q`` (7,) rad, at rest."""
    def set_surface(self, surface: Surface) -> None:
        """Replaces the surface."""
    def set_external_force(self, force: ArrayLike) -> None:
        """A push on the tool, (3,) N, base frame, from the next step on."""
    def reset(self) -> None:
        """Rebuilds the world at t = 0 (keeping the current surface)."""
    def simulated_tool_tip_pose(self) -> _F64:
        """Pose of the tool tip as the physics places it, 4x4, m."""
    @property
    def state(self) -> RobotState:
        """The robot's state after the last step."""
    @property
    def time(self) -> float:
        """Simulation time, s."""
    @property
    def dt(self) -> float:
        """Control period, s."""
    @property
    def rate_hz(self) -> float:
        """Control rate, Hz."""
    @property
    def robot(self) -> str:
        """The robot's name."""
    @property
    def surface(self) -> Surface:
        """The current surface."""
    @property
    def home_configuration(self) -> _F64:
        """The robot's home configuration, rad, shape (7,)."""
    @property
    def joint_limits(self) -> _F64:
        """Joint limits [lower, upper], rad, shape (7, 2)."""
    @property
    def urdf_path(self) -> str:
        """The URDF file in use."""
    @property
    def config(self) -> dict[str, Any]:
        """The full configuration, as a dict (``World.from_config`` takes it)."""

def robot_urdf_path(robot: str) -> str:
    """Path of a readable URDF file of ``robot``, e.g. for ``Kinematics``."""

@final
class Demonstrator:
    """A person demonstrating a periodic wiping motion, seen by motion capture."""

    def __new__(
        cls,
        pattern: str = "left_right",
        center: tuple[float, float, float] = ...,
        amplitude: tuple[float, float] = ...,
        frequency_hz: float = 1.0,
        *,
        frequency_drift: float = 0.03,
        drift_period_s: float = 20.0,
        noise_std_m: float = 0.001,
        sample_rate_hz: float = 120.0,
        seed: int = 0,
    ) -> Demonstrator:
        """A person wiping in ``pattern`` around ``center`` (m) with ``amplitude`` (m) at
        ``frequency_hz`` Hz, seen by motion capture at ``sample_rate_hz`` Hz.
        """
    def record(self, duration_s: float) -> tuple[_F64, _F64, _F64]:
        """Records ``duration_s`` s from t = 0: ``(times (N,) s, positions (N, 3) m, frequencies_hz
        (N,))``.
        """
    def sample(self, t: float) -> _F64:
        """One noisy measurement at time t s: (3,) m."""
    def true_position(self, t: float) -> _F64:
        """Noise-free position at time t s: (3,) m."""
    def true_phase(self, t: float) -> float:
        """True phase at time t s, rad, unwrapped."""
    def true_frequency_hz(self, t: float) -> float:
        """True frequency at time t s, Hz."""

@final
class PushCoach:
    """A person pushing on the tool at chosen parts of the period (section 5.3)."""

    def __new__(
        cls, pulses: list[dict[str, Any]], first_period: int = 0, last_period: int = ...
    ) -> PushCoach:
        """``pulses``: dicts (direction (3,), magnitude_n N, phase_start, phase_end as fractions of
        the period), active in periods first_period <= k < last_period.
        """
    def force_at(self, t: float, phase: float) -> _F64:
        """The push force (3,) N at time t s and unwrapped phase (rad)."""
    def force_at_batch(self, t: ArrayLike, phase: ArrayLike) -> _F64:
        """Forces for times ``t`` and phases ``phase`` (N,) each: (N, 3) N."""
    @property
    def pulses(self) -> list[dict[str, Any]]:
        """The pulses, as dicts."""

@final
class GestureCoach:
    """A scripted visual coach (sections 5.3-5.4)."""

    def __new__(cls, segments: list[dict[str, Any]], move_s: float = 0.0) -> GestureCoach:
        """``segments``: dicts with start_s, end_s (s), hand ("left"/"right"),
        gesture ("none", "one-finger-point", "two-finger-pull", "fist-push",
        "open-hand"), wrist, elbow, target (3,) m or None. ``move_s``: how
        long a hand takes to reach each pose from where it was, and to return
        to rest after its last segment (showing no gesture), s.
        """
    @property
    def move_s(self) -> float:
        """How long a hand takes to reach a pose and to return to rest, s."""
    def sample(self, t: float) -> dict[str, Any]:
        """The tracker frame at time t s, as a dict: left_wrist, left_elbow,
        right_wrist, right_elbow, kind, target (m), hand (or None)."""
    @property
    def segments(self) -> list[dict[str, Any]]:
        """The script, as dicts."""

# ---- the controller: the perimo wipe scenario and its log ----------------------

PHASE_NAMES: tuple[str, ...]

@final
class WipeResult:
    """A run of ``run_wipe``: metrics (as metrics.json), skill, per-step traces."""

    @property
    def metrics(self) -> dict[str, Any]:
        """The metrics: a dict equal to the run's metrics.json."""
    @property
    def skill(self) -> Skill:
        """The skill at the end of the run (a copy)."""
    @property
    def time(self) -> _F64:
        """Time of each control step, s, shape (N,)."""
    @property
    def force(self) -> _F64:
        """Measured contact force along z at each step, N, shape (N,)."""
    @property
    def desired_force(self) -> _F64:
        """Desired force at each step, N, shape (N,)."""
    @property
    def position(self) -> _F64:
        """Tool position at each step, m, base frame, shape (N, 3)."""
    @property
    def phase(self) -> NDArray[np.uint8]:
        """Controller phase code at each step, uint8, (N,); names ``PHASE_NAMES[code]``."""
    @property
    def phi(self) -> _F64:
        """Phase φ of the oscillator/DMP at each step, rad, shape (N,)."""
    @property
    def frequency_hz(self) -> _F64:
        """DMP frequency at each step, Hz, shape (N,)."""
    @property
    def out_dir(self) -> Optional[str]:
        """The output directory (run.mcap, metrics.json, skill.json), or None."""
    def __len__(self) -> int:
        """Number of control steps N."""

def run_wipe(
    robot: str = "kuka-lwr4",
    surface: str = "tilted:10",
    method: str = "change-reference",
    force: float = 6.0,
    periods: int = 15,
    coach: str = "force",
    rate: float = 500.0,
    seed: int = 1,
    out_dir: Optional[_Path] = None,
    skill: Union[Skill, _Path, None] = None,
    allow_foreign_skill: bool = False,
    overwrite: bool = False,
    force_modulation: float = 0.0,
    wall_clock: bool = False,
    restore_after_coaching: bool = False,
    base_link: Optional[str] = None,
    flange_link: Optional[str] = None,
    tool_mount: Optional[Sequence[float]] = None,
    package_dirs: Sequence[_Path] = ...,
    control: Optional[str] = None,
) -> WipeResult:
    """Runs the ``perimo wipe`` scenario with the CLI's defaults (``force`` N, ``rate`` Hz), GIL
    released; returns a ``WipeResult``. ``robot`` is a preset's name, or the path of a URDF file
    with ``base_link`` and ``flange_link`` (the sensor and sponge are mounted at the flange,
    ``tool_mount`` = x y z roll pitch yaw from it; ``package_dirs`` resolve ``package://``
    meshes, ``control`` = "torque-impedance" (default) or "joint-position"); such an arm is
    placed over the surface by inverse kinematics. ``skill`` must have been learned on this arm to the end,
    unless ``allow_foreign_skill``. ``out_dir`` holding an earlier run is refused unless
    ``overwrite`` (``--overwrite``). ``force_modulation`` M makes the reference force
    ``force (1 + M sin φ)`` (Fig. 7, ``--force-modulation``), 0 <= M < 1. ``wall_clock`` stamps
    run.mcap with UNIX time instead of the simulated time (``--wall-clock``).
    ``restore_after_coaching`` switches the motion back to the original pattern after the
    coaching (Fig. 10, ``--restore-after-coaching``): ``metrics["coaching"]`` then has
    ``coached_distance_m``, ``restored_at_s`` and ``restored_distance_m``. A file that cannot
    be written gives a RuntimeWarning.
    """
def read_log(path: _Path) -> dict[str, dict[str, NDArray[Any]]]:
    """Reads a run's MCAP log (or its directory): ``{topic: {field: array}}``, ``log_time`` in s;
    integer fields (counts, indices) as int64, other numbers as float64; ``/joint_states``' joints
    as ``joints.name``, ``joints.position``, ``joints.velocity`` (one column per joint).
    """
def robot_names() -> list[str]:
    """The robot names ``run_wipe`` accepts."""
def sweep_points(grid: Union[dict[str, Any], _Path]) -> list[dict[str, Any]]:
    """The scenarios of a grid, a dict or a TOML grid file's path (``run_wipe``'s ``robot``, ``surface``, ``method``, ``force``,
    ``seed``: each one value or a list; ``periods``, ``coach``, ``rate``, the URDF options), in
    grid order (the robot outermost, the seed innermost), each a plain dict; a bad value raises
    InvalidParameterError naming the key and the value."""
def _run_sweep_point(point: dict[str, Any]) -> dict[str, Any]:
    """Runs one scenario of ``sweep_points``, GIL released; returns its row (every column of
    ``sweep_columns()``; a failed scenario is a row with ``status`` "error" and its ``error``)."""
def sweep_columns() -> list[tuple[str, str, bool]]:
    """The table's columns: (name, kind "int" / "float" / "str", timing: measures the machine)."""
def _sweep_failed_row(point: dict[str, Any], error: str) -> dict[str, Any]:
    """The row of a scenario that could not be run."""
def _sweep_progress(done: int, total: int, row: dict[str, Any]) -> str:
    """The progress line of a finished row, as ``perimo sweep`` prints it."""
@final
class _SweepOut:
    """A sweep's output directory, held from before the first scenario until ``close()``."""

    def __new__(cls, path: _Path, overwrite: bool) -> _SweepOut: ...
    def write_csv(self, rows: list[dict[str, Any]]) -> str:
        """Writes ``rows`` as ``sweep.csv``; returns its path."""
    def close(self) -> None:
        """Releases the directory."""
