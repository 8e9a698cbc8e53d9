#!/usr/bin/env bash
# Installs every Debian bookworm package blimpsim needs. Idempotent and
# non-interactive: when everything is present it only checks and exits.
set -euo pipefail

PACKAGES=(
  libmujoco-dev      # MuJoCo 2.2.2 headers and libmujoco.so.2.2.2
  libosmesa6-dev     # off-screen GL for rendering without a display
  ffmpeg             # `blimpsim render --out X.mp4` encodes through it
  libtorch-dev       # libtorch 1.13 (CPU) for the tch crate
  libopenblas0-pthread # libtorch calls libblas.so.3: the reference BLAS trains the PPO networks 6-7x slower
  libclang-dev       # bindgen needs libclang
  clang              # bindgen finds the compiler's builtin headers through it
  pkg-config
  zstd
  python3-venv       # project-local venv for test tools (below)
  fonts-dejavu-core  # text in the sweep plots (PNG)
  munge              # Slurm's authentication; the Slurm test runs its own munged with its own key
  slurmctld          # Slurm 22.05: the test of scripts/slurm-sweep.sh starts a one-node cluster
  slurmd
  slurm-client       # sbatch, squeue, scontrol, sinfo, scancel
)

# The log tests read logs back with an independent MCAP reader, the Python
# `mcap` package (pinned), kept in a project-local venv at .venv.
python_tools() {
  local root venv
  root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
  venv="$root/.venv"
  if "$venv/bin/python" -c 'import mcap, zstandard; assert mcap.__version__ == "1.6.0"' 2>/dev/null; then
    echo "setup: python test tools already in $venv"
    return 0
  fi
  echo "setup: installing python test tools (mcap 1.6.0) into $venv"
  python3 -m venv "$venv"
  "$venv/bin/python" -m pip install -q --disable-pip-version-check "mcap==1.6.0" "zstandard==0.26.0" "lz4==4.4.5"
}

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} system packages already installed"
  python_tools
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
python_tools
echo "setup: done"
