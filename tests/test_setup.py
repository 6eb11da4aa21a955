"""bringup_scripts/setup.sh on a fresh copy of the repository, the way a newcomer runs it.

One copy of the working tree (tracked and untracked-but-not-ignored files, as a
clone would have them after a commit) is set up from scratch with a HOME of its own,
then set up again, changed, and broken. Each step's wall time is printed; the
targets (under 3 min from scratch, under 5 s when up to date) are reported, not
asserted, since the machines are shared.
"""

from __future__ import annotations

import os
import pathlib
import shutil
import subprocess
import sys
import time

import pytest
from testing_helpers import ALL_PACKAGES, REPO, run

pytestmark = pytest.mark.system


def clean_env(home: pathlib.Path, pip_cache: str) -> dict[str, str]:
    """The caller's environment minus the workspace it sourced, with its own HOME."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("AMENT_", "COLCON_", "ROS_", "RMW_", "VIRTUAL_ENV", "PYTHON", "CMAKE_PREFIX",
                                "LD_LIBRARY_PATH", "_ROS_WHEELS", "GLIDER_"))}
    venv_bin = str(REPO / ".venv" / "bin")
    env["PATH"] = os.pathsep.join(p for p in env["PATH"].split(os.pathsep) if p != venv_bin and "/install/" not in p)
    env["HOME"] = str(home)
    env["PIP_CACHE_DIR"] = pip_cache
    return env


def copy_working_tree(dest: pathlib.Path) -> None:
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                            cwd=REPO, capture_output=True, check=True).stdout.decode().split("\0")
    for rel in filter(None, listed):
        src = REPO / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)


def timed_setup(copy: pathlib.Path, env, *args, timeout_s=600):
    start = time.monotonic()
    result = run(["bash", str(copy / "bringup_scripts" / "setup.sh"), *args], cwd=copy, env=env, timeout_s=timeout_s)
    elapsed = time.monotonic() - start
    return result, elapsed


@pytest.fixture(scope="module")
def fresh_copy(tmp_path_factory):
    root = tmp_path_factory.mktemp("fresh")
    copy = root / "repo"
    home = root / "home"
    copy.mkdir()
    home.mkdir()
    copy_working_tree(copy)
    pip_cache = run([sys.executable, "-m", "pip", "cache", "dir"], timeout_s=60, check=True).stdout.strip()
    env = clean_env(home, pip_cache)
    first, elapsed = timed_setup(copy, env)
    print(f"\nsetup.sh from scratch: {elapsed:.1f} s (target < 180 s)")
    assert first.returncode == 0, first.stdout + first.stderr
    return copy, home, env


def test_fresh_setup_built_every_package(fresh_copy):
    copy, _, _ = fresh_copy
    for pkg in ALL_PACKAGES:
        assert (copy / "install" / pkg).is_dir(), pkg
    assert (copy / ".venv" / "COLCON_IGNORE").is_file()
    leftovers = run(["grep", "-rl", "--include=*.cmake", "/opt/python/cp311-cp311/include",
                     str(copy / ".venv" / "share")], timeout_s=60)
    assert leftovers.stdout == "", "wheel builder paths left in:\n" + leftovers.stdout


def test_second_run_is_up_to_date_and_quick(fresh_copy):
    copy, _, env = fresh_copy
    again, elapsed = timed_setup(copy, env)
    print(f"\nsetup.sh with nothing changed: {elapsed:.2f} s (target < 5 s)")
    assert again.returncode == 0, again.stderr
    assert "up to date" in again.stdout
    assert "colcon build" not in again.stdout and "install requirements" not in again.stdout


def _python_in(copy: pathlib.Path, env, code: str):
    return run(["bash", "-c", f". bringup_scripts/env.sh && python -c '{code}'"], cwd=copy, env=env, timeout_s=120)


def test_msg_change_rebuilds_interfaces_and_dependents(fresh_copy):
    copy, _, env = fresh_copy
    msg = copy / "glider_msgs" / "msg" / "CommsEvent.msg"
    original = msg.read_text()
    msg.write_text(original + "float64 added_by_test_s          # a field added by the setup test (s)\n")
    try:
        rebuilt, elapsed = timed_setup(copy, env)
        print(f"\nsetup.sh after a .msg change: {elapsed:.1f} s")
        assert rebuilt.returncode == 0, rebuilt.stdout + rebuilt.stderr
        assert "changed: glider_msgs," in rebuilt.stdout
        for dependent in ("glider_plant", "glider_dmpc", "glider_leader"):
            assert f"Finished <<< {dependent}" in rebuilt.stdout
        seen = _python_in(copy, env, "from glider_msgs.msg import CommsEvent; print(CommsEvent().added_by_test_s)")
        assert seen.returncode == 0 and seen.stdout.strip() == "0.0", seen.stdout + seen.stderr
    finally:
        msg.write_text(original)


def test_python_package_change_rebuilds_only_that_package(fresh_copy):
    copy, _, env = fresh_copy
    timed_setup(copy, env)  # back to the committed messages
    setup_py = copy / "glider_leader" / "setup.py"
    original = setup_py.read_text()
    setup_py.write_text(original + "\n# touched by the setup test\n")
    try:
        rebuilt, _ = timed_setup(copy, env)
        assert rebuilt.returncode == 0, rebuilt.stdout + rebuilt.stderr
        assert "changed: glider_leader," in rebuilt.stdout
        assert "Finished <<< glider_leader" in rebuilt.stdout
        assert "Starting >>> glider_msgs" not in rebuilt.stdout
    finally:
        setup_py.write_text(original)
        timed_setup(copy, env)


def test_failing_step_is_named_and_exit_is_nonzero(fresh_copy):
    copy, _, env = fresh_copy
    msg = copy / "glider_msgs" / "msg" / "GliderState.msg"
    original = msg.read_text()
    msg.write_text(original + "float64[ broken_field   # not valid .msg syntax\n")
    try:
        broken, _ = timed_setup(copy, env)
        assert broken.returncode != 0
        assert "FAILED at step 'colcon build" in broken.stderr
        # The failed build must not be recorded as done: the next run tries again.
        retry, _ = timed_setup(copy, env)
        assert retry.returncode != 0 and "colcon build" in retry.stdout
    finally:
        msg.write_text(original)
    repaired, _ = timed_setup(copy, env)
    assert repaired.returncode == 0, repaired.stdout + repaired.stderr


def test_bad_argument_exits_2_and_help_exits_0(fresh_copy):
    copy, _, env = fresh_copy
    bad, _ = timed_setup(copy, env, "--frobnicate")
    assert bad.returncode == 2 and "--frobnicate" in bad.stderr
    helped, _ = timed_setup(copy, env, "--help")
    assert helped.returncode == 0 and "Usage" in helped.stdout


def test_wrong_python_is_refused_with_its_version(fresh_copy, tmp_path):
    copy, _, env = fresh_copy
    fake = tmp_path / "python_fake"
    fake.write_text("#!/bin/sh\necho 3.9\n")
    fake.chmod(0o755)
    result = run(["bash", str(copy / "bringup_scripts" / "setup.sh")], cwd=copy,
                 env={**env, "PYTHON": str(fake)}, timeout_s=60)
    assert result.returncode != 0 and "Python 3.9" in result.stderr and "check tools" in result.stderr


def test_nothing_written_outside_the_repository_but_pip_cache(fresh_copy):
    # Runs last in this module: every setup.sh call above used this HOME.
    _, home, _ = fresh_copy
    written = sorted(str(p.relative_to(home)) for p in home.rglob("*"))
    assert written == [], f"setup.sh wrote into HOME: {written}"
