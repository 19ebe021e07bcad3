"""A straightforward event-driven implementation on :func:`scipy.integrate.solve_ivp`.

Same model, same mode logic as the compiled kernel (:mod:`.driver`), written the way one
would write it first: one ``solve_ivp(method="DOP853")`` call per mode segment with
terminal events, friction laws called as Python objects. It is the baseline of the speed
benchmark and an independent cross-check of the kernel in the tests. Laws with internal states
are not supported here. It returns what the kernel returns (:class:`.layout.KernelOutput`), so
that :func:`stickslip.simulate.simulate` reads both alike (``method="solve_ivp"``).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from .layout import OK, STEP_TOO_SMALL, STOP_END, KernelOutput


def integrate_solve_ivp(params, laws, schedule, state, modes0, t0, t_end, t_eval, rtol, atol,
                        max_step) -> KernelOutput:
    """Model (1)-(4) from ``state`` in ``modes0`` at ``t0`` to ``t_end`` [s], sampled at
    ``t_eval``, one ``solve_ivp`` call per mode segment (arguments as for the kernel)."""
    if laws[0].n_states or laws[1].n_states:
        raise NotImplementedError("the solve_ivp reference runs laws without internal states")
    k_m, k_theta, c_theta = params.k_m, params.k_theta, params.c_theta
    J = (params.J_u, params.J_A)

    def required(disc, y, u):
        coupling = k_theta * y[0] + c_theta * (y[2] - y[1])
        return k_m * u + coupling if disc == 0 else -coupling

    def resolve(disc, y, u):
        lo, hi = laws[disc].static_limits()
        T_req = required(disc, y, u)
        return 1 if T_req > hi else (-1 if T_req < lo else 0)

    def rhs(t, y, u, modes):
        coupling = k_theta * y[0] + c_theta * (y[2] - y[1])
        T_f = [0.0, 0.0]
        dy = np.zeros(6)
        for disc, drive in ((0, k_m * u + coupling), (1, -coupling)):
            if modes[disc] != 0:
                T_f[disc] = float(laws[disc].slip_torque(y[1 + disc], modes[disc]))
                dy[1 + disc] = (drive - T_f[disc]) / J[disc]
        dy[0] = y[2] - y[1]
        dy[3] = y[1]
        dy[4] = k_m * u * y[1]
        dy[5] = T_f[0] * y[1] + T_f[1] * y[2] + c_theta * (y[2] - y[1]) ** 2
        return dy

    def make_event(disc, modes, u):
        def event(t, y, *_args):
            if modes[disc] != 0:
                return -modes[disc] * y[1 + disc]
            lo, hi = laws[disc].static_limits()
            T_req = required(disc, y, u)
            return max(T_req - hi, lo - T_req)

        event.terminal = True
        event.direction = 1.0
        return event

    y = np.array([state.alpha, state.omega_u, state.omega_l, state.theta_u, 0.0, 0.0])
    modes = list(modes0)
    y_out = np.full((t_eval.size, 6), np.nan)
    mode_out = np.zeros((t_eval.size, 2), dtype=np.int8)
    switches: list[tuple[float, int, int, int]] = []
    n_steps = n_rhs = 0
    status = OK
    times = np.asarray(schedule.times)
    t = t0
    done = t_eval < t0
    at_start = t_eval == t0
    y_out[at_start] = y
    mode_out[at_start] = modes
    done |= at_start
    while t < t_end:
        k = np.searchsorted(times, t, side="right") - 1
        u = schedule.values[max(k, 0)]
        t_stop = min(t_end, times[k + 1]) if k + 1 < times.size else t_end
        events = [make_event(d, tuple(modes), u) for d in (0, 1)]
        sol = solve_ivp(rhs, (t, t_stop), y, method="DOP853", rtol=rtol, atol=atol,
                        max_step=max_step, events=events, dense_output=True,
                        args=(u, tuple(modes)))
        n_steps += sol.t.size - 1
        n_rhs += sol.nfev
        if sol.status == -1:
            status = STEP_TOO_SMALL
            break
        t_reach = float(sol.t[-1])
        take = ~done & (t_eval <= t_reach)
        if take.any():
            y_out[take] = sol.sol(t_eval[take]).T
            mode_out[take] = modes
            done |= take
        y = sol.y[:, -1].copy()
        t = t_reach
        if sol.status == 1:  # a mode switch
            disc = int(np.argmax([len(te) > 0 for te in sol.t_events]))
            old = modes[disc]
            if old != 0:
                y[1 + disc] = 0.0
                new = resolve(disc, y, u)
            else:
                lo, hi = laws[disc].static_limits()
                T_req = required(disc, y, u)
                new = 1 if T_req - hi >= lo - T_req else -1
            switches.append((t, disc, old, new))
            modes[disc] = new
        elif k + 1 < times.size and t >= times[k + 1]:  # a voltage step
            u = schedule.values[k + 1]
            for disc in (0, 1):
                if modes[disc] == 0:
                    new = resolve(disc, y, u)
                    if new != 0:
                        switches.append((t, disc, 0, new))
                        modes[disc] = new
    sw = np.array(switches, dtype=float).reshape(-1, 4)
    return KernelOutput(status, y_out, mode_out, sw[:, 0], sw[:, 1].astype(np.int8),
                        sw[:, 2].astype(np.int8), sw[:, 3].astype(np.int8), n_steps, 0, n_rhs, t,
                        y, np.array(modes), STOP_END, np.empty((0, 2)))
