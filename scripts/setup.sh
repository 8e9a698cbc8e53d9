#!/usr/bin/env bash
# Installs every Debian bookworm package blimpsim needs. Idempotent and
# non-interactive: when everything is present it only checks and exits.
set -euo pipefail

PACKAGES=(
  libmujoco-dev      # MuJoCo 2.2.2 headers and libmujoco.so.2.2.2
  libosmesa6-dev     # off-screen GL for rendering without a display
  libtorch-dev       # libtorch 1.13 (CPU) for the tch crate
  libclang-dev       # bindgen needs libclang
  clang              # bindgen finds the compiler's builtin headers through it
  pkg-config
  zstd
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} system packages already installed"
  exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
  echo "setup: missing packages: ${missing[*]}" >&2
  echo "setup: run as root (sudo scripts/setup.sh) to install them" >&2
  exit 1
fi

echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "setup: done"
