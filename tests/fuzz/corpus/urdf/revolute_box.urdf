<?xml version="1.0"?>
<robot name="box">
  <link name="body"><visual><geometry><box size="1 1 1"/></geometry></visual></link>
  <link name="lid"><visual><origin xyz="0.5 0 0" rpy="0 0 0.1"/><geometry><box size="1 1 0.05"/></geometry></visual></link>
  <joint name="hinge" type="revolute">
    <parent link="body"/><child link="lid"/>
    <origin xyz="-0.5 0 0.5" rpy="1.5707963 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="2" effort="1" velocity="1"/>
  </joint>
</robot>
