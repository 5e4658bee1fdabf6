<?xml version="1.0"?>
<!--
  PUMA 560, the arm of Dadashzadeh & Khaleghian, "Kinematic calibration and
  positioning-error compensation of a PUMA robot model", Modares Mechanical
  Engineering 15(13), 2015, table 1 (standard DH, converted to metres and
  radians):

    link  alpha   a (m)   d (m)
    1     -pi/2   0       0
    2      0      0.600   0
    3      pi/2   0.015   0.200
    4     -pi/2   0       0.500
    5      pi/2   0       0
    6      0      0       0

  All joint-angle offsets are 0. Each link frame here is the DH frame of the
  previous row turned by its joint (link_i = frame i-1 . Rz(q_i)), so the
  origin of joint i+1 is Tz(d_i) Tx(a_i) Rx(alpha_i) of row i, and the
  fixed flange joint carries row 6's (zero) transform: robocal converts this
  file back to exactly the table above with identity base and tool. Joints
  2 and 3 are parallel, so row 2 comes back as a Hayati row (beta = 0
  instead of d = 0).

  Joint limits: those of Corke's Robotics Toolbox mdl_puma560 (the toolbox
  the paper used), in radians: -160..160, -45..225, -225..45, -110..170,
  -100..100, -266..266 degrees.
-->
<robot name="puma560">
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
    <limit lower="-2.792526803190927" upper="2.792526803190927" effort="97.6" velocity="1.0"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <parent link="link_1"/>
    <child link="link_2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.7853981633974483" upper="3.9269908169872414" effort="186.4" velocity="1.0"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <origin xyz="0.6 0 0" rpy="0 0 0"/>
    <parent link="link_2"/>
    <child link="link_3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.9269908169872414" upper="0.7853981633974483" effort="89.4" velocity="1.0"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <origin xyz="0.015 0 0.2" rpy="1.5707963267948966 0 0"/>
    <parent link="link_3"/>
    <child link="link_4"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.9198621771937625" upper="2.9670597283903604" effort="24.2" velocity="1.0"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <origin xyz="0 0 0.5" rpy="-1.5707963267948966 0 0"/>
    <parent link="link_4"/>
    <child link="link_5"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7453292519943295" upper="1.7453292519943295" effort="20.1" velocity="1.0"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="link_5"/>
    <child link="link_6"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.642575810304916" upper="4.642575810304916" effort="21.3" velocity="1.0"/>
  </joint>
  <joint name="flange_joint" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="link_6"/>
    <child link="flange"/>
  </joint>
</robot>
