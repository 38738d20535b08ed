<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cnc_base</name>
  <version>0.1.0</version>
  <description>The vocabulary every package of the CNC contouring emulator shares, cores and nodes alike: the axes, units, number checks, timing modes, exit statuses, JSON of results. Pure Python.</description>
  <maintainer email="maintainers@cnc-contouring.invalid">CNC contouring emulator maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
