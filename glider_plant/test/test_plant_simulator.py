"""FleetSimulator: command arbitration per step (stale, duplicate, old incarnation, non-finite)
and the dormant substitution."""

from __future__ import annotations

import math

import numpy as np

from glider_plant.simulator import CommandVerdict, FleetSimulator, OfferedCommand
from ocean_env.scenario import default_scenario_path, load_scenario, scenario_from_mapping


def small_sim(steps=5):
    mapping = load_scenario(default_scenario_path("default")).to_mapping()
    mapping["formation"]["glider_count"] = 2
    return FleetSimulator(scenario_from_mapping(mapping), steps=steps)


def cmd(i, k, inc=7, pitch=0.05, trim=20.0, heading=0.0, active=True):
    return OfferedCommand(i, k, inc, pitch, trim, heading, active)


def test_commands_are_checked_and_the_missing_get_the_dormant_command():
    sim = small_sim()
    assert sim.offer(cmd(0, 0)) is CommandVerdict.ACCEPTED
    assert sim.offer(cmd(0, 0)) is CommandVerdict.DUPLICATE
    assert sim.offer(cmd(1, 1)) is CommandVerdict.STALE_STEP
    assert sim.offer(cmd(1, 0, pitch=math.nan)) is CommandVerdict.NON_FINITE
    assert sim.offer(cmd(5, 0)) is CommandVerdict.UNKNOWN_GLIDER
    assert sim.missing() == [1]
    pitch_before, trim_before = sim.state.pitch_rad[1], sim.state.trim_ml[1]
    assert sim.advance() == [1]
    log = sim.log.arrays
    assert log["control/dormant_substituted"][0].tolist() == [False, True]
    # The dormant command holds the attitude and buoyancy and draws no active power.
    assert log["control/pitch_cmd_rad"][0, 1] == pitch_before and log["control/buoyancy_cmd_ml"][0, 1] == trim_before
    assert not log["control/active"][0, 1]
    assert sim.dormant_substitutions.tolist() == [0, 1]
    assert sim.rejected[CommandVerdict.DUPLICATE] == 1 and sim.rejected[CommandVerdict.STALE_STEP] == 1
    assert sim.rejected[CommandVerdict.NON_FINITE] == 1 and np.all(np.isfinite(sim.state.x_m))


def test_a_restarted_controller_replaces_the_old_incarnation():
    sim = small_sim()
    assert sim.offer(cmd(0, 0, inc=1)) is CommandVerdict.ACCEPTED
    sim.advance()
    # Restarted: a new incarnation is accepted and retires the old one ...
    assert sim.offer(cmd(0, 1, inc=2)) is CommandVerdict.ACCEPTED
    sim.advance()
    # ... whose late commands are rejected from then on.
    assert sim.offer(cmd(0, 2, inc=1)) is CommandVerdict.OLD_INCARNATION
    assert sim.rejected[CommandVerdict.OLD_INCARNATION] == 1


def test_the_log_covers_the_mission_and_times_come_from_the_step_index(tmp_path):
    sim = small_sim(steps=3)
    while not sim.finished:
        for i in range(sim.n):
            sim.offer(cmd(i, sim.step_index))
        sim.advance()
    assert sim.time_s(3) == 30.0
    path = sim.log.save(tmp_path / "log.npz")
    with np.load(path) as data:
        assert data["state/x_m"].shape == (4, 2) and data["control/pitch_cmd_rad"].shape == (3, 2)
        np.testing.assert_array_equal(data["state/t_s"], [0.0, 10.0, 20.0, 30.0])
