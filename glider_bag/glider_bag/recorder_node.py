"""The bag recorder node ``recorder`` (ROS layer): every topic, as raw CDR bytes, into one rosbag2 bag.

It discovers topics on a timer (graph queries), subscribes to each topic that has a
publisher with a raw (bytes) reader whose QoS every publisher can serve, takes from the
readers through a wait set of its own (record_ready: the executor never sees them, so each
sample keeps its message info), and hands the bytes to bag.writer.BagWriter with log time =
publish time = the simulated time of the newest ``/clock`` sample taken. The executor
(GLIDER_EXECUTOR, events by default) serves discovery, flushing, QoS events and parameters. The publishers' offered QoS profiles go into the bag
as rosbag2 writes them. SIGINT and SIGTERM close the bag (metadata.yaml written) and exit 0.
See docs/bags.md.

    ros2 run glider_bag recorder_node --ros-args -p output_dir:=runs/bags/b1 \
        -p metadata_json:='{"scenario": "default", "seed": 3}'
"""

from __future__ import annotations

import importlib
import json
import signal
import sys
import time
from dataclasses import dataclass, field

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from rclpy.type_support import check_is_valid_msg_type
from rosgraph_msgs.msg import Clock as ClockMessage

from glider_ros.ros.params import check_unknown_parameters
from glider_ros.ros import topics
from glider_ros.ros.lifecycle import Spinner
from glider_ros.run_environment import (ProcessProfile, executor_from_environment, register_stack_dump_signal,
                                        write_cpu_report)
from glider_bag.delivery import DeliveryTracker
from glider_bag.schema import SchemaNotFoundError, message_definition, type_description_hash
from glider_bag.writer import COMPRESSIONS, DEFAULT_CHUNK_SIZE, BagWriter, BagError, offered_qos_profiles_yaml

NODE_NAME = topics.RECORDER_NODE
# Longest time spent, after SIGINT/SIGTERM, recording the messages DDS has already received;
# then, for at most DRAIN_COUNT_LIMIT_S, what is still there is taken and counted as lost (cheap:
# no write), so that a backlog at close is counted, not silently dropped. Both within item 1's 5 s.
DRAIN_LIMIT_S = 2.0
DRAIN_COUNT_LIMIT_S = 1.5
DRAIN_IDLE_S = 0.1
# Messages taken from one subscription before the next is served (drain only).
DRAIN_BATCH = 64
# Messages taken from one ready reader per wait. Not one: a topic that comes in bursts (the
# comms channel's drop events, about 8 a step) served one sample per wait fell behind on a
# loaded machine until its keep-last reader overwrote samples: half of /comms/events counted
# lost in the two-domain isolation test (docs/reliability.md).
TAKE_MORE = 32
# How often the node's executor is given a turn (s, steady clock) between waits on the recorded
# topics: discovery, flushing, QoS events, parameter services. The recorded data never waits for it.
EXECUTOR_TURN_PERIOD_S = 0.02
# Longest wait on the recorded topics before the loop looks at signals and the executor again (s).
RECORD_WAIT_S = 0.02
# The readers' QoS events (message lost, incompatible QoS) are looked at after every wait that
# timed out and after every EVENT_POLL_WAITS-th wait, in a wait set of their own polled without
# waiting: DDS accumulates an event's count until it is taken, so no count is lost by taking it
# later, and waiting on ~2 handlers per reader at every wait was a third of the recorder's CPU
# (779 000 add/is_ready calls in a 1500-step profile, 2026-12-24).
EVENT_POLL_WAITS = 25
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"
DEFAULT_READER_DEPTH = 2000
METADATA_RECORD = "glider_mission"
# Written at close: what was recorded and lost per topic, and the recorder's peak memory (docs/bags.md).
STATS_RECORD = "recorder_stats"
DEFAULT_EXCLUDE = ("/rosout", "/parameter_events")

_HISTORY = {HistoryPolicy.SYSTEM_DEFAULT: "system_default", HistoryPolicy.KEEP_LAST: "keep_last",
            HistoryPolicy.KEEP_ALL: "keep_all", HistoryPolicy.UNKNOWN: "unknown"}
_RELIABILITY = {ReliabilityPolicy.SYSTEM_DEFAULT: "system_default", ReliabilityPolicy.RELIABLE: "reliable",
                ReliabilityPolicy.BEST_EFFORT: "best_effort", ReliabilityPolicy.UNKNOWN: "unknown",
                ReliabilityPolicy.BEST_AVAILABLE: "best_available"}
_DURABILITY = {DurabilityPolicy.SYSTEM_DEFAULT: "system_default", DurabilityPolicy.TRANSIENT_LOCAL: "transient_local",
               DurabilityPolicy.VOLATILE: "volatile", DurabilityPolicy.UNKNOWN: "unknown",
               DurabilityPolicy.BEST_AVAILABLE: "best_available"}
_LIVELINESS = {LivelinessPolicy.SYSTEM_DEFAULT: "system_default", LivelinessPolicy.AUTOMATIC: "automatic",
               LivelinessPolicy.MANUAL_BY_TOPIC: "manual_by_topic", LivelinessPolicy.UNKNOWN: "unknown",
               LivelinessPolicy.BEST_AVAILABLE: "best_available"}


class RecorderConfigError(ValueError):
    """A parameter value the recorder cannot work with."""


@dataclass(frozen=True)
class RecorderParams:
    output_dir: str
    topic_discovery_period_s: float
    exclude_topics: tuple[str, ...]
    metadata: dict[str, str]
    chunk_size_bytes: int
    compression: str
    flush_period_s: float
    wait_for_clock: bool
    reader_depth: int


def metadata_from_json(text: str) -> dict[str, str]:
    """metadata_json (a JSON object) as the str -> str map MCAP metadata needs: strings stay,
    anything else (numbers, nested objects such as the package versions) becomes compact JSON."""
    if not text.strip():
        return {}
    try:
        value = json.loads(text)
    except json.JSONDecodeError as err:
        raise RecorderConfigError(f"metadata_json is not valid JSON: {err}") from None
    if not isinstance(value, dict):
        raise RecorderConfigError(f"metadata_json must be a JSON object, got {type(value).__name__}")
    return {str(k): v if isinstance(v, str) else json.dumps(v, sort_keys=True, separators=(",", ":"))
            for k, v in value.items()}


def _duration_dict(duration) -> dict:
    ns = int(duration.nanoseconds)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_to_dict(qos: QoSProfile) -> dict:
    """A publisher's offered QoS in rosbag2's version-9 form (history is 'unknown', depth 0, as the
    graph reports it; infinite durations as {sec: 9223372036, nsec: 854775807})."""
    return {
        "history": _HISTORY.get(qos.history, "unknown"),
        "depth": int(qos.depth),
        "reliability": _RELIABILITY.get(qos.reliability, "unknown"),
        "durability": _DURABILITY.get(qos.durability, "unknown"),
        "deadline": _duration_dict(qos.deadline),
        "lifespan": _duration_dict(qos.lifespan),
        "liveliness": _LIVELINESS.get(qos.liveliness, "unknown"),
        "liveliness_lease_duration": _duration_dict(qos.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }


def requested_qos(offered: list[QoSProfile], depth: int = DEFAULT_READER_DEPTH) -> QoSProfile:
    """A subscription QoS every publisher serves (rosbag2's adapt_request_to_offers): reliable only
    if all offer reliable, transient local only if all offer it.

    History: keep-last ``depth`` for a topic with one publisher, keep-all for several. Keep-all
    never overwrites a sample the executor has not taken, but under overload its history grows
    without bound (671 MB in 60 s at 4.6x the nominal rate: docs/reliability.md, item 15).
    Keep-last bounds the memory, and what it overwrites is still counted: one writer's
    publication sequence numbers then have a gap. With several writers the message info does not
    say whose number it is, so no gap could be seen: keep-all there (low-rate topics here: the
    lockstep acknowledgements); a loss on the writer's side is a DDS message_lost event either way.
    """
    reliable = bool(offered) and all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
    latched = bool(offered) and all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
    history = dict(history=HistoryPolicy.KEEP_LAST, depth=int(depth)) if len(offered) == 1 else \
        dict(history=HistoryPolicy.KEEP_ALL)
    return QoSProfile(**history,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def _serves(offer: QoSProfile, request: QoSProfile) -> bool:
    if request.reliability == ReliabilityPolicy.RELIABLE and offer.reliability != ReliabilityPolicy.RELIABLE:
        return False
    if request.durability == DurabilityPolicy.TRANSIENT_LOCAL and offer.durability != DurabilityPolicy.TRANSIENT_LOCAL:
        return False
    return True


def message_type_class(type_name: str):
    """The Python class of 'pkg/msg/Type' (imports pkg.msg)."""
    parts = type_name.split("/")
    if len(parts) != 3 or parts[1] != "msg":
        raise ValueError(f"{type_name}: only message types ('pkg/msg/Type') are recorded")
    return getattr(importlib.import_module(f"{parts[0]}.msg"), parts[2])


@dataclass(frozen=True)
class _RawReader:
    """A raw subscription outside every executor (RecorderNode._create) and its QoS event handlers."""

    handle: object  # rclpy's C subscription (_rclpy.Subscription)
    msg_class: type
    event_handlers: tuple


@dataclass
class _Recorded:
    type_name: str
    qos: QoSProfile
    subscription: _RawReader | None
    # Losses: the DDS message_lost events' counts (summed over re-subscriptions); the gaps in
    # the publication sequence numbers and the duplicates are the delivery tracker's.
    lost_events: int = 0
    # Taken after the drain's recording time at close and not recorded (drain()).
    lost_at_close: int = 0
    delivery: DeliveryTracker = field(default_factory=DeliveryTracker)


def max_rss_kib(pid: str | int = "self") -> int | None:
    """VmHWM (peak resident set) of a process, KiB; None where /proc does not have it."""
    try:
        with open(f"/proc/{pid}/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        return None
    return None


class RecorderNode(Node):
    """Records every topic into one bag; close_bag() (or a signal, in main()) finishes it."""

    def __init__(self, **kwargs):
        overrides = list(kwargs.pop("parameter_overrides", []))
        overrides = [p for p in overrides if p.name != "use_sim_time"]
        # Log time is simulated time, always.
        overrides.append(Parameter("use_sim_time", Parameter.Type.BOOL, True))
        super().__init__(NODE_NAME, parameter_overrides=overrides, **kwargs)
        self.params = self._read_params()
        try:
            check_unknown_parameters(self)
        except ValueError as err:
            raise RecorderConfigError(str(err)) from None
        self._recorded: dict[str, _Recorded] = {}
        self._skipped: dict[str, str] = {}
        self._warned_mixed: set[str] = set()
        self._closed = False
        # The simulated time of the latest /clock sample taken (ns): every message's log time.
        self._sim_time_ns = 0
        # The wait set on the recorded topics' readers (None: rebuild), their order, pointer -> reader.
        self._wait_set = None
        self._wait_list: list[tuple[str, _Recorded]] = []
        self._wait_events: list = []  # the readers' QoS event handlers, polled in a wait set of their own
        self._event_wait_set = None
        self._waits_since_event_poll = 0
        # Publishers seen per recorded topic at the last discovery: the graph's QoS details are
        # asked for only where the count changed (a new, replaced or gone publisher).
        self._publisher_counts: dict[str, int] = {}
        self._by_pointer: dict[int, tuple[str, _Recorded]] = {}
        # The readers' QoS event handlers belong to no node: a wait set of the recorder's own
        # serves them (record_ready polls it), so no executor ever holds a reader's entities.
        self._reader_events_group = MutuallyExclusiveCallbackGroup()
        custom = dict(self.params.metadata)
        self.writer = BagWriter(self.params.output_dir, chunk_size=self.params.chunk_size_bytes,
                                compression=self.params.compression, custom_data=custom)
        if self.params.metadata:
            self.writer.add_metadata(METADATA_RECORD, self.params.metadata)
        self.get_logger().info(f"recording into {self.writer.directory} ({self.writer.mcap_path.name})")
        # Graph discovery and flushing are bookkeeping, not simulation: they run on the steady
        # clock, so that they work before (and whether or not) /clock advances.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._discovery_timer = self.create_timer(self.params.topic_discovery_period_s, self.discover, clock=steady)
        self._flush_timer = (self.create_timer(self.params.flush_period_s, self._flush, clock=steady)
                             if self.params.flush_period_s > 0 else None)
        self.discover()

    # -- parameters ------------------------------------------------------------------------

    def _read_params(self) -> RecorderParams:
        d = self.declare_parameter
        output_dir = d("output_dir", "", ParameterDescriptor(
            description="the bag directory to create (must not exist)", read_only=True)).value
        period = d("topic_discovery_period_s", 0.5, ParameterDescriptor(
            description="how often the graph is searched for new topics (s, steady clock)",
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=60.0)])).value
        exclude = d("exclude_topics", list(DEFAULT_EXCLUDE), ParameterDescriptor(
            description="topics never recorded (absolute names)")).value
        metadata_json = d("metadata_json", "", ParameterDescriptor(
            description="JSON object (scenario, seed, git revision, versions) stored as MCAP metadata "
                        f"'{METADATA_RECORD}' and in metadata.yaml custom_data", read_only=True)).value
        chunk_size = d("chunk_size_bytes", DEFAULT_CHUNK_SIZE, ParameterDescriptor(
            description="MCAP chunk size (bytes, uncompressed); each completed chunk is fsync'ed",
            read_only=True, integer_range=[IntegerRange(from_value=1024, to_value=1 << 30)])).value
        compression = d("compression", "zstd", ParameterDescriptor(
            description="MCAP chunk compression: " + ", ".join(COMPRESSIONS), read_only=True)).value
        flush_period = d("flush_period_s", 1.0, ParameterDescriptor(
            description="close the open chunk this often (s, steady clock; 0 = only when full): "
                        "bounds what a kill loses", floating_point_range=[
                            FloatingPointRange(from_value=0.0, to_value=3600.0)])).value
        wait_for_clock = d("wait_for_clock", True, ParameterDescriptor(
            description="subscribe to topics other than /clock only once /clock has given a time, so that "
                        "no message gets log time 0 (latched topics still arrive whole)", read_only=True)).value
        reader_depth = d("reader_depth", DEFAULT_READER_DEPTH, ParameterDescriptor(
            description="history depth of the recorder's reader of a topic with one publisher (messages): "
                        "bounds its memory under overload; what it overwrites is counted as lost",
            read_only=True, integer_range=[IntegerRange(from_value=10, to_value=1_000_000)])).value
        if not output_dir:
            raise RecorderConfigError("output_dir is not set (-p output_dir:=DIR; DIR must not exist)")
        if compression not in COMPRESSIONS:
            raise RecorderConfigError(f"compression {compression!r}: allowed {', '.join(COMPRESSIONS)}")
        exclude = tuple(str(t) for t in exclude)
        bad = [t for t in exclude if not t.startswith("/")]
        if bad:
            raise RecorderConfigError(f"exclude_topics must be absolute names, got {bad}")
        return RecorderParams(output_dir=str(output_dir), topic_discovery_period_s=float(period),
                              exclude_topics=exclude, metadata=metadata_from_json(metadata_json),
                              chunk_size_bytes=int(chunk_size), compression=str(compression),
                              flush_period_s=float(flush_period), wait_for_clock=bool(wait_for_clock),
                              reader_depth=int(reader_depth))

    # -- discovery -------------------------------------------------------------------------

    def recorded_topics(self) -> dict[str, str]:
        """Topic -> type of every topic subscribed so far."""
        return {name: r.type_name for name, r in sorted(self._recorded.items())}

    def subscription_qos(self, topic: str) -> QoSProfile | None:
        """The QoS the recorder subscribed to ``topic`` with (None if not recorded)."""
        entry = self._recorded.get(topic)
        return entry.qos if entry else None

    def discover(self) -> None:
        """Subscribe to every new topic that has publishers; re-subscribe where a new publisher
        could not be served by the current QoS. A topic's publishers (QoS, endpoints) are read
        from the graph only when their number changed since the last call (or after an
        incompatible-QoS event on it): reading them for every topic twice a second was a quarter
        of the recorder's CPU."""
        if self._closed:
            return
        clock_started = self._sim_time_ns > 0
        for name, types in self.get_topic_names_and_types():
            if name in self.params.exclude_topics or name in self._skipped:
                continue
            if self.params.wait_for_clock and not clock_started and name != "/clock":
                continue
            if len(types) != 1:
                self._skip(name, f"it has {len(types)} types {types}")
                continue
            count = self.count_publishers(name)
            if count == self._publisher_counts.get(name):
                continue
            publishers = self.get_publishers_info_by_topic(name)
            self._publisher_counts[name] = len(publishers)
            if not publishers:
                continue
            offered = [p.qos_profile for p in publishers]
            existing = self._recorded.get(name)
            if existing is None:
                self._subscribe(name, types[0], publishers)
            elif not all(_serves(q, existing.qos) for q in offered):
                self._resubscribe(name, existing, offered, "a new publisher cannot serve")
            elif existing.delivery.single_publisher and len(publishers) > 1:
                # Two writers at once (also a restarted node while its old writer is still listed):
                # their sequence numbers interleave, so gaps no longer count losses: keep-all.
                self._resubscribe(name, existing, offered, "a second publisher; keep-all instead of")

    def _skip(self, name: str, why: str) -> None:
        self._skipped[name] = why
        self.get_logger().warning(f"not recording {name}: {why}")

    def _subscribe(self, name: str, type_name: str, publishers) -> None:
        try:
            msg_class = message_type_class(type_name)
            definition = message_definition(type_name)
        except (ValueError, ImportError, AttributeError, SchemaNotFoundError) as err:
            self._skip(name, str(err))
            return
        ordered = sorted(publishers, key=lambda p: (p.node_namespace, p.node_name, str(p.endpoint_gid)))
        offered = [p.qos_profile for p in ordered]
        type_hash = type_description_hash(type_name) or str(ordered[0].topic_type_hash)
        self.writer.add_topic(name, type_name, definition, offered_qos_profiles_yaml([qos_to_dict(q) for q in offered]),
                              type_description_hash=type_hash)
        qos = requested_qos(offered, self.params.reader_depth)
        self._warn_if_mixed(name, offered)
        self._recorded[name] = _Recorded(type_name, qos, None)
        if len(publishers) > 1:
            self._recorded[name].delivery.several_publishers()
        self._recorded[name].subscription = self._create(name, msg_class, qos)
        self.get_logger().info(f"recording {name} [{type_name}] {qos.reliability.name.lower()}, "
                               f"{qos.durability.name.lower()}, {qos.history.name.lower()}")

    def _create(self, name: str, msg_class, qos: QoSProfile) -> "_RawReader":
        """A raw reader of ``name`` that no executor serves: record_ready() takes from it.

        Built from rclpy's own parts (the C subscription, SubscriptionEventCallbacks) instead of
        Node.create_subscription, because an executor would take its samples: the
        EventsExecutor hands a callback the bytes without the message info (publication
        sequence number, source timestamp) that losses and duplicates are counted with, and a
        two-argument callback makes it fail (SystemError). Its QoS events (message lost,
        incompatible QoS) are not on the node either: record_ready() waits on them with the
        reader. On the node, the EventsExecutor held them, and destroying a replaced reader's
        handlers crashed the recorder (SIGSEGV in the executor's next turn, 2 of 18 runs of
        tests/test_system_controller_restart.py in a loop; 0 of 25 since), even when they were
        destroyed a turn later.
        """
        check_is_valid_msg_type(msg_class)
        with self.handle:
            handle = _rclpy.Subscription(self.handle, msg_class, name, qos.get_c_qos_profile())
        events = SubscriptionEventCallbacks(incompatible_qos=lambda event, n=name: self._incompatible(n, event),
                                            message_lost=lambda event, n=name: self._lost(n, event))
        handlers = events.create_event_handlers(self._reader_events_group, handle, name)
        self._wait_set = None  # rebuilt with the new reader at the next record_ready()
        return _RawReader(handle, msg_class, tuple(handlers))

    def _destroy_reader(self, reader: "_RawReader") -> None:
        # Only the recorder's wait set refers to a reader and its event handlers (_create), and
        # it is not waiting now (single thread): emptied, then rebuilt without them.
        if self._wait_set is not None:
            self._wait_set.clear_entities()
        if self._event_wait_set is not None:
            self._event_wait_set.clear_entities()
        self._wait_set = self._event_wait_set = None
        for handler in reader.event_handlers:
            handler.destroy()
        reader.handle.destroy_when_not_in_use()

    def _resubscribe(self, name: str, existing: _Recorded, offered: list[QoSProfile], why: str) -> None:
        qos = requested_qos(offered, self.params.reader_depth)
        self._warn_if_mixed(name, offered)
        self.get_logger().warning(
            f"{name}: {why} {existing.qos.reliability.name.lower()}/"
            f"{existing.qos.durability.name.lower()}/{existing.qos.history.name.lower()}; re-subscribing "
            f"{qos.reliability.name.lower()}/{qos.durability.name.lower()}/{qos.history.name.lower()} "
            "(a sample both readers deliver is recorded once: duplicates are dropped and counted)")
        old = existing.subscription
        existing.delivery.several_publishers()  # a second writer: its sequence numbers are its own
        existing.subscription = self._create(name, message_type_class(existing.type_name), qos)
        existing.qos = qos
        self._destroy_reader(old)

    def _warn_if_mixed(self, name: str, offered: list[QoSProfile]) -> None:
        kinds = {(q.reliability, q.durability) for q in offered}
        if len(kinds) > 1 and name not in self._warned_mixed:
            self._warned_mixed.add(name)
            self.get_logger().warning(f"{name}: publishers offer mixed QoS {sorted(str(k) for k in kinds)}; "
                                      "recording with what all of them serve (best effort / volatile)")

    def _incompatible(self, name: str, event) -> None:
        self.get_logger().warning(f"{name}: incompatible QoS with a publisher ({event.last_policy_kind}); "
                                  "re-checking the graph")
        self._publisher_counts.pop(name, None)  # its publishers are looked at again, whatever their number
        self.discover()

    # -- recording -------------------------------------------------------------------------

    def _lost(self, name: str, event) -> None:
        entry = self._recorded.get(name)
        change = int(getattr(event, "total_count_change", 0))
        if entry is None or change <= 0:
            return
        entry.lost_events += change
        self.get_logger().warning(f"{name}: {change} message(s) lost before the recorder took them "
                                  f"(DDS message_lost; {entry.lost_events} on this topic so far)",
                                  throttle_duration_sec=1.0)

    @staticmethod
    def _accept(entry: _Recorded, info) -> bool:
        """The delivery tracker's verdict on one message info (False: a duplicate, dropped)."""
        if not isinstance(info, dict):
            return True
        return entry.delivery.accept(info.get("source_timestamp"), info.get("publication_sequence_number"))

    def _on_message(self, name: str, data: bytes, info=None) -> None:
        if self._closed:
            return
        entry = self._recorded.get(name)
        if entry is not None and info is not None and not self._accept(entry, info):
            return
        if name == "/clock" and entry is not None and entry.type_name == CLOCK_TYPE:
            # Log time is the latest simulated time this recorder has taken from /clock: read from
            # the message itself, so that it does not wait for the node's time source to be served.
            stamp = deserialize_message(data, ClockMessage).clock
            self._sim_time_ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
        self.writer.write(name, self._sim_time_ns, self._sim_time_ns, data)

    def record_ready(self, timeout_s: float) -> int:
        """Wait at most ``timeout_s`` for samples on the recorded topics, then record what is there
        (up to TAKE_MORE per topic; /clock first, so that messages of a step get its time).

        The wait set is built once and rebuilt only when the set of readers changes. Returns how
        many messages were taken.
        """
        if self._closed:
            return 0
        if self._wait_set is None:
            readers = [(name, entry) for name, entry in self._recorded.items() if entry.subscription is not None]
            readers.sort(key=lambda item: item[0] != "/clock")
            self._wait_list = readers
            self._by_pointer = {entry.subscription.handle.pointer: (name, entry) for name, entry in readers}
            self._wait_events = [handler for _, entry in readers for handler in entry.subscription.event_handlers]
            self._wait_set = _rclpy.WaitSet(len(readers), 0, 0, 0, 0, 0, self.context.handle)
            self._event_wait_set = _rclpy.WaitSet(0, 0, 0, 0, 0, len(self._wait_events), self.context.handle)
        if not self._wait_list:
            time.sleep(timeout_s)  # nothing to wait on yet (before discovery)
            return 0
        wait_set = self._wait_set
        wait_set.clear_entities()
        for _, entry in self._wait_list:
            wait_set.add_subscription(entry.subscription.handle)
        wait_set.wait(int(timeout_s * 1e9))
        ready = wait_set.get_ready_entities("subscription")
        self._waits_since_event_poll += 1
        events = []
        if not ready or self._waits_since_event_poll >= EVENT_POLL_WAITS:
            events = self._ready_events()
        if len(ready) > 1:
            ready = sorted(ready, key=lambda pointer: self._by_pointer[pointer][0] != "/clock")
        taken = 0
        for pointer in ready:
            name, entry = self._by_pointer[pointer]
            taken += self._take(name, entry, True, TAKE_MORE)
        # After the takes: an incompatible-QoS event re-checks the graph, which can replace readers.
        for callback, data in events:
            callback(data)
        return taken

    def _ready_events(self) -> list:
        """(callback, data) of every reader's QoS event that happened since the last poll."""
        self._waits_since_event_poll = 0
        wait_set = self._event_wait_set
        if wait_set is None or not self._wait_events:
            return []
        wait_set.clear_entities()
        for handler in self._wait_events:
            handler.add_to_wait_set(wait_set)
        wait_set.wait(0)
        events = []
        for handler in self._wait_events:
            if handler.is_ready(wait_set):
                data = handler.take_data()
                if data is not None:
                    events.append((handler.callback, data))
        return events

    def serve_events(self) -> None:
        """Run the callbacks of the readers' QoS events that are pending now (at close: the last losses)."""
        for callback, data in self._ready_events():
            callback(data)

    def _take(self, name: str, entry: _Recorded, record: bool, batch: int) -> int:
        reader = entry.subscription
        if reader is None:
            return 0
        taken = 0
        handle, msg_class = reader.handle, reader.msg_class
        for _ in range(batch):
            pair = handle.take_message(msg_class, True)
            if pair is None:
                break
            taken += 1
            if record:
                self._on_message(name, pair[0], pair[1])
            elif self._accept(entry, pair[1]):
                entry.lost_at_close += 1
        return taken

    def take_pending(self, record: bool, batch: int = DRAIN_BATCH) -> int:
        """Take up to ``batch`` messages of every subscription straight from DDS (no executor);
        record them, or (``record`` False) count them as lost at close. Returns how many were taken."""
        return sum(self._take(name, entry, record, batch) for name, entry in list(self._recorded.items()))

    def stats(self) -> dict:
        """Per topic: recorded, lost (the larger of the DDS events' count and the sequence gaps, plus
        what was taken but not recorded at close), each count; the totals; the peak RSS. Stored in
        the bag at close (STATS_RECORD)."""
        counts = self.writer.message_counts()
        topics = {}
        for name, entry in sorted(self._recorded.items()):
            topics[name] = {"recorded": int(counts.get(name, 0)),
                            "lost": max(entry.lost_events, entry.delivery.lost_gaps) + entry.lost_at_close,
                            "lost_events": entry.lost_events, "lost_sequence_gaps": entry.delivery.lost_gaps,
                            "lost_at_close": entry.lost_at_close, "gaps_counted": entry.delivery.single_publisher,
                            "duplicates_dropped": entry.delivery.duplicates,
                            "history": entry.qos.history.name.lower()}
        return {"recorded_total": sum(t["recorded"] for t in topics.values()),
                "lost_total": sum(t["lost"] for t in topics.values()),
                "max_rss_kib": max_rss_kib(), "topics": topics}

    def _store_stats(self) -> dict:
        stats = self.stats()
        record = {"recorded_total": str(stats["recorded_total"]), "lost_total": str(stats["lost_total"]),
                  "max_rss_kib": str(stats["max_rss_kib"]),
                  "topics": json.dumps(stats["topics"], sort_keys=True, separators=(",", ":"))}
        self.writer.add_metadata(STATS_RECORD, record)
        # metadata.yaml's custom_data too (rosbag2 allows any string map there). BagWriter has no
        # public setter for it after construction: it keeps the map it writes at close here.
        custom = getattr(self.writer, "_custom_data", None)
        if isinstance(custom, dict):
            custom[STATS_RECORD] = json.dumps(stats, sort_keys=True, separators=(",", ":"))
        return stats

    def _flush(self) -> None:
        if not self._closed:
            self.writer.flush()

    def close_bag(self):
        """Stop recording and finish the bag (MCAP summary, metadata.yaml). Idempotent."""
        if self._closed:
            return self.writer.close()
        self._closed = True
        if self.context.ok():
            self.serve_events()  # the losses DDS counted since the last poll
        try:
            stats = self._store_stats()
        except (BagError, OSError, ValueError) as err:
            stats = None
            sys.stderr.write(f"[recorder] could not store {STATS_RECORD}: {err}\n")
        summary = self.writer.close()
        counts = ", ".join(f"{t} {n}" for t, n in summary.topic_message_counts.items()) or "no topics"
        lost = "" if stats is None else f"; lost {stats['lost_total']}, peak RSS {stats['max_rss_kib']} KiB"
        text = f"bag closed: {summary.message_count} messages ({counts}){lost} in {summary.directory}"
        if self.context.ok():
            self.get_logger().info(text)
        else:  # after a signal the context is shut down and /rosout is gone
            sys.stderr.write(f"[recorder] {text}\n")
        return summary


def drain(node: RecorderNode, limit_s: float = DRAIN_LIMIT_S, count_limit_s: float = DRAIN_COUNT_LIMIT_S,
          stop=lambda: False) -> None:
    """Take what DDS has received already, straight from the readers: record it until nothing came
    for DRAIN_IDLE_S, for at most limit_s; then take what is left without recording it, counted as
    lost at close (``lost_at_close``), for at most count_limit_s. What is still held after that is
    the only loss not counted: said in the log."""
    record = True
    start = idle_since = time.monotonic()
    while not stop():
        now = time.monotonic()
        if record and now - start >= limit_s:
            record, start = False, now
        elif not record and now - start >= count_limit_s:
            if node.take_pending(False, batch=1):
                sys.stderr.write("[recorder] messages were still arriving when the drain's time ran out: "
                                 "those not taken are not counted\n")
            return
        if node.take_pending(record):
            idle_since = now
        elif now - idle_since >= DRAIN_IDLE_S:
            return
        else:
            time.sleep(0.005)


def main(args: list[str] | None = None) -> int:
    # Own signal handling: on SIGINT/SIGTERM the loop below stops, the messages DDS already
    # holds are taken (at most DRAIN_LIMIT_S), then the bag is closed and the process exits 0.
    # A second signal skips the draining.
    register_stack_dump_signal()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    profile = ProcessProfile("recorder_node")
    profile.start()
    signals: list[int] = []
    previous = {sig: signal.signal(sig, lambda number, frame: signals.append(number))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        # The executor first: a bad GLIDER_EXECUTOR must not leave a bag directory behind.
        spinner = Spinner(executor_from_environment())
        node = RecorderNode()
    except (RecorderConfigError, ParameterException, BagError, OSError, ValueError) as err:
        sys.stderr.write(f"recorder_node: {err}\n")
        rclpy.try_shutdown()
        return 2
    spinner.add_node(node)
    try:
        next_turn = 0.0
        while not signals and rclpy.ok():
            node.record_ready(RECORD_WAIT_S)
            now = time.monotonic()
            if now >= next_turn:
                spinner.turn_ready()
                next_turn = now + EXECUTOR_TURN_PERIOD_S
        drain(node, stop=lambda: len(signals) > 1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.close_bag()
        spinner.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        profile.stop()
        write_cpu_report("recorder_node")
    return 0


if __name__ == "__main__":
    sys.exit(main())
