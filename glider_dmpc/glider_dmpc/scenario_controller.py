"""A glider's mission plan and controller configuration from a scenario (ocean_env.scenario).

Only a-priori mission data goes into the plan: the track, the formation offsets, the
silent zones, the timing and the nominal speed. Nothing about the true ocean.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from glider_dmpc.command import CommandLimits
from glider_dmpc.controller import (ControllerConfig, MissionPlan, adrc_config, conventional_mpc_config,
                                    enhanced_dmpc_config)
from glider_dmpc.fallback import FallbackParameters
from glider_dmpc.rui import RuiParameters

_BASE_CONFIGS = {"enhanced_dmpc": enhanced_dmpc_config, "conventional_mpc": conventional_mpc_config,
                 "adrc": adrc_config}


def plan_from_scenario(scenario, own_index: int) -> MissionPlan:
    """The mission plan glider ``own_index`` (0-based) carries.

    Raises
    ------
    ValueError
        For a track with more than one leg: the controller follows one straight line.
    """
    vertices = np.asarray(scenario.track.vertices_m(), dtype=float)
    if vertices.shape[0] > 2:
        raise ValueError(f"track.waypoints: {vertices.shape[0] - 1} legs; the controller supports one straight "
                         "leg (a start point and a heading, or one waypoint)")
    return MissionPlan(track_origin_m=(float(scenario.track.start_x_m), float(scenario.track.start_y_m)),
                       track_heading_rad=float(scenario.track.initial_heading_rad()),
                       slot_offsets_m=np.asarray(scenario.formation.offsets_m(), dtype=float),
                       silent_zones=tuple(scenario.silent_zones()), own_index=int(own_index),
                       dt_s=float(scenario.mission.dt_s), nominal_speed_mps=float(scenario.glider.nominal_speed_mps))


def config_from_scenario(scenario) -> ControllerConfig:
    """The controller the scenario names, with its parameters (Table 1, Eqs. 40-43, Section 4.1)."""
    c = scenario.controller
    base = _BASE_CONFIGS[c.type]()
    weights = c.dmpc if c.type == "enhanced_dmpc" else c.mpc
    limits = dataclasses.replace(
        base.limits, pitch_max_rad=math.radians(c.limits.pitch_max_deg), buoyancy_max_l=c.limits.buoyancy_max_ml / 1e3,
        pitch_increment_max_rad=math.radians(c.limits.pitch_step_max_deg),
        buoyancy_increment_max_l=c.limits.buoyancy_step_max_ml / 1e3,
        pitch_slew_rad_per_s=math.radians(c.limits.pitch_rate_max_deg_per_s),
        buoyancy_slew_l_per_s=c.limits.buoyancy_rate_max_ml_per_s / 1e3)
    command_limits = CommandLimits(pitch_max_rad=math.radians(c.limits.pitch_max_deg),
                                   buoyancy_max_ml=c.limits.buoyancy_max_ml)
    rui = RuiParameters(error_weight=c.rui.w_e, current_weight=c.rui.w_v, error_max_m=c.rui.e_max_m,
                        current_max_mps=c.rui.v_max_mps, threshold=c.rui.psi_th, weight_increment=c.rui.beta,
                        weight_width=c.rui.sigma)
    fallback = FallbackParameters(pitch_offset_rad=math.radians(c.limits.nominal_pitch_deg),
                                  heading_gain_per_rad=c.fallback.k_psi_rad_per_rad,
                                  buoyancy_ml=c.fallback.buoyancy_ml, limits=command_limits)
    return dataclasses.replace(base, q_output=np.diag(weights.q_diag), r_increment=np.diag(weights.r_diag),
                               limits=limits, rui=rui, fallback=fallback, dwell_s=c.rui.dwell_s,
                               blend_s=c.rui.blend_s)
