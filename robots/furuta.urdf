<?xml version="1.0"?>
<!--
Rotary (Furuta) pendulum of the thesis' introductory underactuated example (A. Reiter, Optimal
Path and Trajectory Planning for Serial Robots, Springer Vieweg 2020, Section 4.1, Example 4.2),
as fixed by the bahn benchmark specification "Furuta swing-up" (shared/reference/furuta-swingup.md).
Written for bahn; license: MIT OR Apache-2.0 (the project's license).
Joint 1: revolute about the vertical z axis at the origin (height 0), drives the horizontal arm
  (uniform rod, L1 = 0.20 m along local x, m1 = 0.30 kg).
Joint 2: revolute at the arm's tip, axis along the arm (local x of link 1); the pendulum is a
  uniform rod, L2 = 0.30 m, m2 = 0.10 kg, COM at L2/2; q2 = 0 points it straight up (+z),
  q2 = pi hangs down. Frame "pendulum_tip" at its free end.
Gravity (0, 0, -9.81). Viscous friction b1 = 5e-3 N m s/rad, b2 = 5e-4 N m s/rad, no Coulomb friction.
Drive on joint 1: gear ratio 1, rotor inertia 0, |u| <= 0.4 N m. Joint 2 is passive (effort 0).
Limits: |q1| <= 20 rad (a box for the solver), |q2| <= 10 rad (revolute, not continuous, so it
  stays one angle), |qd1| <= 30 rad/s, |qd2| <= 40 rad/s.
-->
<robot name="furuta">
  <link name="base_link"/>
  <joint name="arm_joint" type="revolute">
    <parent link="base_link"/>
    <child link="arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-20" upper="20" velocity="30" effort="0.4"/>
    <dynamics damping="0.005" friction="0"/>
  </joint>
  <link name="arm">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="pendulum_joint" type="revolute">
    <parent link="arm"/>
    <child link="pendulum"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-10" upper="10" velocity="40" effort="0"/>
    <dynamics damping="0.0005" friction="0"/>
  </joint>
  <link name="pendulum">
    <inertial>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.00075" ixy="0" ixz="0" iyy="0.00075" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="pendulum_tip_joint" type="fixed">
    <parent link="pendulum"/>
    <child link="pendulum_tip"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
  </joint>
  <link name="pendulum_tip"/>
</robot>
