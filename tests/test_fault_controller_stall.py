"""Issue 8 item 5: SIGSTOP a controller for N steps, then SIGCONT.

The stall is pinned to steps so that two runs stall alike: ``GLIDER_FAULT_STOP_AT=2:K`` makes
the controller of glider 2 send itself SIGSTOP when it takes the fix of step K, before it
answers (a real SIGSTOP: the kernel freezes the process, DDS threads included); the test sends
SIGCONT once the simulator has reached step K + N, i.e. has substituted the dormant command for
steps K .. K + N - 1. The liveliness lease is set longer than the stall (``--liveliness-lease-s``),
so the stalled controller stays alive for the graph and every stalled step ends at its deadline;
with the default 2 s lease it would be declared dead instead (the kill -9 test covers that).

Checked: exactly N dormant substitutions, all for glider 2 at steps K .. K + N - 1, exactly N
deadline misses at those steps; the N commands it sends late on waking are rejected as stale
(never applied to a later step), and it answers step K + N in time; the other gliders are never
dormant (the comms channel routes a step whose deadline passed with what arrived); two runs with
the same stall give bit-identical states.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import time

import numpy as np
import pytest
from testing_helpers import REPO, kill_mission, mission_progress, wait_for

SCRIPTS = REPO / "bringup_scripts"
STOP_STEP = 30
STALL_STEPS = 3
STEPS = 80
DEADLINE_S = 5.0
LEASE_S = 30.0

pytestmark = pytest.mark.fault


def _process_state(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as f:
            return f.read().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "?"


def _stalled_run(env, tmp_path, name: str) -> tuple[dict, dict, str]:
    from ocean_env.scenario import default_scenario_path, dump_scenario, load_scenario, scenario_from_mapping

    mapping = load_scenario(default_scenario_path("default")).to_mapping()
    mapping["formation"]["glider_count"] = 3
    scenario_file = tmp_path / "three.yaml"
    scenario_file.write_text(dump_scenario(scenario_from_mapping(mapping)))
    out = tmp_path / name
    run_env = dict(env, GLIDER_FAULT_STOP_AT=f"2:{STOP_STEP}")
    mission = subprocess.Popen(["bash", str(SCRIPTS / "run_mission.sh"), str(scenario_file), "--steps", str(STEPS),
                                "--out", str(out), "--skip-preflight", "--json", "--deadline-s", str(DEADLINE_S),
                                "--liveliness-lease-s", str(LEASE_S), "--no-bag"],
                               env=run_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    try:
        wait_for(lambda: (out / "pids.json").is_file(), 120, "the nodes to start")
        pid = json.loads((out / "pids.json").read_text())["controller_2"]
        wait_for(lambda: _process_state(pid) == "T", 180, f"controller 2 to stop itself at step {STOP_STEP}")
        stopped_at = mission_progress(out)
        # Poll finely: the simulator waits DEADLINE_S at step K + N for the woken controller.
        end = time.monotonic() + 60 * DEADLINE_S
        while mission_progress(out) < STOP_STEP + STALL_STEPS and time.monotonic() < end:
            time.sleep(0.01)
        resumed_at = mission_progress(out)
        os.kill(pid, signal.SIGCONT)
        stdout, stderr = mission.communicate(timeout=300)
    finally:
        if mission.poll() is None:
            kill_mission(out, mission)
    assert mission.returncode == 0, stdout[-3000:] + stderr[-3000:]
    assert stopped_at <= STOP_STEP and resumed_at == STOP_STEP + STALL_STEPS, (stopped_at, resumed_at)
    summary = json.loads(stdout.strip().splitlines()[-1])
    with np.load(out / "simulator_log.npz") as data:
        log = {k: data[k] for k in data.files}
    return summary, log, (out / "logs" / "simulator.log").read_text(errors="replace")


def test_sigstop_for_n_steps_gives_exactly_n_dormant_steps_and_the_same_states_twice(own_domain_env, tmp_path):
    runs = [_stalled_run(own_domain_env, tmp_path, name) for name in ("first", "second")]
    stalled = np.arange(STOP_STEP, STOP_STEP + STALL_STEPS)
    for summary, log, sim_text in runs:
        substituted = log["control/dormant_substituted"]
        assert summary["steps"] == STEPS and summary["liveliness_events"] == []
        assert summary["dormant_substitutions"] == STALL_STEPS
        assert np.flatnonzero(substituted[:, 1]).tolist() == stalled.tolist()
        assert not substituted[:, [0, 2]].any()
        assert np.flatnonzero(log["sim/deadline_missed"]).tolist() == stalled.tolist()
        # The commands it sent on waking, for the N steps already flown, were refused as stale.
        rejected = re.findall(r"rejected commands (\{[^}]*\})", sim_text)
        assert rejected, sim_text[-2000:]
        assert rejected[-1] == f"{{'STALE_STEP': {STALL_STEPS}}}", rejected[-1]
    (_, first, _), (_, second, _) = runs
    state_keys = sorted(k for k in first if k.startswith("state/"))
    assert state_keys
    for key in state_keys:
        assert np.array_equal(first[key], second[key]), key
