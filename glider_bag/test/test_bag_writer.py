"""glider_bag (core, no DDS): definitions, the writer, metadata.yaml, the reader, truncation.

Messages are serialized by rclpy.serialization (the bytes a subscription receives), written
with BagWriter, read back with the mcap library's default reader and decoded by
mcap_ros2 from the bag's own schemas.
"""

from __future__ import annotations

import os
import pathlib
import shutil
import struct
import sys

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from glider_bag import reader as bag_reader
from glider_bag.reader import BagNotFoundError, BagTruncatedError, bag_info, iter_messages
from glider_bag.schema import (DELIMITER, SchemaNotFoundError, definition_dependencies, interface_search_path,
                               message_definition, type_description_hash)
from glider_bag.writer import (INFINITE_DURATION, BagError, BagExistsError, BagWriter,
                               offered_qos_profiles_yaml, parse_offered_qos_profiles, qos_profile_dict)

REPO = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "bringup_scripts" / "lib"))
import interface_check  # noqa: E402  (the seeded every-field sample generator of test_msgs)

serialization = pytest.importorskip("rclpy.serialization")

LATCHED = qos_profile_dict(reliability="reliable", durability="transient_local")
BEST_EFFORT = qos_profile_dict(reliability="best_effort", durability="volatile")


def msg_file(type_name: str) -> pathlib.Path:
    package, _, name = type_name.split("/")
    for prefix in interface_search_path():
        path = prefix / "share" / package / "msg" / f"{name}.msg"
        if path.is_file():
            return path
    raise AssertionError(f"no .msg for {type_name}")


def msg_class(type_name: str):
    package, _, name = type_name.split("/")
    return interface_check.message_class(package, name)


def same_value(expected, decoded, path="") -> str | None:
    """None if the rclpy message and the mcap_ros2-decoded value agree field by field (doubles bit for bit)."""
    if hasattr(expected, "get_fields_and_field_types"):
        for name in expected.get_fields_and_field_types():
            diff = same_value(getattr(expected, name), getattr(decoded, name), f"{path}.{name}")
            if diff:
                return diff
        return None
    if isinstance(expected, (list, tuple, np.ndarray)) or hasattr(expected, "tolist"):
        exp, dec = list(expected), list(decoded)
        if len(exp) != len(dec):
            return f"{path}: length {len(exp)} != {len(dec)}"
        for i, (a, b) in enumerate(zip(exp, dec)):
            diff = same_value(a, b, f"{path}[{i}]")
            if diff:
                return diff
        return None
    if isinstance(expected, float):
        same = struct.pack("<d", expected) == struct.pack("<d", decoded)
        return None if same else f"{path}: {expected!r} != {decoded!r}"
    return None if expected == decoded else f"{path}: {expected!r} != {decoded!r}"


# -- schema ------------------------------------------------------------------------------

def test_definition_is_rosbag2_concatenation():
    text = message_definition("glider_msgs/msg/InboxBatch")
    own = msg_file("glider_msgs/msg/InboxBatch").read_text()
    assert text.startswith(own)
    blocks = text[len(own):].split(f"\n{DELIMITER}\n")
    assert blocks[0] == ""
    names = [b.split("\n", 1)[0] for b in blocks[1:]]
    # Depth first, each level sorted, each dependency once; names as the .msg files write
    # them. InboxBatch uses {LeaderAnnouncement, PredictedTrajectory, Header}; LeaderAnnouncement
    # uses {Time, Point, LeaderCandidateScore, Header}; PredictedTrajectory only Header (seen).
    expected = ["glider_msgs/LeaderAnnouncement", "builtin_interfaces/Time", "geometry_msgs/Point",
                "glider_msgs/LeaderCandidateScore", "std_msgs/Header", "glider_msgs/PredictedTrajectory"]
    assert names == ["MSG: " + n for n in expected]
    for block, name in zip(blocks[1:], expected):
        pkg, typ = name.split("/")
        assert block.split("\n", 1)[1] == msg_file(f"{pkg}/msg/{typ}").read_text()


def test_dependencies_as_rosbag2_parses_them():
    text = "# comment with std_msgs/Header inside\nuint8 A=1\nHeader h\nfoo_msgs/Bar[<=3] b\nstring<=5 s\nint32[4] x\n"
    assert definition_dependencies(text, "pkg") == ["foo_msgs/Bar", "pkg/Header"]


def test_every_glider_type_has_a_definition_and_hash():
    for name in interface_check.interface_type_names():
        type_name = f"glider_msgs/msg/{name}"
        assert message_definition(type_name).startswith(msg_file(type_name).read_text())
        assert type_description_hash(type_name).startswith("RIHS01_")


def test_unknown_type_is_a_clear_error():
    with pytest.raises(SchemaNotFoundError, match="no_such_pkg"):
        message_definition("no_such_pkg/msg/Nothing")
    with pytest.raises(ValueError, match="pkg/msg/Type"):
        message_definition("not a type")
    assert type_description_hash("no_such_pkg/msg/Nothing") == ""


# -- writing and reading back ------------------------------------------------------------

def samples(seed=20261213):
    """Every glider_msgs type (every field filled) plus std_msgs/String, in a fixed order."""
    rng = np.random.default_rng(seed)
    out = []
    for name in interface_check.interface_type_names():
        msg = interface_check.make_sample(msg_class(f"glider_msgs/msg/{name}"), rng)
        if hasattr(msg, "header"):
            msg.header.stamp.sec = int(rng.integers(0, 2**31 - 1))
        out.append((f"/test/{name.lower()}", f"glider_msgs/msg/{name}", msg))
    string = msg_class("std_msgs/msg/String")(data="ψ θ bag")
    out.append(("/test/string", "std_msgs/msg/String", string))
    return out


def write_bag(directory, messages_per_topic=3, **kwargs):
    """A bag of samples(): topic i gets messages at log times 10 s + (j * 1 s + i ms); returns what was written."""
    items = samples()
    written = []
    with BagWriter(directory, custom_data={"scenario": "default"}, **kwargs) as bag:
        for i, (topic, type_name, _) in enumerate(items):
            bag.add_topic(topic, type_name, message_definition(type_name),
                          offered_qos_profiles_yaml([LATCHED if i % 2 else BEST_EFFORT]),
                          type_description_hash=type_description_hash(type_name))
        bag.add_metadata("glider_mission", {"scenario": "default", "seed": "3", "git_revision": "abc123"})
        bag.add_attachment("scenario.yaml", "application/yaml", b"name: default\n")
        for j in range(messages_per_topic):
            for i, (topic, type_name, msg) in enumerate(items):
                t = 10_000_000_000 + j * 1_000_000_000 + i * 1_000_000
                data = serialization.serialize_message(msg)
                bag.write(topic, t, t + 5, data)
                written.append((topic, type_name, t, msg, data))
    return written


def test_roundtrip_with_mcap_reader_and_ros2_decoder(tmp_path):
    bag = tmp_path / "bag"
    written = write_bag(bag)
    mcap_path = bag / "bag_0.mcap"
    with open(mcap_path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        decoded = list(reader.iter_decoded_messages(log_time_order=True))
        summary = reader.get_summary()
    assert len(decoded) == len(written)
    for (topic, type_name, t, msg, data), (schema, channel, message, value) in zip(sorted(written, key=lambda w: w[2]),
                                                                                decoded):
        assert (channel.topic, schema.name, schema.encoding, channel.message_encoding) == (
            topic, type_name, "ros2msg", "cdr")
        assert (message.log_time, message.publish_time, message.data) == (t, t + 5, data)
        assert same_value(msg, value) is None, (topic, same_value(msg, value))
    for channel in summary.channels.values():
        profiles = parse_offered_qos_profiles(channel.metadata["offered_qos_profiles"])
        assert profiles in ([LATCHED], [BEST_EFFORT])
        assert channel.metadata["topic_type_hash"].startswith("RIHS01_")


def test_metadata_yaml_is_rosbag2_jazzy_and_agrees_with_mcap_statistics(tmp_path):
    bag = tmp_path / "bag"
    written = write_bag(bag)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert list(meta) == ["version", "storage_identifier", "duration", "starting_time", "message_count",
                          "topics_with_message_count", "compression_format", "compression_mode",
                          "relative_file_paths", "files", "custom_data", "ros_distro"]
    assert (meta["version"], meta["storage_identifier"], meta["ros_distro"]) == (9, "mcap", "jazzy")
    assert (meta["compression_format"], meta["compression_mode"]) == ("", "")
    assert meta["relative_file_paths"] == ["bag_0.mcap"] and (bag / "bag_0.mcap").is_file()
    assert meta["custom_data"] == {"scenario": "default"}
    with open(bag / "bag_0.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    stats = summary.statistics
    assert meta["message_count"] == stats.message_count == len(written)
    assert meta["starting_time"]["nanoseconds_since_epoch"] == stats.message_start_time == 10_000_000_000
    assert meta["duration"]["nanoseconds"] == stats.message_end_time - stats.message_start_time
    by_topic = {summary.channels[cid].topic: n for cid, n in stats.channel_message_counts.items()}
    assert {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]} == by_topic
    assert meta["files"] == [{"path": "bag_0.mcap", "starting_time": meta["starting_time"],
                              "duration": meta["duration"], "message_count": meta["message_count"]}]
    for entry in meta["topics_with_message_count"]:
        tm = entry["topic_metadata"]
        assert list(tm) == ["name", "type", "serialization_format", "offered_qos_profiles", "type_description_hash"]
        assert tm["serialization_format"] == "cdr"
        assert tm["type_description_hash"] == type_description_hash(tm["type"])
        (profile,) = tm["offered_qos_profiles"]  # a YAML sequence of mappings (version 9), not a string
        assert profile["deadline"] == INFINITE_DURATION and profile["history"] == "unknown"
        assert profile["reliability"] in ("reliable", "best_effort")
    # rosbag2's own record: its BagMetadata, so its MCAP reader knows the version.
    with open(bag / "bag_0.mcap", "rb") as f:
        records = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    assert yaml.safe_load(records["rosbag2"]["serialized_metadata"]) == meta
    assert records["glider_mission"] == {"scenario": "default", "seed": "3", "git_revision": "abc123"}


def test_bag_info_and_iter_messages(tmp_path):
    bag = tmp_path / "bag"
    written = write_bag(bag)
    info = bag_info(bag)
    assert not info.truncated and info.problems == ()
    assert info.message_count == len(written) and info.ros_distro == "jazzy" and info.metadata_version == 9
    assert info.topic_counts == {topic: 3 for topic, *_ in samples()}
    assert {t.name: t.type for t in info.topics} == {topic: type_name for topic, type_name, _ in samples()}
    assert info.starting_time_ns == 10_000_000_000 and info.end_time_ns == max(w[2] for w in written)
    assert info.metadata == {"glider_mission": {"scenario": "default", "seed": "3", "git_revision": "abc123"}}
    assert [(a.name, a.media_type, a.size_bytes) for a in info.attachments] == [
        ("scenario.yaml", "application/yaml", 14)]
    assert info.custom_data == {"scenario": "default"}
    read = list(iter_messages(bag))
    assert [(m.topic, m.log_time_ns, m.data) for m in read] == [(w[0], w[2], w[4]) for w in sorted(written,
                                                                                                 key=lambda w: w[2])]
    decoded = list(iter_messages(bag, topics=["/test/string"], decode=True))
    assert [m.decoded.data for m in decoded] == ["ψ θ bag"] * 3


def test_log_time_order_when_written_out_of_order(tmp_path):
    bag = tmp_path / "bag"
    data = serialization.serialize_message(msg_class("std_msgs/msg/String")(data="x"))
    with BagWriter(bag, chunk_size=64) as w:
        w.add_topic("/a", "std_msgs/msg/String", message_definition("std_msgs/msg/String"), "")
        for t in (5, 3, 9, 1, 7):
            w.write("/a", t, t, data)
    assert [m.log_time_ns for m in iter_messages(bag)] == [1, 3, 5, 7, 9]
    assert bag_info(bag).starting_time_ns == 1 and bag_info(bag).duration_ns == 8


def test_empty_bag(tmp_path):
    bag = tmp_path / "empty"
    BagWriter(bag).close()
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == 0 and meta["topics_with_message_count"] == []
    info = bag_info(bag)
    assert not info.truncated and info.message_count == 0 and info.topics == ()


def test_refuses_to_overwrite(tmp_path):
    bag = tmp_path / "bag"
    write_bag(bag, messages_per_topic=1)
    before = {p.name: p.read_bytes() for p in bag.iterdir()}
    with pytest.raises(BagExistsError, match="exists already"):
        BagWriter(bag)
    (tmp_path / "empty_dir").mkdir()
    with pytest.raises(BagExistsError):
        BagWriter(tmp_path / "empty_dir")
    assert {p.name: p.read_bytes() for p in bag.iterdir()} == before


def test_misuse_is_refused(tmp_path):
    with pytest.raises(ValueError, match="compression"):
        BagWriter(tmp_path / "x", compression="gzip")
    assert not (tmp_path / "x").exists()
    with BagWriter(tmp_path / "bag") as w:
        definition = message_definition("std_msgs/msg/String")
        w.add_topic("/a", "std_msgs/msg/String", definition, "")
        with pytest.raises(ValueError, match="already"):
            w.add_topic("/a", "std_msgs/msg/String", definition, "")
        with pytest.raises(ValueError, match="absolute"):
            w.add_topic("relative", "std_msgs/msg/String", definition, "")
        with pytest.raises(KeyError, match="/b"):
            w.write("/b", 0, 0, b"")
        with pytest.raises(TypeError):
            w.add_metadata("m", {"seed": 3})
        with pytest.raises(ValueError, match="rosbag2"):
            w.add_metadata("rosbag2", {})
    with pytest.raises(BagError, match="closed"):
        w.write("/a", 0, 0, b"")
    with pytest.raises(ValueError, match="reliability"):
        qos_profile_dict(reliability="sometimes", durability="volatile")


# -- durability and truncation -----------------------------------------------------------

def test_completed_chunks_are_on_disk_before_close(tmp_path):
    """A copy of the file taken while writing (what a SIGKILL leaves) holds every completed chunk."""
    bag = tmp_path / "live"
    data = serialization.serialize_message(msg_class("std_msgs/msg/String")(data="x" * 100))
    w = BagWriter(bag, chunk_size=1000, compression="none")
    w.add_topic("/a", "std_msgs/msg/String", message_definition("std_msgs/msg/String"), "")
    for k in range(50):
        w.write("/a", k, k, data)
    killed = tmp_path / "killed"
    killed.mkdir()
    shutil.copy(w.mcap_path, killed / w.mcap_path.name)
    info = bag_info(killed)
    assert info.truncated and not info.has_metadata_yaml
    # Each chunk closes once it passes 1000 bytes (~8 messages of ~120 bytes): at most the open one is missing.
    assert 50 - 10 <= info.topic_counts["/a"] < 50
    w.flush()
    shutil.copy(w.mcap_path, killed / w.mcap_path.name)
    assert bag_info(killed).topic_counts == {"/a": 50}
    w.close()
    assert bag_info(bag).topic_counts == {"/a": 50}


@pytest.mark.parametrize("cut", ["header", "early", "half", "before_footer", "last_byte"])
def test_truncated_bag_is_reported_not_raised(tmp_path, cut):
    bag = tmp_path / "bag"
    write_bag(bag, messages_per_topic=20, chunk_size=2000)
    mcap_path = bag / "bag_0.mcap"
    size = mcap_path.stat().st_size
    keep = {"header": 5, "early": 300, "half": size // 2, "before_footer": size - 40, "last_byte": size - 1}[cut]
    with open(mcap_path, "r+b") as f:
        f.truncate(keep)
    with open(mcap_path, "rb") as f:  # the mcap library itself raises on such a file
        with pytest.raises(Exception):
            list(make_reader(f).iter_messages())
    info = bag_info(bag)
    assert info.truncated and "bag_0.mcap" in info.truncated_reason
    assert info.message_count <= 20 * len(samples())
    assert bag_reader.TRUNCATED_HINT == "truncated, run `bag.sh repair`"
    with pytest.raises(BagTruncatedError, match="truncated, run `bag.sh repair`"):
        list(iter_messages(bag))
    assert info.to_json_dict()["truncated"] is True


def test_not_a_bag(tmp_path):
    with pytest.raises(BagNotFoundError, match="no such bag"):
        bag_info(tmp_path / "missing")
    (tmp_path / "plain").mkdir()
    with pytest.raises(BagNotFoundError, match="no .mcap"):
        bag_info(tmp_path / "plain")
    (tmp_path / "file").write_text("x")
    with pytest.raises(BagNotFoundError, match="not a bag directory"):
        bag_info(tmp_path / "file")


def test_counts_disagreeing_with_metadata_yaml_are_a_problem(tmp_path):
    bag = tmp_path / "bag"
    write_bag(bag, messages_per_topic=2)
    path = bag / "metadata.yaml"
    meta = yaml.safe_load(path.read_text())
    meta["rosbag2_bagfile_information"]["topics_with_message_count"][0]["message_count"] += 1
    path.write_text(yaml.safe_dump(meta, sort_keys=False))
    problems = bag_info(bag).problems
    assert any("disagree" in p for p in problems), problems


def test_files_are_fsynced_and_closed(tmp_path, monkeypatch):
    synced = []
    real = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: (synced.append(fd), real(fd)))
    data = serialization.serialize_message(msg_class("std_msgs/msg/String")(data="y" * 200))
    with BagWriter(tmp_path / "bag", chunk_size=500) as w:
        w.add_topic("/a", "std_msgs/msg/String", message_definition("std_msgs/msg/String"), "")
        before = len(synced)
        for k in range(10):
            w.write("/a", k, k, data)
        # every message closes a chunk here (each is > 200 bytes, chunks of 500): each is synced
        assert len(synced) - before >= 4
