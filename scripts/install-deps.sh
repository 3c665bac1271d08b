#!/usr/bin/env bash
# Installs, with apt-get, every Debian package the build needs that is missing
# (the Lab: civetweb, Chart.js; its browser test: chromium, chromium-driver,
# selenium).
# Safe to run again: it does nothing when everything is present.
set -euo pipefail
packages=(cmake make g++ pkg-config git ca-certificates
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler
  libabsl-dev libeigen3-dev libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev libonnx-dev openssl libssl-dev prometheus-cpp-dev python3 python3-grpcio python3-protobuf
  clang libfuzzer-14-dev libclang-rt-14-dev
  python3-yaml iproute2
  python3-numpy python3-scipy python3-matplotlib python3-pytest
  libcivetweb-dev libjs-chart.js chromium chromium-driver python3-selenium)
# kubectl for the manifest checks: Debian's kubernetes-client, unless some
# kubectl is already installed (another package may own /usr/bin/kubectl).
command -v kubectl >/dev/null || packages+=(kubernetes-client)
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
