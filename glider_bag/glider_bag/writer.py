"""A rosbag2 (Jazzy) bag writer: one MCAP file plus metadata.yaml (core: no rclpy).

The bag is a directory, as ``ros2 bag record -s mcap`` leaves it:

    <bag>/<bag name>_0.mcap   MCAP, profile ``ros2``: per type a schema (encoding ``ros2msg``, the
                              full definition of bag/schema.py), per topic a channel (encoding
                              ``cdr``, metadata ``offered_qos_profiles`` and ``topic_type_hash``),
                              the messages (CDR bytes as received; log time = simulated time)
                              in chunks, MCAP metadata records and attachments, and at the end
                              the summary (statistics, chunk indexes) and footer.
    <bag>/metadata.yaml       ``rosbag2_bagfile_information`` version 9 (Jazzy), written by
                              close(): counts, times and topics equal the MCAP statistics.

Durability: every completed chunk is written and fsync'ed at once, as are metadata records
and attachments; flush() closes the open chunk early. A process killed (SIGKILL) loses at
most the open chunk, and leaves an MCAP without summary and footer ("truncated"; no
metadata.yaml), which ``bag.sh repair`` (bag/repair.py) finishes. Every chunk carries the CRC
of its uncompressed records, every attachment its CRC, the data-end record the CRC of the
whole data section, the footer that of the summary, so damage is detected, not read as data.

Every public method takes one lock, so subscription callbacks on several executor threads
may write concurrently.
"""

from __future__ import annotations

import os
import pathlib
import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version

import yaml
from mcap.writer import CompressionType, Writer

METADATA_FILE = "metadata.yaml"
METADATA_VERSION = 9  # rosbag2 Jazzy
ROS_DISTRO = "jazzy"
STORAGE_IDENTIFIER = "mcap"
PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
# rosbag2 keeps its own BagMetadata in an MCAP metadata record of this name.
ROSBAG2_METADATA_RECORD = "rosbag2"
# libyaml's loader when PyYAML has it (10x faster on a bag's many QoS strings), else the pure-Python one.
YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
DEFAULT_CHUNK_SIZE = 1024 * 1024

# QoS policy values as rosbag2 >= metadata version 9 writes them (rmw_qos_*_policy_to_str).
HISTORY_VALUES = ("system_default", "keep_last", "keep_all", "unknown")
RELIABILITY_VALUES = ("system_default", "reliable", "best_effort", "unknown", "best_available")
DURABILITY_VALUES = ("system_default", "transient_local", "volatile", "unknown", "best_available")
LIVELINESS_VALUES = ("system_default", "automatic", "manual_by_topic", "unknown", "best_available")
# RMW_DURATION_INFINITE (INT64_MAX ns) as rosbag2 writes it: {sec: 9223372036, nsec: 854775807}.
INFINITE_DURATION = {"sec": 9223372036, "nsec": 854775807}
_QOS_KEYS = ("history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
             "liveliness_lease_duration", "avoid_ros_namespace_conventions")


class BagError(Exception):
    """A bag cannot be written as asked."""


class BagExistsError(BagError, FileExistsError):
    """The bag directory exists already (a bag is never overwritten)."""


def _library() -> str:
    try:
        mcap_version = version("mcap")
    except PackageNotFoundError:  # pragma: no cover
        mcap_version = "unknown"
    return f"glider_bag.writer; mcap-python/{mcap_version}"


def _check_duration(name: str, value) -> dict:
    if not (isinstance(value, Mapping) and set(value) == {"sec", "nsec"}
            and all(isinstance(value[k], int) and value[k] >= 0 for k in ("sec", "nsec"))):
        raise ValueError(f"QoS {name}: must be {{sec: int >= 0, nsec: int >= 0}}, got {value!r}")
    return {"sec": int(value["sec"]), "nsec": int(value["nsec"])}


def qos_profile_dict(*, history: str = "unknown", depth: int = 0, reliability: str, durability: str,
                     deadline: Mapping | None = None, lifespan: Mapping | None = None,
                     liveliness: str = "automatic", liveliness_lease_duration: Mapping | None = None,
                     avoid_ros_namespace_conventions: bool = False) -> dict:
    """One offered QoS profile in rosbag2's version-9 form (checked; durations default to infinite)."""
    for name, value, allowed in (("history", history, HISTORY_VALUES), ("reliability", reliability, RELIABILITY_VALUES),
                                 ("durability", durability, DURABILITY_VALUES),
                                 ("liveliness", liveliness, LIVELINESS_VALUES)):
        if value not in allowed:
            raise ValueError(f"QoS {name} {value!r}: allowed {', '.join(allowed)}")
    if not isinstance(depth, int) or depth < 0:
        raise ValueError(f"QoS depth {depth!r}: must be an integer >= 0")
    return {
        "history": history,
        "depth": int(depth),
        "reliability": reliability,
        "durability": durability,
        "deadline": _check_duration("deadline", deadline if deadline is not None else INFINITE_DURATION),
        "lifespan": _check_duration("lifespan", lifespan if lifespan is not None else INFINITE_DURATION),
        "liveliness": liveliness,
        "liveliness_lease_duration": _check_duration(
            "liveliness_lease_duration",
            liveliness_lease_duration if liveliness_lease_duration is not None else INFINITE_DURATION),
        "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions),
    }


def offered_qos_profiles_yaml(profiles: Sequence[Mapping]) -> str:
    """The MCAP channel's ``offered_qos_profiles`` string: a YAML sequence of version-9 profiles
    ('' for none), as rosbag2's ``serialize_rclcpp_qos_vector`` dumps it."""
    checked = [qos_profile_dict(**dict(p)) for p in profiles]
    if not checked:
        return ""
    return yaml.safe_dump(checked, sort_keys=False, default_flow_style=False).rstrip("\n")


def parse_offered_qos_profiles(text: str) -> list[dict]:
    """The profiles of an ``offered_qos_profiles`` string ('' -> [])."""
    if not text.strip():
        return []
    loaded = yaml.load(text, Loader=YAML_LOADER)
    if not isinstance(loaded, list) or not all(isinstance(p, dict) and set(_QOS_KEYS) <= set(p) for p in loaded):
        raise ValueError(f"offered_qos_profiles is not a YAML sequence of QoS profiles: {text[:200]!r}")
    return loaded


@dataclass
class _Topic:
    name: str
    type_name: str
    channel_id: int
    offered_qos_profiles: list[dict]
    type_description_hash: str
    message_count: int = 0


@dataclass(frozen=True)
class BagSummary:
    """What close() wrote: the bag directory, its MCAP file and the counts of metadata.yaml."""

    directory: pathlib.Path
    mcap_path: pathlib.Path
    message_count: int
    topic_message_counts: dict[str, int] = field(default_factory=dict)
    starting_time_ns: int = 0
    duration_ns: int = 0


def _fsync_dir(path: pathlib.Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _check_str_map(what: str, data: Mapping) -> dict[str, str]:
    if not isinstance(data, Mapping) or not all(isinstance(k, str) and isinstance(v, str) for k, v in data.items()):
        raise TypeError(f"{what}: must map str to str, got {data!r}")
    return dict(data)


@dataclass(frozen=True)
class TopicCount:
    """One entry of metadata.yaml's topics_with_message_count."""

    name: str
    type_name: str
    serialization_format: str
    offered_qos_profiles: list[dict]
    type_description_hash: str
    message_count: int


def bag_metadata(relative_file_paths: Sequence[str], topics: Sequence[TopicCount], *, start_ns: int | None,
                 end_ns: int, custom_data: Mapping[str, str], file_counts: Sequence[tuple[int | None, int, int]] = ()
                 ) -> dict:
    """The rosbag2 Jazzy BagMetadata (metadata.yaml's body) of a bag: topics sorted by name;
    ``start_ns`` None when there is no message. ``file_counts`` gives per file (start_ns or None,
    end_ns, message_count); by default the single file holds everything."""
    start = start_ns if start_ns is not None else 0
    duration = end_ns - start if start_ns is not None else 0
    total = sum(t.message_count for t in topics)
    if not file_counts:
        file_counts = [(start_ns, end_ns, total)] * len(relative_file_paths)
    files = []
    for path, (f_start, f_end, f_count) in zip(relative_file_paths, file_counts):
        files.append({"path": str(path), "starting_time": {"nanoseconds_since_epoch": f_start or 0},
                      "duration": {"nanoseconds": f_end - f_start if f_start is not None else 0},
                      "message_count": int(f_count)})
    return {
        "version": METADATA_VERSION,
        "storage_identifier": STORAGE_IDENTIFIER,
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": total,
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.name, "type": t.type_name, "serialization_format": t.serialization_format,
                                "offered_qos_profiles": list(t.offered_qos_profiles),
                                "type_description_hash": t.type_description_hash},
             "message_count": int(t.message_count)}
            for t in sorted(topics, key=lambda t: t.name)],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [str(p) for p in relative_file_paths],
        "files": files,
        "custom_data": dict(custom_data),
        "ros_distro": ROS_DISTRO,
    }


def write_metadata_yaml(directory: pathlib.Path, metadata: dict) -> None:
    """metadata.yaml atomically: a temporary file, fsync'ed, renamed, the directory fsync'ed."""
    text = yaml.safe_dump({"rosbag2_bagfile_information": metadata}, sort_keys=False, default_flow_style=False)
    target = directory / METADATA_FILE
    tmp = directory / f".{METADATA_FILE}.tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, target)
    _fsync_dir(directory)


class BagWriter:
    """Writes one rosbag2 directory (MCAP storage). See the module docstring for the layout.

    ``compression`` is the MCAP chunk compression ('zstd', 'lz4' or 'none'); it is internal
    to the MCAP file, so metadata.yaml's compression_format/compression_mode stay '' (those
    name rosbag2's own file/message compression). ``custom_data`` goes into metadata.yaml.
    """

    def __init__(self, directory: os.PathLike | str, *, chunk_size: int = DEFAULT_CHUNK_SIZE,
                 compression: str = "zstd", custom_data: Mapping[str, str] | None = None):
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression {compression!r}: allowed {', '.join(COMPRESSIONS)}")
        if not isinstance(chunk_size, int) or chunk_size < 1:
            raise ValueError(f"chunk_size {chunk_size!r}: must be an integer >= 1 (bytes)")
        self._custom_data = _check_str_map("custom_data", custom_data or {})
        self.directory = pathlib.Path(directory)
        if self.directory.exists() or self.directory.is_symlink():
            raise BagExistsError(f"bag directory {self.directory} exists already; a bag is never overwritten "
                                 "(choose another directory or remove it)")
        self.directory.mkdir(parents=True)
        _fsync_dir(self.directory.parent)
        self.mcap_path = self.directory / f"{self.directory.name}_0.mcap"
        self._lock = threading.Lock()
        self._file = open(self.mcap_path, "xb")
        self._synced_position = 0
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=COMPRESSIONS[compression],
                             enable_crcs=True, enable_data_crcs=True)  # chunk, attachment, summary, data CRCs
        self._writer.start(profile=PROFILE, library=_library())
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, _Topic] = {}
        self._message_count = 0
        self._start_ns: int | None = None
        self._end_ns = 0
        self._closed = False
        self._summary: BagSummary | None = None
        # A first rosbag2 record, so that a bag cut short (no closing record) still tells
        # rosbag2's reader it is version 9 (how to read the channels' offered_qos_profiles).
        self._writer.add_metadata(ROSBAG2_METADATA_RECORD, {
            "serialized_metadata": yaml.safe_dump(self._bag_metadata(), sort_keys=False),
            "ROS_DISTRO": ROS_DISTRO})
        self._sync()

    # -- writing ---------------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f"bag {self.directory} is closed")

    def _sync(self) -> None:
        """Flush what the MCAP writer handed to the file, and fsync it, if anything new."""
        if self._file.tell() != self._synced_position:
            self._file.flush()
            os.fsync(self._file.fileno())
            self._synced_position = self._file.tell()

    def add_topic(self, name: str, type_name: str, message_definition: str, offered_qos_profiles_yaml: str, *,
                  type_description_hash: str = "") -> None:
        """Register a topic: its type ('pkg/msg/Type'), the full ros2msg definition (bag/schema.py),
        and the publishers' offered QoS profiles (offered_qos_profiles_yaml(); '' for none)."""
        if not isinstance(name, str) or not name.startswith("/"):
            raise ValueError(f"topic name {name!r}: must be an absolute ROS name")
        if type_name.count("/") != 2:
            raise ValueError(f"type name {type_name!r}: must be 'pkg/msg/Type'")
        profiles = parse_offered_qos_profiles(offered_qos_profiles_yaml)
        with self._lock:
            self._check_open()
            if name in self._topics:
                raise ValueError(f"topic {name} is already in the bag (type {self._topics[name].type_name})")
            schema_id = self._schemas.get(type_name)
            if schema_id is None:
                schema_id = self._writer.register_schema(type_name, SCHEMA_ENCODING, message_definition.encode())
                self._schemas[type_name] = schema_id
            channel_id = self._writer.register_channel(name, MESSAGE_ENCODING, schema_id, {
                "offered_qos_profiles": offered_qos_profiles_yaml, "topic_type_hash": type_description_hash})
            self._topics[name] = _Topic(name, type_name, channel_id, profiles, type_description_hash)
            self._sync()

    def write(self, topic: str, log_time_ns: int, publish_time_ns: int, cdr_bytes: bytes, *, sequence: int = 0) -> None:
        """Append one message (CDR bytes) of a registered topic."""
        if log_time_ns < 0 or publish_time_ns < 0:
            raise ValueError(f"times must be >= 0 ns, got log {log_time_ns}, publish {publish_time_ns}")
        with self._lock:
            self._check_open()
            entry = self._topics.get(topic)
            if entry is None:
                raise KeyError(f"topic {topic} is not in the bag; add_topic() it first")
            self._writer.add_message(entry.channel_id, log_time=int(log_time_ns), data=bytes(cdr_bytes),
                                     publish_time=int(publish_time_ns), sequence=int(sequence))
            entry.message_count += 1
            self._message_count += 1
            self._start_ns = log_time_ns if self._start_ns is None else min(self._start_ns, log_time_ns)
            self._end_ns = max(self._end_ns, log_time_ns)
            # Only a completed chunk reaches the file: fsync it at once.
            self._sync()

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """An MCAP metadata record (e.g. 'glider_mission': scenario, seed, git revision, versions)."""
        data = _check_str_map(f"metadata {name!r}", data)
        if name == ROSBAG2_METADATA_RECORD:
            raise ValueError(f"metadata name {name!r} is rosbag2's own")
        with self._lock:
            self._check_open()
            self._writer.add_metadata(name, data)
            self._sync()

    def add_attachment(self, name: str, media_type: str, data: bytes, *, log_time_ns: int = 0,
                       create_time_ns: int = 0) -> None:
        """An MCAP attachment (e.g. the scenario YAML)."""
        with self._lock:
            self._check_open()
            self._writer.add_attachment(create_time=int(create_time_ns), log_time=int(log_time_ns), name=name,
                                        media_type=media_type, data=bytes(data))
            self._sync()

    def flush(self) -> None:
        """Close the open chunk now and fsync it (a kill after this loses nothing written so far)."""
        with self._lock:
            self._check_open()
            self._writer.flush()
            self._sync()

    # -- state -----------------------------------------------------------------------------

    @property
    def closed(self) -> bool:
        return self._closed

    def topic_names(self) -> list[str]:
        with self._lock:
            return sorted(self._topics)

    def message_counts(self) -> dict[str, int]:
        with self._lock:
            return {name: t.message_count for name, t in sorted(self._topics.items())}

    # -- closing ---------------------------------------------------------------------------

    def _bag_metadata(self) -> dict:
        """The rosbag2 BagMetadata of what has been written so far (metadata.yaml's body)."""
        return bag_metadata(
            [self.mcap_path.name],
            [TopicCount(t.name, t.type_name, MESSAGE_ENCODING, t.offered_qos_profiles, t.type_description_hash,
                        t.message_count) for t in self._topics.values()],
            start_ns=self._start_ns, end_ns=self._end_ns, custom_data=self._custom_data)

    def close(self) -> BagSummary:
        """Finish the MCAP (last chunk, summary, footer), fsync it, then write metadata.yaml
        (atomically: a temporary file renamed). Closing twice returns the same summary."""
        with self._lock:
            if self._closed:
                assert self._summary is not None
                return self._summary
            metadata = self._bag_metadata()
            self._writer.add_metadata(ROSBAG2_METADATA_RECORD,
                                      {"serialized_metadata": yaml.safe_dump(metadata, sort_keys=False)})
            self._writer.finish()
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
            write_metadata_yaml(self.directory, metadata)
            self._closed = True
            self._summary = BagSummary(
                directory=self.directory, mcap_path=self.mcap_path, message_count=self._message_count,
                topic_message_counts={name: t.message_count for name, t in sorted(self._topics.items())},
                starting_time_ns=metadata["starting_time"]["nanoseconds_since_epoch"],
                duration_ns=metadata["duration"]["nanoseconds"])
            return self._summary

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
