"""World, Surface, RobotState, Demonstrator, PushCoach, GestureCoach."""

from __future__ import annotations

import numpy as np
import pytest

import perimo

STATE_KEYS = {
    "time": (),
    "q": (7,),
    "qd": (7,),
    "tool_position": (3,),
    "tool_orientation": (4,),
    "tool_velocity": (6,),
    "wrench_base": (6,),
    "wrench_sensor": (6,),
    "wrench_true_base": (6,),
    "sponge_compression_m": (),
}


@pytest.fixture(scope="module")
def lwr() -> perimo.World:
    return perimo.World()


def test_world_defaults_and_state(lwr: perimo.World) -> None:
    assert lwr.robot == "kuka-lwr4" and lwr.rate_hz == 500.0 and lwr.dt == pytest.approx(0.002)
    assert lwr.surface == perimo.Surface.flat(0.15)
    assert lwr.urdf_path.endswith("kuka_lwr4.urdf")
    s = lwr.state
    assert isinstance(s, perimo.RobotState)
    for key, shape in STATE_KEYS.items():
        v = getattr(s, key)
        assert np.shape(v) == shape, key
    assert isinstance(s.in_contact, bool)
    assert np.allclose(s.q, lwr.home_configuration)
    assert lwr.joint_limits.shape == (7, 2)
    assert lwr.simulated_tool_tip_pose().shape == (4, 4)
    assert set(s.to_dict()) >= set(STATE_KEYS) | {"in_contact"}


def test_pressing_six_newtons_on_the_table() -> None:
    """The perimo-sim doctest from Python: compliant along z with 6 N feed-forward."""
    world = perimo.World()
    s = world.state
    rec = world.run_impedance(
        1500,
        s.tool_position,
        s.tool_orientation,
        stiffness=[1000, 1000, 0, 50, 50, 50],
        feedforward_wrench=[0, 0, -6, 0, 0, 0],
    )
    for key, shape in STATE_KEYS.items():
        assert rec[key].shape == (1500, *shape) and rec[key].dtype == np.float64, key
    assert rec["in_contact"].dtype == np.bool_ and rec["in_contact"][-1]
    assert rec["wrench_base"][-1, 2] == pytest.approx(6.0, abs=0.12)  # 2 %
    assert np.all(np.diff(rec["time"]) > 0) and rec["time"][-1] == pytest.approx(3.0)
    assert world.state.time == rec["time"][-1]


def _rotation_of_xyzw(q: np.ndarray) -> np.ndarray:
    """The rotation matrix of a unit quaternion in (x, y, z, w) order (scipy's formula)."""
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


@pytest.mark.parametrize("robot", ["kuka-lwr4", "armar3", "cbi"])
def test_quaternions_are_x_y_z_w(robot: str) -> None:
    """The state's quaternion is (x, y, z, w): read in that order it is the
    rotation of the tool frame, and fed back to the simulator it holds the tool."""
    world = perimo.World(robot, control="torque_impedance")
    home, limits = world.home_configuration, world.joint_limits
    turn = 0.25 * np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0])[: len(home)]
    world.set_configuration(np.clip(home + turn, limits[:, 0] + 0.05, limits[:, 1] - 0.05))
    s = world.state
    pose = world.simulated_tool_tip_pose()
    np.testing.assert_allclose(_rotation_of_xyzw(s.tool_orientation), pose[:3, :3], atol=1e-5)
    # Held at its own pose, the tool keeps its orientation; a (w, x, y, z)
    # reading of the same numbers would be another rotation and turn it.
    rec = world.run_impedance(200, s.tool_position, s.tool_orientation)
    turned = _rotation_of_xyzw(rec["tool_orientation"][-1]).T @ pose[:3, :3]
    angle = np.arccos(np.clip((np.trace(turned) - 1) / 2, -1, 1))
    assert angle < 0.02, f"{robot}: the tool turned by {angle:.3f} rad"


def test_per_step_and_batch_runs_agree_exactly() -> None:
    a, b = perimo.World("armar3"), perimo.World("armar3")
    q = a.home_configuration + 0.05
    rec = a.run_joint_position(40, q)
    for _ in range(40):
        b.step_joint_position(q)
    assert np.array_equal(b.state.q, rec["q"][-1])
    assert np.array_equal(b.state.wrench_base, rec["wrench_base"][-1])
    # Per-row targets: (steps, 7).
    qs = np.tile(a.home_configuration, (10, 1))
    assert a.run_joint_position(10, qs)["q"].shape == (10, 7)


def test_all_robots_build() -> None:
    for name, mode in [("kuka-lwr4", "TorqueImpedance"), ("armar3", "JointPosition"), ("cbi", "TorqueImpedance")]:
        w = perimo.World(name, perimo.Surface.none(), 250.0)
        assert w.robot == name and w.rate_hz == 250.0
        assert mode in w.config["control"]


def test_world_config_round_trip_and_options() -> None:
    w = perimo.World(
        "kuka_lwr4",
        perimo.Surface.tilted(0.15, 0.1, center=(0.55, 0.0)),
        1000.0,
        control="joint_position",
        sponge={"stiffness_n_per_m": 3000.0},
        sensor={"noise_std_n": 0.1},
        seed=5,
    )
    cfg = w.config
    assert cfg["sponge"]["stiffness_n_per_m"] == 3000.0 and cfg["sponge"]["friction"] == 0.5
    assert cfg["sensor"]["noise_std_n"] == 0.1 and cfg["seed"] == 5
    w2 = perimo.World.from_config(cfg)
    assert w2.config == cfg
    w.set_surface(perimo.Surface.none())
    assert w.surface == perimo.Surface.none()
    w.set_external_force([1.0, 0.0, 0.0])
    w.step_joint_position(w.home_configuration)
    w.set_configuration(w.home_configuration)
    w.reset()
    assert w.time == 0.0


def test_world_errors(lwr: perimo.World) -> None:
    with pytest.raises(perimo.InvalidParameterError, match="not one of kuka-lwr4, armar3, cbi"):
        perimo.World("r2d2")
    with pytest.raises(perimo.InvalidParameterError, match="rate_hz"):
        perimo.World(rate_hz=1.0)
    with pytest.raises(perimo.InvalidParameterError, match="unknown field"):
        perimo.World(sponge={"stiffness": 1.0})
    with pytest.raises(perimo.InvalidParameterError, match="control mode"):
        lwr.step_joint_position(lwr.home_configuration)
    with pytest.raises(perimo.ShapeError, match=r"`q` must have shape \(7,\)"):
        lwr.set_configuration(np.zeros(6))
    with pytest.raises(perimo.InvalidParameterError, match="limits"):
        lwr.set_configuration(np.full(7, 10.0))
    with pytest.raises(perimo.ShapeError, match=r"`position` must have shape \(3,\) or \(5, 3\)"):
        lwr.run_impedance(5, np.zeros((4, 3)), [1, 0, 0, 0])
    with pytest.raises(perimo.FileError):
        perimo.World(urdf_path="/nonexistent/arm.urdf")
    with pytest.raises(perimo.InvalidParameterError, match="finite"):
        lwr.set_external_force([np.nan, 0, 0])


def test_a_surface_through_the_arm_is_refused() -> None:
    # The LWR-4's tool starts at z = 0.2 m in its base frame: a table whose
    # height is taken from the floor (0.7 m) goes through the arm.
    with pytest.raises(perimo.InvalidParameterError, match=r"cuts through the arm's link `link_\d`"):
        perimo.World("kuka-lwr4", perimo.Surface.flat(0.7))
    w = perimo.World("kuka-lwr4", perimo.Surface.flat(0.15))
    with pytest.raises(perimo.InvalidParameterError, match="base frame"):
        w.set_surface(perimo.Surface.tilted(0.6, 0.1, 0.0, (0.55, 0.0)))
    assert w.surface.to_dict() == {"Flat": {"height": 0.15}}
    # Pressing into the sponge is allowed.
    perimo.World("kuka-lwr4", perimo.Surface.flat(0.22))
    # A sphere left at its default centre, the robot's base, names the fix.
    with pytest.raises(perimo.InvalidParameterError, match=r"give the surface that centre"):
        perimo.World("kuka-lwr4", perimo.Surface.sphere(0.3, 0.15))
    perimo.World("kuka-lwr4", perimo.Surface.sphere(0.3, 0.15, center=(0.55, 0.0)))


def test_surfaces() -> None:
    assert perimo.Surface.flat(0.2).height_at(1.0, 2.0) == 0.2
    assert perimo.Surface.none().height_at(0.0, 0.0) is None
    t = perimo.Surface.tilted(0.1, 0.0, 0.2, (0.5, 0.0))
    n = t.normal_at(0.5, 0.0)
    assert n is not None and n.shape == (3,) and np.linalg.norm(n) == pytest.approx(1.0)
    assert perimo.Surface.cylinder(0.3, 0.2).height_at(0.0, 0.0) == pytest.approx(0.2)
    assert perimo.Surface.sphere(0.3, 0.2).height_at(0.0, 0.0) == pytest.approx(0.2)
    assert perimo.Surface.step(0.1, 0.05, 0.5).height_at(0.6, 0.0) == pytest.approx(0.15)
    assert perimo.Surface.moving(0.1, 0.01, 4.0).height_at(0.0, 0.0, 1.0) == pytest.approx(0.11)
    assert perimo.Surface.flat(0.2).to_dict() == {"Flat": {"height": 0.2}}
    with pytest.raises(perimo.InvalidParameterError):
        perimo.Surface.flat(float("nan"))


def test_demonstrator_and_coaches() -> None:
    d = perimo.Demonstrator("figure_eight", (0.5, 0.0, 0.1), (0.05, 0.1), 1.2, noise_std_m=0.0, seed=1)
    times, pos, freqs = d.record(2.0)
    assert times.shape == (240,) and pos.shape == (240, 3)
    assert np.allclose(pos[10], d.true_position(times[10]))
    assert d.true_frequency_hz(0.0) == pytest.approx(1.2)
    assert d.sample(0.5).shape == (3,)
    with pytest.raises(perimo.InvalidParameterError, match="frequency_hz"):
        perimo.Demonstrator(frequency_hz=50.0)
    with pytest.raises(perimo.InvalidParameterError, match="pattern"):
        perimo.Demonstrator("zigzag")

    push = perimo.PushCoach(
        [{"direction": [0, 0, 2], "magnitude_n": 10.0, "phase_start": 0.25, "phase_end": 0.75}], 1, 3
    )
    two_pi = 2 * np.pi
    assert np.allclose(push.force_at(0.0, two_pi * 1.5), [0, 0, 10.0])  # mid-pulse, period 1
    assert np.allclose(push.force_at(0.0, two_pi * 0.5), 0.0)  # period 0: inactive
    forces = push.force_at_batch(np.zeros(3), two_pi * np.array([0.5, 1.5, 3.5]))
    assert forces.shape == (3, 3) and forces[1, 2] == pytest.approx(10.0)
    assert push.pulses[0]["magnitude_n"] == 10.0
    with pytest.raises(perimo.InvalidParameterError):
        perimo.PushCoach([{"direction": [0, 0, 0], "magnitude_n": 1, "phase_start": 0, "phase_end": 1}])

    coach = perimo.GestureCoach(
        [
            {
                "start_s": 1.0,
                "end_s": 2.0,
                "hand": "right",
                "gesture": "fist-push",
                "wrist": [0.8, 0.2, 0.1],
                "elbow": [1.0, 0.25, 0.0],
                "target": None,
            }
        ]
    )
    frame = coach.sample(1.5)
    # The frame is the coaching law's GestureFrame: one spelling of gesture
    # kinds and hands everywhere.
    assert frame["kind"] == "fist-push" and frame["hand"] == "right"
    assert frame["right_wrist"] == [0.8, 0.2, 0.1]
    assert coach.sample(3.0)["kind"] == "none" and coach.sample(3.0)["hand"] is None
    with pytest.raises(perimo.InvalidParameterError, match="gesture"):
        perimo.GestureCoach([{"start_s": 0.0}])
    # A hand that takes 0.5 s to reach its pose and to go back to rest.
    segments = coach.segments
    moving = perimo.GestureCoach(segments, move_s=0.5)
    assert moving.move_s == 0.5
    rest = moving.sample(0.5)["right_wrist"]
    halfway = np.array(moving.sample(1.25)["right_wrist"])
    assert moving.sample(1.25)["kind"] == "fist-push"
    assert np.allclose(halfway, (np.array(rest) + [0.8, 0.2, 0.1]) / 2)
    leaving = moving.sample(2.25)
    assert leaving["kind"] == "none" and leaving["hand"] == "right"
    assert moving.sample(2.5)["hand"] is None
    with pytest.raises(perimo.InvalidParameterError, match="move_s"):
        perimo.GestureCoach(segments, move_s=-1.0)


def test_robot_urdfs_are_compiled_in_and_found() -> None:
    """The wheel carries the robots' URDFs, so World() works where the
    source tree is gone; they equal the files in robots/."""
    from pathlib import Path

    from conftest import ROBOTS

    for name, file in [("kuka_lwr4", "kuka_lwr4.urdf"), ("armar3", "armar3_right_arm.urdf"), ("cbi", "cbi_right_arm.urdf")]:
        assert perimo._core._embedded_urdf(name) == (ROBOTS / file).read_text()
        path = Path(perimo.robot_urdf_path(name))
        assert path.is_file() and path.name == file
    assert perimo.Kinematics(perimo.robot_urdf_path("cbi")).dof == 7
    with pytest.raises(perimo.InvalidParameterError, match="not one of kuka-lwr4, armar3, cbi"):
        perimo.robot_urdf_path("r2d2")
