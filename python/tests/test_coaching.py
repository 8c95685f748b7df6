"""The coaching laws against hand computations of the paper's equations:
force (26), marker field (27), gestures (29)-(31), (33)-(36), position
error (32), joint space (37), and apply_coaching (25); and run_fig2 (§5.1)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import perimo

# ---- eq. (26) ----------------------------------------------------------------


def test_force_coaching_eq26_dead_band_includes_friction_of_the_contact() -> None:
    law = perimo.ForceCoaching()  # x, y coached; k_l 1; band 2 N + 0.7 |F_z|
    assert law.config == {
        "selection": [True, True, False],
        "k_l": 1.0,
        "deadband_n": 2.0,
        "friction_coefficient": 0.7,
    }
    # |F_z| = 6 N of contact: band = 2 + 0.7 * 6 = 6.2 N.
    e = law.error([10.0, -8.0, 6.0])
    np.testing.assert_allclose(e, [10.0 - 6.2, -8.0 + 6.2, 0.0], rtol=0, atol=1e-12)
    # Friction-sized forces do not coach.
    np.testing.assert_array_equal(law.error([6.0, -6.1, 6.0]), [0.0, 0.0, 0.0])


def test_force_coaching_eq26_gain_and_batch() -> None:
    law = perimo.ForceCoaching(3, k_l=0.5, deadband_n=1.0, friction_coefficient=0.0)
    f = np.array([[10.0, -8.0, 6.0], [0.5, 3.0, -20.0]])
    e = law.error(f)
    assert e.shape == (2, 3)
    np.testing.assert_allclose(e, [[4.5, -3.5, 0.0], [0.0, 1.0, 0.0]], atol=1e-12)
    # e_j = k_l F_j outside the band, exactly eq. (26) without a band.
    plain = perimo.ForceCoaching(2, k_l=0.02, deadband_n=0.0, friction_coefficient=0.0)
    np.testing.assert_allclose(plain.error([3.0, -4.0]), [0.06, -0.08], atol=1e-15)


# ---- eq. (32) ----------------------------------------------------------------


def test_position_error_coaching_eq32() -> None:
    law = perimo.PositionErrorCoaching()  # x only, gain 3000, dead band 2 mm
    desired = np.array([0.5, 0.0, 0.1])
    np.testing.assert_allclose(
        law.error(desired, [0.52, 0.03, 0.0]), [3000.0 * (0.02 - 0.002), 0.0, 0.0], atol=1e-9
    )
    np.testing.assert_allclose(
        law.error(desired, [0.48, 0.0, 0.1]), [-3000.0 * (0.02 - 0.002), 0.0, 0.0], atol=1e-9
    )
    np.testing.assert_array_equal(law.error(desired, [0.5015, 0.0, 0.1]), [0.0, 0.0, 0.0])
    both = perimo.PositionErrorCoaching(2, selection=[True, True], gain=2.0, deadband_m=0.0)
    e = both.error([[0.0, 0.0], [1.0, 1.0]], [[0.1, -0.2], [1.0, 1.5]])
    np.testing.assert_allclose(e, [[0.2, -0.4], [0.0, 1.0]], atol=1e-12)


# ---- eq. (27) ----------------------------------------------------------------


def eq27(p: float, marker1_higher: bool) -> float:
    sign = 1.0 if marker1_higher else -1.0
    return (sign * 0.001 / p**2 - 0.1) / 40.0


def test_marker_field_eq27_as_printed() -> None:
    field = perimo.MarkerField(gain=1.0)
    tool = np.zeros(3)
    m1, m2 = [0.05, 0.0, 0.01], [0.06, 0.0, 0.0]
    p = math.dist(m1, tool)  # the nearer marker
    assert math.isclose(field.error(tool, [m1, m2]), eq27(p, True), rel_tol=1e-12)
    # Marker 2 higher: the other branch (pull).
    m1b, m2b = [0.05, 0.0, 0.0], [0.06, 0.0, 0.01]
    pb = math.dist(m1b, tool)
    assert math.isclose(field.error(tool, [m1b, m2b]), eq27(pb, False), rel_tol=1e-12)
    # Outside the range (0.1 m): no error.
    assert field.error(tool, [[0.2, 0, 0.01], [0.3, 0, 0]]) == 0.0
    # Fewer than two markers: no error.
    assert field.error(tool, np.zeros((1, 3)) + 0.01) == 0.0
    assert field.error(tool, np.zeros((0, 3))) == 0.0
    # p is floored at min_distance (5 mm).
    assert math.isclose(
        field.error(tool, [[0.001, 0, 0.0005], [0.002, 0, 0]]), eq27(0.005, True), rel_tol=1e-12
    )


def test_marker_field_gain_scales() -> None:
    tool = [0.1, 0.2, 0.3]
    markers = [[0.13, 0.2, 0.31], [0.14, 0.2, 0.3]]
    one = perimo.MarkerField(gain=1.0).error(tool, markers)
    assert math.isclose(perimo.MarkerField().error(tool, markers), 100.0 * one, rel_tol=1e-12)


# ---- eqs. (29)-(31), (33)-(36) -------------------------------------------------


def coupling_by_hand(
    wrist: np.ndarray, elbow: np.ndarray, x: np.ndarray, xdot: np.ndarray, pull: bool,
    gamma: float = 10.0, eta: float = 10.0, r_m: float = 0.15, beta: float = -10.0 / math.pi,
    xi: float = 0.1,
) -> tuple[np.ndarray, float, float]:
    """Eqs. (29)-(31), (33)-(36) as printed, divided by the angle term's
    largest value over phi in [0, pi] (perimo's normalisation)."""
    pointing = (wrist - elbow) / np.linalg.norm(wrist - elbow)
    if pull:  # (34), (36)
        d = -pointing
        o = wrist - xi * d
    else:  # (33), (35)
        d = pointing
        o = wrist + xi * d
    r = float(np.linalg.norm(o - x))
    phi = math.acos(float(np.dot(o - x, xdot)) / (r * float(np.linalg.norm(xdot))))  # (30)
    s = 1.0 / (1.0 + math.exp(eta * (r - r_m)))  # (31)
    norm = math.exp(max(0.0, -beta * math.pi))
    return gamma * s * math.exp(-beta * phi) / norm * d, r, phi  # (29)


FAR = np.array([5.0, 5.0, 5.0])


@pytest.mark.parametrize(
    ("kind", "pull"),
    [
        (perimo.GestureKind.TWO_FINGER_PULL, True),
        (perimo.GestureKind.FIST_PUSH, False),
        ("two_finger_pull", True),
    ],
)
def test_gesture_coupling_left_hand(kind: object, pull: bool) -> None:
    cfg = perimo.GestureConfig()
    wrist, elbow = np.array([0.8, 0.05, 0.2]), np.array([1.0, 0.1, 0.35])
    x, xdot = np.array([0.62, 0.0, 0.15]), np.array([0.0, 0.1, 0.02])
    frame = perimo.GestureFrame(wrist, elbow, FAR, FAR + [0, 0, 1], kind=kind)
    c = perimo.gesture_coupling(cfg, frame, x, xdot)
    assert c is not None
    want, r, phi = coupling_by_hand(wrist, elbow, x, xdot, pull)
    np.testing.assert_allclose(c.c_y, want, rtol=1e-10)
    assert c.hand == perimo.Hand.LEFT
    assert c.pull is pull
    assert math.isclose(c.distance, r, rel_tol=1e-12)
    assert math.isclose(c.angle, phi, rel_tol=1e-12)


def test_gesture_coupling_right_hand_pushes_and_the_safety_limit_caps() -> None:
    wrist, elbow = np.array([0.7, -0.1, 0.2]), np.array([0.9, -0.2, 0.3])
    x, xdot = np.array([0.6, -0.05, 0.15]), np.array([0.1, 0.0, 0.0])
    frame = perimo.GestureFrame(FAR, FAR + [0, 0, 1], wrist, elbow, kind="fist_push")
    c = perimo.gesture_coupling(perimo.GestureConfig(), frame, x, xdot)
    assert c is not None and c.hand == perimo.Hand.RIGHT and not c.pull
    want, _, _ = coupling_by_hand(wrist, elbow, x, xdot, pull=False)
    np.testing.assert_allclose(c.c_y, want, rtol=1e-10)
    # The default safety limit (10 = gamma) is above the normalised field.
    assert perimo.GestureConfig().config["max_coupling"] == 10.0
    assert float(np.linalg.norm(c.c_y)) < 10.0
    # A lower limit caps the norm, same direction.
    n = float(np.linalg.norm(want))
    capped = perimo.gesture_coupling(perimo.GestureConfig(max_coupling=0.5 * n), frame, x, xdot)
    assert capped is not None
    np.testing.assert_allclose(capped.c_y, 0.5 * want, rtol=1e-10)


def pull_at(r: float) -> perimo.GestureFrame:
    """A two-finger pull whose field centre lies r from the tool at (0.5, 0, 0.1), along +y."""
    o = np.array([0.5, r, 0.1])
    wrist = o + [0.0, 0.1, 0.0]  # o_L = x_w - xi d_L, d_L = +y
    return perimo.GestureFrame(wrist, wrist + [0.0, 0.25, 0.0], FAR, FAR + [0, 0.3, 0], kind="two_finger_pull")


def test_the_field_keeps_the_shape_of_eqs_29_to_31() -> None:
    """||C_y|| falls with the distance as s(r)/s(0.1) of (31) and changes with
    the angle as exp(-beta phi) of (29): the normalisation is a constant."""
    cfg = perimo.GestureConfig()
    x = [0.5, 0.0, 0.1]
    away, towards, across = [0.0, -0.1, 0.0], [0.0, 0.1, 0.0], [0.1, 0.0, 0.0]

    def s(r: float) -> float:
        return 1.0 / (1.0 + math.exp(10.0 * (r - 0.15)))

    def strength(r: float, xdot: list[float]) -> float:
        c = perimo.gesture_coupling(cfg, pull_at(r), x, xdot)
        assert c is not None and c.pull and c.c_y[1] > 0.0
        assert math.isclose(c.distance, r, rel_tol=1e-12)
        return float(np.linalg.norm(c.c_y))

    near = strength(0.1, away)
    assert math.isclose(near, 10.0 * s(0.1), rel_tol=1e-9)  # gamma s(0.1), phi = pi
    for r in (0.3, 0.6, 1.0):
        ratio = strength(r, away) / near
        assert math.isclose(ratio, s(r) / s(0.1), rel_tol=1e-9), (r, ratio)
    # A hand 0.6 m away pulls with about 1 % of the pull at 0.1 m.
    assert strength(0.6, away) < 0.02 * near
    beta = -10.0 / math.pi
    for xdot, phi in ((towards, 0.0), (across, math.pi / 2)):
        ratio = strength(0.1, xdot) / near
        want = math.exp(-beta * phi) / math.exp(-beta * math.pi)
        assert math.isclose(ratio, want, rel_tol=1e-9), (phi, ratio, want)
    # Bounded by gamma s(0) even on the centre.
    assert strength(1e-3, away) <= 10.0 * s(0.0) + 1e-12


def test_tracked_hands_without_a_gesture_give_no_coupling() -> None:
    cfg = perimo.GestureConfig()
    frame = pull_at(0.1)
    assert perimo.gesture_coupling(cfg, frame, [0.5, 0.0, 0.1], [0.0, -0.1, 0.0]) is not None
    for hand in (None, "left", "right"):
        none = perimo.GestureFrame(
            frame.left_wrist, frame.left_elbow, frame.right_wrist, frame.right_elbow, kind="none", hand=hand
        )
        assert none.kind == perimo.GestureKind.NONE
        assert perimo.gesture_coupling(cfg, none, [0.5, 0.0, 0.1], [0.0, -0.1, 0.0]) is None


def test_the_named_gesturing_hand_is_the_active_one() -> None:
    # A right-hand fist 0.6 m from the tool; the left hand's positions are
    # zeros, nearer the tool (what a one-hand publisher leaves).
    cfg = perimo.GestureConfig()
    x = [0.5, 0.0, 0.1]
    zero = [0.0, 0.0, 0.0]
    wrist, elbow = [0.5, 0.6, 0.1], [0.5, 0.85, 0.1]
    unnamed = perimo.GestureFrame(zero, zero, wrist, elbow, kind="fist_push")
    assert unnamed.hand is None
    assert perimo.gesture_coupling(cfg, unnamed, x, zero) is None
    for hand in (perimo.Hand.RIGHT, "right", "Right"):
        named = perimo.GestureFrame(zero, zero, wrist, elbow, kind="fist_push", hand=hand)
        assert named.hand == perimo.Hand.RIGHT
        assert "hand=Hand.RIGHT" in repr(named)
        c = perimo.gesture_coupling(cfg, named, x, zero)
        assert c is not None and c.hand == perimo.Hand.RIGHT and not c.pull
        assert c.c_y[1] < 0.0
        assert math.isclose(c.distance, 0.5, rel_tol=1e-12)
    # Without a gesture: no field, whichever hand the frame names.
    none = perimo.GestureFrame(zero, zero, wrist, elbow, hand="right")
    assert perimo.gesture_coupling(cfg, none, x, zero) is None
    with pytest.raises(perimo.InvalidParameterError, match="hand"):
        perimo.GestureFrame(zero, zero, wrist, elbow, hand="middle")
    with pytest.raises(perimo.InvalidParameterError, match="hand"):
        perimo.GestureFrame(zero, zero, wrist, elbow, hand=3)


def test_gestures_that_are_no_field_give_none() -> None:
    cfg = perimo.GestureConfig()
    for kind in (perimo.GestureKind.ONE_FINGER_POINT, perimo.GestureKind.OPEN_HAND):
        frame = perimo.GestureFrame([0.8, 0, 0.2], [1, 0, 0.3], FAR, FAR + 1, kind=kind)
        assert perimo.gesture_coupling(cfg, frame, [0.6, 0, 0.15], [0, 0.1, 0]) is None
    with pytest.raises(perimo.InvalidParameterError, match="kind"):
        perimo.GestureFrame([0.8, 0, 0.2], [1, 0, 0.3], FAR, FAR + 1, kind="wave")


def test_gesture_config_defaults_are_the_papers() -> None:
    c = perimo.GestureConfig().config
    assert (c["gamma"], c["eta"], c["r_m"], c["xi_left"], c["xi_right"]) == (
        10.0, 10.0, 0.15, 0.1, 0.1
    )
    assert math.isclose(c["beta"], -10.0 / math.pi)
    with pytest.raises(perimo.InvalidParameterError):
        perimo.GestureConfig(2)  # the field is Cartesian


# ---- eq. (37) ----------------------------------------------------------------


def test_joint_space_map_eq37(kuka_urdf: Path) -> None:
    kin = perimo.Kinematics(str(kuka_urdf))
    q = np.array([0.1, 0.5, -0.2, -1.2, 0.3, 0.6, 0.0])
    c_y = np.array([0.3, -1.0, 0.5])
    jp = kin.jacobian(q)[:3]
    lam = 0.05
    m = perimo.JointSpaceMap(kin, damping=lam)
    want = jp.T @ np.linalg.solve(jp @ jp.T + lam**2 * np.eye(3), c_y)
    np.testing.assert_allclose(m.map(q, c_y), want, rtol=1e-9, atol=1e-12)
    # Undamped on a redundant arm: J C_q reproduces C_y.
    exact = perimo.JointSpaceMap(kin).map(q, c_y)
    np.testing.assert_allclose(jp @ exact, c_y, atol=1e-9)
    assert m.dof == 7 and m.damping == lam


# ---- eq. (25): the error feeds the regression ---------------------------------


def test_apply_coaching_changes_only_the_coached_dof_near_the_phase() -> None:
    dmp = perimo.PeriodicDmp(3, 20, 2.0 * math.pi)
    ilwr = perimo.Ilwr.for_dmp(dmp)
    dmp.phase = 1.0
    before = dmp.weights.copy()
    perimo.apply_coaching(dmp, ilwr, [0.0, 2.0, 0.0])
    after = dmp.weights
    changed = np.abs(after - before) > 0
    assert not changed[0].any() and not changed[2].any()
    assert changed[1].any()
    # Only kernels near phase 1.0 rad move (centres c_i = 2 pi i / N).
    centres = 2 * math.pi * np.arange(20) / 20
    moved = np.abs(after[1] - before[1])
    assert abs(centres[int(np.argmax(moved))] - 1.0) < 2 * math.pi / 20


# ---- §5.1, Fig. 2 ---------------------------------------------------------------


def test_fig2_every_method_beats_no_adaptation() -> None:
    none = perimo.run_fig2(None, periods=20)
    assert none["method"] is None
    assert none["position_rms"].shape == (20,)
    assert none["last_period"].shape[1] == 3
    for method in ("change-reference", "direct", "derived"):
        r = perimo.run_fig2(method, periods=20)
        assert r["method"] == method
        # After 20 periods each law has removed most of the error (Fig. 2).
        assert r["position_rms"][-1] < 0.1 * none["position_rms"][-1], method
        assert r["position_rms"][-1] < r["position_rms"][0], method
    with pytest.raises(perimo.InvalidParameterError, match="method"):
        perimo.run_fig2("pid")


def test_reprs_show_the_parameters(kuka_urdf: Path) -> None:
    cases: list[tuple[object, list[str]]] = [
        (perimo.ForceCoaching(k_l=0.5), ["k_l=0.5", "deadband_n=2.0", "selection=[True, True, False]"]),
        (perimo.PositionErrorCoaching(gain=10.0), ["gain=10.0", "deadband_m=0.002"]),
        (perimo.MarkerField(gain=1.0), ["range=0.1", "divisor=40.0", "gain=1.0"]),
        (perimo.GestureConfig(gamma=3.0), ["dof=3", "gamma=3.0", "r_m=0.15"]),
        (perimo.GestureFrame([1, 2, 3], [0, 0, 0], [0, 0, 1], [0, 0, 0], kind="fist_push"),
         ["left_wrist=[1.0, 2.0, 3.0]", "kind=GestureKind.FIST_PUSH"]),
        (perimo.JointSpaceMap(perimo.Kinematics(str(kuka_urdf)), 0.01), ["dof=7", "damping=0.01"]),
    ]
    for obj, parts in cases:
        r = repr(obj)
        assert r.startswith(type(obj).__name__), r
        for p in parts:
            assert p in r, (p, r)
    assert perimo.GestureKind.FIST_PUSH != perimo.GestureKind.OPEN_HAND
    assert perimo.GestureFrame([1, 2, 3], [0, 0, 0], [0, 0, 1], [0, 0, 0]).kind == (
        perimo.GestureKind.NONE
    )
