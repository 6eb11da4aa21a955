"""bench_engine: the fleet variants are valid scenarios that hold the fleet; the command's output and refusals."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from glider_mission import bench_engine
from ocean_env.scenario import default_scenario_path, load_scenario


@pytest.fixture(scope="module")
def base() -> dict:
    with open(default_scenario_path("default"), encoding="utf-8") as f:
        return yaml.safe_load(f)


def test_five_gliders_is_the_default_scenario_itself(base):
    assert bench_engine.fleet_scenario(5, "dmpc").to_mapping() == load_scenario(default_scenario_path("default")).to_mapping()
    assert bench_engine.fleet_mapping(base, 5) == base


@pytest.mark.parametrize("n", [1, 2, 6, 20, 21, 64, 100])
def test_every_fleet_starts_inside_its_domain_and_within_comms_range(base, n):
    scenario = bench_engine.fleet_scenario(n, "adrc")
    assert scenario.formation.glider_count == n and scenario.controller.type == "adrc"
    start = np.array([scenario.track.start_x_m, scenario.track.start_y_m])
    slots = start + scenario.formation.offsets_enu_m(scenario.track.heading_rad)
    d = scenario.domain
    assert np.all((slots[:, 0] > d.x_min_m) & (slots[:, 0] < d.x_max_m)), slots[:, 0].min()
    assert np.all((slots[:, 1] > d.y_min_m) & (slots[:, 1] < d.y_max_m)), np.abs(slots[:, 1]).max()
    spread = np.linalg.norm(slots[:, None, :] - slots[None, :, :], axis=-1).max()
    assert spread < scenario.comms.range_limit_m
    # Nothing but the formation and the domain differs from the default.
    mapping, default = scenario.to_mapping(), load_scenario(default_scenario_path("default")).to_mapping()
    changed = {key for key in default if mapping[key] != default[key]}
    assert changed <= {"formation", "domain", "controller"}


def test_the_command_prints_a_row_per_point_and_json_last(capsys):
    assert bench_engine.main(["--gliders", "2", "3", "--steps", "3", "--controller", "mpc", "--json"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    report = json.loads(out[-1])
    assert [(r["controller"], r["gliders"], r["steps"]) for r in report["rows"]] == [("mpc", 2, 3), ("mpc", 3, 3)]
    for row in report["rows"]:
        assert row["loop_s"] > 0 and row["ms_per_glider_step"] == pytest.approx(row["ms_per_step"] / row["gliders"])
        assert row["mission_25h_s"] == pytest.approx(row["ms_per_step"] * 9)


@pytest.mark.parametrize("argv, needle", [
    (["--gliders", "0"], "--gliders '0': must be an integer >= 1"),
    (["--gliders", "101"], "--gliders 101: must be an integer in 1..100"),
    (["--steps", "9001"], "--steps 9001: must be <= the mission's 9000 steps"),
    (["--repeats", "x"], "--repeats 'x'"),
    (["--controller", "pid"], "invalid choice: 'pid'"),
])
def test_bad_flags_exit_2_naming_the_flag(capsys, argv, needle):
    assert bench_engine.main(argv) == 2
    assert needle in capsys.readouterr().err
