"""ADRC baseline: fal(), ESO stability/convergence, closed loops, limits."""

import math

import numpy as np
import pytest

from glider_dmpc.adrc import (AdrcConfig, AdrcController, AdrcParameters, fal, fhan, nominal_input_gains,
                              propagate_observers)
from glider_dmpc.command import CommandLimits


def test_fal_closed_form():
    # Hand-computed: inside |e| <= delta, e / delta^(1 - alpha); outside |e|^alpha sign(e).
    assert fal(0.25, 0.5, 0.5) == pytest.approx(0.25 / math.sqrt(0.5))
    assert fal(-0.1, 0.75, 0.5) == pytest.approx(-0.1 / 0.5 ** 0.25)
    assert fal(2.0, 0.5, 0.5) == pytest.approx(math.sqrt(2.0))
    assert fal(-4.0, 0.5, 0.5) == pytest.approx(-2.0)
    assert fal(8.0, 1.5, 0.5) == pytest.approx(8.0 ** 1.5)
    assert fal(0.0, 0.5, 0.5) == 0.0
    # Continuous at the edge of the linear region.
    for alpha in (0.25, 0.5, 0.75, 1.5):
        assert fal(0.5 - 1e-12, alpha, 0.5) == pytest.approx(fal(0.5 + 1e-12, alpha, 0.5), abs=1e-9)
    e = np.linspace(-5, 5, 1001)
    np.testing.assert_allclose(fal(e, 1.0, 0.5), e)  # alpha = 1 is the identity


def test_fhan_bounded_and_td_tracks_a_step():
    x = np.random.default_rng(0).normal(0, 100, (2, 1000))
    assert np.all(np.abs(fhan(x[0], x[1], 100.0, 0.01)) <= 100.0 + 1e-9)
    # TD alone (ESO unused) towards a unit step: reaches it, with a rate near zero at the end.
    p = AdrcParameters(time_scale_s=1.0)
    _, td, _ = propagate_observers(np.zeros((1, 3)), np.zeros((1, 2)), np.zeros(1), np.zeros(1), np.ones(1),
                                   np.ones(1), np.zeros(1), 2.0, p)
    assert td[0, 0] == pytest.approx(1.0, abs=1e-3) and abs(td[0, 1]) < 1e-2


def test_eso_stability_check_and_independent_decay():
    p = AdrcParameters()
    assert p.eso_spectral_radius() < 1.0
    # Independent check: iterate the Euler error recursion and watch it decay.
    e = np.array([1.0, -3.0, 10.0])
    h = p.integration_step
    for _ in range(5000):
        e = e + h * np.array([-p.eso_beta1 * e[0] + e[1], -p.eso_beta2 * e[0] + e[2], -p.eso_beta3 * e[0]])
    assert np.max(np.abs(e)) < 1e-10
    with pytest.raises(ValueError):
        AdrcParameters(integration_step=0.011)  # Euler diverges for the -197.5 pole


def _eso_on_double_integrator(time_scale_s):
    p = AdrcParameters(time_scale_s=time_scale_s)
    d, b0 = 0.4, p.control_gain_b0
    # Double integrator y'' = d + b0 u in normalised time, u piecewise constant per 10 s
    # control step, simulated exactly (independent of the observer's Euler scheme).
    dt_n = 10.0 / time_scale_s
    y, ydot = 0.0, 0.0
    eso = np.zeros((1, 3))
    td = np.zeros((1, 2))
    steps = int(round(40.0 / dt_n))
    for k in range(steps):
        u = 0.3 * math.sin(0.7 * k * dt_n)
        acc = d + b0 * u
        y_new = y + ydot * dt_n + 0.5 * acc * dt_n ** 2
        ydot = ydot + acc * dt_n
        eso, td, _ = propagate_observers(eso, td, np.array([y]), np.array([y_new]), np.zeros(1), np.zeros(1),
                                         np.array([u]), dt_n, p)
        y = y_new
    return eso[0], d, y, ydot


def test_eso_converges_to_constant_disturbance():
    z, d, y, ydot = _eso_on_double_integrator(100.0)
    assert z[2] == pytest.approx(d, abs=0.02)
    assert z[1] == pytest.approx(ydot, abs=0.02 * max(1.0, abs(ydot)))
    assert z[0] == pytest.approx(y, abs=1e-3 * max(1.0, abs(y)))


def test_literal_time_scale_cannot_see_the_disturbance():
    # Why the time scale: with 1 s per normalised unit the ESO settles inside every 10 s
    # interval between fixes, sees no acceleration there and misreads the disturbance.
    z, d, _, _ = _eso_on_double_integrator(1.0)
    assert abs(z[2] - d) > 0.5 * d


def _lateral_loop(cross_current_mps, slot_cross_m, duration_s=6000.0):
    """Autopilot (first-order lag of the course) + kinematics; the slot steps across the track."""
    ka = nominal_input_gains()[0] / 0.35
    ctrl = AdrcController()
    x, y, psi = 0.0, 0.0, 0.0
    errors = []
    for k in range(int(duration_s / 10.0)):
        t = 10.0 * k
        slot_x = 0.35 * t
        out = ctrl.step(t, x, y, slot_x, slot_cross_m, 0.0)
        hc = out.command.heading_cmd_rad
        for _ in range(20):
            h = 0.5
            psi += h * ka * (hc - psi)
            x += h * 0.35 * math.cos(psi)
            y += h * (0.35 * math.sin(psi) + cross_current_mps)
        errors.append(slot_cross_m - y)
    return np.array(errors)


def test_closed_loop_tracks_a_step():
    err = _lateral_loop(0.0, 300.0)
    assert err[0] > 290.0
    assert np.max(np.abs(err[-100:])) < 3.0           # settles on the slot
    assert np.min(err) > -0.25 * 300.0                 # overshoot under 25 %
    # With a constant cross current the error stays bounded; c = 0.9 leaves a small residual.
    err = _lateral_loop(0.15, 300.0)
    assert np.max(np.abs(err[-100:])) < 40.0
    assert np.ptp(err[-100:]) < 1.0


def test_outputs_within_limits_random_inputs():
    rng = np.random.default_rng(5)
    limits = CommandLimits()
    cfg = AdrcConfig()
    for trial in range(20):
        ctrl = AdrcController(cfg)
        t = 0.0
        for k in range(300):
            t += rng.choice([10.0, 10.0, 0.5, 37.0, 900.0])
            scale = 10.0 ** rng.uniform(0, 5)
            out = ctrl.step(t, *rng.normal(0, scale, 4), rng.uniform(-10, 10))
            c = out.command
            assert c.within(limits)
            assert math.isfinite(c.heading_cmd_rad) and -math.pi < c.heading_cmd_rad <= math.pi
            assert np.all(np.isfinite(out.diagnostics.eso))
    with pytest.raises(ValueError):
        ctrl.step(t + 10.0, float("nan"), 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError):
        ctrl.step(t, 0.0, 0.0, 0.0, 0.0, 0.0)  # time must increase


def test_channel_mapping_signs():
    ctrl = AdrcController()
    # Slot to the left of an eastward track and ahead: turn left, more buoyancy (faster).
    out = ctrl.step(0.0, 0.0, 0.0, 200.0, 200.0, 0.0)
    assert out.command.heading_cmd_rad > 0.0
    assert out.command.buoyancy_cmd_ml > 20.0
    assert out.command.pitch_cmd_rad == pytest.approx(math.radians(3.0))
    ctrl = AdrcController()
    out = ctrl.step(0.0, 0.0, 0.0, -200.0, -200.0, 0.0)
    assert out.command.heading_cmd_rad < 0.0 and out.command.buoyancy_cmd_ml < 20.0
