"""Issue 8 item 11: clock faults on /clock during a replay (backward reset, forward jump, stall).

Bags are written with the core BagWriter: /clock (the bag's own, as run_mission.sh bags hold it)
and /glider_1/state, one of each per second of log time (log times increase, as a wall-clock
recorder such as `ros2 bag record` writes them), with the /clock values

- backward: 100 .. 119 s, then reset to 100 .. 109 s;
- forward: 100 .. 109 s, then 10100 .. 10109 s;
- stall: 100 .. 109 s, no /clock for 30 s of log time (the state goes on), then 140 .. 149 s;
- gap: as forward, but the log times jump by 10 000 s too (our recorder's log time is /clock).

replay.sh replays them (--rate 10) in a domain of the test's own while a use_sim_time node in the
test process listens: a jump handler (rclpy Clock.create_jump_callback with a JumpThreshold) records
every jump, a 1 s (simulated) timer records when it fires. Checked: replay.sh exits 0 within its
expected time (a stall or a jump never hangs it), warns with the bag time and counts the jumps in
its pass summary; the subscriber sees the backward jump (negative delta) and its timer keeps firing
after it (rcl resets a timer whose clock went back more than a period, instead of waiting for the
old time to come again); a forward jump of 10 000 s fires the timer at most twice, not 10 000
times; during the stall the timer does not fire and it resumes after. The gap bag is replayed with
--skip-empty (announced, seconds not hours); without it replay.sh announces the long wait and
SIGTERM still stops it at once.
"""

from __future__ import annotations

import os
import pathlib
import signal
import subprocess
import threading
import time

import pytest
import rclpy
from glider_msgs.msg import GliderState
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from glider_bag.schema import message_definition
from glider_bag.writer import BagWriter, offered_qos_profiles_yaml, qos_profile_dict

REPO = pathlib.Path(__file__).resolve().parents[1]
REPLAY_SH = REPO / "bringup_scripts" / "replay.sh"
RATE = 10.0
DELAY_S = 2.0
S = 1_000_000_000
LATCHED = offered_qos_profiles_yaml([qos_profile_dict(reliability="reliable", durability="transient_local")])
CLOCK_QOS = offered_qos_profiles_yaml([qos_profile_dict(reliability="reliable", durability="volatile")])


def write_clock_bag(path: pathlib.Path, ticks: list[tuple[float, float | None]]) -> pathlib.Path:
    """ticks: (log time s, /clock value s or None = no /clock at that log time); a state every tick."""
    with BagWriter(path, chunk_size=4096) as w:
        w.add_topic("/clock", "rosgraph_msgs/msg/Clock", message_definition("rosgraph_msgs/msg/Clock"), CLOCK_QOS)
        w.add_topic("/glider_1/state", "glider_msgs/msg/GliderState",
                    message_definition("glider_msgs/msg/GliderState"), LATCHED)
        for k, (log_s, clock_s) in enumerate(ticks):
            t = int(round(log_s * S))
            if clock_s is not None:
                c = Clock()
                c.clock.sec, c.clock.nanosec = divmod(int(round(clock_s * S)), S)
                w.write("/clock", t, t, serialize_message(c))
            w.write("/glider_1/state", t, t, serialize_message(GliderState(glider_id=1, step_index=k, x_m=float(k))))
    return path


BAGS = {
    "backward": [(1000 + i, 100 + i) for i in range(20)] + [(1020 + i, 100 + i) for i in range(10)],
    "forward": [(1000 + i, 100 + i) for i in range(10)] + [(1010 + i, 10100 + i) for i in range(10)],
    "stall": ([(1000 + i, 100 + i) for i in range(10)] + [(1010 + i, None) for i in range(30)]
              + [(1040 + i, 140 + i) for i in range(10)]),
    "gap": [(1000 + i, 100 + i) for i in range(10)] + [(11000 + i, 10100 + i) for i in range(10)],
}


class SimTimeListener:
    """A use_sim_time node in this process: jump handler, 1 s timer, a state subscription."""

    def __init__(self, domain: int):
        from rclpy.clock import JumpThreshold
        from rclpy.duration import Duration
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter

        from glider_ros.ros import qos

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node("clock_listener", context=self.context, parameter_overrides=[
            Parameter("use_sim_time", Parameter.Type.BOOL, True)])
        self.jumps: list[tuple[float, float]] = []  # (delta s, sim time after)
        self.fired: list[float] = []
        self.states = 0
        clock = self.node.get_clock()
        threshold = JumpThreshold(min_forward=Duration(seconds=5), min_backward=Duration(seconds=-0.5),
                                  on_clock_change=True)
        self._handler = clock.create_jump_callback(threshold, post_callback=self._jumped)
        self.node.create_timer(1.0, lambda: self.fired.append(clock.now().nanoseconds / S))
        self.node.create_subscription(GliderState, "/glider_1/state", self._state, qos.TRUTH)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = False
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _jumped(self, jump) -> None:
        self.jumps.append((jump.delta.nanoseconds / S, self.node.get_clock().now().nanoseconds / S))

    def _state(self, msg) -> None:
        self.states += 1

    def _spin(self) -> None:
        while not self._stop and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        self._stop = True
        self.thread.join(timeout=5)
        self._handler.unregister()
        self.executor.shutdown(timeout_sec=1)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def replay(bag: pathlib.Path, env: dict, *args, timeout_s: float = 60.0) -> tuple[subprocess.CompletedProcess, float]:
    start = time.monotonic()
    proc = subprocess.Popen(["bash", str(REPLAY_SH), str(bag), "--rate", str(RATE), "--delay", str(DELAY_S),
                             "--clock-jump", "5", *map(str, args)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env, cwd=REPO, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate(timeout=10)
        pytest.fail(f"replay.sh did not exit within {timeout_s} s\n{out}\n{err}")
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err), time.monotonic() - start


def run_case(name: str, tmp_path: pathlib.Path, env: dict, *args) -> tuple[subprocess.CompletedProcess, float,
                                                                            SimTimeListener]:
    bag = write_clock_bag(tmp_path / name, BAGS[name])
    listener = SimTimeListener(int(env["ROS_DOMAIN_ID"]))
    try:
        result, wall = replay(bag, env, *args)
        time.sleep(0.5)
    finally:
        listener.close()
    print(f"{name}: replay exit {result.returncode} in {wall:.1f} s; jumps {listener.jumps}; timer fired "
          f"{len(listener.fired)} times {listener.fired}; states {listener.states}\n{result.stdout}{result.stderr}")
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    return result, wall, listener


def expected_wall_s(name: str) -> float:
    ticks = BAGS[name]
    return DELAY_S + (ticks[-1][0] - ticks[0][0]) / RATE


@pytest.mark.fault
def test_backward_reset_is_reported_and_timers_keep_firing(tmp_path, own_domain_env):
    result, wall, listener = run_case("backward", tmp_path, own_domain_env)
    assert "/clock jumps back 19.000 s, from 119.000 to 100.000 s (bag time 1020.000 s)" in result.stderr
    assert "1 backward jump(s), 0 forward jump(s), 0 stall(s)" in result.stdout
    assert wall < expected_wall_s("backward") + 15
    back = [j for j in listener.jumps if j[0] < 0]
    assert len(back) == 1 and back[0][0] == pytest.approx(-19.0, abs=0.01), listener.jumps
    # The timer fires again in the new epoch (times <= 109 after having reached 119), not only from 120.
    peak = max(listener.fired)
    after = listener.fired[listener.fired.index(peak) + 1:]
    assert peak >= 115 and after and max(after) < 119.5, listener.fired
    assert len(listener.fired) <= 30 + 2  # never more than one per simulated second replayed


@pytest.mark.fault
def test_forward_jump_is_reported_and_fires_a_timer_at_most_twice(tmp_path, own_domain_env):
    result, wall, listener = run_case("forward", tmp_path, own_domain_env)
    assert "/clock jumps forward 9991.000 s, from 109.000 to 10100.000 s (bag time 1010.000 s)" in result.stderr
    assert "0 backward jump(s), 1 forward jump(s), 0 stall(s)" in result.stdout
    assert wall < expected_wall_s("forward") + 15
    fwd = [j for j in listener.jumps if j[0] > 1000]  # not 0 -> 100 s, the first /clock
    assert len(fwd) == 1 and fwd[0][0] == pytest.approx(9991.0, abs=0.01), listener.jumps
    around = [t for t in listener.fired if 109.5 < t < 10100.5]
    assert len(around) <= 2, listener.fired
    assert len(listener.fired) <= 20 + 2


@pytest.mark.fault
def test_stall_is_reported_timer_pauses_and_replay_exits_on_time(tmp_path, own_domain_env):
    result, wall, listener = run_case("stall", tmp_path, own_domain_env)
    assert "/clock stalled: none for 31.000 s of bag time (1009.000 .. 1040.000 s) while 31 other messages" \
        in result.stderr
    assert "0 backward jump(s), 1 forward jump(s), 1 stall(s)" in result.stdout  # 109 -> 140: +31 s
    assert wall < expected_wall_s("stall") + 15
    assert not [t for t in listener.fired if 110.5 < t < 139.5], listener.fired
    assert [t for t in listener.fired if t >= 140], listener.fired
    assert listener.states >= 45  # the states went on during the stall


@pytest.mark.fault
def test_gap_is_skipped_with_skip_empty_and_a_long_wait_is_announced(tmp_path, own_domain_env):
    result, wall, _ = run_case("gap", tmp_path, own_domain_env, "--skip-empty", "60")
    assert "skipping 9991.000 s of bag time without messages (1009.000 .. 11000.000 s, --skip-empty)" in result.stdout
    assert wall < DELAY_S + 19 / RATE + 15
    # Without --skip-empty: 999 s of wall time to wait, announced; SIGTERM ends it at once, exit 0.
    bag = tmp_path / "gap"
    proc = subprocess.Popen(["bash", str(REPLAY_SH), str(bag), "--rate", str(RATE), "--delay", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=own_domain_env, cwd=REPO,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 30
        seen = ""
        while time.monotonic() < deadline and "waiting" not in seen:
            line = proc.stdout.readline()
            if not line:
                break
            seen += line
        assert "next message at bag time 11000.000 s: waiting" in seen, seen
        t = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10) == 0
        assert time.monotonic() - t < 5
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)


def test_clock_watch_counts_in_process():
    from glider_bag.ros.replay import ClockWatch

    lines = []
    w = ClockWatch(5 * S, warn=lines.append)
    for log_s, clock_s in BAGS["stall"] + [(1050, 120)]:
        if clock_s is None:
            w.other(log_s * S)
        else:
            w.clock(log_s * S, clock_s * S)
            w.other(log_s * S)
    assert w.counts() == {"backward": 1, "forward": 1, "stall": 1}, lines
    w.reset()
    w.clock(2000 * S, 1 * S)  # a new pass (--loop) starting again is not a jump
    assert w.counts()["backward"] == 1
