#!/usr/bin/python3
"""One cell as containers (CTest label `container`).

Builds the image with deploy/containers/build-local.sh, starts deploy/compose/compose.yaml and
mission.yaml (the mission service and the PLC gateway) with podman-compose on the host network on
free loopback ports (mutual TLS, named volumes), and a real Prometheus scraping the containers with
deploy/prometheus's jobs and rules. Asserts:
  - every service answers gRPC health from the host, and the image's own health check
    (`podman healthcheck run`: ilot-healthcheck -> ilotctl health; the PLC gateway's: its Modbus
    heartbeat read with mbpoll) passes in every container;
  - every process runs as the image's non-root user (uid 10001);
  - through Prometheus's HTTP API: every target up, separation and speed-override series with
    samples;
  - a crashed container (kill -9 of its process) is restarted by its restart policy and finds its
    volume as it left it: cspace's LUT is not rebuilt (same file, same modification time);
  - the mission container killed (-9) mid-mission: a mission of two pick-and-place tasks from
    the MES client (ilot-mes-example, role mes) whose first task has started, and a second one
    ordered over Modbus through the PLC gateway (mbpoll), queued behind it; the restart policy
    starts the container again on its volume: RECOVERED and the restart rule of
    services/mission/README.md (the task runs again from its start), the queued mission still
    queued, every event delivered once (the MES client's live stream across the restart, a
    replay from sequence 0 and one from the last sequence seen before the kill agree; the cell's
    sequences have no gap), both missions listed, the same idempotency key makes no second
    mission; then both are cancelled (by ops; by the PLC's command register);
  - a one-task mission through the MES client completes: an expectedFailure, scara-table's
    stations put the tool into the table (deploy/README.md, Known gaps);
  - lut-job counts its builds in ilot_lut_builds_total{result} (Prometheus sees the done one).
  container_test.py BIN_DIR TLS_DIR
Exit 77 (skipped, with the reason) without podman, podman-compose, prometheus or mbpoll, or with
ILOT_CONTAINERS=0. Prints the durations of the image build, the start-up, the mission and the
whole test.
"""
import json
import re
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
for tool in ("podman", "podman-compose", "prometheus", "mbpoll"):
    if not shutil.which(tool):
        skip(f"{tool} is not installed (apt-get install {tool}: scripts/packages.txt lists it)")
for b in ("ilotctl", *SERVICES, "mission", "ilot-mes-example", "ilot-plc-gateway"):
    if not (BIN / b).exists():
        skip(f"{BIN / b} is not built")
if not (TLS / "ca.pem").exists():
    skip(f"no development certificates in {TLS}")
ENV = obs.env_with_podman_conf()


def cell_scenario() -> str:
    """The cell the containers run: scenarios/scara-table.yaml with the leg-height LiDAR of
    tests/safety_itest.cc added, its operator standing away from the table, and no robot cycle of
    its own (as `ilot up` runs a scenario: the robot moves for missions only); the robot model at
    its image path. Why not the file as it is: with its ToF camera alone, perception labels cells
    at the robot's own base as human (nearest human cell at (0.025, -0.025, 0.025) m in the base
    frame with nobody in the scenario), so the safety monitor holds a protective stop
    (separation:shoulder, 0.013 m) for good and no mission ever starts; and its operator reaches
    in over the table every few seconds, forever."""
    s = (obs.ROOT / "scenarios" / "scara-table.yaml").read_text()
    s = s.replace("model: ../robots/", "model: /opt/ilot/robots/")
    cycle = s.index("\n  cycle:")
    s = s[:cycle + 1] + s[s.index("\n", cycle + 1) + 1:]
    people = s.index("\npeople:")
    safety = s.index("\nsafety:")
    assert people < safety, "scara-table.yaml: people: before safety: expected"
    return (s[:people + 1] +
            "  - {name: lidar, type: lidar, xy: [-0.45, 0.75], height: 0.20, yaw_deg: 0,\n"
            "     angle_min_deg: -90, angle_max_deg: 90, increment_deg: 0.5, max_range_m: 6,\n"
            "     rate_hz: 15, noise_m: 0.01}\n"
            "people:\n"
            "  - name: operator\n"
            "    colour: [60, 90, 200]\n"
            "    script:\n"
            "      - {type: reach, position: [1.6, 1.4], heading_deg: -90, period_s: 3.0,\n"
            "         reach_s: 0.1, reach_max: 0.2, duration_s: 3600}\n" + s[safety + 1:])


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
        names = SERVICES + ["mission"]
        ports = obs.free_ports(2 * len(names) + 1)
        cls.grpc, cls.metrics = {}, {}
        cell = cls.dir / "cell"
        cell.mkdir()
        (cell / "scara-table-lidar.yaml").write_text(cell_scenario())
        for p in (cell, *cell.iterdir()):
            os.chown(p, 10001, 10001)
        ENV.update({"ILOT_IMAGE": cls.image, "ILOT_TLS_HOST_DIR": str(certs),
                    "ILOT_CELL_HOST_DIR": str(cell),
                    "ILOT_SCENARIO": "/etc/ilot/cell/scara-table-lidar.yaml"})
        for i, n in enumerate(names):
            g, m = PORT_VARS[n]
            ENV[g], ENV[m] = str(ports[2 * i]), str(ports[2 * i + 1])
            cls.grpc[n], cls.metrics[n] = f"127.0.0.1:{ports[2 * i]}", f"127.0.0.1:{ports[2 * i + 1]}"
        cls.modbus_port = ports[-1]
        ENV["ILOT_PLC_MODBUS_PORT"] = str(cls.modbus_port)
        ENV["ILOT_PLC_GATEWAY_ID"] = f"ctest-{os.getpid()}"
        cls.files = ["--podman-path", str(PODMAN_SHIM), "-p", cls.project, "-f", str(COMPOSE),
                     "-f", str(MISSION_COMPOSE)]
        t = time.monotonic()
        try:
            up = run(["podman-compose", *cls.files, "up", "-d"])
            for n in names + ["plc-gateway"]:  # podman-compose 1.0.3 exits 0 when one failed
                if run(["podman", "container", "exists", cls.container(n)], check=False).returncode:
                    raise AssertionError(f"podman-compose up did not create {n}:\n"
                                         f"{up.stdout[-3000:]}{up.stderr[-3000:]}")
            for n in names:
                obs.wait_until(lambda: obs.health(str(BIN / "ilotctl"), cls.grpc[n], "ops",
                                                  str(TLS))[0] == 0, 120, f"{n} SERVING")
            obs.wait_until(lambda: cls.modbus_read(0, 1, check=False), 60,
                           "the PLC gateway answering Modbus")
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
        for n in SERVICES + ["mission", "plc-gateway"]:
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

    @classmethod
    def modbus_read(cls, address, count, check=True):
        """Input registers [address, address + count) of the PLC gateway, read with mbpoll
        (FC 4) as a PLC would; None when it does not answer (check=False)."""
        p = run(["mbpoll", "-m", "tcp", "-a", "1", "-0", "-1", "-o", "2", "-p",
                 str(cls.modbus_port), "-t", "3", "-r", str(address), "-c", str(count),
                 "127.0.0.1"], check=check, timeout=20)
        regs = {int(a): int(v) for a, v in re.findall(r"^\[(\d+)\]:\s+(-?\d+)", p.stdout, re.M)}
        if p.returncode or sorted(regs) != list(range(address, address + count)):
            if check:
                raise AssertionError(f"mbpoll read {address}+{count}: {p.stdout}{p.stderr}")
            return None
        return [regs[a] for a in range(address, address + count)]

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
        # The PLC gateway: its Modbus heartbeat (ilot-healthcheck with mbpoll in the image).
        p = run(["podman", "healthcheck", "run", self.container("plc-gateway")], check=False)
        self.assertEqual(p.returncode, 0, f"plc-gateway: {p.stdout}{p.stderr}")
        pid = self.inspect("plc-gateway")["State"]["Pid"]
        uid = [l for l in pathlib.Path(f"/proc/{pid}/status").read_text().splitlines()
               if l.startswith("Uid:")][0].split()[1:]
        self.assertEqual(set(uid), {"10001"}, f"plc-gateway runs as {uid}")
        # A gateway that does not answer fails the check: its container with the gateway stopped
        # would not be healthy (the check against a port nobody serves).
        (closed,) = obs.free_ports(1)
        p = run(["podman", "exec", "-e", f"ILOT_HEALTH_ADDR=127.0.0.1:{closed}",
                 self.container("plc-gateway"), "/usr/local/bin/ilot-healthcheck"], check=False)
        self.assertNotEqual(p.returncode, 0, p.stdout + p.stderr)
        # Its input registers from the host: the heartbeat moves, telemetry and links are fresh.
        a = self.modbus_read(0, 15)
        time.sleep(0.5)
        b = self.modbus_read(0, 15)
        self.assertNotEqual(a[0], b[0], "heartbeat stuck")
        obs.wait_until(lambda: (self.modbus_read(14, 1)[0] & 0b111) == 0b111, 60,
                       "gateway links: telemetry fresh, safety monitor and controller connected")
        peak = obs.vm_hwm_kib(pid)
        print(f"plc-gateway: peak RSS {peak / 1024:.0f} MiB, {obs.cpu_seconds(pid):.2f} s CPU")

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
        # The build is counted (a cache hit is not), failures at 0, as Prometheus scrapes them.
        def builds():
            status, j = self.prom.query('ilot_lut_builds_total{job="lut-job"}')
            got = {r["metric"]["result"]: float(r["value"][1]) for r in j["data"]["result"]} \
                if status == 200 else {}
            return got if got.get("done") == 1.0 else None
        got = obs.wait_until(builds, 30, 'ilot_lut_builds_total{result="done"} 1 in Prometheus')
        self.assertEqual(got, {"done": 1.0, "failed": 0.0, "cancelled": 0.0})

    def mission_cli(self, *args, check=True, timeout=60):
        return run([str(BIN / "ilotctl"), "mission", *args, "--server", self.grpc["mission"],
                    "--tls-dir", str(TLS), "--json"], check=check, timeout=timeout)

    def replay(self, mission_id, after=0):
        """Every event of a mission after `after` (Watch after_sequence), until its final one."""
        p = self.mission_cli("watch", "--id", str(mission_id), "--after", str(after),
                             "--until-done", check=False, timeout=60)
        events = [json.loads(l) for l in p.stdout.splitlines() if l.strip()]
        # Exit 0 for a mission that completed, 1 for one that ended ABORTED or CANCELLED.
        final = events[-1]["state"] if events else None
        want = {"MISSION_STATE_COMPLETED": 0, "MISSION_STATE_ABORTED": 1,
                "MISSION_STATE_CANCELLED": 1}
        self.assertEqual(p.returncode, want.get(final, -1), p.stdout[-2000:] + p.stderr)
        return events

    def start_mes(self, name, cycles, key):
        """ilot-mes-example (role mes) in the background: submits, follows events through
        reconnects, exits 0 when its mission completed."""
        argv = [str(BIN / "ilot-mes-example"), "--server", self.grpc["mission"],
                "--tls-dir", str(TLS), "--identity", "mes", "--pick", "pick", "--place",
                "place", "--cycles", str(cycles), "--key", key]
        log_path = self.dir / f"{name}.log"
        with open(log_path, "w") as log:
            proc = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, env=ENV)
        return argv, proc, log_path

    EVENT_RE = re.compile(r"^event (\d+): MISSION_EVENT_TYPE_(\w+) task (\d+) "
                          r"MISSION_STATE_(\w+)(?: \((.*)\))?$", re.M)

    def events(self, log_path):
        return [(int(q), e, int(t), st, d) for q, e, t, st, d in
                self.EVENT_RE.findall(log_path.read_text())]

    def mission_logs(self, log_path):
        p = run(["podman", "logs", "--tail", "40", self.container("mission")], check=False)
        return (f"\n--- MES client:\n{log_path.read_text()[-4000:]}\n--- mission:\n"
                f"{p.stdout[-4000:]}{p.stderr[-4000:]}")

    def test_4_mission_container_killed_mid_mission(self):
        """The MES client's mission, RUNNING (its first task started), and a PLC mission queued
        behind it (Modbus, through the gateway); kill -9 of the mission container; its restart
        policy starts it again on the mission-db volume: RECOVERED, the running task runs again
        from its start (at once, attempts 2; or, found HELD, once the stop clears), the queued
        mission still queued, every event delivered
        once (the client's live stream across the restart = the stored events = a replay from
        the last sequence seen before the kill), no gap in the cell's sequence, the same
        idempotency key makes no second mission. The missions are then cancelled (the cell
        cannot complete one: see test_7)."""
        vol = json.loads(run(["podman", "volume", "inspect",
                              f"{self.project}_mission-db"]).stdout)[0]
        db = pathlib.Path(vol["Mountpoint"]) / "missions.db"
        obs.wait_until(db.exists, 30, "the mission database on its volume")
        mes_argv, mes, log_path = self.start_mes("mes", 2, f"ctest-mes-{os.getpid()}")
        t0 = time.monotonic()
        try:
            def started():
                if mes.poll() is not None:
                    raise AssertionError(f"the MES client ended ({mes.returncode}) before its "
                                         f"first task started{self.mission_logs(log_path)}")
                return any(e == "TASK_STARTED" for _, e, _, _, _ in self.events(log_path))
            obs.wait_until(started, 60, "the first task's TASK_STARTED event", period_s=0.2)
            mission_id = int(re.search(r"^mission (\d+) submitted", log_path.read_text(),
                                       re.M).group(1))
            # The PLC's mission (station 1 -> 2, one cycle, request counter 1), queued behind.
            run(["mbpoll", "-m", "tcp", "-a", "1", "-0", "-1", "-o", "2", "-p",
                 str(self.modbus_port), "-t", "4", "-r", "0", "127.0.0.1", "1", "2", "1", "0", "1"],
                timeout=20)
            regs = obs.wait_until(lambda: (lambda r: r if r[1] == 1 and r[2] == 2 else None)(
                self.modbus_read(0, 15)), 30, "the gateway's ack of request 1")
            plc_id = (regs[3] << 16) | regs[4]
            self.assertNotEqual(plc_id, mission_id)
            self.assertEqual((regs[5], regs[7]), (1, 1), f"PLC mission queued, 1 task: {regs}")
            seen_before_kill = max(q for q, _, _, _, _ in self.events(log_path))
            state = json.loads(self.mission_cli("get", str(mission_id)).stdout.splitlines()[-1])
            state = state.get("mission", state)["state"]
            self.assertIn(state, ("MISSION_STATE_RUNNING", "MISSION_STATE_HELD"))
            self.assertIsNone(mes.poll(), "the MES client ended before the kill")
            first = self.inspect("mission")
            os.kill(first["State"]["Pid"], 9)
            kill_s = time.monotonic() - t0
            obs.wait_until(lambda: self.inspect("mission")["State"]["Pid"] not in
                           (0, first["State"]["Pid"]), 60, "mission restarted")
            obs.wait_until(lambda: obs.health(str(BIN / "ilotctl"), self.grpc["mission"], "ops",
                                              str(TLS))[0] == 0, 60, "mission SERVING again")
            back_s = time.monotonic() - t0

            # The client's stream, reopened after the restart, carries RECOVERED. Restart rule
            # (services/mission/README.md): a mission found RUNNING runs its current task again
            # from its start at once; one found HELD (a protective stop) does so once the stop
            # clears, and stays HELD until then.
            def recovered():
                ev = self.events(log_path)
                rec = [i for i, e in enumerate(ev) if e[1] == "RECOVERED"]
                return rec and (ev[rec[0]:], ev[rec[0]][4])
            after, detail = obs.wait_until(recovered, 60, "RECOVERED in the MES client's stream",
                                           period_s=0.2)
            if detail.startswith("service restarted while held"):
                self.assertEqual(after[0][3], "HELD", after)
                want_attempts = [1, 0]
                ev = [e for e in self.events(log_path) if e[0] > after[0][0]]
                if any(e[1] == "TASK_STARTED" for e in ev):
                    want_attempts = [2, 0]  # the stop cleared meanwhile: task 0's second run
            else:
                self.assertTrue(detail.startswith("service restarted: task 0 runs again"), detail)
                obs.wait_until(lambda: any(e[1] == "TASK_STARTED" and e[2] == 0 for e in
                                           self.events(log_path) if e[0] > after[0][0]),
                               60, "task 0 started again", period_s=0.2)
                want_attempts = [2, 0]
            rerun_s = time.monotonic() - t0
            m = json.loads(self.mission_cli("get", str(mission_id)).stdout.splitlines()[-1])
            m = m.get("mission", m)
            if want_attempts == [1, 0] and m["tasks"][0].get("attempts") == 2:
                want_attempts = [2, 0]  # the stop cleared between the two reads
            self.assertEqual([t.get("attempts") for t in m["tasks"]], want_attempts, m)
            regs = self.modbus_read(0, 15)
            self.assertEqual(((regs[3] << 16) | regs[4], regs[5]), (plc_id, 1),
                             f"the PLC mission is still queued after the restart: {regs}")
            # Both are stopped by their owners: the MES mission by ops, the PLC's over Modbus.
            self.mission_cli("cancel", str(mission_id), "--reason", "container test done")
            mes.wait(timeout=60)
            self.assertEqual(mes.returncode, 1, "the client exits 1 for a cancelled mission")
            run(["mbpoll", "-m", "tcp", "-a", "1", "-0", "-1", "-o", "2", "-p",
                 str(self.modbus_port), "-t", "4", "-r", "5", "127.0.0.1", "3"], timeout=20)
            obs.wait_until(lambda: self.modbus_read(5, 1)[0] == 6, 30,
                           "the PLC mission CANCELLED in input register 5")
        finally:
            if mes.poll() is None:
                mes.kill()
                mes.wait()
        print(f"MES mission {mission_id}: first task started, container killed at {kill_s:.1f} s, "
              f"SERVING again at {back_s:.1f} s, RECOVERED ({detail}) by {rerun_s:.1f} s")
        live = self.events(log_path)
        kinds = [e for _, e, _, _, _ in live]
        self.assertEqual(kinds.count("RECOVERED"), 1, log_path.read_text())
        reopened = re.search(r"event stream reopened (\d+) times", log_path.read_text())
        self.assertTrue(reopened and int(reopened.group(1)) >= 1, log_path.read_text()[-2000:])
        stored = self.replay(mission_id)
        stored_seq = [int(e["header"]["sequence"]) for e in stored]
        self.assertEqual([q for q, _, _, _, _ in live], stored_seq, "live stream != stored")
        self.assertEqual(kinds, [e["type"].removeprefix("MISSION_EVENT_TYPE_") for e in stored])
        self.assertEqual(stored[-1]["type"], "MISSION_EVENT_TYPE_CANCELLED")
        tail = self.replay(mission_id, after=seen_before_kill)
        self.assertEqual([int(e["header"]["sequence"]) for e in tail],
                         [q for q in stored_seq if q > seen_before_kill])
        plc_events = self.replay(plc_id)
        self.assertEqual(plc_events[-1]["type"], "MISSION_EVENT_TYPE_CANCELLED")
        listed = self.mission_cli("list", "--all").stdout
        ids = {int(x) for x in re.findall(r'"id":\s*"?(\d+)', listed)}
        self.assertEqual(ids, {mission_id, plc_id}, listed)
        every = sorted(stored_seq + [int(e["header"]["sequence"]) for e in plc_events])
        self.assertEqual(every, list(range(1, every[-1] + 1)), "a gap in the cell's events")
        # The MES client retrying with the same key gets the same mission (cancelled: exit 1).
        again = run(mes_argv, check=False, timeout=60)
        self.assertIn(f"mission {mission_id} already known", again.stdout, again.stderr)
        self.assertEqual(again.returncode, 1, again.stdout)
        self.assertEqual({int(x) for x in re.findall(r'"id":\s*"?(\d+)',
                                                     self.mission_cli("list", "--all").stdout)},
                         {mission_id, plc_id})

    # Known broken (deploy/README.md, Known gaps): the stale:cspace hold and the arm's own shadow
    # are fixed (grid deltas at every fused instant; exact-checked connections); what remains is
    # scara-table's stations, whose tool touches the table (the exact check refuses them).
    # expectedFailure: when that is fixed this test reports an unexpected success, i.e. it
    # fails, and the decorator must go.
    @unittest.expectedFailure
    def test_7_a_short_mission_completes(self):
        """One pick-and-place task through the MES client on the simulated cell: COMPLETED."""
        _, mes, log_path = self.start_mes("mes-complete", 1, f"ctest-complete-{os.getpid()}")
        t0 = time.monotonic()
        try:
            rc = mes.wait(timeout=90)
        except subprocess.TimeoutExpired:
            rc = None
        finally:
            if mes.poll() is None:
                mes.kill()
                mes.wait()
        ev = self.events(log_path)
        holds = {}
        for _, e, _, _, d in ev:
            if e == "HELD":
                holds[d] = holds.get(d, 0) + 1
        print(f"mission through the MES client: exit {rc} after {time.monotonic() - t0:.1f} s, "
              f"events {[e for _, e, _, _, _ in ev if e not in ('HELD', 'RESUMED')]}, "
              f"holds {holds}")
        self.assertEqual(rc, 0, self.mission_logs(log_path))


if __name__ == "__main__":
    unittest.main(verbosity=2)
