"""kill -9 of the simulator (issue 8, item 6): every other node exits within a bounded time
(the simulator's liveliness lease), run_mission.sh exits non-zero with a clear message, and
the bag is readable. Nodes started by hand (run_node.sh) stop by themselves too: without
the watch they would wait for ever for a step that never comes.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

from testing_helpers import REPO, kill_mission, mission_progress, wait_for

SCRIPTS = REPO / "bringup_scripts"


def _scenario(tmp_path, gliders=3):
    from ocean_env.scenario import default_scenario_path, dump_scenario, load_scenario, scenario_from_mapping

    mapping = load_scenario(default_scenario_path("default")).to_mapping()
    mapping["formation"]["glider_count"] = gliders
    path = tmp_path / "scenario.yaml"
    path.write_text(dump_scenario(scenario_from_mapping(mapping)))
    return path


def test_nodes_started_by_hand_exit_when_the_simulator_is_killed(own_domain_env, tmp_path):
    from glider_dmpc.mission_file import controller_mission_mapping, dump_controller_mission
    from ocean_env.scenario import load_scenario

    scenario = _scenario(tmp_path, gliders=2)
    mission = tmp_path / "controller_mission.yaml"
    mission.write_text(dump_controller_mission(controller_mission_mapping(load_scenario(scenario))))
    logs = {}

    def start(name, *args):
        logs[name] = tmp_path / f"{name}.log"
        return subprocess.Popen(["bash", str(SCRIPTS / "run_node.sh"), *args], env=own_domain_env,
                                stdout=open(logs[name], "wb"), stderr=subprocess.STDOUT, start_new_session=True)

    procs = {}
    try:
        procs["simulator"] = start("simulator", "simulator", "--scenario", str(scenario), "--output-dir",
                                   str(tmp_path / "sim"))
        procs["controller"] = start("controller", "controller", "--glider-id", "1", "--mission", str(mission))
        procs["comms"] = start("comms", "comms", "--scenario", str(scenario))
        procs["leader"] = start("leader", "leader", "--scenario", str(scenario))
        # Without glider 2's controller the simulator never issues step 0: the others have
        # matched it (their liveliness watch has seen it alive) and wait.
        time.sleep(12)  # Python start-up, discovery, and the watch's first 'alive'
        for name, p in procs.items():
            assert p.poll() is None, f"{name} exited early:\n" + logs[name].read_text(errors="replace")
        killed = time.monotonic()
        os.killpg(procs["simulator"].pid, signal.SIGKILL)
        procs["simulator"].wait()
        for name in ("controller", "comms", "leader"):
            procs[name].wait(timeout=45)
        took_s = time.monotonic() - killed
    finally:
        for p in procs.values():
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
    for name in ("controller", "comms", "leader"):
        text = logs[name].read_text(errors="replace")
        assert procs[name].returncode == 1, f"{name}: exit {procs[name].returncode}\n{text}"
        assert "the simulator is gone (not alive for 20 s)" in text, text
    # The lease is 2 s; process shutdown adds a little.
    # The lease (2 s) plus the grace for a partition (SIMULATOR_LOST_GRACE_S, 20 s), plus shutdown.
    assert took_s < 35, took_s


def test_sigkill_of_the_simulator_ends_the_mission_with_a_clear_message(own_domain_env, tmp_path):
    out = tmp_path / "run"
    launcher = subprocess.Popen(["bash", str(SCRIPTS / "run_mission.sh"), str(_scenario(tmp_path)), "--steps", "3000",
                                 "--skip-preflight", "--out", str(out)],
                                env=own_domain_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                start_new_session=True)
    try:
        wait_for(lambda: mission_progress(out) >= 30, 180, "the mission to reach step 30")
        pids = json.loads((out / "pids.json").read_text())
        os.kill(pids["simulator"], signal.SIGKILL)
        _, stderr = launcher.communicate(timeout=60)
        wait_for(lambda: all(subprocess.run(["kill", "-0", str(p)], capture_output=True).returncode != 0
                             for p in pids.values()), 20, "every node to exit")
    finally:
        kill_mission(out, launcher)
    assert launcher.returncode == 1
    assert "the simulator exited with status -9" in stderr, stderr
    from glider_bag.reader import bag_info

    info = bag_info(out / "bag")
    assert not info.problems and not info.truncated, info.problems
    assert info.topic_counts["/glider_1/control_command"] >= 30
