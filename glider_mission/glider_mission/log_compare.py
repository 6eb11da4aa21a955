"""Compare a distributed run's simulator log with the in-process engine's arrays, array by array.

The promise checked: same scenario and seed give the same trajectories, in process or over
DDS, bit for bit, on whole missions. Every array the simulator log and the engine's record
have in common is compared (true states, applied commands, modes, clamp flags); the arrays
only the DDS system has (``sim/*``: deadline misses, liveliness events; dormant
substitutions) have nothing to compare with.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

#: Arrays that only the distributed system's log has (nothing in the engine to compare them with).
DDS_ONLY_PREFIXES = ("sim/",)
DDS_ONLY_ARRAYS = ("control/dormant_substituted",)
#: Position columns: the "trajectory difference" in metres.
POSITION_ARRAYS = ("state/x_m", "state/y_m")


@dataclass(frozen=True)
class ArrayDifference:
    """How one array of the log differs from the engine's.

    Attributes
    ----------
    name : str
        Column name (``state/x_m`` ...).
    max_abs_difference : float
        Largest |log - engine| over the array (its unit; 0.0 when equal, inf when the
        shapes differ or one side is NaN where the other is not).
    first_index : tuple of int or None
        Index (step, glider) of the first differing element in row-major order; None when equal.
    """

    name: str
    max_abs_difference: float
    first_index: tuple[int, ...] | None


@dataclass(frozen=True)
class LogComparison:
    """The comparison of a whole run (see :func:`compare_with_engine`)."""

    arrays: tuple[ArrayDifference, ...]
    missing_in_engine: tuple[str, ...]

    @property
    def identical(self) -> bool:
        """True when every compared array is equal bit for bit (NaN where NaN)."""
        return all(a.first_index is None for a in self.arrays) and not self.missing_in_engine

    @property
    def max_trajectory_difference_m(self) -> float:
        """Largest horizontal position difference (m) over every step and glider."""
        return max((a.max_abs_difference for a in self.arrays if a.name in POSITION_ARRAYS), default=0.0)

    @property
    def max_abs_difference(self) -> float:
        """Largest difference over every compared array (mixed units; 0.0 means identical)."""
        return max((a.max_abs_difference for a in self.arrays), default=0.0)

    def first_divergence(self) -> ArrayDifference | None:
        """The array that differs first (smallest step index), or None."""
        differing = [a for a in self.arrays if a.first_index is not None]
        return min(differing, key=lambda a: (a.first_index, a.name)) if differing else None


def _difference(name: str, log: np.ndarray, engine: np.ndarray) -> ArrayDifference:
    if log.shape != engine.shape:
        return ArrayDifference(name, float("inf"), (0,))
    if log.dtype.kind in "fc" or engine.dtype.kind in "fc":
        a, b = log.astype(float), engine.astype(float)
        nan_a, nan_b = np.isnan(a), np.isnan(b)
        # Bit-level equality of the values: +0.0 and -0.0 compare equal, as they act the same.
        differs = (a != b) & ~(nan_a & nan_b)
        if not differs.any():
            return ArrayDifference(name, 0.0, None)
        gap = np.where(nan_a ^ nan_b, np.inf, np.abs(np.where(differs, a - b, 0.0)))
        first = tuple(int(i) for i in np.argwhere(differs)[0])
        return ArrayDifference(name, float(np.max(gap)), first)
    differs = log != engine
    if not differs.any():
        return ArrayDifference(name, 0.0, None)
    first = tuple(int(i) for i in np.argwhere(differs)[0])
    gap = float(np.max(np.abs(log.astype(np.int64) - engine.astype(np.int64))))
    return ArrayDifference(name, gap, first)


def compare_with_engine(sim_log: Mapping[str, np.ndarray], engine_arrays: Mapping[str, np.ndarray]) -> LogComparison:
    """Every array of ``sim_log`` (the simulator's ``simulator_log.npz``) against the engine's.

    Parameters
    ----------
    sim_log : mapping of str to ndarray
        The distributed run's log: ``state/*`` of shape (T + 1, N), ``control/*`` of shape (T, N).
    engine_arrays : mapping of str to ndarray
        ``MissionResult.arrays`` (or a run record's arrays) of the same scenario, seed and steps.

    Returns
    -------
    LogComparison
        Per array: the largest difference and the first differing index; the log's arrays the
        engine lacks (a mismatch too).
    """
    compared, missing = [], []
    for name in sorted(sim_log):
        if name.startswith(DDS_ONLY_PREFIXES) or name in DDS_ONLY_ARRAYS:
            continue
        if name not in engine_arrays:
            missing.append(name)
            continue
        compared.append(_difference(name, np.asarray(sim_log[name]), np.asarray(engine_arrays[name])))
    return LogComparison(arrays=tuple(compared), missing_in_engine=tuple(missing))
