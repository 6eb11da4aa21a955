"""Command line of bringup_scripts/replay.sh: republish a bag with /clock (ROS layer).

    replay.sh BAG [--rate R] [--start T] [--topics TOPIC ...] [--loop] [--no-clock]
                  [--clock-hz F] [--delay S] [--qos-depth N]

What ``ros2 bag play BAG --clock`` does, for the pip-only install (no rosbag2): the bag is
read with the core reader (glider_mission.bag.reader.iter_messages, log-time order), one
publisher per topic is created with the QoS the bag recorded (the publishers' offered
profiles, metadata.yaml / the MCAP channels' ``offered_qos_profiles``), and each message's
CDR bytes are published as they are (rclpy publishes ``bytes`` without deserialising).

- **Time.** The log times are simulated time. If the bag holds ``/clock`` it is replayed as
  recorded (whatever ``--topics`` says) and no second clock is published; otherwise the tool
  publishes ``/clock`` itself: the log time of every message before it goes out, and, while
  waiting between messages, the interpolated simulated time ``--clock-hz`` times per wall second.
  ``--no-clock`` publishes no clock at all.
- **Pacing** is on the wall clock (a tool, not node logic): simulated seconds from the start
  go out at ``--rate`` simulated seconds per wall second. The default is 100 (the missions are
  25 h of simulated time: 15 min of wall time at 100x); ``--rate 0`` = as fast as possible.
  Waiting happens in the main loop (sleeps of at most 50 ms), never in a callback.
- ``--start T`` skips the first T simulated seconds of the bag; ``--loop`` replays it again and
  again (the clock then jumps back at every pass, as with ``ros2 bag play --loop``).

A truncated bag (the recorder was killed) is refused with "BAG: truncated, run bag.sh repair
BAG" and exit 3. See docs/tools.md.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time

from glider_mission.bag.reader import BagDamagedError, BagNotFoundError, BagTruncatedError, bag_info, iter_messages
from glider_mission.bag.writer import INFINITE_DURATION

PROG = "replay.sh"
DEFAULT_RATE = 100.0
DEFAULT_CLOCK_HZ = 10.0
DEFAULT_DELAY_S = 1.0
DEFAULT_QOS_DEPTH = 100
ACK_WAIT_S = 2.0
CLOCK_TOPIC = "/clock"
EPILOG = f"""\
BAG is a bag directory (metadata.yaml + .mcap), as recorder_node writes it; put it before
--topics (which takes every following name).
Time: /clock from the bag if it has one, else published here from the log times (simulated);
nodes and tools with use_sim_time follow it. --rate is in simulated seconds per wall second:
the default {DEFAULT_RATE:g} replays a 25 h mission in 15 min; 0 = as fast as possible.
QoS: per topic the reliability, durability and liveliness the recorded publishers offered
(the strongest: reliable if one offered reliable, transient local if one offered it), keep-last
--qos-depth (rosbag2 does not record the depth).
Exit status: 0 done (or stopped by Ctrl-C/SIGTERM); 1 no topic can be published (types do not
import); 2 bad argument or no bag at BAG; 3 the bag is truncated (run bag.sh repair BAG).
On a full ROS 2 install: ros2 bag play BAG --clock --rate R --start-offset T --topics ... --loop
(ros2 bag play's --rate is relative to the recorded time, so its 1.0 is this tool's 1).
"""


class _Parser(argparse.ArgumentParser):
    allowed = ("BAG, --rate R, --start T, --topics TOPIC ..., --loop, --no-clock, --clock-hz F, --delay S, "
               "--qos-depth N, --help")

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


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog=PROG, formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EPILOG,
                description="Republish a recorded bag (raw CDR, the recorded QoS) with /clock, so that nodes and "
                            "topic.sh see the mission again (what `ros2 bag play --clock` does).")
    p.add_argument("bag", metavar="BAG", help="the bag directory")
    p.add_argument("--rate", type=_non_negative_float, default=DEFAULT_RATE, metavar="R",
                   help=f"simulated seconds per wall second (default {DEFAULT_RATE:g}; 0 = as fast as possible)")
    p.add_argument("--start", type=_non_negative_float, default=0.0, metavar="T",
                   help="start T simulated seconds after the bag's first message (default 0)")
    p.add_argument("--topics", nargs="+", metavar="TOPIC", help="replay only these topics (default: all)")
    p.add_argument("--loop", action="store_true", help="replay again and again until stopped")
    p.add_argument("--no-clock", action="store_true", help="publish no /clock (neither the bag's nor one made here)")
    p.add_argument("--clock-hz", type=_non_negative_float, default=DEFAULT_CLOCK_HZ, metavar="F",
                   help="made-here /clock: interpolated updates per wall second between messages "
                        f"(default {DEFAULT_CLOCK_HZ:g}; 0 = only at the messages' times)")
    p.add_argument("--delay", type=_non_negative_float, default=DEFAULT_DELAY_S, metavar="S",
                   help="wall seconds between creating the publishers and the first message, for discovery "
                        f"(default {DEFAULT_DELAY_S:g})")
    p.add_argument("--qos-depth", type=_positive_int, default=DEFAULT_QOS_DEPTH, metavar="N",
                   help=f"keep-last depth of every publisher (default {DEFAULT_QOS_DEPTH})")
    return p


def say(text: str) -> None:
    """A status line on stdout; a closed stdout (`replay.sh ... | head`) does not stop the replay."""
    try:
        print(text, flush=True)
    except (BrokenPipeError, ValueError):
        try:
            sys.stdout = open("/dev/null", "w")  # noqa: SIM115 - lives as long as the process
        except OSError:
            pass


def truncated_message(bag: str) -> str:
    return f"{bag}: truncated, run bag.sh repair {bag}"


# -- QoS -----------------------------------------------------------------------------------

def _duration(value):
    """rclpy Duration of a recorded {sec, nsec}; None for infinite or 0 (= the default)."""
    from rclpy.duration import Duration

    if not isinstance(value, dict):
        return None
    sec, nsec = int(value.get("sec", 0)), int(value.get("nsec", 0))
    if (sec, nsec) in ((INFINITE_DURATION["sec"], INFINITE_DURATION["nsec"]), (0, 0)):
        return None
    return Duration(seconds=sec, nanoseconds=nsec)


def replay_qos(profiles, depth: int = DEFAULT_QOS_DEPTH):
    """A publisher QoS that serves every subscriber the recorded publishers served: reliable if one
    of them offered reliable, transient local if one offered it (an offer that strong serves the
    weaker requests too); liveliness and finite durations as recorded (the first profile's);
    keep-last ``depth`` (rosbag2 records history as unknown, depth 0). No profile: reliable,
    volatile (rosbag2's default)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

    profiles = list(profiles)
    reliable = not profiles or any(p.get("reliability") == "reliable" for p in profiles)
    latched = any(p.get("durability") == "transient_local" for p in profiles)
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(depth),
                     reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
    if profiles:
        first = profiles[0]
        liveliness = {"automatic": LivelinessPolicy.AUTOMATIC,
                      "manual_by_topic": LivelinessPolicy.MANUAL_BY_TOPIC}.get(first.get("liveliness"))
        if liveliness is not None:
            qos.liveliness = liveliness
        for key in ("deadline", "lifespan", "liveliness_lease_duration"):
            value = _duration(first.get(key))
            if value is not None:
                setattr(qos, key, value)
        qos.avoid_ros_namespace_conventions = bool(first.get("avoid_ros_namespace_conventions", False))
    return qos


def qos_text(qos) -> str:
    return f"{qos.reliability.name.lower()}, {qos.durability.name.lower()}, keep last {qos.depth}"


# -- replaying -----------------------------------------------------------------------------

class _Stop(Exception):
    """SIGINT/SIGTERM arrived."""


class Replayer:
    """Publishers for a bag's topics and the paced loop over its messages."""

    def __init__(self, args, info, topics: dict[str, str]):
        import rclpy
        from rclpy.parameter import Parameter
        from rclpy.signals import SignalHandlerOptions
        from rosgraph_msgs.msg import Clock

        from glider_mission.recorder_node import message_type_class
        from ocean_env.ros.qos import CLOCK

        self.args = args
        self.info = info
        self.signals: list[int] = []
        self.rclpy = rclpy
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        self._previous = {sig: signal.signal(sig, lambda number, frame: self.signals.append(number))
                          for sig in (signal.SIGINT, signal.SIGTERM)}
        self.node = rclpy.create_node("replay", start_parameter_services=False, parameter_overrides=[
            Parameter("use_sim_time", Parameter.Type.BOOL, False)])
        self.publishers = {}
        self.skipped: dict[str, str] = {}
        profiles = {t.name: t.offered_qos_profiles for t in info.topics}
        for name, type_name in topics.items():
            try:
                msg_class = message_type_class(type_name)
            except (ValueError, ImportError, AttributeError) as err:
                self.skipped[name] = f"{type_name} does not import ({err})"
                continue
            qos = replay_qos(profiles.get(name, ()), args.qos_depth)
            self.publishers[name] = (self.node.create_publisher(msg_class, name, qos), qos, type_name)
        self._clock_class = Clock
        self.clock_publisher = None
        if not args.no_clock and CLOCK_TOPIC not in topics:
            self.clock_publisher = self.node.create_publisher(Clock, CLOCK_TOPIC, CLOCK)
        self._last_clock_ns = -1

    # -- helpers ---------------------------------------------------------------------------

    def _check(self) -> None:
        if self.signals or not self.rclpy.ok():
            raise _Stop

    def _publish_clock(self, ns: int) -> None:
        if self.clock_publisher is None or ns == self._last_clock_ns:
            return
        msg = self._clock_class()
        msg.clock.sec, msg.clock.nanosec = divmod(int(ns), 1_000_000_000)
        self.clock_publisher.publish(msg)
        self._last_clock_ns = ns

    def _wait_until(self, wall_target: float, wall0: float, sim0: int, sim_target: int) -> None:
        """Sleep (in the main loop, <= 50 ms at a time) until wall_target; the made-here clock
        advances meanwhile at --clock-hz."""
        rate = self.args.rate
        clock_period = 1.0 / self.args.clock_hz if self.args.clock_hz > 0 else None
        next_clock = time.monotonic() + clock_period if clock_period else math.inf
        while True:
            self._check()
            now = time.monotonic()
            if now >= wall_target:
                return
            if self.clock_publisher is not None and now >= next_clock:
                sim_now = min(sim_target - 1, sim0 + int((now - wall0) * rate * 1e9))
                if sim_now > self._last_clock_ns:
                    self._publish_clock(sim_now)
                next_clock = now + clock_period
            time.sleep(max(0.0, min(0.05, wall_target - now, next_clock - now)))

    # -- the loop --------------------------------------------------------------------------

    def run(self) -> int:
        args, info = self.args, self.info
        topics = list(self.publishers)
        start_ns = info.starting_time_ns + int(round(args.start * 1e9))
        clock = ("none (--no-clock)" if args.no_clock else
                 "the bag's /clock" if CLOCK_TOPIC in self.publishers else "made here from the log times")
        rate = "as fast as possible" if args.rate == 0 else f"{args.rate:g}x simulated time"
        say(f"{PROG}: {info.directory}: {len(topics)} topics, simulated {start_ns / 1e9:.3f} .. "
            f"{info.end_time_ns / 1e9:.3f} s; rate {rate}; clock: {clock}")
        for name, (_, qos, type_name) in sorted(self.publishers.items()):
            say(f"  {name} [{type_name}] {qos_text(qos)}")
        for name, why in sorted(self.skipped.items()):
            sys.stderr.write(f"{PROG}: not replaying {name}: {why}\n")
        try:
            end = time.monotonic() + args.delay
            while time.monotonic() < end:
                self._check()
                time.sleep(0.05)
            passes = 0
            while True:
                passes += 1
                count, wall_s = self._one_pass(topics, start_ns)
                say(f"{PROG}: pass {passes}: {count} messages in {wall_s:.2f} s wall")
                if not args.loop:
                    break
                self._last_clock_ns = -1
        except _Stop:
            say(f"{PROG}: stopped")
            return 0
        # Let reliable subscribers take what is still in flight before the publishers go.
        deadline = time.monotonic() + ACK_WAIT_S
        from rclpy.duration import Duration
        for publisher, _, _ in self.publishers.values():
            remaining = deadline - time.monotonic()
            if remaining <= 0 or self.signals:
                break
            publisher.wait_for_all_acked(Duration(nanoseconds=int(remaining * 1e9)))
        return 0

    def _one_pass(self, topics: list[str], start_ns: int) -> tuple[int, float]:
        rate = self.args.rate
        wall0 = time.monotonic()
        count = 0
        for message in iter_messages(self.info.directory, topics=topics):
            if message.log_time_ns < start_ns:
                continue
            publisher = self.publishers.get(message.topic)
            if publisher is None:
                continue
            if rate > 0:
                target = wall0 + (message.log_time_ns - start_ns) / 1e9 / rate
                if target > time.monotonic():
                    self._wait_until(target, wall0, start_ns, message.log_time_ns)
            else:
                self._check()
            self._publish_clock(message.log_time_ns)
            publisher[0].publish(bytes(message.data))
            count += 1
        return count, time.monotonic() - wall0

    def close(self) -> None:
        try:
            self.node.destroy_node()
        finally:
            self.rclpy.try_shutdown()
            for sig, handler in self._previous.items():
                signal.signal(sig, handler)


def select_topics(info, wanted: list[str] | None, no_clock: bool) -> tuple[dict[str, str], list[str]]:
    """Topic -> type to replay, and the wanted names the bag does not have. The bag's /clock
    is always replayed (unless no_clock): it is the mission's time."""
    available = {t.name: t.type for t in info.topics}
    if not wanted:
        chosen = dict(available)
    else:
        names = [w if w.startswith("/") else "/" + w for w in wanted]
        missing = [n for n in names if n not in available]
        if missing:
            return {}, missing
        chosen = {n: available[n] for n in names}
        if CLOCK_TOPIC in available:
            chosen[CLOCK_TOPIC] = available[CLOCK_TOPIC]
    if no_clock:
        chosen.pop(CLOCK_TOPIC, None)
    return chosen, []


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else argv
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        info = bag_info(args.bag)
    except BagNotFoundError as err:
        sys.stderr.write(f"{PROG}: {err}\n")
        return 2
    if info.truncated:
        sys.stderr.write(f"{PROG}: {truncated_message(args.bag)} ({info.truncated_reason})\n")
        return 3
    topics, missing = select_topics(info, args.topics, args.no_clock)
    if missing:
        try:
            parser.error(f"--topics: {', '.join(missing)} not in the bag (allowed: "
                         f"{', '.join(t.name for t in info.topics) or 'none: the bag is empty'})")
        except SystemExit as exc:
            return int(exc.code)
    if args.start * 1e9 > info.duration_ns:
        try:
            parser.error(f"--start {args.start:g}: the bag lasts only {info.duration_ns / 1e9:g} simulated seconds "
                         f"(allowed: 0 .. {info.duration_ns / 1e9:g})")
        except SystemExit as exc:
            return int(exc.code)
    replayer = Replayer(args, info, topics)
    try:
        if not replayer.publishers:
            for name, why in sorted(replayer.skipped.items()):
                sys.stderr.write(f"{PROG}: not replaying {name}: {why}\n")
            sys.stderr.write(f"{PROG}: {args.bag}: no topic to replay\n")
            return 1
        return replayer.run()
    except BagDamagedError as err:  # a chunk failed its CRC mid-replay: what came before it was replayed
        sys.stderr.write(f"{PROG}: {args.bag}: damaged, run bag.sh repair {args.bag} ({err})\n")
        return 3
    except BagTruncatedError:
        sys.stderr.write(f"{PROG}: {truncated_message(args.bag)}\n")
        return 3
    finally:
        replayer.close()


if __name__ == "__main__":
    sys.exit(main())
