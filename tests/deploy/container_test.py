#!/usr/bin/python3
"""One cell as containers (CTest label `container`).

Builds the image with deploy/containers/build-local.sh, starts deploy/compose/compose.yaml with
podman-compose on the host network on free loopback ports (mutual TLS, named volumes), and a real
Prometheus scraping the containers with deploy/prometheus's jobs and rules. Asserts:
  - every service answers gRPC health from the host, and the image's own health check
    (`podman healthcheck run`, ilot-healthcheck -> ilotctl health) passes in every container;
  - every process runs as the image's non-root user (uid 10001);
  - through Prometheus's HTTP API: every target up, separation and speed-override series with
    samples;
  - a crashed container (kill -9 of its process) is restarted by its restart policy and finds its
    volume as it left it: cspace's LUT is not rebuilt (same file, same modification time).
The mission service's parts (compose/mission.yaml; killing it mid-mission) run once
build/bin/mission exists and are skipped with a message until then.
  container_test.py BIN_DIR TLS_DIR
Exit 77 (skipped, with the reason) without podman, podman-compose or prometheus, or with
ILOT_CONTAINERS=0.
"""
import json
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
COMPOSE = obs.ROOT / "deploy" / "compose" / "compose.yaml"
MISSION_COMPOSE = obs.ROOT / "deploy" / "compose" / "mission.yaml"
BUILD_LOCAL = obs.ROOT / "deploy" / "containers" / "build-local.sh"
# Debian 12's podman-compose 1.0.3 cannot start `network_mode: host` services by itself.
PODMAN_SHIM = obs.ROOT / "deploy" / "compose" / "podman-hostnet"
SERVICES = ["lut-job", "ilot-sim", "perception", "cspace", "planning", "safety-monitor"]
PORT_VARS = {"lut-job": ("ILOT_LUT_JOB_PORT", "ILOT_LUT_JOB_METRICS"),
             "ilot-sim": ("ILOT_SIM_PORT", "ILOT_SIM_METRICS"),
             "perception": ("ILOT_PERCEPTION_PORT", "ILOT_PERCEPTION_METRICS"),
             "cspace": ("ILOT_CSPACE_PORT", "ILOT_CSPACE_METRICS"),
             "planning": ("ILOT_PLANNING_PORT", "ILOT_PLANNING_METRICS"),
             "safety-monitor": ("ILOT_SAFETY_PORT", "ILOT_SAFETY_METRICS"),
             "mission": ("ILOT_MISSION_PORT", "ILOT_MISSION_METRICS")}


def skip(why: str):
    print(f"SKIP: container tests skipped: {why}")
    sys.exit(77)


if os.environ.get("ILOT_CONTAINERS") == "0":
    skip("ILOT_CONTAINERS=0")
for tool in ("podman", "podman-compose", "prometheus"):
    if not shutil.which(tool):
        skip(f"{tool} is not installed (apt-get install {tool}: scripts/packages.txt lists it)")
for b in ("ilotctl", *SERVICES):
    if not (BIN / b).exists():
        skip(f"{BIN / b} is not built")
if not (TLS / "ca.pem").exists():
    skip(f"no development certificates in {TLS}")
HAVE_MISSION = (BIN / "mission").exists()
ENV = obs.env_with_podman_conf()


def run(argv, check=True, timeout=600, **kw):
    p = subprocess.run(argv, capture_output=True, text=True, env=ENV, timeout=timeout, **kw)
    if check and p.returncode != 0:
        raise AssertionError(f"{' '.join(map(str, argv))} failed ({p.returncode}):\n"
                             f"{p.stdout[-3000:]}\n{p.stderr[-3000:]}")
    return p


class ContainerCell(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.t0 = time.monotonic()
        cls.project = f"ilot-ctest-{os.getpid()}"
        cls.image = f"localhost/ilot:ctest-{os.getpid()}"
        cls.dir = pathlib.Path(tempfile.mkdtemp(prefix="ilot-ctest-"))
        cls.prom = None
        built = run(["bash", str(BUILD_LOCAL), "--bin", str(BIN), "--tag", cls.image])
        print(built.stdout.strip())
        cls.image_bytes = int(run(["podman", "image", "inspect", "--format", "{{.Size}}",
                                   cls.image]).stdout)
        cls.build_s = time.monotonic() - cls.t0
        # The image runs as uid 10001: a copy of the certificates it can read.
        certs = cls.dir / "certs"
        shutil.copytree(TLS, certs)
        for p in [certs, *certs.iterdir()]:
            os.chown(p, 10001, 10001)
        names = SERVICES + (["mission"] if HAVE_MISSION else [])
        ports = obs.free_ports(2 * len(names))
        cls.grpc, cls.metrics = {}, {}
        ENV.update({"ILOT_IMAGE": cls.image, "ILOT_TLS_HOST_DIR": str(certs)})
        for i, n in enumerate(names):
            g, m = PORT_VARS[n]
            ENV[g], ENV[m] = str(ports[2 * i]), str(ports[2 * i + 1])
            cls.grpc[n], cls.metrics[n] = f"127.0.0.1:{ports[2 * i]}", f"127.0.0.1:{ports[2 * i + 1]}"
        cls.files = ["--podman-path", str(PODMAN_SHIM), "-p", cls.project, "-f", str(COMPOSE)] + (["-f", str(MISSION_COMPOSE)] if HAVE_MISSION else [])
        if not HAVE_MISSION:
            print("note: build/bin/mission is absent: compose/mission.yaml and the mission "
                  "restart test are skipped")
        t = time.monotonic()
        try:
            up = run(["podman-compose", *cls.files, "up", "-d"])
            for n in names:  # podman-compose 1.0.3 exits 0 even when a container failed
                if run(["podman", "container", "exists", cls.container(n)], check=False).returncode:
                    raise AssertionError(f"podman-compose up did not create {n}:\n"
                                         f"{up.stdout[-3000:]}{up.stderr[-3000:]}")
            for n in names:
                obs.wait_until(lambda: obs.health(str(BIN / "ilotctl"), cls.grpc[n], "ops",
                                                  str(TLS))[0] == 0, 120, f"{n} SERVING")
            cls.up_s = time.monotonic() - t
            cls.prom = obs.Prometheus(dict(cls.metrics))
        except BaseException:
            cls.dump_logs()
            cls.teardown()
            raise
        print(f"image built in {cls.build_s:.1f} s ({cls.image_bytes / 2**20:.0f} MiB); "
              f"cell SERVING {cls.up_s:.1f} s after `podman-compose up`")

    @classmethod
    def container(cls, service):
        return f"{cls.project}_{service}_1"

    @classmethod
    def dump_logs(cls):
        for n in SERVICES + (["mission"] if HAVE_MISSION else []):
            p = run(["podman", "logs", "--tail", "30", cls.container(n)], check=False)
            print(f"--- {n}:\n{p.stdout}{p.stderr}")

    @classmethod
    def teardown(cls):
        if cls.prom:
            cls.prom.stop()
        run(["podman-compose", *cls.files, "down", "-v", "-t", "5"], check=False)
        run(["podman", "rmi", "-f", cls.image], check=False)
        shutil.rmtree(cls.dir, ignore_errors=True)

    @classmethod
    def tearDownClass(cls):
        cls.teardown()
        print(f"container_test: {time.monotonic() - cls.t0:.1f} s in all")

    def inspect(self, service):
        return json.loads(run(["podman", "inspect", self.container(service)]).stdout)[0]

    def test_1_health_from_inside_and_non_root(self):
        for n in self.grpc:
            p = run(["podman", "healthcheck", "run", self.container(n)], check=False)
            self.assertEqual(p.returncode, 0, f"{n}: {p.stdout}{p.stderr}")
            pid = self.inspect(n)["State"]["Pid"]
            uid = [l for l in pathlib.Path(f"/proc/{pid}/status").read_text().splitlines()
                   if l.startswith("Uid:")][0].split()[1:]
            self.assertEqual(set(uid), {"10001"}, f"{n} runs as {uid}")
            self.assertEqual(self.inspect(n)["HostConfig"]["NetworkMode"], "host", n)

    def test_2_prometheus_sees_every_target_and_safety_series(self):
        want = {j: "up" for j in self.metrics}
        obs.wait_until(lambda: self.prom.targets_up() == want, 60, "every target up")

        def samples(expr):
            status, j = self.prom.query(expr)
            return j["data"]["result"] if status == 200 else []
        sep = obs.wait_until(lambda: samples('ilot_safety_separation_meters{cell="cell-1"}'), 60,
                             "separation samples")
        ovr = obs.wait_until(lambda: samples('ilot_safety_speed_override{cell="cell-1"}'), 60,
                             "override samples")
        self.assertTrue({r["metric"]["point"] for r in sep})
        self.assertTrue(0.0 <= float(ovr[0]["value"][1]) <= 1.0)
        # Samples over time, not a single scrape.
        obs.wait_until(lambda: samples('count_over_time(ilot_safety_speed_override[1m]) >= 3'),
                       30, "three override samples")

    def test_3_crash_restart_keeps_the_lut_volume(self):
        vol = json.loads(run(["podman", "volume", "inspect", f"{self.project}_luts"]).stdout)[0]
        lut = pathlib.Path(vol["Mountpoint"]) / "scara-table-2d-5cm.lut"
        self.assertTrue(lut.exists(), "cspace did not build its LUT into the volume")
        before = (lut.stat().st_mtime_ns, lut.stat().st_size)
        first = self.inspect("cspace")
        os.kill(first["State"]["Pid"], 9)
        t = time.monotonic()

        def restarted():
            s = self.inspect("cspace")
            return s["State"]["Running"] and s["State"]["Pid"] != first["State"]["Pid"] and s
        obs.wait_until(restarted, 60, "cspace restarted by its restart policy")
        obs.wait_until(lambda: obs.health(str(BIN / "ilotctl"), self.grpc["cspace"], "ops",
                                          str(TLS))[0] == 0, 60, "cspace SERVING again")
        print(f"cspace back SERVING {time.monotonic() - t:.1f} s after kill -9")
        self.assertEqual((lut.stat().st_mtime_ns, lut.stat().st_size), before,
                         "the LUT was rebuilt: the volume lost it")
        # The safety monitor follows the restarted cspace: the override is exported again.
        obs.wait_until(lambda: self.prom.targets_up().get("cspace") == "up", 60, "cspace up")

    def test_5_k8s_lut_build_commands(self):
        """The Indexed Job and merge Job of deploy/k8s (cell-1, as rendered and $(VAR)-expanded)
        run in the image, one container per completion index, read-only root: the merged LUT
        has the bytes of a single local build."""
        import k8s_test
        objs = k8s_test.kustomize(obs.ROOT / "deploy" / "k8s" / "overlays" / "cell-1")
        cms = {o["metadata"]["name"]: o["data"] for o in objs if o["kind"] == "ConfigMap"}
        jobs = {o["metadata"]["name"]: o for o in objs if o["kind"] == "Job"}
        luts = self.dir / "k8s-luts"
        luts.mkdir()
        os.chown(luts, 10001, 10001)
        env = cms["ilot-cell"]

        def run_job(job, index=None):
            c = jobs[job]["spec"]["template"]["spec"]["containers"][0]
            argv = [k8s_test.expand(a, env, job) for a in c["command"] + c["args"]]
            extra = ["-e", f"JOB_COMPLETION_INDEX={index}"] if index is not None else []
            name = f"{self.project}-{job}-{index}"
            try:
                return run(["podman", "run", "--rm", "--name", name, "--network", "host",
                            "--read-only", "-v", f"{luts}:/luts",
                            "-v", f"{obs.ROOT / 'robots'}:/etc/ilot/robots:ro",
                            *extra, self.image, *argv], timeout=180)
            finally:  # a timed-out client leaves its container running
                run(["podman", "rm", "-f", "-t", "0", name], check=False)
        t = time.monotonic()
        shards = jobs["ilot-lut-shards"]["spec"]["completions"]
        for i in range(shards):
            run_job("ilot-lut-shards", i)
        merged = run_job("ilot-lut-merge")  # waits for every shard: a wrong glob hangs here
        print(f"Indexed Job ({shards} shards) + merge in containers: {time.monotonic() - t:.1f} s")
        out = luts / env["ILOT_LUT"]
        self.assertTrue(out.exists(), merged.stdout + merged.stderr)
        self.assertEqual(list((luts / "shards").iterdir()), [], "the merge leaves no shard")
        single = self.dir / "single.lut"
        run([str(BIN / "ilotctl"), "lut", "build", "--robot",
             str(obs.ROOT / "robots" / env["ILOT_PLANNING_ROBOT"]), f"--grid={env['ILOT_GRID']}",
             "--out", str(single)])
        self.assertEqual(out.read_bytes(), single.read_bytes())
        # A second run keeps the LUT already there (the Jobs are idempotent).
        again = run_job("ilot-lut-shards", 0)
        self.assertIn("exists", again.stdout)

    def test_6_lut_job_builds_in_its_container(self):
        """A LUT build through lut-job (as ops, from the host): its shard workers (ilotctl) run in
        the read-only container and the LUT lands in the cache on the luts volume."""
        p = run([str(BIN / "ilotctl"), "lut", "build", "--server", self.grpc["lut-job"],
                 "--tls-dir", str(TLS), "--robot", str(obs.ROOT / "robots" / "abb-irb910sc-2d.yaml"),
                 "--grid=-0.6,-0.7,-0.25,0.1,16,16,9", "--shards", "2"], check=False, timeout=300)
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        done = json.loads(p.stdout.strip().splitlines()[-1])
        path = json.dumps(done)
        self.assertIn("/var/lib/ilot/luts/cache", path, done)
        vol = json.loads(run(["podman", "volume", "inspect", f"{self.project}_luts"]).stdout)[0]
        cached = list((pathlib.Path(vol["Mountpoint"]) / "cache").rglob("*.lut"))
        self.assertTrue(cached, "no LUT in the cache volume")
        again = run([str(BIN / "ilotctl"), "lut", "build", "--server", self.grpc["lut-job"],
                     "--tls-dir", str(TLS), "--robot",
                     str(obs.ROOT / "robots" / "abb-irb910sc-2d.yaml"),
                     "--grid=-0.6,-0.7,-0.25,0.1,16,16,9", "--shards", "2"], timeout=120)
        self.assertIn("already cached", again.stderr)

    @unittest.skipUnless(HAVE_MISSION, "build/bin/mission is absent: the mission service "
                         "(its own issue) has not landed")
    def test_4_mission_restart_keeps_its_database(self):
        vol = json.loads(run(["podman", "volume", "inspect",
                              f"{self.project}_mission-db"]).stdout)[0]
        db = pathlib.Path(vol["Mountpoint"]) / "missions.db"
        obs.wait_until(db.exists, 30, "the mission database on its volume")
        first = self.inspect("mission")
        os.kill(first["State"]["Pid"], 9)
        obs.wait_until(lambda: self.inspect("mission")["State"]["Pid"] not in (0, first["State"]["Pid"]),
                       60, "mission restarted")
        obs.wait_until(lambda: obs.health(str(BIN / "ilotctl"), self.grpc["mission"], "ops",
                                          str(TLS))[0] == 0, 60, "mission SERVING again")
        self.assertTrue(db.exists())


if __name__ == "__main__":
    unittest.main(verbosity=2)
