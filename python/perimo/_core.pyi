"""Type stubs of ``perimo._core``, the Rust extension (crates/pybind).

Kept true by ``python -m mypy.stubtest perimo._core`` in scripts/python-test.
Arrays are returned as new float64 ``numpy`` arrays; array arguments take
anything ``numpy.asarray`` turns into a real float array. Batch calls
(``run*``, ``rollout*``, ``fit``, ``learn``, ``learn_offline``, ``run_wipe``,
``run_fig2``, ``read_log``) release the GIL; another thread touching the same
object meanwhile gets ``RuntimeError``. Sizes, counts and seeds must be
non-negative ints (else ``InvalidParameterError``).
"""

from os import PathLike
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
    attributes below), or the frequency of a demonstration (``run_wipe``)."""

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
        initial_frequency: float = ...,
        min_frequency: float = ...,
        max_frequency: float = ...,
        max_substep: float = ...,
        convergence_tolerance: float = ...,
        convergence_periods: int = ...,
        normalise: bool = ...,
        bootstrap: bool = ...,
    ) -> AdaptiveOscillator: ...
    def step(self, y_demo: float, dt: float) -> None: ...
    def run(self, signal: ArrayLike, dt: float) -> tuple[_F64, _F64, _F64]: ...
    def reset(self) -> None: ...
    @property
    def phase(self) -> float: ...
    @property
    def frequency(self) -> float: ...
    @property
    def frequency_hz(self) -> float: ...
    @property
    def estimate(self) -> float: ...
    @property
    def error(self) -> float: ...
    @property
    def alpha(self) -> _F64: ...
    @property
    def beta(self) -> _F64: ...
    @property
    def periods(self) -> int: ...
    @property
    def converged(self) -> bool: ...
    @property
    def bootstrapping(self) -> bool: ...
    @property
    def config(self) -> dict[str, Any]: ...

@final
class PeriodicDmp:
    """A multi-DOF periodic DMP sharing one phase, eqs. (1)-(5)."""

    def __new__(
        cls,
        dof: int,
        n_kernels: int,
        omega: float,
        *,
        kernel_width: Optional[float] = ...,
        alpha_z: float = ...,
        beta_z: float = ...,
        modulation_time_constant: float = ...,
    ) -> PeriodicDmp: ...
    def step(self, dt: float, coupling: Optional[ArrayLike] = None) -> None: ...
    def rollout(self, dt: float, steps: int) -> _F64: ...
    def rollout_periods(self, periods: int, dt: float) -> _F64: ...
    def limit_cycle(self, samples: int = 100, settle_periods: int = 3) -> _F64: ...
    def forcing_at(self, dof: int, phase: float) -> float: ...
    def set_state(self, y: ArrayLike, z: ArrayLike) -> None: ...
    def set_frequency(self, omega: float, immediate: bool = False) -> None: ...
    def set_goal(self, goal: ArrayLike, immediate: bool = False) -> None: ...
    def set_amplitude(self, amplitude: ArrayLike, immediate: bool = False) -> None: ...
    def to_skill(self) -> Skill: ...
    def copy(self) -> PeriodicDmp: ...
    def __copy__(self) -> PeriodicDmp: ...
    def __deepcopy__(self, _memo: Optional[Any] = None) -> PeriodicDmp: ...
    @property
    def dof(self) -> int: ...
    @property
    def n_kernels(self) -> int: ...
    @property
    def y(self) -> _F64: ...
    @property
    def z(self) -> _F64: ...
    @property
    def velocity(self) -> _F64: ...
    @property
    def acceleration(self) -> _F64: ...
    @property
    def forcing(self) -> _F64: ...
    @property
    def phase(self) -> float: ...
    @phase.setter
    def phase(self, phase: float) -> None: ...
    @property
    def periods(self) -> int: ...
    @property
    def frequency(self) -> float: ...
    @property
    def goal(self) -> _F64: ...
    @property
    def amplitude(self) -> _F64: ...
    @property
    def activations(self) -> _F64: ...
    @property
    def weights(self) -> _F64: ...
    @weights.setter
    def weights(self, w: ArrayLike) -> None: ...
    @property
    def config(self) -> dict[str, Any]: ...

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
    ) -> Ilwr: ...
    @staticmethod
    def for_dmp(
        dmp: PeriodicDmp,
        *,
        forgetting_factor: float = ...,
        initial_p: float = ...,
        p_floor: float = ...,
        p_ceiling: float = ...,
    ) -> Ilwr: ...
    def update_imitation(
        self, dmp: PeriodicDmp, y: ArrayLike, yd: ArrayLike, ydd: ArrayLike
    ) -> None: ...
    def update_imitation_dof(
        self, dmp: PeriodicDmp, dof: int, y: float, yd: float, ydd: float
    ) -> None: ...
    def update_with_error(self, dmp: PeriodicDmp, dof: int, e: float) -> None: ...
    def fit(
        self,
        dmp: PeriodicDmp,
        phase: ArrayLike,
        y: ArrayLike,
        yd: ArrayLike,
        ydd: ArrayLike,
    ) -> None: ...
    @staticmethod
    def forcing_target(dmp: PeriodicDmp, dof: int, y: float, yd: float, ydd: float) -> float: ...
    def reset(self) -> None: ...
    @property
    def p(self) -> _F64: ...
    @property
    def config(self) -> dict[str, Any]: ...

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
    ) -> Learner: ...
    def update(self, y: ArrayLike, dt: float) -> None: ...
    def learn(self, positions: ArrayLike, dt: float) -> None: ...
    def skill(self) -> Skill: ...
    def dmp(self) -> PeriodicDmp: ...
    def estimate(self) -> tuple[_F64, _F64, _F64]: ...
    @property
    def phase(self) -> float: ...
    @property
    def frequency(self) -> float: ...
    @property
    def converged(self) -> bool: ...
    @property
    def converged_at(self) -> Optional[float]: ...
    @property
    def learned_periods(self) -> int: ...
    @property
    def ready(self) -> bool: ...
    @property
    def time(self) -> float: ...
    @property
    def drive_dof(self) -> Optional[int]: ...
    @property
    def config(self) -> dict[str, Any]: ...

@final
class LearnReport:
    """What offline learning found."""

    @property
    def skill(self) -> Skill: ...
    @property
    def frequency_hz(self) -> float: ...
    @property
    def converged_at_s(self) -> float: ...
    @property
    def drive_dof(self) -> int: ...
    @property
    def reconstruction_rms(self) -> _F64: ...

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
) -> LearnReport: ...
def read_demonstration_csv(path: _Path) -> tuple[_F64, _F64, list[str]]: ...

@final
class Skill:
    """A learned skill; saved as versioned JSON, picklable."""

    @staticmethod
    def load(path: _Path) -> Skill: ...
    def save(self, path: _Path) -> None: ...
    def to_json(self) -> str: ...
    @staticmethod
    def from_json(text: str) -> Skill: ...
    def to_dict(self) -> dict[str, Any]: ...
    @staticmethod
    def from_dict(d: dict[str, Any]) -> Skill: ...
    @staticmethod
    def from_dmp(dmp: PeriodicDmp) -> Skill: ...
    def to_dmp(self) -> PeriodicDmp: ...
    def __reduce__(self) -> tuple[Any, tuple[str]]: ...
    def __copy__(self) -> Skill: ...
    def __deepcopy__(self, _memo: Optional[Any] = None) -> Skill: ...
    def __eq__(self, other: object, /) -> bool: ...
    def __ne__(self, other: object, /) -> bool: ...
    @property
    def dof(self) -> int: ...
    @property
    def n_kernels(self) -> int: ...
    @property
    def frequency(self) -> float: ...
    @property
    def goal(self) -> _F64: ...
    @property
    def amplitude(self) -> _F64: ...
    @property
    def weights(self) -> _F64: ...
    @property
    def start_phase(self) -> float: ...
    @property
    def start_y(self) -> _F64: ...
    @property
    def start_z(self) -> _F64: ...
    @property
    def labels(self) -> list[str]: ...
    @labels.setter
    def labels(self, labels: list[str]) -> None: ...
    @property
    def dmp_config(self) -> dict[str, Any]: ...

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
    ) -> ForceAdaptation: ...
    def update(
        self,
        dmp: PeriodicDmp,
        ilwr: Ilwr,
        measured: ArrayLike,
        desired: ArrayLike,
        dt: float,
        coupling: Optional[ArrayLike] = None,
    ) -> dict[str, Any]: ...
    def run(
        self, dmp: PeriodicDmp, ilwr: Ilwr, measured: ArrayLike, desired: ArrayLike, dt: float
    ) -> tuple[_F64, _F64]: ...
    def set_enabled(self, feedback: bool, learning: bool) -> None: ...
    def reset(self) -> None: ...
    @property
    def command(self) -> _F64: ...
    @property
    def feedback(self) -> _F64: ...
    @property
    def method(self) -> str: ...
    @property
    def dof(self) -> int: ...
    @property
    def config(self) -> dict[str, Any]: ...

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
    ) -> ForceCoaching: ...
    def error(self, force: ArrayLike) -> _F64: ...
    @property
    def dof(self) -> int: ...
    @property
    def config(self) -> dict[str, Any]: ...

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
    ) -> PositionErrorCoaching: ...
    def error(self, desired: ArrayLike, actual: ArrayLike) -> _F64: ...
    @property
    def dof(self) -> int: ...
    @property
    def config(self) -> dict[str, Any]: ...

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
    ) -> MarkerField: ...
    def error(self, tool: ArrayLike, markers: ArrayLike) -> float: ...
    @property
    def config(self) -> dict[str, Any]: ...

@final
class GestureKind:
    """The coach's gesture (section 5.4, Fig. 11)."""

    NONE: ClassVar[GestureKind]
    ONE_FINGER_POINT: ClassVar[GestureKind]
    TWO_FINGER_PULL: ClassVar[GestureKind]
    FIST_PUSH: ClassVar[GestureKind]
    OPEN_HAND: ClassVar[GestureKind]
    def __int__(self) -> int: ...

@final
class Hand:
    """Which hand."""

    LEFT: ClassVar[Hand]
    RIGHT: ClassVar[Hand]
    def __int__(self) -> int: ...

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
    ) -> GestureFrame: ...
    @property
    def left_wrist(self) -> _F64: ...
    @property
    def left_elbow(self) -> _F64: ...
    @property
    def right_wrist(self) -> _F64: ...
    @property
    def right_elbow(self) -> _F64: ...
    @property
    def kind(self) -> GestureKind: ...
    @property
    def target(self) -> _F64: ...
    @property
    def hand(self) -> Optional[Hand]: ...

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
    ) -> GestureConfig: ...
    @property
    def dof(self) -> int: ...
    @property
    def config(self) -> dict[str, Any]: ...

@final
class GestureCoupling:
    """The coupling term of eqs. (29)-(31) and how it was found."""

    @property
    def c_y(self) -> _F64: ...
    @property
    def hand(self) -> Hand: ...
    @property
    def pull(self) -> bool: ...
    @property
    def distance(self) -> float: ...
    @property
    def angle(self) -> float: ...

def gesture_coupling(
    config: GestureConfig, frame: GestureFrame, x: ArrayLike, xdot: ArrayLike
) -> Optional[GestureCoupling]: ...

@final
class JointSpaceMap:
    """Eq. (37): ``C_q = J^+(q) C_y`` with a damped pseudo-inverse."""

    def __new__(cls, kinematics: Kinematics, damping: float = 0.0) -> JointSpaceMap: ...
    def map(self, q: ArrayLike, c_y: ArrayLike) -> _F64: ...
    @property
    def dof(self) -> int: ...
    @property
    def damping(self) -> float: ...

def apply_coaching(dmp: PeriodicDmp, ilwr: Ilwr, errors: ArrayLike) -> None: ...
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
) -> dict[str, Any]: ...

# ---- perimo-adapt: kinematics ---------------------------------------------

@final
class Kinematics:
    """Serial-chain kinematics from a URDF: FK, Jacobian, J† (eq. 37), IK."""

    def __new__(
        cls, urdf_path: _Path, base_link: str = "base_link", tip_link: str = "tool_tip"
    ) -> Kinematics: ...
    @staticmethod
    def from_urdf_string(xml: str, base_link: str, tip_link: str) -> Kinematics: ...
    def forward_kinematics(self, q: ArrayLike) -> _F64: ...
    def forward_kinematics_batch(self, qs: ArrayLike) -> _F64: ...
    def jacobian(self, q: ArrayLike) -> _F64: ...
    def damped_pseudo_inverse(self, q: ArrayLike, damping: float = 0.0) -> _F64: ...
    def map_task_to_joint(self, q: ArrayLike, task: ArrayLike, damping: float = 0.0) -> _F64: ...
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
    ) -> tuple[_F64, dict[str, Any]]: ...
    def within_limits(self, q: ArrayLike) -> bool: ...
    def clamp_to_limits(self, q: ArrayLike) -> _F64: ...
    @property
    def dof(self) -> int: ...
    @property
    def joint_names(self) -> list[str]: ...
    @property
    def joint_limits(self) -> _F64: ...
    @property
    def base_link(self) -> str: ...
    @property
    def tip_link(self) -> str: ...

# ---- perimo-sim -------------------------------------------------------------

@final
class Surface:
    """A rigid surface in the robot's base frame (z up)."""

    @staticmethod
    def none() -> Surface: ...
    @staticmethod
    def flat(height: float) -> Surface: ...
    @staticmethod
    def tilted(
        height: float,
        angle_x_rad: float = 0.0,
        angle_y_rad: float = 0.0,
        center: tuple[float, float] = ...,
    ) -> Surface: ...
    @staticmethod
    def cylinder(
        radius: float,
        top_height: float,
        center: tuple[float, float] = ...,
        axis_yaw_rad: float = 0.0,
    ) -> Surface: ...
    @staticmethod
    def sphere(
        radius: float, top_height: float, center: tuple[float, float] = ...
    ) -> Surface: ...
    @staticmethod
    def step(height: float, step_height: float, edge_x: float) -> Surface: ...
    @staticmethod
    def moving(height: float, amplitude: float, period_s: float) -> Surface: ...
    def height_at(self, x: float, y: float, t: float = 0.0) -> Optional[float]: ...
    def normal_at(self, x: float, y: float, t: float = 0.0) -> Optional[_F64]: ...
    def to_dict(self) -> Any: ...
    def __eq__(self, other: object, /) -> bool: ...
    def __ne__(self, other: object, /) -> bool: ...

@final
class RobotState:
    """What the robot reports after a step."""

    @property
    def time(self) -> float: ...
    @property
    def q(self) -> _F64: ...
    @property
    def qd(self) -> _F64: ...
    @property
    def tool_position(self) -> _F64: ...
    @property
    def tool_orientation(self) -> _F64: ...
    @property
    def tool_velocity(self) -> _F64: ...
    @property
    def wrench_base(self) -> _F64: ...
    @property
    def wrench_sensor(self) -> _F64: ...
    @property
    def wrench_true_base(self) -> _F64: ...
    @property
    def sponge_compression_m(self) -> float: ...
    @property
    def in_contact(self) -> bool: ...
    def to_dict(self) -> dict[str, Any]: ...

@final
class World:
    """The simulated robot and its environment (rapier3d)."""

    def __new__(
        cls,
        robot: str = "kuka_lwr4",
        surface: Optional[Surface] = None,
        rate_hz: float = 500.0,
        *,
        control: Union[str, dict[str, Any], None] = None,
        substeps: int = 1,
        solver_iterations: int = 2,
        initial_q: Optional[ArrayLike] = None,
        urdf_path: Optional[_Path] = None,
        sponge: Optional[dict[str, Any]] = None,
        sensor: Optional[dict[str, Any]] = None,
        seed: int = 0,
    ) -> World: ...
    @staticmethod
    def from_config(config: dict[str, Any]) -> World: ...
    def step_joint_position(self, q: ArrayLike) -> None: ...
    def step_impedance(
        self,
        position: ArrayLike,
        orientation: ArrayLike,
        stiffness: Optional[ArrayLike] = None,
        damping_ratio: float = 0.7,
        feedforward_wrench: Optional[ArrayLike] = None,
    ) -> None: ...
    def run_joint_position(self, steps: int, q: ArrayLike) -> dict[str, NDArray[Any]]: ...
    def run_impedance(
        self,
        steps: int,
        position: ArrayLike,
        orientation: ArrayLike,
        stiffness: Optional[ArrayLike] = None,
        damping_ratio: float = 0.7,
        feedforward_wrench: Optional[ArrayLike] = None,
    ) -> dict[str, NDArray[Any]]: ...
    def set_configuration(self, q: ArrayLike) -> None: ...
    def set_surface(self, surface: Surface) -> None: ...
    def set_external_force(self, force: ArrayLike) -> None: ...
    def reset(self) -> None: ...
    def simulated_tool_tip_pose(self) -> _F64: ...
    @property
    def state(self) -> RobotState: ...
    @property
    def time(self) -> float: ...
    @property
    def dt(self) -> float: ...
    @property
    def rate_hz(self) -> float: ...
    @property
    def robot(self) -> str: ...
    @property
    def surface(self) -> Surface: ...
    @property
    def home_configuration(self) -> _F64: ...
    @property
    def joint_limits(self) -> _F64: ...
    @property
    def urdf_path(self) -> str: ...
    @property
    def config(self) -> dict[str, Any]: ...

def robot_urdf_path(robot: str) -> str: ...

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
    ) -> Demonstrator: ...
    def record(self, duration_s: float) -> tuple[_F64, _F64, _F64]: ...
    def sample(self, t: float) -> _F64: ...
    def true_position(self, t: float) -> _F64: ...
    def true_phase(self, t: float) -> float: ...
    def true_frequency_hz(self, t: float) -> float: ...

@final
class PushCoach:
    """A person pushing on the tool at chosen parts of the period (section 5.3)."""

    def __new__(
        cls, pulses: list[dict[str, Any]], first_period: int = 0, last_period: int = ...
    ) -> PushCoach: ...
    def force_at(self, t: float, phase: float) -> _F64: ...
    def force_at_batch(self, t: ArrayLike, phase: ArrayLike) -> _F64: ...
    @property
    def pulses(self) -> list[dict[str, Any]]: ...

@final
class GestureCoach:
    """A scripted visual coach (sections 5.3-5.4)."""

    def __new__(cls, segments: list[dict[str, Any]]) -> GestureCoach: ...
    def sample(self, t: float) -> dict[str, Any]: ...
    @property
    def segments(self) -> list[dict[str, Any]]: ...

# ---- the controller: the perimo wipe scenario and its log ----------------------

PHASE_NAMES: tuple[str, ...]

@final
class WipeResult:
    """A run of ``run_wipe``: metrics (as metrics.json), skill, per-step traces."""

    @property
    def metrics(self) -> dict[str, Any]: ...
    @property
    def skill(self) -> Skill: ...
    @property
    def time(self) -> _F64: ...
    @property
    def force(self) -> _F64: ...
    @property
    def desired_force(self) -> _F64: ...
    @property
    def position(self) -> _F64: ...
    @property
    def phase(self) -> NDArray[np.uint8]: ...
    @property
    def phi(self) -> _F64: ...
    @property
    def frequency_hz(self) -> _F64: ...
    @property
    def out_dir(self) -> Optional[str]: ...
    def __len__(self) -> int: ...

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
) -> WipeResult: ...
def read_log(path: _Path) -> dict[str, dict[str, NDArray[Any]]]: ...
def robot_names() -> list[str]: ...
