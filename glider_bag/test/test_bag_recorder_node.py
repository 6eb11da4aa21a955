"""recorder_node over real DDS: QoS matching, log time = /clock, counts, signals, a hard kill.

Uses DDS: run with a private domain (bringup_scripts/test.sh does; by hand
ROS_DOMAIN_ID=77 python -P -m pytest ...).

In process: a publisher node with a reliable + transient-local topic (LeaderAnnouncement, one
sample published before the recorder exists), a best-effort topic (GliderState) and /clock,
and the recorder, in one executor stepped by the test: the sim clock advances, then
messages stamped with it are published, and the test waits until the recorder has them.
As processes: recorder_node started like `ros2 run`, stopped by SIGINT or SIGTERM (exit 0
within 5 s, metadata.yaml written, counts agreeing) or SIGKILL (bag truncated, nothing
older than the flush period lost).
"""

from __future__ import annotations

import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest
import yaml

rclpy = pytest.importorskip("rclpy")
from glider_msgs.msg import GliderState, LeaderAnnouncement  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from glider_bag.reader import bag_info, iter_messages  # noqa: E402
from glider_bag.recorder_node import RecorderNode  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[2]
K = 12
T0_NS = 1_000_000_000
DT_NS = 250_000_000
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=K + 2, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
BEST_EFFORT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50, reliability=ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.VOLATILE)
RELIABLE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE)
METADATA = {"scenario": "default", "seed": 3, "git_revision": "0123abc", "versions": {"glider_mission": "0.1.0"}}


def clock_msg(t_ns: int) -> Clock:
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(t_ns, 1_000_000_000)
    return msg


def stamp(msg, t_ns: int):
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
    return msg


def stamp_ns(decoded) -> int:
    return decoded.header.stamp.sec * 1_000_000_000 + decoded.header.stamp.nanosec


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def spin_until(executor, condition, what: str, timeout_s: float = 20.0, step=None):
    """Turn the executor and every recorder's own wait on its topics (as recorder_node.main does)."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout_s} s waiting for {what}")
        if step:
            step()
        executor.spin_once(timeout_sec=0.02)
        for node in executor.get_nodes():
            if isinstance(node, RecorderNode):
                node.record_ready(0.0)


def test_recorder_in_process(context, tmp_path):
    bag = tmp_path / "bag"
    pub = rclpy.create_node("bag_test_publisher", context=context)
    clock_pub = pub.create_publisher(Clock, "/clock", RELIABLE_QOS)
    leader_pub = pub.create_publisher(LeaderAnnouncement, "/leader", LATCHED_QOS)
    state_pub = pub.create_publisher(GliderState, "/glider_1/state", BEST_EFFORT_QOS)
    # Latched before the recorder exists: it must still be recorded (transient local).
    leader_pub.publish(stamp(LeaderAnnouncement(leader_id=1, step_index=0), T0_NS))

    recorder = RecorderNode(context=context, parameter_overrides=[
        Parameter("output_dir", value=str(bag)), Parameter("topic_discovery_period_s", value=0.1),
        Parameter("metadata_json", value=json.dumps(METADATA))])
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(pub)
    executor.add_node(recorder)
    try:
        now = lambda: recorder.get_clock().now().nanoseconds  # noqa: E731
        spin_until(executor, lambda: now() == T0_NS, "the recorder's clock to reach t0",
                   step=lambda: clock_pub.publish(clock_msg(T0_NS)))
        spin_until(executor, lambda: {"/leader", "/glider_1/state"} <= set(recorder.recorded_topics())
                   and state_pub.get_subscription_count() >= 1
                   and recorder.writer.message_counts().get("/leader") == 1,
                   "the recorder to subscribe and receive the latched sample")
        assert recorder.subscription_qos("/leader").reliability == ReliabilityPolicy.RELIABLE
        assert recorder.subscription_qos("/leader").durability == DurabilityPolicy.TRANSIENT_LOCAL
        assert recorder.subscription_qos("/glider_1/state").reliability == ReliabilityPolicy.BEST_EFFORT
        assert recorder.subscription_qos("/glider_1/state").durability == DurabilityPolicy.VOLATILE
        assert "/rosout" not in recorder.recorded_topics() and "/parameter_events" not in recorder.recorded_topics()

        for k in range(K):
            t = T0_NS + k * DT_NS
            clock_pub.publish(clock_msg(t))
            spin_until(executor, lambda: now() == t, f"clock {t}")
            state_pub.publish(stamp(GliderState(glider_id=1, step_index=k), t))
            if k:
                leader_pub.publish(stamp(LeaderAnnouncement(leader_id=1 + k % 3, step_index=k), t))
            counts = recorder.writer.message_counts
            spin_until(executor, lambda: counts().get("/glider_1/state") == k + 1 and counts().get("/leader") == k + 1,
                       f"message {k}")
        summary = recorder.close_bag()
    finally:
        executor.shutdown()
        recorder.destroy_node()
        pub.destroy_node()

    assert summary.topic_message_counts["/glider_1/state"] == K and summary.topic_message_counts["/leader"] == K
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts["/glider_1/state"] == K and counts["/leader"] == K and counts["/clock"] >= K
    assert set(counts) == {"/clock", "/leader", "/glider_1/state"}
    info = bag_info(bag)
    assert not info.truncated and info.problems == () and info.topic_counts == counts
    offered = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
               for t in meta["topics_with_message_count"]}
    assert [(p["reliability"], p["durability"]) for p in offered["/leader"]] == [("reliable", "transient_local")]
    assert [(p["reliability"], p["durability"]) for p in offered["/glider_1/state"]] == [("best_effort", "volatile")]
    assert info.metadata["glider_mission"] == {"scenario": "default", "seed": "3", "git_revision": "0123abc",
                                               "versions": '{"glider_mission":"0.1.0"}'}
    assert meta["custom_data"]["scenario"] == "default"

    # Log time = publish time = the simulated time the message was stamped with.
    for topic in ("/glider_1/state", "/leader"):
        messages = list(iter_messages(bag, topics=[topic], decode=True))
        assert [m.decoded.step_index for m in messages] == list(range(K))
        assert [m.log_time_ns for m in messages] == [stamp_ns(m.decoded) for m in messages]
        assert [m.log_time_ns for m in messages] == [T0_NS + k * DT_NS for k in range(K)]
        assert all(m.publish_time_ns == m.log_time_ns for m in messages)
    for m in iter_messages(bag, topics=["/clock"], decode=True):
        assert m.log_time_ns <= m.decoded.clock.sec * 1_000_000_000 + m.decoded.clock.nanosec


def test_requested_qos_is_served_by_every_publisher():
    from glider_bag.recorder_node import requested_qos

    latched, best_effort = LATCHED_QOS, BEST_EFFORT_QOS
    volatile_reliable = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                   durability=DurabilityPolicy.VOLATILE)
    cases = [([latched], ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL),
             ([latched, volatile_reliable], ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE),
             ([latched, best_effort], ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE),
             ([best_effort], ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE)]
    for offered, reliability, durability in cases:
        qos = requested_qos(offered, depth=37)
        assert (qos.reliability, qos.durability) == (reliability, durability)
        # One writer: keep-last (bounded memory; an overwritten sample is a gap in its sequence
        # numbers, counted). Several: keep-all, since their numbers cannot be told apart.
        if len(offered) == 1:
            assert (qos.history, qos.depth) == (HistoryPolicy.KEEP_LAST, 37)
        else:
            assert qos.history == HistoryPolicy.KEEP_ALL


def test_overwritten_and_undrained_messages_are_counted_lost(context, tmp_path):
    """Issue 8 item 15 in small: a keep-last reader of depth 20 flooded with 300 messages keeps the
    newest 20 and counts the other 280 (sequence gaps); at close, what is still held after the
    drain's recording time is counted as lost at close; the totals reach the bag."""
    from rclpy.duration import Duration

    from glider_bag.recorder_node import drain

    bag = tmp_path / "bag"
    pub = rclpy.create_node("bag_test_flood", context=context)
    clock_pub = pub.create_publisher(Clock, "/clock", RELIABLE_QOS)
    flood = pub.create_publisher(GliderState, "/glider_1/state", QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    recorder = RecorderNode(context=context, parameter_overrides=[
        Parameter("output_dir", value=str(bag)), Parameter("topic_discovery_period_s", value=0.1),
        Parameter("reader_depth", value=20)])
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(pub)
    executor.add_node(recorder)
    counts = recorder.writer.message_counts
    try:
        spin_until(executor, lambda: recorder.get_clock().now().nanoseconds == T0_NS, "the clock",
                   step=lambda: clock_pub.publish(clock_msg(T0_NS)))
        spin_until(executor, lambda: "/glider_1/state" in recorder.recorded_topics()
                   and flood.get_subscription_count() >= 1, "the recorder to subscribe")
        assert recorder.subscription_qos("/glider_1/state").history == HistoryPolicy.KEEP_LAST
        flood.publish(GliderState(glider_id=1, step_index=0))
        spin_until(executor, lambda: counts().get("/glider_1/state") == 1, "the first message")
        # Nobody spins while 300 arrive: the reader keeps the newest 20.
        for k in range(1, 301):
            flood.publish(GliderState(glider_id=1, step_index=k))
        assert flood.wait_for_all_acked(Duration(seconds=10))
        drain(recorder, limit_s=10.0)
        assert counts()["/glider_1/state"] == 21
        stats = recorder.stats()["topics"]["/glider_1/state"]
        assert (stats["lost_sequence_gaps"], stats["lost"], stats["lost_at_close"]) == (280, 280, 0)
        # A backlog at close with no time left to record it: taken and counted, not dropped unseen.
        for k in range(301, 316):
            flood.publish(GliderState(glider_id=1, step_index=k))
        assert flood.wait_for_all_acked(Duration(seconds=10))
        drain(recorder, limit_s=0.0, count_limit_s=10.0)
        summary = recorder.close_bag()
    finally:
        executor.shutdown()
        recorder.destroy_node()
        pub.destroy_node()
    assert summary.topic_message_counts["/glider_1/state"] == 21
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    stored = json.loads(meta["custom_data"]["recorder_stats"])["topics"]["/glider_1/state"]
    assert (stored["recorded"], stored["lost"], stored["lost_at_close"]) == (21, 295, 15)
    assert stored["recorded"] + stored["lost"] == 316


def _two_writers_and_a_recorder(context, bag, names: tuple[str, str], topic: str, qos: QoSProfile,
                                discovery_period_s: float = 0.1):
    """Two writer nodes (the first with /clock and a publisher on ``topic``), a recorder into
    ``bag``, all in one executor, the clock started at T0_NS."""
    first, second = (rclpy.create_node(n, context=context) for n in names)
    clock_pub = first.create_publisher(Clock, "/clock", RELIABLE_QOS)
    first_pub = first.create_publisher(GliderState, topic, qos)
    recorder = RecorderNode(context=context, parameter_overrides=[
        Parameter("output_dir", value=str(bag)), Parameter("topic_discovery_period_s", value=discovery_period_s)])
    executor = SingleThreadedExecutor(context=context)
    for node in (first, second, recorder):
        executor.add_node(node)
    spin_until(executor, lambda: recorder.get_clock().now().nanoseconds == T0_NS, "clock",
               step=lambda: clock_pub.publish(clock_msg(T0_NS)))
    return first, second, first_pub, recorder, executor


def test_a_best_effort_publisher_joining_a_reliable_topic_is_recorded(context, tmp_path):
    bag = tmp_path / "bag"
    first, second, reliable_pub, recorder, executor = _two_writers_and_a_recorder(
        context, bag, ("bag_test_reliable", "bag_test_best_effort"), "/mixed", RELIABLE_QOS)
    try:
        spin_until(executor, lambda: reliable_pub.get_subscription_count() >= 1, "the reliable subscription")
        assert recorder.subscription_qos("/mixed").reliability == ReliabilityPolicy.RELIABLE
        best_effort_pub = second.create_publisher(GliderState, "/mixed", BEST_EFFORT_QOS)
        spin_until(executor, lambda: recorder.subscription_qos("/mixed").reliability == ReliabilityPolicy.BEST_EFFORT
                   and best_effort_pub.get_subscription_count() >= 1 and reliable_pub.get_subscription_count() == 1,
                   "the recorder to re-subscribe best effort")
        for k in range(6):
            (reliable_pub if k % 2 else best_effort_pub).publish(stamp(GliderState(step_index=k), T0_NS))
            spin_until(executor, lambda: recorder.writer.message_counts()["/mixed"] == k + 1, f"message {k}")
        recorder.close_bag()
    finally:
        executor.shutdown()
        for node in (recorder, first, second):
            node.destroy_node()
    assert [m.decoded.step_index for m in iter_messages(bag, topics=["/mixed"], decode=True)] == list(range(6))


def test_an_incompatible_qos_event_makes_the_recorder_resubscribe_before_its_next_discovery(context, tmp_path):
    """The readers' QoS events are served by the recorder's own wait set (record_ready), not by an
    executor: with discovery an hour away, only the reliable reader's incompatible-QoS event can
    make it see the best-effort publisher that joined and re-subscribe best effort."""
    bag = tmp_path / "bag"
    first, second, reliable_pub, recorder, executor = _two_writers_and_a_recorder(
        context, bag, ("bag_test_event_reliable", "bag_test_event_best_effort"), "/mixed_event", RELIABLE_QOS,
        discovery_period_s=60.0)
    try:
        # Its first discovery after the clock started, by hand: the timer's next one is an hour away.
        spin_until(executor, lambda: reliable_pub.get_subscription_count() >= 1, "the reliable subscription",
                   step=recorder.discover)
        assert recorder.subscription_qos("/mixed_event").reliability == ReliabilityPolicy.RELIABLE
        best_effort_pub = second.create_publisher(GliderState, "/mixed_event", BEST_EFFORT_QOS)
        spin_until(executor, lambda: recorder.subscription_qos("/mixed_event").reliability
                   == ReliabilityPolicy.BEST_EFFORT and best_effort_pub.get_subscription_count() >= 1,
                   "the incompatible-QoS event to make the recorder re-subscribe best effort", timeout_s=30.0)
        best_effort_pub.publish(stamp(GliderState(step_index=3), T0_NS))
        spin_until(executor, lambda: recorder.writer.message_counts().get("/mixed_event") == 1, "the message")
        recorder.close_bag()
    finally:
        executor.shutdown()
        for node in (recorder, first, second):
            node.destroy_node()
    assert [m.decoded.step_index for m in iter_messages(bag, topics=["/mixed_event"], decode=True)] == [3]


def test_qos_events_are_served_while_every_wait_has_data(context, tmp_path):
    """The readers' QoS events are polled apart from the data (EVENT_POLL_WAITS): on a busy bag,
    where no wait ever times out, an incompatible-QoS event must still be served within that many
    waits, and nothing else (discovery a minute away) could make the recorder re-subscribe."""
    from glider_bag.recorder_node import EVENT_POLL_WAITS

    bag = tmp_path / "bag"
    first, second, reliable_pub, recorder, executor = _two_writers_and_a_recorder(
        context, bag, ("bag_test_busy_reliable", "bag_test_busy_best_effort"), "/busy_event", RELIABLE_QOS,
        discovery_period_s=60.0)
    data_pub = first.create_publisher(GliderState, "/busy_data", RELIABLE_QOS)
    try:
        spin_until(executor, lambda: reliable_pub.get_subscription_count() >= 1
                   and data_pub.get_subscription_count() >= 1, "the recorder's subscriptions", step=recorder.discover)
        second.create_publisher(GliderState, "/busy_event", BEST_EFFORT_QOS)  # the node keeps it
        deadline = time.monotonic() + 30.0
        waits = 0
        while recorder.subscription_qos("/busy_event").reliability != ReliabilityPolicy.BEST_EFFORT:
            assert time.monotonic() < deadline, f"not re-subscribed after {waits} busy waits"
            data_pub.publish(stamp(GliderState(step_index=waits), T0_NS))
            # Data at every wait: a wait that timed out would poll the events and prove nothing.
            assert recorder.record_ready(5.0) >= 1
            waits += 1
        # Matching of the new publisher takes DDS some waits; after it, at most one poll period.
        assert waits <= 10 * EVENT_POLL_WAITS
        recorder.close_bag()
    finally:
        executor.shutdown()
        for node in (recorder, first, second):
            node.destroy_node()


def test_discovery_reads_the_publishers_of_a_topic_only_when_their_number_changed(context, tmp_path):
    """discover() runs twice a second: the publishers' details (QoS, endpoints) of a recorded topic
    are asked for only when their count changed, and a second publisher is still noticed."""
    bag = tmp_path / "bag"
    first, second, first_pub, recorder, executor = _two_writers_and_a_recorder(
        context, bag, ("bag_test_count_a", "bag_test_count_b"), "/counted", RELIABLE_QOS, discovery_period_s=60.0)
    asked: list[str] = []
    details = recorder.get_publishers_info_by_topic
    recorder.get_publishers_info_by_topic = lambda name, *a, **k: (asked.append(name), details(name, *a, **k))[1]
    try:
        spin_until(executor, lambda: first_pub.get_subscription_count() >= 1, "the recorder's subscription",
                   step=recorder.discover)
        assert recorder.subscription_qos("/counted").history == HistoryPolicy.KEEP_LAST
        asked.clear()
        for _ in range(5):
            recorder.discover()
        assert "/counted" not in asked
        second_pub = second.create_publisher(GliderState, "/counted", RELIABLE_QOS)
        spin_until(executor, lambda: recorder.subscription_qos("/counted").history == HistoryPolicy.KEEP_ALL
                   and second_pub.get_subscription_count() >= 1, "a keep-all re-subscription for two publishers",
                   step=recorder.discover)
        assert "/counted" in asked
        recorder.close_bag()
    finally:
        executor.shutdown()
        for node in (recorder, first, second):
            node.destroy_node()


def test_existing_output_dir_is_refused(context, tmp_path):
    from glider_bag.writer import BagExistsError

    (tmp_path / "bag").mkdir()
    with pytest.raises(BagExistsError):
        RecorderNode(context=context, parameter_overrides=[Parameter("output_dir", value=str(tmp_path / "bag"))])


# -- as a process ------------------------------------------------------------------------

def start_recorder(bag: pathlib.Path, tmp_path: pathlib.Path, *extra: str, executor: str = "") -> subprocess.Popen:
    params = tmp_path / "recorder.yaml"
    params.write_text(yaml.safe_dump({"/**/recorder": {"ros__parameters": {
        "output_dir": str(bag), "topic_discovery_period_s": 0.1, "metadata_json": json.dumps(METADATA)}}}))
    return subprocess.Popen([sys.executable, "-P", "-m", "glider_bag.recorder_node", "--ros-args",
                             "--params-file", str(params), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, GLIDER_EXECUTOR=executor))


MAX_TICKS = 20000  # /clock history depth: every tick published reaches the recorder (transient local)


def publish_to_recorder(context, proc: subprocess.Popen, count: int, linger_s: float) -> dict[str, int]:
    """A mission's traffic, counted here as it is sent: /clock (reliable, transient local, history deep
    enough for every tick, so that every tick sent reaches the recorder however late it subscribes),
    a latched /leader/announcement (one sample before the recorder listens, then every 100 steps) and,
    once the recorder listens, ``count`` reliable GliderState messages in a burst. Returns when the
    recorder's readers have acknowledged everything, plus linger_s; returns what was sent per topic."""
    node = rclpy.create_node("bag_test_process_publisher", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    sent = {"/clock": 0, "/leader/announcement": 0, "/glider_2/state": 0}
    try:
        clock_pub = node.create_publisher(Clock, "/clock", QoSProfile(
            depth=MAX_TICKS, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        leader_pub = node.create_publisher(LeaderAnnouncement, "/leader/announcement", QoSProfile(
            depth=count // 100 + 10, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        # Deep enough that the writer keeps every sample until the recorder acknowledges it.
        state_pub = node.create_publisher(GliderState, "/glider_2/state", QoSProfile(
            depth=count + 10, reliability=ReliabilityPolicy.RELIABLE))

        def publish(pub, topic, msg):
            pub.publish(msg)
            sent[topic] += 1

        publish(leader_pub, "/leader/announcement", stamp(LeaderAnnouncement(leader_id=1, step_index=0), T0_NS))
        last_tick = [0.0]

        def tick():
            if proc.poll() is not None:
                pytest.fail(f"recorder exited {proc.returncode}: {proc.communicate()}")
            if time.monotonic() - last_tick[0] > 0.05:
                publish(clock_pub, "/clock", clock_msg(T0_NS))
                last_tick[0] = time.monotonic()
        spin_until(executor, lambda: state_pub.get_subscription_count() >= 1
                   and leader_pub.get_subscription_count() >= 1, "the recorder to subscribe", timeout_s=30, step=tick)
        for k in range(count):
            t = T0_NS + k * DT_NS
            publish(clock_pub, "/clock", clock_msg(t))
            publish(state_pub, "/glider_2/state", stamp(GliderState(glider_id=2, step_index=k), t))
            if k and k % 100 == 0:
                publish(leader_pub, "/leader/announcement", stamp(LeaderAnnouncement(leader_id=2, step_index=k), t))
        assert sent["/clock"] <= MAX_TICKS
        for pub in (clock_pub, leader_pub, state_pub):
            assert pub.wait_for_all_acked(rclpy.duration.Duration(seconds=10))
        end = time.monotonic() + linger_s
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.shutdown()
        node.destroy_node()
    return sent


def mcap_statistics_counts(bag: pathlib.Path) -> dict[str, int]:
    """Per-topic message counts of the MCAP file's own statistics record (the mcap library's reader)."""
    from mcap.reader import make_reader

    (path,) = bag.glob("*.mcap")
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    return {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}


@pytest.mark.parametrize("executor", ["events", "single"])
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_closes_the_bag_and_exits_0(context, tmp_path, sig, executor):
    """On either executor (its own wait set takes the data; the executor serves discovery, timers
    and the QoS events): every message sent is in the bag, closed within 5 s of the signal."""
    bag = tmp_path / "bag"
    proc = start_recorder(bag, tmp_path, executor=executor)
    burst = 1000
    try:
        # Acknowledged by the recorder's reader but mostly not yet taken by its executor when the
        # signal comes: the recorder takes them (keep-all history, drained) before closing.
        sent = publish_to_recorder(context, proc, burst, linger_s=0.0)
        start = time.monotonic()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=10)
        elapsed = time.monotonic() - start
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    print(f"{sig.name}: exit {elapsed:.3f} s after the signal")
    assert elapsed < 5.0
    assert "Traceback" not in err
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    # Three-way: metadata.yaml == the MCAP statistics == what this test's publishers sent.
    assert counts == mcap_statistics_counts(bag) == sent, (counts, sent)
    assert meta["message_count"] == sum(sent.values()) and sent["/glider_2/state"] == burst
    print(f"{sig.name}: sent and recorded {sent}")
    info = bag_info(bag)
    assert not info.truncated and info.problems == () and info.topic_counts == counts
    assert info.metadata["glider_mission"]["seed"] == "3"
    steps = [m.decoded.step_index for m in iter_messages(bag, topics=["/glider_2/state"], decode=True)]
    assert sorted(steps) == list(range(burst))


def test_sigkill_leaves_a_truncated_bag_with_the_flushed_chunks(context, tmp_path):
    bag = tmp_path / "bag"
    proc = start_recorder(bag, tmp_path, "-p", "flush_period_s:=0.2")
    try:
        sent = publish_to_recorder(context, proc, K, linger_s=1.0)  # > flush_period_s: the open chunk is on disk
    finally:
        proc.kill()
        proc.communicate()
    info = bag_info(bag)
    assert info.truncated and not info.has_metadata_yaml
    assert info.topic_counts == sent
    result = subprocess.run(["bash", str(REPO / "bringup_scripts" / "bag.sh"), "info", str(bag)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 3 and "truncated, run bag.sh repair" in result.stderr
    # bag.sh repair: every message of every complete chunk (here: all, idle for > flush_period_s), a
    # complete indexed MCAP the default reader opens, metadata.yaml == its statistics == what was sent.
    result = subprocess.run(["bash", str(REPO / "bringup_scripts" / "bag.sh"), "repair", str(bag)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and "nothing was lost" in result.stdout, result.stdout + result.stderr
    fixed = tmp_path / "bag.repaired"
    meta = yaml.safe_load((fixed / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts == mcap_statistics_counts(fixed) == sent
    assert meta["custom_data"]["scenario"] == "default" and bag_info(fixed).metadata["glider_mission"]["seed"] == "3"
    steps = [m.decoded.step_index for m in iter_messages(fixed, topics=["/glider_2/state"], decode=True)]
    assert steps == list(range(K))


def test_bad_executor_exits_2_before_the_bag_exists(tmp_path):
    result = subprocess.run([sys.executable, "-P", "-m", "glider_bag.recorder_node", "--ros-args", "-p",
                             f"output_dir:={tmp_path / 'bag'}"], capture_output=True, text=True, timeout=60,
                            env=dict(os.environ, GLIDER_EXECUTOR="multi"))
    assert result.returncode == 2 and "GLIDER_EXECUTOR='multi'" in result.stderr, result.stderr
    assert "Traceback" not in result.stderr and not (tmp_path / "bag").exists()


@pytest.mark.parametrize("args, needle", [
    ((), "output_dir is not set"),
    (("-p", "output_dir:={bag}", "-p", "topic_discovery_period_s:=100.0"), "topic_discovery_period_s"),
    (("-p", "output_dir:={bag}", "-p", "compression:=gzip"), "allowed zstd, lz4, none"),
    (("-p", "output_dir:={bag}", "-p", "metadata_json:=[1]"), "metadata_json"),
    (("-p", "output_dir:={existing}"), "exists already"),
])
def test_bad_parameters_exit_2(tmp_path, args, needle):
    (tmp_path / "existing").mkdir()
    args = [a.format(bag=tmp_path / "bag", existing=tmp_path / "existing") for a in args]
    result = subprocess.run([sys.executable, "-P", "-m", "glider_bag.recorder_node", "--ros-args", *args],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and needle in result.stderr, result.stderr
    assert "Traceback" not in result.stderr and not (tmp_path / "bag").exists()


def test_a_second_latched_publisher_does_not_record_the_first_ones_history_twice(context, tmp_path):
    """A restarted node's writer joins while its dead predecessor's is still listed: the recorder
    re-subscribes keep-all, and the new reader receives the transient-local history the old one
    had already delivered. Seen in the leader-restart fault test (an announcement recorded twice,
    docs/reliability.md item 7); each sample must be in the bag once, the rest counted."""
    bag = tmp_path / "bag"
    first, second, first_pub, recorder, executor = _two_writers_and_a_recorder(
        context, bag, ("bag_test_first_writer", "bag_test_second_writer"), "/latched", LATCHED_QOS)
    counts = recorder.writer.message_counts
    try:
        for k in range(K):
            first_pub.publish(stamp(GliderState(glider_id=1, step_index=k), T0_NS))
        spin_until(executor, lambda: counts().get("/latched") == K, f"the first writer's {K} messages")
        assert recorder.subscription_qos("/latched").history == HistoryPolicy.KEEP_LAST
        second_pub = second.create_publisher(GliderState, "/latched", LATCHED_QOS)
        spin_until(executor, lambda: recorder.subscription_qos("/latched").history == HistoryPolicy.KEEP_ALL
                   and first_pub.get_subscription_count() == 1 and second_pub.get_subscription_count() == 1,
                   "the recorder to re-subscribe keep-all")
        # The new reader has the first writer's history again; give it time to arrive.
        spin_until(executor, lambda: recorder.stats()["topics"]["/latched"]["duplicates_dropped"] == K,
                   f"the {K} replayed samples")
        second_pub.publish(stamp(GliderState(glider_id=2, step_index=K), T0_NS))
        first_pub.publish(stamp(GliderState(glider_id=1, step_index=K + 1), T0_NS))
        spin_until(executor, lambda: counts()["/latched"] == K + 2, "one more message of each writer")
        for _ in range(20):  # nothing else arrives
            executor.spin_once(timeout_sec=0.02)
        stats = recorder.stats()["topics"]["/latched"]
        recorder.close_bag()
    finally:
        executor.shutdown()
        for node in (recorder, first, second):
            node.destroy_node()
    assert (stats["recorded"], stats["duplicates_dropped"], stats["lost"]) == (K + 2, K, 0)
    steps = [m.decoded.step_index for m in iter_messages(bag, topics=["/latched"], decode=True)]
    assert steps == list(range(K + 2))


def test_many_resubscriptions_on_the_events_executor_do_not_crash(tmp_path):
    """A second writer on 30 topics at once (as when a restarted node's writers join) makes the
    recorder replace 30 readers inside its discovery callback, on the EventsExecutor as
    recorder_node.main runs it. No executor holds a reader or its QoS event handlers (they are
    in the recorder's own wait set), so a replaced one is destroyed at once; while the handlers
    were on the node, the recorder died of SIGSEGV in the EventsExecutor's next turn (seen in
    tests/test_system_controller_restart.py, even with the destruction a turn later)."""
    script = pathlib.Path(__file__).with_name("resubscribe_stress.py")
    result = subprocess.run([sys.executable, str(script), str(tmp_path / "bag"), "30", "4"], capture_output=True,
                            text=True, timeout=180)
    assert result.returncode == 0, result.stdout + result.stderr
    assert result.stderr.count("re-subscribing") == 30, result.stderr
    assert result.stdout.startswith("ok ")
    counts = bag_info(tmp_path / "bag").topic_counts
    assert all(counts[f"/stress/t{i}"] > 0 for i in range(30))
