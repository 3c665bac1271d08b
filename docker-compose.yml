# scoe-server + one learner + two evaluators, and a one-shot submit of the
# quick job: `docker compose up --build`, then
# `docker compose run --rm submit scoe watch j1 --server server:50051`.
services:
  server:
    build: {context: ., dockerfile: deploy/Dockerfile}
    image: scoe
    volumes: [scoe-data:/data]
    ports: ["50051:50051", "9100:9100"]
  learner:
    image: scoe
    depends_on: [server]
    entrypoint: ["scoe-worker", "--server", "server:50051", "--role", "learner"]
  evaluator:
    image: scoe
    depends_on: [server]
    deploy: {replicas: 2}
    entrypoint: ["scoe-worker", "--server", "server:50051", "--role", "evaluator"]
  submit:
    image: scoe
    depends_on: [server]
    restart: "no"
    entrypoint: ["scoe", "submit", "--server", "server:50051", "--preset", "quick", "--seed", "1"]
volumes:
  scoe-data: {}
