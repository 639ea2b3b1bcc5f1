# The C++ integration tests, built against rmplan's CMake package as any OMPL user would:
#   cmake -S tests/cpp -B target/cpp -DCMAKE_PREFIX_PATH=<repo> && cmake --build target/cpp && ctest --test-dir target/cpp
cmake_minimum_required(VERSION 3.16)
project(rmplan_cpp_tests CXX)

find_package(rmplan 0.1 REQUIRED)
enable_testing()
get_filename_component(RMPLAN_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)

function(rmplan_test_program name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE rmplan::rmplan)
  target_compile_definitions(${name} PRIVATE RMPLAN_ROOT="${RMPLAN_ROOT}")
endfunction()

foreach(name plugin_checks ompl_rrtstar_with_rm_objective rrtstar_rm_seed_path joint_goal_motion_cost
             safe_time_objective)
  rmplan_test_program(${name})
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES TIMEOUT 60)
endforeach()

# One test per OMPL optimizing planner, each with a 1 s planning budget; FMT* returns once its batch is solved:
# ~0.2 s with RM at the ends of each motion, ~3 s since RM is integrated along every motion (its batch costs each
# of ~1000 samples against its neighbours), so its cap is 10 s.
rmplan_test_program(ompl_optimizing_planners)
foreach(planner RRTstar InformedRRTstar BITstar ABITstar AITstar PRMstar LazyPRMstar FMT RRTXstatic path-length)
  set(budget 1)
  set(cap 10)
  if(planner STREQUAL "FMT")
    set(budget 10)
    set(cap 30)
  endif()
  add_test(NAME ompl_planner.${planner} COMMAND ompl_optimizing_planners ${planner} ${budget})
  set_tests_properties(ompl_planner.${planner} PROPERTIES TIMEOUT ${cap})
endforeach()
