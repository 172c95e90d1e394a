"""Helpers of the deploy tests: free ports, gRPC health through `ilotctl health`, /metrics scrapes,
a real Prometheus server (Debian's `prometheus`) fed deploy/prometheus's config with the test's
targets, and the expressions of the dashboard and the alert rules with the metric names they use.
"""
import json
import os
import pathlib
import re
import shutil
import socket
import subprocess
import tempfile
import time
import urllib.error
import urllib.parse
import urllib.request

import yaml

ROOT = pathlib.Path(__file__).resolve().parents[2]
DASHBOARD = ROOT / "deploy" / "grafana" / "ilot-cell.json"
PROMETHEUS_YML = ROOT / "deploy" / "prometheus" / "prometheus.yml"
RULES = ROOT / "deploy" / "prometheus" / "rules" / "ilot-alerts.yml"
PLANNED = ROOT / "deploy" / "grafana" / "planned-metrics.txt"
# Metrics from outside ilot that the rules may name.
EXTERNAL = {"up", "kube_job_status_failed"}


def free_ports(n: int) -> list:
    """n distinct loopback ports that were free a moment ago (all bound at once, then released)."""
    socks = []
    try:
        for _ in range(n):
            s = socket.socket()
            s.bind(("127.0.0.1", 0))
            socks.append(s)
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def health(ilotctl: str, address: str, identity: str, tls_dir: str, timeout_ms: int = 2000):
    """(exit code, output) of `ilotctl health`: 0 when SERVING."""
    p = subprocess.run([ilotctl, "health", "--server", address, "--identity", identity,
                        "--tls-dir", tls_dir, "--timeout-ms", str(timeout_ms)],
                       capture_output=True, text=True)
    return p.returncode, (p.stdout + p.stderr).strip()


def wait_until(predicate, timeout_s: float, what: str, period_s: float = 0.5):
    deadline = time.monotonic() + timeout_s
    last = None
    while time.monotonic() < deadline:
        last = predicate()
        if last:
            return last
        time.sleep(period_s)
    raise AssertionError(f"timed out after {timeout_s:.0f} s waiting for {what} (last: {last!r})")


def http_get(url: str, timeout_s: float = 5) -> str:
    with urllib.request.urlopen(url, timeout=timeout_s) as r:
        return r.read().decode()


def scrape_names(metrics_address: str) -> set:
    """Metric names of one /metrics page: of its samples, and of the families it declares
    (`# TYPE`; a labelled counter has no sample before its first event, e.g. stops by reason)."""
    text = http_get(f"http://{metrics_address}/metrics")
    names = set()
    for line in text.splitlines():
        if line.startswith("# TYPE "):
            _, _, name, kind = line.split()[:4]
            names |= ({f"{name}_bucket", f"{name}_sum", f"{name}_count"}
                      if kind == "histogram" else {name})
        elif line and not line.startswith("#"):
            names.add(re.match(r"[a-zA-Z_:][a-zA-Z0-9_:]*", line).group(0))
    return names


def declared_in_services() -> set:
    """Metric names the services register (`.Name("ilot_...")` in services/), histograms with
    their series suffixes: a labelled family shows nothing in a scrape before its first event."""
    names = set()
    for src in (ROOT / "services").rglob("*.cc"):
        if src.name.endswith("_test.cc"):
            continue
        text = src.read_text()
        for m in re.finditer(r'Build(Counter|Gauge|Histogram|Summary)\(\)\s*\.Name\("([a-z_:0-9]+)"\)',
                             text):
            kind, name = m.groups()
            names |= ({f"{name}_bucket", f"{name}_sum", f"{name}_count"}
                      if kind == "Histogram" else {name})
    return names


def cpu_seconds(pid: int) -> float:
    fields = pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def vm_hwm_kib(pid: int) -> int:
    for line in pathlib.Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1])
    return -1


class Prometheus:
    """A Prometheus server on a free loopback port, scraping `targets` ({job: metrics address})
    with deploy/prometheus/prometheus.yml's jobs, labels and rule files; jobs without a target
    are dropped."""

    def __init__(self, targets: dict, scrape_interval: str = "1s"):
        self.dir = tempfile.mkdtemp(prefix="ilot-prometheus-")
        cfg = yaml.safe_load(PROMETHEUS_YML.read_text())
        cfg["global"]["scrape_interval"] = scrape_interval
        cfg["global"]["evaluation_interval"] = scrape_interval
        cfg["global"]["scrape_timeout"] = scrape_interval
        jobs = []
        for job in cfg["scrape_configs"]:
            if job["job_name"] in targets:
                job["static_configs"][0]["targets"] = [targets[job["job_name"]]]
                jobs.append(job)
        missing = set(targets) - {j["job_name"] for j in jobs}
        if missing:
            raise AssertionError(f"deploy/prometheus/prometheus.yml has no job for {missing}")
        cfg["scrape_configs"] = jobs
        cfg["rule_files"] = [str(RULES)]
        self.config = pathlib.Path(self.dir) / "prometheus.yml"
        self.config.write_text(yaml.safe_dump(cfg))
        (self.port,) = free_ports(1)
        self.url = f"http://127.0.0.1:{self.port}"
        self.log = open(pathlib.Path(self.dir) / "prometheus.log", "w")
        self.proc = subprocess.Popen(
            ["prometheus", f"--config.file={self.config}", f"--storage.tsdb.path={self.dir}/data",
             f"--web.listen-address=127.0.0.1:{self.port}", "--log.level=warn"],
            stdout=self.log, stderr=subprocess.STDOUT)
        wait_until(self._ready, 60, "Prometheus ready")

    def _ready(self):
        if self.proc.poll() is not None:
            raise AssertionError(f"prometheus exited: {self.logs()}")
        try:
            return http_get(self.url + "/-/ready", 1).strip() != ""
        except (urllib.error.URLError, ConnectionError, OSError):
            return False

    def logs(self) -> str:
        self.log.flush()
        return (pathlib.Path(self.dir) / "prometheus.log").read_text()[-4000:]

    def api(self, path: str, **params):
        """(HTTP status, decoded JSON) of an API call; a 4xx answer (bad query) is returned too."""
        url = f"{self.url}/api/v1/{path}?{urllib.parse.urlencode(params)}"
        try:
            with urllib.request.urlopen(url, timeout=10) as r:
                return r.status, json.loads(r.read())
        except urllib.error.HTTPError as e:
            return e.code, json.loads(e.read())

    def query(self, expr: str):
        return self.api("query", query=expr)

    def targets_up(self) -> dict:
        _, j = self.api("targets")
        return {t["labels"]["job"]: t["health"] for t in j["data"]["activeTargets"]}

    def stop(self):
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.log.close()
        shutil.rmtree(self.dir, ignore_errors=True)


# ---------------------------------------------------------------- expressions and metric names
def dashboard_exprs() -> list:
    """(panel title, expr) of every query of the dashboard."""
    dash = json.loads(DASHBOARD.read_text())
    out = []
    for p in dash["panels"]:
        for t in p.get("targets", []):
            out.append((p["title"], t["expr"]))
    for v in dash["templating"]["list"]:
        if v["type"] == "query":
            q = v["query"]["query"] if isinstance(v["query"], dict) else v["query"]
            m = re.fullmatch(r"label_values\((.*), *\w+\)", q)
            out.append((f"variable {v['name']}", m.group(1) if m else q))
    return out


def rule_exprs() -> list:
    rules = yaml.safe_load(RULES.read_text())
    return [(r["alert"], r["expr"]) for g in rules["groups"] for r in g["rules"]]


def grafana_to_promql(expr: str, cell: str) -> str:
    """The dashboard's variables as Grafana substitutes them."""
    return (expr.replace("$cell", cell).replace("$__rate_interval", "1m")
            .replace("$__interval", "5s").replace("$__range", "5m"))


FUNCTIONS_AND_KEYWORDS = {
    "and", "or", "unless", "by", "without", "on", "ignoring", "group_left", "group_right",
    "bool", "offset", "sum", "min", "max", "avg", "count", "stddev", "stdvar", "topk", "bottomk",
    "quantile", "count_values", "group", "inf", "nan"}


def metric_names(expr: str) -> set:
    """The metric names an expression selects (label matchers, strings, grouping lists, ranges and
    function names removed)."""
    e = re.sub(r'"(?:[^"\\]|\\.)*"', '""', expr)
    e = re.sub(r"\{[^}]*\}", " ", e)
    e = re.sub(r"\[[^\]]*\]", " ", e)
    e = re.sub(r"\b(by|without|on|ignoring|group_left|group_right)\s*\([^)]*\)", " ", e)
    names = set()
    for m in re.finditer(r"[a-zA-Z_:][a-zA-Z0-9_:]*", e):
        word = m.group(0)
        rest = e[m.end():].lstrip()
        if rest.startswith("(") or word.lower() in FUNCTIONS_AND_KEYWORDS:
            continue
        if re.fullmatch(r"\d*e\d*", word):
            continue
        names.add(word)
    return names


def planned_metrics() -> set:
    return {l.split()[0] for l in PLANNED.read_text().splitlines()
            if l.strip() and not l.startswith("#")}


def env_with_podman_conf() -> dict:
    env = dict(os.environ)
    env.setdefault("CONTAINERS_CONF", str(ROOT / "deploy" / "containers" / "containers.conf"))
    return env
