"""The composed controller in closed loop with the real plant (glider_plant), one glider leading.

Oracles: the geometry of the task (a track line, a known uniform current) and the
mode rules; not the controller's own predictions.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from glider_dmpc.controller import (AdrcFormationController, FormationController, MissionPlan, OwnFix,
                                    SharedTrajectory, adrc_config, conventional_mpc_config, enhanced_dmpc_config,
                                    make_controller)
from glider_dmpc.modes import Mode
from glider_plant.dynamics import GliderPlant, PlantCommand
from glider_plant.parameters import GliderParameters
from ocean_env.silent_zones import SilentZone

PARAMS = GliderParameters.from_paper()


class Uniform:
    def __init__(self, east, north):
        self.east, self.north = east, north

    def velocity(self, x, y, depth, t):
        out = np.zeros(np.shape(x) + (3,))
        out[..., 0], out[..., 1] = self.east, self.north
        return out


def fly_leader(config, hours=2.0, current=(0.0, 0.12), zones=()):
    plant = GliderPlant(PARAMS, current=Uniform(*current))
    state = plant.initial_state([0.0], [0.0], [0.0])
    plan = MissionPlan((0.0, 0.0), 0.0, np.zeros((1, 2)), silent_zones=zones)
    controller = make_controller(plan, config)
    log = []
    for k in range(int(hours * 360)):
        fix = OwnFix(state.t_s, k, state.x_m[0], state.y_m[0], state.heading_rad[0], state.speed_mps[0],
                     state.pitch_rad[0], state.trim_ml[0])
        out = controller.step(fix, 0, None)
        log.append((state.t_s, state.x_m[0], state.y_m[0], out))
        command = PlantCommand(np.array([out.command.pitch_cmd_rad]), np.array([out.command.buoyancy_cmd_ml]),
                               np.array([out.command.heading_cmd_rad]), np.array([out.mode != Mode.DORMANT]))
        state = plant.step(state, command).state
    return log


def test_precompensated_leader_holds_the_track_in_a_cross_current():
    log = fly_leader(enhanced_dmpc_config())
    cross = np.array([y for _, _, y, _ in log[-180:]])
    # Measured: mostly within millimetres; up to about 18 m while the engine reverses at the
    # ends of a dive (speed through water collapses there for a minute or two).
    assert np.median(np.abs(cross)) < 1.0 and np.max(np.abs(cross)) < 30.0, np.max(np.abs(cross))
    # Its own drift estimate finds the true current.
    assert np.allclose(log[-1][3].current_estimate_mps, [0.0, 0.12], atol=0.005)
    # Crab into the current: -asin(0.12 / 0.35) for a current at 90 deg to the track.
    assert log[-1][3].command.crab_angle_rad == pytest.approx(-math.asin(0.12 / 0.35), abs=0.02)


def test_conventional_mpc_leader_keeps_an_offset_without_precompensation():
    log = fly_leader(conventional_mpc_config())
    cross = np.array([y for _, _, y, _ in log[-180:]])
    # Line of sight alone balances the cross current only with a standing offset.
    assert np.mean(cross) > 50.0


def test_commands_always_within_table1_limits_and_finite():
    for config in (enhanced_dmpc_config(), conventional_mpc_config(), adrc_config()):
        for _, _, _, out in fly_leader(config, hours=1.0, current=(0.2, -0.25)):
            c = out.command
            assert 0.0 <= c.pitch_cmd_rad <= math.radians(35.0) + 1e-12
            assert 0.0 <= c.buoyancy_cmd_ml <= 400.0
            assert -math.pi < c.heading_cmd_rad <= math.pi
            assert np.all(np.isfinite(out.predicted_positions_m))
            assert out.predicted_positions_m.shape == (21, 2)


def test_dormant_inside_the_silent_zone_and_active_after_it():
    zone = SilentZone("zone", 600.0, 1400.0)
    log = fly_leader(enhanced_dmpc_config(), hours=1.5, current=(0.0, 0.05), zones=(zone,))
    inside = [out.mode for _, x, _, out in log if 700.0 < x < 1300.0]
    after = [out.mode for _, x, _, out in log if x > 1500.0]
    assert inside and all(m in (Mode.DORMANT, Mode.TRANSITION) for m in inside)
    assert Mode.DORMANT in inside
    assert after and after[-1] == Mode.ACTIVE
    # No optimisation while dormant.
    assert all(out.solver_status == 0 for _, x, _, out in log if 800.0 < x < 1200.0 and out.mode == Mode.DORMANT)


def test_shared_trajectory_extrapolates_beyond_its_horizon():
    traj = SharedTrajectory(0, 10, np.array([[0.0, 0.0], [3.0, 1.0], [6.0, 2.0]]), 10.0)
    assert np.array_equal(traj.position_at(11), [3.0, 1.0])
    assert np.array_equal(traj.position_at(15), [15.0, 5.0])
    assert np.array_equal(traj.position_at(5), [0.0, 0.0])
    with pytest.raises(ValueError):
        SharedTrajectory(0, 0, np.array([[np.nan, 0.0]]), 10.0)


def fly_pair(config, hours=3.0, current=(0.0, 0.12)):
    """Leader 0 on the track, follower 1 starting 450 m from its slot (400 m back, 400 m left)."""
    plant = GliderPlant(PARAMS, current=Uniform(*current))
    offsets = np.array([[0.0, 0.0], [-400.0, 400.0]])
    state = plant.initial_state([0.0, -600.0], [0.0, 0.0], [0.0, 0.0])
    controllers = [make_controller(MissionPlan((0.0, 0.0), 0.0, offsets, own_index=i), config) for i in range(2)]
    shared = None
    errors = []
    for k in range(int(hours * 360)):
        outs = [c.step(OwnFix(state.t_s, k, state.x_m[i], state.y_m[i], state.heading_rad[i], state.speed_mps[i],
                              state.pitch_rad[i], state.trim_ml[i]), 0, shared)
                for i, c in enumerate(controllers)]
        # What the comms channel delivers: the leader's prediction of this step, used at the next.
        shared = SharedTrajectory(0, k, outs[0].predicted_positions_m, 10.0)
        command = PlantCommand(*(np.array([getattr(o.command, name) for o in outs])
                                 for name in ("pitch_cmd_rad", "buoyancy_cmd_ml", "heading_cmd_rad")),
                               np.array([True, True]))
        state = plant.step(state, command).state
        errors.append((state.x_m[1] - (state.x_m[0] - 400.0), state.y_m[1] - (state.y_m[0] + 400.0)))
    return np.array(errors), outs


def test_follower_reaches_its_slot_behind_the_leader():
    errors, outs = fly_pair(enhanced_dmpc_config())
    assert np.hypot(*errors[0]) > 300.0
    last_hour = np.hypot(errors[-360:, 0], errors[-360:, 1])
    # Measured: within 10 m of the slot after about 1 h, then within centimetres but for
    # brief excursions at the dive's turns.
    assert np.median(last_hour) < 2.0 and np.max(last_hour) < 30.0, (np.median(last_hour), np.max(last_hour))
    assert outs[1].reference_age_steps == 1


def test_adrc_behind_the_same_interface():
    plan = MissionPlan((0.0, 0.0), 0.0, np.zeros((1, 2)))
    assert isinstance(make_controller(plan, adrc_config()), AdrcFormationController)
    assert type(make_controller(plan, enhanced_dmpc_config())) is FormationController
    with pytest.raises(ValueError, match="law"):
        make_controller(plan, adrc_config(law="pid"))
    errors, outs = fly_pair(adrc_config(), hours=3.0)
    # The ADRC follower closes on its slot too (its c = 0.9 leaves a residual).
    assert np.hypot(*errors[-1]) < 0.5 * np.hypot(*errors[0])
    assert all(o.solver_status == 0 for o in outs)


def test_tube_tightening_switch_tightens_the_qp_bounds():
    plan = MissionPlan((0.0, 0.0), 0.0, np.zeros((1, 2)))
    plain = make_controller(plan, enhanced_dmpc_config())
    tight = make_controller(plan, enhanced_dmpc_config(
        features=dataclasses.replace(enhanced_dmpc_config().features, tube_tightening=True)))
    assert np.all(plain.mpc.tightening.input_margin == 0.0)
    assert np.all(tight.mpc.tightening.input_margin > 0.0)
    log = fly_leader(dataclasses.replace(enhanced_dmpc_config(), features=tight.config.features), hours=1.0)
    # The nominal trim (20 mL) lies inside the 50 mL margin: the margins apply only as far as
    # the increments can reach them, so every step solves and the input climbs into the box.
    assert all(out.solver_status == 1 for _, _, _, out in log)
    margin_ml = 1000.0 * tight.mpc.tightening.input_margin[1]
    late = [out.command.buoyancy_cmd_ml for _, _, _, out in log[20:]]
    assert margin_ml > 20.0 and min(late) >= margin_ml - 1e-6
    assert log[0][3].command.buoyancy_cmd_ml == pytest.approx(25.0)  # 5 mL per step towards the box


def test_blackout_uses_the_last_prediction_with_its_age():
    plant = GliderPlant(PARAMS, current=Uniform(0.0, 0.05))
    offsets = np.array([[0.0, 0.0], [-400.0, 400.0]])
    state = plant.initial_state([0.0, -400.0], [0.0, 400.0], [0.0, 0.0])
    controllers = [make_controller(MissionPlan((0.0, 0.0), 0.0, offsets, own_index=i), enhanced_dmpc_config())
                   for i in range(2)]
    delivered = None
    ages = []
    for k in range(120):
        outs = [c.step(OwnFix(state.t_s, k, state.x_m[i], state.y_m[i], state.heading_rad[i], state.speed_mps[i],
                              state.pitch_rad[i], state.trim_ml[i]), 0, delivered)
                for i, c in enumerate(controllers)]
        ages.append(outs[1].reference_age_steps)
        # Steps 40..79: a blackout, nothing new is delivered.
        if not 40 <= k < 80:
            delivered = SharedTrajectory(0, k, outs[0].predicted_positions_m, 10.0)
        command = PlantCommand(*(np.array([getattr(o.command, name) for o in outs])
                                 for name in ("pitch_cmd_rad", "buoyancy_cmd_ml", "heading_cmd_rad")),
                               np.array([True, True]))
        state = plant.step(state, command).state
    assert ages[0] == -1 and ages[1] == 1
    # During the blackout the age grows by one per step, past the 20-step horizon.
    assert ages[40:81] == list(range(1, 42))
    assert ages[-1] == 1
    slot_error = math.hypot(state.x_m[1] - (state.x_m[0] - 400.0), state.y_m[1] - (state.y_m[0] + 400.0))
    assert slot_error < 50.0


def test_positions_at_equals_position_at_step_by_step():
    # The vectorised lookup the controller uses against the one-step definition, including steps
    # before the prediction (clamped), inside it and beyond it (extrapolated at the last velocity).
    rng = np.random.default_rng(1)
    for length in (1, 2, 5, 21):
        traj = SharedTrajectory(0, 100, rng.normal(size=(length, 2)), 10.0)
        for first in (95, 100, 110, 130):
            expected = np.array([traj.position_at(first + j) for j in range(21)])
            np.testing.assert_array_equal(traj.positions_at(first, 21), expected)
