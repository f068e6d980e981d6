<?xml version="1.0"?>
<!-- Modified PhantomX hexapod (AX-18A servos) with tibiae extended to 405 mm, after Hoerger et al.,
     "Real-Time Stabilisation for Hexapod Robots". Units: metres, kilograms, radians.
     Body frame base_link: x forward, y left, z up, origin at the centre of the hip plane.
     Legs: lf lm lr (left front/middle/rear), rf rm rr (right). Per leg three revolute joints
     {leg}_coxa_joint (axis z, yaw about the mount), {leg}_femur_joint and {leg}_tibia_joint
     (axis -y of the leg frame: a positive angle lifts the distal link). At q = 0 the leg points
     straight out horizontally along its mounting yaw. {leg}_foot_tip is the centre of the sphere foot. -->
<robot name="phantomx_long_tibia">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="4.250000e-03" ixy="0" ixz="0" iyy="7.010000e-03" iyz="0" izz="1.076000e-02"/>
    </inertial>
    <visual><geometry><box size="0.26 0.2 0.05"/></geometry></visual>
    <collision><geometry><box size="0.26 0.2 0.05"/></geometry></collision>
  </link>
  <joint name="lf_coxa_joint" type="revolute">
    <parent link="base_link"/>
    <child link="lf_coxa_link"/>
    <origin xyz="0.12 0.06 0" rpy="0 0 0.7853981634"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.308996939" upper="1.308996939" effort="1.8" velocity="10.2"/>
    <dynamics damping="0.1" friction="0.03"/>
  </joint>
  <link name="lf_coxa_link">
    <inertial>
      <origin xyz="0.026 0 0" rpy="0 0 0"/>
      <mass value="0.065"/>
      <inertia ixx="1.053000e-05" ixy="0" ixz="0" iyy="1.991167e-05" iyz="0" izz="1.991167e-05"/>
    </inertial>
    <visual><origin xyz="0.026 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.018" length="0.052"/></geometry></visual>
    <collision><origin xyz="0.026 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.018" length="0.052"/></geometry></collision>
  </link>
  <joint name="lf_femur_joint" type="revolute">
    <parent link="lf_coxa_link"/>
    <child link="lf_femur_link"/>
    <origin xyz="0.052 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.745329252" upper="1.745329252" effort="1.8" velocity="10.2"/>
    <dynamics damping="0.1" friction="0.03"/>
  </joint>
  <link name="lf_femur_link">
    <inertial>
      <origin xyz="0.041 0 0" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="8.960000e-06" ixy="0" ixz="0" iyy="4.370333e-05" iyz="0" izz="4.370333e-05"/>
    </inertial>
    <visual><origin xyz="0.041 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.016" length="0.082"/></geometry></visual>
    <collision><origin xyz="0.041 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.016" length="0.082"/></geometry></collision>
  </link>
  <joint name="lf_tibia_joint" type="revolute">
    <parent link="lf_femur_link"/>
    <child link="lf_tibia_link"/>
    <origin xyz="0.082 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.617993878" upper="2.617993878" effort="1.8" velocity="10.2"/>
    <dynamics damping="0.1" friction="0.03"/>
  </joint>
  <link name="lf_tibia_link">
    <inertial>
      <origin xyz="0.2025 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="1.600000e-06" ixy="0" ixz="0" iyy="6.842375e-04" iyz="0" izz="6.842375e-04"/>
    </inertial>
    <visual><origin xyz="0.2025 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.008" length="0.405"/></geometry></visual>
    <collision><origin xyz="0.2025 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.008" length="0.405"/></geometry></collision>
    <visual><origin xyz="0.405 0 0" rpy="0 0 0"/><geometry><sphere radius="0.012"/></geometry></visual>
    <collision><origin xyz="0.405 0 0" rpy="0 0 0"/><geometry><sphere radius="0.012"/></geometry></collision>
  </link>
  <joint name="lf_foot_joint" type="fixed">
    <parent link="lf_tibia_link"/>
    <child link="lf_foot_tip"/>
    <origin xyz="0.405 0 0" rpy="0 0 0"/>
  </joint>
  <link name="lf_foot_tip"/>
  <joint name="lm_coxa_joint" type="revolute">
    <parent link="base_link"/>
    <child link="lm_coxa_link"/>
    <origin xyz="0 0.1 0" rpy="0 0 1.570796327"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.308996939" upper="1.308996939" effort="1.8" velocity="10.2"/>
    <dynamics damping="0.1" friction="0.03"/>
  </joint>
  <link name="lm_coxa_link">
    <inertial>
      <origin xyz="0.026 0 0" rpy="0 0 0"/>
      <mass value="0.065"/>
      <inertia ixx="1.053000e-05" ixy="0" ixz="0" iyy="1.991167e-05" iyz="0" izz="1.991167e-05"/>
    </inertial>
    <visual><origin xyz="0.026 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.018" length="0.052"/></geometry></visual>
    <collision><origin xyz="0.026 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.018" length="0.052"/></geometry></collision>
  </link>
  <joint name="lm_femur_joint" type="revolute">
    <parent link="lm_coxa_link"/>
    <child link="lm_femur_link"/>
    <origin xyz="0.052 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.745329252" upper="1.745329252" effort="1.8" velocity="10.2"/>
    <dynamics damping="0.1" friction="0.03"/>
  </joint>
  <link name="lm_femur_link">
    <inertial>
      <origin xyz="0.041 0 0" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="8.960000e-06" ixy="0" ixz="0" iyy="4.370333e-05" iyz="0" izz="4.370333e-05"/>
    </inertial>
    <visual><origin xyz="0.041 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.016" length="0.082"/></geometry></visual>
    <collision><origin xyz="0.041 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.016" length="0.082"/></geometry></collision>
  </link>
  <joint name="lm_tibia_joint" type="revolute">
    <parent link="lm_femur_link"/>
    <child link="lm_tibia_link"/>
    <origin xyz="0.082 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.617993878" upper="2.617993878" effort="1.8" velocity="10.2"/>
    <dynamics damping="0.1" friction="0.03"/>
  </joint>
  <link name="lm_tibia_link">
    <inertial>
      <origin xyz="0.2025 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="1.600000e-06" ixy="0" ixz="0" iyy="6.842375e-04" iyz="0" izz="6.842375e-04"/>
    </inertial>
    <visual><origin xyz="0.2025 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.008" length="0.405"/></geometry></visual>
    <collision><origin xyz="0.2025 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.008" length="0.405"/></geometry></collision>
    <visual><origin xyz="0.405 0 0" rpy="0 0 0"/><geometry><sphere radius="0.012"/></geometry></visual>
    <collision><origin xyz="0.405 0 0" rpy="0 0 0"/><geometry><sphere radius="0.012"/></geometry></collision>
  </link>
  <joint name="lm_foot_joint" type="fixed">
    <parent link="lm_tibia_link"/>
    <child link="lm_foot_tip"/>
    <origin xyz="0.405 0 0" rpy="0 0 0"/>
  </joint>
  <link name="lm_foot_tip"/>
  <joint name="lr_coxa_joint" type="revolute">
    <parent link="base_link"/>
    <child link="lr_coxa_link"/>
    <origin xyz="-0.12 0.06 0" rpy="0 0 2.35619449"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.308996939" upper="1.308996939" effort="1.8" velocity="10.2"/>
    <dynamics damping="0.1" friction="0.03"/>
  </joint>
  <link name="lr_coxa_link">
    <inertial>
      <origin xyz="0.026 0 0" rpy="0 0 0"/>
      <mass value="0.065"/>
      <inertia ixx="1.053000e-05" ixy="0" ixz="0" iyy="1.991167e-05" iyz="0" izz="1.991167e-05"/>
    </inertial>
    <visual><origin xyz="0.026 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.018" length="0.052"/></geometry></visual>
    <collision><origin xyz="0.026 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.018" length="0.052"/></geometry></collision>
  </link>
  <joint name="lr_femur_joint" type="revolute">
    <parent link="lr_coxa_link"/>
    <child link="lr_femur_link"/>
    <origin xyz="0.052 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.745329252" upper="1.745329252" effort="1.8" velocity="10.2"/>
    <dynamics damping="0.1" friction="0.03"/>
  </joint>
  <link name="lr_femur_link">
    <inertial>
      <origin xyz="0.041 0 0" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="8.960000e-06" ixy="0" ixz="0" iyy="4.370333e-05" iyz="0" izz="4.370333e-05"/>
    </inertial>
    <visual><origin xyz="0.041 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.016" length="0.082"/></geometry></visual>
    <collision><origin xyz="0.041 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.016" length="0.082"/></geometry></collision>
  </link>
  <joint name="lr_tibia_joint" type="revolute">
    <parent link="lr_femur_link"/>
    <child link="lr_tibia_link"/>
    <origin xyz="0.082 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.617993878" upper="2.617993878" effort="1.8" velocity="10.2"/>
    <dynamics damping="0.1" friction="0.03"/>
  </joint>
  <link name="lr_tibia_link">
    <inertial>
      <origin xyz="0.2025 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="1.600000e-06" ixy="0" ixz="0" iyy="6.842375e-04" iyz="0" izz="6.842375e-04"/>
    </inertial>
    <visual><origin xyz="0.2025 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.008" length="0.405"/></geometry></visual>
    <collision><origin xyz="0.2025 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.008" length="0.405"/></geometry></collision>
    <visual><origin xyz="0.405 0 0" rpy="0 0 0"/><geometry><sphere radius="0.012"/></geometry></visual>
    <collision><origin xyz="0.405 0 0" rpy="0 0 0"/><geometry><sphere radius="0.012"/></geometry></collision>
  </link>
  <joint name="lr_foot_joint" type="fixed">
    <parent link="lr_tibia_link"/>
    <child link="lr_foot_tip"/>
    <origin xyz="0.405 0 0" rpy="0 0 0"/>
  </joint>
  <link name="lr_foot_tip"/>
  <joint name="rf_coxa_joint" type="revolute">
    <parent link="base_link"/>
    <child link="rf_coxa_link"/>
    <origin xyz="0.12 -0.06 0" rpy="0 0 -0.7853981634"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.308996939" upper="1.308996939" effort="1.8" velocity="10.2"/>
    <dynamics damping="0.1" friction="0.03"/>
  </joint>
  <link name="rf_coxa_link">
    <inertial>
      <origin xyz="0.026 0 0" rpy="0 0 0"/>
      <mass value="0.065"/>
      <inertia ixx="1.053000e-05" ixy="0" ixz="0" iyy="1.991167e-05" iyz="0" izz="1.991167e-05"/>
    </inertial>
    <visual><origin xyz="0.026 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.018" length="0.052"/></geometry></visual>
    <collision><origin xyz="0.026 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.018" length="0.052"/></geometry></collision>
  </link>
  <joint name="rf_femur_joint" type="revolute">
    <parent link="rf_coxa_link"/>
    <child link="rf_femur_link"/>
    <origin xyz="0.052 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.745329252" upper="1.745329252" effort="1.8" velocity="10.2"/>
    <dynamics damping="0.1" friction="0.03"/>
  </joint>
  <link name="rf_femur_link">
    <inertial>
      <origin xyz="0.041 0 0" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="8.960000e-06" ixy="0" ixz="0" iyy="4.370333e-05" iyz="0" izz="4.370333e-05"/>
    </inertial>
    <visual><origin xyz="0.041 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.016" length="0.082"/></geometry></visual>
    <collision><origin xyz="0.041 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.016" length="0.082"/></geometry></collision>
  </link>
  <joint name="rf_tibia_joint" type="revolute">
    <parent link="rf_femur_link"/>
    <child link="rf_tibia_link"/>
    <origin xyz="0.082 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.617993878" upper="2.617993878" effort="1.8" velocity="10.2"/>
    <dynamics damping="0.1" friction="0.03"/>
  </joint>
  <link name="rf_tibia_link">
    <inertial>
      <origin xyz="0.2025 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="1.600000e-06" ixy="0" ixz="0" iyy="6.842375e-04" iyz="0" izz="6.842375e-04"/>
    </inertial>
    <visual><origin xyz="0.2025 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.008" length="0.405"/></geometry></visual>
    <collision><origin xyz="0.2025 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.008" length="0.405"/></geometry></collision>
    <visual><origin xyz="0.405 0 0" rpy="0 0 0"/><geometry><sphere radius="0.012"/></geometry></visual>
    <collision><origin xyz="0.405 0 0" rpy="0 0 0"/><geometry><sphere radius="0.012"/></geometry></collision>
  </link>
  <joint name="rf_foot_joint" type="fixed">
    <parent link="rf_tibia_link"/>
    <child link="rf_foot_tip"/>
    <origin xyz="0.405 0 0" rpy="0 0 0"/>
  </joint>
  <link name="rf_foot_tip"/>
  <joint name="rm_coxa_joint" type="revolute">
    <parent link="base_link"/>
    <child link="rm_coxa_link"/>
    <origin xyz="0 -0.1 0" rpy="0 0 -1.570796327"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.308996939" upper="1.308996939" effort="1.8" velocity="10.2"/>
    <dynamics damping="0.1" friction="0.03"/>
  </joint>
  <link name="rm_coxa_link">
    <inertial>
      <origin xyz="0.026 0 0" rpy="0 0 0"/>
      <mass value="0.065"/>
      <inertia ixx="1.053000e-05" ixy="0" ixz="0" iyy="1.991167e-05" iyz="0" izz="1.991167e-05"/>
    </inertial>
    <visual><origin xyz="0.026 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.018" length="0.052"/></geometry></visual>
    <collision><origin xyz="0.026 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.018" length="0.052"/></geometry></collision>
  </link>
  <joint name="rm_femur_joint" type="revolute">
    <parent link="rm_coxa_link"/>
    <child link="rm_femur_link"/>
    <origin xyz="0.052 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.745329252" upper="1.745329252" effort="1.8" velocity="10.2"/>
    <dynamics damping="0.1" friction="0.03"/>
  </joint>
  <link name="rm_femur_link">
    <inertial>
      <origin xyz="0.041 0 0" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="8.960000e-06" ixy="0" ixz="0" iyy="4.370333e-05" iyz="0" izz="4.370333e-05"/>
    </inertial>
    <visual><origin xyz="0.041 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.016" length="0.082"/></geometry></visual>
    <collision><origin xyz="0.041 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.016" length="0.082"/></geometry></collision>
  </link>
  <joint name="rm_tibia_joint" type="revolute">
    <parent link="rm_femur_link"/>
    <child link="rm_tibia_link"/>
    <origin xyz="0.082 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.617993878" upper="2.617993878" effort="1.8" velocity="10.2"/>
    <dynamics damping="0.1" friction="0.03"/>
  </joint>
  <link name="rm_tibia_link">
    <inertial>
      <origin xyz="0.2025 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="1.600000e-06" ixy="0" ixz="0" iyy="6.842375e-04" iyz="0" izz="6.842375e-04"/>
    </inertial>
    <visual><origin xyz="0.2025 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.008" length="0.405"/></geometry></visual>
    <collision><origin xyz="0.2025 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.008" length="0.405"/></geometry></collision>
    <visual><origin xyz="0.405 0 0" rpy="0 0 0"/><geometry><sphere radius="0.012"/></geometry></visual>
    <collision><origin xyz="0.405 0 0" rpy="0 0 0"/><geometry><sphere radius="0.012"/></geometry></collision>
  </link>
  <joint name="rm_foot_joint" type="fixed">
    <parent link="rm_tibia_link"/>
    <child link="rm_foot_tip"/>
    <origin xyz="0.405 0 0" rpy="0 0 0"/>
  </joint>
  <link name="rm_foot_tip"/>
  <joint name="rr_coxa_joint" type="revolute">
    <parent link="base_link"/>
    <child link="rr_coxa_link"/>
    <origin xyz="-0.12 -0.06 0" rpy="0 0 -2.35619449"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.308996939" upper="1.308996939" effort="1.8" velocity="10.2"/>
    <dynamics damping="0.1" friction="0.03"/>
  </joint>
  <link name="rr_coxa_link">
    <inertial>
      <origin xyz="0.026 0 0" rpy="0 0 0"/>
      <mass value="0.065"/>
      <inertia ixx="1.053000e-05" ixy="0" ixz="0" iyy="1.991167e-05" iyz="0" izz="1.991167e-05"/>
    </inertial>
    <visual><origin xyz="0.026 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.018" length="0.052"/></geometry></visual>
    <collision><origin xyz="0.026 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.018" length="0.052"/></geometry></collision>
  </link>
  <joint name="rr_femur_joint" type="revolute">
    <parent link="rr_coxa_link"/>
    <child link="rr_femur_link"/>
    <origin xyz="0.052 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.745329252" upper="1.745329252" effort="1.8" velocity="10.2"/>
    <dynamics damping="0.1" friction="0.03"/>
  </joint>
  <link name="rr_femur_link">
    <inertial>
      <origin xyz="0.041 0 0" rpy="0 0 0"/>
      <mass value="0.07"/>
      <inertia ixx="8.960000e-06" ixy="0" ixz="0" iyy="4.370333e-05" iyz="0" izz="4.370333e-05"/>
    </inertial>
    <visual><origin xyz="0.041 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.016" length="0.082"/></geometry></visual>
    <collision><origin xyz="0.041 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.016" length="0.082"/></geometry></collision>
  </link>
  <joint name="rr_tibia_joint" type="revolute">
    <parent link="rr_femur_link"/>
    <child link="rr_tibia_link"/>
    <origin xyz="0.082 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.617993878" upper="2.617993878" effort="1.8" velocity="10.2"/>
    <dynamics damping="0.1" friction="0.03"/>
  </joint>
  <link name="rr_tibia_link">
    <inertial>
      <origin xyz="0.2025 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="1.600000e-06" ixy="0" ixz="0" iyy="6.842375e-04" iyz="0" izz="6.842375e-04"/>
    </inertial>
    <visual><origin xyz="0.2025 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.008" length="0.405"/></geometry></visual>
    <collision><origin xyz="0.2025 0 0" rpy="0 1.5707963268 0"/><geometry><cylinder radius="0.008" length="0.405"/></geometry></collision>
    <visual><origin xyz="0.405 0 0" rpy="0 0 0"/><geometry><sphere radius="0.012"/></geometry></visual>
    <collision><origin xyz="0.405 0 0" rpy="0 0 0"/><geometry><sphere radius="0.012"/></geometry></collision>
  </link>
  <joint name="rr_foot_joint" type="fixed">
    <parent link="rr_tibia_link"/>
    <child link="rr_foot_tip"/>
    <origin xyz="0.405 0 0" rpy="0 0 0"/>
  </joint>
  <link name="rr_foot_tip"/>
</robot>
