"""Silent zones: membership, boundaries, several zones."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ocean_env.schema import FieldError
from ocean_env.silent_zones import SilentZone, in_any_zone, zone_index


def test_paper_zone_membership():
    zone = SilentZone(name='paper', x_min_m=-500.0, x_max_m=500.0)
    x = np.array([-501.0, -500.0, 0.0, 499.9, 500.0, 500.1])
    assert zone.contains(x, 1.0e6).tolist() == [False, True, True, True, True, False]
    assert zone.contains(0.0, np.array([-1e9, 0.0, 1e9])).all()
    assert zone.contains(np.zeros((3, 4)), np.zeros(4)).shape == (3, 4)


def test_several_zones():
    zones = (SilentZone('a', -500.0, 500.0), SilentZone('b', 2000.0, 3000.0, y_min_m=0.0, y_max_m=math.inf))
    x = np.array([0.0, 2500.0, 2500.0, 1000.0])
    y = np.array([0.0, 10.0, -10.0, 0.0])
    assert in_any_zone(zones, x, y).tolist() == [True, True, False, False]
    assert zone_index(zones, x, y).tolist() == [0, 1, -1, -1]
    assert not in_any_zone((), x, y).any()


def test_bad_zone_is_named():
    with pytest.raises(FieldError, match=r'x_max_m.*> x_min_m = 500'):
        SilentZone('bad', 500.0, 500.0)
    with pytest.raises(FieldError, match='name'):
        SilentZone('', 0.0, 1.0)
