"""Current field: Lamb-Oseen vortices, Ekman current, tides, composition, bound and vectorisation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ocean_env.current_field import (LAMB_OSEEN_PEAK_RADIUS_FACTOR, LAMB_OSEEN_PEAK_SPEED_FACTOR, CurrentField,
                                     LambOseenVortex, TidalCurrent, UniformCurrent, WindDrivenCurrent)
from ocean_env.schema import FieldError


def lamb_oseen_speed(gamma, r, rc):
    """Independent oracle: the textbook Lamb-Oseen tangential speed."""
    return gamma / (2.0 * math.pi * r) * (1.0 - math.exp(-(r / rc) ** 2))


@pytest.mark.parametrize('gamma', [800.0, -1200.0])
@pytest.mark.parametrize('r_over_rc', [0.3, 1.0, 1.1209, 5.0])
@pytest.mark.parametrize('bearing', [0.0, 2.0, -2.5])
def test_vortex_tangential_profile_direction_and_sense(gamma, r_over_rc, bearing):
    rc = 700.0
    vortex = LambOseenVortex(center_x_m=100.0, center_y_m=-50.0, circulation_m2_per_s=gamma, core_radius_m=rc)
    field = CurrentField(vortices=(vortex,))
    r = r_over_rc * rc
    x = 100.0 + r * math.cos(bearing)
    y = -50.0 + r * math.sin(bearing)
    v = field.velocity(x, y, 0.0, 0.0)
    assert v.shape == (3,)
    radial = np.array([math.cos(bearing), math.sin(bearing)])
    tangential_ccw = np.array([-math.sin(bearing), math.cos(bearing)])
    assert abs(v[:2] @ radial) < 1e-12
    assert v[:2] @ tangential_ccw == pytest.approx(lamb_oseen_speed(gamma, r, rc), rel=1e-12)
    assert v[2] == 0.0
    # Sense: positive circulation turns counter-clockwise (left of the radius vector).
    cross = radial[0] * v[1] - radial[1] * v[0]
    assert np.sign(cross) == np.sign(gamma)


def test_vortex_far_field_is_point_vortex_and_centre_is_still():
    vortex = LambOseenVortex(0.0, 0.0, 1000.0, 500.0)
    field = CurrentField(vortices=(vortex,))
    for r in (5000.0, 20000.0):
        speed = np.hypot(*field.velocity(r, 0.0, 0.0, 0.0)[:2])
        assert speed == pytest.approx(1000.0 / (2 * math.pi * r), rel=1e-9)
    assert np.all(field.velocity(0.0, 0.0, 0.0, 0.0) == 0.0)
    tiny = field.velocity(1e-6, 0.0, 0.0, 0.0)
    # Solid-body rotation near the centre: u = Gamma r / (2 pi rc^2).
    assert tiny[1] == pytest.approx(1000.0 * 1e-6 / (2 * math.pi * 500.0 ** 2), rel=1e-6)


def test_peak_constants_match_a_dense_scan():
    rc, gamma = 1.0, 2.0 * math.pi
    r = np.linspace(1e-4, 5.0, 2_000_001)
    speed = gamma / (2 * math.pi * r) * (1 - np.exp(-r ** 2 / rc ** 2))
    i = int(np.argmax(speed))
    assert r[i] == pytest.approx(LAMB_OSEEN_PEAK_RADIUS_FACTOR, abs=1e-5)
    assert speed[i] == pytest.approx(LAMB_OSEEN_PEAK_SPEED_FACTOR, abs=1e-9)


def test_vortex_drift_growth_and_depth_decay():
    vortex = LambOseenVortex(0.0, 0.0, 900.0, 600.0, drift_east_mps=0.05, drift_north_mps=-0.02,
                             growth_rate_per_s=1e-5, depth_scale_m=400.0)
    field = CurrentField(vortices=(vortex,))
    t = 20000.0
    cx, cy = 0.05 * t, -0.02 * t
    # The centre has moved: no velocity there.
    assert np.allclose(field.velocity(cx, cy, 0.0, t), 0.0)
    r = 800.0
    expected = lamb_oseen_speed(900.0 * math.exp(1e-5 * t), r, 600.0) * math.exp(-250.0 / 400.0)
    v = field.velocity(cx + r, cy, 250.0, t)
    assert v[1] == pytest.approx(expected, rel=1e-12)
    assert v[0] == pytest.approx(0.0, abs=1e-15)


def test_wind_current_decays_to_1_over_e_and_turns_one_radian_at_ekman_depth():
    d_e = 60.0
    for hemisphere, sense in (('north', -1.0), ('south', 1.0)):
        wind = WindDrivenCurrent(surface_speed_mps=0.2, direction_rad=0.7, ekman_depth_m=d_e, hemisphere=hemisphere)
        field = CurrentField(wind=wind)
        surface = field.velocity(123.0, 456.0, 0.0, 0.0)
        deep = field.velocity(123.0, 456.0, d_e, 0.0)
        assert np.hypot(*surface[:2]) == pytest.approx(0.2, rel=1e-12)
        assert math.atan2(surface[1], surface[0]) == pytest.approx(0.7, abs=1e-12)
        assert np.hypot(*deep[:2]) == pytest.approx(0.2 / math.e, rel=1e-12)
        # North: clockwise (yaw decreases) by 1 rad; south: counter-clockwise.
        assert math.atan2(deep[1], deep[0]) == pytest.approx(0.7 + sense * 1.0, abs=1e-12)


def test_wind_modulation_and_negative_depth_is_surface():
    wind = WindDrivenCurrent(0.1, 0.0, 50.0, modulation_fraction=0.3, modulation_period_s=40000.0)
    field = CurrentField(wind=wind)
    crest = field.velocity(0.0, 0.0, 0.0, 10000.0)  # sin(pi/2) = 1
    assert crest[0] == pytest.approx(0.13, rel=1e-12)
    trough = field.velocity(0.0, 0.0, 0.0, 30000.0)
    assert trough[0] == pytest.approx(0.07, rel=1e-12)
    assert np.array_equal(field.velocity(0.0, 0.0, -3.0, 5.0), field.velocity(0.0, 0.0, 0.0, 5.0))


def test_uniform_and_tide():
    tide = TidalCurrent(amplitude_mps=0.05, direction_rad=math.pi / 2, period_s=1000.0, phase_rad=0.0)
    field = CurrentField(uniform=UniformCurrent(0.1, -0.2), tides=(tide,))
    v0 = field.velocity(0.0, 0.0, 500.0, 0.0)
    assert v0[:2] == pytest.approx([0.1, -0.15], abs=1e-12)
    v_half = field.velocity(9e3, -4e3, 10.0, 500.0)
    assert v_half[:2] == pytest.approx([0.1, -0.25], abs=1e-12)


def _random_field(rng):
    vortices = tuple(LambOseenVortex(rng.uniform(-3000, 8000), rng.uniform(-1500, 1500),
                                     rng.uniform(-1500, 1500), rng.uniform(300, 1500),
                                     rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03),
                                     rng.uniform(-1e-5, 1e-5), rng.choice([500.0, 2000.0, math.inf]))
                     for _ in range(4))
    return CurrentField(vortices=vortices,
                        wind=WindDrivenCurrent(rng.uniform(0, 0.2), rng.uniform(-3, 3), rng.uniform(20, 100),
                                               modulation_fraction=0.3),
                        uniform=UniformCurrent(rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2)),
                        tides=(TidalCurrent(rng.uniform(0, 0.1), rng.uniform(0, 3)),))


def test_vectorised_call_equals_per_point_loop():
    rng = np.random.default_rng(7)
    field = _random_field(rng)
    n = 50
    x, y = rng.uniform(-4000, 10000, n), rng.uniform(-2000, 2000, n)
    depth, t = rng.uniform(0, 1000, n), rng.uniform(0, 90000, n)
    together = field.velocity(x, y, depth, t)
    assert together.shape == (n, 3)
    one_by_one = np.array([field.velocity(x[i], y[i], depth[i], t[i]) for i in range(n)])
    assert np.allclose(together, one_by_one, rtol=1e-13, atol=1e-16)
    # Broadcasting: N gliders at one time, and a grid against a column of depths.
    at_once = field.velocity(x, y, depth, 3600.0)
    assert np.allclose(at_once, [field.velocity(x[i], y[i], depth[i], 3600.0) for i in range(n)])
    grid = field.velocity(x[None, :], y[None, :], np.array([[0.0], [500.0]]), 0.0)
    assert grid.shape == (2, n, 3)
    assert np.allclose(grid[1, 3], field.velocity(x[3], y[3], 500.0, 0.0))


def test_finite_everywhere_and_below_the_analytic_bound():
    rng = np.random.default_rng(11)
    duration = 90000.0
    for _ in range(20):
        field = _random_field(rng)
        bound = field.speed_bound_mps(duration)
        n = 20000
        x, y = rng.uniform(-6000, 12000, n), rng.uniform(-4000, 4000, n)
        depth, t = rng.uniform(-5, 1200, n), rng.uniform(0, duration, n)
        # Include the exact vortex centres at random times.
        vx = np.array([v.center_at(t[:4][i])[0] for i, v in enumerate(field.vortices)])
        vy = np.array([v.center_at(t[:4][i])[1] for i, v in enumerate(field.vortices)])
        x[:4], y[:4], depth[:4] = vx, vy, 0.0
        v = field.velocity(x, y, depth, t)
        assert np.all(np.isfinite(v))
        assert np.all(np.hypot(v[:, 0], v[:, 1]) <= bound * (1 + 1e-12))


def test_bound_is_attained_for_a_single_vortex_up_to_sampling():
    vortex = LambOseenVortex(0.0, 0.0, 1000.0, 500.0, growth_rate_per_s=1e-5)
    field = CurrentField(vortices=(vortex,))
    bound = field.speed_bound_mps(90000.0)
    r = LAMB_OSEEN_PEAK_RADIUS_FACTOR * 500.0
    at_peak = np.hypot(*field.velocity(r, 0.0, 0.0, 90000.0)[:2])
    assert at_peak == pytest.approx(bound, rel=1e-9)
    assert bound == pytest.approx(lamb_oseen_speed(1000.0 * math.exp(0.9), r, 500.0), rel=1e-9)


def test_velocity_is_fast_for_a_fleet():
    import time
    field = _random_field(np.random.default_rng(3))
    x = np.linspace(0, 1000, 5)
    start = time.perf_counter()
    for k in range(2000):
        field.velocity(x, x, x, float(k))
    per_call = (time.perf_counter() - start) / 2000
    # Generous: a busy CI machine; a Python loop over points would be far slower.
    assert per_call < 2e-3


@pytest.mark.parametrize('kwargs, path', [
    (dict(core_radius_m=0.0), 'core_radius_m'),
    (dict(core_radius_m=-5.0), 'core_radius_m'),
    (dict(circulation_m2_per_s=float('nan')), 'circulation_m2_per_s'),
    (dict(depth_scale_m=-1.0), 'depth_scale_m'),
    (dict(center_x_m=True), 'center_x_m'),
])
def test_vortex_rejects_bad_values(kwargs, path):
    base = dict(center_x_m=0.0, center_y_m=0.0, circulation_m2_per_s=100.0, core_radius_m=100.0)
    base.update(kwargs)
    with pytest.raises(FieldError) as err:
        LambOseenVortex(**base)
    assert err.value.path == path
    assert path in str(err.value)
