"""Shared fixtures. Helpers live in tests/support (plain modules, put on sys.path here)."""

from __future__ import annotations

import os
import pathlib
import sys

import pytest

_HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(_HERE / "support"))
sys.path.insert(0, str(_HERE.parent / "bringup_scripts" / "lib"))


@pytest.fixture(scope="session")
def ros_env() -> dict[str, str]:
    """The environment test.sh set up (venv, install/setup.bash, own ROS_DOMAIN_ID)."""
    env = dict(os.environ)
    if "AMENT_PREFIX_PATH" not in env or "ROS_DOMAIN_ID" not in env:
        pytest.fail("run the tests with bringup_scripts/test.sh (it sources env.sh and picks a ROS_DOMAIN_ID)")
    return env
