cmake_minimum_required(VERSION 3.16)
project(tf2_msgs)

# The tf2_msgs interfaces for the PyPI-wheel install, where no wheel provides them. Same package,
# message and field names and types as ROS 2 Jazzy's tf2_msgs, so the type hashes match; set-up
# skips this package where /opt/ros/jazzy has the real one. (No LookupTransform action: unused.)
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TF2Error.msg"
  "msg/TFMessage.msg"
  "srv/FrameGraph.srv"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
