"""Current presets: each realisation lies within its band (docs/ocean_env.md, "Presets"); determinism."""

from __future__ import annotations

import numpy as np
import pytest

from ocean_env.current_field import (CURRENT_PRESET_BANDS, CurrentField, UniformCurrent, check_current_band,
                                     preset_current_field)
from ocean_env.geometry import Domain
from ocean_env.schema import FieldError

DOMAIN = Domain()
DURATION_S = 90000.0


def independent_band_statistics(field, max_depth_m=1000.0):
    """Own sampling (denser in x and y than the library's grid) and own percentiles."""
    x, y = np.meshgrid(np.linspace(DOMAIN.x_min_m, DOMAIN.x_max_m, 61), np.linspace(DOMAIN.y_min_m, DOMAIN.y_max_m, 21))
    speeds = []
    for t in np.linspace(0.0, DURATION_S, 6):
        for depth in np.linspace(0.0, max_depth_m, 11):
            v = field.velocity(x, y, depth, t)
            speeds.append(np.hypot(v[..., 0], v[..., 1]).ravel())
    speeds = np.sort(np.concatenate(speeds))
    n = speeds.size
    return speeds[int(0.05 * (n - 1))], speeds[int(np.ceil(0.95 * (n - 1)))], speeds[-1]


@pytest.mark.parametrize('name', sorted(CURRENT_PRESET_BANDS))
@pytest.mark.parametrize('seed', [0, 1, 2, 12345])
def test_preset_lies_within_its_band(name, seed):
    band = CURRENT_PRESET_BANDS[name]
    field = preset_current_field(name, np.random.default_rng(seed), DOMAIN, DURATION_S)
    check = check_current_band(field, band, DOMAIN, DURATION_S)
    assert check.within, check
    # Independent sampling on another grid: the definition is statistical, so
    # allow 2 % on the percentiles for the different grid, nothing on the definition.
    lo, hi, top = independent_band_statistics(field)
    assert lo >= band.min_mps * 0.98
    assert hi <= band.max_mps * 1.02
    assert top <= 1.25 * band.max_mps * 1.02
    assert top <= field.speed_bound_mps(DURATION_S)


@pytest.mark.parametrize('seed', [0, 1, 2, 3, 20260101])
def test_extreme_preset_breaks_reachability_across_an_east_track(seed):
    field = preset_current_field('extreme', np.random.default_rng(seed), DOMAIN, DURATION_S)
    x, y = DOMAIN.grid(81, 21)
    cross = [np.abs(field.velocity(x, y, d, t)[..., 1]).max() for d in (0.0, 500.0) for t in (0.0, 45000.0)]
    # |V_c sin(beta)| > |V_r| = 0.35 m/s for a track heading east (Section 4.1).
    assert max(cross) > 0.35


def test_presets_are_deterministic_in_the_seed():
    x, y = DOMAIN.grid(30, 10)
    a = preset_current_field('moderate', np.random.default_rng(5), DOMAIN, DURATION_S)
    b = preset_current_field('moderate', np.random.default_rng(5), DOMAIN, DURATION_S)
    c = preset_current_field('moderate', np.random.default_rng(6), DOMAIN, DURATION_S)
    assert a == b
    assert np.array_equal(a.velocity(x, y, 100.0, 3000.0), b.velocity(x, y, 100.0, 3000.0))
    assert not np.allclose(a.velocity(x, y, 100.0, 3000.0), c.velocity(x, y, 100.0, 3000.0))


def test_preset_uses_no_global_random_state():
    np.random.seed(1)
    a = preset_current_field('weak', np.random.default_rng(9), DOMAIN, DURATION_S)
    np.random.seed(2)
    np.random.random(100)
    b = preset_current_field('weak', np.random.default_rng(9), DOMAIN, DURATION_S)
    assert a == b


def test_band_check_rejects_a_field_outside():
    slow = CurrentField(uniform=UniformCurrent(0.05, 0.0))
    fast = CurrentField(uniform=UniformCurrent(0.0, 0.2))
    band = CURRENT_PRESET_BANDS['weak']
    assert not check_current_band(slow, band, DOMAIN, DURATION_S).within
    assert not check_current_band(fast, band, DOMAIN, DURATION_S).within
    assert check_current_band(CurrentField(uniform=UniformCurrent(0.1, 0.0)), band, DOMAIN, DURATION_S).within


def test_unknown_preset_is_named():
    with pytest.raises(FieldError, match="preset.*'gale'.*'weak'"):
        preset_current_field('gale', np.random.default_rng(0), DOMAIN, DURATION_S)
