"""What every node's ``main`` and liveliness handling share."""

from __future__ import annotations

import os
import sys
from typing import Callable, Sequence

import rclpy
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node


def liveliness_transition(status) -> bool | None:
    """True (a writer became alive), False (the last alive writer stopped being alive) or None.

    Only transitions count: at start-up Fast DDS may report a matched writer that has not
    yet asserted its liveliness with alive_count 0 (seen: a controller marked dead at
    step 0 while it was running).
    """
    if int(status.not_alive_count_change) > 0 and int(status.alive_count) == 0:
        return False
    if int(status.alive_count_change) > 0 and int(status.alive_count) > 0:
        return True
    return None


def run_nodes(program: str, make_nodes: Callable[[], Sequence], argv: list[str] | None = None,
              until: Callable[[], bool] | None = None, errors: tuple = (ValueError,)) -> int:
    """Init rclpy, build the nodes, spin them on one executor, shut down; the exit status.

    Parameters
    ----------
    program : str
        Name used in error messages.
    make_nodes : callable
        Returns the nodes; an exception of ``errors`` (a bad parameter, scenario or file)
        is printed as ``program: message`` and gives exit status 2.
    until : callable, optional
        Spin until it returns True (then a few more turns so that the last messages leave),
        instead of until shutdown.
    """
    rclpy.init(args=argv)
    nodes: Sequence = ()
    # Developer aid (docs/ros.md, "Profiling"): GLIDER_PROFILE_DIR=DIR writes a cProfile of
    # this process to DIR/<program>-<pid>.prof at exit, timed in CPU time: on a saturated
    # machine wall time charges a call for the moments other processes held the core.
    profile_dir = os.environ.get("GLIDER_PROFILE_DIR")
    profiler = None
    if profile_dir:
        import cProfile

        import time

        profiler = cProfile.Profile(time.process_time)
        profiler.enable()
    try:
        nodes = make_nodes()
        executor = SingleThreadedExecutor()
        for node in nodes:
            executor.add_node(node)
        if until is None:
            executor.spin()
        else:
            while rclpy.ok() and not until():
                executor.spin_once(timeout_sec=0.1)
            for _ in range(5):
                executor.spin_once(timeout_sec=0.02)
    except errors as err:
        sys.stderr.write(f"{program}: {err}\n")
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        return 130 if until is not None else 0
    finally:
        if profiler is not None:
            profiler.disable()
            os.makedirs(profile_dir, exist_ok=True)
            profiler.dump_stats(os.path.join(profile_dir, f"{program}-{os.getpid()}.prof"))
        for node in nodes:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


class LockstepNode(Node):
    """A Node whose publishers and subscriptions get no default QoS-event handlers.

    rclpy gives every publisher and subscription handlers for incompatible-QoS and
    incompatible-type events unless told otherwise, and its executor rebuilds the wait set
    from every handler on each turn and looks each one up in a list (quadratic in their
    number): in the profile of a 5-glider mission (docs/ros.md, "Profiling") that was a
    third of the comms channel's and the simulator's own CPU time. Every lockstep stream's
    QoS comes from ``ocean_env.ros.qos`` and a peer that does not match is named by the
    simulator's start-up check, so the warnings are not needed here. Callbacks a node asks
    for (liveliness) are kept.
    """

    def create_publisher(self, *args, event_callbacks=None, **kwargs):  # noqa: D102 - as Node's
        if event_callbacks is None:
            event_callbacks = PublisherEventCallbacks(use_default_callbacks=False)
        return super().create_publisher(*args, event_callbacks=event_callbacks, **kwargs)

    def create_subscription(self, *args, event_callbacks=None, **kwargs):  # noqa: D102 - as Node's
        if event_callbacks is None:
            event_callbacks = SubscriptionEventCallbacks(use_default_callbacks=False)
        return super().create_subscription(*args, event_callbacks=event_callbacks, **kwargs)
