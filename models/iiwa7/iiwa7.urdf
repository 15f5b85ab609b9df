<?xml version="1.0"?>
<!--
  KUKA LBR iiwa 7 R800 for fl_drake.
  Written from the numbers of the Drake iiwa7 set (iiwa_description/sdf/iiwa7_no_collision.sdf) as tabulated in
  shared/reference/robot-parameters.md, sections 1.1 (kinematics), 1.2 (limits) and 1.3 (inertial parameters).
  Angles pi/2 and pi are written at full precision. Geometry is primitive (cylinders, spheres) so that the model
  loads offline; it references no mesh or any other external file. Rotor inertia / gear ratio are NOT modelled
  (link dynamics only), and joint damping and friction are zero, as in the Drake file.
  Frame iiwa_link_ee: the flange, 0.045 m beyond the link 7 origin along its z axis
  (J6 axis to flange 0.126 m, the KUKA datasheet d7).
-->
<robot name="iiwa7">
  <link name="iiwa_link_0">
    <inertial>
      <origin xyz="-0.013 0 0.07" rpy="0 0 0"/>
      <mass value="3.863"/>
      <inertia ixx="0.0141" ixy="0" ixz="0" iyy="0.0171" iyz="0" izz="0.0178"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.07875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.1575"/></geometry>
      <material name="iiwa_link_0_color"><color rgba="0.4 0.4 0.4 1"/></material>
    </visual>
  </link>
  <link name="iiwa_link_1">
    <inertial>
      <origin xyz="0 -0.0347 0.113" rpy="0 0 0"/>
      <mass value="2.7025"/>
      <inertia ixx="0.0171" ixy="0" ixz="0" iyy="0.0163" iyz="0" izz="0.006"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0915" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.183"/></geometry>
      <material name="iiwa_link_1_color"><color rgba="1.0 0.45 0.0 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.077"/></geometry>
      <material name="iiwa_link_1_joint_color"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
  </link>
  <link name="iiwa_link_2">
    <inertial>
      <origin xyz="0 0.0668 0.0344" rpy="0 0 0"/>
      <mass value="2.7258"/>
      <inertia ixx="0.017" ixy="0" ixz="0" iyy="0.0061" iyz="0" izz="0.0162"/>
    </inertial>
    <visual>
      <origin xyz="0 0.092 0" rpy="1.57079632679490 0 0"/>
      <geometry><cylinder radius="0.07" length="0.184"/></geometry>
      <material name="iiwa_link_2_color"><color rgba="0.85 0.85 0.85 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.077"/></geometry>
      <material name="iiwa_link_2_joint_color"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
  </link>
  <link name="iiwa_link_3">
    <inertial>
      <origin xyz="0 0.0296 0.1265" rpy="0 0 0"/>
      <mass value="3.175"/>
      <inertia ixx="0.025" ixy="0" ixz="0" iyy="0.0238" iyz="0" izz="0.0076"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2155"/></geometry>
      <material name="iiwa_link_3_color"><color rgba="1.0 0.45 0.0 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.077"/></geometry>
      <material name="iiwa_link_3_joint_color"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
  </link>
  <link name="iiwa_link_4">
    <inertial>
      <origin xyz="0 0.067 0.034" rpy="0 0 0"/>
      <mass value="2.73"/>
      <inertia ixx="0.017" ixy="0" ixz="0" iyy="0.0061" iyz="0" izz="0.0162"/>
    </inertial>
    <visual>
      <origin xyz="0 0.092 0" rpy="1.57079632679490 0 0"/>
      <geometry><cylinder radius="0.07" length="0.184"/></geometry>
      <material name="iiwa_link_4_color"><color rgba="0.85 0.85 0.85 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.077"/></geometry>
      <material name="iiwa_link_4_joint_color"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
  </link>
  <link name="iiwa_link_5">
    <inertial>
      <origin xyz="0.0001 0.021 0.076" rpy="0 0 0"/>
      <mass value="1.69"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.0087" iyz="0" izz="0.00449"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2155"/></geometry>
      <material name="iiwa_link_5_color"><color rgba="1.0 0.45 0.0 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.077"/></geometry>
      <material name="iiwa_link_5_joint_color"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
  </link>
  <link name="iiwa_link_6">
    <inertial>
      <origin xyz="0 0.0026 0.0005" rpy="0 0 0"/>
      <mass value="1.8"/>
      <inertia ixx="0.0051" ixy="0" ixz="0" iyy="0.0049" iyz="0" izz="0.0035"/>
    </inertial>
    <visual>
      <origin xyz="0 0.04025 0" rpy="1.57079632679490 0 0"/>
      <geometry><cylinder radius="0.05" length="0.0805"/></geometry>
      <material name="iiwa_link_6_color"><color rgba="0.85 0.85 0.85 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.055"/></geometry>
      <material name="iiwa_link_6_joint_color"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
  </link>
  <link name="iiwa_link_7">
    <inertial>
      <origin xyz="0 0 0.0294" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0005"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.045"/></geometry>
      <material name="iiwa_link_7_color"><color rgba="1.0 0.45 0.0 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.055"/></geometry>
      <material name="iiwa_link_7_joint_color"><color rgba="0.2 0.2 0.2 1"/></material>
    </visual>
  </link>
  <joint name="iiwa_joint_1" type="revolute">
    <parent link="iiwa_link_0"/>
    <child link="iiwa_link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" effort="176" velocity="1.710422667"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <joint name="iiwa_joint_2" type="revolute">
    <parent link="iiwa_link_1"/>
    <child link="iiwa_link_2"/>
    <origin xyz="0 0 0.183" rpy="1.57079632679490 0 3.14159265358979"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0944" upper="2.0944" effort="176" velocity="1.710422667"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <joint name="iiwa_joint_3" type="revolute">
    <parent link="iiwa_link_2"/>
    <child link="iiwa_link_3"/>
    <origin xyz="0 0.184 0" rpy="1.57079632679490 0 3.14159265358979"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" effort="110" velocity="1.745329252"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <joint name="iiwa_joint_4" type="revolute">
    <parent link="iiwa_link_3"/>
    <child link="iiwa_link_4"/>
    <origin xyz="0 0 0.2155" rpy="1.57079632679490 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0944" upper="2.0944" effort="110" velocity="2.2689280276"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <joint name="iiwa_joint_5" type="revolute">
    <parent link="iiwa_link_4"/>
    <child link="iiwa_link_5"/>
    <origin xyz="0 0.184 0" rpy="1.57079632679490 0 3.14159265358979"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" effort="110" velocity="2.4434609528"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <joint name="iiwa_joint_6" type="revolute">
    <parent link="iiwa_link_5"/>
    <child link="iiwa_link_6"/>
    <origin xyz="0 0 0.2155" rpy="1.57079632679490 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0944" upper="2.0944" effort="40" velocity="3.1415926536"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <joint name="iiwa_joint_7" type="revolute">
    <parent link="iiwa_link_6"/>
    <child link="iiwa_link_7"/>
    <origin xyz="0 0.0805 0" rpy="1.57079632679490 0 3.14159265358979"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.05433" upper="3.05433" effort="40" velocity="3.1415926536"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>
  <link name="iiwa_link_ee"/>
  <joint name="iiwa_joint_ee" type="fixed">
    <parent link="iiwa_link_7"/>
    <child link="iiwa_link_ee"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>
  <transmission name="iiwa_tran_1">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="iiwa_motor_1"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="iiwa_tran_2">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="iiwa_motor_2"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="iiwa_tran_3">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_3"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="iiwa_motor_3"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="iiwa_tran_4">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_4"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="iiwa_motor_4"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="iiwa_tran_5">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_5"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="iiwa_motor_5"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="iiwa_tran_6">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_6"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="iiwa_motor_6"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="iiwa_tran_7">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="iiwa_joint_7"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="iiwa_motor_7"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
</robot>
