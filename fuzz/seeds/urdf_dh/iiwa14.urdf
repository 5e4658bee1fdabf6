<?xml version="1.0"?>
<!--
  KUKA LBR iiwa 14 R820, written from its published dimensions (KUKA
  specification: 360 mm base to axis 2, 420 mm axis 2 to 4, 400 mm axis 4
  to 6, 126 mm axis 6 to the flange) as the standard DH table used in the
  literature for this arm (all a = 0), metres and radians:

    joint  d (m)   alpha
    1      0.36   -pi/2
    2      0       pi/2
    3      0.42    pi/2
    4      0      -pi/2
    5      0.40   -pi/2
    6      0       pi/2
    7      0.126   0

  theta offsets 0. Joint limits from the specification: +-170, +-120,
  +-170, +-120, +-170, +-120, +-175 degrees.
-->
<robot name="iiwa14">
  <link name="base_link"/>
  <link name="link_1"/>
  <link name="link_2"/>
  <link name="link_3"/>
  <link name="link_4"/>
  <link name="link_5"/>
  <link name="link_6"/>
  <link name="link_7"/>
  <link name="flange"/>
  <joint name="joint_1" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link_1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="100" velocity="2"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <origin xyz="0 0 0.36" rpy="-1.5707963267948966 0 0"/>
    <parent link="link_1"/>
    <child link="link_2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="100" velocity="2"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="link_2"/>
    <child link="link_3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="100" velocity="2"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <origin xyz="0 0 0.42" rpy="1.5707963267948966 0 0"/>
    <parent link="link_3"/>
    <child link="link_4"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="100" velocity="2"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <parent link="link_4"/>
    <child link="link_5"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="100" velocity="2"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <origin xyz="0 0 0.4" rpy="-1.5707963267948966 0 0"/>
    <parent link="link_5"/>
    <child link="link_6"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="100" velocity="2"/>
  </joint>
  <joint name="joint_7" type="revolute">
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="link_6"/>
    <child link="link_7"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0543261909900767" upper="3.0543261909900767" effort="100" velocity="2"/>
  </joint>
  <joint name="flange_joint" type="fixed">
    <origin xyz="0 0 0.126" rpy="0 0 0"/>
    <parent link="link_7"/>
    <child link="flange"/>
  </joint>
</robot>
