"""The actuator command a controller issues, and the limits every command obeys.

The fields mirror ``glider_msgs/ControlCommand`` (pitch and buoyancy magnitudes,
the course the onboard heading autopilot holds, and the pre-compensation crab angle
included in that course), so the controller node converts one into the other
field by field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .angles import wrap_to_pi


@dataclass(frozen=True)
class CommandLimits:
    """Actuator bounds of Table 1, shared by every controller.

    Attributes
    ----------
    pitch_min_rad, pitch_max_rad : float
        Commanded pitch magnitude range (rad); Table 1: [0, 35 deg].
    buoyancy_min_ml, buoyancy_max_ml : float
        Commanded net buoyancy magnitude range (mL); Table 1: [0, 400].
    """

    pitch_min_rad: float = 0.0
    pitch_max_rad: float = math.radians(35.0)
    buoyancy_min_ml: float = 0.0
    buoyancy_max_ml: float = 400.0

    def __post_init__(self) -> None:
        values = (self.pitch_min_rad, self.pitch_max_rad, self.buoyancy_min_ml, self.buoyancy_max_ml)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"CommandLimits: every bound must be finite, got {values}")
        if not 0.0 <= self.pitch_min_rad < self.pitch_max_rad <= math.pi / 2:
            raise ValueError(f"CommandLimits: need 0 <= pitch_min_rad < pitch_max_rad <= pi/2,"
                             f" got [{self.pitch_min_rad}, {self.pitch_max_rad}]")
        if not 0.0 <= self.buoyancy_min_ml < self.buoyancy_max_ml:
            raise ValueError(f"CommandLimits: need 0 <= buoyancy_min_ml < buoyancy_max_ml,"
                             f" got [{self.buoyancy_min_ml}, {self.buoyancy_max_ml}]")


@dataclass(frozen=True)
class ActuatorCommand:
    """One command: pitch and buoyancy magnitudes and the autopilot's course.

    Attributes
    ----------
    pitch_cmd_rad : float
        Commanded pitch magnitude (rad).
    buoyancy_cmd_ml : float
        Commanded net buoyancy magnitude (mL).
    heading_cmd_rad : float
        Course held by the heading autopilot, ENU yaw (rad), stored wrapped to (-pi, pi].
    crab_angle_rad : float
        The pre-compensation Delta psi_c included in ``heading_cmd_rad`` (rad); 0 when
        none was applied.

    Raises
    ------
    ValueError
        If any field is not finite: a NaN must never reach the plant, so it is
        refused where it is made.
    """

    pitch_cmd_rad: float
    buoyancy_cmd_ml: float
    heading_cmd_rad: float
    crab_angle_rad: float = 0.0

    def __post_init__(self) -> None:
        for name in ("pitch_cmd_rad", "buoyancy_cmd_ml", "heading_cmd_rad", "crab_angle_rad"):
            value = float(getattr(self, name))
            if not math.isfinite(value):
                raise ValueError(f"ActuatorCommand.{name} = {value!r}: must be finite")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "heading_cmd_rad", float(wrap_to_pi(self.heading_cmd_rad)))

    def clipped(self, limits: CommandLimits) -> "ActuatorCommand":
        """The same command with pitch and buoyancy clipped to ``limits``."""
        return ActuatorCommand(
            pitch_cmd_rad=min(limits.pitch_max_rad, max(limits.pitch_min_rad, self.pitch_cmd_rad)),
            buoyancy_cmd_ml=min(limits.buoyancy_max_ml, max(limits.buoyancy_min_ml, self.buoyancy_cmd_ml)),
            heading_cmd_rad=self.heading_cmd_rad,
            crab_angle_rad=self.crab_angle_rad,
        )

    def within(self, limits: CommandLimits) -> bool:
        """Whether pitch and buoyancy lie inside ``limits`` (bounds included)."""
        return (limits.pitch_min_rad <= self.pitch_cmd_rad <= limits.pitch_max_rad
                and limits.buoyancy_min_ml <= self.buoyancy_cmd_ml <= limits.buoyancy_max_ml)
