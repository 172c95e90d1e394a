#!/usr/bin/python3
"""Static checks of deploy/containers/Containerfile and deploy/compose (no podman needed).

Containerfile: a Debian 12 build stage installing scripts/packages.txt, a Debian 12 slim runtime
stage installing only runtime-packages.txt (no compiler, no -dev package), the stage.sh layout,
a non-root USER, OCI labels, a HEALTHCHECK through ilot-healthcheck.
Compose: every service of the port table (mission in mission.yaml) on the host network with its
default ports distinct and equal to services/rpc/include/ilot/rpc/ports.h, a restart policy, the
image's health check, TLS from a mounted directory, the LUT cache and the mission database on
named volumes, every ${VAR} with a default.
  /usr/bin/python3 tests/deploy/static_test.py
"""
import pathlib
import re
import sys
import unittest

try:
    import yaml
except ImportError as e:  # pragma: no cover
    print(f"SKIP: {e} (apt-get install python3-yaml)")
    sys.exit(77)

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from k8s_test import port_table  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]
CONTAINERFILE = ROOT / "deploy" / "containers" / "Containerfile"


def stages(text: str) -> dict:
    """Stage name -> its instructions (continuation lines joined)."""
    text = re.sub(r"\\\n", " ", text)
    out, name = {}, None
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        m = re.match(r"FROM\s+(\S+)(?:\s+AS\s+(\S+))?", line, re.I)
        if m:
            name = m.group(2) or m.group(1)
            out[name] = [line]
        elif name:
            out[name].append(line)
    return out


def interpolate(text: str) -> str:
    """Compose's ${VAR:-default} with every variable unset; a ${VAR} without default fails."""
    def sub(m):
        if m.group(2) is None:
            raise AssertionError(f"${{{m.group(1)}}} has no default")
        return m.group(2)
    text = text.replace("$$", "\0")
    return re.sub(r"\$\{(\w+)(?::-([^}]*))?\}", sub, text).replace("\0", "$")


class Containerfile(unittest.TestCase):
    def setUp(self):
        self.stages = stages(CONTAINERFILE.read_text())

    def test_two_stages_on_debian_12(self):
        self.assertEqual(list(self.stages), ["build", "runtime"])
        self.assertRegex(self.stages["build"][0], r"debian:\$\{DEBIAN_RELEASE\}")
        self.assertRegex(self.stages["runtime"][0], r"debian:\$\{DEBIAN_RELEASE\}-slim")
        self.assertIn("ARG DEBIAN_RELEASE=bookworm", CONTAINERFILE.read_text())

    def test_build_stage(self):
        build = "\n".join(self.stages["build"])
        self.assertIn("COPY scripts/packages.txt", build)
        self.assertIn("deploy/containers/stage.sh /build/bin /src /stage", build)

    def test_runtime_stage_has_no_build_tools(self):
        runtime = "\n".join(self.stages["runtime"])
        self.assertIn("COPY deploy/containers/runtime-packages.txt", runtime)
        self.assertIn("COPY --from=build /stage/ /", runtime)
        self.assertNotRegex(runtime, r"packages\.txt /tmp/packages")
        listed = [l.strip() for l in
                  (ROOT / "deploy/containers/runtime-packages.txt").read_text().splitlines()
                  if l.strip() and not l.startswith("#")]
        self.assertGreater(len(listed), 10)
        for pkg in listed:
            self.assertFalse(pkg.endswith("-dev") or pkg in ("build-essential", "cmake", "gcc",
                                                             "g++", "ninja-build"), pkg)

    def test_non_root_labels_health(self):
        runtime = "\n".join(self.stages["runtime"])
        self.assertRegex(runtime, r"\nUSER 10001:10001")
        self.assertIn("useradd --system --uid 10001", runtime)
        for label in ("title", "description", "version", "revision", "base.name", "source"):
            self.assertIn(f"org.opencontainers.image.{label}=", runtime)
        self.assertRegex(runtime, r'HEALTHCHECK .*CMD \["/usr/local/bin/ilot-healthcheck"\]')
        check = (ROOT / "deploy/containers/ilot-healthcheck").read_text()
        self.assertIn("ilotctl health", check)

    def test_stage_lists_every_service(self):
        binaries = [l.split()[0] for l in
                    (ROOT / "deploy/containers/binaries.txt").read_text().splitlines()
                    if l.strip() and not l.startswith("#")]
        # Every gRPC service of the port table, the CLI and the PLC gateway (Modbus, no gRPC).
        self.assertEqual(set(binaries) - {"ilotctl", "ilot-plc-gateway"}, set(port_table()))
        self.assertIn("ilot-plc-gateway", binaries)
        self.assertIn("mbpoll", (ROOT / "deploy/containers/runtime-packages.txt").read_text()
                      .split(), "the gateway's health check runs mbpoll")


class Compose(unittest.TestCase):
    def load(self, name):
        return yaml.safe_load(interpolate((ROOT / "deploy" / "compose" / name).read_text()))

    def test_every_service_on_the_host_network_with_its_ports(self):
        cell = self.load("compose.yaml")
        mission = self.load("mission.yaml")
        services = {**cell["services"], **mission["services"]}
        gateway = services.pop("plc-gateway")
        self.assertEqual(gateway["network_mode"], "host")
        self.assertEqual(gateway["restart"], "unless-stopped")
        self.assertEqual(gateway["healthcheck"]["test"], ["CMD", "/usr/local/bin/ilot-healthcheck"])
        self.assertEqual(gateway["environment"]["ILOT_SERVICE"], "plc-gateway")
        gw = " ".join(gateway["command"])
        self.assertIn("--listen-modbus 127.0.0.1:1502", gw)
        self.assertEqual(gateway["environment"]["ILOT_HEALTH_ADDR"], "127.0.0.1:1502")
        self.assertIn(f"--mission 127.0.0.1:{port_table()['mission'][0]}", gw)
        self.assertIn("./certs:/etc/ilot/tls:ro", gateway["volumes"])
        table = port_table()
        self.assertEqual(set(services), set(table))
        seen = []
        for name, svc in services.items():
            self.assertEqual(svc["network_mode"], "host", name)
            self.assertIn(svc["restart"], ("unless-stopped", "always", "on-failure"), name)
            self.assertEqual(svc["healthcheck"]["test"], ["CMD", "/usr/local/bin/ilot-healthcheck"])
            self.assertEqual(svc["environment"]["ILOT_SERVICE"], name)
            command = " ".join(svc["command"])
            grpc, metrics = table[name]
            self.assertIn(f"--listen 127.0.0.1:{grpc}", command, name)
            self.assertIn(f"--metrics-listen 127.0.0.1:{metrics}", command, name)
            self.assertEqual(svc["environment"]["ILOT_HEALTH_ADDR"], f"127.0.0.1:{grpc}")
            seen += [grpc, metrics]
            self.assertIn("./certs:/etc/ilot/tls:ro", svc["volumes"], name)
            for peer, port in re.findall(r"--(\w+)[ =]127\.0\.0\.1:(\d+)", command):
                if peer not in ("listen",):
                    self.assertIn(int(port), [p for pair in table.values() for p in pair], name)
        self.assertNotIn(1502, seen, "the PLC gateway's Modbus port is taken")
        self.assertEqual(len(seen), len(set(seen)), "two services share a port")

    def test_volumes(self):
        cell = self.load("compose.yaml")
        mission = self.load("mission.yaml")
        self.assertIn("luts:/var/lib/ilot/luts", cell["services"]["cspace"]["volumes"])
        self.assertIn("luts:/var/lib/ilot/luts", cell["services"]["lut-job"]["volumes"])
        self.assertIn("luts", cell["volumes"])
        self.assertIn("mission-db:/var/lib/ilot/mission", mission["services"]["mission"]["volumes"])
        self.assertIn("mission-db", mission["volumes"])
        self.assertIn("--db /var/lib/ilot/mission/", " ".join(mission["services"]["mission"]["command"]))
        # Every service that reads the scenario can read the cell's own file (ILOT_CELL_HOST_DIR).
        for name, svc in {**cell["services"], **mission["services"]}.items():
            if "--scenario" in " ".join(svc["command"]):
                self.assertIn("../../scenarios:/etc/ilot/cell:ro", svc["volumes"], name)

    def test_interpolation_needs_defaults(self):
        with self.assertRaisesRegex(AssertionError, "no default"):
            interpolate("image: ${ILOT_IMAGE}")
        self.assertEqual(interpolate('[ -s "$$lut" ] ${A:--0.5,1}'), '[ -s "$lut" ] -0.5,1')


if __name__ == "__main__":
    unittest.main(verbosity=1)
