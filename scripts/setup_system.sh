#!/usr/bin/env bash
# Installs the Debian packages rarbot builds against. Idempotent: does nothing when every
# package is already installed. apt-get runs directly as root, through sudo otherwise.
set -euo pipefail
PACKAGES=(
  build-essential pkg-config
  libeigen3-dev nlohmann-json3-dev
  libopencv-dev libhdf5-dev libssl-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libmujoco-dev libqhull-dev
  libegl-dev libegl-mesa0 libgl-dev libosmesa6-dev libgl1-mesa-dri
  clang-format ffmpeg ccache
  tmux  # the teaching journey test types into a terminal
  libcli11-dev
  libfaiss-dev libopenblas0-pthread
  libgrpc++-dev libprotobuf-dev protobuf-compiler protobuf-compiler-grpc
)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "[setup] system packages: all ${#PACKAGES[@]} present"
  exit 0
fi
echo "[setup] installing system packages: ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
