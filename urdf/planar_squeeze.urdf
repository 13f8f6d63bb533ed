<?xml version="1.0"?>
<!-- The paper's 2-DoF planar manipulator (fig. 2): a revolute joint about z at the origin and
     a prismatic joint at (2, 1) sliding along -x, so that contacts at (0, 2) on link1 and
     (2, 2) on link2 give the J printed in section 5. Unit masses; the scene overrides inertia. -->
<robot name="planar_squeeze">
  <link name="base"/>
  <link name="link1">
    <inertial><origin xyz="0 1 0"/><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="-0.1 1.5 0"/><geometry><box size="0.2 1.0 0.2"/></geometry></collision>
  </link>
  <link name="link2">
    <inertial><origin xyz="0 0.5 0"/><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.1 1.0 0"/><geometry><box size="0.2 0.4 0.2"/></geometry></collision>
  </link>
  <joint name="theta" type="revolute">
    <parent link="base"/><child link="link1"/><origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14" upper="3.14" effort="100" velocity="10"/>
  </joint>
  <joint name="d" type="prismatic">
    <parent link="link1"/><child link="link2"/><origin xyz="2 1 0"/><axis xyz="-1 0 0"/>
    <limit lower="-1" upper="1" effort="100" velocity="1"/>
  </joint>
</robot>
