<?xml version="1.0"?>
<!--
  Manutec r3: the rigid-body model of the Modelica Standard Library's
  Modelica.Mechanics.MultiBody.Examples.Systems.RobotR3.Utilities.MechanicalStructure
  (modelica/ModelicaStandardLibrary, file
  Modelica/Mechanics/MultiBody/Examples/Systems/RobotR3/Utilities/MechanicalStructure.mo
  at commit 329e3409d22a51c4b5ee33bd70783e25794246da), every number as it is
  there: the bodies b1..b6 (r, r_CM, m, the inertia about the centre of mass
  in frame_a; BodyShape's default 0.001 kg m^2 where the model sets none) and
  the revolute joints r1..r6 (axis n). The MSL's world has gravity along its
  -y axis; the fixed joint r3_world turns that frame so that its y is this
  file's z (up). The base body b0 (1 kg) is fixed and left out. The load (15
  kg at rLoad from the last flange in the MSL) is not part of the arm: it is
  the payload, configured separately. The tool point is the flange r3_flange
  (b6.frame_b, at the joint 6 frame since b6.r = 0).

  Joint limits: the MSL gives the r3 none; each <limit> here carries the
  reference speed limit of the MSL's FullRobot (refSpeedMax, rad/s) as its
  velocity, and lower/upper = -pi/pi and effort = 0 only because a URDF
  revolute joint must state them (hafc reads none of the three).

  From the Modelica Standard Library, under its BSD 3-Clause License:

  Copyright (c) 1998-2020, Modelica Association and contributors
  All rights reserved.

  Redistribution and use in source and binary forms, with or without
  modification, are permitted provided that the following conditions are met:

  * Redistributions of source code must retain the above copyright notice, this
    list of conditions and the following disclaimer.

  * Redistributions in binary form must reproduce the above copyright notice,
    this list of conditions and the following disclaimer in the documentation
    and/or other materials provided with the distribution.

  * Neither the name of the copyright holder nor the names of its
    contributors may be used to endorse or promote products derived from
    this software without specific prior written permission.

  THIS SOFTWARE IS PROVIDED BY THE COPYRIGHT HOLDERS AND CONTRIBUTORS "AS IS"
  AND ANY EXPRESS OR IMPLIED WARRANTIES, INCLUDING, BUT NOT LIMITED TO, THE
  IMPLIED WARRANTIES OF MERCHANTABILITY AND FITNESS FOR A PARTICULAR PURPOSE ARE
  DISCLAIMED. IN NO EVENT SHALL THE COPYRIGHT HOLDER OR CONTRIBUTORS BE LIABLE
  FOR ANY DIRECT, INDIRECT, INCIDENTAL, SPECIAL, EXEMPLARY, OR CONSEQUENTIAL
  DAMAGES (INCLUDING, BUT NOT LIMITED TO, PROCUREMENT OF SUBSTITUTE GOODS OR
  SERVICES; LOSS OF USE, DATA, OR PROFITS; OR BUSINESS INTERRUPTION) HOWEVER
  CAUSED AND ON ANY THEORY OF LIABILITY, WHETHER IN CONTRACT, STRICT LIABILITY,
  OR TORT (INCLUDING NEGLIGENCE OR OTHERWISE) ARISING IN ANY WAY OUT OF THE USE
  OF THIS SOFTWARE, EVEN IF ADVISED OF THE POSSIBILITY OF SUCH DAMAGE.
-->
<robot name="manutec_r3">
  <link name="base"/>
  <joint name="r3_world" type="fixed">
    <parent link="base"/>
    <child link="r3_link_0"/>
    <origin rpy="1.5707963267948966 0 0" xyz="0 0 0"/>
  </joint>
  <link name="r3_link_0"/>
  <joint name="r3_joint_1" type="revolute">
    <parent link="r3_link_0"/>
    <child link="r3_link_1"/>
    <origin rpy="0 0 0" xyz="0 0.351 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="0" lower="-3.141592653589793" upper="3.141592653589793" velocity="3"/>
  </joint>
  <link name="r3_link_1">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="1.16" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="r3_joint_2" type="revolute">
    <parent link="r3_link_1"/>
    <child link="r3_link_2"/>
    <origin rpy="0 0 0" xyz="0 0.324 0.3"/>
    <axis xyz="1 0 0"/>
    <limit effort="0" lower="-3.141592653589793" upper="3.141592653589793" velocity="1.5"/>
  </joint>
  <link name="r3_link_2">
    <inertial>
      <origin rpy="0 0 0" xyz="0.172 0.205 0"/>
      <mass value="56.5"/>
      <inertia ixx="2.58" ixy="-0.46" ixz="0" iyy="0.64" iyz="0" izz="2.73"/>
    </inertial>
  </link>
  <joint name="r3_joint_3" type="revolute">
    <parent link="r3_link_2"/>
    <child link="r3_link_3"/>
    <origin rpy="0 0 0" xyz="0 0.65 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="0" lower="-3.141592653589793" upper="3.141592653589793" velocity="5"/>
  </joint>
  <link name="r3_link_3">
    <inertial>
      <origin rpy="0 0 0" xyz="0.064 -0.034 0"/>
      <mass value="26.4"/>
      <inertia ixx="0.279" ixy="-0.070" ixz="0" iyy="0.245" iyz="0" izz="0.413"/>
    </inertial>
  </link>
  <joint name="r3_joint_4" type="revolute">
    <parent link="r3_link_3"/>
    <child link="r3_link_4"/>
    <origin rpy="0 0 0" xyz="0 0.414 -0.155"/>
    <axis xyz="0 1 0"/>
    <limit effort="0" lower="-3.141592653589793" upper="3.141592653589793" velocity="3.1"/>
  </joint>
  <link name="r3_link_4">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <mass value="28.7"/>
      <inertia ixx="1.67" ixy="0" ixz="0" iyy="0.081" iyz="0" izz="1.67"/>
    </inertial>
  </link>
  <joint name="r3_joint_5" type="revolute">
    <parent link="r3_link_4"/>
    <child link="r3_link_5"/>
    <origin rpy="0 0 0" xyz="0 0.186 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="0" lower="-3.141592653589793" upper="3.141592653589793" velocity="3.1"/>
  </joint>
  <link name="r3_link_5">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <mass value="5.2"/>
      <inertia ixx="1.25" ixy="0" ixz="0" iyy="0.81" iyz="0" izz="1.53"/>
    </inertial>
  </link>
  <joint name="r3_joint_6" type="revolute">
    <parent link="r3_link_5"/>
    <child link="r3_link_6"/>
    <origin rpy="0 0 0" xyz="0 0.125 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="0" lower="-3.141592653589793" upper="3.141592653589793" velocity="4.1"/>
  </joint>
  <link name="r3_link_6">
    <inertial>
      <origin rpy="0 0 0" xyz="0.05 0.05 0.05"/>
      <mass value="0.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="r3_flange_joint" type="fixed">
    <parent link="r3_link_6"/>
    <child link="r3_flange"/>
    <origin rpy="0 0 0" xyz="0 0 0"/>
  </joint>
  <link name="r3_flange"/>
</robot>
