"""One steady-state run: the part after the last change of ``u``, its velocity and rest, the
hypotheses, the regime and the measured values (:func:`analyse_run`,
:class:`MeasuredSteadyState`; :mod:`stickslip.experiment`, steps 1-8)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.ndimage import median_filter

from ..logs import Run
from ..signals import angle_step, rest_mask, velocity, velocity_resolution, window_samples
from .cycles import Cycle, Resolution, find_cycles
from .decay import Decay, decay_hypothesis
from .hypotheses import (
    Verdict,
    constant_velocity_hypothesis,
    cycle_features,
    periodic_hypothesis,
    revolution_locked,
    stick_reset_hypothesis,
)
from .settings import ExperimentSettings

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True, slots=True, eq=False)
class MeasuredSteadyState:
    """The analysis of one ``steady_state`` run: the measured steady state (units in
    :data:`stickslip.results.EXPERIMENT_COLUMN_DOCS`; the simulated model's are another
    concept).

    ``t``, ``omega_l`` and ``rest_l`` hold the analysed part (after the last change of ``u``):
    log times [s], the estimated lower-disc velocity [rad/s] and the rest mask (the traces of
    ``experiment_timeseries.csv``).
    """

    run: str
    u_c: float
    start: str
    order: int
    regime: str
    settled: bool
    settle_reason: str
    omega_mean: float
    omega_max: float
    omega_min: float
    period: float
    period_std: float
    stick_fraction: float
    n_cycles: int
    step_time: float
    settled_from: float
    settled_duration: float
    period_resolution: float
    resolution: Resolution
    cycles: tuple[Cycle, ...] = ()
    extrapolated: bool = False
    decay: Decay | None = None
    t: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    omega_l: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    rest_l: BoolArray = field(default_factory=lambda: np.zeros(0, bool), repr=False)

    def row(self) -> dict[str, Any]:
        """The run's row of ``experiment.csv``
        (:data:`stickslip.results.EXPERIMENT_COLUMNS`)."""
        r, d = self.resolution, self.decay
        return {
            "run": self.run, "u_c": self.u_c, "start": self.start, "regime": self.regime,
            "omega_mean": self.omega_mean, "omega_max": self.omega_max,
            "omega_min": self.omega_min, "period": self.period, "period_std": self.period_std,
            "stick_fraction": self.stick_fraction, "n_cycles": self.n_cycles,
            "settled": self.settled, "settle_reason": self.settle_reason, "order": self.order,
            "step_time": self.step_time, "settled_from": self.settled_from,
            "transient": self.settled_from - self.step_time,
            "settled_duration": self.settled_duration, "angle_step": r.angle_step,
            "sample_interval": r.sample_interval, "velocity_window": r.velocity_window,
            "omega_resolution": r.velocity, "period_resolution": self.period_resolution,
            "extrapolated": self.extrapolated,
            "decay_rate": math.nan if d is None else d.rate,
            "decay_rate_se": math.nan if d is None else d.rate_se,
            "omega_mean_se": d.level_se if self.extrapolated and d is not None else math.nan,
        }


def last_change_index(u: npt.ArrayLike, tolerance: float = 0.02) -> int:
    """Index of the first sample after the last change of ``u`` (0 if ``u`` never changes).

    ``u`` is smoothed by an 11-sample running median and compared with its final value (the
    median over the last tenth); a change is a departure by more than
    ``max(tolerance, 6 sigma)``, ``sigma`` the robust noise of ``u`` about its running median.
    """
    u = np.asarray(u, dtype=float)
    if u.size < 2:
        return 0
    smooth = median_filter(u, size=min(11, u.size), mode="nearest")
    final = float(np.median(smooth[-max(u.size // 10, 1):]))
    sigma = 1.4826 * float(np.median(np.abs(u - smooth)))
    off = np.flatnonzero(np.abs(smooth - final) > max(tolerance, 6.0 * sigma))
    return int(off[-1] + 1) if off.size else 0


def _uniform(t: FloatArray, *signals: FloatArray) -> tuple[FloatArray, list[FloatArray], float]:
    """The signals on a uniform time grid (unchanged if the sampling is uniform within 0.1 %)."""
    dt = float(np.median(np.diff(t)))
    if np.max(np.abs(np.diff(t) - dt)) <= 1e-3 * dt:
        return t, list(signals), dt
    grid = t[0] + dt * np.arange(int(math.floor((t[-1] - t[0]) / dt + 1e-9)) + 1)
    return grid, [np.interp(grid, t, s) for s in signals], dt


def _unsettled(run: Run, u_c: float, reason: str, step_time: float, res: Resolution,
               cycles: Sequence[Cycle] = (), t: FloatArray | None = None,
               omega: FloatArray | None = None, rest: BoolArray | None = None
               ) -> MeasuredSteadyState:
    nan = math.nan
    return MeasuredSteadyState(
        run=run.run, u_c=u_c, start=run.start, order=run.order, regime="", settled=False,
        settle_reason=reason, omega_mean=nan, omega_max=nan, omega_min=nan, period=nan,
        period_std=nan, stick_fraction=nan, n_cycles=len(cycles), step_time=step_time,
        settled_from=nan, settled_duration=0.0, period_resolution=nan, resolution=res,
        cycles=tuple(cycles), t=np.zeros(0) if t is None else t,
        omega_l=np.zeros(0) if omega is None else omega,
        rest_l=np.zeros(0, bool) if rest is None else rest,
    )


def analyse_run(run: Run, settings: ExperimentSettings | None = None, *,
                angle_steps: tuple[tuple[float, bool], tuple[float, bool]] | None = None
                ) -> MeasuredSteadyState:
    """Find the end of the transient, classify and measure the steady state of one run.

    Parameters
    ----------
    run : stickslip.logs.Run
        A ``steady_state`` run (``t``, ``u``, ``theta_u``, ``theta_l``, ``u_c``, ``start``).
    settings : ExperimentSettings, optional
        The windows and factors of the analysis (defaults: :class:`ExperimentSettings`).
    angle_steps : ((q_l, quantised), (q_u, quantised)), optional
        The encoders' steps [rad], e.g. estimated over all runs of a condition
        (:func:`stickslip.signals.angle_step`); by default estimated from this run.

    Returns
    -------
    MeasuredSteadyState
        The regime and the measured values; ``settled = False`` with an empty regime and the
        reason when the record holds no steady state (procedure, steps 6-8).
    """
    s = settings or ExperimentSettings()
    if run.u_c is None:
        raise ValueError(f"run {run.run!r} is not a steady_state run (it has no u_c)")
    u_c = float(run.u_c)
    sign = -1.0 if u_c < 0.0 else 1.0
    if angle_steps is None:  # the whole run: more increments, the same encoder
        q_l, quantised = angle_step(run.theta_l)
        q_u, _ = angle_step(run.theta_u)
    else:
        (q_l, quantised), (q_u, _) = angle_steps
    t_all = np.asarray(run.t, dtype=float)
    step_time = float(t_all[last_change_index(run.u, s.u_step_tolerance)])
    if t_all.size < 5:
        res = Resolution(q_l, q_u, quantised, math.nan, math.nan, math.nan, math.nan, math.nan)
        return _unsettled(run, u_c, f"record too short: {t_all.size} samples", step_time, res)
    # Rest and velocity over the whole run (the step is no edge of the fits), then the part
    # after the last change of u, less half a window at the end (one-sided fits there).
    t, (theta_l, theta_u), dt = _uniform(t_all, sign * np.asarray(run.theta_l, float),
                                         sign * np.asarray(run.theta_u, float))
    m = window_samples(s.velocity_window_s, dt)
    m_rest = window_samples(s.rest_window_s, dt)
    dw = velocity_resolution(q_l, m, dt)
    res = Resolution(angle_step=q_l, angle_step_upper=q_u, quantised=quantised,
                     sample_interval=dt, velocity_window=m * dt, rest_window=m_rest * dt,
                     velocity=dw, amplitude=s.amplitude_factor * dw)
    rest_l = rest_mask(theta_l, m_rest, (1.5 if quantised else 2.0) * q_l)
    omega = velocity(theta_l, dt, m, rest_l)
    omega_u = velocity(theta_u, dt, m)
    part = slice(int(np.searchsorted(t, step_time - 1e-9 * dt)), max(t.size - m // 2, 0))
    t, theta_l, theta_u, rest_l, omega, omega_u = (
        x[part] for x in (t, theta_l, theta_u, rest_l, omega, omega_u))
    duration = float(t[-1] - t[0]) if t.size else 0.0
    if t.size < 2 * m or duration < s.min_steady_s:
        return _unsettled(run, u_c, f"record too short: {duration:.3g} s after the last change "
                          f"of u, at least min_steady_s = {s.min_steady_s:g} s needed",
                          step_time, res)
    cycles = find_cycles(t, omega, theta_l, rest_l, res.amplitude, dw)
    common = {"run": run.run, "u_c": u_c, "start": run.start, "order": run.order,
              "step_time": step_time, "resolution": res, "t": t, "omega_l": sign * omega,
              "rest_l": rest_l}

    dw_u = velocity_resolution(q_u, m, dt)
    periodic = periodic_hypothesis(cycles, t, omega, res, s)
    if not periodic.ok:
        reset = stick_reset_hypothesis(cycles, t, omega, omega_u, theta_l, theta_u, rest_l, res,
                                       dw_u, s)
        periodic = reset if reset.ok else Verdict(False, math.nan, periodic.reason + (
            f"; one stick-slip cycle: {reset.reason}" if reset.reason else ""))
    locked = revolution_locked(periodic, t, theta_l, s) if periodic.ok else ""
    decay: Decay | None = None
    if periodic.ok and not locked:
        steady = [c for c in periodic.cycles if c.settled]
        stick = all(c.stick_time > 0.0 for c in steady)
        if not stick:
            # Cycles without stick that agree within the resolution may still be the end of a
            # decaying oscillation whose change per cycle is below it: its envelope says.
            decay = decay_hypothesis(t, omega, rest_l, res, s)
            if decay.regime == "equilibrium" or decay.grows:
                periodic = Verdict(False, math.nan, f"{len(steady)} cycles without stick agree "
                                    f"within the resolution, but {decay.reason}")
    if periodic.ok and not locked:
        f = cycle_features(steady)
        span = steady[-1].end - steady[0].start
        travelled = float(np.interp(steady[-1].end, t, theta_l)
                          - np.interp(steady[0].start, t, theta_l))
        w_max, w_min = float(np.mean(f[:, 0])), float(np.mean(f[:, 1]))
        if sign < 0:
            w_max, w_min = -w_min, -w_max
        return MeasuredSteadyState(
            **common, regime="stick_slip" if stick else "cycle",
            settled=True, settle_reason=periodic.reason, omega_mean=sign * travelled / span,
            omega_max=w_max, omega_min=w_min, period=float(np.mean(f[:, 2])),
            period_std=float(np.std(f[:, 2], ddof=1)) if len(steady) > 1 else math.nan,
            stick_fraction=float(np.mean([c.stick_time / c.period for c in steady])),
            n_cycles=len(steady), settled_from=periodic.start,
            settled_duration=float(t[-1]) - periodic.start,
            period_resolution=float(np.mean([c.period_resolution for c in steady])),
            cycles=periodic.cycles, decay=decay,
        )

    if locked:  # a ripple forced by the angle: the velocity is constant but for it
        start = periodic.start
        constant = Verdict(True, start, f"{periodic.reason}, but {locked}")
    else:
        constant = constant_velocity_hypothesis(t, omega, rest_l, cycles, res, s)
    if not constant.ok:
        decay = decay or decay_hypothesis(t, omega, rest_l, res, s)
        if decay.regime:
            return _extrapolated(decay, sign, cycles, t, theta_l, s, common)
        reason = (f"not settled: periodic: {periodic.reason}; constant velocity: "
                  f"{constant.reason}; decay: {decay.reason}")
        return dataclasses.replace(
            _unsettled(run, u_c, reason, step_time, res, cycles, t, sign * omega, rest_l),
            decay=decay)
    part = t >= constant.start
    duration = float(t[-1]) - constant.start
    at_rest = bool(rest_l[part].all()) and float(np.ptp(theta_l[part])) <= 2.0 * q_l * (1 + 1e-6)
    winding = abs(float(theta_u[part][-1] - theta_u[part][0])) / duration
    if at_rest and winding > dw_u:
        reason = (f"not settled: the lower disc rests for the last {duration:.3g} s while the "
                  f"upper disc turns at {winding:.3g} rad/s (resolution {dw_u:.2g} rad/s): the "
                  "string winds up, so this is a stick phase longer than the record, not a "
                  "steady state")
        return _unsettled(run, u_c, reason, step_time, res, cycles, t, sign * omega, rest_l)
    travelled = float(theta_l[part][-1] - theta_l[part][0])
    reason = constant.reason + (" with both discs at rest" if at_rest else "")
    if decay is not None and decay.regime == "equilibrium":
        reason = f"{reason} ({periodic.reason})"
    return MeasuredSteadyState(
        **common, regime="stuck" if at_rest else "equilibrium", settled=True,
        settle_reason=reason,
        omega_mean=sign * travelled / duration, omega_max=math.nan, omega_min=math.nan,
        period=math.nan, period_std=math.nan, stick_fraction=1.0 if at_rest else 0.0,
        n_cycles=0, settled_from=constant.start,
        settled_duration=duration, period_resolution=math.nan,
        cycles=tuple(cycles), decay=decay,
    )


def _extrapolated(decay: Decay, sign: float, cycles: Sequence[Cycle], t: FloatArray,
                  theta: FloatArray, s: ExperimentSettings, common: dict[str, Any]
                  ) -> MeasuredSteadyState:
    """The steady state a decay fit converges to (``decay.regime`` is set): an equilibrium at
    its level, or a limit cycle between ``level -+ limit``; ``extrapolated = True``."""
    nan = math.nan
    inside = tuple(dataclasses.replace(c, settled=c.start >= decay.start) for c in cycles)
    fitted = [c for c in inside if c.settled]
    regime, reason = decay.regime, decay.reason
    if regime == "cycle" and fitted:
        locked = revolution_locked(Verdict(True, decay.start, "", inside), t, theta, s)
        if locked:
            regime, reason = "equilibrium", f"{reason}, but {locked}"
    values: dict[str, Any] = {"omega_mean": sign * decay.level, "omega_max": nan,
                              "omega_min": nan, "period": nan, "period_std": nan,
                              "stick_fraction": 0.0, "n_cycles": 0, "period_resolution": nan}
    if regime == "cycle":
        w_max, w_min = decay.level + decay.limit, decay.level - decay.limit
        if sign < 0:
            w_max, w_min = -w_min, -w_max
        periods = [c.period for c in fitted]
        values.update(omega_max=w_max, omega_min=w_min, period=2.0 * decay.half_period,
                      period_std=float(np.std(periods, ddof=1)) if len(periods) > 1 else nan,
                      n_cycles=len(fitted), period_resolution=float(
                          np.mean([c.period_resolution for c in fitted])) if fitted else nan)
        if fitted:
            span = fitted[-1].end - fitted[0].start
            values["omega_mean"] = sign * float(np.interp(fitted[-1].end, t, theta)
                                                - np.interp(fitted[0].start, t, theta)) / span
    return MeasuredSteadyState(
        **common, regime=regime, settled=True, settle_reason=reason, **values,
        settled_from=decay.start, settled_duration=float(t[-1]) - decay.start,
        cycles=inside if regime == "cycle" else tuple(cycles), extrapolated=True, decay=decay,
    )
