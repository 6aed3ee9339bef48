#!/usr/bin/env bash
# Installs the Debian 12 packages Artiface needs, and nothing when all are present.
# Idempotent: it asks dpkg first and calls apt-get only for what is missing.
# Usage: scripts/install-deps.sh [--check]   (--check: list what is missing, exit 1 if any)
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential cmake ninja-build pkg-config git
  # computer vision and numerics
  libopencv-dev libopencv-contrib-dev libeigen3-dev
  # file formats
  nlohmann-json3-dev libcli11-dev libsqlite3-dev sqlite3 libxxhash-dev
  # video
  libavcodec-dev libavformat-dev libavutil-dev libswscale-dev ffmpeg
  # cameras
  linux-libc-dev libv4l-dev libcamera-dev libaravis-dev libusb-1.0-0-dev aravis-tools-cli
  aravis-tools libcamera-ipa libcamera-tools v4l-utils
  # capture tests in a VM (tests/capture/vm): QEMU, Debian's kernel headers and source (vimc)
  qemu-system-x86 linux-headers-amd64 linux-source-6.1 kmod cpio busybox-static xz-utils
  # GUI
  qt6-base-dev qt6-base-dev-tools qt6-charts-dev qt6-svg-dev libgl-dev xvfb xauth
  # tests and benchmarks
  googletest libgtest-dev libgmock-dev libbenchmark-dev
)

# One dpkg-query call for all packages: fast when everything is present.
declare -A installed=()
while read -r name state; do
  [[ "$state" == "installed" ]] && installed["${name%%:*}"]=1
done < <(dpkg-query -W -f='${Package} ${db:Status-Status}\n' "${PACKAGES[@]}" 2>/dev/null || true)
missing=()
for p in "${PACKAGES[@]}"; do
  [[ -n "${installed[$p]:-}" ]] || missing+=("$p")
done

if [[ "${1:-}" == "--check" ]]; then
  if ((${#missing[@]})); then printf 'missing: %s\n' "${missing[*]}"; exit 1; fi
  echo "all ${#PACKAGES[@]} packages present"; exit 0
fi

((${#missing[@]} == 0)) && exit 0

echo "install-deps: installing ${missing[*]}" >&2
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
# Update the lists only when apt cannot find a candidate (a fresh machine).
if ! apt-cache show "${missing[0]}" >/dev/null 2>&1 || \
   [[ -z "$(apt-cache policy "${missing[0]}" | awk '/Candidate:/ {print $2}' | grep -v none)" ]]; then
  $SUDO apt-get update -qq
fi
if ! $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"; then
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
