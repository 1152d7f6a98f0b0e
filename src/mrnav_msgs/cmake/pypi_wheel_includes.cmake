# Workaround for the ROS 2 Jazzy wheels from PyPI, shared by the interface packages this repository builds
# (src/mrnav_msgs, whose file this is, so that the package builds on its own in a colcon workspace; and
# interfaces/tf2_msgs, which includes it from here): the wheels' exported <dep>::<dep>__rosidl_generator_py targets carry the
# include directories of the image the wheels were built in, which do not exist here. Point them at this machine's
# Python and NumPy headers. On a normal Jazzy install the targets' paths exist and nothing is changed.
function(mrnav_fix_wheel_python_includes)
  foreach(_dep IN LISTS ARGN)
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
endfunction()
