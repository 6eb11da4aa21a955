"""RUI (Eq. 40) and the adaptive weight eta (Eq. 42)."""

import math

import numpy as np
import pytest

from glider_dmpc.rui import RuiParameters, evaluate_rui, rui_value, weight_scale_eta


def test_rui_known_values():
    # 1500 m and 0.25 m/s: 0.6 * 0.25 + 0.4 * 0.5 = 0.35.
    assert rui_value(1500.0, 0.25) == pytest.approx(0.35)
    assert rui_value(-1500.0, 0.25) == pytest.approx(0.35)
    assert rui_value(0.0, 0.0) == 0.0
    # Beyond e_max and V_max each term is clipped to 1.
    assert rui_value(9000.0, 2.0) == pytest.approx(1.0)
    assert rui_value(3000.0, 0.0) == pytest.approx(0.6)
    # The threshold 0.7 at the maximum current needs |e_p| >= 3000 sqrt(0.5) = 2121 m (reading notes).
    assert rui_value(2121.0, 0.5) < 0.7 <= rui_value(2122.0, 0.5)


def test_rui_bounds_random():
    rng = np.random.default_rng(2)
    psi = rui_value(rng.normal(0, 5000, 10000), rng.uniform(0, 3, 10000))
    assert np.all(psi >= 0.0) and np.all(psi <= 1.0)


def test_eta_values_and_bounds():
    p = RuiParameters()
    assert weight_scale_eta(0.7) == pytest.approx(2.0)
    assert weight_scale_eta(0.7 + 0.15) == pytest.approx(1 + 2 / (1 + math.exp(-1)))
    assert weight_scale_eta(0.0) == pytest.approx(1 + 2 / (1 + math.exp(0.7 / 0.15)))
    psi = np.linspace(-1e6, 1e6, 10001)
    eta = weight_scale_eta(psi, p)
    assert np.all(np.isfinite(eta)) and np.all(eta >= 1.0) and np.all(eta <= 3.0)
    assert np.all(np.diff(weight_scale_eta(np.linspace(0, 1, 1001))) > 0)


def test_evaluation_and_validation():
    ev = evaluate_rui(2400.0, 0.45)
    assert ev.error_term == pytest.approx(0.64) and ev.current_term == pytest.approx(0.9)
    assert ev.rui == pytest.approx(0.6 * 0.64 + 0.4 * 0.9) and ev.urgent
    with pytest.raises(ValueError):
        RuiParameters(error_weight=0.5, current_weight=0.4)
    with pytest.raises(ValueError):
        RuiParameters(error_max_m=0.0)
    with pytest.raises(ValueError):
        RuiParameters(weight_width=-0.1)
    with pytest.raises(ValueError):
        rui_value(float("nan"), 0.1)
    RuiParameters(error_weight=0.3, current_weight=0.7)  # the paper's grid corner is allowed
