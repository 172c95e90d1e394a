#!/usr/bin/python3
"""deploy/grafana and deploy/prometheus against a live cell.

Starts one cell as processes on free loopback ports with mutual TLS (ilot-sim, perception, cspace
on a coarse scara LUT, planning, safety-monitor, lut-job; mission when build/bin/mission exists),
waits for each through `ilotctl health`, scrapes every /metrics, and starts a real Prometheus with
deploy/prometheus/prometheus.yml's jobs and the alert rules. Then:
  - every target is up, every alert rule is loaded and healthy;
  - every query of the dashboard and of the alert rules parses (Prometheus's query API answers
    400 bad_data for one that does not: a broken query is checked to fail);
  - every metric they name is exported by a service (live scrape), except the mission service's
    documented in deploy/grafana/planned-metrics.txt while its binary is absent;
  - the safety panels' queries (separation, override, risk, input ages, health) return series;
  - `ilotctl health` exits 0 for a serving service and 1 for a closed port;
  - prints each service's peak RSS (VmHWM), the figures deploy/k8s's requests come from.
  observability_test.py BIN_DIR TLS_DIR
Exit 77 (skipped) without prometheus or a built cell.
"""
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time
import unittest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import obs  # noqa: E402

BIN = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else obs.ROOT / "build" / "bin").resolve()
TLS = pathlib.Path(sys.argv[2] if len(sys.argv) > 2 else obs.ROOT / "build" / "test-certs").resolve()
del sys.argv[1:]
GRID = "-0.6,-0.7,-0.25,0.05,32,32,18"
SCENARIO = obs.ROOT / "scenarios" / "scara-table.yaml"
PLANNING_ROBOT = obs.ROOT / "robots" / "abb-irb910sc-2d.yaml"
CELL = "cell-1"
REQUIRED = ["ilot-sim", "perception", "cspace", "planning", "safety-monitor", "lut-job", "ilotctl"]


def skip(why: str):
    print(f"SKIP: {why}")
    sys.exit(77)


if not shutil.which("prometheus"):
    skip("prometheus not installed (apt-get install prometheus)")
for b in REQUIRED:
    if not (BIN / b).exists():
        skip(f"{BIN / b} is not built")
if not (TLS / "ca.pem").exists():
    skip(f"no development certificates in {TLS} (scripts/dev_certs.sh {TLS})")
HAVE_MISSION = (BIN / "mission").exists()
if not HAVE_MISSION:
    print("note: build/bin/mission is absent: the mission service's parts are skipped, its "
          "metrics allowed from deploy/grafana/planned-metrics.txt")


class Cell:
    def __init__(self):
        self.dir = tempfile.mkdtemp(prefix="ilot-obs-")
        self.procs = {}
        self.logs = []
        self.grpc = {}
        self.metrics = {}

    def start(self, name, args, binary=None):
        grpc, metrics = obs.free_ports(2)
        argv = [str(BIN / (binary or name))] + args + [
            "--listen", f"127.0.0.1:{grpc}", "--metrics-listen", f"127.0.0.1:{metrics}",
            "--tls-dir", str(TLS)]
        log = open(pathlib.Path(self.dir) / f"{name}.log", "w")
        self.logs.append(log)
        self.procs[name] = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT,
                                            cwd=obs.ROOT)
        self.grpc[name], self.metrics[name] = f"127.0.0.1:{grpc}", f"127.0.0.1:{metrics}"

        def serving():
            if self.procs[name].poll() is not None:
                raise AssertionError(f"{name} exited: {self.log(name)}")
            return obs.health(str(BIN / "ilotctl"), self.grpc[name], "ops", str(TLS))[0] == 0
        obs.wait_until(serving, 90, f"{name} SERVING")

    def log(self, name):
        return (pathlib.Path(self.dir) / f"{name}.log").read_text()[-3000:]

    def stop(self):
        for p in self.procs.values():
            p.terminate()
        for p in self.procs.values():
            try:
                p.wait(15)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for log in self.logs:
            log.close()
        shutil.rmtree(self.dir, ignore_errors=True)


class LiveCell(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.t0 = time.monotonic()
        cls.cell = c = Cell()
        lut = pathlib.Path(c.dir) / "scara-coarse.lut"
        subprocess.run([str(BIN / "ilotctl"), "lut", "build", "--robot", str(PLANNING_ROBOT),
                        f"--grid={GRID}", "--out", str(lut)], check=True, capture_output=True)
        try:
            c.start("ilot-sim", ["--scenario", str(SCENARIO)])
            c.start("perception", ["--scenario", str(SCENARIO), f"--grid={GRID}",
                                   "--sim", c.grpc["ilot-sim"]])
            c.start("cspace", ["--lut", str(lut), "--scenario", str(SCENARIO),
                               "--perception", c.grpc["perception"]])
            c.start("planning", ["--robot", str(PLANNING_ROBOT), "--cspace", c.grpc["cspace"]])
            c.start("safety-monitor", ["--scenario", str(SCENARIO), "--robot", str(PLANNING_ROBOT),
                                       f"--grid={GRID}", "--perception", c.grpc["perception"],
                                       "--cspace", c.grpc["cspace"], "--planning",
                                       c.grpc["planning"], "--controller", c.grpc["ilot-sim"]])
            c.start("lut-job", ["--cache", str(pathlib.Path(c.dir) / "cache")])
            if HAVE_MISSION:
                c.start("mission", ["--db", str(pathlib.Path(c.dir) / "missions.db"),
                                    "--scenario", str(SCENARIO), "--robot", str(PLANNING_ROBOT),
                                    "--planning", c.grpc["planning"],
                                    "--controller", c.grpc["ilot-sim"], "--cspace", c.grpc["cspace"],
                                    "--safety", c.grpc["safety-monitor"],
                                    "--perception", c.grpc["perception"]])
            cls.prom = obs.Prometheus(dict(c.metrics))
        except BaseException:
            for n in c.procs:
                print(f"--- {n}:\n{c.log(n)}")
            c.stop()
            raise
        cls.started = time.monotonic()
        print(f"cell + Prometheus up in {cls.started - cls.t0:.1f} s")

    @classmethod
    def tearDownClass(cls):
        wall = time.monotonic() - cls.started
        for name, p in cls.cell.procs.items():
            if p.poll() is None:
                print(f"{name}: peak RSS {obs.vm_hwm_kib(p.pid) / 1024:.0f} MiB (VmHWM), CPU "
                      f"{obs.cpu_seconds(p.pid) / wall:.2f} cores over {wall:.0f} s")
        cls.prom.stop()
        cls.cell.stop()
        print(f"observability_test: {time.monotonic() - cls.t0:.1f} s")

    def exported(self) -> set:
        names = set()
        for name, address in self.cell.metrics.items():
            names |= obs.scrape_names(address)
        return names

    def test_1_every_target_up_and_rules_loaded(self):
        want = set(self.cell.metrics)
        obs.wait_until(lambda: self.prom.targets_up() == {j: "up" for j in want}, 60,
                       "every target up")
        _, j = self.prom.api("rules")
        rules = {r["name"]: r["health"] for g in j["data"]["groups"] for r in g["rules"]}
        self.assertEqual(set(rules), {a for a, _ in obs.rule_exprs()})

        def rules_ok():
            _, j = self.prom.api("rules")
            health = [r["health"] for g in j["data"]["groups"] for r in g["rules"]]
            return health and all(h == "ok" for h in health)
        obs.wait_until(rules_ok, 30, "every rule evaluated without error")

    def test_2_every_query_parses(self):
        status, j = self.prom.query("sum(rate(ilot_rpc_total[1m])")  # unbalanced: must fail
        self.assertEqual((status, j["status"], j["errorType"]), (400, "error", "bad_data"))
        exprs = [(t, obs.grafana_to_promql(e, CELL)) for t, e in obs.dashboard_exprs()]
        exprs += obs.rule_exprs()
        self.assertGreater(len(exprs), 25)
        for title, e in exprs:
            status, j = self.prom.query(e)
            self.assertEqual((status, j["status"]), (200, "success"), f"{title}: {e}: {j}")

    def test_3_metrics_are_exported(self):
        exported = self.exported()
        declared = obs.declared_in_services()
        self.assertGreater(len(declared), 20)
        self.assertLessEqual({n for n in exported if n.startswith("ilot_")}, declared,
                             "the source scan misses metrics the services export")
        planned = obs.planned_metrics()
        if HAVE_MISSION:
            self.assertLessEqual(planned, exported | declared, "mission service: planned metrics missing; "
                                 "align deploy/grafana/planned-metrics.txt, dashboard and rules")
        for title, e in obs.dashboard_exprs() + obs.rule_exprs():
            for name in obs.metric_names(e):
                if name in obs.EXTERNAL or name in exported:
                    continue
                if name in declared:  # a labelled family with no event yet (no sample)
                    print(f"note: {name} ({title}): registered by a service, no sample yet")
                    continue
                self.assertTrue(not HAVE_MISSION and name in planned,
                                f"{title}: {name} is exported by no service")
        self.assertNotIn("ilot_no_such_metric", exported)

    def test_4_safety_series_have_samples(self):
        def series(expr):
            status, j = self.prom.query(obs.grafana_to_promql(expr, CELL))
            return j["data"]["result"] if status == 200 else []
        checks = [e for t, e in obs.dashboard_exprs()
                  if t in ("Separation per control point", "Speed override", "Risk K per control point",
                           "Risk S per control point", "Risk P per control point", "Input ages",
                           "Service health")]
        self.assertEqual(len(checks), 7)
        for e in checks:
            obs.wait_until(lambda: series(e), 60, f"samples of {e}")
        points = {r["metric"]["point"] for r in series('ilot_safety_separation_meters{cell="$cell"}')}
        self.assertTrue(points, "no control point")
        up = series('up{system="ilot", cell="$cell"}')
        self.assertEqual({r["metric"]["job"] for r in up}, set(self.cell.metrics))
        # The end-to-end latency histogram fills once the monitor commands the controller.
        obs.wait_until(lambda: series("ilot_safety_e2e_latency_seconds_count{cell=\"$cell\"} > 0"),
                       60, "e2e latency observations")

    def test_5_health_command(self):
        code, out = obs.health(str(BIN / "ilotctl"), self.cell.grpc["planning"], "ops", str(TLS))
        self.assertEqual(code, 0, out)
        self.assertIn("SERVING", out)
        (closed,) = obs.free_ports(1)
        code, out = obs.health(str(BIN / "ilotctl"), f"127.0.0.1:{closed}", "ops", str(TLS), 500)
        self.assertEqual(code, 1, out)
        self.assertIn("UNREACHABLE", out)
        code, out = obs.health(str(BIN / "ilotctl"), self.cell.grpc["planning"], "ops",
                               str(TLS) + "/nope")
        self.assertEqual(code, 2, out)


if __name__ == "__main__":
    os.chdir(obs.ROOT)
    unittest.main(verbosity=2)
