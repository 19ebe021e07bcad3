"""Brute force: the steady states that long simulations at constant ``u_c`` settle to.

The cross-check of the continuation and the baseline of its benchmark
(``benchmarks/bench_continuation.py``): :func:`steady_state` simulates until a cycle or a
constant velocity is reached (a :class:`SimulatedSteadyState`, in the regimes of
``experiment.csv``, :data:`stickslip.results.REGIMES`); :func:`brute_force_sweep` does so over
voltages, from rest or quasi-statically; :func:`brute_force_fold` brackets the fold E by an
up-sweep with adaptive steps. The measured steady states are
:class:`stickslip.experiment.SteadyState`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from ..model import FrictionLaw, Parameters
from ..simulate import State, simulate

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class SimulatedSteadyState:
    """The steady state a simulation of the model settles to at constant ``u_c`` (the
    measured one of a run is :class:`stickslip.experiment.SteadyState`).

    ``regime``: ``stuck`` (both discs at rest: the equilibrium set), ``equilibrium``,
    ``stick_slip`` (a cycle with a stick phase of the lower disc), ``cycle`` (without), or ``""``
    (not settled within ``t_max``). ``omega_mean`` [rad/s] over the last cycle (or the last
    chunk's second half);
    ``omega_max``, ``omega_min`` [rad/s] and ``period`` [s] of the last cycle (NaN for
    equilibria); ``t_simulated`` [s]; ``final_state`` where the simulation stopped; for
    stick-slip ``breakaway_state``, the state at the last forward break-away (``omega_u``
    interpolated between samples), a start of fixed phase on the cycle.
    """

    u_c: float
    regime: str
    omega_mean: float
    omega_max: float
    omega_min: float
    period: float
    t_simulated: float
    final_state: State
    breakaway_state: State | None = None


def _peak(t: FloatArray, x: FloatArray, i: int) -> float:
    """Maximum of ``x`` near sample ``i`` by a parabola through three samples."""
    if i <= 0 or i >= x.size - 1:
        return float(x[i])
    a, b, c = x[i - 1], x[i], x[i + 1]
    den = a - 2 * b + c
    if den >= 0:
        return float(b)
    return float(b - 0.125 * (c - a) ** 2 / den)


def steady_state(params: Parameters, u_c: float, initial: State | None = None, *,
                 method: str = "dop853", rtol: float = 1e-10, atol: float = 1e-13,
                 tol: float = 1e-6, t_chunk: float = 60.0, t_max: float = 3000.0,
                 sample_dt: float = 1e-3, lower: FrictionLaw | None = None
                 ) -> SimulatedSteadyState:
    """Simulate at ``u_c`` (from ``initial``, default rest) in chunks of at least ``t_chunk``
    seconds, each from the last state, until the steady state is reached: a cycle whose last
    two periods and maxima of ``omega_l`` agree to ``tol`` (relative), or a constant velocity
    (spread of ``omega_l`` below ``tol * max(1, |omega_l|)`` over the chunk's second half).
    ``method`` is passed to :func:`stickslip.simulate.simulate` (``"solve_ivp"`` for the
    benchmark's baseline); extrema come from samples every ``sample_dt`` seconds refined by
    parabolas. ``lower`` replaces the parameter set's lower-disc law (one with internal states
    too: they are carried from chunk to chunk)."""
    state = initial or State()
    total = 0.0
    chunk = t_chunk
    last_t_cycle = math.nan
    while total < t_max:
        t = np.arange(0.0, chunk + 0.5 * sample_dt, sample_dt)
        res = simulate(params, u_c, t, initial=state, rtol=rtol, atol=atol, method=method,
                       lower=lower)
        total += chunk
        state = res.final_state
        # The angle carries on too: a friction that depends on it (a ripple) would otherwise
        # find a stuck disc at another angle, where its static limit may not hold it.
        state = State(alpha=state.alpha, omega_u=state.omega_u, omega_l=state.omega_l,
                      theta_u=state.theta_u, mode_u=state.mode_u, mode_l=state.mode_l,
                      z_l=state.z_l)
        wl = res.omega_l
        sw = res.switches
        lower_sw = sw[sw.disc == "lower"]
        breaks = lower_sw[(lower_sw.from_mode == 0) & (lower_sw.to_mode == 1)].t.to_numpy()
        half = t >= 0.5 * chunk
        if len(breaks) in (1, 2):  # stick-slip with a period too long for the chunk
            chunk = max(chunk, 4.0 * float(breaks[-1] - (breaks[0] if len(breaks) == 2 else 0)))
            continue
        if not len(lower_sw) and (res.mode_l[half] == 0).all():
            # The equilibrium set once the upper disc has stopped (or creeps to a stop).
            wu = res.omega_u[half]
            if np.max(np.abs(wu)) <= tol or (res.mode_u[half] == 0).all():
                return SimulatedSteadyState(u_c, "stuck", 0.0, math.nan, math.nan, math.nan,
                                            total, state)
            continue  # the string still winds up
        if len(breaks) >= 3:
            periods = np.diff(breaks)
            maxima = [_peak(t, wl, int(np.argmax(np.where((t >= a) & (t <= b), wl, -np.inf))))
                      for a, b in zip(breaks[:-1], breaks[1:], strict=True)]
            if (abs(periods[-1] - periods[-2]) <= tol * periods[-1]
                    and abs(maxima[-1] - maxima[-2]) <= tol * abs(maxima[-1])):
                cycle = (t >= breaks[-2]) & (t < breaks[-1])
                w_b = float(np.interp(breaks[-1], t, res.omega_u))
                law = lower or params.lower_friction
                at_break = State(alpha=(params.c_theta * w_b - law.static_limits()[1])
                                 / params.k_theta, omega_u=w_b, omega_l=0.0)
                return SimulatedSteadyState(u_c, "stick_slip", float(wl[cycle].mean()),
                                            maxima[-1], 0.0, float(periods[-1]), total, state,
                                            at_break)
            chunk = max(t_chunk, 6.0 * float(periods[-1]))
            continue
        if len(breaks) < 2 and not len(lower_sw) and (res.mode_l[half] != 0).all():
            spread = float(np.ptp(wl[half]))
            if spread <= tol * max(1.0, abs(float(wl[-1]))):
                mean = float(wl[half].mean())
                return SimulatedSteadyState(u_c, "equilibrium", mean, mean, mean, math.nan,
                                            total, state)
            # A cycle without stick: successive maxima of omega_l.
            d = np.diff(wl)
            idx = np.flatnonzero((d[:-1] > 0) & (d[1:] <= 0)) + 1
            if idx.size >= 3:
                times = t[idx]
                periods = np.diff(times)
                maxima = [_peak(t, wl, i) for i in idx]
                minima = -np.array([_peak(t, -wl, int(a + np.argmin(wl[a:b])))
                                    for a, b in zip(idx[:-1], idx[1:], strict=True)])
                if (abs(periods[-1] - periods[-2]) <= 10 * tol * periods[-1] + 2 * sample_dt
                        and abs(maxima[-1] - maxima[-2]) <= tol * abs(maxima[-1])
                        and abs(maxima[-1] - minima[-1]) > 1e3 * tol):
                    cycle = (t >= times[-2]) & (t < times[-1])
                    return SimulatedSteadyState(u_c, "cycle", float(wl[cycle].mean()),
                                                maxima[-1], float(minima[-1]),
                                                float(periods[-1]), total, state)
                if not math.isnan(last_t_cycle):
                    chunk = max(t_chunk, 6.0 * float(periods[-1]))
                last_t_cycle = float(periods[-1])
    return SimulatedSteadyState(u_c, "", math.nan, math.nan, math.nan, math.nan, total, state)


def brute_force_sweep(params: Parameters, u_values: Sequence[float], *, start: str = "previous",
                      initial: State | None = None, **options: Any) -> pd.DataFrame:
    """:func:`steady_state` at each ``u_values`` in the given order, each run from rest
    (``start="rest"``) or from where the previous run ended (``"previous"``: a quasi-static
    sweep; the first run from ``initial`` or rest). Columns ``u_c, regime, omega_mean,
    omega_max, omega_min, period, t_simulated``."""
    if start not in ("previous", "rest"):
        raise ValueError(f"start must be 'previous' or 'rest', got {start!r}")
    rows = []
    state = initial
    for u in u_values:
        ss = steady_state(params, float(u), state if start == "previous" else None, **options)
        state = ss.final_state
        rows.append({"u_c": ss.u_c, "regime": ss.regime, "omega_mean": ss.omega_mean,
                     "omega_max": ss.omega_max, "omega_min": ss.omega_min, "period": ss.period,
                     "t_simulated": ss.t_simulated})
    return pd.DataFrame(rows)


def brute_force_fold(params: Parameters, u_low: float, u_high: float, *, width: float = 1e-4,
                     initial: State | None = None, **options: Any) -> tuple[float, float]:
    """Where the stick-slip cycle of a quasi-static up-sweep disappears (point E): an up-sweep
    from ``u_low`` (stick-slip there, from ``initial`` or rest) with adaptive steps, each trial
    from the last cycle's break-away (``omega_l = 0``, ``T_req = T_sl``, a fixed phase): a step
    that loses the cycle is halved, one that keeps it is taken and grown by 1.5, until the step
    is below ``width`` [V]. Returns ``(u_s, u_f)``: the highest voltage with the cycle and the
    lowest failed trial above it. Near a fold the cycle's basin shrinks, so ``u_f`` bounds E
    only heuristically; ``u_s <= E`` holds. ``options`` go to :func:`steady_state`."""
    low = steady_state(params, u_low, initial, **options)
    if low.regime != "stick_slip":
        raise ValueError(f"no stick-slip cycle at u_low = {u_low} V (regime {low.regime!r})")
    u, failed = u_low, u_high
    step = 0.25 * (u_high - u_low)
    while step >= width:
        trial_u = min(u + step, failed)
        if trial_u - u < width:
            break
        trial = steady_state(params, trial_u, low.breakaway_state, **options)
        if trial.regime == "stick_slip":
            u, low = trial_u, trial
            step *= 1.5
        else:
            failed = trial_u
            step = 0.5 * (trial_u - u)
    return u, failed
