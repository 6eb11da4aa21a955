"""The paper's Table 4 indicators and the mission statistics (pure numpy; no ROS).

Definitions, phase boundaries, tolerances and the readings rejected are in
docs/metrics.md. In short, with R(h) the counter-clockwise rotation by the track
heading h (track frame [forward, left] -> ENU), L(t) the leader at step t and
off_i the track-frame slot of glider i:

    d_i(t)    = R(h)^T (p_i(t) - p_L(t))                   relative position, track frame
    lat_i(t)  = d_i(t)[1],  lon_i(t) = d_i(t)[0]           lateral / longitudinal distance
    e_i(t)    = || d_i(t) - (off_i - off_L(t)) ||           formation error (0 for the leader)

* reconfiguration phase: from the first step after the last glider's last step in
  a silent zone to the end of the mission (from step 0 if no glider enters one);
* lateral-distance std: over the phase, for each glider while it is a follower,
  the population std of lat_i - (off_i - off_L)[1] (``lateral_distance_std_m``) or
  of lat_i itself (``lateral_distance_std_literal_m``), then the mean over the
  followers weighted by the number of follower samples (the plain mean over the
  four followers when the leader does not change);
* reconfiguration time: mission time of the first step of the phase from which
  every follower's e_i stays within the tolerance until the end;
* maximum relative deflection: max of e_i over the followers and the mission;
* average energy: mean over the gliders of E_i(end) - E_i(start), kJ.

Each sample k stands for the control step [t_k, t_k + dt): the mode and leader
recorded at k are those in force over that step (time per mode sums to T dt).
"""

from __future__ import annotations

import math
import types
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from glider_dmpc.modes import Mode

__all__ = [
    "COMMS_REASONS",
    "DEFAULT_TOLERANCE_FRACTION",
    "DEFLECTION_READINGS",
    "DeflectionPeak",
    "Indicators",
    "LinkEvents",
    "MissionSeries",
    "PAPER_TABLE4",
    "PaperIndicators",
    "ReconfigurationPhase",
    "ReconfigurationTime",
    "TimePerMode",
    "average_energy_kj",
    "default_tolerance_m",
    "drops_per_link",
    "energy_used_kj",
    "follower_mask",
    "formation_error_m",
    "indicators",
    "lateral_deviation_m",
    "lateral_distance_m",
    "lateral_distance_std_literal_m",
    "lateral_distance_std_m",
    "lateral_distance_std_per_glider_m",
    "leader_switch_count",
    "longitudinal_distance_m",
    "max_relative_deflection_m",
    "relative_deflection_peak",
    "mode_switch_count",
    "reconfiguration",
    "reconfiguration_phase",
    "reconfiguration_time_h",
    "relative_track_frame_m",
    "time_per_mode_s",
]

#: Default reconfiguration tolerance as a fraction of the smallest distance between two
#: slots: within half of it, a glider is nearer its own slot than any other slot.
DEFAULT_TOLERANCE_FRACTION = 0.5

#: Readings of the maximum relative deflection accepted by :func:`indicators`.
DEFLECTION_READINGS = ("formation_error", "lateral")

#: Comms event reasons, indexed by the codes of ``glider_msgs/CommsEvent.REASON_*``.
COMMS_REASONS = ("delivered", "silent_zone", "range", "random_loss", "node_down")

_UNIFORM_DT_RTOL = 1e-6
_ENERGY_ATOL_J = 1e-9


# --------------------------------------------------------------------------- input


def _array(name: str, value: Any, expected: str, shape: tuple[int, ...] | None, ndim: int,
           dtype: Any = float) -> np.ndarray:
    try:
        arr = np.array(value, dtype=dtype, copy=True)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"MissionSeries.{name}: expected an array of shape {expected}, got {value!r:.80}") from exc
    if arr.ndim != ndim or (shape is not None and arr.shape != shape):
        want = expected if shape is None else f"{expected} = {shape}"
        raise ValueError(f"MissionSeries.{name}: expected shape {want}, got {arr.shape}")
    if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"MissionSeries.{name}: non-finite value at index {tuple(int(i) for i in bad)}")
    arr.setflags(write=False)
    return arr


def _integer_array(name: str, value: Any, expected: str, shape: tuple[int, ...]) -> np.ndarray:
    raw = np.asarray(value)
    if raw.shape != shape:
        raise ValueError(f"MissionSeries.{name}: expected shape {expected} = {shape}, got {raw.shape}")
    if raw.dtype.kind not in "iu":
        if raw.dtype.kind == "f" and np.all(np.isfinite(raw)) and np.all(raw == np.round(raw)):
            pass
        else:
            raise ValueError(f"MissionSeries.{name}: expected integers, got dtype {raw.dtype}")
    arr = raw.astype(np.int64, copy=True)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class MissionSeries:
    """The time series of one mission run that the indicators are computed from.

    Attributes
    ----------
    t_s : numpy.ndarray
        Shape (T,), T >= 1: simulated time of each step (s), strictly increasing with a
        uniform step ``dt_s`` (relative tolerance 1e-6).
    positions_m : numpy.ndarray
        Shape (T, N, 2): true horizontal positions, ENU [east, north] (m).
    energy_j : numpy.ndarray
        Shape (T, N): energy drawn since the start of the mission (J), non-decreasing in time.
    leader_index : numpy.ndarray
        Shape (T,), integers in [0, N): the formation leader in force over each step.
    mode : numpy.ndarray
        Shape (T, N): controller mode codes (``glider_dmpc.modes.Mode``: 0 DORMANT,
        1 ACTIVE, 2 FALLBACK, 3 TRANSITION).
    in_silent_zone : numpy.ndarray
        Shape (T, N), bool: glider inside a silent zone at the step.
    slot_offsets_m : numpy.ndarray
        Shape (N, 2): [forward, left] track-frame slot of each glider (m). Only the
        differences off_i - off_L are used, so either ``FormationConfig.slot_offsets_m``
        ordered by glider or ``FormationConfig.offsets_m`` may be passed.
    track_heading_rad : float
        Heading of the mission track (rad, ENU, counter-clockwise from east).
    dt_s : float
        Control step (s), > 0.

    Raises
    ------
    ValueError
        On a wrong shape, a non-finite value, non-increasing or non-uniform time,
        decreasing energy, a leader index or a mode code out of range; the message
        names the field and the shape expected.

    Notes
    -----
    The arrays are copied and made read-only. Instances compare by identity.
    """

    t_s: np.ndarray
    positions_m: np.ndarray
    energy_j: np.ndarray
    leader_index: np.ndarray
    mode: np.ndarray
    in_silent_zone: np.ndarray
    slot_offsets_m: np.ndarray
    track_heading_rad: float
    dt_s: float

    def __post_init__(self) -> None:
        setter = object.__setattr__
        t_s = _array("t_s", self.t_s, "(T,)", None, 1)
        if t_s.shape[0] < 1:
            raise ValueError("MissionSeries.t_s: expected shape (T,) with T >= 1, got (0,)")
        setter(self, "t_s", t_s)
        steps = t_s.shape[0]
        positions = _array("positions_m", self.positions_m, "(T, N, 2)", None, 3)
        if positions.shape[0] != steps or positions.shape[2] != 2 or positions.shape[1] < 1:
            raise ValueError(f"MissionSeries.positions_m: expected shape (T, N, 2) = ({steps}, N >= 1, 2),"
                             f" got {positions.shape}")
        setter(self, "positions_m", positions)
        n = positions.shape[1]
        for name in ("dt_s", "track_heading_rad"):
            value = getattr(self, name)
            try:
                value = float(value)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"MissionSeries.{name}: expected a float, got {value!r}") from exc
            if not math.isfinite(value):
                raise ValueError(f"MissionSeries.{name}: must be finite, got {value}")
            setter(self, name, value)
        if self.dt_s <= 0.0:
            raise ValueError(f"MissionSeries.dt_s: must be > 0, got {self.dt_s}")
        if steps > 1:
            steps_dt = np.diff(t_s)
            if np.any(steps_dt <= 0.0):
                k = int(np.argmax(steps_dt <= 0.0))
                raise ValueError(f"MissionSeries.t_s: must be strictly increasing (t_s[{k + 1}] <= t_s[{k}])")
            if np.any(np.abs(steps_dt - self.dt_s) > _UNIFORM_DT_RTOL * self.dt_s):
                k = int(np.argmax(np.abs(steps_dt - self.dt_s) > _UNIFORM_DT_RTOL * self.dt_s))
                raise ValueError(f"MissionSeries.t_s: steps must be uniform, equal to dt_s = {self.dt_s};"
                                 f" t_s[{k + 1}] - t_s[{k}] = {steps_dt[k]}")
        energy = _array("energy_j", self.energy_j, "(T, N)", (steps, n), 2)
        if steps > 1 and np.any(np.diff(energy, axis=0) < -_ENERGY_ATOL_J):
            k, i = (int(v) for v in np.argwhere(np.diff(energy, axis=0) < -_ENERGY_ATOL_J)[0])
            raise ValueError(f"MissionSeries.energy_j: must be non-decreasing in time"
                             f" (glider {i} decreases at step {k + 1})")
        setter(self, "energy_j", energy)
        leader = _integer_array("leader_index", self.leader_index, "(T,)", (steps,))
        if np.any((leader < 0) | (leader >= n)):
            k = int(np.argmax((leader < 0) | (leader >= n)))
            raise ValueError(f"MissionSeries.leader_index: values must lie in [0, N - 1 = {n - 1}],"
                             f" got {int(leader[k])} at step {k}")
        setter(self, "leader_index", leader)
        mode = _integer_array("mode", self.mode, "(T, N)", (steps, n))
        codes = np.array([m.value for m in Mode])
        if not np.all(np.isin(mode, codes)):
            k, i = (int(v) for v in np.argwhere(~np.isin(mode, codes))[0])
            raise ValueError(f"MissionSeries.mode: values must be Mode codes {codes.tolist()},"
                             f" got {int(mode[k, i])} at step {k}, glider {i}")
        setter(self, "mode", mode)
        zone_raw = np.asarray(self.in_silent_zone)
        if zone_raw.shape != (steps, n):
            raise ValueError(f"MissionSeries.in_silent_zone: expected shape (T, N) = {(steps, n)},"
                             f" got {zone_raw.shape}")
        if zone_raw.dtype != np.bool_:
            if zone_raw.dtype.kind not in "iuf" or not np.all(np.isin(zone_raw, (0, 1))):
                raise ValueError(f"MissionSeries.in_silent_zone: expected booleans, got dtype {zone_raw.dtype}")
        zone = zone_raw.astype(bool, copy=True)
        zone.setflags(write=False)
        setter(self, "in_silent_zone", zone)
        setter(self, "slot_offsets_m", _array("slot_offsets_m", self.slot_offsets_m, "(N, 2)", (n, 2), 2))

    @property
    def step_count(self) -> int:
        """T, the number of samples."""
        return int(self.t_s.shape[0])

    @property
    def glider_count(self) -> int:
        """N, the number of gliders."""
        return int(self.positions_m.shape[1])


# --------------------------------------------------------------------------- geometry


def _rotation(heading_rad: float) -> np.ndarray:
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    return np.array([[c, -s], [s, c]])


def follower_mask(series: MissionSeries) -> np.ndarray:
    """Which gliders are followers at each step.

    Returns
    -------
    numpy.ndarray
        Shape (T, N), bool: True for every glider other than ``leader_index[t]``.
    """
    mask = np.ones((series.step_count, series.glider_count), dtype=bool)
    mask[np.arange(series.step_count), series.leader_index] = False
    return mask


def relative_track_frame_m(series: MissionSeries) -> np.ndarray:
    """Position of each glider relative to the leader, in the track frame.

    Returns
    -------
    numpy.ndarray
        Shape (T, N, 2): R(track)^T (p_i(t) - p_L(t)) as [forward, left] (m); zero
        for the leader.
    """
    steps = np.arange(series.step_count)
    leader_pos = series.positions_m[steps, series.leader_index]  # (T, 2)
    rel_enu = series.positions_m - leader_pos[:, None, :]
    # Row-vector form of R^T v: v @ R.
    return rel_enu @ _rotation(series.track_heading_rad)


def _desired_relative_m(series: MissionSeries) -> np.ndarray:
    """(T, N, 2): off_i - off_L(t), track frame (m); zero for the leader."""
    return series.slot_offsets_m[None, :, :] - series.slot_offsets_m[series.leader_index][:, None, :]


def lateral_distance_m(series: MissionSeries) -> np.ndarray:
    """Lateral (cross-track, positive left) distance of each glider from the leader.

    Returns
    -------
    numpy.ndarray
        Shape (T, N) (m); 0 for the leader.
    """
    return relative_track_frame_m(series)[..., 1]


def longitudinal_distance_m(series: MissionSeries) -> np.ndarray:
    """Longitudinal (along-track, positive forward) distance of each glider from the leader.

    Returns
    -------
    numpy.ndarray
        Shape (T, N) (m); 0 for the leader.
    """
    return relative_track_frame_m(series)[..., 0]


def lateral_deviation_m(series: MissionSeries) -> np.ndarray:
    """Lateral distance minus its desired value for the current leader.

    Returns
    -------
    numpy.ndarray
        Shape (T, N): lat_i(t) - (off_i - off_L(t))[1] (m); 0 for the leader.
    """
    return lateral_distance_m(series) - _desired_relative_m(series)[..., 1]


def formation_error_m(series: MissionSeries) -> np.ndarray:
    """Distance of each glider from its slot relative to the current leader.

    e_i(t) = ||(p_i - p_L) - R(track) (off_i - off_L)||.

    Returns
    -------
    numpy.ndarray
        Shape (T, N) (m), >= 0; 0 for the leader.
    """
    return np.linalg.norm(relative_track_frame_m(series) - _desired_relative_m(series), axis=-1)


# --------------------------------------------------------------------------- phase and time


@dataclass(frozen=True)
class ReconfigurationPhase:
    """The reconfiguration phase, steps ``start_index`` .. ``stop_index - 1``.

    Attributes
    ----------
    start_index : int
        First step of the phase, in [0, T]; T (empty phase) when a glider is still in a
        silent zone at the last step.
    stop_index : int
        T (the phase runs to the end of the mission).
    zone_entered : bool
        Whether any glider was ever inside a silent zone; False -> the phase starts at step 0.
    start_time_h : float | None
        Mission time of the first step, (t_s[start] - t_s[0]) / 3600 (h); None if empty.
    """

    start_index: int
    stop_index: int
    zone_entered: bool
    start_time_h: float | None

    @property
    def empty(self) -> bool:
        """True when the phase has no step."""
        return self.start_index >= self.stop_index

    def as_slice(self) -> slice:
        """The phase as a slice of the time axis."""
        return slice(self.start_index, self.stop_index)


def reconfiguration_phase(series: MissionSeries) -> ReconfigurationPhase:
    """From the first step at which the last glider has left the silent zone to the end.

    For each glider that is ever inside a silent zone, its exit step is the step after
    its LAST in-zone step (so several zones, or a glider flickering across a boundary,
    give the exit after the last one). The phase starts at the latest exit step over
    those gliders; gliders that never enter a zone do not constrain it. If no glider
    ever enters a zone, the phase starts at step 0.

    Returns
    -------
    ReconfigurationPhase
    """
    steps = series.step_count
    zone = series.in_silent_zone
    entered = zone.any(axis=0)
    if not entered.any():
        return ReconfigurationPhase(0, steps, False, 0.0)
    last_in = steps - 1 - np.argmax(zone[::-1], axis=0)  # (N,), valid where entered
    start = int(np.max(last_in[entered])) + 1
    start_time = None if start >= steps else float(series.t_s[start] - series.t_s[0]) / 3600.0
    return ReconfigurationPhase(start, steps, True, start_time)


@dataclass(frozen=True)
class ReconfigurationTime:
    """Result of the reconfiguration-time search.

    Attributes
    ----------
    time_h : float | None
        Mission time (h since t_s[0]) of the first step of the phase from which every
        follower's formation error stays within the tolerance to the end; None if never.
    reached : bool
        Whether the formation was reconfigured.
    index : int | None
        That step's index; None if never.
    tolerance_m : float
        The tolerance used (m).
    phase : ReconfigurationPhase
        The phase searched.
    """

    time_h: float | None
    reached: bool
    index: int | None
    tolerance_m: float
    phase: ReconfigurationPhase


def default_tolerance_m(series: MissionSeries) -> float:
    """Default reconfiguration tolerance: half the smallest distance between two slots (m).

    Within it, a glider is nearer its own slot than any other slot (triangle
    inequality), so "in formation" cannot be confused with "in the wrong slot".
    For the default V (400 m ranks, 400 m lateral) it is 200 sqrt(2) = 282.8 m.
    A single glider has no pair: the tolerance is then +inf (nothing to check).

    Returns
    -------
    float
    """
    offsets = series.slot_offsets_m
    if offsets.shape[0] < 2:
        return math.inf
    diff = offsets[:, None, :] - offsets[None, :, :]
    dist = np.linalg.norm(diff, axis=-1)
    dist = dist[~np.eye(offsets.shape[0], dtype=bool)]
    d_min = float(np.min(dist))
    if d_min <= 0.0:
        raise ValueError("MissionSeries.slot_offsets_m: two gliders share a slot; pass tolerance_m explicitly")
    return DEFAULT_TOLERANCE_FRACTION * d_min


def reconfiguration(series: MissionSeries, tolerance_m: float | None = None) -> ReconfigurationTime:
    """First step of the phase from which every follower stays within the tolerance.

    Parameters
    ----------
    series : MissionSeries
    tolerance_m : float | None
        Largest admissible formation error (m), > 0; None -> :func:`default_tolerance_m`.

    Returns
    -------
    ReconfigurationTime
    """
    tol = default_tolerance_m(series) if tolerance_m is None else float(tolerance_m)
    if not tol > 0.0 or math.isnan(tol):
        raise ValueError(f"tolerance_m: must be > 0, got {tolerance_m}")
    phase = reconfiguration_phase(series)
    if phase.empty:
        return ReconfigurationTime(None, False, None, tol, phase)
    error = formation_error_m(series)
    bad = np.any((error > tol) & follower_mask(series), axis=1)  # (T,)
    bad_steps = np.flatnonzero(bad)
    first_good_tail = 0 if bad_steps.size == 0 else int(bad_steps[-1]) + 1
    index = max(phase.start_index, first_good_tail)
    if index >= series.step_count:
        return ReconfigurationTime(None, False, None, tol, phase)
    time_h = float(series.t_s[index] - series.t_s[0]) / 3600.0
    return ReconfigurationTime(time_h, True, index, tol, phase)


def reconfiguration_time_h(series: MissionSeries, tolerance_m: float | None = None) -> float | None:
    """Reconfiguration time (h since t_s[0]), None when never reached.

    See :func:`reconfiguration` (which also returns the flag, the step and the
    tolerance used).

    Parameters
    ----------
    series : MissionSeries
    tolerance_m : float | None
        Largest admissible formation error (m); None -> :func:`default_tolerance_m`.

    Returns
    -------
    float | None
    """
    return reconfiguration(series, tolerance_m).time_h


# --------------------------------------------------------------------------- lateral spread


def _per_glider_std(values: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Population std over the masked samples of each column; (std (N,), count (N,)), NaN if no sample."""
    count = mask.sum(axis=0)
    std = np.full(values.shape[1], np.nan)
    for i in range(values.shape[1]):
        if count[i] > 0:
            std[i] = float(np.std(values[mask[:, i], i], ddof=0))
    return std, count


def _weighted_mean_std(values: np.ndarray, series: MissionSeries) -> tuple[float | None, np.ndarray]:
    phase = reconfiguration_phase(series)
    if phase.empty:
        return None, np.full(series.glider_count, np.nan)
    sl = phase.as_slice()
    std, count = _per_glider_std(values[sl], follower_mask(series)[sl])
    if count.sum() == 0:
        return None, std
    used = count > 0
    return float(np.sum(std[used] * count[used]) / np.sum(count[used])), std


def lateral_distance_std_per_glider_m(series: MissionSeries, literal: bool = False) -> np.ndarray:
    """Per-glider temporal std of the lateral distance over its follower steps of the phase.

    Parameters
    ----------
    series : MissionSeries
    literal : bool
        False: std of the lateral deviation lat_i - (off_i - off_L)[1]; True: of lat_i.

    Returns
    -------
    numpy.ndarray
        Shape (N,) (m); NaN for a glider that is never a follower in the phase.
    """
    values = lateral_distance_m(series) if literal else lateral_deviation_m(series)
    return _weighted_mean_std(values, series)[1]


def lateral_distance_std_m(series: MissionSeries) -> float | None:
    """Standard deviation of the lateral inter-glider distance (the chosen reading), m.

    Over the reconfiguration phase, for each glider, the population (ddof = 0) std of
    its lateral deviation lat_i(t) - (off_i - off_L(t))[1] over the steps at which it
    is a follower; then the mean of these stds over the gliders, weighted by their
    number of follower steps. While the leader does not change this is exactly the
    paper's: the desired lateral distance is then a constant, and every follower has
    the same number of samples (plain mean over the four followers).

    Returns
    -------
    float | None
        None when the phase is empty or has no follower sample.
    """
    return _weighted_mean_std(lateral_deviation_m(series), series)[0]


def lateral_distance_std_literal_m(series: MissionSeries) -> float | None:
    """As :func:`lateral_distance_std_m` but of the raw lateral distance lat_i(t) (m).

    Across a leader switch the raw distance jumps by the change of its desired value,
    which this reading counts as spread.

    Returns
    -------
    float | None
    """
    return _weighted_mean_std(lateral_distance_m(series), series)[0]


# --------------------------------------------------------------------------- deflection, energy


@dataclass(frozen=True)
class DeflectionPeak:
    """Where the maximum relative deflection occurs.

    Attributes
    ----------
    value_m : float
        The deflection (m); 0.0 when there is no follower (a single glider).
    step_index, glider_index : int | None
        Step and glider of the maximum (the first in time on a tie); None without follower.
    time_h : float | None
        Mission time of that step (h since t_s[0]).
    reading : str
        One of ``DEFLECTION_READINGS``.
    """

    value_m: float
    step_index: int | None
    glider_index: int | None
    time_h: float | None
    reading: str


def relative_deflection_peak(series: MissionSeries, reading: str = "formation_error") -> DeflectionPeak:
    """The maximum relative deflection over the whole mission and where it occurs.

    Parameters
    ----------
    series : MissionSeries
    reading : str
        'formation_error' (default): the largest formation error e_i(t) of any
        follower; 'lateral': the largest |lateral deviation| of any follower,
        |lat_i(t) - (off_i - off_L(t))[1]|. Followers are taken at each step.

    Returns
    -------
    DeflectionPeak
    """
    if reading == "formation_error":
        values = formation_error_m(series)
    elif reading == "lateral":
        values = np.abs(lateral_deviation_m(series))
    else:
        raise ValueError(f"reading: expected one of {DEFLECTION_READINGS}, got {reading!r}")
    value, k, i = _masked_max(values, follower_mask(series))
    time_h = None if k is None else float(series.t_s[k] - series.t_s[0]) / 3600.0
    return DeflectionPeak(value, k, i, time_h, reading)


def max_relative_deflection_m(series: MissionSeries, reading: str = "formation_error") -> float:
    """Maximum relative deflection (m): :func:`relative_deflection_peak`'s value.

    Parameters
    ----------
    series : MissionSeries
    reading : str
        'formation_error' (default) or 'lateral'.

    Returns
    -------
    float
        0.0 for a single glider.
    """
    return relative_deflection_peak(series, reading).value_m


def _max_longitudinal_deviation_m(series: MissionSeries) -> float:
    dev = np.abs(longitudinal_distance_m(series) - _desired_relative_m(series)[..., 0])
    return _masked_max(dev, follower_mask(series))[0]


def _masked_max(values: np.ndarray, mask: np.ndarray) -> tuple[float, int | None, int | None]:
    if not mask.any():
        return 0.0, None, None
    masked = np.where(mask, values, -np.inf)
    k, i = np.unravel_index(int(np.argmax(masked)), masked.shape)
    return float(masked[k, i]), int(k), int(i)


def energy_used_kj(series: MissionSeries) -> np.ndarray:
    """Energy each glider drew over the mission, E_i(t_end) - E_i(t_0) (kJ).

    Returns
    -------
    numpy.ndarray
        Shape (N,), >= 0.
    """
    return (series.energy_j[-1] - series.energy_j[0]) / 1000.0


def average_energy_kj(series: MissionSeries) -> float:
    """Average energy per vehicle over the mission: mean of :func:`energy_used_kj` (kJ)."""
    return float(np.mean(energy_used_kj(series)))


# --------------------------------------------------------------------------- switches and modes


def leader_switch_count(series: MissionSeries) -> int:
    """Number of steps k >= 1 at which ``leader_index[k] != leader_index[k - 1]``."""
    return int(np.count_nonzero(np.diff(series.leader_index) != 0))


def _mode_in_force(mode: np.ndarray) -> np.ndarray:
    """TRANSITION steps replaced by the mode being entered (the next non-TRANSITION code).

    A blend still running at the last step is given a code of its own (-1), so that it
    counts as a switch to a mode not yet known.
    """
    out = mode.copy()
    transition = int(Mode.TRANSITION)
    nxt = np.full(mode.shape[1], -1)
    for k in range(mode.shape[0] - 1, -1, -1):
        is_t = mode[k] == transition
        out[k] = np.where(is_t, nxt, mode[k])
        nxt = np.where(is_t, nxt, mode[k])
    return out


def mode_switch_count(series: MissionSeries) -> np.ndarray:
    """Number of mode changes of each glider (changes of the mode in force).

    TRANSITION is not a mode in force (``glider_dmpc.modes``): it is reported while
    the blend moves towards the mode being entered. Each TRANSITION step is therefore
    read as the mode it leads to, and the count is that of changes of the resulting
    sequence: DORMANT, TRANSITION x3, ACTIVE is one switch; DORMANT, ACTIVE (blending
    disabled) is one switch. A blend still running at the last step counts as one.

    Returns
    -------
    numpy.ndarray
        Shape (N,), int.
    """
    in_force = _mode_in_force(series.mode)
    return np.count_nonzero(np.diff(in_force, axis=0) != 0, axis=0).astype(np.int64)


@dataclass(frozen=True, eq=False)
class TimePerMode:
    """Time each glider spent in each reported mode (s); each sample counts dt_s.

    Attributes
    ----------
    dormant_s, active_s, fallback_s, transition_s : numpy.ndarray
        Shape (N,) (s). Per glider they sum to T dt_s.
    """

    dormant_s: np.ndarray
    active_s: np.ndarray
    fallback_s: np.ndarray
    transition_s: np.ndarray

    def for_mode(self, mode: Mode) -> np.ndarray:
        """The (N,) array of one mode."""
        return getattr(self, f"{Mode(mode).name.lower()}_s")

    def to_json_dict(self) -> dict[str, list[float]]:
        """{'dormant_s': [...], 'active_s': [...], ...}."""
        return {f"{m.name.lower()}_s": [float(v) for v in self.for_mode(m)] for m in Mode}


def time_per_mode_s(series: MissionSeries) -> TimePerMode:
    """Time per reported mode code (TRANSITION counted as its own), each sample = dt_s.

    Returns
    -------
    TimePerMode
    """
    values = {}
    for m in Mode:
        arr = np.count_nonzero(series.mode == int(m), axis=0) * series.dt_s
        arr = arr.astype(float)
        arr.setflags(write=False)
        values[f"{m.name.lower()}_s"] = arr
    return TimePerMode(**values)


# --------------------------------------------------------------------------- comms


@dataclass(frozen=True, eq=False)
class LinkEvents:
    """Comms events as parallel arrays (one entry per relayed message).

    Attributes
    ----------
    source_index : numpy.ndarray
        Shape (M,), int: 0-based sending glider (ROS id - 1). Events from non-glider
        senders (the leader-election node, ROS id 0) must be filtered out by the caller.
    destination_index : numpy.ndarray
        Shape (M,), int: 0-based receiving glider.
    reason : numpy.ndarray
        Shape (M,), int: ``glider_msgs/CommsEvent.REASON_*`` code, in [0, len(COMMS_REASONS)).
    delivered : numpy.ndarray
        Shape (M,), bool: must equal ``reason == 0``.
    """

    source_index: np.ndarray
    destination_index: np.ndarray
    reason: np.ndarray
    delivered: np.ndarray

    def __post_init__(self) -> None:
        arrays = {}
        for name in ("source_index", "destination_index", "reason", "delivered"):
            arr = np.asarray(getattr(self, name))
            if arr.ndim != 1:
                raise ValueError(f"LinkEvents.{name}: expected shape (M,), got {arr.shape}")
            arrays[name] = arr
        m = arrays["source_index"].shape[0]
        for name, arr in arrays.items():
            if arr.shape != (m,):
                raise ValueError(f"LinkEvents.{name}: expected shape (M,) = ({m},), got {arr.shape}")
        for name in ("source_index", "destination_index", "reason"):
            arr = arrays[name]
            if m and arr.dtype.kind not in "iu":
                raise ValueError(f"LinkEvents.{name}: expected integers, got dtype {arr.dtype}")
            arr = arr.astype(np.int64)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        delivered = arrays["delivered"]
        if m and delivered.dtype != np.bool_:
            raise ValueError(f"LinkEvents.delivered: expected booleans, got dtype {delivered.dtype}")
        delivered = delivered.astype(bool)
        delivered.setflags(write=False)
        object.__setattr__(self, "delivered", delivered)
        if np.any((self.reason < 0) | (self.reason >= len(COMMS_REASONS))):
            raise ValueError(f"LinkEvents.reason: codes must lie in [0, {len(COMMS_REASONS) - 1}]")
        if np.any(self.delivered != (self.reason == 0)):
            k = int(np.argmax(self.delivered != (self.reason == 0)))
            raise ValueError(f"LinkEvents.delivered: event {k} has delivered={bool(self.delivered[k])}"
                             f" but reason={int(self.reason[k])} (delivered iff reason == 0)")


def drops_per_link(events: LinkEvents, n_gliders: int) -> np.ndarray:
    """Count the comms events of each directed link by reason.

    Parameters
    ----------
    events : LinkEvents
    n_gliders : int
        N, >= 1.

    Returns
    -------
    numpy.ndarray
        Shape (N, N, len(COMMS_REASONS)), int: [source, destination, reason] counts.
        Index 0 ('delivered') counts the deliveries, indices 1.. the drops by reason,
        so ``counts[..., 1:].sum(-1)`` is the number of drops per link.

    Raises
    ------
    ValueError
        If a source or destination index is outside [0, N).
    """
    n = int(n_gliders)
    if n < 1:
        raise ValueError(f"n_gliders: must be >= 1, got {n_gliders}")
    for name in ("source_index", "destination_index"):
        arr = getattr(events, name)
        if np.any((arr < 0) | (arr >= n)):
            raise ValueError(f"LinkEvents.{name}: indices must lie in [0, {n - 1}]")
    counts = np.zeros((n, n, len(COMMS_REASONS)), dtype=np.int64)
    np.add.at(counts, (events.source_index, events.destination_index, events.reason), 1)
    return counts


# --------------------------------------------------------------------------- indicators


def _json_float(value: float | None) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


@dataclass(frozen=True, eq=False)
class Indicators:
    """The Table 4 indicators of one run, and the mission statistics behind them.

    Attributes
    ----------
    reconfiguration_time_h : float | None
        See :func:`reconfiguration`; None if never reconfigured.
    max_relative_deflection_m : float
        Reading ``deflection_reading`` (default: max formation error of a follower).
    lateral_distance_std_m : float | None
        :func:`lateral_distance_std_m`; None if the phase is empty.
    average_energy_kj : float
        :func:`average_energy_kj`.
    reconfigured : bool
    reconfiguration_tolerance_m : float
    reconfiguration_index : int | None
    phase_start_index : int
    phase_start_h : float | None
    zone_entered : bool
    lateral_distance_std_literal_m : float | None
    lateral_distance_std_per_glider_m : tuple[float | None, ...]
        Chosen reading per glider; None for a glider never a follower in the phase.
    deflection_reading : str
    max_relative_deflection_norm_m, max_relative_deflection_lateral_m : float
        Both readings of the deflection.
    max_relative_deflection_step, max_relative_deflection_glider : int | None
        Where the headline deflection occurred.
    max_longitudinal_deviation_m : float
        Largest |along-track deviation from the slot| of a follower (m).
    energy_used_kj : tuple[float, ...]
    leader_switch_count : int
    mode_switch_count : tuple[int, ...]
    time_per_mode : TimePerMode
    mission_duration_h : float
        (t_s[-1] - t_s[0]) / 3600.
    """

    reconfiguration_time_h: float | None
    max_relative_deflection_m: float
    lateral_distance_std_m: float | None
    average_energy_kj: float
    reconfigured: bool
    reconfiguration_tolerance_m: float
    reconfiguration_index: int | None
    phase_start_index: int
    phase_start_h: float | None
    zone_entered: bool
    lateral_distance_std_literal_m: float | None
    lateral_distance_std_per_glider_m: tuple[float | None, ...]
    deflection_reading: str
    max_relative_deflection_norm_m: float
    max_relative_deflection_lateral_m: float
    max_relative_deflection_step: int | None
    max_relative_deflection_glider: int | None
    max_longitudinal_deviation_m: float
    energy_used_kj: tuple[float, ...]
    leader_switch_count: int
    mode_switch_count: tuple[int, ...]
    time_per_mode: TimePerMode = field(repr=False)
    mission_duration_h: float

    TABLE4_KEYS = ("reconfiguration_time_h", "max_relative_deflection_m", "lateral_distance_std_m",
                   "average_energy_kj")

    def to_json_dict(self) -> dict[str, Any]:
        """JSON-ready mapping: the four Table 4 keys first, then the extras.

        Undefined values are None (JSON null), never NaN.
        """
        out: dict[str, Any] = {key: _json_float(getattr(self, key)) for key in self.TABLE4_KEYS}
        out.update({
            "reconfigured": bool(self.reconfigured),
            "reconfiguration_tolerance_m": _json_float(self.reconfiguration_tolerance_m),
            "reconfiguration_index": self.reconfiguration_index,
            "phase_start_index": int(self.phase_start_index),
            "phase_start_h": _json_float(self.phase_start_h),
            "zone_entered": bool(self.zone_entered),
            "lateral_distance_std_literal_m": _json_float(self.lateral_distance_std_literal_m),
            "lateral_distance_std_per_glider_m": [_json_float(v) for v in self.lateral_distance_std_per_glider_m],
            "deflection_reading": self.deflection_reading,
            "max_relative_deflection_norm_m": _json_float(self.max_relative_deflection_norm_m),
            "max_relative_deflection_lateral_m": _json_float(self.max_relative_deflection_lateral_m),
            "max_relative_deflection_step": self.max_relative_deflection_step,
            "max_relative_deflection_glider": self.max_relative_deflection_glider,
            "max_longitudinal_deviation_m": _json_float(self.max_longitudinal_deviation_m),
            "energy_used_kj": [_json_float(v) for v in self.energy_used_kj],
            "leader_switch_count": int(self.leader_switch_count),
            "mode_switch_count": [int(v) for v in self.mode_switch_count],
            "time_per_mode": self.time_per_mode.to_json_dict(),
            "mission_duration_h": _json_float(self.mission_duration_h),
        })
        return out


def indicators(series: MissionSeries, tolerance_m: float | None = None,
               deflection_reading: str = "formation_error") -> Indicators:
    """All indicators of one run.

    Parameters
    ----------
    series : MissionSeries
    tolerance_m : float | None
        Reconfiguration tolerance (m); None -> :func:`default_tolerance_m`.
    deflection_reading : str
        One of ``DEFLECTION_READINGS``: 'formation_error' (default, the norm of the
        slot error) or 'lateral' (|lateral deviation| only).

    Returns
    -------
    Indicators
    """
    if deflection_reading not in DEFLECTION_READINGS:
        raise ValueError(f"deflection_reading: expected one of {DEFLECTION_READINGS}, got {deflection_reading!r}")
    rec = reconfiguration(series, tolerance_m)
    norm = relative_deflection_peak(series, "formation_error")
    lateral = relative_deflection_peak(series, "lateral")
    headline = norm if deflection_reading == "formation_error" else lateral
    std, per_glider = _weighted_mean_std(lateral_deviation_m(series), series)
    return Indicators(
        reconfiguration_time_h=rec.time_h,
        max_relative_deflection_m=headline.value_m,
        lateral_distance_std_m=std,
        average_energy_kj=average_energy_kj(series),
        reconfigured=rec.reached,
        reconfiguration_tolerance_m=rec.tolerance_m,
        reconfiguration_index=rec.index,
        phase_start_index=rec.phase.start_index,
        phase_start_h=rec.phase.start_time_h,
        zone_entered=rec.phase.zone_entered,
        lateral_distance_std_literal_m=lateral_distance_std_literal_m(series),
        lateral_distance_std_per_glider_m=tuple(None if math.isnan(v) else float(v) for v in per_glider),
        deflection_reading=deflection_reading,
        max_relative_deflection_norm_m=norm.value_m,
        max_relative_deflection_lateral_m=lateral.value_m,
        max_relative_deflection_step=headline.step_index,
        max_relative_deflection_glider=headline.glider_index,
        max_longitudinal_deviation_m=_max_longitudinal_deviation_m(series),
        energy_used_kj=tuple(float(v) for v in energy_used_kj(series)),
        leader_switch_count=leader_switch_count(series),
        mode_switch_count=tuple(int(v) for v in mode_switch_count(series)),
        time_per_mode=time_per_mode_s(series),
        mission_duration_h=float(series.t_s[-1] - series.t_s[0]) / 3600.0,
    )


# --------------------------------------------------------------------------- the paper


@dataclass(frozen=True)
class PaperIndicators:
    """One column of the paper's Table 4 (Lu et al., 2026)."""

    reconfiguration_time_h: float
    max_relative_deflection_m: float
    lateral_distance_std_m: float
    average_energy_kj: float

    def to_json_dict(self) -> dict[str, float]:
        """The four Table 4 keys, as in :meth:`Indicators.to_json_dict`."""
        return {key: float(getattr(self, key)) for key in Indicators.TABLE4_KEYS}


#: Table 4 ("Comparison of key indicators") per controller. The text gives the DMPC
#: lateral std as 291.23 m; the table rounds it to 291.
PAPER_TABLE4: Mapping[str, PaperIndicators] = types.MappingProxyType({
    "enhanced_dmpc": PaperIndicators(13.3, 1934.0, 291.0, 121.8),
    "conventional_mpc": PaperIndicators(14.8, 2230.0, 352.0, 122.9),
    "adrc": PaperIndicators(15.4, 2754.0, 502.0, 122.4),
})
