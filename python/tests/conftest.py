"""Shared fixtures: the repository, the ``waverad`` command line, and a seeded generator."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
ASSETS = ROOT / "assets"
SHARED = ROOT.parent / "shared" / "data"


def waverad_bin() -> str:
    """The command line the package is compared with: $WAVERAD_BIN, else the workspace's
    build (debug, then release), else `waverad` on PATH."""
    env = os.environ.get("WAVERAD_BIN")
    if env:
        return env
    for p in (ROOT / "target/debug/waverad", ROOT / "target/release/waverad"):
        if p.exists():
            return str(p)
    found = shutil.which("waverad")
    if found:
        return found
    raise RuntimeError(
        "the waverad command line is needed to compare with: build it (cargo build -p "
        "waverad-app) or set WAVERAD_BIN"
    )


def run_cli(*args: str) -> str:
    out = subprocess.run(
        [waverad_bin(), *args], check=True, capture_output=True, text=True, timeout=600
    )
    return out.stdout


def cli_json(*args: str) -> dict:
    return json.loads(run_cli(*args))


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0x5EED)
