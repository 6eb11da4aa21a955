"""Discrete linearisation of the nonlinear plant at the paper's nominal point.

The Jacobian of one 10 s step of the real plant (``GliderPlant.step``, the RK4
kernel with its sub-steps) is taken by central differences, in the paper's layout:
state [x (m), y (m), psi (rad), v (m/s)], input [theta (rad), dB (L)]. Inputs are
perturbed in the actuators and their commands together, so they are held over the
step as a zero-order hold assumes. The nominal point is still water with no
depth-dependent buoyancy loss: the paper linearises the nominal model and leaves
depth and current effects to the lumped disturbance (Section 2.1).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from glider_plant import paper_model
from glider_plant.dynamics import BuoyancyLossTable, GliderPlant, with_actuators
from glider_plant.parameters import GliderParameters


@dataclass(frozen=True)
class Linearisation:
    """Discrete model of one step and its comparison with the printed matrices.

    Attributes
    ----------
    ad : ndarray, shape (4, 4)
    bd : ndarray, shape (4, 2)
        Input columns per rad of pitch and per litre of trim.
    ad_rel_err, bd_rel_err : ndarray, same shapes
        |plant - printed| / |printed| where the printed entry is nonzero, else nan.
    """

    ad: np.ndarray
    bd: np.ndarray
    ad_rel_err: np.ndarray
    bd_rel_err: np.ndarray

    @property
    def heading_speed_max_rel_err(self) -> tuple[float, float]:
        """Largest relative error over the nonzero printed entries of rows psi and v (Ad, Bd)."""
        return float(np.nanmax(self.ad_rel_err[2:])), float(np.nanmax(self.bd_rel_err[2:]))


def _relative_error(value: np.ndarray, printed: np.ndarray) -> np.ndarray:
    err = np.full(printed.shape, np.nan)
    nonzero = printed != 0
    err[nonzero] = np.abs(value[nonzero] - printed[nonzero]) / np.abs(printed[nonzero])
    return err


def linearise(params: GliderParameters | None = None, dt_s: float = paper_model.SAMPLING_TIME_S,
              depth_m: float = 500.0) -> Linearisation:
    """Central-difference Jacobian of one plant step at the nominal point, mid-dive."""
    p = params if params is not None else GliderParameters.from_paper()
    p = dataclasses.replace(p, dive_depth_m=max(p.dive_depth_m, depth_m + 100.0))
    plant = GliderPlant(p, current=None, buoyancy=BuoyancyLossTable.none())
    nominal = plant.initial_state([0.0], [0.0], [0.0], depth_m=[depth_m])
    command = plant.nominal_command(1, heading_rad=0.0)

    def step(x4: np.ndarray, u2: np.ndarray) -> np.ndarray:
        state = dataclasses.replace(nominal, x_m=np.array([x4[0]]), y_m=np.array([x4[1]]),
                                    heading_rad=np.array([x4[2]]), speed_mps=np.array([x4[3]]))
        pitch, trim_ml = u2[0], u2[1] * 1000.0
        state = with_actuators(state, pitch, trim_ml)
        cmd = dataclasses.replace(command, pitch_cmd_rad=np.array([pitch]), trim_cmd_ml=np.array([trim_ml]))
        new = plant.step(state, cmd, dt_s).state
        return np.array([new.x_m[0], new.y_m[0], new.heading_rad[0], new.speed_mps[0]])

    x0 = np.array([0.0, 0.0, 0.0, p.nominal_speed_mps])
    u0 = np.array([p.nominal_pitch_rad, p.nominal_trim_ml / 1000.0])
    x_eps = np.array([1.0, 1.0, 1e-4, 1e-4])
    u_eps = np.array([1e-4, 1e-4])
    ad = np.zeros((4, 4))
    bd = np.zeros((4, 2))
    for i in range(4):
        d = np.zeros(4)
        d[i] = x_eps[i]
        ad[:, i] = (step(x0 + d, u0) - step(x0 - d, u0)) / (2 * x_eps[i])
    for i in range(2):
        d = np.zeros(2)
        d[i] = u_eps[i]
        bd[:, i] = (step(x0, u0 + d) - step(x0, u0 - d)) / (2 * u_eps[i])
    return Linearisation(ad=ad, bd=bd, ad_rel_err=_relative_error(ad, paper_model.AD_PRINTED),
                         bd_rel_err=_relative_error(bd, paper_model.BD_PRINTED))
