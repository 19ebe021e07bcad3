"""One DOP853 step, its error norm and step-size control, the starting step, the dense output.

The same arithmetic as scipy's ``solve_ivp(method="DOP853")`` (``rk_step``,
``_estimate_error_norm``, ``select_initial_step``, ``Dop853DenseOutput`` in
``scipy/integrate/_ivp``), with the tableau of :mod:`.tableau`, compiled; the two quadratures
at the end of the state vector (:mod:`.layout`) are left out of the error control (``n_err =
n - 2``). ``K[s]`` holds stage ``s``'s rate: stages 0-11 make the step, ``K[12]`` is the rate
at its end (first same as last: the next step's ``K[0]``), ``K[13:16]`` the extra stages of
the dense output. ``ws`` is the driver's :class:`.layout.Workspace`, ``model`` a
:class:`.layout.KernelModel` (``laws``, ``params``).
"""

from __future__ import annotations

import numpy as np

from . import tableau
from .dynamics import rate, rhs
from .jit import kernel, kernel_inline
from .layout import OK, STEP_TOO_SMALL

N_STAGES = tableau.N_STAGES
_A = np.ascontiguousarray(tableau.A, dtype=np.float64)
_D = np.ascontiguousarray(tableau.D, dtype=np.float64)
_E3 = np.ascontiguousarray(tableau.E3, dtype=np.float64)
_E5 = np.ascontiguousarray(tableau.E5, dtype=np.float64)
# Step-size control of scipy's RungeKutta solvers (scipy/integrate/_ivp/rk.py).
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
ERROR_EXPONENT = -1.0 / 8.0


@kernel
def initial_step(model, y, f, u, mode, control, n_err, ytmp, ftmp):
    """Hairer's starting step (scipy's ``select_initial_step``), order 8; ``f`` the rate at
    ``y``."""
    laws, params = model
    rtol, atol = control.rtol, control.atol
    d0 = 0.0
    d1 = 0.0
    for i in range(n_err):
        sc = atol + abs(y[i]) * rtol
        d0 += (y[i] / sc) ** 2
        d1 += (f[i] / sc) ** 2
    d0 = np.sqrt(d0 / n_err)
    d1 = np.sqrt(d1 / n_err)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, control.max_step)
    for i in range(y.shape[0]):
        ytmp[i] = y[i] + h0 * f[i]
    rate(laws, params, ytmp, u, mode, ftmp, 0)
    d2 = 0.0
    for i in range(n_err):
        sc = atol + abs(y[i]) * rtol
        d2 += ((ftmp[0, i] - f[i]) / sc) ** 2
    d2 = np.sqrt(d2 / n_err) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    return min(100.0 * h0, h1, control.max_step)


@kernel_inline
def rk_step(laws, params, y, y_new, fb, K, ytmp, u, mode, h):
    """One DOP853 step of size ``h`` from ``y`` (rate ``fb[0]``) to ``y_new`` (rate ``fb[1]``,
    also ``K[12]``): scipy's ``rk_step``. (The stage loop is written out here and in
    :func:`dense_output` rather than shared: a helper on this, the hottest loop, would pass its
    arrays once more per stage.)"""
    n = y.shape[0]
    for i in range(n):
        K[0, i] = fb[0, i]
    # Stage N_STAGES is at y + h sum_q B[q] K[q] (B = A[N_STAGES, :N_STAGES]), the step's end,
    # where the rate is that of the next step's start (first same as last).
    for s in range(1, N_STAGES + 1):
        for i in range(n):
            acc = 0.0
            for q in range(s):
                acc += _A[s, q] * K[q, i]
            ytmp[i] = y[i] + h * acc
        rhs(laws, params, ytmp, u, mode, K, s)
    for i in range(n):
        y_new[i] = ytmp[i]
        fb[1, i] = K[N_STAGES, i]


@kernel_inline
def error_norm(y, y_new, K, h, control, n_err):
    """DOP853's error norm (scipy's ``_estimate_error_norm``) over the first ``n_err``
    components: < 1 accepts the step."""
    rtol, atol = control.rtol, control.atol
    e5 = 0.0
    e3 = 0.0
    for i in range(n_err):
        sc = atol + max(abs(y[i]), abs(y_new[i])) * rtol
        a5 = 0.0
        a3 = 0.0
        for q in range(N_STAGES + 1):
            a5 += _E5[q] * K[q, i]
            a3 += _E3[q] * K[q, i]
        e5 += (a5 / sc) ** 2
        e3 += (a3 / sc) ** 2
    den = (e5 + 0.01 * e3) * n_err
    # den underflows to 0 when the error estimates are subnormal (states that barely move,
    # scaled by a large one): the step is then exact to working precision.
    return h * e5 / np.sqrt(den) if den > 0.0 else 0.0


@kernel_inline
def advance(model, ws, u, mode, t, t_stop, h_abs, control, n_err):
    """Take one accepted step from ``t`` towards ``t_stop`` (not past it), starting with the
    step ``h_abs`` and shrinking it while the error norm rejects it (scipy's ``_step_impl``).

    Returns ``(status, t_new, h, h_next, n_attempts, n_rejected)``: :data:`.layout.OK` or
    :data:`.layout.STEP_TOO_SMALL`, the end and size of the step taken, the proposal for the
    next one, and the step attempts made (each costs ``N_STAGES`` evaluations of the rate).
    """
    laws, params = model
    y, y_new, fb, K, ytmp = ws.y, ws.y_new, ws.fb, ws.K, ws.ytmp
    min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
    h_abs = min(max(h_abs, min_step), control.max_step)
    rejected = False
    n_attempts = 0
    n_rejected = 0
    t_new = t
    h = 0.0
    h_next = h_abs
    while True:
        if h_abs < min_step:
            return STEP_TOO_SMALL, t_new, h, h_next, n_attempts, n_rejected
        t_new = t + h_abs
        if t_new >= t_stop:
            t_new = t_stop
        h = t_new - t
        rk_step(laws, params, y, y_new, fb, K, ytmp, u, mode, h)
        n_attempts += 1
        err = error_norm(y, y_new, K, h, control, n_err)
        if err < 1.0:
            if err == 0.0:
                factor = MAX_FACTOR
            else:
                factor = min(MAX_FACTOR, SAFETY * err**ERROR_EXPONENT)
            if rejected:
                factor = min(1.0, factor)
            h_next = h_abs * factor
            return OK, t_new, h, h_next, n_attempts, n_rejected
        h_abs *= max(MIN_FACTOR, SAFETY * err**ERROR_EXPONENT)
        rejected = True
        n_rejected += 1


@kernel
def dense_output(model, ws, u, mode, h):
    """The step's 7th-order dense output into ``ws.F``: the three extra stages, then the
    polynomial's coefficients (scipy's ``_dense_output_impl``). Costs 3 rate evaluations."""
    laws, params = model
    y, y_new, f_old, f_new, K, F, ytmp = ws.y, ws.y_new, ws.fb[0], ws.fb[1], ws.K, ws.F, ws.ytmp
    n = y.shape[0]
    for s in range(N_STAGES + 1, 16):
        for i in range(n):
            acc = 0.0
            for q in range(s):
                acc += _A[s, q] * K[q, i]
            ytmp[i] = y[i] + h * acc
        rhs(laws, params, ytmp, u, mode, K, s)
    for i in range(n):
        dyi = y_new[i] - y[i]
        F[0, i] = dyi
        F[1, i] = h * f_old[i] - dyi
        F[2, i] = 2.0 * dyi - h * (f_new[i] + f_old[i])
    for r in range(4):
        for i in range(n):
            acc = 0.0
            for s in range(16):
                acc += _D[r, s] * K[s, i]
            F[3 + r, i] = h * acc


@kernel
def dense_eval(y_old, F, x, out):
    """The dense output at the fraction ``x`` of the step into ``out`` (the Horner-like scheme
    of scipy's ``Dop853DenseOutput``)."""
    n = y_old.shape[0]
    for i in range(n):
        v = 0.0
        for k in range(6, -1, -1):
            v += F[k, i]
            if (6 - k) % 2 == 0:
                v *= x
            else:
                v *= 1.0 - x
        out[i] = v + y_old[i]
