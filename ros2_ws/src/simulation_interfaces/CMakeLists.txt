cmake_minimum_required(VERSION 3.16)
project(simulation_interfaces)

# The part of the ROS 2 simulation_interfaces (1.x) this simulator implements, for the PyPI-wheel
# install, where no wheel provides it: same package, interface, field names and types as the
# published package, so the type hashes match; set-up skips it where /opt/ros/jazzy has the real one.
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Result.msg"
  "msg/SimulationState.msg"
  "msg/SimulatorFeatures.msg"
  "srv/GetSimulationState.srv"
  "srv/GetSimulatorFeatures.srv"
  "srv/ResetSimulation.srv"
  "srv/SetSimulationState.srv"
  "srv/StepSimulation.srv"
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
