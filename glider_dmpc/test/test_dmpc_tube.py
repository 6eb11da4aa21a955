"""Tube tightening: RPI invariance (LP membership and support functions), non-emptiness, W -> 0."""

import numpy as np
import pytest
import scipy.optimize

from glider_dmpc.observer import DisturbanceObserver
from glider_dmpc.prediction_model import prediction_model, terminal_ingredients
from glider_dmpc.qp import MpcLimits
from glider_dmpc.tube import (DEFAULT_DISTURBANCE_RATE_BOUND, rpi_outer_approximation, tightened_bounds_nonempty,
                              tube_tightening)


@pytest.fixture(scope='module')
def setup():
    model = prediction_model()
    term = terminal_ingredients(model)
    w = DisturbanceObserver(model).componentwise_bound(DEFAULT_DISTURBANCE_RATE_BOUND)
    return model, term, w


def in_zonotope(generators, point):
    """LP oracle: is point = G lam for some |lam|_inf <= 1?"""
    n_g = generators.shape[1]
    res = scipy.optimize.linprog(np.zeros(n_g), A_eq=generators, b_eq=point, bounds=[(-1.0, 1.0)] * n_g,
                                 method='highs')
    return res.status == 0


def test_rpi_is_invariant_on_sampled_vertices(setup):
    _model, term, w = setup
    rpi, _ = tube_tightening(term, w)
    a_k = term.a_k
    rng = np.random.default_rng(0)
    # Vertices of A_K Z + W: A_K G sigma + diag(w) tau for sign vectors sigma, tau.
    for _ in range(40):
        sigma = rng.choice([-1.0, 1.0], rpi.generators.shape[1])
        tau = rng.choice([-1.0, 1.0], 4)
        point = a_k @ rpi.generators @ sigma + w * tau
        assert in_zonotope(rpi.generators, point)
    # And a point well outside is rejected (the oracle can fail).
    assert not in_zonotope(rpi.generators, 3.0 * rpi.box_half_widths)


def test_rpi_support_function_inequality(setup):
    _model, term, w = setup
    rpi, _ = tube_tightening(term, w)
    rng = np.random.default_rng(1)
    dirs = np.vstack([np.eye(4), rng.normal(size=(500, 4))])
    for c in dirs:
        # h_{A Z + W}(c) = h_Z(A'c) + h_W(c), computed from explicit sums of A^i (loop, not the module).
        h_z = lambda v: sum(np.abs(v @ np.linalg.matrix_power(term.a_k, i)) @ w for i in range(rpi.s)) / (1 - rpi.alpha)
        assert h_z(term.a_k.T @ c) + np.abs(c) @ w <= h_z(c) * (1 + 1e-12)
        assert rpi.support(c) == pytest.approx(h_z(c), rel=1e-12)


def test_tightening_nonempty_for_default_w(setup):
    _model, term, w = setup
    _, tight = tube_tightening(term, w)
    assert np.all(tight.input_margin > 0) and np.all(tight.output_margin > 0)
    assert tightened_bounds_nonempty(MpcLimits(), tight)
    print('default W', w, 'margins: psi %.3f deg, v %.4f m/s, theta %.3f deg, dB %.1f mL' % (
        np.rad2deg(tight.output_margin[0]), tight.output_margin[1], np.rad2deg(tight.input_margin[0]),
        tight.input_margin[1] * 1e3))


def test_margins_shrink_to_zero_with_w(setup):
    _model, term, w = setup
    prev = None
    for scale in (1.0, 0.1, 0.01, 1e-4):
        _, tight = tube_tightening(term, w * scale)
        margins = np.r_[tight.input_margin, tight.output_margin]
        if prev is not None:
            np.testing.assert_allclose(margins, prev * scale / prev_scale, rtol=1e-9)  # linear in W
        prev, prev_scale = margins, scale
    _, tight0 = tube_tightening(term, np.zeros(4))
    assert np.all(tight0.input_margin == 0) and np.all(tight0.output_margin == 0)


def test_large_w_makes_tightening_empty(setup):
    _model, term, w = setup
    _, tight = tube_tightening(term, 20 * w)
    assert not tightened_bounds_nonempty(MpcLimits(), tight)


def test_rejects_unstable_closed_loop():
    with pytest.raises(ValueError):
        rpi_outer_approximation(np.diag([1.01, 0.5, 0.5, 0.5]), np.ones(4), s_max=200)
