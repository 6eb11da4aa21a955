"""The plant's integration kernel: one control step of N gliders, compiled with numba.

Profiling the numpy version showed that for a 5-glider fleet about 170 us of each
step went into per-operation overhead of numpy on 5-element arrays (about 300 tiny
operations), which alone put a 25 h mission (9000 steps) at 1.9 s. The same
arithmetic as scalar loops, compiled by numba, takes a few microseconds. The
function stays plain Python: ``step_kernel.py_func`` runs it uncompiled (the tests
compare the two).

All inputs are float64 arrays of shape (N,) unless noted; outputs are written into
the ``out_*`` arrays. ``coef`` packs the scalar parameters (see ``COEF_FIELDS``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

COEF_FIELDS = (
    "dt_s", "substeps", "pitch_min_rad", "pitch_max_rad", "trim_min_ml", "trim_max_ml",
    "pitch_slew_rad_per_s", "trim_slew_ml_per_s", "inflection_pump_ml_per_s",
    "nominal_speed_mps", "nominal_pitch_rad", "nominal_trim_ml",
    "autopilot_gain_per_s", "heading_speed_coupling_per_m", "heading_pitch_coupling_per_s",
    "heading_trim_coupling_per_ml_s", "speed_heading_coupling_mps2", "speed_time_constant_s",
    "glide_angle_rad", "glide_angle_pitch_gain", "base_buoyancy_ml", "speed_factor",
    "dive_depth_m", "surface_depth_m", "pump_efficiency", "hotel_power_w", "active_power_w",
    "pitch_energy_j_per_rad", "table_step_m", "heading_forcing_limit_per_s", "speed_coupling_error_scale",
)
(DT, NSUB, PMIN, PMAX, TMIN, TMAX, PSLEW, TSLEW, PUMP, V0, P0, T0, KA, CPV, CPP, CPT, CVP, TAU, XI0, KXI,
 BASE, SF, DIVE_D, SURF_D, ETA, HOTEL, ACTIVE, PITCH_J, TABLE_DZ, FMAX, ESCALE) = range(len(COEF_FIELDS))


@numba.njit(cache=True)
def _table(values, depth, dz):
    # Linear interpolation on the uniform depth grid of the buoyancy table.
    pos = depth / dz
    if pos <= 0.0:
        return values[0]
    i = int(pos)
    if i >= values.shape[0] - 1:
        return values[values.shape[0] - 1]
    frac = pos - i
    return values[i] * (1.0 - frac) + values[i + 1] * frac


@numba.njit(cache=True)
def _stage(pitch, trim, engine, loss, coef):
    net = engine - loss
    xi = coef[XI0] + coef[KXI] * (pitch - coef[P0])
    v_ss = coef[SF] * math.sqrt(abs(net)) * math.cos(xi)
    sign = 1.0 if net > 0.0 else (-1.0 if net < 0.0 else 0.0)
    sink = -sign * math.tan(xi)
    forcing = coef[CPP] * (pitch - coef[P0]) + coef[CPT] * (trim - coef[T0]) - coef[CPV] * coef[V0]
    return v_ss, sink, forcing


@numba.njit(cache=True)
def step_kernel(t_s, x, y, depth, psi, v, pitch, trim, engine, phase, energy,
                pitch_cmd, trim_cmd, heading_cmd, active, cx, cy, loss_table, pressure_table, coef,
                out_x, out_y, out_depth, out_psi, out_v, out_pitch, out_trim, out_engine, out_phase, out_energy,
                out_pitch_clamped, out_trim_clamped, out_pump_j, out_pitch_j):
    """Advance N gliders by one control step of ``coef[DT]`` seconds (see glider_plant.dynamics)."""
    n = x.shape[0]
    dt = coef[DT]
    nsub = int(coef[NSUB])
    h = dt / nsub
    inv_tau = 1.0 / coef[TAU]
    ka = coef[KA]
    cpv = coef[CPV]
    cvp = coef[CVP]
    # The identified couplings are small-signal; beyond it their effect saturates (tanh keeps
    # the linearisation): heading forcing by pitch, trim and speed deviations at fmax, and the
    # heading error's effect on speed at an error of about escale.
    fmax = coef[FMAX]
    escale = coef[ESCALE]
    for i in range(n):
        pc = min(max(pitch_cmd[i], coef[PMIN]), coef[PMAX])
        tc = min(max(trim_cmd[i], coef[TMIN]), coef[TMAX])
        out_pitch_clamped[i] = pc != pitch_cmd[i]
        out_trim_clamped[i] = tc != trim_cmd[i]
        # Rate-limited ramps towards the commands, known for the whole step.
        pmove = min(max(pc - pitch[i], -coef[PSLEW] * dt), coef[PSLEW] * dt)
        tmove = min(max(tc - trim[i], -coef[TSLEW] * dt), coef[TSLEW] * dt)
        prate = coef[PSLEW] if pmove > 0 else -coef[PSLEW]
        trate = coef[TSLEW] if tmove > 0 else -coef[TSLEW]
        pdone = abs(pmove) / coef[PSLEW]
        tdone = abs(tmove) / coef[TSLEW]
        ph = phase[i]
        e0 = engine[i]
        loss = _table(loss_table, depth[i], coef[TABLE_DZ])
        hc = heading_cmd[i]
        xi_ = x[i]
        yi_ = y[i]
        zi = depth[i]
        p_ = psi[i]
        v_ = v[i]
        e_end = e0
        for j in range(nsub):
            # Stage inputs at the start, middle and end of the sub-step.
            vs0 = 0.0
            sk0 = 0.0
            f0 = 0.0
            vs1 = 0.0
            sk1 = 0.0
            f1 = 0.0
            vs2 = 0.0
            sk2 = 0.0
            f2 = 0.0
            for s in range(3):
                tau = (j + 0.5 * s) * h
                pt = pitch[i] + prate * min(tau, pdone)
                tt = trim[i] + trate * min(tau, tdone)
                target = ph * (coef[BASE] + tt)
                reach = coef[PUMP] * tau
                et = e0 + min(max(target - e0, -reach), reach)
                if j == nsub - 1 and s == 2:
                    e_end = et
                vs, sk, f = _stage(pt, tt, et, loss, coef)
                if s == 0:
                    vs0, sk0, f0 = vs, sk, f
                elif s == 1:
                    vs1, sk1, f1 = vs, sk, f
                else:
                    vs2, sk2, f2 = vs, sk, f
            e1 = math.sin(p_ - hc)
            dp1 = fmax * math.tanh((f0 + cpv * v_) / fmax) - ka * e1
            dv1 = (vs0 - v_) * inv_tau + cvp * escale * math.tanh(e1 / escale)
            p2 = p_ + 0.5 * h * dp1
            v2 = v_ + 0.5 * h * dv1
            e2 = math.sin(p2 - hc)
            dp2 = fmax * math.tanh((f1 + cpv * v2) / fmax) - ka * e2
            dv2 = (vs1 - v2) * inv_tau + cvp * escale * math.tanh(e2 / escale)
            p3 = p_ + 0.5 * h * dp2
            v3 = v_ + 0.5 * h * dv2
            e3 = math.sin(p3 - hc)
            dp3 = fmax * math.tanh((f1 + cpv * v3) / fmax) - ka * e3
            dv3 = (vs1 - v3) * inv_tau + cvp * escale * math.tanh(e3 / escale)
            p4 = p_ + h * dp3
            v4 = v_ + h * dv3
            e4 = math.sin(p4 - hc)
            dp4 = fmax * math.tanh((f2 + cpv * v4) / fmax) - ka * e4
            dv4 = (vs2 - v4) * inv_tau + cvp * escale * math.tanh(e4 / escale)
            w = h / 6.0
            xi_ += w * (v_ * math.cos(p_) + 2.0 * (v2 * math.cos(p2) + v3 * math.cos(p3)) + v4 * math.cos(p4)) \
                + h * cx[i]
            yi_ += w * (v_ * math.sin(p_) + 2.0 * (v2 * math.sin(p2) + v3 * math.sin(p3)) + v4 * math.sin(p4)) \
                + h * cy[i]
            zi += w * (v_ * sk0 + 2.0 * (v2 + v3) * sk1 + v4 * sk2)
            p_ += w * (dp1 + 2.0 * (dp2 + dp3) + dp4)
            v_ = max(v_ + w * (dv1 + 2.0 * (dv2 + dv3) + dv4), 0.0)
        zi = max(zi, 0.0)
        # Wrap to (-pi, pi].
        two_pi = 2.0 * math.pi
        p_ = p_ + math.pi - two_pi * math.floor((p_ + math.pi) / two_pi)
        if p_ <= 0.0:
            p_ += two_pi
        p_ -= math.pi
        pitch_end = pitch[i] + prate * min(dt, pdone)
        trim_end = trim[i] + trate * min(dt, tdone)
        # Pumping oil out (raising the engine volume) works against the pressure at depth.
        pumped_out = max(e_end - e0, 0.0)
        pump_j = _table(pressure_table, zi, coef[TABLE_DZ]) * pumped_out * 1e-6 / coef[ETA]
        pitch_j = abs(pitch_end - pitch[i]) * coef[PITCH_J]
        power = coef[HOTEL] + (coef[ACTIVE] if active[i] else 0.0)
        # Reverse at the ends of the dive cycle (checked once per step: at most 2 m overshoot).
        if ph < 0 and zi >= coef[DIVE_D]:
            ph = 1
        elif ph > 0 and zi <= coef[SURF_D]:
            ph = -1
        out_x[i] = xi_
        out_y[i] = yi_
        out_depth[i] = zi
        out_psi[i] = p_
        out_v[i] = v_
        out_pitch[i] = pitch_end
        out_trim[i] = trim_end
        out_engine[i] = e_end
        out_phase[i] = ph
        out_energy[i] = energy[i] + power * dt + pump_j + pitch_j
        out_pump_j[i] = pump_j
        out_pitch_j[i] = pitch_j


def pack_coefficients(values: dict[str, float]) -> np.ndarray:
    """The ``coef`` array from a mapping of every name in ``COEF_FIELDS``."""
    missing = [name for name in COEF_FIELDS if name not in values]
    if missing:
        raise ValueError(f"kernel coefficients missing: {missing}")
    return np.array([float(values[name]) for name in COEF_FIELDS])
