"""Before a node leaves, its reliable writers get the readers' acknowledgements (bounded).

``glider_ros.ros.lifecycle.wait_for_acknowledgements``: with a live reader it returns True at
once; with a reader whose process is stopped (SIGSTOP: matched, but never acknowledging) it
gives up at its limit and says so.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest
import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from glider_ros.ros.lifecycle import wait_for_acknowledgements

QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.VOLATILE)
TOPIC = "/ack_test/chatter"
READER = f"""
import rclpy, sys
from rclpy.qos import QoSProfile, HistoryPolicy, ReliabilityPolicy, DurabilityPolicy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("ack_test_reader")
node.create_subscription(String, "{TOPIC}", lambda m: None, QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                         reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE))
print("ready", flush=True)
rclpy.spin(node)
"""


@pytest.fixture
def writer():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("ack_test_writer", context=ctx)
    yield node, node.create_publisher(String, TOPIC, QOS)
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)


def _matched(pub, timeout_s: float = 20.0) -> None:
    end = time.monotonic() + timeout_s
    while pub.get_subscription_count() < 1:
        assert time.monotonic() < end, "the reader never matched"
        time.sleep(0.05)


def test_a_live_reader_acknowledges_and_a_stopped_one_holds_the_wait_to_its_limit(writer):
    node, pub = writer
    reader = subprocess.Popen([sys.executable, "-c", READER], stdout=subprocess.PIPE, text=True)
    try:
        assert reader.stdout.readline().strip() == "ready"
        _matched(pub)
        for k in range(20):
            pub.publish(String(data=f"m{k}"))
        t0 = time.monotonic()
        assert wait_for_acknowledgements([node], limit_s=10.0)
        assert time.monotonic() - t0 < 5.0
        reader.send_signal(signal.SIGSTOP)
        time.sleep(0.5)
        for k in range(20):
            pub.publish(String(data=f"late{k}"))
        t0 = time.monotonic()
        assert not wait_for_acknowledgements([node], limit_s=1.5)
        waited = time.monotonic() - t0
        assert 1.3 < waited < 4.0, waited
    finally:
        reader.send_signal(signal.SIGCONT)
        reader.kill()
        reader.wait(timeout=10)
