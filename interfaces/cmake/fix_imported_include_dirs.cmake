# Injected by vtol_tracking.interfaces.build() with -DCMAKE_PROJECT_INCLUDE=<this file>.
#
# The PyPI ROS 2 wheels ship CMake export files (<pkg>__rosidl_generator_pyExport.cmake) whose
# imported targets carry the include paths of the machine that built the wheels, for Python and
# for numpy (e.g. /opt/python/cp311-cp311/include/python3.11). A message package that depends on
# other message packages (std_msgs, geometry_msgs) links those targets, and CMake refuses to
# generate with an imported target that names a non-existent include directory.
#
# This file changes nothing in the venv: after the project's CMakeLists.txt has run (a deferred
# call), it rewrites, in this configure run only, each non-existent INTERFACE_INCLUDE_DIRECTORIES
# entry of the imported targets: a .../include/python3.X path becomes VTOL_PYTHON_INCLUDE_DIR
# (sysconfig 'include'), a numpy .../include path becomes VTOL_NUMPY_INCLUDE_DIR
# (numpy.get_include()). Existing paths are left alone, so on a real ROS install it is a no-op.
cmake_minimum_required(VERSION 3.21)  # cmake_language(DEFER) 3.19, IMPORTED_TARGETS 3.21

function(_vtol_fix_imported_include_dirs)
  get_directory_property(_targets DIRECTORY "${CMAKE_SOURCE_DIR}" IMPORTED_TARGETS)
  set(_fixed 0)
  foreach(_t IN LISTS _targets)
    get_target_property(_dirs ${_t} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT _dirs)
      continue()
    endif()
    set(_new "")
    set(_changed FALSE)
    foreach(_d IN LISTS _dirs)
      if(NOT _d MATCHES "^\\$<" AND NOT EXISTS "${_d}")
        if(_d MATCHES "numpy/.*include$" AND VTOL_NUMPY_INCLUDE_DIR)
          set(_d "${VTOL_NUMPY_INCLUDE_DIR}")
          set(_changed TRUE)
        elseif(_d MATCHES "/include/python[0-9]+\\.[0-9]+[a-z]*$" AND VTOL_PYTHON_INCLUDE_DIR)
          set(_d "${VTOL_PYTHON_INCLUDE_DIR}")
          set(_changed TRUE)
        endif()
      endif()
      list(APPEND _new "${_d}")
    endforeach()
    if(_changed)
      list(REMOVE_DUPLICATES _new)
      set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_new}")
      math(EXPR _fixed "${_fixed} + 1")
    endif()
  endforeach()
  message(STATUS "vtol_tracking: rewrote the Python/numpy include paths of ${_fixed} imported targets")
endfunction()

cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _vtol_fix_imported_include_dirs)
