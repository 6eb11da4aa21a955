"""Issue 8 item 15: the recorder under load (20 gliders, nominal and 10x the nominal message rate).

A load generator (this file run as a script, a process of its own) publishes the per-glider topics
of 20 gliders with the project's QoS (ocean_env/ros/qos.py): GliderState (truth), NavigationFix,
ControlCommand, PredictedTrajectory with 21 points, InboxBatch holding the 19 other gliders'
predictions, one step of each per glider per step, /clock first (10 simulated s per step). It
counts what it sent per topic. ``recorder_node`` runs as a process; after the load it gets SIGINT
and must exit 0. Checked: per topic, metadata.yaml counts = the MCAP statistics; what was sent =
what was recorded + what the recorder counted as lost (its ``recorder_stats`` MCAP metadata record
and metadata.yaml ``custom_data.recorder_stats``); at the nominal rate nothing is lost; the
recorder's peak RSS (VmHWM, also stored in the bag) stays bounded.

Nominal: 10 steps per wall second (1000 messages/s for 20 gliders, about the lockstep's speed
measured with 5 gliders, docs/ros.md); 10x: 100 steps/s, as fast as the generator can (it reports
the rate it reached). The default run has a 5 s nominal variant; the 60 s runs are `fault`.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]
GLIDERS = 20
POINTS = 21
NOMINAL_STEPS_PER_S = 10.0
TOPICS = ("state", "navigation_fix", "control_command", "predicted_trajectory", "inbox")
RSS_LIMIT_KIB = 1_500_000  # "bounded": far below the machine's memory; the figure is printed


# -- the load generator (run as a script) ---------------------------------------------------------

def generate(duration_s: float, steps_per_s: float, out_json: str, match_timeout_s: float = 60.0) -> int:
    import array

    import rclpy
    from glider_msgs.msg import ControlCommand, GliderState, InboxBatch, NavigationFix, PredictedTrajectory
    from rclpy.duration import Duration
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock

    from glider_ros.ros import qos

    rclpy.init()
    node = rclpy.create_node("load_generator", start_parameter_services=False)
    profiles = {"state": (GliderState, qos.TRUTH), "navigation_fix": (NavigationFix, qos.CONTROL),
                "control_command": (ControlCommand, qos.CONTROL_LIVELY),
                "predicted_trajectory": (PredictedTrajectory, qos.CONTROL_LIVELY), "inbox": (InboxBatch, qos.CONTROL)}
    pubs = {}
    for g in range(1, GLIDERS + 1):
        for t in TOPICS:
            cls, profile = profiles[t]
            pubs[f"/glider_{g}/{t}"] = node.create_publisher(cls, f"/glider_{g}/{t}", profile)
    clock_pub = node.create_publisher(Clock, "/clock", qos.CLOCK)
    sent = {name: 0 for name in pubs}
    sent["/clock"] = 0

    def clock(k: int) -> None:
        msg = Clock()
        msg.clock.sec = 10 * k + 1
        clock_pub.publish(msg)
        sent["/clock"] += 1

    # The recorder subscribes once /clock has a time and it has seen the topics (discovery): tick the
    # clock at step 0 until every publisher has its subscriber, so that no message precedes them.
    deadline = time.monotonic() + match_timeout_s
    while any(p.get_subscription_count() < 1 for p in pubs.values()):
        if time.monotonic() > deadline:
            missing = [n for n, p in pubs.items() if p.get_subscription_count() < 1]
            sys.stderr.write(f"load_generator: no subscriber for {len(missing)} topics, e.g. {missing[:3]}\n")
            return 1
        clock(0)
        time.sleep(0.2)

    def trajectory(g: int, k: int) -> PredictedTrajectory:
        m = PredictedTrajectory(glider_id=g, step_index=k, incarnation=7, leader_id=1, is_leader=g == 1, dt_s=10.0)
        m.header.stamp.sec = 10 * k + 1
        m.x_m = array.array("d", [100.0 * g + 5.0 * j for j in range(POINTS)])
        m.y_m = array.array("d", [-3.0 * g + 0.5 * j for j in range(POINTS)])
        return m

    t0 = time.monotonic()
    steps = 0
    for k in range(1, int(round(duration_s * steps_per_s)) + 1):
        target = t0 + k / steps_per_s
        now = time.monotonic()
        if now > t0 + duration_s:
            break  # the rate asked for was not reached: duration_s of wall time bounds the run
        if target > now:
            time.sleep(target - now)
        steps = k
        clock(k)
        trajs = {g: trajectory(g, k) for g in range(1, GLIDERS + 1)}
        for g in range(1, GLIDERS + 1):
            ns = f"/glider_{g}/"
            s = GliderState(glider_id=g, step_index=k, x_m=float(k), y_m=float(g), battery_fraction=1.0)
            pubs[ns + "state"].publish(serialize_message(s))
            f = NavigationFix(glider_id=g, step_index=k, x_m=float(k), y_m=float(g))
            pubs[ns + "navigation_fix"].publish(serialize_message(f))
            c = ControlCommand(glider_id=g, step_index=k, incarnation=7, pitch_cmd_rad=0.4, buoyancy_cmd_ml=200.0)
            pubs[ns + "control_command"].publish(serialize_message(c))
            pubs[ns + "predicted_trajectory"].publish(serialize_message(trajs[g]))
            inbox = InboxBatch(step_index=k, destination_id=g)
            inbox.trajectories = [trajs[o] for o in trajs if o != g]
            pubs[ns + "inbox"].publish(serialize_message(inbox))
            for t in TOPICS:
                sent[ns + t] += 1
    wall = time.monotonic() - t0
    # Reliable: let the recorder acknowledge what is in flight (bounded).
    ack_deadline = time.monotonic() + 20.0
    for p in pubs.values():
        left = ack_deadline - time.monotonic()
        if left <= 0:
            break
        p.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
    total = sum(v for n, v in sent.items() if n != "/clock")
    pathlib.Path(out_json).write_text(json.dumps({"sent": sent, "steps": steps, "wall_s": wall,
                                                  "messages_per_s": total / wall if wall > 0 else 0.0}))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


# -- the test ---------------------------------------------------------------------------------------

def _vmhwm_kib(pid: int) -> int | None:
    try:
        for line in pathlib.Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    except (OSError, ValueError):
        return None
    return None


def run_load(tmp_path: pathlib.Path, env: dict, duration_s: float, steps_per_s: float) -> dict:
    bag = tmp_path / "bag"
    params = tmp_path / "recorder.yaml"
    params.write_text(json.dumps({"/**/recorder": {"ros__parameters": {
        "output_dir": str(bag), "topic_discovery_period_s": 0.2, "flush_period_s": 1.0}}}))
    rec_log = open(tmp_path / "recorder.log", "w")  # noqa: SIM115 - closed in the finally
    recorder = subprocess.Popen([sys.executable, "-P", "-m", "glider_bag.recorder_node", "--ros-args",
                                 "--params-file", str(params)], stdout=rec_log, stderr=subprocess.STDOUT,
                                env=env, start_new_session=True)
    gen = None
    peak = [0]
    try:
        sent_json = tmp_path / "sent.json"
        gen = subprocess.Popen([sys.executable, "-P", __file__, "--generate", "--duration-s", str(duration_s),
                                "--steps-per-s", str(steps_per_s), "--out", str(sent_json)], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
        deadline = time.monotonic() + duration_s * 3 + 120
        while gen.poll() is None:
            assert time.monotonic() < deadline, "the load generator did not finish in time"
            peak[0] = max(peak[0], _vmhwm_kib(recorder.pid) or 0)
            time.sleep(0.5)
        out, err = gen.communicate(timeout=10)
        assert gen.returncode == 0, f"load generator exit {gen.returncode}: {err}"
        peak[0] = max(peak[0], _vmhwm_kib(recorder.pid) or 0)
        t_sig = time.monotonic()
        recorder.send_signal(signal.SIGINT)
        rc = recorder.wait(timeout=60)
        stop_s = time.monotonic() - t_sig
    finally:
        for proc in (gen, recorder):
            if proc is not None and proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=10)
        rec_log.close()
    log = (tmp_path / "recorder.log").read_text()
    assert rc == 0, f"recorder exit {rc}:\n{log[-3000:]}"
    assert "Traceback" not in log, log[-3000:]
    return {"bag": bag, "gen": json.loads(sent_json.read_text()), "peak_kib": peak[0], "stop_s": stop_s, "log": log}


def check_bag(result: dict, *, expect_no_loss: bool) -> dict:
    import yaml
    from mcap.reader import make_reader

    from glider_bag.reader import bag_info

    bag = result["bag"]
    sent = result["gen"]["sent"]
    info = bag_info(bag)
    assert not info.truncated
    counts = info.topic_counts() if callable(getattr(info, "topic_counts", None)) else {
        t.name: t.message_count for t in info.topics}
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    yaml_counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    with open(next(bag.glob("*.mcap")), "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        mcap_counts = {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}
        records = {m.name: m.metadata for m in reader.iter_metadata()}
    assert yaml_counts == mcap_counts == counts
    assert "recorder_stats" in records, f"no recorder_stats record: {sorted(records)}"
    stats_record = records["recorder_stats"]
    stats = json.loads(meta["custom_data"]["recorder_stats"])
    topics = json.loads(stats_record["topics"])
    assert int(stats_record["lost_total"]) == stats["lost_total"]
    glider_topics = [n for n in sent if n != "/clock"]
    problems = []
    lost_total = 0
    for name in glider_topics:
        recorded = mcap_counts.get(name, 0)
        lost = topics.get(name, {}).get("lost", 0)
        lost_total += lost
        if expect_no_loss and (recorded != sent[name] or lost):
            problems.append(f"{name}: sent {sent[name]}, recorded {recorded}, lost {lost}")
        elif recorded + lost != sent[name]:
            problems.append(f"{name}: sent {sent[name]} != recorded {recorded} + counted lost {lost}")
    figures = {"messages_per_s": round(result["gen"]["messages_per_s"]), "steps": result["gen"]["steps"],
               "sent": sum(sent[n] for n in glider_topics), "recorded": sum(mcap_counts.get(n, 0) for n in glider_topics),
               "lost_counted": lost_total, "peak_rss_kib_sampled": result["peak_kib"],
               "peak_rss_kib_stored": stats.get("max_rss_kib"), "sigint_to_exit_s": round(result["stop_s"], 2)}
    print(f"recorder load figures: {figures}")
    assert not problems, f"{len(problems)} topics wrong, e.g. {problems[:5]}; figures {figures}"
    assert result["peak_kib"] < RSS_LIMIT_KIB, figures
    return figures


def test_recorder_nominal_rate_short(tmp_path, own_domain_env):
    """Default run: 5 s at the nominal rate, nothing lost, totals stored in the bag."""
    check_bag(run_load(tmp_path, own_domain_env, 5.0, NOMINAL_STEPS_PER_S), expect_no_loss=True)


@pytest.mark.fault
def test_recorder_nominal_rate_60s(tmp_path, own_domain_env):
    check_bag(run_load(tmp_path, own_domain_env, 60.0, NOMINAL_STEPS_PER_S), expect_no_loss=True)


@pytest.mark.fault
def test_recorder_overload_10x_60s(tmp_path, own_domain_env):
    """10x the nominal rate for 60 s: every message either recorded or counted as lost; memory bounded."""
    check_bag(run_load(tmp_path, own_domain_env, 60.0, 10 * NOMINAL_STEPS_PER_S), expect_no_loss=False)


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--generate", action="store_true")
    parser.add_argument("--duration-s", type=float, default=5.0)
    parser.add_argument("--steps-per-s", type=float, default=NOMINAL_STEPS_PER_S)
    parser.add_argument("--out", required=True)
    a = parser.parse_args()
    sys.exit(generate(a.duration_s, a.steps_per_s, a.out))
