<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cnc_analysis</name>
  <version>0.1.0</version>
  <description>Contour error, ISO 230-4 circle metrics, batch simulation, bag recording and reports; the analysis node.</description>
  <maintainer email="maintainers@cnc-contouring.invalid">CNC contouring emulator maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>cnc_base</exec_depend>
  <exec_depend>cnc_ros</exec_depend>
  <exec_depend>cnc_interp</exec_depend>
  <exec_depend>cnc_axis_drive</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- pip only (requirements.txt), no rosdep key: rosbags, mcap, foxglove-sdk (the live view, module foxglove) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
