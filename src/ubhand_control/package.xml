<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ubhand_control</name>
  <version>0.1.0</version>
  <description>Kinematics task, joint control task, set-point sources, and the whole graph in one process (lockstep runs, the demo).</description>
  <maintainer email="maintainers@tendon-robots.invalid">tendon-robots maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ubhand_description</exec_depend>
  <exec_depend>supervisor</exec_depend>
  <exec_depend>daq_bridge</exec_depend>
  <exec_depend>tendon_sim</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
