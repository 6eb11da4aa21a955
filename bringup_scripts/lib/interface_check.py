#!/usr/bin/env python3
"""Check that every glider_msgs type crosses real DDS between two processes intact.

The check process starts a peer process. Each publishes one sample of every
message type of glider_msgs (every field filled from a seeded generator: full
64-bit doubles, integers up to their limits, non-ASCII strings, nested messages,
sequences of varying length) and subscribes to the other's. Each side rebuilds
the sample it expects from the other's seed and compares field by field, so a
field lost, truncated or reordered anywhere between two rmw instances is caught.

Usage:
    interface_check.py check [--timeout-s S]      run the whole check (exit 0 = intact)
    interface_check.py peer --prefix P ...        the peer side (started by check)

Needs the workspace environment (source bringup_scripts/env.sh).
"""

from __future__ import annotations

import argparse
import importlib
import os
import struct
import subprocess
import sys
import time
from dataclasses import dataclass

import numpy as np

SEED_CHECK = 20261212
SEED_PEER = 1664

INT_LIMITS = {
    "int8": (-(2**7), 2**7 - 1),
    "uint8": (0, 2**8 - 1),
    "int16": (-(2**15), 2**15 - 1),
    "uint16": (0, 2**16 - 1),
    "int32": (-(2**31), 2**31 - 1),
    "uint32": (0, 2**32 - 1),
    "int64": (-(2**63), 2**63 - 1),
    "uint64": (0, 2**64 - 1),
}
STRING_ALPHABET = "abcXYZ019 _/-.:ψθΔé"


def interface_type_names(package: str = "glider_msgs") -> list[str]:
    """Names of the message types the installed package declares, e.g. ['CommsEvent', ...]."""
    from ament_index_python.packages import get_resource

    content, _ = get_resource("rosidl_interfaces", package)
    names = []
    for line in content.splitlines():
        entry = line.split(";")[0].strip()
        if entry.startswith("msg/") and entry.endswith(".idl"):
            names.append(entry[len("msg/"):-len(".idl")])
    return sorted(names)


def message_class(package: str, name: str):
    return getattr(importlib.import_module(f"{package}.msg"), name)


def _random_double(rng: np.random.Generator) -> float:
    # Random bit patterns exercise every mantissa bit; skip NaN and infinities.
    while True:
        value = struct.unpack("<d", int(rng.integers(0, 2**64, dtype=np.uint64)).to_bytes(8, "little"))[0]
        if np.isfinite(value):
            return value


def _random_float32(rng: np.random.Generator) -> float:
    while True:
        value = struct.unpack("<f", int(rng.integers(0, 2**32, dtype=np.uint64)).to_bytes(4, "little"))[0]
        if np.isfinite(value):
            return value


def _random_int(rng: np.random.Generator, typename: str) -> int:
    low, high = INT_LIMITS[typename]
    # A third of the values at the limits, where truncation shows.
    choice = rng.integers(0, 3)
    if choice == 0:
        return low
    if choice == 1:
        return high
    return int(rng.integers(low, high, endpoint=True, dtype=np.int64 if low < 0 else np.uint64))


def _random_basic(rng: np.random.Generator, typename: str):
    if typename in ("double", "long double"):
        return _random_double(rng)
    if typename == "float":
        return _random_float32(rng)
    if typename == "boolean":
        return bool(rng.integers(0, 2))
    if typename in ("octet", "byte"):
        return bytes([int(rng.integers(0, 256))])
    if typename == "char":
        return str(chr(int(rng.integers(32, 127))))
    if typename in INT_LIMITS:
        return _random_int(rng, typename)
    raise TypeError(f"unsupported basic type {typename!r}")


def _random_value(rng: np.random.Generator, slot_type):
    from rosidl_parser import definition as d

    if isinstance(slot_type, d.BasicType):
        return _random_basic(rng, slot_type.typename)
    if isinstance(slot_type, (d.AbstractString, d.AbstractWString)):
        length = int(rng.integers(0, 24))
        if isinstance(slot_type, (d.BoundedString, d.BoundedWString)):
            length = min(length, slot_type.maximum_size)
        return "".join(STRING_ALPHABET[int(i)] for i in rng.integers(0, len(STRING_ALPHABET), length))
    if isinstance(slot_type, d.NamespacedType):
        cls = getattr(importlib.import_module(".".join(slot_type.namespaces)), slot_type.name)
        return make_sample(cls, rng)
    if isinstance(slot_type, d.Array):
        return [_random_value(rng, slot_type.value_type) for _ in range(slot_type.size)]
    if isinstance(slot_type, (d.BoundedSequence, d.UnboundedSequence)):
        length = int(rng.integers(1, 26))
        if isinstance(slot_type, d.BoundedSequence):
            length = min(length, slot_type.maximum_size)
        return [_random_value(rng, slot_type.value_type) for _ in range(length)]
    raise TypeError(f"unsupported field type {slot_type!r}")


def make_sample(cls, rng: np.random.Generator):
    """An instance of message class ``cls`` with every field set from ``rng``."""
    msg = cls()
    for field_name, slot_type in zip(cls.get_fields_and_field_types().keys(), cls.SLOT_TYPES):
        setattr(msg, field_name, _random_value(rng, slot_type))
    return msg


def expected_samples(type_names: list[str], seed: int) -> dict[str, object]:
    rng = np.random.default_rng(seed)
    return {name: make_sample(message_class("glider_msgs", name), rng) for name in type_names}


def first_difference(expected, received, path: str = "") -> str | None:
    """Dotted path of the first field where two messages differ, or None if equal."""
    if expected == received:
        return None
    if not hasattr(expected, "get_fields_and_field_types"):
        if isinstance(expected, (list, tuple)) or hasattr(expected, "tolist"):
            exp, rec = list(expected), list(received)
            if len(exp) != len(rec):
                return f"{path} (length {len(exp)} != {len(rec)})"
            for i, (a, b) in enumerate(zip(exp, rec)):
                diff = first_difference(a, b, f"{path}[{i}]")
                if diff:
                    return diff
        return f"{path} ({expected!r} != {received!r})"
    for field_name in expected.get_fields_and_field_types():
        diff = first_difference(getattr(expected, field_name), getattr(received, field_name),
                                f"{path}.{field_name}" if path else field_name)
        if diff:
            return diff
    return path or "(message)"


@dataclass
class Side:
    """One end of the check: publishes its samples, receives the other's."""

    prefix: str
    send_tag: str
    receive_tag: str
    send_seed: int
    receive_seed: int

    def run(self, timeout_s: float, report=None) -> dict[str, str]:
        import rclpy
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        # Latched and reliable: whichever side starts first, the other still gets the sample.
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        names = interface_type_names()
        to_send = expected_samples(names, self.send_seed)
        to_expect = expected_samples(names, self.receive_seed)
        results: dict[str, str] = {}

        rclpy.init()
        node = rclpy.create_node(f"interface_check_{self.send_tag}_{os.getpid()}")
        publishers = []
        try:
            for name in names:
                cls = message_class("glider_msgs", name)

                def on_message(msg, name=name):
                    if name in results:
                        return
                    diff = first_difference(to_expect[name], msg)
                    results[name] = "ok" if diff is None else f"mismatch at {diff}"
                    if report:
                        report(name, results[name])

                node.create_subscription(cls, f"{self.prefix}/{self.receive_tag}/{name}", on_message, qos)
                pub = node.create_publisher(cls, f"{self.prefix}/{self.send_tag}/{name}", qos)
                pub.publish(to_send[name])
                publishers.append(pub)
            deadline = time.monotonic() + timeout_s
            while len(results) < len(names) and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.1)
            # Stay up a little so the other side surely got our latched samples.
            linger_until = time.monotonic() + 1.0
            while time.monotonic() < linger_until:
                rclpy.spin_once(node, timeout_sec=0.1)
        finally:
            node.destroy_node()
            rclpy.shutdown()
        for name in names:
            results.setdefault(name, "not received")
        return results


def run_peer(args: argparse.Namespace) -> int:
    def report(name: str, outcome: str) -> None:
        print(f"PEER {name} {outcome}", flush=True)

    side = Side(args.prefix, "peer", "check", SEED_PEER, SEED_CHECK)
    results = side.run(args.timeout_s, report)
    for name, outcome in results.items():
        if outcome == "not received":
            report(name, outcome)
    return 0 if all(v == "ok" for v in results.values()) else 1


def run_check(args: argparse.Namespace) -> int:
    names = interface_type_names()
    prefix = f"/interface_check_{os.getpid()}"
    peer = subprocess.Popen(
        [sys.executable, os.path.abspath(__file__), "peer", "--prefix", prefix, "--timeout-s", str(args.timeout_s)],
        stdout=subprocess.PIPE, text=True)
    try:
        side = Side(prefix, "check", "peer", SEED_CHECK, SEED_PEER)
        received = side.run(args.timeout_s)
        peer_out, _ = peer.communicate(timeout=args.timeout_s + 10)
    finally:
        if peer.poll() is None:
            peer.kill()
            peer.wait()
    peer_results = {}
    for line in peer_out.splitlines():
        if line.startswith("PEER "):
            _, name, outcome = line.split(" ", 2)
            peer_results[name] = outcome
    failures = 0
    print(f"glider_msgs interface check over DDS (ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}, "
          f"peer pid {peer.pid}, this pid {os.getpid()}):")
    for name in names:
        there = peer_results.get(name, "no report")
        back = received[name]
        status = "OK" if there == "ok" and back == "ok" else "FAIL"
        failures += status != "OK"
        print(f"  {status:4} {name:24} this->peer: {there}; peer->this: {back}")
    print(f"{len(names) - failures} of {len(names)} types intact in both directions")
    return 0 if failures == 0 and peer.returncode == 0 else 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    check = sub.add_parser("check", help="run the whole check")
    check.add_argument("--timeout-s", type=float, default=20.0, help="how long to wait for the samples (s)")
    peer = sub.add_parser("peer", help="the peer side (started by check)")
    peer.add_argument("--prefix", required=True)
    peer.add_argument("--timeout-s", type=float, default=20.0)
    args = parser.parse_args(argv)
    if not (0 < args.timeout_s <= 600):
        parser.error(f"--timeout-s {args.timeout_s}: allowed 0 < S <= 600")
    return run_check(args) if args.command == "check" else run_peer(args)


if __name__ == "__main__":
    sys.exit(main())
