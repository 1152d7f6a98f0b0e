cmake_minimum_required(VERSION 3.8)
project(mrnav_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(action_msgs REQUIRED)

# The PyPI wheels' Python generator targets name include directories that do not exist here (see the file).
include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/pypi_wheel_includes.cmake)
mrnav_fix_wheel_python_includes(std_msgs builtin_interfaces geometry_msgs action_msgs unique_identifier_msgs service_msgs)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/WheelVelocities.msg"
  "msg/TrackingError.msg"
  "msg/ControllerStatus.msg"
  "msg/SimStatus.msg"
  "msg/FleetStep.msg"
  "msg/FleetStepBatch.msg"
  "msg/OdometryBatch.msg"
  "msg/WheelVelocitiesBatch.msg"
  "msg/TrackingErrorBatch.msg"
  "action/NavigateToPose.action"
  DEPENDENCIES std_msgs builtin_interfaces geometry_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
