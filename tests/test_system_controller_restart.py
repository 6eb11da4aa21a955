"""kill -9 of one controller mid-run: the mission goes on (the glider dormant, the death detected
within the liveliness lease and recorded), and a controller restarted with run_node.sh rejoins."""

from __future__ import annotations

import json
import os
import signal
import subprocess

import numpy as np
from testing_helpers import REPO, kill_mission, mission_progress, wait_for

SCRIPTS = REPO / "bringup_scripts"


def test_killed_controller_is_detected_and_a_restarted_one_rejoins(own_domain_env, tmp_path):
    from ocean_env.scenario import default_scenario_path, dump_scenario, load_scenario, scenario_from_mapping

    mapping = load_scenario(default_scenario_path("default")).to_mapping()
    mapping["formation"]["glider_count"] = 3
    scenario_file = tmp_path / "three.yaml"
    scenario_file.write_text(dump_scenario(scenario_from_mapping(mapping)))
    out = tmp_path / "run"
    mission = subprocess.Popen(["bash", str(SCRIPTS / "run_mission.sh"), str(scenario_file), "--steps", "1500",
                                "--out", str(out), "--skip-preflight", "--json", "--deadline-s", "30"],
                               env=own_domain_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    restarted = None
    try:
        wait_for(lambda: mission_progress(out) >= 100, 180, "the mission to reach step 100")
        pids = json.loads((out / "pids.json").read_text())
        os.kill(pids["controller_2"], signal.SIGKILL)
        killed_at = mission_progress(out)
        # The simulator keeps stepping without it (liveliness lease 2 s, no 30 s deadline waits).
        wait_for(lambda: mission_progress(out) >= killed_at + 100, 60, "the mission to go on without controller 2")
        restarted = subprocess.Popen(["bash", str(SCRIPTS / "run_node.sh"), "controller", "--glider-id", "2",
                                      "--mission", str(out / "controller_mission.yaml")], env=own_domain_env,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        stdout, stderr = mission.communicate(timeout=400)
    finally:
        if mission.poll() is None:
            kill_mission(out, mission, restarted)
    if restarted is not None and restarted.poll() is None:
        os.killpg(restarted.pid, signal.SIGINT)
        restarted.wait(timeout=10)
    # The run reports the dead controller (exit 1) but the mission was flown to the end.
    assert mission.returncode == 1, stdout + stderr
    assert "controller_2 died during the mission" in stderr
    summary = json.loads(stdout.strip().splitlines()[-1])
    assert summary["steps"] == 1500
    events = summary["liveliness_events"]
    assert events[0][1:] == [2, False] and events[-1][1:] == [2, True], events
    down_step, up_step = events[0][0], events[-1][0]
    assert killed_at - 20 <= down_step <= killed_at + 60  # detected within the lease, a few steps at this pace
    with np.load(out / "simulator_log.npz") as log:
        substituted = log["control/dormant_substituted"]
        # Dormant from its death until it rejoined, and never otherwise; the others never.
        assert substituted[down_step:up_step, 1].all()
        assert not substituted[up_step + 1:, 1].any()
        assert not substituted[:, [0, 2]].any()
        assert not log["sim/deadline_missed"].any()
