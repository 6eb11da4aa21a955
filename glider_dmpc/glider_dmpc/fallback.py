"""Fallback law of Section 4.1, used when the track is unreachable.

    theta_fb = sat(theta0 + K_psi (psi_d - psi), 0, 35 deg),  K_psi = 15 per rad,
    theta0 = 3 deg, buoyancy held at dB0 = 20 mL.

The heading error is wrapped to (-pi, pi] so that a glider at psi = 179 deg asked
for psi_d = -179 deg sees +2 deg, not -358 deg. The pre-compensation is disabled in
fallback (Section 4.1: "the nonlinear heading pre-compensation module is
automatically disabled"), so the autopilot's course is the desired track heading
itself and the crab angle is 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .angles import angle_difference_rad, wrap_to_pi
from .command import ActuatorCommand, CommandLimits


@dataclass(frozen=True)
class FallbackParameters:
    """Parameters of the fallback law (Section 4.1).

    Attributes
    ----------
    pitch_offset_rad : float
        theta0 (rad); paper: 3 deg.
    heading_gain_per_rad : float
        K_psi (rad of pitch per rad of heading error); paper: 15.
    buoyancy_ml : float
        Buoyancy held in fallback, dB0 (mL); paper: 20.
    limits : CommandLimits
        Saturation bounds; the paper's sat(., 0, 35 deg) is the pitch range.
    """

    pitch_offset_rad: float = math.radians(3.0)
    heading_gain_per_rad: float = 15.0
    buoyancy_ml: float = 20.0
    limits: CommandLimits = field(default_factory=CommandLimits)

    def __post_init__(self) -> None:
        for name in ("pitch_offset_rad", "heading_gain_per_rad", "buoyancy_ml"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"FallbackParameters.{name} must be finite")
        if self.heading_gain_per_rad < 0.0:
            raise ValueError("FallbackParameters.heading_gain_per_rad must be >= 0")
        if not self.limits.buoyancy_min_ml <= self.buoyancy_ml <= self.limits.buoyancy_max_ml:
            raise ValueError("FallbackParameters.buoyancy_ml must lie inside the buoyancy limits")


def fallback_pitch_rad(desired_heading_rad: np.ndarray | float, heading_rad: np.ndarray | float,
                       params: FallbackParameters = FallbackParameters()) -> np.ndarray | float:
    """Saturated heading-error pitch law theta_fb (rad).

    Parameters
    ----------
    desired_heading_rad : float or array_like
        psi_d, ENU yaw (rad).
    heading_rad : float or array_like
        The glider's own heading estimate psi, ENU yaw (rad).
    params : FallbackParameters

    Returns
    -------
    float or numpy.ndarray
        Pitch magnitude (rad) in [pitch_min_rad, pitch_max_rad], broadcast shape.
    """
    if isinstance(desired_heading_rad, float) and isinstance(heading_rad, float):
        err = wrap_to_pi(desired_heading_rad - heading_rad)
        if not math.isfinite(err):
            raise ValueError("fallback_pitch_rad: headings must be finite")
        return min(params.limits.pitch_max_rad,
                   max(params.limits.pitch_min_rad, params.pitch_offset_rad + params.heading_gain_per_rad * err))
    error = np.asarray(angle_difference_rad(desired_heading_rad, heading_rad), dtype=float)
    if not np.all(np.isfinite(error)):
        raise ValueError("fallback_pitch_rad: headings must be finite")
    pitch = np.clip(params.pitch_offset_rad + params.heading_gain_per_rad * error,
                    params.limits.pitch_min_rad, params.limits.pitch_max_rad)
    return float(pitch) if pitch.ndim == 0 else pitch


def fallback_command(desired_heading_rad: float, heading_rad: float,
                     params: FallbackParameters = FallbackParameters()) -> ActuatorCommand:
    """The fallback mode's candidate command.

    Parameters
    ----------
    desired_heading_rad : float
        psi_d, ENU yaw (rad); also the autopilot's course (no pre-compensation).
    heading_rad : float
        Own heading estimate psi (rad).
    params : FallbackParameters

    Returns
    -------
    ActuatorCommand
        theta_fb, dB0, course psi_d, crab angle 0.
    """
    return ActuatorCommand(pitch_cmd_rad=float(fallback_pitch_rad(desired_heading_rad, heading_rad, params)),
                           buoyancy_cmd_ml=params.buoyancy_ml, heading_cmd_rad=float(desired_heading_rad),
                           crab_angle_rad=0.0)
