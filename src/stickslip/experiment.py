"""The experimental bifurcation diagram: the paper's Section 5.1 procedure on steady-state logs.

Mihajlovic et al. (2006), Section 5.1: a constant voltage ``u_c`` is applied until the transients
have died out; when the lower disc then turns at constant speed (an equilibrium of eq. 1) the
mean of ``omega_l`` is plotted as ``x``; when it vibrates (a limit cycle) the mean of its local
maxima and the mean of its local minima are plotted as ``o`` and the period is measured
(Fig. 12a, b); runs from rest and after a spin-up show where both co-exist (Fig. 13c, d). This
module does the same for every ``steady_state`` run (:func:`analyse_run`) and condition
(:func:`analyse_condition`, :func:`summarise`), from the quantised angles of the logs
(:mod:`stickslip.logs`); it draws Figs. 12a, 12b and 13 (:func:`plot_diagram`,
:func:`plot_periods`, :func:`plot_timeseries`) and the report section (:func:`report_section`).

Every threshold is a multiple of a *sensing resolution* measured on the run itself (encoder
step, sample interval, the velocity estimator's quantisation error) or a dimensionless ratio,
never a number fitted to a data set; they are the fields of :class:`ExperimentSettings`.

**1. The part after the last change of u.** An 11-sample running median of the logged ``u`` is
compared with its final value; the last sample at which it differs by more than
``max(u_step_tolerance, 6 sigma_u)`` (``sigma_u``: robust noise of ``u`` about its running
median) ends the change. Only what follows is analysed (velocities are estimated over the whole
run, so the step is no edge of the fits; the last half window is dropped, where only one-sided
fits exist). A commanded or a measured, noisy ``u`` both work.

**2. Resolution** (:class:`Resolution`). The encoder step ``q`` is the smallest angle increment,
refined so that 99 % of all increments are whole multiples of it (an encoder that never moves by
a single count per sample, or data written with few digits, are handled); per condition it is
estimated once from all runs (:func:`analyse_condition`). An angle that is not quantised
(continuous and noisy) gets the step of the quantiser with the same noise, ``sqrt(12) sigma``
(``sigma`` from the second differences). Velocities are the derivative of a cubic
Savitzky-Golay fit over ``velocity_window_s`` (a physical time, so results do not depend on the
sample rate; ``W`` = an odd number >= 5 of samples). The **velocity resolution**
``dw = (q/2) sum|c_i|`` (``c_i`` the fit's derivative weights; about ``3.9 q / W``) is the largest
error that a quantisation error of at most ``q/2`` per sample can cause in the estimate; beats
between the count rate and the sample rate do reach a good part of it. The **time resolution** of
a cycle boundary (a crossing of a flank of slope ``s``) is ``dw / |s|``; a period's is the sum of
its two boundaries'.

**3. Rest (stick).** The lower disc is at rest where its reading stays within one count (range
``<= 1.5 q``, so a one-count dither is still rest; a continuous signal: ``2 q``) over at least
``rest_window_s``: the union of such windows, so a stick phase covers the whole plateau of the
reading. Shorter stick phases are not resolved.

**4. Velocity.** The cubic fit runs inside each stretch of motion only; at rest the velocity is
exactly 0. Fitting across the kink where the disc sticks would overshoot below 0 (by about
0.1 rad/s on the shipped data); splitting there keeps the minima of stick-slip cycles at 0. At a
sinusoidal peak of angular frequency ``Omega`` the fit's bias is 5e-5 relative for ``W = 0.4 s``
at the set-up's torsional frequency (period ``2 pi sqrt(J_A/k_theta) = 4.6 s``). Non-uniform
sampling is first interpolated onto a uniform grid.

**5. Cycles** (:func:`find_cycles`). An oscillation counts when its peak-to-peak amplitude
reaches ``A = amplitude_factor * dw`` (by construction above any quantisation artefact): peaks of
``omega_l`` of prominence ``>= A`` are found and each rising flank is timed where it crosses
half-way between its trough and its peak (linear interpolation, sub-sample). Consecutive
crossings bound a cycle (:class:`Cycle`): period, maximum and minimum (parabolic vertex of the
extreme sample; 0 when the minimum is at rest), time at rest and mean speed. A rising flank at
the very end of the record still closes the last cycle.

**6. End of the transient, from the signal.** Two steady states are possible; each is tested
backwards from the end of the record. When the record ends before either is reached, the limit
of a decaying oscillation is extrapolated from its envelope (the third item).

- *Periodic.* The trailing cycles agree with the median of the last three: maxima and minima
  within ``tolerance_factor * dw``, periods within ``tolerance_factor`` times their time
  resolution, and all stick or none (two estimates each within one resolution differ by at most
  two: ``tolerance_factor = 2``). When the cycles scatter more than the resolution (noise on the
  rig, friction that varies along the revolution), the tolerance widens to 1.5
  ``tolerance_factor`` times the standard deviation of the last (up to 8) cycles, provided they
  change without a monotonic trend (|Kendall tau| < 0.8 or a change within the resolution: a
  growing or decaying oscillation is a transient, not scatter) and scatter by less than
  ``max_scatter`` of their amplitude and period (a noise-driven, irregular oscillation is not a
  limit cycle). The record must not end with more than 1.5 periods without a new cycle (the
  oscillation stopped) nor with a partial cycle outside the tolerances. The transient ends at the
  start of the first of these cycles; at least ``min_cycles`` are needed. A short record may
  hold a single stick-slip cycle after a stick phase (a long period; a spin-up whose first cycle
  differs): it is the limit cycle when it ends in the state it starts from (:func:`_stick_reset`),
  i.e. at its two rising half-way crossings, both right after a stick, the string's twist
  ``theta_l - theta_u`` agrees within ``tolerance_factor`` times its resolution (half the two
  encoder steps plus the relative speed times the crossing's time resolution), ``omega_u``
  within ``tolerance_factor`` times the upper disc's velocity resolution and ``omega_l`` within
  ``tolerance_factor * dw``: the stick resets the lower disc, and the same state leads to the
  same slip (the break-away map of Fig. 9's stick-slip branch has a fixed point there).
- *Constant velocity.* ``omega_l`` stays within ``+-A/2`` of its final value (an oscillation below
  the detection threshold of cycles). When noise exceeds that band, the band becomes 1.5 times the
  largest excursion of the final part, provided this is a small fraction (``max_scatter``) of the
  speed, holds no rest, and the fluctuations neither grow nor decay (the spreads of the two halves
  of the steady part within a factor 2, no monotonic trend in its cycles). The transient ends
  where ``omega_l`` last left the band; the steady part must last at least
  ``max(min_steady_s, min_steady_periods * P)``, ``P`` the median period of the oscillation seen
  before, so that a long stick phase or a slow cycle is not taken for a steady state.
- A periodic oscillation without stick whose period is 1/k of a revolution of the lower disc
  (k <= 4, within the tolerance) is forced by the angle (friction or run-out that varies along
  the revolution), not a torsional vibration: it is reported as an equilibrium, with the ripple
  in ``settle_reason``.

- *A decaying oscillation* (:class:`Decay`). Above the Hopf point C the isolated equilibrium is
  stable and a perturbation decays as a damped oscillation at the torsional frequency, with rate
  ``-Re lambda`` of the linearisation (slow near C): a short record may end long before the
  velocity stays within the resolution. The alternating maxima and minima of ``omega_l`` after
  the last stick phase (prominence ``>= A``, parabolic vertices) are fitted by ``e_k = level +
  s_k (limit + a exp(-rate t_k))`` (``s_k = +1`` for maxima, ``-1`` for minima), with ``limit =
  0`` for a decay to an equilibrium, ``limit > 0`` for an amplitude that converges to a limit
  cycle. Each model is fitted to the last ``min_decay_extrema`` extrema and extended backwards
  while the next earlier extremum lies within the fit's prediction interval (``crit`` times the
  residual standard deviation), so that the early, large swings that visit the negative-damping
  range (or stick) are left out. Standard errors come from the fit's Jacobian, with the error of
  one extremum the larger of the residual standard deviation and the quantisation's
  ``dw/sqrt(3)``; ``crit`` is the Student-t quantile of the two-sided level ``decay_level``
  (0.27 %: 3 standard errors for many extrema) for the fit's degrees of freedom. Whether the
  amplitude decays is decided on these; the reported uncertainties of an equilibrium's rate and
  level also hold the envelope model's (the difference to the fit with a free limit on the same
  extrema, in quadrature), which is large where the decay is not yet exponential (large swings
  near a fold, short records). The limit is a *cycle* when the limit amplitude and the rate are
  both significantly > 0, the cycle model explains at least as many extrema, its peak-to-peak
  amplitude reaches ``A``, the extrema scatter about the fit by less than ``max_scatter`` of it
  (else: a noise-driven oscillation) and the record ends on it; otherwise, an *equilibrium* at
  ``level`` when the rate is significantly > 0 and the record's end stays inside the fitted
  envelope (within ``tolerance_factor * dw``). A rate within ``crit`` standard errors of 0, a
  growing amplitude, fewer than ``min_decay_extrema`` extrema: not settled. Such a run is
  ``extrapolated``; ``settle_reason`` says what was extrapolated from what (rate ± standard
  error, the fitted amplitude at the first and last extremum used, how many extrema over how
  long, the limit ± its standard error). The same fit keeps a decaying transient from being
  called a ``cycle``: cycles without stick that agree within the resolution are rejected when
  their envelope (over all extrema since the last stick) decays to an equilibrium or grows.

If none holds, the run is *not settled*: ``settled = false``, an empty ``regime``, no measured
values, and ``settle_reason`` says why (too short, the cycles still change, the decay is not
measurable, the string still winds while the lower disc rests, ...). Nothing is forced into a
regime.

**7. Regimes.** ``stuck``: constant velocity with the lower disc at rest over the whole steady
part (within two counts) and the upper disc turning slower than its velocity resolution: the
equilibrium set, branch e1 of Fig. 9. If the upper disc still turns, the string winds up and the
lower disc must break away: that is a stick phase longer than the record, reported as not
settled. ``equilibrium``: constant velocity otherwise (branches e2, e4). ``stick_slip``: periodic,
the lower disc at rest in every cycle (branch p2). ``cycle``: periodic without rest (a limit
cycle without stick).

**8. Measured values** over the steady part (:data:`COLUMN_DOCS`): ``omega_mean`` = angle
travelled / time, for every regime (the paper's ``x`` for equilibria; an extrapolated
equilibrium: the fitted ``level``, with ``omega_mean_se``, not the mean over a decaying record;
an extrapolated cycle: ``level -+ limit`` as its extremes, twice the mean interval between
extrema as its period; the steady part is then the fitted part); ``omega_max``,
``omega_min`` = means over the steady cycles of their maxima and minima (the paper's ``o``; empty
for equilibria); ``period`` and ``period_std`` = mean and standard deviation of the cycle periods;
``stick_fraction`` = mean over cycles of (time at rest / period), 1 when stuck, 0 for an
equilibrium. The rest plateau includes the creep at its edges (the disc needs a while to move
the first counts after breaking away: friction is continuous there, so the acceleration starts
from 0), so ``stick_fraction`` lies between the fraction of time at exactly zero speed and the
fraction of time within 2.5 counts of the stick position: 0.2-0.4 s per cycle more than the
former for 2000-500 counts/rev on the nominal set-up. For negative ``u_c`` the analysis runs on
the mirrored angles and reports signed velocities.

**9. Per condition** (:func:`summarise`): the voltage above which no vibration is seen (the
paper's 3.8 V for the nominal case), as a bracket (lower, upper]: the highest ``u_c`` at which a
settled run vibrates and the lowest grid voltage above it from which on every run settled at
constant velocity; and the co-existence interval, the ``u_c`` at which settled runs reach
different regimes (in practice: the two starts), with brackets for its edges between the
neighbouring grid voltages at which all runs settled and agree. The resolution of each is the
width of its widest bracket, i.e. the local spacing of the ``u_c`` grid; with no co-existence
observed, the largest grid spacing bounds the width of an interval that could have been missed.
Extrapolated runs count as settled; each result says how many of the settled runs at the
voltages it rests on (``runs``) are extrapolated (``extrapolated_runs``).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd
from matplotlib.figure import Figure
from scipy.ndimage import maximum_filter1d, median_filter, minimum_filter1d
from scipy.optimize import least_squares
from scipy.signal import find_peaks, savgol_coeffs, savgol_filter
from scipy.stats import kendalltau
from scipy.stats import t as student_t

from .logs import Condition, Run
from .report.html import Section, details, figure_html, html_table, paragraph, slug
from .report.style import COLORS, label, new_figure, save_figure, style

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

__all__ = [
    "COLUMNS",
    "COLUMN_DOCS",
    "REGIMES",
    "VIBRATING",
    "ConditionExperiment",
    "Cycle",
    "ExperimentSettings",
    "Resolution",
    "SteadyState",
    "analyse_condition",
    "analyse_run",
    "choose_timeseries",
    "encoder_step",
    "estimate_velocity",
    "experiment_table",
    "find_cycles",
    "last_change_index",
    "plot_diagram",
    "plot_periods",
    "plot_timeseries",
    "read_table",
    "report_section",
    "rest_mask",
    "summarise",
    "velocity_resolution",
    "write_outputs",
]

#: The steady-state regimes (an empty string: not settled).
REGIMES: tuple[str, ...] = ("stuck", "equilibrium", "stick_slip", "cycle")
#: The regimes with torsional vibration (limit cycles).
VIBRATING: tuple[str, ...] = ("stick_slip", "cycle")
#: The starts of a steady-state run (docs/data-format.md).
STARTS: tuple[str, ...] = ("rest", "spun_up")

#: Columns of ``experiment.csv``: name -> (unit, meaning); the first twelve are the issue's.
COLUMN_DOCS: dict[str, tuple[str, str]] = {
    "run": ("", "run id (runs.csv)"),
    "u_c": ("V", "constant input voltage after the last change of u"),
    "start": ("", "rest, or spun_up (a spin-up at a high voltage before the step to u_c)"),
    "regime": ("", "stuck, equilibrium, stick_slip or cycle; empty when not settled"),
    "omega_mean": ("rad/s", "mean lower-disc velocity over the steady part (angle / time)"),
    "omega_max": ("rad/s", "mean of the local maxima of omega_l over the steady cycles"),
    "omega_min": ("rad/s", "mean of the local minima of omega_l over the steady cycles"),
    "period": ("s", "mean period of the steady cycles"),
    "period_std": ("s", "standard deviation of the periods of the steady cycles"),
    "stick_fraction": ("-", "mean fraction of a period with the lower disc at rest"),
    "n_cycles": ("-", "complete cycles in the steady part (all cycles seen when not settled)"),
    "settled": ("", "whether the run reached a steady state within the record"),
    "settle_reason": ("", "how the steady state was recognised, or why none was"),
    "order": ("-", "position of the run in the recorded order (row of runs.csv)"),
    "step_time": ("s", "log time of the last change of u (start of the analysed part)"),
    "settled_from": ("s", "log time at which the transient is over"),
    "transient": ("s", "settled_from - step_time"),
    "settled_duration": ("s", "length of the steady part"),
    "angle_step": ("rad", "encoder step q of the lower disc (2 pi / counts per revolution)"),
    "sample_interval": ("s", "median sample interval dt"),
    "velocity_window": ("s", "window W of the velocity estimate"),
    "omega_resolution": ("rad/s", "velocity resolution dw: largest quantisation error of omega"),
    "period_resolution": ("s", "time resolution of one period (mean over the steady cycles)"),
    "extrapolated": ("", "whether regime and values are the limit of a decaying (or converging) "
                     "oscillation fitted to the extrema, not yet reached within the record "
                     "(settle_reason says from what)"),
    "decay_rate": ("1/s", "rate at which the amplitude of the oscillation after the last stick "
                   "decays towards its limit (near an equilibrium: -Re lambda of eq. 1 "
                   "linearised; negative: growing); empty when no decay fit was made"),
    "decay_rate_se": ("1/s", "standard error of decay_rate"),
    "omega_mean_se": ("rad/s", "standard error of an extrapolated omega_mean (the level the "
                      "decay fit converges to); empty when omega_mean is measured"),
}
COLUMNS: tuple[str, ...] = tuple(COLUMN_DOCS)

START_COLORS: dict[str, str] = {"rest": COLORS["model"], "spun_up": COLORS["accent"]}
START_LABELS: dict[str, str] = {"rest": "from rest", "spun_up": "spun up"}
_U_DIGITS = 6  # u_c values are grouped after rounding to 1 uV


# ---------------------------------------------------------------------------------------------
# Settings and results
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class ExperimentSettings:
    """Windows and multiples of the sensing resolution used by the analysis.

    See the module docstring for how each is used.

    Attributes
    ----------
    velocity_window_s : float
        Window of the velocity estimate [s]; sets the velocity resolution ``dw ~ 3.9 q / W``.
        Default 0.4 s: below 1/10 of the set-up's 4.6 s torsional period, where the cubic fit's
        bias at a peak is 5e-5 relative, and long enough for ``dw`` = 0.03 rad/s with a
        2000 counts/rev encoder.
    rest_window_s : float
        Shortest stick phase resolved [s]; at rest = within one count over this window.
        Default 0.2 s.
    u_step_tolerance : float
        Smallest change of ``u`` that counts as a change [V] (widened to 6 times the noise of a
        measured ``u``). Default 0.02 V, the loader's ``u_c_tolerance``.
    amplitude_factor : float
        Peak-to-peak amplitude of a cycle, in units of ``dw`` [-]; half of it is the band of a
        constant velocity. Default 2: above any quantisation artefact (at most ``+-dw``).
    tolerance_factor : float
        Cycles agree when their maxima and minima differ by at most this many ``dw`` and their
        periods by this many time resolutions [-]. Default 2 (two estimates, each within one
        resolution of the truth).
    max_scatter : float
        Largest scatter of a steady state on a noisy rig [-]: of a limit cycle's maxima, minima
        and periods relative to its amplitude and period, of a constant velocity relative to the
        speed. Default 0.1.
    min_cycles : int
        Fewest agreeing complete cycles of a periodic steady state. Default 2: a stick phase
        resets the lower disc, so stick-slip cycles agree from the first complete one on (one
        stick-slip cycle that ends in the state it starts from also counts; module docstring).
    min_steady_periods : float
        A constant velocity must hold for this many periods of the oscillation seen before [-].
        Default 2.
    min_steady_s : float
        ... and at least this long [s]. Default 5 s, about one torsional period of the set-up.
    decay_level : float
        Two-sided significance level of the decay fit's tests [-]: a decay rate, a limit
        amplitude or a change of the decay counts when it differs from 0 by more than the
        Student-t quantile of this level (for the fit's degrees of freedom) times its standard
        error. Default 0.0027, i.e. 3 standard errors for many extrema.
    min_decay_extrema : int
        Fewest extrema (maxima and minima) of a decay fit. Default 6 (three periods): the fit
        with a limit amplitude has 4 parameters, so 2 degrees of freedom remain.
    """

    velocity_window_s: float = 0.4
    rest_window_s: float = 0.2
    u_step_tolerance: float = 0.02
    amplitude_factor: float = 2.0
    tolerance_factor: float = 2.0
    max_scatter: float = 0.1
    min_cycles: int = 2
    min_steady_periods: float = 2.0
    min_steady_s: float = 5.0
    decay_level: float = 0.0027
    min_decay_extrema: int = 6

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name in ("min_cycles", "min_decay_extrema"):
                least = 1 if f.name == "min_cycles" else 5
                if isinstance(value, bool) or not isinstance(value, int) or value < least:
                    raise ValueError(f"experiment setting {f.name!r} must be an integer >= "
                                     f"{least}, got {value!r}")
            elif f.name == "decay_level":
                if isinstance(value, bool) or not isinstance(value, int | float) or not (
                        0.0 < value < 1.0):
                    raise ValueError(
                        f"experiment setting 'decay_level' must be in (0, 1), got {value!r}")
            elif isinstance(value, bool) or not isinstance(value, int | float) or not (
                    math.isfinite(value) and value > 0):
                raise ValueError(
                    f"experiment setting {f.name!r} must be a number > 0, got {value!r}")

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any] | None) -> ExperimentSettings:
        """From the config's ``experiment`` block; its figure options are not settings."""
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in dict(mapping or {}).items() if k in names})

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True, slots=True)
class Resolution:
    """The sensing resolution of one run, measured from the run.

    Attributes
    ----------
    angle_step, angle_step_upper : float
        Encoder step ``q`` of the lower and the upper disc [rad] (of the equivalent quantiser
        when the angle is not quantised).
    quantised : bool
        Whether the lower-disc angle is recognisably encoder counts.
    sample_interval : float
        Median sample interval ``dt`` [s].
    velocity_window, rest_window : float
        The windows actually used [s] (odd numbers of samples).
    velocity : float
        Velocity resolution ``dw`` [rad/s] (largest quantisation error of the velocity estimate).
    amplitude : float
        Smallest peak-to-peak amplitude of a cycle [rad/s].
    """

    angle_step: float
    angle_step_upper: float
    quantised: bool
    sample_interval: float
    velocity_window: float
    rest_window: float
    velocity: float
    amplitude: float


@dataclass(frozen=True, slots=True)
class Cycle:
    """One cycle of ``omega_l`` between two rising half-way crossings (log times [s]).

    ``omega_*`` [rad/s] (of the mirrored signal when ``u_c < 0``); ``t_max``, ``t_min`` [s] the
    times of the extremes; ``stick_time`` [s] the time at rest in the cycle; ``start_resolution``,
    ``end_resolution`` [s] the time resolutions of the two crossings; ``settled`` whether the
    cycle belongs to the steady part.
    """

    start: float
    end: float
    omega_max: float
    omega_min: float
    t_max: float
    t_min: float
    stick_time: float
    omega_mean: float
    start_resolution: float
    end_resolution: float
    settled: bool = False

    @property
    def period(self) -> float:
        return self.end - self.start

    @property
    def period_resolution(self) -> float:
        return self.start_resolution + self.end_resolution


@dataclass(frozen=True, slots=True, eq=False)
class SteadyState:
    """The analysis of one ``steady_state`` run (units in :data:`COLUMN_DOCS`).

    ``t``, ``omega_l`` and ``rest_l`` hold the analysed part (after the last change of ``u``):
    log times [s], the estimated lower-disc velocity [rad/s] and the rest mask, for figures.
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
        """The run's row of ``experiment.csv`` (:data:`COLUMNS`)."""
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


@dataclass(frozen=True, slots=True, eq=False)
class ConditionExperiment:
    """The experiment of one condition: its runs' analyses, their table and the summary."""

    condition: str
    states: tuple[SteadyState, ...]
    table: pd.DataFrame
    summary: dict[str, Any]


# ---------------------------------------------------------------------------------------------
# Signal processing
# ---------------------------------------------------------------------------------------------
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


def encoder_step(theta: npt.ArrayLike | Sequence[npt.ArrayLike]) -> tuple[float, bool]:
    """The angle step of an encoder reading [rad] and whether the signal is quantised.

    The smallest non-zero increment ``q0`` (or, if the reading never moves by one count per
    sample, the largest of its fractions ``q0/k``, ``k <= 8``, that fits) is refined over the
    increments of at most ``3k`` candidate steps; the signal is quantised if 99 % of all
    increments are whole multiples of the step within 0.1 step. Otherwise the step of the
    quantiser with the same noise, ``sqrt(12) sigma``, is returned with ``False``; ``sigma`` is the
    robust standard deviation of the second differences divided by ``sqrt(6)``. A sequence of
    arrays (the runs of one condition, read by the same encoder) pools their increments.
    """
    pieces = [np.asarray(theta, dtype=float)] if np.ndim(theta[0]) == 0 else [
        np.asarray(x, dtype=float) for x in theta]
    theta = pieces[0] if len(pieces) == 1 else np.concatenate(pieces)
    scale = max(float(np.max(np.abs(theta))) if theta.size else 0.0, 1.0)
    d = np.abs(np.concatenate([np.diff(x) for x in pieces]))
    nz = d[d > 1e-9 * scale]
    if 0 < nz.size < 10:  # too few moves to check: the smallest one bounds the step
        return float(nz.min()), True
    if nz.size >= 10:
        q0 = float(nz.min())
        for k in range(1, 9):
            counts = np.rint(nz / (q0 / k))
            small = counts <= 3 * k
            q = float(nz[small].sum() / counts[small].sum())
            ratio = nz / q
            if np.mean(np.abs(ratio - np.rint(ratio)) <= 0.1) >= 0.99:
                return q, True
    if theta.size < 3:
        return 1e-12 * scale, False
    d2 = np.concatenate([x[2:] - 2.0 * x[1:-1] + x[:-2] for x in pieces if x.size >= 3])
    sigma = 1.4826 * float(np.median(np.abs(d2 - np.median(d2)))) / math.sqrt(6.0)
    return max(math.sqrt(12.0) * sigma, 1e-12 * scale), False


def _window_samples(window_s: float, dt: float) -> int:
    """An odd number >= 5 of samples spanning about ``window_s``."""
    m = max(5, int(round(window_s / dt)))
    return m if m % 2 else m + 1


def velocity_resolution(angle_step: float, window: int, dt: float) -> float:
    """Largest error [rad/s] that angle errors of at most ``angle_step / 2`` per sample cause in
    the cubic Savitzky-Golay derivative over ``window`` samples: ``(q/2) sum |c_i|``."""
    weights = savgol_coeffs(window, 3, deriv=1, delta=dt)
    return 0.5 * angle_step * float(np.abs(weights).sum())


def rest_mask(theta: npt.ArrayLike, window: int, span: float) -> BoolArray:
    """Samples at rest: covered by a ``window``-sample window whose angle range is <= ``span``."""
    theta = np.asarray(theta, dtype=float)
    if theta.size == 0:
        return np.zeros(0, bool)
    window = max(1, min(int(window), theta.size))
    rng = (maximum_filter1d(theta, window, mode="nearest")
           - minimum_filter1d(theta, window, mode="nearest"))
    still = (rng <= span).astype(np.int8)
    return maximum_filter1d(still, window, mode="nearest").astype(bool)


def _runs(mask: BoolArray) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """Start and end (exclusive) indices of the runs of True in ``mask``."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return np.flatnonzero(d == 1), np.flatnonzero(d == -1)


def estimate_velocity(theta: npt.ArrayLike, dt: float, window: int,
                      rest: BoolArray | None = None) -> FloatArray:
    """Angular velocity [rad/s] from an angle sampled every ``dt`` [s].

    Derivative of a cubic Savitzky-Golay fit over ``window`` samples, fitted within each
    stretch where ``rest`` is False (a shorter fit, or a central difference, on shorter
    stretches), and exactly 0 where ``rest`` is True.
    """
    theta = np.asarray(theta, dtype=float)
    rest = np.zeros(theta.size, bool) if rest is None else np.asarray(rest, bool)
    omega = np.zeros(theta.size)
    for a, b in zip(*_runs(~rest), strict=True):
        n = b - a
        seg = theta[a:b]
        if n >= 5:
            m = min(window, n if n % 2 else n - 1)
            omega[a:b] = savgol_filter(seg, m, min(3, m - 2), deriv=1, delta=dt, mode="interp")
        elif n >= 2:
            omega[a:b] = np.gradient(seg, dt)
        else:
            lo, hi = max(a - 1, 0), min(b, theta.size - 1)
            omega[a:b] = (theta[hi] - theta[lo]) / (max(hi - lo, 1) * dt)
    return omega


def _vertex(t: FloatArray, y: FloatArray, i: int) -> tuple[float, float]:
    """Time and value of the extremum of the parabola through samples ``i-1, i, i+1``."""
    if i <= 0 or i >= y.size - 1:
        return float(t[i]), float(y[i])
    y0, y1, y2 = y[i - 1], y[i], y[i + 1]
    den = y0 - 2.0 * y1 + y2
    if den == 0.0:
        return float(t[i]), float(y1)
    s = float(np.clip(0.5 * (y0 - y2) / den, -1.0, 1.0))
    return float(t[i] + s * 0.5 * (t[i + 1] - t[i - 1])), float(y1 - 0.25 * (y0 - y2) * s)


def _crossing(t: FloatArray, omega: FloatArray, j: int, level: float, dw: float
              ) -> tuple[float, float]:
    """Time at which ``omega`` rises through ``level`` between samples ``j`` and ``j + 1``, and
    its time resolution ``dw / slope``."""
    rise = omega[j + 1] - omega[j]
    frac = (level - omega[j]) / rise
    slope = rise / (t[j + 1] - t[j])
    return float(t[j] + frac * (t[j + 1] - t[j])), float(dw / slope)


def find_cycles(t: FloatArray, omega: FloatArray, theta: FloatArray, rest: BoolArray,
                amplitude: float, dw: float) -> list[Cycle]:
    """The complete cycles of ``omega`` [rad/s] sampled at ``t`` [s] (module docstring, step 5).

    ``amplitude`` [rad/s] is the smallest prominence of a peak, ``dw`` [rad/s] the velocity
    resolution (for the time resolution of the crossings).
    """
    peaks, _ = find_peaks(omega, prominence=amplitude)
    crossings: list[tuple[float, float, int]] = []  # time, its resolution, index after it
    previous = 0
    for p in peaks:
        trough = previous + int(np.argmin(omega[previous:p + 1]))
        level = 0.5 * (omega[trough] + omega[p])
        seg = omega[trough:p + 1]
        up = np.flatnonzero((seg[:-1] < level) & (seg[1:] >= level))
        if up.size:
            j = trough + int(up[-1])
            crossings.append((*_crossing(t, omega, j, level, dw), int(p)))
        previous = int(p)
    if peaks.size and crossings and crossings[-1][2] == peaks[-1]:
        # The record may end on the rising flank after the last trough, before the next peak
        # can be confirmed: that flank's half-way crossing still closes the last cycle.
        p = int(peaks[-1])
        trough = p + int(np.argmin(omega[p:]))
        level = 0.5 * (omega[trough] + omega[p])
        seg = omega[trough:]
        up = np.flatnonzero((seg[:-1] < level) & (seg[1:] >= level))
        if up.size:
            j = trough + int(up[0])
            crossings.append((*_crossing(t, omega, j, level, dw), j + 1))
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    cycles = []
    for (c0, r0, p0), (c1, r1, p1) in zip(crossings[:-1], crossings[1:], strict=True):
        i0, i1 = np.searchsorted(t, [c0, c1])
        trough = p0 + int(np.argmin(omega[p0:p1 + 1]))
        t_max, w_max = _vertex(t, omega, p0)
        if rest[trough]:
            t_min, w_min = float(t[trough]), 0.0
        else:
            t_min, w_min = _vertex(t, omega, trough)
        travelled = float(np.interp(c1, t, theta) - np.interp(c0, t, theta))
        cycles.append(Cycle(start=c0, end=c1, omega_max=w_max, omega_min=w_min, t_max=t_max,
                            t_min=t_min, stick_time=float(rest[i0:i1].sum() * dt),
                            omega_mean=travelled / (c1 - c0), start_resolution=r0,
                            end_resolution=r1))
    return cycles


def _uniform(t: FloatArray, *signals: FloatArray) -> tuple[FloatArray, list[FloatArray], float]:
    """The signals on a uniform time grid (unchanged if the sampling is uniform within 0.1 %)."""
    dt = float(np.median(np.diff(t)))
    if np.max(np.abs(np.diff(t) - dt)) <= 1e-3 * dt:
        return t, list(signals), dt
    grid = t[0] + dt * np.arange(int(math.floor((t[-1] - t[0]) / dt + 1e-9)) + 1)
    return grid, [np.interp(grid, t, s) for s in signals], dt


# ---------------------------------------------------------------------------------------------
# The two steady-state hypotheses
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class _Verdict:
    ok: bool
    start: float  # log time at which the steady part starts
    reason: str
    cycles: tuple[Cycle, ...] = ()


_FEATURES = ("maximum", "minimum", "period")


def _features(cycles: Sequence[Cycle]) -> FloatArray:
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


def _periodic(cycles: Sequence[Cycle], t: FloatArray, omega: FloatArray, res: Resolution,
              s: ExperimentSettings) -> _Verdict:
    """The periodic hypothesis: trailing cycles that agree (module docstring, step 6)."""
    k = len(cycles)
    if k == 0:
        return _Verdict(False, math.nan, f"no cycle of amplitude >= {res.amplitude:.3g} rad/s")
    if k < s.min_cycles:
        return _Verdict(False, math.nan, f"only {k} complete cycle(s), {s.min_cycles} needed")
    f = _features(cycles)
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
        return _Verdict(False, math.nan,
                        f"cycles still change: the {_FEATURES[worst]} changed by {change:.3g} over "
                        f"the last cycle (tolerance {tol[worst]:.3g}); {n} agreeing cycle(s) at "
                        f"the end, {s.min_cycles} needed")
    why = _record_end(t, omega, cycles[-1].end, ref[2], ref[0] + tol[0], ref[1] - tol[1])
    if why:
        return _Verdict(False, math.nan, why)
    steady = tuple(dataclasses.replace(c, settled=i >= k - n) for i, c in enumerate(cycles))
    return _Verdict(True, cycles[k - n].start,
                    f"{n} cycles agree within the {how} (extremes +-{tol[0]:.2g} rad/s, period "
                    f"+-{tol[2]:.2g} s)", steady)


def _stick_reset(cycles: Sequence[Cycle], t: FloatArray, omega: FloatArray, omega_u: FloatArray,
                 theta_l: FloatArray, theta_u: FloatArray, rest: BoolArray, res: Resolution,
                 dw_u: float, s: ExperimentSettings) -> _Verdict:
    """One stick-slip cycle that starts and ends in the same state (module docstring, step 6).

    Both ends of the last complete cycle lie on rising flanks right after a stick phase; the
    state there is the string's twist ``alpha = theta_l - theta_u``, ``omega_u`` and ``omega_l``.
    If all three agree within ``tolerance_factor`` times their resolutions, the cycle repeats:
    the stick resets the lower disc, and the same state leads to the same slip. The reason is ""
    when the last cycle is no stick-slip cycle after a stick."""
    if not cycles:
        return _Verdict(False, math.nan, "")
    last = cycles[-1]
    before = cycles[-2].t_max if len(cycles) > 1 else float(t[0])
    after_stick = bool(rest[(t > before) & (t < last.start)].any())
    if last.stick_time <= 0.0 or not after_stick:
        return _Verdict(False, math.nan, "")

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
        return _Verdict(False, math.nan, f"the last cycle does not end in the state it starts "
                        f"from: its {names[i]} changed by {x1[i] - x0[i]:.3g} {units[i]} "
                        f"(tolerance {tol[i]:.2g})")
    band = s.tolerance_factor * res.velocity
    why = _record_end(t, omega, last.end, last.period, last.omega_max + band,
                      last.omega_min - band)
    if why:
        return _Verdict(False, math.nan, why)
    steady = tuple(dataclasses.replace(c, settled=c is last) for c in cycles)
    return _Verdict(True, last.start, f"one complete stick-slip cycle that ends in the state it "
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


def _constant(t: FloatArray, omega: FloatArray, rest: BoolArray, cycles: Sequence[Cycle],
              res: Resolution, s: ExperimentSettings) -> _Verdict:
    """The constant-velocity hypothesis (module docstring, step 6)."""
    # The typical period of the oscillation seen (median: robust to a sporadic, noise-driven
    # long "cycle" at the end of a transient).
    typical = float(np.median([c.period for c in cycles])) if cycles else 0.0
    need = max(s.min_steady_s, s.min_steady_periods * typical)
    t_end = float(t[-1])
    final = t >= t_end - min(need, 0.5 * (t_end - float(t[0])))
    band = 0.5 * res.amplitude
    start, ref = _band_start(t, omega, band, float(np.median(omega[final])))
    if t_end - start >= need:
        return _Verdict(True, start, f"omega_l constant within +-{band:.2g} rad/s (resolution) "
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
        return _Verdict(False, math.nan, reason)
    if wide > s.max_scatter * abs(level) or rest[final].any():
        return _Verdict(False, math.nan, reason + f"; the final fluctuations (+-{wide / 1.5:.2g} "
                        f"rad/s about {level:.3g} rad/s) are no small noise on a constant velocity")
    start, ref = _band_start(t, omega, wide, ref)
    part = omega[t >= start]
    if t_end - start < need or part.size < 4:
        return _Verdict(False, math.nan, reason + f"; within its noise band +-{wide:.2g} rad/s "
                        f"only for {t_end - start:.3g} s")
    half = part.size // 2
    spreads = np.std(part[:half]), np.std(part[half:])
    inside = [c for c in cycles if c.start >= start]
    trend = len(inside) >= 3 and bool(_monotonic(
        _features(inside)[:, :2], np.full(2, s.tolerance_factor * res.velocity)).any())
    if trend or not 0.5 <= spreads[0] / max(spreads[1], 1e-300) <= 2.0:
        return _Verdict(False, math.nan, reason + f"; the fluctuations still "
                        f"{'decay' if spreads[0] > spreads[1] else 'grow'} (spread "
                        f"{spreads[0]:.2g} then {spreads[1]:.2g} rad/s)")
    return _Verdict(True, start, f"omega_l constant within +-{wide:.2g} rad/s, 1.5 times its "
                    f"noise (above the resolution), for the last {t_end - start:.3g} s")


def _revolution_locked(periodic: _Verdict, t: FloatArray, theta: FloatArray,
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


# ---------------------------------------------------------------------------------------------
# A decaying (or converging) oscillation: the envelope of its extrema
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Decay:
    """The envelope fit of the oscillation after the last stick phase (module docstring, 6).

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
        equilibrium the error includes the envelope model's (module docstring).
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
    vertices = np.array([_vertex(t, omega, i) for i, _ in keep], dtype=float).reshape(-1, 2)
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


def _decay(t: FloatArray, omega: FloatArray, rest: BoolArray, res: Resolution,
           s: ExperimentSettings) -> Decay:
    """The decay hypothesis (module docstring, step 6): fit the envelope of the extrema after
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


# ---------------------------------------------------------------------------------------------
# One run
# ---------------------------------------------------------------------------------------------
def _unsettled(run: Run, u_c: float, reason: str, step_time: float, res: Resolution,
               cycles: Sequence[Cycle] = (), t: FloatArray | None = None,
               omega: FloatArray | None = None, rest: BoolArray | None = None) -> SteadyState:
    nan = math.nan
    return SteadyState(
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
                ) -> SteadyState:
    """Find the end of the transient, classify and measure the steady state of one run.

    Parameters
    ----------
    run : stickslip.logs.Run
        A ``steady_state`` run (``t``, ``u``, ``theta_u``, ``theta_l``, ``u_c``, ``start``).
    settings : ExperimentSettings, optional
        The windows and factors of the analysis (defaults: :class:`ExperimentSettings`).
    angle_steps : ((q_l, quantised), (q_u, quantised)), optional
        The encoders' steps [rad], e.g. estimated over all runs of a condition
        (:func:`encoder_step`); by default estimated from this run.

    Returns
    -------
    SteadyState
        The regime and the measured values; ``settled = False`` with an empty regime and the
        reason when the record holds no steady state (module docstring, steps 6-8).
    """
    s = settings or ExperimentSettings()
    if run.u_c is None:
        raise ValueError(f"run {run.run!r} is not a steady_state run (it has no u_c)")
    u_c = float(run.u_c)
    sign = -1.0 if u_c < 0.0 else 1.0
    if angle_steps is None:  # the whole run: more increments, the same encoder
        q_l, quantised = encoder_step(run.theta_l)
        q_u, _ = encoder_step(run.theta_u)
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
    m = _window_samples(s.velocity_window_s, dt)
    m_rest = _window_samples(s.rest_window_s, dt)
    dw = velocity_resolution(q_l, m, dt)
    res = Resolution(angle_step=q_l, angle_step_upper=q_u, quantised=quantised,
                     sample_interval=dt, velocity_window=m * dt, rest_window=m_rest * dt,
                     velocity=dw, amplitude=s.amplitude_factor * dw)
    rest_l = rest_mask(theta_l, m_rest, (1.5 if quantised else 2.0) * q_l)
    omega = estimate_velocity(theta_l, dt, m, rest_l)
    omega_u = estimate_velocity(theta_u, dt, m)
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
    periodic = _periodic(cycles, t, omega, res, s)
    if not periodic.ok:
        reset = _stick_reset(cycles, t, omega, omega_u, theta_l, theta_u, rest_l, res, dw_u, s)
        periodic = reset if reset.ok else _Verdict(False, math.nan, periodic.reason + (
            f"; one stick-slip cycle: {reset.reason}" if reset.reason else ""))
    locked = _revolution_locked(periodic, t, theta_l, s) if periodic.ok else ""
    decay: Decay | None = None
    if periodic.ok and not locked:
        steady = [c for c in periodic.cycles if c.settled]
        stick = all(c.stick_time > 0.0 for c in steady)
        if not stick:
            # Cycles without stick that agree within the resolution may still be the end of a
            # decaying oscillation whose change per cycle is below it: its envelope says.
            decay = _decay(t, omega, rest_l, res, s)
            if decay.regime == "equilibrium" or decay.grows:
                periodic = _Verdict(False, math.nan, f"{len(steady)} cycles without stick agree "
                                    f"within the resolution, but {decay.reason}")
    if periodic.ok and not locked:
        f = _features(steady)
        span = steady[-1].end - steady[0].start
        travelled = float(np.interp(steady[-1].end, t, theta_l)
                          - np.interp(steady[0].start, t, theta_l))
        w_max, w_min = float(np.mean(f[:, 0])), float(np.mean(f[:, 1]))
        if sign < 0:
            w_max, w_min = -w_min, -w_max
        return SteadyState(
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
        constant = _Verdict(True, start, f"{periodic.reason}, but {locked}")
    else:
        constant = _constant(t, omega, rest_l, cycles, res, s)
    if not constant.ok:
        decay = decay or _decay(t, omega, rest_l, res, s)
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
    return SteadyState(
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
                  ) -> SteadyState:
    """The steady state a decay fit converges to (``decay.regime`` is set): an equilibrium at
    its level, or a limit cycle between ``level -+ limit``; ``extrapolated = True``."""
    nan = math.nan
    inside = tuple(dataclasses.replace(c, settled=c.start >= decay.start) for c in cycles)
    fitted = [c for c in inside if c.settled]
    regime, reason = decay.regime, decay.reason
    if regime == "cycle" and fitted:
        locked = _revolution_locked(_Verdict(True, decay.start, "", inside), t, theta, s)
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
    return SteadyState(
        **common, regime=regime, settled=True, settle_reason=reason, **values,
        settled_from=decay.start, settled_duration=float(t[-1]) - decay.start,
        cycles=inside if regime == "cycle" else tuple(cycles), extrapolated=True, decay=decay,
    )


# ---------------------------------------------------------------------------------------------
# One condition
# ---------------------------------------------------------------------------------------------
def experiment_table(states: Sequence[SteadyState]) -> pd.DataFrame:
    """The rows of ``experiment.csv`` (:data:`COLUMNS`), sorted by ``u_c``, start and order."""
    table = pd.DataFrame([st.row() for st in states], columns=list(COLUMNS))
    if table.empty:
        return table
    rank = table["start"].map({name: i for i, name in enumerate(STARTS)}).fillna(len(STARTS))
    table = table.assign(_rank=rank).sort_values(["u_c", "_rank", "order"], kind="stable")
    return table.drop(columns="_rank").reset_index(drop=True)


def read_table(path: str | Path) -> pd.DataFrame:
    """Read an ``experiment.csv`` back (empty regimes as ``""``, ``settled`` as bool)."""
    table = pd.read_csv(path, keep_default_na=True)
    for column in ("regime", "settle_reason", "run", "start"):
        table[column] = table[column].fillna("").astype(str)
    for column in ("settled", "extrapolated"):  # a table written before 'extrapolated': False
        values = table[column] if column in table else pd.Series(False, index=table.index)
        table[column] = values.astype(str).str.lower().isin(("true", "1"))
    return table


def _extrapolated_mask(table: pd.DataFrame) -> pd.Series:
    """Which rows are extrapolated (all False for a table without the column)."""
    if "extrapolated" not in table:
        return pd.Series(False, index=table.index)
    return table["extrapolated"].astype(str).str.lower().isin(("true", "1"))


def _evidence(table: pd.DataFrame, voltage: pd.Series, voltages: Sequence[float | None]
              ) -> dict[str, int]:
    """How many settled runs at ``voltages`` a result rests on, and how many are extrapolated."""
    rows = voltage.isin([u for u in voltages if u is not None]) & table["settled"].astype(bool)
    return {"runs": int(rows.sum()),
            "extrapolated_runs": int((rows & _extrapolated_mask(table)).sum())}


def _grid(table: pd.DataFrame) -> list[float]:
    return sorted({round(float(u), _U_DIGITS) for u in table["u_c"]})


def _bracket(low: float | None, high: float | None) -> float | None:
    return None if low is None or high is None else round(high - low, _U_DIGITS)


def summarise(table: pd.DataFrame, condition: str = "") -> dict[str, Any]:
    """The condition's derived quantities (module docstring, step 9), from its table.

    Returns a JSON-ready dict: the ``u_c`` grid, the regimes per voltage and start, the runs that
    did not settle, ``no_vibration_above`` and ``coexistence`` (each with ``value``, ``unit``,
    brackets, ``resolution`` and ``absent_reason`` when absent, and ``runs`` /
    ``extrapolated_runs``: the settled runs at the voltages each rests on and how many of them are
    extrapolated from a decaying oscillation), and the voltage range of each regime.
    """
    grid = _grid(table)
    voltage = table["u_c"].map(lambda u: round(float(u), _U_DIGITS))
    by_voltage = []
    vibrating: list[float] = []
    quiet: list[float] = []  # every run settled at constant velocity
    agree: list[float] = []  # every start determined, one regime
    coexist: list[float] = []
    for u in grid:
        rows = table[voltage == u]
        done = rows[rows["settled"]]
        regimes = {start: sorted(set(done.loc[done["start"] == start, "regime"]))
                   for start in STARTS if (rows["start"] == start).any()}
        seen = set(done["regime"])
        if seen & set(VIBRATING):
            vibrating.append(u)
        if len(done) == len(rows) and not seen & set(VIBRATING):
            quiet.append(u)
        if len(seen) > 1:
            coexist.append(u)
        elif len(done) == len(rows) and len(seen) == 1:
            agree.append(u)
        by_voltage.append({
            "u_c": u, "regimes": regimes, "coexistence": len(seen) > 1,
            "unsettled": sorted(rows.loc[~rows["settled"], "run"]),
        })

    no_vib: dict[str, Any] = {
        "unit": "V", "description": "input voltage above which no torsional vibration is seen "
        "in steady state (cf. 3.8 V in Section 5.1): every run at and above 'value' settled at "
        "constant velocity; the boundary lies in (lower_bound, upper_bound]",
    }
    if not vibrating:
        no_vib.update(value=None, lower_bound=None, upper_bound=None, resolution=None,
                      absent_reason="no settled run vibrates (stick-slip or cycle) at any u_c "
                      f"in [{grid[0]:g}, {grid[-1]:g}] V" if grid else "no steady-state runs")
    else:
        low = max(vibrating)
        above = [u for u in grid if u > low]
        high = None
        for i, u in enumerate(above):
            if all(v in quiet for v in above[i:]):
                high = u
                break
        if high is None:
            why = (f"vibration is seen up to the highest u_c measured ({low:g} V)" if not above
                   else f"not every run above {low:g} V settled at constant velocity")
            no_vib.update(value=None, lower_bound=low, upper_bound=None, resolution=None,
                          absent_reason=why + ": the boundary lies above")
        else:
            no_vib.update(value=high, lower_bound=low, upper_bound=high,
                          resolution=_bracket(low, high))
        no_vib.update(_evidence(table, voltage, [low] + [u for u in grid if high is not None
                                                         and u >= high]))

    coex: dict[str, Any] = {
        "unit": "V", "description": "input voltages at which settled runs reach different "
        "regimes (from rest and spun up: a stable equilibrium and a stable limit cycle "
        "co-exist); value = [lowest, highest] voltage observed, edges bracketed by the "
        "neighbouring voltages at which all runs settled and agree",
        "voltages": coexist,
    }
    spacing = max(np.diff(grid), default=None) if len(grid) > 1 else None
    if not coexist:
        coex.update(value=None, lower_edge=None, upper_edge=None,
                    resolution=None if spacing is None else round(float(spacing), _U_DIGITS),
                    absent_reason="at no voltage of the grid do the settled runs reach different "
                    "regimes; an interval narrower than the grid spacing could lie between its "
                    "voltages")
    else:
        lo, hi = coexist[0], coexist[-1]
        below = [u for u in agree if u < lo]
        beyond = [u for u in agree if u > hi]
        lower_edge = [max(below) if below else None, lo]
        upper_edge = [hi, min(beyond) if beyond else None]
        widths = [_bracket(*lower_edge), _bracket(*upper_edge)]
        coex.update(value=[lo, hi], lower_edge=lower_edge, upper_edge=upper_edge,
                    resolution=None if None in widths else max(widths))
        coex.update(_evidence(table, voltage, [lower_edge[0], *coexist, upper_edge[1]]))
        gaps = [u for u in agree if lo < u < hi]
        if gaps:
            coex["note"] = (f"not contiguous: the runs agree at {', '.join(f'{u:g}' for u in gaps)}"
                            " V inside the interval")

    ranges = {}
    for regime in REGIMES:
        us = sorted(set(voltage[table["regime"] == regime]))
        if us:
            ranges[regime] = [us[0], us[-1]]
    unsettled = table[~table["settled"]]
    return {
        "condition": condition,
        "units": {"u_c": "V", "omega": "rad/s", "period": "s"},
        "u_c_grid": grid,
        "runs": int(len(table)),
        "settled_runs": int(table["settled"].sum()),
        "extrapolated_runs": int(_extrapolated_mask(table).sum()),
        "unsettled": [{"run": r.run, "u_c": float(r.u_c), "start": r.start,
                       "reason": r.settle_reason} for r in unsettled.itertuples()],
        "regime_ranges": ranges,
        "no_vibration_above": no_vib,
        "coexistence": coex,
        "by_voltage": by_voltage,
    }


def analyse_condition(condition: Condition, settings: ExperimentSettings | None = None
                      ) -> ConditionExperiment:
    """:func:`analyse_run` on every ``steady_state`` run of a condition, its table and summary.

    The encoder steps are estimated once from all runs of the condition (one set-up, one pair of
    encoders), so that a run in which a disc never moves still gets its resolution.
    """
    runs = condition.runs
    steps = (encoder_step([r.theta_l for r in runs]), encoder_step([r.theta_u for r in runs]))
    states = tuple(analyse_run(run, settings, angle_steps=steps)
                   for run in condition.steady_state_runs)
    table = experiment_table(states)
    return ConditionExperiment(condition.id, states, table, summarise(table, condition.id))


# ---------------------------------------------------------------------------------------------
# Figures (Fig. 12a, 12b, 13)
# ---------------------------------------------------------------------------------------------
def _step(grid: Sequence[float]) -> float:
    """The smallest spacing of the ``u_c`` grid [V] (0.1 V for a single voltage)."""
    return float(np.min(np.diff(grid))) if len(grid) > 1 else 0.1


def _offsets(grid: Sequence[float]) -> dict[str, float]:
    """Small horizontal shifts [V] that keep the two starts' markers apart."""
    return {"rest": -0.12 * _step(grid), "spun_up": 0.12 * _step(grid)}


def _mark_summary(ax: Any, summary: Mapping[str, Any], grid: Sequence[float]) -> None:
    """Shade the co-existence interval and the bracket of the vibration-free boundary."""
    coex = summary.get("coexistence", {})
    if coex.get("value"):
        lo, hi = coex["value"]
        pad = 0.25 * _step(grid)
        ax.axvspan(lo - pad, hi + pad, color=COLORS["accent"], alpha=0.12, lw=0,
                   label="co-existence observed")
    nov = summary.get("no_vibration_above", {})
    if nov.get("value") is not None:
        ax.axvspan(nov["lower_bound"], nov["upper_bound"], color=COLORS["static"], alpha=0.10,
                   lw=0, label="no vibration above (bracket)")


def plot_diagram(table: pd.DataFrame, summary: Mapping[str, Any] | None = None,
                 title: str = "") -> Figure:
    """The measured bifurcation diagram (cf. Fig. 12a): ``x`` the mean ``omega_l`` of equilibria
    (stuck ones at 0), ``o`` the mean maxima and minima of cycles (filled: stick-slip), one
    colour per start; hollow diamonds and squares for extrapolated equilibria and cycles; ``?``
    at the bottom for runs that did not settle."""
    summary = summary or {}
    grid = _grid(table) if not table.empty else [0.0]
    shift = _offsets(grid)
    with style():
        fig, axes = new_figure(1, 1)
        fig.set_size_inches(6.4, 4.2)
        ax = axes[0, 0]
        _mark_summary(ax, summary, grid)
        top = np.nanmax(np.r_[table["omega_max"].to_numpy(float),
                              table["omega_mean"].to_numpy(float), 1.0])
        for start in STARTS:
            rows = table[table["start"] == start]
            if rows.empty:
                continue
            color, x = START_COLORS[start], rows["u_c"].to_numpy(float) + shift[start]
            name = START_LABELS[start]
            extra = _extrapolated_mask(rows).to_numpy()
            eq = rows["regime"].isin(("equilibrium", "stuck")).to_numpy()
            ax.plot(x[eq & ~extra], rows["omega_mean"][eq & ~extra], "x", color=color, ms=6,
                    mew=1.4, label=f"equilibrium, {name}")
            if (eq & extra).any():
                ax.plot(x[eq & extra], rows["omega_mean"][eq & extra], "D", mfc="none",
                        mec=color, ms=5, label=f"equilibrium (extrapolated), {name}")
            for regime, face in (("stick_slip", color), ("cycle", "none")):
                for ext, marker in ((False, "o"), (True, "s")):
                    cyc = (rows["regime"] == regime).to_numpy() & (extra == ext)
                    if cyc.any():
                        kind = "stick-slip" if regime == "stick_slip" else "cycle without stick"
                        tag = " (extrapolated)" if ext else ""
                        mfc = "none" if ext else face
                        ax.plot(x[cyc], rows["omega_max"][cyc], marker, mfc=mfc, mec=color,
                                ms=5, label=f"{kind}{tag}: max, min, {name}")
                        ax.plot(x[cyc], rows["omega_min"][cyc], marker, mfc=mfc, mec=color, ms=5)
            lost = ~rows["settled"].to_numpy(bool)
            if lost.any():
                ax.plot(x[lost], np.full(lost.sum(), -0.06 * top), marker="$?$", ls="none",
                        color=color, ms=7, label=f"not settled, {name}")
        ax.set_xlabel(label("constant input voltage $u_c$", "V"))
        ax.set_ylabel(label(r"lower-disc velocity $\omega_l$", "rad/s"))
        ax.set_ylim(-0.12 * top, 1.08 * top)
        fig.legend(handles=ax.get_legend_handles_labels()[0], loc="outside lower center",
                   fontsize=7, ncols=3)
        ax.set_title(title or "Measured bifurcation diagram (cf. Fig. 12a)", loc="left")
    return fig


def plot_periods(table: pd.DataFrame, summary: Mapping[str, Any] | None = None,
                 title: str = "") -> Figure:
    """The period of the measured limit cycles against ``u_c`` (cf. Fig. 12b), one colour per
    start, error bars = the standard deviation over the steady cycles."""
    summary = summary or {}
    grid = _grid(table) if not table.empty else [0.0]
    shift = _offsets(grid)
    with style():
        fig, axes = new_figure(1, 1)
        fig.set_size_inches(6.4, 3.2)
        ax = axes[0, 0]
        _mark_summary(ax, summary, grid)
        shown = False
        for start in STARTS:
            rows = table[(table["start"] == start) & table["regime"].isin(VIBRATING)]
            if rows.empty:
                continue
            shown = True
            for regime, face in (("stick_slip", START_COLORS[start]), ("cycle", "none")):
                sel = rows[rows["regime"] == regime]
                if sel.empty:
                    continue
                ax.errorbar(sel["u_c"] + shift[start], sel["period"], yerr=sel["period_std"],
                            fmt="o", mfc=face, mec=START_COLORS[start], ecolor=START_COLORS[start],
                            ms=5, capsize=2,
                            label=f"{regime.replace('_', '-')}, {START_LABELS[start]}")
        if not shown:
            ax.text(0.5, 0.5, "no limit cycle observed", ha="center", va="center",
                    transform=ax.transAxes, color=COLORS["measured"])
        pad = max(0.05 * (grid[-1] - grid[0]), _step(grid))
        ax.set_xlim(grid[0] - pad, grid[-1] + pad)
        ax.set_xlabel(label("constant input voltage $u_c$", "V"))
        ax.set_ylabel(label("period $T$", "s"))
        if shown:
            ax.set_ylim(bottom=0.0)
            ax.legend(loc="upper right", fontsize=7)
        ax.set_title(title or "Period of the measured limit cycles (cf. Fig. 12b)", loc="left")
    return fig


def choose_timeseries(table: pd.DataFrame, summary: Mapping[str, Any], count: int = 4
                      ) -> list[float]:
    """Up to ``count`` voltages for :func:`plot_timeseries` (cf. Fig. 13): the co-existence
    voltages first, then the lowest and highest vibrating voltage, the first vibration-free one
    above, and the lowest voltage; in increasing order."""
    grid = _grid(table)
    if not grid:
        return []
    picks: list[float] = []

    def add(u: float | None) -> None:
        if u is not None and u not in picks and len(picks) < count:
            picks.append(round(float(u), _U_DIGITS))

    for u in summary.get("coexistence", {}).get("voltages", [])[:2]:
        add(u)
    vib = sorted({round(float(u), _U_DIGITS)
                  for u in table.loc[table["regime"].isin(VIBRATING), "u_c"]})
    if vib:
        add(vib[0])
        add(vib[len(vib) // 2])
        add(vib[-1])
    add(summary.get("no_vibration_above", {}).get("value"))
    for u in (grid[0], grid[len(grid) // 2], grid[-1]):
        add(u)
    return sorted(picks)


def plot_timeseries(states: Sequence[SteadyState], voltages: Sequence[float],
                    title: str = "") -> Figure:
    """Time series of the estimated ``omega_l`` after the last change of ``u`` (cf. Fig. 13): one
    row per voltage, one column per start; the transient in grey, the steady part in the
    lower-disc colour, with the measured extremes (dashed) or the mean (dotted)."""
    voltages = list(voltages) or [0.0]
    with style():
        fig, axes = new_figure(len(voltages), 2, sharex=True)
        fig.set_size_inches(7.2, 1.7 * len(voltages) + 0.6)
        for i, u in enumerate(voltages):
            for j, start in enumerate(STARTS):
                ax = axes[i, j]
                match = [st for st in states if st.start == start
                         and round(st.u_c, _U_DIGITS) == round(float(u), _U_DIGITS)]
                if not match or match[0].t.size == 0:
                    ax.text(0.5, 0.5, "no run", ha="center", va="center",
                            transform=ax.transAxes, color=COLORS["measured"])
                    ax.set_title(f"$u_c$ = {u:g} V, {START_LABELS[start]}", loc="left",
                                 fontsize=8)
                    continue
                st = match[-1]
                rel = st.t - st.step_time
                steady = st.t >= st.settled_from if st.settled else np.zeros(st.t.size, bool)
                ax.plot(rel, np.where(steady, np.nan, st.omega_l), color=COLORS["measured"],
                        lw=0.8, label="transient")
                ax.plot(rel, np.where(steady, st.omega_l, np.nan), color=COLORS["lower"],
                        lw=0.8, label="steady part")
                if st.regime in VIBRATING:
                    for value in (st.omega_max, st.omega_min):
                        ax.axhline(value, color=COLORS["static"], lw=0.7, ls="--")
                elif st.settled:
                    ax.axhline(st.omega_mean, color=COLORS["static"], lw=0.7, ls=":")
                what = st.regime.replace("_", "-") if st.settled else "not settled"
                what += " (extrapolated)" if st.extrapolated else ""
                ax.set_title(f"$u_c$ = {u:g} V, {START_LABELS[start]}: {what}", loc="left",
                             fontsize=8)
                if j == 0:
                    ax.set_ylabel(label(r"$\omega_l$", "rad/s"))
        for ax in axes[-1]:
            ax.set_xlabel(label("time since the last change of $u$", "s"))
        handles = [h for h in axes[0, 0].get_lines()[:2]]
        if handles:
            fig.legend(handles=handles, loc="outside lower center", ncols=2, fontsize=7)
        fig.suptitle(title or "Measured lower-disc velocity (cf. Fig. 13)", fontsize=10)
    return fig


def write_outputs(result: ConditionExperiment, table: str | Path, summary: str | Path,
                  figures: Mapping[str, str | Path], timeseries_u_c: Sequence[float] = (),
                  timeseries_count: int = 4) -> None:
    """Write a condition's ``experiment.csv``, ``experiment_summary.json`` and figures.

    ``figures`` maps ``"diagram"``, ``"period"`` and ``"timeseries"`` to PNG paths; the time
    series show ``timeseries_u_c`` [V] or, if empty, :func:`choose_timeseries`.
    """
    Path(table).parent.mkdir(parents=True, exist_ok=True)
    result.table.to_csv(table, index=False, float_format="%.6g")
    Path(summary).write_text(json.dumps(result.summary, indent=1, allow_nan=False) + "\n")
    voltages = list(timeseries_u_c) or choose_timeseries(result.table, result.summary,
                                                         timeseries_count)
    title = f"condition {result.condition}"
    made = {
        "diagram": lambda: plot_diagram(result.table, result.summary,
                                        f"Measured bifurcation diagram (cf. Fig. 12a), {title}"),
        "period": lambda: plot_periods(result.table, result.summary,
                                       f"Period of the limit cycles (cf. Fig. 12b), {title}"),
        "timeseries": lambda: plot_timeseries(result.states, voltages,
                                              f"Measured lower-disc velocity (cf. Fig. 13), "
                                              f"{title}"),
    }
    for name, path in figures.items():
        save_figure(made[name](), path)


# ---------------------------------------------------------------------------------------------
# The report section
# ---------------------------------------------------------------------------------------------
def _volts(x: Any) -> str:
    return "—" if x is None else f"{float(x):g} V"


def _evidence_text(result: Mapping[str, Any]) -> str:
    """" (k of n runs behind it extrapolated)" when some are."""
    k = result.get("extrapolated_runs") or 0
    return f" ({k} of {result.get('runs')} runs behind it extrapolated)" if k else ""


def _boundary_text(nov: Mapping[str, Any]) -> str:
    if nov.get("value") is None:
        return nov.get("absent_reason", "not determined")
    return (f"u_c ≥ {nov['value']:g} V (the boundary lies in ({nov['lower_bound']:g}, "
            f"{nov['upper_bound']:g}] V, resolution {nov['resolution']:g} V)"
            + _evidence_text(nov))


def _coexistence_text(coex: Mapping[str, Any]) -> str:
    if coex.get("value") is None:
        res = coex.get("resolution")
        return "none observed" + ("" if res is None else f" (grid spacing up to {res:g} V)")
    lo, hi = coex["value"]
    low_edge, high_edge = coex["lower_edge"], coex["upper_edge"]
    text = f"[{lo:g}, {hi:g}] V observed; lower edge in ({_volts(low_edge[0])}, {lo:g} V], " \
           f"upper edge in [{hi:g} V, {_volts(high_edge[1])})"
    if coex.get("resolution") is not None:
        text += f", resolution {coex['resolution']:g} V"
    text += _evidence_text(coex)
    return text + (f"; {coex['note']}" if coex.get("note") else "")


_SHOWN = {
    "run": "run", "u_c": "u_c [V]", "start": "start", "regime": "regime",
    "omega_mean": "ω mean [rad/s]", "omega_max": "ω max [rad/s]", "omega_min": "ω min [rad/s]",
    "period": "T [s]", "period_std": "T std [s]", "stick_fraction": "stick fraction",
    "n_cycles": "cycles", "settled": "settled", "extrapolated": "extrapolated",
    "decay_rate": "decay rate [1/s]", "decay_rate_se": "± [1/s]", "transient": "transient [s]",
    "settle_reason": "how settled / why not",
}


def report_section(experiments: Mapping[str, Mapping[str, Any]]) -> Section:
    """The "Experimental bifurcation diagrams" section of the report.

    ``experiments`` maps condition ids to ``{"table": DataFrame (experiment.csv), "summary":
    dict (experiment_summary.json), "figures": {"diagram", "period", "timeseries": PNG path or
    Figure}}``.
    """
    intro = paragraph(
        "The procedure of Section 5.1 of Mihajlovic et al. (2006) applied to every steady-state "
        "run: after the last change of the input voltage, the end of the transient is found from "
        "the signal (agreeing cycles, or a velocity constant within the resolution, held long "
        "enough); the steady state is classified as stuck, equilibrium, stick-slip or cycle "
        "(a limit cycle without stick), and measured: the mean velocity of equilibria (x), the "
        "mean local maxima and minima of cycles (o), their period and stick fraction. Velocities "
        "are estimated from the encoder angles over a window W; the velocity resolution is the "
        "largest error the encoder's quantisation can cause in that estimate, and every "
        "threshold is a multiple of it. An oscillation that still decays at the end of its record "
        "is fitted by the envelope of its extrema; when its decay rate is measurable its limit "
        "(an equilibrium, or a cycle whose amplitude converges) is reported as extrapolated, with "
        "the rate. Runs that reach no steady state within their record and whose limit cannot be "
        "extrapolated are reported as not settled, with the reason, instead of being forced into "
        "a regime.")
    if not experiments:
        return Section(title="Experimental bifurcation diagrams", anchor="experiment",
                       blocks=(intro, paragraph("No valid condition to analyse.")))
    overview = pd.DataFrame([{
        "condition": name,
        "runs": e["summary"]["runs"],
        "settled": e["summary"]["settled_runs"],
        "no vibration above": _boundary_text(e["summary"]["no_vibration_above"]),
        "co-existence": _coexistence_text(e["summary"]["coexistence"]),
    } for name, e in experiments.items()])
    blocks = [intro, html_table(overview, caption="Per condition: the voltage above which no "
                                "vibration is seen (cf. 3.8 V in Section 5.1) and the interval "
                                "where the two starts settle differently")]
    subsections = []
    for name, e in experiments.items():
        table, summary, figures = e["table"], e["summary"], e["figures"]
        res = table["omega_resolution"].median() if not table.empty else math.nan
        q = table["angle_step"].median() if not table.empty else math.nan
        extrapolated = summary.get("extrapolated_runs") or 0
        sub = [paragraph(
            f"No vibration above: {_boundary_text(summary['no_vibration_above'])}. "
            f"Co-existence: {_coexistence_text(summary['coexistence'])}. "
            f"{summary['settled_runs']} of {summary['runs']} runs settled"
            + (f", {extrapolated} of them extrapolated from an oscillation that still decayed at "
               "the end of the record" if extrapolated else "")
            + f". Resolution: encoder step {q:.4g} rad, velocity {res:.3g} rad/s.")]
        sub.append(figure_html(figures["diagram"], caption="Measured bifurcation diagram (cf. "
                               "Fig. 12a): x = mean ω_l of an equilibrium (stuck at 0), o = mean "
                               "maxima and minima of a limit cycle (filled: stick-slip); hollow "
                               "diamonds and squares: the limit of an oscillation that still "
                               "decayed at the end of the record (extrapolated equilibrium, "
                               "cycle); colours tell the starts apart, ? marks runs that did not "
                               "settle.",
                               alt=f"bifurcation diagram, {name}"))
        sub.append(figure_html(figures["period"], caption="Period of the measured limit cycles "
                               "against u_c (cf. Fig. 12b); bars: standard deviation over the "
                               "steady cycles.", alt=f"periods, {name}"))
        sub.append(figure_html(figures["timeseries"], caption="Estimated ω_l after the last "
                               "change of u for a few voltages, from rest (left) and spun up "
                               "(right) (cf. Fig. 13); grey: transient, red: steady part, dashed: "
                               "measured extremes, dotted: measured mean.",
                               alt=f"time series, {name}"))
        shown = table[[c for c in _SHOWN if c in table.columns]].rename(columns=_SHOWN)
        sub.append(details(f"Runs ({len(table)})", html_table(shown, float_format="{:.4g}",
                                                             nowrap=("run", "regime"))))
        if summary["unsettled"]:
            lost = pd.DataFrame(summary["unsettled"])[["run", "u_c", "start", "reason"]]
            sub.append(details(f"Runs that did not settle ({len(lost)})", html_table(lost)))
        subsections.append(Section(title=f"Condition: {name}", blocks=tuple(sub),
                                   anchor=f"experiment-{slug(name)}"))
    return Section(title="Experimental bifurcation diagrams", blocks=tuple(blocks),
                   subsections=tuple(subsections), anchor="experiment")
