"""Prediction model and LQR terminal ingredients against the paper's printed numbers."""

import numpy as np
import pytest

from glider_dmpc.prediction_model import ModelSource, prediction_model, terminal_ingredients


def test_terminal_weight_reproduces_printed_entries():
    model = prediction_model('printed')
    term = terminal_ingredients(model, np.diag([12.0, 12.0, 6.0]), np.diag([0.08, 0.08]))
    # Paper, Section 3.4: P[0,0] = 24.03, P[0,3] = 115.8, P[3,3] = 1115.
    for (i, j), printed in {(0, 0): 24.03, (0, 3): 115.8, (3, 3): 1115.0}.items():
        assert term.p[i, j] == pytest.approx(printed, rel=0.01)
    np.testing.assert_allclose(term.p, term.p.T)


def test_gain_is_schur_stable_and_satisfies_riccati():
    model = prediction_model()
    term = terminal_ingredients(model)
    a_k = model.ad + model.bd @ term.k
    assert np.max(np.abs(np.linalg.eigvals(a_k))) < 1.0
    # Independent check of the DARE fixed point with the gain eliminated (u = K x):
    # P = Q + K'RK + A_K' P A_K for the optimal K.
    q = model.c.T @ np.diag([12.0, 12.0, 6.0]) @ model.c
    r = np.diag([0.08, 0.08])
    np.testing.assert_allclose(q + term.k.T @ r @ term.k + a_k.T @ term.p @ a_k, term.p, rtol=1e-8, atol=1e-8)
    # Minus sign folded in: the paper's printed formula gives -K.
    k_paper_formula = np.linalg.solve(r + model.bd.T @ term.p @ model.bd, model.bd.T @ term.p @ model.ad)
    np.testing.assert_allclose(term.k, -k_paper_formula)


def test_nominal_point_and_units():
    model = prediction_model()
    np.testing.assert_allclose(model.x_nominal, [0, 0, 0, 0.35])
    np.testing.assert_allclose(model.u_nominal, [np.deg2rad(3.0), 0.020])
    assert model.sampling_time_s == 10.0
    assert model.source is ModelSource.PRINTED
    # 10 deg of pitch turns the heading by about 8 deg in one step (reading notes).
    assert np.rad2deg(model.step(np.zeros(4), np.array([np.deg2rad(10.0), 0.0]))[2]) == pytest.approx(7.83, abs=0.01)


def test_plant_source_replaces_only_position_rows():
    printed = prediction_model('printed')
    plant = prediction_model('plant')
    assert plant.source is ModelSource.PLANT
    np.testing.assert_array_equal(plant.ad[2:], printed.ad[2:])
    np.testing.assert_array_equal(plant.bd[2:], printed.bd[2:])
    # The plant's ZOH along-track speed sensitivity is ~10 % below the printed 9.61 (reading notes).
    assert 8.0 < plant.ad[0, 3] < 9.3
    assert np.max(np.abs(np.linalg.eigvals(terminal_ingredients(plant).a_k))) < 1.0


def test_rejects_bad_source():
    with pytest.raises(ValueError):
        prediction_model('guessed')
