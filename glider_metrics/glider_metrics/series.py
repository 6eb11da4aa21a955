"""The metrics' input (``glider_metrics.metrics.MissionSeries``) from a run record's columns."""

from __future__ import annotations

import numpy as np

from glider_metrics.metrics import MissionSeries


def series_from_arrays(arrays: dict, scenario) -> MissionSeries:
    """MissionSeries over the recorded states s_0 .. s_T.

    The per-step columns (leader, mode) have T rows, one per step; the final state
    s_T takes the last step's values, so that the energy and the positions cover the
    whole mission.

    Parameters
    ----------
    arrays : dict of str to ndarray
        Run record columns (``glider_mission.record.FIELDS``).
    scenario : ocean_env.scenario.Scenario
        The scenario as run (formation slots, track heading, dt).
    """
    def extended(column: np.ndarray) -> np.ndarray:
        return np.concatenate([column, column[-1:]], axis=0)

    positions = np.stack([arrays["state/x_m"], arrays["state/y_m"]], axis=2)
    return MissionSeries(t_s=arrays["state/t_s"].astype(float), positions_m=positions,
                         energy_j=arrays["state/energy_j"],
                         leader_index=extended(arrays["leader/leader_index"]).astype(int),
                         mode=extended(arrays["control/mode"]).astype(np.int8),
                         in_silent_zone=arrays["state/in_silent_zone"].astype(bool),
                         slot_offsets_m=np.asarray(scenario.formation.offsets_m(), dtype=float),
                         track_heading_rad=float(scenario.track.initial_heading_rad()),
                         dt_s=float(scenario.mission.dt_s))


def series_from_simulator_log(log: dict, scenario) -> MissionSeries:
    """MissionSeries from the simulator node's trajectory log (``simulator_log.npz``).

    The log has the true states, the applied commands with the controllers' modes
    (DORMANT where the simulator substituted a command) and the leader series from the
    announcements; zone membership is recomputed from the true positions.
    """
    from ocean_env.silent_zones import in_any_zone

    zones = tuple(scenario.silent_zones())
    x, y = log["state/x_m"], log["state/y_m"]
    inside = np.asarray(in_any_zone(zones, x, y), dtype=bool) if zones else np.zeros(x.shape, dtype=bool)
    arrays = {"state/x_m": x, "state/y_m": y, "state/t_s": log["state/t_s"], "state/energy_j": log["state/energy_j"],
              "state/in_silent_zone": inside, "control/mode": log["control/mode"],
              "leader/leader_index": log["leader/leader_index"]}
    return series_from_arrays(arrays, scenario)
