<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cnc_interp</name>
  <version>0.1.0</version>
  <description>Program geometry, G-code and DXF reading and reference-word interpolation for the CNC contouring emulator; the interpolator node.</description>
  <maintainer email="maintainers@cnc-contouring.invalid">CNC contouring emulator maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>cnc_base</exec_depend>
  <exec_depend>cnc_ros</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-shapely</exec_depend>
  <!-- pip only (requirements.txt), no rosdep key: ezdxf (DXF drawings), ruckig (jerk-limited exact stop;
       the ROS package "ruckig" is its C++ library without the Python module) -->

  <test_depend>python3-pytest</test_depend>
  <!-- test reference, pip only (requirements.txt): toppra, the time-optimal parametrisation that
       planner/reference.py wraps for tests/planner/test_planner.py and bench/planner.py -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
