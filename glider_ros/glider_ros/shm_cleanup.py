"""Fast DDS shared-memory segments left behind by processes that died.

Fast DDS's shared-memory transport creates ``/dev/shm/fastrtps_<id>`` (a participant's
segment, or ``fastrtps_port<N>`` for a port) with a lock file ``<name>_el`` that its
owner holds with ``flock`` for as long as it lives. A process killed with SIGKILL cannot
remove them; Fast DDS's own ``fastdds shm clean`` (not in the PyPI wheels) removes a
segment whose lock nobody holds, and this module does the same, limited to the names a
caller says are its own (new since it started), so that it never touches a segment of
another user's live process or a run it did not start.

No rclpy import: the launcher and the tests use it.
"""

from __future__ import annotations

import fcntl
import os
import pathlib

SHM_DIR = pathlib.Path("/dev/shm")
PREFIX = "fastrtps_"
LOCK_SUFFIX = "_el"


def fastdds_entries(shm_dir: pathlib.Path = SHM_DIR) -> set[str]:
    """Names of the Fast DDS segment and lock files in ``shm_dir`` (empty if it does not exist)."""
    try:
        return {p.name for p in shm_dir.iterdir() if p.name.startswith(PREFIX)}
    except FileNotFoundError:
        return set()


def _owner_alive(lock_path: pathlib.Path) -> bool:
    """Whether a live process holds the segment's lock (flock) -- True when in doubt."""
    try:
        fd = os.open(lock_path, os.O_RDONLY)
    except FileNotFoundError:
        return False
    except OSError:
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:  # EWOULDBLOCK: held by its owner; anything else: leave it alone
        return True
    else:
        fcntl.flock(fd, fcntl.LOCK_UN)
        return False
    finally:
        os.close(fd)


def remove_stale_segments(candidates: set[str], shm_dir: pathlib.Path = SHM_DIR) -> list[str]:
    """Remove the segments among ``candidates`` whose owner is dead; the names removed.

    Parameters
    ----------
    candidates : set of str
        File names in ``shm_dir`` the caller may clean (e.g. those that appeared while its
        processes ran). A segment is removed, with its lock file, only when its lock file
        is among them and no process holds it.
    """
    removed: list[str] = []
    for name in sorted(candidates):
        if not (name.startswith(PREFIX) and name.endswith(LOCK_SUFFIX)):
            continue
        lock = shm_dir / name
        segment = shm_dir / name[:-len(LOCK_SUFFIX)]
        if _owner_alive(lock):
            continue
        for path in (segment, lock):
            try:
                path.unlink()
                removed.append(path.name)
            except FileNotFoundError:
                pass
    return removed
