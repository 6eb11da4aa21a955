"""The compiled N-points path of CurrentField.velocity agrees with the numpy reference path."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ocean_env.current_field import (CurrentField, LambOseenVortex, TidalCurrent, UniformCurrent, WindDrivenCurrent,
                                     preset_current_field)
from ocean_env.geometry import Domain
from ocean_env.scenario import default_scenario_path, load_scenario


def _fields():
    yield "default", load_scenario(default_scenario_path()).current_field()
    for i, name in enumerate(("weak", "strong", "extreme")):
        yield name, preset_current_field(name, np.random.default_rng(i), Domain(), 90000.0)
    yield "empty", CurrentField()
    yield "south-wind-and-inf-depth", CurrentField(
        vortices=(LambOseenVortex(100.0, -50.0, -2000.0, 700.0, 0.01, -0.02, 1e-5),),
        wind=WindDrivenCurrent(0.2, 1.0, 40.0, hemisphere="south", modulation_fraction=0.2),
        uniform=UniformCurrent(-0.1, 0.05), tides=(TidalCurrent(0.05, 0.3), TidalCurrent(0.02, 2.0, 86400.0, 1.0)))


@pytest.mark.parametrize("name, field", list(_fields()), ids=lambda v: v if isinstance(v, str) else "")
def test_compiled_path_equals_reference(name, field):
    rng = np.random.default_rng(42)
    for n in (1, 5, 64):
        x = rng.uniform(-5000.0, 11000.0, n)
        y = rng.uniform(-3000.0, 3000.0, n)
        depth = rng.uniform(-10.0, 1200.0, n)
        for t in (0.0, 12345.6, 90000.0):
            fast = field.velocity(x, y, depth, t)
            slow = field.velocity_reference(x, y, depth, t)
            assert fast.shape == (n, 3)
            assert np.allclose(fast, slow, rtol=1e-12, atol=1e-15)


def test_compiled_path_at_a_vortex_centre_is_finite_and_matches():
    vortex = LambOseenVortex(10.0, 20.0, 5000.0, 800.0, drift_east_mps=0.01)
    field = CurrentField(vortices=(vortex,))
    t = 100.0
    x = np.array([10.0 + 0.01 * t, 10.0 + 0.01 * t + 1e-5])
    y = np.array([20.0, 20.0])
    fast = field.velocity(x, y, np.zeros(2), t)
    assert np.all(np.isfinite(fast))
    assert np.allclose(fast, field.velocity_reference(x, y, np.zeros(2), t), rtol=1e-12, atol=1e-18)
    # Solid-body rotation near the centre: u_theta ~ Gamma r / (2 pi rc^2).
    assert fast[1, 1] == pytest.approx(5000.0 * 1e-5 / (2 * math.pi * 800.0**2), rel=1e-6)
