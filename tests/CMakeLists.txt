# Integration tests: services started as real processes on loopback, driven through gRPC.
file(GLOB _itests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_itest.cc)
foreach(src IN LISTS _itests)
  get_filename_component(_name ${src} NAME_WE)
  ilot_test(NAME ${_name} SOURCES ${src} DEPS ilot::proto ilot::grpc_client_proto ilot::rpc_client ilot::util ilot::lut ilot::cspace_runs LABELS integration)
  target_compile_definitions(${_name} PRIVATE ILOT_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
                                              ILOT_TEST_TLS_DIR="${CMAKE_BINARY_DIR}/test-certs")
  set_tests_properties(${_name} PROPERTIES FIXTURES_REQUIRED tls)
endforeach()
# mission_itest serves a stand-in safety monitor of its own.
target_link_libraries(mission_itest PRIVATE ilot::rpc_server)

# The development CA and certificates every integration test's services and clients use
# (mutual TLS, as in production): made once per build tree by scripts/dev_certs.sh.
add_test(NAME dev_certs COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/dev_certs.sh
         ${CMAKE_BINARY_DIR}/test-certs)
set_tests_properties(dev_certs PROPERTIES FIXTURES_SETUP tls LABELS script TIMEOUT 120)

# Command-line end-to-end checks (bash + Debian's python3-numpy).
add_test(NAME lut_cli_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/lut_cli_test.sh ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(lut_cli_test PROPERTIES LABELS script TIMEOUT 300)

# Formatting of every tracked C++ file (.clang-format), as `clang-format --dry-run -Werror`.
add_test(NAME format COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/check_format.sh)
set_tests_properties(format PROPERTIES LABELS script TIMEOUT 120)

# deploy/: Prometheus rules, Grafana dashboard, Kubernetes manifests, images (tests/deploy).
add_subdirectory(deploy)
# The mission API from Python (Debian's python3-grpcio; stubs generated from the same protos).
find_program(ILOT_DEBIAN_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
add_test(NAME mission_python_test
         COMMAND ${ILOT_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/mission_python_test.py
                 ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/test-certs ${CMAKE_SOURCE_DIR})
set_tests_properties(mission_python_test PROPERTIES LABELS "integration;script" TIMEOUT 120
                     FIXTURES_REQUIRED tls)
# plc_gateway_itest drives the PLC gateway with libmodbus (and mbpoll); it serves a stand-in
# safety monitor of its own.
target_link_libraries(plc_gateway_itest PRIVATE PkgConfig::MODBUS ilot::rpc_server)

# Fuzzing (tests/fuzz/README.md): the libFuzzer targets live in a separate clang tree
# (scripts/fuzz.sh configures build-fuzz/ with -DILOT_FUZZ=ON); ILOT_FUZZ_SMOKE adds a short run
# of every target to this suite.
option(ILOT_FUZZ "build the libFuzzer targets (clang only, scripts/fuzz.sh)" OFF)
if(ILOT_FUZZ)
  add_subdirectory(fuzz)
endif()
option(ILOT_FUZZ_SMOKE "run every fuzz target briefly as the CTest fuzz_smoke" OFF)
if(ILOT_FUZZ_SMOKE)
  add_test(NAME fuzz_smoke COMMAND bash ${CMAKE_SOURCE_DIR}/scripts/fuzz.sh --seconds 20)
  set_tests_properties(fuzz_smoke PROPERTIES LABELS fuzz TIMEOUT 1800 RUN_SERIAL TRUE)
endif()

# ilotctl's ops commands (status, mission ...) against a real mission service; ilot up's smoke run.
add_test(NAME ilotctl_ops_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/ilotctl_ops_test.sh
         ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/test-certs)
set_tests_properties(ilotctl_ops_test PROPERTIES LABELS script TIMEOUT 300 FIXTURES_REQUIRED tls)
add_test(NAME ilot_up_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/ilot_up_test.sh
         ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(ilot_up_test PROPERTIES LABELS script TIMEOUT 600 RUN_SERIAL TRUE)
# fault_itest kills every service of a cell in turn; its MES watcher is the C++ MES client.
target_link_libraries(fault_itest PRIVATE ilot::mes_client)
set_tests_properties(fault_itest PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)
# The cell under MES load (bench/load_bench.cc), short: 15 s (the note's figures: 60 s, the default).
add_test(NAME load_itest COMMAND ilot-bench load --duration-s 15 --tls-dir ${CMAKE_BINARY_DIR}/test-certs
         WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(load_itest PROPERTIES LABELS integration TIMEOUT 300 RUN_SERIAL TRUE
                     FIXTURES_REQUIRED tls)
