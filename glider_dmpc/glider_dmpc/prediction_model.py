"""Linear prediction model of the DMPC (Section 3.1 of Lu et al. 2026) and its LQR terminal ingredients.

The model is written in deviations from the paper's nominal gliding point
x0 = [0 m, 0 m, 0 rad, 0.35 m/s], u0 = [3 deg, 20 mL]:

    x(k+1) = Ad x(k) + Bd u(k) (+ d(k)),    y(k) = C x(k)

with state x = [x (m), y (m), psi (rad), v (m/s)], input u = [theta (rad), dB (L)]
and output y = [x, y, psi]. Inputs in rad and litres are the units that make the
printed numbers plausible (../shared/notes/paper-reading-notes.md). The x/y axes are
those of the frame in which the model was linearised (psi = 0 along its x axis).

Terminal weight P and gain K come from the discrete algebraic Riccati equation,
computed here, never copied from the paper. Sign convention: ``K`` has the minus
sign folded in, u = K x, so that A_K = Ad + Bd K is Schur stable. This is the
convention of the paper's tube law u = v + K (x - x_bar) and of A_K = Ad + Bd K
(Section 3.4); the paper's printed formula K = (R + Bd'P Bd)^-1 Bd'P Ad is the
negative of ours.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from glider_plant import paper_model

STATE_DIM = 4
INPUT_DIM = 2
OUTPUT_DIM = 3
# Index of each state in x = [x, y, psi, v].
IX_X, IX_Y, IX_PSI, IX_V = 0, 1, 2, 3
# Index of each input in u = [theta, dB].
IU_PITCH, IU_BUOYANCY = 0, 1

Q_OUTPUT_DMPC = np.diag([12.0, 12.0, 6.0])
R_INCREMENT_DMPC = np.diag([0.08, 0.08])
Q_OUTPUT_MPC = np.diag([10.0, 10.0, 5.0])
R_INCREMENT_MPC = np.diag([0.1, 0.1])


class ModelSource(enum.Enum):
    """Where the prediction matrices come from.

    PRINTED
        The paper's Ad, Bd, C in the layout of the reading notes (default). It is
        the model the paper's P was computed from.
    PLANT
        Position rows (x, y) of Ad and Bd from this project's nonlinear plant, by
        central differences of one 10 s step (``glider_plant.linearize.linearise``);
        heading/speed rows as printed (the plant is calibrated to reproduce them).
        The printed position rows look like a constant-over-the-step approximation
        (Ad[0,3] = 9.61 where the plant gives 8.68, zero position rows in Bd); the
        plant's rows predict our own simulator better.
    """

    PRINTED = 'printed'
    PLANT = 'plant'


@dataclass(frozen=True)
class PredictionModel:
    """Discrete linear model in deviations from the nominal point.

    Attributes
    ----------
    ad : ndarray, shape (4, 4)
        State matrix per step; state [x (m), y (m), psi (rad), v (m/s)].
    bd : ndarray, shape (4, 2)
        Input matrix per step; columns per rad of pitch and per litre of buoyancy.
    c : ndarray, shape (3, 4)
        Output matrix, y = [x, y, psi].
    sampling_time_s : float
        Ts (s).
    x_nominal : ndarray, shape (4,)
        Nominal state [m, m, rad, m/s] that the deviations are taken from.
    u_nominal : ndarray, shape (2,)
        Nominal input [rad, L].
    source : ModelSource
    """

    ad: np.ndarray
    bd: np.ndarray
    c: np.ndarray
    sampling_time_s: float
    x_nominal: np.ndarray
    u_nominal: np.ndarray
    source: ModelSource

    def __post_init__(self) -> None:
        shapes = {'ad': (STATE_DIM, STATE_DIM), 'bd': (STATE_DIM, INPUT_DIM), 'c': (OUTPUT_DIM, STATE_DIM),
                  'x_nominal': (STATE_DIM,), 'u_nominal': (INPUT_DIM,)}
        for name, shape in shapes.items():
            value = np.array(getattr(self, name), dtype=float)
            if value.shape != shape or not np.all(np.isfinite(value)):
                raise ValueError(f'{name} must be finite with shape {shape}, got {value.shape}')
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        if not (self.sampling_time_s > 0.0):
            raise ValueError('sampling_time_s must be positive')

    def step(self, x_dev: np.ndarray, u_dev: np.ndarray, d_dev: np.ndarray | None = None) -> np.ndarray:
        """One step x(k+1) = Ad x + Bd u + d in deviations; shapes (4,), (2,), (4,) -> (4,)."""
        nxt = self.ad @ x_dev + self.bd @ u_dev
        return nxt if d_dev is None else nxt + d_dev


def prediction_model(model_source: ModelSource | str = ModelSource.PRINTED) -> PredictionModel:
    """Build the prediction model.

    Parameters
    ----------
    model_source : ModelSource or {'printed', 'plant'}
        'printed' (default): the paper's matrices. 'plant': the plant's own ZOH
        position rows with the printed heading/speed rows (see ``ModelSource``).

    Returns
    -------
    PredictionModel
    """
    source = ModelSource(model_source)
    ad = paper_model.AD_PRINTED.copy()
    bd = paper_model.BD_PRINTED.copy()
    if source is ModelSource.PLANT:
        # Imported here: linearising runs the plant (about 1 s) and is not needed otherwise.
        from glider_plant.linearize import linearise
        lin = linearise(dt_s=paper_model.SAMPLING_TIME_S)
        ad[:2] = lin.ad[:2]
        bd[:2] = lin.bd[:2]
    return PredictionModel(
        ad=ad, bd=bd, c=paper_model.C_PRINTED.copy(), sampling_time_s=paper_model.SAMPLING_TIME_S,
        x_nominal=np.array([0.0, 0.0, 0.0, paper_model.NOMINAL_SPEED_MPS]),
        u_nominal=np.array([paper_model.NOMINAL_PITCH_RAD, paper_model.NOMINAL_BUOYANCY_ML / 1000.0]),
        source=source)


@dataclass(frozen=True)
class TerminalIngredients:
    """LQR terminal weight and gain for a model and weights.

    Attributes
    ----------
    p : ndarray, shape (4, 4)
        Terminal weight, the stabilising solution of the DARE for (Ad, Bd, C'QC, R).
        Units: cost per (m^2, m^2, rad^2, (m/s)^2) on the diagonal.
    k : ndarray, shape (2, 4)
        Gain with the minus sign folded in, u = K x:
        K = -(R + Bd'P Bd)^-1 Bd'P Ad. Rows rad and L per unit of state.
    a_k : ndarray, shape (4, 4)
        Closed loop Ad + Bd K (Schur stable).
    spectral_radius : float
        rho(A_K), < 1.
    """

    p: np.ndarray
    k: np.ndarray
    a_k: np.ndarray
    spectral_radius: float


def terminal_ingredients(model: PredictionModel, q_output: np.ndarray = Q_OUTPUT_DMPC,
                         r_input: np.ndarray = R_INCREMENT_DMPC) -> TerminalIngredients:
    """Solve the DARE for the terminal weight and the stabilising gain.

    Parameters
    ----------
    model : PredictionModel
    q_output : ndarray, shape (3, 3)
        Output weight Q; the state weight is C'QC.
    r_input : ndarray, shape (2, 2)
        Input weight R. The paper uses the MPC's increment weight here (Section 3.2
        and the P it prints); the DARE weighs the input itself.

    Returns
    -------
    TerminalIngredients

    Raises
    ------
    ValueError
        When the DARE has no stabilising solution (the returned K would not be Schur).
    """
    q_state = model.c.T @ q_output @ model.c
    try:
        p = scipy.linalg.solve_discrete_are(model.ad, model.bd, q_state, r_input)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(f'DARE has no stabilising solution: {exc}') from exc
    p = 0.5 * (p + p.T)
    k = -np.linalg.solve(r_input + model.bd.T @ p @ model.bd, model.bd.T @ p @ model.ad)
    a_k = model.ad + model.bd @ k
    rho = float(np.max(np.abs(np.linalg.eigvals(a_k))))
    if not rho < 1.0:
        raise ValueError(f'A + B K is not Schur stable (spectral radius {rho})')
    return TerminalIngredients(p=p, k=k, a_k=a_k, spectral_radius=rho)
