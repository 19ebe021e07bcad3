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

:func:`flow` runs the same kernel to an *event* instead of a time: the n-th mode switch of a
given kind (e.g. the lower disc's forward break-away) or the n-th upward crossing of a
:class:`PoincareSection` (a hyperplane, or where a component's rate vanishes: its extrema),
located on the dense output like the mode switches; optionally with a disc's mode held (its
slip branch continued through ``omega = 0``) and with the exact minimum and maximum of chosen
components. It returns the state at the event: the building block of shooting
(:mod:`stickslip.continuation`).

Step size and stick phases: while the lower disc sticks, the upper disc and the string form a
stiff pair (rates ``b_u / J_u`` ~ 5 1/s and ``k_theta / b_u`` ~ 0.03 1/s nominally). Once the
fast mode has decayed the error control lets the step grow past DOP853's stability limit
(``|h lambda| ~ 6``, h ~ 2 s), and the error estimate then misses errors of up to ~1e-7 in the
state at the break-away, whatever ``rtol`` (``solve_ivp`` behaves the same). So the default
step limit is :func:`stable_max_step`: 3 over the fastest rate of the linearised dynamics
(0.6 s nominally).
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
        den = gb - ga
        # A flat switch function over the bracket (den = 0) falls back to bisection.
        x = (a * gb - b * ga) / den if den != 0.0 else 0.5 * (a + b)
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


@_jit_inline
def _section_value(y, f, sec_c, sec_e, sec_d):
    """``sigma(y) = c . y + e . f(y) - d``: a hyperplane (``e = 0``) or, with ``e`` a unit vector,
    a component's rate (its zero is that component's extremum)."""
    acc = -sec_d
    for i in range(y.shape[0]):
        acc += sec_c[i] * y[i] + sec_e[i] * f[i]
    return acc


@_jit
def _probe(kind, idx, sign, x, y_old, F, u, mode_u, mode_l, kinds, fparams, z_off, nz, mech,
           sec_c, sec_e, sec_d, ytmp, ftmp):
    """``sign * sigma`` (``kind`` 1) or ``sign * f_idx`` (``kind`` 2) on the dense output at
    fraction ``x`` of the step; the state there is left in ``ytmp``, its rate in ``ftmp[0]``."""
    _dense_eval(y_old, F, x, ytmp)
    _rhs(ytmp, u, mode_u, mode_l, kinds, fparams, z_off, nz, mech, ftmp, 0)
    if kind == 1:
        return sign * _section_value(ytmp, ftmp[0], sec_c, sec_e, sec_d)
    return sign * ftmp[0, idx]


@_jit
def _locate_probe(kind, idx, sign, a, b, ga, gb, y_old, F, u, mode_u, mode_l, kinds, fparams,
                  z_off, nz, mech, sec_c, sec_e, sec_d, ytmp, ftmp):
    """Zero of :func:`_probe` in ``[a, b]`` (``ga < 0 <= gb``), Illinois regula falsi as in
    :func:`_locate`."""
    side = 0
    for _ in range(200):
        if b - a <= 4e-16:
            break
        den = gb - ga
        # A flat switch function over the bracket (den = 0) falls back to bisection.
        x = (a * gb - b * ga) / den if den != 0.0 else 0.5 * (a + b)
        if not (a < x < b):
            x = 0.5 * (a + b)
        gx = _probe(kind, idx, sign, x, y_old, F, u, mode_u, mode_l, kinds, fparams, z_off, nz,
                    mech, sec_c, sec_e, sec_d, ytmp, ftmp)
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


# Stop reasons of _integrate_core.
_STOP_END, _STOP_SWITCH, _STOP_SECTION = 0, 1, 2


@_jit
def _integrate(y0, modes0, kinds, fparams, z_off, nz, mech, u_times, u_values, t0, t_end,
               t_eval, rtol, atol, h_max, max_steps, switch_capacity):
    """Integrate from ``t0`` to ``t_end`` (what :func:`simulate` runs)."""
    n = y0.shape[0]
    out = _integrate_core(y0, modes0, kinds, fparams, z_off, nz, mech, u_times, u_values, t0,
                          t_end, t_eval, rtol, atol, h_max, max_steps, switch_capacity,
                          np.zeros(4, dtype=np.int64), np.zeros(n), np.zeros(n), 0.0, 0, 0.0,
                          np.ones(2, dtype=np.int64), np.zeros(0, dtype=np.int64))
    return out[:13]


@_jit
def _integrate_core(y0, modes0, kinds, fparams, z_off, nz, mech, u_times, u_values, t0, t_end,
                    t_eval, rtol, atol, h_max, max_steps, switch_capacity, stop_switch, sec_c,
                    sec_e, sec_d, sec_count, t_skip, switching, track):
    """The integrator, with optional stops, held modes and extremum tracking (:func:`flow`).

    ``stop_switch = [count, disc, from_mode, to_mode]``: stop right after the ``count``-th such
    mode switch (``count <= 0``: never). ``sec_count > 0``: stop at the ``sec_count``-th upward
    zero crossing of ``sigma(y) = sec_c . y + sec_e . f(y) - sec_d`` (``f`` the rate in the
    current modes). Neither counts before ``t0 + t_skip``. ``switching[disc] = 0`` holds that
    disc's mode (no switch events: a slipping disc keeps its smooth slip branch through
    ``omega = 0``). ``track``: state components whose minimum and maximum over the run are
    returned, located at the zeros of their rates on the dense output.
    """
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
    stop_reason = _STOP_END
    t_count = t0 + t_skip  # stop events count from here on
    n_sw_match = 0
    n_sec = 0
    n_track = track.shape[0]
    extrema = np.empty((n_track, 2))
    for k in range(n_track):
        extrema[k, 0] = y0[track[k]]
        extrema[k, 1] = y0[track[k]]
    y_hi = np.empty(n)  # state and rate at the end of the valid part of a step
    f_hi = np.empty((1, n))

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
            den = (e5 + 0.01 * e3) * n_err
            # den underflows to 0 when the error estimates are subnormal (states that barely
            # move, scaled by a large one): the step is then exact to working precision.
            err = h * e5 / np.sqrt(den) if den > 0.0 else 0.0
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
            if switching[disc] == 0:
                continue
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
        # The valid part of the step is [0, x_end] (up to a mode switch or a stop).
        x_end = 1.0 if disc_event < 0 else x_event
        truncated = disc_event >= 0
        section_stop = False
        if sec_count > 0 or n_track > 0:
            if not dense_ready:
                _extra_stages(y, u, mode[0], mode[1], K, h, kinds, fparams, z_off, nz, mech,
                              ytmp)
                n_rhs += 3
                _dense_coefficients(y, y_new, fb[0], fb[1], K, h, F)
                dense_ready = True
            if truncated:
                _dense_eval(y, F, x_end, y_hi)
                _rhs(y_hi, u, mode[0], mode[1], kinds, fparams, z_off, nz, mech, f_hi, 0)
                n_rhs += 1
            else:
                for i in range(n):
                    y_hi[i] = y_new[i]
                    f_hi[0, i] = fb[1, i]
        if sec_count > 0:
            s0 = _section_value(y, fb[0], sec_c, sec_e, sec_d)
            s1 = _section_value(y_hi, f_hi[0], sec_c, sec_e, sec_d)
            if s0 < 0.0 <= s1:
                x_sec = _locate_probe(1, 0, 1.0, 0.0, x_end, s0, s1, y, F, u, mode[0], mode[1],
                                      kinds, fparams, z_off, nz, mech, sec_c, sec_e, sec_d,
                                      ytmp, ftmp)
                if t + x_sec * h >= t_count:
                    n_sec += 1
                    if n_sec >= sec_count:
                        section_stop = True
                        truncated = True
                        x_end = x_sec
                        _dense_eval(y, F, x_end, y_hi)
                        _rhs(y_hi, u, mode[0], mode[1], kinds, fparams, z_off, nz, mech, f_hi,
                             0)
                        n_rhs += 1
        for k in range(n_track):
            c = track[k]
            d0 = fb[0, c]
            d1 = f_hi[0, c]
            if (d0 > 0.0 > d1) or (d0 < 0.0 < d1):
                sg = -1.0 if d0 > 0.0 else 1.0  # make the probed rate increase through 0
                x_r = _locate_probe(2, c, sg, 0.0, x_end, sg * d0, sg * d1, y, F, u, mode[0],
                                    mode[1], kinds, fparams, z_off, nz, mech, sec_c, sec_e,
                                    sec_d, ytmp, ftmp)
                _dense_eval(y, F, x_r, ytmp)
                extrema[k, 0] = min(extrema[k, 0], ytmp[c])
                extrema[k, 1] = max(extrema[k, 1], ytmp[c])
            extrema[k, 0] = min(extrema[k, 0], y_hi[c])
            extrema[k, 1] = max(extrema[k, 1], y_hi[c])
        t_reach = t + x_end * h if truncated else t_new

        # Dense output at the requested samples in (t, t_reach].
        if j < n_eval and t_eval[j] <= t_reach:
            if not dense_ready:
                _extra_stages(y, u, mode[0], mode[1], K, h, kinds, fparams, z_off, nz, mech,
                              ytmp)
                n_rhs += 3
                _dense_coefficients(y, y_new, fb[0], fb[1], K, h, F)
                dense_ready = True
            while j < n_eval and t_eval[j] <= t_reach:
                if t_eval[j] == t_new and not truncated:
                    y_out[j] = y_new
                else:
                    _dense_eval(y, F, (t_eval[j] - t) / h, ytmp)
                    y_out[j] = ytmp
                mode_out[j, 0] = mode[0]
                mode_out[j, 1] = mode[1]
                j += 1

        if section_stop:
            t = t_reach
            for i in range(n):
                y[i] = y_hi[i]
            stop_reason = _STOP_SECTION
            break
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
            if (stop_switch[0] > 0 and disc_event == stop_switch[1] and old == stop_switch[2]
                    and new == stop_switch[3] and t >= t_count):
                n_sw_match += 1
                if n_sw_match >= stop_switch[0]:
                    stop_reason = _STOP_SWITCH
                    break

        if k_u + 1 < u_times.shape[0] and t >= u_times[k_u + 1]:
            # Voltage step: the sticking discs' required torques jump.
            k_u += 1
            u = u_values[k_u]
            for disc in range(2):
                if mode[disc] == 0 and switching[disc] != 0:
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
            mode, stop_reason, extrema)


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


def stable_max_step(params: Parameters, upper: FrictionLaw | None = None,
                    lower: FrictionLaw | None = None) -> float:
    """A step limit [s] that keeps DOP853 inside its stability region: ``3 / rate``, with
    ``rate`` [1/s] the fastest of the linearised dynamics in any mode: the viscous rates of
    both discs (with the steepest slope of each friction law over 0-30 rad/s) and the string's
    frequencies on either disc."""
    laws = _laws(params, upper, lower)
    grid = np.geomspace(1e-3, 30.0, 60)
    slope_u, slope_l = (float(np.max(np.abs(law.dT_c(grid)))) for law in laws)
    return max_step_from_rates(params.J_u, params.J_A, params.k_theta,
                               slope_u + abs(params.db_u) + params.c_theta,
                               slope_l + params.c_theta)


def max_step_from_rates(J_u: float, J_A: float, k_theta: float, damping_u: float,
                        damping_l: float) -> float:
    """``3 / rate`` of :func:`stable_max_step` from the inertias [kg m^2/rad], the stiffness
    [N m/rad] and the largest damping slopes [N m s/rad] of the upper and lower disc."""
    rates = (damping_u / J_u, damping_l / J_A, math.sqrt(k_theta / J_A),
             math.sqrt(k_theta / J_u))
    return 3.0 / max(rates)


def simulate(
    params: Parameters,
    u: VoltageSchedule | float,
    t_eval: npt.ArrayLike,
    *,
    initial: State | None = None,
    t0: float | None = None,
    rtol: float = 1e-9,
    atol: float = 1e-12,
    max_step: float | None = None,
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
    max_step : float, optional
        Largest step [s]; default :func:`stable_max_step` (see the module docstring).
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
    if max_step is None:
        max_step = stable_max_step(params, *laws)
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



# ---------------------------------------------------------------------------------------------
# Flows to an event (the building block of shooting, stickslip.continuation)
# ---------------------------------------------------------------------------------------------
_COMPONENTS = {"alpha": ALPHA, "omega_u": OMEGA_U, "omega_l": OMEGA_L, "theta_u": THETA_U}
_STOP_NAMES = {_STOP_END: "t_end", _STOP_SWITCH: "switch", _STOP_SECTION: "section"}


def _component_index(name: str, laws) -> int:
    """Index of a named state component: ``alpha, omega_u, omega_l, theta_u``, or the friction
    states ``z_u0, z_u1, ...``, ``z_l0, ...``."""
    if name in _COMPONENTS:
        return _COMPONENTS[name]
    for disc, prefix in ((UPPER, "z_u"), (LOWER, "z_l")):
        if name.startswith(prefix) and name[len(prefix):].isdigit():
            i = int(name[len(prefix):])
            if i < laws[disc].n_states:
                return 4 + (laws[0].n_states if disc == LOWER else 0) + i
    raise ValueError(
        f"unknown state component {name!r}; expected one of {sorted(_COMPONENTS)} or a friction "
        f"state z_u<i> (i < {laws[0].n_states}) / z_l<i> (i < {laws[1].n_states})"
    )


@dataclass(frozen=True, slots=True)
class PoincareSection:
    """The hypersurface ``sigma(x) = sum_i c_i x_i + sum_i e_i dx_i/dt - level = 0``, crossed
    upwards (``sigma`` from < 0 to >= 0).

    ``state`` and ``rate`` are ``(component, coefficient)`` pairs (``c`` and ``e``), components
    named as in :func:`flow`'s ``track``; the rate ``dx/dt`` is that of the current modes. With
    ``rate`` only, the section is where a component's rate vanishes: :meth:`minimum` and
    :meth:`maximum`. The level is in the units of the combination.
    """

    state: tuple[tuple[str, float], ...] = ()
    rate: tuple[tuple[str, float], ...] = ()
    level: float = 0.0

    @classmethod
    def hyperplane(cls, coefficients: dict[str, float], level: float = 0.0) -> PoincareSection:
        """``sum c_i x_i = level``, crossed with ``sum c_i x_i`` increasing."""
        return cls(state=tuple(coefficients.items()), level=float(level))

    @classmethod
    def minimum(cls, component: str) -> PoincareSection:
        """Local minima of ``component``: its rate crosses 0 upwards."""
        return cls(rate=((component, 1.0),))

    @classmethod
    def maximum(cls, component: str) -> PoincareSection:
        """Local maxima of ``component``: its rate crosses 0 downwards."""
        return cls(rate=((component, -1.0),))

    def vectors(self, laws, n: int) -> tuple[FloatArray, FloatArray]:
        c = np.zeros(n)
        e = np.zeros(n)
        for name, coef in self.state:
            c[_component_index(name, laws)] += float(coef)
        for name, coef in self.rate:
            e[_component_index(name, laws)] += float(coef)
        return c, e


@dataclass(frozen=True, slots=True)
class FlowResult:
    """Where :func:`flow` stopped, and what happened on the way.

    ``t`` [s] and ``state`` (with the modes in force after the stop) at the stop; ``stopped_by``
    is ``"switch"``, ``"section"`` or ``"t_end"``. ``switch_t`` [s], ``switch_disc`` (0 upper,
    1 lower), ``switch_from``, ``switch_to``: every mode switch on the way, as in
    :attr:`SimulationResult.switches`. ``extrema[name] = (min, max)`` of each tracked component
    over ``[t0, t]``, exact to the integration tolerance (located at the zeros of its rate on
    the dense output). ``initial_modes``: the modes at ``t0``.
    """

    t0: float
    t: float
    state: State
    stopped_by: str
    switch_t: FloatArray
    switch_disc: npt.NDArray[np.int8]
    switch_from: npt.NDArray[np.int8]
    switch_to: npt.NDArray[np.int8]
    extrema: dict[str, tuple[float, float]]
    initial_modes: tuple[int, int]
    n_steps: int
    n_rhs: int
    success: bool
    message: str

    def stick_time(self, disc: str = "lower") -> float:
        """Time [s] that ``disc`` spent sticking (mode 0) in ``[t0, t]``."""
        d = DISC_NAMES.index(disc)
        mode, since, total = self.initial_modes[d], self.t0, 0.0
        for t_s, disc_s, to in zip(self.switch_t, self.switch_disc, self.switch_to, strict=True):
            if disc_s != d:
                continue
            if mode == 0:
                total += t_s - since
            mode, since = int(to), t_s
        if mode == 0:
            total += self.t - since
        return total


def flow(
    params: Parameters,
    u: VoltageSchedule | float,
    initial: State,
    *,
    t_end: float,
    t0: float = 0.0,
    stop_switch: tuple[str, int, int] | None = None,
    switch_count: int = 1,
    section: PoincareSection | None = None,
    section_count: int = 1,
    t_skip: float = 0.0,
    hold: tuple[str, ...] = (),
    track: tuple[str, ...] = ("omega_u", "omega_l"),
    rtol: float = 1e-9,
    atol: float = 1e-12,
    max_step: float | None = None,
    max_steps: int = 50_000_000,
    upper: FrictionLaw | None = None,
    lower: FrictionLaw | None = None,
) -> FlowResult:
    """Integrate model (1)-(4) exactly, as :func:`simulate`, from ``initial`` at ``t0`` until an
    event: the basis of shooting (Poincare and break-away maps, :mod:`stickslip.continuation`).

    Parameters
    ----------
    params, u, initial, rtol, atol, max_step, upper, lower
        As for :func:`simulate`.
    t_end : float
        Latest stop [s]; reached only if no stop event occurs before.
    stop_switch : (disc, from_mode, to_mode), optional
        Stop right after the ``switch_count``-th such mode switch, e.g. ``("lower", 0, 1)``, the
        lower disc's forward break-away. The returned state is the state at the switch, with the
        new mode.
    section : PoincareSection, optional
        Stop at its ``section_count``-th upward crossing (located on the dense output).
    t_skip : float
        Stop events in ``[t0, t0 + t_skip)`` are not counted [s] (so that a start on the section
        or at a switch is not taken for a return).
    hold : tuple of {"upper", "lower"}
        Discs whose mode is held: no switch events, a slipping disc follows its smooth slip
        branch through ``omega = 0`` (a "virtual" flow, used to continue orbits through grazing).
    track : tuple of str
        Components whose minimum and maximum are returned (``alpha``, ``omega_u``, ``omega_l``,
        ``theta_u``, friction states ``z_u0...``, ``z_l0...``).

    Returns
    -------
    FlowResult
    """
    schedule = u if isinstance(u, VoltageSchedule) else VoltageSchedule.constant(float(u))
    if not t_end >= t0:
        raise ValueError(f"t_end = {t_end} must not lie before t0 = {t0}")
    unknown = set(hold) - set(DISC_NAMES)
    if unknown:
        raise ValueError(f"hold names discs {sorted(unknown)}; expected 'upper' and/or 'lower'")
    laws = _laws(params, upper, lower)
    if max_step is None:
        max_step = stable_max_step(params, *laws)
    modes0 = _initial_modes(params, laws, initial, float(schedule(t0)))
    for disc, given in ((UPPER, initial.mode_u), (LOWER, initial.mode_l)):
        if DISC_NAMES[disc] in hold and given is not None:  # a held disc keeps its given mode
            modes0 = (given, modes0[1]) if disc == UPPER else (modes0[0], given)
    y0, kinds, fparams, z_off, nz, mech = _pack(params, laws, initial)
    n = y0.shape[0]
    stop = np.zeros(4, dtype=np.int64)
    if stop_switch is not None:
        disc, from_mode, to_mode = stop_switch
        if disc not in DISC_NAMES or from_mode not in MODE_NAMES or to_mode not in MODE_NAMES:
            raise ValueError(
                f"stop_switch must be (disc, from_mode, to_mode) with disc in {DISC_NAMES} and "
                f"modes in (-1, 0, 1), got {stop_switch!r}"
            )
        stop[:] = (max(int(switch_count), 1), DISC_NAMES.index(disc), from_mode, to_mode)
    if section is not None:
        sec_c, sec_e = section.vectors(laws, n)
        sec_d, sec_count = float(section.level), max(int(section_count), 1)
    else:
        sec_c, sec_e, sec_d, sec_count = np.zeros(n), np.zeros(n), 0.0, 0
    switching = np.array([0 if name in hold else 1 for name in DISC_NAMES], dtype=np.int64)
    track_idx = np.array([_component_index(name, laws) for name in track], dtype=np.int64)
    u_times = np.asarray(schedule.times, dtype=np.float64)
    u_values = np.asarray(schedule.values, dtype=np.float64)
    capacity = 256
    while True:
        out = _integrate_core(y0, np.array(modes0, dtype=np.int64), kinds, fparams, z_off, nz,
                              mech, u_times, u_values, float(t0), float(t_end), _NO_SAMPLES,
                              float(rtol), float(atol), float(max_step), int(max_steps),
                              capacity, stop, sec_c, sec_e, sec_d, sec_count, float(t_skip),
                              switching, track_idx)
        if out[0] != _SWITCH_CAPACITY:
            break
        capacity *= 8
    (status, _, _, sw_t, sw_disc, sw_from, sw_to, n_steps, _, n_rhs, t_fin, y_fin, mode_fin,
     stop_reason, extrema) = out
    nz_u, nz_l = laws[0].n_states, laws[1].n_states
    final = State(
        alpha=float(y_fin[0]), omega_u=float(y_fin[1]), omega_l=float(y_fin[2]),
        theta_u=float(y_fin[3]), z_u=tuple(float(v) for v in y_fin[4 : 4 + nz_u]),
        z_l=tuple(float(v) for v in y_fin[4 + nz_u : 4 + nz_u + nz_l]),
        mode_u=int(mode_fin[0]), mode_l=int(mode_fin[1]),
    )
    return FlowResult(
        t0=float(t0), t=float(t_fin), state=final, stopped_by=_STOP_NAMES[int(stop_reason)],
        switch_t=sw_t, switch_disc=sw_disc, switch_from=sw_from, switch_to=sw_to,
        extrema={name: (float(extrema[k, 0]), float(extrema[k, 1]))
                 for k, name in enumerate(track)},
        initial_modes=(int(modes0[0]), int(modes0[1])), n_steps=int(n_steps), n_rhs=int(n_rhs),
        success=status == _OK, message=_STATUS_MESSAGES[int(status)],
    )


_NO_SAMPLES = np.empty(0, dtype=np.float64)


def warm_up() -> float:
    """Compile (or load from the on-disk cache) the kernel; returns the seconds it took."""
    import time

    from .model import NOMINAL

    start = time.perf_counter()
    simulate(NOMINAL, 1.0, np.linspace(0.0, 1.0, 3))
    return time.perf_counter() - start
