"""A good bag cut at ~60 offsets and with ~50 byte flips in its chunks: never a hang or a crash.

For every cut (record boundaries and insides of every record type the file holds, computed from
the file's own framing by this file's parser, plus seeded random offsets) and every flip
(every field of three chunks, seeded random bytes of their compressed data, an attachment, a
metadata record), each of bag_info, iter_messages and repair_bag runs under a 10 s deadline and:

- bag_info never raises;
- iter_messages yields a prefix of the messages written (log-time order) and then either ends
  (only if that prefix is all of them) or raises BagTruncatedError/BagDamagedError;
- repair_bag writes a complete bag holding, for a cut, exactly the messages of the chunks
  entirely before the cut (a prefix), and for a flip, whole chunks of the original in order,
  every chunk before the flipped one included; report.lost (exit 3) is set for every flip (the
  data-end CRC covers the whole data section, so even a flip no data depends on is reported),
  and for a cut exactly when the cut lands inside a data record (not an index/summary record,
  not a record boundary).

The oracle is what test_bag_repair.write_mission_bag wrote; the output is read back by the mcap
library's default reader (test_bag_repair.check_repaired). Seeded: reruns are identical.
"""

from __future__ import annotations

import random
import shutil
import struct
import subprocess

import pytest
from test_bag_repair import (REPO, Written, chunk_message_count, check_repaired, deadline, messages_in_file_order,
                             run_cli, same, top_level_records, tree_digest, write_mission_bag)

from glider_bag.reader import BagTruncatedError, bag_info, iter_messages
from glider_bag.repair import repair_bag

SEED = 20260612
pytestmark = pytest.mark.timeout(60)  # each test; the cases inside have their own deadline
CASE_DEADLINE_S = 10
INDEX_OPCODES = {0x07, 0x08, 0x0A, 0x0B, 0x0D, 0x0E, 0x0F, 0x02}  # rebuilt by repair: their loss loses nothing
NAMES = {0x01: "header", 0x02: "footer", 0x03: "schema", 0x04: "channel", 0x05: "message", 0x06: "chunk",
         0x07: "message_index", 0x08: "chunk_index", 0x09: "attachment", 0x0A: "attachment_index",
         0x0B: "statistics", 0x0C: "metadata", 0x0D: "metadata_index", 0x0E: "summary_offset", 0x0F: "data_end"}


@pytest.fixture(scope="module", params=["zstd", "none"])
def good(tmp_path_factory, request):
    """The bag, zstd chunks (what the recorder writes) or uncompressed ones (whose inner schema,
    channel and message records are then at file offsets of their own, for the cut sweep)."""
    path = tmp_path_factory.mktemp("corruption") / "good"
    written = write_mission_bag(path, steps=40, chunk_size=1500, compression=request.param)
    mcap = next(path.glob("*.mcap"))
    data = mcap.read_bytes()
    records = top_level_records(data)
    assert records[-1][1] == 0x02 and records[-1][0] + records[-1][2] + 8 == len(data)
    # The messages of each chunk, in write (file) order.
    chunk_of: list[int] = []
    chunks = [(o, n) for o, op, n in records if op == 0x06]
    for i, (offset, _) in enumerate(chunks):
        chunk_of += [i] * chunk_message_count(data, offset)
    assert len(chunk_of) == len(written)
    return path, mcap.name, data, records, chunks, written, chunk_of


def damaged_copy(good, tmp_path, name: str, data: bytes):
    path, mcap_name = good[0], good[1]
    dest = tmp_path / name
    shutil.copytree(path, dest)
    (dest / mcap_name).write_bytes(data)
    return dest


def check_reading(bag, written: list[Written], complete_ok: bool) -> None:
    """bag_info never raises; iter_messages gives a prefix of the log-time order, then ends cleanly."""
    bag_info(bag)
    expected = sorted(written, key=lambda m: m.log_time)
    got = []
    try:
        for m in iter_messages(bag):
            got.append(m)
            assert len(got) <= len(expected)
        ended = "normally"
    except BagTruncatedError:  # BagDamagedError is one too
        ended = "error"
    assert all((g.topic, g.log_time_ns, g.data) == (e.topic, e.log_time, e.data) for g, e in zip(got, expected))
    if ended == "normally":
        assert complete_ok and len(got) == len(expected)


def inner_records(data: bytes, chunk_offset: int) -> list[tuple[int, int, int]]:
    """(file offset, opcode, total length) of the records inside an uncompressed chunk; [] if compressed."""
    pos = chunk_offset + 9 + 28
    (clen,) = struct.unpack_from("<I", data, pos)
    if clen:
        return []
    start = pos + 4 + 8
    (dlen,) = struct.unpack_from("<Q", data, pos + 4)
    out, p = [], start
    while p < start + dlen:
        opcode, length = struct.unpack_from("<BQ", data, p)
        out.append((p, opcode, 9 + length))
        p += 9 + length
    return out


def cut_offsets(data: bytes, records) -> list[tuple[int, str]]:
    """Where to cut: in the magic, and for the first record of every type (plus the middle and last
    chunk, the second attachment, the last message index) at its start, 1 byte in, its middle and
    1 byte before its end; in an uncompressed bag the same for the schema, channel and first and
    last message records inside the first chunk; the closing magic; 8 seeded random offsets."""
    picked: dict[str, tuple[int, int, int]] = {}
    by_type: dict[int, list] = {}
    for rec in records:
        by_type.setdefault(rec[1], []).append(rec)
    for opcode, recs in by_type.items():
        picked[NAMES.get(opcode, hex(opcode))] = recs[0]
    picked["chunk (middle)"] = by_type[0x06][len(by_type[0x06]) // 2]
    picked["chunk (last)"] = by_type[0x06][-1]
    picked["attachment (second)"] = by_type[0x09][-1]
    picked["message_index (last)"] = by_type[0x07][-1]
    inner = inner_records(data, by_type[0x06][0][0])
    for opcode in (0x03, 0x04, 0x05):
        found = [r for r in inner if r[1] == opcode]
        if found:
            picked[f"{NAMES[opcode]} (in a chunk)"] = found[0]
    if inner:
        picked["message (last in a chunk)"] = inner[-1]
    offsets = {0: "empty file", 3: "inside the opening magic", 8: "right after the opening magic"}
    for what, (offset, _, n) in picked.items():
        for at, where in ((offset, "at the start of"), (offset + 1, "1 byte into"), (offset + n // 2, "the middle of"),
                          (offset + n - 1, "1 byte before the end of")):
            offsets.setdefault(at, f"{where} a {what} record")
    offsets.setdefault(len(data) - 4, "inside the closing magic")
    rng = random.Random(SEED)
    for _ in range(8):
        offsets.setdefault(rng.randrange(1, len(data)), "random")
    assert set(NAMES) - {0x05} <= set(by_type), f"the bag lacks record types {set(NAMES) - set(by_type)}"
    return sorted(offsets.items())


def expectation(cut: int, records, chunks, chunk_of) -> tuple[int, bool]:
    """(messages repair must keep, whether it must report a loss) for a file cut to ``cut`` bytes."""
    complete_chunks = sum(1 for o, n in chunks if o + n <= cut)
    keep = sum(1 for c in chunk_of if c < complete_chunks)
    if cut <= 8 + records[0][2] - 1:  # the magic or the header is cut: nothing to salvage
        return 0, True
    data_end = next(o for o, op, _ in records if op == 0x0F)
    for offset, opcode, n in records:
        if offset < cut < offset + n:  # strictly inside this record
            return keep, (opcode not in INDEX_OPCODES and offset < data_end)
    return keep, False  # on a record boundary, or in the closing magic


def test_cut_sweep(good, tmp_path):
    path, mcap_name, data, records, chunks, written, chunk_of = good
    offsets = cut_offsets(data, records)
    assert len(offsets) >= 50
    seen_types, exits = set(), {True: 0, False: 0}
    for i, (cut, what) in enumerate(offsets):
        bag = tmp_path / f"cut{i}"
        bag.mkdir()
        (bag / mcap_name).write_bytes(data[:cut])  # what a kill leaves: no metadata.yaml
        keep, lost = expectation(cut, records, chunks, chunk_of)
        case = f"cut at {cut} of {len(data)} ({what})"
        with deadline(CASE_DEADLINE_S, case):
            check_reading(bag, written, complete_ok=False)
            before = tree_digest(bag)
            report = repair_bag(bag, tmp_path / f"cut{i}.out")
            assert tree_digest(bag) == before, case
            assert report.message_count == keep, (case, report.to_json_dict())
            assert report.lost == lost, (case, report.to_json_dict())
            check_repaired(tmp_path / f"cut{i}.out", written[:keep])
        exits[lost] += 1
        for offset, opcode, n in records + inner_records(data, chunks[0][0]):
            if offset <= cut < offset + n:
                seen_types.add(opcode)
        shutil.rmtree(bag)
        shutil.rmtree(tmp_path / f"cut{i}.out")
    compressed = not inner_records(data, chunks[0][0])
    assert set(NAMES) - ({0x05} if compressed else set()) <= seen_types, set(NAMES) - seen_types
    print(f"{len(offsets)} cuts of a {len(data)}-byte bag ({len(chunks)} chunks, {len(written)} messages): "
          f"{exits[True]} lost data (exit 3), {exits[False]} nothing lost (exit 0)")


def test_cut_through_the_command_line(good, tmp_path):
    path, mcap_name, data, records, chunks, written, chunk_of = good
    middle = chunks[len(chunks) // 2]
    for cut, code in ((middle[0] + middle[1] // 2, 3), (middle[0], 0)):
        bag = tmp_path / f"c{cut}"
        bag.mkdir()
        (bag / mcap_name).write_bytes(data[:cut])
        info = run_cli("info", str(bag))
        assert info.returncode == 3 and "truncated, run bag.sh repair" in info.stderr and "Traceback" not in info.stderr
        result = run_cli("repair", str(bag))
        assert result.returncode == code, result.stdout + result.stderr
        assert "Traceback" not in result.stderr
        assert run_cli("info", str(bag) + ".repaired").returncode == 0


def flip_positions(data: bytes, chunks, records) -> list[tuple[int, str]]:
    """Every field of the first, middle and last chunk, 5 seeded random bytes of each one's compressed
    data, a byte of each attachment, a byte of the glider_mission metadata record."""
    rng = random.Random(SEED + 1)
    out = []
    for label, (offset, n) in (("first", chunks[0]), ("middle", chunks[len(chunks) // 2]), ("last", chunks[-1])):
        fields = {"opcode": 0, "length (low byte)": 1, "length (high byte)": 8, "message_start_time": 9,
                  "message_start_time (high byte)": 16, "message_end_time": 17, "uncompressed_size": 25,
                  "uncompressed_size (high byte)": 32, "uncompressed_crc": 33, "compression length": 37,
                  "compression": 41}
        (clen,) = struct.unpack_from("<I", data, offset + 37)
        fields["data length"] = 41 + clen
        fields["data length (high byte)"] = 41 + clen + 7
        data_start = 41 + clen + 8
        for field, at in fields.items():
            out.append((offset + at, f"{label} chunk: {field}"))
        for at in sorted(rng.sample(range(data_start, n), 5)):
            out.append((offset + at, f"{label} chunk: compressed data byte {at - data_start}"))
    for offset, opcode, n in records:
        if opcode == 0x09:
            out.append((offset + n - 10, "attachment data"))
        elif opcode == 0x0C and b"glider_mission" in data[offset: offset + n]:
            out.append((offset + n - 3, "glider_mission metadata record"))
    return out


def test_flip_sweep(good, tmp_path):
    path, mcap_name, data, records, chunks, written, chunk_of = good
    positions = flip_positions(data, chunks, records)
    assert len(positions) >= 45
    rng = random.Random(SEED + 2)
    outcomes = {"kept all": 0, "dropped chunks": 0}
    for i, (at, what) in enumerate(positions):
        flipped = bytearray(data)
        flipped[at] ^= rng.randrange(1, 256)
        bag = damaged_copy(good, tmp_path, f"flip{i}", bytes(flipped))
        case = f"flip at byte {at} ({what})"
        with deadline(CASE_DEADLINE_S, case):
            check_reading(bag, written, complete_ok=True)
            report = repair_bag(bag, tmp_path / f"flip{i}.out")
            out = tmp_path / f"flip{i}.out"
            got = messages_in_file_order(next(out.glob("*.mcap")))
            # Which chunks survived: every message of the output is one written, in order, in whole chunks.
            index = {(w.topic, w.sequence): j for j, w in enumerate(written)}
            js = [index[(g.topic, g.sequence)] for g in got]
            assert js == sorted(js) and all(same(g, written[j]) for g, j in zip(got, js)), case
            kept_chunks = {chunk_of[j] for j in js}
            expected = [w for j, w in enumerate(written) if chunk_of[j] in kept_chunks]
            assert len(expected) == len(got), (case, "a chunk was kept in part")
            check_repaired(out, expected)
            chunk_index = next((k for k, (o, n) in enumerate(chunks) if o <= at < o + n), None)
            if chunk_index is not None:
                assert set(range(chunk_index)) <= kept_chunks, (case, "a chunk before the flip was lost")
            # Every flip is in the data section, which the data-end CRC covers: always reported.
            assert report.lost, (case, report.to_json_dict())
        outcomes["kept all" if len(got) == len(written) else "dropped chunks"] += 1
        shutil.rmtree(bag)
        shutil.rmtree(out)
    print(f"{len(positions)} flips: {outcomes}")


def test_replay_of_a_damaged_bag_exits_3_without_traceback(good, tmp_path):
    path, mcap_name, data, records, chunks, written, chunk_of = good
    offset, n = chunks[len(chunks) // 2]
    flipped = bytearray(data)
    flipped[offset + n - 5] ^= 0x55  # compressed data of the middle chunk
    bag = damaged_copy(good, tmp_path, "damaged", bytes(flipped))
    result = subprocess.run(["bash", str(REPO / "bringup_scripts" / "replay.sh"), str(bag), "--rate", "0"],
                            capture_output=True, text=True, timeout=60, cwd=REPO)
    assert result.returncode == 3, (result.stdout, result.stderr)
    assert f"{bag}: damaged, run bag.sh repair {bag}" in result.stderr and "Traceback" not in result.stderr
