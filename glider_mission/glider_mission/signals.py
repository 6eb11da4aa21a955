"""Ctrl-C and SIGTERM as KeyboardInterrupt for the command-line tools that are not ROS nodes."""

import signal


def _raise_interrupt(_signum, _frame):
    raise KeyboardInterrupt


def interrupt_on_sigint_and_sigterm() -> None:
    """Make SIGINT and SIGTERM raise KeyboardInterrupt in the main thread.

    SIGTERM (a supervisor, a test's timeout) must stop a run the way Ctrl-C does. SIGINT is set
    too, not left to Python's default: a process started as a background job of a
    non-interactive shell (``cmd &`` in a script, as CI runners do) inherits SIGINT *ignored*, and
    Python then installs no handler, so ``kill -INT`` would do nothing at all.
    """
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _raise_interrupt)
