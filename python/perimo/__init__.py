"""perimo: learning, adaptation and coaching of periodic motion primitives.

Python bindings of the Rust crates of perimo, which implements Gams, Petrič,
Do, Nemec, Morimoto, Asfour and Ude, *Adaptation and coaching of periodic
motion primitives through physical and visual interaction* (RAS 2016):

- ``AdaptiveOscillator`` (eqs. 6-11), ``PeriodicDmp`` (eqs. 1-5), ``Ilwr``
  (eqs. 12-15), ``Learner`` / ``learn_offline`` and ``Skill`` (save/load,
  pickling, ``to_dict``/``from_dict``);
- ``ForceAdaptation``: the three force adaptation laws of Table 1;
- ``Kinematics``: a serial chain from a URDF file (FK, Jacobian, J†, IK);
- the simulator: ``World`` (robot, surface, rate), ``Surface``,
  ``RobotState``, ``Demonstrator``, ``PushCoach``, ``GestureCoach``.

Arrays go in and out as numpy float64. Every error is a ``PerimoError``.
``perimo._msgs`` (ctypes mirrors of the iceoryx2 messages) is imported only
when asked for.
"""

from perimo._core import (
    SKILL_FORMAT,
    SKILL_VERSION,
    AdaptiveOscillator,
    ConvergenceError,
    Demonstrator,
    FileError,
    ForceAdaptation,
    GestureCoach,
    Ilwr,
    InternalError,
    InvalidParameterError,
    Kinematics,
    LearnReport,
    Learner,
    PerimoError,
    PeriodicDmp,
    PushCoach,
    RobotState,
    ShapeError,
    SimulationError,
    Skill,
    Surface,
    TransportError,
    World,
    __version__,
    learn_offline,
    read_demonstration_csv,
    robot_urdf_path,
)

# ---- CONTROLLER: not bound yet -------------------------------------------
# `run_wipe` and `Controller` (the root package's controller) will be
# re-exported here once crates/pybind binds them; see the marked section
# of crates/pybind/src/lib.rs.
# ---------------------------------------------------------------------------

__all__ = [
    "SKILL_FORMAT",
    "SKILL_VERSION",
    "AdaptiveOscillator",
    "ConvergenceError",
    "Demonstrator",
    "FileError",
    "ForceAdaptation",
    "GestureCoach",
    "Ilwr",
    "InternalError",
    "InvalidParameterError",
    "Kinematics",
    "LearnReport",
    "Learner",
    "PerimoError",
    "PeriodicDmp",
    "PushCoach",
    "RobotState",
    "ShapeError",
    "SimulationError",
    "Skill",
    "Surface",
    "TransportError",
    "World",
    "__version__",
    "learn_offline",
    "read_demonstration_csv",
    "robot_urdf_path",
]
