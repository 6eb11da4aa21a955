"""DDS-Security cannot work with the PyPI Fast DDS (built without it): the scripts refuse
ROS_SECURITY_ENABLE=true with exit 2 instead of running unsecured, and refuse an
automatic-discovery range or domain id rcl would only warn about (issue 8, items 12, 13;
docs/security.md). Quick checks: part of the default run."""

from __future__ import annotations

import pytest
from testing_helpers import REPO, run

SCRIPTS = REPO / "bringup_scripts"
NODE_SCRIPTS = (["run_mission.sh", "--steps", "5", "--skip-preflight"],
                ["run_node.sh", "leader", "--scenario", str(REPO / "no-such-scenario.yaml")])


def _env(ros_env, **extra):
    env = dict(ros_env)
    env.update(extra)
    return env


@pytest.mark.parametrize("script", NODE_SCRIPTS, ids=lambda s: s[0])
def test_security_enabled_is_refused_not_run_unsecured(ros_env, script):
    result = run(["bash", str(SCRIPTS / script[0]), *script[1:]],
                 env=_env(ros_env, ROS_SECURITY_ENABLE="true", ROS_SECURITY_STRATEGY="Enforce"), timeout_s=120)
    assert result.returncode == 2, result.stdout + result.stderr
    assert "ROS_SECURITY_ENABLE=true is refused" in result.stderr
    assert "built without DDS-Security" in result.stderr and "docs/security.md" in result.stderr
    assert "[run_mission]" not in result.stdout  # nothing was started


@pytest.mark.parametrize("value", ["TRUE", "1", "yes"])
def test_a_security_value_rcl_would_ignore_is_refused(ros_env, value):
    result = run(["bash", str(SCRIPTS / "run_node.sh"), "leader", "--scenario", "x.yaml"],
                 env=_env(ros_env, ROS_SECURITY_ENABLE=value), timeout_s=60)
    assert result.returncode == 2, result.stdout + result.stderr
    assert f"ROS_SECURITY_ENABLE='{value}'" in result.stderr and "allowed: true, false or unset" in result.stderr


@pytest.mark.parametrize("script", NODE_SCRIPTS, ids=lambda s: s[0])
@pytest.mark.parametrize("value", ["localhost", "SUBNET ", "LAN"])
def test_an_invalid_discovery_range_is_refused(ros_env, script, value):
    # rcl only warns about these and falls back to its default (SUBNET: the whole LAN).
    result = run(["bash", str(SCRIPTS / script[0]), *script[1:]],
                 env=_env(ros_env, ROS_AUTOMATIC_DISCOVERY_RANGE=value), timeout_s=120)
    assert result.returncode == 2, result.stdout + result.stderr
    assert f"ROS_AUTOMATIC_DISCOVERY_RANGE='{value}'" in result.stderr
    for allowed in ("OFF", "LOCALHOST", "SUBNET", "SYSTEM_DEFAULT"):
        assert allowed in result.stderr


@pytest.mark.parametrize("value", ["-1", "233", "99999999999999999999", "17x"])
def test_an_invalid_domain_id_is_refused(ros_env, value):
    result = run(["bash", str(SCRIPTS / "run_node.sh"), "leader", "--scenario", "x.yaml"],
                 env=_env(ros_env, ROS_DOMAIN_ID=value), timeout_s=60)
    assert result.returncode == 2, result.stdout + result.stderr
    assert f"ROS_DOMAIN_ID" in result.stderr and value in result.stderr and "allowed: 0..232" in result.stderr


def test_this_fast_dds_cannot_create_a_secure_node(ros_env, tmp_path):
    """The premise of the refusal, by a real attempt: with security enabled and an enclave
    directory present, node creation fails in rmw_fastrtps (this Fast DDS has no security
    libraries). Should the wheels ever ship them, this test fails and the refusal in env.sh
    (which checks HAVE_SECURITY in the installed config.h) lets the run through."""
    config = (REPO / ".venv" / "include" / "fastrtps" / "config.h").read_text()
    if "#define HAVE_SECURITY 1" in config:
        pytest.fail("this Fast DDS is built with security: docs/security.md and the refusal need revisiting")
    (tmp_path / "keystore" / "enclaves" / "simulator").mkdir(parents=True)
    code = ("import rclpy\nrclpy.init()\ntry:\n    rclpy.create_node('simulator')\n    print('NODE CREATED')\n"
            "except Exception as exc:\n    print('FAILED:', exc)\n")
    env = _env(ros_env, ROS_SECURITY_ENABLE="true", ROS_SECURITY_STRATEGY="Enforce",
               ROS_SECURITY_KEYSTORE=str(tmp_path / "keystore"), ROS_SECURITY_ENCLAVE_OVERRIDE="/simulator")
    result = run(["python", "-c", code], env=env, timeout_s=60)
    assert "NODE CREATED" not in result.stdout
    assert "This Fast DDS version doesn't have the security libraries" in result.stdout, \
        result.stdout + result.stderr
