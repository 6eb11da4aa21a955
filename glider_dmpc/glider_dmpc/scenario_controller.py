"""A glider's mission plan and controller configuration from a scenario (ocean_env.scenario).

Only a-priori mission data goes into the plan: the track, the formation offsets, the
silent zones, the timing and the nominal speed. Nothing about the true ocean.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from glider_dmpc.adrc import AdrcParameters
from glider_dmpc.command import CommandLimits
from glider_dmpc.controller import (ControllerConfig, ControllerFeatures, MissionPlan, adrc_config,
                                    conventional_mpc_config, enhanced_dmpc_config)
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


#: The scenario's feature switches (ocean_env.scenario.FeatureSwitches), field by field.
_FEATURE_FIELDS = ("precompensation", "adaptive_weight", "blending", "fallback", "disturbance_observer",
                   "trajectory_exchange", "leader_rotation", "tube_tightening", "trigger_reading")

#: Default NLSEF gains of glider_dmpc.adrc (the paper's "NLSEF gain" multiplies both).
_DEFAULT_ADRC = AdrcParameters()


def adrc_parameters_from_scenario(adrc) -> AdrcParameters:
    """AdrcParameters from a scenario's ``controller.adrc`` section (Table 3).

    The paper's "NLSEF gain" (grid [0.5, 2.0]) has no field of its own in Table 3; we read
    it as a multiplier ``nlsef_gain`` on both fal() gains k_p and k_d (1: the defaults).

    Raises
    ------
    ValueError
        Gains for which the Euler ESO is unstable (``AdrcParameters.__post_init__``).
    """
    gain = float(getattr(adrc, "nlsef_gain", 1.0))
    return AdrcParameters(td_speed_factor=float(adrc.td_speed_factor), td_filter_factor=float(adrc.td_filter_factor),
                          eso_beta1=float(adrc.eso_beta1), eso_beta2=float(adrc.eso_beta2),
                          eso_beta3=float(adrc.eso_beta3), nlsef_delta=float(adrc.nlsef_delta),
                          nlsef_kp=_DEFAULT_ADRC.nlsef_kp * gain, nlsef_kd=_DEFAULT_ADRC.nlsef_kd * gain,
                          control_gain_b0=float(adrc.control_gain_b0),
                          compensation_factor=float(adrc.compensation_factor))


def config_from_scenario(scenario) -> ControllerConfig:
    """The controller the scenario names, with its parameters (Table 1, Table 3, Eqs. 40-43, Section 4.1).

    The enhanced DMPC and the conventional MPC take their horizons, weights and feature
    switches from ``controller.dmpc`` / ``controller.mpc``; the ADRC takes its gains from
    ``controller.adrc``, and keeps its fixed feature set and the default horizon (the length
    of the constant-course trajectory it shares), whatever the MPC's tuning.

    Raises
    ------
    ValueError
        ADRC gains with an unstable ESO.
    """
    c = scenario.controller
    base = _BASE_CONFIGS[c.type]()
    weights = c.dmpc if c.type == "enhanced_dmpc" else c.mpc
    extra = {}
    if c.type == "adrc":
        extra["adrc"] = adrc_parameters_from_scenario(c.adrc)
    else:
        extra["prediction_horizon"] = int(weights.prediction_horizon)
        extra["control_horizon"] = int(weights.control_horizon)
        switches = getattr(weights, "features", None)
        if switches is not None:
            extra["features"] = ControllerFeatures(**{name: getattr(switches, name) for name in _FEATURE_FIELDS})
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
                               blend_s=c.rui.blend_s, **extra)
