"""glider_msgs: complete, documented, and intact over real DDS between processes."""

from __future__ import annotations

import re
import sys

import numpy as np
import pytest
from testing_helpers import REPO, run

MSG_DIR = REPO / "glider_msgs" / "msg"
INTERFACE_CHECK = REPO / "bringup_scripts" / "lib" / "interface_check.py"


def msg_field_lines(path):
    """(line_number, line) of every field or constant declaration in a .msg file."""
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        stripped = line.strip()
        if stripped and not stripped.startswith("#"):
            yield number, stripped


def msg_field_names(path):
    names = set()
    for _, line in msg_field_lines(path):
        declaration = line.split("#", 1)[0].split()
        if "=" not in declaration[1]:
            names.add(declaration[1])
    return names


def test_every_type_crosses_dds_intact_both_ways(ros_env):
    result = run([sys.executable, str(INTERFACE_CHECK), "check", "--timeout-s", "30"], env=ros_env, timeout_s=90)
    print(result.stdout, result.stderr)
    assert result.returncode == 0, result.stdout + result.stderr
    ok_types = set(re.findall(r"^\s+OK\s+(\w+)\s", result.stdout, flags=re.MULTILINE))
    source_types = {p.stem for p in MSG_DIR.glob("*.msg")}
    assert ok_types == source_types, "every .msg in glider_msgs/msg must be built and cross DDS intact"
    # The peer is a second process, not a second node in this one.
    pids = re.search(r"peer pid (\d+), this pid (\d+)", result.stdout)
    assert pids and pids.group(1) != pids.group(2)


def test_samples_fill_every_field_and_difference_is_found(ros_env):
    import interface_check
    from glider_msgs.msg import LeaderAnnouncement, PredictedTrajectory

    a = interface_check.make_sample(PredictedTrajectory, np.random.default_rng(1))
    b = interface_check.make_sample(PredictedTrajectory, np.random.default_rng(1))
    c = interface_check.make_sample(PredictedTrajectory, np.random.default_rng(2))
    assert a == b and a != c
    assert len(a.x_m) >= 1 and len(a.pitch_cmd_rad) >= 1
    assert interface_check.first_difference(a, b) is None

    b.heading_rad[-1] = np.nextafter(b.heading_rad[-1], np.inf)
    n = len(a.heading_rad)
    assert interface_check.first_difference(a, b) == (
        f"heading_rad[{n - 1}] ({a.heading_rad[-1]!r} != {b.heading_rad[-1]!r})")

    # A one-ulp change inside an element of a nested sequence of sub-messages.
    ann_a = interface_check.make_sample(LeaderAnnouncement, np.random.default_rng(4))
    ann_b = interface_check.make_sample(LeaderAnnouncement, np.random.default_rng(4))
    assert len(ann_a.candidates) >= 1
    ann_b.candidates[-1].score = np.nextafter(ann_b.candidates[-1].score, np.inf)
    last = len(ann_a.candidates) - 1
    assert interface_check.first_difference(ann_a, ann_b) == (
        f"candidates[{last}].score ({ann_a.candidates[-1].score!r} != {ann_b.candidates[-1].score!r})")

    ann = interface_check.make_sample(LeaderAnnouncement, np.random.default_rng(3))
    other = interface_check.make_sample(LeaderAnnouncement, np.random.default_rng(3))
    other.candidates = other.candidates[:-1]
    assert "candidates (length" in interface_check.first_difference(ann, other)


def test_interface_check_names_every_built_type(ros_env):
    import interface_check

    assert set(interface_check.interface_type_names()) == {p.stem for p in MSG_DIR.glob("*.msg")}


@pytest.mark.parametrize("msg_file", sorted(MSG_DIR.glob("*.msg")), ids=lambda p: p.stem)
def test_every_field_has_a_comment_with_meaning_and_units(msg_file):
    undocumented = [f"{msg_file.name}:{n}: {line}" for n, line in msg_field_lines(msg_file)
                    if "#" not in line or len(line.split("#", 1)[1].strip()) < 8]
    assert not undocumented, "fields need a comment (meaning, units, frame):\n" + "\n".join(undocumented)


def test_float_fields_name_their_unit_or_say_dimensionless():
    # A float field either carries its unit in the name (_m, _rad, _mps, _s, _j, _ml, _per_s)
    # or its comment says it is dimensionless.
    unit_suffix = re.compile(r"_(m|rad|mps|s|j|ml|per_s)$")
    missing = []
    for msg_file in MSG_DIR.glob("*.msg"):
        for n, line in msg_field_lines(msg_file):
            decl, _, comment = line.partition("#")
            ftype, name = decl.split()[:2]
            if ftype in ("float64", "float32") and "=" not in name:
                if not unit_suffix.search(name) and "dimensionless" not in comment:
                    missing.append(f"{msg_file.name}:{n}: {line}")
    assert not missing, "\n".join(missing)


REQUIRED = {
    # Issue 2's list, mapped to this package's field names.
    "GliderState": {"glider_id", "step_index", "header", "x_m", "y_m", "depth_m", "heading_rad",
                    "speed_through_water_mps", "pitch_rad", "net_buoyancy_ml", "energy_used_j",
                    "battery_fraction", "in_silent_zone", "current_mps"},
    "ControlCommand": {"step_index", "pitch_cmd_rad", "buoyancy_cmd_ml", "mode", "rui", "weight_scale_eta",
                       "solver_status", "solve_time_s", "incarnation"},
    # Issue 2's "states" and "inputs", one float64[] per field since issue 6 (speed, docs/ros.md).
    "PredictedTrajectory": {"glider_id", "step_index", "x_m", "y_m", "heading_rad", "speed_through_water_mps",
                            "pitch_cmd_rad", "buoyancy_cmd_ml"},
    "LeaderAnnouncement": {"leader_id", "previous_leader_id", "switch_start_time", "candidates"},
    "LeaderCandidateScore": {"glider_id", "energy_fraction", "position_match", "comm_quality", "score",
                             "eligible"},
    "CommsEvent": {"source_id", "destination_id", "topic", "delivered", "reason"},
}


@pytest.mark.parametrize("type_name", sorted(REQUIRED))
def test_required_fields_present(type_name):
    missing = REQUIRED[type_name] - msg_field_names(MSG_DIR / f"{type_name}.msg")
    assert not missing, f"{type_name} lacks {sorted(missing)}"


def test_enumerations_present(ros_env):
    from glider_msgs.msg import CommsEvent, ControlCommand

    modes = {ControlCommand.MODE_DORMANT, ControlCommand.MODE_ACTIVE, ControlCommand.MODE_FALLBACK,
             ControlCommand.MODE_TRANSITION}
    assert len(modes) == 4
    reasons = {CommsEvent.REASON_DELIVERED, CommsEvent.REASON_SILENT_ZONE, CommsEvent.REASON_RANGE,
               CommsEvent.REASON_RANDOM_LOSS, CommsEvent.REASON_NODE_DOWN}
    assert len(reasons) == 5
