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


# ---- wrong types: a PerimoError naming the argument, never a bare TypeError ----

S = "1"  # a string where a number is expected

WRONG_TYPE: dict[str, tuple[Callable[[], object], str]] = {
    # The simulator, the surfaces, the people and the scenarios (sim.rs,
    # people.rs, controller.rs).
    "World-rate_hz": (lambda: perimo.World(rate_hz=S), "rate_hz"),
    "World-robot-int": (lambda: perimo.World(3), "robot"),
    "World-seed-float": (lambda: perimo.World(seed=1.5), "seed"),
    "World-urdf_path-int": (lambda: perimo.World(urdf_path=3), "urdf_path"),
    "World.run_joint_position-steps": (lambda: world().run_joint_position(3.0, Q7), "steps"),
    "World.run_impedance-damping_ratio": (
        lambda: world().run_impedance(3, [0.5, 0, 0.3], [0, 0, 0, 1], damping_ratio=S),
        "damping_ratio",
    ),
    "Surface.flat-height": (lambda: perimo.Surface.flat(S), "height"),
    "Surface.tilted-center": (lambda: perimo.Surface.tilted(0.1, center=(0.0,)), "center"),
    "Surface.sphere-radius": (lambda: perimo.Surface.sphere(None, 0.1), "radius"),
    "Surface.height_at-x": (lambda: perimo.Surface.flat(0.1).height_at(S, 0.0), "x"),
    "Demonstrator-frequency_hz": (lambda: perimo.Demonstrator(frequency_hz=S), "frequency_hz"),
    "Demonstrator-center": (lambda: perimo.Demonstrator(center=(0.5, 0.0)), "center"),
    "Demonstrator-pattern-int": (lambda: perimo.Demonstrator(pattern=1), "pattern"),
    "Demonstrator.record-duration_s": (lambda: perimo.Demonstrator().record(S), "duration_s"),
    "PushCoach-first_period": (lambda: perimo.PushCoach([PULSE], first_period=1.0), "first_period"),
    "run_wipe-periods": (lambda: perimo.run_wipe(periods=2.0), "periods"),
    "run_wipe-robot-int": (lambda: perimo.run_wipe(robot=7), "robot"),
    "run_wipe-force": (lambda: perimo.run_wipe(force=S), "force"),
    "run_wipe-allow_foreign_skill": (
        lambda: perimo.run_wipe(allow_foreign_skill="yes"), "allow_foreign_skill"
    ),
    "run_fig2-k_env": (lambda: perimo.run_fig2(k_env=S), "k_env"),
    "run_fig2-method-int": (lambda: perimo.run_fig2(method=3), "method"),
    # An object of the wrong class where a perimo class is expected.
    "World-surface": (lambda: perimo.World(surface="flat"), "surface"),
    "World.set_surface": (lambda: world().set_surface(0.2), "surface"),
    "gesture_coupling-config": (
        lambda: perimo.gesture_coupling(
            {}, perimo.GestureFrame([0, 0, 0], [0, 0, 1], [0, 0, 0], [0, 0, 1]), [0, 0, 0], [0, 0, 0]
        ),
        "config",
    ),
    "gesture_coupling-frame": (
        lambda: perimo.gesture_coupling(perimo.GestureConfig(), None, [0, 0, 0], [0, 0, 0]),
        "frame",
    ),
    "JointSpaceMap-kinematics": (lambda: perimo.JointSpaceMap("lwr.urdf"), "kinematics"),
    "Ilwr.forcing_target-dmp": (lambda: perimo.Ilwr.forcing_target(None, 0, 0, 0, 0), "dmp"),
    "PushCoach.force_at-t": (lambda: perimo.PushCoach([PULSE]).force_at(S, 0.0), "t"),
    "robot_urdf_path-int": (lambda: perimo.robot_urdf_path(4), "robot"),
    "PeriodicDmp-n_kernels-float": (lambda: perimo.PeriodicDmp(2, 25.0, 6.0), "n_kernels"),
    "PeriodicDmp-dof-str": (lambda: perimo.PeriodicDmp(S, 25, 6.0), "dof"),
    "PeriodicDmp-frequency_rad_s": (lambda: perimo.PeriodicDmp(2, 25, S), "frequency_rad_s"),
    "PeriodicDmp.step-dt": (lambda: dmp().step(S), "dt"),
    "PeriodicDmp.rollout-dt": (lambda: dmp().rollout(None, 10), "dt"),
    "PeriodicDmp.rollout-steps": (lambda: dmp().rollout(0.01, 10.0), "steps"),
    "PeriodicDmp.rollout_periods-periods": (lambda: dmp().rollout_periods(2.5, 0.01), "periods"),
    "PeriodicDmp.rollout_periods-dt": (lambda: dmp().rollout_periods(2, S), "dt"),
    "PeriodicDmp.limit_cycle-samples": (lambda: dmp().limit_cycle(100.0), "samples"),
    "PeriodicDmp.limit_cycle-settle_periods": (
        lambda: dmp().limit_cycle(100, settle_periods=S), "settle_periods"),
    "PeriodicDmp.forcing_at-dof": (lambda: dmp().forcing_at(0.0, 1.0), "dof"),
    "PeriodicDmp.forcing_at-phase": (lambda: dmp().forcing_at(0, S), "phase"),
    "PeriodicDmp.set_frequency": (lambda: dmp().set_frequency(S), "frequency_rad_s"),
    "PeriodicDmp.set_frequency-immediate": (
        lambda: dmp().set_frequency(6.0, immediate="yes"), "immediate"),
    "PeriodicDmp.set_goal-immediate": (lambda: dmp().set_goal([0, 0, 0], immediate=1), "immediate"),
    "PeriodicDmp.set_amplitude-immediate": (
        lambda: dmp().set_amplitude([1, 1, 1], immediate=None), "immediate"),
    "PeriodicDmp.phase": (lambda: setattr(dmp(), "phase", S), "phase"),
    "AdaptiveOscillator.step-y_demo": (lambda: perimo.AdaptiveOscillator().step(S, 0.01), "y_demo"),
    "AdaptiveOscillator.step-dt": (lambda: perimo.AdaptiveOscillator().step(0.0, S), "dt"),
    "AdaptiveOscillator.run-dt": (lambda: perimo.AdaptiveOscillator().run([0.0], None), "dt"),
    "Ilwr-dof": (lambda: perimo.Ilwr(2.0, 10), "dof"),
    "Ilwr-n_kernels": (lambda: perimo.Ilwr(2, S), "n_kernels"),
    "Ilwr.update_imitation_dof-dof": (
        lambda: ilwr().update_imitation_dof(dmp(), 0.5, 0.0, 0.0, 0.0), "dof"),
    "Ilwr.update_imitation_dof-y": (lambda: ilwr().update_imitation_dof(dmp(), 0, S, 0.0, 0.0), "y"),
    "Ilwr.update_imitation_dof-yd": (
        lambda: ilwr().update_imitation_dof(dmp(), 0, 0.0, S, 0.0), "yd"),
    "Ilwr.update_imitation_dof-ydd": (
        lambda: ilwr().update_imitation_dof(dmp(), 0, 0.0, 0.0, S), "ydd"),
    "Ilwr.update_with_error-dof": (lambda: ilwr().update_with_error(dmp(), S, 0.1), "dof"),
    "Ilwr.update_with_error-e": (lambda: ilwr().update_with_error(dmp(), 0, S), "e"),
    "Ilwr.forcing_target-dof": (
        lambda: perimo.Ilwr.forcing_target(dmp(), 1.0, 0.0, 0.0, 0.0), "dof"),
    "Ilwr.forcing_target-y": (lambda: perimo.Ilwr.forcing_target(dmp(), 0, S, 0.0, 0.0), "y"),
    "Learner-dof": (lambda: perimo.Learner(2.0, 10), "dof"),
    "Learner-n_kernels": (lambda: perimo.Learner(2, 10.0), "n_kernels"),
    "Learner.update-dt": (lambda: perimo.Learner(2, 10).update([0, 0], S), "dt"),
    "Learner.learn-dt": (lambda: perimo.Learner(2, 10).learn(np.zeros((5, 2)), None), "dt"),
    "learn_offline-n_kernels": (
        lambda: perimo.learn_offline(np.arange(10.0), np.zeros((10, 1)), n_kernels=25.0),
        "n_kernels"),
    "ForceAdaptation-dof": (lambda: perimo.ForceAdaptation(3.0), "dof"),
    "ForceAdaptation.update-dt": (
        lambda: perimo.ForceAdaptation(3).update(dmp(), ilwr(), [0, 0, 0], [0, 0, 0], S), "dt"),
    "ForceAdaptation.run-dt": (
        lambda: perimo.ForceAdaptation(3).run(dmp(), ilwr(), np.zeros((5, 3)), [0, 0, 0], S), "dt"),
    "ForceAdaptation.set_enabled-feedback": (
        lambda: perimo.ForceAdaptation(3).set_enabled(1, True), "feedback"),
    "ForceAdaptation.set_enabled-learning": (
        lambda: perimo.ForceAdaptation(3).set_enabled(True, S), "learning"),
    "ForceCoaching-dof": (lambda: perimo.ForceCoaching(3.0), "dof"),
    "PositionErrorCoaching-dof": (lambda: perimo.PositionErrorCoaching(S), "dof"),
    "GestureConfig-dof": (lambda: perimo.GestureConfig(3.5), "dof"),
    "JointSpaceMap-damping": (lambda: perimo.JointSpaceMap(kin(), damping=S), "damping"),
    "Kinematics.damped_pseudo_inverse-damping": (
        lambda: kin().damped_pseudo_inverse(Q7, damping=S), "damping"),
    "Kinematics.map_task_to_joint-damping": (
        lambda: kin().map_task_to_joint(Q7, np.zeros(6), damping=None), "damping"),
    "Kinematics-urdf_path": (lambda: perimo.Kinematics(3.0), "urdf_path"),
    "Kinematics-base_link": (lambda: perimo.Kinematics(str(KUKA_URDF), base_link=1), "base_link"),
    "Kinematics-tip_link": (lambda: perimo.Kinematics(str(KUKA_URDF), tip_link=None), "tip_link"),
    "Kinematics.from_urdf_string-xml": (
        lambda: perimo.Kinematics.from_urdf_string(None, "a", "b"), "xml"),
    "ForceAdaptation-method": (lambda: perimo.ForceAdaptation(3, 5), "method"),
    "Skill.load-path": (lambda: perimo.Skill.load(3), "path"),
    "Skill.save-path": (lambda: dmp().to_skill().save(None), "path"),
    "Skill.from_json-text": (lambda: perimo.Skill.from_json(3), "text"),
    "Skill.labels": (lambda: setattr(dmp().to_skill(), "labels", "abc"), "labels"),
    "read_demonstration_csv-path": (lambda: perimo.read_demonstration_csv(1.5), "path"),
    "RhythmicDmp-n_dims": (lambda: perimo.RhythmicDmp(2.0, 25), "n_dims"),
    "RhythmicDmp-n_kernels": (lambda: perimo.RhythmicDmp(2, 25.0), "n_kernels"),
    "RhythmicDmp-dt": (lambda: perimo.RhythmicDmp(2, 25, dt=S), "dt"),
    "RhythmicDmp.imitate-frequency_hz": (
        lambda: perimo.RhythmicDmp(1, 10).imitate(np.arange(10.0), np.zeros(10), frequency_hz=S),
        "frequency_hz"),
    "RhythmicDmp.open_loop-run_t": (lambda: _imitated().open_loop(run_t=S), "run_t"),
    "RhythmicDmp.open_loop-dt": (lambda: _imitated().open_loop(dt=[0.01]), "dt"),
    "RhythmicDmp.imitate_path-dt": (
        lambda: perimo.RhythmicDmp(1, 10).imitate_path(np.sin(np.arange(20.0)), dt=S), "dt"),
    "RhythmicDmp.rollout_tracks-timesteps": (
        lambda: _imitated().rollout_tracks(timesteps=10.0), "timesteps"),
}


def _imitated() -> perimo.RhythmicDmp:
    t = np.arange(0.0, 3.0, 0.01)
    return perimo.RhythmicDmp(1, 10).imitate(t, np.sin(TAU * t), frequency_hz=1.0)


TAU = 2.0 * math.pi


@pytest.mark.parametrize(
    "call,arg", [pytest.param(c, a, id=name) for name, (c, a) in WRONG_TYPE.items()]
)
def test_a_wrong_type_raises_invalid_parameter_naming_the_argument(
    call: Callable[[], object], arg: str
) -> None:
    with pytest.raises(perimo.PerimoError) as e:
        call()
    assert isinstance(e.value, perimo.InvalidParameterError), type(e.value)
    assert not isinstance(e.value, TypeError)
    assert f"`{arg}`" in str(e.value), str(e.value)


def test_n_kernels_25_0_is_an_invalid_parameter_error_not_a_type_error() -> None:
    """The issue's example."""
    t = np.arange(0, 20, 0.01)
    y = np.stack([np.sin(2 * np.pi * 0.8 * t), np.cos(2 * np.pi * 0.8 * t)], axis=1)
    with pytest.raises(perimo.InvalidParameterError, match="`n_kernels` must be an integer"):
        perimo.learn_offline(t, y, n_kernels=25.0)
    # Integers of any kind are fine, numpy's too.
    assert perimo.learn_offline(t, y, n_kernels=np.int64(25)).skill.n_kernels == 25
    dmp = perimo.PeriodicDmp(np.int32(2), 10, np.float32(6.0))
    assert dmp.dof == 2 and dmp.frequency_rad_s == 6.0


def test_a_demonstration_that_is_not_periodic_raises_convergence_error() -> None:
    t = np.arange(0.0, 20.0, 0.01)
    ramp = np.stack([0.1 * t, 0.05 * t], axis=1)  # a straight line: no period
    with pytest.raises(perimo.ConvergenceError, match="did not converge"):
        perimo.learn_offline(t, ramp)
    with pytest.raises(perimo.ConvergenceError):
        perimo.RhythmicDmp(2, 25).imitate(t, ramp)
    # Not an InvalidParameterError: the arguments were fine.
    with pytest.raises(perimo.PerimoError) as e:
        perimo.learn_offline(t, ramp)
    assert not isinstance(e.value, perimo.InvalidParameterError)
    # ... while an unusable demonstration (time not increasing) is one.
    with pytest.raises(perimo.InvalidParameterError):
        perimo.learn_offline(t[::-1], ramp)
