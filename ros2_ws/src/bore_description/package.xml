<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bore_description</name>
  <version>0.1.0</version>
  <description>Description of the subsurface bore propagator: geometry, masses, transmissions and limits (robot.yaml), their validated loader (RobotParams) and the URDF generator with its installed URDF.</description>
  <maintainer email="maintainers@bore-propagator.org">Bore propagator maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
