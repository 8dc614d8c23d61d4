cmake_minimum_required(VERSION 3.8)
project(ringpack_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/CylinderPressure.msg"
  "msg/PistonKinematics.msg"
  "msg/RingState.msg"
  "msg/RingStates.msg"
  "msg/LandPressures.msg"
  "msg/GasFlows.msg"
  "msg/OilFlows.msg"
  "msg/FlankProfile.msg"
  "msg/FlankProfiles.msg"
  "msg/PistonForces.msg"
  DEPENDENCIES std_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
