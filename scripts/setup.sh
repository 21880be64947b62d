#!/usr/bin/env bash
# Installs every Debian package the project needs. Idempotent: quick when all are present.
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config ccache clang-format python3
  libopencv-dev libpcl-dev libceres-dev libeigen3-dev libflann-dev libyaml-cpp-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  clang libclang-rt-14-dev  # scripts/fuzz.sh: clang and libFuzzer's runtime
)

missing=()
for package in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$package")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages are installed"
  exit 0
fi

echo "setup: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
$SUDO apt-get update
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends "${missing[@]}"
