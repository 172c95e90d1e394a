# libFuzzer targets, one per parser of outside input (README.md). Built only in the clang-14 tree
# that scripts/fuzz.sh configures (-DILOT_FUZZ=ON): the libraries there are compiled with
# -fsanitize=fuzzer-no-link,address,undefined, the fuzzers linked with -fsanitize=fuzzer too.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "ILOT_FUZZ needs clang (libFuzzer): use scripts/fuzz.sh")
endif()

# ilot_fuzzer(NAME n SOURCES ... DEPS ...): build-fuzz/fuzz/<n>, run by scripts/fuzz.sh.
function(ilot_fuzzer)
  cmake_parse_arguments(A "" "NAME" "SOURCES;DEPS" ${ARGN})
  add_executable(${A_NAME} ${A_SOURCES})
  target_link_libraries(${A_NAME} PRIVATE ${A_DEPS})
  target_compile_options(${A_NAME} PRIVATE -fsanitize=fuzzer)
  target_link_options(${A_NAME} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${A_NAME} PRIVATE ILOT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  set_target_properties(${A_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  ilot_warnings(${A_NAME})
endfunction()

# File formats.
ilot_fuzzer(NAME npy_fuzz SOURCES npy_fuzz.cc DEPS ilot::npy)
ilot_fuzzer(NAME lut_file_fuzz SOURCES lut_file_fuzz.cc DEPS ilot::lut ilot::cspace)
ilot_fuzzer(NAME ilotlog_fuzz SOURCES ilotlog_fuzz.cc DEPS ilot::scenario)

# YAML loaders.
ilot_fuzzer(NAME robot_yaml_fuzz SOURCES robot_yaml_fuzz.cc DEPS ilot::robot)
ilot_fuzzer(NAME part_yaml_fuzz SOURCES part_yaml_fuzz.cc DEPS ilot::robot)
# Scene::Parse alone: scene.cc without the offline pipeline the rest of ilot_scene carries.
ilot_fuzzer(NAME scene_yaml_fuzz
  SOURCES scene_yaml_fuzz.cc ${CMAKE_SOURCE_DIR}/common/scene/src/scene.cc
  DEPS ilot::cspace ilot::robot ilot::grid ilot::util yaml-cpp)
target_include_directories(scene_yaml_fuzz PRIVATE ${CMAKE_SOURCE_DIR}/common/scene/include)
ilot_fuzzer(NAME scenario_yaml_fuzz SOURCES scenario_yaml_fuzz.cc DEPS ilot::scenario)

# Proto -> domain conversions of the services (the adapters' conversion files, without gRPC).
ilot_fuzzer(NAME grid_proto_fuzz SOURCES grid_proto_fuzz.cc DEPS ilot::proto_convert ilot::grid)
ilot_fuzzer(NAME perception_proto_fuzz
  SOURCES perception_proto_fuzz.cc ${CMAKE_SOURCE_DIR}/services/perception/frame_convert.cc
  DEPS ilot::proto ilot::scenario ilot::perception ilot::sensors)
target_include_directories(perception_proto_fuzz PRIVATE ${CMAKE_SOURCE_DIR}/services/perception)
ilot_fuzzer(NAME sim_proto_fuzz
  SOURCES sim_proto_fuzz.cc ${CMAKE_SOURCE_DIR}/services/sim/sim_convert.cc
  DEPS ilot::proto ilot::scenario)
target_include_directories(sim_proto_fuzz PRIVATE ${CMAKE_SOURCE_DIR}/services/sim)

# clang 14 warns about a few things GCC 12 (the project's compiler, -Werror) does not: in this
# tree they are shown but not fatal (the GCC build keeps the project warning-free).
function(ilot_fuzz_no_werror dir)
  get_property(_targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  foreach(t IN LISTS _targets)
    get_target_property(_type ${t} TYPE)
    if(NOT _type STREQUAL "INTERFACE_LIBRARY" AND NOT _type STREQUAL "UTILITY")
      target_compile_options(${t} PRIVATE -Wno-error)
    endif()
  endforeach()
  get_property(_subdirs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
  foreach(d IN LISTS _subdirs)
    ilot_fuzz_no_werror(${d})
  endforeach()
endfunction()
ilot_fuzz_no_werror(${CMAKE_SOURCE_DIR}/common)
ilot_fuzz_no_werror(${CMAKE_SOURCE_DIR}/services)
