<?xml version="1.0"?>
<!--
  Universal Robots UR5e, written from the official DH table published by
  Universal Robots ("DH parameters for calculations of kinematics and
  dynamics", UR support article; UR5e row), standard DH, metres and radians:

    joint  d (m)    a (m)     alpha
    1      0.1625   0          pi/2
    2      0       -0.425      0
    3      0       -0.3922     0
    4      0.1333   0          pi/2
    5      0.0997   0         -pi/2
    6      0.0996   0          0

  theta offsets 0. Each link frame is the previous row's DH frame turned by
  its joint; the fixed flange joint carries row 6. Joint limits: +-360 deg
  (elbow +-180 deg), as in UR's own description files.
-->
<robot name="ur5e">
  <link name="base_link"/>
  <link name="link_1"/>
  <link name="link_2"/>
  <link name="link_3"/>
  <link name="link_4"/>
  <link name="link_5"/>
  <link name="link_6"/>
  <link name="flange"/>
  <joint name="joint_1" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link_1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="100" velocity="2"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <origin xyz="0 0 0.1625" rpy="1.5707963267948966 0 0"/>
    <parent link="link_1"/>
    <child link="link_2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="100" velocity="2"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <origin xyz="-0.425 0 0" rpy="0 0 0"/>
    <parent link="link_2"/>
    <child link="link_3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="2"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <origin xyz="-0.3922 0 0" rpy="0 0 0"/>
    <parent link="link_3"/>
    <child link="link_4"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="100" velocity="2"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <origin xyz="0 0 0.1333" rpy="1.5707963267948966 0 0"/>
    <parent link="link_4"/>
    <child link="link_5"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="100" velocity="2"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <origin xyz="0 0 0.0997" rpy="-1.5707963267948966 0 0"/>
    <parent link="link_5"/>
    <child link="link_6"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="100" velocity="2"/>
  </joint>
  <joint name="flange_joint" type="fixed">
    <origin xyz="0 0 0.0996" rpy="0 0 0"/>
    <parent link="link_6"/>
    <child link="flange"/>
  </joint>
</robot>
