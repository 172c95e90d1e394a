# ilot: the launcher (`ilot up`): every service and ilot-sim as processes, a mission, a report and
# a plot. Its own binary, apart from ilotctl, because it links OpenCV for the plot and runs the
# cell's processes; ilotctl stays a thin client of the APIs.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_executable(ilot main.cc up_cmd.cc cell.cc report.cc)
ilot_warnings(ilot)
target_include_directories(ilot SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(ilot PRIVATE ilot::util ilot::proto ilot::proto_convert ilot::grpc_client_proto
  ilot::rpc_client ilot::scenario ilot::grid ${OpenCV_LIBS})
