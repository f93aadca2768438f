"""Shared fixtures for the tiltrotor_drake tests."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from tiltrotor_drake.model.params import TiltrotorParams

# Meshcat must stay optional; tests that need it start it themselves.
os.environ.setdefault("MPLBACKEND", "Agg")


def pytest_xdist_auto_num_workers(config: pytest.Config) -> int | None:
    """The suite's ``-n auto`` (pyproject's addopts) means one worker per core, except under mutmut
    (``MUTANT_UNDER_TEST`` set): there each run stays in-process unless ``-n`` was given explicitly."""
    explicit = any(a == "-n" or a.startswith(("-n", "--numprocesses")) for a in config.invocation_params.args)
    if "MUTANT_UNDER_TEST" in os.environ and not explicit:
        return 0
    return None  # xdist's own count (PYTEST_XDIST_AUTO_NUM_WORKERS, else the cores)


@pytest.fixture(scope="session")
def params() -> TiltrotorParams:
    return TiltrotorParams()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20161213)


def run_python(code: str, timeout: float = 120.0, env: dict | None = None) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter (for behaviour that could hang or needs a clean env)."""
    full_env = dict(os.environ)
    if env:
        full_env.update(env)
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout, env=full_env
    )
