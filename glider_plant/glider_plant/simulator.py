"""The shared simulator's core: the true fleet, command arbitration per step, and its trajectory log.

``FleetSimulator`` owns the truth (plant and state) and simulated time. Per step k it
hands out the navigation fixes, takes at most one command per glider tagged with step
k and the sender's incarnation (stale, duplicate, foreign-incarnation or non-finite
ones are rejected and counted), substitutes the dormant command for a glider whose
command did not come, and advances. The simulator node wraps it; the lockstep's
waiting and deadlines are the node's.
"""

from __future__ import annotations

import enum
import math
import os
import pathlib
import tempfile
from dataclasses import dataclass

import numpy as np

from glider_plant.dynamics import FleetState, PlantCommand
from glider_plant.navigation import NavigationFixes, navigation_fixes
from glider_plant.scenario_plant import initial_fleet_state, plant_from_scenario


class CommandVerdict(enum.IntEnum):
    """What happened to an offered command."""

    ACCEPTED = 0
    STALE_STEP = 1          # tagged with another step than the current one
    DUPLICATE = 2           # a command for this glider and step was already accepted
    OLD_INCARNATION = 3     # from a controller incarnation that has been replaced
    NON_FINITE = 4          # a non-finite value: never integrated
    UNKNOWN_GLIDER = 5


@dataclass(frozen=True)
class OfferedCommand:
    """A command as the simulator receives it (glider_msgs/ControlCommand, reduced).

    Attributes
    ----------
    glider_index : int
    step_index : int
    incarnation : int
    pitch_cmd_rad, buoyancy_cmd_ml, heading_cmd_rad : float
    active : bool
        The controller runs (mode not DORMANT): it draws active power.
    mode : int
        The controller's reported mode (ControlCommand MODE_*), for the log.
    """

    glider_index: int
    step_index: int
    incarnation: int
    pitch_cmd_rad: float
    buoyancy_cmd_ml: float
    heading_cmd_rad: float
    active: bool
    mode: int = 1


class FleetSimulator:
    """The true fleet of a scenario, stepped by commands (see the module docstring)."""

    def __init__(self, scenario, steps: int | None = None) -> None:
        self.scenario = scenario
        self.plant = plant_from_scenario(scenario)
        self.state: FleetState = initial_fleet_state(self.plant, scenario)
        self.n = self.state.n_gliders
        self.dt_s = float(scenario.mission.dt_s)
        self.start_time_s = float(scenario.mission.start_time_s)
        self.steps = scenario.mission.step_count() if steps is None else int(steps)
        if self.steps < 1:
            raise ValueError(f"steps = {steps!r}: must be >= 1")
        self.step_index = 0
        self._capacity_j = self.plant.params.battery_capacity_j
        self._battery0 = float(scenario.glider.initial_battery_fraction)
        self._accepted: list[OfferedCommand | None] = [None] * self.n
        self._incarnation: list[int | None] = [None] * self.n
        self._retired: list[set] = [set() for _ in range(self.n)]  # replaced incarnations, per glider
        self._last_heading = self.state.heading_rad.copy()
        self.rejected = {v: 0 for v in CommandVerdict if v is not CommandVerdict.ACCEPTED}
        self.dormant_substitutions = np.zeros(self.n, dtype=np.int64)
        self.log = TrajectoryLog(self.steps, self.n)
        self.log.record_state(0, self.state)

    @property
    def finished(self) -> bool:
        return self.step_index >= self.steps

    def time_s(self, step_index: int | None = None) -> float:
        """t_k = start + k dt (s), from the index as every node computes it."""
        k = self.step_index if step_index is None else step_index
        return self.start_time_s + k * self.dt_s

    def fixes(self) -> NavigationFixes:
        """Every glider's navigation fix of the current step."""
        return navigation_fixes(self.state, self.step_index, self._capacity_j, self._battery0)

    def battery_fraction(self) -> np.ndarray:
        return self.plant.battery_fraction(self.state, self._battery0)

    def offer(self, command: OfferedCommand) -> CommandVerdict:
        """Take a command for the current step, or say why not (and count it)."""
        i = command.glider_index
        if not 0 <= i < self.n:
            verdict = CommandVerdict.UNKNOWN_GLIDER
        elif command.step_index != self.step_index:
            verdict = CommandVerdict.STALE_STEP
        elif command.incarnation in self._retired[i]:
            verdict = CommandVerdict.OLD_INCARNATION
        elif self._accepted[i] is not None:
            verdict = CommandVerdict.DUPLICATE
        elif not all(math.isfinite(v) for v in (command.pitch_cmd_rad, command.buoyancy_cmd_ml,
                                                command.heading_cmd_rad)):
            verdict = CommandVerdict.NON_FINITE
        else:
            verdict = CommandVerdict.ACCEPTED
        if verdict is CommandVerdict.ACCEPTED:
            if self._incarnation[i] is not None and command.incarnation != self._incarnation[i]:
                self._retired[i].add(self._incarnation[i])
            self._incarnation[i] = command.incarnation
            self._accepted[i] = command
        else:
            self.rejected[verdict] += 1
        return verdict

    def missing(self) -> list[int]:
        """Gliders without an accepted command for the current step."""
        return [i for i in range(self.n) if self._accepted[i] is None]

    def advance(self, deadline_missed: bool = False) -> list[int]:
        """Apply the accepted commands (dormant ones for the missing) over [t_k, t_k+1); returns the missing.

        ``deadline_missed`` marks the step in the log (the wall-clock deadline passed before
        every command and the channel's acknowledgement arrived)."""
        if self.finished:
            raise RuntimeError("FleetSimulator.advance: the mission is over")
        st = self.state
        missing = self.missing()
        pitch = np.empty(self.n)
        trim = np.empty(self.n)
        heading = np.empty(self.n)
        active = np.empty(self.n, dtype=bool)
        for i in range(self.n):
            c = self._accepted[i]
            if c is None:
                # The dormant command: hold attitude, buoyancy and the last course; draw no active power.
                pitch[i], trim[i], heading[i], active[i] = st.pitch_rad[i], st.trim_ml[i], self._last_heading[i], False
                self.dormant_substitutions[i] += 1
            else:
                pitch[i], trim[i], heading[i], active[i] = (c.pitch_cmd_rad, c.buoyancy_cmd_ml, c.heading_cmd_rad,
                                                            c.active)
        result = self.plant.step(st, PlantCommand(pitch_cmd_rad=pitch, trim_cmd_ml=trim, heading_cmd_rad=heading,
                                                  active=active), self.dt_s)
        self.log.record_command(self.step_index, pitch, trim, heading, active, np.array(
            [c is None for c in self._accepted]), result.diagnostics.pitch_clamped, result.diagnostics.trim_clamped)
        self.log.arrays["control/mode"][self.step_index] = [0 if c is None else int(c.mode) for c in self._accepted]
        self.log.arrays["sim/deadline_missed"][self.step_index] = bool(deadline_missed)
        self._last_heading = heading
        self.state = result.state
        self.step_index += 1
        self.log.record_state(self.step_index, self.state)
        self._accepted = [None] * self.n
        return missing


def leader_series(steps: int, initial_leader: int, announcements: list[tuple[int, int, int]]) -> np.ndarray:
    """leader_index (steps,) from announcements (step_index, evaluation_index, leader_index): the
    leader of the newest evaluation made at or before each step, the initial one before any."""
    out = np.full(steps, int(initial_leader), dtype=np.int16)
    for step, _idx, leader in sorted(announcements, key=lambda a: (a[0], a[1])):
        if 0 <= step < steps:
            out[step:] = leader
    return out


def write_progress(path: str | os.PathLike, data: dict) -> None:
    """A small JSON progress file, replaced atomically (read by run_mission.sh for its progress bar)."""
    import json

    target = pathlib.Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.name}.tmp")
    tmp.write_text(json.dumps(data), encoding="utf-8")
    os.replace(tmp, target)


class TrajectoryLog:
    """The true states s_0..s_T and the applied commands, with the same column names as the
    mission engine's run record (``glider_mission.record``), so the two can be compared."""

    STATE_FIELDS = ("x_m", "y_m", "depth_m", "heading_rad", "speed_mps", "pitch_rad", "trim_ml", "engine_ml",
                    "energy_j")

    def __init__(self, steps: int, n: int) -> None:
        self.arrays = {"state/" + f: np.zeros((steps + 1, n)) for f in self.STATE_FIELDS}
        self.arrays["state/t_s"] = np.zeros(steps + 1)
        for f in ("pitch_cmd_rad", "buoyancy_cmd_ml", "heading_cmd_rad"):
            self.arrays["control/" + f] = np.zeros((steps, n))
        for f in ("active", "dormant_substituted", "pitch_clamped", "trim_clamped"):
            self.arrays["control/" + f] = np.zeros((steps, n), dtype=bool)
        self.arrays["control/mode"] = np.zeros((steps, n), dtype=np.int8)
        self.arrays["sim/deadline_missed"] = np.zeros(steps, dtype=bool)
        # The leader from step k on (the newest announcement made at or before k), filled at the end.
        self.arrays["leader/leader_index"] = np.zeros(steps, dtype=np.int16)

    def record_state(self, k: int, st: FleetState) -> None:
        self.arrays["state/t_s"][k] = st.t_s
        for f in self.STATE_FIELDS:
            self.arrays["state/" + f][k] = getattr(st, f)

    def record_command(self, k, pitch, trim, heading, active, substituted, pitch_clamped, trim_clamped) -> None:
        a = self.arrays
        a["control/pitch_cmd_rad"][k], a["control/buoyancy_cmd_ml"][k] = pitch, trim
        a["control/heading_cmd_rad"][k], a["control/active"][k] = heading, active
        a["control/dormant_substituted"][k] = substituted
        a["control/pitch_clamped"][k], a["control/trim_clamped"][k] = pitch_clamped, trim_clamped

    def save(self, path: str | os.PathLike, upto_step: int | None = None) -> pathlib.Path:
        """Write the log (states up to ``upto_step``) to an .npz file atomically."""
        target = pathlib.Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        arrays = self.arrays
        if upto_step is not None:
            arrays = {k: (v[:upto_step + 1] if k.startswith("state/") else v[:upto_step]) for k, v in arrays.items()}
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", dir=target.parent)
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, **arrays)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, target)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
        return target
