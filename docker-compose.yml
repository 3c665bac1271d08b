# scoe-server, one learner and N evaluators (docker-compose up -d --scale
# evaluator=N), plus a `cli` service for the scoe command line. Works with
# Debian's docker-compose 1.29 and with Compose v2; see the README's "Run with
# docker-compose" for the commands.
#
# Every call needs the token in ./.scoe-token (make it first; it must be
# readable by the containers' user, uid 10001). The ports are published on the
# host's loopback only: SCOE_GRPC_PORT (default 50051), SCOE_METRICS_PORT
# (default 9100) and SCOE_HTTP_PORT (default 8080: the Lab, the web view at
# http://127.0.0.1:8080/, which asks for the same token).
x-worker: &worker
  image: scoe:latest
  depends_on:
    server: {condition: service_healthy}
  restart: unless-stopped
  secrets: [scoe_token]
  # The image's HEALTHCHECK asks a local server; workers have none.
  healthcheck: {disable: true}

services:
  server:
    build: {context: ., dockerfile: deploy/Dockerfile}
    image: scoe:latest
    command: [scoe-server, --listen, "0.0.0.0:50051", --data-dir, /data,
              --metrics-listen, "0.0.0.0:9100", --http-listen, "0.0.0.0:8080",
              --token-file, /run/secrets/scoe_token]
    volumes: [scoe-data:/data]
    ports:
      - "127.0.0.1:${SCOE_GRPC_PORT:-50051}:50051"
      - "127.0.0.1:${SCOE_METRICS_PORT:-9100}:9100"
      - "127.0.0.1:${SCOE_HTTP_PORT:-8080}:8080"
    secrets: [scoe_token]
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
              --token-file, /run/secrets/scoe_token]
  evaluator:
    <<: *worker
    command: [scoe-worker, --server, "server:50051", --role, evaluator,
              --token-file, /run/secrets/scoe_token]
  # One-shot commands: docker-compose run --rm cli scoe submit --preset quick
  cli:
    image: scoe:latest
    profiles: [cli]
    depends_on:
      server: {condition: service_healthy}
    environment:
      SCOE_SERVER: "server:50051"
      SCOE_TOKEN_FILE: /run/secrets/scoe_token
    secrets: [scoe_token]
    volumes: ["./out:/out"]
    working_dir: /out
    healthcheck: {disable: true}
    command: [scoe, list]

volumes:
  scoe-data: {}

secrets:
  scoe_token:
    file: ./.scoe-token
