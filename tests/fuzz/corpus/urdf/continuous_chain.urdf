<robot name="chain">
  <link name="a"><visual><geometry><box size="1 2 3"/></geometry></visual></link>
  <link name="b"><visual><geometry><box size="1 1 1"/></geometry></visual></link>
  <link name="c"><visual><geometry><sphere radius="0.5"/></geometry></visual></link>
  <joint name="wheel" type="continuous"><parent link="a"/><child link="b"/><origin xyz="0 0 2"/><axis xyz="0 1 1"/></joint>
  <joint name="weld" type="floating"><parent link="b"/><child link="c"/><origin xyz="1 0 0" rpy="0.3 0.2 0.1"/></joint>
</robot>
