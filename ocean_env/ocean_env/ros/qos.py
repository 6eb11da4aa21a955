"""QoS profiles of every stream, chosen per stream (docs/ros.md, "Topics and QoS").

- Lockstep and control streams (commands, fixes, predictions, deliveries, acks):
  reliable, keep-last 100, transient local. Discovery is not symmetric: a writer may
  see its reader matched while the reader has not yet matched the writer, and a
  volatile message sent in between is lost to it (seen: a controller's first
  prediction never reached the comms channel, which then waited for ever). With
  transient local a reader that matches late still gets the writer's last 100
  messages; every message carries its step index and receivers ignore what they have
  already used, so a replayed message changes nothing.
- The leader identity: reliable, transient local, keep-last 1 (latched): a node that
  starts late, or restarts, gets the current leader at once.
- /clock: reliable keep-last 1 (compatible with rclpy's best-effort time source and
  with the recorder).
- Ground truth (read by the comms channel in lockstep): as the control streams, deeper.
- Events: reliable, keep-last 5000, transient local: a recorder that subscribes a moment
  after the mission started still gets the first steps' events.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

CONTROL = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE)
TRUTH = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL)
EVENTS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)
