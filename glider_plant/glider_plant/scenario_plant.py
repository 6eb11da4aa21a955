"""Build the plant and the fleet's initial state from a scenario (ocean_env.scenario)."""

from __future__ import annotations

import numpy as np

from glider_plant.dynamics import BuoyancyLossTable, FleetState, GliderPlant
from glider_plant.parameters import GliderParameters


def parameters_from_scenario(scenario) -> GliderParameters:
    """The paper-calibrated parameters with the scenario's glider settings applied."""
    g = scenario.glider
    return GliderParameters.from_paper(nominal_speed_mps=g.nominal_speed_mps, dive_depth_m=g.dive_depth_m,
                                       surface_depth_m=g.surface_depth_m,
                                       battery_capacity_j=g.battery_capacity_kj * 1e3)


def plant_from_scenario(scenario) -> GliderPlant:
    """The true plant of a scenario: its current field, its stratification, its gliders."""
    params = parameters_from_scenario(scenario)
    return GliderPlant(params, current=scenario.current_field(),
                       buoyancy=BuoyancyLossTable.from_seawater(params, scenario.seawater()))


def initial_fleet_state(plant: GliderPlant, scenario) -> FleetState:
    """Every glider in its formation slot at the start of the track, on the track heading, at the surface."""
    positions = np.asarray(scenario.formation_start_positions_m(), dtype=float)
    heading = float(scenario.track.initial_heading_rad())
    n = positions.shape[0]
    return plant.initial_state(positions[:, 0], positions[:, 1], np.full(n, heading),
                               t_s=float(scenario.mission.start_time_s))
