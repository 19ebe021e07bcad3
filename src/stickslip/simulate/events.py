"""Event location on the step's dense output: mode switches, Poincare sections, extrema.

Each event is the upward zero crossing of a *probe* evaluated on the step's dense output
(:func:`.dop853.dense_output`) at a fraction ``x`` of the step:

- :data:`PROBE_SWITCH`: the switch function of a disc (:func:`switch_function`), ``<= 0``
  while the disc may stay in its mode: ``-m omega`` while it slips in mode ``m`` (its
  velocity reaching 0), ``max(T_req - hi, lo - T_req)`` while it sticks (the required torque
  leaving the static interval ``[lo, hi]``, eq. 2). Checked at the step's end; where it is
  positive, the crossing is located and the earliest disc's switch ends the step's valid part
  (what happens then is :mod:`.modes`).
- :data:`PROBE_SECTION`: ``sigma(y) = c . y + e . f(y) - level``, a Poincare section
  (:class:`stickslip.simulate.PoincareSection`), crossed upwards within the valid part.
- :data:`PROBE_RATE`: ``sign * f_k(y)``, the rate of a tracked component ``k`` (its zero is an
  extremum of ``y_k``; ``sign`` makes the crossing upward).

:func:`locate` refines a bracket ``g(a) <= 0 < g(b)`` by the Illinois variant of regula falsi
to a few ulps of the step fraction. ``ws`` is the driver's :class:`.layout.Workspace`: ``ws.y``
the step's start, ``ws.F`` its dense output, ``ws.y_hi``/``ws.f_hi[0]`` the state and rate at
the end of the step's valid part (:func:`valid_end`); the probes take the part of it they need
(:class:`.layout.DenseOutput`).
"""

from __future__ import annotations

from .dop853 import dense_eval, dense_output
from .dynamics import disc_static_limits, rate, required_torque
from .jit import kernel, kernel_inline
from .layout import OMEGA_U, DenseOutput

PROBE_SWITCH, PROBE_SECTION, PROBE_RATE = 0, 1, 2


@kernel_inline
def switch_function(laws, params, disc, mode, y, u):
    """<= 0 while ``disc`` may stay in ``mode``; its zero crossing is the mode-switch event."""
    if mode != 0:
        return -mode * y[OMEGA_U + disc]
    lo, hi = disc_static_limits(laws, params, disc, y)
    T_req = required_torque(params, disc, y, u)
    return max(T_req - hi, lo - T_req)


@kernel_inline
def section_value(section, y, f):
    """``sigma(y) = c . y + e . f(y) - level``: a hyperplane (``e = 0``) or, with ``e`` a unit
    vector, a component's rate (its zero is that component's extremum)."""
    acc = -section.level
    c, e = section.c, section.e
    for i in range(y.shape[0]):
        acc += c[i] * y[i] + e[i] * f[i]
    return acc


@kernel
def probe(kind, idx, sign, x, model, dense, section, u, mode):
    """The probe ``kind`` (for disc or component ``idx``) at fraction ``x`` of the step; the
    state there is left in ``dense.ytmp`` and, but for a switch function, its rate in
    ``dense.ftmp[0]``."""
    laws, params = model
    ytmp, ftmp = dense.ytmp, dense.ftmp
    dense_eval(dense.y, dense.F, x, ytmp)
    if kind == PROBE_SWITCH:
        return switch_function(laws, params, idx, mode[idx], ytmp, u)
    rate(laws, params, ytmp, u, mode, ftmp, 0)
    if kind == PROBE_SECTION:
        return sign * section_value(section, ytmp, ftmp[0])
    return sign * ftmp[0, idx]


@kernel
def locate(kind, idx, sign, a, b, ga, gb, model, dense, section, u, mode):
    """Zero of :func:`probe` in ``[a, b]`` (``ga <= 0 < gb``, or ``ga < 0 <= gb``), as a
    fraction of the step: Illinois regula falsi refined to a few ulps."""
    side = 0
    for _ in range(200):
        if b - a <= 4e-16:
            break
        den = gb - ga
        # A flat probe over the bracket (den = 0) falls back to bisection.
        x = (a * gb - b * ga) / den if den != 0.0 else 0.5 * (a + b)
        if not (a < x < b):
            x = 0.5 * (a + b)
        gx = probe(kind, idx, sign, x, model, dense, section, u, mode)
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


@kernel_inline
def earliest_switch(model, events, ws, u, mode, h, dense_ready):
    """The earliest mode-switch event of the step: ``(x_event, disc)`` (``disc = -1``, ``x_event
    = 2`` if none), whether the dense output is now ready and the rate evaluations spent."""
    laws, params = model
    y_new = ws.y_new
    n_rhs = 0
    x_event = 2.0
    disc_event = -1
    for disc in range(2):
        if events.switching[disc] == 0:
            continue
        if switch_function(laws, params, disc, mode[disc], y_new, u) > 0.0:
            if not dense_ready:
                dense_output(model, ws, u, mode, h)
                n_rhs += 3
                dense_ready = True
            dense = DenseOutput(ws.y, ws.F, ws.ytmp, ws.ftmp)
            section = events.section
            ga = probe(PROBE_SWITCH, disc, 1.0, 0.0, model, dense, section, u, mode)
            gb = probe(PROBE_SWITCH, disc, 1.0, 1.0, model, dense, section, u, mode)
            x = locate(PROBE_SWITCH, disc, 1.0, 0.0, 1.0, ga, gb, model, dense, section, u, mode)
            if x < x_event:
                x_event = x
                disc_event = disc
    return x_event, disc_event, dense_ready, n_rhs


@kernel_inline
def valid_end(model, ws, u, mode, x_end, truncated):
    """State and rate at the end ``x_end`` of the step's valid part into ``ws.y_hi`` and
    ``ws.f_hi[0]``: the step's end if not ``truncated``, else from the dense output (then one
    rate evaluation, returned)."""
    y_hi, f_hi = ws.y_hi, ws.f_hi
    if truncated:
        dense_eval(ws.y, ws.F, x_end, y_hi)
        rate(model.laws, model.params, y_hi, u, mode, f_hi, 0)
        return 1
    y_new, fb = ws.y_new, ws.fb
    for i in range(y_new.shape[0]):
        y_hi[i] = y_new[i]
        f_hi[0, i] = fb[1, i]
    return 0


@kernel_inline
def section_crossing(model, events, ws, u, mode, x_end):
    """Fraction of the step at which the section is crossed upwards within ``[0, x_end]``, or
    -1 if it is not."""
    section = events.section
    s0 = section_value(section, ws.y, ws.fb[0])
    s1 = section_value(section, ws.y_hi, ws.f_hi[0])
    if s0 < 0.0 <= s1:
        dense = DenseOutput(ws.y, ws.F, ws.ytmp, ws.ftmp)
        return locate(PROBE_SECTION, 0, 1.0, 0.0, x_end, s0, s1, model, dense, section, u, mode)
    return -1.0


@kernel_inline
def update_extrema(model, events, ws, u, mode, x_end, extrema):
    """Widen ``extrema[k] = (min, max)`` of each tracked component by its values over the
    step's valid part ``[0, x_end]``: at its end and at the zeros of its rate."""
    track = events.track
    y, fb, F, ytmp, y_hi, f_hi = ws.y, ws.fb, ws.F, ws.ytmp, ws.y_hi, ws.f_hi
    for k in range(track.shape[0]):
        c = track[k]
        d0 = fb[0, c]
        d1 = f_hi[0, c]
        if (d0 > 0.0 > d1) or (d0 < 0.0 < d1):
            sg = -1.0 if d0 > 0.0 else 1.0  # make the probed rate increase through 0
            dense = DenseOutput(y, F, ytmp, ws.ftmp)
            x_r = locate(PROBE_RATE, c, sg, 0.0, x_end, sg * d0, sg * d1, model, dense,
                         events.section, u, mode)
            dense_eval(y, F, x_r, ytmp)
            extrema[k, 0] = min(extrema[k, 0], ytmp[c])
            extrema[k, 1] = max(extrema[k, 1], ytmp[c])
        extrema[k, 0] = min(extrema[k, 0], y_hi[c])
        extrema[k, 1] = max(extrema[k, 1], y_hi[c])
