"""Exact event-driven simulation of the Filippov system (1)-(4).

Each disc is in one of three modes: slipping forwards (+1), slipping backwards (-1) or sticking
(0). While a disc slips, its friction is the single-valued slip branch of its law; while it
sticks, its velocity is exactly zero and its friction is whatever torque keeps it at rest (the
*required* static torque, from the equations of motion with ``d omega / dt = 0``)::

    upper:  T_req_u = k_m u + k_theta alpha + c_theta (omega_l - omega_u)
    lower:  T_req_l =       - k_theta alpha - c_theta (omega_l - omega_u)

A sticking disc stays stuck while ``T_req`` lies in its static interval
``[-T_c(0-), T_c(0+)]`` (eq. 2). Mode switches are events located on the integrator's dense
output to machine precision: a slipping disc reaching ``omega = 0`` (it sticks if its required
torque lies in the static interval, otherwise it reverses), a sticking disc whose required torque
leaves the interval (it breaks away in that direction), and steps of the piecewise-constant
voltage ``u(t)`` (integration stops exactly at each step). There is no smoothing or
regularisation of the friction: the discontinuity is handled exactly (the "switch model" idea
of Leine & Nijmeijer, ref. [28] of the paper, without its stiction band).

Integrator: Dormand-Prince 8(5,3) with its 7th-order dense output and scipy's step-size control
(same coefficients and error norm as ``scipy.integrate.solve_ivp(method="DOP853")``), compiled
with numba. The numba functions are cached on disk (``cache=True``), so the compile cost is paid
once per machine; :func:`warm_up` triggers it.

State vector (``n = 4 + nz_u + nz_l + 2``)::

    [alpha, omega_u, omega_l, theta_u, z_u..., z_l..., W_motor, W_dissipated]

``z_u``/``z_l`` are internal friction states (none for the paper's laws); ``W_motor`` and
``W_dissipated`` are the work done by the motor and the energy dissipated by friction and string
damping since the start [J]; they are quadratures, left out of the error control.

Adding a friction law: a class in :mod:`stickslip.model` with a new ``kernel_kind``, and a branch
in :func:`_slip_torque`, :func:`_static_limits` and :func:`_state_derivative` below. The mode
logic and the state layout need no change.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numba
import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy.integrate._ivp import dop853_coefficients as _dop

from .model import (
    KIND_ASYMMETRIC_COULOMB_VISCOUS,
    KIND_EXTENDED_STRIBECK,
    KIND_STRIBECK_VISCOUS,
    FrictionLaw,
    Parameters,
)

FloatArray = npt.NDArray[np.float64]

# Indices of the state vector.
ALPHA, OMEGA_U, OMEGA_L, THETA_U = 0, 1, 2, 3
UPPER, LOWER = 0, 1
DISC_NAMES = ("upper", "lower")
MODE_NAMES = {-1: "slip-", 0: "stick", 1: "slip+"}

# Kernel status codes.
_OK, _MAX_STEPS, _STEP_TOO_SMALL, _SWITCH_CAPACITY = 0, 1, 2, 3
_STATUS_MESSAGES = {
    _OK: "The solver successfully reached the end of the integration interval.",
    _MAX_STEPS: "Maximum number of steps reached.",
    _STEP_TOO_SMALL: "Required step size is less than spacing between numbers.",
    _SWITCH_CAPACITY: "Mode-switch buffer full (internal; retried with a larger buffer).",
}

# DOP853 tableau as used by scipy (Hairer, Norsett & Wanner, Solving ODEs I, II.10).
_N_STAGES = _dop.N_STAGES
_A = np.ascontiguousarray(_dop.A, dtype=np.float64)
_B = np.ascontiguousarray(_dop.B, dtype=np.float64)
_C = np.ascontiguousarray(_dop.C, dtype=np.float64)
_D = np.ascontiguousarray(_dop.D, dtype=np.float64)
_E3 = np.ascontiguousarray(_dop.E3, dtype=np.float64)
_E5 = np.ascontiguousarray(_dop.E5, dtype=np.float64)
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
_ERROR_EXPONENT = -1.0 / 8.0

_jit = numba.njit(cache=True, nogil=True)
# Small helpers are inlined at numba-IR level: a plain call would pass every array argument with
# reference-count updates, which costs more than the arithmetic.
_jit_inline = numba.njit(cache=True, nogil=True, inline="always")


# ---------------------------------------------------------------------------------------------
# Friction laws inside the kernel (one branch per ``kernel_kind``)
# ---------------------------------------------------------------------------------------------
@_jit_inline
def _slip_torque(kind, fp, disc, omega, direction, theta, y, z0):
    """Friction torque while slipping in ``direction``, continued smoothly through 0.

    ``fp[disc]`` holds the law's parameters, ``y[z0:]`` its internal states (if any).
    """
    s = float(direction)
    if kind == KIND_ASYMMETRIC_COULOMB_VISCOUS:  # eq. (3): T_su, dT_su, b_u, db_u
        return s * (fp[disc, 0] + fp[disc, 1] * s) + (fp[disc, 2] + fp[disc, 3] * s) * omega
    if kind == KIND_STRIBECK_VISCOUS:  # eq. (4): T_sl, T_cl, omega_sl, delta_sl, b_l
        x = abs(omega) / fp[disc, 2]
        decay = math.exp(-math.exp(fp[disc, 3] * math.log(x))) if x > 0.0 else 1.0
        return s * (fp[disc, 1] + (fp[disc, 0] - fp[disc, 1]) * decay) + fp[disc, 4] * omega
    if kind == KIND_EXTENDED_STRIBECK:
        g, level, b = _extended_parts(fp, disc, omega, theta, y, z0)
        return g * s * level + b * omega
    return np.nan


@_jit_inline
def _extended_parts(fp, disc, omega, theta, y, z0):
    """Ripple factor, Stribeck level and viscous coefficient of ``ExtendedStribeck``."""
    g = 1.0 + fp[disc, 5] * math.cos(fp[disc, 7] * theta + fp[disc, 6])
    visc = math.exp(-fp[disc, 12] * y[z0 + 2])
    v = y[z0] if fp[disc, 8] > 0.0 else omega
    x = abs(v) / (fp[disc, 2] / visc)
    decay = math.exp(-math.exp(fp[disc, 3] * math.log(x))) if x > 0.0 else 1.0
    level = fp[disc, 1] + (fp[disc, 0] + y[z0 + 1] - fp[disc, 1]) * decay
    return g, level, fp[disc, 4] * visc


@_jit_inline
def _static_limits(kind, fp, disc, theta, y, z0):
    """Static interval ``(-T_c(0-), T_c(0+))``."""
    if kind == KIND_ASYMMETRIC_COULOMB_VISCOUS:
        return -(fp[disc, 0] - fp[disc, 1]), fp[disc, 0] + fp[disc, 1]
    if kind == KIND_STRIBECK_VISCOUS:
        return -fp[disc, 0], fp[disc, 0]
    if kind == KIND_EXTENDED_STRIBECK:
        g, level, _ = _extended_parts(fp, disc, 0.0, theta, y, z0)
        return -g * level, g * level
    return np.nan, np.nan


@_jit_inline
def _state_derivative(kind, fp, disc, omega, mode, theta, y, z0, nz, out, row):
    """Time derivative of a law's internal states into ``out[row, z0:z0+nz]``."""
    if kind == KIND_EXTENDED_STRIBECK:
        tau_m = fp[disc, 8]
        out[row, z0] = (omega - y[z0]) / tau_m if tau_m > 0.0 else 0.0
        if mode == 0:
            out[row, z0 + 1] = (fp[disc, 9] - y[z0 + 1]) / fp[disc, 10]
            power = 0.0
        else:
            out[row, z0 + 1] = -y[z0 + 1] / fp[disc, 11]
            power = _slip_torque(kind, fp, disc, omega, mode, theta, y, z0) * omega
        out[row, z0 + 2] = (power - fp[disc, 14] * y[z0 + 2]) / fp[disc, 13]
        return
    for i in range(nz):
        out[row, z0 + i] = 0.0


# ---------------------------------------------------------------------------------------------
# Equations of motion
# ---------------------------------------------------------------------------------------------
@_jit_inline
def _rhs(y, u, mode_u, mode_l, kinds, fparams, z_off, nz, mech, out, row):
    """Right-hand side in the current modes, written to ``out[row]``."""
    J_u, J_A, k_theta, k_m, c_theta = mech[0], mech[1], mech[2], mech[3], mech[4]
    alpha, omega_u, omega_l, theta_u = y[0], y[1], y[2], y[3]
    theta_l = theta_u + alpha
    coupling = k_theta * alpha + c_theta * (omega_l - omega_u)  # string torque on the upper disc
    T_fu = 0.0
    T_fl = 0.0
    if mode_u == 0:
        out[row, 1] = 0.0
    else:
        T_fu = _slip_torque(kinds[0], fparams, 0, omega_u, mode_u, theta_u, y, z_off[0])
        out[row, 1] = (k_m * u + coupling - T_fu) / J_u
    if mode_l == 0:
        out[row, 2] = 0.0
    else:
        T_fl = _slip_torque(kinds[1], fparams, 1, omega_l, mode_l, theta_l, y, z_off[1])
        out[row, 2] = (-coupling - T_fl) / J_A
    out[row, 0] = omega_l - omega_u
    out[row, 3] = omega_u
    _state_derivative(kinds[0], fparams, 0, omega_u, mode_u, theta_u, y, z_off[0], nz[0], out,
                      row)
    _state_derivative(kinds[1], fparams, 1, omega_l, mode_l, theta_l, y, z_off[1], nz[1], out,
                      row)
    n = y.shape[0]
    out[row, n - 2] = k_m * u * omega_u
    out[row, n - 1] = T_fu * omega_u + T_fl * omega_l + c_theta * (omega_l - omega_u) ** 2


@_jit_inline
def _required_torque(disc, y, u, mech):
    """Torque static friction must supply to keep ``disc`` at rest."""
    coupling = mech[2] * y[0] + mech[4] * (y[2] - y[1])
    if disc == 0:
        return mech[3] * u + coupling
    return -coupling


@_jit_inline
def _limits(disc, y, kinds, fparams, z_off, nz):
    theta = y[3] if disc == 0 else y[3] + y[0]
    return _static_limits(kinds[disc], fparams, disc, theta, y, z_off[disc])


@_jit_inline
def _switch_function(disc, mode, y, u, kinds, fparams, z_off, nz, mech):
    """<= 0 while ``disc`` may stay in ``mode``; its zero crossing is the mode-switch event."""
    if mode != 0:
        return -mode * y[1 + disc]
    lo, hi = _limits(disc, y, kinds, fparams, z_off, nz)
    T_req = _required_torque(disc, y, u, mech)
    return max(T_req - hi, lo - T_req)


@_jit_inline
def _resolve_mode(disc, y, u, kinds, fparams, z_off, nz, mech):
    """Mode of a disc at rest (``omega = 0``): stick if the required torque is admissible."""
    lo, hi = _limits(disc, y, kinds, fparams, z_off, nz)
    T_req = _required_torque(disc, y, u, mech)
    if T_req > hi:
        return 1
    if T_req < lo:
        return -1
    return 0


# ---------------------------------------------------------------------------------------------
# DOP853 pieces
# ---------------------------------------------------------------------------------------------
@_jit
def _dense_coefficients(y_old, y_new, f_old, f_new, K, h, F):
    n = y_old.shape[0]
    for i in range(n):
        dyi = y_new[i] - y_old[i]
        F[0, i] = dyi
        F[1, i] = h * f_old[i] - dyi
        F[2, i] = 2.0 * dyi - h * (f_new[i] + f_old[i])
    for r in range(4):
        for i in range(n):
            acc = 0.0
            for s in range(16):
                acc += _D[r, s] * K[s, i]
            F[3 + r, i] = h * acc


@_jit
def _dense_eval(y_old, F, x, out):
    n = y_old.shape[0]
    for i in range(n):
        v = 0.0
        for k in range(6, -1, -1):  # Horner-like scheme of scipy's Dop853DenseOutput
            v += F[k, i]
            if (6 - k) % 2 == 0:
                v *= x
            else:
                v *= 1.0 - x
        out[i] = v + y_old[i]


@_jit
def _extra_stages(y, u, mode_u, mode_l, K, h, kinds, fparams, z_off, nz, mech, ytmp):
    n = y.shape[0]
    for s in range(_N_STAGES + 1, 16):
        for i in range(n):
            acc = 0.0
            for j in range(s):
                acc += _A[s, j] * K[j, i]
            ytmp[i] = y[i] + h * acc
        _rhs(ytmp, u, mode_u, mode_l, kinds, fparams, z_off, nz, mech, K, s)


@_jit
def _initial_step(y, f, u, mode_u, mode_l, kinds, fparams, z_off, nz, mech, n_err, rtol, atol,
                  h_max, ytmp, ftmp):
    """Hairer's starting step (scipy's ``select_initial_step``), order 8."""
    d0 = 0.0
    d1 = 0.0
    for i in range(n_err):
        sc = atol + abs(y[i]) * rtol
        d0 += (y[i] / sc) ** 2
        d1 += (f[i] / sc) ** 2
    d0 = np.sqrt(d0 / n_err)
    d1 = np.sqrt(d1 / n_err)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, h_max)
    for i in range(y.shape[0]):
        ytmp[i] = y[i] + h0 * f[i]
    _rhs(ytmp, u, mode_u, mode_l, kinds, fparams, z_off, nz, mech, ftmp, 0)
    d2 = 0.0
    for i in range(n_err):
        sc = atol + abs(y[i]) * rtol
        d2 += ((ftmp[0, i] - f[i]) / sc) ** 2
    d2 = np.sqrt(d2 / n_err) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    return min(100.0 * h0, h1, h_max)


@_jit
def _locate(disc, mode, y_old, F, u, kinds, fparams, z_off, nz, mech, ytmp):
    """Zero of the switch function on the step's dense output, as a fraction of the step.

    Bracket [0, 1] with g(0) <= 0 < g(1); Illinois regula falsi refined to a few ulps.
    """
    a, b = 0.0, 1.0
    _dense_eval(y_old, F, a, ytmp)
    ga = _switch_function(disc, mode, ytmp, u, kinds, fparams, z_off, nz, mech)
    _dense_eval(y_old, F, b, ytmp)
    gb = _switch_function(disc, mode, ytmp, u, kinds, fparams, z_off, nz, mech)
    side = 0
    for _ in range(200):
        if b - a <= 4e-16:
            break
        x = (a * gb - b * ga) / (gb - ga)
        if not (a < x < b):
            x = 0.5 * (a + b)
        _dense_eval(y_old, F, x, ytmp)
        gx = _switch_function(disc, mode, ytmp, u, kinds, fparams, z_off, nz, mech)
        if gx > 0.0:
            b, gb = x, gx
            if side == 1:
                ga *= 0.5
            side = 1
        else:
            a, ga = x, gx
            if side == -1:
                gb *= 0.5
            side = -1
        if gx == 0.0:
            return x
    return b


@_jit
def _integrate(y0, modes0, kinds, fparams, z_off, nz, mech, u_times, u_values, t0, t_end,
               t_eval, rtol, atol, h_max, max_steps, switch_capacity):
    n = y0.shape[0]
    n_err = n - 2
    n_eval = t_eval.shape[0]
    y = y0.copy()
    y_new = np.empty(n)
    fb = np.empty((2, n))  # derivative at the step's start (row 0) and end (row 1)
    ytmp = np.empty(n)
    ftmp = np.empty((1, n))
    K = np.zeros((16, n))
    F = np.empty((7, n))
    y_out = np.full((n_eval, n), np.nan)
    mode_out = np.zeros((n_eval, 2), dtype=np.int8)
    sw_t = np.empty(switch_capacity)
    sw_disc = np.empty(switch_capacity, dtype=np.int8)
    sw_from = np.empty(switch_capacity, dtype=np.int8)
    sw_to = np.empty(switch_capacity, dtype=np.int8)
    n_sw = 0
    n_steps = 0
    n_rejected = 0
    n_rhs = 0
    status = _OK

    mode = np.empty(2, dtype=np.int64)
    mode[0] = modes0[0]
    mode[1] = modes0[1]
    # Current voltage segment: u_times[k] <= t < u_times[k + 1].
    k_u = 0
    while k_u + 1 < u_times.shape[0] and u_times[k_u + 1] <= t0:
        k_u += 1
    u = u_values[k_u]
    t = t0
    j = 0  # next output sample
    while j < n_eval and t_eval[j] < t0:
        j += 1
    while j < n_eval and t_eval[j] == t0:
        y_out[j] = y
        mode_out[j, 0] = mode[0]
        mode_out[j, 1] = mode[1]
        j += 1

    _rhs(y, u, mode[0], mode[1], kinds, fparams, z_off, nz, mech, fb, 0)
    n_rhs += 1
    h_abs = _initial_step(y, fb[0], u, mode[0], mode[1], kinds, fparams, z_off, nz, mech, n_err,
                          rtol, atol, h_max, ytmp, ftmp)
    n_rhs += 1
    restart = False  # the derivative must be recomputed after a mode or voltage change
    reselect = False

    while t < t_end:
        if restart:
            _rhs(y, u, mode[0], mode[1], kinds, fparams, z_off, nz, mech, fb, 0)
            n_rhs += 1
            restart = False
            if reselect:
                # The dynamics changed abruptly: a fresh starting step avoids a run of rejections.
                h_abs = _initial_step(y, fb[0], u, mode[0], mode[1], kinds, fparams, z_off, nz,
                                      mech, n_err, rtol, atol, h_max, ytmp, ftmp)
                n_rhs += 1
                reselect = False
        if n_steps >= max_steps:
            status = _MAX_STEPS
            break
        t_stop = t_end
        if k_u + 1 < u_times.shape[0] and u_times[k_u + 1] < t_stop:
            t_stop = u_times[k_u + 1]
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        h_abs = min(max(h_abs, min_step), h_max)
        rejected = False
        while True:
            if h_abs < min_step:
                status = _STEP_TOO_SMALL
                break
            t_new = t + h_abs
            if t_new >= t_stop:
                t_new = t_stop
            h = t_new - t
            # One DOP853 step (scipy's rk_step) with FSAL stage K[12].
            for i in range(n):
                K[0, i] = fb[0, i]
            for s in range(1, _N_STAGES):
                for i in range(n):
                    acc = 0.0
                    for q in range(s):
                        acc += _A[s, q] * K[q, i]
                    ytmp[i] = y[i] + h * acc
                _rhs(ytmp, u, mode[0], mode[1], kinds, fparams, z_off, nz, mech, K, s)
            for i in range(n):
                acc = 0.0
                for q in range(_N_STAGES):
                    acc += _B[q] * K[q, i]
                y_new[i] = y[i] + h * acc
            _rhs(y_new, u, mode[0], mode[1], kinds, fparams, z_off, nz, mech, fb, 1)
            for i in range(n):
                K[_N_STAGES, i] = fb[1, i]
            n_rhs += _N_STAGES
            # Error norm of DOP853 (scipy's _estimate_error_norm), quadratures excluded.
            e5 = 0.0
            e3 = 0.0
            for i in range(n_err):
                sc = atol + max(abs(y[i]), abs(y_new[i])) * rtol
                a5 = 0.0
                a3 = 0.0
                for q in range(_N_STAGES + 1):
                    a5 += _E5[q] * K[q, i]
                    a3 += _E3[q] * K[q, i]
                e5 += (a5 / sc) ** 2
                e3 += (a3 / sc) ** 2
            if e5 == 0.0 and e3 == 0.0:
                err = 0.0
            else:
                err = h * e5 / np.sqrt((e5 + 0.01 * e3) * n_err)
            if err < 1.0:
                if err == 0.0:
                    factor = _MAX_FACTOR
                else:
                    factor = min(_MAX_FACTOR, _SAFETY * err**_ERROR_EXPONENT)
                if rejected:
                    factor = min(1.0, factor)
                h_next = h_abs * factor
                break
            h_abs *= max(_MIN_FACTOR, _SAFETY * err**_ERROR_EXPONENT)
            rejected = True
            n_rejected += 1
        if status != _OK:
            break
        n_steps += 1

        # Events: the earliest zero crossing of any disc's switch function within the step.
        dense_ready = False
        x_event = 2.0
        disc_event = -1
        for disc in range(2):
            g_new = _switch_function(disc, mode[disc], y_new, u, kinds, fparams, z_off, nz, mech)
            if g_new > 0.0:
                if not dense_ready:
                    _extra_stages(y, u, mode[0], mode[1], K, h, kinds, fparams, z_off, nz, mech,
                                  ytmp)
                    n_rhs += 3
                    _dense_coefficients(y, y_new, fb[0], fb[1], K, h, F)
                    dense_ready = True
                x = _locate(disc, mode[disc], y, F, u, kinds, fparams, z_off, nz, mech, ytmp)
                if x < x_event:
                    x_event = x
                    disc_event = disc
        t_reach = t_new if disc_event < 0 else t + x_event * h

        # Dense output at the requested samples in (t, t_reach].
        if j < n_eval and t_eval[j] <= t_reach:
            if not dense_ready:
                _extra_stages(y, u, mode[0], mode[1], K, h, kinds, fparams, z_off, nz, mech,
                              ytmp)
                n_rhs += 3
                _dense_coefficients(y, y_new, fb[0], fb[1], K, h, F)
                dense_ready = True
            while j < n_eval and t_eval[j] <= t_reach:
                if t_eval[j] == t_new and disc_event < 0:
                    y_out[j] = y_new
                else:
                    _dense_eval(y, F, (t_eval[j] - t) / h, ytmp)
                    y_out[j] = ytmp
                mode_out[j, 0] = mode[0]
                mode_out[j, 1] = mode[1]
                j += 1

        if disc_event < 0:
            t = t_new
            for i in range(n):
                y[i] = y_new[i]
                fb[0, i] = fb[1, i]
            h_abs = h_next
        else:
            _dense_eval(y, F, x_event, ytmp)
            t = t_reach
            for i in range(n):
                y[i] = ytmp[i]
            old = mode[disc_event]
            if old != 0:
                # Reached zero velocity: stick, or reverse if static friction cannot hold it.
                y[1 + disc_event] = 0.0
                new = _resolve_mode(disc_event, y, u, kinds, fparams, z_off, nz, mech)
            else:
                # Break-away: the required torque left the static interval on one side.
                lo, hi = _limits(disc_event, y, kinds, fparams, z_off, nz)
                T_req = _required_torque(disc_event, y, u, mech)
                new = 1 if T_req - hi >= lo - T_req else -1
            if n_sw >= switch_capacity:
                status = _SWITCH_CAPACITY
                break
            sw_t[n_sw] = t
            sw_disc[n_sw] = disc_event
            sw_from[n_sw] = old
            sw_to[n_sw] = new
            n_sw += 1
            mode[disc_event] = new
            restart = True
            reselect = True

        if k_u + 1 < u_times.shape[0] and t >= u_times[k_u + 1]:
            # Voltage step: the sticking discs' required torques jump.
            k_u += 1
            u = u_values[k_u]
            for disc in range(2):
                if mode[disc] == 0:
                    new = _resolve_mode(disc, y, u, kinds, fparams, z_off, nz, mech)
                    if new != 0:
                        if n_sw >= switch_capacity:
                            status = _SWITCH_CAPACITY
                            break
                        sw_t[n_sw] = t
                        sw_disc[n_sw] = disc
                        sw_from[n_sw] = 0
                        sw_to[n_sw] = new
                        n_sw += 1
                        mode[disc] = new
            if status != _OK:
                break
            restart = True
            reselect = True

    return (status, y_out, mode_out, sw_t[:n_sw].copy(), sw_disc[:n_sw].copy(),
            sw_from[:n_sw].copy(), sw_to[:n_sw].copy(), n_steps, n_rejected, n_rhs, t, y,
            mode)


# ---------------------------------------------------------------------------------------------
# Python interface
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class VoltageSchedule:
    """Piecewise-constant input voltage: ``u(t) = values[k]`` for ``times[k] <= t < times[k+1]``.

    ``times`` [s] strictly increasing, ``values`` [V]. Before ``times[0]`` the first value holds.
    """

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.times) != len(self.values) or not self.times:
            raise ValueError("a voltage schedule needs as many times as values, at least one")
        if np.any(np.diff(self.times) <= 0):
            raise ValueError(f"voltage step times must increase strictly, got {self.times}")
        if not np.all(np.isfinite(self.values)):
            raise ValueError(f"voltages must be finite, got {self.values}")

    @classmethod
    def constant(cls, u_c: float) -> VoltageSchedule:
        return cls((0.0,), (float(u_c),))

    @classmethod
    def steps(cls, times: npt.ArrayLike, values: npt.ArrayLike) -> VoltageSchedule:
        return cls(tuple(float(x) for x in np.ravel(times)),
                   tuple(float(x) for x in np.ravel(values)))

    def __call__(self, t: npt.ArrayLike) -> FloatArray:
        idx = np.searchsorted(np.asarray(self.times), np.asarray(t, dtype=float), side="right")
        return np.asarray(self.values)[np.clip(idx - 1, 0, len(self.values) - 1)]


@dataclass(frozen=True, slots=True)
class State:
    """A point of the state space: angles [rad], velocities [rad/s], friction states, modes.

    ``mode_u``/``mode_l`` (+1, 0, -1) matter only where a velocity is 0; ``None`` lets the
    simulator decide from the required static torque.
    """

    alpha: float = 0.0
    omega_u: float = 0.0
    omega_l: float = 0.0
    theta_u: float = 0.0
    z_u: tuple[float, ...] = ()
    z_l: tuple[float, ...] = ()
    mode_u: int | None = None
    mode_l: int | None = None

    @property
    def theta_l(self) -> float:
        return self.theta_u + self.alpha


@dataclass(frozen=True, slots=True)
class SimulationResult:
    """Samples of a simulation at the requested times (SI units, angles in rad).

    ``mode_u``, ``mode_l``: +1 slipping forwards, -1 backwards, 0 sticking, at each sample (the
    mode on the interval ending at the sample). ``switches``: one row per mode switch with
    columns ``t`` [s], ``disc`` ("upper"/"lower"), ``from_mode``, ``to_mode``.
    ``work_motor``, ``work_dissipated``: energy since the start [J].
    """

    t: FloatArray
    alpha: FloatArray
    omega_u: FloatArray
    omega_l: FloatArray
    theta_u: FloatArray
    z: FloatArray
    mode_u: npt.NDArray[np.int8]
    mode_l: npt.NDArray[np.int8]
    u: FloatArray
    work_motor: FloatArray
    work_dissipated: FloatArray
    switches: pd.DataFrame
    final_state: State
    t_final: float
    n_steps: int
    n_rejected: int
    n_rhs: int
    success: bool
    message: str
    params: Parameters = field(repr=False)

    @property
    def theta_l(self) -> FloatArray:
        return self.theta_u + self.alpha

    @property
    def stored_energy(self) -> FloatArray:
        """Kinetic energy of both discs plus the string's potential energy [J]."""
        p = self.params
        return 0.5 * (p.J_u * self.omega_u**2 + p.J_A * self.omega_l**2 + p.k_theta * self.alpha**2)

    def to_frame(self) -> pd.DataFrame:
        return pd.DataFrame({
            "t": self.t, "u": self.u, "alpha": self.alpha, "omega_u": self.omega_u,
            "omega_l": self.omega_l, "theta_u": self.theta_u, "theta_l": self.theta_l,
            "mode_u": self.mode_u, "mode_l": self.mode_l,
        })


def _laws(params: Parameters, upper: FrictionLaw | None, lower: FrictionLaw | None):
    return (upper or params.upper_friction, lower or params.lower_friction)


def _initial_modes(params, laws, state: State, u0: float) -> tuple[int, int]:
    """Slip in the direction of motion; at rest, stick if the static torque can hold the disc."""
    omegas = (state.omega_u, state.omega_l)
    given = (state.mode_u, state.mode_l)
    coupling = params.k_theta * state.alpha + params.c_theta * (state.omega_l - state.omega_u)
    required = (params.k_m * u0 + coupling, -coupling)
    modes = []
    for disc in (UPPER, LOWER):
        if omegas[disc] != 0.0:
            modes.append(int(np.sign(omegas[disc])))
            continue
        theta = state.theta_u if disc == UPPER else state.theta_l
        z = (state.z_u if disc == UPPER else state.z_l) or None
        lo, hi = laws[disc].static_limits(theta, z)
        auto = 1 if required[disc] > hi else (-1 if required[disc] < lo else 0)
        if given[disc] is not None and given[disc] != auto and auto != 0:
            raise ValueError(
                f"the {DISC_NAMES[disc]} disc cannot be in mode {given[disc]}: its required "
                f"static torque {required[disc]:.6g} N m lies outside [{lo:.6g}, {hi:.6g}]"
            )
        modes.append(auto if given[disc] is None else int(given[disc]))
    return modes[0], modes[1]


def simulate(
    params: Parameters,
    u: VoltageSchedule | float,
    t_eval: npt.ArrayLike,
    *,
    initial: State | None = None,
    t0: float | None = None,
    rtol: float = 1e-9,
    atol: float = 1e-12,
    max_step: float = np.inf,
    max_steps: int = 50_000_000,
    upper: FrictionLaw | None = None,
    lower: FrictionLaw | None = None,
    method: Literal["dop853", "solve_ivp"] = "dop853",
) -> SimulationResult:
    """Simulate model (1)-(4) exactly (event-driven, set-valued friction).

    Parameters
    ----------
    params : Parameters
        Parameter set (Table 1: :data:`stickslip.model.NOMINAL`).
    u : VoltageSchedule or float
        Input voltage [V]; a float is a constant ``u_c``.
    t_eval : array_like
        Sorted sample times [s]; the run goes from ``t0`` (default ``t_eval[0]``) to
        ``t_eval[-1]``.
    initial : State, optional
        Initial state at ``t0``; default: at rest, string relaxed.
    rtol, atol : float
        Tolerances of the DOP853 error control (per step, on alpha, omega_u, omega_l, theta_u
        and the friction states).
    max_step : float
        Largest step [s].
    upper, lower : friction laws, optional
        Replace the parameter set's laws (eqs. 3, 4) by others with the same interface.
    method : {"dop853", "solve_ivp"}
        ``"dop853"``: the compiled kernel. ``"solve_ivp"``: the same event logic on
        :func:`scipy.integrate.solve_ivp` (DOP853) in pure Python, for cross-checks and the
        speed benchmark; it needs no kernel branch, so it runs any law object.

    Returns
    -------
    SimulationResult
    """
    t_eval = np.ascontiguousarray(t_eval, dtype=np.float64)
    if t_eval.ndim != 1 or t_eval.size == 0:
        raise ValueError("t_eval must be a non-empty 1-D array of sample times")
    if np.any(np.diff(t_eval) < 0):
        raise ValueError("t_eval must be sorted")
    schedule = u if isinstance(u, VoltageSchedule) else VoltageSchedule.constant(float(u))
    t0 = float(t_eval[0]) if t0 is None else float(t0)
    t_end = float(t_eval[-1])
    if t_end < t0:
        raise ValueError(f"t_eval ends at {t_end} before the start t0 = {t0}")
    state = initial or State()
    laws = _laws(params, upper, lower)
    u0 = float(schedule(t0))
    modes0 = _initial_modes(params, laws, state, u0)
    if method == "solve_ivp":
        from ._reference import integrate_solve_ivp

        raw = integrate_solve_ivp(params, laws, schedule, state, modes0, t0, t_end, t_eval, rtol,
                                  atol, max_step)
    elif method == "dop853":
        raw = _run_kernel(params, laws, schedule, state, modes0, t0, t_end, t_eval, rtol, atol,
                          max_step, max_steps)
    else:
        raise ValueError(f"unknown method {method!r}; use 'dop853' or 'solve_ivp'")
    return _result(params, laws, schedule, t_eval, raw)


def _pack(params: Parameters, laws, state: State):
    nz = np.array([laws[0].n_states, laws[1].n_states], dtype=np.int64)
    z_off = np.array([4, 4 + nz[0]], dtype=np.int64)
    z_u = state.z_u or (0.0,) * int(nz[0])  # friction states start at rest unless given
    z_l = state.z_l or (0.0,) * int(nz[1])
    if len(z_u) != nz[0] or len(z_l) != nz[1]:
        raise ValueError(f"initial friction states need {nz[0]} (upper) and {nz[1]} (lower) values")
    y0 = np.concatenate([[state.alpha, state.omega_u, state.omega_l, state.theta_u],
                         z_u, z_l, [0.0, 0.0]]).astype(np.float64)
    width = max(len(laws[0].kernel_params()), len(laws[1].kernel_params()))
    fparams = np.zeros((2, width))
    for disc in (UPPER, LOWER):
        kp = laws[disc].kernel_params()
        fparams[disc, : len(kp)] = kp
    kinds = np.array([laws[0].kernel_kind, laws[1].kernel_kind], dtype=np.int64)
    mech = np.array([params.J_u, params.J_A, params.k_theta, params.k_m, params.c_theta])
    return y0, kinds, fparams, z_off, nz, mech


def _run_kernel(params, laws, schedule, state, modes0, t0, t_end, t_eval, rtol, atol, max_step,
                max_steps):
    y0, kinds, fparams, z_off, nz, mech = _pack(params, laws, state)
    u_times = np.asarray(schedule.times, dtype=np.float64)
    u_values = np.asarray(schedule.values, dtype=np.float64)
    capacity = 1024
    while True:
        out = _integrate(y0, np.array(modes0, dtype=np.int64), kinds, fparams, z_off, nz, mech,
                         u_times, u_values, t0, t_end, t_eval, float(rtol), float(atol),
                         float(max_step), int(max_steps), capacity)
        if out[0] != _SWITCH_CAPACITY:
            return out
        capacity *= 8


def _result(params, laws, schedule, t_eval, raw) -> SimulationResult:
    (status, y_out, mode_out, sw_t, sw_disc, sw_from, sw_to, n_steps, n_rejected, n_rhs, t_fin,
     y_fin, mode_fin) = raw
    nz_u, nz_l = laws[0].n_states, laws[1].n_states
    switches = pd.DataFrame({
        "t": np.asarray(sw_t, dtype=float),
        "disc": pd.Categorical.from_codes(np.asarray(sw_disc, dtype=np.int64),
                                          categories=list(DISC_NAMES)),
        "from_mode": np.asarray(sw_from, dtype=np.int64),
        "to_mode": np.asarray(sw_to, dtype=np.int64),
    })
    final = State(
        alpha=float(y_fin[0]), omega_u=float(y_fin[1]), omega_l=float(y_fin[2]),
        theta_u=float(y_fin[3]), z_u=tuple(float(v) for v in y_fin[4 : 4 + nz_u]),
        z_l=tuple(float(v) for v in y_fin[4 + nz_u : 4 + nz_u + nz_l]),
        mode_u=int(mode_fin[0]), mode_l=int(mode_fin[1]),
    )
    return SimulationResult(
        t=t_eval, alpha=y_out[:, 0], omega_u=y_out[:, 1], omega_l=y_out[:, 2],
        theta_u=y_out[:, 3], z=y_out[:, 4 : 4 + nz_u + nz_l], mode_u=mode_out[:, 0],
        mode_l=mode_out[:, 1], u=schedule(t_eval), work_motor=y_out[:, -2],
        work_dissipated=y_out[:, -1], switches=switches, final_state=final,
        t_final=float(t_fin), n_steps=int(n_steps), n_rejected=int(n_rejected),
        n_rhs=int(n_rhs), success=status == _OK, message=_STATUS_MESSAGES[int(status)],
        params=params,
    )


def warm_up() -> float:
    """Compile (or load from the on-disk cache) the kernel; returns the seconds it took."""
    import time

    from .model import NOMINAL

    start = time.perf_counter()
    simulate(NOMINAL, 1.0, np.linspace(0.0, 1.0, 3))
    return time.perf_counter() - start
