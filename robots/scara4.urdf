<?xml version="1.0"?>
<!--
SCARA4: planar 4R arm of the thesis (A. Reiter, Optimal Path and Trajectory Planning for Serial
Robots, Springer Vieweg 2020, Examples 3.4/3.13/4.3), as fixed by the bahn benchmark
specification "SCARA4 conveyor pick" (shared/reference/scara4-conveyor.md).
Written for bahn; license: MIT OR Apache-2.0 (the project's license).
Kinematics: all joint axes along z, link lengths l = (0.30, 0.30, 0.30, 0.15) m along the local
  x axes; EE frame "ee" at the tip of link 4. Absolute link angle theta_i = q_1 + ... + q_i.
Inertia: link i is a uniform rod along local x, COM at l_i/2, Izz = Iyy = m_i l_i^2 / 12, Ixx = 0.
Limits: |q_i| <= 1.65 rad, |qd| <= (2.51, 2.51, 5.81, 5.81) rad/s, |tau| <= (16.8, 16.8, 4.26, 4.26) N m
  (= motor torque limits (0.336, 0.336, 0.142, 0.142) N m times the gear ratios).
<dynamics>: damping d = (0.5, 0.5, 0.2, 0.2) N m s/rad, Coulomb friction c = (0.3, 0.3, 0.1, 0.1) N m
  (the specification smooths it as c tanh(qd / 0.01)).
Drive data not expressible in URDF (kept here for the dynamics layer): gear ratios
  i_g = (50, 50, 30, 30), rotor inertias J_m = (3.3e-6, 3.3e-6, 1.5e-6, 1.5e-6) kg m^2, reflected
  i_g^2 J_m = (8.25e-3, 8.25e-3, 1.35e-3, 1.35e-3) kg m^2 on the diagonal of M(q).
  Acceleration limits of the benchmark: |qdd| <= (40, 40, 80, 80) rad/s^2. Gravity plays no part.
-->
<robot name="scara4">
  <link name="base_link"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.65" upper="1.65" velocity="2.51" effort="16.8"/>
    <dynamics damping="0.5" friction="0.3"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.006"/>
    </inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.65" upper="1.65" velocity="2.51" effort="16.8"/>
    <dynamics damping="0.5" friction="0.3"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.0045" iyz="0" izz="0.0045"/>
    </inertial>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.65" upper="1.65" velocity="5.81" effort="4.26"/>
    <dynamics damping="0.2" friction="0.1"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.003"/>
    </inertial>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.65" upper="1.65" velocity="5.81" effort="4.26"/>
    <dynamics damping="0.2" friction="0.1"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0.075 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.000375" iyz="0" izz="0.000375"/>
    </inertial>
  </link>
  <joint name="ee_joint" type="fixed">
    <parent link="link4"/>
    <child link="ee"/>
    <origin xyz="0.15 0 0" rpy="0 0 0"/>
  </joint>
  <link name="ee"/>
</robot>
