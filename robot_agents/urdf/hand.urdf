<?xml version="1.0"?>
<!-- A five-fingered hand, one DOF per finger (seed 000 §V, the Harada hand).
     Palm up along z, fingers along +x; each finger is one link on a revolute
     joint that curls it up over the palm (0 open .. 1.6 rad closed). The thumb
     sits on the palm's side, pointing out, and swings up and over the palm. Fingers 4 and 5 are separate
     joints driven together by the controller. -->
<robot name="hand">
  <link name="palm">
    <inertial><origin xyz="0 0 0"/><mass value="0.4"/><inertia ixx="0.0004" iyy="0.0004" izz="0.0006" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><box size="0.09 0.075 0.02"/></geometry><material name="skin"><color rgba="0.9 0.75 0.65 1"/></material></visual>
    <collision><geometry><box size="0.09 0.075 0.02"/></geometry></collision>
    <!-- the heel of the hand: what a closing finger presses an object against -->
    <visual><origin xyz="-0.04 0 0.025"/><geometry><box size="0.01 0.075 0.03"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="-0.04 0 0.025"/><geometry><box size="0.01 0.075 0.03"/></geometry></collision>
  </link>
  <link name="f1_index">
    <inertial><origin xyz="0.035 0 0"/><mass value="0.03"/><inertia ixx="0.00001" iyy="0.00002" izz="0.00002" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.035 0 0.0"/><geometry><box size="0.07 0.016 0.016"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0.035 0 0.0"/><geometry><box size="0.07 0.016 0.016"/></geometry></collision>
  </link>
  <joint name="f1_index_joint" type="revolute">
    <parent link="palm"/><child link="f1_index"/>
    <origin xyz="0.045 0.027 0.01" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.6" effort="2.0" velocity="4.0"/>
    <dynamics damping="0.01"/>
  </joint>
  <link name="f2_middle">
    <inertial><origin xyz="0.0375 0 0"/><mass value="0.03"/><inertia ixx="0.00001" iyy="0.00002" izz="0.00002" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.0375 0 0.0"/><geometry><box size="0.075 0.016 0.016"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0.0375 0 0.0"/><geometry><box size="0.075 0.016 0.016"/></geometry></collision>
  </link>
  <joint name="f2_middle_joint" type="revolute">
    <parent link="palm"/><child link="f2_middle"/>
    <origin xyz="0.045 0.009 0.01" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.6" effort="2.0" velocity="4.0"/>
    <dynamics damping="0.01"/>
  </joint>
  <link name="f3_thumb">
    <inertial><origin xyz="0.0275 0 0"/><mass value="0.03"/><inertia ixx="0.00001" iyy="0.00002" izz="0.00002" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.0275 0 0.0"/><geometry><box size="0.055 0.016 0.016"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0.0275 0 0.0"/><geometry><box size="0.055 0.016 0.016"/></geometry></collision>
  </link>
  <joint name="f3_thumb_joint" type="revolute">
    <parent link="palm"/><child link="f3_thumb"/>
    <origin xyz="-0.015 0.0375 0.01" rpy="0 0 1.5708"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.6" effort="2.0" velocity="4.0"/>
    <dynamics damping="0.01"/>
  </joint>
  <link name="f4_ring">
    <inertial><origin xyz="0.035 0 0"/><mass value="0.03"/><inertia ixx="0.00001" iyy="0.00002" izz="0.00002" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.035 0 0.0"/><geometry><box size="0.07 0.016 0.016"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0.035 0 0.0"/><geometry><box size="0.07 0.016 0.016"/></geometry></collision>
  </link>
  <joint name="f4_ring_joint" type="revolute">
    <parent link="palm"/><child link="f4_ring"/>
    <origin xyz="0.045 -0.009 0.01" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.6" effort="2.0" velocity="4.0"/>
    <dynamics damping="0.01"/>
  </joint>
  <link name="f5_little">
    <inertial><origin xyz="0.03 0 0"/><mass value="0.03"/><inertia ixx="0.00001" iyy="0.00002" izz="0.00002" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.03 0 0.0"/><geometry><box size="0.06 0.016 0.016"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0.03 0 0.0"/><geometry><box size="0.06 0.016 0.016"/></geometry></collision>
  </link>
  <joint name="f5_little_joint" type="revolute">
    <parent link="palm"/><child link="f5_little"/>
    <origin xyz="0.045 -0.027 0.01" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.6" effort="2.0" velocity="4.0"/>
    <dynamics damping="0.01"/>
  </joint>
</robot>
