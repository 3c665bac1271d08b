#!/usr/bin/env bash
# The docker-compose deployment, really run (ctest label `compose`): installs
# docker.io, docker-compose and debootstrap when missing, starts a private
# dockerd (own data root, exec root and socket), makes the base image
# (deploy/make-base-image.sh, cached), then runs the README's "Run with
# docker-compose" commands on a copy of the sources: build, up with two
# evaluators, submit the quick job through the cli service, watch it, fetch
# its results and compare them byte for byte with `scoe run` of the same spec
# in the same image; one evaluator container is killed a quarter of the way
# through the job, which must still end with that result (the kill seldom
# lands while the evaluator holds a unit: the quick job's GA phases are
# short; deploy.multihost waits until a lease has expired).
# Everything it made goes at the end (containers, networks, volumes, images,
# the daemon and its data root).
# Exit 77 (SKIPPED) when no Docker engine can run here; never a pass.
# SCOE_TEST_DOCKER_HOST=unix:///path/docker.sock uses that running engine
# instead of a private one and keeps its images (faster reruns while
# developing); the compose project's containers and volumes still go.
#   usage: compose_test.sh SOURCE_DIR
set -euo pipefail
TEST_NAME=compose
src=$(cd "${1:?usage: compose_test.sh SOURCE_DIR}" && pwd)
# shellcheck source=tests/deploy/lib.sh
. "$src/tests/deploy/lib.sh"
[ "$(id -u)" -eq 0 ] || skip "needs root to start dockerd"

need=()
command -v dockerd >/dev/null || need+=(docker.io)
command -v docker-compose >/dev/null || need+=(docker-compose)
command -v debootstrap >/dev/null || need+=(debootstrap)
if [ ${#need[@]} -gt 0 ]; then
  log "installing ${need[*]}"
  export DEBIAN_FRONTEND=noninteractive
  { apt-get update -q && apt-get install -y -q --no-install-recommends "${need[@]}"; } \
    >/tmp/scoe-compose-apt.log 2>&1 || skip "apt-get install ${need[*]} failed (/tmp/scoe-compose-apt.log)"
fi

# Short paths: dockerd's sockets live under the exec root.
root=$(mktemp -d /tmp/scoe-dk-XXXXXX)
work=$root/src
export DOCKER_HOST=${SCOE_TEST_DOCKER_HOST:-unix://$root/docker.sock}
export COMPOSE_PROJECT_NAME=scoeci$$
dockerd_pid=""
cleanup() {
  local code=$?
  set +e
  if [ -d "$work" ]; then
    if [ "$code" -ne 0 ]; then
      # What each container was doing when the test failed: its state, its
      # health checks' last answers and its log.
      (cd "$work" && timeout 60 docker-compose --profile cli ps -a) >&2 2>&1
      for c in $(cd "$work" && docker-compose --profile cli ps -aq 2>/dev/null); do
        log "container $(docker inspect --format '{{.Name}} {{.State.Status}} exit {{.State.ExitCode}}{{if .State.Health}} health {{.State.Health.Status}}{{end}}' "$c")"
        docker inspect --format '{{if .State.Health}}{{range .State.Health.Log}}  health check exit {{.ExitCode}}: {{.Output}}{{end}}{{end}}' "$c" 2>/dev/null | tail -n 6 >&2
        timeout 30 docker logs --tail 40 "$c" 2>&1 | sed 's/^/  | /' >&2
      done
    fi
    if [ -n "$dockerd_pid" ]; then rmi=(--rmi all); else rmi=(); fi
    (cd "$work" && timeout 120 docker-compose --profile cli down -v "${rmi[@]}" --remove-orphans) >/dev/null 2>&1
  fi
  if [ -n "$dockerd_pid" ]; then
    docker image rm -f scoe:latest debian:bookworm-slim debian:bookworm >/dev/null 2>&1
  fi
  if [ -n "$dockerd_pid" ]; then
    kill "$dockerd_pid" 2>/dev/null
    for _ in $(seq 60); do kill -0 "$dockerd_pid" 2>/dev/null || break; sleep 0.5; done
    kill -9 "$dockerd_pid" 2>/dev/null
  fi
  if [ "$code" -ne 0 ] && [ -f "$root/dockerd.log" ]; then
    log "last lines of dockerd's log:"; tail -n 15 "$root/dockerd.log" >&2
  fi
  grep -q " $root/" /proc/mounts && umount -R -l "$root"/data/overlay2/*/merged 2>/dev/null
  rm -rf --one-file-system "$root"
  exit "$code"
}
trap cleanup EXIT INT TERM

if [ -z "${SCOE_TEST_DOCKER_HOST:-}" ]; then
  dockerd --data-root "$root/data" --exec-root "$root/x" --host "$DOCKER_HOST" \
    --pidfile "$root/docker.pid" >"$root/dockerd.log" 2>&1 &
  dockerd_pid=$!
  for _ in $(seq 60); do
    docker info >/dev/null 2>&1 && break
    kill -0 "$dockerd_pid" 2>/dev/null || break
    sleep 0.5
  done
  docker info >/dev/null 2>&1 ||
    skip "dockerd did not start: $(grep -m1 -iE 'error|fail' "$root/dockerd.log" || tail -n1 "$root/dockerd.log")"
fi
log "dockerd $(docker version --format '{{.Server.Version}}') on $DOCKER_HOST"

SECONDS=0
"$src/deploy/make-base-image.sh"
log "base image ready (${SECONDS}s)"

# A copy of the sources, so the test's token and results never touch the
# checkout (only what git tracks, plus uncommitted edits of tracked files).
mkdir -p "$work"
(cd "$src" && git ls-files -z --cached --others --exclude-standard | xargs -0 cp --parents -t "$work" 2>/dev/null) ||
  cp -a "$src/." "$work/"
rm -rf "$work/build" "$work/out" "$work/.scoe-token" "$work/.scoe-admin-token" \
  "$work/.scoe-worker-token" "$work/.env"
cd "$work"
free_port() { /usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
SCOE_GRPC_PORT=$(free_port)
SCOE_METRICS_PORT=$(free_port)
export SCOE_GRPC_PORT SCOE_METRICS_PORT

# Does `docker exec` work on this engine? Not where dockerd runs inside a
# chroot (e.g. ../shared/tools/fresh-debian's): runc joins the container's
# mount namespace, whose root is then the chroot's outer root, so every exec
# fails with "chdir to cwd (...) set in config.json failed: no such file or
# directory" and the image's health check (an exec) never passes. There the
# same commands run on docker-compose.no-exec.yml (COMPOSE_FILE), made here
# from docker-compose.yml with the server's health check off and every
# "service_healthy" condition "service_started" (an override file cannot
# remove the health check's options in Compose 1.29): the workers start with
# the server and connect when it answers (they retry), the test waits for the
# server's health (asked from a cli container), and what it checks inside a
# container it checks in a new container of the same service
# (docker-compose run) instead of an exec.
# The probe's working directory exists only in its container: an exec that
# lands outside it cannot chdir there.
probe=$(docker run -d --rm -w /scoe-exec-probe --entrypoint /bin/sleep debian:bookworm-slim 120)
if docker exec "$probe" /bin/true >"$root/exec.err" 2>&1; then
  exec_works=1
else
  exec_works=0
  log "docker exec does not work on this engine ($(tr -s '\n' ' ' <"$root/exec.err" | head -c 300)); running on docker-compose.no-exec.yml"
  /usr/bin/python3 - docker-compose.yml docker-compose.no-exec.yml <<'PY'
import sys, yaml
with open(sys.argv[1]) as f:
    compose = yaml.safe_load(f)
for name, service in compose["services"].items():
    if name == "server":
        service["healthcheck"] = {"disable": True}
    for dep in (service.get("depends_on") or {}).values():
        if dep.get("condition") == "service_healthy":
            dep["condition"] = "service_started"
with open(sys.argv[2], "w") as f:
    yaml.safe_dump({k: v for k, v in compose.items() if not k.startswith("x-")}, f)
PY
  export COMPOSE_FILE=docker-compose.no-exec.yml
fi
docker rm -f "$probe" >/dev/null
# inside SERVICE CMD...: CMD in that service's running container, or where exec
# does not work in a new container of the service (same image, user,
# volumes and network; without its dependencies).
inside() {
  local service=$1
  shift
  if [ "$exec_works" = 1 ]; then
    docker-compose exec -T "$service" "$@" </dev/null
  else
    docker-compose run --rm --no-deps -T --entrypoint "$1" "$service" "${@:2}" </dev/null
  fi
}
# The server's grpc.health.v1 answer, asked from a new cli container.
server_healthy() {
  docker-compose run --rm --no-deps -T cli scoe health --server server:50051 --timeout 3 </dev/null
}

# ---- The README's commands, exactly (tests/deploy/manifests_test.py checks
# that every docker-compose line of the README appears here).
(umask 077; head -c 32 /dev/urandom | base64 > .scoe-admin-token; head -c 32 /dev/urandom | base64 > .scoe-worker-token)
echo "SCOE_USER=$(id -u):$(id -g)" >> .env
SECONDS=0
timeout 1200 docker-compose build </dev/null >"$root/build.log" 2>&1 ||
  { tail -n 30 "$root/build.log" >&2; fail "docker-compose build failed"; }
log "docker-compose build: ${SECONDS}s; image $(docker image inspect scoe:latest --format '{{.Size}}') bytes"
timeout 300 docker-compose up -d --scale evaluator=2 server learner evaluator </dev/null
[ "$exec_works" = 1 ] || wait_for 120 "the server's health" server_healthy
[ "$(docker-compose ps -q evaluator | wc -l)" -eq 2 ] || fail "expected 2 evaluator containers"
# The reference, the same spec in-process in the same image, runs beside
# the job (the job leaves a core idle while it trains).
mkdir -p out
docker-compose run --rm --user "$(id -u):$(id -g)" cli scoe run --preset quick --seed 1 --out /out/ref \
  </dev/null >"$root/ref.log" 2>&1 &
ref_pid=$!
submit_out=$(timeout 120 docker-compose run --rm cli scoe submit --preset quick --seed 1 </dev/null)
job=$(printf '%s\n' "$submit_out" | tail -n 1 | tr -d '\r')
[ "$job" = j1 ] || fail "submit printed '$job', expected j1"
SECONDS=0
# The README's watch runs while one evaluator container is killed a quarter
# of the way through the job (its unit, if it holds one, comes back when the
# lease expires); the job must still end as `scoe run` of its spec.
timeout 900 docker-compose run --rm cli scoe watch j1 </dev/null >"$root/watch1.log" &
watch_pid=$!
# (In a new container 127.0.0.1 is not the server: there it is server:50051.)
if [ "$exec_works" = 1 ]; then at=127.0.0.1:50051; else at=server:50051; fi
status() { inside server scoe status "$job" --server "$at" --token-file /run/scoe/admin-token; }
quarter_done() {
  status | awk '/: running/ { run = 1 }
    match($0, /episodes [0-9]+\/[0-9]+/) { split(substr($0, RSTART + 9, RLENGTH - 9), e, "/") }
    END { exit !(run && e[1] * 4 >= e[2] && e[1] < e[2]) }'
}
wait_for 600 "job $job to be a quarter done" quarter_done
# sed, not head: head would close the pipe early, and under pipefail the
# SIGPIPE of docker-compose fails the test.
victim=$(docker-compose ps -q evaluator | sed -n 1p)
docker kill "$victim" >/dev/null
log "killed evaluator container ${victim:0:12} during: $(status | sed -n 2p)"

# What the deployment promises beyond the commands (checked while the job
# runs).
uid=$(inside server id -u | tr -d '\r')
[ "$uid" = 10001 ] || fail "the server runs as uid $uid, not the image's user 10001"
ports=$(docker-compose port server 50051; docker-compose port server 9100)
if printf '%s\n' "$ports" | grep -v '^127\.0\.0\.1:' >/dev/null; then fail "a port is published beyond loopback: $ports"; fi
if [ "$exec_works" = 1 ]; then
  health=$(docker inspect --format '{{.State.Health.Status}}' "$(docker-compose ps -q server)")
  [ "$health" = healthy ] || fail "server container health is '$health'"
else
  server_healthy >/dev/null || fail "the server's health service does not answer"
fi
/usr/bin/python3 - "$SCOE_METRICS_PORT" <<'PY' || fail "no Prometheus metrics on 127.0.0.1:$SCOE_METRICS_PORT"
import sys, urllib.request
body = urllib.request.urlopen(f"http://127.0.0.1:{sys.argv[1]}/metrics", timeout=10).read().decode()
assert "scoe_leases_issued_total" in body, body[:200]
PY
# Without the token the server refuses.
if docker-compose run --rm -e SCOE_TOKEN_FILE= cli scoe list </dev/null >/dev/null 2>"$root/notoken.err"; then
  fail "scoe list without the token was accepted"
fi
grep -q UNAUTHENTICATED "$root/notoken.err" || fail "no UNAUTHENTICATED without the token: $(cat "$root/notoken.err")"
# Roles: the workers' token may not read jobs; the token files in the
# containers are the containers' user's own, mode 0400.
if inside learner scoe list --server server:50051 --token-file /run/scoe/token \
  >/dev/null 2>"$root/worker-list.err"; then
  fail "scoe list with the worker token was accepted"
fi
grep -q PERMISSION_DENIED "$root/worker-list.err" ||
  fail "no PERMISSION_DENIED for the worker token: $(cat "$root/worker-list.err")"
modes=$(inside server stat -c '%a %u' /run/scoe/tokens /run/scoe/admin-token | tr -d '\r' | sort -u)
[ "$modes" = "400 10001" ] || fail "the server's token files have mode/owner '$modes', not '400 10001'"
modes=$(inside learner stat -c '%a %u' /run/scoe/token | tr -d '\r')
[ "$modes" = "400 10001" ] || fail "the worker token has mode/owner '$modes', not '400 10001'"

wait "$watch_pid" || { cat "$root/watch1.log" >&2; fail "job j1 did not succeed after the kill"; }
log "job j1 succeeded in ${SECONDS}s: $(tail -n 1 "$root/watch1.log")"
mkdir -p out && docker-compose run --rm cli scoe results j1 --out /out/j1 </dev/null
log "after the kill: $(status | grep -o '[0-9]* leases expired')"
# ---- (the README's last command, `docker-compose down -v`, ends the test)

wait "$ref_pid" || { tail -n 5 "$root/ref.log" >&2; fail "the in-process reference run failed"; }
same_results out/ref out/j1

timeout 300 docker-compose down -v </dev/null
left=$(docker ps -aq --filter "label=com.docker.compose.project=$COMPOSE_PROJECT_NAME"
  docker volume ls -q --filter "label=com.docker.compose.project=$COMPOSE_PROJECT_NAME")
[ -z "$left" ] || fail "docker-compose down -v left containers or volumes: $left"
log "PASS"
