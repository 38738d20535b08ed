<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cnc_ros</name>
  <version>0.1.0</version>
  <description>The graph's vocabulary: topic contract (names, QoS, stamps, run id, exit codes), CDR encoders, node main and parameter helpers shared by every node of the CNC contouring emulator.</description>
  <maintainer email="maintainers@cnc-contouring.invalid">CNC contouring emulator maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- the contract re-exports the shared vocabulary of cnc_base (joint names, timing modes, window, exit statuses) -->
  <exec_depend>cnc_base</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
