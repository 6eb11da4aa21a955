"""Condensed MPC QP against independent oracles (simulation-built matrices, numpy solve, Clarabel).

Clarabel (an interior-point conic solver) is the constrained oracle. quadprog was tried
first and is not accurate enough here: on this Hessian (condition number ~4e7) it
returned points with a visibly higher cost (off by up to 5e-3 rad) than both backends
and Clarabel, which agree to 1e-12.
"""

import clarabel
import numpy as np
import pytest
import scipy.sparse

from glider_dmpc.prediction_model import prediction_model
from glider_dmpc.qp import (DaqpBackend, LinearMpc, MpcConfig, MpcLimits, OsqpBackend, Preconditioning,
                            SolverStatus, Tightening)

NP, NC = 20, 5
Q = np.diag([12.0, 12.0, 6.0])
R = np.diag([0.08, 0.08])
BACKENDS = ['osqp', 'daqp']


def simulate(model, x0, u_prev, du, d):
    """Plain loop: inputs held after Nc, returns states x_0..x_Np (Np+1, 4) and inputs (Np, 2)."""
    du = du.reshape(NC, 2)
    xs, us = [x0], []
    u = u_prev.copy()
    for i in range(NP):
        if i < NC:
            u = u + du[i]
        us.append(u.copy())
        xs.append(model.ad @ xs[-1] + model.bd @ u + d)
    return np.array(xs), np.array(us)


def oracle_qp(model, p, x0, u_prev, r, x_term, eta, d):
    """Cost 1/2 z'Hz + g'z in du by finite columns of the simulator (exact: the map is affine)."""
    base_x, base_u = simulate(model, x0, u_prev, np.zeros(2 * NC), d)
    cols_x, cols_u = [], []
    for j in range(2 * NC):
        e = np.zeros(2 * NC)
        e[j] = 1.0
        xs, us = simulate(model, x0, u_prev, e, d)
        cols_x.append((xs - base_x)[1:])
        cols_u.append(us - base_u)
    sx = np.stack(cols_x, axis=-1)  # (Np, 4, 2Nc)
    su = np.stack(cols_u, axis=-1)  # (Np, 2, 2Nc)
    h = np.zeros((2 * NC, 2 * NC))
    g = np.zeros(2 * NC)
    for i in range(NP):
        sy = model.c @ sx[i]
        ey = model.c @ base_x[i + 1] - r[i]
        h += 2 * eta * sy.T @ Q @ sy
        g += 2 * eta * sy.T @ Q @ ey
    h += 2 * np.kron(np.eye(NC), R)
    st = sx[-1]
    et = base_x[-1] - x_term
    h += 2 * st.T @ p @ st
    g += 2 * st.T @ p @ et
    return h, g, base_x, base_u, sx, su


def oracle_constraints(model, limits, base_x, base_u, sx, su, tightening=Tightening()):
    """Rows G z <= h from the simulated maps, in physical units."""
    du_max = np.minimum([limits.pitch_increment_max_rad, limits.buoyancy_increment_max_l],
                        [limits.pitch_slew_rad_per_s * 10.0, limits.buoyancy_slew_l_per_s * 10.0])
    rows, rhs = [], []
    for j in range(2 * NC):
        e = np.zeros(2 * NC)
        e[j] = 1.0
        rows += [e, -e]
        rhs += [du_max[j % 2], du_max[j % 2]]
    u_lo = np.array([limits.pitch_min_rad, limits.buoyancy_min_l]) - model.u_nominal + tightening.input_margin
    u_hi = np.array([limits.pitch_max_rad, limits.buoyancy_max_l]) - model.u_nominal - tightening.input_margin
    for i in range(NP):
        for c in range(2):
            rows += [su[i, c], -su[i, c]]
            rhs += [u_hi[c] - base_u[i, c], base_u[i, c] - u_lo[c]]
    y_lo = np.array([-limits.heading_deviation_max_rad, limits.speed_min_mps - 0.35]) + tightening.output_margin
    y_hi = np.array([limits.heading_deviation_max_rad, limits.speed_max_mps - 0.35]) - tightening.output_margin
    for i in range(NP):
        for c, state in enumerate((2, 3)):
            rows += [sx[i, state], -sx[i, state]]
            rhs += [y_hi[c] - base_x[i + 1, state], base_x[i + 1, state] - y_lo[c]]
    return np.array(rows), np.array(rhs)


def output_channel_of_rows(n_rows):
    """Channel (0 psi, 1 v) of each row of ``oracle_constraints``, -1 for increment and input rows."""
    n_hard = 2 * 2 * NC + 2 * 2 * NP
    chan = -np.ones(n_rows, dtype=int)
    chan[n_hard:] = np.tile([0, 0, 1, 1], NP)
    return chan


def soften(h, g, rows, rhs, l1, l2):
    """Append one slack per output channel: output rows get -s_c, cost + l1 s + l2 s^2, s >= 0."""
    chan = output_channel_of_rows(len(rhs))
    slack_cols = np.zeros((len(rhs), 2))
    for c in range(2):
        slack_cols[chan == c, c] = -1.0
    rows_s = np.vstack([np.hstack([rows, slack_cols]), np.hstack([np.zeros((2, rows.shape[1])), -np.eye(2)])])
    rhs_s = np.concatenate([rhs, np.zeros(2)])
    h_s = np.zeros((h.shape[0] + 2, h.shape[0] + 2))
    h_s[:h.shape[0], :h.shape[0]] = h
    h_s[h.shape[0]:, h.shape[0]:] = 2.0 * np.diag(l2)
    return h_s, np.concatenate([g, l1]), rows_s, rhs_s


def clarabel_qp(h, g, rows, rhs):
    """min 1/2 z'hz + g'z s.t. rows z <= rhs; returns z or None when infeasible."""
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-12
    solver = clarabel.DefaultSolver(scipy.sparse.csc_matrix(np.triu(h)), g, scipy.sparse.csc_matrix(rows), rhs,
                                    [clarabel.NonnegativeConeT(len(rhs))], settings)
    sol = solver.solve()
    if str(sol.status) == 'PrimalInfeasible':
        return None
    assert str(sol.status) in ('Solved', 'AlmostSolved'), sol.status
    return np.array(sol.x)


def random_instance(rng, scale=1.0):
    x = np.array([rng.normal(0, 5 * scale), rng.normal(0, 5 * scale), rng.normal(0, 0.03), rng.normal(0, 0.01)])
    u_prev = np.array([rng.uniform(0.0, 0.3), rng.uniform(0.0, 0.2)])
    r = rng.normal(0, 10 * scale, (NP, 3))
    r[:, 2] *= 0.003
    d = rng.normal(0, [0.05, 0.05, 1e-3, 2e-4])
    return x, u_prev, r, np.r_[r[-1], 0.0], float(rng.uniform(1.0, 3.0)), d


@pytest.fixture(scope='module')
def model():
    return prediction_model()


@pytest.mark.parametrize('backend', BACKENDS)
def test_unconstrained_equals_least_squares(model, backend):
    loose = MpcLimits(pitch_min_rad=-1e3, pitch_max_rad=1e3, buoyancy_min_l=-1e3, buoyancy_max_l=1e3,
                      pitch_increment_max_rad=1e3, buoyancy_increment_max_l=1e3, pitch_slew_rad_per_s=1e3,
                      buoyancy_slew_l_per_s=1e3, speed_min_mps=-1e3, speed_max_mps=1e3,
                      heading_deviation_max_rad=1e3)
    mpc = LinearMpc(model, MpcConfig(limits=loose), backend=backend)
    rng = np.random.default_rng(11)
    for _ in range(10):
        x, u_prev, r, x_term, eta, d = random_instance(rng)
        h, g, *_ = oracle_qp(model, mpc.terminal.p, x, u_prev, r, x_term, eta, d)
        du_ls = np.linalg.solve(h, -g)
        res = mpc.solve(x, u_prev, r, x_term, eta, disturbance_dev=d)
        assert res.status is SolverStatus.SOLVED
        np.testing.assert_allclose(res.input_increments_dev.ravel(), du_ls, atol=1e-6, rtol=1e-6)
        xs, us = simulate(model, x, u_prev, du_ls, d)
        np.testing.assert_allclose(res.states_dev, xs, atol=1e-5)
        np.testing.assert_allclose(res.inputs_dev, us, atol=1e-9)
        cost = 0.5 * du_ls @ h @ du_ls + g @ du_ls
        cost0 = (eta * sum((model.c @ xs0 - ri) @ Q @ (model.c @ xs0 - ri)
                           for xs0, ri in zip(simulate(model, x, u_prev, 0 * du_ls, d)[0][1:], r)))
        e0 = simulate(model, x, u_prev, 0 * du_ls, d)[0][-1] - x_term
        assert res.cost == pytest.approx(cost + cost0 + e0 @ mpc.terminal.p @ e0, rel=1e-6)


@pytest.mark.parametrize('backend', BACKENDS)
def test_constrained_matches_clarabel(model, backend):
    """Soft output bounds (default): where the hard QP is feasible the soft one has the
    same solution with zero slack (exact penalty); where it is not, the soft QP is still
    solved and matches Clarabel on the slack formulation built from the simulator."""
    mpc = LinearMpc(model, backend=backend)
    l1, l2 = mpc.config.output_slack_l1_weight, mpc.config.output_slack_l2_weight
    rng = np.random.default_rng(7)
    compared, with_active, hard_infeasible, solved = 0, 0, 0, 0
    for i in range(60):
        x, u_prev, r, x_term, eta, d = random_instance(rng)
        if i % 4 == 0:
            # Start fast and turning, with the buoyancy already high: no input sequence keeps
            # the speed bound in the first steps (the hard QP is infeasible).
            x[2], x[3] = rng.uniform(-0.3, 0.3), rng.uniform(0.24, 0.3)
            u_prev[1] = rng.uniform(0.1, 0.2)
        h, g, bx, bu, sx, su = oracle_qp(model, mpc.terminal.p, x, u_prev, r, x_term, eta, d)
        rows, rhs = oracle_constraints(model, mpc.config.limits, bx, bu, sx, su)
        z_hard = clarabel_qp(h, g, rows, rhs)
        res = mpc.solve(x, u_prev, r, x_term, eta, disturbance_dev=d)
        hard_infeasible += z_hard is None
        if backend == 'daqp':
            assert res.status is SolverStatus.SOLVED, res.status
        assert np.all(np.isfinite(res.inputs_dev)) and np.all(np.isfinite(res.states_dev))
        if not res.ok:
            continue
        solved += 1
        if z_hard is None:
            z_soft = clarabel_qp(*soften(h, g, rows, rhs, l1, l2))
            np.testing.assert_allclose(res.input_increments_dev.ravel(), z_soft[:2 * NC], atol=1e-6)
            np.testing.assert_allclose(res.output_slack, z_soft[2 * NC:], atol=1e-7, rtol=1e-6)
            assert np.max(z_soft[2 * NC:]) > 1e-6
            continue
        np.testing.assert_allclose(res.input_increments_dev.ravel(), z_hard, atol=1e-6)
        assert np.all(res.output_slack <= 1e-9), res.output_slack
        compared += 1
        with_active += bool(np.any(rows @ z_hard > rhs - 1e-9))
    # OSQP (ADMM) reaches its iteration limit on some saturated instances; see the reproduction notes.
    assert hard_infeasible >= 8
    assert solved >= (60 if backend == 'daqp' else 40)
    assert compared >= (40 if backend == 'daqp' else 30)
    assert with_active >= (20 if backend == 'daqp' else 12)  # the constraints matter in most instances


@pytest.mark.parametrize('backend', BACKENDS)
def test_hard_output_bounds_report_infeasibility(model, backend):
    """soft_output_constraints=False keeps the hard QP: infeasible exactly where Clarabel says so."""
    mpc = LinearMpc(model, MpcConfig(soft_output_constraints=False), backend=backend)
    rng = np.random.default_rng(7)
    infeasible, compared = 0, 0
    for i in range(60):
        x, u_prev, r, x_term, eta, d = random_instance(rng)
        if i % 4 == 0:
            x[2], x[3] = rng.uniform(-0.3, 0.3), rng.uniform(0.24, 0.3)
            u_prev[1] = rng.uniform(0.1, 0.2)
        h, g, bx, bu, sx, su = oracle_qp(model, mpc.terminal.p, x, u_prev, r, x_term, eta, d)
        rows, rhs = oracle_constraints(model, mpc.config.limits, bx, bu, sx, su)
        z = clarabel_qp(h, g, rows, rhs)
        res = mpc.solve(x, u_prev, r, x_term, eta, disturbance_dev=d)
        if z is None:
            infeasible += 1
            # OSQP may stop at its iteration limit before certifying infeasibility.
            allowed = (SolverStatus.PRIMAL_INFEASIBLE,) + ((SolverStatus.MAX_ITERATIONS,) if backend == 'osqp' else ())
            assert res.status in allowed and res.is_fallback
        elif res.ok:
            compared += 1
            np.testing.assert_allclose(res.input_increments_dev.ravel(), z, atol=1e-6)
    assert infeasible >= 8
    assert compared >= (40 if backend == 'daqp' else 30)


def test_soft_qp_feasible_every_step_in_noisy_closed_loop(model):
    """The case that made the hard QP infeasible on most steps: noise, +-60 m reference steps,
    a disturbance. With soft output bounds every step solves (DAQP), the slack is used on some
    steps, and input and increment limits (hard) are never broken."""
    mpc = LinearMpc(model, backend='daqp')
    hard = LinearMpc(model, MpcConfig(soft_output_constraints=False), backend='daqp')
    lim = mpc.config.limits
    du_max = lim.increment_bound(10.0)
    rng = np.random.default_rng(1)
    x, u, ref = np.array([0.0, 0.0, 0.2, 0.28]), np.array([0.0, 0.15]), np.zeros(2)  # starts out of bounds
    xh, uh = x.copy(), u.copy()  # the same scenario flown with hard output bounds
    hard_infeasible, slack_used = 0, 0
    for k in range(1500):
        if k % 300 == 0:
            ref = rng.uniform(-60.0, 60.0, 2)
        r = np.zeros((NP, 3))
        r[:, :2] = ref
        d = np.array([0.3 * np.sin(k / 480), 0.3 * np.cos(k / 650), 2e-3 * np.sin(k / 400), 3e-4 * np.sin(k / 270)])
        xm = x + rng.normal(0, [0.5, 0.5, 2e-3, 2e-4])
        res = mpc.solve(xm, u, r, np.r_[ref, 0, 0], eta=1.0 + 2.0 * (k % 500 < 50), disturbance_dev=d)
        assert res.ok, (k, res.status)
        res_h = hard.solve(xh + xm - x, uh, r, np.r_[ref, 0, 0], eta=1.0 + 2.0 * (k % 500 < 50), disturbance_dev=d)
        hard_infeasible += res_h.status is SolverStatus.PRIMAL_INFEASIBLE
        uh = res_h.first_input_dev
        xh = model.step(xh, uh, d)
        slack_used += bool(np.any(res.output_slack > 1e-9))
        u_new = res.first_input_dev
        assert np.all(np.abs(u_new - u) <= du_max + 1e-9)
        u_abs = u_new + model.u_nominal
        assert lim.pitch_min_rad - 1e-9 <= u_abs[0] <= lim.pitch_max_rad + 1e-9
        assert lim.buoyancy_min_l - 1e-9 <= u_abs[1] <= lim.buoyancy_max_l + 1e-9
        u = u_new
        x = model.step(x, u, d)
    assert hard_infeasible > 100  # the scenario does exercise the infeasible case
    assert slack_used > 0


@pytest.mark.parametrize('backend', BACKENDS)
def test_tightening_is_applied(model, backend):
    tight = Tightening(input_margin=np.array([np.deg2rad(2.0), 0.03]), output_margin=np.array([0.1, 0.05]))
    mpc = LinearMpc(model, MpcConfig(soft_output_constraints=False), backend=backend, tightening=tight)
    rng = np.random.default_rng(3)
    matched = 0
    for _ in range(15):
        x, u_prev, r, x_term, eta, d = random_instance(rng)
        u_prev = np.clip(u_prev, 0.1, 0.15)
        h, g, bx, bu, sx, su = oracle_qp(model, mpc.terminal.p, x, u_prev, r, x_term, eta, d)
        rows, rhs = oracle_constraints(model, mpc.config.limits, bx, bu, sx, su, tight)
        res = mpc.solve(x, u_prev, r, x_term, eta, disturbance_dev=d)
        z = clarabel_qp(h, g, rows, rhs)
        if z is None:
            assert res.status in (SolverStatus.PRIMAL_INFEASIBLE, SolverStatus.MAX_ITERATIONS) and res.is_fallback
            continue
        if backend == 'daqp':
            assert res.status is SolverStatus.SOLVED
        if res.ok:
            matched += 1
            np.testing.assert_allclose(res.input_increments_dev.ravel(), z, atol=1e-6)
    assert matched >= (8 if backend == 'daqp' else 5)


@pytest.mark.parametrize('backend', BACKENDS)
def test_closed_loop_never_violates_constraints(model, backend):
    """300 steps, reference steps of up to 30 m, eta pulses. Every input and state within bounds.

    Run on the exact DAQP solution for the trajectory (so both backends see the same
    states); OSQP's answer must match it on every step it solves, and never break a bound.
    """
    mpc = LinearMpc(model, backend=backend)
    exact = LinearMpc(model, backend='daqp')
    lim = mpc.config.limits
    rng = np.random.default_rng(21)
    x, u = np.zeros(4), np.zeros(2)
    ref = np.zeros(2)
    solved = 0
    steps = 300
    du_max = lim.increment_bound(10.0)
    for k in range(steps):
        if k % 60 == 0:
            ref = rng.uniform([-30, -15], [30, 15])
        r = np.zeros((NP, 3))
        r[:, :2] = ref
        eta = 1.0 + 2.0 * (k % 40 < 5)
        res = mpc.solve(x, u, r, np.r_[ref, 0, 0], eta=eta)
        ref_res = exact.solve(x, u, r, np.r_[ref, 0, 0], eta=eta)
        assert ref_res.ok
        assert np.all(np.isfinite(res.inputs_dev)) and np.all(np.isfinite(res.states_dev))
        solved += res.ok
        if res.ok:
            np.testing.assert_allclose(res.first_input_dev, ref_res.first_input_dev, atol=1e-6)
        for cand in (res.first_input_dev, ref_res.first_input_dev):
            assert np.all(np.abs(cand - u) <= du_max + 1e-7)
            cand_abs = cand + model.u_nominal
            assert lim.pitch_min_rad - 1e-7 <= cand_abs[0] <= lim.pitch_max_rad + 1e-7
            assert lim.buoyancy_min_l - 1e-7 <= cand_abs[1] <= lim.buoyancy_max_l + 1e-7
        u_new = ref_res.first_input_dev
        u_abs = u_new + model.u_nominal
        assert np.all(np.abs(u_new - u) <= du_max + 1e-7)
        assert lim.pitch_min_rad - 1e-7 <= u_abs[0] <= lim.pitch_max_rad + 1e-7
        assert lim.buoyancy_min_l - 1e-7 <= u_abs[1] <= lim.buoyancy_max_l + 1e-7
        x = model.step(x, u_new)
        u = u_new
        assert abs(x[2]) <= lim.heading_deviation_max_rad + 1e-6
        assert lim.speed_min_mps - 1e-6 <= x[3] + 0.35 <= lim.speed_max_mps + 1e-6
    # OSQP (ADMM) reaches its iteration limit on a few saturated steps; see the reproduction notes.
    assert solved >= (steps if backend == 'daqp' else 0.75 * steps)  # measured: OSQP 237 of 300
    # It tracked: the final position error is small against the 30 m reference steps.
    assert np.hypot(*(x[:2] - ref)) < 10.0


@pytest.mark.parametrize('backend', BACKENDS)
def test_infeasible_instance_reports_status_and_finite_fallback(model, backend):
    mpc = LinearMpc(model, backend=backend)
    # Pitch 50 deg above nominal: one 5 deg step cannot bring it under 35 deg.
    u_prev = np.array([np.deg2rad(50.0), 0.0])
    res = mpc.solve(np.zeros(4), u_prev, np.zeros((NP, 3)), np.zeros(4))
    assert res.status is SolverStatus.PRIMAL_INFEASIBLE
    assert res.is_fallback and not res.ok
    for arr in (res.inputs_dev, res.states_dev, res.input_increments_dev):
        assert np.all(np.isfinite(arr))
    # Fallback holds the previous input, clipped into the actuator box.
    assert np.rad2deg(res.first_input_dev[0] + model.u_nominal[0]) == pytest.approx(35.0)
    assert np.isfinite(res.cost)
    # And the next, feasible solve is fine again (no stale warm start).
    res2 = mpc.solve(np.zeros(4), np.zeros(2), np.zeros((NP, 3)), np.zeros(4))
    assert res2.status is SolverStatus.SOLVED


@pytest.mark.parametrize('backend', BACKENDS)
def test_non_finite_input_gives_status_not_nan(model, backend):
    mpc = LinearMpc(model, backend=backend)
    x = np.array([np.nan, 0.0, 0.0, 0.0])
    res = mpc.solve(x, np.zeros(2), np.zeros((NP, 3)), np.zeros(4))
    assert res.status is SolverStatus.NON_FINITE and res.is_fallback
    assert all(np.all(np.isfinite(a)) for a in (res.inputs_dev, res.states_dev)) and np.isfinite(res.cost)
    res = mpc.solve(np.zeros(4), np.zeros(2), np.zeros((NP, 3)), np.zeros(4), eta=-1.0)
    assert res.status is SolverStatus.ERROR and res.is_fallback


def test_status_numbering_matches_control_command():
    assert [s.value for s in SolverStatus] == list(range(8))
    assert [s.name for s in SolverStatus] == ['NOT_RUN', 'SOLVED', 'SOLVED_INACCURATE', 'MAX_ITERATIONS',
                                              'PRIMAL_INFEASIBLE', 'DUAL_INFEASIBLE', 'NON_FINITE', 'ERROR']


def test_condition_number_before_and_after_scaling(model):
    raw = LinearMpc(model, MpcConfig(preconditioning=Preconditioning.NONE), backend='daqp')
    chol = LinearMpc(model, MpcConfig(preconditioning=Preconditioning.CHOLESKY), backend='daqp')
    # Independent: the Hessian of the oracle in du.
    rng = np.random.default_rng(0)
    h, *_ = oracle_qp(model, chol.terminal.p, *random_instance(rng)[:4], 1.0, np.zeros(4))
    assert raw.condition_number_raw == pytest.approx(np.linalg.cond(h), rel=1e-6)
    assert raw.condition_number_raw > 1e7
    assert chol.condition_number_scaled < 1e4
    assert chol.hessian_condition_number(eta=3.0) <= 3.0 + 1e-6
    print(f'condition number raw {raw.condition_number_raw:.3g}, Cholesky-scaled {chol.condition_number_scaled:.3g}')


def test_eta_update_changes_only_weights(model):
    """Alternating eta on one set-up OSQP instance gives the same answer as fresh instances."""
    shared = LinearMpc(model, backend=OsqpBackend())
    rng = np.random.default_rng(5)
    compared = 0
    for eta in (1.0, 2.5, 1.0, 3.0, 1.0, 2.0):
        x, u_prev, r, x_term, _, d = random_instance(rng)
        fresh = LinearMpc(model, backend=DaqpBackend())
        a = shared.solve(x, u_prev, r, x_term, eta, disturbance_dev=d)
        b = fresh.solve(x, u_prev, r, x_term, eta, disturbance_dev=d)
        assert b.ok
        if a.ok:  # OSQP may stop at its iteration limit (then a fallback); see the reproduction notes
            compared += 1
            np.testing.assert_allclose(a.input_increments_dev, b.input_increments_dev, atol=1e-6)
    assert compared >= 3


def test_effective_increment_is_slew_limited():
    lim = MpcLimits()
    np.testing.assert_allclose(lim.increment_bound(10.0), [np.deg2rad(5.0), 0.005])
    np.testing.assert_allclose(lim.increment_bound(100.0), [np.deg2rad(10.0), 0.05])
