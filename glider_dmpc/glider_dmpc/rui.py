"""Reconfiguration Urgency Index and the adaptive weight scale (Section 4.2, Eqs. 40-42).

    Psi(t) = w_e (e_p / e_max)^2 + w_v (V_curr / V_max)                 (Eq. 40)
    eta(Psi) = 1 + beta / (1 + exp(-(Psi - Psi_th) / sigma))          (Eq. 42)

The paper states that both normalised terms lie in [0, 1]; a deviation beyond
e_max or a current beyond V_max is therefore clipped to 1 (before squaring, on
|e_p| since the lateral deviation is signed), so Psi stays in [0, w_e + w_v] = [0, 1].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import expit


@dataclass(frozen=True)
class RuiParameters:
    """Parameters of the RUI and of eta (paper values by default).

    Attributes
    ----------
    error_weight : float
        w_e in [0, 1]; paper: 0.6.
    current_weight : float
        w_v in [0, 1], with w_e + w_v = 1 (Section 4.2); paper: 0.4.
    error_max_m : float
        e_max (m), > 0; paper: 3000.
    current_max_mps : float
        V_max (m/s), > 0; paper: 0.5.
    threshold : float
        Psi_th, also the midpoint of eta's sigmoid; paper: 0.7.
    weight_increment : float
        beta of Eq. 42 (>= 0), the largest increase of the weight scale; paper: 2.0.
    weight_width : float
        sigma of Eq. 42 (> 0), the transition width in Psi; paper: 0.15.
    """

    error_weight: float = 0.6
    current_weight: float = 0.4
    error_max_m: float = 3000.0
    current_max_mps: float = 0.5
    threshold: float = 0.7
    weight_increment: float = 2.0
    weight_width: float = 0.15

    def __post_init__(self) -> None:
        for name in ("error_weight", "current_weight", "error_max_m", "current_max_mps", "threshold",
                     "weight_increment", "weight_width"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"RuiParameters.{name} must be finite")
        for name in ("error_weight", "current_weight"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"RuiParameters.{name} = {getattr(self, name)}: must lie in [0, 1]")
        if abs(self.error_weight + self.current_weight - 1.0) > 1e-9:
            raise ValueError(f"RuiParameters: error_weight + current_weight must be 1 (Section 4.2),"
                             f" got {self.error_weight + self.current_weight}")
        for name in ("error_max_m", "current_max_mps", "weight_width"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"RuiParameters.{name} = {getattr(self, name)}: must be > 0")
        if self.weight_increment < 0.0:
            raise ValueError("RuiParameters.weight_increment must be >= 0")


@dataclass(frozen=True)
class RuiEvaluation:
    """The RUI and its parts for one step.

    Attributes
    ----------
    error_term : float
        (min(|e_p| / e_max, 1))^2, dimensionless in [0, 1].
    current_term : float
        min(V_curr / V_max, 1), dimensionless in [0, 1].
    rui : float
        Psi = w_e error_term + w_v current_term, in [0, 1].
    weight_scale_eta : float
        eta(Psi), in [1, 1 + beta].
    urgent : bool
        Psi >= Psi_th.
    """

    error_term: float
    current_term: float
    rui: float
    weight_scale_eta: float
    urgent: bool


def rui_value(predicted_lateral_error_m: np.ndarray | float, current_speed_mps: np.ndarray | float,
              params: RuiParameters = RuiParameters()) -> np.ndarray | float:
    """Psi of Eq. 40 (dimensionless, in [0, 1]).

    Parameters
    ----------
    predicted_lateral_error_m : float or array_like
        e_p, the predicted lateral deviation from the formation trajectory (m), signed or not.
    current_speed_mps : float or array_like
        V_curr, the controller's own estimated current speed (m/s), >= 0.
    params : RuiParameters

    Returns
    -------
    float or numpy.ndarray
        Broadcast shape of the inputs.
    """
    if isinstance(predicted_lateral_error_m, float) and isinstance(current_speed_mps, float):
        e, v = predicted_lateral_error_m, current_speed_mps
        if not (math.isfinite(e) and math.isfinite(v)):
            raise ValueError("rui_value: inputs must be finite")
        if v < 0.0:
            raise ValueError("rui_value: current_speed_mps must be >= 0")
        return (params.error_weight * min(abs(e) / params.error_max_m, 1.0) ** 2
                + params.current_weight * min(v / params.current_max_mps, 1.0))
    e = np.asarray(predicted_lateral_error_m, dtype=float)
    v = np.asarray(current_speed_mps, dtype=float)
    if not (np.all(np.isfinite(e)) and np.all(np.isfinite(v))):
        raise ValueError("rui_value: inputs must be finite")
    if np.any(v < 0.0):
        raise ValueError("rui_value: current_speed_mps must be >= 0")
    error_term = np.minimum(np.abs(e) / params.error_max_m, 1.0) ** 2
    current_term = np.minimum(v / params.current_max_mps, 1.0)
    psi = params.error_weight * error_term + params.current_weight * current_term
    return float(psi) if psi.ndim == 0 else psi


def weight_scale_eta(rui: np.ndarray | float, params: RuiParameters = RuiParameters()) -> np.ndarray | float:
    """eta(Psi) of Eq. 42: 1 + beta / (1 + exp(-(Psi - Psi_th) / sigma)).

    Parameters
    ----------
    rui : float or array_like
        Psi (dimensionless), finite.
    params : RuiParameters

    Returns
    -------
    float or numpy.ndarray
        In [1, 1 + beta] (the open interval in exact arithmetic; ``expit`` never
        overflows, so extreme Psi give the bounds themselves, never inf or NaN).
    """
    if isinstance(rui, float):
        if not math.isfinite(rui):
            raise ValueError("weight_scale_eta: rui must be finite")
        x = (rui - params.threshold) / params.weight_width
        # The logistic function without overflow, as expit: exp of a non-positive argument only.
        sig = 1.0 / (1.0 + math.exp(-x)) if x >= 0.0 else math.exp(x) / (1.0 + math.exp(x))
        return 1.0 + params.weight_increment * sig
    psi = np.asarray(rui, dtype=float)
    if not np.all(np.isfinite(psi)):
        raise ValueError("weight_scale_eta: rui must be finite")
    eta = 1.0 + params.weight_increment * expit((psi - params.threshold) / params.weight_width)
    return float(eta) if eta.ndim == 0 else eta


def evaluate_rui(predicted_lateral_error_m: float, current_speed_mps: float,
                 params: RuiParameters = RuiParameters()) -> RuiEvaluation:
    """Psi, its two normalised terms, eta(Psi) and the threshold test for one step."""
    e = float(predicted_lateral_error_m)
    v = float(current_speed_mps)
    psi = float(rui_value(e, v, params))
    return RuiEvaluation(error_term=float(min(abs(e) / params.error_max_m, 1.0) ** 2),
                         current_term=float(min(v / params.current_max_mps, 1.0)),
                         rui=psi, weight_scale_eta=float(weight_scale_eta(psi, params)),
                         urgent=bool(psi >= params.threshold))
