<?xml version="1.0"?>
<!-- A small differential-drive rover (seed 000 §V: a LANdroid-sized ground robot).
     Base frame: the midpoint of the wheel axle, x forward, z up (axle 0.06 m above ground).
     Deck 0.50 x 0.36 x 0.12 m, bottom 0.04 m and top 0.16 m above ground, centred 0.05 m
     behind the axle. The mass sits low (axle height) and 0.08 m behind the axle, so the
     weight rests on the two wheels (2/3) and the rear caster, and braking at the wheels'
     friction limit cannot pitch it forward; the front caster sits 5 mm up as a bumper.
     Its flat top lets another rover drive across it (the bridge task). -->
<robot name="rover">
  <link name="base">
    <inertial>
      <origin xyz="-0.08 0 0.0"/>
      <mass value="4.0"/>
      <inertia ixx="0.048" iyy="0.088" izz="0.127" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual><origin xyz="-0.05 0 0.04"/><geometry><box size="0.50 0.36 0.12"/></geometry>
      <material name="deck"><color rgba="0.85 0.55 0.15 1"/></material></visual>
    <collision><origin xyz="-0.05 0 0.04"/><geometry><box size="0.50 0.36 0.12"/></geometry></collision>
  </link>
  <link name="wheel_left">
    <inertial><mass value="0.3"/><inertia ixx="0.0003" iyy="0.0005" izz="0.0003" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.06" length="0.04"/></geometry>
      <material name="tyre"><color rgba="0.1 0.1 0.1 1"/></material></visual>
    <collision><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.06" length="0.04"/></geometry></collision>
  </link>
  <link name="wheel_right">
    <inertial><mass value="0.3"/><inertia ixx="0.0003" iyy="0.0005" izz="0.0003" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.06" length="0.04"/></geometry>
      <material name="tyre"/></visual>
    <collision><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.06" length="0.04"/></geometry></collision>
  </link>
  <link name="caster_rear">
    <contact><lateral_friction value="0.0"/><rolling_friction value="0.0"/><spinning_friction value="0.0"/></contact>
    <inertial><mass value="0.05"/><inertia ixx="0.00002" iyy="0.00002" izz="0.00002" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><sphere radius="0.03"/></geometry><material name="tyre"/></visual>
    <collision><geometry><sphere radius="0.03"/></geometry></collision>
  </link>
  <link name="caster_front">
    <contact><lateral_friction value="0.0"/><rolling_friction value="0.0"/><spinning_friction value="0.0"/></contact>
    <inertial><mass value="0.05"/><inertia ixx="0.00002" iyy="0.00002" izz="0.00002" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><sphere radius="0.03"/></geometry><material name="tyre"/></visual>
    <collision><geometry><sphere radius="0.03"/></geometry></collision>
  </link>
  <joint name="wheel_left_joint" type="continuous">
    <parent link="base"/><child link="wheel_left"/><origin xyz="0 0.15 0"/><axis xyz="0 1 0"/>
  </joint>
  <joint name="wheel_right_joint" type="continuous">
    <parent link="base"/><child link="wheel_right"/><origin xyz="0 -0.15 0"/><axis xyz="0 1 0"/>
  </joint>
  <joint name="caster_rear_joint" type="fixed">
    <parent link="base"/><child link="caster_rear"/><origin xyz="-0.24 0 -0.03"/>
  </joint>
  <joint name="caster_front_joint" type="fixed">
    <parent link="base"/><child link="caster_front"/><origin xyz="0.15 0 -0.025"/>
  </joint>
</robot>
