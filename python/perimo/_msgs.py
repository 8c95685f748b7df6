"""ctypes mirrors of perimo's iceoryx2 message structs (``crates/ipc/src/msg/``).

Each class has the same fields, in the same order, with the same sizes and
offsets as the Rust ``#[repr(C)]`` struct; ``tests/python_ctypes_layout.rs``
checks this against the layout table Rust prints. iceoryx2 connects a Python
port to a Rust port only if payload type name, size and alignment agree: the
type name comes from the ``type_name()`` static method (``perimo::<Class>``,
the string of the Rust ``#[type_name(...)]`` attribute).

Conventions (see ``crates/ipc/src/msg/``): ``version`` must be ``MSG_VERSION``;
``timestamp_ns`` is CLOCK_MONOTONIC in ns, i.e. ``time.monotonic_ns()`` on
Linux; ``reserved*`` fields stay 0 (ctypes zero-initialises); positions in m,
base frame; quaternions ``[x, y, z, w]``.

Publishing a gesture with the PyPI ``iceoryx2`` 0.10 package::

    import time, iceoryx2 as iox2
    from perimo._msgs import GestureMsg, GestureKind, Hand, service_name

    node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
    service = (node.service_builder(iox2.ServiceName.new(service_name(GestureMsg)))
               .publish_subscribe(GestureMsg).open_or_create())
    publisher = service.publisher_builder().create()
    msg = GestureMsg.new(gesture=GestureKind.TWO_FINGER_PULL, hand=Hand.RIGHT,
                         target=(0.6, 0.0, 0.3))
    publisher.send_copy(msg)

Start the perimo daemon first (it creates the services with its buffer
sizes); a Python side that creates a service with iceoryx2's defaults makes
the daemon's ``open_or_create`` fail if the daemon asks for larger limits.
"""

import ctypes
import enum
import time

MSG_VERSION = 1
MAX_MARKERS = 8
MAX_JOINTS = 7
DEFAULT_PREFIX = "perimo"

_f64 = ctypes.c_double
_u32 = ctypes.c_uint32
_u64 = ctypes.c_uint64
_V3 = _f64 * 3
_V4 = _f64 * 4
_V6 = _f64 * 6
_V7 = _f64 * MAX_JOINTS


class GestureKind(enum.IntEnum):
    """``GestureMsg.gesture``."""

    NONE = 0
    ONE_FINGER_POINT = 1
    TWO_FINGER_PULL = 2
    FIST_PUSH = 3
    OPEN_HAND = 4


class Hand(enum.IntEnum):
    """``GestureMsg.hand``."""

    LEFT = 0
    RIGHT = 1


class ControllerPhase(enum.IntEnum):
    """``StateMsg.phase``."""

    IDLE = 0
    DEMONSTRATE = 1
    REPRODUCE = 2
    SEEK_CONTACT = 3
    ADAPT = 4
    COACH = 5
    HOLD = 6


class CommandMode(enum.IntEnum):
    """``RobotCommandMsg.mode``."""

    JOINT_POSITION = 0
    CARTESIAN_IMPEDANCE = 1


class _Msg(ctypes.Structure):
    SERVICE = ""

    @classmethod
    def type_name(cls) -> str:
        """The iceoryx2 type name, equal to the Rust ``#[type_name]``."""
        return "perimo::" + cls.__name__

    @classmethod
    def new(cls, **fields):
        """A message like the Rust ``Default`` (``version`` set, identity
        quaternions, ``dof`` = 7), stamped now (``time.monotonic_ns()``)
        unless ``timestamp_ns`` is given, with the given fields."""
        msg = cls()
        msg.version = MSG_VERSION
        msg.timestamp_ns = fields.pop("timestamp_ns", time.monotonic_ns())
        if hasattr(msg, "dof"):
            msg.dof = MAX_JOINTS
        for name, ctype in cls._fields_:
            if ctype is _V4:
                getattr(msg, name)[3] = 1.0
        for name, value in fields.items():
            if not hasattr(msg, name):
                raise AttributeError(f"{cls.__name__} has no field {name!r}")
            attr = getattr(msg, name)
            if isinstance(attr, ctypes.Array):
                _assign(attr, value)
            else:
                setattr(msg, name, value)
        return msg


def _assign(array, value):
    if len(value) != len(array):
        raise ValueError(f"expected {len(array)} values, got {len(value)}")
    for i, v in enumerate(value):
        if isinstance(array[i], ctypes.Array):
            _assign(array[i], v)
        else:
            array[i] = v


class GestureMsg(_Msg):
    """Hand tracking and gesture of the coach (``perimo/coach/gesture``)."""

    SERVICE = "coach/gesture"
    _fields_ = [
        ("version", _u32),
        ("gesture", _u32),
        ("timestamp_ns", _u64),
        ("hand", _u32),
        ("reserved0", _u32),
        ("left_wrist", _V3),
        ("left_elbow", _V3),
        ("right_wrist", _V3),
        ("right_elbow", _V3),
        ("target", _V3),
    ]


class MarkersMsg(_Msg):
    """Up to 8 marker positions (``perimo/coach/markers``)."""

    SERVICE = "coach/markers"
    _fields_ = [
        ("version", _u32),
        ("count", _u32),
        ("timestamp_ns", _u64),
        ("positions", _V3 * MAX_MARKERS),
    ]


class RestoreMsg(_Msg):
    """The coach's request to switch the motion back to its original pattern
    (``perimo/coach/restore``, the paper's Fig. 10); one message, one restore."""

    SERVICE = "coach/restore"
    _fields_ = [
        ("version", _u32),
        ("reserved0", _u32),
        ("timestamp_ns", _u64),
        ("sequence", _u64),
    ]


class DemoPoseMsg(_Msg):
    """Demonstrated tool pose from motion capture (``perimo/demo/pose``)."""

    SERVICE = "demo/pose"
    _fields_ = [
        ("version", _u32),
        ("reserved0", _u32),
        ("timestamp_ns", _u64),
        ("sequence", _u64),
        ("position", _V3),
        ("orientation", _V4),
    ]


class StateMsg(_Msg):
    """The controller's published state (``perimo/state``)."""

    SERVICE = "state"
    _fields_ = [
        ("version", _u32),
        ("phase", _u32),
        ("timestamp_ns", _u64),
        ("time_s", _f64),
        ("phi", _f64),
        ("omega", _f64),
        ("tool_position", _V3),
        ("desired_position", _V3),
        ("force", _V3),
        ("desired_force", _f64),
        ("period_index", _u64),
        ("deadline_misses", _u64),
        ("dropped_log_records", _u64),
    ]


class RobotStateMsg(_Msg):
    """Measured robot state from a driver (``perimo/robot/state``)."""

    SERVICE = "robot/state"
    _fields_ = [
        ("version", _u32),
        ("dof", _u32),
        ("timestamp_ns", _u64),
        ("sequence", _u64),
        ("q", _V7),
        ("qd", _V7),
        ("tool_position", _V3),
        ("tool_orientation", _V4),
        ("wrench", _V6),
    ]


class RobotCommandMsg(_Msg):
    """Command to a robot driver (``perimo/robot/command``)."""

    SERVICE = "robot/command"
    _fields_ = [
        ("version", _u32),
        ("mode", _u32),
        ("timestamp_ns", _u64),
        ("sequence", _u64),
        ("dof", _u32),
        ("reserved0", _u32),
        ("q", _V7),
        ("target_position", _V3),
        ("target_orientation", _V4),
        ("stiffness", _V6),
    ]


ALL_MESSAGES = (
    GestureMsg,
    MarkersMsg,
    RestoreMsg,
    DemoPoseMsg,
    StateMsg,
    RobotStateMsg,
    RobotCommandMsg,
)


def service_name(cls, prefix: str = DEFAULT_PREFIX) -> str:
    """The iceoryx2 service name of a message class: ``{prefix}/{SERVICE}``."""
    return f"{prefix.rstrip('/')}/{cls.SERVICE}"


def layouts():
    """Size, alignment and field offsets of every message, in the format of
    the Rust layout table (``perimo::msg::layouts``)."""
    out = []
    for cls in ALL_MESSAGES:
        out.append(
            {
                "name": cls.__name__,
                "type_name": cls.type_name(),
                "service": cls.SERVICE,
                "size": ctypes.sizeof(cls),
                "align": ctypes.alignment(cls),
                "fields": [
                    {
                        "name": name,
                        "offset": getattr(cls, name).offset,
                        "size": getattr(cls, name).size,
                    }
                    for name, _ in cls._fields_
                ],
            }
        )
    return out
