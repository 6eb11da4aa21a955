"""bag.sh repair (glider_bag.repair): a killed or cut recorder's bag salvaged into a new complete bag.

Oracles independent of the code under test: the messages each test wrote itself (topic, times,
sequence, CDR bytes, step), read back from the repaired bag by the mcap library's default
(seeking, indexed) reader, decoded by mcap_ros2 from the bag's own schemas, and by rosbags
(which reads metadata.yaml and the MCAP itself); record boundaries and chunk contents come
from this file's own 9-byte framing parser and zstandard/lz4, not from repair.py.
No test is skipped: a missing dependency is a collection error.

The SIGKILL test kills a writer process while it writes (at a moment the test does not
choose), so the file may end anywhere: inside a chunk, between records, in an index.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import pathlib
import signal
import struct
import subprocess
import sys
import time
import zlib
from dataclasses import dataclass

import lz4.frame
import pytest
import yaml
import zstandard
from glider_msgs.msg import GliderState, LeaderAnnouncement
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader as RosbagsReader
from rosgraph_msgs.msg import Clock

from glider_bag import repair as bag_repair
from glider_bag.reader import BagTruncatedError, bag_info, iter_messages
from glider_bag.repair import repair_bag
from glider_bag.schema import message_definition, type_description_hash
from glider_bag.writer import BagWriter, offered_qos_profiles_yaml, qos_profile_dict

REPO = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = REPO / "bringup_scripts" / "bag.sh"
pytestmark = pytest.mark.timeout(60)  # each test (measured: < 10 s each)
MAGIC = bytes([137, 77, 67, 65, 80, 48, 13, 10])
T0_NS = 5_000_000_000
DT_NS = 10_000_000_000
LATCHED = qos_profile_dict(reliability="reliable", durability="transient_local")
BEST_EFFORT = qos_profile_dict(reliability="best_effort", durability="volatile")
RELIABLE = qos_profile_dict(reliability="reliable", durability="volatile")
MISSION_METADATA = {"scenario": "default", "seed": "11", "git_revision": "0123abcd",
                    "versions": '{"glider_mission":"0.1.0","mcap":"1.6.0"}'}
SCENARIO_YAML = b"name: default\ngliders: 2\nsteps: 40\n"
TOPICS = {  # name: (type, offered QoS)
    "/clock": ("rosgraph_msgs/msg/Clock", RELIABLE),
    "/glider_1/state": ("glider_msgs/msg/GliderState", BEST_EFFORT),
    "/glider_2/state": ("glider_msgs/msg/GliderState", BEST_EFFORT),
    "/leader/announcement": ("glider_msgs/msg/LeaderAnnouncement", LATCHED),
}


# -- helpers shared with test_bag_corruption.py -------------------------------------------------

@dataclass(frozen=True)
class Written:
    """One message as the test wrote it."""

    topic: str
    log_time: int
    publish_time: int
    sequence: int
    data: bytes
    step: int


def step_message(topic: str, k: int):
    t = T0_NS + k * DT_NS
    sec, nsec = divmod(t, 1_000_000_000)
    if topic == "/clock":
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = sec, nsec
        return msg
    if topic == "/leader/announcement":
        msg = LeaderAnnouncement(leader_id=1 + (k // 10) % 2, step_index=k)
    else:
        msg = GliderState(glider_id=int(topic[8]), step_index=k, x_m=100.0 * k, y_m=-3.5 * k, depth_m=0.25 * k)
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
    return msg


def write_mission_bag(path: pathlib.Path, steps: int = 40, chunk_size: int = 1500, compression: str = "zstd",
                      close: bool = True) -> list[Written]:
    """A bag as the recorder writes one (its BagWriter): /clock, two glider states, a latched leader
    topic every 10 steps, the glider_mission metadata record, two attachments (one at the start,
    one mid-way). Returns what was written, in write order (= log-time order)."""
    written: list[Written] = []
    w = BagWriter(path, chunk_size=chunk_size, compression=compression, custom_data=MISSION_METADATA)
    for name, (type_name, qos) in TOPICS.items():
        w.add_topic(name, type_name, message_definition(type_name), offered_qos_profiles_yaml([qos]),
                    type_description_hash=type_description_hash(type_name))
    w.add_metadata("glider_mission", MISSION_METADATA)
    w.add_attachment("scenario.yaml", "application/yaml", SCENARIO_YAML, log_time_ns=T0_NS)
    seq = 0
    for k in range(steps):
        for topic in TOPICS:
            if topic == "/leader/announcement" and k % 10:
                continue
            t = T0_NS + k * DT_NS + (0 if topic == "/clock" else 1 + len(written) % 7)
            data = serialize_message(step_message(topic, k))
            w.write(topic, t, t, data, sequence=seq)
            written.append(Written(topic, t, t, seq, data, k))
            seq += 1
        if k == steps // 2:
            w.add_attachment("midway.txt", "text/plain", b"half way\n" * 5, log_time_ns=T0_NS + k * DT_NS)
    if close:
        w.close()
    else:
        w.flush()
    return written


def top_level_records(data: bytes) -> list[tuple[int, int, int]]:
    """(offset, opcode, total length incl. the 9-byte opcode+length) of each complete top-level record."""
    out, pos = [], len(MAGIC)
    while pos + 9 <= len(data):
        opcode, length = struct.unpack_from("<BQ", data, pos)
        if pos + 9 + length > len(data):
            break
        out.append((pos, opcode, 9 + length))
        pos += 9 + length
        if opcode == 0x02:  # footer
            break
    return out


def chunk_message_count(data: bytes, offset: int) -> int:
    """Messages in the chunk record at ``offset`` (its own framing, decompressed by zstandard/lz4)."""
    pos = offset + 9 + 8 + 8 + 8 + 4
    (clen,) = struct.unpack_from("<I", data, pos)
    compression = data[pos + 4: pos + 4 + clen].decode()
    pos += 4 + clen
    (dlen,) = struct.unpack_from("<Q", data, pos)
    payload = data[pos + 8: pos + 8 + dlen]
    inner = {"zstd": zstandard.ZstdDecompressor().decompress, "lz4": lz4.frame.decompress,
             "": lambda b: b}[compression](payload)
    count, p = 0, 0
    while p < len(inner):
        opcode, length = struct.unpack_from("<BQ", inner, p)
        count += opcode == 0x05
        p += 9 + length
    return count


def messages_in_file_order(mcap_path: pathlib.Path) -> list[Written]:
    """Every message of a complete MCAP, read by the mcap library's default (indexed) reader."""
    with open(mcap_path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        return [Written(c.topic, m.log_time, m.publish_time, m.sequence, bytes(m.data), -1)
                for _, c, m in reader.iter_messages(log_time_order=False)]


def same(a: Written, b: Written) -> bool:
    return (a.topic, a.log_time, a.publish_time, a.sequence, a.data) == (b.topic, b.log_time, b.publish_time,
                                                                        b.sequence, b.data)


def essence(topic: str, value) -> tuple:
    """The fields that identify a message (CDR padding bytes differ between processes)."""
    if topic == "/clock":
        return (value.clock.sec, value.clock.nanosec)
    return (value.header.stamp.sec, value.header.stamp.nanosec, value.step_index,
            getattr(value, "glider_id", None), getattr(value, "x_m", None), getattr(value, "leader_id", None))


def decoded_essences(mcap_path: pathlib.Path) -> list[tuple]:
    with open(mcap_path, "rb") as f:
        return [(c.topic, m.log_time, m.sequence, essence(c.topic, v)) for _, c, m, v in make_reader(
            f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(log_time_order=False)]


def expected_essences(expected: list[Written]) -> list[tuple]:
    from rclpy.serialization import deserialize_message
    classes = {"/clock": Clock, "/leader/announcement": LeaderAnnouncement}
    return [(m.topic, m.log_time, m.sequence, essence(m.topic, deserialize_message(m.data, classes.get(
        m.topic, GliderState)))) for m in expected]


def check_repaired(out: pathlib.Path, expected: list[Written], *, same_bytes: bool = True) -> dict:
    """The repaired bag at ``out`` is complete and holds exactly ``expected`` (in file order; bytes
    compared, or with same_bytes=False the decoded values), its metadata.yaml is rosbag2 Jazzy and
    its per-topic counts equal the MCAP statistics and ``expected``. Returns the metadata.yaml body."""
    files = sorted(out.glob("*.mcap"))
    assert len(files) == 1 and not list(out.glob(".*")), sorted(out.iterdir())
    got = messages_in_file_order(files[0])
    if same_bytes:
        assert len(got) == len(expected) and all(same(g, e) for g, e in zip(got, expected))
    else:
        assert decoded_essences(files[0]) == expected_essences(expected)
    with open(files[0], "rb") as f:
        summary = make_reader(f).get_summary()
    stats = summary.statistics
    stat_counts = {summary.channels[cid].topic: n for cid, n in stats.channel_message_counts.items() if n}
    want = {}
    for m in expected:
        want[m.topic] = want.get(m.topic, 0) + 1
    meta = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    yaml_counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]
                   if t["message_count"]}
    assert yaml_counts == stat_counts == want
    assert meta["message_count"] == stats.message_count == len(expected)
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap" and meta["ros_distro"] == "jazzy"
    assert meta["relative_file_paths"] == [files[0].name]
    if expected:
        assert meta["starting_time"]["nanoseconds_since_epoch"] == stats.message_start_time == expected[0].log_time
        assert meta["duration"]["nanoseconds"] == stats.message_end_time - stats.message_start_time
    info = bag_info(out)
    assert not info.truncated and info.problems == (), info.problems
    return meta


def run_cli(*args, timeout=60):
    return subprocess.run(["bash", str(SCRIPT), *args], capture_output=True, text=True, timeout=timeout, cwd=REPO)


@contextlib.contextmanager
def deadline(seconds: float, what: str):
    """Fail (not hang) if the block takes longer than ``seconds``."""
    def on_alarm(signum, frame):
        raise TimeoutError(f"{what}: still running after {seconds} s")
    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def tree_digest(path: pathlib.Path) -> dict[str, str]:
    return {str(p.relative_to(path)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(path.rglob("*")) if p.is_file()}


def killed_copy(bag: pathlib.Path, dest: pathlib.Path, keep: int) -> pathlib.Path:
    """What a SIGKILL leaves: the MCAP cut to ``keep`` bytes, no metadata.yaml."""
    dest.mkdir()
    src = next(bag.glob("*.mcap"))
    (dest / src.name).write_bytes(src.read_bytes()[:keep])
    return dest


@pytest.fixture(scope="module")
def mission(tmp_path_factory):
    path = tmp_path_factory.mktemp("repair") / "mission"
    written = write_mission_bag(path)
    return path, written


# -- the writer's CRCs ----------------------------------------------------------------------

def test_writer_writes_chunk_attachment_and_data_crcs(mission):
    bag, _ = mission
    data = next(bag.glob("*.mcap")).read_bytes()
    records = top_level_records(data)
    chunks = [(o, n) for o, op, n in records if op == 0x06]
    assert len(chunks) >= 8
    for offset, _ in chunks:
        stored = struct.unpack_from("<I", data, offset + 9 + 24)[0]
        pos = offset + 9 + 28
        (clen,) = struct.unpack_from("<I", data, pos)
        (dlen,) = struct.unpack_from("<Q", data, pos + 4 + clen)
        inner = zstandard.ZstdDecompressor().decompress(data[pos + 12 + clen: pos + 12 + clen + dlen])
        assert stored != 0 and stored == zlib.crc32(inner)
    attachments = [(o, n) for o, op, n in records if op == 0x09]
    assert len(attachments) == 2
    for offset, n in attachments:
        body = data[offset + 9: offset + n]
        assert struct.unpack_from("<I", body, len(body) - 4)[0] == zlib.crc32(body[:-4]) != 0
    (data_end,) = [o for o, op, _ in records if op == 0x0F]
    assert struct.unpack_from("<I", data, data_end + 9)[0] == zlib.crc32(data[:data_end])


# -- repair of complete and killed bags ------------------------------------------------------

def test_repair_of_a_complete_bag_keeps_everything(mission, tmp_path):
    bag, written = mission
    before = tree_digest(bag)
    out = tmp_path / "out"
    report = repair_bag(bag, out)
    assert not report.lost and report.files[0].complete and report.message_count == len(written)
    assert tree_digest(bag) == before  # the input is never touched
    meta = check_repaired(out, written)
    assert meta["custom_data"] == MISSION_METADATA
    original = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["topics_with_message_count"] == original["topics_with_message_count"]
    for key in ("version", "starting_time", "duration", "message_count", "compression_format", "compression_mode",
                "relative_file_paths", "custom_data", "ros_distro"):
        assert meta[key] == original[key], key
    # Schemas, channels (their offered_qos_profiles and type hashes), metadata records, attachments.
    with open(next(bag.glob("*.mcap")), "rb") as f_in, open(next(out.glob("*.mcap")), "rb") as f_out:
        r_in, r_out = make_reader(f_in), make_reader(f_out)
        s_in, s_out = r_in.get_summary(), r_out.get_summary()
        assert r_out.get_header().profile == "ros2"
        assert ({(s.name, s.encoding, s.data) for s in s_in.schemas.values()}
                == {(s.name, s.encoding, s.data) for s in s_out.schemas.values()})
        assert ({(c.topic, c.message_encoding, tuple(sorted(c.metadata.items()))) for c in s_in.channels.values()}
                == {(c.topic, c.message_encoding, tuple(sorted(c.metadata.items()))) for c in s_out.channels.values()})
        meta_in = [(m.name, m.metadata) for m in r_in.iter_metadata()]
        meta_out = [(m.name, m.metadata) for m in r_out.iter_metadata()]
        assert [m for m in meta_out if m[0] != "rosbag2"] == [m for m in meta_in if m[0] != "rosbag2"]
        assert ("glider_mission", MISSION_METADATA) in meta_out
        assert meta_out[0] == meta_in[0]  # the opening rosbag2 record, as written
        closing = yaml.safe_load(meta_out[-1][1]["serialized_metadata"])
        assert meta_out[-1][0] == "rosbag2" and closing == meta
        att_in = [(a.name, a.media_type, a.log_time, a.data) for a in r_in.iter_attachments()]
        att_out = [(a.name, a.media_type, a.log_time, a.data) for a in r_out.iter_attachments()]
        assert att_out == att_in and att_in[0][3] == SCENARIO_YAML
        f_out.seek(0)
        decoded = [(c.topic, v) for _, c, _, v in make_reader(
            f_out, decoder_factories=[DecoderFactory()]).iter_decoded_messages(log_time_order=True)]
    states = [v for t, v in decoded if t == "/glider_2/state"]
    assert [v.step_index for v in states] == [m.step for m in written if m.topic == "/glider_2/state"]
    assert [v.x_m for v in states] == [100.0 * m.step for m in written if m.topic == "/glider_2/state"]


def test_rosbags_reads_the_repaired_bag(mission, tmp_path):
    bag, written = mission
    data = next(bag.glob("*.mcap")).read_bytes()
    last_chunks = [o for o, op, _ in top_level_records(data) if op == 0x06][-3:]
    out = killed_copy(bag, tmp_path / "killed", keep=last_chunks[0] + 10)
    report = repair_bag(out, tmp_path / "fixed")
    n = report.message_count
    assert 0 < n < len(written)
    with RosbagsReader(tmp_path / "fixed") as reader:
        assert reader.message_count == n
        assert {c.topic: c.msgcount for c in reader.connections if c.msgcount} == report.topic_counts
        raw = [(c.topic, t, bytes(d)) for c, t, d in reader.messages()]
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
    assert sorted(raw) == sorted((m.topic, m.log_time, m.data) for m in written[:n])
    assert len(qos["/leader/announcement"]) == 1


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_repair_of_a_killed_bag_salvages_every_complete_chunk(tmp_path, compression):
    bag = tmp_path / "bag"
    written = write_mission_bag(bag, compression=compression)
    data = next(bag.glob("*.mcap")).read_bytes()
    chunks = [(o, n) for o, op, n in top_level_records(data) if op == 0x06]
    # Cut in the middle of the 5th chunk: the 4 before it are complete.
    offset, length = chunks[4]
    killed = killed_copy(bag, tmp_path / "killed", keep=offset + length // 2)
    before = tree_digest(killed)
    info = bag_info(killed)
    assert info.truncated and not info.has_metadata_yaml
    expected = sum(chunk_message_count(data, o) for o, _ in chunks[:4])
    result = run_cli("repair", str(killed))
    assert result.returncode == 3, result.stdout + result.stderr
    assert "Traceback" not in result.stderr and "dropped" in result.stdout
    out = tmp_path / "killed.repaired"
    meta = check_repaired(out, written[:expected])
    assert tree_digest(killed) == before
    # No metadata.yaml in the killed bag: custom_data from the opening rosbag2 record.
    assert meta["custom_data"] == MISSION_METADATA
    info = bag_info(out)
    assert info.metadata["glider_mission"] == MISSION_METADATA
    assert [a.name for a in info.attachments] == ["scenario.yaml"]
    assert {t.name: t.offered_qos_profiles[0]["durability"] for t in info.topics}["/leader/announcement"] == \
        "transient_local"
    assert info.compression == (("none",) if compression == "none" else (compression,))
    # A cut exactly after a complete chunk and its message indexes: nothing lost, exit 0.
    boundary = chunks[5][0]
    killed2 = killed_copy(bag, tmp_path / "killed2", keep=boundary)
    result = run_cli("repair", str(killed2), "--out", str(tmp_path / "fixed2"), "--json")
    assert result.returncode == 0, result.stdout + result.stderr
    report = json.loads(result.stdout)
    assert report["lost"] is False and report["message_count"] == expected + chunk_message_count(data, chunks[4][0])
    check_repaired(tmp_path / "fixed2", written[:report["message_count"]])


WRITER_SCRIPT = r"""
import pathlib, sys
sys.path.insert(0, sys.argv[2])
from test_bag_repair import write_step
write_step(pathlib.Path(sys.argv[1]))
"""


def write_step(bag: pathlib.Path) -> None:
    """The writer process of the SIGKILL test: messages of the mission bag forever, flush every
    7 messages, printing the count flushed so far; chunk size small, so chunks also close by themselves."""
    w = BagWriter(bag, chunk_size=900, compression="zstd", custom_data=MISSION_METADATA)
    for name, (type_name, qos) in TOPICS.items():
        w.add_topic(name, type_name, message_definition(type_name), offered_qos_profiles_yaml([qos]))
    w.add_metadata("glider_mission", MISSION_METADATA)
    seq = 0
    for m in endless_messages():
        w.write(m.topic, m.log_time, m.publish_time, m.data, sequence=m.sequence)
        seq += 1
        if seq % 7 == 0:
            w.flush()
            print(seq, flush=True)


def endless_messages():
    k = 0
    while True:
        for topic in ("/clock", "/glider_1/state", "/glider_2/state"):
            t = T0_NS + k * DT_NS
            yield Written(topic, t, t, 3 * k + len(topic) % 3, serialize_message(step_message(topic, k)), k)
        k += 1


def test_sigkill_while_writing_then_repair(tmp_path):
    """SIGKILL at an arbitrary moment of writing: repair keeps a prefix holding at least every message
    flushed before the kill; `bag.sh info` says 'truncated, run bag.sh repair' before, not after."""
    results = []
    for attempt in range(3):
        bag = tmp_path / f"bag{attempt}"
        proc = subprocess.Popen([sys.executable, "-c", WRITER_SCRIPT, str(bag), str(pathlib.Path(__file__).parent)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        flushed = 0
        try:
            with deadline(30, "the writer process"):
                target = 150 + 97 * attempt
                while flushed < target:
                    line = proc.stdout.readline()
                    assert line, proc.stderr.read()
                    flushed = int(line)
            time.sleep(0.005 * attempt)  # kill at a different moment of the writing each time
            proc.kill()
        finally:
            proc.kill()
            proc.communicate(timeout=30)
        info = run_cli("info", str(bag))
        assert info.returncode == 3 and "truncated, run bag.sh repair" in info.stderr, info.stderr
        assert "Traceback" not in info.stderr
        start = time.monotonic()
        result = run_cli("repair", str(bag), "--json")
        assert result.returncode in (0, 3), result.stdout + result.stderr
        report = json.loads(result.stdout)
        n = report["message_count"]
        gen = endless_messages()
        expected = [next(gen) for _ in range(n)]
        check_repaired(tmp_path / f"bag{attempt}.repaired", expected, same_bytes=False)
        assert n >= flushed
        assert report["lost"] == (result.returncode == 3)
        after = run_cli("info", str(tmp_path / f"bag{attempt}.repaired"))
        assert after.returncode == 0 and "truncated" not in after.stderr
        results.append((flushed, n, result.returncode, round(time.monotonic() - start, 2)))
    print("flushed, salvaged, exit, repair wall s:", results)


# -- the command line --------------------------------------------------------------------------

def test_repair_help_exits_0():
    result = run_cli("repair", "--help")
    assert result.returncode == 0 and result.stdout.startswith("Usage: bag.sh repair")
    for needle in ("--out DIR", "--in-place", "BAG.repaired", "Exit status: 0", "3 repaired, something was dropped"):
        assert needle in result.stdout, needle
    top = run_cli("--help")
    assert top.returncode == 0 and "repair" in top.stdout


@pytest.mark.parametrize("args, needle", [
    (("repair",), "BAG"),
    (("repair", "x", "--bogus"), "--bogus"),
    (("repair", "x", "--out"), "--out"),
    (("repair", "x", "--out", "y", "--in-place"), "not allowed with"),
])
def test_repair_bad_arguments_exit_2(args, needle):
    result = run_cli(*args)
    assert result.returncode == 2, (result.stdout, result.stderr)
    assert needle in result.stderr and "Traceback" not in result.stderr


def test_repair_of_no_bag_exits_2_naming_it(tmp_path):
    (tmp_path / "plain_file").write_text("x")
    (tmp_path / "empty_dir").mkdir()
    (tmp_path / "not_mcap").mkdir()
    (tmp_path / "not_mcap" / "x_0.mcap").write_bytes(b"PK\x03\x04 a zip file, not an MCAP")
    cases = {"missing": "no such bag directory", "plain_file": "not a bag directory", "empty_dir": "no .mcap",
             "not_mcap": "not an MCAP file"}
    for name, needle in cases.items():
        result = run_cli("repair", str(tmp_path / name))
        assert result.returncode == 2, (name, result.stdout, result.stderr)
        assert str(tmp_path / name) in result.stderr and needle in result.stderr and "Traceback" not in result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty_dir", "not_mcap", "plain_file"]


def test_existing_output_is_refused_and_nothing_is_left_behind(mission, tmp_path):
    bag, _ = mission
    (tmp_path / "taken").mkdir()
    result = run_cli("repair", str(bag), "--out", str(tmp_path / "taken"))
    assert result.returncode == 2 and str(tmp_path / "taken") in result.stderr and "exists" in result.stderr
    assert list((tmp_path / "taken").iterdir()) == []


def test_an_error_while_writing_leaves_no_half_written_bag(mission, tmp_path, monkeypatch):
    bag, _ = mission
    before = tree_digest(bag)

    def disk_full(*args, **kwargs):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(bag_repair, "write_metadata_yaml", disk_full)
    with pytest.raises(OSError, match="No space"):
        repair_bag(bag, tmp_path / "out")
    assert list(tmp_path.iterdir()) == [] and tree_digest(bag) == before
    from glider_bag import cli
    assert cli.main(["repair", str(bag), "--out", str(tmp_path / "out")]) == 1
    assert list(tmp_path.iterdir()) == []


def test_in_place_keeps_the_original(mission, tmp_path):
    bag, written = mission
    killed = killed_copy(bag, tmp_path / "run", keep=len(next(bag.glob("*.mcap")).read_bytes()) // 2)
    before = tree_digest(killed)
    result = run_cli("repair", str(killed), "--in-place")
    assert result.returncode == 3, result.stderr
    assert tree_digest(tmp_path / "run.orig") == before
    n = bag_info(killed).message_count
    check_repaired(killed, written[:n])
    again = run_cli("repair", str(killed), "--in-place")  # BAG.orig exists: refused
    assert again.returncode == 2 and "run.orig" in again.stderr


def test_chunks_without_crc_are_accepted_and_a_bad_crc_is_dropped(tmp_path):
    """CRCs are verified where present (mcap files may have none)."""
    bag = tmp_path / "nocrc"
    bag.mkdir()
    data = serialize_message(GliderState(glider_id=1, step_index=3))
    definition = message_definition("glider_msgs/msg/GliderState").encode()
    for name, crcs in (("nocrc", False), ("crc", True)):
        d = tmp_path / name
        d.mkdir(exist_ok=True)
        with open(d / f"{name}_0.mcap", "wb") as f:
            w = Writer(f, chunk_size=200, compression=CompressionType.NONE, enable_crcs=crcs)
            w.start(profile="ros2", library="test")
            sid = w.register_schema("glider_msgs/msg/GliderState", "ros2msg", definition)
            cid = w.register_channel("/s", "cdr", sid, {"offered_qos_profiles": ""})
            for k in range(20):
                w.add_message(cid, log_time=k, data=data, publish_time=k, sequence=k)
            w.finish()
    for name in ("nocrc", "crc"):
        path = tmp_path / name / f"{name}_0.mcap"
        raw = bytearray(path.read_bytes())
        chunks = [o for o, op, _ in top_level_records(bytes(raw)) if op == 0x06]
        per_chunk = chunk_message_count(bytes(raw), chunks[1])
        raw[chunks[1] + 9 + 28 + 4 + 8 + 30] ^= 0x01  # a byte of the 2nd chunk's message data (compression "")
        path.write_bytes(bytes(raw))
        report = repair_bag(tmp_path / name, tmp_path / f"{name}.out")
        if name == "nocrc":  # not detectable: the flipped message is kept as it is
            assert not report.lost and report.message_count == 20
        else:
            assert report.lost and report.files[0].chunks_dropped == 1
            assert report.message_count == 20 - per_chunk and report.files[0].messages_dropped_known == per_chunk


def test_repair_time_for_a_300_step_bag(tmp_path):
    """Figure for docs/reliability.md: repair of a killed 300-step bag the size of a 5-glider mission's
    (35 messages a step, ~10500 messages; the recorder's 1 MiB zstd chunks), run as bag.sh does."""
    bag = tmp_path / "long"
    topics = ["/clock"] + [f"/glider_{g}/{kind}" for g in range(1, 6)
                           for kind in ("state", "fix", "command", "report", "plan", "inbox", "events")][:34]
    state_def = message_definition("glider_msgs/msg/GliderState")
    w = BagWriter(bag, compression="zstd", custom_data=MISSION_METADATA)
    for name in topics:
        type_name = "rosgraph_msgs/msg/Clock" if name == "/clock" else "glider_msgs/msg/GliderState"
        w.add_topic(name, type_name, message_definition(type_name) if name == "/clock" else state_def,
                    offered_qos_profiles_yaml([RELIABLE]))
    w.add_metadata("glider_mission", MISSION_METADATA)
    payloads = {name: [serialize_message(step_message("/clock" if name == "/clock" else "/glider_1/state", k))
                       for k in range(300)] for name in topics[:2]}
    for k in range(300):
        t = T0_NS + k * DT_NS
        for name in topics:
            w.write(name, t, t, payloads["/clock" if name == "/clock" else topics[1]][k])
    w.flush()  # what the recorder's flush timer leaves on disk; then "killed" (never closed)
    size = next(bag.glob("*.mcap")).stat().st_size
    start = time.monotonic()
    result = run_cli("repair", str(bag), "--json")
    elapsed = time.monotonic() - start
    assert result.returncode == 0, result.stdout + result.stderr
    report = json.loads(result.stdout)
    print(f"300 steps, {report['message_count']} messages, {size} bytes: bag.sh repair {elapsed:.2f} s wall, "
          f"{report['seconds']:.2f} s in repair_bag")
    assert report["message_count"] == 300 * 35 and report["lost"] is False
    assert elapsed < 30


def test_iter_messages_and_info_of_a_killed_bag_are_clean(mission, tmp_path):
    bag, _ = mission
    killed = killed_copy(bag, tmp_path / "k", keep=1000)
    with pytest.raises(BagTruncatedError, match="truncated, run `bag.sh repair`"):
        list(iter_messages(killed))
    assert bag_info(killed).truncated
