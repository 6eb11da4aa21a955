"""kill -9 of the leader evaluator (issue 8, item 7): the gliders keep the last leader, the
mission goes on, and a restarted evaluator continues from the announcement the fleet holds;
at no time are two leaders announced for one evaluation, and evaluation indices only grow.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess

import pytest
from testing_helpers import REPO, kill_mission, mission_progress, wait_for

SCRIPTS = REPO / "bringup_scripts"


def _scenario(tmp_path):
    from ocean_env.scenario import default_scenario_path, dump_scenario, load_scenario, scenario_from_mapping

    mapping = load_scenario(default_scenario_path("default")).to_mapping()
    mapping["formation"]["glider_count"] = 3
    # Evaluations every 10 min, so that several fall before, during and after the outage.
    mapping["controller"]["leader"]["evaluation_period_s"] = 600.0
    path = tmp_path / "scenario.yaml"
    path.write_text(dump_scenario(scenario_from_mapping(mapping)))
    return path


@pytest.mark.fault
def test_killed_leader_keeps_the_fleet_leader_and_a_restarted_one_continues(own_domain_env, tmp_path):
    out = tmp_path / "run"
    scenario = _scenario(tmp_path)
    mission = subprocess.Popen(["bash", str(SCRIPTS / "run_mission.sh"), str(scenario), "--steps", "700",
                                "--skip-preflight", "--json", "--out", str(out), "--deadline-s", "30"],
                               env=own_domain_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    restarted = None
    try:
        wait_for(lambda: mission_progress(out) >= 80, 180, "the mission to reach step 80")
        pids = json.loads((out / "pids.json").read_text())
        os.kill(pids["leader"], signal.SIGKILL)
        killed_at = mission_progress(out)
        # Without the evaluator the lockstep goes on: the channel stops waiting for it.
        wait_for(lambda: mission_progress(out) >= killed_at + 100, 90, "the mission to go on without the leader")
        restarted = subprocess.Popen(["bash", str(SCRIPTS / "run_node.sh"), "leader", "--scenario",
                                      str(out / "scenario.yaml")], env=own_domain_env,
                                     stdout=open(tmp_path / "restarted_leader.log", "wb"), stderr=subprocess.STDOUT,
                                     start_new_session=True)
        stdout, stderr = mission.communicate(timeout=600)
    finally:
        if mission.poll() is None:
            kill_mission(out, mission, restarted)
    if restarted is not None and restarted.poll() is None:
        os.killpg(restarted.pid, signal.SIGINT)
        restarted.wait(timeout=15)
    restart_log = (tmp_path / "restarted_leader.log").read_text(errors="replace")
    comms_log = (out / "logs" / "comms.log").read_text(errors="replace")
    # The launcher reports the lost node, but the mission was flown to the end.
    assert mission.returncode == 1, stdout + stderr
    assert "leader" in stderr
    summary = json.loads(stdout.strip().splitlines()[-1])
    assert summary["steps"] == 700 and summary["deadline_misses"] == 0
    assert "the leader evaluator is not alive" in comms_log, comms_log[-2000:]
    assert "the leader evaluator is alive again" in comms_log, comms_log[-2000:]
    assert "restarted at step" in restart_log and "continuing after it" in restart_log, restart_log[-2000:]

    from glider_bag.reader import iter_messages

    announcements = [m.decoded for m in iter_messages(out / "bag", topics=["/leader/announcement"], decode=True)]
    indices = [int(a.evaluation_index) for a in announcements]
    # Evaluation indices only grow (the restarted evaluator numbered on), none is issued twice.
    assert indices == sorted(set(indices)) and len(indices) >= 3, indices
    steps = [int(a.step_index) for a in announcements]
    assert any(s > killed_at + 100 for s in steps), (steps, killed_at)  # the restarted one evaluated
    # While the evaluator was away every glider kept following the last announced leader
    # (each prediction names the leader its glider follows).
    followed = {}
    for m in iter_messages(out / "bag", topics=[f"/glider_{g}/predicted_trajectory" for g in (1, 2, 3)],
                           decode=True):
        followed[(int(m.decoded.step_index), int(m.decoded.glider_id))] = int(m.decoded.leader_id)
    down = [followed[(k, g)] for k in range(killed_at + 30, killed_at + 90) for g in (1, 2, 3)]
    assert len(set(down)) == 1 and down[0] >= 1, sorted(set(down))
