<?xml version="1.0"?>
<!-- ur-like: a test arm with a UR-style offset wrist (joints 2, 3 and 4 parallel; joint 5 across them;
     joint 6 offset from joint 5's axis): no spherical wrist, so fpjax plans it with the numerical inverse
     kinematics. Lengths close to fpjax-6dof's (0.7 m upper arm, 0.6 m forearm) so that it reaches the
     built-in parts. At zero joints the arm is upright and the roller points along base_top's +y. -->
<robot name="ur-like">
  <link name="base_top">
    <collision><origin xyz="0 0 -0.15"/><geometry><box size="0.4 0.4 0.3"/></geometry></collision>
  </link>
  <link name="link_1"/>
  <joint name="joint_1" type="revolute">
    <parent link="base_top"/><child link="link_1"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3.1415926536" upper="3.1415926536" effort="100" velocity="1.0"/>
  </joint>
  <link name="link_2"/>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/><child link="link_2"/><origin xyz="0 0.13 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.9198621772" upper="1.9198621772" effort="100" velocity="1.0"/>
  </joint>
  <link name="link_3"/>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/><child link="link_3"/><origin xyz="0 -0.1 0.7"/><axis xyz="0 1 0"/>
    <limit lower="-2.6179938780" upper="2.6179938780" effort="100" velocity="1.0"/>
  </joint>
  <link name="link_4"/>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/><child link="link_4"/><origin xyz="0 0 0.6"/><axis xyz="0 1 0"/>
    <limit lower="-3.1415926536" upper="3.1415926536" effort="100" velocity="1.0"/>
  </joint>
  <link name="link_5"/>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/><child link="link_5"/><origin xyz="0 0.1 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1415926536" upper="3.1415926536" effort="100" velocity="1.0"/>
  </joint>
  <link name="link_6"/>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/><child link="link_6"/><origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>
    <limit lower="-3.1415926536" upper="3.1415926536" effort="100" velocity="1.0"/>
  </joint>
  <link name="head"/>
  <joint name="head_mount" type="fixed">
    <parent link="link_6"/><child link="head"/><origin xyz="0 0.05 0" rpy="-1.5707963268 0 0"/>
  </joint>
  <link name="roller">
    <collision><origin rpy="1.5707963268 0 0"/><geometry><cylinder radius="0.05" length="0.1"/></geometry></collision>
  </link>
  <joint name="roller_mount" type="fixed">
    <parent link="head"/><child link="roller"/><origin xyz="0 0 0.22"/>
  </joint>
</robot>
