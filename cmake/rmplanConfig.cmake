# CMake package of rmplan's C++ face (the OMPL plugin), used from the source tree after `cargo build --release`:
#   cmake -Drmplan_DIR=<repo>/cmake ...   or   cmake -DCMAKE_PREFIX_PATH=<repo> ...
#   find_package(rmplan REQUIRED)
#   target_link_libraries(app PRIVATE rmplan::rmplan)
# rmplan::rmplan carries the include paths (include/, OMPL 1.5, Eigen), C++17 and the link libraries. OMPL and
# FCL are linked by name: Debian's OMPL package files name Boost libraries that are not installed.
get_filename_component(_rmplan_root "${CMAKE_CURRENT_LIST_DIR}/.." ABSOLUTE)
set(_rmplan_library "${_rmplan_root}/target/release/librmplan.a")

macro(_rmplan_fail message)
  set(rmplan_FOUND FALSE)
  set(rmplan_NOT_FOUND_MESSAGE "${message}")
  return()
endmacro()

if(NOT EXISTS "${_rmplan_library}")
  _rmplan_fail("${_rmplan_library} is missing: run `cargo build --release` in ${_rmplan_root}")
endif()
find_path(RMPLAN_OMPL_INCLUDE_DIR ompl/base/Planner.h HINTS /usr/include/ompl-1.5 PATH_SUFFIXES ompl-1.5)
find_path(RMPLAN_EIGEN_INCLUDE_DIR Eigen/Core HINTS /usr/include/eigen3 PATH_SUFFIXES eigen3)
find_library(RMPLAN_OMPL_LIBRARY ompl)
find_library(RMPLAN_FCL_LIBRARY fcl)
foreach(_rmplan_dependency RMPLAN_OMPL_INCLUDE_DIR RMPLAN_EIGEN_INCLUDE_DIR RMPLAN_OMPL_LIBRARY RMPLAN_FCL_LIBRARY)
  if(NOT ${_rmplan_dependency})
    _rmplan_fail("${_rmplan_dependency} not found (Debian: apt-get install libompl-dev libfcl-dev libeigen3-dev)")
  endif()
endforeach()
include(CMakeFindDependencyMacro)
find_dependency(Threads)

if(NOT TARGET rmplan::rmplan)
  add_library(rmplan::rmplan STATIC IMPORTED)
  set_target_properties(rmplan::rmplan PROPERTIES
    IMPORTED_LOCATION "${_rmplan_library}"
    IMPORTED_LINK_INTERFACE_LANGUAGES CXX
    INTERFACE_INCLUDE_DIRECTORIES "${_rmplan_root}/include;${RMPLAN_OMPL_INCLUDE_DIR};${RMPLAN_EIGEN_INCLUDE_DIR}"
    INTERFACE_COMPILE_FEATURES cxx_std_17
    INTERFACE_LINK_LIBRARIES "${RMPLAN_OMPL_LIBRARY};${RMPLAN_FCL_LIBRARY};Threads::Threads;${CMAKE_DL_LIBS};m")
endif()
set(rmplan_INCLUDE_DIRS "${_rmplan_root}/include;${RMPLAN_OMPL_INCLUDE_DIR};${RMPLAN_EIGEN_INCLUDE_DIR}")
set(rmplan_LIBRARIES rmplan::rmplan)
