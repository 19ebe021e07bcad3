"""The experimental bifurcation diagram: the paper's Section 5.1 procedure on steady-state logs.

Mihajlovic et al. (2006), Section 5.1: a constant voltage ``u_c`` is applied until the transients
have died out; when the lower disc then turns at constant speed (an equilibrium of eq. 1) the
mean of ``omega_l`` is plotted as ``x``; when it vibrates (a limit cycle) the mean of its local
maxima and the mean of its local minima are plotted as ``o`` and the period is measured
(Fig. 12a, b); runs from rest and after a spin-up show where both co-exist (Fig. 13c, d). This
subpackage does the same for every ``steady_state`` run (:func:`analyse_run`) and condition
(:func:`analyse_condition`, :func:`summarise`), from the quantised angles of the logs
(:mod:`stickslip.logs`; the signals: :mod:`stickslip.signals`), and writes the result files
(:func:`write_outputs`: ``experiment.csv``, ``experiment_summary.json`` and the traces of the
runs shown in Fig. 13, ``experiment_timeseries.csv``). It draws nothing: Figs. 12a, 12b and 13
and the report section are built from those files by :mod:`stickslip.report.experiment`.

Its modules: ``settings`` (:class:`ExperimentSettings`), ``cycles`` (the resolution, cycles of
``omega_l``), ``hypotheses`` (periodic, one stick-slip cycle, constant velocity), ``decay``
(the envelope of a decaying oscillation), ``run`` (one run: :class:`MeasuredSteadyState`),
``condition`` (the table, the summary, the result files).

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
  differs): it is the limit cycle when it ends in the state it starts from
  (:func:`~stickslip.experiment.hypotheses.stick_reset_hypothesis`), i.e. at its two rising
  half-way crossings, both right after a stick, the string's twist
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

**8. Measured values** over the steady part
(:data:`stickslip.results.EXPERIMENT_COLUMN_DOCS`): ``omega_mean`` = angle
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

from ..signals import angle_step, rest_mask, velocity_resolution
from .condition import (
    TIMESERIES_COLUMNS,
    U_DIGITS,
    ConditionExperiment,
    analyse_condition,
    choose_timeseries,
    experiment_table,
    extrapolated_mask,
    read_table,
    read_timeseries,
    summarise,
    timeseries_table,
    voltage_grid,
    write_outputs,
)
from .cycles import Cycle, Resolution, find_cycles
from .decay import Decay, find_extrema
from .run import MeasuredSteadyState, analyse_run, last_change_index
from .settings import ExperimentSettings

__all__ = [
    "TIMESERIES_COLUMNS",
    "U_DIGITS",
    "ConditionExperiment",
    "Cycle",
    "Decay",
    "ExperimentSettings",
    "MeasuredSteadyState",
    "Resolution",
    "analyse_condition",
    "analyse_run",
    "angle_step",
    "choose_timeseries",
    "experiment_table",
    "extrapolated_mask",
    "find_cycles",
    "find_extrema",
    "last_change_index",
    "read_table",
    "read_timeseries",
    "rest_mask",
    "summarise",
    "timeseries_table",
    "velocity_resolution",
    "voltage_grid",
    "write_outputs",
]
