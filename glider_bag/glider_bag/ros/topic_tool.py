"""Command line of bringup_scripts/topic.sh: topic inspection without the ros2 CLI (ROS layer).

    topic.sh list [-t] [-c] [--include-hidden-topics] [--spin-time S]
    topic.sh info TOPIC [-v] [--spin-time S]
    topic.sh echo TOPIC [TYPE] [--once | --count N] [--field a.b] [--qos-reliability R]
                  [--qos-durability D] [--qos-depth N] [--timeout S] [-f | -l N] [--no-arr]
                  [--no-str] [--flow-style]
    topic.sh hz TOPIC [--window N] [--use-sim-time] [--timeout S]

The pip-only install has no ``ros2`` command; these subcommands do what ``ros2 topic list``,
``info``, ``echo`` and ``hz`` do, with the same output formats, through rclpy: topic types are
discovered through the graph (``get_topic_names_and_types`` / the publishers' endpoint info)
and the message class is imported from the type string (``pkg/msg/Type`` -> ``pkg.msg.Type``).
The node is hidden (``_topic_tool_<pid>``), has no parameter services and no /rosout. See
docs/tools.md.
"""

from __future__ import annotations

import argparse
import array
import importlib
import math
import os
import signal
import sys
import time
from collections import OrderedDict, deque

import numpy
import yaml

PROG = "topic.sh"
COMMANDS = ("list", "info", "echo", "hz")
# Discovery of another process's endpoints takes from a few ms to about 2 s here, more under
# load (Fast DDS, localhost; without the ros2 daemon every call discovers anew). info waits
# until the topic is there and the graph has been still for STILL_S; list until LIST_MIN_S
# have passed (each process is discovered on its own, at its own time) and the graph has been
# still for STILL_S; both at most --spin-time.
DEFAULT_SPIN_TIME_S = 5.0
LIST_MIN_S = 2.5
STILL_S = 0.5
DEFAULT_TRUNCATE_LENGTH = 128  # as ros2 topic echo
DEFAULT_WINDOW = 10000  # as ros2 topic hz
DEFAULT_QOS_DEPTH = 5  # ros2 topic echo's default profile (sensor_data) depth
SETTLE_S = 0.3  # after the first publisher of a topic is seen: time for the others to be discovered
RELIABILITY_CHOICES = ("system_default", "reliable", "best_effort")
DURABILITY_CHOICES = ("system_default", "transient_local", "volatile")
EPILOG = """\
The ROS 2 network is that of bringup_scripts/env.sh (ROS_DOMAIN_ID, localhost only).
Output follows `ros2 topic list|info|echo|hz`; on a full ROS 2 Jazzy install those
commands work the same on this system's topics.
Exit status: 0 done; 1 nothing to show (no such topic, no publisher or too few messages
before --timeout, a type that does not import); 2 bad argument.
"""

try:  # the real one, when the venv has it (the PyPI wheels do not ship it)
    from rosidl_runtime_py import message_to_yaml as _upstream_message_to_yaml
except ImportError:  # pragma: no cover - depends on the install
    _upstream_message_to_yaml = None


# -- arguments -----------------------------------------------------------------------------

class _Parser(argparse.ArgumentParser):
    allowed = "a command (" + ", ".join(COMMANDS) + ") or --help"

    def format_usage(self) -> str:
        return super().format_usage().replace("usage:", "Usage:", 1)

    def format_help(self) -> str:
        return super().format_help().replace("usage:", "Usage:", 1)

    def error(self, message: str):
        self.print_usage(sys.stderr)
        if "allowed" not in message:
            message += f" (allowed: {self.allowed})"
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text!r} is not a number > 0")
    return value


def _non_negative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"{text!r} is not a number >= 0")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer >= 1")
    return value


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer >= 0")
    return value


def build_parser() -> argparse.ArgumentParser:
    fmt = argparse.RawDescriptionHelpFormatter
    p = _Parser(prog=PROG, description="Inspect the ROS 2 topics of the running system (what `ros2 topic` does).",
                epilog=EPILOG, formatter_class=fmt)
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    lst = sub.add_parser("list", help="the topics (ros2 topic list)", epilog=EPILOG, formatter_class=fmt,
                         description="Print the topics of the graph, one per line (ros2 topic list).")
    lst.allowed = "-t/--show-types, -c/--count-topics, --include-hidden-topics, --spin-time S, --help"
    lst.add_argument("-t", "--show-types", action="store_true", help="print each topic's type(s) too")
    lst.add_argument("-c", "--count-topics", action="store_true", help="print only the number of topics")
    lst.add_argument("--include-hidden-topics", action="store_true", help="also the hidden topics (a '_' name part)")
    lst.add_argument("--spin-time", type=_positive_float, default=DEFAULT_SPIN_TIME_S, metavar="S",
                     help=f"longest wait for discovery (s, default {DEFAULT_SPIN_TIME_S:g}); it ends after "
                          f"{LIST_MIN_S:g} s once the graph is still")

    info = sub.add_parser("info", help="type, publisher and subscriber counts (ros2 topic info)", epilog=EPILOG,
                          formatter_class=fmt,
                          description="Print a topic's type and its publisher and subscription counts; with -v "
                                      "every endpoint with its QoS (ros2 topic info -v).")
    info.allowed = "TOPIC, -v/--verbose, --spin-time S, --help"
    info.add_argument("topic", metavar="TOPIC", help="topic name, e.g. /glider_1/state")
    info.add_argument("-v", "--verbose", action="store_true", help="every publisher and subscription, with its QoS")
    info.add_argument("--spin-time", type=_positive_float, default=DEFAULT_SPIN_TIME_S, metavar="S",
                      help=f"longest wait for discovery (s, default {DEFAULT_SPIN_TIME_S:g}); it ends as soon as "
                           "the topic is there and the graph is still")

    echo = sub.add_parser("echo", help="print the messages (ros2 topic echo)", epilog=EPILOG, formatter_class=fmt,
                          description="Print a topic's messages in ros2 topic echo's YAML format, each followed by "
                                      "'---'. Waits for a publisher (up to --timeout). The QoS is chosen to match "
                                      "the publishers: reliable only if every publisher offers reliable, transient "
                                      "local only if every publisher offers it (then the publishers' last messages "
                                      "arrive too), keep-last --qos-depth.")
    echo.allowed = ("TOPIC, TYPE, --once, --count N, --field F, --qos-reliability R, --qos-durability D, "
                    "--qos-depth N, --timeout S, -f/--full-length, -l/--truncate-length N, --no-arr, --no-str, "
                    "--flow-style, --help")
    echo.add_argument("topic", metavar="TOPIC", help="topic name, e.g. /glider_1/state")
    echo.add_argument("message_type", metavar="TYPE", nargs="?",
                      help="message type (pkg/msg/Type); default: the publishers' type")
    echo.add_argument("--once", action="store_true", help="print the first message and exit")
    echo.add_argument("--count", type=_positive_int, metavar="N", help="print N messages and exit")
    echo.add_argument("--field", metavar="F", help="print only this field, '.' for sub-fields (e.g. header.stamp)")
    echo.add_argument("--qos-reliability", choices=RELIABILITY_CHOICES, metavar="R",
                      help="subscribe with this reliability (" + ", ".join(RELIABILITY_CHOICES) +
                           "; default: what the publishers offer)")
    echo.add_argument("--qos-durability", choices=DURABILITY_CHOICES, metavar="D",
                      help="subscribe with this durability (" + ", ".join(DURABILITY_CHOICES) +
                           "; default: what the publishers offer)")
    echo.add_argument("--qos-depth", type=_positive_int, default=DEFAULT_QOS_DEPTH, metavar="N",
                      help=f"keep-last depth of the subscription (default {DEFAULT_QOS_DEPTH})")
    echo.add_argument("--timeout", type=_positive_float, metavar="S",
                      help="give up after S seconds (wall clock), counting the wait for a publisher")
    echo.add_argument("-f", "--full-length", action="store_true",
                      help="print arrays, bytes and strings whole (default: cut after --truncate-length)")
    echo.add_argument("-l", "--truncate-length", type=_non_negative_int, default=DEFAULT_TRUNCATE_LENGTH, metavar="N",
                      help=f"cut arrays, bytes and strings after N elements (default {DEFAULT_TRUNCATE_LENGTH})")
    echo.add_argument("--no-arr", action="store_true", help="do not print array fields (only their type and length)")
    echo.add_argument("--no-str", action="store_true", help="do not print string fields (only their length)")
    echo.add_argument("--flow-style", action="store_true", help="print collections in YAML flow style")

    hz = sub.add_parser("hz", help="the average publishing rate (ros2 topic hz)", epilog=EPILOG, formatter_class=fmt,
                        description="Print, every second (wall clock), the average rate of a topic and the min, "
                                    "max and standard deviation of the intervals between its messages, over the "
                                    "last --window messages (ros2 topic hz). The intervals are measured on the "
                                    "node's clock: wall time, unless --use-sim-time (then /clock, e.g. from "
                                    "replay.sh or the simulator: the rate in simulated time).")
    hz.allowed = "TOPIC, --window N, --use-sim-time, --timeout S, --help"
    hz.add_argument("topic", metavar="TOPIC", help="topic name, e.g. /glider_1/state")
    hz.add_argument("-w", "--window", type=_positive_int, default=DEFAULT_WINDOW, metavar="N",
                    help=f"number of messages the statistics are over (default {DEFAULT_WINDOW})")
    hz.add_argument("--use-sim-time", action="store_true",
                    help="measure in simulated time (/clock) instead of wall time")
    hz.add_argument("--timeout", type=_positive_float, metavar="S",
                    help="stop after S seconds (wall clock); default: until Ctrl-C")
    p.subparsers = {"list": lst, "info": info, "echo": echo, "hz": hz}
    return p


def parse_args(argv: list[str]) -> argparse.Namespace:
    """The arguments, or SystemExit(2) with a message naming what is wrong and what is allowed."""
    parser = build_parser()
    if argv and argv[0].startswith("-") and argv[0] not in ("-h", "--help"):
        parser.error(f"unknown option {argv[0]!r}")
    args, extra = parser.parse_known_args(argv)
    sub = parser.subparsers[args.command]
    if extra:
        sub.error(f"unrecognized arguments: {' '.join(extra)}")
    if args.command == "echo":
        if args.once and args.count not in (None, 1):
            sub.error("--once and --count N > 1 contradict each other")
        if args.field is not None:
            parts = [f for f in args.field.split(".") if f]
            if not parts:
                sub.error(f"--field {args.field!r}: no field name in it")
            args.field = parts
        if args.message_type is not None and not _valid_type_name(args.message_type):
            sub.error(f"TYPE {args.message_type!r} is not a message type such as std_msgs/msg/String")
    if hasattr(args, "topic"):
        try:
            args.topic = expand_topic(args.topic)
        except ValueError as err:
            sub.error(f"TOPIC {args.topic!r}: {err}")
    return args


def _valid_type_name(name: str) -> bool:
    parts = name.split("/")
    return (len(parts) == 3 and parts[1] == "msg" or len(parts) == 2) and all(p.isidentifier() for p in parts)


def expand_topic(name: str) -> str:
    """The absolute topic name (a relative name is taken from the root namespace); ValueError if invalid."""
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.expand_topic_name import expand_topic_name
    from rclpy.validate_full_topic_name import validate_full_topic_name

    if not name or "~" in name or "{" in name:
        raise ValueError("not a topic name (absolute, e.g. /glider_1/state, or relative to /)")
    try:
        full = expand_topic_name(name, "topic_tool", "/")
        validate_full_topic_name(full)
    except (InvalidTopicNameException, ValueError, RuntimeError) as err:
        raise ValueError(str(err).splitlines()[0].split(', at /')[0]) from None
    return full


# -- messages as YAML (ros2 topic echo's format) -------------------------------------------

def _is_message(value) -> bool:
    return hasattr(value, "get_fields_and_field_types") and hasattr(type(value), "SLOT_TYPES")


def _slot_type_name(slot_type) -> str:
    from rosidl_parser import definition as d

    if isinstance(slot_type, d.BasicType):
        return slot_type.typename
    if isinstance(slot_type, d.AbstractWString):
        return "wstring"
    if isinstance(slot_type, d.AbstractString):
        return "string"
    if isinstance(slot_type, d.NamespacedType):
        return "/".join(slot_type.namespaced_name())
    if isinstance(slot_type, d.NamedType):
        return slot_type.name
    return "unknown"


def _abbreviated(value, slot_type) -> str:
    from rosidl_parser import definition as d

    inner = _slot_type_name(getattr(slot_type, "value_type", None))
    if isinstance(slot_type, d.Array):
        return f"<array type: {inner}[{slot_type.size}]>"
    if isinstance(slot_type, d.BoundedSequence):
        return f"<sequence type: {inner}[{slot_type.maximum_size}], length: {len(value)}>"
    if isinstance(slot_type, d.UnboundedSequence):
        return f"<sequence type: {inner}, length: {len(value)}>"
    return "unknown"


def _plain(value, slot_type, limit: int | None, no_arr: bool, no_str: bool):
    """A field value as plain Python data, as rosidl_runtime_py.convert does it."""
    if isinstance(value, bytes):
        shown = value if limit is None else value[:limit]
        text = "".join(chr(c) for c in shown)
        return text + "..." if limit is not None and len(value) > limit else text
    if isinstance(value, str):
        if no_str:
            return f"<string length: <{len(value)}>>"
        return value[:limit] + "..." if limit is not None and len(value) > limit else value
    if isinstance(value, (list, tuple, array.array, numpy.ndarray)):
        if no_arr and slot_type is not None:
            return _abbreviated(value, slot_type)
        items = list(value)
        cut = limit is not None and len(items) > limit
        if cut:
            items = items[:limit]
        out = [_plain(v, None, limit, no_arr, no_str) for v in items]
        return out + ["..."] if cut else out
    if isinstance(value, numpy.generic):
        return value.item()
    if value is None or isinstance(value, (bool, int, float)):
        return value
    if isinstance(value, dict):
        return {_plain(k, None, None, False, False): _plain(v, None, limit, no_arr, no_str) for k, v in value.items()}
    return message_to_ordereddict(value, truncate_length=limit, no_arr=no_arr, no_str=no_str)


def message_to_ordereddict(msg, *, truncate_length: int | None = None, no_arr: bool = False,
                           no_str: bool = False) -> OrderedDict:
    """The message's fields in .msg order (rosidl_runtime_py.message_to_ordereddict's result)."""
    out = OrderedDict()
    for name, slot_type in zip(msg.get_fields_and_field_types(), type(msg).SLOT_TYPES):
        out[name] = _plain(getattr(msg, name, None), slot_type, truncate_length, no_arr, no_str)
    return out


class _YamlDumper(yaml.Dumper):
    """yaml.Dumper that writes an OrderedDict as a plain mapping in its own order (not sorted)."""


def _represent_ordered(dumper: yaml.Dumper, data: OrderedDict) -> yaml.nodes.MappingNode:
    pairs = [(dumper.represent_data(k), dumper.represent_data(v)) for k, v in data.items()]
    return yaml.nodes.MappingNode("tag:yaml.org,2002:map", pairs)


_YamlDumper.add_representer(OrderedDict, _represent_ordered)


def message_to_yaml(msg, *, truncate_length: int | None = None, no_arr: bool = False, no_str: bool = False,
                    flow_style: bool = False) -> str:
    """The message as ros2 topic echo prints it: rosidl_runtime_py.message_to_yaml when it is
    installed, else the same conversion here (fields in .msg order, arrays and strings cut after
    truncate_length with '...', PyYAML block style, unlimited width)."""
    if _upstream_message_to_yaml is not None:  # pragma: no cover - depends on the install
        return _upstream_message_to_yaml(msg, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str,
                                         flow_style=flow_style)
    data = message_to_ordereddict(msg, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)
    return yaml.dump(data, Dumper=_YamlDumper, allow_unicode=True, width=sys.maxsize, default_flow_style=flow_style)


def format_echo(msg, *, field: list[str] | None = None, truncate_length: int | None = DEFAULT_TRUNCATE_LENGTH,
                no_arr: bool = False, no_str: bool = False, flow_style: bool = False) -> str:
    """One message as ros2 topic echo prints it, '---' line included. A selected field that is not
    a message is printed with str(), as ros2 topic echo does."""
    value = msg
    for name in field or ():
        value = getattr(value, name)
    if not _is_message(value):
        return f"{value}\n---\n"
    return message_to_yaml(value, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str,
                           flow_style=flow_style) + "---\n"


def check_field(msg_class, field: list[str]) -> str:
    """'' if every part of the field path names a field, else what is wrong (with the allowed names)."""
    value = msg_class()
    for depth, name in enumerate(field):
        if not _is_message(value):
            return (f"{'.'.join(field[:depth])} is not a message (it is {type(value).__name__}); "
                    f"it has no field {name!r}")
        fields = list(value.get_fields_and_field_types())
        if name not in fields:
            where = ".".join(field[:depth]) or "the message"
            return f"{where} has no field {name!r} (allowed: {', '.join(fields)})"
        value = getattr(value, name)
    return ""


# -- types ---------------------------------------------------------------------------------

def message_class(type_name: str):
    """The Python class of 'pkg/msg/Type' (or 'pkg/Type'); ImportError/AttributeError/ValueError."""
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        package, name = parts[0], parts[2]
    elif len(parts) == 2:
        package, name = parts
    else:
        raise ValueError(f"{type_name}: not a message type (pkg/msg/Type)")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def _import_or_explain(type_name: str):
    try:
        return message_class(type_name), ""
    except (ImportError, AttributeError, ValueError) as err:
        return None, (f"cannot import the message type {type_name} ({err}); is the workspace sourced "
                      "(bringup_scripts/env.sh)?")


# -- hz ------------------------------------------------------------------------------------

class RateMeter:
    """Intervals between arrivals, as ros2 topic hz keeps them: the last ``window`` ones; a clock
    that goes back (a replay that loops) or is 0 (no /clock yet) resets."""

    def __init__(self, window: int):
        self.window = int(window)
        self.intervals: deque[int] = deque(maxlen=self.window)
        self.first_ns = -1
        self.last_ns = 0
        self.received = 0
        self.resets = 0

    def add(self, now_ns: int) -> None:
        if now_ns <= 0:
            if self.intervals:
                self.intervals.clear()
                self.resets += 1
            self.first_ns = -1
            return
        self.received += 1
        if self.first_ns < 0 or now_ns < self.last_ns:
            if self.first_ns >= 0:
                self.resets += 1
            self.first_ns = self.last_ns = now_ns
            self.intervals.clear()
            return
        self.intervals.append(now_ns - self.last_ns)
        self.last_ns = now_ns

    def stats(self) -> tuple[float, float, float, float, int] | None:
        """(rate Hz, min s, max s, std dev s, window) or None before two messages."""
        n = len(self.intervals)
        if n == 0:
            return None
        mean = sum(self.intervals) / n
        rate = 1e9 / mean if mean > 0 else 0.0
        std = math.sqrt(sum((x - mean) ** 2 for x in self.intervals) / n)
        return rate, min(self.intervals) * 1e-9, max(self.intervals) * 1e-9, std * 1e-9, n


def format_hz(stats: tuple[float, float, float, float, int]) -> str:
    rate, low, high, std, n = stats
    return f"average rate: {rate:.3f}\n\tmin: {low:.3f}s max: {high:.3f}s std dev: {std:.5f}s window: {n}"


# -- running -------------------------------------------------------------------------------

class _Session:
    """rclpy, one hidden node and an executor; SIGINT/SIGTERM set ``stopped`` instead of raising."""

    def __init__(self, use_sim_time: bool = False):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter
        from rclpy.signals import SignalHandlerOptions

        self.rclpy = rclpy
        self.signals: list[int] = []
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        self._previous = {sig: signal.signal(sig, lambda number, frame: self.signals.append(number))
                          for sig in (signal.SIGINT, signal.SIGTERM)}
        self.node = rclpy.create_node(
            f"_topic_tool_{os.getpid()}", start_parameter_services=False, enable_rosout=False,
            parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, bool(use_sim_time))])
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)

    @property
    def stopped(self) -> bool:
        return bool(self.signals) or not self.rclpy.ok()

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while not self.stopped and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def _graph(self) -> tuple:
        node = self.node
        return tuple(sorted((name, tuple(types), node.count_publishers(name), node.count_subscribers(name))
                            for name, types in node.get_topic_names_and_types()))

    def wait_for_graph(self, limit_s: float, topic: str | None = None, min_s: float = 0.0) -> None:
        """Spin until the graph (topics, types, endpoint counts) has not changed for STILL_S and has
        ``topic`` (without one: a topic of another process), not before min_s, at most limit_s."""
        start = time.monotonic()
        own = {"/parameter_events", "/rosout"}
        last, still_since = None, start
        while not self.stopped:
            now = time.monotonic()
            if now - start >= limit_s:
                return
            graph = self._graph()
            if graph != last:
                last, still_since = graph, now
            names = {entry[0] for entry in graph}
            found = (topic in names) if topic else bool(names - own)
            if found and now - still_since >= STILL_S and now - start >= min_s:
                return
            self.spin_for(0.05)

    def wait_for_publishers(self, topic: str, deadline: float | None):
        """The publishers' endpoint infos once there is at least one (plus SETTLE_S for the
        others to be discovered); [] at the deadline or on a signal."""
        started = time.monotonic()
        told = False
        while not self.stopped:
            infos = self.node.get_publishers_info_by_topic(topic)
            if infos:
                self.spin_for(SETTLE_S)
                return self.node.get_publishers_info_by_topic(topic) or infos
            now = time.monotonic()
            if deadline is not None and now >= deadline:
                return []
            if not told and now - started >= 1.0:
                told = True
                sys.stderr.write(f"{PROG}: waiting for a publisher on {topic} ...\n")
            self.spin_for(0.05)
        return []

    def close(self) -> None:
        try:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        finally:
            self.rclpy.try_shutdown()
            for sig, handler in self._previous.items():
                signal.signal(sig, handler)


def _stdout_gone() -> int:
    """stdout was closed (e.g. `topic.sh echo ... | head`): send the rest to /dev/null, exit 0."""
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except OSError:
        pass
    return 0


def _within(timeout: float | None) -> str:
    return f" within {timeout:g} s" if timeout else ""


def _hidden(name: str) -> bool:
    return any(part.startswith("_") for part in name.split("/"))


def cmd_list(args) -> int:
    session = _Session()
    try:
        session.wait_for_graph(args.spin_time, min_s=min(LIST_MIN_S, args.spin_time))
        topics = sorted(session.node.get_topic_names_and_types())
    finally:
        session.close()
    if not args.include_hidden_topics:
        topics = [(n, t) for n, t in topics if not _hidden(n)]
    if args.count_topics:
        print(len(topics))
    else:
        for name, types in topics:
            print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def cmd_info(args) -> int:
    session = _Session()
    try:
        session.wait_for_graph(args.spin_time, args.topic)
        node = session.node
        types = dict(node.get_topic_names_and_types()).get(args.topic)
        if not types:
            sys.stderr.write(f"{PROG} info: Unknown topic '{args.topic}' (none in the graph of ROS_DOMAIN_ID "
                             f"{os.environ.get('ROS_DOMAIN_ID', '0')}; `topic.sh list` shows what there is)\n")
            return 1
        end = "\n\n" if args.verbose else "\n"
        type_text = types[0] if len(types) == 1 else str(types)
        publishers = node.get_publishers_info_by_topic(args.topic)
        subscriptions = node.get_subscriptions_info_by_topic(args.topic)
        out = [f"Type: {type_text}{end}", f"Publisher count: {len(publishers)}{end}"]
        if args.verbose:
            out += [f"{p}{end}" for p in publishers]
        out.append(f"Subscription count: {len(subscriptions)}{end}")
        if args.verbose:
            out += [f"{s}{end}" for s in subscriptions]
        sys.stdout.write("".join(out))
        return 0
    finally:
        session.close()


def choose_qos(offered, *, depth: int, reliability: str | None = None, durability: str | None = None):
    """The subscription QoS of echo: keep-last ``depth``; reliable only if every publisher offers
    reliable and transient local only if every one offers it (what ros2 topic echo and the recorder's
    requested_qos do), unless given."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    all_reliable = bool(offered) and all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
    all_latched = bool(offered) and all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
    rel = {"system_default": ReliabilityPolicy.SYSTEM_DEFAULT, "reliable": ReliabilityPolicy.RELIABLE,
           "best_effort": ReliabilityPolicy.BEST_EFFORT}
    dur = {"system_default": DurabilityPolicy.SYSTEM_DEFAULT, "transient_local": DurabilityPolicy.TRANSIENT_LOCAL,
           "volatile": DurabilityPolicy.VOLATILE}
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=int(depth),
        reliability=rel[reliability] if reliability else (
            ReliabilityPolicy.RELIABLE if all_reliable else ReliabilityPolicy.BEST_EFFORT),
        durability=dur[durability] if durability else (
            DurabilityPolicy.TRANSIENT_LOCAL if all_latched else DurabilityPolicy.VOLATILE))


def _resolve_type(args, infos) -> tuple[object | None, str]:
    if args.message_type:
        return _import_or_explain(args.message_type)
    types = sorted({i.topic_type for i in infos})
    if len(types) != 1:
        return None, f"cannot echo {args.topic}: its publishers have {len(types)} types {types}; give TYPE"
    return _import_or_explain(types[0])


def cmd_echo(args) -> int:
    wanted = 1 if args.once else args.count
    deadline = time.monotonic() + args.timeout if args.timeout else None
    limit = None if args.full_length else args.truncate_length
    session = _Session()
    try:
        infos = session.wait_for_publishers(args.topic, deadline)
        if session.stopped:
            return 0
        if not infos:
            sys.stderr.write(f"{PROG} echo: no publisher on {args.topic}{_within(args.timeout)}\n")
            return 1
        msg_class, why = _resolve_type(args, infos)
        if msg_class is None:
            sys.stderr.write(f"{PROG} echo: {why}\n")
            return 1
        if args.field:
            problem = check_field(msg_class, args.field)
            if problem:
                sys.stderr.write(f"{PROG} echo: --field {'.'.join(args.field)}: {problem}\n")
                return 2
        qos = choose_qos([i.qos_profile for i in infos], depth=args.qos_depth, reliability=args.qos_reliability,
                         durability=args.qos_durability)
        printed = 0

        def on_message(msg) -> None:
            nonlocal printed
            if wanted is not None and printed >= wanted:
                return
            sys.stdout.write(format_echo(msg, field=args.field, truncate_length=limit, no_arr=args.no_arr,
                                         no_str=args.no_str, flow_style=args.flow_style))
            sys.stdout.flush()
            printed += 1

        session.node.create_subscription(msg_class, args.topic, on_message, qos)
        while not session.stopped and (wanted is None or printed < wanted):
            if deadline is not None and time.monotonic() >= deadline:
                break
            session.executor.spin_once(timeout_sec=0.05)
        if session.signals or printed >= (wanted or 1):
            return 0
        sys.stderr.write(f"{PROG} echo: {printed} of {wanted or 'any'} message(s) on {args.topic}"
                         f"{_within(args.timeout)}\n")
        return 1
    except BrokenPipeError:  # e.g. `topic.sh echo ... | head`
        return _stdout_gone()
    finally:
        session.close()


def cmd_hz(args) -> int:
    deadline = time.monotonic() + args.timeout if args.timeout else None
    session = _Session(use_sim_time=args.use_sim_time)
    try:
        infos = session.wait_for_publishers(args.topic, deadline)
        if session.stopped:
            return 0
        if not infos:
            sys.stderr.write(f"{PROG} hz: no publisher on {args.topic}{_within(args.timeout)}\n")
            return 1
        msg_class, why = _import_or_explain(sorted({i.topic_type for i in infos})[0])
        if msg_class is None:
            sys.stderr.write(f"{PROG} hz: {why}\n")
            return 1
        meter = RateMeter(args.window)
        clock = session.node.get_clock()
        # No deserialisation: only the arrival time counts.
        qos = choose_qos([i.qos_profile for i in infos], depth=DEFAULT_QOS_DEPTH)
        session.node.create_subscription(msg_class, args.topic, lambda data: meter.add(clock.now().nanoseconds),
                                         qos, raw=True)
        printed = 0
        seen_at_print = 0
        next_print = time.monotonic() + 1.0
        while not session.stopped:
            now = time.monotonic()
            if deadline is not None and now >= deadline:
                break
            session.executor.spin_once(timeout_sec=min(0.05, max(0.0, next_print - now)))
            if time.monotonic() >= next_print:
                next_print += 1.0
                stats = meter.stats()
                if stats is not None and meter.received != seen_at_print:
                    seen_at_print = meter.received
                    print(format_hz(stats), flush=True)
                    printed += 1
        if not printed and meter.stats() is not None:
            print(format_hz(meter.stats()), flush=True)
            printed += 1
        if printed or session.signals:
            return 0
        sys.stderr.write(f"{PROG} hz: fewer than 2 messages on {args.topic}{_within(args.timeout)}"
                         + (" (with --use-sim-time: is /clock published?)" if args.use_sim_time else "") + "\n")
        return 1
    except BrokenPipeError:
        return _stdout_gone()
    finally:
        session.close()


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        args = parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    return {"list": cmd_list, "info": cmd_info, "echo": cmd_echo, "hz": cmd_hz}[args.command](args)


if __name__ == "__main__":
    sys.exit(main())
