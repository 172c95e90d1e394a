# Checks of deploy/ (labels: deploy; container for those that run podman). Each skips with
# exit code 77 and a message when its tool (promtool, podman, Debian's python3-kubernetes) is
# absent. Python tests use Debian's interpreter (/usr/bin/python3: python3-yaml, python3-kubernetes).
set(_py /usr/bin/python3)

add_test(NAME deploy_prometheus COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/prometheus_test.sh)
set_tests_properties(deploy_prometheus PROPERTIES LABELS deploy TIMEOUT 120 SKIP_RETURN_CODE 77)

add_test(NAME deploy_k8s COMMAND ${_py} ${CMAKE_CURRENT_SOURCE_DIR}/k8s_test.py)
set_tests_properties(deploy_k8s PROPERTIES LABELS deploy TIMEOUT 120 SKIP_RETURN_CODE 77)
