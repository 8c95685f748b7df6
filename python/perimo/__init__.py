"""perimo: learning, adaptation and coaching of periodic motion primitives.

Python bindings of the Rust crates of perimo, which implements Gams, Petrič,
Do, Nemec, Morimoto, Asfour and Ude, *Adaptation and coaching of periodic
motion primitives through physical and visual interaction* (RAS 2016):

- ``RhythmicDmp``: a periodic DMP with the calls of pydmps and
  movement_primitives (``imitate(T, Y)``, ``rollout(T)``, ``open_loop()``
  returning ``(T, Y, Yd, Ydd)`` from phase 0; ``imitate_path``,
  ``rollout_tracks``); see docs/from-pydmps-and-movement-primitives.md;
- ``AdaptiveOscillator`` (eqs. 6-11), ``PeriodicDmp`` (eqs. 1-5), ``Ilwr``
  (eqs. 12-15), ``Learner`` / ``learn_offline`` and ``Skill`` (save/load,
  pickling, ``to_dict``/``from_dict``);
- ``ForceAdaptation``: the three force adaptation laws of Table 1, and
  ``run_fig2``, the paper's comparison of them (section 5.1, Fig. 2);
- the coaching laws of section 4: ``ForceCoaching`` (eq. 26),
  ``MarkerField`` (27), ``PositionErrorCoaching`` (32), ``gesture_coupling``
  with ``GestureConfig``/``GestureFrame``/``GestureKind``/``Hand`` (28-36),
  ``JointSpaceMap`` (37), ``apply_coaching`` (25);
- ``Kinematics``: a serial chain from a URDF file (FK, Jacobian, J†, IK);
- the simulator: ``World`` (robot, surface, rate), ``Surface``,
  ``RobotState``, ``Demonstrator``, ``PushCoach``, ``GestureCoach``;
- the controller: ``run_wipe`` runs the ``perimo wipe`` scenario (GIL
  released) and returns a ``WipeResult``; ``read_log`` reads its MCAP log
  into numpy arrays; ``python -m perimo.report`` plots a run
  (``pip install perimo[plot]``);
- sweeps: ``sweep`` runs a grid of scenarios (robots x surfaces x methods x
  forces x seeds) on every core or any ``concurrent.futures.Executor`` (dask,
  Ray) and returns one table; ``sweep_points`` expands a grid,
  ``run_sweep_point`` runs one of its scenarios, ``sweep_columns`` names
  the table's columns.

Arrays go in and out as numpy float64 (any memory layout goes in). Every
error is a ``PerimoError``, wrong-typed arguments included. Frequencies are
named with their unit: ``*_hz`` or ``*_rad_s``.
``perimo._msgs`` (ctypes mirrors of the iceoryx2 messages) is imported only
when asked for.
"""

from perimo._core import (
    PHASE_NAMES,
    SKILL_FORMAT,
    SKILL_VERSION,
    AdaptiveOscillator,
    ConvergenceError,
    Demonstrator,
    FileError,
    ForceAdaptation,
    ForceCoaching,
    GestureCoach,
    GestureConfig,
    GestureCoupling,
    GestureFrame,
    GestureKind,
    Hand,
    Ilwr,
    InternalError,
    InvalidParameterError,
    JointSpaceMap,
    Kinematics,
    LearnReport,
    Learner,
    MarkerField,
    PerimoError,
    PeriodicDmp,
    PositionErrorCoaching,
    PushCoach,
    RobotState,
    ShapeError,
    SimulationError,
    Skill,
    Surface,
    TransportError,
    WipeResult,
    World,
    __version__,
    apply_coaching,
    gesture_coupling,
    learn_offline,
    read_demonstration_csv,
    read_log,
    robot_names,
    robot_urdf_path,
    run_fig2,
    run_wipe,
    sweep_columns,
    sweep_points,
)
from perimo._sweep import run_sweep_point, sweep
from perimo.rhythmic import RhythmicDmp

__all__ = [
    "PHASE_NAMES",
    "SKILL_FORMAT",
    "SKILL_VERSION",
    "AdaptiveOscillator",
    "ConvergenceError",
    "Demonstrator",
    "FileError",
    "ForceAdaptation",
    "ForceCoaching",
    "GestureCoach",
    "GestureConfig",
    "GestureCoupling",
    "GestureFrame",
    "GestureKind",
    "Hand",
    "Ilwr",
    "InternalError",
    "InvalidParameterError",
    "JointSpaceMap",
    "Kinematics",
    "LearnReport",
    "Learner",
    "MarkerField",
    "PerimoError",
    "PeriodicDmp",
    "PositionErrorCoaching",
    "PushCoach",
    "RhythmicDmp",
    "RobotState",
    "ShapeError",
    "SimulationError",
    "Skill",
    "Surface",
    "TransportError",
    "WipeResult",
    "World",
    "__version__",
    "apply_coaching",
    "gesture_coupling",
    "learn_offline",
    "read_demonstration_csv",
    "read_log",
    "robot_names",
    "robot_urdf_path",
    "run_fig2",
    "run_sweep_point",
    "run_wipe",
    "sweep",
    "sweep_columns",
    "sweep_points",
]
