<robot name="drawer">
  <link name="body"><collision><geometry><cylinder radius="0.4" length="1"/></geometry></collision></link>
  <link name="drawer"><visual><geometry><sphere radius="0.2"/></geometry></visual></link>
  <link name="knob"><visual><origin xyz="0 0 0.1"/><geometry><box size="0.1 0.1 0.1"/></geometry></visual></link>
  <link name="arm"><visual><geometry><box size="0.3 0.05 0.05"/></geometry></visual></link>
  <joint name="slide" type="prismatic">
    <parent link="body"/><child link="drawer"/>
    <origin xyz="0.5 0 0"/><axis xyz="1 0 0"/><limit lower="0" upper="0.4" effort="1" velocity="1"/>
  </joint>
  <joint name="follow" type="prismatic">
    <parent link="body"/><child link="knob"/>
    <axis xyz="0 0 1"/><limit lower="0" upper="1" effort="1" velocity="1"/>
    <mimic joint="slide" multiplier="2" offset="0.1"/>
  </joint>
  <joint name="bolt" type="fixed"><parent link="drawer"/><child link="arm"/></joint>
</robot>
