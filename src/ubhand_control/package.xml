<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ubhand_control</name>
  <version>0.1.0</version>
  <description>Controllers, filters, kinematics handlers and identification (pure cores), and their nodes: kinematics task, joint control task, trajectory and glove sources.</description>
  <maintainer email="maintainers@tendon-robots.invalid">tendon-robots maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ubhand_description</exec_depend>
  <exec_depend>node_support</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-sympy</exec_depend>
  <exec_depend>python3-serial</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-mcap-ros2-support-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
