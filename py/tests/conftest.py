"""Shared helpers of the package's tests: the command-line binary to compare with, and the
analytic fields of the built-in models."""

from __future__ import annotations

import os
import pathlib
import subprocess

import numpy as np
import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


def whorl_bin() -> pathlib.Path:
    """The `whorl` command line: $WHORL_BIN (tools/test sets it), else the repository's
    target/release/whorl. Missing is a failure, never a skip."""
    p = pathlib.Path(os.environ.get("WHORL_BIN", REPO / "target" / "release" / "whorl"))
    if not p.is_file():
        pytest.fail(f"the whorl binary {p} is missing: run `cargo build --release` or set WHORL_BIN")
    return p


@pytest.fixture(scope="session")
def cli():
    """Runs `whorl ARGS…`, failing the test with its stderr when it fails."""
    exe = whorl_bin()

    def run(*args: str) -> subprocess.CompletedProcess:
        r = subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True, timeout=600)
        if r.returncode != 0:
            pytest.fail(f"whorl {' '.join(map(str, args))} failed ({r.returncode}):\n{r.stderr}")
        return r

    return run


# The Wyvill fall-off (1 - u²)³ and its radius of influence: a lone primitive of visible
# radius r has the iso-value 0.5 at distance r, so R = r / sqrt(1 - 2^(-1/3)).
def wyvill_field(d: np.ndarray, r: float) -> np.ndarray:
    big_r = r / np.sqrt(1.0 - 2.0 ** (-1.0 / 3.0))
    q = np.clip(1.0 - (d / big_r) ** 2, 0.0, None)
    return q**3


def sphere_distance(p: np.ndarray) -> np.ndarray:
    """Distance to the point skeleton at the origin (the built-in `sphere`, r = 1)."""
    return np.linalg.norm(p, axis=1)


def torus_distance(p: np.ndarray) -> np.ndarray:
    """Distance to the unit circle in the xz-plane (the built-in `torus`, r = 0.25)."""
    ring = np.hypot(p[:, 0], p[:, 2]) - 1.0
    return np.hypot(ring, p[:, 1])


def capsule_distance(p: np.ndarray) -> np.ndarray:
    """Distance to the segment (0, -1, 0)–(0, 1, 0) (the built-in `capsule`, r = 0.5)."""
    y = np.clip(p[:, 1], -1.0, 1.0)
    return np.sqrt(p[:, 0] ** 2 + (p[:, 1] - y) ** 2 + p[:, 2] ** 2)


# name: (distance to the skeleton, visible radius)
ANALYTIC = {
    "sphere": (sphere_distance, 1.0),
    "torus": (torus_distance, 0.25),
    "capsule": (capsule_distance, 0.5),
}
