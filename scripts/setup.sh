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

# The Python package (bindings/python, issue 20) and what its tests and the
# training example need, pinned. torch 1.13.1 is the smallest PyPI torch for
# CPython 3.11 that imports (1.8 GB with its four CUDA libraries; the CPU-only
# wheel index is not reachable from here, and torch >= 2 pulls ~3 GB); it
# needs NumPy 1.x, hence numpy 1.26.4. Its libtorch is its own: blimpsim's
# extension links none (the core's `rl` feature is off in the bindings).
PY_PINS=(maturin==1.16.0 gymnasium==1.4.0 numpy==1.26.4 pytest==9.2.0 torch==1.13.1)
python_package() {
  local root venv py stamp want
  root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
  venv="$root/.venv"
  py="$venv/bin/python"
  if ! "$py" - "${PY_PINS[@]}" <<'PYEOF' 2>/dev/null
import sys
from importlib.metadata import version
sys.exit(any(version(n) != v for n, v in (p.split("==") for p in sys.argv[1:])))
PYEOF
  then
    echo "setup: installing ${PY_PINS[*]} into $venv"
    "$py" -m pip install -q --disable-pip-version-check "${PY_PINS[@]}"
  fi
  # Rebuild the extension only when a source it is built from changed.
  want="$(cd "$root" && find Cargo.toml Cargo.lock .cargo src mujoco-sys/src mujoco-sys/build.rs mujoco-sys/Cargo.toml \
      models/*.xml bindings/python -type f -not -path '*/__pycache__/*' -not -path 'bindings/python/tests/*' \
      -print0 | sort -z | xargs -0 sha256sum | sha256sum | cut -d' ' -f1)"
  stamp="$venv/.blimpsim-build"
  if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ] && "$py" -c 'import blimpsim' 2>/dev/null; then
    echo "setup: python package blimpsim up to date in $venv"
    return 0
  fi
  # --auditwheel skip: the wheel is for this machine's venv and links the
  # system's libmujoco and libOSMesa (a manylinux wheel would bundle them).
  echo "setup: building the python package blimpsim (maturin, release)"
  rm -rf "$root/target/wheels"
  (cd "$root" && "$venv/bin/maturin" build --release --quiet --auditwheel skip --strip -m bindings/python/Cargo.toml \
      -i "$py" -o "$root/target/wheels")
  "$py" -m pip install -q --disable-pip-version-check --force-reinstall --no-deps "$root"/target/wheels/blimpsim-*.whl
  echo "$want" > "$stamp"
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
  python_package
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
python_package
echo "setup: done"
