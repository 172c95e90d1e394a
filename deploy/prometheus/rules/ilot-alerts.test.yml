# promtool test rules deploy/prometheus/rules/ilot-alerts.test.yml
# Each alert: a case where it fires (with its labels) and one where it must stay silent.
rule_files:
  - ilot-alerts.yml
evaluation_interval: 5s

tests:
  # A target down for 30 s fires; one that comes back after 20 s does not.
  - interval: 5s
    input_series:
      - series: 'up{system="ilot", job="planning", instance="127.0.0.1:9463", cell="cell-1"}'
        values: '1 1 0 0 0 0 0 0 0 0 0 0'
      - series: 'up{system="ilot", job="cspace", instance="127.0.0.1:9462", cell="cell-1"}'
        values: '1 0 0 0 0 1 1 1 1 1 1 1'
      - series: 'up{system="other", job="x", instance="h:1"}'
        values: '0 0 0 0 0 0 0 0 0 0 0 0'
    alert_rule_test:
      - eval_time: 20s
        alertname: IlotServiceDown
        exp_alerts: []
      - eval_time: 55s
        alertname: IlotServiceDown
        exp_alerts:
          - exp_labels:
              severity: critical
              system: ilot
              job: planning
              instance: 127.0.0.1:9463
              cell: cell-1
            exp_annotations:
              summary: "planning on 127.0.0.1:9463 is down"
              description: "Prometheus could not scrape planning (cell-1) for 30 s. A missing safety input makes the safety monitor hold the robot in a protective stop."

  # The controller held the robot by itself once.
  - interval: 15s
    input_series:
      - series: 'ilot_controller_supervisor_timeouts_total{job="ilot-sim", instance="i", cell="cell-1"}'
        values: '0 0 0 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1'
    alert_rule_test:
      - eval_time: 30s
        alertname: IlotControllerLostSupervisor
        exp_alerts: []
      - eval_time: 60s
        alertname: IlotControllerLostSupervisor
        exp_alerts:
          - exp_labels: {severity: critical, job: ilot-sim, instance: i, cell: cell-1}
            exp_annotations: {summary: "the robot controller stopped the robot by itself (cell-1)", description: "No command from the safety monitor arrived within the controller's deadline 1 times in 5 min: the controller held the robot (fail-safe)."}
      - eval_time: 9m
        alertname: IlotControllerLostSupervisor
        exp_alerts: []

  # The ToF camera's age stays at 2 s (fires after 30 s); joints are fresh; the LiDAR never
  # arrived (-1, fires); the RGB camera is stale for only 20 s (silent).
  - interval: 10s
    input_series:
      - series: 'ilot_safety_input_age_seconds{input="sensor:tof_top", instance="m", cell="cell-1"}'
        values: '0.05 2 2 2 2 2 2'
      - series: 'ilot_safety_input_age_seconds{input="joints", instance="m", cell="cell-1"}'
        values: '0.01 0.02 0.01 0.03 0.02 0.01 0.02'
      - series: 'ilot_safety_input_age_seconds{input="sensor:lidar", instance="m", cell="cell-1"}'
        values: '-1 -1 -1 -1 -1 -1 -1'
      - series: 'ilot_safety_input_age_seconds{input="sensor:rgb", instance="m", cell="cell-1"}'
        values: '0.05 3 3 0.05 0.05 0.05 0.05'
    alert_rule_test:
      - eval_time: 20s
        alertname: IlotSafetyInputStale
        exp_alerts: []
      - eval_time: 50s
        alertname: IlotSafetyInputStale
        exp_alerts:
          - exp_labels: {severity: warning, input: "sensor:tof_top", instance: m, cell: cell-1}
            exp_annotations: {summary: "safety input sensor:tof_top is stale (cell-1)", description: "The newest data of sensor:tof_top is 2 s old (-1: never received) for 30 s; the robot is held in a protective stop."}
          - exp_labels: {severity: warning, input: "sensor:lidar", instance: m, cell: cell-1}
            exp_annotations: {summary: "safety input sensor:lidar is stale (cell-1)", description: "The newest data of sensor:lidar is -1 s old (-1: never received) for 30 s; the robot is held in a protective stop."}

  # 3 stops a minute for 10 minutes fires; 1 a minute does not.
  - interval: 1m
    input_series:
      - series: 'ilot_safety_protective_stops_total{reason="separation", instance="m1", cell="cell-1"}'
        values: '0+2x15'
      - series: 'ilot_safety_protective_stops_total{reason="stale", instance="m1", cell="cell-1"}'
        values: '0+1x15'
      - series: 'ilot_safety_protective_stops_total{reason="zone", instance="m2", cell="cell-2"}'
        values: '0+1x15'
    alert_rule_test:
      - eval_time: 12m
        alertname: IlotProtectiveStopRateHigh
        exp_alerts:
          - exp_labels: {severity: warning, instance: m1, cell: cell-1}
            exp_annotations:
              summary: "3.0 protective stops per minute (cell-1)"
              description: "Frequent protective stops cost throughput: look at the stops by reason (stale, zone, separation) on the cell's dashboard."

  # 5 cm while moving fires; 5 cm while stopped (override 0) and 40 cm while moving do not.
  - interval: 5s
    input_series:
      - series: 'ilot_safety_separation_meters{point="tool", instance="m", cell="cell-1"}'
        values: '0.8 0.05 0.05 0.05 0.40'
      - series: 'ilot_safety_separation_meters{point="elbow", instance="m", cell="cell-1"}'
        values: '0.9 0.60 0.60 0.60 0.60'
      - series: 'ilot_safety_speed_override{instance="m", cell="cell-1"}'
        values: '1 0 0.3 0.3 0.3'
    alert_rule_test:
      - eval_time: 5s
        alertname: IlotSeparationBelowMargin
        exp_alerts: []
      - eval_time: 10s
        alertname: IlotSeparationBelowMargin
        exp_alerts:
          - exp_labels: {severity: critical, instance: m, cell: cell-1}
            exp_annotations: {summary: "separation 0.050 m below the 0.10 m margin while moving", description: "The safety monitor let the robot move with a person within 10 cm of a control point (cell-1): check perception coverage and the SSM constants."}
      - eval_time: 20s
        alertname: IlotSeparationBelowMargin
        exp_alerts: []

  # p99 of the e2e latency: every observation in the (0.1, 0.2] bucket fires after 1 min; a
  # second monitor with every observation <= 33 ms stays silent.
  - interval: 15s
    input_series:
      - series: 'ilot_safety_e2e_latency_seconds_bucket{le="0.033", instance="slow", cell="cell-1"}'
        values: '0x40'
      - series: 'ilot_safety_e2e_latency_seconds_bucket{le="0.1", instance="slow", cell="cell-1"}'
        values: '0x40'
      - series: 'ilot_safety_e2e_latency_seconds_bucket{le="0.2", instance="slow", cell="cell-1"}'
        values: '0+100x40'
      - series: 'ilot_safety_e2e_latency_seconds_bucket{le="+Inf", instance="slow", cell="cell-1"}'
        values: '0+100x40'
      - series: 'ilot_safety_e2e_latency_seconds_bucket{le="0.033", instance="fast", cell="cell-1"}'
        values: '0+100x40'
      - series: 'ilot_safety_e2e_latency_seconds_bucket{le="0.1", instance="fast", cell="cell-1"}'
        values: '0+100x40'
      - series: 'ilot_safety_e2e_latency_seconds_bucket{le="0.2", instance="fast", cell="cell-1"}'
        values: '0+100x40'
      - series: 'ilot_safety_e2e_latency_seconds_bucket{le="+Inf", instance="fast", cell="cell-1"}'
        values: '0+100x40'
    alert_rule_test:
      - eval_time: 30s
        alertname: IlotE2ELatencyHigh
        exp_alerts: []
      - eval_time: 3m
        alertname: IlotE2ELatencyHigh
        exp_alerts:
          - exp_labels: {severity: warning, instance: slow, cell: cell-1}
            exp_annotations: {summary: "e2e latency p99 0.199 s above the 150 ms budget", description: "Sensor source time to the controller's command, p99 over 5 min (cell-1)."}

  # A refused SubmitBuild (code 3, INVALID_ARGUMENT) fires; accepted ones (code 0) do not.
  - interval: 1m
    input_series:
      - series: 'ilot_rpc_total{service="lut-job", method="/ilot.v1.LutJobService/SubmitBuild", code="0", instance="l", cell="cell-1"}'
        values: '0+5x20'
      - series: 'ilot_rpc_total{service="lut-job", method="/ilot.v1.LutJobService/SubmitBuild", code="3", instance="l", cell="cell-1"}'
        values: '0 0 0 0 0 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1'
    alert_rule_test:
      - eval_time: 4m
        alertname: IlotLutBuildRejected
        exp_alerts: []
      - eval_time: 6m
        alertname: IlotLutBuildRejected
        exp_alerts:
          - exp_labels: {severity: warning, instance: l, cell: cell-1}
            exp_annotations: {summary: "lut-job refused 1 LUT builds in 15 min (cell-1)"}

  # A failed build fires; done and cancelled builds do not.
  - interval: 1m
    input_series:
      - series: 'ilot_lut_builds_total{result="done", instance="l", cell="cell-1"}'
        values: '0+2x20'
      - series: 'ilot_lut_builds_total{result="cancelled", instance="l", cell="cell-1"}'
        values: '0 1 1 2 2 3 3 3 3 3 3'
      - series: 'ilot_lut_builds_total{result="failed", instance="l", cell="cell-1"}'
        values: '0 0 0 0 0 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1'
    alert_rule_test:
      - eval_time: 4m
        alertname: IlotLutBuildFailed
        exp_alerts: []
      - eval_time: 6m
        alertname: IlotLutBuildFailed
        exp_alerts:
          - exp_labels: {severity: warning, instance: l, cell: cell-1}
            exp_annotations: {summary: "1 LUT builds failed in lut-job in 15 min (cell-1)"}

  - interval: 1m
    input_series:
      - series: 'kube_job_status_failed{job_name="ilot-lut-baxter-shards", namespace="cell-1"}'
        values: '0 0 1'
      - series: 'kube_job_status_failed{job_name="other-job", namespace="cell-1"}'
        values: '3 3 3'
    alert_rule_test:
      - eval_time: 1m
        alertname: IlotLutBuildJobFailed
        exp_alerts: []
      - eval_time: 2m
        alertname: IlotLutBuildJobFailed
        exp_alerts:
          - exp_labels: {severity: critical, job_name: ilot-lut-baxter-shards, namespace: cell-1}
            exp_annotations: {summary: "LUT build Job ilot-lut-baxter-shards has 1 failed pods"}

  # One aborted mission fires; completed ones do not.
  - interval: 1m
    input_series:
      - series: 'ilot_mission_events_total{type="COMPLETED", instance="ms", cell="cell-1"}'
        values: '0+3x20'
      - series: 'ilot_mission_events_total{type="ABORTED", instance="ms", cell="cell-1"}'
        values: '0 0 0 1 1 1'
    alert_rule_test:
      - eval_time: 2m
        alertname: IlotMissionAborts
        exp_alerts: []
      - eval_time: 4m
        alertname: IlotMissionAborts
        exp_alerts:
          - exp_labels: {severity: warning, instance: ms, cell: cell-1}
            exp_annotations: {summary: "1 missions aborted in 15 min (cell-1)"}
