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
        # Unrolled (every controller builds several commands per glider and step): the same
        # conversions and checks as a loop over the fields, in the same order, so the first
        # offending field is the one reported.
        d = self.__dict__
        pitch = float(self.pitch_cmd_rad)
        if not math.isfinite(pitch):
            _refuse("pitch_cmd_rad", pitch)
        d["pitch_cmd_rad"] = pitch
        buoyancy = float(self.buoyancy_cmd_ml)
        if not math.isfinite(buoyancy):
            _refuse("buoyancy_cmd_ml", buoyancy)
        d["buoyancy_cmd_ml"] = buoyancy
        heading = float(self.heading_cmd_rad)
        if not math.isfinite(heading):
            _refuse("heading_cmd_rad", heading)
        crab = float(self.crab_angle_rad)
        if not math.isfinite(crab):
            _refuse("crab_angle_rad", crab)
        d["crab_angle_rad"] = crab
        d["heading_cmd_rad"] = float(wrap_to_pi(heading))

    @classmethod
    def _trusted(cls, pitch_cmd_rad: float, buoyancy_cmd_ml: float, heading_cmd_rad: float,
                 crab_angle_rad: float) -> "ActuatorCommand":
        """A command from fields already known finite, the heading already wrapped (no checks).

        Only for values derived inside this module from a validated command and validated
        limits (see :meth:`clipped`); everything else goes through the checking constructor.
        """
        obj = object.__new__(cls)
        d = obj.__dict__
        d["pitch_cmd_rad"] = pitch_cmd_rad
        d["buoyancy_cmd_ml"] = buoyancy_cmd_ml
        d["heading_cmd_rad"] = heading_cmd_rad
        d["crab_angle_rad"] = crab_angle_rad
        return obj

    def clipped(self, limits: CommandLimits) -> "ActuatorCommand":
        """The same command with pitch and buoyancy clipped to ``limits``."""
        pitch = min(limits.pitch_max_rad, max(limits.pitch_min_rad, self.pitch_cmd_rad))
        buoyancy = min(limits.buoyancy_max_ml, max(limits.buoyancy_min_ml, self.buoyancy_cmd_ml))
        if type(limits) is CommandLimits:
            # The mode machine clips every candidate every step. The fields of self are finite
            # (checked when it was built) and so are a CommandLimits' bounds (checked in its
            # __post_init__), so min/max of them are finite; the heading is already in
            # (-pi, pi], where wrap_to_pi is the identity. Re-validating would change nothing.
            return ActuatorCommand._trusted(float(pitch), float(buoyancy), self.heading_cmd_rad, self.crab_angle_rad)
        return ActuatorCommand(pitch_cmd_rad=pitch, buoyancy_cmd_ml=buoyancy, heading_cmd_rad=self.heading_cmd_rad,
                               crab_angle_rad=self.crab_angle_rad)

    def within(self, limits: CommandLimits) -> bool:
        """Whether pitch and buoyancy lie inside ``limits`` (bounds included)."""
        return (limits.pitch_min_rad <= self.pitch_cmd_rad <= limits.pitch_max_rad
                and limits.buoyancy_min_ml <= self.buoyancy_cmd_ml <= limits.buoyancy_max_ml)


def _refuse(name: str, value: float) -> None:
    """Raise the ValueError of a non-finite ActuatorCommand field."""
    raise ValueError(f"ActuatorCommand.{name} = {value!r}: must be finite")
