"""Condensed, preconditioned QP of the paper's MPC (Eqs. 25-27), with OSQP and DAQP backends.

Problem (all in deviations from the nominal point, see ``prediction_model``):

    min_{du_0..du_{Nc-1}}  sum_{i=1}^{Np} eta ||C x_i - r_i||_Q^2 + sum_{j=0}^{Nc-1} ||du_j||_R^2
                           + s_P ||x_Np - x_ref||_P^2
    x_{i+1} = Ad x_i + Bd u_i + d_hat,   u_j = u_prev + du_0 + ... + du_j  (j < Nc),
    u_j = u_{Nc-1} (j >= Nc: inputs held after the control horizon),
    theta in [0, 35 deg], dB in [0, 400 mL]          (absolute, tightened by U - K Z),
    |du_j| <= min(per-step increment, slew rate * Ts) (Table 1; 5 deg and 5 mL per step),
    v in [0.1, 0.6] m/s, |psi| <= 60 deg over x_1..x_Np (tightened by X - Z),

with s_P = 1 (or eta, ``MpcConfig.scale_terminal_with_eta``). The decision
variables are the 2 Nc input increments.

Conditioning. The raw condensed Hessian in du has a condition number of about
3.9e7 with the DMPC weights (20 steps of position integration against a small
increment weight). Rescaling physical units does not change it: the cost, and so
the Hessian in du, is the same in any units. What changes it is the choice of
decision variables du = T z, with T fixed (so the sparsity pattern and the
constraint matrix never change):

- CHOLESKY: T = L^-T, H(eta = 1) = L L'. The Hessian in z is the identity at
  eta = 1 and has a condition number <= max(eta, 1/eta) for the eta scaling of Q.
  The increment box becomes a set of dense rows. Default for DAQP, whose
  factorisations then work on a perfectly conditioned matrix.
- DIAGONAL: T = diag(H)^-1/2 (Jacobi). Keeps the increment box a box.
- NONE: OSQP's default here. Measured in closed loop, OSQP needs the fewest
  iterations in the raw du variables (with its own Ruiz equilibration) and by far
  the most in the Cholesky ones: ADMM is nearly invariant to a change of variables,
  what matters to it is how the constraint rows look, and the Cholesky change turns
  the increment box into dense, nearly parallel rows.

OSQP accuracy. OSQP's solution is made exact where it can be verified: (1) when
the unconstrained minimiser is feasible it is returned without calling OSQP; (2)
after every OSQP solve (solved, inaccurate or at the iteration limit) the active
set that OSQP's duals indicate is solved exactly (KKT system) and accepted only
if it is primal feasible with multipliers of the right sign, which for a convex
QP proves optimality. OSQP's own polish sometimes fails, or succeeds on a slightly
wrong active set (seen: 1e-6 off).

Every constraint row is then normalised to unit 2-norm, so that one primal
tolerance means the same thing for every row.

Backends sit behind one small interface (``QpBackend``): ``OsqpBackend`` (set up
once; per step only q, l, u, and P's values when eta changes; warm-started,
polished, status checked every solve) and ``DaqpBackend`` (dense dual active set,
exact to its tolerances).

Failures never produce NaN: ``LinearMpc.solve`` returns a ``QpResult`` whose status
says what happened and whose arrays, on failure, hold the previous input
(``is_fallback`` set) so that the caller can choose a safe command.
"""

from __future__ import annotations

import abc
import enum
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.sparse

from glider_dmpc.prediction_model import (INPUT_DIM, IX_PSI, IX_V, OUTPUT_DIM, STATE_DIM,
                                          Q_OUTPUT_DMPC, R_INCREMENT_DMPC, PredictionModel,
                                          TerminalIngredients, terminal_ingredients)


class SolverStatus(enum.IntEnum):
    """Outcome of a solve, numbered as glider_msgs/ControlCommand's SOLVER_* constants."""

    NOT_RUN = 0
    SOLVED = 1
    SOLVED_INACCURATE = 2
    MAX_ITERATIONS = 3
    PRIMAL_INFEASIBLE = 4
    DUAL_INFEASIBLE = 5
    NON_FINITE = 6
    ERROR = 7


@dataclass(frozen=True)
class MpcLimits:
    """Absolute actuator and output limits (Table 1 and Section 3.3).

    Attributes
    ----------
    pitch_min_rad, pitch_max_rad : float
        Pitch magnitude range, [0, 35 deg].
    buoyancy_min_l, buoyancy_max_l : float
        Net buoyancy range, [0, 0.4 L].
    pitch_increment_max_rad, buoyancy_increment_max_l : float
        Per-step increment bounds, 10 deg and 50 mL.
    pitch_slew_rad_per_s, buoyancy_slew_l_per_s : float
        Actuator rate limits, 0.5 deg/s and 0.5 mL/s. The plant enforces them, so the
        QP uses the smaller of the increment bound and slew * Ts (see
        ``increment_bound``): planning a larger increment than the actuator can
        make would only mispredict.
    speed_min_mps, speed_max_mps : float
        Bounds on the speed state v (the paper names "velocity boundaries" without
        numbers): [0.1, 0.6] m/s.
    heading_deviation_max_rad : float
        Bound on |psi| (deviation from the commanded course), 60 deg.
    """

    pitch_min_rad: float = 0.0
    pitch_max_rad: float = float(np.deg2rad(35.0))
    buoyancy_min_l: float = 0.0
    buoyancy_max_l: float = 0.4
    pitch_increment_max_rad: float = float(np.deg2rad(10.0))
    buoyancy_increment_max_l: float = 0.05
    pitch_slew_rad_per_s: float = float(np.deg2rad(0.5))
    buoyancy_slew_l_per_s: float = 0.5e-3
    speed_min_mps: float = 0.1
    speed_max_mps: float = 0.6
    heading_deviation_max_rad: float = float(np.deg2rad(60.0))

    def increment_bound(self, sampling_time_s: float) -> np.ndarray:
        """Effective |du| bound per step, shape (2,) [rad, L]: min(increment, slew * Ts)."""
        return np.minimum([self.pitch_increment_max_rad, self.buoyancy_increment_max_l],
                          [self.pitch_slew_rad_per_s * sampling_time_s,
                           self.buoyancy_slew_l_per_s * sampling_time_s])

    def input_bounds_abs(self) -> tuple[np.ndarray, np.ndarray]:
        """Absolute input box ([rad, L] lower (2,), upper (2,))."""
        return (np.array([self.pitch_min_rad, self.buoyancy_min_l]),
                np.array([self.pitch_max_rad, self.buoyancy_max_l]))

    def output_bounds_abs(self) -> tuple[np.ndarray, np.ndarray]:
        """Absolute bounds on [psi (rad), v (m/s)], lower (2,), upper (2,)."""
        return (np.array([-self.heading_deviation_max_rad, self.speed_min_mps]),
                np.array([self.heading_deviation_max_rad, self.speed_max_mps]))


@dataclass(frozen=True)
class Tightening:
    """Constraint margins subtracted from both sides of a bound (tube MPC, Section 3.4).

    Attributes
    ----------
    input_margin : ndarray, shape (2,)
        Margins on [theta (rad), dB (L)], from U - K Z.
    output_margin : ndarray, shape (2,)
        Margins on [psi (rad), v (m/s)], from X - Z.
    """

    input_margin: np.ndarray = field(default_factory=lambda: np.zeros(2))
    output_margin: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def __post_init__(self) -> None:
        for name in ('input_margin', 'output_margin'):
            value = np.array(getattr(self, name), dtype=float)
            if value.shape != (2,) or not np.all(np.isfinite(value)) or np.any(value < 0.0):
                raise ValueError(f'{name} must be finite, non-negative, shape (2,)')
            value.setflags(write=False)
            object.__setattr__(self, name, value)


class Preconditioning(enum.Enum):
    """Change of decision variables du = T z applied before the solver sees the QP."""

    AUTO = 'auto'          # CHOLESKY for DAQP, NONE for OSQP (default; see the module docstring)
    NONE = 'none'          # T = I (kept to measure what the scaling buys)
    DIAGONAL = 'diagonal'  # T = diag(H)^-1/2 (Jacobi)
    CHOLESKY = 'cholesky'  # T = L^-T with H(eta=1) = L L'


@dataclass(frozen=True)
class MpcConfig:
    """Horizons, weights and limits of the MPC (Table 1: DMPC column by default).

    Attributes
    ----------
    prediction_horizon : int
        Np (steps).
    control_horizon : int
        Nc (steps); inputs are held after it.
    q_output : ndarray, shape (3, 3)
        Output weight Q on [x (m), y (m), psi (rad)].
    r_increment : ndarray, shape (2, 2)
        Increment weight R on [dtheta (rad), d(dB) (L)].
    limits : MpcLimits
    scale_terminal_with_eta : bool
        False (default): eta scales only the stage Q (the paper's Q_adj = eta Q);
        P stays the DARE weight of the nominal Q. True: P is scaled too.
    preconditioning : Preconditioning
    """

    prediction_horizon: int = 20
    control_horizon: int = 5
    q_output: np.ndarray = field(default_factory=lambda: Q_OUTPUT_DMPC.copy())
    r_increment: np.ndarray = field(default_factory=lambda: R_INCREMENT_DMPC.copy())
    limits: MpcLimits = field(default_factory=MpcLimits)
    scale_terminal_with_eta: bool = False
    preconditioning: Preconditioning = Preconditioning.AUTO

    def __post_init__(self) -> None:
        if not (1 <= self.control_horizon <= self.prediction_horizon):
            raise ValueError('need 1 <= control_horizon <= prediction_horizon')
        for name, shape in (('q_output', (OUTPUT_DIM, OUTPUT_DIM)), ('r_increment', (INPUT_DIM, INPUT_DIM))):
            value = np.array(getattr(self, name), dtype=float)
            if value.shape != shape:
                raise ValueError(f'{name} must have shape {shape}')
            value.setflags(write=False)
            object.__setattr__(self, name, value)


@dataclass(frozen=True)
class QpResult:
    """Result of one MPC solve (deviations from the nominal point).

    Attributes
    ----------
    status : SolverStatus
    input_increments_dev : ndarray, shape (Nc, 2)
        du_j [rad, L]; zeros on fallback.
    inputs_dev : ndarray, shape (Np, 2)
        Planned inputs u_0..u_{Np-1} [rad, L]; the previous input held on fallback.
    states_dev : ndarray, shape (Np + 1, 4)
        Predicted x_0..x_Np [m, m, rad, m/s] under those inputs and the disturbance.
    iterations : int
        Solver iterations (0 when the solver did not run).
    solve_time_s : float
        Wall-clock time of the solver call (s); a diagnostic only.
    cost : float
        Value of the objective (25) along the returned trajectory (finite).
    is_fallback : bool
        True when the arrays are a fallback, not this step's solution: the last solved
        plan shifted by one step when it still satisfies every constraint, else the
        previous input held (clipped into the actuator box).
    backend : str
    """

    status: SolverStatus
    input_increments_dev: np.ndarray
    inputs_dev: np.ndarray
    states_dev: np.ndarray
    iterations: int
    solve_time_s: float
    cost: float
    is_fallback: bool
    backend: str

    @property
    def first_input_dev(self) -> np.ndarray:
        """u_0, shape (2,) [rad, L]."""
        return self.inputs_dev[0]

    @property
    def ok(self) -> bool:
        """True for a fully solved, non-fallback result."""
        return self.status is SolverStatus.SOLVED and not self.is_fallback


@dataclass(frozen=True)
class BackendSolution:
    """What a backend returns: status, solution z (n,) (zeros unless solved), iterations."""

    status: SolverStatus
    z: np.ndarray
    iterations: int
    solve_time_s: float


class QpBackend(abc.ABC):
    """min 1/2 z'Hz + q'z s.t. l <= A z <= u, with fixed A and sizes; H may change by value."""

    name = 'abstract'

    @abc.abstractmethod
    def setup(self, hessian: np.ndarray, constraint_matrix: np.ndarray,
              lower: np.ndarray, upper: np.ndarray) -> None:
        """Allocate once. hessian (n, n) symmetric PD, constraint_matrix (m, n), bounds (m,)."""

    @abc.abstractmethod
    def update_hessian(self, hessian: np.ndarray) -> None:
        """Replace H's values (same size, same dense pattern)."""

    @abc.abstractmethod
    def solve(self, gradient: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> BackendSolution:
        """Solve with new q (n,), l, u (m,)."""


_OSQP_STATUS = {
    1: SolverStatus.SOLVED, 2: SolverStatus.SOLVED_INACCURATE,
    3: SolverStatus.PRIMAL_INFEASIBLE, 4: SolverStatus.PRIMAL_INFEASIBLE,
    5: SolverStatus.DUAL_INFEASIBLE, 6: SolverStatus.DUAL_INFEASIBLE,
    7: SolverStatus.MAX_ITERATIONS, 8: SolverStatus.MAX_ITERATIONS,
}


def _dense_csc(matrix: np.ndarray, upper_triangle: bool) -> scipy.sparse.csc_matrix:
    """CSC matrix storing every entry (or every upper-triangle entry), zeros included.

    A fixed, full pattern lets later value updates (Px) put nonzeros where the first
    matrix happened to have exact zeros.
    """
    rows, cols = matrix.shape
    indices, indptr, data = [], [0], []
    for j in range(cols):
        top = j + 1 if upper_triangle else rows
        indices.extend(range(top))
        data.extend(matrix[:top, j])
        indptr.append(len(indices))
    return scipy.sparse.csc_matrix((np.array(data), np.array(indices), np.array(indptr)), shape=(rows, cols))


def _triu_values(matrix: np.ndarray) -> np.ndarray:
    """Upper-triangle values in CSC (column-major) order, matching ``_dense_csc``."""
    return matrix.T[np.tril_indices(matrix.shape[0])]


class OsqpBackend(QpBackend):
    """OSQP, set up once; per step only q, l, u (and P's values when eta changes).

    Parameters
    ----------
    eps_abs, eps_rel : float
        Termination tolerances (1e-7: the first input must be within 1e-4 of exact).
    max_iter : int
    polishing : bool
        Active-set polishing after ADMM, which makes the solution exact when it succeeds.
    """

    name = 'osqp'

    def __init__(self, eps_abs: float = 1e-7, eps_rel: float = 1e-7, max_iter: int = 10000, check_dualgap: bool = True,
                 polishing: bool = True) -> None:
        import osqp  # imported here so that a DAQP-only user does not need it
        self._osqp = osqp
        self._settings = dict(check_dualgap=check_dualgap, eps_abs=eps_abs, eps_rel=eps_rel, max_iter=max_iter, polishing=polishing,
                              warm_starting=True, verbose=False)
        self._solver = None
        self._n = 0
        self._m = 0

    def setup(self, hessian, constraint_matrix, lower, upper):
        self._n = hessian.shape[0]
        self._m = constraint_matrix.shape[0]
        self._a = np.array(constraint_matrix, dtype=float)
        self._h_factor = scipy.linalg.cho_factor(hessian)
        self._h_full = np.array(hessian, dtype=float)
        self._solver = self._osqp.OSQP()
        self._solver.setup(_dense_csc(hessian, True), np.zeros(self._n), _dense_csc(constraint_matrix, False),
                           lower, upper, **self._settings)

    def update_hessian(self, hessian):
        self._solver.update(Px=_triu_values(hessian))
        self._h_factor = scipy.linalg.cho_factor(hessian)
        self._h_full = np.array(hessian, dtype=float)

    def solve(self, gradient, lower, upper):
        start = time.perf_counter()
        # Exact shortcut: when the unconstrained minimiser is feasible it is the optimum.
        # OSQP would return its ADMM iterate there (it skips polishing with no active
        # constraint), off by ~1e-5 on this ill-conditioned Hessian. One triangular solve.
        z_free = scipy.linalg.cho_solve(self._h_factor, -gradient)
        az = self._a @ z_free
        tol = 1e-9 * (1.0 + np.abs(az))
        if np.all(np.isfinite(z_free)) and np.all(az >= lower - tol) and np.all(az <= upper + tol):
            return BackendSolution(SolverStatus.SOLVED, z_free, 0, time.perf_counter() - start)
        try:
            self._solver.update(q=gradient, l=lower, u=upper)
            res = self._solver.solve(raise_error=False)
        except (ValueError, RuntimeError, self._osqp.OSQPException) as exc:  # noqa: F841 (status says it)
            self._reset_warm_start()
            return BackendSolution(SolverStatus.ERROR, np.zeros(self._n), 0, time.perf_counter() - start)
        elapsed = time.perf_counter() - start
        status = _OSQP_STATUS.get(int(res.info.status_val), SolverStatus.ERROR)
        iterations = int(res.info.iter)
        if status in (SolverStatus.MAX_ITERATIONS, SolverStatus.SOLVED_INACCURATE) and res.y is not None:
            # ADMM identifies the active set long before it meets 1e-7 tolerances; a KKT
            # point verified on that set (primal feasible, multipliers of the right sign)
            # is the optimum of this convex QP, whatever the iteration count says.
            refined = self._refine(None, np.asarray(res.y, dtype=float), gradient, lower, upper)
            if refined is not None:
                return BackendSolution(SolverStatus.SOLVED, refined, iterations, time.perf_counter() - start)
        if status in (SolverStatus.SOLVED, SolverStatus.SOLVED_INACCURATE):
            z = np.asarray(res.x, dtype=float)
            if z.shape == (self._n,) and np.all(np.isfinite(z)):
                # OSQP's polish can fail, or succeed on a slightly wrong active set (seen:
                # 1e-6 off on near-degenerate rows); a verified exact active-set solve fixes both.
                refined = self._refine(z, np.asarray(res.y, dtype=float), gradient, lower, upper)
                if refined is not None:
                    z, status = refined, SolverStatus.SOLVED
                return BackendSolution(status, z.copy(), iterations, time.perf_counter() - start)
            status = SolverStatus.NON_FINITE
        # Infeasibility certificates or a diverged iterate are poor warm starts for the next step.
        self._reset_warm_start()
        return BackendSolution(status, np.zeros(self._n), iterations, elapsed)

    def _refine(self, z, y, gradient, lower, upper):
        """Exact solve on the active set that OSQP's duals point to, when OSQP's polish failed.

        Returns the refined z when it is primal feasible and its multipliers have the
        signs of the guessed active set (so it is the optimum), else None.
        """
        if not np.all(np.isfinite(y)):
            return None
        active = np.abs(y) > 1e-7 * max(1.0, float(np.max(np.abs(y))))
        n_act = int(active.sum())
        if n_act == 0 or n_act > self._n:
            return None
        a_act = self._a[active]
        b_act = np.where(y[active] > 0.0, upper[active], lower[active])
        kkt = np.block([[self._h_full, a_act.T], [a_act, np.zeros((n_act, n_act))]])
        try:
            sol = np.linalg.solve(kkt, np.concatenate([-gradient, b_act]))
        except np.linalg.LinAlgError:
            return None
        z_new, lam = sol[:self._n], sol[self._n:]
        az = self._a @ z_new
        tol = 1e-9 * (1.0 + np.abs(az))
        if not (np.all(np.isfinite(z_new)) and np.all(az >= lower - tol) and np.all(az <= upper + tol)):
            return None
        if np.any(lam * np.sign(y[active]) < -1e-9 * max(1.0, float(np.max(np.abs(lam))))):
            return None
        return z_new

    def _reset_warm_start(self) -> None:
        try:
            self._solver.warm_start(x=np.zeros(self._n), y=np.zeros(self._m))
        except (ValueError, RuntimeError, self._osqp.OSQPException):
            pass


class DaqpBackend(QpBackend):
    """DAQP's dense dual active-set solver (exact up to its tolerances), set up once.

    Parameters
    ----------
    primal_tol : float
        Primal feasibility tolerance on the unit-norm constraint rows.
    iter_limit : int
    """

    name = 'daqp'

    def __init__(self, primal_tol: float = 1e-9, iter_limit: int = 1000) -> None:
        import daqp
        self._daqp = daqp
        self._primal_tol = primal_tol
        self._iter_limit = iter_limit
        self._model = None
        self._n = 0

    def setup(self, hessian, constraint_matrix, lower, upper):
        self._n = hessian.shape[0]
        self._model = self._daqp.Model()
        # Copies: DAQP keeps pointers into the arrays it is given.
        self._h = np.ascontiguousarray(hessian, dtype=float).copy()
        self._a = np.ascontiguousarray(constraint_matrix, dtype=float).copy()
        self._model.setup(self._h, np.zeros(self._n), self._a, upper.copy(), lower.copy())
        self._model.settings = {'primal_tol': self._primal_tol, 'iter_limit': self._iter_limit}

    def update_hessian(self, hessian):
        self._h = np.ascontiguousarray(hessian, dtype=float).copy()
        self._model.update(H=self._h)

    def solve(self, gradient, lower, upper):
        start = time.perf_counter()
        try:
            self._model.update(f=gradient, bupper=upper, blower=lower)
            z, _fval, exitflag, info = self._model.solve()
        except (ValueError, RuntimeError) as exc:  # noqa: F841
            return BackendSolution(SolverStatus.ERROR, np.zeros(self._n), 0, time.perf_counter() - start)
        elapsed = time.perf_counter() - start
        iterations = int(info.get('iterations', 0))
        # DAQP exit flags: 1 optimal, 2 optimal with soft constraints; -1 primal infeasible,
        # -3 unbounded, -4 iteration limit; the others (cycling, non-convex, ...) are errors.
        if exitflag in (1, 2):
            z = np.asarray(z, dtype=float)
            if np.all(np.isfinite(z)):
                return BackendSolution(SolverStatus.SOLVED, z.copy(), iterations, elapsed)
            status = SolverStatus.NON_FINITE
        else:
            status = {-1: SolverStatus.PRIMAL_INFEASIBLE, -3: SolverStatus.DUAL_INFEASIBLE,
                      -4: SolverStatus.MAX_ITERATIONS}.get(int(exitflag), SolverStatus.ERROR)
        return BackendSolution(status, np.zeros(self._n), iterations, elapsed)


def make_backend(name: str) -> QpBackend:
    """'osqp' or 'daqp' with default settings."""
    if name == 'osqp':
        return OsqpBackend()
    if name == 'daqp':
        return DaqpBackend()
    raise ValueError(f'unknown QP backend {name!r}')


@dataclass(frozen=True)
class CondensedPrediction:
    """Stacked prediction X = Phi x0 + G_prev u_prev + G_d d + S du over x_1..x_Np.

    Attributes
    ----------
    phi : ndarray, shape (4 Np, 4)
    g_prev : ndarray, shape (4 Np, 2)
    g_dist : ndarray, shape (4 Np, 4)
    s : ndarray, shape (4 Np, 2 Nc)
    hold : ndarray, shape (2 Np, 2 Nc)
        U = tile(u_prev) + hold @ du: the inputs u_0..u_{Np-1}.
    """

    phi: np.ndarray
    g_prev: np.ndarray
    g_dist: np.ndarray
    s: np.ndarray
    hold: np.ndarray


def condense(model: PredictionModel, prediction_horizon: int, control_horizon: int) -> CondensedPrediction:
    """Stack the model over the horizon with inputs held after the control horizon."""
    n, m = STATE_DIM, INPUT_DIM
    np_, nc = prediction_horizon, control_horizon
    powers = [np.eye(n)]
    for _ in range(np_):
        powers.append(model.ad @ powers[-1])
    phi = np.vstack(powers[1:])
    g_u = np.zeros((n * np_, m * np_))  # x_i in terms of u_0..u_{Np-1}
    g_dist = np.zeros((n * np_, n))
    for i in range(1, np_ + 1):
        for j in range(i):
            g_u[n * (i - 1):n * i, m * j:m * (j + 1)] = powers[i - 1 - j] @ model.bd
        g_dist[n * (i - 1):n * i] = sum(powers[:i])
    hold = np.zeros((m * np_, m * nc))
    for i in range(np_):
        for j in range(min(i, nc - 1) + 1):
            hold[m * i:m * (i + 1), m * j:m * (j + 1)] = np.eye(m)
    g_prev = g_u @ np.tile(np.eye(m), (np_, 1))
    return CondensedPrediction(phi=phi, g_prev=g_prev, g_dist=g_dist, s=g_u @ hold, hold=hold)


class LinearMpc:
    """The MPC of Eqs. (25)-(27) on a linear model, built once and solved per step.

    Parameters
    ----------
    model : PredictionModel
    config : MpcConfig
    terminal : TerminalIngredients, optional
        Default: the DARE for (model, config.q_output, config.r_increment).
    backend : QpBackend or {'osqp', 'daqp'}
    tightening : Tightening, optional
        Initial tube margins (none by default); change with ``set_tightening``.
    """

    def __init__(self, model: PredictionModel, config: MpcConfig | None = None,
                 terminal: TerminalIngredients | None = None, backend: QpBackend | str = 'osqp',
                 tightening: Tightening | None = None) -> None:
        self.model = model
        self.config = config if config is not None else MpcConfig()
        self.terminal = terminal if terminal is not None else terminal_ingredients(
            model, self.config.q_output, self.config.r_increment)
        self.backend = make_backend(backend) if isinstance(backend, str) else backend
        cfg = self.config
        np_, nc, n, m = cfg.prediction_horizon, cfg.control_horizon, STATE_DIM, INPUT_DIM
        self.prediction_horizon, self.control_horizon = np_, nc
        pred = condense(model, np_, nc)
        self.prediction = pred

        # Cost pieces, with J = 1/2 du' H du + q' du + const and H = 2 (eta H_q + H_r + s_P H_p).
        c_bar = np.kron(np.eye(np_), model.c)
        q_bar = np.kron(np.eye(np_), cfg.q_output)
        cs = c_bar @ pred.s
        s_last = pred.s[-n:]
        self._h_q = 2.0 * cs.T @ q_bar @ cs
        self._h_r = 2.0 * np.kron(np.eye(nc), cfg.r_increment)
        self._h_p = 2.0 * s_last.T @ self.terminal.p @ s_last
        self._c_bar = c_bar
        self._q_bar = q_bar
        self._grad_q = 2.0 * cs.T @ q_bar  # (2Nc, 3Np), times (C X_free - r)
        self._grad_p = 2.0 * s_last.T @ self.terminal.p  # (2Nc, 4), times (x_Np,free - x_ref)

        h_nominal = self._hessian_du(1.0)
        self.condition_number_raw = float(np.linalg.cond(h_nominal))
        precond = cfg.preconditioning
        if precond is Preconditioning.AUTO:
            precond = Preconditioning.NONE if isinstance(self.backend, OsqpBackend) else Preconditioning.CHOLESKY
        self.preconditioning = precond
        if precond is Preconditioning.CHOLESKY:
            chol = scipy.linalg.cholesky(h_nominal, lower=True)
            self._t = scipy.linalg.solve_triangular(chol, np.eye(m * nc), lower=True).T  # L^-T
        elif precond is Preconditioning.DIAGONAL:
            self._t = np.diag(1.0 / np.sqrt(np.diag(h_nominal)))
        else:
            self._t = np.eye(m * nc)

        # Constraint rows in du: increments, absolute inputs u_0..u_{Nc-1}, then [psi, v] of x_1..x_Np.
        out_rows = np.array([[n * i + IX_PSI, n * i + IX_V] for i in range(np_)]).ravel()
        self._out_rows = out_rows
        a_du = np.vstack([np.eye(m * nc), pred.hold[:m * nc], pred.s[out_rows]])
        a_z = a_du @ self._t
        self._row_scale = 1.0 / np.linalg.norm(a_z, axis=1)
        self._a_z = a_z * self._row_scale[:, None]
        self._n_con = a_z.shape[0]

        self._tightening = tightening if tightening is not None else Tightening()
        self._t_inv = np.linalg.inv(self._t)
        self._last_inputs = None  # u_0..u_Nc of the last solved plan, for the shifted fallback
        self._eta = 1.0
        h_z = self._hessian_z(1.0)
        self.condition_number_scaled = float(np.linalg.cond(h_z))
        lower, upper = self._bounds(np.zeros(n), np.zeros(m), np.zeros(n))
        self.backend.setup(h_z, self._a_z, np.minimum(lower, upper), np.maximum(lower, upper))

    # -- building blocks ---------------------------------------------------------------------
    def _hessian_du(self, eta: float) -> np.ndarray:
        s_p = eta if self.config.scale_terminal_with_eta else 1.0
        h = eta * self._h_q + self._h_r + s_p * self._h_p
        return 0.5 * (h + h.T)

    def _hessian_z(self, eta: float) -> np.ndarray:
        h = self._t.T @ self._hessian_du(eta) @ self._t
        return 0.5 * (h + h.T)

    def hessian_condition_number(self, eta: float = 1.0, scaled: bool = True) -> float:
        """Condition number of the condensed Hessian in du (scaled=False) or in z."""
        return float(np.linalg.cond(self._hessian_z(eta) if scaled else self._hessian_du(eta)))

    def _free_states(self, x_dev, u_prev_dev, d_dev) -> np.ndarray:
        pred = self.prediction
        return pred.phi @ x_dev + pred.g_prev @ u_prev_dev + pred.g_dist @ d_dev

    def _bounds(self, x_dev, u_prev_dev, d_dev) -> tuple[np.ndarray, np.ndarray]:
        """Constraint bounds in the scaled rows (m,), lower and upper."""
        lim, tight, nc, np_ = self.config.limits, self._tightening, self.control_horizon, self.prediction_horizon
        du_max = lim.increment_bound(self.model.sampling_time_s)
        u_lo, u_hi = lim.input_bounds_abs()
        u_lo = u_lo - self.model.u_nominal + tight.input_margin
        u_hi = u_hi - self.model.u_nominal - tight.input_margin
        y_lo, y_hi = lim.output_bounds_abs()
        nominal_out = self.model.x_nominal[[IX_PSI, IX_V]]
        y_lo = y_lo - nominal_out + tight.output_margin
        y_hi = y_hi - nominal_out - tight.output_margin
        free_out = self._free_states(x_dev, u_prev_dev, d_dev)[self._out_rows]
        lower = np.concatenate([np.tile(-du_max, nc), np.tile(u_lo - u_prev_dev, nc),
                                np.tile(y_lo, np_) - free_out])
        upper = np.concatenate([np.tile(du_max, nc), np.tile(u_hi - u_prev_dev, nc),
                                np.tile(y_hi, np_) - free_out])
        return lower * self._row_scale, upper * self._row_scale

    # -- public ------------------------------------------------------------------------------
    @property
    def tightening(self) -> Tightening:
        return self._tightening

    def set_tightening(self, tightening: Tightening) -> None:
        """New tube margins; only the bound vectors of later solves change."""
        self._tightening = tightening

    def solve(self, x_dev: np.ndarray, u_prev_dev: np.ndarray, y_ref: np.ndarray,
              x_ref_terminal: np.ndarray, eta: float = 1.0,
              disturbance_dev: np.ndarray | None = None) -> QpResult:
        """Solve one step.

        Parameters
        ----------
        x_dev : ndarray, shape (4,)
            Current state deviation [m, m, rad, m/s].
        u_prev_dev : ndarray, shape (2,)
            Input applied at the previous step, deviation [rad, L].
        y_ref : ndarray, shape (Np, 3)
            Output reference r_1..r_Np, deviations [m, m, rad].
        x_ref_terminal : ndarray, shape (4,)
            Terminal state reference for the P term.
        eta : float
            Weight scaling, Q_adj = eta Q (> 0).
        disturbance_dev : ndarray, shape (4,), optional
            Observer estimate d_hat added to every predicted step (held over the horizon).

        Returns
        -------
        QpResult
        """
        np_, nc, n, m = self.prediction_horizon, self.control_horizon, STATE_DIM, INPUT_DIM
        x = np.asarray(x_dev, dtype=float).reshape(n)
        u_prev = np.asarray(u_prev_dev, dtype=float).reshape(m)
        r = np.asarray(y_ref, dtype=float).reshape(np_, OUTPUT_DIM)
        x_term = np.asarray(x_ref_terminal, dtype=float).reshape(n)
        d = np.zeros(n) if disturbance_dev is None else np.asarray(disturbance_dev, dtype=float).reshape(n)
        eta = float(eta)
        if not (all(np.all(np.isfinite(a)) for a in (x, u_prev, r, x_term, d)) and np.isfinite(eta)):
            return self._fallback(SolverStatus.NON_FINITE, x, u_prev, d, r, x_term, eta)
        if not eta > 0.0:
            return self._fallback(SolverStatus.ERROR, x, u_prev, d, r, x_term, 1.0)
        if eta != self._eta:
            self.backend.update_hessian(self._hessian_z(eta))
            self._eta = eta
        x_free = self._free_states(x, u_prev, d)
        s_p = eta if self.config.scale_terminal_with_eta else 1.0
        grad_du = (eta * self._grad_q @ (self._c_bar @ x_free - r.ravel())
                   + s_p * self._grad_p @ (x_free[-n:] - x_term))
        lower, upper = self._bounds(x, u_prev, d)
        if np.any(lower > upper):
            # Tightening left an empty box: no solver can help; say so instead of raising.
            return self._fallback(SolverStatus.PRIMAL_INFEASIBLE, x, u_prev, d, r, x_term, eta)
        sol = self.backend.solve(self._t.T @ grad_du, lower, upper)
        if sol.status not in (SolverStatus.SOLVED, SolverStatus.SOLVED_INACCURATE):
            shifted = self._shifted_plan(u_prev, lower, upper)
            if shifted is not None:
                # The previous plan, shifted by one step, still satisfies every constraint of
                # this step: a safer fallback than holding the input (which may drive the
                # predicted speed or heading out of bounds).
                res = self._result(sol.status, shifted, x, u_prev, d, r, x_term, eta, sol.iterations,
                                   sol.solve_time_s, is_fallback=True)
                self._last_inputs = res.inputs_dev[:self.control_horizon + 1].copy()  # the plan now flown
                return res
            return self._fallback(sol.status, x, u_prev, d, r, x_term, eta, sol.iterations, sol.solve_time_s)
        du = self._t @ sol.z
        result = self._result(sol.status, du, x, u_prev, d, r, x_term, eta, sol.iterations, sol.solve_time_s,
                              is_fallback=False)
        if not (np.all(np.isfinite(result.states_dev)) and np.isfinite(result.cost)):
            return self._fallback(SolverStatus.NON_FINITE, x, u_prev, d, r, x_term, eta, sol.iterations,
                                  sol.solve_time_s)
        self._last_inputs = result.inputs_dev[:self.control_horizon + 1].copy()
        return result

    def _shifted_plan(self, u_prev, lower, upper):
        """Increments that replay the last solved plan one step later, if still feasible, else None."""
        if self._last_inputs is None:
            return None
        nc = self.control_horizon
        plan = np.vstack([self._last_inputs[1:nc + 1], self._last_inputs[nc:nc + 1]])[:nc]  # u_1..u_Nc, held
        du = np.diff(np.vstack([u_prev, plan]), axis=0).ravel()
        az = self._a_z @ (self._t_inv @ du)
        tol = 1e-9 * (1.0 + np.abs(az))
        if np.all(az >= lower - tol) and np.all(az <= upper + tol):
            return du
        return None

    def _result(self, status, du, x, u_prev, d, r, x_term, eta, iterations, solve_time_s, is_fallback):
        np_, nc, n, m = self.prediction_horizon, self.control_horizon, STATE_DIM, INPUT_DIM
        inputs = np.tile(u_prev, np_) + self.prediction.hold @ du
        states = np.vstack([x, (self._free_states(x, u_prev, d) + self.prediction.s @ du).reshape(np_, n)])
        err = states[1:] @ self.model.c.T - r
        s_p = eta if self.config.scale_terminal_with_eta else 1.0
        e_term = states[-1] - x_term
        du2 = du.reshape(nc, m)
        cost = (eta * np.einsum('ij,jk,ik->', err, self.config.q_output, err)
                + np.einsum('ij,jk,ik->', du2, self.config.r_increment, du2)
                + s_p * e_term @ self.terminal.p @ e_term)
        return QpResult(status=status, input_increments_dev=du2, inputs_dev=inputs.reshape(np_, m),
                        states_dev=states, iterations=int(iterations), solve_time_s=float(solve_time_s),
                        cost=float(cost), is_fallback=is_fallback, backend=self.backend.name)

    def _fallback(self, status, x, u_prev, d, r, x_term, eta, iterations=0, solve_time_s=0.0) -> QpResult:
        """Hold the previous input (clipped to the actuator box); zeros replace non-finite data."""
        x, u_prev, d, r, x_term = (np.where(np.isfinite(a), a, 0.0) for a in (x, u_prev, d, r, x_term))
        u_lo, u_hi = self.config.limits.input_bounds_abs()
        u_hold = np.clip(u_prev, u_lo - self.model.u_nominal, u_hi - self.model.u_nominal)
        res = self._result(status, np.zeros(INPUT_DIM * self.control_horizon), x, u_hold, d, r, x_term,
                           eta if np.isfinite(eta) and eta > 0 else 1.0, iterations, solve_time_s,
                           is_fallback=True)
        if not (np.all(np.isfinite(res.states_dev)) and np.isfinite(res.cost)):
            # Overflowing data (finite but huge): report the nominal point rather than inf.
            res = QpResult(status=status, input_increments_dev=np.zeros((self.control_horizon, INPUT_DIM)),
                           inputs_dev=np.tile(u_hold, (self.prediction_horizon, 1)),
                           states_dev=np.zeros((self.prediction_horizon + 1, STATE_DIM)),
                           iterations=int(iterations), solve_time_s=float(solve_time_s), cost=0.0,
                           is_fallback=True, backend=self.backend.name)
        return res
