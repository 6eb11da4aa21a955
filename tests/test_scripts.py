"""The shell scripts as a user meets them: help, bad arguments, env.sh defaults, test.sh domains."""

from __future__ import annotations

import json
import os
import re

import pytest
from testing_helpers import REPO, run

SCRIPTS = REPO / "bringup_scripts"


@pytest.mark.parametrize("script", ["setup.sh", "test.sh", "run_mission.sh"])
def test_help_exits_0_with_usage(script):
    result = run(["bash", str(SCRIPTS / script), "--help"], timeout_s=30)
    assert result.returncode == 0 and result.stdout.startswith("Usage:"), result.stdout + result.stderr


@pytest.mark.parametrize("script", ["setup.sh", "run_mission.sh"])
def test_unknown_argument_exits_2_and_names_it(script):
    result = run(["bash", str(SCRIPTS / script), "--no-such-flag"], timeout_s=30)
    assert result.returncode == 2
    assert "--no-such-flag" in result.stderr and "allowed" in result.stderr


def _env_after_sourcing(extra: dict[str, str], unset=("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")):
    env = {k: v for k, v in os.environ.items() if k not in unset}
    env.update(extra)
    return run(["bash", "-c", f". {SCRIPTS / 'env.sh'} && echo \"$ROS_DOMAIN_ID $ROS_AUTOMATIC_DISCOVERY_RANGE "
                "$RMW_IMPLEMENTATION\" && python -c 'import rclpy, glider_msgs.msg; print(\"importable\")'"],
               env=env, timeout_s=60)


def test_env_sh_defaults_to_localhost_and_domain_17():
    result = _env_after_sourcing({})
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == ["17 LOCALHOST rmw_fastrtps_cpp", "importable"]


def test_env_sh_keeps_user_overrides():
    result = _env_after_sourcing({"ROS_DOMAIN_ID": "88", "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"})
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines()[0] == "88 SUBNET rmw_fastrtps_cpp"


@pytest.mark.parametrize("name, value", [("ROS_DOMAIN_ID", "abc"), ("ROS_DOMAIN_ID", "233"),
                                         ("ROS_AUTOMATIC_DISCOVERY_RANGE", "EVERYWHERE")])
def test_env_sh_refuses_bad_values(name, value):
    result = _env_after_sourcing({name: value})
    assert result.returncode == 2
    assert name in result.stderr and value in result.stderr and "allowed" in result.stderr


def test_parallel_test_runs_get_different_domains():
    # This run holds its own domain's lock; a second test.sh started now must pick another.
    result = run(["bash", str(SCRIPTS / "test.sh"), "--no-setup", "--collect-only", "-q",
                  str(REPO / "tests" / "test_scripts.py")], timeout_s=120)
    match = re.search(r"ROS_DOMAIN_ID=(\d+) \(locked", result.stdout)
    assert result.returncode == 0 and match, result.stdout + result.stderr
    assert match.group(1) != os.environ["ROS_DOMAIN_ID"]
    assert 50 <= int(match.group(1)) <= 101


def test_run_mission_flies_over_dds_and_matches_the_inprocess_engine(own_domain_env, tmp_path):
    # A short mission over DDS (one process per node) that enters the silent zone with a lossy
    # channel: leader evaluations, drops, dormancy and reactivation all take part. Its true
    # trajectories must equal the in-process engine's (docs/ros.md: to 1e-9; measured: exactly).
    from ocean_env.scenario import default_scenario_path, dump_scenario, load_scenario, scenario_from_mapping

    mapping = load_scenario(default_scenario_path("default")).to_mapping()
    mapping["formation"]["glider_count"] = 3
    mapping["track"]["start_x_m"] = -700.0
    mapping["comms"]["loss_probability"] = 0.3
    scenario_file = tmp_path / "lossy.yaml"
    scenario_file.write_text(dump_scenario(scenario_from_mapping(mapping)))
    out = tmp_path / "run"
    result = run(["bash", str(SCRIPTS / "run_mission.sh"), str(scenario_file), "--steps", "300", "--out", str(out),
                  "--compare-inprocess", "--json", "--deadline-s", "20"], env=own_domain_env, timeout_s=600)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "types intact in both directions" in result.stdout  # the preflight ran
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["steps"] == 300 and summary["gliders"] == 3
    assert summary["dormant_substitutions"] == 0
    assert summary["max_abs_difference_vs_inprocess"] <= 1e-9
    assert (out / "scenario.yaml").is_file() and (out / "simulator_log.npz").is_file()
    # Every run is recorded: the bag holds every step of every lockstep stream and every message's fate.
    from glider_bag.reader import bag_info

    counts = bag_info(out / "bag").topic_counts
    for g in (1, 2, 3):
        assert counts[f"/glider_{g}/control_command"] == 300
        assert counts[f"/glider_{g}/inbox"] == 300
    # One event per dropped message (a drop is never silent); with 30 % loss and the zone, many.
    from glider_mission.engine import run_mission
    from ocean_env.scenario import load_scenario as _load

    reference = run_mission(_load(scenario_file), steps=300)
    assert counts["/comms/events"] == int((~reference.comms_events["delivered"]).sum()) > 0
    assert counts["/leader/announcement"] >= 1
    _check_bag_with_independent_readers(out / "bag", counts)
    _check_viz_topics(out / "bag", counts, gliders=3, steps=300)
    _check_bag_viz_on_a_bag_without_viz(out / "bag", tmp_path)


VIZ_TYPES = {"pose": "geometry_msgs/msg/PoseStamped", "track": "nav_msgs/msg/Path", "plan": "nav_msgs/msg/Path",
             "fix": "sensor_msgs/msg/NavSatFix", "formation_error": "glider_msgs/msg/FormationError"}


def _viz_messages(bag):
    """topic -> [(log time, message)] of every viz topic, decoded by rosbags' own Jazzy types."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    from rosbags.typesys import get_types_from_msg

    store = get_typestore(Stores.ROS2_JAZZY)
    # The project's own type, from its .msg source (not from the bag's schema).
    store.register(get_types_from_msg((REPO / "glider_msgs" / "msg" / "FormationError.msg").read_text(),
                                      "glider_msgs/msg/FormationError"))
    out = {}
    with Reader(bag) as reader:
        wanted = [c for c in reader.connections if c.topic == "/viz/scene" or c.topic.split("/")[-1] in VIZ_TYPES]
        for conn, t_ns, raw in reader.messages(connections=wanted):
            out.setdefault(conn.topic, []).append((t_ns, store.deserialize_cdr(raw, conn.msgtype)))
        types = {c.topic: c.msgtype for c in wanted}
    return out, types


def _check_viz_topics(bag, counts, gliders, steps):
    """The viz node ran with the mission (run_mission.sh's default) and the bag holds its topics, in
    frame map, decodable by an independent reader; poses are the true states of their steps."""
    import numpy as np

    viz, types = _viz_messages(bag)
    assert types["/viz/scene"] == "visualization_msgs/msg/MarkerArray"
    for g in range(1, gliders + 1):
        for name, type_name in VIZ_TYPES.items():
            assert types[f"/glider_{g}/{name}"] == type_name
    frames = len(viz["/viz/scene"])
    assert steps // 6 - 2 <= frames <= steps // 6 + 1, frames  # one every 6 steps (it may miss the first)
    namespaces = set()
    for _, scene in viz["/viz/scene"]:
        assert all(m.header.frame_id == "map" for m in scene.markers)
        namespaces |= {m.ns for m in scene.markers if m.action == 0}
    assert {"domain", "silent_zones", "gliders", "leader", "formation_slots", "plans", "current",
            "vortex_centres"} <= namespaces
    from glider_bag.reader import iter_messages

    truth = {}
    for m in iter_messages(bag, topics=[f"/glider_{g}/state" for g in range(1, gliders + 1)], decode=True):
        stamp = m.decoded.header.stamp
        truth[(m.topic.split("/")[1], stamp.sec * 10**9 + stamp.nanosec)] = m.decoded
    for g in range(1, gliders + 1):
        poses = viz[f"/glider_{g}/pose"]
        assert len(poses) == frames
        for _, pose in poses:
            state = truth[(f"glider_{g}", pose.header.stamp.sec * 10**9 + pose.header.stamp.nanosec)]
            assert (pose.pose.position.x, pose.pose.position.y, pose.pose.position.z) == \
                (state.x_m, state.y_m, -state.depth_m)
        fixes = viz[f"/glider_{g}/fix"]
        assert all(np.isfinite(f.latitude) and abs(f.latitude - 18.0) < 0.1 for _, f in fixes)
        assert len(viz[f"/glider_{g}/plan"][-1][1].poses) > 1
        assert len(viz[f"/glider_{g}/track"]) >= 2
    _check_formation_errors(viz, gliders, frames, bag.parent / "scenario.yaml")


def _check_formation_errors(viz, gliders, frames, scenario_file):
    """Each frame's formation errors are those of the Table 4 metric on the frame's poses."""
    import numpy as np
    from glider_metrics.metrics import MissionSeries, formation_error_m
    from ocean_env.scenario import load_scenario

    scenario = load_scenario(scenario_file)
    offsets = np.asarray(scenario.formation.offsets_m(), dtype=float)
    poses = {g: {p.header.stamp.sec: p.pose.position for _, p in viz[f"/glider_{g}/pose"]} for g in range(1, gliders + 1)}
    errors = {g: {e.header.stamp.sec: e for _, e in viz[f"/glider_{g}/formation_error"]} for g in range(1, gliders + 1)}
    assert all(len(errors[g]) == frames for g in errors)
    for sec in errors[1]:
        leader = errors[1][sec].leader_id
        positions = np.array([[[poses[g][sec].x, poses[g][sec].y] for g in range(1, gliders + 1)]])
        series = MissionSeries(t_s=np.array([float(sec)]), positions_m=positions, energy_j=np.zeros((1, gliders)),
                               leader_index=np.array([leader - 1]), mode=np.ones((1, gliders), dtype=np.int8),
                               in_silent_zone=np.zeros((1, gliders), dtype=bool), slot_offsets_m=offsets,
                               track_heading_rad=float(scenario.track.initial_heading_rad()), dt_s=60.0)
        expected = formation_error_m(series)[0]
        for g in range(1, gliders + 1):
            e = errors[g][sec]
            assert e.header.frame_id == "map" and e.glider_id == g and e.leader_id == leader
            assert e.error_m == pytest.approx(expected[g - 1], abs=1e-6)
            assert e.error_m == pytest.approx(np.hypot(e.along_track_error_m, e.cross_track_error_m), abs=1e-9)
        assert errors[leader][sec].error_m == 0.0


def _check_bag_viz_on_a_bag_without_viz(bag, tmp_path):
    """bag.sh viz on a bag with no viz topics (as every bag recorded before them): the new bag has
    them, and its poses equal the live viz node's (the same truth at the same steps)."""
    from glider_bag.reader import bag_info, iter_messages
    from glider_bag.writer import BagWriter, offered_qos_profiles_yaml
    from mcap.reader import make_reader

    old = tmp_path / "old_bag"
    info = bag_info(bag)
    with open(info.files[0], "rb") as f:
        summary = make_reader(f).get_summary()
    schemas = {c.topic: summary.schemas[c.schema_id].data.decode() for c in summary.channels.values()}
    viz_topics = {t.name for t in info.topics if t.name == "/viz/scene" or t.name.split("/")[-1] in VIZ_TYPES}
    with BagWriter(old, custom_data=info.custom_data) as writer:
        for t in info.topics:
            if t.name not in viz_topics:
                writer.add_topic(t.name, t.type, schemas[t.name], offered_qos_profiles_yaml(t.offered_qos_profiles))
        writer.add_metadata("glider_mission", info.metadata["glider_mission"])
        for m in iter_messages(bag):
            if m.topic not in viz_topics:
                writer.write(m.topic, m.log_time_ns, m.publish_time_ns, m.data, sequence=m.sequence)
        writer.close()
    assert not viz_topics & set(bag_info(old).topic_counts)
    result = run(["bash", str(SCRIPTS / "bag.sh"), "viz", str(old), "--json"], timeout_s=300)
    assert result.returncode == 0, result.stdout + result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    new = tmp_path / "old_bag.viz"
    assert report["output"] == str(new)
    counts = bag_info(new).topic_counts
    assert viz_topics <= set(counts)
    for name, n in bag_info(old).topic_counts.items():
        assert counts[name] == n  # everything of the old bag is kept
    live, _ = _viz_messages(bag)
    rebuilt, _ = _viz_messages(new)
    live_poses = {p.header.stamp.sec: p.pose for _, p in live["/glider_2/pose"]}
    rebuilt_poses = {p.header.stamp.sec: p.pose for _, p in rebuilt["/glider_2/pose"]}
    common = sorted(set(live_poses) & set(rebuilt_poses))
    assert len(common) >= len(live_poses) - 1 and common
    for sec in common:
        assert live_poses[sec] == rebuilt_poses[sec]
    again = run(["bash", str(SCRIPTS / "bag.sh"), "viz", str(old)], timeout_s=60)
    assert again.returncode == 2 and "exists already" in again.stderr
    deep = run(["bash", str(SCRIPTS / "bag.sh"), "viz", str(old), "--out", str(tmp_path / "deep"),
                "--current-depth-m", "12000"], timeout_s=60)
    assert deep.returncode == 2 and "--current-depth-m '12000': allowed a depth in [0, 11000] m" in deep.stderr
    assert not (tmp_path / "deep").exists()


def _check_bag_with_independent_readers(bag, counts):
    """The bag read by rosbags (rosbag2 reader) and by the mcap reader with mcap_ros2's decoder:
    the same topics and counts; every blackout drop is a CommsEvent; no prediction crosses one."""
    import pathlib

    import numpy as np
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.rosbag2 import Reader

    with Reader(bag) as reader:
        rosbags_counts = {}
        for conn in reader.connections:
            rosbags_counts[conn.topic] = rosbags_counts.get(conn.topic, 0) + conn.msgcount
    assert rosbags_counts == counts
    in_zone = {}  # (step, glider id) -> inside a silent zone (ground truth)
    dropped_zone, dropped_any, events, inbox_pairs = set(), set(), 0, []
    mcap_file = next(pathlib.Path(bag).glob("*.mcap"))
    with open(mcap_file, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, msg in reader.iter_decoded_messages():
            if channel.topic.endswith("/state"):
                in_zone[(msg.step_index, msg.glider_id)] = msg.in_silent_zone
            elif channel.topic == "/comms/events":
                events += 1
                assert not msg.delivered
                if msg.topic.endswith("/predicted_trajectory"):
                    dropped_any.add((msg.message_step_index, msg.source_id, msg.destination_id))
                if not msg.delivered and msg.reason == 1:  # REASON_SILENT_ZONE
                    dropped_zone.add((msg.message_step_index, msg.source_id, msg.destination_id))
            elif channel.topic.endswith("/inbox"):
                inbox_pairs += [(msg.step_index, t.glider_id, msg.destination_id) for t in msg.trajectories]
    assert events == counts["/comms/events"]
    # What was delivered (the inbox batches) plus what was dropped covers every prediction offered.
    assert len(inbox_pairs) + sum(1 for key in dropped_any if key[1] != 0 and key[2] != 0) == 300 * 3 * 2
    assert any(in_zone.values()), "the mission entered the silent zone"
    for step, src, dst in inbox_pairs:
        assert not in_zone[(step, src)] and not in_zone[(step, dst)], (step, src, dst)
    # Every prediction offered from or to a glider in the zone was dropped, as an event.
    for (step, gid), inside in in_zone.items():
        if inside and (step, gid) in in_zone:
            for other in (1, 2, 3):
                if other != gid and step < 300:
                    assert (step, gid, other) in dropped_zone and (step, other, gid) in dropped_zone
    assert np.isfinite(len(dropped_zone)) and dropped_zone


def test_lossy_link_mode_loads_the_profile_and_still_matches_the_engine(own_domain_env, tmp_path):
    # --lossy-link (docs/ros.md, "Lossy links"): every node gets the shipped Fast DDS profile and a
    # 10 s lease; on a loss-free link the run is unchanged. Fast DDS only logs a profile it cannot
    # parse, so the nodes' logs are searched for its XML parser's complaints.
    out = tmp_path / "run"
    result = run(["bash", str(SCRIPTS / "run_mission.sh"), "--gliders", "3", "--steps", "20", "--out", str(out),
                  "--skip-preflight", "--lossy-link", "--compare-inprocess", "--json", "--no-bag"],
                 env=own_domain_env, timeout_s=300)
    assert result.returncode == 0, result.stdout + result.stderr
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["liveliness_lease_s"] == "10.0"
    assert summary["dds_profiles_file"] == str(REPO / "bringup_scripts" / "dds" / "lossy_link.xml")
    assert summary["max_abs_difference_vs_inprocess"] <= 1e-9
    logs = "".join(p.read_text(errors="replace") for p in (out / "logs").glob("*.log"))
    assert "XMLPARSER" not in logs and "XMLPROFILEPARSER" not in logs, logs[-2000:]


def test_the_old_executor_flies_the_same_mission(own_domain_env, tmp_path):
    # --executor single (SingleThreadedExecutor, the default before issue 18): the same
    # trajectories as the engine, hence as the default EventsExecutor's run above, and the bag
    # says which executor flew it. Every node wrote its CPU time as it left.
    out = tmp_path / "run"
    result = run(["bash", str(SCRIPTS / "run_mission.sh"), "--gliders", "3", "--steps", "40", "--out", str(out),
                  "--skip-preflight", "--executor", "single", "--compare-inprocess", "--json"],
                 env=own_domain_env, timeout_s=300)
    assert result.returncode == 0, result.stdout + result.stderr
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["executor"] == "single" and summary["max_abs_difference_vs_inprocess"] == 0.0
    assert set(summary["cpu_s_per_node"]) == {"simulator", "comms", "leader", "recorder", "viz", "controller_1",
                                              "controller_2", "controller_3"}
    assert all(v > 0.0 for v in summary["cpu_s_per_node"].values())
    assert 0.0 < summary["startup_s"] < summary["wall_s"]
    from glider_bag.reader import bag_info

    assert bag_info(out / "bag").metadata["glider_mission"]["executor"] == "single"


def test_bench_mission_prints_the_figures_and_its_json(own_domain_env, tmp_path):
    out = tmp_path / "bench"
    result = run(["bash", str(SCRIPTS / "bench_mission.sh"), "--gliders", "2", "--steps", "15", "--out", str(out),
                  "--json"], env=own_domain_env, timeout_s=300)
    assert result.returncode == 0, result.stdout + result.stderr
    figures = json.loads(result.stdout.strip().splitlines()[-1])
    for key in ("wall_s", "startup_s", "steps", "gliders", "real_time_factor", "ms_per_step", "executor",
                "max_trajectory_diff_m"):
        assert key in figures, key
    assert figures["steps"] == 15 and figures["gliders"] == 2 and figures["executor"] == "events"
    assert figures["max_trajectory_diff_m"] == 0.0 and figures["identical_to_engine"] is True
    assert 0.0 < figures["startup_s"] < figures["wall_s"]
    assert abs(figures["ms_per_step"] - 1000.0 * figures["wall_s"] / 15) < 1e-6
    assert "largest trajectory difference" in result.stdout and (out / "bag" / "metadata.yaml").is_file()
    assert figures["viz"] is True and "viz" in figures["cpu_s_per_node"]
    assert figures["gliders_per_process"] == 1
    assert sorted(n for n in figures["cpu_s_per_node"] if n.startswith("controller")) == ["controller_1", "controller_2"]
    no_viz = run(["bash", str(SCRIPTS / "bench_mission.sh"), "--gliders", "2", "--steps", "15", "--no-viz",
                  "--gliders-per-process", "2", "--json"], env=own_domain_env, timeout_s=300)
    assert no_viz.returncode == 0, no_viz.stdout + no_viz.stderr
    figures = json.loads(no_viz.stdout.strip().splitlines()[-1])
    assert figures["viz"] is False and "viz" not in figures["cpu_s_per_node"] and figures["identical_to_engine"]
    # Both controllers in one process: one CPU report for them.
    assert figures["gliders_per_process"] == 2
    assert len([n for n in figures["cpu_s_per_node"] if n.startswith("controller")]) == 1, figures["cpu_s_per_node"]
    bad = run(["bash", str(SCRIPTS / "bench_mission.sh"), "--executor", "fast"], env=own_domain_env, timeout_s=60)
    assert bad.returncode == 2 and "--executor" in bad.stderr


def test_run_mission_bad_arguments_exit_2(ros_env, tmp_path):
    for args, needle in ((["--controller", "pid"], "--controller"), (["--steps", "0"], "--steps"),
                         ([str(tmp_path / "missing.yaml")], "missing.yaml"),
                         (["--liveliness-lease-s", "0.1"], "--liveliness-lease-s"),
                         (["--liveliness-lease-s", "nan"], "[0.5, 600]"),
                         (["--executor", "multi"], "--executor"),
                         (["--viz-current-depth-m", "-3"], "--viz-current-depth-m '-3': allowed a depth in [0, 11000] m"),
                         (["--viz-current-depth-m", "inf"], "--viz-current-depth-m 'inf'")):
        result = run(["bash", str(SCRIPTS / "run_mission.sh"), *args, "--out", str(tmp_path / "out")],
                     env=ros_env, timeout_s=120)
        assert result.returncode == 2, result.stdout + result.stderr
        assert needle in result.stderr
        assert not (tmp_path / "out").exists()
    # The variables the nodes read: refused once by the launcher, naming them, before anything is written.
    broken_xml = tmp_path / "broken.xml"
    broken_xml.write_text("<profiles><data_writer></profiles>")
    for name, value in (("GLIDER_LIVELINESS_LEASE_S", "two"), ("GLIDER_LIVELINESS_LEASE_S", "1e9"),
                        ("GLIDER_FAULT_STOP_AT", "2"), ("GLIDER_FAULT_STOP_AT", "0:5"),
                        ("GLIDER_EXECUTOR", "multi"), ("RMW_FASTRTPS_PUBLICATION_MODE", "sync"),
                        ("FASTRTPS_DEFAULT_PROFILES_FILE", str(tmp_path / "no_such_profiles.xml")),
                        ("FASTRTPS_DEFAULT_PROFILES_FILE", str(broken_xml))):
        result = run(["bash", str(SCRIPTS / "run_mission.sh"), "--out", str(tmp_path / "out")],
                     env=dict(ros_env, **{name: value}), timeout_s=120)
        assert result.returncode == 2, result.stdout + result.stderr
        assert f"{name}={value!r}" in result.stderr and "allowed" in result.stderr, result.stderr
        assert not (tmp_path / "out").exists()


def test_a_misspelled_node_parameter_is_refused(ros_env, tmp_path):
    # rclpy ignores overrides of undeclared parameters; the nodes refuse them, naming the key.
    from ocean_env.scenario import default_scenario_path

    params = tmp_path / "p.yaml"
    params.write_text("/**:\n  ros__parameters:\n    glider_idd: 3\n")
    from glider_dmpc.mission_file import controller_mission_mapping, dump_controller_mission
    from ocean_env.scenario import load_scenario

    mission = tmp_path / "controller_mission.yaml"
    mission.write_text(dump_controller_mission(controller_mission_mapping(load_scenario(default_scenario_path()))))
    result = run(["bash", str(SCRIPTS / "run_node.sh"), "controller", "--glider-id", "1", "--mission",
                  str(mission), "--ros-args", "--params-file", str(params)],
                 env=ros_env, timeout_s=120)
    assert result.returncode == 2, result.stdout + result.stderr
    assert "glider_idd" in result.stderr and "allowed" in result.stderr
