<?xml version="1.0"?>
<!--
  Copyright 2026 The corexy_sim Authors

  Licensed under the Apache License, Version 2.0 (the "License");
  you may not use this file except in compliance with the License.
  You may obtain a copy of the License at

      http://www.apache.org/licenses/LICENSE-2.0

  Unless required by applicable law or agreed to in writing, software
  distributed under the License is distributed on an "AS IS" BASIS,
  WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
  See the License for the specific language governing permissions and
  limitations under the License.

  The virtual CoreXY machine of corexy_sim for robot_state_publisher, RViz and ros2_control.

  base_link (REP-105; the frame_id of the node's pose) is the machine's frame: the collar at
  (x, y) in base_link is the node's collar/pose.  Chain: base_link -gantry_y (prismatic, y)->
  gantry -collar_x (prismatic, x)-> collar.  The motor pulleys motor_1 (back left) and motor_2
  (back right) turn about z.  CoreXY's x, y = r (theta_1 +- theta_2) / 2 is not a URDF mimic,
  so the node publishes all four joints and robot_state_publisher builds TF from them.

  The pulleys are revolute joints, not continuous ones, on purpose: joint_trajectory_controller
  wraps the position error of continuous joints into (-pi, pi] (angle_wraparound), which would
  turn a goal 4 rad away into a 2.28 rad move the other way; a CoreXY motor's angle is not
  periodic (the collar's position is a function of the total angle).  Their limits are the
  angles the travel limits allow.

  Arguments (control.launch.py passes them from the node's parameters file):
    x_min x_max y_min y_max  travel limits [m]; -inf / inf (the node's default) are allowed:
                             the URDF then gets +-unlimited (1000 m) and the drawing +-0.25 m
    initial_x initial_y      the collar's start [m]: the initial values of the position states,
                             so that a controller activated before the node's first
                             JointState arrives holds the true position, not NaN
    pulley_radius            r [m]
    supply_voltage           the motors' effort (voltage) command limit [V]
    joint_commands_topic     where JointStateTopicSystem publishes its commands (the node's
                             joint_commands_topic); relative names resolve in the
                             controller manager's namespace
    joint_states_topic       where it reads the state (the node's joint_states_topic)
    ros2_control             true: add the <ros2_control> blocks
    hardware                 topic (default): JointStateTopicSystem on the node's topics;
                             polled: corexy_sim_hardware/PolledTopicSystem (hardware/) on
                             the same topics, the state taken in read() without an executor;
                             mock: ros2_control's mock_components/GenericSystem, no node
                             (the controller manager's own cost: bench/control_stack.py floor)
    base_frame               the root link (default base_link): the node's frame_id without
                             a prefix; robot_state_publisher's frame_prefix prefixes every
                             link on TF (m1/base_link, m1/collar, ...), the URDF keeps the
                             unprefixed names
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="corexy">
  <xacro:arg name="x_min" default="-inf"/>
  <xacro:arg name="x_max" default="inf"/>
  <xacro:arg name="y_min" default="-inf"/>
  <xacro:arg name="y_max" default="inf"/>
  <xacro:arg name="initial_x" default="0.0"/>
  <xacro:arg name="initial_y" default="0.0"/>
  <xacro:arg name="pulley_radius" default="0.05"/>
  <xacro:arg name="supply_voltage" default="24.0"/>
  <xacro:arg name="joint_commands_topic" default="sim/joint_commands"/>
  <xacro:arg name="joint_states_topic" default="sim/joint_states"/>
  <xacro:arg name="ros2_control" default="true"/>
  <xacro:arg name="base_frame" default="base_link"/>
  <xacro:arg name="hardware" default="topic"/>

  <!-- Finite numbers for the URDF (urdfdom reads no "inf") and for the drawing. -->
  <xacro:property name="unlimited" value="1000.0"/>
  <xacro:property name="draw_half" value="0.25"/>
  <xacro:property name="x_lo_raw" value="${float('$(arg x_min)')}"/>
  <xacro:property name="x_hi_raw" value="${float('$(arg x_max)')}"/>
  <xacro:property name="y_lo_raw" value="${float('$(arg y_min)')}"/>
  <xacro:property name="y_hi_raw" value="${float('$(arg y_max)')}"/>
  <xacro:property name="x_lo" value="${max(x_lo_raw, -unlimited)}"/>
  <xacro:property name="x_hi" value="${min(x_hi_raw, unlimited)}"/>
  <xacro:property name="y_lo" value="${max(y_lo_raw, -unlimited)}"/>
  <xacro:property name="y_hi" value="${min(y_hi_raw, unlimited)}"/>
  <xacro:property name="dx_lo" value="${x_lo if x_lo > -unlimited else -draw_half}"/>
  <xacro:property name="dx_hi" value="${x_hi if unlimited > x_hi else draw_half}"/>
  <xacro:property name="dy_lo" value="${y_lo if y_lo > -unlimited else -draw_half}"/>
  <xacro:property name="dy_hi" value="${y_hi if unlimited > y_hi else draw_half}"/>
  <xacro:property name="r" value="${float('$(arg pulley_radius)')}"/>
  <xacro:property name="v_max" value="${float('$(arg supply_voltage)')}"/>
  <xacro:property name="x0" value="${float('$(arg initial_x)')}"/>
  <xacro:property name="y0" value="${float('$(arg initial_y)')}"/>
  <!-- The drawing: frame around the travel, rails at its sides, motors at the back. -->
  <xacro:property name="margin" value="0.04"/>
  <xacro:property name="left" value="${dx_lo - margin}"/>
  <xacro:property name="right" value="${dx_hi + margin}"/>
  <xacro:property name="front" value="${dy_lo - margin}"/>
  <xacro:property name="back" value="${dy_hi + margin}"/>
  <xacro:property name="rail" value="0.02"/>
  <xacro:property name="hardware" value="$(arg hardware)"/>
  <!-- control.launch.py refuses other values of hardware -->
  <xacro:property name="plugin" value="${'mock_components/GenericSystem' if hardware == 'mock'
      else 'corexy_sim_hardware/PolledTopicSystem' if hardware == 'polled'
      else 'joint_state_topic_hardware_interface/JointStateTopicSystem'}"/>

  <material name="frame_grey"><color rgba="0.6 0.6 0.6 1.0"/></material>
  <material name="gantry_dark"><color rgba="0.3 0.3 0.3 1.0"/></material>
  <material name="collar_green"><color rgba="0.1 0.6 0.1 1.0"/></material>
  <material name="motor_1_red"><color rgba="0.9 0.1 0.1 1.0"/></material>
  <material name="motor_2_blue"><color rgba="0.1 0.1 0.9 1.0"/></material>
  <material name="mark_white"><color rgba="1.0 1.0 1.0 1.0"/></material>

  <xacro:macro name="bar" params="x y sx sy material">
    <visual>
      <origin xyz="${x} ${y} -0.01" rpy="0 0 0"/>
      <geometry><box size="${sx} ${sy} 0.02"/></geometry>
      <material name="${material}"/>
    </visual>
  </xacro:macro>

  <link name="$(arg base_frame)">
    <!-- the rails along y (left, right) and the front and back bars -->
    <xacro:bar x="${left}" y="${(front + back) / 2}" sx="${rail}" sy="${back - front}"
               material="frame_grey"/>
    <xacro:bar x="${right}" y="${(front + back) / 2}" sx="${rail}" sy="${back - front}"
               material="frame_grey"/>
    <xacro:bar x="${(left + right) / 2}" y="${front}" sx="${right - left}" sy="${rail}"
               material="frame_grey"/>
    <xacro:bar x="${(left + right) / 2}" y="${back}" sx="${right - left}" sy="${rail}"
               material="frame_grey"/>
  </link>

  <link name="gantry">
    <visual>
      <origin xyz="${(left + right) / 2} 0 0.01" rpy="0 0 0"/>
      <geometry><box size="${right - left} 0.02 0.02"/></geometry>
      <material name="gantry_dark"/>
    </visual>
  </link>

  <link name="collar">
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><box size="0.03 0.03 0.02"/></geometry>
      <material name="collar_green"/>
    </visual>
  </link>

  <joint name="gantry_y" type="prismatic">
    <parent link="$(arg base_frame)"/>
    <child link="gantry"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="${y_lo}" upper="${y_hi}" effort="1000.0" velocity="100.0"/>
  </joint>

  <joint name="collar_x" type="prismatic">
    <parent link="gantry"/>
    <child link="collar"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="${x_lo}" upper="${x_hi}" effort="1000.0" velocity="100.0"/>
  </joint>

  <!-- A pulley with a white mark so that its turning shows in RViz. -->
  <xacro:macro name="pulley" params="name x y lower upper material">
    <link name="${name}_pulley">
      <visual>
        <origin xyz="0 0 0.01" rpy="0 0 0"/>
        <geometry><cylinder radius="${r}" length="0.02"/></geometry>
        <material name="${material}"/>
      </visual>
      <visual>
        <origin xyz="${r / 2} 0 0.022" rpy="0 0 0"/>
        <geometry><box size="${r} 0.006 0.004"/></geometry>
        <material name="mark_white"/>
      </visual>
    </link>
    <joint name="${name}" type="revolute">
      <parent link="$(arg base_frame)"/>
      <child link="${name}_pulley"/>
      <origin xyz="${x} ${y} 0" rpy="0 0 0"/>
      <axis xyz="0 0 1"/>
      <limit lower="${lower}" upper="${upper}" effort="${v_max}" velocity="1000.0"/>
    </joint>
  </xacro:macro>

  <!-- theta_1 = (x + y) / r, theta_2 = (x - y) / r (Eqs. 11-12 inverted). -->
  <xacro:pulley name="motor_1" x="${left}" y="${back}" material="motor_1_red"
                lower="${(x_lo + y_lo) / r}" upper="${(x_hi + y_hi) / r}"/>
  <xacro:pulley name="motor_2" x="${right}" y="${back}" material="motor_2_blue"
                lower="${(x_lo - y_hi) / r}" upper="${(x_hi - y_lo) / r}"/>

  <xacro:if value="$(arg ros2_control)">
    <!--
      Two hardware components on the same state topic.  JointStateTopicSystem::write() puts
      every joint of its block into the command's name array but only the commanded interfaces
      into effort, so state-only joints in the motors' block would make its commands
      misaligned (4 names, 2 efforts), which the node rejects.  The axes' block has no command
      interfaces, yet write() publishes a JointState of its names (no values) to the _axes_unused
      topic whenever x or y is off 0 (trigger_joint_command_threshold compares the position
      states with commands that stay 0).  A threshold of inf silences it, but did not lower
      ros2_control_node's CPU (README, The stack's CPU), so it is left as it is.
    -->
    <ros2_control name="corexy_motors" type="system">
      <hardware>
        <plugin>${plugin}</plugin>
        <param name="joint_commands_topic">$(arg joint_commands_topic)</param>
        <param name="joint_states_topic">$(arg joint_states_topic)</param>
        <!-- -1: publish the command every cycle, also when it equals the effort state (the
             applied voltage): the node's watchdog zeroes the voltages without fresh commands. -->
        <param name="trigger_joint_command_threshold">-1</param>
      </hardware>
      <xacro:macro name="motor_interfaces" params="name theta0">
        <joint name="${name}">
          <command_interface name="effort">
            <param name="min">${-v_max}</param>
            <param name="max">${v_max}</param>
            <!-- 0 V until a controller claims it (the default would be NaN, which the node
                 rejects as a bad command). -->
            <param name="initial_value">0.0</param>
          </command_interface>
          <state_interface name="position"><param name="initial_value">${theta0}</param></state_interface>
          <state_interface name="velocity"><param name="initial_value">0.0</param></state_interface>
          <state_interface name="effort"><param name="initial_value">0.0</param></state_interface>
        </joint>
      </xacro:macro>
      <xacro:motor_interfaces name="motor_1" theta0="${(x0 + y0) / r}"/>
      <xacro:motor_interfaces name="motor_2" theta0="${(x0 - y0) / r}"/>
    </ros2_control>

    <ros2_control name="corexy_axes" type="system">
      <hardware>
        <plugin>${plugin}</plugin>
        <param name="joint_commands_topic">$(arg joint_commands_topic)_axes_unused</param>
        <param name="joint_states_topic">$(arg joint_states_topic)</param>
      </hardware>
      <joint name="gantry_y">
        <state_interface name="position"><param name="initial_value">${y0}</param></state_interface>
        <state_interface name="velocity"><param name="initial_value">0.0</param></state_interface>
        <!-- effort: the belt force the motors apply along the axis [N] -->
        <state_interface name="effort"><param name="initial_value">0.0</param></state_interface>
      </joint>
      <joint name="collar_x">
        <state_interface name="position"><param name="initial_value">${x0}</param></state_interface>
        <state_interface name="velocity"><param name="initial_value">0.0</param></state_interface>
        <!-- effort: the belt force the motors apply along the axis [N] -->
        <state_interface name="effort"><param name="initial_value">0.0</param></state_interface>
      </joint>
    </ros2_control>
  </xacro:if>
</robot>
