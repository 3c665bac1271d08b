#!/usr/bin/python3
"""Static checks of the deployment files (ctest label `manifests`).

docker-compose.yml, deploy/Dockerfile and deploy/k8s/*.yaml must parse; every
command they run must name a real binary, subcommand and flags (checked against
the built binary's --help); ports, service names, secrets and probes must agree
between them and with the flags; the README's docker-compose commands must be
the ones tests/deploy/compose_test.sh runs. Where `kubectl` and
`docker-compose` are installed, their offline checks run too (kustomize build,
client-side dry run, compose config).

usage: manifests_test.py SOURCE_DIR BUILD_DIR
"""
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile

import yaml

SRC, BUILD = sys.argv[1], sys.argv[2]
BINARIES = {
    "scoe": os.path.join(BUILD, "client", "scoe"),
    "scoe-server": os.path.join(BUILD, "server", "scoe-server"),
    "scoe-worker": os.path.join(BUILD, "worker", "scoe-worker"),
}
errors = []


def error(msg):
    errors.append(msg)
    print("FAIL:", msg, file=sys.stderr)


def load_all(path):
    with open(path) as f:
        return [d for d in yaml.safe_load_all(f) if d is not None]


_help_cache = {}


def help_flags(argv_prefix):
    key = tuple(argv_prefix)
    if key not in _help_cache:
        out = subprocess.run([BINARIES[argv_prefix[0]], *argv_prefix[1:], "--help"],
                             capture_output=True, text=True, timeout=30)
        text = out.stdout + out.stderr
        _help_cache[key] = (out.returncode, set(re.findall(r"--[a-z0-9][a-z0-9-]*", text)), text)
    return _help_cache[key]


def flag_value(argv, flag):
    """The value of --flag in argv (--flag=V or --flag V), else None."""
    for i, a in enumerate(argv):
        if a == flag and i + 1 < len(argv):
            return argv[i + 1]
        if a.startswith(flag + "="):
            return a[len(flag) + 1:]
    return None


def check_command(where, argv):
    """argv names a binary of ours, its subcommand and flags it has."""
    if not argv or argv[0] not in BINARIES:
        error(f"{where}: runs {argv[:1]}, not one of {sorted(BINARIES)}")
        return
    prefix = [argv[0]]
    if argv[0] == "scoe":
        # Subcommands are the words before the first flag or positional that
        # --help of the parent does not list as a subcommand.
        for word in argv[1:]:
            if word.startswith("-"):
                break
            code, _, text = help_flags(prefix)
            if not re.search(rf"^\s+{re.escape(word)}\b", text, re.M):
                break
            prefix.append(word)
        if len(prefix) == 1:
            error(f"{where}: `scoe` without a known subcommand: {argv}")
            return
    code, flags, _ = help_flags(prefix)
    if code != 0:
        error(f"{where}: `{' '.join(prefix)} --help` exited {code}")
        return
    for a in argv[len(prefix):]:
        if a.startswith("--"):
            name = a.split("=", 1)[0]
            if name not in flags:
                error(f"{where}: `{' '.join(prefix)}` has no flag {name}")


def port_of(addr):
    return int(addr.rsplit(":", 1)[1])


# ------------------------------------------------------------- Dockerfile --
dockerfile = open(os.path.join(SRC, "deploy", "Dockerfile")).read()
joined = re.sub(r"\\\n", " ", dockerfile)
cmd = json.loads(re.search(r"^CMD (\[.*\])$", joined, re.M).group(1))
check_command("Dockerfile CMD", cmd)
health = json.loads(re.search(r"^HEALTHCHECK .*CMD (\[.*\])$", joined, re.M).group(1))
check_command("Dockerfile HEALTHCHECK", health)
image_listen = port_of(flag_value(cmd, "--listen"))
image_metrics = port_of(flag_value(cmd, "--metrics-listen"))
image_http = port_of(flag_value(cmd, "--http-listen"))  # the Lab
exposed = {int(p) for p in re.search(r"^EXPOSE (.*)$", joined, re.M).group(1).split()}
if {image_listen, image_metrics, image_http} != exposed:
    error(f"Dockerfile EXPOSE {sorted(exposed)} != CMD ports {image_listen}, {image_metrics}, "
          f"{image_http}")
if port_of(flag_value(health, "--server")) != image_listen:
    error("Dockerfile HEALTHCHECK asks another port than the server listens on")
if not re.search(r"^USER (?!root)", dockerfile, re.M):
    error("Dockerfile: the runtime stage must set a non-root USER")
if not re.search(r"^VOLUME /data$", dockerfile, re.M):
    error("Dockerfile: /data must be a VOLUME")

# --------------------------------------------------------- docker-compose --
compose = load_all(os.path.join(SRC, "docker-compose.yml"))[0]
services = compose["services"]
server = services["server"]
srv_cmd = server["command"]
check_command("compose server", srv_cmd)
listen = port_of(flag_value(srv_cmd, "--listen"))
metrics = port_of(flag_value(srv_cmd, "--metrics-listen"))
lab = port_of(flag_value(srv_cmd, "--http-listen"))
published = set()
for p in server["ports"]:
    m = re.fullmatch(r"(127\.0\.0\.1):(.+):(\d+)", p)
    if not m:
        error(f"compose server port '{p}' is not published on 127.0.0.1 only")
        continue
    published.add(int(m.group(3)))
if published != {listen, metrics, lab}:
    error(f"compose server publishes {sorted(published)}, listens on {listen}, {metrics}, {lab}")
hc = server["healthcheck"]["test"]
check_command("compose server healthcheck", hc[1:])
if port_of(flag_value(hc, "--server")) != listen:
    error("compose healthcheck asks another port than the server listens on")
secrets = set(compose.get("secrets", {}))
for name, svc in services.items():
    for s in svc.get("secrets", []):
        if s not in secrets:
            error(f"compose {name}: secret {s} is not defined")
    argv = svc.get("command")
    if argv:
        check_command(f"compose {name}", argv)
    tf = flag_value(argv or [], "--token-file") or svc.get("environment", {}).get("SCOE_TOKEN_FILE")
    if not tf or not any(tf == f"/run/secrets/{s}" for s in svc.get("secrets", [])):
        error(f"compose {name}: no --token-file of a mounted secret (got {tf})")
    addr = flag_value(argv or [], "--server") if name != "server" else None
    addr = addr or svc.get("environment", {}).get("SCOE_SERVER")
    if name != "server":
        host, port = addr.rsplit(":", 1)
        if host != "server" or int(port) != listen:
            error(f"compose {name}: --server {addr} is not server:{listen}")
        dep = svc.get("depends_on", {}).get("server", {})
        if dep.get("condition") != "service_healthy":
            error(f"compose {name}: must wait for the server to be healthy")

# ------------------------------------------------------------ Kubernetes --
k8s_dir = os.path.join(SRC, "deploy", "k8s")
kust = load_all(os.path.join(k8s_dir, "kustomization.yaml"))[0]
docs = []
for r in kust["resources"]:
    docs += load_all(os.path.join(k8s_dir, r))
by_kind = {}
for d in docs:
    by_kind.setdefault(d["kind"], []).append(d)
svc = {s["metadata"]["name"]: s for s in by_kind["Service"]}["scoe-server"]
sts = by_kind["StatefulSet"][0]
if sts["spec"]["serviceName"] != svc["metadata"]["name"]:
    error("StatefulSet serviceName is not the Service's name")
secret_name = kust["secretGenerator"][0]["name"]


def pod_checks(kind, name, pod_spec, labels):
    for c in pod_spec["containers"]:
        argv = c["command"] + c.get("args", [])
        check_command(f"{kind} {name}", argv)
        mounts = {m["name"]: m["mountPath"] for m in c.get("volumeMounts", [])}
        vols = {v["name"]: v for v in pod_spec.get("volumes", [])}
        tf = flag_value(argv, "--token-file")
        tok_vol = [n for n, v in vols.items() if v.get("secret", {}).get("secretName") == secret_name]
        if not tf or not tok_vol or not tf.startswith(mounts.get(tok_vol[0], "?") + "/"):
            error(f"{kind} {name}: --token-file {tf} is not in the mounted Secret {secret_name}")
        for probe in ("readinessProbe", "livenessProbe"):
            if probe in c:
                check_command(f"{kind} {name} {probe}", c[probe]["exec"]["command"])
        yield c, argv


sel = svc["spec"]["selector"]
tmpl = sts["spec"]["template"]
if any(tmpl["metadata"]["labels"].get(k) != v for k, v in sel.items()):
    error("the Service's selector does not select the server's pods")
for c, argv in pod_checks("StatefulSet", "scoe-server", tmpl["spec"], None):
    ports = {p["name"]: p["containerPort"] for p in c["ports"]}
    if ports.get("grpc") != port_of(flag_value(argv, "--listen")):
        error("server containerPort grpc != --listen port")
    if ports.get("metrics") != port_of(flag_value(argv, "--metrics-listen")):
        error("server containerPort metrics != --metrics-listen port")
    if ports.get("http") != port_of(flag_value(argv, "--http-listen")):
        error("server containerPort http != --http-listen port (the Lab)")
    if "http" not in {p["name"] for p in svc["spec"]["ports"]}:
        error("the Service has no port named http (the Lab)")
    for p in svc["spec"]["ports"]:
        if p["targetPort"] not in ports:
            error(f"Service port {p['name']} targets {p['targetPort']}, not a container port")
    for probe in ("readinessProbe", "livenessProbe"):
        if port_of(flag_value(c[probe]["exec"]["command"], "--server")) != ports["grpc"]:
            error(f"server {probe} asks another port than --listen")
    if not any(m["mountPath"] == flag_value(argv, "--data-dir") for m in c["volumeMounts"]):
        error("server --data-dir is not the persistent volume's mount")
grpc_port = {p["name"]: p["port"] for p in svc["spec"]["ports"]}["grpc"]
for d in by_kind["Deployment"] + by_kind["Job"]:
    name = d["metadata"]["name"]
    spec = d["spec"]["template"]["spec"]
    if d["kind"] == "Deployment":
        if d["spec"]["selector"]["matchLabels"].items() - d["spec"]["template"]["metadata"]["labels"].items():
            error(f"Deployment {name}: selector does not match its pods")
        if not all("requests" in c.get("resources", {}) for c in spec["containers"]):
            error(f"Deployment {name}: containers need resource requests")
    for c, argv in pod_checks(d["kind"], name, spec, None):
        addr = flag_value(argv, "--server")
        if addr != f"{svc['metadata']['name']}:{grpc_port}":
            error(f"{d['kind']} {name}: --server {addr} is not the Service's grpc port")

tools = {}
with tempfile.TemporaryDirectory() as tmp:
    kdir = os.path.join(tmp, "k8s")
    shutil.copytree(k8s_dir, kdir)
    with open(os.path.join(kdir, "token"), "w") as f:
        f.write("not-a-real-token\n")
    if shutil.which("kubectl"):
        out = subprocess.run(["kubectl", "kustomize", kdir], capture_output=True, text=True, timeout=60)
        if out.returncode != 0:
            error(f"kubectl kustomize: {out.stderr.strip()}")
        else:
            built = [d for d in yaml.safe_load_all(out.stdout) if d]
            kinds = sorted(d["kind"] for d in built)
            want = ["Deployment", "Deployment", "Job", "Secret", "Service", "StatefulSet"]
            if kinds != want:
                error(f"kustomize built {kinds}, expected {want}")
            tools["kubectl kustomize"] = f"{len(built)} objects"
    else:
        print("note: kubectl not installed; kustomize build not checked", file=sys.stderr)
    if shutil.which("docker-compose"):
        cdir = os.path.join(tmp, "compose")
        os.makedirs(cdir)
        shutil.copy(os.path.join(SRC, "docker-compose.yml"), cdir)
        open(os.path.join(cdir, ".scoe-token"), "w").write("x\n")
        out = subprocess.run(["docker-compose", "--profile", "cli", "config", "-q"], cwd=cdir,
                             capture_output=True, text=True, timeout=60)
        if out.returncode != 0:
            error(f"docker-compose config: {out.stderr.strip()}")
        else:
            tools["docker-compose config"] = "valid"
    else:
        print("note: docker-compose not installed; compose config not checked", file=sys.stderr)

# ------------------------------------------- README <-> compose test sync --
readme = open(os.path.join(SRC, "README.md")).read()
section = re.search(r"^## Run with docker-compose\n(.*?)(?=^## )", readme, re.M | re.S)
if not section:
    error("README has no '## Run with docker-compose' section")
else:
    test_src = open(os.path.join(SRC, "tests", "deploy", "compose_test.sh")).read()
    lines = [l.strip() for l in section.group(1).splitlines()
             if l.startswith("    ") and "docker-compose" in l and not l.strip().startswith("#")]
    if len(lines) < 5:
        error(f"README's compose section has only {len(lines)} docker-compose commands")
    for l in lines:
        cmdline = l.split("  #")[0].strip()
        if cmdline not in test_src and cmdline.replace("j1", "$job") not in test_src:
            error(f"README command not run by compose_test.sh: {cmdline}")
        m = re.search(r"docker-compose run --rm(?: --user \S+)? cli (scoe .*)", cmdline)
        if m:
            check_command("README", shlex.split(m.group(1)))

for k, v in tools.items():
    print(f"{k}: {v}")
if errors:
    sys.exit(1)
print("manifests: all checks passed")
