cmake_minimum_required(VERSION 3.20)
project(drill_sim_msgs)

# Two ways to build this package:
#
# * a ROS 2 workspace (colcon, ament_cmake): nothing below is special;
# * pip / scikit-build-core into a Python venv whose ROS 2 comes from the PyPI wheels
#   (ros-rclpy, ros-std-msgs, ...; see ../scripts/install_msgs.sh). There the venv itself is
#   the ament prefix, and the wheels' exported targets carry include directories of the
#   machine they were built on (/opt/python/...), which are fixed up at the end of this file.

if(DEFINED SKBUILD)
  # The venv running pip is the ament/CMake prefix holding the ROS 2 wheels.
  execute_process(
    COMMAND "${Python3_EXECUTABLE}" -c "import sys; print(sys.prefix)"
    OUTPUT_VARIABLE _drill_sim_msgs_venv
    OUTPUT_STRIP_TRAILING_WHITESPACE
    COMMAND_ERROR_IS_FATAL ANY)
  list(PREPEND CMAKE_PREFIX_PATH "${_drill_sim_msgs_venv}")
  if(NOT "$ENV{AMENT_PREFIX_PATH}" MATCHES "${_drill_sim_msgs_venv}")
    set(ENV{AMENT_PREFIX_PATH} "${_drill_sim_msgs_venv}:$ENV{AMENT_PREFIX_PATH}")
  endif()
endif()

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/DrillState.msg"
  "msg/LateralStation.msg"
  "msg/LateralState.msg"
  "srv/Step.srv"
  DEPENDENCIES std_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

# PyPI ROS 2 wheels: their exported *__rosidl_generator_py targets name the Python and
# numpy include directories of the wheel builder (/opt/python/cpXY-cpXY/...), which CMake
# rejects at generate time because they do not exist here. Replace exactly those entries
# (non-existent, under /opt/python/) with this interpreter's directories. In a regular ROS 2
# install every include directory exists, so this changes nothing there.
function(_drill_sim_msgs_fix_wheel_include_dirs)
  get_property(_targets DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}" PROPERTY IMPORTED_TARGETS)
  set(_fixed "")
  foreach(_target IN LISTS _targets)
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT _dirs)
      continue()
    endif()
    set(_new "")
    set(_changed FALSE)
    foreach(_dir IN LISTS _dirs)
      if(_dir MATCHES "^/opt/python/" AND NOT EXISTS "${_dir}")
        set(_changed TRUE)
      else()
        list(APPEND _new "${_dir}")
      endif()
    endforeach()
    if(_changed)
      if(NOT Python3_INCLUDE_DIRS OR NOT Python3_NumPy_INCLUDE_DIRS)
        find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
      endif()
      list(APPEND _new ${Python3_INCLUDE_DIRS} ${Python3_NumPy_INCLUDE_DIRS})
      list(REMOVE_DUPLICATES _new)
      set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_new}")
      list(APPEND _fixed ${_target})
    endif()
  endforeach()
  if(_fixed)
    list(LENGTH _fixed _count)
    message(STATUS "drill_sim_msgs: replaced the wheel builder's /opt/python include "
      "directories of ${_count} imported targets with ${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
  endif()
endfunction()
_drill_sim_msgs_fix_wheel_include_dirs()
