<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>simulation_interfaces</name>
  <version>1.0.0</version>
  <description>The simulation control part of the ROS 2 simulation_interfaces (Result, SimulationState, SimulatorFeatures; StepSimulation, GetSimulationState, SetSimulationState, ResetSimulation, GetSimulatorFeatures) for the PyPI-wheel install; same definitions as the ROS 2 package. Skipped where /opt/ros/jazzy provides the real one.</description>
  <maintainer email="maintainers@bore-propagator.org">Bore propagator maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
