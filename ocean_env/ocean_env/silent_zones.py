"""Communication silent zones: areas of the mission frame where gliders neither talk nor actuate."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .geometry import check_rectangle, rectangle_contains
from .schema import spec


@dataclass(frozen=True)
class SilentZone:
    """A closed axis-aligned rectangle (a band in x when y is unbounded).

    The paper's zone (Section 5) is x in [-500, 500] m, all y.

    Attributes
    ----------
    name : str
        Label for logs and plots.
    x_min_m, x_max_m : float
        East extent [m], x_min_m < x_max_m (may be infinite).
    y_min_m, y_max_m : float
        North extent [m], y_min_m < y_max_m; default unbounded.
    """

    name: str = spec(nonempty=True, doc='label of the zone')
    x_min_m: float = spec(unit='m', allow_inf=True, doc='west edge')
    x_max_m: float = spec(unit='m', allow_inf=True, doc='east edge (> x_min_m)')
    y_min_m: float = spec(-math.inf, unit='m', allow_inf=True, doc='south edge (default unbounded)')
    y_max_m: float = spec(math.inf, unit='m', allow_inf=True, doc='north edge (> y_min_m, default unbounded)')

    def __post_init__(self) -> None:
        check_rectangle(self)

    def contains(self, x_m: np.ndarray | float, y_m: np.ndarray | float) -> np.ndarray:
        """Whether points lie in the zone (boundary included).

        Parameters
        ----------
        x_m, y_m : array_like
            East and north coordinates [m], broadcast together.

        Returns
        -------
        numpy.ndarray of bool
            Broadcast shape of the inputs.
        """
        return rectangle_contains(self, x_m, y_m)


def in_any_zone(zones: Sequence[SilentZone], x_m: np.ndarray | float, y_m: np.ndarray | float) -> np.ndarray:
    """Whether points lie in at least one of the zones.

    Returns
    -------
    numpy.ndarray of bool
        Broadcast shape of ``x_m`` and ``y_m``; all False for no zones.
    """
    shape = np.broadcast_shapes(np.shape(x_m), np.shape(y_m))
    inside = np.zeros(shape, dtype=bool)
    for zone in zones:
        inside |= zone.contains(x_m, y_m)
    return inside


def zone_index(zones: Sequence[SilentZone], x_m: np.ndarray | float, y_m: np.ndarray | float) -> np.ndarray:
    """Index of the first zone containing each point, -1 where none does.

    Returns
    -------
    numpy.ndarray of int
        Broadcast shape of ``x_m`` and ``y_m``.
    """
    shape = np.broadcast_shapes(np.shape(x_m), np.shape(y_m))
    index = np.full(shape, -1, dtype=int)
    for i in reversed(range(len(zones))):
        index = np.where(zones[i].contains(x_m, y_m), i, index)
    return index
