"""Fallback law theta_fb = sat(theta0 + K_psi (psi_d - psi), 0, 35 deg) and angle wrapping."""

import math

import numpy as np
import pytest

from glider_dmpc.angles import wrap_to_pi
from glider_dmpc.fallback import FallbackParameters, fallback_command, fallback_pitch_rad

DEG = math.pi / 180.0


def test_wrap_to_pi_half_open():
    assert wrap_to_pi(math.pi) == pytest.approx(math.pi)
    assert wrap_to_pi(-math.pi) == pytest.approx(math.pi)
    assert wrap_to_pi(3 * math.pi) == pytest.approx(math.pi)
    assert wrap_to_pi(-1e-300) == -1e-300
    x = np.random.default_rng(1).uniform(-50, 50, 10000)
    w = wrap_to_pi(x)
    assert np.all(w > -math.pi) and np.all(w <= math.pi)
    np.testing.assert_allclose(np.sin(w), np.sin(x), atol=1e-12)
    np.testing.assert_allclose(np.cos(w), np.cos(x), atol=1e-12)


def test_values_sign_and_saturation():
    # Zero error: theta0 = 3 deg.
    assert fallback_pitch_rad(0.5, 0.5) == pytest.approx(3 * DEG)
    # Heading 1 deg short of the desired one (counter-clockwise error): 3 deg + 15 * 1 deg = 18 deg.
    assert fallback_pitch_rad(10 * DEG, 9 * DEG) == pytest.approx(18 * DEG)
    # Error of opposite sign lowers the pitch, saturating at 0.
    assert fallback_pitch_rad(0.0, 1 * DEG) == 0.0
    assert fallback_pitch_rad(0.0, 0.1 * DEG) == pytest.approx(1.5 * DEG)
    # Large errors saturate at 35 deg.
    assert fallback_pitch_rad(1.0, 0.0) == pytest.approx(35 * DEG)
    errors = np.linspace(-math.pi + 1e-9, math.pi, 2001)
    pitch = fallback_pitch_rad(errors, 0.0)
    assert np.all(pitch >= 0.0) and np.all(pitch <= 35 * DEG)
    assert np.all(np.diff(pitch) >= 0.0)


def test_wraps_heading_error():
    # psi_d = -179 deg, psi = 179 deg: the error is +2 deg, not -358 deg.
    assert fallback_pitch_rad(-179 * DEG, 179 * DEG) == pytest.approx((3 + 30) * DEG)
    # And -2 deg the other way round: 3 - 30 deg -> saturated at 0.
    assert fallback_pitch_rad(179 * DEG, -179 * DEG) == 0.0


def test_command_holds_buoyancy_and_course():
    cmd = fallback_command(0.3, 0.2)
    assert cmd.buoyancy_cmd_ml == 20.0
    assert cmd.heading_cmd_rad == pytest.approx(0.3)
    assert cmd.crab_angle_rad == 0.0
    assert cmd.pitch_cmd_rad == pytest.approx(35 * DEG)
    with pytest.raises(ValueError):
        FallbackParameters(buoyancy_ml=500.0)
    with pytest.raises(ValueError):
        fallback_pitch_rad(float("nan"), 0.0)
