<robot name="m">
  <link name="a"><visual><geometry><mesh filename="package://pkg/meshes/a.stl" scale="0.001 0.001 0.001"/></geometry></visual></link>
  <link name="b"><collision><geometry><mesh filename="file:///nonexistent/b.obj"/></geometry></collision></link>
  <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="1 0 0"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>
</robot>
