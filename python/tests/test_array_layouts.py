"""Arrays of any memory layout are read by their values, not their memory.

Every array-taking function and method of the public API gets the same
values as a C-order array, an F-order array, a strided view, a view with
negative strides, a transposed copy (F-contiguous) and a fancy-indexed view
(``Y[:, [1, 0]][:, [1, 0]]``, which numpy lays out column-major), and must
return exactly the same result for each. (rust-numpy's ``as_slice`` returns
memory order: an F-contiguous array used to be read as if it were
row-major, and the README's example learnt 2.034 Hz instead of 0.800 Hz.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Optional

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import perimo

from conftest import KUKA_URDF, PLANAR_URDF

TAU = 2.0 * math.pi


# ---- the layouts --------------------------------------------------------------


def c_order(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a)


def f_order(a: np.ndarray) -> np.ndarray:
    return np.asfortranarray(a)


def strided(a: np.ndarray) -> np.ndarray:
    """Every other element of a larger array, along every axis."""
    big = np.full(tuple(2 * n for n in a.shape), np.nan)
    big[tuple(slice(None, None, 2) for _ in a.shape)] = a
    return big[tuple(slice(None, None, 2) for _ in a.shape)]


def reversed_view(a: np.ndarray) -> np.ndarray:
    """Negative strides: a reversed copy, viewed reversed."""
    r = np.ascontiguousarray(a[tuple(slice(None, None, -1) for _ in a.shape)])
    return r[tuple(slice(None, None, -1) for _ in a.shape)]


def transposed_copy(a: np.ndarray) -> np.ndarray:
    """The transpose of a C-order copy of the transpose: F-contiguous."""
    return np.ascontiguousarray(a.T).T


def fancy(a: np.ndarray) -> np.ndarray:
    """Fancy indexing twice along the last axis (reverse, then back)."""
    if a.ndim < 2:
        idx = np.arange(a.shape[0])[::-1]
        return a[idx][idx]
    idx = np.arange(a.shape[-1])[::-1]
    return a[..., idx][..., idx]


LAYOUTS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "F": f_order,
    "strided": strided,
    "negative-strides": reversed_view,
    "transposed-copy": transposed_copy,
    "fancy": fancy,
}


def test_the_layouts_are_what_they_claim() -> None:
    a = np.arange(12.0).reshape(3, 4)
    assert f_order(a).flags.f_contiguous and not f_order(a).flags.c_contiguous
    assert not strided(a).flags.c_contiguous and not strided(a).flags.f_contiguous
    assert reversed_view(a).strides[0] < 0
    assert transposed_copy(a).flags.f_contiguous and not transposed_copy(a).flags.c_contiguous
    y = np.arange(10.0).reshape(5, 2)
    assert not y[:, [1, 0]][:, [1, 0]].flags.c_contiguous  # the example
    for layout in LAYOUTS.values():
        np.testing.assert_array_equal(layout(a), a)


# ---- comparing results -------------------------------------------------------


def canon(r: Any) -> Any:
    """A result as plain, comparable values."""
    if isinstance(r, np.ndarray):
        return ("array", r.shape, r.tobytes())
    if isinstance(r, (tuple, list)):
        return tuple(canon(x) for x in r)
    if isinstance(r, dict):
        return tuple(sorted((k, canon(v)) for k, v in r.items()))
    if isinstance(r, perimo.LearnReport):
        return canon((r.frequency_hz, r.converged_at_s, r.reconstruction_rms, r.skill.to_json()))
    if isinstance(r, perimo.Skill):
        return r.to_json()
    if isinstance(r, perimo.GestureCoupling):
        return canon((r.c_y, r.distance, r.angle, r.pull, int(r.hand)))
    if isinstance(r, perimo.GestureFrame):
        return canon((r.left_wrist, r.left_elbow, r.right_wrist, r.right_elbow, r.target))
    if isinstance(r, perimo.PeriodicDmp):
        return canon(dmp_state(r))
    if isinstance(r, perimo.RhythmicDmp):
        return canon((r.frequency_hz, r.goal, r.weights, r.dmp.y, r.dmp.z))
    if isinstance(r, float) and math.isnan(r):
        return "nan"
    return r


def dmp_state(d: perimo.PeriodicDmp) -> tuple[Any, ...]:
    return (d.y, d.z, d.goal, d.amplitude, d.weights, d.phase, d.frequency_rad_s)


# ---- the cases -----------------------------------------------------------------


def floats(lo: float = -1.0, hi: float = 1.0) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False, width=64)


def matrix(draw: st.DrawFn, rows: int, cols: int, lo: float = -1.0, hi: float = 1.0) -> np.ndarray:
    values = draw(st.lists(floats(lo, hi), min_size=rows * cols, max_size=rows * cols))
    return np.array(values, dtype=np.float64).reshape(rows, cols)


def vector(draw: st.DrawFn, n: int, lo: float = -1.0, hi: float = 1.0) -> np.ndarray:
    return matrix(draw, 1, n, lo, hi)[0]


def dmp(dof: int = 3, n: int = 8) -> perimo.PeriodicDmp:
    d = perimo.PeriodicDmp(dof, n, 5.0)
    w = np.sin(np.arange(dof * n, dtype=np.float64)).reshape(dof, n)
    d.weights = w
    return d


def kin() -> perimo.Kinematics:
    return perimo.Kinematics(str(KUKA_URDF))


def planar() -> perimo.Kinematics:
    return perimo.Kinematics.from_urdf_string(PLANAR_URDF, "base", "tip")


def demo(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    """A periodic 2-DOF demonstration, 12 s at 100 Hz."""
    f = draw(st.floats(0.6, 1.2))
    a = draw(st.floats(0.05, 0.2))
    t = np.arange(0.0, 12.0, 0.01)
    y = np.stack(
        [0.5 + a * np.sin(TAU * f * t), 0.2 * a * np.sin(2 * TAU * f * t + 0.3)], axis=1
    )
    return t, y


@dataclass
class Case:
    name: str
    #: Draws the array arguments (C-order).
    inputs: Callable[[st.DrawFn], list[np.ndarray]]
    #: Calls the function with them (a fresh object each time); returns what to compare.
    call: Callable[..., Any]
    examples: int = 25


def _step(c: np.ndarray) -> Any:
    d = dmp()
    d.step(0.002, coupling=c)
    return dmp_state(d)


def _set_state(y: np.ndarray, z: np.ndarray) -> Any:
    d = dmp()
    d.set_state(y, z)
    return dmp_state(d)


def _set_goal(g: np.ndarray) -> Any:
    d = dmp()
    d.set_goal(g)
    d.step(0.01)
    return dmp_state(d)


def _set_amplitude(r: np.ndarray) -> Any:
    d = dmp()
    d.set_amplitude(r, immediate=True)
    return dmp_state(d)


def _weights(w: np.ndarray) -> Any:
    d = dmp(3, 8)
    d.weights = w
    return d.weights, d.rollout(0.01, 20)


def _ilwr_update(y: np.ndarray, yd: np.ndarray, ydd: np.ndarray) -> Any:
    d = dmp()
    il = perimo.Ilwr.for_dmp(d)
    il.update_imitation(d, y, yd, ydd)
    return d.weights, il.p


def _ilwr_fit(phase: np.ndarray, y: np.ndarray, yd: np.ndarray, ydd: np.ndarray) -> Any:
    d = dmp(2, 8)
    il = perimo.Ilwr.for_dmp(d)
    il.fit(d, phase, y, yd, ydd)
    return d.weights, il.p


def _learner_update(y: np.ndarray) -> Any:
    le = perimo.Learner(3, 10)
    le.update(y, 0.01)
    le.update(2 * y, 0.01)
    return le.estimate(), le.time


def _learner_learn(t: np.ndarray, y: np.ndarray) -> Any:
    le = perimo.Learner(2, 10)
    le.learn(y, 0.01)
    return le.skill(), le.frequency_rad_s


def _force_update(m: np.ndarray, f0: np.ndarray, c: np.ndarray) -> Any:
    d, il = dmp(), perimo.Ilwr(3, 8)
    law = perimo.ForceAdaptation(3, "direct")
    status = law.update(d, il, m, f0, 0.002, coupling=c)
    return status, law.command, law.feedback, dmp_state(d)


def _force_run(m: np.ndarray, f0: np.ndarray) -> Any:
    d, il = dmp(), perimo.Ilwr(3, 8)
    law = perimo.ForceAdaptation(3, "change_reference")
    return law.run(d, il, m, f0, 0.002), dmp_state(d)


def _frame(lw: np.ndarray, le: np.ndarray, rw: np.ndarray, re: np.ndarray, tg: np.ndarray) -> Any:
    return perimo.GestureFrame(lw, le, rw, re, kind="fist_push", target=tg)


def _gesture(x: np.ndarray, xdot: np.ndarray) -> Any:
    frame = perimo.GestureFrame(
        [0.8, 0.0, 0.2], [1.0, 0.0, 0.3], [5.0, 5.0, 5.0], [5.0, 5.0, 6.0], kind="fist_push"
    )
    return perimo.gesture_coupling(perimo.GestureConfig(), frame, x, xdot)


def _apply_coaching(e: np.ndarray) -> Any:
    d = dmp()
    perimo.apply_coaching(d, perimo.Ilwr(3, 8), e)
    return dmp_state(d)


def _world(call: Callable[[perimo.World], Any], control: Optional[str] = None) -> Any:
    w = perimo.World(control=control)
    r = call(w)
    return r, w.state.to_dict()


_START = perimo.World()
#: The home configuration (7,), and the tool's start position (3,) and
#: orientation (4,) as the simulator reports them (whatever the quaternion
#: convention): the World cases' inputs are offsets from these, added in
#: the draw, so the layouts are applied to the arrays the calls receive.
HOME = _START.home_configuration
TOOL = _START.state.tool_position
ORIENTATION = _START.state.tool_orientation
del _START


def _impedance(w: perimo.World, p: np.ndarray, o: np.ndarray, stiffness: np.ndarray,
               wrench: np.ndarray) -> Any:
    w.step_impedance(p, o, stiffness, 0.7, wrench)


def _run_impedance(w: perimo.World, p: np.ndarray, o: np.ndarray, stiffness: np.ndarray) -> Any:
    return w.run_impedance(3, p, o, stiffness)


def near(draw: st.DrawFn, centre: np.ndarray, spread: float, rows: int = 0) -> np.ndarray:
    """``centre`` plus small drawn offsets ((rows, n) when rows > 0)."""
    if rows:
        return centre + matrix(draw, rows, centre.shape[0], -spread, spread)
    return centre + vector(draw, centre.shape[0], -spread, spread)


def _pose(q: np.ndarray) -> np.ndarray:
    return kin().forward_kinematics(q)


def _rhythmic_imitate(t: np.ndarray, y: np.ndarray) -> Any:
    r = perimo.RhythmicDmp(2, 15).imitate(t, y)
    return r, r.open_loop(run_t=1.0)


def _rhythmic_imitate_hz(t: np.ndarray, y: np.ndarray) -> Any:
    return perimo.RhythmicDmp(2, 15).imitate(t, y, frequency_hz=0.9)


def _rhythmic_rollout(t: np.ndarray) -> Any:
    tt = np.arange(0.0, 4.0, 0.01)
    yy = np.stack([np.sin(TAU * tt), np.cos(TAU * tt)], axis=1)
    r = perimo.RhythmicDmp(2, 15).imitate(tt, yy, frequency_hz=1.0)
    return r.rollout(t)


def _rhythmic_path(y: np.ndarray) -> Any:
    return perimo.RhythmicDmp(2, 10, dt=0.01).imitate_path(y)


JOINT = "joint_position"


def stiffness(draw: st.DrawFn) -> np.ndarray:
    """(6,): translational N/m, then rotational N m/rad (at most 500)."""
    return np.concatenate([vector(draw, 3, 100, 1000), vector(draw, 3, 10, 100)])


Q7 = np.array([0.1, 0.4, -0.2, -1.2, 0.1, 0.6, 0.0])

CASES: list[Case] = [
    Case("AdaptiveOscillator.run", lambda d: [vector(d, 50)],
         lambda s: perimo.AdaptiveOscillator().run(s, 0.01)),
    Case("PeriodicDmp.step", lambda d: [vector(d, 3)], _step),
    Case("PeriodicDmp.set_state", lambda d: [vector(d, 3), vector(d, 3)], _set_state),
    Case("PeriodicDmp.set_goal", lambda d: [vector(d, 3)], _set_goal),
    Case("PeriodicDmp.set_amplitude", lambda d: [vector(d, 3, 0.1, 2.0)], _set_amplitude),
    Case("PeriodicDmp.weights", lambda d: [matrix(d, 3, 8)], _weights),
    Case("PeriodicDmp.integrate", lambda d: [np.cumsum(vector(d, 20, 0.001, 0.02))],
         lambda t: dmp().integrate(t)),
    Case("Ilwr.update_imitation", lambda d: [vector(d, 3), vector(d, 3), vector(d, 3)],
         _ilwr_update),
    Case("Ilwr.fit", lambda d: [vector(d, 6, 0.0, TAU), matrix(d, 6, 2), matrix(d, 6, 2),
                                matrix(d, 6, 2)], _ilwr_fit),
    Case("Learner.update", lambda d: [vector(d, 3)], _learner_update),
    Case("Learner.learn", lambda d: list(demo(d)), _learner_learn, examples=5),
    Case("learn_offline", lambda d: list(demo(d)),
         lambda t, y: perimo.learn_offline(t, y, n_kernels=15), examples=5),
    Case("ForceAdaptation.update", lambda d: [vector(d, 3, -10, 10), vector(d, 3, -10, 10),
                                              vector(d, 3)], _force_update),
    Case("ForceAdaptation.run", lambda d: [matrix(d, 8, 3, -10, 10), vector(d, 3, -10, 10)],
         _force_run),
    Case("ForceAdaptation.run-desired-rows",
         lambda d: [matrix(d, 8, 3, -10, 10), matrix(d, 8, 3, -10, 10)], _force_run),
    Case("ForceCoaching.error", lambda d: [vector(d, 3, -30, 30)],
         lambda f: perimo.ForceCoaching(3, deadband_n=1.0).error(f)),
    Case("ForceCoaching.error-rows", lambda d: [matrix(d, 5, 3, -30, 30)],
         lambda f: perimo.ForceCoaching(3, deadband_n=1.0).error(f)),
    Case("PositionErrorCoaching.error", lambda d: [matrix(d, 5, 3), matrix(d, 5, 3)],
         lambda a, b: perimo.PositionErrorCoaching().error(a, b)),
    Case("MarkerField.error", lambda d: [vector(d, 3), matrix(d, 4, 3)],
         lambda tool, m: perimo.MarkerField().error(tool, m)),
    Case("GestureFrame", lambda d: [vector(d, 3) for _ in range(5)], _frame),
    Case("gesture_coupling", lambda d: [vector(d, 3, 0.0, 0.7), vector(d, 3)], _gesture),
    Case("JointSpaceMap.map", lambda d: [vector(d, 7), vector(d, 3)],
         lambda q, c: perimo.JointSpaceMap(kin(), damping=0.01).map(q, c)),
    Case("apply_coaching", lambda d: [vector(d, 3)], _apply_coaching),
    Case("Kinematics.forward_kinematics", lambda d: [vector(d, 7)],
         lambda q: kin().forward_kinematics(q)),
    Case("Kinematics.forward_kinematics_batch", lambda d: [matrix(d, 4, 7)],
         lambda qs: kin().forward_kinematics_batch(qs)),
    Case("Kinematics.jacobian", lambda d: [vector(d, 7)], lambda q: kin().jacobian(q)),
    Case("Kinematics.damped_pseudo_inverse", lambda d: [vector(d, 7)],
         lambda q: kin().damped_pseudo_inverse(q, 0.05)),
    Case("Kinematics.map_task_to_joint", lambda d: [vector(d, 7), vector(d, 6)],
         lambda q, x: kin().map_task_to_joint(q, x, 0.05)),
    Case("Kinematics.inverse_kinematics", lambda d: [_pose(Q7 + vector(d, 7, -0.1, 0.1)),
                                                     Q7.copy()],
         lambda target, q0: kin().inverse_kinematics(target, q0)),
    Case("Kinematics.within_limits", lambda d: [vector(d, 2, -4, 4)],
         lambda q: planar().within_limits(q)),
    Case("Kinematics.clamp_to_limits", lambda d: [vector(d, 2, -4, 4)],
         lambda q: planar().clamp_to_limits(q)),
    Case("World.step_joint_position", lambda d: [near(d, HOME, 0.05)],
         lambda q: _world(lambda w: w.step_joint_position(q), JOINT), examples=5),
    Case("World.run_joint_position", lambda d: [near(d, HOME, 0.05)],
         lambda q: _world(lambda w: w.run_joint_position(3, q), JOINT), examples=5),
    Case("World.run_joint_position-rows", lambda d: [near(d, HOME, 0.05, rows=3)],
         lambda q: _world(lambda w: w.run_joint_position(3, q), JOINT), examples=5),
    Case("World.set_configuration", lambda d: [near(d, HOME, 0.05)],
         lambda q: _world(lambda w: w.set_configuration(q)), examples=5),
    Case("World.set_external_force", lambda d: [vector(d, 3, -5, 5), near(d, HOME, 0.0)],
         lambda f, q: _world(lambda w: (w.set_external_force(f), w.step_joint_position(q)),
                             JOINT), examples=5),
    Case("World.step_impedance",
         lambda d: [near(d, TOOL, 0.01), ORIENTATION.copy(), stiffness(d), vector(d, 6, -1, 1)],
         lambda p, o, k, f: _world(lambda w: _impedance(w, p, o, k, f)), examples=5),
    Case("World.run_impedance", lambda d: [near(d, TOOL, 0.01), ORIENTATION.copy(), stiffness(d)],
         lambda p, o, k: _world(lambda w: _run_impedance(w, p, o, k)), examples=5),
    Case("World.run_impedance-rows",
         lambda d: [near(d, TOOL, 0.01, rows=3), np.stack([ORIENTATION] * 3),
                    np.stack([stiffness(d) for _ in range(3)])],
         lambda p, o, k: _world(lambda w: _run_impedance(w, p, o, k)), examples=5),
    Case("PushCoach.force_at_batch", lambda d: [vector(d, 6, 0, 5), vector(d, 6, 0, TAU)],
         lambda t, ph: perimo.PushCoach([{"direction": [1, 0, 0], "magnitude_n": 5,
                                          "phase_start": 0.1, "phase_end": 0.6}])
         .force_at_batch(t, ph)),
    Case("RhythmicDmp.imitate", lambda d: list(demo(d)), _rhythmic_imitate, examples=5),
    Case("RhythmicDmp.imitate-frequency_hz", lambda d: list(demo(d)), _rhythmic_imitate_hz,
         examples=5),
    Case("RhythmicDmp.rollout", lambda d: [np.cumsum(vector(d, 30, 0.001, 0.1))],
         _rhythmic_rollout, examples=10),
    Case("RhythmicDmp.imitate_path", lambda d: [matrix(d, 2, 40)], _rhythmic_path),
]


@pytest.mark.parametrize("case", [pytest.param(c, id=c.name) for c in CASES])
def test_every_layout_gives_the_same_result(case: Case) -> None:
    @settings(max_examples=case.examples)
    @given(data=st.data())
    def check(data: st.DataObject) -> None:
        arrays = case.inputs(data.draw)
        expected = canon(case.call(*[c_order(a) for a in arrays]))
        for name, layout in LAYOUTS.items():
            got = canon(case.call(*[layout(a) for a in arrays]))
            assert got == expected, f"{case.name}: layout {name} gives a different result"

    check()


def test_the_readme_example_in_fortran_order_learns_0_8_hz() -> None:
    t = np.arange(0, 20, 0.01)
    demo = np.stack(
        [0.5 + 0.1 * np.sin(2 * np.pi * 0.8 * t), 0.02 * np.sin(4 * np.pi * 0.8 * t)], axis=1
    )
    for y in (demo, np.asfortranarray(demo), demo[:, [1, 0]][:, [1, 0]]):
        report = perimo.learn_offline(t, y, n_kernels=25)
        assert abs(report.frequency_hz - 0.800) <= 0.005, report.frequency_hz
        r = perimo.RhythmicDmp(2, 25).imitate(t, y)
        assert abs(r.frequency_hz - 0.800) <= 0.005  # type: ignore[operator]
