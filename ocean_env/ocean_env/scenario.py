"""Scenario files: YAML loaded into a validated tree of frozen dataclasses.

``load_scenario(path)`` and ``scenario_from_mapping(mapping)`` build a
:class:`Scenario`; every problem raises :class:`ScenarioError` naming the
field's dotted path (``current.vortices[2].core_radius_m``), the value and
what is allowed. ``docs/ocean_env.md`` lists every field.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import pathlib
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
import yaml

from .current_field import (CURRENT_PRESET_BANDS, CurrentField, LambOseenVortex, TidalCurrent, UniformCurrent,
                            WindDrivenCurrent, preset_current_field)
from .geometry import Domain, GeodeticOrigin
from .gridded_current import Coverage, CoverageError, GriddedCurrent, GriddedField, load_gridded_field
from .schema import MISSING_VALUE, FieldError, FieldInfo, check_fields, field_infos, join_path, spec
from .seawater import StratifiedSeawater
from .silent_zones import SilentZone

#: Maximum operating depth of the paper's glider [m] (Table 2).
MAX_OPERATING_DEPTH_M = 1200.0
_SCENARIO_DIR = pathlib.Path(__file__).resolve().parent / 'scenarios'


class ScenarioError(ValueError):
    """A scenario file or mapping is invalid.

    Attributes
    ----------
    path : str
        Dotted path of the offending field ('' for file-level problems).
    value : object
        The offending value (``None`` for file-level problems).
    allowed : str
        What is allowed.
    """

    def __init__(self, message: str, path: str = '', value: Any = None, allowed: str = '') -> None:
        super().__init__(message)
        self.path = path
        self.value = value
        self.allowed = allowed


# --- sections --------------------------------------------------------------------------------


@dataclass(frozen=True)
class MissionConfig:
    """Mission timing."""

    duration_s: float = spec(90000.0, unit='s', gt=0.0, le=90.0 * 86400.0, doc='mission length (paper: 25 h)')
    dt_s: float = spec(10.0, unit='s', gt=0.0, le=600.0,
                       doc='control step Ts (paper: 10 s, BeiDou rate); duration_s must be a multiple')
    start_time_s: float = spec(0.0, unit='s', ge=0.0, doc='mission time of the first step')

    def __post_init__(self) -> None:
        check_fields(self)
        steps = self.duration_s / self.dt_s
        if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
            raise FieldError('duration_s', self.duration_s, f'a whole multiple of dt_s = {self.dt_s:g} s',
                             'not a multiple of dt_s')

    def step_count(self) -> int:
        """Number of control steps, duration_s / dt_s."""
        return int(round(self.duration_s / self.dt_s))


@dataclass(frozen=True)
class FormationConfig:
    """Formation geometry (paper Section 2.2: five gliders in a V; spacing not given).

    The track frame has x forward along the track and y to the left (a
    counter-clockwise rotation by the track heading takes it to ENU).
    """

    glider_count: int = spec(5, ge=1, le=100, doc='number of gliders N')
    shape: str = spec('v', choices=('v', 'line_abreast', 'column'), doc='slot pattern')
    along_track_spacing_m: float = spec(400.0, unit='m', gt=0.0, le=5000.0,
                                        doc='distance between ranks along the track')
    cross_track_spacing_m: float = spec(400.0, unit='m', gt=0.0, le=5000.0,
                                        doc='lateral distance between neighbouring slots')
    leader_index: int = spec(0, ge=0, doc='0-based index of the initial leader (< glider_count); ROS id = index + 1')

    def __post_init__(self) -> None:
        check_fields(self)
        if self.leader_index >= self.glider_count:
            raise FieldError('leader_index', self.leader_index,
                             f'an integer in [0, glider_count - 1 = {self.glider_count - 1}]', 'out of range')

    def slot_offsets_m(self) -> np.ndarray:
        """Slot positions relative to the apex slot, in the track frame.

        'v': slot 0 at the apex, then pairs (left, right) one rank further
        back each: slot 2k-1 = (-k a, +k c), slot 2k = (-k a, -k c).
        'line_abreast': slots alternate left/right at the same x.
        'column': slot k at (-k a, 0).

        Returns
        -------
        numpy.ndarray
            Shape (N, 2): [forward, left] [m].
        """
        a, c = self.along_track_spacing_m, self.cross_track_spacing_m
        slots = np.zeros((self.glider_count, 2))
        for k in range(1, self.glider_count):
            rank = (k + 1) // 2
            side = 1.0 if k % 2 == 1 else -1.0
            if self.shape == 'v':
                slots[k] = (-rank * a, side * rank * c)
            elif self.shape == 'line_abreast':
                slots[k] = (0.0, side * rank * c)
            else:
                slots[k] = (-k * a, 0.0)
        return slots

    def offsets_m(self) -> np.ndarray:
        """Each glider's offset from the leader in the leader's track frame.

        The leader takes slot 0; the other gliders fill slots 1.. in order of
        their index.

        Returns
        -------
        numpy.ndarray
            Shape (N, 2): row i is glider i's [forward, left] offset [m]; the
            leader's row is zero.
        """
        slots = self.slot_offsets_m()
        order = [self.leader_index] + [i for i in range(self.glider_count) if i != self.leader_index]
        offsets = np.zeros_like(slots)
        for slot, glider in enumerate(order):
            offsets[glider] = slots[slot]
        return offsets

    def offsets_enu_m(self, heading_rad: float) -> np.ndarray:
        """:meth:`offsets_m` rotated into ENU for a track heading [rad]; shape (N, 2) [east, north] [m]."""
        c, s = math.cos(heading_rad), math.sin(heading_rad)
        rot = np.array([[c, -s], [s, c]])
        return self.offsets_m() @ rot.T


@dataclass(frozen=True)
class Waypoint:
    """A track waypoint in the mission frame."""

    x_m: float = spec(unit='m', doc='east coordinate')
    y_m: float = spec(unit='m', doc='north coordinate')

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class TrackConfig:
    """The leader's intended track: a start point and either a heading or waypoints."""

    start_x_m: float = spec(-2500.0, unit='m', doc='leader start, east (inside the domain)')
    start_y_m: float = spec(0.0, unit='m', doc='leader start, north (inside the domain)')
    heading_rad: float | None = spec(None, unit='rad', ge=-2.0 * math.pi, le=2.0 * math.pi,
                                     doc='straight-track heading (ENU yaw); 0 when no waypoints; null with waypoints')
    waypoints: tuple[Waypoint, ...] = spec((), doc='polyline after the start point (then heading_rad must be null)')

    def __post_init__(self) -> None:
        check_fields(self)
        if self.waypoints and self.heading_rad is not None:
            raise FieldError('heading_rad', self.heading_rad, 'null when waypoints are given (the polyline sets it)',
                             'conflicts with waypoints')
        if not self.waypoints and self.heading_rad is None:
            # A straight track east is the default; store it so the resolved scenario says so.
            object.__setattr__(self, 'heading_rad', 0.0)
        points = self.vertices_m()
        for i in range(1, len(points)):
            if np.hypot(*(points[i] - points[i - 1])) < 1.0:
                raise FieldError(f'waypoints[{i - 1}]', self.waypoints[i - 1],
                                 'a point at least 1 m from the previous one', 'repeated point')

    def vertices_m(self) -> np.ndarray:
        """Start point then waypoints, shape (M, 2) [east, north] [m] (M = 1 for a straight track)."""
        return np.array([(self.start_x_m, self.start_y_m)] + [(w.x_m, w.y_m) for w in self.waypoints])

    def initial_heading_rad(self) -> float:
        """Heading of the first leg [rad]."""
        if not self.waypoints:
            return float(self.heading_rad)
        first = self.waypoints[0]
        return math.atan2(first.y_m - self.start_y_m, first.x_m - self.start_x_m)


@dataclass(frozen=True)
class CurrentSpec:
    """Either a preset (random realisation from the scenario seed) or explicit components."""

    preset: str | None = spec(None, choices=tuple(CURRENT_PRESET_BANDS),
                              doc='random realisation within the band of this class')
    vortices: tuple[LambOseenVortex, ...] = spec((), doc='Lamb-Oseen vortices')
    wind: WindDrivenCurrent | None = spec(None, doc='wind-driven (Ekman) current')
    uniform: UniformCurrent | None = spec(None, doc='steady depth-uniform background')
    tides: tuple[TidalCurrent, ...] = spec((), doc='tidal constituents')
    gridded: GriddedCurrent | None = spec(None, doc='current read from a NetCDF file (CF), added to the others')

    def __post_init__(self) -> None:
        check_fields(self)
        explicit = (bool(self.vortices) or bool(self.tides) or self.wind is not None or self.uniform is not None
                    or self.gridded is not None)
        if self.preset is not None and explicit:
            raise FieldError('preset', self.preset, 'either preset or explicit vortices/wind/uniform/tides/gridded, '
                             'not both', 'conflicts with explicit components')
        if self.preset is None and not explicit:
            raise FieldError('preset', None, 'a preset (' + ', '.join(CURRENT_PRESET_BANDS) + ') or at least one of '
                             'vortices, wind, uniform, tides, gridded (still water: uniform: {east_mps: 0, '
                             'north_mps: 0})', 'no current given')


@dataclass(frozen=True)
class GliderConfig:
    """Mission-level glider settings the plant uses."""

    nominal_speed_mps: float = spec(0.35, unit='m/s', gt=0.0, le=1.0,
                                    doc='nominal speed through water |V_r| (paper: 0.35)')
    dive_depth_m: float = spec(1000.0, unit='m', gt=0.0, le=MAX_OPERATING_DEPTH_M,
                               doc='turn depth of the dive (<= 1200, Table 2)')
    surface_depth_m: float = spec(5.0, unit='m', ge=0.0, doc='turn depth of the climb (< dive_depth_m)')
    battery_capacity_kj: float = spec(10800.0, unit='kJ', gt=0.0, doc='usable battery energy (3 kWh)')
    initial_battery_fraction: float = spec(1.0, gt=0.0, le=1.0, doc='state of charge at the start')

    def __post_init__(self) -> None:
        check_fields(self)
        if not self.surface_depth_m < self.dive_depth_m:
            raise FieldError('surface_depth_m', self.surface_depth_m,
                             f'a number >= 0 and < dive_depth_m = {self.dive_depth_m:g} [m]', 'out of range')


#: Readings of the silent-zone trigger (the values of glider_dmpc.modes.TRIGGER_READINGS, repeated
#: here because ocean_env depends on no controller package; glider_dmpc checks they agree).
TRIGGER_READINGS = ('silent_zone_suspension', 'literal', 'static_boundary', 'always_active')


@dataclass(frozen=True)
class FeatureSwitches:
    """Each enhancement of the enhanced DMPC as its own switch (ablations; glider_dmpc ControllerFeatures).

    The defaults are the enhanced DMPC's; ``controller.mpc.features`` defaults to the
    conventional MPC's set (every enhancement off, observer and exchange on).
    """

    precompensation: bool = spec(True, doc='heading pre-compensation crab angle (Section 4.1)')
    adaptive_weight: bool = spec(True, doc='RUI-scaled output weight eta (Eq. 42)')
    blending: bool = spec(True, doc='sigmoid command blend at mode changes (Eq. 43)')
    fallback: bool = spec(True, doc='fallback law when the current makes the course unreachable (Section 4.1)')
    disturbance_observer: bool = spec(True, doc='disturbance observer in the prediction (Eqs. 29-31)')
    trajectory_exchange: bool = spec(True, doc="followers use the leader's shared predicted trajectory")
    leader_rotation: bool = spec(True, doc='multi-objective leader evaluation and rotation (Section 4.3)')
    tube_tightening: bool = spec(False, doc='tube constraint tightening (Section 3.4; off by default)')
    trigger_reading: str = spec('silent_zone_suspension', choices=TRIGGER_READINGS,
                                doc='silent-zone trigger reading (static_boundary: the baselines\' fixed boundary)')

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class MpcFeatureSwitches(FeatureSwitches):
    """The conventional MPC's switches: the same fields, the baseline's defaults (every
    enhancement off; observer and exchange on), so that a partial mapping keeps the others off."""

    precompensation: bool = spec(False, doc='heading pre-compensation crab angle (Section 4.1)')
    adaptive_weight: bool = spec(False, doc='RUI-scaled output weight eta (Eq. 42)')
    blending: bool = spec(False, doc='sigmoid command blend at mode changes (Eq. 43)')
    fallback: bool = spec(False, doc='fallback law when the current makes the course unreachable (Section 4.1)')
    leader_rotation: bool = spec(False, doc='multi-objective leader evaluation and rotation (Section 4.3)')
    trigger_reading: str = spec('static_boundary', choices=TRIGGER_READINGS,
                                doc='silent-zone trigger reading (static_boundary: the baselines\' fixed boundary)')


@dataclass(frozen=True)
class DmpcParams:
    """Enhanced DMPC (Table 1)."""

    prediction_horizon: int = spec(20, ge=1, le=200, doc='Np, steps')
    control_horizon: int = spec(5, ge=1, le=200, doc='Nc, steps (<= Np)')
    q_diag: tuple[float, ...] = spec((12.0, 12.0, 6.0), length=3, ge=0.0, doc='Q0 = diag over y = [x, y, psi]')
    r_diag: tuple[float, ...] = spec((0.08, 0.08), length=2, gt=0.0, doc='R = diag over u = [theta, dB]')
    features: FeatureSwitches = spec(default_factory=FeatureSwitches, doc='enhancement switches (ablations)')

    def __post_init__(self) -> None:
        check_fields(self)
        if self.control_horizon > self.prediction_horizon:
            raise FieldError('control_horizon', self.control_horizon,
                             f'an integer in [1, prediction_horizon = {self.prediction_horizon}]', 'out of range')


@dataclass(frozen=True)
class MpcParams(DmpcParams):
    """Conventional MPC baseline (Table 1): the DMPC's fields and checks, its own weights."""

    q_diag: tuple[float, ...] = spec((10.0, 10.0, 5.0), length=3, ge=0.0, doc='Q = diag over y = [x, y, psi]')
    r_diag: tuple[float, ...] = spec((0.1, 0.1), length=2, gt=0.0, doc='R = diag over u = [theta, dB]')
    features: MpcFeatureSwitches = spec(default_factory=MpcFeatureSwitches,
                                        doc='enhancement switches (default: all off, observer and exchange on)')


@dataclass(frozen=True)
class ActuatorLimits:
    """Actuator constraints shared by all controllers (Table 1) and the nominal point (Section 3.1)."""

    pitch_max_deg: float = spec(35.0, unit='deg', gt=0.0, le=90.0, doc='pitch magnitude in [0, max]')
    buoyancy_max_ml: float = spec(400.0, unit='mL', gt=0.0, le=2000.0, doc='net buoyancy magnitude in [0, max]')
    pitch_step_max_deg: float = spec(10.0, unit='deg', gt=0.0, doc='per-step pitch increment bound')
    buoyancy_step_max_ml: float = spec(50.0, unit='mL', gt=0.0, doc='per-step buoyancy increment bound')
    pitch_rate_max_deg_per_s: float = spec(0.5, unit='deg/s', gt=0.0, doc='pitch slew rate')
    buoyancy_rate_max_ml_per_s: float = spec(0.5, unit='mL/s', gt=0.0, doc='buoyancy slew rate')
    nominal_pitch_deg: float = spec(3.0, unit='deg', ge=0.0, doc='linearisation point theta0 (<= pitch_max_deg)')
    nominal_buoyancy_ml: float = spec(20.0, unit='mL', ge=0.0, doc='linearisation point dB0 (<= buoyancy_max_ml)')

    def __post_init__(self) -> None:
        check_fields(self)
        if self.nominal_pitch_deg > self.pitch_max_deg:
            raise FieldError('nominal_pitch_deg', self.nominal_pitch_deg,
                             f'a number in [0, pitch_max_deg = {self.pitch_max_deg:g}] [deg]', 'out of range')
        if self.nominal_buoyancy_ml > self.buoyancy_max_ml:
            raise FieldError('nominal_buoyancy_ml', self.nominal_buoyancy_ml,
                             f'a number in [0, buoyancy_max_ml = {self.buoyancy_max_ml:g}] [mL]', 'out of range')


@dataclass(frozen=True)
class RuiParams:
    """Reconfiguration Urgency Index trigger and adaptive weight (Section 4.2)."""

    w_e: float = spec(0.6, ge=0.0, le=1.0, doc='weight of the deviation term (w_e + w_v = 1)')
    w_v: float = spec(0.4, ge=0.0, le=1.0, doc='weight of the current term')
    psi_th: float = spec(0.7, gt=0.0, lt=1.0, doc='trigger threshold and sigmoid midpoint')
    e_max_m: float = spec(3000.0, unit='m', gt=0.0, doc='deviation normaliser')
    v_max_mps: float = spec(0.5, unit='m/s', gt=0.0, doc='current-speed normaliser')
    beta: float = spec(2.0, ge=0.0, doc='maximum weight increment (eta in [1, 1 + beta])')
    sigma: float = spec(0.15, gt=0.0, doc='sigmoid transition width')
    dwell_s: float = spec(30.0, unit='s', ge=0.0, doc='minimum time in a mode after a switch')
    blend_s: float = spec(30.0, unit='s', ge=0.0, doc='duration of the sigmoid command blend')

    def __post_init__(self) -> None:
        check_fields(self)
        if abs(self.w_e + self.w_v - 1.0) > 1e-9:
            raise FieldError('w_v', self.w_v, f'1 - w_e = {1.0 - self.w_e:g} (w_e + w_v = 1)', 'weights do not sum to 1')


@dataclass(frozen=True)
class FallbackParams:
    """Fallback law when reachability fails (Section 4.1)."""

    k_psi_rad_per_rad: float = spec(15.0, unit='rad/rad', ge=0.0,
                                    doc='pitch (rad) per radian of heading error (K_psi = 15, saturating)')
    pitch0_deg: float = spec(3.0, unit='deg', ge=0.0, doc='base pitch theta0')
    buoyancy_ml: float = spec(20.0, unit='mL', ge=0.0, doc='held buoyancy dB0')

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class AdrcParams:
    """ADRC baseline (Table 3)."""

    td_speed_factor: float = spec(100.0, gt=0.0, doc='tracking differentiator speed factor r0')
    td_filter_factor: float = spec(0.01, gt=0.0, doc='tracking differentiator filter factor h0')
    eso_beta1: float = spec(200.0, gt=0.0, doc='ESO gain beta1')
    eso_beta2: float = spec(500.0, gt=0.0, doc='ESO gain beta2')
    eso_beta3: float = spec(1000.0, gt=0.0, doc='ESO gain beta3')
    nlsef_delta: float = spec(0.5, gt=0.0, doc='NLSEF nonlinear factor delta')
    nlsef_gain: float = spec(1.0, gt=0.0, doc="NLSEF gain: multiplier on both fal() gains k_p, k_d (the paper's "
                                               "'NLSEF gain', grid [0.5, 2.0]; 1 = glider_dmpc.adrc defaults)")
    control_gain_b0: float = spec(1.2, gt=0.0, doc='control gain b0')
    compensation_factor: float = spec(0.9, ge=0.0, doc='disturbance compensation factor c')

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class LeaderParams:
    """Leader evaluation and rotation (Section 4.3)."""

    w_energy: float = spec(0.4, ge=0.0, le=1.0, doc='weight w1 of the energy indicator')
    w_position: float = spec(0.35, ge=0.0, le=1.0, doc='weight w2 of the position indicator')
    w_comm: float = spec(0.25, ge=0.0, le=1.0, doc='weight w3 of the communication indicator (sum 1)')
    energy_threshold: float = spec(0.3, ge=0.0, le=1.0, doc='E_th, battery fraction')
    position_threshold: float = spec(0.6, ge=0.0, le=1.0, doc='P_th')
    sigma_p_m: float = spec(500.0, unit='m', gt=0.0, doc='position tolerance radius (paper grid: 300-800)')
    switch_rate_per_s: float = spec(0.15, unit='1/s', gt=0.0, doc='authority switch rate k')
    evaluation_period_s: float = spec(3600.0, unit='s', gt=0.0, doc='period of the periodic leader re-evaluation')
    switch_margin: float = spec(0.05, ge=0.0, le=1.0,
                                doc='score margin a challenger needs over an eligible current leader')
    min_tenure_s: float = spec(3600.0, unit='s', ge=0.0, doc='minimum time between periodic switches')
    comm_window_s: float = spec(3600.0, unit='s', gt=0.0,
                                doc='window of the delivery ratio of the communication indicator')
    comm_recency_time_s: float = spec(600.0, unit='s', gt=0.0,
                                      doc='time constant of the recency factor of the communication indicator')
    report_timeout_s: float = spec(1800.0, unit='s', gt=0.0,
                                   doc="age after which a glider's report no longer counts (and the leader is lost)")

    def __post_init__(self) -> None:
        check_fields(self)
        total = self.w_energy + self.w_position + self.w_comm
        if abs(total - 1.0) > 1e-9:
            raise FieldError('w_comm', self.w_comm, f'1 - w_energy - w_position = {1.0 - total + self.w_comm:g}',
                             'weights do not sum to 1')


@dataclass(frozen=True)
class ControllerConfig:
    """Which controller flies the formation, and every controller's parameters."""

    type: str = spec('enhanced_dmpc', choices=('enhanced_dmpc', 'conventional_mpc', 'adrc'), doc='controller')
    dmpc: DmpcParams = spec(default_factory=DmpcParams, doc='enhanced DMPC')
    mpc: MpcParams = spec(default_factory=MpcParams, doc='conventional MPC')
    limits: ActuatorLimits = spec(default_factory=ActuatorLimits, doc='actuator limits')
    rui: RuiParams = spec(default_factory=RuiParams, doc='RUI trigger')
    fallback: FallbackParams = spec(default_factory=FallbackParams, doc='fallback law')
    adrc: AdrcParams = spec(default_factory=AdrcParams, doc='ADRC')
    leader: LeaderParams = spec(default_factory=LeaderParams, doc='leader rotation')

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class CommsConfig:
    """The inter-glider communication channel (``ocean_env.comms``)."""

    range_limit_m: float = spec(8000.0, unit='m', gt=0.0, allow_inf=True,
                                doc='link range: messages between gliders farther apart (horizontally) are dropped '
                                    '(REASON_RANGE); .inf for unlimited')
    loss_probability: float = spec(0.0, ge=0.0, lt=1.0,
                                   doc='independent random loss probability of each message (REASON_RANDOM_LOSS)')
    silent_zone_blocks: bool = spec(True, doc='a sender or receiver inside a silent zone cannot communicate '
                                              '(REASON_SILENT_ZONE)')
    seed_offset: int = spec(1, ge=0, doc='the loss draws are seeded from (seed, seed_offset), apart from the '
                                         'current-field draws')

    def __post_init__(self) -> None:
        check_fields(self)


def _paper_silent_zones() -> tuple[SilentZone, ...]:
    return (SilentZone(name='paper_zone', x_min_m=-500.0, x_max_m=500.0),)


@dataclass(frozen=True)
class Scenario:
    """A complete, validated scenario. Build with :func:`load_scenario` or :func:`scenario_from_mapping`."""

    name: str = spec(nonempty=True, doc='scenario name (required)')
    seed: int = spec(ge=0, le=2**63 - 1, doc='seed of every random draw (required)')
    description: str = spec('', doc='free text')
    mission: MissionConfig = spec(default_factory=MissionConfig, doc='timing')
    domain: Domain = spec(default_factory=Domain, doc='mission area')
    origin: GeodeticOrigin = spec(default_factory=GeodeticOrigin,
                                  doc='geodetic origin of the mission frame (also the seawater location by default)')
    formation: FormationConfig = spec(default_factory=FormationConfig, doc='formation')
    track: TrackConfig = spec(default_factory=TrackConfig, doc='leader track')
    silent_zone_list: tuple[SilentZone, ...] = spec(default_factory=_paper_silent_zones, key='silent_zones',
                                                    doc='silent zones (default: x in [-500, 500] m)')
    comms: CommsConfig = spec(default_factory=CommsConfig, doc='communication channel')
    current_spec: CurrentSpec = spec(default_factory=lambda: CurrentSpec(preset='moderate'), key='current',
                                     doc='current field (default: preset moderate)')
    seawater_spec: StratifiedSeawater = spec(default_factory=StratifiedSeawater, key='seawater',
                                             doc='stratification')
    glider: GliderConfig = spec(default_factory=GliderConfig, doc='glider settings')
    controller: ControllerConfig = spec(default_factory=ControllerConfig, doc='controllers')

    def __post_init__(self) -> None:
        check_fields(self)
        # Coherence: the whole formation must start inside the domain, and the
        # track's waypoints must lie in it too.
        starts = self.formation_start_positions_m()
        outside = ~self.domain.contains(starts[:, 0], starts[:, 1])
        if outside.any():
            i = int(np.flatnonzero(outside)[0])
            raise FieldError('track.start_x_m', self.track.start_x_m,
                             f'a start point that keeps every formation slot in the domain (glider index {i} would '
                             f'start at ({starts[i, 0]:.0f}, {starts[i, 1]:.0f}) m)', 'formation starts outside domain')
        for i, w in enumerate(self.track.waypoints):
            if not self.domain.contains(w.x_m, w.y_m):
                raise FieldError(f'track.waypoints[{i}]', {'x_m': w.x_m, 'y_m': w.y_m}, 'a point inside the domain',
                                 'outside domain')
        if self.current_spec.gridded is not None:
            # Opened and checked here, once (then cached): a file that does not fit the mission
            # is refused at load, never mid-run.
            _ = self._gridded_field

    @functools.cached_property
    def _gridded_field(self) -> GriddedField | None:
        cfg = self.current_spec.gridded
        if cfg is None:
            return None
        m, d, o, g = self.mission, self.domain, self.origin, self.glider
        coverage = Coverage(d.x_min_m, d.x_max_m, d.y_min_m, d.y_max_m, o.latitude_deg, o.longitude_deg,
                            g.surface_depth_m, g.dive_depth_m, m.start_time_s, m.start_time_s + m.duration_s)
        try:
            return _load_gridded(cfg, coverage, _file_identity(cfg.path))
        except CoverageError:
            raise
        except FieldError as err:
            raise err.prefixed('current.gridded') from None

    def formation_start_positions_m(self) -> np.ndarray:
        """Start positions of the gliders, shape (N, 2) [east, north] [m]: the leader at the track start."""
        start = np.array([self.track.start_x_m, self.track.start_y_m])
        return start + self.formation.offsets_enu_m(self.track.initial_heading_rad())

    def current_field(self) -> CurrentField:
        """The current field: the explicit components, or the preset drawn with ``default_rng(seed)``.

        The preset draw is cached (same scenario, same object).
        """
        spec_ = self.current_spec
        if spec_.preset is None:
            return CurrentField(vortices=spec_.vortices, wind=spec_.wind, uniform=spec_.uniform, tides=spec_.tides,
                                gridded=self._gridded_field)
        return _preset_field(spec_.preset, self.seed, self.domain, self.mission.duration_s,
                             self.mission.start_time_s, self.glider.dive_depth_m)

    def seawater(self) -> StratifiedSeawater:
        """The seawater stratification."""
        return self.seawater_spec

    def silent_zones(self) -> tuple[SilentZone, ...]:
        """The silent zones."""
        return self.silent_zone_list

    def to_mapping(self) -> dict[str, Any]:
        """Plain mapping (YAML keys, every default filled in); loading it gives an equal Scenario."""
        return _to_mapping(self)


@functools.lru_cache(maxsize=16)
def _preset_field(preset: str, seed: int, domain: Domain, duration_s: float, start_time_s: float,
                  max_depth_m: float) -> CurrentField:
    return preset_current_field(preset, np.random.default_rng(seed), domain, duration_s,
                                start_time_s=start_time_s, max_depth_m=max_depth_m)


def _file_identity(path: str) -> tuple[int, int, int] | None:
    try:
        st = pathlib.Path(path).stat()
    except OSError:
        return None  # the loader says what is wrong with it
    return st.st_ino, st.st_size, st.st_mtime_ns


@functools.lru_cache(maxsize=8)
def _load_gridded(cfg: GriddedCurrent, coverage: Coverage, identity: tuple[int, int, int] | None) -> GriddedField:
    # Keyed by the file's identity too: a file rewritten in place is read again.
    return load_gridded_field(cfg, coverage)


# --- building from mappings ------------------------------------------------------------------


def _required(info: FieldInfo) -> bool:
    return info.field.default is dataclasses.MISSING and info.field.default_factory is dataclasses.MISSING


def _section_description(cls: type) -> str:
    keys = ', '.join(i.key for i in field_infos(cls))
    return f'a mapping with keys {keys}'


def _build(cls: type, raw: Any, path: str) -> Any:
    infos = field_infos(cls)
    if not isinstance(raw, Mapping):
        raise FieldError(path, raw, _section_description(cls), f'expected a mapping, got {type(raw).__name__}')
    by_key = {info.key: info for info in infos}
    for key in raw:
        if key not in by_key:
            raise FieldError(join_path(path, str(key)), raw[key], 'the keys ' + ', '.join(by_key), 'unknown key')
    kwargs = {}
    for info in infos:
        child = join_path(path, info.key)
        if info.key not in raw:
            if _required(info):
                what = _section_description(info.target) if info.target else info.spec.describe(info.kind)
                raise FieldError(child, MISSING_VALUE, what, 'missing required key')
            continue
        value = raw[info.key]
        if info.kind == 'section' and value is not None:
            value = _build(info.target, value, child)
        elif info.kind == 'sections':
            if not isinstance(value, (list, tuple)):
                raise FieldError(child, value, f'a list of mappings ({_section_description(info.target)})',
                                 f'expected a list, got {type(value).__name__}')
            value = tuple(_build(info.target, item, f'{child}[{i}]') for i, item in enumerate(value))
        kwargs[info.name] = value
    try:
        return cls(**kwargs)
    except FieldError as err:
        raise err.prefixed(path) from None


def _to_mapping(obj: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for info in field_infos(type(obj)):
        value = getattr(obj, info.name)
        if info.kind == 'section':
            out[info.key] = None if value is None else _to_mapping(value)
        elif info.kind == 'sections':
            out[info.key] = [_to_mapping(item) for item in value]
        elif info.kind == 'floats':
            out[info.key] = list(value)
        else:
            out[info.key] = value
    return out


def _resolve_gridded_path(mapping: Any, base_dir: pathlib.Path) -> Any:
    """The mapping with ``current.gridded.path`` made absolute (relative to ``base_dir``), so the
    scenario still finds the file once dumped elsewhere (a run directory's scenario.yaml)."""
    current = mapping.get('current') if isinstance(mapping, Mapping) else None
    gridded = current.get('gridded') if isinstance(current, Mapping) else None
    if not isinstance(gridded, Mapping) or not isinstance(gridded.get('path'), str) or not gridded['path'].strip():
        return mapping
    path = pathlib.Path(gridded['path']).expanduser()
    if path.is_absolute():
        return mapping
    resolved = str((base_dir / path).resolve())
    return {**mapping, 'current': {**current, 'gridded': {**gridded, 'path': resolved}}}


def scenario_from_mapping(mapping: Any, base_dir: str | pathlib.Path | None = None) -> Scenario:
    """Validate a mapping (as read from YAML) into a :class:`Scenario`.

    ``base_dir`` is where a relative ``current.gridded.path`` is found (the scenario file's
    folder; default the working directory); the scenario holds it resolved.

    Raises
    ------
    ScenarioError
        Unknown or missing key, wrong type, value out of range or not finite,
        or incoherent sections; the message names the dotted path, the value
        and what is allowed.
    """
    if isinstance(mapping, Mapping) and isinstance(mapping.get('origin'), Mapping):
        # The seawater profile's location defaults to the mission's origin, key by key.
        seawater = mapping.get('seawater', {})
        if isinstance(seawater, Mapping):
            filled = dict(seawater)
            for key in ('latitude_deg', 'longitude_deg'):
                if key not in filled and key in mapping['origin']:
                    filled[key] = mapping['origin'][key]
            mapping = {**mapping, 'seawater': filled}
    mapping = _resolve_gridded_path(mapping, pathlib.Path.cwd() if base_dir is None else pathlib.Path(base_dir))
    try:
        return _build(Scenario, mapping, '')
    except FieldError as err:
        raise ScenarioError(str(err), err.path, err.value, err.allowed) from None


#: Largest scenario file read [bytes]. The shipped ones are a few kB; a larger file is refused
#: before it is read (a 200 MB file would otherwise be parsed for minutes).
MAX_SCENARIO_FILE_BYTES = 1 << 20
#: Largest number of YAML nodes a scenario may expand to, aliases counted at every use. A "billion
#: laughs" document (nested aliases) is small as text and as PyYAML's shared objects, but any walk
#: over it (validation, an error message's repr) takes time and memory exponential in its depth.
MAX_SCENARIO_NODES = 100_000


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate keys (PyYAML silently keeps the last) and documents that
    expand, through aliases, to more than MAX_SCENARIO_NODES nodes (or refer to themselves)."""

    def compose_document(self):
        node = super().compose_document()
        _check_expanded_size(node, MAX_SCENARIO_NODES)
        return node


def _check_expanded_size(root: yaml.Node, limit: int) -> None:
    """Raise a ComposerError if the node graph, every alias expanded, has more than ``limit`` nodes
    or a cycle. Linear in the number of distinct nodes (sizes memoised by identity)."""
    sizes: dict[int, int] = {}
    in_progress: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, children_done = stack.pop()
        key = id(node)
        if children_done:
            in_progress.discard(key)
            if isinstance(node, yaml.MappingNode):
                children = [n for pair in node.value for n in pair]
            else:
                children = list(node.value)
            size = 1 + sum(sizes[id(c)] for c in children)
            if size > limit:
                raise yaml.composer.ComposerError(
                    None, None, f'the document expands (aliases counted at every use) to more than {limit} nodes; '
                    f'allowed: at most {limit}', node.start_mark)
            sizes[key] = size
            continue
        if key in sizes:
            continue
        if not isinstance(node, (yaml.MappingNode, yaml.SequenceNode)):
            sizes[key] = 1
            continue
        if key in in_progress:
            raise yaml.composer.ComposerError(None, None, 'recursive alias (a node that contains itself); '
                                              'allowed: a tree', node.start_mark)
        in_progress.add(key)
        stack.append((node, True))
        children = [n for pair in node.value for n in pair] if isinstance(node, yaml.MappingNode) else node.value
        for child in children:
            if id(child) in in_progress:
                raise yaml.composer.ComposerError(None, None, 'recursive alias (a node that contains itself); '
                                                  'allowed: a tree', child.start_mark)
            if id(child) not in sizes:
                stack.append((child, False))


def _construct_mapping(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    loader.flatten_mapping(node)
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=True)
        try:
            duplicate = key in seen
        except TypeError:
            raise yaml.constructor.ConstructorError(None, None, f'unhashable key {key!r}', key_node.start_mark)
        if duplicate:
            raise yaml.constructor.ConstructorError(None, None, f'duplicate key {key!r}', key_node.start_mark)
        seen.add(key)
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
# Timestamps stay strings (current.gridded.time_origin: 2024-03-01T00:00:00Z unquoted is the
# ISO 8601 text the field takes); no other field takes a date, so nothing else changes.
_StrictLoader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag != 'tag:yaml.org,2002:timestamp']
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}


def load_scenario(path: str | pathlib.Path) -> Scenario:
    """Load and validate a scenario YAML file.

    Raises
    ------
    ScenarioError
        File not found or unreadable, YAML syntax error, empty or non-mapping
        document, or any problem :func:`scenario_from_mapping` reports.
    """
    path = pathlib.Path(path)
    try:
        size = path.stat().st_size if path.is_file() else None
    except OSError:
        size = None
    if size is not None and size > MAX_SCENARIO_FILE_BYTES:
        raise ScenarioError(f'{path}: file too large ({size} bytes); allowed: at most {MAX_SCENARIO_FILE_BYTES} '
                            'bytes', value=size, allowed=f'at most {MAX_SCENARIO_FILE_BYTES} bytes')
    try:
        with path.open('rb') as stream:  # bounded read: a file that grows (or a device) is cut off too
            data = stream.read(MAX_SCENARIO_FILE_BYTES + 1)
        if len(data) > MAX_SCENARIO_FILE_BYTES:
            raise ScenarioError(f'{path}: file too large (more than {MAX_SCENARIO_FILE_BYTES} bytes); allowed: at '
                                f'most {MAX_SCENARIO_FILE_BYTES} bytes', value=len(data),
                                allowed=f'at most {MAX_SCENARIO_FILE_BYTES} bytes')
        text = data.decode('utf-8')
    except FileNotFoundError:
        raise ScenarioError(f'{path}: file not found', value=str(path), allowed='an existing YAML file') from None
    except (OSError, UnicodeDecodeError) as err:
        raise ScenarioError(f'{path}: cannot read: {err}', value=str(path), allowed='a readable UTF-8 file') from None
    return scenario_from_yaml_text(text, str(path), base_dir=path.resolve().parent)


def scenario_from_yaml_text(text: str, source: str = '<text>', base_dir: str | pathlib.Path | None = None) -> Scenario:
    """Parse and validate a scenario from YAML text (a bag's or a run record's copy of it).

    ``base_dir``: where a relative ``current.gridded.path`` is found (default the working directory).

    Raises
    ------
    ScenarioError
        YAML syntax error, empty or non-mapping document, or any problem
        :func:`scenario_from_mapping` reports; the message starts with ``source``.
    """
    try:
        raw = yaml.load(text, Loader=_StrictLoader)  # noqa: S506 -- a SafeLoader subclass
    except yaml.YAMLError as err:
        raise ScenarioError(f'{source}: YAML syntax error: {err}', allowed='valid YAML') from None
    if raw is None:
        raise ScenarioError(f'{source}: empty document; allowed: {_section_description(Scenario)}',
                            allowed=_section_description(Scenario))
    try:
        return scenario_from_mapping(raw, base_dir)
    except ScenarioError as err:
        raise ScenarioError(f'{source}: {err}', err.path, err.value, err.allowed) from None


def dump_scenario(scenario: Scenario) -> str:
    """The scenario as YAML text (every default filled in)."""
    return yaml.safe_dump(scenario.to_mapping(), sort_keys=False, default_flow_style=None, width=100)


def scenario_names() -> tuple[str, ...]:
    """Names of the scenarios shipped with the package (file stems)."""
    return tuple(sorted(p.stem for p in _SCENARIO_DIR.glob('*.yaml')))


def default_scenario_path(name: str = 'default') -> pathlib.Path:
    """Path of a shipped scenario file (``default``, ``weak``, ``moderate``, ``strong``, ``extreme``).

    Found next to this module, so it works from the source tree, a colcon
    symlink install and a regular install alike (the files are package data).

    Raises
    ------
    ScenarioError
        No shipped scenario has that name.
    """
    path = _SCENARIO_DIR / f'{name}.yaml'
    if not path.is_file():
        raise ScenarioError(f'no shipped scenario {name!r}; allowed: {", ".join(scenario_names())}',
                            'name', name, ', '.join(scenario_names()))
    return path


def resolve_scenario(arg: str) -> Scenario:
    """The scenario of a command-line argument: a file path, or a shipped scenario's name
    (default, weak, ...) when no such file exists. Raises ScenarioError."""
    path = pathlib.Path(arg)
    if not path.exists() and arg in scenario_names():
        path = default_scenario_path(arg)
    return load_scenario(path)


def schema_rows(cls: type = Scenario, prefix: str = '') -> list[tuple[str, str, str, str, str, str]]:
    """Rows (dotted key, type, unit, default, allowed, doc) of the schema, for the documentation."""
    rows = []
    for info in field_infos(cls):
        key = join_path(prefix, info.key)
        f = info.field
        if f.default is not dataclasses.MISSING:
            default = 'null' if f.default is None else repr(f.default)
        elif f.default_factory is not dataclasses.MISSING:
            default = '(section)' if info.kind == 'section' else repr(list(_to_mapping(x) for x in f.default_factory()))
        else:
            default = 'required'
        if info.kind in ('section', 'sections'):
            typename = ('mapping' if info.kind == 'section' else 'list of mappings') + (' or null' if info.optional else '')
            rows.append((key, typename, '', default if info.kind == 'sections' else '', '', info.spec.doc))
            sub = f'{key}[]' if info.kind == 'sections' else key
            rows.extend(schema_rows(info.target, sub))
            continue
        typename = {'float': 'number', 'int': 'integer', 'str': 'string', 'bool': 'bool',
                    'floats': 'list of numbers'}[info.kind] + (' or null' if info.optional else '')
        allowed = info.spec.describe(info.kind)
        if info.kind == 'float' and math.isinf(f.default if isinstance(f.default, float) else 0.0):
            default = '.inf' if f.default > 0 else '-.inf'
        rows.append((key, typename, info.spec.unit, default, allowed, info.spec.doc))
    return rows
