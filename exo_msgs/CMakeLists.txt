cmake_minimum_required(VERSION 3.16)
project(exo_msgs)

find_package(ament_cmake REQUIRED)
find_package(ament_cmake_python REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(diagnostic_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/GaitState.msg"
  "msg/InteractionTorque.msg"
  "msg/JointTorqueCommand.msg"
  "msg/StimulationChannel.msg"
  "msg/StimulationCommand.msg"
  "msg/DriveState.msg"
  "msg/DriveStatus.msg"
  "msg/SafetyState.msg"
  "msg/SimGroundTruth.msg"
  DEPENDENCIES builtin_interfaces std_msgs sensor_msgs geometry_msgs
)

# exo_common: the pure-Python helpers every package shares (joint order, conversions, node helpers, limiter).
ament_python_install_package(exo_common)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
