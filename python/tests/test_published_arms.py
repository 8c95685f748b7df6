"""Arms from their published, unmodified URDF files (example-robot-data,
fetched by scripts/fetch-test-robots into $PERIMO_TEST_ROBOTS): World and
run_wipe take them with their base and flange links."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

import perimo

ROBOTS = Path(
    os.environ.get(
        "PERIMO_TEST_ROBOTS",
        Path(__file__).resolve().parents[2]
        / "target/test-robots/cmeel.prefix/share/example-robot-data/robots",
    )
)
UR5 = (ROBOTS / "ur_description/urdf/ur5_robot.urdf", "base_link", "tool0")
JACO = (ROBOTS / "kinova_description/robots/kinova.urdf", "base", "j2s6s200_end_effector")


@pytest.fixture(scope="module", autouse=True)
def _robots() -> None:
    assert ROBOTS.is_dir(), f"no published arms at {ROBOTS}: run scripts/fetch-test-robots"


def test_world_places_a_six_joint_arm_with_the_tool_down() -> None:
    path, base, flange = JACO
    w = perimo.World(urdf_path=path, base_link=base, flange_link=flange)
    q = np.asarray(w.state.q)
    assert q.shape == (7,)
    assert q[6] == 0.0, "a 6-joint arm fills the first six entries"
    assert w.joint_limits.shape == (7, 2)
    assert np.isinf(w.joint_limits[0]).all(), "joint 1 of the Jaco 2 is continuous"


def test_run_wipe_on_a_published_arm_holds_the_force() -> None:
    path, base, flange = UR5
    r = perimo.run_wipe(
        robot=str(path), base_link=base, flange_link=flange, surface="flat", coach="none"
    )
    m = r.metrics
    assert m["robot"] == "ur5_robot"
    assert m["final"]["force_mean_error_n"] <= 0.5
    assert m["final"]["contact_fraction"] >= 0.99


def test_run_wipe_drives_a_six_joint_arm_by_joint_position() -> None:
    """``control="joint-position"``: a joint servo, the commands through IK."""
    path, base, flange = JACO
    r = perimo.run_wipe(
        robot=str(path),
        base_link=base,
        flange_link=flange,
        control="joint-position",
        surface="flat",
        coach="none",
        periods=5,
    )
    m = r.metrics
    assert m["final"]["force_mean_error_n"] <= 0.5
    assert m["final"]["contact_fraction"] >= 0.99
    with pytest.raises(perimo.InvalidParameterError, match="position-controlled"):
        perimo.run_wipe(
            robot=str(path), base_link=base, flange_link=flange, control="joint-position",
            coach="position-error",
        )


def test_bad_arm_arguments_are_named() -> None:
    path, base, flange = UR5
    with pytest.raises(perimo.InvalidParameterError, match="base_link and flange_link"):
        perimo.run_wipe(robot=str(path))
    with pytest.raises(perimo.InvalidParameterError, match="preset"):
        perimo.run_wipe(robot="kuka-lwr4", base_link="base_link")
    with pytest.raises(perimo.InvalidParameterError, match="tool_mount"):
        perimo.run_wipe(
            robot=str(path), base_link=base, flange_link=flange, tool_mount=[0, 0, float("nan"), 0, 0, 0]
        )
    with pytest.raises(perimo.InvalidParameterError, match="torque_impedance, joint_position"):
        perimo.run_wipe(robot=str(path), base_link=base, flange_link=flange, control="velocity")
    with pytest.raises(perimo.PerimoError, match="no_such_link"):
        perimo.run_wipe(robot=str(path), base_link=base, flange_link="no_such_link")
    with pytest.raises(perimo.PerimoError, match="does-not-exist"):
        perimo.World(urdf_path="/does-not-exist/arm.urdf", base_link="a", flange_link="b")


def test_world_takes_the_tool_mount_an_arm_needs() -> None:
    # Unitree's Z1: its flange frame has x along the wrist's axis; the
    # refusal names the mount along it, and World takes it (as run_wipe).
    z1 = ROBOTS / "z1_description/urdf/z1.urdf"
    with pytest.raises(perimo.PerimoError, match=r"across its last joint's axis \(\+x"):
        perimo.World(urdf_path=z1, base_link="link00", flange_link="link06")
    w = perimo.World(
        urdf_path=z1,
        base_link="link00",
        flange_link="link06",
        tool_mount=np.array([0.007, 0.0, 0.0, 0.0, np.pi / 2, 0.0]),
        package_dirs=[ROBOTS],
    )
    axis = np.asarray(w.state.tool_orientation)
    assert np.isfinite(axis).all()
    for _ in range(200):
        w.step_impedance(w.state.tool_position, w.state.tool_orientation)
    assert np.isfinite(np.asarray(w.state.q)).all()
    with pytest.raises(perimo.InvalidParameterError, match="tool_mount"):
        perimo.World(tool_mount=[0.0] * 6)
    with pytest.raises(perimo.ShapeError):
        perimo.World(urdf_path=z1, base_link="link00", flange_link="link06", tool_mount=[0.0] * 5)
