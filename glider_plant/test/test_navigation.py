"""The navigation fix a glider reports of itself: magnitudes never below zero.

The simulator node publishes pitch and net buoyancy signed (magnitude x dive phase) and every
controller node takes |.|; the in-process engine hands the fix's magnitudes straight to its
controllers. Both must see the same numbers: a plant magnitude that rounded to -6.9e-18 rad
where the dive turned made a whole DDS mission part from the engine's at step 6643 (issue 18).
"""

import dataclasses

import numpy as np

from glider_plant.dynamics import FleetState
from glider_plant.navigation import navigation_fixes


def _state(pitch, trim, phase):
    n = len(pitch)
    return FleetState(t_s=10.0, x_m=np.arange(n, dtype=float), y_m=np.zeros(n), depth_m=np.full(n, 500.0),
                      heading_rad=np.zeros(n), speed_mps=np.full(n, 0.3), pitch_rad=np.array(pitch, dtype=float),
                      trim_ml=np.array(trim, dtype=float), engine_ml=np.zeros(n),
                      phase=np.array(phase, dtype=np.int8), energy_j=np.zeros(n), current_mps=np.zeros((n, 3)))


def test_magnitudes_are_never_negative_and_equal_what_a_node_recovers():
    pitch = [-6.938893903907228e-18, 0.3, -0.0, 1e-300]
    trim = [-1.7763568394002505e-14, 120.0, 0.0, -0.0]
    phase = [1, -1, -1, 1]
    fixes = navigation_fixes(_state(pitch, trim, phase), 3, battery_capacity_j=1e6)
    assert np.all(fixes.pitch_rad >= 0.0) and not np.any(np.signbit(fixes.pitch_rad))
    assert np.all(fixes.trim_ml >= 0.0) and not np.any(np.signbit(fixes.trim_ml))
    assert fixes.pitch_rad.tolist() == [6.938893903907228e-18, 0.3, 0.0, 1e-300]
    assert fixes.trim_ml.tolist() == [1.7763568394002505e-14, 120.0, 0.0, 0.0]
    for i, sign in enumerate(phase):
        # What the simulator node publishes and what the controller node takes from it.
        published_pitch = float(fixes.pitch_rad[i]) * float(sign)
        published_trim = float(fixes.trim_ml[i]) * float(sign)
        assert abs(published_pitch) == float(fixes.pitch_rad[i])
        assert abs(published_trim) == float(fixes.trim_ml[i])


def test_the_other_fields_are_the_state_as_it_is():
    state = _state([0.2, 0.1], [50.0, 60.0], [1, -1])
    fixes = navigation_fixes(state, 7, battery_capacity_j=2e6)
    for name in ("x_m", "y_m", "depth_m", "heading_rad", "speed_mps"):
        assert np.array_equal(getattr(fixes, name), getattr(state, name))
    state.x_m[0] = 99.0  # the fix is a copy, not a view of the plant's state
    assert fixes.x_m[0] == 0.0
    assert dataclasses.is_dataclass(fixes) and fixes.step_index == 7
