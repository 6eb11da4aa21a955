"""Tube-based constraint tightening of Section 3.4.

Error dynamics e(k+1) = A_K e(k) + w(k), A_K = Ad + Bd K (u = v + K (x - x_bar)),
w in the box W = {|w_i| <= w_i_max} (from the observer bound, see
``DisturbanceObserver.componentwise_bound``).

RPI set. Outer approximation of the minimal RPI set by Rakovic, Kerrigan, Kouramas
and Mayne (IEEE TAC 50(3), 2005): with F_s = W + A_K W + ... + A_K^{s-1} W and the
smallest s such that A_K^s W is contained in alpha W, the set
Z = (1 - alpha)^-1 F_s is RPI (A_K Z + W is contained in Z) and lies within a
factor (1 - alpha)^-1 of the minimal RPI set. For a box W, A_K^s W within alpha W
is exactly alpha(s) = max_i sum_j |(A_K^s)_ij| w_j / w_i, and Z is a zonotope whose
support function in a direction c is

    h_Z(c) = (1 - alpha)^-1 sum_{i<s} |c' A_K^i| w.

Tightening. Each constraint of the QP is a single coordinate, so X - Z and U - K Z
reduce to margins h_Z(e_j) on [psi, v] and h_Z(K' e_j) on [theta, dB], subtracted
from both sides of each bound (Z is symmetric about 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from glider_dmpc.prediction_model import IU_BUOYANCY, IU_PITCH, IX_PSI, IX_V, STATE_DIM, TerminalIngredients
from glider_dmpc.qp import MpcLimits, Tightening

# Default bound on the per-step change of the lumped disturbance, Delta d, per component
# [m, m, rad, m/s]: a current changing by 1 mm/s per 10 s step moves the position rows by
# 0.01 m. With L = diag(0.3, 0.3, 0.2, 0.2) this gives W = [0.033 m, 0.033 m, 2.5 mrad,
# 0.5 mm/s]. Five times larger and the buoyancy margin |K_dB| Z exceeds half its range.
DEFAULT_DISTURBANCE_RATE_BOUND = np.array([0.01, 0.01, 5e-4, 1e-4])


@dataclass(frozen=True)
class RpiSet:
    """Zonotopic RPI set Z = (1 - alpha)^-1 sum_{i<s} A_K^i W.

    Attributes
    ----------
    a_k : ndarray, shape (4, 4)
    w_half_widths : ndarray, shape (4,)
        Box W half-widths [m, m, rad, m/s].
    s : int
        Number of terms.
    alpha : float
        A_K^s W within alpha W.
    generators : ndarray, shape (4, 4 s)
        Z = {generators @ lam : |lam| <= 1} (columns A_K^i diag(w) / (1 - alpha)).
    """

    a_k: np.ndarray
    w_half_widths: np.ndarray
    s: int
    alpha: float
    generators: np.ndarray

    def support(self, directions: np.ndarray) -> np.ndarray:
        """h_Z(c) for directions of shape (4,) or (m, 4); returns () or (m,)."""
        c = np.asarray(directions, dtype=float)
        return np.abs(c @ self.generators).sum(axis=-1)

    @property
    def box_half_widths(self) -> np.ndarray:
        """Smallest box containing Z, shape (4,)."""
        return self.support(np.eye(STATE_DIM))


def rpi_outer_approximation(a_k: np.ndarray, w_half_widths: np.ndarray, alpha_max: float = 0.05,
                            s_max: int = 1000) -> RpiSet:
    """Rakovic et al. (2005) outer approximation for a box W.

    Parameters
    ----------
    a_k : ndarray, shape (4, 4)
        Schur-stable closed loop.
    w_half_widths : ndarray, shape (4,)
        W's half-widths, all > 0, or all 0 (then Z = {0}).
    alpha_max : float
        Target alpha: Z is within (1 - alpha_max)^-1 of the minimal RPI set.
    s_max : int

    Raises
    ------
    ValueError
        On a mixed zero/positive W (A_K^s W within alpha W then needs a subspace
        argument this box method does not make) or when alpha_max is not reached.
    """
    a_k = np.asarray(a_k, dtype=float)
    w = np.asarray(w_half_widths, dtype=float).reshape(STATE_DIM)
    if np.any(w < 0) or not np.all(np.isfinite(w)):
        raise ValueError('W half-widths must be finite and >= 0')
    if np.all(w == 0.0):
        return RpiSet(a_k=a_k, w_half_widths=w, s=0, alpha=0.0, generators=np.zeros((STATE_DIM, 0)))
    if np.any(w == 0.0):
        raise ValueError('W must be full-dimensional (all half-widths > 0) or zero')
    gens = []
    power = np.eye(STATE_DIM)
    for s in range(1, s_max + 1):
        gens.append(power * w[None, :])
        power = a_k @ power
        alpha = float(np.max(np.abs(power) @ w / w))
        if alpha <= alpha_max:
            generators = np.hstack(gens) / (1.0 - alpha)
            return RpiSet(a_k=a_k, w_half_widths=w, s=s, alpha=alpha, generators=generators)
    raise ValueError(f'alpha <= {alpha_max} not reached in {s_max} terms (is A_K Schur?)')


def tightening_from_rpi(rpi: RpiSet, k_gain: np.ndarray) -> Tightening:
    """Margins of X - Z on [psi, v] and of U - K Z on [theta, dB].

    Parameters
    ----------
    rpi : RpiSet
    k_gain : ndarray, shape (2, 4)
        Tube gain K (u = v + K e).
    """
    eye = np.eye(STATE_DIM)
    output_margin = rpi.support(eye[[IX_PSI, IX_V]])
    input_margin = rpi.support(np.asarray(k_gain)[[IU_PITCH, IU_BUOYANCY]])
    return Tightening(input_margin=input_margin, output_margin=output_margin)


def tube_tightening(terminal: TerminalIngredients, w_half_widths: np.ndarray,
                    alpha_max: float = 0.05) -> tuple[RpiSet, Tightening]:
    """RPI set and margins for the LQR gain of ``terminal`` and the box W."""
    rpi = rpi_outer_approximation(terminal.a_k, w_half_widths, alpha_max)
    return rpi, tightening_from_rpi(rpi, terminal.k)


def tightened_bounds_nonempty(limits: MpcLimits, tightening: Tightening) -> bool:
    """True when every tightened box (inputs, [psi, v]) keeps lower < upper."""
    u_lo, u_hi = limits.input_bounds_abs()
    y_lo, y_hi = limits.output_bounds_abs()
    return bool(np.all(u_hi - u_lo > 2.0 * tightening.input_margin)
                and np.all(y_hi - y_lo > 2.0 * tightening.output_margin))


def ancillary_input(v_nominal_dev: np.ndarray, k_gain: np.ndarray, x_dev: np.ndarray,
                    x_nominal_dev: np.ndarray) -> np.ndarray:
    """Tube law u = v + K (x - x_bar), shape (2,) [rad, L]."""
    return np.asarray(v_nominal_dev) + np.asarray(k_gain) @ (np.asarray(x_dev) - np.asarray(x_nominal_dev))
