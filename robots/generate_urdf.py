#!/usr/bin/env python3
"""Writes the three perimo arm URDFs (kuka_lwr4, armar3_right_arm, cbi_right_arm).

The files are generated so that the three arms share one frame layout:
links base_link, link_1..link_7, flange, ft_sensor, sponge, tool_tip;
revolute joints joint_1..joint_7; fixed joints flange_joint, ft_sensor_joint,
sponge_joint, tool_tip_joint.  Inertias are those of solid cylinders / boxes
of the stated size and mass (hand formulas below), not identified values.

Run:  python3 robots/generate_urdf.py   (from the workspace root)
"""
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))


def cyl_inertia(m, r, length):
    """Solid cylinder along z: Ixx = Iyy = m(3r^2 + L^2)/12, Izz = m r^2 / 2."""
    ixx = m * (3 * r * r + length * length) / 12.0
    return ixx, ixx, m * r * r / 2.0


def box_inertia(m, x, y, z):
    """Solid box: Ixx = m(y^2 + z^2)/12 etc."""
    return (m * (y * y + z * z) / 12.0, m * (x * x + z * z) / 12.0, m * (x * x + y * y) / 12.0)


def f(v):
    r = repr(float(v))
    return r[:-2] if r.endswith(".0") else r


def link(name, mass, com_z, inertia, collision):
    """collision: list of (kind, params, origin_xyz)."""
    ixx, iyy, izz = inertia
    out = [f'  <link name="{name}">']
    if mass > 0:
        out.append("    <inertial>")
        out.append(f'      <origin xyz="0 0 {f(com_z)}" rpy="0 0 0"/>')
        out.append(f'      <mass value="{f(mass)}"/>')
        out.append(
            f'      <inertia ixx="{f(ixx)}" ixy="0" ixz="0" iyy="{f(iyy)}" iyz="0" izz="{f(izz)}"/>'
        )
        out.append("    </inertial>")
    for kind, params, xyz in collision:
        out.append("    <collision>")
        out.append(f'      <origin xyz="{" ".join(f(v) for v in xyz)}" rpy="0 0 0"/>')
        if kind == "cylinder":
            out.append(
                f'      <geometry><cylinder radius="{f(params[0])}" length="{f(params[1])}"/></geometry>'
            )
        elif kind == "box":
            out.append(f'      <geometry><box size="{" ".join(f(v) for v in params)}"/></geometry>')
        elif kind == "sphere":
            out.append(f'      <geometry><sphere radius="{f(params[0])}"/></geometry>')
        out.append("    </collision>")
    out.append("  </link>")
    return "\n".join(out)


def joint(name, kind, parent, child, xyz, rpy=(0, 0, 0), axis=None, limit=None, effort=100, vel=2.0):
    out = [f'  <joint name="{name}" type="{kind}">']
    out.append(f'    <parent link="{parent}"/>')
    out.append(f'    <child link="{child}"/>')
    out.append(f'    <origin xyz="{" ".join(f(v) for v in xyz)}" rpy="{" ".join(f(v) for v in rpy)}"/>')
    if axis is not None:
        out.append(f'    <axis xyz="{" ".join(f(v) for v in axis)}"/>')
    if limit is not None:
        out.append(
            f'    <limit lower="{f(limit[0])}" upper="{f(limit[1])}" effort="{f(effort)}" velocity="{f(vel)}"/>'
        )
    out.append("  </joint>")
    return "\n".join(out)


def tool(parts, flange_parent_xyz, flange_rpy):
    """The common tool: flange, wrist F/T sensor, mounting plate and sponge.

    flange (aluminium disc r 0.035 m, 0.01 m, 0.1 kg) -> ft_sensor frame 0.035 m
    beyond the flange (sensor body r 0.04 m, 0.035 m thick, 0.25 kg, like a
    typical 6-axis wrist sensor) -> sponge frame 0.01 m further (mounting plate
    included in the sponge link) -> sponge 0.08 x 0.05 x 0.04 m (0.05 kg) ->
    tool_tip at the centre of the uncompressed contact face, 0.04 m beyond.
    """
    parts.append(link("flange", 0.1, 0.005, cyl_inertia(0.1, 0.035, 0.01),
                      [("cylinder", (0.035, 0.01), (0, 0, 0.005))]))
    parts.append(link("ft_sensor", 0.25, -0.0175, cyl_inertia(0.25, 0.04, 0.035),
                      [("cylinder", (0.04, 0.035), (0, 0, -0.0175))]))
    parts.append(link("sponge", 0.05, 0.02, box_inertia(0.05, 0.08, 0.05, 0.04),
                      [("box", (0.08, 0.05, 0.04), (0, 0, 0.02))]))
    parts.append('  <link name="tool_tip"/>')
    parts.append(joint("flange_joint", "fixed", "link_7", "flange", flange_parent_xyz, flange_rpy))
    parts.append(joint("ft_sensor_joint", "fixed", "flange", "ft_sensor", (0, 0, 0.035)))
    parts.append(joint("sponge_joint", "fixed", "ft_sensor", "sponge", (0, 0, 0.01)))
    parts.append(joint("tool_tip_joint", "fixed", "sponge", "tool_tip", (0, 0, 0.04)))


def write(filename, header, robot_name, base, links, joints_spec, flange_xyz, flange_rpy):
    parts = ['<?xml version="1.0"?>', "<!--", header.strip("\n"), "-->", f'<robot name="{robot_name}">']
    parts.append(link("base_link", base[0], base[1], base[2], base[3]))
    for i, (m, com_z, inertia, coll) in enumerate(links, start=1):
        parts.append(link(f"link_{i}", m, com_z, inertia, coll))
    parent = "base_link"
    for i, (xyz, axis, lim, eff) in enumerate(joints_spec, start=1):
        parts.append(joint(f"joint_{i}", "revolute", parent, f"link_{i}", xyz, axis=axis, limit=lim, effort=eff))
        parent = f"link_{i}"
    tool(parts, flange_xyz, flange_rpy)
    parts.append("</robot>")
    with open(os.path.join(HERE, filename), "w") as fh:
        fh.write("\n".join(parts) + "\n")


D = math.radians

# ---------------------------------------------------------------- KUKA LWR-4
LWR_HEADER = """
KUKA LWR-4 (7-DOF) with the perimo sponge tool.  Written for perimo from
published kinematic data; generated by robots/generate_urdf.py.

Exact (published LWR-4 dimensions, as in the issue and KUKA's data sheet):
  base to joint 2 axis 0.31 m, joint 2 to joint 4 0.40 m, joint 4 to joint 6
  0.39 m, joint 6 to flange 0.078 m; limits +-170 deg on joints 1, 3, 5, 7 and
  +-120 deg on joints 2, 4, 6; joint axes z, y, z, y, z, y, z (zero
  configuration: arm straight up).
Approximations:
  * the split of 0.31 m into base (0.11 m) and link 1 (0.20 m), and the
    placement of the joint 3 and joint 5 axes half way along their segments;
  * masses (about 14 kg in total, of the order of the published 16 kg arm)
    and inertias (solid cylinders of radius 0.06 m); effort limits;
  * the tool: flange disc, a wrist force/torque sensor body (0.035 m thick,
    0.25 kg) and a 0.08 x 0.05 x 0.04 m sponge (see generate_urdf.py);
  * collision shapes are primitive cylinders, not the real covers.
"""
r = 0.06
lwr_links = [
    (2.7, 0.10, cyl_inertia(2.7, r, 0.20), [("cylinder", (r, 0.20), (0, 0, 0.10))]),
    (2.7, 0.10, cyl_inertia(2.7, r, 0.20), [("cylinder", (r, 0.20), (0, 0, 0.10))]),
    (2.5, 0.10, cyl_inertia(2.5, r, 0.20), [("cylinder", (r, 0.20), (0, 0, 0.10))]),
    (2.5, 0.10, cyl_inertia(2.5, r, 0.20), [("cylinder", (r, 0.20), (0, 0, 0.10))]),
    (1.7, 0.095, cyl_inertia(1.7, 0.055, 0.19), [("cylinder", (0.055, 0.19), (0, 0, 0.095))]),
    (1.6, 0.0, cyl_inertia(1.6, 0.05, 0.10), [("sphere", (0.06,), (0, 0, 0))]),
    (0.3, 0.04, cyl_inertia(0.3, 0.04, 0.078), [("cylinder", (0.04, 0.06), (0, 0, 0.045))]),
]
lwr_joints = [
    ((0, 0, 0.11), (0, 0, 1), (-D(170), D(170)), 176),
    ((0, 0, 0.20), (0, 1, 0), (-D(120), D(120)), 176),
    ((0, 0, 0.20), (0, 0, 1), (-D(170), D(170)), 100),
    ((0, 0, 0.20), (0, 1, 0), (-D(120), D(120)), 100),
    ((0, 0, 0.20), (0, 0, 1), (-D(170), D(170)), 100),
    ((0, 0, 0.19), (0, 1, 0), (-D(120), D(120)), 38),
    ((0, 0, 0.0), (0, 0, 1), (-D(170), D(170)), 38),
]
write("kuka_lwr4.urdf", LWR_HEADER, "kuka_lwr4",
      (5.0, 0.055, cyl_inertia(5.0, 0.08, 0.11), [("cylinder", (0.08, 0.11), (0, 0, 0.055))]),
      lwr_links, lwr_joints, (0, 0, 0.078), (0, 0, 0))


# ----------------------------------------------------------- ARMAR-III right arm
def human_arm(shoulder_y, upper, fore, hand, masses, radii, limits, efforts):
    """Human-like 7-DOF arm hanging along -z of base_link in zero configuration.

    Joint order: shoulder flexion (y), shoulder abduction (x), upper-arm
    rotation (z), elbow (y), forearm rotation (z), wrist (x), wrist (y)."""
    m1, m2, m3, m4, m5, m6, m7 = masses
    ru, rf = radii
    links = [
        (m1, 0.0, box_inertia(m1, 0.08, 0.08, 0.08), [("sphere", (0.06,), (0, 0, 0))]),
        (m2, 0.0, box_inertia(m2, 0.06, 0.06, 0.06), []),
        (m3, -upper / 2, cyl_inertia(m3, ru, upper), [("cylinder", (ru, upper * 0.7), (0, 0, -upper / 2))]),
        (m4, 0.0, box_inertia(m4, 0.06, 0.06, 0.06), [("sphere", (rf * 1.1,), (0, 0, 0))]),
        (m5, -fore / 2, cyl_inertia(m5, rf, fore), [("cylinder", (rf, fore * 0.7), (0, 0, -fore / 2))]),
        (m6, 0.0, box_inertia(m6, 0.04, 0.04, 0.04), []),
        (m7, -hand / 2, cyl_inertia(m7, 0.035, hand), [("cylinder", (0.035, hand * 0.6), (0, 0, -hand / 2))]),
    ]
    joints = [
        ((0, shoulder_y, 0), (0, 1, 0), limits[0], efforts[0]),
        ((0, 0, 0), (1, 0, 0), limits[1], efforts[1]),
        ((0, 0, 0), (0, 0, 1), limits[2], efforts[2]),
        ((0, 0, -upper), (0, 1, 0), limits[3], efforts[3]),
        ((0, 0, 0), (0, 0, 1), limits[4], efforts[4]),
        ((0, 0, -fore), (1, 0, 0), limits[5], efforts[5]),
        ((0, 0, 0), (0, 1, 0), limits[6], efforts[6]),
    ]
    return links, joints


ARMAR_HEADER = """
ARMAR-III right arm (7-DOF) with the perimo sponge tool, for perimo.
Generated by robots/generate_urdf.py.  base_link is the torso frame at
shoulder height (x forward, y left, z up); the arm hangs along -z in the
zero configuration.

From published descriptions of ARMAR-III (Asfour et al., Humanoids 2006;
Gams et al. 2016 section 5.4): 7 DOF per arm - shoulder 2 DOF plus upper-arm
rotation, elbow, forearm rotation and a 2-DOF wrist with a 6-axis
force/torque sensor at the wrist; position-controlled joints.
Approximations (not taken from a drawing of the robot):
  * all three shoulder axes intersect, the forearm rotation axis starts at
    the elbow and the two wrist axes intersect;
  * upper arm 0.311 m, forearm 0.276 m (human-like proportions), hand to
    flange 0.05 m, shoulder 0.23 m to the right of the torso centre;
  * joint limits, masses (about 6.8 kg per arm) and inertias (solid
    cylinders/boxes), effort limits;
  * the tool (flange, sensor body, sponge) is the common perimo tool;
  * collision shapes are primitive spheres and cylinders.
The sponge is held against the palm: flange_joint turns the tool frames by
-pi/2 about y so that the tool axis (+z of ft_sensor) is the palm normal
(-x of link_7), perpendicular to the forearm.
"""
links, joints = human_arm(
    -0.23, 0.311, 0.276, 0.05,
    (1.5, 0.8, 1.8, 0.8, 1.2, 0.3, 0.4), (0.045, 0.04),
    [(-D(170), D(100)), (-D(100), D(30)), (-D(120), D(120)), (-D(150), D(5)),
     (-D(160), D(160)), (-D(60), D(60)), (-D(60), D(60))],
    (60, 60, 30, 30, 10, 10, 10))
write("armar3_right_arm.urdf", ARMAR_HEADER, "armar3_right_arm",
      (10.0, 0.0, box_inertia(10.0, 0.2, 0.3, 0.3), [("box", (0.2, 0.3, 0.3), (0, 0, -0.2))]),
      links, joints, (0, 0, -0.05), (0, -math.pi / 2, 0))

# ------------------------------------------------------------- Sarcos CB-i right arm
CBI_HEADER = """
Sarcos / JST-ICORP CB-i humanoid, right arm (7-DOF) with the perimo sponge
tool, for perimo.  Generated by robots/generate_urdf.py.  base_link is the
torso frame at shoulder height (x forward, y left, z up); the arm hangs
along -z in the zero configuration.

THIS IS AN APPROXIMATION.  CB-i (Cheng et al. 2007) is a human-sized
hydraulic, torque-controlled humanoid whose arms have 7 DOF: shoulder
flexion/extension, abduction/adduction, humeral rotation, elbow, forearm
rotation and a 2-DOF wrist.  No kinematic drawing was used: the segment
lengths are those of an adult human arm (upper arm 0.30 m, forearm 0.27 m,
hand to flange 0.06 m, shoulder 0.21 m from the torso centre), the joint
limits are human ranges, and masses (about 7.6 kg) and inertias are
solid-cylinder estimates.  The tool (flange, sensor body, sponge) is the
common perimo tool; collision shapes are primitives.
The sponge is held against the palm: flange_joint turns the tool frames by
-pi/2 about y so that the tool axis (+z of ft_sensor) is the palm normal
(-x of link_7), perpendicular to the forearm.
"""
links, joints = human_arm(
    -0.21, 0.30, 0.27, 0.06,
    (1.5, 1.0, 2.0, 1.0, 1.3, 0.4, 0.4), (0.05, 0.045),
    [(-D(180), D(60)), (-D(120), D(20)), (-D(90), D(90)), (-D(145), D(5)),
     (-D(90), D(90)), (-D(70), D(70)), (-D(40), D(40))],
    (100, 100, 60, 60, 20, 20, 20))
write("cbi_right_arm.urdf", CBI_HEADER, "cbi_right_arm",
      (20.0, 0.0, box_inertia(20.0, 0.25, 0.35, 0.4), [("box", (0.25, 0.3, 0.4), (0, 0, -0.25))]),
      links, joints, (0, 0, -0.06), (0, -math.pi / 2, 0))


# --------------------------------------------------------------- home poses
def planar_ik(wx, wz, l1, l2, sign):
    """Two-link IK in the x-z plane, angles measured from +z about +y."""
    d2 = wx * wx + wz * wz
    c = (d2 - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    b = sign * math.acos(max(-1.0, min(1.0, c)))
    a = math.atan2(wx, wz) - math.atan2(l2 * math.sin(b), l1 + l2 * math.cos(b))
    return a, b


if __name__ == "__main__":
    tool_len = 0.035 + 0.01 + 0.04
    # LWR: shoulder at z 0.31, link direction (sin t, cos t); tool down: a+b+c = pi.
    cx, cz = 0.55, 0.15 + 0.05
    a, b = planar_ik(cx, cz + 0.078 + tool_len - 0.31, 0.40, 0.39, 1.0)
    print("lwr home", [0, a, 0, b, 0, math.pi - a - b, 0])
    # Human arms: home = shoulder flexion -30 deg, elbow -60 deg (forearm
    # horizontal, forward), wrist 0: the palm and the tool face down.
    for name, upper, fore, hand in (("armar", 0.311, 0.276, 0.05), ("cbi", 0.30, 0.27, 0.06)):
        a, b = math.radians(-30), math.radians(-60)
        x = upper * math.sin(-a) + fore + hand
        z = -upper * math.cos(a) - tool_len
        print(name, "home", [a, 0, 0, b, 0, 0, 0], "tip", (x, z), "centre z", z - 0.05)
