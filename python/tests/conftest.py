"""Shared fixtures of the Python suite: the built program, the test data, test volumes.

ctest sets PYTHONPATH to <build>/python (the package as the build assembles it) and
SADDLE_CLI to the built program; run by hand, `PYTHONPATH=build/python SADDLE_CLI=build/tools/saddle
python3 -m pytest python/tests`.
"""
import os
import pathlib

import numpy as np
import pytest

# Set by ctest in -DSADDLE_SANITIZE builds (the sanitizer runtimes are preloaded).
SANITIZED = os.environ.get("SADDLE_SANITIZED") == "1"
REPO = pathlib.Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"


@pytest.fixture(scope="session")
def cli():
    path = os.environ.get("SADDLE_CLI", str(REPO / "build" / "tools" / "saddle"))
    if not os.path.exists(path):
        pytest.fail(f"the saddle program is not at {path}: build it, or set SADDLE_CLI")
    return path


@pytest.fixture(scope="session")
def data():
    return DATA


def ellipsoid(shape=(20, 24, 28), center=(10.2, 12.1, 14.3), radii=(6.1, 7.3, 8.2), dtype=np.float32):
    """A smooth field, > 0 inside an ellipsoid: no ambiguous cells at level 0."""
    z, y, x = np.mgrid[: shape[0], : shape[1], : shape[2]].astype(np.float64)
    f = 1.0 - (((z - center[0]) / radii[0]) ** 2 + ((y - center[1]) / radii[1]) ** 2
               + ((x - center[2]) / radii[2]) ** 2)
    return (f * 100.0).astype(dtype)


def gyroid(n=24, dtype=np.float32):
    """A smooth periodic field with saddles: ambiguous cells at level 0."""
    z, y, x = np.mgrid[:n, :n, :n].astype(np.float64) * (2 * np.pi / 11.3)
    return (np.sin(x) * np.cos(y) + np.sin(y) * np.cos(z) + np.sin(z) * np.cos(x)).astype(dtype)


def margin(volume, level):
    """The smallest distance of a sample to `level` (scikit-image shifts vertices by about
    FLT_EPSILON divided by it)."""
    return float(np.min(np.abs(volume.astype(np.float64) - level)))


def clear_level(volume, around=0.0, window=20.0):
    """A level near `around` in the middle of the widest gap between sample values."""
    s = np.unique(volume.astype(np.float64).ravel())
    s = s[(s > around - window) & (s < around + window)]
    k = int(np.argmax(np.diff(s)))
    return 0.5 * (s[k] + s[k + 1])
