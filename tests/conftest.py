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


@pytest.fixture()
def own_domain_env(ros_env):
    """ros_env with a ROS_DOMAIN_ID of this test's own (locked from test.sh's pool while it runs)."""
    from ros_domains import own_domain

    with own_domain() as domain:
        env = dict(ros_env)
        env["ROS_DOMAIN_ID"] = str(domain)
        yield env
