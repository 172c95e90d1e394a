#!/usr/bin/env bash
# deploy/prometheus: the scrape config and the alert rules are valid (promtool check), the rules'
# unit tests pass (promtool test rules), and the unit tests can fail: copies of the rules with a
# threshold or a `for:` changed must fail them. Skips (CTest SKIP_RETURN_CODE 77) without promtool
# (Debian's `prometheus` package, in scripts/packages.txt).
set -euo pipefail
src=$(cd "$(dirname "$0")/../.." && pwd)/deploy/prometheus
if ! command -v promtool >/dev/null; then
  echo "SKIP: promtool not installed (apt-get install prometheus)"
  exit 77
fi
promtool check config "$src/prometheus.yml"
promtool check rules "$src/rules/ilot-alerts.yml"
promtool test rules "$src/rules/ilot-alerts.test.yml"

# Mutants: each must make `promtool test rules` fail.
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mutate() {  # mutate NAME SED-EXPRESSION
  cp "$src/rules/ilot-alerts.test.yml" "$tmp/"
  sed -e "$2" "$src/rules/ilot-alerts.yml" >"$tmp/ilot-alerts.yml"
  if cmp -s "$src/rules/ilot-alerts.yml" "$tmp/ilot-alerts.yml"; then
    echo "FAIL: mutant '$1' changed nothing (the rules file moved on: update this test)"
    exit 1
  fi
  if promtool test rules "$tmp/ilot-alerts.test.yml" >"$tmp/out" 2>&1; then
    echo "FAIL: the unit tests pass with mutant '$1'"
    exit 1
  fi
  echo "ok: mutant '$1' is caught"
}
mutate "service down without for:" '/alert: IlotServiceDown/,/for:/{/for:/d}'
mutate "separation margin 0.10 -> 0.04" 's/(ilot_safety_separation_meters) < 0.10/(ilot_safety_separation_meters) < 0.04/'
mutate "separation alert while stopped" 's/ilot_safety_speed_override > 0/ilot_safety_speed_override >= 0/'
mutate "latency budget 150 -> 250 ms" 's/le) (rate(ilot_safety_e2e_latency_seconds_bucket\[5m\]))) > 0.150/le) (rate(ilot_safety_e2e_latency_seconds_bucket[5m]))) > 0.250/'
mutate "stale inputs: never-received ignored" 's/ or ilot_safety_input_age_seconds < 0//'
mutate "stop rate 2 -> 4 a minute" 's/\* 60 > 2/* 60 > 4/'
mutate "LUT build failures: cancelled counted" 's/ilot_lut_builds_total{result="failed"}/ilot_lut_builds_total{result=~"failed|cancelled"}/'
mutate "mission aborts: wrong event type" 's/type="ABORTED"/type="COMPLETED"/'
echo "prometheus_test: ok"
