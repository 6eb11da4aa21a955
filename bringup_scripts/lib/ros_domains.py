"""ROS_DOMAIN_IDs for tests, from the pool test.sh locks its own domain in.

test.sh takes the first free domain of 50..101 with ``flock`` on
``$TMPDIR/glider-dmpc-ros-domains/<id>.lock`` for its whole run. A test that needs a domain
of its own (a replay publishing /clock, a mission next to another one) takes one more from
the same pool the same way, so that two test runs on one machine never meet in a domain.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import pathlib

POOL = range(50, 102)


def lock_dir() -> pathlib.Path:
    return pathlib.Path(os.environ.get("TMPDIR", "/tmp")) / "glider-dmpc-ros-domains"


@contextlib.contextmanager
def own_domain():
    """Yield a free domain id of the pool, locked until the block ends; RuntimeError if none."""
    directory = lock_dir()
    directory.mkdir(parents=True, exist_ok=True)
    for candidate in POOL:
        fd = os.open(directory / f"{candidate}.lock", os.O_WRONLY | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        try:
            yield candidate
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)
        return
    raise RuntimeError(f"no free ROS_DOMAIN_ID in {POOL.start}..{POOL.stop - 1} (locks in {directory})")
