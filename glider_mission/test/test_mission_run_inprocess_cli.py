"""bringup_scripts/run_inprocess.sh as a user runs it: a short mission, JSON, and bad arguments."""

from __future__ import annotations

import json
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = REPO / "bringup_scripts" / "run_inprocess.sh"


def run(*args, cwd=None):
    return subprocess.run(["bash", str(SCRIPT), *args], capture_output=True, text=True, timeout=600,
                          cwd=cwd or REPO)


def manifest_zones(manifest):
    from ocean_env.scenario import load_scenario, default_scenario_path
    return load_scenario(default_scenario_path("default")).silent_zones()


def test_short_mission_prints_indicators_and_json(tmp_path):
    out = tmp_path / "rec"
    proc = run("default", "--controller", "mpc", "--seed", "3", "--steps", "60", "--out", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    for key in ("controller", "seed", "gliders", "wall_s", "record", "indicators"):
        assert key in summary
    assert summary["controller"] == "conventional_mpc" and summary["seed"] == 3 and summary["gliders"] == 5
    for key in ("reconfiguration_time_h", "max_relative_deflection_m", "lateral_distance_std_m", "average_energy_kj"):
        assert key in summary["indicators"]
    assert pathlib.Path(summary["record"]) == out
    manifest = json.loads((out / "record.json").read_text())
    assert manifest["controller"] == "conventional_mpc" and manifest["seed"] == 3
    # The scenario as run loads back from the record, equal (seed and controller included).
    from glider_mission.record import read_record
    reloaded = read_record(out).scenario()
    assert reloaded.seed == 3 and reloaded.controller.type == "conventional_mpc"
    assert reloaded.silent_zones() == manifest_zones(manifest)
    assert "paper (Table 4)" in proc.stdout and "14.8" in proc.stdout  # MPC's reconfiguration time in Table 4
    assert "steps)" in proc.stderr  # the progress bar


@pytest.mark.parametrize("args, needle", [
    (("--controller", "pid"), "--controller"),
    (("--seed", "-1"), "--seed"),
    (("--seed", "abc"), "--seed"),
    (("--steps", "0"), "--steps"),
    (("--steps", "99999999"), "--steps"),
    (("no_such_scenario.yaml",), "no_such_scenario.yaml"),
    (("--bogus",), "--bogus"),
])
def test_bad_arguments_exit_2_with_a_message(args, needle, tmp_path):
    proc = run(*args, "--out", str(tmp_path / "never"))
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    assert needle in proc.stderr
    assert not (tmp_path / "never").exists()


def test_bad_scenario_file_names_the_field(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nseed: 1\ncomms: {loss_probability: 1.5}\n")
    proc = run(str(bad), "--out", str(tmp_path / "never"))
    assert proc.returncode == 2
    assert "comms.loss_probability" in proc.stderr and "1.5" in proc.stderr
    assert not (tmp_path / "never").exists()


def test_help_exits_0():
    proc = run("--help")
    assert proc.returncode == 0 and "--controller" in proc.stdout
