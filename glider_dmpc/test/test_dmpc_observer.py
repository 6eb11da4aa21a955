"""Disturbance observer (Eqs. 29-33) on the linear model with known disturbances."""

import numpy as np
import pytest

from glider_dmpc.observer import DisturbanceObserver, ObserverState, current_velocity_estimate
from glider_dmpc.prediction_model import prediction_model


@pytest.fixture(scope='module')
def model():
    return prediction_model()


def run(model, disturbance, steps, rng):
    """Plant x(k) = Ad x(k-1) + Bd u(k-1) + d(k); returns the true d and the estimates per step."""
    obs = DisturbanceObserver(model)
    state = ObserverState()
    x = np.zeros(4)
    truth, est = [], []
    for k in range(steps):
        u = rng.uniform([-0.05, -0.02], [0.2, 0.1])  # any applied input: the observer must not care
        state = obs.update(state, x, u)  # x(k) measured, u(k) about to be applied
        truth.append(disturbance(k))
        est.append(state.d_hat.copy())
        x = model.ad @ x + model.bd @ u + disturbance(k + 1)
    return obs, np.array(truth), np.array(est)


def test_converges_on_constant_disturbance(model):
    d = np.array([0.8, -1.2, 0.004, -0.002])
    obs, truth, est = run(model, lambda k: d, 80, np.random.default_rng(0))
    np.testing.assert_allclose(est[-1], d, rtol=1e-6)
    # Geometric rate (1 - l_i) per component after the first (storing) update.
    err = np.abs(est - truth)
    for i, l in enumerate([0.3, 0.3, 0.2, 0.2]):
        assert err[11, i] <= (1 - l) ** 10 * np.abs(d[i]) * (1 + 1e-9)


def test_slowly_varying_disturbance_stays_within_eq33_bound(model):
    # Sinusoids with a known per-step change bound.
    amp = np.array([1.0, 0.7, 0.01, 0.003])
    omega = np.array([0.01, 0.013, 0.02, 0.017])  # rad per step
    dist = lambda k: amp * np.sin(omega * k + 0.3)
    delta_max = float(np.linalg.norm(amp * omega))  # ||d(k) - d(k-1)||_2 <= sum of |amp| |omega|
    obs, truth, est = run(model, dist, 2000, np.random.default_rng(1))
    rho = np.max(np.abs(np.linalg.eigvals(np.eye(4) - np.diag([0.3, 0.3, 0.2, 0.2]))))
    bound = delta_max / (1 - rho)
    assert obs.uub_bound(delta_max) == pytest.approx(bound)
    err = np.linalg.norm(truth - est, axis=1)
    assert np.all(err[100:] <= bound)
    # Not vacuous: the error is a sizeable fraction of the bound.
    assert err[100:].max() > 0.1 * bound
    # Componentwise bound delta_i / l_i holds too.
    comp = obs.componentwise_bound(amp * omega)
    assert np.all(np.abs(truth - est)[100:] <= comp)


def test_non_finite_measurement_holds_estimate(model):
    obs = DisturbanceObserver(model)
    s = obs.update(ObserverState(), np.zeros(4), np.zeros(2))
    s = obs.update(s, np.array([1.0, 0, 0, 0]), np.zeros(2))
    s2 = obs.update(s, np.array([np.nan, 0, 0, 0]), np.zeros(2))
    assert not s2.last_update_ok
    np.testing.assert_array_equal(s2.d_hat, s.d_hat)


def test_rejects_gain_without_contraction(model):
    with pytest.raises(ValueError):
        DisturbanceObserver(model, gain=np.diag([0.3, 0.3, 2.5, 0.2]))


def test_current_velocity_estimate_rotates_frame():
    d_hat = np.array([1.0, 2.0, 0.0, 0.0])  # m per 10 s step in the course frame
    np.testing.assert_allclose(current_velocity_estimate(d_hat, 10.0), [0.1, 0.2])
    # Course frame pointing north (ENU yaw 90 deg): frame x is north, frame y is west.
    np.testing.assert_allclose(current_velocity_estimate(d_hat, 10.0, np.pi / 2), [-0.2, 0.1], atol=1e-12)
