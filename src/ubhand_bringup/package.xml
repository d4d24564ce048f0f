<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ubhand_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up: the whole graph in one process on simulated time, the demos and their scenarios.</description>
  <maintainer email="maintainers@tendon-robots.invalid">tendon-robots maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ubhand_description</exec_depend>
  <exec_depend>node_support</exec_depend>
  <exec_depend>supervisor</exec_depend>
  <exec_depend>daq_bridge</exec_depend>
  <exec_depend>tendon_sim</exec_depend>
  <exec_depend>ubhand_control</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-mcap-ros2-support-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
