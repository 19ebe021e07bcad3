"""The steady-state hypotheses of a run (:mod:`stickslip.experiment`, step 6): periodic
(:func:`periodic_hypothesis`), one stick-slip cycle that ends in its starting state
(:func:`stick_reset_hypothesis`), constant velocity (:func:`constant_velocity_hypothesis`), and
a periodic ripple forced by the angle (:func:`revolution_locked`). Each gives a
:class:`Verdict`."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.stats import kendalltau

from .cycles import Cycle, Resolution
from .settings import ExperimentSettings

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True, slots=True)
class Verdict:
    """A hypothesis' answer: whether it holds, the log time at which the steady part starts
    [s], why (or why not), and the cycles with the steady ones marked."""

    ok: bool
    start: float  # log time at which the steady part starts
    reason: str
    cycles: tuple[Cycle, ...] = ()


_FEATURES = ("maximum", "minimum", "period")


def cycle_features(cycles: Sequence[Cycle]) -> FloatArray:
    """Per cycle: maximum, minimum [rad/s] and period [s] (the columns of :data:`_FEATURES`)."""
    return np.array([[c.omega_max, c.omega_min, c.period] for c in cycles], dtype=float)


#: |Kendall tau| from which a sequence of cycle features counts as a monotonic trend.
_MONOTONIC = 0.8


def _monotonic(values: FloatArray, tolerance: FloatArray) -> BoolArray:
    """Per column: a monotonic trend (|Kendall tau| >= 0.8) that changes the values by more than
    ``tolerance`` from the first to the last row. A transient (growing or decaying oscillation)
    changes its cycles monotonically; noise or a modulation (e.g. friction that depends on the
    angle) does not."""
    idx = np.arange(values.shape[0])
    out = np.zeros(values.shape[1], bool)
    for i in range(values.shape[1]):
        col = values[:, i]
        if np.ptp(col) == 0.0:
            continue
        tau = kendalltau(idx, col).statistic
        out[i] = bool(np.isfinite(tau) and abs(tau) >= _MONOTONIC
                      and abs(col[-1] - col[0]) > tolerance[i])
    return out


def _record_end(t: FloatArray, omega: FloatArray, end: float, period: float, top: float,
                bottom: float) -> str:
    """Why the record does not end on the steady cycles that end at ``end`` [s] (period
    ``period`` [s], extremes within ``[bottom, top]`` [rad/s]), or "": it must not hold more than
    1.5 periods without a new cycle (the oscillation stopped), nor a partial cycle beyond them."""
    after = float(t[-1]) - end
    if after > 1.5 * period:
        return (f"the oscillation stopped: no new cycle in the last {after:.3g} s (period "
                f"{period:.3g} s)")
    tail = omega[t >= end]
    if tail.size and (tail.max() > top or tail.min() < bottom):
        return "the last, partial cycle leaves the range of the steady cycles"
    return ""


def periodic_hypothesis(cycles: Sequence[Cycle], t: FloatArray, omega: FloatArray, res: Resolution,
              s: ExperimentSettings) -> Verdict:
    """The periodic hypothesis: trailing cycles that agree (procedure, step 6)."""
    k = len(cycles)
    if k == 0:
        return Verdict(False, math.nan, f"no cycle of amplitude >= {res.amplitude:.3g} rad/s")
    if k < s.min_cycles:
        return Verdict(False, math.nan, f"only {k} complete cycle(s), {s.min_cycles} needed")
    f = cycle_features(cycles)
    sticks = np.array([c.stick_time > 0.0 for c in cycles])
    last3 = slice(max(k - 3, 0), k)
    ref = np.median(f[last3], axis=0)
    ref_stick = bool(np.mean(sticks[last3]) > 0.5)
    timing = float(np.median([c.period_resolution for c in cycles[last3]]))
    base = np.array([res.velocity, res.velocity, timing])

    def trailing(tol: FloatArray) -> int:
        ok = np.all(np.abs(f - ref) <= tol, axis=1) & (sticks == ref_stick)
        bad = np.flatnonzero(~ok)
        return k - (int(bad[-1]) + 1 if bad.size else 0)

    tol = s.tolerance_factor * base
    n = trailing(tol)
    how = "resolution"
    if n < s.min_cycles and k >= 4:
        # Noise on the rig (or a modulation) may scatter the cycles beyond the sensing
        # resolution: widen the tolerance to three times the scatter of the last (up to 8)
        # cycles if they are regular and change without a monotonic trend.
        last = f[-min(k, 8):]
        scatter = np.std(last, axis=0, ddof=1)
        amplitude = max(ref[0] - ref[1], res.amplitude)
        regular = (scatter[:2] <= s.max_scatter * amplitude).all() and (
            scatter[2] <= s.max_scatter * ref[2])
        if regular and not _monotonic(last, s.tolerance_factor * base).any():
            tol = s.tolerance_factor * np.maximum(base, 1.5 * scatter)
            n = trailing(tol)
            how = "cycle-to-cycle scatter"
    if n < s.min_cycles:
        worst = int(np.argmax(np.max(np.abs(f[-2:] - ref) / tol, axis=0)))
        change = f[-1, worst] - f[-2, worst] if k >= 2 else math.nan
        return Verdict(False, math.nan,
                        f"cycles still change: the {_FEATURES[worst]} changed by {change:.3g} over "
                        f"the last cycle (tolerance {tol[worst]:.3g}); {n} agreeing cycle(s) at "
                        f"the end, {s.min_cycles} needed")
    why = _record_end(t, omega, cycles[-1].end, ref[2], ref[0] + tol[0], ref[1] - tol[1])
    if why:
        return Verdict(False, math.nan, why)
    steady = tuple(dataclasses.replace(c, settled=i >= k - n) for i, c in enumerate(cycles))
    return Verdict(True, cycles[k - n].start,
                    f"{n} cycles agree within the {how} (extremes +-{tol[0]:.2g} rad/s, period "
                    f"+-{tol[2]:.2g} s)", steady)


def stick_reset_hypothesis(cycles: Sequence[Cycle], t: FloatArray, omega: FloatArray,
                           omega_u: FloatArray, theta_l: FloatArray, theta_u: FloatArray,
                           rest: BoolArray, res: Resolution, dw_u: float,
                           s: ExperimentSettings) -> Verdict:
    """One stick-slip cycle that starts and ends in the same state (procedure, step 6).

    Both ends of the last complete cycle lie on rising flanks right after a stick phase; the
    state there is the string's twist ``alpha = theta_l - theta_u``, ``omega_u`` and ``omega_l``.
    If all three agree within ``tolerance_factor`` times their resolutions, the cycle repeats:
    the stick resets the lower disc, and the same state leads to the same slip. The reason is ""
    when the last cycle is no stick-slip cycle after a stick."""
    if not cycles:
        return Verdict(False, math.nan, "")
    last = cycles[-1]
    before = cycles[-2].t_max if len(cycles) > 1 else float(t[0])
    after_stick = bool(rest[(t > before) & (t < last.start)].any())
    if last.stick_time <= 0.0 or not after_stick:
        return Verdict(False, math.nan, "")

    def state(c: float, timing: float) -> tuple[FloatArray, FloatArray]:
        w_l, w_u = float(np.interp(c, t, omega)), float(np.interp(c, t, omega_u))
        twist = float(np.interp(c, t, theta_l) - np.interp(c, t, theta_u))
        resolution = [0.5 * (res.angle_step + res.angle_step_upper) + abs(w_l - w_u) * timing,
                      dw_u, res.velocity]
        return np.array([twist, w_u, w_l]), np.array(resolution)

    x0, r0 = state(last.start, last.start_resolution)
    x1, r1 = state(last.end, last.end_resolution)
    tol = s.tolerance_factor * 0.5 * (r0 + r1)
    change = np.abs(x1 - x0)
    names = ("string twist", "upper-disc speed", "lower-disc speed")
    units = ("rad", "rad/s", "rad/s")
    if (change > tol).any():
        i = int(np.argmax(change / tol))
        return Verdict(False, math.nan, f"the last cycle does not end in the state it starts "
                        f"from: its {names[i]} changed by {x1[i] - x0[i]:.3g} {units[i]} "
                        f"(tolerance {tol[i]:.2g})")
    band = s.tolerance_factor * res.velocity
    why = _record_end(t, omega, last.end, last.period, last.omega_max + band,
                      last.omega_min - band)
    if why:
        return Verdict(False, math.nan, why)
    steady = tuple(dataclasses.replace(c, settled=c is last) for c in cycles)
    return Verdict(True, last.start, f"one complete stick-slip cycle that ends in the state it "
                    f"starts from, after a stick phase (string twist within {tol[0]:.2g} rad, "
                    f"upper-disc speed within {tol[1]:.2g} rad/s, lower-disc speed within "
                    f"{tol[2]:.2g} rad/s): the stick resets the lower disc, so the cycle repeats",
                    steady)


def _band_start(t: FloatArray, omega: FloatArray, band: float, ref: float) -> tuple[float, float]:
    """Start of the final stretch within ``+-band`` of its median, and that median."""
    start = float(t[0])
    for _ in range(3):
        out = np.flatnonzero(np.abs(omega - ref) > band)
        if out.size == 0:
            start = float(t[0])
        elif out[-1] + 1 >= t.size:
            return float(t[-1]), ref
        else:
            start = float(t[out[-1] + 1])
        new = float(np.median(omega[t >= start]))
        if new == ref:
            break
        ref = new
    return start, ref


def constant_velocity_hypothesis(t: FloatArray, omega: FloatArray, rest: BoolArray,
                                 cycles: Sequence[Cycle], res: Resolution,
                                 s: ExperimentSettings) -> Verdict:
    """The constant-velocity hypothesis (procedure, step 6)."""
    # The typical period of the oscillation seen (median: robust to a sporadic, noise-driven
    # long "cycle" at the end of a transient).
    typical = float(np.median([c.period for c in cycles])) if cycles else 0.0
    need = max(s.min_steady_s, s.min_steady_periods * typical)
    t_end = float(t[-1])
    final = t >= t_end - min(need, 0.5 * (t_end - float(t[0])))
    band = 0.5 * res.amplitude
    start, ref = _band_start(t, omega, band, float(np.median(omega[final])))
    if t_end - start >= need:
        return Verdict(True, start, f"omega_l constant within +-{band:.2g} rad/s (resolution) "
                        f"for the last {t_end - start:.3g} s")
    what = (f"{s.min_steady_periods:g} periods of the {typical:.3g} s oscillation seen before"
            if s.min_steady_periods * typical > s.min_steady_s
            else f"min_steady_s = {s.min_steady_s:g} s")
    reason = (f"omega_l stays within +-{band:.2g} rad/s of its final value for only "
              f"{t_end - start:.3g} s at the end, {need:.3g} s needed ({what})")
    # Noise on the rig may exceed the resolution: a band of three times the noise of the final
    # part, if the fluctuations in it neither grow nor decay.
    level = float(np.median(omega[final]))
    wide = 1.5 * float(np.max(np.abs(omega[final] - level)))
    if wide <= band:
        return Verdict(False, math.nan, reason)
    if wide > s.max_scatter * abs(level) or rest[final].any():
        return Verdict(False, math.nan, reason + f"; the final fluctuations (+-{wide / 1.5:.2g} "
                        f"rad/s about {level:.3g} rad/s) are no small noise on a constant velocity")
    start, ref = _band_start(t, omega, wide, ref)
    part = omega[t >= start]
    if t_end - start < need or part.size < 4:
        return Verdict(False, math.nan, reason + f"; within its noise band +-{wide:.2g} rad/s "
                        f"only for {t_end - start:.3g} s")
    half = part.size // 2
    spreads = np.std(part[:half]), np.std(part[half:])
    inside = [c for c in cycles if c.start >= start]
    trend = len(inside) >= 3 and bool(_monotonic(
        cycle_features(inside)[:, :2], np.full(2, s.tolerance_factor * res.velocity)).any())
    if trend or not 0.5 <= spreads[0] / max(spreads[1], 1e-300) <= 2.0:
        return Verdict(False, math.nan, reason + f"; the fluctuations still "
                        f"{'decay' if spreads[0] > spreads[1] else 'grow'} (spread "
                        f"{spreads[0]:.2g} then {spreads[1]:.2g} rad/s)")
    return Verdict(True, start, f"omega_l constant within +-{wide:.2g} rad/s, 1.5 times its "
                    f"noise (above the resolution), for the last {t_end - start:.3g} s")


def revolution_locked(periodic: Verdict, t: FloatArray, theta: FloatArray,
                       s: ExperimentSettings) -> str:
    """Why an oscillation without stick is forced by the angle (its period is 1/k of a
    revolution of the lower disc, k <= 4, within the tolerance), or "" if it is not."""
    steady = [c for c in periodic.cycles if c.settled]
    if any(c.stick_time > 0.0 for c in steady):
        return ""
    span = steady[-1].end - steady[0].start
    speed = abs(float(np.interp(steady[-1].end, t, theta) - np.interp(steady[0].start, t, theta)))
    if speed == 0.0:
        return ""
    revolution = 2.0 * math.pi * span / speed
    period = span / len(steady)
    tol = s.tolerance_factor * float(np.mean([c.period_resolution for c in steady]))
    for k in range(1, 5):
        if abs(k * period - revolution) <= k * tol:
            amplitude = float(np.mean([c.omega_max - c.omega_min for c in steady]))
            return (f"its period {period:.3g} s is 1/{k} of a revolution ({revolution:.3g} s): a "
                    f"ripple of {amplitude:.2g} rad/s peak to peak forced by the angle (friction "
                    "or run-out that varies along the revolution), not a torsional vibration")
    return ""
