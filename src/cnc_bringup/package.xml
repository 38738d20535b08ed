<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cnc_bringup</name>
  <version>0.1.0</version>
  <description>Machine presets, sample programs and the graph runner (cnc-sim) of the CNC contouring emulator.</description>
  <maintainer email="maintainers@cnc-contouring.invalid">CNC contouring emulator maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>cnc_base</exec_depend>
  <exec_depend>cnc_ros</exec_depend>
  <exec_depend>cnc_interp</exec_depend>
  <exec_depend>cnc_axis_drive</exec_depend>
  <exec_depend>cnc_analysis</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ros2launch</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
