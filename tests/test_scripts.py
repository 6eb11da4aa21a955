"""The shell scripts as a user meets them: help, bad arguments, env.sh defaults, test.sh domains."""

from __future__ import annotations

import os
import re

import pytest
from testing_helpers import REPO, run

SCRIPTS = REPO / "bringup_scripts"


@pytest.mark.parametrize("script", ["setup.sh", "test.sh", "run_mission.sh"])
def test_help_exits_0_with_usage(script):
    result = run(["bash", str(SCRIPTS / script), "--help"], timeout_s=30)
    assert result.returncode == 0 and result.stdout.startswith("Usage:"), result.stdout + result.stderr


@pytest.mark.parametrize("script", ["setup.sh", "run_mission.sh"])
def test_unknown_argument_exits_2_and_names_it(script):
    result = run(["bash", str(SCRIPTS / script), "--no-such-flag"], timeout_s=30)
    assert result.returncode == 2
    assert "--no-such-flag" in result.stderr and "allowed" in result.stderr


def _env_after_sourcing(extra: dict[str, str], unset=("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")):
    env = {k: v for k, v in os.environ.items() if k not in unset}
    env.update(extra)
    return run(["bash", "-c", f". {SCRIPTS / 'env.sh'} && echo \"$ROS_DOMAIN_ID $ROS_AUTOMATIC_DISCOVERY_RANGE "
                "$RMW_IMPLEMENTATION\" && python -c 'import rclpy, glider_msgs.msg; print(\"importable\")'"],
               env=env, timeout_s=60)


def test_env_sh_defaults_to_localhost_and_domain_17():
    result = _env_after_sourcing({})
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == ["17 LOCALHOST rmw_fastrtps_cpp", "importable"]


def test_env_sh_keeps_user_overrides():
    result = _env_after_sourcing({"ROS_DOMAIN_ID": "88", "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"})
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines()[0] == "88 SUBNET rmw_fastrtps_cpp"


@pytest.mark.parametrize("name, value", [("ROS_DOMAIN_ID", "abc"), ("ROS_DOMAIN_ID", "233"),
                                         ("ROS_AUTOMATIC_DISCOVERY_RANGE", "EVERYWHERE")])
def test_env_sh_refuses_bad_values(name, value):
    result = _env_after_sourcing({name: value})
    assert result.returncode == 2
    assert name in result.stderr and value in result.stderr and "allowed" in result.stderr


def test_parallel_test_runs_get_different_domains():
    # This run holds its own domain's lock; a second test.sh started now must pick another.
    result = run(["bash", str(SCRIPTS / "test.sh"), "--no-setup", "--collect-only", "-q",
                  str(REPO / "tests" / "test_scripts.py")], timeout_s=120)
    match = re.search(r"ROS_DOMAIN_ID=(\d+) \(locked", result.stdout)
    assert result.returncode == 0 and match, result.stdout + result.stderr
    assert match.group(1) != os.environ["ROS_DOMAIN_ID"]
    assert 50 <= int(match.group(1)) <= 101


def test_run_mission_says_honestly_that_no_mission_is_flown(ros_env):
    result = run(["bash", str(SCRIPTS / "run_mission.sh")], env=ros_env, timeout_s=300)
    assert result.returncode == 3, result.stdout + result.stderr
    assert "types intact in both directions" in result.stdout
    assert "No mission was flown" in result.stderr
