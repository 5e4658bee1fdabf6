<?xml version="1.0"?>
<!--
  Franka Emika Panda, written from the official Denavit-Hartenberg table of
  the Franka Control Interface documentation ("Robot and interface
  specifications", modified DH after Craig: T = Rx(alpha) Tx(a) Rz(theta)
  Tz(d)), metres and radians:

    joint  a (m)     d (m)    alpha
    1      0         0.333    0
    2      0         0       -pi/2
    3      0         0.316    pi/2
    4      0.0825    0        pi/2
    5     -0.0825    0.384   -pi/2
    6      0         0        pi/2
    7      0.088     0        pi/2
    flange 0         0.107    0

  Joint i's origin is Rx(alpha) Tx(a) Tz(d) of its row. Joint limits from
  the same documentation.
-->
<robot name="panda">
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
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link_1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="100" velocity="2"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <parent link="link_1"/>
    <child link="link_2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" effort="100" velocity="2"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <parent link="link_2"/>
    <child link="link_3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="100" velocity="2"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="link_3"/>
    <child link="link_4"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" effort="100" velocity="2"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <parent link="link_4"/>
    <child link="link_5"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="100" velocity="2"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="link_5"/>
    <child link="link_6"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" effort="100" velocity="2"/>
  </joint>
  <joint name="joint_7" type="revolute">
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <parent link="link_6"/>
    <child link="link_7"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="100" velocity="2"/>
  </joint>
  <joint name="flange_joint" type="fixed">
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
    <parent link="link_7"/>
    <child link="flange"/>
  </joint>
</robot>
