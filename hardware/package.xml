<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>corexy_sim_hardware</name>
  <version>0.1.0</version>
  <description>
    The ros2_control hardware component of corexy_sim: JointState topics polled from the
    controller manager's update thread, so the state arrivals never wake its executor.
  </description>
  <maintainer email="dev@corexy-sim.invalid">corexy_sim developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>

  <depend>hardware_interface</depend>
  <depend>pluginlib</depend>
  <depend>rclcpp</depend>
  <depend>rclcpp_lifecycle</depend>
  <depend>sensor_msgs</depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
