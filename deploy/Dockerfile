# One image with scoe, scoe-server and scoe-worker. Build from the repository
# root (docker-compose does this):
#   docker build -f deploy/Dockerfile -t scoe .
# Its default command is the server; workers and the CLI name their own
# command (see docker-compose.yml and deploy/k8s/).

# ---- build stage: Debian's build dependencies, a portable Release build of
# the three binaries (x86-64-v3: AVX2 + FMA, so the image runs on machines
# other than the one that built it), no tests or benchmarks. A unity build
# (CMake joins a target's sources, 8 at a time; protoc's files stay apart):
# about a quarter of the compile time of one file at a time (115 against 438
# CPU seconds here), the same program (docs/distributed.md, "Containers").
FROM debian:bookworm-slim AS build
RUN apt-get update -q \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
      cmake make g++ pkg-config ca-certificates \
      libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler \
      libabsl-dev libeigen3-dev libcli11-dev libonnx-dev prometheus-cpp-dev libssl-dev \
      libcivetweb-dev libjs-chart.js \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
# Only what the three binaries are built from, so that edits to tests or docs
# keep the cached build layer.
COPY CMakeLists.txt ./
COPY proto proto
COPY common common
COPY rpc rpc
COPY flags flags
COPY client client
COPY server server
COPY worker worker
COPY layouts layouts
RUN cmake -S . -B /build -DCMAKE_BUILD_TYPE=Release -DSCOE_ARCH=portable \
      -DSCOE_BUILD_TESTS=OFF -DSCOE_BUILD_BENCHMARKS=OFF \
      -DSCOE_BUILD_PYTHON_CLIENT=OFF -DCMAKE_UNITY_BUILD=ON >/dev/null \
 && cmake --build /build -j"$(nproc)" --target scoe scoe-server scoe-worker \
 && strip /build/server/scoe-server /build/worker/scoe-worker /build/client/scoe

# ---- runtime stage: the binaries, the shipped layout, the runtime libraries,
# a non-root user, the data directory as a volume.
FROM debian:bookworm-slim
RUN apt-get update -q \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
      libgrpc++1.51 libprotobuf32 libabsl20220623 libssl3 libonnx1 \
      libprometheus-cpp-core1.0 libprometheus-cpp-pull1.0 libcivetweb1 ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --user-group --home-dir /data --no-create-home scoe \
 && mkdir -p /data /usr/share/scoe \
 && chown scoe:scoe /data
COPY --from=build /build/server/scoe-server /build/worker/scoe-worker /build/client/scoe /usr/local/bin/
COPY layouts /usr/share/scoe/layouts
COPY sweeps /usr/share/scoe/sweeps
USER scoe:scoe
WORKDIR /data
VOLUME /data
EXPOSE 50051 9100 8080
# Asks the server's own grpc.health.v1 service (no token needed).
HEALTHCHECK --interval=5s --timeout=4s --start-period=10s --retries=3 \
  CMD ["scoe", "health", "--server", "127.0.0.1:50051", "--timeout", "3"]
CMD ["scoe-server", "--listen", "0.0.0.0:50051", "--data-dir", "/data", \
     "--metrics-listen", "0.0.0.0:9100", "--http-listen", "0.0.0.0:8080"]
