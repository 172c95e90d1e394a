# Prometheus for one ilot cell (deploy/compose: every service on the host network, loopback
# ports of services/rpc/include/ilot/rpc/ports.h). Each job is named after its service; every
# target carries system="ilot" (the alert rules select on it) and cell="<cell>".
#   prometheus --config.file=deploy/prometheus/prometheus.yml
# Checked by tests/deploy/prometheus_test.sh (promtool check config, check rules, test rules).
# With --metrics-auth on the services, add `basic_auth:` to each job.
global:
  scrape_interval: 5s
  scrape_timeout: 4s
  evaluation_interval: 5s
  external_labels:
    system: ilot

rule_files:
  - rules/ilot-alerts.yml

scrape_configs:
  - job_name: lut-job
    static_configs:
      - targets: ["127.0.0.1:9461"]
        labels: {system: ilot, cell: cell-1}
  - job_name: cspace
    static_configs:
      - targets: ["127.0.0.1:9462"]
        labels: {system: ilot, cell: cell-1}
  - job_name: planning
    static_configs:
      - targets: ["127.0.0.1:9463"]
        labels: {system: ilot, cell: cell-1}
  - job_name: ilot-sim
    static_configs:
      - targets: ["127.0.0.1:9464"]
        labels: {system: ilot, cell: cell-1}
  - job_name: perception
    static_configs:
      - targets: ["127.0.0.1:9465"]
        labels: {system: ilot, cell: cell-1}
  - job_name: safety-monitor
    static_configs:
      - targets: ["127.0.0.1:9466"]
        labels: {system: ilot, cell: cell-1}
  # The mission service (services/mission, planned: its binary is built by its own issue).
  - job_name: mission
    static_configs:
      - targets: ["127.0.0.1:9467"]
        labels: {system: ilot, cell: cell-1}
