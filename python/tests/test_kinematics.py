"""Kinematics: FK, Jacobian, J†, IK, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import perimo
from conftest import PLANAR_URDF


@pytest.fixture()
def kuka(kuka_urdf: Path) -> perimo.Kinematics:
    return perimo.Kinematics(kuka_urdf)


def test_kuka_chain_and_forward_kinematics(kuka: perimo.Kinematics) -> None:
    assert kuka.dof == 7
    assert kuka.joint_names == [f"joint_{i}" for i in range(1, 8)]
    assert kuka.base_link == "base_link" and kuka.tip_link == "tool_tip"
    assert kuka.joint_limits.shape == (7, 2)
    pose = kuka.forward_kinematics(np.zeros(7))
    assert pose.shape == (4, 4) and pose.dtype == np.float64
    # Straight up: 0.31 + 0.40 + 0.39 + 0.078 m flange + 0.085 m tool.
    assert pose[2, 3] == pytest.approx(1.263, abs=1e-12)
    assert np.array_equal(pose[3], [0.0, 0.0, 0.0, 1.0])


def test_planar_arm_from_a_string() -> None:
    arm = perimo.Kinematics.from_urdf_string(PLANAR_URDF, "base", "tip")
    q = [np.pi / 2, 0.0]
    assert np.allclose(arm.forward_kinematics(q)[:3, 3], [0.0, 0.5, 0.0], atol=1e-12)
    qdot = arm.map_task_to_joint(q, [-0.1, 0.0, 0.0])
    j = arm.jacobian(q)
    assert j.shape == (6, 2)
    assert j[0] @ qdot == pytest.approx(-0.1, abs=1e-12)


def test_jacobian_matches_finite_differences(kuka: perimo.Kinematics) -> None:
    q = np.array([0.3, -0.5, 0.2, 1.1, -0.4, 0.6, 0.1])
    j = kuka.jacobian(q)
    h = 1e-6
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = h
        dp = (kuka.forward_kinematics(q + dq)[:3, 3] - kuka.forward_kinematics(q - dq)[:3, 3]) / (2 * h)
        assert np.allclose(j[:3, i], dp, atol=1e-7)


def test_pseudo_inverse_and_batch(kuka: perimo.Kinematics) -> None:
    q = np.array([0.3, -0.5, 0.2, 1.1, -0.4, 0.6, 0.1])
    jp = kuka.damped_pseudo_inverse(q)
    assert jp.shape == (7, 6)
    # Away from singularities J J† = I (6x6) for the undamped pseudo-inverse.
    assert np.allclose(kuka.jacobian(q) @ jp, np.eye(6), atol=1e-9)
    qs = np.stack([q, np.zeros(7), -q])
    poses = kuka.forward_kinematics_batch(qs)
    assert poses.shape == (3, 4, 4)
    for k in range(3):
        assert np.array_equal(poses[k], kuka.forward_kinematics(qs[k]))
    assert kuka.within_limits(np.zeros(7))
    clamped = kuka.clamp_to_limits(np.full(7, 100.0))
    assert np.array_equal(clamped, kuka.joint_limits[:, 1])


def test_inverse_kinematics_round_trip(kuka: perimo.Kinematics) -> None:
    q_true = np.array([0.2, 0.4, -0.1, -1.2, 0.3, 0.5, -0.2])
    target = kuka.forward_kinematics(q_true)
    q, report = kuka.inverse_kinematics(target, q_true + 0.1)
    assert q.shape == (7,)
    assert report["position_error"] <= 1e-6 and report["orientation_error"] <= 1e-6
    assert np.allclose(kuka.forward_kinematics(q), target, atol=1e-5)
    q2, _ = kuka.inverse_kinematics(target, q_true + 0.1, position_only=True, max_iterations=200)
    assert np.allclose(kuka.forward_kinematics(q2)[:3, 3], target[:3, 3], atol=1e-6)


def test_kinematics_errors(kuka: perimo.Kinematics, tmp_path: Path) -> None:
    with pytest.raises(perimo.FileError) as info:
        perimo.Kinematics(tmp_path / "none.urdf")
    assert info.value.path == str(tmp_path / "none.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot")
    with pytest.raises(perimo.FileError):
        perimo.Kinematics(bad)
    with pytest.raises(perimo.InvalidParameterError, match="unknown frame `nope`"):
        perimo.Kinematics.from_urdf_string(PLANAR_URDF, "base", "nope")
    with pytest.raises(perimo.ShapeError, match=r"`q` must have shape \(7,\), got \(6,\)"):
        kuka.forward_kinematics(np.zeros(6))
    with pytest.raises(perimo.InvalidParameterError, match="non-finite"):
        kuka.jacobian([np.nan] * 7)
    with pytest.raises(perimo.ShapeError, match=r"`task` must have shape \(3,\) or \(6,\)"):
        kuka.map_task_to_joint(np.zeros(7), np.zeros(4))
    with pytest.raises(perimo.InvalidParameterError, match="damping"):
        kuka.damped_pseudo_inverse(np.zeros(7), -1.0)
    with pytest.raises(perimo.InvalidParameterError, match="homogeneous"):
        kuka.inverse_kinematics(np.ones((4, 4)), np.zeros(7))
    with pytest.raises(perimo.InvalidParameterError, match="unknown IK option"):
        kuka.inverse_kinematics(np.eye(4), np.zeros(7), tolerance=1.0)
    far = np.eye(4)
    far[:3, 3] = [5.0, 0.0, 0.0]  # out of reach
    with pytest.raises(perimo.ConvergenceError, match="did not converge") as conv:
        kuka.inverse_kinematics(far, np.zeros(7), max_iterations=5)
    assert conv.value.iterations >= 1 and conv.value.position_error > 3.0
