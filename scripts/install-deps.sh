#!/usr/bin/env bash
# Installs, with apt-get, the Debian packages that are missing:
#   scripts/install-deps.sh --runtime  what the three binaries (scoe,
#       scoe-server, scoe-worker) are built from: the compiler, CMake, gRPC,
#       protobuf, Abseil, Eigen, CLI11, ONNX, OpenSSL, prometheus-cpp and the
#       Lab's civetweb and Chart.js (scripts/main.sh; the same list as
#       deploy/Dockerfile's build stage);
#   scripts/install-deps.sh [--tests]  those and everything the test suite
#       needs (scripts/test.sh, CI): GoogleTest, Google Benchmark, clang and
#       libFuzzer, the Python packages of clients/, analysis/, python/ and
#       examples/pytorch/ (grpcio, numpy, scipy, matplotlib, pytest, pybind11,
#       PyTorch), the Lab's browser test (chromium, chromium-driver,
#       selenium), iproute2 and kubectl.
# Safe to run again: it does nothing when everything is present.
set -euo pipefail
mode=${1:---tests}
runtime=(cmake make g++ pkg-config ca-certificates
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler
  libabsl-dev libeigen3-dev libcli11-dev libonnx-dev prometheus-cpp-dev libssl-dev
  libcivetweb-dev libjs-chart.js)
tests=(git openssl libgtest-dev libgmock-dev libbenchmark-dev
  python3 python3-grpcio python3-protobuf
  clang libfuzzer-14-dev libclang-rt-14-dev
  python3-yaml iproute2
  python3-numpy python3-scipy python3-matplotlib python3-pytest
  python3-dev pybind11-dev python3-torch
  chromium chromium-driver python3-selenium)
case "$mode" in
  --runtime) packages=("${runtime[@]}") ;;
  --tests)
    packages=("${runtime[@]}" "${tests[@]}")
    # kubectl for the manifest checks: Debian's kubernetes-client, unless some
    # kubectl is already installed (another package may own /usr/bin/kubectl).
    command -v kubectl >/dev/null || packages+=(kubernetes-client)
    ;;
  *)
    echo "usage: scripts/install-deps.sh [--runtime | --tests] (got '$mode')" >&2
    exit 2
    ;;
esac
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then exit 0; fi
sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
echo "installing: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -q
$sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
