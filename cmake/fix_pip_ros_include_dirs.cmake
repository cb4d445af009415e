# The ROS 2 wheels on PyPI export `<pkg>__rosidl_generator_py` CMake targets whose
# INTERFACE_INCLUDE_DIRECTORIES still name the wheel builder's Python and NumPy
# include directories (/opt/python/...). Where such a directory does not exist on
# this machine, replace it with the local Python and NumPy include directories.
# On a regular ROS 2 install every directory exists and nothing is changed.
# Included by the top-level CMakeLists.txt; runs deferred, after every
# find_package() and rosidl_generate_interfaces() call has imported its targets.

function(demos_ros_fix_pip_include_dirs)
  get_directory_property(_targets DIRECTORY "${CMAKE_SOURCE_DIR}" IMPORTED_TARGETS)
  set(_fixed "")
  foreach(_target IN LISTS _targets)
    if(NOT _target MATCHES "__rosidl_generator_py$")
      continue()
    endif()
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT _dirs)
      continue()
    endif()
    set(_missing FALSE)
    foreach(_dir IN LISTS _dirs)
      if(NOT EXISTS "${_dir}")
        set(_missing TRUE)
      endif()
    endforeach()
    if(_missing)
      if(NOT DEFINED Python3_NumPy_INCLUDE_DIRS)
        find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
      endif()
      set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES
        "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
      list(APPEND _fixed ${_target})
    endif()
  endforeach()
  if(_fixed)
    list(LENGTH _fixed _n)
    message(STATUS "demos_ros: pointed ${_n} pip-wheel rosidl_generator_py targets at the local Python/NumPy headers")
  endif()
endfunction()

cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL demos_ros_fix_pip_include_dirs)
