#!/usr/bin/env bash
# Makes the base image the Dockerfile starts from, for a Docker engine that
# cannot reach a registry: a minimal Debian bookworm made with debootstrap from
# this machine's own apt mirror, imported as debian:bookworm-slim (and
# debian:bookworm). The root filesystem is cached as a tarball
# (${SCOE_BASE_CACHE:-/var/cache/scoe/debian-bookworm-minbase.tar}), so later
# runs only import it. Needs root (debootstrap) and DOCKER_HOST if the engine
# is not the default one. Does nothing when the image already exists.
set -euo pipefail
cache=${SCOE_BASE_CACHE:-/var/cache/scoe/debian-bookworm-minbase.tar}
if docker image inspect debian:bookworm-slim >/dev/null 2>&1; then exit 0; fi
if [ ! -s "$cache" ]; then
  command -v debootstrap >/dev/null || {
    echo "make-base-image: debootstrap is not installed (apt-get install debootstrap)" >&2
    exit 2
  }
  # The mirror this machine's apt already uses (deb822 or one-line sources).
  mirror=$(awk '/^URIs:/{print $2; exit}' /etc/apt/sources.list.d/*.sources 2>/dev/null || true)
  if [ -z "$mirror" ]; then
    mirror=$(awk '$1 == "deb" {print $2; exit}' /etc/apt/sources.list 2>/dev/null || true)
  fi
  [ -n "$mirror" ] || { echo "make-base-image: no apt mirror found in /etc/apt" >&2; exit 2; }
  mkdir -p "$(dirname "$cache")"
  rootfs=$(mktemp -d /tmp/scoe-rootfs-XXXXXX)
  trap 'rm -rf --one-file-system "$rootfs"' EXIT
  echo "make-base-image: debootstrap bookworm from $mirror" >&2
  debootstrap --variant=minbase bookworm "$rootfs" "$mirror" >"$rootfs.log" 2>&1 || {
    echo "make-base-image: debootstrap failed; see $rootfs.log" >&2
    exit 2
  }
  rm -rf "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/lib/apt/lists/*
  tar -C "$rootfs" -cf "$cache.tmp" . && mv "$cache.tmp" "$cache"
fi
docker import - debian:bookworm-slim <"$cache" >/dev/null
docker tag debian:bookworm-slim debian:bookworm
echo "make-base-image: debian:bookworm-slim from $cache" >&2
