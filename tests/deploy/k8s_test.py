#!/usr/bin/python3
"""Offline validation of deploy/k8s (no cluster, no kubectl needed).

Every overlay is rendered by a small kustomize (the subset the manifests use: resources,
namespace, labels, patches (strategic merge), images; any other key fails), compared with
`kubectl kustomize` when kubectl is on the machine, and every object is checked against the typed
models of Debian's python3-kubernetes strictly: an unknown field, a wrong type or a missing
required field fails (the negative tests prove it). Then what the models cannot see: ports as in
services/rpc/include/ilot/rpc/ports.h, Services selecting a workload, every address, ConfigMap,
volume and $(VAR) resolving, probes and resources on every container, the ConfigMaps equal to the
repository's robot and scenario files, the Indexed Job's completions equal to its shard count,
the NetworkPolicy letting only the MES client and the PLC gateway reach the mission API, the
PodDisruptionBudget covering the control loop.
  /usr/bin/python3 tests/deploy/k8s_test.py
Exit 77 (CTest: skipped) without python3-kubernetes or python3-yaml.
"""
import copy
import json
import pathlib
import re
import shutil
import subprocess
import sys
import unittest

try:
    import yaml
    from kubernetes import client as kc
except ImportError as e:  # pragma: no cover
    print(f"SKIP: {e} (apt-get install python3-yaml python3-kubernetes)")
    sys.exit(77)

ROOT = pathlib.Path(__file__).resolve().parents[2]
K8S = ROOT / "deploy" / "k8s"
OVERLAYS = sorted(p.name for p in (K8S / "overlays").iterdir() if p.is_dir())

# ---------------------------------------------------------------- kustomize (the subset used)
KUSTOMIZATION_KEYS = {"apiVersion", "kind", "namespace", "labels", "resources", "patches", "images"}
CLUSTER_SCOPED = {"Namespace", "PersistentVolume", "ClusterRole", "ClusterRoleBinding"}
TEMPLATED = {"Deployment", "StatefulSet", "Job", "DaemonSet", "ReplicaSet"}
# Strategic merge: lists of objects merged by this key (as in the Kubernetes API's patch strategy).
MERGE_KEYS = {"containers": "name", "initContainers": "name", "volumes": "name",
              "volumeMounts": "mountPath", "env": "name", "ports": "containerPort"}


class KustomizeError(Exception):
    pass


def load_docs(path: pathlib.Path) -> list:
    return [d for d in yaml.safe_load_all(path.read_text()) if d is not None]


def strategic_merge(base, patch, key=None):
    if isinstance(base, dict) and isinstance(patch, dict):
        out = dict(base)
        for k, v in patch.items():
            if v is None:
                out.pop(k, None)
            elif k in out:
                out[k] = strategic_merge(out[k], v, k)
            else:
                out[k] = copy.deepcopy(v)
        return out
    if isinstance(base, list) and isinstance(patch, list) and key in MERGE_KEYS:
        mk = MERGE_KEYS[key]
        out = [copy.deepcopy(x) for x in base]
        for item in patch:
            for i, x in enumerate(out):
                if isinstance(x, dict) and x.get(mk) == item.get(mk):
                    out[i] = strategic_merge(x, item)
                    break
            else:
                out.append(copy.deepcopy(item))
        return out
    return copy.deepcopy(patch)


def set_image(containers, images):
    for c in containers or []:
        name = re.split(r"[:@]", c["image"], maxsplit=1)[0]
        for im in images:
            if im["name"] == name:
                c["image"] = f"{im.get('newName', name)}:{im['newTag']}"


def kustomize(directory: pathlib.Path) -> list:
    k = yaml.safe_load((directory / "kustomization.yaml").read_text())
    unknown = set(k) - KUSTOMIZATION_KEYS
    if unknown:
        raise KustomizeError(f"{directory}/kustomization.yaml: unsupported keys {sorted(unknown)}")
    if k.get("kind") != "Kustomization":
        raise KustomizeError(f"{directory}/kustomization.yaml: kind is not Kustomization")
    objs = []
    for r in k.get("resources", []):
        p = (directory / r).resolve()
        if not p.exists():
            raise KustomizeError(f"{directory}: resource {r} does not exist")
        objs += kustomize(p) if p.is_dir() else load_docs(p)
    for entry in k.get("patches", []):
        if set(entry) != {"path"}:
            raise KustomizeError(f"{directory}: only `patches: - path:` is supported")
        for patch in load_docs(directory / entry["path"]):
            hits = [i for i, o in enumerate(objs) if o["kind"] == patch["kind"]
                    and o["metadata"]["name"] == patch["metadata"]["name"]]
            if len(hits) != 1:
                raise KustomizeError(f"{entry['path']}: patch matches {len(hits)} objects")
            objs[hits[0]] = strategic_merge(objs[hits[0]], patch)
    for entry in k.get("labels", []):
        if set(entry) - {"pairs", "includeSelectors", "includeTemplates"} or entry.get(
                "includeSelectors"):
            raise KustomizeError(f"{directory}: labels supports pairs + includeTemplates only")
        for o in objs:
            o.setdefault("metadata", {}).setdefault("labels", {}).update(entry["pairs"])
            if entry.get("includeTemplates") and o["kind"] in TEMPLATED:
                o["spec"]["template"].setdefault("metadata", {}).setdefault(
                    "labels", {}).update(entry["pairs"])
                for claim in o["spec"].get("volumeClaimTemplates", []):
                    claim.setdefault("metadata", {}).setdefault("labels", {}).update(
                        entry["pairs"])
    if "namespace" in k:
        for o in objs:
            if o["kind"] not in CLUSTER_SCOPED:
                o["metadata"]["namespace"] = k["namespace"]
    for o in objs:
        if o["kind"] in TEMPLATED:
            spec = o["spec"]["template"]["spec"]
            set_image(spec.get("containers"), k.get("images", []))
            set_image(spec.get("initContainers"), k.get("images", []))
    return objs


# ---------------------------------------------------------------- strict typed validation
MODELS = {
    ("v1", "Namespace"): "V1Namespace", ("v1", "ConfigMap"): "V1ConfigMap",
    ("v1", "Service"): "V1Service", ("v1", "PersistentVolumeClaim"): "V1PersistentVolumeClaim",
    ("v1", "Secret"): "V1Secret", ("apps/v1", "Deployment"): "V1Deployment",
    ("apps/v1", "StatefulSet"): "V1StatefulSet", ("batch/v1", "Job"): "V1Job",
    ("networking.k8s.io/v1", "NetworkPolicy"): "V1NetworkPolicy",
    ("policy/v1", "PodDisruptionBudget"): "V1PodDisruptionBudget",
}


class SchemaError(Exception):
    pass


def check_type(value, type_name: str, path: str):
    """Raises SchemaError for an unknown field or a value of the wrong type."""
    if value is None:
        return
    if type_name == "str":
        if not isinstance(value, str):
            raise SchemaError(f"{path}: expected a string, got {type(value).__name__} {value!r}")
    elif type_name == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise SchemaError(f"{path}: expected an integer, got {type(value).__name__} {value!r}")
    elif type_name == "bool":
        if not isinstance(value, bool):
            raise SchemaError(f"{path}: expected a boolean, got {type(value).__name__} {value!r}")
    elif type_name == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SchemaError(f"{path}: expected a number, got {value!r}")
    elif type_name in ("datetime", "date"):
        if not isinstance(value, str):
            raise SchemaError(f"{path}: expected a timestamp string")
    elif type_name == "object":  # IntOrString (ports, maxUnavailable) or free-form
        if not isinstance(value, (str, int, dict, list)) or isinstance(value, bool):
            raise SchemaError(f"{path}: expected an int or a string, got {value!r}")
    elif type_name.startswith("list["):
        if not isinstance(value, list):
            raise SchemaError(f"{path}: expected a list, got {type(value).__name__}")
        for i, v in enumerate(value):
            check_type(v, type_name[5:-1], f"{path}[{i}]")
    elif type_name.startswith("dict("):
        if not isinstance(value, dict):
            raise SchemaError(f"{path}: expected a map, got {type(value).__name__}")
        inner = type_name[5:-1].split(", ", 1)[1]
        for k, v in value.items():
            check_type(v, inner, f"{path}.{k}")
    else:
        cls = getattr(kc, type_name)
        if not isinstance(value, dict):
            raise SchemaError(f"{path}: expected an object ({type_name}), got {value!r}")
        by_json = {j: a for a, j in cls.attribute_map.items()}
        for k, v in value.items():
            if k not in by_json:
                raise SchemaError(f"{path}: unknown field `{k}` ({type_name} has: "
                                  f"{', '.join(sorted(by_json))})")
            check_type(v, cls.openapi_types[by_json[k]], f"{path}.{k}")


class _Response:
    def __init__(self, obj):
        self.data = json.dumps(obj)


def validate(obj: dict, where: str = ""):
    """The object as its typed model: strict types and fields, then the models' own required-field
    checks (their constructors raise ValueError for a missing required field)."""
    key = (obj.get("apiVersion"), obj.get("kind"))
    if key not in MODELS:
        raise SchemaError(f"{where}: no model for apiVersion/kind {key}")
    name = obj.get("metadata", {}).get("name", "?")
    check_type(obj, MODELS[key], f"{where}{key[1]}/{name}")
    try:
        return kc.ApiClient().deserialize(_Response(obj), MODELS[key])
    except ValueError as e:
        raise SchemaError(f"{where}{key[1]}/{name}: {e}") from e


# ---------------------------------------------------------------- facts from the repository
def port_table() -> dict:
    text = (ROOT / "services/rpc/include/ilot/rpc/ports.h").read_text()
    table = {m[1]: (int(m[2]), int(m[3]))
             for m in re.finditer(r'ServicePorts k\w+\{"([a-z-]+)", (\d+), (\d+)\}', text)}
    table.setdefault("mission", (50067, 9467))  # planned (services/mission, its own issue)
    return table


def pod_specs(objs):
    for o in objs:
        if o["kind"] in TEMPLATED:
            yield o, o["spec"]["template"]


def expand(text: str, env: dict, where: str) -> str:
    """Kubernetes' $(VAR) expansion of command/args; an unknown $(NAME) is an error here (in a
    cluster it stays literal, which is never what a manifest means unless it is the shell's)."""
    def sub(m):
        name = m.group(1)
        if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name) and name not in env:
            raise AssertionError(f"{where}: $({name}) is not defined in the container's env")
        return env.get(name, m.group(0))
    return re.sub(r"\$\(([^()]*)\)", sub, text)


# Workloads that serve no gRPC (not in the port table): name -> (ILOT_SERVICE, container port,
# Service port). The PLC gateway speaks Modbus TCP; its probes read its heartbeat.
MODBUS_WORKLOADS = {"ilot-plc-gateway": ("plc-gateway", 1502, 502)}


def container_env(container: dict, configmaps: dict, where: str) -> dict:
    env = {}
    for src in container.get("envFrom", []):
        name = src["configMapRef"]["name"]
        assert name in configmaps, f"{where}: envFrom ConfigMap {name} does not exist"
        env.update(configmaps[name])
    for e in container.get("env", []):
        env[e["name"]] = e.get("value", "")
    return env


class Overlays(unittest.TestCase):
    maxDiff = None

    def render(self, cell):
        return kustomize(K8S / "overlays" / cell)

    def test_overlays_exist(self):
        self.assertGreaterEqual(len(OVERLAYS), 1)

    def test_same_as_kubectl_kustomize(self):
        kubectl = shutil.which("kubectl")
        if not kubectl:
            self.skipTest("kubectl not installed: the renderer is not compared")
        for cell in OVERLAYS:
            out = subprocess.run([kubectl, "kustomize", str(K8S / "overlays" / cell)],
                                 check=True, capture_output=True, text=True).stdout
            theirs = sorted((json.dumps(d, sort_keys=True) for d in yaml.safe_load_all(out)))
            mine = sorted(json.dumps(d, sort_keys=True) for d in self.render(cell))
            self.assertEqual(mine, theirs, f"{cell}: this renderer and kubectl kustomize differ")

    def test_every_object_validates_strictly(self):
        for cell in OVERLAYS:
            objs = self.render(cell)
            self.assertGreater(len(objs), 10)
            for o in objs:
                validate(o, f"{cell}: ")

    def test_workloads(self):
        ports = port_table()
        for cell in OVERLAYS:
            objs = self.render(cell)
            kinds = {(o["kind"], o["metadata"]["name"]) for o in objs}
            for name in ports:
                want = "StatefulSet" if name == "mission" else "Deployment"
                self.assertIn((want, name), kinds, f"{cell}: no {want} {name}")
                self.assertIn(("Service", name), kinds, f"{cell}: no Service {name}")
            configmaps = {o["metadata"]["name"]: o.get("data", {}) for o in objs
                          if o["kind"] == "ConfigMap"}
            claims = {o["metadata"]["name"] for o in objs if o["kind"] == "PersistentVolumeClaim"}
            services = {o["metadata"]["name"]: o for o in objs if o["kind"] == "Service"}
            for o, tmpl in pod_specs(objs):
                where = f"{cell}: {o['kind']}/{o['metadata']['name']}"
                spec = tmpl["spec"]
                self.assertTrue(spec["securityContext"]["runAsNonRoot"], where)
                claim_templates = {c["metadata"]["name"]
                                   for c in o["spec"].get("volumeClaimTemplates", [])}
                volumes = {v["name"] for v in spec.get("volumes", [])} | claim_templates
                for v in spec.get("volumes", []):
                    if "configMap" in v:
                        self.assertIn(v["configMap"]["name"], configmaps, where)
                    if "persistentVolumeClaim" in v:
                        self.assertIn(v["persistentVolumeClaim"]["claimName"], claims, where)
                    if "secret" in v:  # the cell's certificates: made by the plant's PKI
                        self.assertEqual(v["secret"]["secretName"], "ilot-tls", where)
                for c in spec.get("initContainers", []) + spec["containers"]:
                    cw = f"{where} container {c['name']}"
                    self.assertEqual(c["image"], "localhost/ilot:latest", cw)
                    res = c.get("resources", {})
                    self.assertIn("memory", res.get("limits", {}), cw)
                    self.assertIn("cpu", res.get("requests", {}), cw)
                    self.assertIn("memory", res.get("requests", {}), cw)
                    for q in list(res.get("requests", {}).values()) + list(
                            res.get("limits", {}).values()):
                        self.assertRegex(q, r"^[0-9]+(\.[0-9]+)?(m|Ki|Mi|Gi)?$", cw)
                    self.assertFalse(c["securityContext"]["allowPrivilegeEscalation"], cw)
                    for m in c.get("volumeMounts", []):
                        self.assertIn(m["name"], volumes, f"{cw}: mount {m['name']}")
                    env = container_env(c, configmaps, cw)
                    args = [expand(a, env, cw) for a in c.get("command", []) + c.get("args", [])]
                    for a in args:  # every address of another service is a Service's port
                        for host, port in re.findall(r"\b([a-z][a-z-]*):(\d{4,5})\b", a):
                            if host in ports:
                                self.assertIn(host, services, f"{cw}: {a}")
                                self.assertIn(int(port), [p["port"] for p in
                                                          services[host]["spec"]["ports"]], cw)
                    for a in args:
                        for f in re.findall(r"/etc/ilot/robots/([\w.-]+\.yaml)", a):
                            self.assertIn(f, configmaps["ilot-robots"], cw)
                    if o["kind"] == "Job":
                        continue
                    name = o["metadata"]["name"]
                    if c in spec.get("initContainers", []):
                        continue
                    for probe in ("livenessProbe", "readinessProbe"):
                        self.assertEqual(c[probe]["exec"]["command"],
                                         ["/usr/local/bin/ilot-healthcheck"], f"{cw} {probe}")
                    self.assertEqual(tmpl["metadata"]["labels"].get("ilot.io/cell"), cell, cw)
                    if name in MODBUS_WORKLOADS:
                        service, port, _ = MODBUS_WORKLOADS[name]
                        self.assertIn(f"0.0.0.0:{port}", args, cw)
                        self.assertEqual(env.get("ILOT_SERVICE"), service, cw)
                        self.assertEqual(env.get("ILOT_HEALTH_ADDR"), f"127.0.0.1:{port}", cw)
                        self.assertEqual([p["containerPort"] for p in c["ports"]], [port], cw)
                        self.assertNotIn("prometheus.io/scrape",
                                         tmpl["metadata"].get("annotations", {}), cw)
                        continue
                    grpc, metrics = ports[name]
                    self.assertIn(f"0.0.0.0:{grpc}", args, cw)
                    self.assertIn(f"0.0.0.0:{metrics}", args, cw)
                    self.assertEqual(env.get("ILOT_SERVICE"), name, cw)
                    self.assertEqual(env.get("ILOT_HEALTH_ADDR"), f"127.0.0.1:{grpc}", cw)
                    self.assertEqual(tmpl["metadata"]["annotations"]["prometheus.io/port"],
                                     str(metrics), cw)
            for name in MODBUS_WORKLOADS:
                self.assertIn(("Deployment", name), kinds, f"{cell}: no Deployment {name}")
                self.assertIn(("Service", name), kinds, f"{cell}: no Service {name}")
            for name, svc in services.items():
                selected = [o for o, t in pod_specs(objs) if svc["spec"]["selector"].items()
                            <= t["metadata"]["labels"].items()]
                self.assertEqual(len(selected), 1, f"{cell}: Service {name} selects {selected}")
                if name in MODBUS_WORKLOADS:
                    self.assertEqual([(p["port"], p["targetPort"]) for p in svc["spec"]["ports"]],
                                     [(MODBUS_WORKLOADS[name][2], "modbus")], f"{cell}: {name}")
                    continue
                grpc, metrics = ports[name]
                self.assertEqual(sorted(p["port"] for p in svc["spec"]["ports"]),
                                 sorted([grpc, metrics]), f"{cell}: Service {name}")
                cports = {p["name"] for c in selected[0]["spec"]["template"]["spec"]["containers"]
                          for p in c.get("ports", [])}
                for p in svc["spec"]["ports"]:
                    self.assertIn(p["targetPort"], cports, f"{cell}: Service {name}")
            mission = next(o for o in objs if o["kind"] == "StatefulSet")
            mounts = mission["spec"]["template"]["spec"]["containers"][0]["volumeMounts"]
            db = [m for m in mounts if m["name"] == "mission-db"]
            self.assertEqual(db[0]["mountPath"], "/var/lib/ilot/mission", cell)
            self.assertIn("--db", mission["spec"]["template"]["spec"]["containers"][0]["args"])

    def test_configmaps_are_the_repository_files(self):
        for cell in OVERLAYS:
            objs = self.render(cell)
            cms = {o["metadata"]["name"]: o["data"] for o in objs if o["kind"] == "ConfigMap"}
            robots = {p.name: p.read_text() for p in (ROOT / "robots").glob("*.yaml")}
            self.assertEqual(cms["ilot-robots"], robots,
                             "ilot-robots differs from robots/*.yaml: run deploy/k8s/gen-configmaps.py")
            scenario = cms["ilot-scenario"]["scenario.yaml"]
            self.assertIn(scenario, [p.read_text() for p in (ROOT / "scenarios").glob("*.yaml")],
                          f"{cell}: ilot-scenario is no scenario file: run gen-configmaps.py")
            model = re.search(r"model: \.\./robots/([\w.-]+)", scenario).group(1)
            self.assertIn(model, robots, cell)
            settings = cms["ilot-cell"]
            self.assertIn(settings["ILOT_PLANNING_ROBOT"], robots, cell)
            grid = settings["ILOT_GRID"].split(",")
            self.assertEqual(len(grid), 7, f"{cell}: ILOT_GRID is ox,oy,oz,cell,nx,ny,nz")
            [float(x) for x in grid]
            self.assertEqual(settings["ILOT_CELL"], cell)

    def test_lut_build_is_an_indexed_job_with_matching_shards(self):
        for cell in OVERLAYS:
            objs = self.render(cell)
            cms = {o["metadata"]["name"]: o["data"] for o in objs if o["kind"] == "ConfigMap"}
            shards = int(cms["ilot-cell"]["ILOT_LUT_SHARDS"])
            jobs = {o["metadata"]["name"]: o for o in objs if o["kind"] == "Job"}
            build = jobs["ilot-lut-shards"]["spec"]
            self.assertEqual(build["completionMode"], "Indexed", cell)
            self.assertEqual(build["completions"], shards, cell)
            self.assertLessEqual(build["parallelism"], shards, cell)
            args = " ".join(build["template"]["spec"]["containers"][0]["args"])
            self.assertIn("--shard env/$(ILOT_LUT_SHARDS)", args)
            self.assertIn("${JOB_COMPLETION_INDEX}", args)
            merge = " ".join(jobs["ilot-lut-merge"]["spec"]["template"]["spec"]["containers"][0]["args"])
            self.assertIn("ilotctl lut merge", merge)
            for j in jobs.values():  # the build and cspace share the LUT volume
                claims = [v["persistentVolumeClaim"]["claimName"]
                          for v in j["spec"]["template"]["spec"]["volumes"]
                          if "persistentVolumeClaim" in v]
                self.assertEqual(claims, ["ilot-luts"], cell)
            pvc = next(o for o in objs if o["kind"] == "PersistentVolumeClaim")
            self.assertIn("ReadWriteMany", pvc["spec"]["accessModes"])

    def test_network_policy_only_mes_and_plc_reach_the_mission_api(self):
        grpc, metrics = port_table()["mission"]
        for cell in OVERLAYS:
            objs = self.render(cell)
            pols = [o for o in objs if o["kind"] == "NetworkPolicy"]
            self.assertEqual(len(pols), 1, cell)
            spec = pols[0]["spec"]
            self.assertEqual(spec["podSelector"]["matchLabels"], {"app.kubernetes.io/name": "mission"})
            self.assertEqual(spec["policyTypes"], ["Ingress"])
            api_peers = []
            for rule in spec["ingress"]:
                rule_ports = {p["port"] for p in rule.get("ports", [])}
                self.assertTrue(rule_ports, f"{cell}: an ingress rule without ports opens all")
                self.assertTrue(rule.get("from"), f"{cell}: an ingress rule without from opens all")
                self.assertLessEqual(rule_ports, {grpc, metrics})
                if grpc in rule_ports:
                    api_peers += rule["from"]
            allowed = set()
            for peer in api_peers:
                self.assertNotIn("ipBlock", peer, cell)
                exprs = peer["podSelector"].get("matchExpressions", [])
                labels = peer["podSelector"].get("matchLabels", {})
                self.assertTrue(exprs or labels, f"{cell}: a peer selecting every pod")
                for e in exprs:
                    self.assertEqual((e["key"], e["operator"]), ("app.kubernetes.io/name", "In"))
                    allowed |= set(e["values"])
                if labels:
                    allowed.add(labels["app.kubernetes.io/name"])
            self.assertEqual(allowed, {"ilot-mes-client", "ilot-plc-gateway"}, cell)
            # The gateway's pods carry the label the policy lets in.
            names = {t["metadata"]["labels"].get("app.kubernetes.io/name")
                     for _, t in pod_specs(objs)}
            self.assertIn("ilot-plc-gateway", names, cell)

    def test_pdb_covers_the_control_loop(self):
        for cell in OVERLAYS:
            objs = self.render(cell)
            pdbs = [o for o in objs if o["kind"] == "PodDisruptionBudget"]
            self.assertEqual(len(pdbs), 1)
            sel = pdbs[0]["spec"]["selector"]["matchLabels"]
            covered = {o["metadata"]["name"] for o, t in pod_specs(objs)
                       if sel.items() <= t["metadata"]["labels"].items()}
            self.assertEqual(covered, {"ilot-sim", "perception", "cspace", "planning",
                                       "safety-monitor"}, cell)


class StrictnessIsReal(unittest.TestCase):
    """The validation fails on what a cluster would refuse."""

    def deployment(self):
        objs = kustomize(K8S / "overlays" / OVERLAYS[0])
        return copy.deepcopy(next(o for o in objs if o["kind"] == "Deployment"))

    def test_valid_deployment_passes(self):
        d = validate(self.deployment())
        self.assertIsInstance(d, kc.V1Deployment)
        self.assertEqual(d.spec.replicas, 1)

    def test_unknown_field_fails(self):
        d = self.deployment()
        d["spec"]["template"]["spec"]["containers"][0]["imagePullPolcy"] = "Always"  # typo
        with self.assertRaisesRegex(SchemaError, "unknown field `imagePullPolcy`"):
            validate(d)

    def test_unknown_top_level_field_fails(self):
        d = self.deployment()
        d["spec"]["replica"] = 1
        with self.assertRaisesRegex(SchemaError, "unknown field `replica`"):
            validate(d)

    def test_grpc_probe_is_unknown_to_these_models(self):
        d = self.deployment()
        d["spec"]["template"]["spec"]["containers"][0]["livenessProbe"] = {"grpc": {"port": 1}}
        with self.assertRaisesRegex(SchemaError, "unknown field `grpc`"):
            validate(d)

    def test_wrong_types_fail(self):
        d = self.deployment()
        d["spec"]["replicas"] = "1"
        with self.assertRaisesRegex(SchemaError, "replicas: expected an integer"):
            validate(d)
        d = self.deployment()
        d["spec"]["template"]["spec"]["containers"][0]["ports"][0]["containerPort"] = "50061"
        with self.assertRaisesRegex(SchemaError, "containerPort: expected an integer"):
            validate(d)
        d = self.deployment()
        d["spec"]["template"]["spec"]["containers"][0]["args"] = "--listen 0.0.0.0:1"
        with self.assertRaisesRegex(SchemaError, "args: expected a list"):
            validate(d)
        d = self.deployment()
        d["metadata"]["labels"]["replicas"] = 3
        with self.assertRaisesRegex(SchemaError, "expected a string"):
            validate(d)

    def test_missing_required_field_fails(self):
        d = self.deployment()
        del d["spec"]["template"]["spec"]["containers"][0]["name"]
        with self.assertRaisesRegex(SchemaError, "name"):
            validate(d)
        d = self.deployment()
        del d["spec"]["selector"]
        with self.assertRaisesRegex(SchemaError, "selector"):
            validate(d)

    def test_unknown_kind_fails(self):
        with self.assertRaisesRegex(SchemaError, "no model"):
            validate({"apiVersion": "apps/v1", "kind": "Deploymnet", "metadata": {"name": "x"}})

    def test_unsupported_kustomization_key_fails(self):
        import tempfile
        with tempfile.TemporaryDirectory() as t:
            (pathlib.Path(t) / "kustomization.yaml").write_text(
                "apiVersion: kustomize.config.k8s.io/v1beta1\nkind: Kustomization\n"
                "commonLabels: {a: b}\nresources: []\n")
            with self.assertRaisesRegex(KustomizeError, "commonLabels"):
                kustomize(pathlib.Path(t))

    def test_unresolved_variable_fails(self):
        with self.assertRaisesRegex(AssertionError, r"\$\(ILOT_NOPE\)"):
            expand("--lut /x/$(ILOT_NOPE)", {"ILOT_LUT": "a"}, "here")
        self.assertEqual(expand('"$(ls /a/$lut | wc -l)" $(ILOT_LUT)', {"ILOT_LUT": "a"}, "h"),
                         '"$(ls /a/$lut | wc -l)" a')


if __name__ == "__main__":
    unittest.main(verbosity=1)
