"""Stage 2 of the identification: the output error by multiple shooting
(:mod:`stickslip.identify`, item 2).

The model is simulated exactly (:mod:`stickslip.simulate`) over short :class:`Segment` s that
start from measured states (:func:`make_segments`, :func:`simulate_segment`); the residuals are
the simulated minus the measured angles of both discs in encoder counts, minimised by
Levenberg-Marquardt over the model parameters and each segment's initial-state corrections
(:func:`fit_output_error`: :func:`shooting_problem`, :func:`levenberg_marquardt`), started from
stage 1's estimates. It is kept over ``scipy.optimize.least_squares`` (``trf``, the same
Jacobian as a sparse matrix, bounds, lsmr): on the shipped data and on three rig datasets
without a hidden effect that took 1.1-4.5 times as long with its cost test at
``min_relative_decrease`` and 8-13 times with its default, and ended at a higher cost every time
(``benchmarks/bench_optimizer.py``).

**Steps.** Each iteration computes the full Gauss-Newton step of the model parameters (the
segments' corrections eliminated, the bounds applied) and tries it first, then damped ones
(Marquardt's damping, scaled by the diagonal, holds back most a poorly determined combination
of well-determined parameters, along which damped steps only creep). The Jacobians are forward
differences until a step gives less than half of the chi^2 decrease the Gauss-Newton step
promised, or the iteration would stop without converging (below), then central ones: near
the optimum the forward differences' error (half the step times the residuals' second
derivative) can turn the gradient uphill along such a combination (on data without a hidden
effect: a Gauss-Newton step of 1.4 standard errors along which the cost rose; 0.47 with central
differences, along which it fell as predicted).

**Stopping.** The Gauss-Newton step's length in standard errors, ``sqrt(dg' S dg / s^2)`` with
``S`` the reduced normal matrix and ``s^2`` the residual variance, bounds every single
parameter's move in its own standard errors. The fit has *converged* when it is below
``settings.step_tolerance`` (0.05: no further iteration can move any parameter by more than 5 %
of its standard error), a gradient and a step test in one, in the units the results are read
in; or when, with central differences, it is below ``settings.resolution_tolerance`` (1):
the step left then promises a chi^2 decrease below ``2 settings.min_decrease`` = 1, what
counts as insignificant (``stopping: resolution``; ``params.json`` gives the figure). A
forward-difference step below it is checked with central differences first. The fit *stops
without converging*, and says so in ``params.json`` (``statistics``: ``converged``,
``stopping``, ``optimizer``) and in a warning, when, with central differences, no damped step
lowers the cost (``no_decrease``), or ``settings.stall_iterations`` accepted steps in a row each
lower chi^2 by less than ``2 settings.min_decrease`` (a change no test could notice) or the
cost by less than ``settings.min_relative_decrease`` (1e-4) of itself (where model error, not
noise, makes the cost, chi^2 overstates what a step gains), each less than half of what the
Gauss-Newton step promised (``no_significant_decrease``: a model that lacks part of the physics
creeps along a valley); or after ``settings.max_iterations``.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from .. import simulate as _sim
from ..model import NOMINAL
from ..signals import intervals, sample_interval
from .equation_error import EquationErrorFit, ParameterLayout
from .identifiability import null_directions
from .prepare import Prepared
from .results import IdentificationResult, flagged_result
from .settings import FIT_NAMES, LOWER_BOUNDS, UPPER_BOUNDS, IdentificationSettings

log = logging.getLogger(__name__)
FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class Stop:
    """Why the Levenberg-Marquardt iteration stopped: ``kind`` is ``converged`` or
    ``resolution`` (converged), ``no_significant_decrease``, ``no_decrease`` or
    ``max_iterations`` (not converged)."""

    kind: str
    reason: str


@dataclass(frozen=True, slots=True)
class Segment:
    """A stretch of one run simulated from its measured initial state."""

    condition: int
    run: str
    i0: int
    i1: int
    t_eval: FloatArray
    theta_u: FloatArray
    theta_l: FloatArray
    y0: FloatArray  # alpha, omega_u, omega_l, theta_u, W_motor, W_diss
    lower_at_rest: bool
    upper_at_rest: bool
    u_times: FloatArray
    u_values: FloatArray


@dataclass(frozen=True, slots=True)
class ShootingProblem:
    """Stage 2's least squares (:func:`shooting_problem`): the model parameters ``g`` (internal
    layout ``lay``, bounds ``lb``/``ub``, start ``g0`` from stage 1; ``to_physical`` maps them
    to the paper's parameters) and each segment's initial-state corrections ``d`` (``n_d[i]``
    of segment ``i``). ``residuals(g, d)`` are per segment, in encoder counts;
    ``jacobians(g, d, r)`` their forward differences ``(A, B)``, per segment, in ``g`` and in
    its ``d``; ``values_of(g, c)`` condition ``c``'s parameters by name."""

    nc: int
    fixed: list[dict[str, float]]
    free: list[list[str]]
    all_free: list[str]
    lay: ParameterLayout
    segments: list[Segment]
    to_physical: FloatArray
    lb: FloatArray
    ub: FloatArray
    g0: FloatArray
    n_d: list[int]
    by_cond: list[list[int]]
    values_of: Callable[[FloatArray, int], dict[str, float]]
    residuals: Callable[[FloatArray, list[FloatArray]], list[FloatArray]]
    jacobians: Callable[..., tuple[list[FloatArray], list[FloatArray]]]


@dataclass(frozen=True, slots=True)
class Minimum:
    """Where :func:`levenberg_marquardt` stopped: ``g``, ``d``, residuals ``r``, why
    (``stop``), after ``n_iter`` iterations, the Gauss-Newton step left in standard errors,
    the residuals' degrees of freedom, the Jacobians there if they were computed there, and
    whether they are central differences (else forward)."""

    g: FloatArray
    d: list[FloatArray]
    r: list[FloatArray]
    stop: Stop
    n_iter: int
    gn_step_se: float
    dof: int
    jacobians: tuple[list[FloatArray], list[FloatArray]] | None
    central: bool


def _cost(r: Sequence[FloatArray]) -> float:
    return 0.5 * sum(float(ri @ ri) for ri in r)


def make_segments(prepared: Sequence[Prepared], cond_index: Mapping[str, int],
                  settings: IdentificationSettings) -> list[Segment]:
    """One segment per lower-disc slip phase (from ``pre_break_s`` before break-away into the
    next stick, or ``horizon_s`` past the break-away where no stick follows) and ``horizon_s``
    windows in long slip-only stretches; at most ``max_segments_per_run`` per run, spread
    evenly."""
    out = []
    for r in prepared:
        dt = sample_interval(r.t)
        pre = int(round(settings.pre_break_s / dt))
        horizon = int(round(settings.horizon_s / dt))
        spans = []
        sticks = intervals(r.rest_l)
        for k, (s0, s1) in enumerate(sticks):
            if s1 >= len(r.t) - 2:
                continue
            start = max(s0, s1 - pre)
            # A slip phase that never sticks again is a slip-only stretch: its break-away
            # segment ends a horizon later, not with the run (tens of seconds open-loop would
            # make one segment's drift the whole cost, and its simulation the whole time).
            end = (min(len(r.t) - 1, sticks[k + 1][0] + pre) if k + 1 < len(sticks)
                   else min(len(r.t) - 1, s1 + horizon))
            if end - start > 10:
                spans.append((start, end))
        for g0, g1 in intervals(~r.rest_l):
            a = g0 + 5
            while a + horizon < g1 - 5:
                spans.append((a, a + horizon))
                a += 2 * horizon
        spans.sort()
        if len(spans) > settings.max_segments_per_run:
            pick = np.linspace(0, len(spans) - 1, settings.max_segments_per_run).round()
            spans = [spans[int(i)] for i in np.unique(pick)]
        for i0, i1 in spans:
            sl = slice(i0, i1 + 1, settings.decimate)
            t_eval = r.t[sl].copy()
            if t_eval[-1] != r.t[i1]:
                t_eval = np.append(t_eval, r.t[i1])
                th_u = np.append(r.theta_u[sl], r.theta_u[i1])
                th_l = np.append(r.theta_l[sl], r.theta_l[i1])
            else:
                th_u, th_l = r.theta_u[sl].copy(), r.theta_l[sl].copy()
            lower_rest = bool(r.rest_l[i0])
            upper_rest = bool(r.rest_u[i0])
            y0 = np.array([r.alpha[i0], 0.0 if upper_rest else r.omega_u[i0],
                           0.0 if lower_rest else r.omega_l[i0], r.theta_u[i0], 0.0, 0.0])
            k = np.searchsorted(r.u_times, r.t[i0], side="right") - 1
            u_times = np.concatenate([[r.t[i0]], r.u_times[k + 1:]])
            u_values = np.concatenate([[r.u_values[k]], r.u_values[k + 1:]])
            keep = u_times <= r.t[i1]
            out.append(Segment(cond_index[r.condition], r.run, i0, i1, t_eval, th_u, th_l, y0,
                               lower_rest, upper_rest, u_times[keep], u_values[keep]))
    return out


def _mode(at_rest: bool, omega: float, T_req: float, lo: float, hi: float) -> int:
    if not at_rest and omega != 0.0:
        return 1 if omega > 0 else -1
    return 1 if T_req > hi else (-1 if T_req < lo else 0)


def simulate_segment(seg: Segment, v: Mapping[str, float], rtol: float,
                     correction: Sequence[float] = (0.0, 0.0, 0.0),
                     model: _sim.KernelModel | None = None) -> FloatArray:
    """Simulated ``[theta_u, theta_l]`` at the segment's samples (shape (n, 2)), from the
    measured initial state plus ``correction`` of ``(alpha, omega_u, omega_l)``; ``model``:
    ``v`` packed (:meth:`KernelModel.paper`), where many segments share ``v``."""
    y0 = seg.y0.copy()
    y0[:3] += correction
    u0 = seg.u_values[0]
    coupling = v["k_theta"] * y0[0]
    lim_u = (-(v["T_su"] - v["dT_su"]), v["T_su"] + v["dT_su"])
    modes = np.array([
        _mode(seg.upper_at_rest, y0[1], v["k_m"] * u0 + coupling, *lim_u),
        _mode(seg.lower_at_rest, y0[2], -coupling, -v["T_sl"], v["T_sl"]),
    ], dtype=np.int64)
    # Steepest Stribeck slope, bounded by (T_sl - T_cl) delta_sl / omega_sl.
    stribeck = abs(v["T_sl"] - v["T_cl"]) * v["delta_sl"] / v["omega_sl"]
    max_step = _sim.max_step_from_rates(v["J_u"], v["J_A"], v["k_theta"],
                                        v["b_u"] + abs(v["db_u"]), v["b_l"] + stribeck)
    if modes[0] == 0:
        y0[1] = 0.0
    if modes[1] == 0:
        y0[2] = 0.0
    out = _sim.integrate(model or _sim.KernelModel.paper(v), y0, modes, seg.u_times, seg.u_values,
                         seg.t_eval, t0=seg.t_eval[0], t_end=seg.t_eval[-1], rtol=rtol,
                         atol=rtol * 1e-3, max_step=max_step, max_steps=2_000_000,
                         switch_capacity=4096)
    y = out.y
    return np.column_stack([y[:, 3], y[:, 3] + y[:, 0]])



def _reduced(A, B, r, H_gg, b_g, lam):
    """The damped normal equations of the model parameters, each segment's corrections
    eliminated (Schur complement), and per segment what recovers its corrections' step."""
    S = H_gg + lam * np.diag(np.diag(H_gg) + 1e-12)
    s_vec = b_g.copy()
    parts = []
    for Ai, Bi, ri in zip(A, B, r, strict=True):
        BtB = Bi.T @ Bi
        M_inv = np.linalg.pinv(BtB + lam * np.diag(np.diag(BtB) + 1e-12))
        AtB = Ai.T @ Bi
        S -= AtB @ M_inv @ AtB.T
        s_vec -= AtB @ M_inv @ (Bi.T @ ri)
        parts.append((M_inv, Bi.T @ ri, AtB))
    return S, s_vec, parts


def fit_output_error(prepared: Sequence[Prepared], names: Sequence[str],
                     cond_index: Mapping[str, int], known: Sequence[Mapping[str, float]],
                     ee: EquationErrorFit, settings: IdentificationSettings, threads: int = 1
                     ) -> IdentificationResult:
    """Stage 2 over the conditions ``names`` fitted together, from stage 1's ``ee`` (its held
    parameters stay held); standard errors from the Jacobian (each segment's corrections
    eliminated) and a block bootstrap over segments, the larger reported. The segments'
    simulations run on ``threads`` threads; the result is the same for any number."""
    if threads <= 1:
        return _fit_output_error(prepared, names, cond_index, known, ee, settings, map)
    with ThreadPoolExecutor(max_workers=threads) as pool:
        return _fit_output_error(prepared, names, cond_index, known, ee, settings, pool.map)


def shooting_problem(prepared: Sequence[Prepared], names: Sequence[str],
                     cond_index: Mapping[str, int], known: Sequence[Mapping[str, float]],
                     ee: EquationErrorFit, settings: IdentificationSettings,
                     pool_map: Callable[..., Iterable[Any]] = map) -> ShootingProblem:
    """Stage 2's least-squares problem over the conditions ``names``, from stage 1's ``ee``
    (its held parameters stay held); the simulations run through ``pool_map``."""
    nc = len(names)
    # Held parameters (not determined by the data) are fixed like known ones.
    fixed = [{**known[c], **{n: h.value for n, h in ee.held[c].items()}} for c in range(nc)]
    segments = make_segments(prepared, cond_index, settings)
    free = [[n for n in FIT_NAMES if n not in fixed[c]] for c in range(nc)]
    all_free = sorted({n for f in free for n in f}, key=FIT_NAMES.index)
    lay = ParameterLayout(all_free, [n for n in settings.shared if n in all_free], nc)
    n_g = lay.size
    # The upper disc is fitted as its forward and backward levels, T_cu(0+) = T_su + dT_su,
    # T_cu(0-) = T_su - dT_su (and b_u +- db_u): both must be >= 0 (simple bounds), and data in
    # one direction leave the other one visibly undetermined instead of hiding it in a clamp.
    # `to_physical` maps this internal vector to the paper's parameters (linear).
    to_physical = np.eye(n_g)
    lb = np.array([LOWER_BOUNDS[name] for name, _ in lay.labels])
    ub = np.array([UPPER_BOUNDS.get(name, np.inf) for name, _ in lay.labels])
    for level, asym in (("T_su", "dT_su"), ("b_u", "db_u")):
        pairs = {(lay.index[(level, c)], lay.index[(asym, c)]) for c in range(nc)
                 if (level, c) in lay.index and (asym, c) in lay.index}
        for kp, km in pairs:  # internal: kp = forward level, km = backward level
            to_physical[kp, [kp, km]] = 0.5
            to_physical[km, [kp, km]] = 0.5, -0.5
            lb[km] = 0.0
    g0_phys = np.zeros(n_g)
    for (name, c), k in lay.index.items():
        g0_phys[k] = ee.values[c][name]
    g0 = np.clip(np.linalg.solve(to_physical, g0_phys), lb, ub)
    q = [next((r.quantum_u, r.quantum_l) for r in prepared if r.condition == n) for n in names]

    def values_of(g, c):
        phys = to_physical @ g
        v = dict(fixed[c])
        for name in all_free:
            if name not in fixed[c]:
                v[name] = float(phys[lay.index[(name, c)]])
        for name in FIT_NAMES:
            v.setdefault(name, getattr(NOMINAL, name))
        return v

    # Multiple shooting: each segment's initial state is free too, started at the measured one
    # (quantised angles put the measured alpha up to two counts off, which shifts the simulated
    # break-away by milliseconds and the whole slip phase with it): corrections of alpha
    # [counts], omega_u and, where the lower disc slips at the start, omega_l [rad/s].
    n_d = [2 if seg.lower_at_rest else 3 for seg in segments]

    def packed(g):
        """Each condition's parameters at ``g``, by name and packed for the kernel."""
        return [(v, _sim.KernelModel.paper(v)) for v in (values_of(g, c) for c in range(nc))]

    def seg_residual(i, at, di):
        seg = segments[i]
        qu, ql = q[seg.condition]
        corr = (di[0] * ql, di[1], di[2] if di.size > 2 else 0.0)
        v, model = at[seg.condition]
        sim = simulate_segment(seg, v, settings.rtol, corr, model)
        out = np.concatenate([(sim[1:, 0] - seg.theta_u[1:]) / qu,
                              (sim[1:, 1] - seg.theta_l[1:]) / ql])
        return np.nan_to_num(out, nan=1e6, posinf=1e6, neginf=-1e6)

    def all_residuals(g, d):
        at = packed(g)
        return list(pool_map(lambda i: seg_residual(i, at, d[i]), range(len(segments))))

    # Columns of g that move together in one finite-difference pass: a parameter's copies in
    # different conditions touch disjoint segments.
    passes = {}
    for (name, _c), k in lay.index.items():
        passes.setdefault(name, set()).add(k)
    by_cond = [[i for i, sg in enumerate(segments) if sg.condition == c] for c in range(nc)]

    # Difference step: the square root of the simulator's relative accuracy balances
    # forward differences' truncation against the integrator's noise (1e-5 put the noise at
    # the scale of the standard errors of the best-determined parameters, k_theta and J_A).
    h_rel = float(np.sqrt(settings.rtol))

    def jacobians(g, d, r, central=False):
        """Forward (``central``: central) differences; every column's simulations in one pool
        (the kernel releases the GIL), each writing its own column, so the result does not
        depend on the threads."""
        A = [np.zeros((ri.size, n_g)) for ri in r]
        B = [np.zeros((ri.size, k)) for ri, k in zip(r, n_d, strict=True)]
        signs = (1.0, -1.0) if central else (1.0,)
        tasks = []  # (matrix, column, segment, step, [(packed parameters, corrections)])
        for name, cols in passes.items():
            steps = {k: h_rel * max(abs(g[k]), 1e-3) for k in cols}
            ats = []
            for sign in signs:
                gp = g.copy()
                for k in cols:
                    gp[k] += sign * steps[k]
                ats.append(packed(gp))
            for c in range(nc):
                if name in free[c]:  # a known or held copy is no column of this fit
                    k = lay.index[(name, c)]
                    tasks += [(A[i], k, i, steps[k], [(at, d[i]) for at in ats])
                              for i in by_cond[c]]
        at = packed(g)
        for i in range(len(segments)):
            for j in range(n_d[i]):
                moved = []
                for sign in signs:
                    dp = d[i].copy()
                    dp[j] += sign * h_rel
                    moved.append((at, dp))
                tasks.append((B[i], j, i, h_rel, moved))

        def column(task):
            M, col, i, h, moved = task
            plus = seg_residual(i, *moved[0])
            M[:, col] = ((plus - seg_residual(i, *moved[1])) / (2.0 * h) if central
                         else (plus - r[i]) / h)

        for _ in pool_map(column, tasks):
            pass
        return A, B

    return ShootingProblem(nc, fixed, free, all_free, lay, segments, to_physical, lb, ub, g0,
                           n_d, by_cond, values_of, all_residuals, jacobians)


def levenberg_marquardt(problem: ShootingProblem, settings: IdentificationSettings) -> Minimum:
    """Minimise the problem's cost by Levenberg-Marquardt from stage 1's estimates, each
    segment's corrections eliminated in every step (Schur complement); stops as the module
    docstring says."""
    P = problem
    segments, n_g, lb, ub = P.segments, P.lay.size, P.lb, P.ub
    all_residuals, jacobians = P.residuals, P.jacobians
    d = [np.zeros(k) for k in P.n_d]
    log.info("output error: %d segments, %d model parameters, Levenberg-Marquardt",
             len(segments), n_g)
    g = P.g0.copy()
    r = all_residuals(g, d)
    c0 = _cost(r)
    dof = max(1, sum(ri.size for ri in r) - n_g - sum(P.n_d))
    lam = 1e-3
    n_iter, gn_step_se = 0, float("nan")
    stop = Stop("max_iterations", f"the iteration limit ({settings.max_iterations}) was "
                "reached before any convergence test held")
    creep = 0  # consecutive insignificant steps that gave less than half of their promise
    central = False  # forward differences until they fall short (module docstring, "Steps")
    for n_iter in range(1, settings.max_iterations + 1):
        A, B = jacobians(g, d, r, central)
        at_optimum = True  # A, B are the Jacobians at (g, d) until a step is taken
        H_gg = sum(Ai.T @ Ai for Ai in A)
        b_g = sum(Ai.T @ ri for Ai, ri in zip(A, r, strict=True))

        # Gradient test: the full Gauss-Newton step (within the bounds), in standard errors.
        S0, s0, parts0 = _reduced(A, B, r, H_gg, b_g, 0.0)
        s2 = 2.0 * _cost(r) / dof
        step = np.clip(g - np.linalg.lstsq(S0, s0, rcond=None)[0], lb, ub) - g
        gn_step_se = float(np.sqrt(max(float(step @ S0 @ step), 0.0) / s2))
        if gn_step_se < settings.step_tolerance:
            stop = Stop("converged", f"the Gauss-Newton step is {gn_step_se:.2g} standard "
                        f"errors (below {settings.step_tolerance:g})")
            break
        if gn_step_se < settings.resolution_tolerance and central:
            stop = Stop("resolution", (
                f"the Gauss-Newton step left (central differences) is {gn_step_se:.2g} "
                f"standard errors: it promises a chi^2 decrease of {gn_step_se**2:.2g}, below "
                f"what counts as significant ({2 * settings.min_decrease:g})"))
            break
        if gn_step_se < settings.resolution_tolerance:
            log.info("output error: Gauss-Newton step %.3g standard errors with forward "
                     "differences; checked with central differences", gn_step_se)
            central, creep, lam = True, 0, 1e-3
            continue
        improved = False
        # The Gauss-Newton step first, then damped ones (module docstring, "Steps"): the
        # damping held back k_theta, J_A and the lower friction moving together, steps gave a
        # tenth of the chi^2 decrease promised, iteration after iteration.
        lam_try = 0.0
        while lam < 1e10:
            S, s_vec, parts = (S0, s0, parts0) if lam_try == 0.0 else _reduced(
                A, B, r, H_gg, b_g, lam_try)
            dg = -np.linalg.lstsq(S, s_vec, rcond=None)[0]
            g_new = np.clip(g + dg, lb, ub)
            dg = g_new - g
            d_new = [di - M_inv @ (btr + AtB.T @ dg)
                     for di, (M_inv, btr, AtB) in zip(d, parts, strict=True)]
            r_new = all_residuals(g_new, d_new)
            c_new = _cost(r_new)
            if c_new < _cost(r):
                improved = True
                decrease = (_cost(r) - c_new) / s2  # half the decrease of chi^2
                relative = (_cost(r) - c_new) / _cost(r)
                g, d, r = g_new, d_new, r_new
                at_optimum = False
                if lam_try > 0.0:
                    lam = max(lam / 3.0, 1e-9)
                break
            if lam_try > 0.0:
                lam *= 4.0
            lam_try = lam
        log.info("output error: iteration %d, cost %.6g (start %.6g), lambda %.1e, "
                 "Gauss-Newton step %.3g standard errors (promising a chi^2 decrease of %.3g; "
                 "the step taken: %.3g)", n_iter, _cost(r), c0, lam, gn_step_se,
                 gn_step_se**2, 2.0 * decrease if improved else 0.0)
        ended = None  # a stop without convergence
        if not improved:
            ended = Stop("no_decrease", "no step along the gradient decreases the cost, "
                         f"while the Gauss-Newton step is {gn_step_se:.2g} standard errors")
        else:
            # Insignificant: chi^2 fell by less than 2 min_decrease, or the cost by less than
            # min_relative_decrease of itself (where model error, not noise, makes the cost,
            # chi^2 overstates what a step gains); several in a row, each less than half of
            # what the Gauss-Newton step promised (gn_step_se^2, the decrease of chi^2 it
            # predicts): a valley.
            slight = (decrease < settings.min_decrease
                      or relative < settings.min_relative_decrease)
            creep = creep + 1 if slight and 2.0 * decrease < 0.5 * gn_step_se**2 else 0
            if creep >= settings.stall_iterations:
                ended = Stop("no_significant_decrease", (
                    f"{creep} steps in a row lowered chi^2 by less than "
                    f"{2 * settings.min_decrease:g} or the cost by less than "
                    f"{settings.min_relative_decrease:g} of itself, less than half of what the "
                    f"Gauss-Newton step of {gn_step_se:.2g} standard errors promised: the model "
                    "follows a valley it cannot leave, as a model that lacks part of the physics "
                    "does"))
        short = (improved and gn_step_se >= settings.resolution_tolerance
                 and 2.0 * decrease < 0.5 * gn_step_se**2)
        if (ended is not None or short) and not central:
            # Forward differences err by h/2 times the residuals' second derivative, central
            # ones by h^2/6 times the third (module docstring, "Steps").
            log.info("output error: %s with forward differences; on with central differences",
                     ended.kind if ended else "a step gave less than half of its promise")
            central, creep, lam = True, 0, 1e-3
            continue
        if ended is not None:
            stop = ended
            break
    return Minimum(g, d, r, stop, n_iter, gn_step_se, dof,
                   (A, B) if at_optimum else None, central)


def _fit_output_error(prepared: Sequence[Prepared], names: Sequence[str],
                      cond_index: Mapping[str, int], known: Sequence[Mapping[str, float]],
                      ee: EquationErrorFit, settings: IdentificationSettings,
                      pool_map: Callable[..., Iterable[Any]]) -> IdentificationResult:
    P = shooting_problem(prepared, names, cond_index, known, ee, settings, pool_map)
    nc, free, lay, segments, by_cond = P.nc, P.free, P.lay, P.segments, P.by_cond
    to_physical, values_of, n_g = P.to_physical, P.values_of, P.lay.size
    m = levenberg_marquardt(P, settings)
    g, d, r, stop, n_iter, gn_step_se = m.g, m.d, m.r, m.stop, m.n_iter, m.gn_step_se
    converged = stop.kind in ("converged", "resolution")
    message = ("converged: " if converged else "not converged: ") + stop.reason

    log.info("output error: %s after %d iterations; standard errors (Jacobian, %d bootstrap "
             "replicates)", message, n_iter, settings.bootstrap)
    # Standard errors: each segment's initial-state corrections are eliminated (Schur
    # complement), leaving its contribution S_i, g_i to the normal equations of the model
    # parameters.
    # The last iteration's Jacobians where no step was taken after them.
    A, B = m.jacobians if m.jacobians is not None else P.jacobians(g, d, r, m.central)
    s2 = 2.0 * _cost(r) / m.dof
    S_i, g_i = [], []
    for Ai, Bi, ri in zip(A, B, r, strict=True):
        BtB_inv = np.linalg.pinv(Bi.T @ Bi)
        AtB = Ai.T @ Bi
        S_i.append(Ai.T @ Ai - AtB @ BtB_inv @ AtB.T)
        g_i.append(Ai.T @ ri - AtB @ BtB_inv @ (Bi.T @ ri))
    S_i, g_i = np.array(S_i), np.array(g_i)
    # After the fit: directions the shooting equations do not determine either. Judged on the
    # Jacobian with each segment's corrections projected out, stacked, not on the normal
    # equations S_i: those square its condition, and their smallest eigenvalues are rounding
    # (about 1e-16 of the largest) where the criterion needs singular values to 1e-8.
    # Only the columns fitted: the layout also holds a name's slot in conditions where it is
    # known or held (a zero column there, not a direction of this fit).
    fitted = sorted({lay.index[(n, c)] for c in range(nc) for n in free[c]})
    undetermined = null_directions(np.concatenate(
        [Ai[:, fitted] - Bi @ np.linalg.lstsq(Bi, Ai[:, fitted], rcond=None)[0]
         for Ai, Bi in zip(A, B, strict=True)]), [lay.labels[k] for k in fitted])
    cov = to_physical @ (s2 * np.linalg.pinv(S_i.sum(axis=0))) @ to_physical.T
    se_jac = np.sqrt(np.clip(np.diag(cov), 0, None))
    # Block bootstrap over segments (one per slip phase: cycles), stratified by condition and
    # by the upper disc's direction: each replicate resamples whole segments and takes one
    # Gauss-Newton step from the optimum on them. (Resampling whole runs, or segments across
    # directions, would leave some replicates without the few segments that determine a
    # parameter, e.g. the negative staircase for the upper disc's asymmetry: their step is a
    # pseudo-inverse's guess, and one such replicate inflates the spread of all.)
    rng = np.random.default_rng(settings.seed)
    strata: dict[tuple[int, float], list[int]] = {}
    for i, seg in enumerate(segments):
        direction = float(np.sign(seg.theta_u[-1] - seg.theta_u[0]))
        strata.setdefault((seg.condition, direction), []).append(i)
    reps = []
    for _ in range(settings.bootstrap):
        pick = np.concatenate([rng.choice(group, size=len(group))
                               for group in strata.values()])
        reps.append(to_physical @ (g - np.linalg.lstsq(S_i[pick].sum(axis=0),
                                                       g_i[pick].sum(axis=0), rcond=None)[0]))
    se_boot = np.std(np.array(reps), axis=0, ddof=1) if reps else np.full(n_g, np.nan)
    dd = np.sqrt(np.clip(np.diag(cov), 1e-300, None))
    corr_all = cov / np.outer(dd, dd)
    values, ses, corrs, stats = [], [], [], []
    for c in range(nc):
        values.append({n: v for n, v in values_of(g, c).items() if n in FIT_NAMES})
        ses.append({n: {"jacobian": float(se_jac[lay.index[(n, c)]]),
                        "bootstrap": float(se_boot[lay.index[(n, c)]])} for n in free[c]})
        idx = [lay.index[(n, c)] for n in free[c]]
        corrs.append(pd.DataFrame(corr_all[np.ix_(idx, idx)], index=free[c], columns=free[c]))
        mine = [r[i] for i in by_cond[c]]
        upper = np.concatenate([ri[: ri.size // 2] for ri in mine])
        lower = np.concatenate([ri[ri.size // 2:] for ri in mine])
        stats.append({
            "stage": "output_error", "segments": len(by_cond[c]),
            "residuals": int(upper.size + lower.size),
            "rms_theta_u_counts": float(np.sqrt(np.mean(upper**2))),
            "rms_theta_l_counts": float(np.sqrt(np.mean(lower**2))),
            "optimizer": message, "iterations": n_iter, "converged": converged,
            "stopping": stop.kind, "gauss_newton_step_standard_errors": gn_step_se,
            "equation_error_rms_upper": ee.rms_upper, "equation_error_rms_lower": ee.rms_lower,
            "equation_error_windows": ee.n_windows_upper + ee.n_windows_lower,
        })
    return flagged_result(names, values, ses, corrs, stats, settings, known, ee,
                   undetermined)

