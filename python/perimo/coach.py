"""Visual coaching of a running perimo daemon from Python (paper §4.2, §5.4).

A camera process in the paper's set-up tracks the coach's hands and
recognises four gestures; this module plays that part. It publishes
``GestureMsg`` on ``{prefix}/coach/gesture`` and reads the controller's
``StateMsg`` on ``{prefix}/state`` through the PyPI ``iceoryx2`` package
(``pip install 'perimo[coach]'``), with the ctypes mirrors of
``perimo._msgs``.

A session is a list of :class:`Step` s. Each step lasts a given time and
shows one gesture (or none), optionally only in a part of the motion's
period (``window``, fractions of the period read from the controller's
phase, as the coach in Fig. 9 acts at a chosen part of the wipe). The coach
stands across the table at ``+x`` and watches one period before the session
starts; the hand is then held beside the stroke where the first window
begins (:class:`Geometry`), and pointing targets are relative to the
centre of wiping it saw (the mean tool position over that period):

- ``TWO_FINGER_PULL``: the motion is drawn towards the hand, eqs. (28)-(31)
  and (36);
- ``FIST_PUSH``: it is pushed away from the hand;
- ``ONE_FINGER_POINT``: the centre of wiping (the DMP's goal) moves to the
  pointed target;
- ``OPEN_HAND``: the motion slows down while the hand is shown.

:meth:`Coach.restore` switches the motion back to its original pattern, the
skill before coaching (the paper's Fig. 10: "switched back to the original
motion pattern"), with a ``RestoreMsg`` on ``{prefix}/coach/restore``; in a
session, a :class:`Step` with ``restore=True`` does it as the step starts.

Run a scripted session against a daemon (``perimo run``) that is wiping::

    python -m perimo.coach --prefix perimo --script fig12 --record session.npz

or from Python::

    from perimo.coach import Coach, fig12_session, play
    with Coach(prefix="perimo") as coach:
        rec = play(coach, fig12_session())
    print(rec.segment("after_pull").desired.mean(axis=0))

The publisher opens the daemon's services (start the daemon first); it
exits cleanly on SIGINT, and the daemon drops its last gesture once it is
older than ``transport.gesture_max_age_ms``, so killing this process never
leaves a gesture active.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from perimo._core import InvalidParameterError, TransportError
from perimo._msgs import (
    DEFAULT_PREFIX,
    ControllerPhase,
    GestureKind,
    GestureMsg,
    Hand,
    RestoreMsg,
    StateMsg,
    service_name,
)

__all__ = [
    "Coach",
    "Geometry",
    "Recording",
    "Segment",
    "Step",
    "fig12_session",
    "main",
    "play",
    "stream",
    "wait_for_phase",
]

Vec3 = Tuple[float, float, float]

#: The phases in which the controller accepts coaching.
COACHABLE = (ControllerPhase.ADAPT, ControllerPhase.COACH)


def _iceoryx2() -> Any:
    try:
        import iceoryx2
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError(
            "perimo.coach needs the iceoryx2 package: pip install 'perimo[coach]'"
        ) from e
    return iceoryx2


def _vec3(name: str, v: Sequence[float]) -> Vec3:
    a = [float(x) for x in v]
    if len(a) != 3 or not all(math.isfinite(x) for x in a):
        raise InvalidParameterError(f"{name}: expected 3 finite numbers, got {v!r}")
    return (a[0], a[1], a[2])


class Coach:
    """A gesture publisher and state subscriber on one daemon's services.

    ``prefix`` is the daemon's ``transport.prefix``. Use it as a context
    manager, or call :meth:`close`.
    """

    def __init__(self, prefix: str = DEFAULT_PREFIX) -> None:
        iox = _iceoryx2()
        iox.set_log_level_from_env_or(iox.LogLevel.Warn)
        self.prefix = prefix
        try:
            self._node = iox.NodeBuilder.new().create(iox.ServiceType.Ipc)
            self._gesture = (
                self._open(iox, GestureMsg).publisher_builder().create()
            )
            self._restore = self._open(iox, RestoreMsg).publisher_builder().create()
            self._state = self._open(iox, StateMsg).subscriber_builder().create()
        except Exception as e:  # iceoryx2 raises its own exception classes
            raise TransportError(f"perimo.coach: cannot open {prefix}/*: {e}") from e
        self.sent = 0
        self.restores_sent = 0
        self.latest: Optional[StateMsg] = None

    def _open(self, iox: Any, cls: type) -> Any:
        name = iox.ServiceName.new(service_name(cls, self.prefix))
        # The daemon's settings (crates/ipc/src/transport.rs): safe overflow, so that
        # a slow reader here never blocks the daemon's publisher.
        return (
            self._node.service_builder(name)
            .publish_subscribe(cls)
            .enable_safe_overflow(True)
            .open_or_create()
        )

    def __enter__(self) -> "Coach":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Coach(prefix={self.prefix!r}, sent={self.sent})"

    def close(self) -> None:
        """Releases the ports and the node."""
        for attr in ("_gesture", "_restore", "_state", "_node"):
            port = getattr(self, attr, None)
            if port is not None and hasattr(port, "delete"):
                port.delete()
            setattr(self, attr, None)

    def states(self) -> List[StateMsg]:
        """Every state received since the last call (the daemon publishes one
        per cycle; the subscriber keeps the newest few), oldest first."""
        out: List[StateMsg] = []
        while True:
            sample = self._state.receive()
            if sample is None:
                break
            msg = StateMsg.from_buffer_copy(sample.payload().contents)
            sample.delete()
            out.append(msg)
        if out:
            self.latest = out[-1]
        return out

    def send(
        self,
        kind: GestureKind,
        *,
        hand: Hand = Hand.LEFT,
        wrist: Sequence[float] = (0.0, 0.0, 0.0),
        elbow: Sequence[float] = (0.0, 0.0, 0.0),
        target: Optional[Sequence[float]] = None,
        timestamp_ns: Optional[int] = None,
    ) -> GestureMsg:
        """Publishes one gesture of ``hand`` (the other hand's positions are
        zero: the daemon's coupling uses the hand named here, not the hand
        nearer the tool), stamped now unless ``timestamp_ns`` is given
        (``time.monotonic_ns()``, CLOCK_MONOTONIC, as the daemon's clock)."""
        w = _vec3("wrist", wrist)
        e = _vec3("elbow", elbow)
        tgt = _vec3("target", target) if target is not None else (0.0, 0.0, 0.0)
        side = "left" if Hand(hand) == Hand.LEFT else "right"
        fields: Dict[str, Any] = {
            "gesture": int(GestureKind(kind)),
            "hand": int(Hand(hand)),
            f"{side}_wrist": w,
            f"{side}_elbow": e,
            "target": tgt,
        }
        msg = self._publish(self._gesture, GestureMsg, fields, timestamp_ns)
        self.sent += 1
        return msg

    def restore(self, *, timestamp_ns: Optional[int] = None) -> RestoreMsg:
        """Asks the daemon to switch the motion back to its original pattern
        (the learned skill before coaching, Fig. 10): one ``RestoreMsg`` on
        ``{prefix}/coach/restore``, numbered by ``restores_sent``, stamped now
        unless ``timestamp_ns`` is given. The daemon acts on it in its next
        cycle, once the skill runs (while it is still learning there is
        nothing to restore: it refuses and logs that), and logs it on
        ``/coach`` and in ``summary.json`` (``restores``). Only the directions
        the coach changes are restored; the adaptation to the surface stays."""
        fields: Dict[str, Any] = {"sequence": self.restores_sent + 1}
        msg = self._publish(self._restore, RestoreMsg, fields, timestamp_ns)
        self.restores_sent += 1
        return msg

    @staticmethod
    def _publish(port: Any, cls: Any, fields: Dict[str, Any], timestamp_ns: Optional[int]) -> Any:
        """One ``cls`` message with ``fields`` on ``port``, stamped now unless
        ``timestamp_ns`` is given; a failed send is a ``TransportError``."""
        if timestamp_ns is not None:
            fields["timestamp_ns"] = int(timestamp_ns)
        msg = cls.new(**fields)
        try:
            port.send_copy(msg)
        except Exception as e:
            raise TransportError(f"perimo.coach: send failed: {e}") from e
        return msg


@dataclasses.dataclass(frozen=True)
class Step:
    """One step of a session: ``gesture`` for ``duration_s`` seconds (none:
    the coach only watches), shown only while the period's fraction
    ``phi / 2 pi`` lies in ``window`` (if given). ``target_offset`` (for
    pointing) is relative to the observed centre of wiping, m. ``restore``:
    as the step starts, the coach asks for the original pattern
    (:meth:`Coach.restore`)."""

    name: str
    duration_s: float
    gesture: Optional[GestureKind] = None
    window: Optional[Tuple[float, float]] = None
    hand: Hand = Hand.LEFT
    target_offset: Optional[Vec3] = None
    restore: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise InvalidParameterError(f"step {self.name!r}: duration_s must be > 0")
        if self.window is not None:
            lo, hi = self.window
            if not (0.0 <= lo < hi <= 1.0):
                raise InvalidParameterError(
                    f"step {self.name!r}: window must satisfy 0 <= lo < hi <= 1"
                )
        if self.gesture == GestureKind.ONE_FINGER_POINT and self.target_offset is None:
            raise InvalidParameterError(f"step {self.name!r}: pointing needs target_offset")

    def active(self, period_fraction: float) -> bool:
        """Whether the gesture is shown at this fraction of the period."""
        if self.gesture is None:
            return False
        if self.window is None:
            return True
        return self.window[0] <= period_fraction < self.window[1]


@dataclasses.dataclass(frozen=True)
class Geometry:
    """Where the coach holds the hand, m; the coach stands across the table
    at ``+x`` (as in the paper's Fig. 12).

    By default (``wrist`` and ``elbow`` None) the hand is held beside the
    stroke where it acts most on the step's window, as a person coaching
    that part of the wipe would, placed anew for each such step from the
    motion seen in the last step without a gesture: the field centre of
    eqs. (35)/(36) lies ``reach`` m behind the tool's position in one part
    of the window (against its motion there, at its height), the part whose
    centre gives the window the most of the field (29)-(31) with the
    paper's constants; the forearm points down at the robot from ``+x``
    (``forearm``, elbow minus wrist), the wrist ``xi`` m from the centre.
    The field is strongest where the tool moves straight away from the
    centre; moving towards it the field is ``e^-10`` of that, and it falls
    off with the distance as (31) (to about 1 % at 0.6 m). ``wrist`` and ``elbow`` given: those offsets from the observed
    centre of wiping."""

    wrist: Optional[Vec3] = None
    elbow: Optional[Vec3] = None
    reach: float = 0.02
    xi: float = 0.1
    forearm: Vec3 = (0.25, 0.0, 0.1)

    def hand(
        self, centre: np.ndarray, path: np.ndarray, window: Tuple[float, float]
    ) -> Tuple[np.ndarray, np.ndarray]:
        """(wrist, elbow) for the observed ``centre`` and ``path`` (the tool's
        mean position in equal parts of the period, N x 3), to coach the
        ``window`` (fractions of the period)."""
        if self.wrist is not None or self.elbow is not None:
            if self.wrist is None or self.elbow is None:
                raise InvalidParameterError("Geometry: give both wrist and elbow, or neither")
            return centre + np.asarray(self.wrist), centre + np.asarray(self.elbow)
        forearm = np.asarray(self.forearm, dtype=np.float64)
        if not (
            math.isfinite(self.reach) and self.reach >= 0.0
            and math.isfinite(self.xi) and self.xi >= 0.0
            and np.isfinite(forearm).all() and np.linalg.norm(forearm) > 1e-6
        ):
            raise InvalidParameterError("Geometry: reach, xi >= 0 and a finite, non-zero forearm")
        n = len(path)
        lo = min(int(window[0] * n), n - 1)
        hi = max(lo + 1, min(int(math.ceil(window[1] * n)), n))
        parts = range(lo, hi)
        # The tool's way in each part (in the table's plane).
        way = np.zeros((n, 3))
        way[:, :2] = np.roll(path[:, :2], -1, axis=0) - np.roll(path[:, :2], 1, axis=0)
        speed = np.linalg.norm(way, axis=1)
        if float(speed[lo:hi].max()) < 1e-6:
            raise InvalidParameterError("Geometry: the tool did not move in the coached part")

        def strength(o: np.ndarray) -> float:
            # How much of the field (29)-(31), with the paper's constants,
            # the window gets from a centre at o.
            total = 0.0
            for k in parts:
                ox = o - path[k]
                r = float(np.linalg.norm(ox))
                if r < 1e-9 or speed[k] < 1e-9:
                    continue
                phi = math.acos(max(-1.0, min(1.0, float(np.dot(ox, way[k])) / (r * speed[k]))))
                total += math.exp(10.0 / math.pi * (phi - math.pi)) / (1.0 + math.exp(10.0 * (r - 0.15)))
            return total

        # Behind the tool (against its way) at the part that gives the window
        # the most field.
        candidates = [path[b] - self.reach * way[b] / speed[b] for b in parts if speed[b] >= 1e-9]
        o = max(candidates, key=strength)
        d = forearm / np.linalg.norm(forearm)  # d_L of (34): towards the coach
        wrist = o + self.xi * d
        return wrist, wrist + forearm


def fig12_session(period_s: float = 1.3) -> List[Step]:
    """The scripted session of the paper's visual coaching (Figs. 10-12),
    timed in periods of the motion: watch, pull with two fingers in 10-40 %
    of the period, watch, push with the fist in the same part, watch, point
    with one finger to a centre 5 cm along ``+y``, watch, show the open hand,
    watch."""
    p = float(period_s)
    return [
        Step("before", 2.2 * p),
        Step("pull", 6.0 * p, GestureKind.TWO_FINGER_PULL, window=(0.1, 0.4)),
        Step("after_pull", 2.2 * p),
        # Twice the pull's length: the hand stays where it was placed, and a
        # push moves the path away from it, into the fade of (31), so each
        # period moves it less (on ARMAR-III about 0.6 mm a period against
        # the pull's 2 mm; 8 periods gave 4.7 mm, 12 give 7.2 mm).
        Step("push", 12.0 * p, GestureKind.FIST_PUSH, window=(0.1, 0.4)),
        Step("after_push", 2.2 * p),
        Step(
            "point",
            3.0 * p,
            GestureKind.ONE_FINGER_POINT,
            target_offset=(0.0, 0.05, 0.0),
        ),
        Step("after_point", 2.2 * p),
        Step("open_hand", 2.5 * p, GestureKind.OPEN_HAND),
        Step("after_open_hand", 2.2 * p),
    ]


class Segment:
    """The controller's states received during one step, as numpy arrays:
    ``time_s``, ``phi`` (rad), ``omega`` (rad/s), ``phase`` (controller
    phase codes), ``desired`` and ``tool`` (N x 3, m), ``shown`` (whether the
    gesture was being shown when the state arrived)."""

    def __init__(self, name: str, rows: List[Tuple[StateMsg, bool]]) -> None:
        self.name = name
        self.time_s = np.array([m.time_s for m, _ in rows], dtype=np.float64)
        self.phi = np.array([m.phi for m, _ in rows], dtype=np.float64)
        self.omega = np.array([m.omega for m, _ in rows], dtype=np.float64)
        self.phase = np.array([m.phase for m, _ in rows], dtype=np.int64)
        self.desired = np.array(
            [list(m.desired_position) for m, _ in rows], dtype=np.float64
        ).reshape(-1, 3)
        self.tool = np.array(
            [list(m.tool_position) for m, _ in rows], dtype=np.float64
        ).reshape(-1, 3)
        self.shown = np.array([s for _, s in rows], dtype=bool)

    def __len__(self) -> int:
        return len(self.time_s)

    def __repr__(self) -> str:
        return f"Segment({self.name!r}, {len(self)} states)"

    def path_over_phase(self, bins: int = 40) -> np.ndarray:
        """The mean desired position in ``bins`` equal parts of the period
        (bins x 3; NaN where a bin saw no state)."""
        out = np.full((bins, 3), np.nan)
        k = np.floor(np.mod(self.phi, 2 * math.pi) / (2 * math.pi) * bins).astype(int)
        k = np.clip(k, 0, bins - 1)
        for b in range(bins):
            sel = k == b
            if sel.any():
                out[b] = self.desired[sel].mean(axis=0)
        return out


class Recording:
    """What a session saw: one :class:`Segment` per step, the centre of
    wiping it saw before the session, the hand positions of the first step
    with a window (``wrist``, ``elbow``) and of every step with a gesture
    (``hands``: step name to (wrist, elbow))."""

    def __init__(
        self,
        segments: Dict[str, Segment],
        centre: np.ndarray,
        wrist: np.ndarray,
        elbow: np.ndarray,
        sent: int,
        hands: Optional[Dict[str, Tuple[np.ndarray, np.ndarray]]] = None,
    ) -> None:
        self.segments = segments
        self.centre = centre
        self.wrist = wrist
        self.elbow = elbow
        self.sent = sent
        self.hands = dict(hands or {})

    def segment(self, name: str) -> Segment:
        """The states of step ``name``."""
        try:
            return self.segments[name]
        except KeyError:
            raise InvalidParameterError(
                f"no step {name!r}; the steps were {list(self.segments)}"
            ) from None

    def __repr__(self) -> str:
        return f"Recording({list(self.segments)}, {self.sent} gestures sent)"

    def save(self, path: str) -> None:
        """Writes every segment's arrays into one ``.npz`` file."""
        arrays: Dict[str, np.ndarray] = {
            "centre": self.centre,
            "wrist": self.wrist,
            "elbow": self.elbow,
        }
        for name, s in self.segments.items():
            for field in ("time_s", "phi", "omega", "phase", "desired", "tool", "shown"):
                arrays[f"{name}.{field}"] = getattr(s, field)
        for name, (wrist, elbow) in self.hands.items():
            arrays[f"{name}.wrist"] = wrist
            arrays[f"{name}.elbow"] = elbow
        np.savez(path, **arrays)  # type: ignore[arg-type]


def wait_for_phase(
    coach: Coach,
    phases: Sequence[ControllerPhase] = COACHABLE,
    timeout_s: float = 60.0,
) -> StateMsg:
    """Polls the daemon's state until its phase is one of ``phases``;
    raises ``TransportError`` after ``timeout_s`` (no daemon, or it never got
    there)."""
    end = time.monotonic() + timeout_s
    wanted = {int(p) for p in phases}
    while time.monotonic() < end:
        for m in coach.states():
            if m.phase in wanted:
                return m
        time.sleep(0.005)
    seen = (
        ControllerPhase(coach.latest.phase).name
        if coach.latest is not None
        else "no state at all"
    )
    raise TransportError(
        f"the daemon on {coach.prefix!r} did not reach "
        f"{[ControllerPhase(p).name for p in phases]} within {timeout_s} s (last: {seen})"
    )


def _observe_period(coach: Coach, timeout_s: float, bins: int = 40) -> Tuple[np.ndarray, np.ndarray]:
    """The mean tool position over one period of the motion, and its mean
    in ``bins`` equal parts of the period (a part not seen takes the
    nearest seen one's)."""
    first = wait_for_phase(coach, COACHABLE, timeout_s)
    rows = [first]
    start = first.period_index
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        rows += coach.states()
        if rows[-1].period_index >= start + 2:
            break
        time.sleep(0.005)
    else:
        raise TransportError("the daemon's motion did not complete a period")
    one = [m for m in rows if m.period_index == start + 1]
    tool = np.array([list(m.tool_position) for m in one]).reshape(-1, 3)
    path = _path_over_phase(tool, np.array([m.phi for m in one]), bins)
    assert path is not None  # one whole period of states
    return tool.mean(axis=0), path


def _path_over_phase(tool: np.ndarray, phi: np.ndarray, bins: int = 40) -> Optional[np.ndarray]:
    """The mean of ``tool`` (N x 3) in ``bins`` equal parts of the period
    by ``phi``; a part not seen takes the nearest seen one's. None without
    states."""
    if len(tool) == 0:
        return None
    frac = np.mod(phi, 2 * math.pi) / (2 * math.pi)
    k = np.clip((frac * bins).astype(int), 0, bins - 1)
    seen = [b for b in range(bins) if (k == b).any()]
    path = np.empty((bins, 3))
    for b in range(bins):
        near = min(seen, key=lambda s: min(abs(s - b), bins - abs(s - b)))
        path[b] = tool[k == near].mean(axis=0)
    return path


def play(
    coach: Coach,
    steps: Sequence[Step],
    *,
    rate_hz: float = 200.0,
    geometry: Geometry = Geometry(),
    timeout_s: float = 60.0,
    on_step: Optional[Callable[[Step], None]] = None,
) -> Recording:
    """Plays ``steps`` against the daemon: waits until it adapts or coaches
    (at most ``timeout_s``), observes the motion over one period (its
    centre, and where the hand goes: ``geometry``), then publishes the
    gestures at ``rate_hz`` and records the states."""
    if not (math.isfinite(rate_hz) and 1.0 <= rate_hz <= 10_000.0):
        raise InvalidParameterError("rate_hz must be in [1, 10000]")
    if not steps:
        raise InvalidParameterError("a session needs at least one step")
    names = [s.name for s in steps]
    if len(set(names)) != len(names):
        raise InvalidParameterError(f"step names must be unique: {names}")
    centre, path = _observe_period(coach, timeout_s)
    first = next((s.window for s in steps if s.window is not None), (0.0, 1.0))
    wrist, elbow = geometry.hand(centre, path, first)
    first_hand = (wrist, elbow)
    hands: Dict[str, Tuple[np.ndarray, np.ndarray]] = {}
    dt = 1.0 / rate_hz
    segments: Dict[str, Segment] = {}
    for step in steps:
        if on_step is not None:
            on_step(step)
        rows: List[Tuple[StateMsg, bool]] = []
        if step.window is not None:
            # Held beside the part to coach, as the motion is now.
            wrist, elbow = geometry.hand(centre, path, step.window)
        if step.gesture is not None:
            hands[step.name] = (wrist, elbow)
        target = (
            centre + np.asarray(step.target_offset)
            if step.target_offset is not None
            else wrist
        )
        if step.restore:
            coach.restore()
        end = time.monotonic() + step.duration_s
        next_t = time.monotonic()
        while time.monotonic() < end:
            new = coach.states()
            latest = coach.latest
            shown = False
            if latest is not None and step.gesture is not None:
                frac = (latest.phi % (2 * math.pi)) / (2 * math.pi)
                shown = step.active(frac)
                if shown:
                    coach.send(
                        step.gesture,
                        hand=step.hand,
                        wrist=wrist,
                        elbow=elbow,
                        target=target,
                    )
            rows += [(m, shown) for m in new]
            next_t += dt
            pause = next_t - time.monotonic()
            if pause > 0:
                time.sleep(pause)
            else:
                next_t = time.monotonic()
        segments[step.name] = Segment(step.name, rows)
        if step.gesture is None:
            seen = _path_over_phase(segments[step.name].tool, segments[step.name].phi)
            if seen is not None:
                path = seen
    return Recording(segments, centre, first_hand[0], first_hand[1], coach.sent, hands)


def stream(
    coach: Coach,
    duration_s: float,
    rate_hz: float = 1000.0,
    kind: GestureKind = GestureKind.NONE,
) -> int:
    """Publishes ``kind`` at ``rate_hz`` for ``duration_s`` seconds without
    waiting for a daemon (latency measurements: each message is stamped
    just before it is sent); returns the number sent."""
    if not (math.isfinite(rate_hz) and 1.0 <= rate_hz <= 10_000.0):
        raise InvalidParameterError("rate_hz must be in [1, 10000]")
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise InvalidParameterError("duration_s must be > 0")
    period_ns = int(1e9 / rate_hz)
    start = time.monotonic_ns()
    end = start + int(duration_s * 1e9)
    next_ns = start
    n = 0
    while True:
        now = time.monotonic_ns()
        if now >= end:
            return n
        if now >= next_ns:
            coach.send(kind, wrist=(0.8, 0.0, 0.3), elbow=(1.0, 0.0, 0.4))
            n += 1
            next_ns += period_ns
            if next_ns < now:  # fell behind: skip, keep the rate
                next_ns = now + period_ns
        else:
            # Sleep most of the gap, spin the rest (sleep overshoots ~0.1 ms).
            gap = next_ns - now
            if gap > 200_000:
                time.sleep((gap - 150_000) / 1e9)


SESSIONS: Dict[str, Callable[[float], List[Step]]] = {
    "fig12": fig12_session,
    "pull": lambda p: [Step("pull", 4 * p, GestureKind.TWO_FINGER_PULL, window=(0.1, 0.4))],
    "push": lambda p: [Step("push", 4 * p, GestureKind.FIST_PUSH, window=(0.1, 0.4))],
    "point": lambda p: [
        Step("point", 3 * p, GestureKind.ONE_FINGER_POINT, target_offset=(0.0, 0.05, 0.0))
    ],
    "open-hand": lambda p: [Step("open_hand", 3 * p, GestureKind.OPEN_HAND)],
    # Fig. 10: coach a part of the motion, then switch back to the original.
    "pull-restore": lambda p: [
        Step("pull", 4 * p, GestureKind.TWO_FINGER_PULL, window=(0.1, 0.4)),
        Step("after_pull", 2.2 * p),
        Step("restored", 2.2 * p, restore=True),
    ],
}


def main(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m perimo.coach``: plays a scripted session."""
    ap = argparse.ArgumentParser(
        prog="python -m perimo.coach",
        description="Coach a running perimo daemon with scripted hand gestures "
        "over iceoryx2 (start `perimo run` first).",
    )
    ap.add_argument("--prefix", default=DEFAULT_PREFIX, help="the daemon's transport.prefix")
    ap.add_argument(
        "--script",
        choices=sorted(SESSIONS) + ["steady"],
        default="fig12",
        help="fig12: pull, push, point, open hand (default); steady: a NONE "
        "gesture at --rate for --duration seconds, without waiting for the "
        "daemon (for latency measurements)",
    )
    ap.add_argument("--rate", type=float, default=200.0, help="gestures per second (1-10000)")
    ap.add_argument("--period", type=float, default=1.3, help="the motion's period, s, that times the steps")
    ap.add_argument("--duration", type=float, default=10.0, help="--script steady: how long, s")
    ap.add_argument("--timeout", type=float, default=60.0, help="wait this long for the daemon to adapt, s")
    ap.add_argument("--record", metavar="NPZ", help="save the states seen during each step")
    args = ap.parse_args(argv)
    try:
        with Coach(args.prefix) as coach:
            if args.script == "steady":
                n = stream(coach, args.duration, args.rate)
                print(f"sent {n} gestures in {args.duration} s", flush=True)
                return 0
            steps = SESSIONS[args.script](args.period)

            def say(step: Step) -> None:
                what = step.gesture.name if step.gesture is not None else "watch"
                if step.restore:
                    what = "restore the original pattern, then " + what
                print(f"{step.name:>16}: {what} for {step.duration_s:.1f} s", flush=True)

            rec = play(coach, steps, rate_hz=args.rate, timeout_s=args.timeout, on_step=say)
            print(f"sent {rec.sent} gestures; centre of wiping {np.round(rec.centre, 4).tolist()} m")
            if args.record:
                rec.save(args.record)
                print(f"wrote {args.record}")
    except KeyboardInterrupt:
        return 130
    except (TransportError, InvalidParameterError) as e:
        print(f"perimo.coach: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
