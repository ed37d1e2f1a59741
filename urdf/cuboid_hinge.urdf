<?xml version="1.0"?>
<!--
  Cube (side 0.07 m, 1 kg) turning on a revolute hinge about the z axis of
  `hinge_base`, its faces aligned with the hinge frame, which is placed in the
  scene by crocoddyl_cqdc.scenes.
  The hinge is revolute with limits that only make it effectively unbounded
  (a "continuous" joint would take nq = 2, (cos, sin), in Pinocchio); effort
  and velocity are required by URDF and unused.
  Pinocchio names the geometries "<link>_<index>": collision and visual "cuboid_0".
-->
<robot name="cuboid_hinge">
  <link name="hinge_base"/>
  <joint name="cuboid_hinge" type="revolute">
    <parent link="hinge_base"/>
    <child link="cuboid"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1000" upper="1000" effort="0" velocity="100"/>
  </joint>
  <link name="cuboid">
    <inertial>
      <mass value="1"/>
      <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>
    </inertial>
    <visual>
      <geometry><box size="0.07 0.07 0.07"/></geometry>
      <material name="object_blue"><color rgba="0.1 0.5 0.8 0.9"/></material>
    </visual>
    <collision>
      <geometry><box size="0.07 0.07 0.07"/></geometry>
    </collision>
  </link>
</robot>
