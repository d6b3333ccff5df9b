<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bore_common</name>
  <version>0.1.0</version>
  <description>What the controllers and the simulator of the subsurface bore propagator share: the node toolkit and the executor every node spins on, the QoS profiles, stamps, the lockstep protocol's waits, the gait's states and the fault injection.</description>
  <maintainer email="maintainers@bore-propagator.org">Bore propagator maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>simulation_interfaces</exec_depend>
  <exec_depend>bore_description</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
