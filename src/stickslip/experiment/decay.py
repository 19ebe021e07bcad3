"""A decaying (or converging) oscillation: the envelope of its extrema (:class:`Decay`,
:func:`decay_hypothesis`; :mod:`stickslip.experiment`, step 6, the third item)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares
from scipy.signal import find_peaks
from scipy.stats import t as student_t

from .cycles import Resolution, parabolic_vertex
from .settings import ExperimentSettings

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True, slots=True)
class Decay:
    """The envelope fit of the oscillation after the last stick phase (procedure, step 6).

    The extrema ``e_k`` at ``t_k`` (``s_k = +1`` maxima, ``-1`` minima) of the fitted part obey
    ``e_k = level + s_k (limit + a exp(-rate (t_k - end)))``; ``limit = 0`` for an equilibrium.

    Attributes
    ----------
    regime : str
        ``equilibrium`` (the oscillation decays to a constant velocity), ``cycle`` (its amplitude
        converges to a limit cycle without stick) or ``""`` (undecided; ``reason`` says why).
    reason : str
        What was fitted to what, and what it converges to (or why nothing can be said).
    rate, rate_se : float
        Decay rate of the amplitude towards its limit and its standard error [1/s] (negative:
        growing); near an equilibrium ``rate = -Re lambda`` of the linearisation. For an
        equilibrium the error includes the envelope model's (procedure, step 6).
    level, level_se : float
        The velocity the oscillation converges to (mid-level of a limit cycle) and its standard
        error [rad/s] (likewise).
    limit, limit_se : float
        Half the peak-to-peak amplitude of the limit [rad/s] (0 for an equilibrium).
    start, end : float
        Log times of the first and last extremum fitted [s].
    n_extrema : int
        Extrema fitted.
    amplitude_start, amplitude_end : float
        Fitted peak-to-peak amplitude at ``start`` and ``end`` [rad/s].
    half_period : float
        Mean interval between consecutive extrema [s].
    """

    regime: str
    reason: str
    rate: float = math.nan
    rate_se: float = math.nan
    level: float = math.nan
    level_se: float = math.nan
    limit: float = math.nan
    limit_se: float = math.nan
    start: float = math.nan
    end: float = math.nan
    n_extrema: int = 0
    amplitude_start: float = math.nan
    amplitude_end: float = math.nan
    half_period: float = math.nan
    grows: bool = False


def find_extrema(t: FloatArray, omega: FloatArray, amplitude: float
                 ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Alternating local maxima and minima of ``omega`` [rad/s] of prominence >= ``amplitude``:
    times [s] and values (parabolic vertex of the extreme sample), and their signs (+1 maximum,
    -1 minimum); of consecutive extrema of one kind the more extreme one is kept."""
    hi, _ = find_peaks(omega, prominence=amplitude)
    lo, _ = find_peaks(-omega, prominence=amplitude)
    idx = np.r_[hi, lo]
    sign = np.r_[np.ones(hi.size), -np.ones(lo.size)]
    order = np.argsort(idx, kind="stable")
    keep: list[tuple[int, float]] = []
    for i, sg in zip(idx[order], sign[order], strict=True):
        if keep and keep[-1][1] == sg:
            if sg * omega[i] > sg * omega[keep[-1][0]]:
                keep[-1] = (int(i), sg)
        else:
            keep.append((int(i), sg))
    vertices = np.array([parabolic_vertex(t, omega, i) for i, _ in keep],
                        dtype=float).reshape(-1, 2)
    return vertices[:, 0], vertices[:, 1], np.array([sg for _, sg in keep], dtype=float)


@dataclass(frozen=True, slots=True)
class _Fit:
    """A least-squares fit of the envelope model to the extrema ``first:`` (see :class:`Decay`):
    ``p = (level, a, rate[, limit])`` with standard errors ``se``; ``unit_cov`` is
    ``(J^T J)^-1`` (the covariance per unit variance of one extremum)."""

    first: int
    p: FloatArray
    se: FloatArray
    unit_cov: FloatArray
    rms: float  # residual standard deviation, sqrt(RSS / dof) [rad/s]
    crit: float  # Student-t quantile of the significance level for the fit's dof

    def z(self, i: int) -> float:
        """Parameter ``i`` in standard errors."""
        if self.se[i] > 0:
            return float(self.p[i] / self.se[i])
        return math.copysign(math.inf, float(self.p[i])) if self.p[i] else 0.0

    def limit(self) -> float:
        return float(self.p[3]) if self.p.size > 3 else 0.0

    def amplitude(self, tau: float) -> float:
        """Fitted peak-to-peak amplitude at ``tau`` [s] before the last extremum fitted."""
        return 2.0 * abs(self.limit() + self.p[1] * math.exp(min(-self.p[2] * tau, 700.0)))

    def predict(self, tau: float, sign: float) -> tuple[float, float]:
        """The extremum of ``sign`` at ``tau`` and the variance of that prediction per unit
        variance of one extremum (``g^T (J^T J)^-1 g``)."""
        growth = math.exp(min(-self.p[2] * tau, 700.0))
        grad = np.array([1.0, sign * growth, -sign * self.p[1] * tau * growth]
                        + ([sign] if self.p.size > 3 else []))
        value = self.p[0] + sign * (self.limit() + self.p[1] * growth)
        return float(value), float(grad @ self.unit_cov @ grad)


def _envelope_fit(tk: FloatArray, e: FloatArray, sign: FloatArray, first: int, with_limit: bool,
                  floor: float, level: float, start: FloatArray | None = None) -> _Fit | None:
    """Least-squares fit of ``e = level + sign (limit + a exp(-rate (tk - tk[-1])))`` to the
    extrema ``first:`` (``limit = 0`` unless ``with_limit``); standard errors from the Jacobian,
    with the error of one extremum the larger of the residual standard deviation and ``floor``
    (the quantisation's). ``start``: initial parameters (default: from the log-linear decay of
    the half-amplitudes). None if there are too few extrema or the fit fails."""
    tau, e, sign = tk[first:] - tk[-1], e[first:], sign[first:]
    n_par = 4 if with_limit else 3
    dof = e.size - n_par
    if dof < 1:
        return None

    def model(p: FloatArray) -> FloatArray:
        limit = p[3] if with_limit else 0.0
        return p[0] + sign * (limit + p[1] * np.exp(np.clip(-p[2] * tau, -700.0, 700.0)))

    if start is None:
        half = 0.5 * np.abs(np.diff(e))
        mid = 0.5 * (tau[1:] + tau[:-1])
        ok = half > 0
        slope, log_a = np.polyfit(mid[ok], np.log(half[ok]), 1) if ok.sum() >= 2 else (0.0, 0.0)
        start = np.array([float(np.mean(0.5 * (e[1:] + e[:-1])[-2:])), math.exp(log_a), -slope]
                         + ([0.0] if with_limit else []))
    try:
        fit = least_squares(lambda p: model(p) - e, start, method="lm", x_scale="jac")
    except (ValueError, np.linalg.LinAlgError):
        return None
    if not np.all(np.isfinite(fit.x)):
        return None
    rms = math.sqrt(float(np.sum(fit.fun**2)) / dof)
    scale = max(rms, floor)
    unit_cov = np.linalg.pinv(fit.jac.T @ fit.jac)
    se = scale * np.sqrt(np.clip(np.diag(unit_cov), 0.0, None))
    return _Fit(first, fit.x, se, unit_cov, rms, float(student_t.ppf(1.0 - 0.5 * level, dof)))


def _grow_tail(tk: FloatArray, ek: FloatArray, sk: FloatArray, with_limit: bool, floor: float,
               s: ExperimentSettings) -> _Fit | None:
    """The envelope fit of the longest tail of extrema that the model describes: from the last
    ``min_decay_extrema``, extended backwards one extremum at a time while the next earlier one
    lies within the fit's prediction interval (``crit`` times the residual standard deviation
    times ``sqrt(1 + g^T (J^T J)^-1 g)``, the usual least-squares prediction interval; the
    residuals, not the quantisation floor, since the floor is an upper bound and would let the
    first nonlinear swings in). The early, large swings of a transient that visit the
    negative-damping range (or stick) are thereby left out: near the limit the envelope is that
    of the linearisation."""
    first = tk.size - s.min_decay_extrema
    fit = _envelope_fit(tk, ek, sk, first, with_limit, floor, s.decay_level)
    while fit is not None and first > 0:
        value, leverage = fit.predict(float(tk[first - 1] - tk[-1]), float(sk[first - 1]))
        if abs(ek[first - 1] - value) > fit.crit * fit.rms * math.sqrt(1.0 + leverage):
            break
        longer = _envelope_fit(tk, ek, sk, first - 1, with_limit, floor, s.decay_level, fit.p)
        if longer is None:
            break
        first, fit = first - 1, longer
    return fit


def decay_hypothesis(t: FloatArray, omega: FloatArray, rest: BoolArray, res: Resolution,
           s: ExperimentSettings) -> Decay:
    """The decay hypothesis (procedure, step 6): fit the envelope of the extrema after
    the last stick phase and classify its limit."""
    tk, ek, sk = find_extrema(t, omega, res.amplitude)
    if rest.any():
        after = tk > float(t[rest][-1])
        tk, ek, sk = tk[after], ek[after], sk[after]
    need = s.min_decay_extrema
    if tk.size < need:
        return Decay("", f"{tk.size} extrema of amplitude >= {res.amplitude:.2g} rad/s after the "
                     f"last stick phase, {need} needed for a decay fit")
    floor = res.velocity / math.sqrt(3.0)  # rms of an error spread evenly over +-dw
    eq = _grow_tail(tk, ek, sk, False, floor, s)
    cyc = _grow_tail(tk, ek, sk, True, floor, s)
    if eq is None:
        return Decay("", "the decay fit failed")
    converging = (cyc is not None and cyc.first <= eq.first and cyc.z(3) > cyc.crit
                  and cyc.z(2) > cyc.crit)
    fit = cyc if converging else eq
    span = float(tk[-1] - tk[fit.first])
    n = tk.size - fit.first
    half_period = span / (n - 1)
    a0, a1 = fit.amplitude(-span), fit.amplitude(0.0)
    # The uncertainty of rate and level includes the envelope model's: an exponential decay to
    # the level (the linearisation) against one with a free limit, fitted to the same extrema,
    # differ when the decay is not yet exponential there (amplitude-dependent damping).
    rate_se, level_se, shape = float(fit.se[2]), float(fit.se[0]), ""
    if not converging:
        free = _envelope_fit(tk, ek, sk, eq.first, True, floor, s.decay_level, np.r_[eq.p, 0.0])
        if free is not None:
            d_rate, d_level = abs(free.p[2] - eq.p[2]), abs(free.p[0] - eq.p[0])
            rate_se, level_se = math.hypot(rate_se, d_rate), math.hypot(level_se, d_level)
            if d_rate > fit.se[2]:
                shape = (f"; ± {d_rate:.2g} of it from the envelope's shape (with a free limit the "
                         f"rate is {free.p[2]:.3g} 1/s)")
    what = f"{n} extrema over {span:.3g} s" + (
        f"; {fit.first} earlier extrem{'um does' if fit.first == 1 else 'a do'} not follow the "
        "fit" if fit.first else "")
    rate = (f"the amplitude (peak to peak) {'decays' if fit.p[2] > 0 else 'grows'} at "
            f"{abs(fit.p[2]):.3g} ± {rate_se:.2g} 1/s from {a0:.3g} to {a1:.3g} rad/s "
            f"({what}{shape})")

    def result(regime: str, reason: str, grows: bool = False) -> Decay:
        limit = (fit.limit(), float(fit.se[3])) if regime == "cycle" else (0.0, 0.0)
        return Decay(regime, reason, rate=float(fit.p[2]), rate_se=rate_se,
                     level=float(fit.p[0]), level_se=level_se, limit=limit[0],
                     limit_se=limit[1], start=float(tk[fit.first]), end=float(tk[-1]),
                     n_extrema=n, amplitude_start=a0, amplitude_end=a1,
                     half_period=half_period, grows=grows)

    # The end of the record must stay inside the fitted envelope: no new growth after the last
    # extremum (a partial half-cycle may exceed it by the tolerance).
    after = omega[t > tk[-1]]
    bound = 0.5 * a1 + s.tolerance_factor * res.velocity
    leaves = bool(after.size and np.max(np.abs(after - fit.p[0])) > bound)
    if converging:
        limit, level = fit.limit(), float(fit.p[0])
        text = f"{rate} towards {2 * limit:.3g} ± {2 * fit.se[3]:.2g} rad/s about {level:.4g} rad/s"
        if 2.0 * limit < res.amplitude:
            return result("equilibrium", f"{text}, below the smallest cycle "
                          f"({res.amplitude:.2g} rad/s): converging to a constant velocity at "
                          f"{level:.4g} ± {fit.se[0]:.2g} rad/s; extrapolated")
        if fit.rms > s.max_scatter * 2.0 * limit:
            return result("", f"{text}, but the extrema scatter by ±{fit.rms:.2g} rad/s about the "
                          f"fitted envelope (more than {s.max_scatter:g} of its amplitude): an "
                          "irregular, noise-driven oscillation, not a limit cycle")
        if float(t[-1]) - tk[-1] > 3.0 * half_period or leaves:
            return result("", f"{text}, but the record does not end on that oscillation")
        return result("cycle", f"{text}: converging to a limit cycle without stick between "
                      f"{level - limit:.4g} and {level + limit:.4g} rad/s; extrapolated")
    if fit.z(2) > fit.crit:
        if leaves:
            return result("", f"{rate}, but the record's end leaves the fitted envelope")
        return result("equilibrium", f"{rate}: converging to the equilibrium at "
                      f"{fit.p[0]:.4g} ± {level_se:.2g} rad/s; extrapolated")
    if fit.z(2) < -fit.crit:
        return result("", f"{rate}: the oscillation still grows", grows=True)
    return result("", f"the decay rate of the amplitude, {fit.p[2]:.2g} ± {fit.se[2]:.2g} 1/s "
                  f"({what}), is within {fit.crit:.2g} standard errors of 0: no measurable decay")
