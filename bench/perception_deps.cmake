# perception_bench compares the semantic grid against OctoMap's insertPointCloud.
find_package(octomap REQUIRED)
target_include_directories(ilot-bench SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(ilot-bench PRIVATE ${OCTOMAP_LIBRARIES})
