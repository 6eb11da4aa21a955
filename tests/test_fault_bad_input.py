"""Issue 8 item 10: bad input through the user-facing scripts, and at run time.

- Scenario files (syntax error, empty, wrong type, out of range, NaN, inf, missing key, misspelled
  key, duplicate key, a 200 MB file, a YAML bomb, a recursive alias): ``scenario.sh validate``,
  ``run_inprocess.sh --out DIR`` and (some) ``run_mission.sh --out DIR`` exit 2 with a message that
  names the field, the value and what is allowed, and write nothing (DIR absent). The 200 MB file
  and the bomb are refused in seconds (size and expansion limits of ocean_env.scenario). The
  scenario module's own tests (ocean_env/test/test_scenario*.py) cover each error in process; here
  the scripts are driven as a user runs them. There is no list of glider ids in a scenario (the ids
  are 1..formation.glider_count), so "duplicate glider ids" can only be a duplicate key.
- Runtime parameter changes on a running node (recorder_node as a process, rcl_interfaces
  SetParameters from this process): out of range, NaN, inf, wrong type, read-only: each refused
  with a reason, the value kept, the node still running and exiting 0 on SIGINT. NaN/inf into a
  double without a range (which rclpy would accept) is refused by glider_ros.ros.params' guard.
- A forged PredictedTrajectory with NaN in a controller's inbox (a controller node as a process,
  fed a fix and the inbox from this process): the controller must refuse it, keep running and
  publish a finite command (it logs and counts the refusal and uses the held prediction).
- replay.sh with no bag, a file, a directory without .mcap, a non-MCAP .mcap, a truncated bag:
  exit 2 / 3 with a clear message, no traceback.
"""

from __future__ import annotations

import math
import os
import re
import pathlib
import signal
import subprocess
import sys
import time

import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]
SCRIPTS = REPO / "bringup_scripts"
DEFAULT = (REPO / "ocean_env" / "ocean_env" / "scenarios" / "default.yaml").read_text()


def _bomb() -> str:
    levels = ["&a [x, x, x, x, x, x, x, x, x]"] + [
        f"&{chr(98 + i)} [" + ", ".join([f"*{chr(97 + i)}"] * 9) + "]" for i in range(8)]
    body = re.sub(r"description: >-\n(  .*\n)+", "", DEFAULT)  # the bomb goes in a known key instead
    return body + "description: [" + ", ".join(levels) + "]\n"


# name -> (file text or None for the 200 MB file, fragments the message must hold)
CASES = {
    "syntax": ("name: x\nseed: [1\n", ["YAML syntax error", "line 3"]),
    "empty": ("", ["empty document", "allowed"]),
    "wrong_type": (DEFAULT.replace("seed: 20260101", "seed: abc"), ["seed: wrong type str", "'abc'", "allowed: an integer"]),
    "out_of_range": (DEFAULT.replace("glider_count: 5", "glider_count: 101"),
                     ["formation.glider_count: out of range", "(value: 101)", "<= 100"]),
    "nan": (DEFAULT.replace("dt_s: 10.0", "dt_s: .nan"), ["mission.dt_s: not finite", "nan", "allowed: a finite number"]),
    "inf": (DEFAULT.replace("x_max_m: 10000.0", "x_max_m: .inf"), ["domain.x_max_m: not finite", "inf", "allowed"]),
    "missing_key": (DEFAULT.replace("seed: 20260101\n", ""), ["seed: missing required key", "allowed: an integer"]),
    "misspelled_key": (DEFAULT.replace("seed: 20260101", "sed: 20260101"),
                       ["sed: unknown key", "(value: 20260101)", "allowed: the keys name, seed"]),
    "duplicate_key": (DEFAULT.replace("seed: 20260101", "seed: 20260101\nseed: 3"), ["duplicate key 'seed'"]),
    "huge_200MB": (None, ["file too large (209715200 bytes)", "allowed: at most 1048576 bytes"]),
    "yaml_bomb": (_bomb(), ["expands", "more than 100000 nodes", "allowed: at most 100000"]),
    "recursive_alias": (DEFAULT + "extra: &e [*e]\n", ["recursive alias"]),
}
QUICK_S = 20.0  # a refusal, interpreter start-up included, on the shared 2-core machine


def write_case(tmp_path: pathlib.Path, name: str) -> pathlib.Path:
    path = tmp_path / f"{name}.yaml"
    text, _ = CASES[name]
    if text is None:
        with open(path, "wb") as f:  # sparse: 200 MB of size, no disk
            f.truncate(200 * 1024 * 1024)
    else:
        path.write_text(text)
    return path


def run(cmd, env, timeout_s: float = 120.0) -> tuple[subprocess.CompletedProcess, float]:
    start = time.monotonic()
    try:
        result = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, env=env, cwd=REPO)
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f"{cmd} did not finish within {timeout_s} s: {exc.stdout} {exc.stderr}")
    return result, time.monotonic() - start


def check_refused(result, wall_s: float, fragments, out: pathlib.Path | None, quick: bool = True) -> None:
    text = result.stderr
    assert result.returncode == 2, f"exit {result.returncode}\n{result.stdout}\n{text}"
    assert "Traceback" not in text, text
    for fragment in fragments:
        assert fragment in text, f"{fragment!r} not in:\n{text}"
    if out is not None:
        assert not out.exists(), f"{out} was written"
    if quick:
        assert wall_s < QUICK_S, f"took {wall_s:.1f} s"


# -- scenario files through the scripts ------------------------------------------------------------

def test_scenario_limits_in_process(tmp_path):
    """The limits themselves, fast (no scripts): size, expansion, recursion; a normal file passes."""
    from ocean_env.scenario import ScenarioError, load_scenario

    for name in ("huge_200MB", "yaml_bomb", "recursive_alias"):
        path = write_case(tmp_path, name)
        start = time.monotonic()
        with pytest.raises(ScenarioError) as err:
            load_scenario(path)
        assert time.monotonic() - start < 5
        for fragment in CASES[name][1]:
            assert fragment in str(err.value)
    ok = tmp_path / "ok.yaml"
    ok.write_text(DEFAULT.replace("silent_zones:\n  - {name: paper_zone", "silent_zones:\n  - &z {name: paper_zone")
                  + "# an alias used once is fine\n")
    assert load_scenario(ok).formation.glider_count == 5


@pytest.mark.fault
@pytest.mark.system
@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_scenario_validate_and_run_inprocess(name, tmp_path, own_domain_env):
    path = write_case(tmp_path, name)
    fragments = CASES[name][1]
    result, wall = run(["bash", str(SCRIPTS / "scenario.sh"), "validate", str(path)], own_domain_env)
    check_refused(result, wall, fragments, None)
    assert result.stdout == ""
    out = tmp_path / "out_inprocess"
    result, wall = run(["bash", str(SCRIPTS / "run_inprocess.sh"), str(path), "--steps", "2", "--out", str(out)],
                       own_domain_env)
    check_refused(result, wall, fragments, out)


@pytest.mark.fault
@pytest.mark.system
@pytest.mark.parametrize("name", ["huge_200MB", "yaml_bomb", "nan", "misspelled_key"])
def test_bad_scenario_run_mission(name, tmp_path, own_domain_env):
    """run_mission.sh runs setup.sh first (seconds when up to date, more when sources changed), so it
    is not held to QUICK_S; the refusal itself is quick (the message is checked, nothing written)."""
    path = write_case(tmp_path, name)
    out = tmp_path / "out_mission"
    result, wall = run(["bash", str(SCRIPTS / "run_mission.sh"), str(path), "--steps", "2", "--out", str(out),
                        "--skip-preflight"], own_domain_env, timeout_s=300)
    check_refused(result, wall, CASES[name][1], out, quick=False)
    print(f"run_mission.sh {name}: exit 2 in {wall:.1f} s")


# -- replay.sh with no bag, not a bag, a truncated bag ----------------------------------------------

@pytest.mark.fault
@pytest.mark.system
def test_replay_of_bad_bags(tmp_path, own_domain_env):
    from glider_bag.schema import message_definition
    from glider_bag.writer import BagWriter, offered_qos_profiles_yaml, qos_profile_dict
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    a_file = tmp_path / "file.txt"
    a_file.write_text("not a bag\n")
    no_mcap = tmp_path / "no_mcap"
    no_mcap.mkdir()
    (no_mcap / "metadata.yaml").write_text("rosbag2_bagfile_information: {version: 9}\n")
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "foreign_0.mcap").write_bytes(b"SQLite format 3\x00" + bytes(4096))
    good = tmp_path / "good"
    with BagWriter(good, chunk_size=1024) as w:
        w.add_topic("/chatter", "std_msgs/msg/String", message_definition("std_msgs/msg/String"),
                    offered_qos_profiles_yaml([qos_profile_dict(reliability="reliable", durability="volatile")]))
        for k in range(200):
            w.write("/chatter", (k + 1) * 10**9, (k + 1) * 10**9, serialize_message(String(data=f"m{k}" * 20)))
    cut = tmp_path / "cut"
    cut.mkdir()
    data = (good / "good_0.mcap").read_bytes()
    (cut / "cut_0.mcap").write_bytes(data[: len(data) // 2])
    cases = {
        tmp_path / "absent": (2, "no such bag directory"),
        a_file: (2, "not a bag directory"),
        no_mcap: (2, "not a bag (no .mcap file in it)"),
        foreign: (2, "not a rosbag2 MCAP bag: foreign_0.mcap does not start with the MCAP magic"),
        cut: (3, "truncated, run bag.sh repair"),
    }
    for bag, (code, fragment) in cases.items():
        result, wall = run(["bash", str(SCRIPTS / "replay.sh"), str(bag), "--rate", "0"], own_domain_env)
        assert result.returncode == code, (bag, result.stdout, result.stderr)
        assert fragment in result.stderr and "Traceback" not in result.stderr, (bag, result.stderr)
        assert wall < QUICK_S


# -- runtime parameter changes on a running node ----------------------------------------------------

def test_non_finite_guard_in_process():
    """glider_ros.ros.params refuses NaN/inf into a double rclpy would accept (no range declared)."""
    import rclpy
    from rclpy.parameter import Parameter

    from glider_ros.ros.params import check_unknown_parameters

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("guarded", context=context, start_parameter_services=False)
        node.declare_parameter("gain", 1.5)
        node.declare_parameter("gains", [1.0, 2.0])
        check_unknown_parameters(node)
        for p in (Parameter("gain", value=math.nan), Parameter("gain", value=math.inf),
                  Parameter("gains", value=[1.0, -math.inf])):
            result = node.set_parameters([p])[0]
            assert not result.successful and "non-finite" in result.reason and p.name in result.reason
        assert node.get_parameter("gain").value == 1.5
        assert node.set_parameters([Parameter("gain", value=2.5)])[0].successful
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.fault
def test_runtime_parameter_changes_are_refused_and_the_node_keeps_running(tmp_path, own_domain_env):
    import rclpy
    from rcl_interfaces.msg import Parameter as ParameterMsg
    from rcl_interfaces.msg import ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters

    bag = tmp_path / "bag"
    proc = subprocess.Popen([sys.executable, "-P", "-m", "glider_bag.recorder_node", "--ros-args", "-p",
                             f"output_dir:={bag}"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=own_domain_env, start_new_session=True)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(own_domain_env["ROS_DOMAIN_ID"]))
    try:
        node = rclpy.create_node("param_prober", context=context, start_parameter_services=False)
        set_client = node.create_client(SetParameters, "/recorder/set_parameters")
        get_client = node.create_client(GetParameters, "/recorder/get_parameters")
        assert set_client.wait_for_service(timeout_sec=30), "the recorder's parameter service did not appear"
        assert get_client.wait_for_service(timeout_sec=10)

        from rclpy.executors import SingleThreadedExecutor

        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)

        def call(client, request):
            future = client.call_async(request)
            executor.spin_until_future_complete(future, timeout_sec=10)
            assert future.done(), "no answer within 10 s"
            return future.result()

        def value(name):
            res = call(get_client, GetParameters.Request(names=[name]))
            return res.values[0]

        def double(x):
            return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=x)

        before = value("topic_discovery_period_s").double_value
        cases = {
            "out of range": ("topic_discovery_period_s", double(1000.0), "out of range"),
            "NaN": ("topic_discovery_period_s", double(math.nan), ""),
            "inf": ("flush_period_s", double(math.inf), ""),
            "wrong type": ("topic_discovery_period_s",
                           ParameterValue(type=ParameterType.PARAMETER_STRING, string_value="fast"), "type"),
            "read-only": ("output_dir", ParameterValue(type=ParameterType.PARAMETER_STRING, string_value="/tmp/x"),
                          "read-only"),
        }
        for what, (name, val, fragment) in cases.items():
            res = call(set_client, SetParameters.Request(parameters=[ParameterMsg(name=name, value=val)]))
            result = res.results[0]
            print(f"{what}: {name} -> successful={result.successful} reason={result.reason!r}")
            assert not result.successful, f"{what}: {name} accepted"
            assert result.reason, f"{what}: refused without a reason"
            assert fragment.lower() in result.reason.lower(), result.reason
        assert value("topic_discovery_period_s").double_value == before
        assert value("output_dir").string_value == str(bag)
        assert proc.poll() is None, "the recorder died"
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        try:
            rc = proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
            rc = None
    out = proc.stdout.read()
    assert rc == 0, out
    assert "Traceback" not in out, out


# -- a forged NaN trajectory in a controller's inbox ------------------------------------------------

@pytest.mark.fault
def test_nan_trajectory_in_the_inbox_is_rejected_not_propagated(tmp_path, own_domain_env):
    import array

    import rclpy
    from glider_msgs.msg import ControlCommand, InboxBatch, NavigationFix, PredictedTrajectory

    from glider_dmpc.mission_file import controller_mission_mapping, dump_controller_mission
    from glider_ros.ros import qos
    from ocean_env.scenario import load_scenario

    scenario = load_scenario(REPO / "ocean_env" / "ocean_env" / "scenarios" / "default.yaml")
    mission = tmp_path / "controller_mission.yaml"
    mission.write_text(dump_controller_mission(controller_mission_mapping(scenario)))
    log = open(tmp_path / "controller.log", "w")  # noqa: SIM115 - closed below
    proc = subprocess.Popen(["bash", str(SCRIPTS / "run_node.sh"), "controller", "--glider-id", "2", "--mission",
                             str(mission)], stdout=log, stderr=subprocess.STDOUT, env=own_domain_env,
                            start_new_session=True)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(own_domain_env["ROS_DOMAIN_ID"]))
    commands: dict[int, ControlCommand] = {}
    try:
        from rclpy.executors import SingleThreadedExecutor

        node = rclpy.create_node("forger", context=context, start_parameter_services=False)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        fix_pub = node.create_publisher(NavigationFix, "/glider_2/navigation_fix", qos.CONTROL_LIVELY)
        inbox_pub = node.create_publisher(InboxBatch, "/glider_2/inbox", qos.CONTROL)
        node.create_subscription(ControlCommand, "/glider_2/control_command",
                                 lambda m: commands.setdefault(int(m.step_index), m), qos.CONTROL_LIVELY)
        start = scenario.formation_start_positions_m()[1]

        def fix(k):
            m = NavigationFix(glider_id=2, step_index=k, x_m=float(start[0]) + 5.0 * k, y_m=float(start[1]),
                              speed_through_water_mps=0.3, pitch_rad=0.4, net_buoyancy_ml=200.0, battery_fraction=1.0)
            m.header.stamp.sec = 10 * k
            return m

        def wait(pred, timeout_s, what):
            end = time.monotonic() + timeout_s
            while time.monotonic() < end and not pred():
                executor.spin_once(timeout_sec=0.1)
                if proc.poll() is not None:
                    break
            assert pred(), f"{what} (controller exit {proc.poll()}):\n{(tmp_path / 'controller.log').read_text()}"

        wait(lambda: fix_pub.get_subscription_count() > 0 and inbox_pub.get_subscription_count() > 0, 60,
             "the controller did not subscribe")
        fix_pub.publish(fix(0))
        wait(lambda: 0 in commands, 30, "no command for step 0")
        forged = PredictedTrajectory(glider_id=1, step_index=0, incarnation=1, leader_id=1, is_leader=True, dt_s=10.0)
        forged.x_m = array.array("d", [math.nan] * 21)
        forged.y_m = array.array("d", [0.0] * 21)
        inbox_pub.publish(InboxBatch(step_index=0, destination_id=2, trajectories=[forged]))
        time.sleep(0.3)
        fix_pub.publish(fix(1))
        wait(lambda: 1 in commands, 30, "no command for step 1 after the forged inbox")
        cmd = commands[1]
        for field in ("pitch_cmd_rad", "buoyancy_cmd_ml", "heading_cmd_rad", "crab_angle_rad", "rui"):
            assert math.isfinite(getattr(cmd, field)), (field, getattr(cmd, field))
        assert proc.poll() is None, "the controller died"
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=10)
        log.close()
    text = (tmp_path / "controller.log").read_text()
    assert "Traceback" not in text, text
    assert "refused" in text and "must be finite" in text, "the rejection is not in the controller's log"
