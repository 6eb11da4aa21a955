"""The rectangular mission domain in the ENU mission frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .schema import FieldError, check_fields, spec


@dataclass(frozen=True)
class Domain:
    """Axis-aligned rectangle of the mission frame where the scenario is set.

    The current field is defined everywhere; the domain is where preset
    currents are calibrated (their speed band is sampled over it), where the
    formation must start, and what plots show. Defaults are the paper's
    Section 5 area.

    Attributes
    ----------
    x_min_m, x_max_m : float
        East extent [m], ``x_min_m < x_max_m``.
    y_min_m, y_max_m : float
        North extent [m], ``y_min_m < y_max_m``.
    """

    x_min_m: float = spec(-3500.0, unit='m', doc='west edge of the domain')
    x_max_m: float = spec(10000.0, unit='m', doc='east edge of the domain (> x_min_m)')
    y_min_m: float = spec(-2000.0, unit='m', doc='south edge of the domain')
    y_max_m: float = spec(2000.0, unit='m', doc='north edge of the domain (> y_min_m)')

    def __post_init__(self) -> None:
        check_fields(self)
        if not self.x_max_m > self.x_min_m:
            raise FieldError('x_max_m', self.x_max_m, f'a number > x_min_m = {self.x_min_m:g} [m]', 'out of range')
        if not self.y_max_m > self.y_min_m:
            raise FieldError('y_max_m', self.y_max_m, f'a number > y_min_m = {self.y_min_m:g} [m]', 'out of range')

    def contains(self, x_m: np.ndarray | float, y_m: np.ndarray | float) -> np.ndarray:
        """Whether points lie inside the closed rectangle.

        Parameters
        ----------
        x_m, y_m : array_like
            East and north coordinates [m], broadcast together.

        Returns
        -------
        numpy.ndarray of bool
            Broadcast shape of the inputs.
        """
        x = np.asarray(x_m, dtype=float)
        y = np.asarray(y_m, dtype=float)
        return (x >= self.x_min_m) & (x <= self.x_max_m) & (y >= self.y_min_m) & (y <= self.y_max_m)

    def grid(self, nx: int, ny: int) -> tuple[np.ndarray, np.ndarray]:
        """Regular grid over the domain, edges included.

        Returns
        -------
        x_m, y_m : numpy.ndarray
            Shape (ny, nx) each [m] (``numpy.meshgrid`` 'xy' indexing).
        """
        return np.meshgrid(np.linspace(self.x_min_m, self.x_max_m, nx),
                           np.linspace(self.y_min_m, self.y_max_m, ny))
