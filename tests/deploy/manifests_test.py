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
# Tokens with roles (docs/distributed.md, "Security"): the one-shot `tokens`
# service (root) writes the server's tokens file and the workers' token into
# volumes of their own, owned by uid 10001 with mode 0400; the workers mount
# only theirs, the cli only the admin token (a host file it reads as the
# user who runs it); no file needs to be readable by others.
tokens_svc = services.get("tokens")
if not tokens_svc:
    error("compose: no `tokens` service to write the token files")
    tokens_svc = {}
tok_script = " ".join(tokens_svc.get("command") or [])
tok_mounts = {}  # volume -> mount path in the tokens service
for v in tokens_svc.get("volumes", []):
    vol, path = v.split(":")[:2]
    tok_mounts[vol] = path
if tokens_svc and tokens_svc.get("user") != "root":
    error("compose tokens: must run as root (to chown the files to 10001)")


def token_volume(name, svc, path):
    """The volume holding `path` in svc, mounted read-only and filled by tokens."""
    for v in svc.get("volumes", []):
        parts = v.split(":")
        if len(parts) >= 2 and path.startswith(parts[1].rstrip("/") + "/"):
            if parts[0] not in compose.get("volumes", {}):
                error(f"compose {name}: {path} is not on a named volume")
            if len(parts) < 3 or parts[2] != "ro":
                error(f"compose {name}: the token volume {parts[0]} must be mounted :ro")
            if parts[0] not in tok_mounts:
                error(f"compose {name}: the tokens service does not fill {parts[0]}")
                return parts[0]
            written = tok_mounts[parts[0]] + path[len(parts[1].rstrip("/")):]
            if not re.search(r"> " + re.escape(written) + r"(;|\s|$)", tok_script):
                error(f"compose {name}: the tokens service does not write {written}")
            for cmd in ("chown 10001:10001", "chmod 0400"):
                m = re.search(re.escape(cmd) + r"([^;]*)", tok_script)
                if not m or written not in m.group(1).split():
                    error(f"compose tokens: no `{cmd} {written}`")
            return parts[0]
    error(f"compose {name}: {path} is on no volume")
    return None


worker_vols = set()
server_vol = None
for name, svc in services.items():
    for s_ in svc.get("secrets", []):
        if s_ not in secrets:
            error(f"compose {name}: secret {s_} is not defined")
    if name == "tokens":
        continue
    argv = svc.get("command")
    if argv:
        check_command(f"compose {name}", argv)
    if name == "server":
        tf = flag_value(argv, "--tokens-file")
        if not tf:
            error("compose server: no --tokens-file")
        else:
            server_vol = token_volume(name, svc, tf)
        if svc.get("secrets"):
            error("compose server: reads its tokens file, not the host's secrets")
        if svc.get("depends_on", {}).get("tokens", {}).get("condition") != \
                "service_completed_successfully":
            error("compose server: must wait for the tokens service to complete")
    elif name == "cli":
        tf = svc.get("environment", {}).get("SCOE_TOKEN_FILE")
        if svc.get("secrets") != ["scoe_admin_token"] or tf != "/run/secrets/scoe_admin_token":
            error(f"compose cli: must have the admin token only (secrets {svc.get('secrets')}, "
                  f"SCOE_TOKEN_FILE {tf})")
        if "SCOE_USER" not in str(svc.get("user")):
            error("compose cli: must run as the host user (user: ${SCOE_USER...}) to read "
                  "its mode-0600 token file")
    else:
        tf = flag_value(argv or [], "--token-file")
        if not tf:
            error(f"compose {name}: no --token-file")
        else:
            worker_vols.add(token_volume(name, svc, tf))
        if svc.get("secrets"):
            error(f"compose {name}: a worker must not see the host's secrets")
    addr = flag_value(argv or [], "--server") if name != "server" else None
    addr = addr or svc.get("environment", {}).get("SCOE_SERVER")
    if name != "server":
        host, port = addr.rsplit(":", 1)
        if host != "server" or int(port) != listen:
            error(f"compose {name}: --server {addr} is not server:{listen}")
        dep = svc.get("depends_on", {}).get("server", {})
        if dep.get("condition") != "service_healthy":
            error(f"compose {name}: must wait for the server to be healthy")
if server_vol in worker_vols:
    error("compose: the workers mount the server's tokens volume")
if "scoe_admin_token" not in tok_script or "scoe_worker_token" not in tok_script:
    error("compose tokens: must read both host token files")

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
secret_names = {g["name"] for g in kust["secretGenerator"]}
if secret_names != {"scoe-admin-token", "scoe-worker-token"}:
    error(f"kustomize secrets {sorted(secret_names)}: expected scoe-admin-token and "
          "scoe-worker-token")
# Which Secrets each pod may see: the server both (its tokens file holds both
# tokens), the workers the worker token only, the CLI's Job the admin token.
POD_SECRETS = {"scoe-server": {"scoe-admin-token", "scoe-worker-token"},
               "scoe-learner": {"scoe-worker-token"},
               "scoe-evaluator": {"scoe-worker-token"},
               "scoe-submit-quick": {"scoe-admin-token"}}


def pod_checks(kind, name, pod_spec, labels):
    vols = {v["name"]: v for v in pod_spec.get("volumes", [])}
    seen = {v["secret"]["secretName"] for v in vols.values() if "secret" in v}
    if seen != POD_SECRETS.get(name):
        error(f"{kind} {name}: mounts Secrets {sorted(seen)}, expected "
              f"{sorted(POD_SECRETS.get(name, []))}")
    for v in vols.values():
        if "secret" in v and v["secret"].get("defaultMode") != 0o440:
            error(f"{kind} {name}: Secret volume {v['name']} needs defaultMode 0440 (with "
                  "fsGroup: readable by the init container)")
    if pod_spec.get("securityContext", {}).get("fsGroup") != 10001:
        error(f"{kind} {name}: pod securityContext needs fsGroup 10001")
    inits = {c["name"]: c for c in pod_spec.get("initContainers", [])}
    init = inits.get("tokens")
    script = " ".join(init["command"]) if init else ""
    init_mounts = {m["name"]: m["mountPath"] for m in init.get("volumeMounts", [])} if init else {}
    for c in pod_spec["containers"]:
        argv = c["command"] + c.get("args", [])
        check_command(f"{kind} {name}", argv)
        mounts = {m["name"]: m for m in c.get("volumeMounts", [])}
        tf = flag_value(argv, "--tokens-file" if kind == "StatefulSet" else "--token-file")
        holder = [m for m in mounts.values() if tf and tf.startswith(m["mountPath"] + "/")]
        if not tf or not holder:
            error(f"{kind} {name}: token file {tf} is on no mounted volume")
        else:
            m = holder[0]
            if "emptyDir" not in vols.get(m["name"], {}) or not m.get("readOnly"):
                error(f"{kind} {name}: {tf} must be on a read-only emptyDir")
            if init is None or init_mounts.get(m["name"]) != m["mountPath"]:
                error(f"{kind} {name}: no init container `tokens` writing {m['name']}")
            elif not re.search(r"> " + re.escape(tf) + r"(;|\s|$)", script) or \
                    not re.search(r"chmod 0400[^;]*" + re.escape(tf) + r"(;|\s|$)", script):
                error(f"{kind} {name}: the init container does not write {tf} with mode 0400")
        if any("secret" in vols.get(n, {}) for n in mounts):
            error(f"{kind} {name}: container {c['name']} mounts a Secret itself")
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
    for role in ("admin", "worker"):
        with open(os.path.join(kdir, f"{role}-token"), "w") as f:
            f.write(f"not-a-real-{role}-token\n")
    if shutil.which("kubectl"):
        out = subprocess.run(["kubectl", "kustomize", kdir], capture_output=True, text=True, timeout=60)
        if out.returncode != 0:
            error(f"kubectl kustomize: {out.stderr.strip()}")
        else:
            built = [d for d in yaml.safe_load_all(out.stdout) if d]
            kinds = sorted(d["kind"] for d in built)
            want = ["Deployment", "Deployment", "Job", "Secret", "Secret", "Service",
                    "StatefulSet"]
            if kinds != want:
                error(f"kustomize built {kinds}, expected {want}")
            tools["kubectl kustomize"] = f"{len(built)} objects"
    else:
        print("note: kubectl not installed; kustomize build not checked", file=sys.stderr)
    if shutil.which("docker-compose"):
        cdir = os.path.join(tmp, "compose")
        os.makedirs(cdir)
        shutil.copy(os.path.join(SRC, "docker-compose.yml"), cdir)
        for role in ("admin", "worker"):
            open(os.path.join(cdir, f".scoe-{role}-token"), "w").write(f"{role}\n")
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
    if re.search(r"chmod [0-7]*[4-7]\b|chmod (a|o|g)\+r", section.group(1)):
        error("README's compose steps make a token file readable by others")
    # Every command of the section (the token files included), not only the
    # docker-compose ones, is run by the test.
    commands = [l.strip() for l in section.group(1).splitlines()
                if l.startswith("    ") and not l.strip().startswith("#")]
    for l in commands:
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
