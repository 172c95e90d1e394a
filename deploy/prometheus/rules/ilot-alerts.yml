# Alert rules for ilot cells. Every metric named here is one the services export (checked
# against a live scrape by tests/deploy/observability_test.py), except ilot_mission_* (the mission
# service, deploy/grafana/planned-metrics.txt) and kube_job_status_failed (kube-state-metrics,
# on Kubernetes only). Unit tests: ilot-alerts.test.yml (promtool test rules).
# Thresholds are the cell's budgets; change them here and in the tests together.
groups:
  - name: ilot-availability
    rules:
      - alert: IlotServiceDown
        expr: up{system="ilot"} == 0
        for: 30s
        labels:
          severity: critical
        annotations:
          summary: "{{ $labels.job }} on {{ $labels.instance }} is down"
          description: >-
            Prometheus could not scrape {{ $labels.job }} ({{ $labels.cell }}) for 30 s. A
            missing safety input makes the safety monitor hold the robot in a protective stop.

      - alert: IlotControllerLostSupervisor
        expr: increase(ilot_controller_supervisor_timeouts_total[5m]) > 0
        labels:
          severity: critical
        annotations:
          summary: "the robot controller stopped the robot by itself ({{ $labels.cell }})"
          description: >-
            No command from the safety monitor arrived within the controller's deadline
            {{ $value }} times in 5 min: the controller held the robot (fail-safe).

  - name: ilot-safety
    rules:
      - alert: IlotSafetyInputStale
        # The monitor stops the robot at each input's deadline (a few source periods); this
        # alert tells the operators that an input stays stale (or never arrived: age -1).
        expr: ilot_safety_input_age_seconds > 1 or ilot_safety_input_age_seconds < 0
        for: 30s
        labels:
          severity: warning
        annotations:
          summary: "safety input {{ $labels.input }} is stale ({{ $labels.cell }})"
          description: >-
            The newest data of {{ $labels.input }} is {{ $value }} s old (-1: never received)
            for 30 s; the robot is held in a protective stop.

      - alert: IlotProtectiveStopRateHigh
        # More than 2 protective stops a minute over 10 minutes, of any reason.
        expr: sum by (cell, instance) (rate(ilot_safety_protective_stops_total[10m])) * 60 > 2
        labels:
          severity: warning
        annotations:
          summary: "{{ $value | printf \"%.1f\" }} protective stops per minute ({{ $labels.cell }})"
          description: >-
            Frequent protective stops cost throughput: look at the stops by reason (stale,
            zone, separation) on the cell's dashboard.

      - alert: IlotSeparationBelowMargin
        # A person closer than 10 cm to a control point while the monitor lets the robot move
        # (override > 0). With a stop (override 0) a short separation is what the stop is for.
        expr: >-
          min by (cell, instance) (ilot_safety_separation_meters) < 0.10
          and on (cell, instance) ilot_safety_speed_override > 0
        labels:
          severity: critical
        annotations:
          summary: "separation {{ $value | printf \"%.3f\" }} m below the 0.10 m margin while moving"
          description: >-
            The safety monitor let the robot move with a person within 10 cm of a control point
            ({{ $labels.cell }}): check perception coverage and the SSM constants.

      - alert: IlotE2ELatencyHigh
        # Sensor timestamp to the command at the controller, p99 over 5 min, budget 150 ms.
        expr: >-
          histogram_quantile(0.99,
            sum by (cell, instance, le) (rate(ilot_safety_e2e_latency_seconds_bucket[5m]))) > 0.150
        for: 1m
        labels:
          severity: warning
        annotations:
          summary: "e2e latency p99 {{ $value | printf \"%.3f\" }} s above the 150 ms budget"
          description: >-
            Sensor source time to the controller's command, p99 over 5 min ({{ $labels.cell }}).

  - name: ilot-lut
    rules:
      - alert: IlotLutBuildRejected
        # SubmitBuild calls lut-job refused (invalid robot, grid, parts), code = gRPC status number.
        expr: >-
          sum by (cell, instance) (increase(ilot_rpc_total{service="lut-job",
            method="/ilot.v1.LutJobService/SubmitBuild", code!="0"}[15m])) > 0
        labels:
          severity: warning
        annotations:
          summary: "lut-job refused {{ $value }} LUT builds in 15 min ({{ $labels.cell }})"

      - alert: IlotLutBuildFailed
        # A build lut-job accepted and then failed (a shard worker, the merge or the result's
        # verification; services/lut_job/build_metrics.h). Cancelled builds are result="cancelled".
        expr: sum by (cell, instance) (increase(ilot_lut_builds_total{result="failed"}[15m])) > 0
        labels:
          severity: warning
        annotations:
          summary: "{{ $value }} LUT builds failed in lut-job in 15 min ({{ $labels.cell }})"

      - alert: IlotLutBuildJobFailed
        # The cluster build (deploy/k8s: the Indexed Job and its merge Job), kube-state-metrics.
        expr: kube_job_status_failed{job_name=~"ilot-lut-.*"} > 0
        labels:
          severity: critical
        annotations:
          summary: "LUT build Job {{ $labels.job_name }} has {{ $value }} failed pods"

  - name: ilot-mission
    rules:
      - alert: IlotMissionAborts
        expr: sum by (cell, instance) (increase(ilot_mission_events_total{type="ABORTED"}[15m])) > 0
        labels:
          severity: warning
        annotations:
          summary: "{{ $value }} missions aborted in 15 min ({{ $labels.cell }})"
