"""Helpers shared by the tests (imported as a plain module; conftest puts this folder on sys.path)."""

from __future__ import annotations

import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
PYTHON_PACKAGES = ("ocean_env", "glider_plant", "glider_dmpc", "glider_leader", "glider_mission")
ALL_PACKAGES = ("glider_msgs",) + PYTHON_PACKAGES


def run(cmd, *, timeout_s: float, cwd=None, env=None, check: bool = False) -> subprocess.CompletedProcess:
    """Run a command, capture its output as text, and fail the test on a time-out."""
    try:
        result = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f"{cmd} did not finish within {timeout_s} s; output so far:\n{exc.stdout}\n{exc.stderr}")
    if check and result.returncode != 0:
        pytest.fail(f"{cmd} exited {result.returncode}\nstdout:\n{result.stdout}\nstderr:\n{result.stderr}")
    return result
