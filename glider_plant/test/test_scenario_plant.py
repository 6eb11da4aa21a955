"""The plant built from a scenario file uses that scenario's ocean and glider settings."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from glider_plant.scenario_plant import initial_fleet_state, parameters_from_scenario, plant_from_scenario
from ocean_env.scenario import default_scenario_path, load_scenario, scenario_from_mapping


def test_default_scenario_plant_and_initial_state():
    scenario = load_scenario(default_scenario_path())
    plant = plant_from_scenario(scenario)
    state = initial_fleet_state(plant, scenario)
    slots = scenario.formation_start_positions_m()
    assert np.array_equal(np.stack([state.x_m, state.y_m], axis=1), slots)
    assert np.allclose(state.heading_rad, scenario.track.initial_heading_rad())
    # The state's current is the scenario's true field at the gliders.
    assert np.array_equal(state.current_mps,
                          scenario.current_field().velocity(state.x_m, state.y_m, state.depth_m, 0.0))
    assert plant.params.battery_capacity_j == pytest.approx(scenario.glider.battery_capacity_kj * 1e3)


def test_glider_settings_reach_the_plant():
    mapping = load_scenario(default_scenario_path()).to_mapping()
    mapping["glider"] = dict(mapping["glider"], dive_depth_m=600.0, surface_depth_m=10.0)
    params = parameters_from_scenario(scenario_from_mapping(mapping))
    assert (params.dive_depth_m, params.surface_depth_m) == (600.0, 10.0)
    # Calibration still reproduces the nominal speed.
    assert dataclasses.replace(params).nominal_speed_mps == 0.35
