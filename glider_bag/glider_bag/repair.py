"""Repairing a bag whose recorder was killed, or whose file is damaged (core: no rclpy).

``repair_bag(BAG)`` reads every MCAP file of the bag in file order, record by record, and
writes what is intact into a new, complete, indexed bag (by default ``BAG.repaired`` next to
it; ``out=``; ``in_place=True`` replaces BAG and keeps the original as ``BAG.orig``):

- kept: the header's profile, every schema and channel (with its metadata:
  ``offered_qos_profiles``, ``topic_type_hash``), every message of every intact chunk (and of
  messages outside chunks), in file order with their log/publish times and sequence numbers,
  the MCAP metadata records (``glider_mission``: scenario, seed, revision, versions; the first
  ``rosbag2`` record), the attachments; a new closing ``rosbag2`` record and a new
  ``metadata.yaml`` (rosbag2 Jazzy, version 9) whose counts are the new file's statistics.
- dropped, and counted (``RepairReport.lost``, exit 3 of ``bag.sh repair``): an incomplete
  record at the end of the file (what SIGKILL leaves, a cut), a chunk whose CRC, size or
  compressed data is wrong, a record that does not parse to exactly its own length, a record
  of an unknown opcode, an attachment whose CRC is wrong, messages whose channel was lost.
  The summary (indexes, statistics) is not copied but rebuilt, so losing it loses nothing.

The file is read with our own framing (opcode, length; a length beyond the end of the file is
a cut) and each record is parsed by the mcap library's records API (``mcap.records``) from a
bounded buffer that refuses short reads: ``mcap.stream_reader.StreamReader`` trusts length
fields (a short read is silently accepted, a corrupt length may make it allocate gigabytes)
and its non-seeking ``make_reader`` yields nothing in log-time order on a file without
summary. Every step consumes at least one record header, so a damaged file never hangs it;
memory is bounded by the file size plus one decompressed chunk.

The output is written into a temporary directory next to its destination, fsync'ed and then
renamed: it is either complete or absent; the input is never modified (unless in_place, and
then only by two renames).
"""

from __future__ import annotations

import io
import os
import pathlib
import shutil
import struct
import tempfile
import time
import zlib
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version

import yaml
from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.records import (Attachment, AttachmentIndex, Channel, Chunk, ChunkIndex, DataEnd, Footer, Header,
                          Message, MessageIndex, Metadata, MetadataIndex, Schema, Statistics, SummaryOffset)
from mcap.stream_reader import get_chunk_data_stream
from mcap.writer import CompressionType, Writer

from glider_bag.reader import MCAP_MAGIC, BagNotFoundError, _check_directory, _load_metadata_yaml, _mcap_files
from glider_bag.writer import (DEFAULT_CHUNK_SIZE, ROSBAG2_METADATA_RECORD, YAML_LOADER, BagExistsError,
                               TopicCount, _fsync_dir, bag_metadata,
                               parse_offered_qos_profiles, write_metadata_yaml)

RECORD_HEADER = 9  # opcode (1) + length (8)
FOOTER_LENGTH = 20
# A chunk claiming more than this uncompressed is damaged (the recorder's chunks are 1 MiB).
MAX_UNCOMPRESSED_CHUNK = 1 << 31
# Records that only index or summarise the data: rebuilt, so dropping them loses nothing.
INDEX_OPCODES = {Opcode.MESSAGE_INDEX, Opcode.CHUNK_INDEX, Opcode.ATTACHMENT_INDEX, Opcode.METADATA_INDEX,
                 Opcode.STATISTICS, Opcode.SUMMARY_OFFSET, Opcode.DATA_END, Opcode.FOOTER}
COMPRESSION_TYPES = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "": CompressionType.NONE}


class NotAnMcapError(BagNotFoundError):
    """A bag's file does not start with the MCAP magic: not an MCAP file at all."""


class _Damaged(Exception):
    """A record that does not parse as its opcode says."""


class _Bounded(io.BytesIO):
    """A record's bytes; a read past its end is damage, never a silently short read."""

    def read(self, n: int | None = -1) -> bytes:
        if n is None or n < 0:
            raise _Damaged("negative length")
        data = super().read(n)
        if len(data) != n:
            raise _Damaged(f"a field runs {n - len(data)} bytes past the end of the record")
        return data


def _opcode_name(opcode: int) -> str:
    try:
        return Opcode(opcode).name.lower()
    except ValueError:
        return f"opcode 0x{opcode:02x}"


_MESSAGE_FIXED = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_READERS = {
    Opcode.HEADER: Header.read, Opcode.FOOTER: Footer.read, Opcode.SCHEMA: Schema.read,
    Opcode.CHANNEL: Channel.read, Opcode.CHUNK: Chunk.read, Opcode.MESSAGE_INDEX: MessageIndex.read,
    Opcode.CHUNK_INDEX: ChunkIndex.read, Opcode.ATTACHMENT: Attachment.read,
    Opcode.ATTACHMENT_INDEX: AttachmentIndex.read, Opcode.STATISTICS: Statistics.read,
    Opcode.METADATA: Metadata.read, Opcode.METADATA_INDEX: MetadataIndex.read,
    Opcode.SUMMARY_OFFSET: SummaryOffset.read, Opcode.DATA_END: DataEnd.read,
}


def parse_record(opcode: int, body: bytes):
    """The mcap.records object of one record body (without opcode and length), parsed from a
    bounded buffer; it must consume the body exactly. Raises _Damaged."""
    if opcode == Opcode.MESSAGE:  # the hot path: what Message.read does, without a stream per message
        if len(body) < _MESSAGE_FIXED.size:
            raise _Damaged(f"a message record of {len(body)} bytes (at least {_MESSAGE_FIXED.size})")
        channel_id, sequence, log_time, publish_time = _MESSAGE_FIXED.unpack_from(body)
        return Message(channel_id=channel_id, log_time=log_time, data=body[_MESSAGE_FIXED.size:],
                       publish_time=publish_time, sequence=sequence)
    stream = ReadDataStream(_Bounded(body))
    try:
        if opcode in _READERS:
            record = _READERS[opcode](stream)
        else:
            raise _Damaged(f"unknown {_opcode_name(opcode)}")
    except _Damaged:
        raise
    except (EndOfFile, struct.error, UnicodeDecodeError, ValueError, OverflowError, MemoryError) as err:
        raise _Damaged(f"{type(err).__name__}: {err}") from err
    if stream.count != len(body):
        raise _Damaged(f"parses to {stream.count} of its {len(body)} bytes")
    if opcode == Opcode.ATTACHMENT:
        stored = struct.unpack_from("<I", body, len(body) - 4)[0]
        if stored and zlib.crc32(body[:-4]) != stored:
            raise _Damaged("attachment CRC mismatch")
    return record


def split_records(data: bytes):
    """(offset, opcode, body) of each record in ``data`` (a chunk's records); raises _Damaged
    if a record runs past the end."""
    pos = 0
    while pos < len(data):
        if len(data) - pos < RECORD_HEADER:
            raise _Damaged(f"{len(data) - pos} stray bytes at the end of the chunk")
        opcode, length = struct.unpack_from("<BQ", data, pos)
        if length > len(data) - pos - RECORD_HEADER:
            raise _Damaged(f"a {_opcode_name(opcode)} record at chunk offset {pos} runs past the chunk")
        yield pos, opcode, data[pos + RECORD_HEADER: pos + RECORD_HEADER + length]
        pos += RECORD_HEADER + length


def chunk_records(chunk: Chunk) -> list:
    """The schemas, channels and messages of a chunk, all or nothing: raises _Damaged if its
    data does not decompress to its size, fails its CRC, or holds a record that does not parse."""
    if chunk.compression not in COMPRESSION_TYPES:
        raise _Damaged(f"unknown chunk compression {chunk.compression[:40]!r}")
    if chunk.uncompressed_size > MAX_UNCOMPRESSED_CHUNK:
        raise _Damaged(f"uncompressed size {chunk.uncompressed_size} is implausible")
    try:
        stream, size = get_chunk_data_stream(chunk, validate_crc=True)
        data = stream.read(size) if size else b""
    except _Damaged:
        raise
    except Exception as err:  # noqa: BLE001 - zstd/lz4 errors, CRCValidationError, ...
        raise _Damaged(f"{type(err).__name__}: {err}") from err
    if len(data) != chunk.uncompressed_size and not chunk.uncompressed_crc:
        # With a CRC (checked above) the data is right whatever the size field says.
        raise _Damaged(f"decompresses to {len(data)} bytes, not its {chunk.uncompressed_size} (and has no CRC)")
    records = []
    for offset, opcode, body in split_records(data):
        if opcode not in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE):
            raise _Damaged(f"a {_opcode_name(opcode)} record inside the chunk (offset {offset})")
        records.append(parse_record(opcode, body))
    return records


# -- the report ----------------------------------------------------------------------------

@dataclass
class FileReport:
    """What repair found in one MCAP file."""

    name: str
    size_bytes: int
    complete: bool = False             # ended with a footer and the closing magic
    messages: int = 0                  # written to the output
    chunks: int = 0                    # intact chunks read
    chunks_dropped: int = 0            # damaged chunks (CRC, size, data)
    messages_dropped_known: int = 0    # messages known lost (from the message indexes of dropped chunks, orphans)
    records_dropped: int = 0           # other damaged or unknown records of the data
    trailing_bytes_dropped: int = 0    # an incomplete record at the end (data, not index)
    index_bytes_dropped: int = 0       # an incomplete index/summary record at the end (rebuilt)
    data_crc_mismatch: bool = False    # the data-end CRC disagrees: some field no other CRC covers is damaged
    header_missing: bool = False       # the file ends before (or damages) its header record: nothing salvaged
    notes: list[str] = field(default_factory=list)

    @property
    def lost(self) -> bool:
        return bool(self.chunks_dropped or self.records_dropped or self.trailing_bytes_dropped
                    or self.messages_dropped_known or self.data_crc_mismatch or self.header_missing)

    def to_json_dict(self) -> dict:
        return {"name": self.name, "size_bytes": self.size_bytes, "complete": self.complete,
                "messages": self.messages, "chunks": self.chunks, "chunks_dropped": self.chunks_dropped,
                "messages_dropped_known": self.messages_dropped_known, "records_dropped": self.records_dropped,
                "trailing_bytes_dropped": self.trailing_bytes_dropped,
                "index_bytes_dropped": self.index_bytes_dropped, "data_crc_mismatch": self.data_crc_mismatch,
                "header_missing": self.header_missing,
                "notes": list(self.notes), "lost": self.lost}


@dataclass
class RepairReport:
    """What repair_bag() wrote: the output bag, its counts, and per input file what was dropped."""

    source: pathlib.Path
    output: pathlib.Path
    files: list[FileReport]
    topic_counts: dict[str, int]
    message_count: int
    seconds: float = 0.0
    problems: list[str] = field(default_factory=list)  # not losses: e.g. an unreadable old metadata.yaml

    @property
    def lost(self) -> bool:
        return any(f.lost for f in self.files)

    def to_json_dict(self) -> dict:
        return {"source": str(self.source), "output": str(self.output), "message_count": self.message_count,
                "topic_counts": dict(self.topic_counts), "lost": self.lost, "seconds": round(self.seconds, 3),
                "problems": list(self.problems),
                "files": [f.to_json_dict() for f in self.files]}


# -- one file ------------------------------------------------------------------------------

@dataclass
class _Topic:
    name: str
    type_name: str
    serialization_format: str
    offered_qos_profiles: list[dict]
    type_description_hash: str
    message_count: int = 0


@dataclass
class _Output:
    """The state of writing one output file."""

    writer: Writer | None = None
    profile: str = ""
    compression: str | None = None
    schemas: dict[int, tuple[Schema, int]] = field(default_factory=dict)     # input id -> (schema, output id)
    channels: dict[int, tuple[Channel, int]] = field(default_factory=dict)   # input id -> (channel, output id)
    first_rosbag2: Metadata | None = None
    start_ns: int | None = None
    end_ns: int = 0
    messages: int = 0
    counts: dict[int, int] = field(default_factory=dict)                     # output channel id -> count
    pending: list = field(default_factory=list)   # metadata/attachments seen before the first chunk


def _repair_library() -> str:
    try:
        mcap_version = version("mcap")
    except PackageNotFoundError:  # pragma: no cover
        mcap_version = "unknown"
    return f"glider_bag.repair; mcap-python/{mcap_version}"


class _FileRepair:
    def __init__(self, source: pathlib.Path, target: pathlib.Path, report: FileReport, topics: dict[str, _Topic],
                 problems: list[str]):
        self.source, self.target, self.report, self.topics, self.problems = source, target, report, topics, problems
        self.out = _Output()
        self._file = None
        self.statistics: Statistics | None = None
        self.dropped_chunk_pending = False  # message indexes that follow a dropped chunk count its messages
        self.after_data_end = False  # in the summary section: damage there loses nothing (it is rebuilt)

    # -- writer ------------------------------------------------------------------------------

    def _writer(self) -> Writer:
        if self.out.writer is None:
            self._file = open(self.target, "xb")
            known = self.out.compression if self.out.compression is not None else "zstd"
            compression = COMPRESSION_TYPES.get(known, CompressionType.ZSTD)
            self.out.writer = Writer(self._file, chunk_size=DEFAULT_CHUNK_SIZE, compression=compression,
                                     enable_crcs=True, enable_data_crcs=True)
            self.out.writer.start(profile=self.out.profile, library=_repair_library())
            for kind, record in self.out.pending:
                self._emit(kind, record)
            self.out.pending.clear()
        return self.out.writer

    def _emit(self, kind: str, record) -> None:
        """A metadata record or attachment; kept back until the first chunk tells the compression."""
        if self.out.writer is None:
            self.out.pending.append((kind, record))
        elif kind == "metadata":
            self.out.writer.add_metadata(record.name, dict(record.metadata))
        else:
            self.out.writer.add_attachment(create_time=record.create_time, log_time=record.log_time,
                                           name=record.name, media_type=record.media_type, data=record.data)

    def _schema(self, schema: Schema) -> None:
        known = self.out.schemas.get(schema.id)
        if known is not None:
            if (known[0].name, known[0].encoding, known[0].data) != (schema.name, schema.encoding, schema.data):
                self.problems.append(f"{self.source.name}: schema {schema.id} redefined differently; kept the first")
            return
        if schema.id == 0:
            self.report.records_dropped += 1
            self.report.notes.append("a schema with the reserved id 0 was dropped")
            return
        out_id = self._writer().register_schema(schema.name, schema.encoding, schema.data)
        self.out.schemas[schema.id] = (schema, out_id)

    def _channel(self, channel: Channel) -> None:
        known = self.out.channels.get(channel.id)
        if known is not None:
            old = known[0]
            if (old.topic, old.message_encoding, old.schema_id, old.metadata) != (
                    channel.topic, channel.message_encoding, channel.schema_id, channel.metadata):
                self.problems.append(f"{self.source.name}: channel {channel.id} redefined differently; kept the first")
            return
        if channel.schema_id and channel.schema_id not in self.out.schemas:
            self.report.records_dropped += 1
            self.report.notes.append(f"channel {channel.topic}: its schema {channel.schema_id} was lost; dropped")
            return
        schema_out = self.out.schemas[channel.schema_id][1] if channel.schema_id else 0
        out_id = self._writer().register_channel(channel.topic, channel.message_encoding, schema_out,
                                                 dict(channel.metadata))
        self.out.channels[channel.id] = (channel, out_id)
        schema = self.out.schemas[channel.schema_id][0] if channel.schema_id else None
        try:
            profiles = parse_offered_qos_profiles(channel.metadata.get("offered_qos_profiles", ""))
        except Exception as err:  # noqa: BLE001 - a foreign bag's odd QoS string: kept in the channel
            self.problems.append(f"topic {channel.topic}: offered_qos_profiles unreadable ({err}); "
                                 "metadata.yaml lists none")
            profiles = []
        if channel.topic not in self.topics:
            self.topics[channel.topic] = _Topic(channel.topic, schema.name if schema else "",
                                                channel.message_encoding, profiles,
                                                channel.metadata.get("topic_type_hash", ""))

    def _message(self, message: Message) -> None:
        entry = self.out.channels.get(message.channel_id)
        if entry is None:
            self.report.messages_dropped_known += 1
            return
        channel, out_id = entry
        self._writer().add_message(out_id, log_time=message.log_time, data=message.data,
                                   publish_time=message.publish_time, sequence=message.sequence)
        o = self.out
        o.messages += 1
        o.counts[out_id] = o.counts.get(out_id, 0) + 1
        o.start_ns = message.log_time if o.start_ns is None else min(o.start_ns, message.log_time)
        o.end_ns = max(o.end_ns, message.log_time)
        self.topics[channel.topic].message_count += 1
        self.report.messages += 1

    def _metadata(self, record: Metadata) -> None:
        if record.name == ROSBAG2_METADATA_RECORD:
            if self.out.first_rosbag2 is not None:
                return  # a later (closing) rosbag2 record: replaced by the new one at the end
            self.out.first_rosbag2 = record
        self._emit("metadata", record)

    def _attachment(self, record: Attachment) -> None:
        self._emit("attachment", record)

    # -- reading -----------------------------------------------------------------------------

    def run(self) -> None:
        size = self.report.size_bytes
        with open(self.source, "rb") as f:
            head = f.read(len(MCAP_MAGIC))
            if head != MCAP_MAGIC[:len(head)]:
                raise NotAnMcapError(f"{self.source}: not an MCAP file (it does not start with the MCAP magic)")
            if len(head) < len(MCAP_MAGIC):
                self.report.trailing_bytes_dropped += len(head)
                self.report.header_missing = True
                self.report.notes.append(f"the file ends inside the MCAP magic ({size} bytes): nothing to salvage")
                return
            pos = len(MCAP_MAGIC)
            first = True
            while pos < size:
                f.seek(pos)
                remaining = size - pos
                if remaining < RECORD_HEADER:
                    self._tail(f.read(remaining), pos, None, header=first)
                    return
                opcode, length = struct.unpack("<BQ", f.read(RECORD_HEADER))
                if length > remaining - RECORD_HEADER:
                    self._tail(bytes([opcode]), pos, length, header=first)
                    return
                body = f.read(length)
                end = pos + RECORD_HEADER + length
                if first:
                    first = False
                    if not self._header(opcode, body, pos):
                        return
                elif opcode == Opcode.FOOTER:
                    rest = f.read(len(MCAP_MAGIC) + 1)
                    if length == FOOTER_LENGTH and MCAP_MAGIC.startswith(rest):
                        if len(rest) < len(MCAP_MAGIC):
                            self.report.index_bytes_dropped += RECORD_HEADER + length + len(rest)
                            self.report.notes.append(f"the closing magic is cut ({len(rest)} of 8 bytes): "
                                                     "footer rebuilt")
                        else:
                            self.report.complete = True
                        return
                    self._damaged_record(opcode, pos, "a footer before the end of the file")
                else:
                    self._record(opcode, body, pos)
                pos = end
        if first:
            self.report.header_missing = True
            self.report.notes.append("the file ends after the MCAP magic, before the header: nothing to salvage")
        if not self.report.complete and not self.report.lost:
            self.report.notes.append(f"the file ends after a complete record at byte {size} (no footer): "
                                     "nothing lost")

    def _header(self, opcode: int, body: bytes, pos: int) -> bool:
        if opcode != Opcode.HEADER:
            self.report.header_missing = True
            self.report.notes.append(f"no header record at byte {pos} (a {_opcode_name(opcode)} record); "
                                     "nothing salvaged")
            return False
        try:
            header = parse_record(opcode, body)
        except _Damaged as err:
            self.report.header_missing = True
            self.report.notes.append(f"the header record is damaged ({err}); nothing salvaged")
            return False
        self.out.profile = header.profile
        return True

    def _tail(self, start: bytes, pos: int, length: int | None, header: bool = False) -> None:
        """An incomplete record from ``pos`` to the end of the file (``header``: the first one)."""
        n = self.report.size_bytes - pos
        self.report.header_missing = self.report.header_missing or header
        opcode = start[0] if start else None
        what = f"an incomplete {_opcode_name(opcode)} record" if opcode is not None else "an incomplete record"
        if opcode in INDEX_OPCODES or self.after_data_end:
            self.report.index_bytes_dropped += n
            self.report.notes.append(f"{what} ({n} bytes at byte {pos}) dropped: index/summary, rebuilt")
        else:
            self.report.trailing_bytes_dropped += n
            claim = f", {length} bytes long" if length is not None else ""
            self.report.notes.append(f"{what}{claim} at byte {pos}: its {n} bytes dropped (the file was cut there)")

    def _damaged_record(self, opcode: int, pos: int, why: str) -> None:
        if self.after_data_end and opcode != Opcode.CHUNK:
            self.report.notes.append(f"summary {_opcode_name(opcode)} record at byte {pos} dropped ({why}): rebuilt")
        elif opcode == Opcode.CHUNK:
            self.report.chunks_dropped += 1
            self.dropped_chunk_pending = True
            self.report.notes.append(f"chunk at byte {pos} dropped: {why}")
        else:
            self.report.records_dropped += 1
            self.report.notes.append(f"{_opcode_name(opcode)} record at byte {pos} dropped: {why}")

    def _record(self, opcode: int, body: bytes, pos: int) -> bool:
        """Copy one complete top-level record. False if it was damaged (dropped and counted)."""
        try:
            record = parse_record(opcode, body)
            inner = chunk_records(record) if opcode == Opcode.CHUNK else None
        except _Damaged as err:
            self._damaged_record(opcode, pos, str(err))
            return False
        if opcode == Opcode.MESSAGE_INDEX:
            if self.dropped_chunk_pending:
                self.report.messages_dropped_known += len(record.records)
            return True
        self.dropped_chunk_pending = False
        if opcode == Opcode.CHUNK:
            self.report.chunks += 1
            if self.out.compression is None:
                self.out.compression = record.compression
            for rec in inner:
                if isinstance(rec, Schema):
                    self._schema(rec)
                elif isinstance(rec, Channel):
                    self._channel(rec)
                else:
                    self._message(rec)
        elif opcode == Opcode.SCHEMA:
            self._schema(record)
        elif opcode == Opcode.CHANNEL:
            self._channel(record)
        elif opcode == Opcode.MESSAGE:
            self._message(record)
        elif opcode == Opcode.METADATA:
            self._metadata(record)
        elif opcode == Opcode.ATTACHMENT:
            self._attachment(record)
        elif opcode == Opcode.STATISTICS:
            self.statistics = record
        elif opcode == Opcode.DATA_END:
            self.after_data_end = True
            if record.data_section_crc:
                with open(self.source, "rb") as f:
                    crc = 0
                    left = pos
                    while left:
                        block = f.read(min(left, 1 << 20))
                        crc = zlib.crc32(block, crc)
                        left -= len(block)
                if crc != record.data_section_crc:
                    self.report.notes.append("the data section's CRC does not match: some unprotected field "
                                             "(chunk times, a record outside chunks) is damaged")
                    self.report.data_crc_mismatch = True
        elif opcode == Opcode.HEADER:
            self._damaged_record(opcode, pos, "a second header")
            return False
        return True

    # -- finishing ---------------------------------------------------------------------------

    def finish(self, metadata_record: dict | None) -> tuple[int | None, int, int]:
        """Close the output (a new rosbag2 record with ``metadata_record``), fsync it; cross-check
        the input's statistics, if it had any. Returns (start, end, messages) of the file."""
        writer = self._writer()
        if metadata_record is not None:
            writer.add_metadata(ROSBAG2_METADATA_RECORD, metadata_record)
        writer.finish()
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()
        if self.statistics is not None:
            # The input's own statistics (if its summary survived): messages it had that are neither
            # kept nor already counted as lost (from the message indexes of dropped chunks).
            missing = self.statistics.message_count - self.report.messages - self.report.messages_dropped_known
            if missing > 0:
                self.report.messages_dropped_known += missing
                self.report.notes.append(f"the file's statistics say {self.statistics.message_count} messages: "
                                         f"{missing} more were lost than the damaged records show")
        return self.out.start_ns, self.out.end_ns, self.out.messages

    def close_on_error(self) -> None:
        if self._file is not None and not self._file.closed:
            self._file.close()


# -- the bag -------------------------------------------------------------------------------

def default_output(bag: pathlib.Path) -> pathlib.Path:
    return bag.with_name(bag.name + ".repaired")


def _custom_data(meta: dict | None, first_rosbag2: Metadata | None) -> dict[str, str]:
    if meta is not None and isinstance(meta.get("custom_data"), dict):
        return {str(k): str(v) for k, v in meta["custom_data"].items()}
    if first_rosbag2 is not None:
        try:
            serialized = yaml.load(first_rosbag2.metadata.get("serialized_metadata", "") or "{}",
                                   Loader=YAML_LOADER) or {}
            custom = serialized.get("custom_data") if isinstance(serialized, dict) else None
            if isinstance(custom, dict):
                return {str(k): str(v) for k, v in custom.items()}
        except yaml.YAMLError:
            pass
    return {}


def repair_bag(bag: os.PathLike | str, out: os.PathLike | str | None = None, *, in_place: bool = False) -> RepairReport:
    """Salvage ``bag`` into a new complete bag (see the module docstring). Raises
    BagNotFoundError (no bag, not an MCAP file), BagExistsError (the output exists), BagError."""
    t0 = time.monotonic()
    source = _check_directory(bag)
    meta, problems = _load_metadata_yaml(source)
    files = _mcap_files(source, meta)
    if not files:
        raise BagNotFoundError(f"{source}: not a bag (no .mcap file in it)")
    if in_place and out is not None:
        raise ValueError("in_place and out exclude each other")
    if in_place:
        backup = source.with_name(source.name + ".orig")
        if backup.exists() or backup.is_symlink():
            raise BagExistsError(f"{backup} exists already (the original is kept there by --in-place); remove it")
        final = source
    else:
        final = pathlib.Path(out) if out is not None else default_output(source)
        if final.exists() or final.is_symlink():
            raise BagExistsError(f"{final} exists already; a bag is never overwritten (choose --out DIR)")
        if final.resolve() == source.resolve():
            raise BagExistsError(f"{final} is the bag itself (use --in-place)")
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix=f".{final.name}.repair-", dir=final.parent))
    repairs: list[_FileRepair] = []
    try:
        topics: dict[str, _Topic] = {}
        reports = []
        for path in files:
            report = FileReport(path.name, path.stat().st_size)
            repair = _FileRepair(path, tmp / path.name, report, topics, problems)
            repairs.append(repair)
            repair.run()
            reports.append(report)
        first_rosbag2 = next((r.out.first_rosbag2 for r in repairs if r.out.first_rosbag2 is not None), None)
        custom_data = _custom_data(meta, first_rosbag2)

        def metadata_now(spans):
            starts = [s for s, _, n in spans if s is not None and n]
            return bag_metadata(
                [p.name for p in files],
                [TopicCount(t.name, t.type_name, t.serialization_format, t.offered_qos_profiles,
                            t.type_description_hash, t.message_count) for t in topics.values()],
                start_ns=min(starts) if starts else None,
                end_ns=max((e for s, e, n in spans if s is not None and n), default=0),
                custom_data=custom_data, file_counts=spans)

        spans = [(r.out.start_ns, r.out.end_ns, r.out.messages) for r in repairs]
        metadata = metadata_now(spans)
        for r in repairs:
            r.finish({"serialized_metadata": yaml.safe_dump(metadata, sort_keys=False)})
        write_metadata_yaml(tmp, metadata)
        if in_place:
            os.rename(source, backup)
            _fsync_dir(source.parent)
        if final.exists():
            raise BagExistsError(f"{final} appeared while repairing; not overwritten")
        os.rename(tmp, final)
        _fsync_dir(final.parent)
    except BaseException:
        for r in repairs:
            r.close_on_error()
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return RepairReport(source=source, output=final, files=reports,
                        topic_counts={name: t.message_count for name, t in sorted(topics.items())},
                        message_count=sum(t.message_count for t in topics.values()),
                        seconds=time.monotonic() - t0, problems=list(problems))


__all__ = ["FileReport", "NotAnMcapError", "RepairReport", "default_output", "parse_record", "repair_bag"]
