"""C1 transition sigma(tau) and command blending (Eq. 43)."""

import math

import numpy as np
import pytest

from glider_dmpc.blending import blend_angles_rad, blend_commands, transition_fraction
from glider_dmpc.command import ActuatorCommand


@pytest.mark.parametrize("shape", ["smoothstep", "smootherstep"])
def test_ends_and_monotone(shape):
    assert transition_fraction(0.0, 30.0, shape) == 0.0
    assert transition_fraction(30.0, 30.0, shape) == 1.0
    assert transition_fraction(-5.0, 30.0, shape) == 0.0
    assert transition_fraction(100.0, 30.0, shape) == 1.0
    assert transition_fraction(15.0, 30.0, shape) == pytest.approx(0.5)
    s = transition_fraction(np.linspace(-10, 40, 5001), 30.0, shape)
    assert np.all(np.diff(s) >= 0.0)


@pytest.mark.parametrize("shape", ["smoothstep", "smootherstep"])
def test_c1_by_finite_differences(shape):
    # The derivative (central differences over the whole line, the clipped ends included)
    # must be continuous: no jump between neighbouring samples beyond what the curvature allows,
    # and zero at both ends of the interval.
    h = 1e-3
    tau = np.arange(-5.0, 35.0, h)
    s = transition_fraction(tau, 30.0, shape)
    ds = np.gradient(s, h)
    assert np.max(np.abs(np.diff(ds))) < 1e-4  # |s''| <= 6 / 30^2 = 6.7e-3 per s, times h
    for end in (0.0, 30.0):
        d = (transition_fraction(end + 1e-4, 30.0, shape) - transition_fraction(end - 1e-4, 30.0, shape)) / 2e-4
        assert abs(d) < 1e-5
    assert np.max(ds) == pytest.approx(1.5 / 30.0 if shape == "smoothstep" else 1.875 / 30.0, rel=1e-3)


def test_angles_take_shortest_arc():
    a, b = math.radians(179.0), math.radians(-179.0)
    mid = blend_angles_rad(a, b, 0.5)
    assert abs(abs(mid) - math.pi) < 1e-12
    assert blend_angles_rad(a, b, 1.0) == pytest.approx(b)
    assert blend_angles_rad(a, b, 0.0) == pytest.approx(a)
    path = np.array([blend_angles_rad(a, b, f) for f in np.linspace(0, 1, 101)])
    # Never passes near 0 deg: stays within 1 deg of +-180.
    assert np.all(np.abs(path) >= math.radians(179.0) - 1e-12)


def test_commands_blend():
    old = ActuatorCommand(0.1, 50.0, 0.2, 0.05)
    new = ActuatorCommand(0.5, 250.0, -0.2, -0.05)
    c = blend_commands(old, new, 0.25)
    assert c.pitch_cmd_rad == pytest.approx(0.2)
    assert c.buoyancy_cmd_ml == pytest.approx(100.0)
    assert c.heading_cmd_rad == pytest.approx(0.1)
    assert c.crab_angle_rad == pytest.approx(0.025)
    with pytest.raises(ValueError):
        ActuatorCommand(float("nan"), 0.0, 0.0)
