# Every folder under common/ with a CMakeLists.txt is a pure C++ library (no gRPC, no metrics).
# Order matters only for readability: CMake resolves targets after all folders are read.
file(GLOB _libs LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT _libs)
# -DILOT_EXCLUDE="a;b" leaves libraries out of a developer build (not used by CI).
set(ILOT_EXCLUDE "" CACHE STRING "common/ libraries to leave out")
foreach(lib IN LISTS _libs)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${lib}/CMakeLists.txt AND NOT lib IN_LIST ILOT_EXCLUDE)
    add_subdirectory(${lib})
  endif()
endforeach()
