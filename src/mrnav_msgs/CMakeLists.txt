cmake_minimum_required(VERSION 3.8)
project(mrnav_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(action_msgs REQUIRED)

# Workaround for the ROS 2 Jazzy wheels from PyPI: their exported
# <dep>::<dep>__rosidl_generator_py targets carry the include directories of the
# image the wheels were built in, which do not exist here. Point them at this
# machine's Python and NumPy headers. On a normal Jazzy install the targets'
# paths exist and nothing is changed.
foreach(_dep std_msgs builtin_interfaces geometry_msgs action_msgs unique_identifier_msgs service_msgs)
  if(TARGET ${_dep}::${_dep}__rosidl_generator_py)
    get_target_property(_incs ${_dep}::${_dep}__rosidl_generator_py INTERFACE_INCLUDE_DIRECTORIES)
    set(_missing FALSE)
    foreach(_inc IN LISTS _incs)
      if(NOT EXISTS "${_inc}")
        set(_missing TRUE)
      endif()
    endforeach()
    if(_missing)
      find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
      set_property(TARGET ${_dep}::${_dep}__rosidl_generator_py PROPERTY
        INTERFACE_INCLUDE_DIRECTORIES ${Python3_INCLUDE_DIRS} ${Python3_NumPy_INCLUDE_DIRS})
    endif()
  endif()
endforeach()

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
