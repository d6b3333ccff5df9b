cmake_minimum_required(VERSION 3.16)
project(bore_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Activation.msg"
  "msg/AnchorState.msg"
  "msg/PropulsionState.msg"
  "msg/DrillState.msg"
  "msg/VelocityCommand.msg"
  "msg/ModulePositions.msg"
  "msg/GaitStatus.msg"
  "msg/SimStatus.msg"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
