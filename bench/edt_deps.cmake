# Third-party distance transforms that `ilot-bench edt` compares against (bench/edt_bench.cc).
# Their headers are added as SYSTEM includes so the project's -Werror policy applies to our code
# only; UseITK.cmake is not included because it would add non-system include paths to the whole
# bench directory (we need no ITK IO factories).
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
# ITKConfig.cmake configures every installed module, and ITKHDF5's find_package(HDF5 C CXX)
# try-compiles a C file: the C language must be enabled (we compile no C ourselves).
enable_language(C)
find_package(ITK REQUIRED COMPONENTS ITKCommon ITKDistanceMap)
target_include_directories(ilot-bench SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS} ${ITK_INCLUDE_DIRS})
target_link_libraries(ilot-bench PRIVATE ${OpenCV_LIBS} ${ITK_LIBRARIES} ilot::edt ilot::npy)
