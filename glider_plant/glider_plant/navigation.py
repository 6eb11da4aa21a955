"""What each glider's own navigation reports of itself (glider_msgs/NavigationFix), from the true state.

The simulator is the only place where the truth and the glider's knowledge meet:
this module turns a ``FleetState`` into the fixes the gliders would produce, and
the controllers see nothing else of the plant.

Today's navigation model is an ideal position fix every step (a GPS or acoustic
fix with no error, ``SOURCE_ACOUSTIC``): the paper's Ts = 10 s is the BeiDou
reporting rate, and the controllers' current estimate needs real fixes (drift
between fixes). Heading, speed through water, pitch and trim are the glider's own
sensors, also without error. A noisier model (dead reckoning between surfacings,
fix noise from a seeded generator) would replace ``navigation_fixes`` behind the
same return type; docs/reproduction.md records the choice.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from glider_plant.dynamics import FleetState

SOURCE_GPS = 0
SOURCE_DEAD_RECKONING = 1
SOURCE_ACOUSTIC = 2


@dataclass(frozen=True)
class NavigationFixes:
    """Every glider's navigation fix at one step; arrays of shape (N,).

    Attributes
    ----------
    t_s : float
        Simulated time of the step (s).
    step_index : int
    x_m, y_m : ndarray
        Estimated position, ENU mission frame (m).
    position_std_m : ndarray
        1-sigma horizontal position uncertainty (m).
    position_source : ndarray of uint8
        ``SOURCE_*`` of glider_msgs/NavigationFix.
    depth_m, heading_rad, speed_mps, pitch_rad, trim_ml : ndarray
        Depth (m, down), compass heading (rad, ENU), speed through water (m/s), pitch
        magnitude (rad) and trim buoyancy magnitude (mL), as measured.
    energy_used_j, battery_fraction : ndarray
        Energy drawn since the start (J) and remaining charge in [0, 1].
    """

    t_s: float
    step_index: int
    x_m: np.ndarray
    y_m: np.ndarray
    position_std_m: np.ndarray
    position_source: np.ndarray
    depth_m: np.ndarray
    heading_rad: np.ndarray
    speed_mps: np.ndarray
    pitch_rad: np.ndarray
    trim_ml: np.ndarray
    energy_used_j: np.ndarray
    battery_fraction: np.ndarray


def navigation_fixes(state: FleetState, step_index: int, battery_capacity_j: float,
                     initial_battery_fraction: float = 1.0) -> NavigationFixes:
    """The fixes of every glider for ``state`` (ideal sensors; see the module docstring).

    Parameters
    ----------
    state : FleetState
        True state at step ``step_index``.
    step_index : int
    battery_capacity_j : float
        Battery capacity (J, > 0).
    initial_battery_fraction : float
        Charge at the start, in [0, 1].
    """
    if not battery_capacity_j > 0.0:
        raise ValueError(f"battery_capacity_j = {battery_capacity_j!r}: must be > 0")
    n = state.n_gliders
    battery = np.clip(initial_battery_fraction - state.energy_j / battery_capacity_j, 0.0, 1.0)
    # The plant's pitch and trim magnitudes can round to a hair below zero where the dive turns
    # (-6.9e-18 rad seen). A sensor reports a magnitude >= 0; and the simulator node publishes
    # magnitude x phase, from which every controller node takes |.|: the engine's controllers
    # must get that same |.|, or a whole mission over DDS parts from the engine's (issue 18:
    # first at step 6643 of the default scenario, seed 7).
    return NavigationFixes(t_s=float(state.t_s), step_index=int(step_index), x_m=state.x_m.copy(),
                           y_m=state.y_m.copy(), position_std_m=np.zeros(n),
                           position_source=np.full(n, SOURCE_ACOUSTIC, dtype=np.uint8),
                           depth_m=state.depth_m.copy(), heading_rad=state.heading_rad.copy(),
                           speed_mps=state.speed_mps.copy(), pitch_rad=np.abs(state.pitch_rad),
                           trim_ml=np.abs(state.trim_ml), energy_used_j=state.energy_j.copy(),
                           battery_fraction=battery)
