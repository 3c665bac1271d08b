# One image with scoe, scoe-server and scoe-worker (Debian bookworm, the
# project's own packages). Build from the repository root:
#   docker build -f deploy/Dockerfile -t scoe .
FROM debian:bookworm AS build
RUN apt-get update -q && apt-get install -y -q --no-install-recommends sudo && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
# portable: x86-64-v3, so the image runs on machines other than the builder.
RUN rm -rf build && SCOE_CMAKE_ARGS="-DSCOE_ARCH=portable -DSCOE_BUILD_TESTS=OFF -DSCOE_BUILD_BENCHMARKS=OFF" scripts/build.sh

FROM debian:bookworm-slim
RUN apt-get update -q && apt-get install -y -q --no-install-recommends \
      libgrpc++1.51 libprotobuf32 libabsl20220623 libprometheus-cpp-core1.0 \
      libprometheus-cpp-pull1.0 ca-certificates && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/build/server/scoe-server /src/build/worker/scoe-worker /src/build/client/scoe /usr/local/bin/
COPY --from=build /src/layouts /src/layouts
EXPOSE 50051 9100
ENTRYPOINT ["scoe-server", "--listen", "0.0.0.0:50051", "--data-dir", "/data", "--metrics-listen", "0.0.0.0:9100"]
