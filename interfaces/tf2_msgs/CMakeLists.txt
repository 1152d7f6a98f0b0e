cmake_minimum_required(VERSION 3.8)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

# The PyPI wheels' Python generator targets name include directories that do not exist here (see the file).
include(${CMAKE_CURRENT_SOURCE_DIR}/../../src/mrnav_msgs/cmake/pypi_wheel_includes.cmake)
mrnav_fix_wheel_python_includes(builtin_interfaces std_msgs geometry_msgs service_msgs)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
