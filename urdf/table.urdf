<?xml version="1.0"?>
<!--
  Table: a fixed box of 0.5 x 0.5 m, 0.02 m thick along its z axis, with its
  frame at the centre of the box. Placed in the scene by crocoddyl_cqdc.scenes.
  Pinocchio names the geometries "<link>_<index>": collision and visual "table_0".
-->
<robot name="table">
  <link name="table">
    <visual>
      <geometry><box size="0.5 0.5 0.02"/></geometry>
      <material name="table_brown"><color rgba="0.87 0.72 0.53 1"/></material>
    </visual>
    <collision>
      <geometry><box size="0.5 0.5 0.02"/></geometry>
    </collision>
  </link>
</robot>
