# scoe-server, one learner and N evaluators (docker-compose up -d --scale
# evaluator=N), plus a `cli` service for the scoe command line. Works with
# Debian's docker-compose 1.29 and with Compose v2; see the README's "Run with
# docker-compose" for the commands.
#
# Tokens with roles (docs/distributed.md, "Security"): make ./.scoe-admin-token
# and ./.scoe-worker-token first (mode 0600, yours), and ./.env with
# SCOE_USER=<your uid>:<your gid>. The one-shot `tokens` service (root) writes
# the server's tokens file and the workers' token into volumes of their own,
# owned by the image's user (uid 10001) with mode 0400; the workers see only
# the worker token, the `cli` (run as SCOE_USER) only the admin token. The
# ports are published on the host's loopback only: SCOE_GRPC_PORT (default
# 50051), SCOE_METRICS_PORT (default 9100) and SCOE_HTTP_PORT (default 8080:
# the Lab, the web view at http://127.0.0.1:8080/, which asks for the admin
# token).
x-worker: &worker
  image: scoe:latest
  depends_on:
    server: {condition: service_healthy}
  restart: unless-stopped
  volumes: ["scoe-worker-secret:/run/scoe:ro"]
  # The image's HEALTHCHECK asks a local server; workers have none.
  healthcheck: {disable: true}

services:
  # One-shot, as root: from the host's token files (bind mounts that keep the
  # host's owner) to files the containers' user owns, mode 0400: the server's
  # tokens file (admin and worker lines) and a copy of the admin token beside
  # it (for `docker-compose exec server scoe ...`), and the workers' token.
  tokens:
    image: scoe:latest
    user: root
    secrets: [scoe_admin_token, scoe_worker_token]
    volumes: ["scoe-server-secret:/out/server", "scoe-worker-secret:/out/worker"]
    entrypoint: [/bin/sh, -ec]
    command:
      - >-
        umask 077;
        a=$$(cat /run/secrets/scoe_admin_token);
        w=$$(cat /run/secrets/scoe_worker_token);
        printf 'admin %s\nworker %s\n' "$$a" "$$w" > /out/server/tokens;
        printf '%s\n' "$$a" > /out/server/admin-token;
        printf '%s\n' "$$w" > /out/worker/token;
        chown 10001:10001 /out/server/tokens /out/server/admin-token /out/worker/token;
        chmod 0400 /out/server/tokens /out/server/admin-token /out/worker/token
    restart: "no"
    healthcheck: {disable: true}
  server:
    build: {context: ., dockerfile: deploy/Dockerfile}
    image: scoe:latest
    depends_on:
      tokens: {condition: service_completed_successfully}
    command: [scoe-server, --listen, "0.0.0.0:50051", --data-dir, /data,
              --metrics-listen, "0.0.0.0:9100", --http-listen, "0.0.0.0:8080",
              --tokens-file, /run/scoe/tokens]
    volumes: ["scoe-data:/data", "scoe-server-secret:/run/scoe:ro"]
    ports:
      - "127.0.0.1:${SCOE_GRPC_PORT:-50051}:50051"
      - "127.0.0.1:${SCOE_METRICS_PORT:-9100}:9100"
      - "127.0.0.1:${SCOE_HTTP_PORT:-8080}:8080"
    restart: unless-stopped
    healthcheck:
      test: [CMD, scoe, health, --server, "127.0.0.1:50051", --timeout, "3"]
      interval: 2s
      timeout: 4s
      retries: 15
      start_period: 5s
  learner:
    <<: *worker
    command: [scoe-worker, --server, "server:50051", --role, learner,
              --token-file, /run/scoe/token]
  evaluator:
    <<: *worker
    command: [scoe-worker, --server, "server:50051", --role, evaluator,
              --token-file, /run/scoe/token]
  # One-shot commands: docker-compose run --rm cli scoe submit --preset quick
  # It runs as you (SCOE_USER, from ./.env), so that it may read your
  # .scoe-admin-token (mode 0600) and its results in ./out are yours.
  cli:
    image: scoe:latest
    profiles: [cli]
    user: "${SCOE_USER:-10001:10001}"
    depends_on:
      server: {condition: service_healthy}
    environment:
      SCOE_SERVER: "server:50051"
      SCOE_TOKEN_FILE: /run/secrets/scoe_admin_token
    secrets: [scoe_admin_token]
    volumes: ["./out:/out"]
    working_dir: /out
    healthcheck: {disable: true}
    command: [scoe, list]

volumes:
  scoe-data: {}
  # Filled by the `tokens` service; each mounted read-only by its users only.
  scoe-server-secret: {}
  scoe-worker-secret: {}

secrets:
  # The host's files (mode 0600, yours); `tokens` and `cli` read them.
  scoe_admin_token:
    file: ./.scoe-admin-token
  scoe_worker_token:
    file: ./.scoe-worker-token
