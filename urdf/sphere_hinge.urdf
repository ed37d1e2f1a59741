<?xml version="1.0"?>
<!--
  Sphere (radius 0.06 m, 1 kg) turning on a revolute hinge about the z axis of
  `hinge_base`, placed in the scene by crocoddyl_cqdc.scenes.
  The hinge is revolute with limits that only make it effectively unbounded
  (a "continuous" joint would take nq = 2, (cos, sin), in Pinocchio); effort
  and velocity are required by URDF and unused.
  Pinocchio names the geometries "<link>_<index>": collision "sphere_0";
  visuals "sphere_0" (the ball) and "sphere_1" (a marker showing the rotation).
-->
<robot name="sphere_hinge">
  <link name="hinge_base"/>
  <joint name="sphere_hinge" type="revolute">
    <parent link="hinge_base"/>
    <child link="sphere"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1000" upper="1000" effort="0" velocity="100"/>
  </joint>
  <link name="sphere">
    <inertial>
      <mass value="1"/>
      <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>
    </inertial>
    <visual>
      <geometry><sphere radius="0.06"/></geometry>
      <material name="object_blue"><color rgba="0.1 0.5 0.8 0.9"/></material>
    </visual>
    <visual>
      <origin xyz="0.06 0 0"/>
      <geometry><box size="0.004 0.02 0.02"/></geometry>
      <material name="marker_red"><color rgba="0.8 0.2 0.2 1"/></material>
    </visual>
    <collision>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>
</robot>
