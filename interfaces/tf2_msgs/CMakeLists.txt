cmake_minimum_required(VERSION 3.8)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

# The PyPI wheels' exported Python generator targets name include directories of the image they were built in:
# point them at this machine's Python and NumPy headers (as src/mrnav_msgs/CMakeLists.txt does).
foreach(_dep builtin_interfaces std_msgs geometry_msgs service_msgs)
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
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
