"""Soak (issue 8, item 14): 20 short missions back to back leave nothing behind: no process of
theirs, no Fast DDS shared-memory file of theirs whose owner is gone, and no growth of this
test process's open files or memory and of the recorder's peak memory from run to run (the launcher is a child, so the growth
that matters is of what outlives it: processes, /dev/shm files). Long: marked fault (test.sh --system).
"""

from __future__ import annotations

import json
import os
import subprocess

import pytest
from testing_helpers import REPO, process_alive, stale_new_segments

from glider_ros import shm_cleanup

RUNS = 20


def _open_files() -> int:
    return len(os.listdir("/proc/self/fd"))


@pytest.mark.fault
def test_twenty_missions_back_to_back_leave_nothing_behind(own_domain_env, tmp_path):
    from ocean_env.scenario import default_scenario_path, dump_scenario, load_scenario, scenario_from_mapping

    mapping = load_scenario(default_scenario_path("default")).to_mapping()
    mapping["formation"]["glider_count"] = 3
    scenario = tmp_path / "three.yaml"
    scenario.write_text(dump_scenario(scenario_from_mapping(mapping)))
    before = shm_cleanup.fastdds_entries()
    files_before = _open_files()
    all_pids: list[int] = []
    recorder_rss_kib: list[int] = []
    summaries = []
    for run in range(RUNS):
        out = tmp_path / f"run{run:02d}"
        result = subprocess.run(["bash", str(REPO / "bringup_scripts" / "run_mission.sh"), str(scenario), "--steps",
                                 "30", "--skip-preflight", "--json", "--out", str(out)],
                                env=own_domain_env, capture_output=True, text=True, timeout=240)
        assert result.returncode == 0, f"run {run}: {result.stdout[-2000:]}{result.stderr[-2000:]}"
        summaries.append(json.loads(result.stdout.strip().splitlines()[-1]))
        from glider_bag.reader import bag_info

        stats = json.loads(bag_info(out / "bag").custom_data["recorder_stats"])
        recorder_rss_kib.append(int(stats["max_rss_kib"]))
        assert stats["lost_total"] == 0
        pids = list(json.loads((out / "pids.json").read_text()).values())
        all_pids += pids
        # Each run's nodes are gone when run_mission.sh returns.
        assert not [p for p in pids if process_alive(p)], f"run {run}: nodes still running"
    assert all(s["steps"] == 30 and s["deadline_misses"] == 0 for s in summaries)
    assert not [p for p in all_pids if process_alive(p)]
    stale = stale_new_segments(before)
    assert stale == [], f"{len(stale)} stale shared-memory files of these runs: {stale[:5]}"
    assert _open_files() <= files_before + 2
    # The recorder's peak memory does not creep up from run to run (same mission each time).
    assert max(recorder_rss_kib[-5:]) <= 1.2 * max(recorder_rss_kib[:5]), recorder_rss_kib
    removed = sum(s.get("shm_files_removed", 0) for s in summaries)
    print(f"{RUNS} missions: every node gone after each; stale /dev/shm files of these runs: 0 "
          f"(the launchers removed {removed}); open files of the test process {files_before} -> {_open_files()}; "
          f"recorder peak RSS {min(recorder_rss_kib)}-{max(recorder_rss_kib)} KiB")
