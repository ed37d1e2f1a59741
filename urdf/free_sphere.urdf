<?xml version="1.0"?>
<!--
  Sphere (radius 0.06 m, 1 kg) as a single link, to be loaded with a
  free-flyer root joint (pinocchio.JointModelFreeFlyer()).
  Pinocchio names the geometries "<link>_<index>": collision "sphere_0";
  visuals "sphere_0" (the ball) and "sphere_1" (a marker showing the rotation).
-->
<robot name="free_sphere">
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
