"""The kernel's driver: the integration loop that calls the pieces, and its public entry point.

One pass of the loop (:func:`run`) takes an accepted DOP853 step (:func:`.dop853.advance`),
finds the earliest mode-switch event in it (:func:`.events.earliest_switch`), which ends the
step's valid part, then, for :func:`stickslip.simulate.flow`, a Poincare-section stop and the
extrema of tracked components on that part (:mod:`.events`), writes the output samples that
fall in it (:func:`samples_in_step`), and resolves the new mode (:func:`.modes.mode_after_event`)
or moves to the step's end. Integration stops exactly at each voltage step (where sticking
discs may break away, :func:`.modes.switches_at_voltage_step`) and restarts after every mode
or voltage change with a fresh rate and a fresh starting step, the dynamics having changed
abruptly.

:func:`integrate` is what :func:`stickslip.simulate.simulate`, :func:`stickslip.simulate.flow`
and the shooting of :mod:`stickslip.identify` run: named arguments in, a
:class:`.layout.KernelOutput` out. Importing this module also checks numba's cache against the
kernel's fingerprint (:mod:`.jit`).
"""

from __future__ import annotations

import sys

import numpy as np
import numpy.typing as npt

from .dop853 import N_STAGES, advance, dense_eval, dense_output, initial_step
from .dynamics import rate
from .events import earliest_switch, section_crossing, update_extrema, valid_end
from .jit import KERNEL_FUNCTIONS, fingerprint, kernel, kernel_inline, refresh_stale_cache
from .layout import (
    MAX_STEPS,
    N_QUADRATURES,
    OK,
    STOP_COUNT,
    STOP_DISC,
    STOP_END,
    STOP_FROM,
    STOP_SECTION,
    STOP_SWITCH,
    STOP_TO,
    SWITCH_CAPACITY,
    Control,
    Events,
    KernelModel,
    KernelOutput,
    SwitchLog,
    Workspace,
)
from .modes import mode_after_event, record_switch, switches_at_voltage_step


@kernel_inline
def samples_at_start(t_eval, t0, y, mode, y_out, mode_out):
    """Write the samples at ``t0`` (the initial state); returns the index of the next sample
    after ``t0``."""
    j = 0
    n_eval = t_eval.shape[0]
    while j < n_eval and t_eval[j] < t0:
        j += 1
    while j < n_eval and t_eval[j] == t0:
        y_out[j] = y
        mode_out[j, 0] = mode[0]
        mode_out[j, 1] = mode[1]
        j += 1
    return j


@kernel_inline
def samples_in_step(ws, t_eval, j, t, t_new, t_reach, h, truncated, mode, y_out, mode_out):
    """Write the samples ``t_eval[j:]`` in ``(t, t_reach]``, the valid part of the step from
    ``t`` to ``t_new`` of size ``h`` (from its dense output; the step's end exactly);
    returns the index of the next sample."""
    n_eval = t_eval.shape[0]
    # The arrays are taken out of ``ws`` once: each access inside the loop would cost a
    # reference-count update per sample.
    y, y_new, F, ytmp = ws.y, ws.y_new, ws.F, ws.ytmp
    while j < n_eval and t_eval[j] <= t_reach:
        if t_eval[j] == t_new and not truncated:
            y_out[j] = y_new
        else:
            dense_eval(y, F, (t_eval[j] - t) / h, ytmp)
            y_out[j] = ytmp
        mode_out[j, 0] = mode[0]
        mode_out[j, 1] = mode[1]
        j += 1
    return j


@kernel
def run(model, y0, modes0, u_times, u_values, t_eval, control, events):
    """Integrate ``model`` from ``y0`` in ``modes0`` at ``control.t0`` to ``control.t_end`` or
    a stop of ``events``, under the voltage ``u(t) = u_values[k]`` for ``u_times[k] <= t <
    u_times[k + 1]``; samples at ``t_eval``. Arguments and result as in :mod:`.layout`."""
    n = y0.shape[0]
    n_err = n - N_QUADRATURES
    n_eval = t_eval.shape[0]
    ws = Workspace(y0.copy(), np.empty(n), np.empty((2, n)), np.zeros((16, n)),
                   np.empty((7, n)), np.empty(n), np.empty((1, n)), np.empty(n),
                   np.empty((1, n)))
    y, fb = ws.y, ws.fb  # fb: the rate at the step's start (row 0) and end (row 1)
    y_out = np.full((n_eval, n), np.nan)
    mode_out = np.zeros((n_eval, 2), dtype=np.int8)
    capacity = control.switch_capacity
    log = SwitchLog(np.empty(capacity), np.empty(capacity, dtype=np.int8),
                    np.empty(capacity, dtype=np.int8), np.empty(capacity, dtype=np.int8))
    n_sw = 0
    n_steps = 0
    n_rejected = 0
    n_rhs = 0
    status = OK
    stop_reason = STOP_END
    t0, t_end = control.t0, control.t_end
    stop_switch = events.stop_switch
    t_count = t0 + events.t_skip  # stop events count from here on
    n_sw_match = 0
    n_sec = 0
    track = events.track
    n_track = track.shape[0]
    extrema = np.empty((n_track, 2))
    for k in range(n_track):
        extrema[k, 0] = y0[track[k]]
        extrema[k, 1] = y0[track[k]]

    mode = np.empty(2, dtype=np.int64)
    mode[0] = modes0[0]
    mode[1] = modes0[1]
    # Current voltage segment: u_times[k] <= t < u_times[k + 1].
    k_u = 0
    while k_u + 1 < u_times.shape[0] and u_times[k_u + 1] <= t0:
        k_u += 1
    u = u_values[k_u]
    t = t0
    j = samples_at_start(t_eval, t0, y, mode, y_out, mode_out)  # next output sample

    rate(model.laws, model.params, y, u, mode, fb, 0)
    n_rhs += 1
    h_abs = initial_step(model, y, fb[0], u, mode, control, n_err, ws.ytmp, ws.ftmp)
    n_rhs += 1
    restart = False  # the rate must be recomputed after a mode or voltage change
    reselect = False

    while t < t_end:
        if restart:
            rate(model.laws, model.params, y, u, mode, fb, 0)
            n_rhs += 1
            restart = False
            if reselect:
                # The dynamics changed abruptly: a fresh starting step avoids a run of rejections.
                h_abs = initial_step(model, y, fb[0], u, mode, control, n_err, ws.ytmp, ws.ftmp)
                n_rhs += 1
                reselect = False
        if n_steps >= control.max_steps:
            status = MAX_STEPS
            break
        t_stop = t_end
        if k_u + 1 < u_times.shape[0] and u_times[k_u + 1] < t_stop:
            t_stop = u_times[k_u + 1]
        status, t_new, h, h_next, n_attempts, n_rejections = advance(
            model, ws, u, mode, t, t_stop, h_abs, control, n_err)
        n_rhs += N_STAGES * n_attempts
        n_rejected += n_rejections
        if status != OK:
            break
        n_steps += 1

        # The valid part of the step is [0, x_end] (up to a mode switch or a stop).
        x_event, disc_event, dense_ready, n_dense = earliest_switch(model, events, ws, u, mode,
                                                                    h, False)
        n_rhs += n_dense
        x_end = 1.0 if disc_event < 0 else x_event
        truncated = disc_event >= 0
        section_stop = False
        if events.section.count > 0 or n_track > 0:
            if not dense_ready:
                dense_output(model, ws, u, mode, h)
                n_rhs += 3
                dense_ready = True
            n_rhs += valid_end(model, ws, u, mode, x_end, truncated)
        if events.section.count > 0:
            x_sec = section_crossing(model, events, ws, u, mode, x_end)
            if x_sec >= 0.0 and t + x_sec * h >= t_count:
                n_sec += 1
                if n_sec >= events.section.count:
                    section_stop = True
                    truncated = True
                    x_end = x_sec
                    n_rhs += valid_end(model, ws, u, mode, x_end, True)
        if n_track > 0:
            update_extrema(model, events, ws, u, mode, x_end, extrema)
        t_reach = t + x_end * h if truncated else t_new

        if j < n_eval and t_eval[j] <= t_reach:
            if not dense_ready:
                dense_output(model, ws, u, mode, h)
                n_rhs += 3
                dense_ready = True
            j = samples_in_step(ws, t_eval, j, t, t_new, t_reach, h, truncated, mode, y_out,
                                mode_out)

        if section_stop:
            t = t_reach
            for i in range(n):
                y[i] = ws.y_hi[i]
            stop_reason = STOP_SECTION
            break
        if disc_event < 0:
            t = t_new
            for i in range(n):
                y[i] = ws.y_new[i]
                fb[0, i] = fb[1, i]
            h_abs = h_next
        else:
            dense_eval(y, ws.F, x_event, ws.ytmp)
            t = t_reach
            for i in range(n):
                y[i] = ws.ytmp[i]
            old = mode[disc_event]
            new = mode_after_event(model, disc_event, old, y, u)
            logged = record_switch(log, n_sw, t, disc_event, old, new)
            if logged < 0:
                status = SWITCH_CAPACITY
                break
            n_sw = logged
            mode[disc_event] = new
            restart = True
            reselect = True
            if (stop_switch[STOP_COUNT] > 0 and disc_event == stop_switch[STOP_DISC]
                    and old == stop_switch[STOP_FROM] and new == stop_switch[STOP_TO]
                    and t >= t_count):
                n_sw_match += 1
                if n_sw_match >= stop_switch[STOP_COUNT]:
                    stop_reason = STOP_SWITCH
                    break

        if k_u + 1 < u_times.shape[0] and t >= u_times[k_u + 1]:
            # Voltage step: the sticking discs' required torques jump.
            k_u += 1
            u = u_values[k_u]
            logged = switches_at_voltage_step(model, events, y, u, mode, log, n_sw, t)
            if logged < 0:
                status = SWITCH_CAPACITY
                break
            n_sw = logged
            restart = True
            reselect = True

    return KernelOutput(status, y_out, mode_out, log.t[:n_sw].copy(), log.disc[:n_sw].copy(),
                        log.from_mode[:n_sw].copy(), log.to_mode[:n_sw].copy(), n_steps,
                        n_rejected, n_rhs, t, y, mode, stop_reason, extrema)


#: A full mode-switch buffer before this fraction of the interval is chattering, not retried.
CHATTER_FRACTION = 1e-6

#: ``Events.none(n)`` by ``n``: the kernel only reads them, and building them costs as much as
#: a short segment's integration.
_NO_EVENTS: dict[int, Events] = {}


def _no_events(n: int) -> Events:
    if n not in _NO_EVENTS:
        _NO_EVENTS[n] = Events.none(n)
    return _NO_EVENTS[n]


def integrate(model: KernelModel, y0: npt.ArrayLike, modes0: npt.ArrayLike,
              u_times: npt.ArrayLike, u_values: npt.ArrayLike, t_eval: npt.ArrayLike, *,
              t0: float, t_end: float, rtol: float, atol: float, max_step: float,
              max_steps: int, switch_capacity: int = 1024,
              events: Events | None = None) -> KernelOutput:
    """Run the compiled kernel: model (1)-(4) from the state vector ``y0`` at ``t0`` [s] to
    ``t_end`` [s] (or a stop of ``events``), sampled at the sorted times ``t_eval`` [s].

    Parameters
    ----------
    model : KernelModel
        The packed model (:meth:`KernelModel.from_parameters`, or :meth:`KernelModel.paper`
        from parameter values by name).
    y0 : array_like
        Initial state vector (layout in :mod:`stickslip.simulate.layout`; the quadratures 0).
    modes0 : array_like of int
        Initial modes of the upper and lower disc (+1, 0, -1), consistent with ``y0`` (a
        sticking disc's velocity 0).
    u_times, u_values : array_like
        The piecewise-constant voltage: ``u_values[k]`` [V] from ``u_times[k]`` [s] on.
    rtol, atol, max_step, max_steps
        DOP853's tolerances, its largest step [s] and the most steps before giving up.
    switch_capacity : int
        Initial size of the mode-switch buffer (enlarged and rerun when it fills, unless it
        filled within :data:`CHATTER_FRACTION` of the interval: then the run has failed).
    events : Events, optional
        Stops, held modes and tracked extrema (:func:`stickslip.simulate.flow`); default none.

    Returns
    -------
    KernelOutput
    """
    y0 = np.ascontiguousarray(y0, dtype=np.float64)
    modes0 = np.ascontiguousarray(modes0, dtype=np.int64)
    u_times = np.ascontiguousarray(u_times, dtype=np.float64)
    u_values = np.ascontiguousarray(u_values, dtype=np.float64)
    t_eval = np.ascontiguousarray(t_eval, dtype=np.float64)
    events = _no_events(y0.shape[0]) if events is None else events
    capacity = int(switch_capacity)
    while True:
        control = Control(float(t0), float(t_end), float(rtol), float(atol), float(max_step),
                          int(max_steps), capacity)
        out = run(model, y0, modes0, u_times, u_values, t_eval, control, events)
        if out.status != SWITCH_CAPACITY:
            return out
        if out.t - t0 < CHATTER_FRACTION * (t_end - t0):
            # The buffer filled within a millionth of the interval: the modes chatter (switches
            # piling up towards one instant), and a larger buffer would only chatter longer
            # (a million switches in 1.2e-7 s, each retry 8 times the last). A failed run.
            return out
        capacity *= 8


#: The modules whose code and constants make up the compiled kernel (:func:`.jit.fingerprint`).
KERNEL_MODULES = tuple(sys.modules[f"{__package__}.{name}"] for name in (
    "layout", "tableau", "jit", "friction", "dynamics", "dop853", "events", "modes", "driver"))
refresh_stale_cache(KERNEL_FUNCTIONS, fingerprint(KERNEL_MODULES))
