"""bringup_scripts/bag.sh as a user runs it: help, bad arguments, info (text and --json), a truncated bag."""

from __future__ import annotations

import json
import pathlib
import subprocess

import pytest

from glider_bag.schema import message_definition
from glider_bag.writer import BagWriter, offered_qos_profiles_yaml, qos_profile_dict

REPO = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = REPO / "bringup_scripts" / "bag.sh"
JSON_KEYS = {"directory", "files", "size_bytes", "storage_identifier", "ros_distro", "metadata_version", "profile",
             "library", "message_count", "starting_time_ns", "end_time_ns", "duration_ns", "chunk_count",
             "compression", "topics", "metadata", "attachments", "custom_data", "has_metadata_yaml", "truncated",
             "truncated_reason", "problems"}


def run(*args):
    return subprocess.run(["bash", str(SCRIPT), *args], capture_output=True, text=True, timeout=120, cwd=REPO)


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    path = tmp_path_factory.mktemp("bags") / "two_topics"
    qos = offered_qos_profiles_yaml([qos_profile_dict(reliability="reliable", durability="transient_local")])
    with BagWriter(path, chunk_size=256) as w:
        w.add_topic("/a", "std_msgs/msg/String", message_definition("std_msgs/msg/String"), qos)
        w.add_topic("/b/long_name", "std_msgs/msg/String", message_definition("std_msgs/msg/String"), qos)
        w.add_metadata("glider_mission", {"scenario": "default", "seed": "7"})
        for k in range(30):
            w.write("/a", 2_000_000_000 + k * 100_000_000, 0, serialize_message(String(data=f"a{k}")))
            if k % 3 == 0:
                w.write("/b/long_name", 2_000_000_000 + k * 100_000_000, 0, serialize_message(String(data="b")))
    return path


def test_help_exits_0_with_usage():
    result = run("--help")
    assert result.returncode == 0 and result.stdout.startswith("Usage:"), result.stdout + result.stderr
    assert "info" in result.stdout and "Exit status" in result.stdout
    result = run("info", "--help")
    assert result.returncode == 0 and result.stdout.startswith("Usage: bag.sh info")


@pytest.mark.parametrize("args, needle", [
    ((), "COMMAND"),
    (("frobnicate",), "frobnicate"),
    (("info",), "BAG"),
    (("info", "x", "--bogus"), "--bogus"),
    (("--no-such-flag",), "--no-such-flag"),
])
def test_bad_arguments_exit_2(args, needle):
    result = run(*args)
    assert result.returncode == 2, (result.stdout, result.stderr)
    assert needle in result.stderr and "allowed" in result.stderr and "Traceback" not in result.stderr


def test_no_bag_there_exits_2(tmp_path):
    result = run("info", str(tmp_path / "nothing"))
    assert result.returncode == 2 and "no such bag directory" in result.stderr
    result = run("info", str(tmp_path))
    assert result.returncode == 2 and "no .mcap" in result.stderr


def test_info_text(bag):
    result = run("info", str(bag))
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "Storage id:        mcap" in out and "ROS Distro:        jazzy" in out
    assert "Messages:          40" in out
    assert "Topic: /a           | Type: std_msgs/msg/String | Count: 30 | Serialization Format: cdr" in out
    assert "Topic: /b/long_name | Type: std_msgs/msg/String | Count: 10 | Serialization Format: cdr" in out
    assert "Start:             2.000000000 s (simulated time)" in out
    assert "End:               4.900000000 s (simulated time)" in out
    assert "glider_mission: scenario=default, seed=7" in out


def test_info_json(bag):
    result = run("info", str(bag), "--json")
    assert result.returncode == 0, result.stderr
    info = json.loads(result.stdout)
    assert set(info) == JSON_KEYS
    assert info["message_count"] == 40 and info["truncated"] is False and info["problems"] == []
    assert {t["name"]: t["message_count"] for t in info["topics"]} == {"/a": 30, "/b/long_name": 10}
    assert info["topics"][0]["offered_qos_profiles"][0]["durability"] == "transient_local"
    assert info["duration_ns"] == 2_900_000_000 and info["metadata"]["glider_mission"]["seed"] == "7"


def test_truncated_bag_exits_3_with_the_remedy(bag, tmp_path):
    cut = tmp_path / "cut"
    cut.mkdir()
    data = (bag / "two_topics_0.mcap").read_bytes()
    (cut / "two_topics_0.mcap").write_bytes(data[: len(data) // 3])
    result = run("info", str(cut))
    assert result.returncode == 3, (result.stdout, result.stderr)
    assert "truncated, run bag.sh repair" in result.stderr and "Traceback" not in result.stderr
    result = run("info", str(cut), "--json")
    assert result.returncode == 3
    info = json.loads(result.stdout)
    assert info["truncated"] is True and 0 < info["message_count"] < 40 and info["has_metadata_yaml"] is False
