"""bringup_scripts/topic.sh and replay.sh as a user runs them (separate processes over DDS).

A small bag is written with the core BagWriter (glider_msgs messages serialised by rclpy);
replay.sh republishes it and topic.sh list/info/echo/hz look at what it publishes. Every DDS
test runs in a ROS_DOMAIN_ID of its own (locked from test.sh's pool, bringup_scripts/lib/
ros_domains.py) and kills what it started in a finally.
Also: the echo YAML format, the rate statistics and the QoS choices in process, and
help, bad arguments (exit 2), a missing bag (2) and a truncated bag (3) without DDS.
"""

from __future__ import annotations

import os
import pathlib
import re
import shutil
import signal
import subprocess
import sys
import time

import pytest
import rclpy  # noqa: F401 - a missing ROS install must fail these tests, not skip them
from glider_msgs.msg import GliderState, LockstepSignal
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray, String

from glider_bag.schema import message_definition
from glider_bag.writer import BagWriter, offered_qos_profiles_yaml, qos_profile_dict
from glider_bag.ros.replay import replay_qos, select_topics
from glider_bag.ros.topic_tool import RateMeter, check_field, choose_qos, format_echo, format_hz

REPO = pathlib.Path(__file__).resolve().parents[2]
TOPIC_SH = REPO / "bringup_scripts" / "topic.sh"
REPLAY_SH = REPO / "bringup_scripts" / "replay.sh"
N = 20
T0_S = 100
X0 = 1000.5
LATCHED = offered_qos_profiles_yaml([qos_profile_dict(reliability="reliable", durability="transient_local")])
BEST_EFFORT = offered_qos_profiles_yaml([qos_profile_dict(reliability="best_effort", durability="volatile")])
CLOCK_QOS = offered_qos_profiles_yaml([qos_profile_dict(reliability="reliable", durability="volatile")])


def _state(k: int) -> GliderState:
    msg = GliderState(glider_id=1, step_index=k, x_m=X0 + k, y_m=-2.25 * k, depth_m=5.0, battery_fraction=1.0)
    msg.header.stamp.sec = T0_S + k
    msg.header.frame_id = "mission"
    return msg


def write_bag(path: pathlib.Path, *, with_clock: bool = False) -> pathlib.Path:
    """N steps 1 s of simulated time apart from T0_S: /glider_1/state (latched), /simulation/step
    (latched), /chatter (best effort), and with_clock /clock."""
    with BagWriter(path, chunk_size=2048) as w:
        w.add_topic("/glider_1/state", "glider_msgs/msg/GliderState", message_definition("glider_msgs/msg/GliderState"),
                    LATCHED)
        w.add_topic("/simulation/step", "glider_msgs/msg/LockstepSignal",
                    message_definition("glider_msgs/msg/LockstepSignal"), LATCHED)
        w.add_topic("/chatter", "std_msgs/msg/String", message_definition("std_msgs/msg/String"), BEST_EFFORT)
        if with_clock:
            w.add_topic("/clock", "rosgraph_msgs/msg/Clock", message_definition("rosgraph_msgs/msg/Clock"), CLOCK_QOS)
        for k in range(N):
            t_ns = (T0_S + k) * 1_000_000_000
            if with_clock:
                clock = Clock()
                clock.clock.sec = T0_S + k
                w.write("/clock", t_ns, t_ns, serialize_message(clock))
            w.write("/glider_1/state", t_ns, t_ns, serialize_message(_state(k)))
            w.write("/simulation/step", t_ns, t_ns, serialize_message(LockstepSignal(step_index=k, source=0)))
            w.write("/chatter", t_ns, t_ns, serialize_message(String(data=f"step {k}")))
    return path


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> pathlib.Path:
    return write_bag(tmp_path_factory.mktemp("replay") / "small")


@pytest.fixture(scope="module")
def clock_bag(tmp_path_factory) -> pathlib.Path:
    return write_bag(tmp_path_factory.mktemp("replay") / "with_clock", with_clock=True)


sys.path.insert(0, str(REPO / "bringup_scripts" / "lib"))


@pytest.fixture()
def domain():
    """A ROS_DOMAIN_ID of this test's own, locked from test.sh's pool while it runs."""
    from ros_domains import own_domain

    with own_domain() as d:
        yield d


def env_for(domain: int) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


def run(script: pathlib.Path, *args, domain: int = 89, timeout: float = 90) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", str(script), *map(str, args)], capture_output=True, text=True, timeout=timeout,
                          cwd=REPO, env=env_for(domain))


def run_all(domain: int, commands: dict[str, tuple], timeout: float = 90) -> dict[str, subprocess.CompletedProcess]:
    """topic.sh commands side by side; every one is waited for (or killed) before returning."""
    procs = {key: subprocess.Popen(["bash", str(TOPIC_SH), *map(str, args)], stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True, cwd=REPO,
                                   env=env_for(domain), start_new_session=True)
             for key, args in commands.items()}
    results = {}
    try:
        for key, proc in procs.items():
            out, err = proc.communicate(timeout=timeout)
            results[key] = subprocess.CompletedProcess(proc.args, proc.returncode, out, err)
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=10)
    return results


class Replay:
    """replay.sh as a background process (own process group), output in files; stop() always."""

    def __init__(self, tmp_path: pathlib.Path, domain: int, *args):
        self.out = tmp_path / f"replay_{domain}.out"
        self.err = tmp_path / f"replay_{domain}.err"
        with open(self.out, "w") as out, open(self.err, "w") as err:
            self.proc = subprocess.Popen(["bash", str(REPLAY_SH), *map(str, args)], stdout=out, stderr=err,
                                         stdin=subprocess.DEVNULL, cwd=REPO, env=env_for(domain),
                                         start_new_session=True)

    def stop(self) -> int:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=10)
        return self.proc.returncode

    def output(self) -> str:
        return self.out.read_text() + self.err.read_text()


# -- without DDS ---------------------------------------------------------------------------

def test_help_exits_0():
    for args in (("--help",), ("list", "--help"), ("info", "--help"), ("echo", "--help"), ("hz", "--help")):
        result = run(TOPIC_SH, *args)
        assert result.returncode == 0 and result.stdout.startswith("Usage: topic.sh"), (args, result.stderr)
    result = run(TOPIC_SH, "--help")
    assert all(c in result.stdout for c in ("list", "info", "echo", "hz", "Exit status"))
    result = run(REPLAY_SH, "--help")
    assert result.returncode == 0 and result.stdout.startswith("Usage: replay.sh"), result.stderr
    assert "--rate" in result.stdout and "--loop" in result.stdout and "Exit status" in result.stdout


@pytest.mark.parametrize("args, needle", [
    ((), "COMMAND"),
    (("frobnicate",), "frobnicate"),
    (("--bogus",), "--bogus"),
    (("echo",), "TOPIC"),
    (("echo", "/a", "--bogus"), "--bogus"),
    (("echo", "/a", "--once", "--count", "3"), "--count"),
    (("echo", "/a", "--count", "0"), "--count"),
    (("echo", "/a", "--qos-reliability", "sometimes"), "sometimes"),
    (("echo", "/a", "--timeout", "-1"), "--timeout"),
    (("echo", "/a", "not/a/type/at/all"), "TYPE"),
    (("echo", "bad name!"), "bad name!"),
    (("hz", "/a", "--window", "0"), "--window"),
    (("info",), "TOPIC"),
    (("list", "extra"), "extra"),
])
def test_topic_bad_arguments_exit_2(args, needle):
    result = run(TOPIC_SH, *args)
    assert result.returncode == 2, (result.stdout, result.stderr)
    assert needle in result.stderr and "allowed" in result.stderr and "Traceback" not in result.stderr


@pytest.mark.parametrize("extra, needle", [
    ((), None),
    (("--rate", "-1"), "--rate"),
    (("--rate", "fast"), "--rate"),
    (("--bogus",), "--bogus"),
    (("--topics", "/nope"), "/nope"),
    (("--start", "1e6"), "--start"),
    (("--qos-depth", "0"), "--qos-depth"),
])
def test_replay_bad_arguments_exit_2(bag, extra, needle):
    args = (bag, *extra) if needle else ()
    result = run(REPLAY_SH, *args)
    assert result.returncode == 2, (result.stdout, result.stderr)
    assert (needle or "BAG") in result.stderr and "allowed" in result.stderr and "Traceback" not in result.stderr
    if needle == "/nope":  # names what the bag has
        assert "/glider_1/state" in result.stderr


def test_replay_no_bag_exits_2(tmp_path):
    result = run(REPLAY_SH, tmp_path / "nothing")
    assert result.returncode == 2 and "no such bag directory" in result.stderr and "Traceback" not in result.stderr
    result = run(REPLAY_SH, tmp_path)
    assert result.returncode == 2 and "no .mcap" in result.stderr


def test_replay_truncated_bag_exits_3(bag, tmp_path):
    cut = tmp_path / "cut"
    shutil.copytree(bag, cut)
    (cut / "metadata.yaml").unlink()
    mcap = next(cut.glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    result = run(REPLAY_SH, cut, "--rate", "0")
    assert result.returncode == 3, (result.stdout, result.stderr)
    assert f"{cut}: truncated, run bag.sh repair {cut}" in result.stderr
    assert "Traceback" not in result.stderr


# -- in process: formats and QoS -------------------------------------------------------------

def test_echo_format_is_ros2_topic_echo_yaml():
    text = format_echo(_state(3))
    assert text.startswith("header:\n  stamp:\n    sec: 103\n    nanosec: 0\n  frame_id: mission\nglider_id: 1\n"
                           "step_index: 3\nx_m: 1003.5\ny_m: -6.75\ndepth_m: 5.0\n")
    assert "in_silent_zone: false\ncurrent_mps:\n  x: 0.0\n  y: 0.0\n  z: 0.0\n---\n" in text and text.endswith("---\n")
    assert format_echo(_state(3), field=["x_m"]) == "1003.5\n---\n"
    assert format_echo(_state(3), field=["header", "stamp"]) == "sec: 103\nnanosec: 0\n---\n"
    assert format_echo(String(data="abcdef"), truncate_length=2) == "data: ab...\n---\n"
    arr = Float64MultiArray(data=[1.0, 2.0, 3.0])
    assert "data:\n- 1.0\n- 2.0\n- '...'\n---\n" in format_echo(arr, truncate_length=2)
    assert "data: '<sequence type: double, length: 3>'" in format_echo(arr, no_arr=True)
    # --flow-style: sequences in flow style, mappings still block (rosidl_runtime_py's representer)
    assert "data: [1.0, 2.0, 3.0]\n" in format_echo(arr, flow_style=True)
    assert check_field(GliderState, ["header", "stamp", "sec"]) == ""
    assert "no field 'nope'" in check_field(GliderState, ["nope"]) and "x_m" in check_field(GliderState, ["nope"])
    assert "not a message" in check_field(GliderState, ["x_m", "y"])


def test_rate_meter_as_ros2_topic_hz():
    meter = RateMeter(window=100)
    assert meter.stats() is None
    for k in range(11):
        meter.add(1_000_000_000 + k * 100_000_000)  # 10 Hz
    rate, low, high, std, n = meter.stats()
    assert (round(rate, 6), round(low, 6), round(high, 6), round(std, 9), n) == (10.0, 0.1, 0.1, 0.0, 10)
    assert format_hz(meter.stats()) == "average rate: 10.000\n\tmin: 0.100s max: 0.100s std dev: 0.00000s window: 10"
    meter.add(500_000_000)  # the clock went back (a looping replay): start again
    assert meter.stats() is None and meter.resets == 1
    small = RateMeter(window=3)
    for k in range(10):
        small.add(1 + k * (k + 1) * 1000)
    assert small.stats()[4] == 3


def test_echo_and_replay_qos_choices():
    reliable = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    best = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)
    q = choose_qos([reliable], depth=5)
    assert (q.reliability, q.durability, q.depth) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL, 5)
    q = choose_qos([reliable, best], depth=5)
    assert (q.reliability, q.durability) == (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE)
    q = choose_qos([reliable], depth=5, reliability="best_effort", durability="volatile")
    assert (q.reliability, q.durability) == (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE)

    latched = qos_profile_dict(reliability="reliable", durability="transient_local")
    weak = qos_profile_dict(reliability="best_effort", durability="volatile")
    q = replay_qos([latched], depth=100)
    assert (q.reliability, q.durability, q.depth) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL, 100)
    q = replay_qos([weak])
    assert (q.reliability, q.durability) == (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE)
    q = replay_qos([weak, latched])  # the strongest offer serves both kinds of subscriber
    assert (q.reliability, q.durability) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)
    q = replay_qos([qos_profile_dict(reliability="reliable", durability="volatile",
                                     lifespan={"sec": 2, "nsec": 500})])
    assert q.lifespan.nanoseconds == 2_000_000_500 and q.deadline.nanoseconds == 0  # infinite stays the default


def test_replay_topic_selection(bag, clock_bag):
    from glider_bag.reader import bag_info

    info = bag_info(bag)
    assert select_topics(info, ["glider_1/state"], False) == ({"/glider_1/state": "glider_msgs/msg/GliderState"}, [])
    assert select_topics(info, ["/x"], False)[1] == ["/x"]
    with_clock = bag_info(clock_bag)
    chosen, _ = select_topics(with_clock, ["/chatter"], False)
    assert set(chosen) == {"/chatter", "/clock"}  # the bag's /clock always goes along ...
    assert set(select_topics(with_clock, ["/chatter"], True)[0]) == {"/chatter"}  # ... unless --no-clock


# -- over DDS, as processes ----------------------------------------------------------------


def _hz_widest(text: str) -> tuple[float, int]:
    """(rate, window) of the hz report whose window held the most intervals (the last such one).

    The looping replay's clock jumps back at every pass and hz restarts its window, as ros2 topic
    hz does; under load a report may also come from a window of one interval that two messages
    share one /clock tick (interval 0, "average rate: 0.000"). The widest window is the steadiest
    figure the output has."""
    pairs = re.findall(r"^average rate: ([0-9.]+)\n\tmin: .* window: (\d+)$", text, re.M)
    if not pairs:
        return float("nan"), 0
    rate, window = max(reversed(pairs), key=lambda p: int(p[1]))
    return float(rate), int(window)


def test_replay_makes_topic_echo_show_the_recorded_messages(bag, tmp_path, domain):
    replay = Replay(tmp_path, domain, bag, "--rate", "20", "--loop", "--delay", "0.5")
    try:
        # Independent looks at the replay, run side by side as several users would.
        r = run_all(domain, {
            "echo": ("echo", "/glider_1/state", "--once", "--timeout", "30"),
            "field": ("echo", "/glider_1/state", "--field", "x_m", "--count", "5", "--timeout", "30"),
            "chatter": ("echo", "/chatter", "--once", "--timeout", "30"),
            "clock": ("echo", "/clock", "--field", "clock.sec", "--once", "--timeout", "30"),
            "list": ("list", "-t"),
            "info": ("info", "/glider_1/state"),
            "info_v": ("info", "/glider_1/state", "-v"),
            "info_chatter": ("info", "/chatter", "-v"),
            "unknown": ("info", "/not_there", "--spin-time", "1"),
        })
        # echo: a recorded message, field by field as ros2 topic echo prints it.
        assert r["echo"].returncode == 0, r["echo"].stderr + replay.output()
        out = r["echo"].stdout
        assert out.endswith("---\n") and out.count("---\n") == 1
        k = int(re.search(r"^step_index: (\d+)$", out, re.M).group(1))
        assert 0 <= k < N
        assert f"x_m: {X0 + k}\n" in out and f"    sec: {T0_S + k}\n" in out and "frame_id: mission" in out
        assert "glider_id: 1\n" in out

        assert r["field"].returncode == 0, r["field"].stderr
        values = [float(v) for v in r["field"].stdout.split("---\n") if v.strip()]
        assert len(values) == 5 and all(v in {X0 + i for i in range(N)} for v in values), values

        assert r["chatter"].returncode == 0 and re.fullmatch(r"data: step \d+\n---\n", r["chatter"].stdout), r["chatter"]

        # The clock made from the log times.
        assert r["clock"].returncode == 0, r["clock"].stderr
        assert T0_S <= int(r["clock"].stdout.split("\n")[0]) < T0_S + N

        # list -t: the replayed topics with their types.
        assert r["list"].returncode == 0, r["list"].stderr
        for line in ("/glider_1/state [glider_msgs/msg/GliderState]",
                     "/simulation/step [glider_msgs/msg/LockstepSignal]", "/chatter [std_msgs/msg/String]",
                     "/clock [rosgraph_msgs/msg/Clock]"):
            assert line in r["list"].stdout.splitlines(), r["list"].stdout

        # info (-v): counts and the recorded QoS.
        assert r["info"].returncode == 0, r["info"].stderr
        assert r["info"].stdout.startswith("Type: glider_msgs/msg/GliderState\nPublisher count: 1\n"
                                           "Subscription count: "), r["info"].stdout
        out = r["info_v"].stdout
        assert out.startswith("Type: glider_msgs/msg/GliderState\n\nPublisher count: 1\n\n"), out
        assert "Node name: replay\n" in out and "Endpoint type: PUBLISHER" in out
        assert "  Reliability: RELIABLE\n" in out and "  Durability: TRANSIENT_LOCAL\n" in out
        out = r["info_chatter"].stdout
        assert "  Reliability: BEST_EFFORT\n" in out and "  Durability: VOLATILE\n" in out
        assert r["unknown"].returncode == 1 and "Unknown topic '/not_there'" in r["unknown"].stderr

        assert replay.proc.poll() is None, replay.output()
    finally:
        code = replay.stop()
    assert code == 0, replay.output()
    assert "stopped" in replay.output() and "Traceback" not in replay.output()


def test_topic_hz_measures_the_replay_rate_in_wall_and_simulated_time(bag, tmp_path, domain):
    # 1 s of simulated time between messages at 4x = 4 Hz of wall time, 1 Hz in simulated time.
    # A pass of the bag takes about 5 s of wall time, several of hz's 1 s reports: at 20x a pass
    # took as long as the report period, so under load every report could fall just after the
    # clock jumped back (hz restarts its window then) and hold only a sample or two.
    replay = Replay(tmp_path, domain, bag, "--rate", "4", "--loop", "--delay", "0.5")
    try:
        r = run_all(domain, {"wall": ("hz", "/glider_1/state", "--timeout", "10"),
                             "sim": ("hz", "/glider_1/state", "--use-sim-time", "--timeout", "10")})
        assert r["wall"].returncode == 0, r["wall"].stderr
        assert re.search(r"\tmin: [0-9.]+s max: [0-9.]+s std dev: [0-9.]+s window: \d+", r["wall"].stdout)
        rate, window = _hz_widest(r["wall"].stdout)
        assert window >= 5 and 2.5 < rate < 6, r["wall"].stdout
        assert r["sim"].returncode == 0, r["sim"].stderr
        rate, window = _hz_widest(r["sim"].stdout)
        assert window >= 5 and 0.7 < rate < 1.4, r["sim"].stdout
        assert replay.proc.poll() is None, replay.output()
    finally:
        code = replay.stop()
    assert code == 0, replay.output()


def test_echo_started_first_sees_every_message_in_order(bag, tmp_path, domain):
    echo_out = tmp_path / "echo.out"
    with open(echo_out, "w") as out:
        echo = subprocess.Popen(["bash", str(TOPIC_SH), "echo", "/simulation/step", "--field", "step_index",
                                 "--count", str(N), "--timeout", "120", "--qos-depth", "100"],
                                stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, cwd=REPO,
                                env=env_for(domain), start_new_session=True)
    replay = None
    try:
        time.sleep(1.0)
        # No --loop: the replay ends by itself, and its publishers (with their transient-local
        # history) go with it, so the echo must have subscribed before: a long --delay (under
        # load the echo's start-up and discovery took more than the 2.5 s first allowed).
        replay = Replay(tmp_path, domain, bag, "--rate", "10", "--delay", "8")
        assert replay.proc.wait(timeout=90) == 0, replay.output()
        assert echo.wait(timeout=90) == 0, echo_out.read_text()
    finally:
        for proc in (echo, replay.proc if replay else None):
            if proc is not None and proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=10)
    steps = [line for line in echo_out.read_text().splitlines() if line and line != "---"
             and not line.startswith("topic.sh")]
    assert steps == [str(k) for k in range(N)]
    assert f"pass 1: {3 * N} messages" in replay.output()  # state, step, chatter; no /clock in the bag


def test_recorded_clock_is_replayed_and_no_second_one(clock_bag, tmp_path, domain):
    replay = Replay(tmp_path, domain, clock_bag, "--rate", "20", "--loop", "--delay", "0.5", "--topics", "/chatter")
    try:
        result = run(TOPIC_SH, "echo", "/clock", "--field", "clock.sec", "--once", "--timeout", "30", domain=domain)
        assert result.returncode == 0, result.stderr + replay.output()
        assert T0_S <= int(result.stdout.split("\n")[0]) < T0_S + N
        result = run(TOPIC_SH, "info", "/clock", "-v", domain=domain)
        assert "\nPublisher count: 1\n" in result.stdout, result.stdout
        assert "  Reliability: RELIABLE\n" in result.stdout and "  Durability: VOLATILE\n" in result.stdout
        result = run(TOPIC_SH, "list", domain=domain)
        assert "/glider_1/state" not in result.stdout.split() and "/chatter" in result.stdout.split()
    finally:
        code = replay.stop()
    assert code == 0 and "clock: the bag's /clock" in replay.output(), replay.output()


def test_echo_and_hz_without_publisher_exit_1(domain):
    result = run(TOPIC_SH, "echo", "/nobody/here", "--once", "--timeout", "2", domain=domain)
    assert result.returncode == 1 and "no publisher on /nobody/here within 2 s" in result.stderr
    result = run(TOPIC_SH, "hz", "/nobody/here", "--timeout", "2", domain=domain)
    assert result.returncode == 1 and "no publisher on /nobody/here" in result.stderr
