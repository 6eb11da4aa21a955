"""A controller's a-priori mission data as a file: what a glider carries, and nothing of the truth.

The launcher writes ``controller_mission.yaml`` from the scenario
(``controller_mission_mapping``): the track, every glider's formation slot, the silent
zones, the timing, the nominal speed, the initial leader, Eq. (48)'s alpha and the
controller's parameters. The controller node reads only this file (``load_controller_mission``),
never the scenario, which also holds the true current field and stratification
(``test_dmpc_information`` guards the import graph). The in-process engine builds its
controllers through the same mapping, so both get the same numbers.
"""

from __future__ import annotations

import math
import pathlib
import types
from dataclasses import dataclass

import numpy as np
import yaml

from glider_dmpc.controller import ControllerConfig, MissionPlan
from glider_dmpc.scenario_controller import config_from_scenario
from ocean_env.silent_zones import SilentZone

FORMAT = "glider_dmpc.controller_mission/1"


@dataclass(frozen=True)
class ControllerMission:
    """Everything a controller is given before the mission.

    Attributes
    ----------
    plans : tuple of MissionPlan
        One per glider (index = glider index).
    config : ControllerConfig
    initial_leader : int
    alpha : float
        exp(-k Ts) of Eq. (48).
    start_time_s, dt_s : float
    """

    plans: tuple
    config: ControllerConfig
    initial_leader: int
    alpha: float
    start_time_s: float
    dt_s: float


def controller_mission_mapping(scenario) -> dict:
    """The a-priori part of a scenario as plain data (YAML-safe; floats round-trip exactly)."""
    offsets = np.asarray(scenario.formation.offsets_m(), dtype=float)
    controller = scenario.to_mapping()["controller"]
    dt = float(scenario.mission.dt_s)
    return {
        "format": FORMAT,
        "track_origin_m": [float(scenario.track.start_x_m), float(scenario.track.start_y_m)],
        "track_heading_rad": float(scenario.track.initial_heading_rad()),
        "slot_offsets_m": [[float(v) for v in row] for row in offsets],
        "silent_zones": [{"name": z.name, "x_min_m": float(z.x_min_m), "x_max_m": float(z.x_max_m),
                          "y_min_m": float(z.y_min_m), "y_max_m": float(z.y_max_m)} for z in scenario.silent_zones()],
        "dt_s": dt,
        "start_time_s": float(scenario.mission.start_time_s),
        "nominal_speed_mps": float(scenario.glider.nominal_speed_mps),
        "initial_leader": int(scenario.formation.leader_index),
        # Same expression as glider_leader's LeaderConfig.alpha, so the value is the same.
        "alpha": math.exp(-scenario.controller.leader.switch_rate_per_s * dt),
        "controller": controller,
    }


def _namespace(value):
    if isinstance(value, dict):
        return types.SimpleNamespace(**{k: _namespace(v) for k, v in value.items()})
    return value


def controller_mission_from_mapping(data: dict) -> ControllerMission:
    """Build the plans and the configuration; ValueError names a missing or bad field."""
    required = ("format", "track_origin_m", "track_heading_rad", "slot_offsets_m", "silent_zones", "dt_s",
                "start_time_s", "nominal_speed_mps", "initial_leader", "alpha", "controller")
    if not isinstance(data, dict):
        raise ValueError("controller mission: expected a mapping")
    missing = [k for k in required if k not in data]
    if missing:
        raise ValueError(f"controller mission: missing field(s) {', '.join(missing)}")
    if data["format"] != FORMAT:
        raise ValueError(f"controller mission: format = {data['format']!r}; allowed {FORMAT!r}")
    zones = tuple(SilentZone(**z) for z in data["silent_zones"])
    offsets = np.asarray(data["slot_offsets_m"], dtype=float)
    plans = tuple(MissionPlan(track_origin_m=(float(data["track_origin_m"][0]), float(data["track_origin_m"][1])),
                              track_heading_rad=float(data["track_heading_rad"]), slot_offsets_m=offsets,
                              silent_zones=zones, own_index=i, dt_s=float(data["dt_s"]),
                              nominal_speed_mps=float(data["nominal_speed_mps"]))
                  for i in range(offsets.shape[0]))
    config = config_from_scenario(types.SimpleNamespace(controller=_namespace(data["controller"])))
    alpha = float(data["alpha"])
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"controller mission: alpha = {alpha!r}; allowed (0, 1)")
    return ControllerMission(plans=plans, config=config, initial_leader=int(data["initial_leader"]), alpha=alpha,
                             start_time_s=float(data["start_time_s"]), dt_s=float(data["dt_s"]))


def dump_controller_mission(data: dict) -> str:
    """YAML text of a controller-mission mapping."""
    return yaml.safe_dump(data, sort_keys=False)


def load_controller_mission(path: str | pathlib.Path) -> ControllerMission:
    """Read a controller-mission file; ValueError names the file and the problem."""
    p = pathlib.Path(path)
    try:
        data = yaml.safe_load(p.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as err:
        raise ValueError(f"{p}: cannot read the controller mission: {err}") from None
    try:
        return controller_mission_from_mapping(data)
    except (ValueError, TypeError, KeyError, AttributeError) as err:
        raise ValueError(f"{p}: {err}") from None
