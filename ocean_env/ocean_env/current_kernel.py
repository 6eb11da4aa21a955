"""Compiled evaluation of a CurrentField at N points and one time (the plant's call).

The plant asks for the current at its N gliders once per 10 s step. With numpy, a
field of four vortices, a wind current, a background and a tide costs about 80
array operations on N-element arrays, dominated by per-operation overhead for
small N (measured about 100 us per call for N = 5, most of a plant step). The
same formulas as scalar loops, compiled with numba, take about a microsecond.
``CurrentField.velocity`` uses this path only for 1-D points at a scalar time;
the numpy path stays the reference (ocean_env/test checks the two agree).

Parameter packing (see ``CurrentField._packed``):
vortices (K, 8): center_x, center_y, drift_east, drift_north, circulation, core_radius,
                 growth_rate, depth_scale (inf = depth-uniform)
wind (8,): present (0/1), surface_speed, direction, ekman_depth, sense (+1 north, -1 south),
           modulation_fraction, modulation_period, modulation_phase
uniform (2,): east, north
tides (T, 4): amplitude, direction, period, phase
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def velocity_at_points(x, y, depth, t, vortices, wind, uniform, tides, out):
    n = x.shape[0]
    two_pi = 2.0 * math.pi
    tide_e = 0.0
    tide_n = 0.0
    for k in range(tides.shape[0]):
        amplitude = tides[k, 0] * math.cos(two_pi * t / tides[k, 2] + tides[k, 3])
        tide_e += amplitude * math.cos(tides[k, 1])
        tide_n += amplitude * math.sin(tides[k, 1])
    modulation = 0.0
    if wind[0] > 0.0:
        modulation = 1.0 + wind[5] * math.sin(two_pi * t / wind[6] + wind[7])
    for i in range(n):
        z = max(depth[i], 0.0)
        ve = 0.0
        vn = 0.0
        for k in range(vortices.shape[0]):
            cx = vortices[k, 0] + vortices[k, 2] * t
            cy = vortices[k, 1] + vortices[k, 3] * t
            dx = x[i] - cx
            dy = y[i] - cy
            rc = vortices[k, 5]
            s = (dx * dx + dy * dy) / (rc * rc)
            # u_theta / r = Gamma / (2 pi rc^2) (1 - exp(-s)) / s, finite (-> 1) at the centre.
            ratio = 1.0 - 0.5 * s if s < 1e-8 else -math.expm1(-s) / s
            scale = vortices[k, 4] * math.exp(vortices[k, 6] * t) / (two_pi * rc * rc) * ratio
            if math.isfinite(vortices[k, 7]):
                scale *= math.exp(-z / vortices[k, 7])
            ve -= scale * dy
            vn += scale * dx
        if wind[0] > 0.0:
            zeta = z / wind[3]
            speed = wind[1] * modulation * math.exp(-zeta)
            direction = wind[2] - wind[4] * zeta
            ve += speed * math.cos(direction)
            vn += speed * math.sin(direction)
        out[i, 0] = ve + uniform[0] + tide_e
        out[i, 1] = vn + uniform[1] + tide_n
        out[i, 2] = 0.0


def empty_tables() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    return np.zeros((0, 8)), np.zeros(8), np.zeros(2), np.zeros((0, 4))
