"""Shared helpers: the repository root and the `blimpsim` CLI binary that
the Python results are compared with (built by `cargo test --release`,
which `.ci/run` runs first; built here if missing)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def cli() -> Path:
    exe = ROOT / "target" / "release" / "blimpsim"
    if not exe.is_file():
        subprocess.run(["cargo", "build", "--release", "--bin", "blimpsim"], cwd=ROOT, check=True)
    return exe


def run_cli(exe: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run([str(exe), *args], cwd=ROOT, capture_output=True, text=True, check=check)


def fly_json(exe: Path, *args: str) -> dict:
    return json.loads(run_cli(exe, "fly", "--json", *args).stdout)


def run_python(code: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """Runs `code` in a fresh interpreter (for what could end a process)."""
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout, env=os.environ.copy())
