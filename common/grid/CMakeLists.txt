add_library(ilot_grid INTERFACE)
add_library(ilot::grid ALIAS ilot_grid)
target_include_directories(ilot_grid INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ilot_grid INTERFACE Eigen3::Eigen)
