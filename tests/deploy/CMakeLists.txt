# Checks of deploy/ (labels: deploy; container for those that run podman). Each skips with
# exit code 77 and a message when its tool (promtool, podman, Debian's python3-kubernetes) is
# absent. Python tests use Debian's interpreter (/usr/bin/python3: python3-yaml, python3-kubernetes).
set(_py /usr/bin/python3)

add_test(NAME deploy_prometheus COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/prometheus_test.sh)
set_tests_properties(deploy_prometheus PROPERTIES LABELS deploy TIMEOUT 120 SKIP_RETURN_CODE 77)

add_test(NAME deploy_k8s COMMAND ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/k8s_test.py)
set_tests_properties(deploy_k8s PROPERTIES LABELS deploy TIMEOUT 120 SKIP_RETURN_CODE 77)

# The runtime image's package list covers every library the built executables load, and nothing
# more (build-local.sh --check-only: no podman needed).
add_test(NAME deploy_runtime_packages COMMAND bash ${CMAKE_SOURCE_DIR}/deploy/containers/build-local.sh
         --bin ${CMAKE_BINARY_DIR}/bin --check-only)
set_tests_properties(deploy_runtime_packages PROPERTIES LABELS deploy TIMEOUT 300)

# Dashboard and alert-rule queries against a live cell (processes) and a real Prometheus.
add_test(NAME deploy_observability COMMAND ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/observability_test.py
         ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/test-certs)
set_tests_properties(deploy_observability PROPERTIES LABELS "deploy;integration" TIMEOUT 400
                     SKIP_RETURN_CODE 77 FIXTURES_REQUIRED tls RUN_SERIAL TRUE)

# One cell as containers: podman, podman-compose, Prometheus (label container).
add_test(NAME container_cell COMMAND ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/container_test.py
         ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/test-certs)
set_tests_properties(container_cell PROPERTIES LABELS container TIMEOUT 900 SKIP_RETURN_CODE 77
                     FIXTURES_REQUIRED tls RUN_SERIAL TRUE)

add_test(NAME deploy_static COMMAND ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/static_test.py)
set_tests_properties(deploy_static PROPERTIES LABELS deploy TIMEOUT 60 SKIP_RETURN_CODE 77)
