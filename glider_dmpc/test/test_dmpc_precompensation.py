"""Heading pre-compensation (Section 4.1): checked by vector addition, not by its own formulas."""

import math

import numpy as np
import pytest

from glider_dmpc.precompensation import precompensate


def _ground_velocity(course_rad, water_speed, ce, cn):
    return water_speed * np.cos(course_rad) + ce, water_speed * np.sin(course_rad) + cn


def test_zero_cross_track_ground_speed_random_cases():
    rng = np.random.default_rng(4)
    n = 5000
    psi_d = rng.uniform(-math.pi, math.pi, n)
    vr = rng.uniform(0.05, 0.6, n)
    speed = rng.uniform(0.0, 0.8, n)
    direction = rng.uniform(-math.pi, math.pi, n)
    ce, cn = speed * np.cos(direction), speed * np.sin(direction)
    res = precompensate(psi_d, ce, cn, vr)
    ok = res.reachable
    assert ok.sum() > 1000 and (~ok).sum() > 100  # both regimes exercised
    ge, gn = _ground_velocity(res.course_rad, vr, ce, cn)
    # Independent oracle: project the vector sum on the track's normal and direction.
    cross = -ge * np.sin(psi_d) + gn * np.cos(psi_d)
    along = ge * np.cos(psi_d) + gn * np.sin(psi_d)
    np.testing.assert_allclose(cross[ok], 0.0, atol=1e-12)
    np.testing.assert_allclose(res.along_track_speed_mps[ok], along[ok], atol=1e-12)
    # Reachability from the angle form |Vc| |sin beta| <= |Vr|.
    beta = direction - psi_d
    expected = speed * np.abs(np.sin(beta)) <= vr
    margin = np.abs(speed * np.abs(np.sin(beta)) - vr) > 1e-12
    np.testing.assert_array_equal(res.reachable[margin], expected[margin])
    # Unreachable: finite, saturated at 90 deg into the cross current, the reported residual
    # drift matches the vector sum, and it is the least drift any course could give.
    assert np.all(np.isfinite(res.course_rad)) and np.all(np.isfinite(res.along_track_speed_mps))
    np.testing.assert_allclose(np.abs(res.crab_angle_rad[~ok]), math.pi / 2)
    np.testing.assert_allclose(res.cross_track_speed_mps[~ok], cross[~ok], atol=1e-12)
    c_cross = speed * np.sin(beta)
    np.testing.assert_allclose(np.abs(cross[~ok]), np.abs(c_cross[~ok]) - vr[~ok], atol=1e-12)


def test_sign_against_a_worked_example():
    # Track east, current 0.2 m/s to the north: the glider must point south of east.
    res = precompensate(0.0, 0.0, 0.2, 0.35)
    assert res.reachable
    assert res.crab_angle_rad == pytest.approx(-math.asin(0.2 / 0.35))
    assert res.along_track_speed_mps == pytest.approx(math.sqrt(0.35**2 - 0.2**2))
    # A pure head current needs no crab and slows the glider.
    res = precompensate(math.pi / 2, 0.0, -0.1, 0.35)
    assert res.crab_angle_rad == pytest.approx(0.0, abs=1e-15)
    assert res.along_track_speed_mps == pytest.approx(0.25)


def test_reachability_boundary_is_exact():
    vr = 0.35
    at = precompensate(0.0, 0.1, vr, vr)
    assert bool(at.reachable)
    assert at.crab_angle_rad == pytest.approx(-math.pi / 2)
    above = precompensate(0.0, 0.1, np.nextafter(vr, 1.0), vr)
    assert not bool(above.reachable)
    below = precompensate(0.0, 0.1, -np.nextafter(vr, 0.0), vr)
    assert bool(below.reachable)


def test_zero_water_speed_and_bad_input():
    assert bool(precompensate(0.3, 0.0, 0.0, 0.0).reachable)
    still = precompensate(0.0, 0.0, 0.1, 0.0)
    assert not bool(still.reachable) and np.isfinite(still.course_rad)
    with pytest.raises(ValueError):
        precompensate(0.0, float("nan"), 0.0, 0.35)
    with pytest.raises(ValueError):
        precompensate(0.0, 0.0, 0.0, -0.1)


def test_course_wrapped():
    res = precompensate(math.pi - 0.01, 0.0, -0.2, 0.35)  # track west, current south
    assert -math.pi < float(res.course_rad) <= math.pi


def test_scalar_fast_paths_equal_the_array_paths():
    # The controller calls these with Python floats (a math-only path); the array path is the
    # reference: same values on random inputs, reachable and saturated cases included.
    from glider_dmpc.fallback import FallbackParameters, fallback_pitch_rad
    from glider_dmpc.precompensation import precompensate
    from glider_dmpc.rui import RuiParameters, rui_value, weight_scale_eta

    rng = np.random.default_rng(5)
    for _ in range(500):
        psi, ce, cn = rng.uniform(-4, 4), rng.normal(0, 0.4), rng.normal(0, 0.4)
        vr = abs(rng.normal(0.35, 0.2))
        scalar = precompensate(float(psi), float(ce), float(cn), float(vr))
        array = precompensate(np.array([psi]), np.array([ce]), np.array([cn]), np.array([vr]))
        for name in ("crab_angle_rad", "course_rad", "along_track_speed_mps", "cross_track_speed_mps",
                     "current_cross_track_mps", "current_along_track_mps", "reachable"):
            assert np.asarray(getattr(scalar, name)) == pytest.approx(np.asarray(getattr(array, name))[0],
                                                                      abs=1e-15), name
        e, v = float(rng.uniform(-5000, 5000)), float(abs(rng.normal(0, 0.4)))
        assert rui_value(e, v, RuiParameters()) == pytest.approx(float(rui_value(np.array(e), np.array(v))),
                                                                 abs=1e-15)
        psi_r = float(rng.uniform(-2, 3))
        assert weight_scale_eta(psi_r) == pytest.approx(float(weight_scale_eta(np.array(psi_r))), abs=1e-14)
        assert fallback_pitch_rad(float(psi), float(ce)) == pytest.approx(
            float(fallback_pitch_rad(np.array(psi), np.array(ce), FallbackParameters())), abs=1e-15)
