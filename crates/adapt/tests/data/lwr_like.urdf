<?xml version="1.0"?>
<!--
  A KUKA LWR-4-like arm for the kinematics tests of perimo-adapt (not the
  robot model of robots/). Kinematic numbers of the LWR-4: base to joint 2
  0.31 m (joint 1 at 0.11 m, joint 2 0.20 m above it), joint 2 to joint 4
  0.40 m, joint 4 to joint 6 0.39 m, joint 6 (= joint 7, spherical wrist) to
  the flange 0.078 m. Axes alternate z, y (joint 4 about -y). Limits +-170 deg
  on joints 1, 3, 5, 7 and +-120 deg on joints 2, 4, 6. Below the flange a
  force/torque sensor (mounted turned 45 deg about z), a sponge and the tool
  tip, joined by fixed joints. No inertia or geometry: kinematics only.
-->
<robot name="lwr_like">
  <link name="base_link"/>
  <link name="link_1"/>
  <link name="link_2"/>
  <link name="link_3"/>
  <link name="link_4"/>
  <link name="link_5"/>
  <link name="link_6"/>
  <link name="link_7"/>
  <link name="flange"/>
  <link name="ft_sensor"/>
  <link name="sponge"/>
  <link name="tool_tip"/>

  <joint name="joint_1" type="revolute">
    <origin xyz="0 0 0.11" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link_1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="176" velocity="1.92"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <origin xyz="0 0 0.20" rpy="0 0 0"/>
    <parent link="link_1"/>
    <child link="link_2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="176" velocity="1.92"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <origin xyz="0 0 0.20" rpy="0 0 0"/>
    <parent link="link_2"/>
    <child link="link_3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="100" velocity="2.23"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <origin xyz="0 0 0.20" rpy="0 0 0"/>
    <parent link="link_3"/>
    <child link="link_4"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="100" velocity="2.23"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <origin xyz="0 0 0.20" rpy="0 0 0"/>
    <parent link="link_4"/>
    <child link="link_5"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="100" velocity="3.56"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <origin xyz="0 0 0.19" rpy="0 0 0"/>
    <parent link="link_5"/>
    <child link="link_6"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="30" velocity="3.21"/>
  </joint>
  <joint name="joint_7" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="link_6"/>
    <child link="link_7"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="30" velocity="3.21"/>
  </joint>

  <joint name="flange_joint" type="fixed">
    <origin xyz="0 0 0.078" rpy="0 0 0"/>
    <parent link="link_7"/>
    <child link="flange"/>
  </joint>
  <joint name="ft_sensor_joint" type="fixed">
    <origin xyz="0 0 0.035" rpy="0 0 0.7853981633974483"/>
    <parent link="flange"/>
    <child link="ft_sensor"/>
  </joint>
  <joint name="sponge_joint" type="fixed">
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <parent link="ft_sensor"/>
    <child link="sponge"/>
  </joint>
  <joint name="tool_tip_joint" type="fixed">
    <origin xyz="0 0 0.03" rpy="0 0 0"/>
    <parent link="sponge"/>
    <child link="tool_tip"/>
  </joint>
</robot>
