"""Physical and calibrated parameters of the glider plant.

Every value is either a specification of the paper (Tables 1 and 2, Section 5),
derived from the paper's linear model (``paper_model``), or a documented choice
(docs/reproduction.md, "Glider plant"). ``GliderParameters.from_paper()`` does the
derivation, so that no derived figure is copied by hand.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from glider_plant import paper_model

GRAVITY_MPS2 = 9.80665


@dataclass(frozen=True)
class GliderParameters:
    """Parameters of one glider type (every glider of a fleet shares them).

    Units are in the names; angles in radians, buoyancy volumes in millilitres.
    """

    # --- Table 2: hull -------------------------------------------------------
    length_m: float = 1.7
    diameter_m: float = 0.22
    mass_kg: float = 83.0
    max_operating_depth_m: float = 1200.0

    # --- Section 5: sea-trial hydrodynamic coefficients -----------------------
    drag_coefficient: float = 0.042   # K_D (paper's K_R)
    lift_coefficient: float = 0.087   # K_L

    # --- Table 1: actuators ---------------------------------------------------
    pitch_min_rad: float = 0.0
    pitch_max_rad: float = math.radians(35.0)
    trim_min_ml: float = 0.0
    trim_max_ml: float = 400.0
    pitch_slew_rad_per_s: float = math.radians(0.5)
    trim_slew_ml_per_s: float = 0.5
    # Inflection pumping (not in the paper): the buoyancy engine's own rate when it
    # reverses the net buoyancy at the surface and at the bottom of a dive.
    inflection_pump_ml_per_s: float = 4.0

    # --- Nominal point of the paper's model (Section 3.1) ---------------------
    nominal_speed_mps: float = paper_model.NOMINAL_SPEED_MPS
    nominal_pitch_rad: float = float(paper_model.NOMINAL_PITCH_RAD)
    nominal_trim_ml: float = paper_model.NOMINAL_BUOYANCY_ML

    # --- Heading/speed dynamics, derived from the paper's Ad, Bd ---------------
    autopilot_gain_per_s: float = 0.0           # heading pulled to the command: -a11
    heading_speed_coupling_per_m: float = 0.0   # rad/s per m/s of speed deviation: a12
    heading_pitch_coupling_per_s: float = 0.0   # rad/s per rad of pitch deviation: b11
    heading_trim_coupling_per_ml_s: float = 0.0  # rad/s per mL of trim deviation: b12 / 1000
    speed_heading_coupling_mps2: float = 0.0    # m/s^2 per rad of heading error: a21
    speed_time_constant_s: float = 1.0          # -1 / a22
    glide_angle_pitch_gain: float = 0.0         # d(glide angle)/d(pitch), sets b21
    base_buoyancy_ml: float = 0.0               # engine volume besides the trim, sets b22
    reference_area_m2: float = 0.0              # S of the force balance, sets v at u0
    # Large-signal limits of the identified couplings (docs/reproduction.md): the heading
    # forcing by pitch, trim and speed deviations saturates at this fraction of the
    # autopilot's authority (so the autopilot always keeps the course within about 17 deg),
    # and the heading error's effect on speed saturates near this heading error.
    heading_forcing_fraction_of_autopilot: float = 0.3
    speed_coupling_error_scale: float = math.sin(math.radians(5.0))

    # --- Depth-dependent buoyancy (Section 2.1) ------------------------------
    hull_volume_l: float = 0.0                  # V0 = mass / surface density
    # A hull as compressible as seawater (the Seaglider design goal) that contracts on
    # cooling a little faster than seawater: the net buoyancy then drops with depth below
    # the thermocline (Section 2.1), 41 mL at 500 m and 86 mL at 1000 m in the default
    # stratification; in the halocline above 300 m the water's own density rise wins.
    hull_compressibility_per_pa: float = 4.4e-10
    hull_thermal_expansion_per_k: float = 3.0e-4

    # --- Dive cycle -----------------------------------------------------------
    dive_depth_m: float = 1000.0
    surface_depth_m: float = 5.0

    # --- Energy (Section 5: about 4.5-5 kJ/h cruising, 2.5-3 kJ/h dormant) -----
    # Calibrated on 25 h glides at u0 to 1000 m in the default stratification: the pump
    # then draws 1.82 kJ/h, so hotel + pump = 2.75 kJ/h dormant and + active = 4.75 kJ/h
    # cruising, the middles of the paper's bands (docs/reproduction.md).
    hotel_power_w: float = 0.26
    active_power_w: float = 0.556               # communication and computation when the controller runs
    pump_efficiency: float = 0.75
    pitch_energy_j_per_rad: float = 60.0
    battery_capacity_j: float = 10.8e6           # 3 kWh: Table 2's >= 90 days at about 4.9 kJ/h

    # --- Integration ----------------------------------------------------------
    substeps_per_step: int = 2

    @property
    def glide_angle_rad(self) -> float:
        """Steady glide path angle below the horizontal: tan(xi) = K_D / K_L."""
        return math.atan2(self.drag_coefficient, self.lift_coefficient)

    @property
    def heading_forcing_limit_per_s(self) -> float:
        """Largest heading rate the pitch, trim and speed couplings can force (rad/s)."""
        return self.heading_forcing_fraction_of_autopilot * self.autopilot_gain_per_s

    @property
    def force_coefficient(self) -> float:
        """sqrt(K_D^2 + K_L^2): the resultant hydrodynamic force per 0.5 rho V^2 S."""
        return math.hypot(self.drag_coefficient, self.lift_coefficient)

    @classmethod
    def from_paper(cls, **overrides) -> "GliderParameters":
        """Parameters whose linearisation at the nominal point reproduces the printed Ad, Bd.

        The heading/speed dynamics are fitted to the continuous block that the
        printed lower rows of Ad and Bd discretise (``paper_model``). The speed
        sensitivities to pitch and trim then fix the glide-angle gain and the total
        engine buoyancy; the steady speed v0 at u0 fixes the reference area.
        ``overrides`` replace any field before the derivation (e.g. dive_depth_m).
        """
        base = dataclasses.replace(cls(), **overrides)
        model = paper_model.heading_speed_block_from_printed()
        a, b = model.a_per_s, model.b
        tau_s = -1.0 / a[1, 1]
        dv_dpitch = b[1, 0] * tau_s            # m/s per rad
        dv_dtrim_per_l = b[1, 1] * tau_s       # m/s per litre
        v0 = base.nominal_speed_mps
        xi = base.glide_angle_rad
        # v_ss = sqrt(2 g B / (S K)) cos(xi + k (theta - theta0)): dv/dB = v / (2 B).
        total_buoyancy_ml = v0 / (2.0 * dv_dtrim_per_l) * 1000.0
        # dv/dtheta = -v tan(xi) k.
        glide_gain = -dv_dpitch / (v0 * math.tan(xi))
        speed_total = v0 / math.cos(xi)
        area_m2 = 2.0 * GRAVITY_MPS2 * total_buoyancy_ml * 1e-6 / (base.force_coefficient * speed_total**2)
        return dataclasses.replace(
            base,
            autopilot_gain_per_s=float(-a[0, 0]),
            heading_speed_coupling_per_m=float(a[0, 1]),
            heading_pitch_coupling_per_s=float(b[0, 0]),
            heading_trim_coupling_per_ml_s=float(b[0, 1] / 1000.0),
            speed_heading_coupling_mps2=float(a[1, 0]),
            speed_time_constant_s=float(tau_s),
            glide_angle_pitch_gain=float(glide_gain),
            base_buoyancy_ml=float(total_buoyancy_ml - base.nominal_trim_ml),
            reference_area_m2=float(area_m2),
            hull_volume_l=float(base.mass_kg / 1.0235),  # kg / (kg/L) at a typical surface density
        )

    def validate(self) -> None:
        """Raise ValueError naming the first field outside its allowed range."""
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if isinstance(value, float) and not np.isfinite(value):
                raise ValueError(f"GliderParameters.{field.name} = {value!r}: must be finite")
        positive = ("length_m", "diameter_m", "mass_kg", "drag_coefficient", "lift_coefficient",
                    "pitch_slew_rad_per_s", "trim_slew_ml_per_s", "inflection_pump_ml_per_s",
                    "speed_time_constant_s", "reference_area_m2", "hull_volume_l", "pump_efficiency",
                    "battery_capacity_j", "dive_depth_m", "heading_forcing_fraction_of_autopilot",
                    "speed_coupling_error_scale")
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"GliderParameters.{name} = {getattr(self, name)!r}: must be > 0"
                                 " (use GliderParameters.from_paper() for the derived fields)")
        if not 0 <= self.pitch_min_rad < self.pitch_max_rad <= math.pi / 2:
            raise ValueError(f"GliderParameters pitch range [{self.pitch_min_rad}, {self.pitch_max_rad}] rad:"
                             " must satisfy 0 <= min < max <= pi/2")
        if not 0 <= self.trim_min_ml < self.trim_max_ml:
            raise ValueError(f"GliderParameters trim range [{self.trim_min_ml}, {self.trim_max_ml}] mL:"
                             " must satisfy 0 <= min < max")
        if not 0 <= self.surface_depth_m < self.dive_depth_m <= self.max_operating_depth_m:
            raise ValueError(f"GliderParameters depths surface {self.surface_depth_m} m, dive {self.dive_depth_m} m:"
                             f" must satisfy 0 <= surface < dive <= {self.max_operating_depth_m}")
        if self.pump_efficiency > 1:
            raise ValueError(f"GliderParameters.pump_efficiency = {self.pump_efficiency}: must be in (0, 1]")
        if not isinstance(self.substeps_per_step, int) or self.substeps_per_step < 1:
            raise ValueError(f"GliderParameters.substeps_per_step = {self.substeps_per_step!r}: must be an int >= 1")
