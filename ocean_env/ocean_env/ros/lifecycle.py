"""What every node's ``main`` and liveliness handling share."""

from __future__ import annotations

import sys
from typing import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor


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
        for node in nodes:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0
