"""Every public call, with a wrong shape, a wrong dtype, NaN or a negative
size, raises a PerimoError subclass (never OverflowError, TypeError from
numpy, a panic or a crash), and the right one: shapes ShapeError, values
InvalidParameterError."""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
import pytest

import perimo

from conftest import KUKA_URDF

NAN = math.nan
Q7 = np.zeros(7)
PULSE = {"direction": [1, 0, 0], "magnitude_n": 5, "phase_start": 0.1, "phase_end": 0.2}
TEXT = np.array(["a", "b", "c"])
COMPLEX = np.zeros(3, dtype=complex)


def dmp(dof: int = 3) -> perimo.PeriodicDmp:
    return perimo.PeriodicDmp(dof, 10, 6.0)


def ilwr(dof: int = 3) -> perimo.Ilwr:
    return perimo.Ilwr(dof, 10)


def kin() -> perimo.Kinematics:
    return perimo.Kinematics(str(KUKA_URDF))


def frame(**kw: object) -> perimo.GestureFrame:
    args: dict[str, object] = {
        "left_wrist": [0.8, 0, 0.2],
        "left_elbow": [1.0, 0, 0.3],
        "right_wrist": [5, 5, 5],
        "right_elbow": [5, 5, 6],
    }
    args.update(kw)
    return perimo.GestureFrame(**args)  # type: ignore[arg-type]


def world() -> perimo.World:
    return perimo.World()


SHAPE: dict[str, Callable[[], object]] = {
    "AdaptiveOscillator.run": lambda: perimo.AdaptiveOscillator().run(np.zeros((3, 2)), 0.002),
    "PeriodicDmp.step": lambda: dmp(2).step(0.002, coupling=[1, 2, 3]),
    "PeriodicDmp.set_state": lambda: dmp(2).set_state([0, 0, 0], [0, 0]),
    "PeriodicDmp.set_goal": lambda: dmp(2).set_goal([1.0]),
    "PeriodicDmp.set_amplitude": lambda: dmp(2).set_amplitude([[1.0, 1.0]]),
    "PeriodicDmp.weights": lambda: setattr(dmp(2), "weights", np.zeros((3, 3))),
    "Ilwr.update_imitation": lambda: ilwr(2).update_imitation(dmp(2), [0], [0, 0], [0, 0]),
    "Ilwr.fit": lambda: ilwr(1).fit(dmp(1), np.zeros(5), np.zeros(4), np.zeros(5), np.zeros(5)),
    "Learner.update": lambda: perimo.Learner(2, 10).update([0, 0, 0], 0.002),
    "Learner.learn": lambda: perimo.Learner(2, 10).learn(np.zeros((5, 3)), 0.002),
    "learn_offline": lambda: perimo.learn_offline(np.arange(10.0), np.zeros((9, 2))),
    "ForceAdaptation.update": lambda: perimo.ForceAdaptation(3).update(
        dmp(), ilwr(), [0, 0], [0, 0, 0], 0.002
    ),
    "ForceAdaptation.run": lambda: perimo.ForceAdaptation(3).run(
        dmp(), ilwr(), np.zeros((5, 2)), [0, 0, 0], 0.002
    ),
    "ForceCoaching.error": lambda: perimo.ForceCoaching().error([1.0, 2.0]),
    "ForceCoaching.error-3d": lambda: perimo.ForceCoaching().error(np.zeros((2, 2, 3))),
    "PositionErrorCoaching.error": lambda: perimo.PositionErrorCoaching().error(
        [0, 0, 0], [0, 0]
    ),
    "MarkerField.error-tool": lambda: perimo.MarkerField().error([0, 0], [[0, 0, 0]]),
    "MarkerField.error-markers": lambda: perimo.MarkerField().error([0, 0, 0], np.zeros((2, 2))),
    "GestureFrame": lambda: frame(left_wrist=[0, 0]),
    "GestureFrame.target": lambda: frame(target=np.zeros((1, 3))),
    "gesture_coupling": lambda: perimo.gesture_coupling(
        perimo.GestureConfig(), frame(), [0, 0], [0, 0, 0]
    ),
    "JointSpaceMap.map-q": lambda: perimo.JointSpaceMap(kin()).map(np.zeros(6), [0, 0, 0]),
    "JointSpaceMap.map-c_y": lambda: perimo.JointSpaceMap(kin()).map(Q7, [0, 0]),
    "apply_coaching": lambda: perimo.apply_coaching(dmp(), ilwr(), [0, 0]),
    "ForceCoaching.selection": lambda: perimo.ForceCoaching(3, selection=[True]),
    "Kinematics.forward_kinematics": lambda: kin().forward_kinematics(np.zeros(6)),
    "Kinematics.forward_kinematics_batch": lambda: kin().forward_kinematics_batch(
        np.zeros((4, 6))
    ),
    "Kinematics.jacobian": lambda: kin().jacobian(np.zeros(8)),
    "Kinematics.inverse_kinematics": lambda: kin().inverse_kinematics(np.eye(3), Q7),
    "World.step_joint_position": lambda: world().step_joint_position(np.zeros(6)),
    "World.step_impedance": lambda: world().step_impedance([0, 0], [1, 0, 0, 0]),
    "World.set_external_force": lambda: world().set_external_force([1.0, 2.0]),
    "World.run_joint_position": lambda: world().run_joint_position(10, np.zeros(6)),
    "PushCoach.force_at_batch": lambda: perimo.PushCoach([PULSE]).force_at_batch([0, 1], [0]),
    "World.set_configuration": lambda: world().set_configuration(np.zeros(6)),
    "World.run_impedance": lambda: world().run_impedance(5, [0, 0], [1, 0, 0, 0]),
    "Kinematics.damped_pseudo_inverse": lambda: kin().damped_pseudo_inverse(np.zeros(6)),
    "Kinematics.map_task_to_joint": lambda: kin().map_task_to_joint(Q7, np.zeros(4)),
    "Kinematics.within_limits": lambda: kin().within_limits(np.zeros(3)),
    "Kinematics.clamp_to_limits": lambda: kin().clamp_to_limits(np.zeros(3)),
    "Skill.from_dmp-set_goal": lambda: perimo.Skill.from_dmp(dmp(2)).to_dmp().set_goal([0.0]),
}

DTYPE: dict[str, Callable[[], object]] = {
    "AdaptiveOscillator.run-text": lambda: perimo.AdaptiveOscillator().run(TEXT, 0.002),
    "PeriodicDmp.set_goal-complex": lambda: dmp().set_goal(COMPLEX),
    "PeriodicDmp.step-text": lambda: dmp().step(0.002, coupling=TEXT),
    "Ilwr.update_imitation-object": lambda: ilwr().update_imitation(
        dmp(), np.array([None, None, None]), [0, 0, 0], [0, 0, 0]
    ),
    "Learner.learn-complex": lambda: perimo.Learner(3, 10).learn(np.zeros((5, 3), complex), 0.002),
    "ForceCoaching.error-text": lambda: perimo.ForceCoaching().error(TEXT),
    "PositionErrorCoaching.error-complex": lambda: perimo.PositionErrorCoaching().error(
        COMPLEX, COMPLEX
    ),
    "MarkerField.error-text": lambda: perimo.MarkerField().error(TEXT, [[0, 0, 0]]),
    "GestureFrame-complex": lambda: frame(left_wrist=COMPLEX),
    "JointSpaceMap.map-text": lambda: perimo.JointSpaceMap(kin()).map(Q7, TEXT),
    "apply_coaching-complex": lambda: perimo.apply_coaching(dmp(), ilwr(), COMPLEX),
    "Kinematics.jacobian-text": lambda: kin().jacobian(np.array(list("abcdefg"))),
    "World.set_external_force-text": lambda: world().set_external_force(TEXT),
    "ForceAdaptation.update-complex": lambda: perimo.ForceAdaptation(3).update(
        dmp(), ilwr(), COMPLEX, [0, 0, 0], 0.002
    ),
}

NON_FINITE: dict[str, Callable[[], object]] = {
    "AdaptiveOscillator.step": lambda: perimo.AdaptiveOscillator().step(NAN, 0.002),
    "AdaptiveOscillator.run": lambda: perimo.AdaptiveOscillator().run([0.0, NAN], 0.002),
    "PeriodicDmp": lambda: perimo.PeriodicDmp(2, 10, NAN),
    "PeriodicDmp.step": lambda: dmp().step(NAN),
    "PeriodicDmp.set_state": lambda: dmp(2).set_state([NAN, 0], [0, 0]),
    "PeriodicDmp.set_frequency": lambda: dmp().set_frequency(NAN),
    "Ilwr.update_with_error": lambda: ilwr().update_with_error(dmp(), 0, NAN),
    "Learner.update": lambda: perimo.Learner(2, 10).update([NAN, 0], 0.002),
    "learn_offline": lambda: perimo.learn_offline(
        np.arange(10.0), np.where(np.eye(10, 2) > 0, NAN, 0.0)
    ),
    "ForceAdaptation.update": lambda: perimo.ForceAdaptation(3).update(
        dmp(), ilwr(), [0, 0, NAN], [0, 0, 6], 0.002
    ),
    "ForceCoaching": lambda: perimo.ForceCoaching(3, k_l=NAN),
    "ForceCoaching.error": lambda: perimo.ForceCoaching().error([NAN, 0, 0]),
    "PositionErrorCoaching.error": lambda: perimo.PositionErrorCoaching().error(
        [0, 0, 0], [NAN, 0, 0]
    ),
    "MarkerField": lambda: perimo.MarkerField(range=NAN),
    "MarkerField.error": lambda: perimo.MarkerField().error([NAN, 0, 0], np.zeros((2, 3))),
    "GestureConfig": lambda: perimo.GestureConfig(beta=NAN),
    "GestureFrame": lambda: frame(right_elbow=[0, NAN, 0]),
    "gesture_coupling": lambda: perimo.gesture_coupling(
        perimo.GestureConfig(), frame(), [0.6, 0, 0.1], [NAN, 0, 0]
    ),
    "JointSpaceMap": lambda: perimo.JointSpaceMap(kin(), damping=NAN),
    "JointSpaceMap.map": lambda: perimo.JointSpaceMap(kin()).map(Q7, [NAN, 0, 0]),
    "apply_coaching": lambda: perimo.apply_coaching(dmp(), ilwr(), [0, NAN, 0]),
    "Kinematics.forward_kinematics": lambda: kin().forward_kinematics(np.full(7, NAN)),
    "World": lambda: perimo.World(rate_hz=NAN),
    "World.step_joint_position": lambda: world().step_joint_position(np.full(7, NAN)),
    "Surface.flat": lambda: perimo.Surface.flat(NAN),
    "Demonstrator": lambda: perimo.Demonstrator(frequency_hz=NAN),
    "PeriodicDmp.set_amplitude": lambda: dmp(2).set_amplitude([1.0, NAN]),
    "Ilwr.fit": lambda: ilwr(1).fit(
        dmp(1), np.zeros(5), np.full(5, NAN), np.zeros(5), np.zeros(5)
    ),
    "ForceAdaptation.run": lambda: perimo.ForceAdaptation(3).run(
        dmp(), ilwr(), np.full((5, 3), NAN), [0, 0, 6], 0.002
    ),
    "Kinematics.jacobian": lambda: kin().jacobian(np.full(7, NAN)),
    "World.step_impedance": lambda: world().step_impedance([NAN, 0, 0], [1, 0, 0, 0]),
    "World.set_external_force": lambda: world().set_external_force([NAN, 0, 0]),
    "Surface.tilted": lambda: perimo.Surface.tilted(0.1, angle_x_rad=NAN),
    "Demonstrator.record": lambda: perimo.Demonstrator().record(NAN),
    "PushCoach.force_at": lambda: perimo.PushCoach([PULSE]).force_at(NAN, 0.0),
    "PushCoach.force_at_batch": lambda: perimo.PushCoach([PULSE]).force_at_batch([0.0], [NAN]),
    "MarkerField.error-markers": lambda: perimo.MarkerField().error(
        [0, 0, 0], [[0, NAN, 0], [0, 0, 0]]
    ),
    "run_wipe": lambda: perimo.run_wipe(force=NAN),
    "run_fig2": lambda: perimo.run_fig2(frequency_hz=NAN),
}

NEGATIVE: dict[str, Callable[[], object]] = {
    "PeriodicDmp-dof": lambda: perimo.PeriodicDmp(-1, 10, 6.0),
    "PeriodicDmp-n_kernels": lambda: perimo.PeriodicDmp(2, -5, 6.0),
    "PeriodicDmp.rollout": lambda: dmp().rollout(0.002, -1),
    "PeriodicDmp.rollout_periods": lambda: dmp().rollout_periods(-1, 0.002),
    "PeriodicDmp.limit_cycle": lambda: dmp().limit_cycle(-1),
    "PeriodicDmp.forcing_at": lambda: dmp().forcing_at(-1, 0.0),
    "Ilwr": lambda: perimo.Ilwr(-1, 10),
    "Ilwr.update_with_error": lambda: ilwr().update_with_error(dmp(), -1, 0.1),
    "Learner": lambda: perimo.Learner(2, -1),
    "learn_offline": lambda: perimo.learn_offline(np.arange(10.0), np.zeros((10, 1)), -3),
    "ForceAdaptation": lambda: perimo.ForceAdaptation(-1),
    "ForceCoaching": lambda: perimo.ForceCoaching(-1),
    "PositionErrorCoaching": lambda: perimo.PositionErrorCoaching(-2),
    "GestureConfig": lambda: perimo.GestureConfig(-3),
    "World-substeps": lambda: perimo.World(substeps=-1),
    "World-seed": lambda: perimo.World(seed=-1),
    "World.run_joint_position": lambda: world().run_joint_position(-1, Q7),
    "World.run_impedance": lambda: world().run_impedance(-1, [0.5, 0, 0.3], [1, 0, 0, 0]),
    "World-solver_iterations": lambda: perimo.World(solver_iterations=-2),
    "PushCoach-last_period": lambda: perimo.PushCoach([PULSE], last_period=-1),
    "Ilwr.update_imitation_dof": lambda: ilwr().update_imitation_dof(dmp(), -1, 0.0, 0.0, 0.0),
    "Ilwr.forcing_target": lambda: perimo.Ilwr.forcing_target(dmp(), -1, 0.0, 0.0, 0.0),
    "Demonstrator-seed": lambda: perimo.Demonstrator(seed=-1),
    "PushCoach-first_period": lambda: perimo.PushCoach([PULSE], first_period=-1),
    "run_wipe-periods": lambda: perimo.run_wipe(periods=-1),
    "run_wipe-seed": lambda: perimo.run_wipe(seed=-1),
    "run_fig2-periods": lambda: perimo.run_fig2(periods=-1),
    "run_fig2-n_kernels": lambda: perimo.run_fig2(n_kernels=-1),
}


def _cases(table: dict[str, Callable[[], object]]) -> list[object]:
    return [pytest.param(call, id=name) for name, call in table.items()]


@pytest.mark.parametrize("call", _cases(SHAPE))
def test_wrong_shape_raises_shape_error(call: Callable[[], object]) -> None:
    with pytest.raises(perimo.ShapeError):
        call()


@pytest.mark.parametrize("call", _cases(DTYPE))
def test_wrong_dtype_raises_invalid_parameter(call: Callable[[], object]) -> None:
    with pytest.raises(perimo.InvalidParameterError):
        call()


@pytest.mark.parametrize("call", _cases(NON_FINITE))
def test_nan_raises_invalid_parameter(call: Callable[[], object]) -> None:
    with pytest.raises(perimo.InvalidParameterError):
        call()


@pytest.mark.parametrize("call", _cases(NEGATIVE))
def test_negative_size_raises_invalid_parameter(call: Callable[[], object]) -> None:
    with pytest.raises(perimo.InvalidParameterError, match="non-negative"):
        call()


def test_a_negative_size_names_the_argument() -> None:
    with pytest.raises(perimo.InvalidParameterError, match="`n_kernels`"):
        perimo.PeriodicDmp(2, -5, 6.0)
    with pytest.raises(perimo.InvalidParameterError, match="`steps`"):
        perimo.World().run_joint_position(-1, Q7)
