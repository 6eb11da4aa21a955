"""Mission plan and controller configuration built from scenario files."""

from __future__ import annotations

import math

import numpy as np
import pytest

from glider_dmpc.controller import AdrcFormationController, FormationController, make_controller
from glider_dmpc.scenario_controller import config_from_scenario, plan_from_scenario
from ocean_env.scenario import default_scenario_path, load_scenario, scenario_from_mapping


def _scenario(**controller):
    mapping = load_scenario(default_scenario_path()).to_mapping()
    mapping["controller"] = dict(mapping.get("controller", {}), **controller)
    return scenario_from_mapping(mapping)


def test_plan_carries_only_the_a_priori_mission_data():
    scenario = load_scenario(default_scenario_path())
    plan = plan_from_scenario(scenario, 3)
    assert plan.own_index == 3
    assert plan.track_origin_m == (scenario.track.start_x_m, scenario.track.start_y_m)
    assert plan.track_heading_rad == pytest.approx(scenario.track.initial_heading_rad())
    assert np.array_equal(plan.slot_offsets_m, scenario.formation.offsets_m())
    assert [z.name for z in plan.silent_zones] == [z.name for z in scenario.silent_zones()]
    assert plan.dt_s == scenario.mission.dt_s
    assert not any(hasattr(plan, name) for name in ("current", "current_field", "seawater"))


@pytest.mark.parametrize("kind, cls, q00", [("enhanced_dmpc", FormationController, 12.0),
                                            ("conventional_mpc", FormationController, 10.0),
                                            ("adrc", AdrcFormationController, None)])
def test_config_follows_the_scenario(kind, cls, q00):
    scenario = _scenario(type=kind)
    config = config_from_scenario(scenario)
    assert config.name == kind
    controller = make_controller(plan_from_scenario(scenario, 1), config)
    assert type(controller) is cls
    if q00 is not None:
        assert config.q_output[0, 0] == q00
    assert config.limits.pitch_max_rad == pytest.approx(math.radians(35.0))
    assert config.rui.threshold == scenario.controller.rui.psi_th
    assert config.dwell_s == 30.0 and config.blend_s == 30.0
    assert config.fallback.heading_gain_per_rad == 15.0


def test_changed_parameters_reach_the_controller():
    scenario = _scenario(dmpc={"q_diag": [1.0, 2.0, 3.0], "r_diag": [0.5, 0.25]},
                         rui={"psi_th": 0.5, "w_e": 0.7, "w_v": 0.3})
    config = config_from_scenario(scenario)
    assert np.array_equal(np.diag(config.q_output), [1.0, 2.0, 3.0])
    assert np.array_equal(np.diag(config.r_increment), [0.5, 0.25])
    assert (config.rui.threshold, config.rui.error_weight, config.rui.current_weight) == (0.5, 0.7, 0.3)


def test_multi_leg_track_is_refused_with_the_field_named():
    mapping = load_scenario(default_scenario_path()).to_mapping()
    mapping["track"] = dict(mapping["track"], heading_rad=None,
                            waypoints=[{"x_m": 0.0, "y_m": 0.0}, {"x_m": 5000.0, "y_m": 500.0}])
    with pytest.raises(ValueError, match="track.waypoints"):
        plan_from_scenario(scenario_from_mapping(mapping), 0)
