cmake_minimum_required(VERSION 3.8)
project(movingmass_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

# The .msg files live in the repository's top-level msg/ folder, beside the ament_python package
# that uses them. rosidl takes an absolute interface as "<base dir>:<path relative to it>".
get_filename_component(MSG_BASE "${CMAKE_CURRENT_SOURCE_DIR}/.." ABSOLUTE)
file(GLOB _msg_files RELATIVE "${MSG_BASE}" "${MSG_BASE}/msg/*.msg")
list(SORT _msg_files)
set(_interfaces "")
foreach(_f ${_msg_files})
  list(APPEND _interfaces "${MSG_BASE}:${_f}")
endforeach()

rosidl_generate_interfaces(${PROJECT_NAME}
  ${_interfaces}
  DEPENDENCIES builtin_interfaces std_msgs)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
