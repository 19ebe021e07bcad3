"""The equations of a condition: the weak form of both discs' equations of motion in slip
windows and the break-away equations, from every run (:func:`observations`)."""

from __future__ import annotations

import functools
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import datetime

import numba
import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares
from scipy.signal import lfilter

from ..identify import Prepared, prepare_run
from ..logs import INDEX_CHANNEL, Condition, Run
from ..signals import angle_step, intervals
from ..weakform import run_windows, window_length
from .settings import DiscrepancySettings

log = logging.getLogger(__name__)
FloatArray = npt.NDArray[np.float64]


#: The blocks of equations (:mod:`stickslip.discrepancy`): the upper and the lower disc's
#: equations of motion in slip windows, and one equation per break-away.
BLOCKS: tuple[str, ...] = ("upper", "lower", "breakaway")
#: Interior knots of the flexible friction curve (:attr:`Observations.curve_knots`): this many
#: quantiles of the slip speeds and as many evenly spaced.
CURVE_KNOTS = 5


def _start_times(runs: Sequence[Run]) -> FloatArray:
    """Each run's start on the condition's clock [s]: ``started_at`` when every run has it,
    else the runs back to back (no cooling between them)."""
    if all(r.started_at for r in runs):
        t0 = [datetime.fromisoformat(str(r.started_at)) for r in runs]
        return np.array([(t - t0[0]).total_seconds() for t in t0])
    ends = np.cumsum([float(r.t[-1] - r.t[0]) for r in runs])
    return np.concatenate([[0.0], ends[:-1]])


def curve_terms(speed: FloatArray, knots: FloatArray) -> dict[str, FloatArray]:
    """The flexible friction curve's terms (the ``curve`` refinement of
    :mod:`stickslip.discrepancy.candidates`) at the speeds ``speed = |omega_l|`` [rad/s]: a
    cubic regression spline on ``knots`` in ``x = speed / knots[-1]``, without its constant and
    linear part, which eq. (4)'s own ``T_cl`` and ``b_l`` carry: ``x^2``, ``x^3`` and
    ``(x - k)^3_+`` per interior knot ``k``. Empty with fewer than two knots."""
    if knots.size < 2 or knots[-1] <= 0:
        return {}
    x = speed / knots[-1]
    out = {"curve_2": x**2, "curve_3": x**3}
    for i, k in enumerate(knots[1:-1] / knots[-1], start=1):
        out[f"curve_k{i}"] = np.maximum(x - k, 0.0) ** 3
    return out


#: Break-away timing (:func:`breakaway_time`): the counts after a break-away that time it, the
#: fewest that will do, and the longest span after it they are taken from [s].
BREAKAWAY_COUNTS, BREAKAWAY_MIN_COUNTS, BREAKAWAY_SPAN_S = 6, 3, 0.6
#: The cubic's coefficient is pooled (:func:`observations`) over the break-aways where the
#: string winds at more than this [rad/s], when there are at least this many.
BREAKAWAY_MIN_WINDING, BREAKAWAY_MIN_POOL = 0.05, 5


def breakaway_time(t: FloatArray, theta_l: FloatArray, s0: int, s1: int, step: float | None,
                   c: float | None = None) -> tuple[int, float, float, float] | None:
    """When the lower disc broke away after the stick phase ``[s0, s1)`` of a run: ``(ib,
    t_b, t_stop, c)``, the last sample at the stick's count, the break-away time and when the
    stick began [s], and the start's cubic coefficient [rad/s^3]; None when it cannot be
    timed.

    An encoder shows a break-away only once the disc has moved a count, a delay that grows as
    the string winds more slowly (~ omega_u^(-1/3)) and varies with where in its count the
    disc stopped; read at the last sample at rest, the break-away torque overshoots by up to
    ``k_theta omega_u`` times that delay, a few percent of ``T_sl`` that would correlate with
    the stick time. Just after break-away the net torque grows as the string winds on
    (``k_theta omega_u (t - t_b)``; the Stribeck drop is still nil), so the disc moves as
    ``c (t - t_b)^3`` with ``c = k_theta |omega_u| / (6 J_A)``: the times at which it crosses
    its first :data:`BREAKAWAY_COUNTS` count edges (each the middle of the sample interval that
    shows it), ``t_n = t_b + ((d + n - 1) step / c)^(1/3)`` with ``d`` in ``[0, 1]`` the
    distance to the first edge in counts, give ``t_b`` by least squares, and ``c`` too unless
    given (:func:`observations` pools it over the break-aways). Without an encoder step (a
    continuous reading, ``step`` None) the break-away is read at the last sample at rest. One
    timed before the stick began had no rest before it (the disc crept within a count):
    None."""
    mid = s0 + (s1 - s0) // 2
    rest = theta_l[mid]
    moved = np.flatnonzero(theta_l[mid:] != rest)
    if moved.size == 0:
        return None
    ib = mid + int(moved[0]) - 1
    before = np.flatnonzero(theta_l[:mid] != rest)
    stopped = float(t[before[-1] + 1] if before.size else t[0])
    if step is None:
        return ib, float(t[ib]), stopped, math.nan
    tt = t[ib:] - t[ib]
    span = tt <= BREAKAWAY_SPAN_S
    counts = np.abs(theta_l[ib:][span] - rest) / step
    crossing, n_of = [], []
    for n in range(1, BREAKAWAY_COUNTS + 1):
        j = np.flatnonzero(counts >= n - 0.5)
        if j.size == 0:
            break
        crossing.append(0.5 * (tt[j[0] - 1] + tt[j[0]]))
        n_of.append(n)
    if len(n_of) < BREAKAWAY_MIN_COUNTS:
        return None
    tc, n_arr = np.array(crossing), np.array(n_of, float)

    def residual(z: FloatArray) -> FloatArray:
        t_b, d = z[0], z[-1]
        log_c = math.log(c) if c is not None else z[1]
        return tc - (t_b + ((d + n_arr - 1.0) * step / math.exp(log_c)) ** (1.0 / 3.0))

    # c from the last crossing (the cubic's scale); t_b before the first crossing
    c0 = c if c is not None else (n_arr[-1] * step) / max(tc[-1], 1e-3) ** 3
    lo = [-BREAKAWAY_SPAN_S] + ([] if c is not None else [math.log(c0) - 8.0]) + [0.0]
    hi = [float(tc[0])] + ([] if c is not None else [math.log(c0) + 8.0]) + [1.0]
    z0 = [min(-0.5 * tc[-1], 0.5 * tc[0])] + ([] if c is not None else [math.log(c0)]) + [0.5]
    z0 = [min(max(z, a + 1e-9), b - 1e-9) for z, a, b in zip(z0, lo, hi, strict=True)]
    sol = least_squares(residual, z0, bounds=(lo, hi))
    t_b = float(t[ib] + sol.x[0])
    if t_b <= stopped:  # no rest before it (a creep the counts hid): no break-away to time
        return None
    c_fit = c if c is not None else math.exp(sol.x[1])
    return ib, t_b, stopped, float(c_fit)


@dataclass
class EquationBlock:
    """One block of equations: fixed per-row columns and per-sample data for the rest."""

    run: npt.NDArray[np.int64]  # run index of each row
    unit: npt.NDArray[np.int64]  # test unit of each row: (run, stretch of unit_s seconds)
    fixed: dict[str, FloatArray]  # column name -> per-row value
    y: FloatArray  # right-hand side
    sample: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    wphi: FloatArray = field(default_factory=lambda: np.zeros(0))
    starts: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    direction: FloatArray = field(default_factory=lambda: np.zeros(0))

    @property
    def size(self) -> int:
        return len(self.y)

    def integral(self, values: FloatArray, weights: FloatArray | None = None) -> FloatArray:
        """Per window: ``sum(w phi x)`` of a per-sample signal (global sample index)."""
        if self.size == 0:
            return np.zeros(0)
        w = self.wphi if weights is None else weights
        return np.add.reduceat(w * values[self.sample], self.starts)


@dataclass
class Observations:
    """The equations of one condition (module docstring), and the samples they need.

    Per-sample arrays are the runs' samples concatenated: ``t`` is on the condition's clock.
    """

    condition: str
    runs: list[Prepared]
    purposes: list[str]
    k_m: float
    t: FloatArray
    run_of_sample: npt.NDArray[np.int64]
    omega_l: FloatArray
    omega_u: FloatArray
    theta_l: FloatArray
    alpha: FloatArray
    u: FloatArray
    dt: FloatArray  # sample interval of each sample's run
    first: npt.NDArray[np.int64]  # first sample of each run
    upper: EquationBlock
    lower: EquationBlock
    breakaway: EquationBlock
    stick_time: FloatArray  # per break-away [s]
    breakaway_sample: npt.NDArray[np.int64]
    #: Where the runs' angles are counted from (``"per_run"``, ``"shared"``, or None: not
    #: known): ``"shared"`` when the runs' angles were referred to the lower encoder's index
    #: mark (:func:`index_offsets`), else as ``condition.yaml``'s ``angle_zero`` declares.
    angle_zero: str | None = None

    @property
    def n_runs(self) -> int:
        return len(self.runs)

    def blocks(self) -> dict[str, EquationBlock]:
        return {b: getattr(self, b) for b in BLOCKS}

    @functools.cached_property
    def curve_knots(self) -> FloatArray:
        """Knots of the flexible friction curve [rad/s], the slowest and the fastest slip
        speed ``|omega_l|`` of the slip windows at the ends; inside, :data:`CURVE_KNOTS`
        quantiles of those speeds (where the data are) merged with as many evenly spaced
        (where the curve may bend: quantiles leave the fast end with one wide interval), each
        at least 5 % of the range from the previous one."""
        lo = self.lower
        if not lo.size:
            return np.zeros(0)
        speeds = np.abs(self.omega_l[lo.sample])
        first, top = float(speeds.min()), float(speeds.max())
        grid = np.linspace(0.0, 1.0, CURVE_KNOTS + 2)[1:-1]
        inner = np.sort(np.concatenate([np.quantile(speeds, grid), first + (top - first) * grid]))
        keep = [first]
        for k in inner:
            if k - keep[-1] > 0.05 * (top - first) and top - k > 0.05 * (top - first):
                keep.append(float(k))
        return np.array(keep + [top]) if top > first else np.array([first])

    @functools.cached_property
    def curve_columns(self) -> dict[str, FloatArray]:
        """The flexible friction curve's columns of the lower disc's equations: its terms
        (:func:`curve_terms` on :attr:`curve_knots`) integrated over the slip windows. They do
        not depend on the nonlinear parameters, so they are computed once, not in every
        design of a shape fit."""
        lo = self.lower
        return {name: lo.direction * lo.integral(term)
                for name, term in curve_terms(np.abs(self.omega_l), self.curve_knots).items()}

    def lag(self, signal: FloatArray, tau: float) -> FloatArray:
        """``tau dv/dt = signal - v`` within each run, from ``v = 0`` (runs start at rest)."""
        out = np.empty_like(signal)
        for k, i0 in enumerate(self.first):
            i1 = self.first[k + 1] if k + 1 < len(self.first) else signal.size
            e = math.exp(-self.dt[i0] / tau)
            # Trapezoidal input: unbiased for a signal sampled at the interval's ends.
            out[i0:i1] = lfilter([0.5 * (1 - e), 0.5 * (1 - e)], [1.0, -e], signal[i0:i1])
        return out

    @functools.cached_property
    def restarts(self) -> npt.NDArray[np.bool_]:
        """The samples at which a friction state starts afresh: each run's first (runs start
        at rest) and each break-away's last sample at rest."""
        out = np.zeros(self.t.size, bool)
        out[self.first] = True
        out[self.breakaway_sample] = True
        return out

    def relax(self, target: FloatArray, rate: FloatArray, restarts: npt.NDArray[np.bool_]
              ) -> FloatArray:
        """``dx/dt = rate (target - x)`` per sample (``rate`` [1/s] varying in time: a lag over
        a slip angle), from ``x = 0`` at each of ``restarts``."""
        return _relax(target, rate, self.dt, restarts)

    def heat(self, power: FloatArray, tau: float) -> FloatArray:
        """The friction power low-passed with time constant ``tau`` over the condition's clock
        (cooling over the pauses), normalised to mean 1."""
        out = np.empty_like(power)
        state = 0.0
        for k, i0 in enumerate(self.first):
            i1 = self.first[k + 1] if k + 1 < len(self.first) else power.size
            if k:
                gap = self.t[i0] - self.t[i0 - 1]
                state *= math.exp(-max(gap, 0.0) / tau)
            e = math.exp(-self.dt[i0] / tau)
            zi = np.array([e * state])
            seg, _ = lfilter([1 - e], [1.0, -e], power[i0:i1], zi=zi)
            out[i0:i1] = seg
            state = float(seg[-1])
        mean = float(np.mean(out))
        return out / mean if mean > 0 else out


@numba.njit(cache=True)
def _relax(target, rate, dt, restarts):
    """:meth:`Observations.relax`: exact for a rate and target linear over each interval's
    trapezoid (their means), so unconditionally stable at any ``rate dt``."""
    out = np.empty_like(target)
    x = 0.0
    for n in range(target.size):
        if restarts[n]:
            x = 0.0
        out[n] = x
        if n + 1 < target.size:
            e = math.exp(-0.5 * (rate[n] + rate[n + 1]) * dt[n])
            x = e * x + (1.0 - e) * 0.5 * (target[n] + target[n + 1])
    return out


def observations(condition: Condition, k_m: float, settings: DiscrepancySettings | None = None
                 ) -> Observations:
    """The three blocks of equations of a condition (module docstring)."""
    settings = settings or DiscrepancySettings()
    ids = settings.identification()
    runs = [prepare_run(condition.id, r, ids) for r in condition.runs]
    starts = _start_times(condition.runs)
    first = np.cumsum([0] + [len(r.t) for r in runs[:-1]]).astype(np.int64)
    cat = {name: np.concatenate([getattr(r, name) for r in runs])
           for name in ("omega_l", "omega_u", "u")}
    offsets = index_offsets(condition.runs)
    cat["theta_l"] = np.concatenate([r.theta_l - (offsets[k] if offsets else 0.0)
                                     for k, r in enumerate(runs)])
    alpha = np.concatenate([r.alpha for r in runs])
    t = np.concatenate([r.t - r.t[0] + s for r, s in zip(runs, starts, strict=True)])
    dt = np.concatenate([np.full(len(r.t), float(np.median(np.diff(r.t)))) for r in runs])
    run_of = np.concatenate([np.full(len(r.t), k) for k, r in enumerate(runs)])

    def unit(k: int, t: float) -> int:
        return k * 1_000_000 + int(t // settings.unit_s)

    def windows(disc: str) -> EquationBlock:
        rows: dict[str, list] = {k: [] for k in ("run", "unit", "dir", "I0", "I2", "I1", "Ia",
                                                  "Iu", "Ia1", "Iu1")}
        sample, wphi, sizes = [], [], []
        for k, r in enumerate(runs):
            m = window_length(r, settings.window_s)
            win = run_windows(r, disc, m, max(1, int(round(settings.stride * m))))
            rows["run"] += [k] * len(win)
            rows["unit"] += [unit(k, t_mid - r.t[0]) for t_mid in win.t_mid]
            for name, integral in (("dir", "direction"), ("I0", "I0"), ("I2", "I2"),
                                   ("I1", "I1"), ("Ia", "Ialpha"), ("Ia1", "Ialpha1"),
                                   ("Iu", "Iu"), ("Iu1", "Iu1")):
                rows[name] += list(getattr(win, integral))
            sample += [first[k] + np.arange(a, a + m) for a in win.start]
            wphi += [win.weights] * len(win)
            sizes += [m] * len(win)
        arr = {k: np.asarray(v, dtype=np.int64 if k in ("run", "unit") else float)
               for k, v in rows.items()}
        s = arr["dir"]
        omega_int = -arr["I1"]  # int omega phi
        if disc == "upper":
            fixed = {"J_u": arr["I2"], "k_theta": -arr["Ia"], "T_su": s * arr["I0"],
                     "dT_su": arr["I0"], "b_u": omega_int, "db_u": s * omega_int}
            y = k_m * arr["Iu"]
        else:
            fixed = {"J_A": arr["I2"], "k_theta": arr["Ia"], "T_cl": s * arr["I0"],
                     "b_l": omega_int}
            y = np.zeros(len(s))
        # int alpha_dot phi = -int alpha phi'; int u_dot phi = -int u phi'
        fixed["_alpha_dot"] = -arr["Ia1"]
        fixed["_u_dot"] = -arr["Iu1"]
        fixed["_I0"] = arr["I0"]
        fixed["_u"] = arr["Iu"]
        starts_ = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        flat_samples = np.concatenate(sample) if sample else np.zeros(0, np.int64)
        flat_wphi = np.concatenate(wphi) if wphi else np.zeros(0)
        return EquationBlock(arr["run"], arr["unit"], fixed, y, flat_samples.astype(np.int64),
                      flat_wphi, starts_, s)

    upper, lower = windows("upper"), windows("lower")

    # Break-away events: each stick phase followed by slip, timed by back-extrapolating the
    # first counts after it (breakaway_time); the torque there is the string's, -s k_theta
    # alpha(t_b), with alpha wound on at -omega_u from the last sample at rest.
    step_l, quantised = angle_step([r.theta_l for r in condition.runs])
    step = step_l if quantised else None
    events: list[tuple[int, int, int, tuple[int, float, float, float]]] = []
    untimed = 0
    for k, r in enumerate(runs):
        for s0, s1 in intervals(r.rest_l):
            if s0 == 0 or s1 >= len(r.t) - 2 or s1 - s0 < 2:
                continue  # a stick from the run's start (unknown dwell) or to its end
            event = breakaway_time(r.t, r.theta_l, s0, s1, step)
            if event is None:
                untimed += 1
            else:
                events.append((k, s0, s1, event))
    # The start's c is k_theta |omega_u| / (6 J_A): pooled over the break-aways (the median of
    # c / |omega_u|), each then timed with its own c fixed, which leaves two unknowns per event.
    winding = [(ev[3] / abs(runs[k].omega_u[ev[0]]), k, s0, s1) for k, s0, s1, ev in events
               if abs(runs[k].omega_u[ev[0]]) > BREAKAWAY_MIN_WINDING and math.isfinite(ev[3])]
    if len(winding) >= BREAKAWAY_MIN_POOL:
        kappa = float(np.median([w[0] for w in winding]))
        pooled = []
        for k, s0, s1, ev in events:
            w_u = abs(runs[k].omega_u[ev[0]])
            if w_u > BREAKAWAY_MIN_WINDING:
                ev = breakaway_time(runs[k].t, runs[k].theta_l, s0, s1, step, kappa * w_u)
            if ev is None:
                untimed += 1
            else:
                pooled.append((k, s0, s1, ev))
        events = pooled
    b_run, b_unit, b_dir, b_alpha, b_wu, b_ts, b_idx, b_u = [], [], [], [], [], [], [], []
    for k, _, _, (ib, t_b, stopped, _) in events:
        r = runs[k]
        b_run.append(k)
        b_unit.append(unit(k, r.t[ib] - r.t[0]))
        b_dir.append(float(np.sign(r.theta_l[ib + 1] - r.theta_l[ib])))
        b_alpha.append(r.alpha[ib] - r.omega_u[ib] * (t_b - r.t[ib]))
        b_wu.append(r.omega_u[ib])
        b_ts.append(t_b - stopped)
        b_idx.append(first[k] + ib)
        b_u.append(r.u[ib])
    if untimed:
        log.info("%s: %d break-aways not timed (fewer than %d counts within %g s after them, "
                 "no count moved, or timed before the stick began): left out of the break-away "
                 "equations", condition.id, untimed, BREAKAWAY_MIN_COUNTS, BREAKAWAY_SPAN_S)
    s = np.asarray(b_dir, float)
    w_u = np.asarray(b_wu, float)
    # The omega_u term takes string damping at rest (c alpha_dot = -c omega_u while stuck).
    fixed_b = {"k_theta": s * np.asarray(b_alpha, float), "nu": -s * w_u,
               "T_static+": (s > 0).astype(float), "T_static-": (s < 0).astype(float),
               "_u": s * np.asarray(b_u, float)}
    breakaway = EquationBlock(np.asarray(b_run, np.int64), np.asarray(b_unit, np.int64), fixed_b,
                       np.zeros(len(s)), direction=s)
    return Observations(
        condition.id, runs, [r.purpose for r in condition.runs], float(k_m), t, run_of,
        cat["omega_l"], cat["omega_u"], cat["theta_l"], alpha, cat["u"], dt, first, upper,
        lower, breakaway, np.asarray(b_ts, float), np.asarray(b_idx, np.int64),
        "shared" if offsets else condition.info.angle_zero,
    )


def index_offsets(runs: Sequence[Run]) -> list[float] | None:
    """Per run, the logged lower-disc angle of its index mark [rad, mod 2 pi]: the circular mean
    of ``theta_l`` at the samples the index channel (:data:`stickslip.logs.INDEX_CHANNEL`)
    marks, which averages the pulse's timing within a sample interval; a run that never turns
    a revolution may have no pulse (0: its angle is of no use to a ripple anyway). None unless
    every run has the channel and every run that turns a revolution has a pulse."""
    out = []
    for run in runs:
        index = run.channels.get(INDEX_CHANNEL)
        if index is None:
            return None
        theta = np.asarray(run.theta_l, float)
        marks = np.flatnonzero(np.asarray(index) != 0)
        if not marks.size:
            if np.ptp(theta) >= 2.0 * math.pi:
                return None
            out.append(0.0)
            continue
        out.append(float(np.angle(np.mean(np.exp(1j * theta[marks])))))
    return out
