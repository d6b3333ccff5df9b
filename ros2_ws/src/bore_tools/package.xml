<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bore_tools</name>
  <version>0.1.0</version>
  <description>Tools that run the bore propagator's controllers with its plant, or start its bringup: the paper's module simulations, the benchmarks, parameter studies on Dask (sweep), acceptance grids and switch effects.</description>
  <maintainer email="maintainers@bore-propagator.org">Bore propagator maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>bore_msgs</exec_depend>
  <exec_depend>bore_description</exec_depend>
  <exec_depend>bore_common</exec_depend>
  <exec_depend>bore_control</exec_depend>
  <exec_depend>bore_sim</exec_depend>
  <exec_depend>bore_bringup</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
