"""Best-effort probe of a link's datagram loss (issue 8, item 9): run as a script in two network
namespaces, ``receive`` and ``send``.

The sender publishes COUNT LockstepSignal messages (step_index 0 .. COUNT-1) best effort, volatile,
at RATE per second (default 200: slow enough that a busy receiver does not drop datagrams itself);
the receiver counts the distinct step indexes and prints one JSON line: received, distinct,
duplicates. Best effort: nothing is repaired, so 1 - distinct/COUNT is the link's loss as a DDS
sample sees it (one small message is one datagram).

Discovery is slow and not symmetric on a lossy link (either side may match the other seconds
first, and best-effort samples sent before both have matched are lost, not to the link), so the
two talk over a reliable latched control topic: the receiver says "ready" once it has matched the
sender's writer, the sender starts once it has "ready" and has matched the reader itself, and
says "done" (reliable, acknowledged) after the last sample; the receiver stops on "done".
"""

from __future__ import annotations

import argparse
import json
import sys
import time

TOPIC = "/loss_probe"
CONTROL_TOPIC = "/loss_probe/control"
READY, DONE = 1, 2  # LockstepSignal.source values on CONTROL_TOPIC


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("mode", choices=("send", "receive"))
    parser.add_argument("--count", type=int, default=1000)
    parser.add_argument("--rate", type=float, default=200.0)
    parser.add_argument("--match-timeout-s", type=float, default=120.0)
    a = parser.parse_args(argv)

    import rclpy
    from glider_msgs.msg import LockstepSignal
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    data_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=a.count, reliability=ReliabilityPolicy.BEST_EFFORT,
                          durability=DurabilityPolicy.VOLATILE)
    control_qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=2, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
    rclpy.init()
    node = rclpy.create_node(f"loss_probe_{a.mode}", start_parameter_services=False)
    control: list[int] = []
    node.create_subscription(LockstepSignal, CONTROL_TOPIC, lambda m: control.append(int(m.source)), control_qos)
    control_pub = node.create_publisher(LockstepSignal, CONTROL_TOPIC, control_qos)

    def spin_until(predicate, what: str) -> bool:
        end = time.monotonic() + a.match_timeout_s
        while not predicate():
            if time.monotonic() > end:
                sys.stderr.write(f"loss_probe {a.mode}: {what} within {a.match_timeout_s:g} s\n")
                return False
            rclpy.spin_once(node, timeout_sec=0.05)
        return True

    try:
        if a.mode == "send":
            pub = node.create_publisher(LockstepSignal, TOPIC, data_qos)
            if not spin_until(lambda: READY in control and pub.get_subscription_count() >= 1,
                              "no ready receiver matched"):
                return 1
            t0 = time.monotonic()
            for k in range(a.count):
                delay = t0 + k / a.rate - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                pub.publish(LockstepSignal(step_index=k))
            time.sleep(0.5)
            control_pub.publish(LockstepSignal(source=DONE))
            control_pub.wait_for_all_acked(Duration(seconds=a.match_timeout_s))
            print(json.dumps({"sent": a.count}))
            return 0
        seen: set[int] = set()
        received = [0]

        def take(msg):
            received[0] += 1
            seen.add(int(msg.step_index))

        sub = node.create_subscription(LockstepSignal, TOPIC, take, data_qos)
        if not spin_until(lambda: sub.get_publisher_count() >= 1, "no sender matched"):
            return 1
        control_pub.publish(LockstepSignal(source=READY))
        if not spin_until(lambda: DONE in control, "no 'done' from the sender"):
            return 1
        end = time.monotonic() + 0.5  # samples still in the executor's queue
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        print(json.dumps({"received": received[0], "distinct": len(seen), "duplicates": received[0] - len(seen)}))
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
