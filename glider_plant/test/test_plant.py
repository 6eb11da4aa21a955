"""Core tests of the glider plant (no ROS). Oracles: the paper's printed model, closed-form
physics (force balance, hydrostatics, kinematics), and the reading notes' independent figures."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from glider_plant import kernel, paper_model
from glider_plant.dynamics import (CLIMB, DIVE, BuoyancyLossTable, GliderPlant, PlantCommand, with_actuators)
from glider_plant.linearize import linearise
from glider_plant.parameters import GRAVITY_MPS2, GliderParameters

P = GliderParameters.from_paper()


class UniformFlow:
    def __init__(self, east, north):
        self.east, self.north = east, north

    def velocity(self, x_m, y_m, depth_m, t_s):
        shape = np.broadcast(x_m, y_m, depth_m, t_s).shape
        out = np.zeros(shape + (3,))
        out[..., 0], out[..., 1] = self.east, self.north
        return out


class ConstantWater:
    """Seawater of constant density and temperature: only the hull's compression acts."""

    def __init__(self, rho=1025.0, temp=10.0, rho_gradient_per_m=0.0, temp_gradient_per_m=0.0):
        self.rho, self.temp, self.drho, self.dtemp = rho, temp, rho_gradient_per_m, temp_gradient_per_m

    def density_kg_m3(self, depth_m):
        return self.rho + self.drho * np.asarray(depth_m, dtype=float)

    def temperature_c(self, depth_m):
        return self.temp + self.dtemp * np.asarray(depth_m, dtype=float)

    def pressure_dbar(self, depth_m):
        return 1025.0 * GRAVITY_MPS2 * np.asarray(depth_m, dtype=float) / 1e4


def run(plant, state, command, steps):
    for _ in range(steps):
        state = plant.step(state, command).state
    return state


# --- linearisation against the paper -----------------------------------------------------------

def test_heading_and_speed_rows_match_printed_model_within_5_percent():
    lin = linearise(P)
    for row in (2, 3):
        for col in range(4):
            printed = paper_model.AD_PRINTED[row, col]
            if printed != 0:
                assert abs(lin.ad[row, col] - printed) <= 0.05 * abs(printed), (row, col, lin.ad[row, col])
        for col in range(2):
            printed = paper_model.BD_PRINTED[row, col]
            if printed != 0:
                assert abs(lin.bd[row, col] - printed) <= 0.05 * abs(printed), (row, col, lin.bd[row, col])
    # Entries the printed model has as zero stay (numerically) zero in these rows.
    assert np.allclose(lin.ad[2:, :2], 0.0, atol=1e-9)


def test_position_rows_are_the_kinematic_zoh_not_the_printed_ones():
    # Reading notes: the kinematics x' = v cos psi, y' = v sin psi at v = 0.35 with the fitted
    # heading/speed block give Ad[0,3] = 8.68 and Ad[1,2] = 2.98 by ZOH (printed 9.61, 3.42).
    lin = linearise(P)
    assert lin.ad[0, 3] == pytest.approx(8.68, abs=0.01)
    assert lin.ad[1, 2] == pytest.approx(2.98, abs=0.01)
    assert lin.ad[0, 0] == pytest.approx(1.0) and lin.ad[1, 1] == pytest.approx(1.0)


def test_integrator_is_converged_at_two_substeps():
    coarse = linearise(P)
    fine = linearise(dataclasses.replace(P, substeps_per_step=16))
    # Measured: at most 4.4e-4 relative in the heading and speed rows, 5e-3 on the
    # small position-row entry Bd[0, 0] = 0.065.
    assert np.allclose(coarse.ad[2:], fine.ad[2:], rtol=1e-3, atol=0.0)
    assert np.allclose(coarse.bd[2:], fine.bd[2:], rtol=1e-3, atol=0.0)
    assert np.allclose(coarse.ad, fine.ad, rtol=1e-2, atol=0.0)
    assert np.allclose(coarse.bd, fine.bd, rtol=1e-2, atol=0.0)


# --- steady glide against the force balance ----------------------------------------------------

def _steady(params, trim_ml, depth_m=500.0, steps=120):
    plant = GliderPlant(params)
    state = with_actuators(plant.initial_state([0.0], [0.0], [0.0], depth_m=[depth_m]), params.nominal_pitch_rad,
                           trim_ml)
    command = dataclasses.replace(plant.nominal_command(1), trim_cmd_ml=np.array([trim_ml]))
    result = None
    for _ in range(steps):
        result = plant.step(state, command)
        state = result.state
    return state, result.diagnostics


def test_steady_glide_at_nominal_point_and_force_balance():
    state, diag = _steady(P, P.nominal_trim_ml)
    v, w = state.speed_mps[0], diag.vertical_speed_mps[0]
    assert v == pytest.approx(0.35, rel=1e-6)
    # Glide path angle from lift and drag alone: tan(xi) = K_D / K_L.
    assert math.degrees(math.atan2(w, v)) == pytest.approx(math.degrees(math.atan(0.042 / 0.087)), abs=1e-6)
    # L^2 + D^2 = B^2 with L, D = 0.5 rho V^2 S K_{L,D}.
    rho = 1025.0
    speed = math.hypot(v, w)
    hydro = 0.5 * rho * speed**2 * P.reference_area_m2 * math.hypot(0.042, 0.087)
    buoyancy = rho * GRAVITY_MPS2 * abs(diag.net_buoyancy_ml[0]) * 1e-6
    assert hydro == pytest.approx(buoyancy, rel=1e-9)


def test_glide_speed_grows_as_square_root_of_buoyancy():
    # Without the identified heading couplings (which shift the steady speed through the
    # heading error), the steady speed is the force-balance glide speed alone.
    decoupled = dataclasses.replace(P, heading_trim_coupling_per_ml_s=0.0, heading_pitch_coupling_per_s=0.0,
                                    speed_heading_coupling_mps2=0.0)
    slow, _ = _steady(decoupled, 20.0)
    fast, _ = _steady(decoupled, 180.0, steps=400)
    ratio = math.sqrt((P.base_buoyancy_ml + 180.0) / (P.base_buoyancy_ml + 20.0))
    assert fast.speed_mps[0] / slow.speed_mps[0] == pytest.approx(ratio, rel=1e-6)


# --- buoyancy loss against closed forms -------------------------------------------------------

def test_buoyancy_loss_of_compressible_hull_in_uniform_water():
    # Uniform water: the loss is the hull's volume decrease, V0 kappa p.
    table = BuoyancyLossTable.from_seawater(P, ConstantWater(), max_depth_m=1200.0)
    pressure_pa = 1025.0 * GRAVITY_MPS2 * 1000.0
    expected_ml = P.hull_volume_l * 1e-3 * P.hull_compressibility_per_pa * pressure_pa * 1e6
    assert table.loss_at(np.array(1000.0)) == pytest.approx(expected_ml, rel=1e-9)


def test_buoyancy_of_rigid_hull_in_denser_water_and_thermal_contraction():
    rigid = dataclasses.replace(P, hull_compressibility_per_pa=0.0, hull_thermal_expansion_per_k=0.0)
    table = BuoyancyLossTable.from_seawater(rigid, ConstantWater(rho_gradient_per_m=0.005), max_depth_m=1200.0)
    rho0, rho = 1025.0, 1025.0 + 5.0
    # Denser water lifts a rigid hull: loss = -V0 (rho - rho0) / rho.
    assert table.loss_at(np.array(1000.0)) == pytest.approx(-P.hull_volume_l * 1e3 * (rho - rho0) / rho, rel=1e-9)
    thermal = dataclasses.replace(P, hull_compressibility_per_pa=0.0)
    table = BuoyancyLossTable.from_seawater(thermal, ConstantWater(temp_gradient_per_m=-0.02), max_depth_m=1200.0)
    # 20 K colder at 1000 m: the hull shrinks by V0 alpha 20 K.
    assert table.loss_at(np.array(1000.0)) == pytest.approx(
        P.hull_volume_l * 1e3 * P.hull_thermal_expansion_per_k * 20.0, rel=1e-9)


def test_default_stratification_gives_the_documented_loss():
    from ocean_env.seawater import StratifiedSeawater

    table = BuoyancyLossTable.from_seawater(P, StratifiedSeawater())
    assert 20.0 <= table.loss_at(np.array(500.0)) <= 60.0
    assert 60.0 <= table.loss_at(np.array(1000.0)) <= 110.0


# --- actuators -------------------------------------------------------------------------------

def test_actuators_follow_table1_slew_rates_and_bounds():
    plant = GliderPlant(P)
    state = plant.initial_state([0.0], [0.0], [0.0], depth_m=[300.0])
    command = PlantCommand(pitch_cmd_rad=np.array([math.radians(50.0)]), trim_cmd_ml=np.array([-30.0]),
                           heading_cmd_rad=np.array([0.0]), active=np.array([True]))
    result = plant.step(state, command)
    # 0.5 deg/s and 0.5 mL/s over 10 s: 5 deg and 5 mL per step at most.
    assert result.state.pitch_rad[0] - state.pitch_rad[0] == pytest.approx(math.radians(5.0), rel=1e-12)
    assert state.trim_ml[0] - result.state.trim_ml[0] == pytest.approx(5.0, rel=1e-12)
    assert result.diagnostics.pitch_clamped[0] and result.diagnostics.trim_clamped[0]
    final = run(plant, result.state, command, 20)
    assert final.pitch_rad[0] == pytest.approx(math.radians(35.0), abs=1e-12)
    assert final.trim_ml[0] == pytest.approx(0.0, abs=1e-12)


def test_in_bounds_command_is_not_marked_clamped_and_is_reached_exactly():
    plant = GliderPlant(P)
    state = plant.initial_state([0.0], [0.0], [0.0], depth_m=[300.0])
    command = PlantCommand(pitch_cmd_rad=np.array([math.radians(4.0)]), trim_cmd_ml=np.array([22.0]),
                           heading_cmd_rad=np.array([0.0]), active=np.array([True]))
    result = plant.step(state, command)
    assert not result.diagnostics.pitch_clamped[0] and not result.diagnostics.trim_clamped[0]
    assert result.state.pitch_rad[0] == pytest.approx(math.radians(4.0), abs=1e-15)
    assert result.state.trim_ml[0] == pytest.approx(22.0, abs=1e-12)


# --- kinematics over ground ---------------------------------------------------------------------

def test_ground_velocity_is_water_velocity_plus_current():
    plant = GliderPlant(P, current=UniformFlow(0.1, -0.2))
    state = plant.initial_state([0.0], [0.0], [0.0], depth_m=[300.0])
    end = run(plant, state, plant.nominal_command(1), 100)  # 1000 s, still mid-dive
    assert end.x_m[0] == pytest.approx((0.35 + 0.1) * 1000.0, rel=1e-9)
    assert end.y_m[0] == pytest.approx(-0.2 * 1000.0, rel=1e-9)
    assert np.allclose(plant.step(end, plant.nominal_command(1)).diagnostics.ground_velocity_mps[0], [0.45, -0.2])


def test_autopilot_holds_a_commanded_course():
    plant = GliderPlant(P)
    state = plant.initial_state([0.0], [0.0], [0.0], depth_m=[300.0])
    command = plant.nominal_command(1, heading_rad=math.radians(60.0))
    # The slow mode of the heading/speed block has a time constant near 100 s.
    end = run(plant, state, command, 150)
    assert end.heading_rad[0] == pytest.approx(math.radians(60.0), abs=1e-3)
    # Heading wraps into (-pi, pi].
    south_west = run(plant, state, plant.nominal_command(1, heading_rad=math.radians(-170.0)), 200)
    assert -math.pi < south_west.heading_rad[0] <= math.pi
    assert south_west.heading_rad[0] == pytest.approx(math.radians(-170.0), abs=1e-3)


# --- the dive cycle and energy --------------------------------------------------------------------

def test_sawtooth_between_surface_and_dive_depth():
    plant = GliderPlant(P)
    state = plant.initial_state([0.0], [0.0], [0.0])
    depths, phases = [], []
    for _ in range(4 * 360):  # 4 h
        state = plant.step(state, plant.nominal_command(1)).state
        depths.append(state.depth_m[0])
        phases.append(state.phase[0])
    depths = np.array(depths)
    # The engine reverses at 4 mL/s, so the glider sinks on for about a minute: under 15 m.
    assert depths.min() >= 0.0 and depths.max() <= P.dive_depth_m + 15.0
    assert depths.max() >= P.dive_depth_m
    assert CLIMB in phases and DIVE in phases
    # One dive to 1000 m at 0.169 m/s and the climb back take about 2 x 5900 s.
    reversals = np.count_nonzero(np.diff(np.array(phases)) != 0)
    assert 2 <= reversals <= 4


def test_energy_per_hour_in_the_papers_bands():
    from glider_plant.plant_check import energy_per_hour_kj
    from ocean_env.seawater import StratifiedSeawater

    table = BuoyancyLossTable.from_seawater(P, StratifiedSeawater())
    assert 4.5 <= energy_per_hour_kj(P, table, active=True) <= 5.0
    assert 2.5 <= energy_per_hour_kj(P, table, active=False) <= 3.0


def test_pump_energy_is_pressure_times_volume_over_efficiency():
    plant = GliderPlant(P, buoyancy=BuoyancyLossTable.none())
    state = plant.initial_state([0.0], [0.0], [0.0], depth_m=[P.dive_depth_m + 1.0])
    state = dataclasses.replace(state, phase=np.array([CLIMB], dtype=np.int8))
    result = plant.step(state, plant.nominal_command(1))
    pumped_ml = result.state.engine_ml[0] - state.engine_ml[0]
    assert pumped_ml == pytest.approx(P.inflection_pump_ml_per_s * 10.0, rel=1e-12)
    pressure = 1025.0 * GRAVITY_MPS2 * result.state.depth_m[0]
    assert result.diagnostics.pump_energy_j[0] == pytest.approx(pressure * pumped_ml * 1e-6 / P.pump_efficiency,
                                                                 rel=1e-9)
    # Letting oil back in at the surface costs nothing.
    top = dataclasses.replace(plant.initial_state([0.0], [0.0], [0.0], depth_m=[2.0]),
                              engine_ml=np.array([P.base_buoyancy_ml + 20.0]))
    assert plant.step(top, plant.nominal_command(1)).diagnostics.pump_energy_j[0] == 0.0


# --- vectorisation, determinism, bad input ------------------------------------------------------

def _fleet(plant, n):
    rng = np.random.default_rng(7)
    return plant.initial_state(rng.uniform(-100, 100, n), rng.uniform(-100, 100, n), rng.uniform(-3, 3, n),
                               depth_m=rng.uniform(0, 900, n))


def _commands(n, k):
    rng = np.random.default_rng(100 + k)
    return PlantCommand(pitch_cmd_rad=rng.uniform(0, 0.6, n), trim_cmd_ml=rng.uniform(0, 400, n),
                        heading_cmd_rad=rng.uniform(-3, 3, n), active=rng.random(n) < 0.5)


def test_fleet_step_equals_each_glider_alone():
    from ocean_env.seawater import StratifiedSeawater

    plant = GliderPlant(P, current=UniformFlow(0.05, 0.1),
                        buoyancy=BuoyancyLossTable.from_seawater(P, StratifiedSeawater()))
    fleet = _fleet(plant, 6)
    singles = [dataclasses.replace(fleet, **{f.name: getattr(fleet, f.name)[i:i + 1]
                                             for f in dataclasses.fields(fleet) if f.name != "t_s"})
               for i in range(6)]
    for k in range(30):
        cmd = _commands(6, k)
        fleet = plant.step(fleet, cmd).state
        singles = [plant.step(s, PlantCommand(*(np.asarray(getattr(cmd, f.name))[i:i + 1]
                                                for f in dataclasses.fields(cmd)))).state
                   for i, s in enumerate(singles)]
    for i, single in enumerate(singles):
        for name in ("x_m", "y_m", "depth_m", "heading_rad", "speed_mps", "energy_j"):
            assert getattr(single, name)[0] == getattr(fleet, name)[i], name


def test_same_inputs_give_identical_results():
    plant = GliderPlant(P, current=UniformFlow(0.1, 0.0))
    a = b = _fleet(plant, 4)
    for k in range(50):
        a = plant.step(a, _commands(4, k)).state
        b = plant.step(b, _commands(4, k)).state
    for f in dataclasses.fields(a):
        assert np.array_equal(getattr(a, f.name), getattr(b, f.name)), f.name


def test_compiled_kernel_equals_plain_python():
    from ocean_env.seawater import StratifiedSeawater

    plant = GliderPlant(P, current=UniformFlow(0.05, -0.1),
                        buoyancy=BuoyancyLossTable.from_seawater(P, StratifiedSeawater()))
    compiled = _fleet(plant, 3)
    reference = compiled
    original = kernel.step_kernel
    try:
        for k in range(20):
            cmd = _commands(3, k)
            compiled = plant.step(compiled, cmd).state
            import glider_plant.dynamics as dyn
            dyn.step_kernel = original.py_func
            reference = plant.step(reference, cmd).state
            dyn.step_kernel = original
    finally:
        import glider_plant.dynamics as dyn
        dyn.step_kernel = original
    for name in ("x_m", "y_m", "depth_m", "heading_rad", "speed_mps", "energy_j", "engine_ml"):
        assert np.allclose(getattr(compiled, name), getattr(reference, name), rtol=1e-12, atol=1e-9), name


@pytest.mark.parametrize("field", ["pitch_cmd_rad", "trim_cmd_ml", "heading_cmd_rad"])
@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_non_finite_command_is_refused_with_its_name(field, bad):
    plant = GliderPlant(P)
    state = plant.initial_state([0.0, 1.0], [0.0, 0.0], [0.0, 0.0])
    values = {f.name: np.array(getattr(plant.nominal_command(2), f.name)) for f in dataclasses.fields(PlantCommand)}
    values[field][1] = bad
    with pytest.raises(ValueError, match=rf"PlantCommand\.{field}\[1\]"):
        plant.step(state, PlantCommand(**values))


def test_wrong_shape_and_bad_current_are_refused():
    plant = GliderPlant(P)
    state = plant.initial_state([0.0, 1.0], [0.0, 0.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="shape"):
        plant.step(state, plant.nominal_command(3))
    bad_field = GliderPlant(P, current=UniformFlow(float("nan"), 0.0))
    with pytest.raises(ValueError, match="non-finite"):
        bad_field.initial_state([0.0], [0.0], [0.0])


@pytest.mark.parametrize("field, value", [("mass_kg", -1.0), ("pump_efficiency", 1.5), ("dive_depth_m", 1500.0),
                                          ("substeps_per_step", 0), ("drag_coefficient", float("nan"))])
def test_parameter_validation_names_the_field(field, value):
    with pytest.raises(ValueError, match=field.split("_")[0]):
        GliderPlant(dataclasses.replace(P, **{field: value}))


def test_underived_parameters_are_refused():
    with pytest.raises(ValueError, match="from_paper"):
        GliderPlant(GliderParameters())


def test_battery_fraction_falls_with_energy_drawn():
    plant = GliderPlant(P)
    state = plant.initial_state([0.0, 0.0], [0.0, 0.0], [0.0, 0.0])
    end = run(plant, state, plant.nominal_command(2), 360)
    fraction = plant.battery_fraction(end, initial_fraction=np.array([1.0, 0.5]))
    assert np.allclose(fraction, np.array([1.0, 0.5]) - end.energy_j / 10.8e6)
    drained = dataclasses.replace(end, energy_j=np.array([2.2e7, 2.2e7]))
    assert np.array_equal(plant.battery_fraction(drained), [0.0, 0.0])


def test_large_pitch_deviation_cannot_out_turn_the_autopilot():
    # Steady state: autopilot_gain sin(e) = forcing <= fraction * autopilot_gain, so |sin e| <= 0.3.
    plant = GliderPlant(P)
    state = plant.initial_state([0.0], [0.0], [0.0], depth_m=[200.0])
    command = dataclasses.replace(plant.nominal_command(1), pitch_cmd_rad=np.array([math.radians(35.0)]))
    headings = []
    for _ in range(360):
        state = plant.step(state, command).state
        headings.append(state.heading_rad[0])
    assert max(abs(h) for h in headings) <= math.asin(P.heading_forcing_fraction_of_autopilot) + 1e-6
    assert abs(headings[-1]) > math.radians(10.0)  # the coupling still acts


def test_heading_error_speeds_the_glider_up_only_a_little():
    # Without the saturation the identified coupling a21 would add tau a21 sin(e), 0.6 m/s at 45 deg.
    plant = GliderPlant(P)
    state = plant.initial_state([0.0], [0.0], [0.0], depth_m=[200.0])
    command = plant.nominal_command(1, heading_rad=math.radians(120.0))
    top = 0.0
    for _ in range(120):
        state = plant.step(state, command).state
        top = max(top, state.speed_mps[0])
    bound = 0.35 + P.speed_time_constant_s * P.speed_heading_coupling_mps2 * P.speed_coupling_error_scale
    assert top <= bound + 0.01
