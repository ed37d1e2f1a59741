<?xml version="1.0"?>
<!--
  Valve: a capsule of radius 0.02 m and overall length 0.20 m (0.16 m between
  the centres of its end caps), 1 kg, lying along the y axis of its link, so
  perpendicular to the hinge, which turns about the z axis of `hinge_base`.
  The hinge frame is placed in the scene by crocoddyl_cqdc.scenes.
  The hinge is revolute with limits that only make it effectively unbounded
  (a "continuous" joint would take nq = 2, (cos, sin), in Pinocchio); effort
  and velocity are required by URDF and unused.
  URDF has no capsule element: Pinocchio turns the cylinder named in
  <collision_checking><capsule name=.../> into a coal.Capsule whose length is
  the cylinder length (distance between the cap centres). Other URDF readers
  see a cylinder of length 0.16 m.
  Pinocchio names the geometries "<link>_<index>": collision and visual "valve_0".
-->
<robot name="valve_hinge">
  <link name="hinge_base"/>
  <joint name="valve_hinge" type="revolute">
    <parent link="hinge_base"/>
    <child link="valve"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1000" upper="1000" effort="0" velocity="100"/>
  </joint>
  <link name="valve">
    <inertial>
      <mass value="1"/>
      <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>
    </inertial>
    <visual name="valve_capsule">
      <origin rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.02" length="0.16"/></geometry>
      <material name="object_blue"><color rgba="0.1 0.5 0.8 0.9"/></material>
    </visual>
    <collision name="valve_capsule">
      <origin rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.02" length="0.16"/></geometry>
    </collision>
    <collision_checking>
      <capsule name="valve_capsule"/>
    </collision_checking>
  </link>
</robot>
