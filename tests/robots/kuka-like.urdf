<?xml version="1.0"?>
<!-- fpjax-6dof: the AIR of the source paper (Fig. 7): a 6-DoF arm on a 0.4 x 0.4 x 0.3 m base with a
     fiber placement head and a roller (radius 0.05 m, length 0.1 m). 1.74 m from the base's top to the
     roller's centre with every joint at zero (the arm upright): a low shoulder (0.1 m) and long links
     (0.7 m upper arm, 0.6 m forearm), so that one base beside a 1 m tool-path reaches both its ends. Conventions (docs/robot.md): the arm
     mounts on link base_top (the base's top centre, z up); the last link is roller: origin at the
     roller's centre, y along its axis, z the approach vector (from the head towards the part). -->
<robot name="kuka-like">
  <link name="base_top">
    <visual><origin xyz="0 0 -0.15"/><geometry><box size="0.4 0.4 0.3"/></geometry><material name="base"><color rgba="0.35 0.38 0.45 1"/></material></visual>
    <collision><origin xyz="0 0 -0.15"/><geometry><box size="0.4 0.4 0.3"/></geometry></collision>
  </link>
  <link name="link_1">
    <visual><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.11" length="0.1"/></geometry><material name="grey"><color rgba="0.75 0.75 0.78 1"/></material></visual>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="base_top"/><child link="link_1"/><origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1415926536" upper="3.1415926536" effort="100" velocity="1.0"/>  <!-- +-180 deg -->
  </joint>
  <link name="link_2">
    <visual><origin xyz="0 0 0.35"/><geometry><cylinder radius="0.08" length="0.7"/></geometry><material name="grey"><color rgba="0.75 0.75 0.78 1"/></material></visual>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/><child link="link_2"/><origin xyz="0.15 0 0.1"/><axis xyz="0 1 0"/>
    <limit lower="-1.9198621772" upper="1.9198621772" effort="100" velocity="1.0"/>  <!-- +-110 deg -->
  </joint>
  <link name="link_3">
    <visual><origin xyz="0 0 0.125"/><geometry><cylinder radius="0.075" length="0.25"/></geometry><material name="grey"><color rgba="0.75 0.75 0.78 1"/></material></visual>
  </link>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/><child link="link_3"/><origin xyz="0 0 0.7"/><axis xyz="0 1 0"/>
    <limit lower="-1.8325957146" upper="1.8325957146" effort="100" velocity="1.0"/>  <!-- +-105 deg -->
  </joint>
  <link name="link_4">
    <visual><origin xyz="0 0 0.175"/><geometry><cylinder radius="0.065" length="0.35"/></geometry><material name="grey"><color rgba="0.75 0.75 0.78 1"/></material></visual>
  </link>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/><child link="link_4"/><origin xyz="0 0 0.25"/><axis xyz="0 0 1"/>
    <limit lower="-3.0543261910" upper="3.0543261910" effort="100" velocity="1.0"/>  <!-- +-175 deg -->
  </joint>
  <link name="link_5">
    <visual><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.06" length="0.1"/></geometry><material name="grey"><color rgba="0.75 0.75 0.78 1"/></material></visual>
  </link>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/><child link="link_5"/><origin xyz="0 0 0.35"/><axis xyz="0 1 0"/>
    <limit lower="-1.7802358370" upper="1.7802358370" effort="100" velocity="1.0"/>  <!-- +-102 deg -->
  </joint>
  <link name="link_6">
    <visual><origin xyz="0 0 0.01"/><geometry><cylinder radius="0.05" length="0.02"/></geometry><material name="grey"><color rgba="0.75 0.75 0.78 1"/></material></visual>
  </link>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/><child link="link_6"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3.0543261910" upper="3.0543261910" effort="100" velocity="1.0"/>  <!-- +-175 deg -->
  </joint>
  <link name="head">
    <visual><origin xyz="0 0 0.08"/><geometry><box size="0.14 0.14 0.16"/></geometry><material name="head"><color rgba="0.9 0.55 0.2 1"/></material></visual>
    <visual><origin xyz="0 0.065 0.2"/><geometry><box size="0.03 0.02 0.08"/></geometry></visual>
    <visual><origin xyz="0 -0.065 0.2"/><geometry><box size="0.03 0.02 0.08"/></geometry></visual>
  </link>
  <joint name="head_mount" type="fixed">
    <parent link="link_6"/><child link="head"/><origin xyz="0 0 0.02"/>
  </joint>
  <link name="roller">
    <visual><origin rpy="1.5707963268 0 0"/><geometry><cylinder radius="0.05" length="0.1"/></geometry><material name="roller"><color rgba="0.15 0.15 0.15 1"/></material></visual>
    <collision><origin rpy="1.5707963268 0 0"/><geometry><cylinder radius="0.05" length="0.1"/></geometry></collision>
  </link>
  <joint name="roller_mount" type="fixed">
    <parent link="head"/><child link="roller"/><origin xyz="0 0 0.22"/>
  </joint>
</robot>
