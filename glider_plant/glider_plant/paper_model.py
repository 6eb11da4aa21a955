"""The paper's linear prediction model (Section 3.1), as printed, and what follows from it.

The printed matrices lost rows and signs in extraction; the layout here is the one
that reproduces the paper's own terminal weight P (../shared/notes/paper-reading-notes.md):
state x = [x (m), y (m), psi (rad), v (m/s)], input u = [theta (rad), dB (L)],
deviations from x0 = [0, 0, 0, 0.35], u0 = [3 deg, 20 mL], sampling Ts = 10 s.

These are a-priori data: the plant is calibrated from them, and controllers may
predict with them. Nothing here knows the simulated ocean.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

SAMPLING_TIME_S = 10.0
NOMINAL_SPEED_MPS = 0.35
NOMINAL_PITCH_RAD = np.deg2rad(3.0)
NOMINAL_BUOYANCY_ML = 20.0

AD_PRINTED = np.array([
    [1.0, 0.0, 0.0, 9.61],
    [0.0, 1.0, 3.42, 0.0],
    [0.0, 0.0, 0.726, 0.138],
    [0.0, 0.0, 0.192, 0.755],
])
BD_PRINTED = np.array([
    [0.0, 0.0],
    [0.0, 0.0],
    [0.783, 0.108],
    [0.045, 0.206],
])
C_PRINTED = np.array([
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
])


@dataclass(frozen=True)
class ContinuousHeadingSpeedModel:
    """Continuous-time heading/speed block whose ZOH at Ts gives the printed lower rows.

    Attributes
    ----------
    a_per_s : ndarray, shape (2, 2)
        d/dt [psi, v] = a_per_s @ [psi, v] + b @ [theta, dB] (deviations).
        Units: row psi in rad/s per (rad, m/s), row v in m/s^2 per (rad, m/s).
    b : ndarray, shape (2, 2)
        Columns per rad of pitch and per litre of buoyancy.
    """

    a_per_s: np.ndarray
    b: np.ndarray


def zoh(a: np.ndarray, b: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation of x' = a x + b u.

    Parameters
    ----------
    a : ndarray, shape (n, n)
    b : ndarray, shape (n, m)
    dt_s : float
        Sampling time (s).

    Returns
    -------
    ad : ndarray, shape (n, n)
    bd : ndarray, shape (n, m)
    """
    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = a * dt_s
    block[:n, n:] = b * dt_s
    expm = scipy.linalg.expm(block)
    return expm[:n, :n], expm[:n, n:]


def heading_speed_block_from_printed(dt_s: float = SAMPLING_TIME_S) -> ContinuousHeadingSpeedModel:
    """Invert the ZOH of the printed heading/speed rows.

    The matrix logarithm of the printed lower 2x2 block of Ad gives the continuous
    dynamics; the input matrix follows from Bd_lower = (integral_0^Ts e^{A s} ds) B.
    """
    a_lower = AD_PRINTED[2:, 2:]
    b_lower = BD_PRINTED[2:, :]
    a_c = np.real(scipy.linalg.logm(a_lower)) / dt_s
    # integral_0^Ts e^{A s} ds from the same block-exponential trick as zoh().
    block = np.zeros((4, 4))
    block[:2, :2] = a_c * dt_s
    block[:2, 2:] = np.eye(2) * dt_s
    gamma = scipy.linalg.expm(block)[:2, 2:]
    b_c = np.linalg.solve(gamma, b_lower)
    return ContinuousHeadingSpeedModel(a_per_s=a_c, b=b_c)
