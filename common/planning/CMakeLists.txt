find_package(ompl REQUIRED)
find_package(Boost REQUIRED COMPONENTS serialization filesystem system)
ilot_library(NAME planning
  SOURCES src/cspace_grid.cc src/planner.cc src/grid_planners.cc src/ompl_planners.cc
  DEPS ilot::skeleton ilot::util Eigen3::Eigen absl::status absl::statusor absl::strings ${OMPL_LIBRARIES})
# OMPL and Boost headers are third-party: include them as system headers (no -Werror noise).
target_include_directories(ilot_planning SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS} ${Boost_INCLUDE_DIRS})
ilot_test(NAME planning_test SOURCES test/planning_test.cc DEPS ilot::planning)
target_include_directories(planning_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../skeleton/test)
ilot_test(NAME planner_contract_test SOURCES test/planner_contract_test.cc DEPS ilot::planning)
target_include_directories(planner_contract_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../skeleton/test)
# Exact checks (FCL) and planning next to surfaces (issue 14): a library of its own, so the
# grid planners' users that need no exact check link no FCL.
ilot_library(NAME planning_near
  SOURCES src/exact_check.cc src/near.cc
  DEPS ilot::planning ilot::robot ilot::robot_fcl ilot::grid ilot::util absl::status absl::statusor
       absl::strings absl::str_format)
ilot_test(NAME near_test SOURCES test/near_test.cc DEPS ilot::planning_near ilot::maps ilot::scene ilot::scenario)
