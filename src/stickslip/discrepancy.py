"""What the simulation gets wrong: diagnose the identified model against the measurements,
name the physical cause, extend the model and measure the gain ([discrepancy]).

Observations
------------
Three blocks of equations, built from every run of a condition (:class:`Observations`):

``upper``   the weak form of the upper disc's equation of motion in each window where it slips
            (as in :mod:`stickslip.identify`, stage 1; ``k_m`` known carries the scale);
``lower``   the same for the lower disc;
``breakaway`` one row per measured break-away of the lower disc: the friction torque at the
            last sample of the stick phase, ``-s k_theta alpha``, against the static level.
            An encoder sees the break-away only once the disc has moved a count, while the string
            winds on at ``omega_u``; a nuisance term ``nu s omega_u`` absorbs that wind-up (and
            string damping at rest), and the level has one value per direction.

The **nominal model** is eqs. (1)-(4) refitted in these equations (all of ``J_u, k_theta,
T_su, dT_su, b_u, db_u, J_A, T_cl, T_sl, b_l`` linear, ``omega_sl, delta_sl`` by variable
projection). The lower disc's and the break-away equations have no input, so their residual in
torque shrinks with the lower disc's whole parameter scale: they are fitted divided by
``k_theta`` (a residual in twist; :class:`Fitter`), or a model that frees the upper equation's
``k_theta`` a little (generic terms) would gain there for nothing. Each **candidate**
(:data:`CANDIDATES`) adds the terms its physics predicts, with few parameters and in a general
form, not the virtual set-up's exact formulas:

``position_friction``  the Coulomb-Stribeck torque times ``1 + a cos theta_l + b sin theta_l``
                       (lower-disc angle; at break-away too)
``frictional_memory``  the Stribeck part sees the velocity through a first-order lag ``tau``
                       (in slip, and at break-away, where a short stick leaves the lagged
                       velocity above 0 and the static level below ``T_sl``); a friction lag
                       makes a loop only where the curve is steep, an inertia error (``J_A``
                       is refitted in every model) everywhere
``dwell_stiction``     the static level grows with the preceding stick time ``t_s``:
                       ``G (1 - exp(-t_s / tau_d))``
``thermal_drift``      friction drifts with the oil temperature, taken as the friction power
                       low-passed over the condition's timeline (``started_at``; pauses cool),
                       ``Theta``, normalised to mean 1: changes of ``b_l``, ``T_cl``, the
                       Stribeck velocity and the static level proportional to ``Theta``
``string_damping``     a torque ``c alpha_dot`` in both equations, with opposite signs
                       (its signature: ``c`` fitted in either equation alone is positive and
                       the two agree)

Decision
--------
Every model is fitted by weighted least squares (each block weighted by the nominal fit's RMS
residual in it) and scored by **cross-validation across runs**: runs are dealt into ``folds``
folds; each fold's runs are predicted by the model fitted on the others (linear and nonlinear
parameters refitted). The gain of a candidate over a base model is the relative drop of the
held-out sum of squares; its significance a one-sided Wilcoxon signed-rank test over the runs'
held-out sums (runs are close to independent; samples within a run are not, which is why
per-sample AIC/BIC is not used). A candidate is **significant** when ``p < alpha`` and the gain
exceeds ``min_gain``, and its signature holds. Forward selection: the most significant
candidate joins the model, the others are tested again against it (so a look-alike that only
mimics the first is not named too), up to ``max_causes``. Then a **generic** extension
(polynomial and rate terms of every measured signal in both equations and at break-away) tests
for structure that remains: the verdict is the selected names, ``["none"]`` when nothing is
significant, or ``["unexplained"]`` when no candidate but the generic terms are. With
``alpha = 0.001`` and at most about a dozen tests per condition the nominal false-alarm rate is
about 1 % per condition (Bonferroni); ``benchmarks/bench_discrepancy.py`` measures it.

What the data do not determine, and valid models
-------------------------------------------------
Parameters the identification marks ``undetermined`` in ``params.json`` (runs in one direction
only leave the upper disc's asymmetry ``dT_su, db_u`` open) are **held** at their values in
every fit of the stage: nominal refit, candidates, generic terms, held-out fits. The stage
finds further directions its own design does not determine and holds them too, saying so in
``discrepancy.json`` (``held``, ``identifiability``): a zero column, a singular value of the
column-scaled weighted design below :data:`SINGULAR_THRESHOLD` of the largest (the coefficient
held is the asymmetry or nuisance that takes part, else the largest share), and the Stribeck
shape ``omega_sl, delta_sl``: before its fit when the Stribeck drop is nil (within two standard
errors; the shape has nothing to shape), after it when a direction of it has a standard error
above :data:`SHAPE_SE_MAX` (in logarithms) or runs to its range's edge. (The nominal fit starts
the shape from the best of the identified one and a small grid, the other models from the
nominal fit's.) Every linear solve respects :func:`constraints` (the static intervals
contain 0, i.e. the forward and backward levels ``T_su +- dT_su``, ``b_u +- db_u`` are >= 0;
``T_sl, T_cl, b_l, c_theta, dwell_gain >= 0``; a ripple below 1; thermal changes that keep the
friction non-negative), by an exact inequality-constrained least-squares solve
(:func:`constrained_lstsq`), so every model handed to the simulator is physically valid as
fitted; one that still is not (an inertia or the stiffness <= 0) is not simulated, and the
document's ``simulations`` says why.

Gain
----
The extended model (all of its parameters from the fit on every run) is simulated on the
steady-state runs' logged voltages and put through the experiment's own analysis
(:mod:`stickslip.experiment`), as is the identified nominal model: errors of the vibration-free
boundary, the co-existence voltages, ``omega_max``, ``omega_min`` and the period per run,
before and after. A **held-out prediction** does the same with both models fitted on the
identification runs only. The extended model's bifurcation diagram in ``u_c`` is computed by
simulation (a quasi-static sweep up and down plus runs from rest, and point E refined by
bisection): path following (:mod:`stickslip.continuation`) needs a friction law without
internal states.
"""

from __future__ import annotations

import itertools
import json
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy.linalg import lstsq as scipy_lstsq
from scipy.optimize import least_squares
from scipy.signal import lfilter
from scipy.stats import wilcoxon

from . import experiment as _experiment
from .identify import IdentificationSettings, Prepared, prepare_run
from .logs import Condition, Run
from .model import NOMINAL, UNITS, ExtendedStribeck, Parameters, StribeckViscous
from .results import to_jsonable as _jsonable
from .signals import angle_step, intervals, quantise
from .simulate import State, VoltageSchedule, simulate
from .weakform import run_windows, window_length

log = logging.getLogger(__name__)
FloatArray = npt.NDArray[np.float64]

#: The candidate causes, in the order they are reported.
CANDIDATES: tuple[str, ...] = ("position_friction", "frictional_memory", "dwell_stiction",
                               "thermal_drift", "string_damping")
NONE, UNEXPLAINED = "none", "unexplained"
#: The blocks of equations (module docstring), and those in which each extension acts: its
#: held-out gain is measured there (a few hundred break-aways would drown among thousands of
#: windows otherwise).
BLOCKS: tuple[str, ...] = ("upper", "lower", "breakaway")
ACTS_IN: dict[str, tuple[str, ...]] = {
    "position_friction": ("lower", "breakaway"),
    "frictional_memory": ("lower", "breakaway"),
    "dwell_stiction": ("breakaway",),
    "thermal_drift": ("lower", "breakaway"),
    "string_damping": ("upper", "lower"),
    "generic": BLOCKS,
}

#: What each candidate's extension parameters mean, and their units.
EXTENSION_UNITS: dict[str, dict[str, str]] = {
    "position_friction": {"ripple": "-", "ripple_phase": "rad"},
    "frictional_memory": {"memory_tau": "s"},
    "dwell_stiction": {"dwell_gain": "N m", "dwell_tau": "s"},
    "thermal_drift": {"thermal_tau": "s", "d_b_l": "N m s/rad", "d_T_cl": "N m",
                      "d_log_omega_sl": "-", "d_T_static": "N m"},
    "string_damping": {"c_theta": "N m s/rad"},
}

#: Plain-language names for the report.
DESCRIPTIONS: dict[str, str] = {
    "position_friction": "friction that varies with the lower disc's angle (normal-force ripple, "
                         "brake-disc run-out)",
    "frictional_memory": "frictional memory: the friction lags behind the velocity",
    "dwell_stiction": "static friction that grows with the time the disc has stuck",
    "thermal_drift": "friction that drifts as the oil warms with the dissipated power",
    "string_damping": "damping in the string",
    NONE: "nothing: the nominal model is adequate",
    UNEXPLAINED: "a discrepancy that none of the candidate causes explains",
}


@dataclass(frozen=True, slots=True)
class DiscrepancySettings:
    """Options of the diagnosis (config block ``discrepancy``).

    ``window_s`` [s], ``stick_min_s`` [s], ``velocity_window_s`` [s]: as in
    :class:`stickslip.identify.IdentificationSettings`; ``stride``: window spacing as a fraction
    of ``window_s``; ``folds``: cross-validation folds over runs; ``alpha``: significance level
    of each test; ``min_gain``: smallest relative held-out gain that counts; ``max_causes``;
    ``generic``: run the test for unexplained structure; ``simulate``: the before/after
    simulations of the steady-state runs and the extended diagram; ``sweep_step`` [V]: voltage
    step of the extended diagram; ``unit_s`` [s]: length of the stretches of a run that are the
    units of the held-out tests (a few stick-slip cycles).
    """

    window_s: float = 0.4
    stick_min_s: float = 0.1
    velocity_window_s: float = 0.2
    stride: float = 0.5
    folds: int = 6
    alpha: float = 0.001
    min_gain: float = 0.01
    max_causes: int = 2
    generic: bool = True
    simulate: bool = True
    sweep_step: float = 0.1
    unit_s: float = 10.0

    def __post_init__(self) -> None:
        if self.folds < 2:
            raise ValueError(f"discrepancy.folds must be >= 2, got {self.folds}")
        if not 0.0 < self.alpha < 0.5:
            raise ValueError(f"discrepancy.alpha must be in (0, 0.5), got {self.alpha}")

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, object] | None) -> DiscrepancySettings:
        return cls(**dict(mapping or {}))

    def identification(self) -> IdentificationSettings:
        return IdentificationSettings(window_s=self.window_s, stick_min_s=self.stick_min_s,
                                      velocity_window_s=self.velocity_window_s)


# ---------------------------------------------------------------------------------------------
# Observations
# ---------------------------------------------------------------------------------------------
def _start_times(runs: Sequence[Run]) -> FloatArray:
    """Each run's start on the condition's clock [s]: ``started_at`` when every run has it,
    else the runs back to back (no cooling between them)."""
    if all(r.started_at for r in runs):
        t0 = [datetime.fromisoformat(str(r.started_at)) for r in runs]
        return np.array([(t - t0[0]).total_seconds() for t in t0])
    ends = np.cumsum([float(r.t[-1] - r.t[0]) for r in runs])
    return np.concatenate([[0.0], ends[:-1]])


@dataclass
class _Block:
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
    upper: _Block
    lower: _Block
    breakaway: _Block
    stick_time: FloatArray  # per break-away [s]
    breakaway_sample: npt.NDArray[np.int64]

    @property
    def n_runs(self) -> int:
        return len(self.runs)

    def blocks(self) -> dict[str, _Block]:
        return {b: getattr(self, b) for b in BLOCKS}

    def lag(self, signal: FloatArray, tau: float) -> FloatArray:
        """``tau dv/dt = signal - v`` within each run, from ``v = 0`` (runs start at rest)."""
        out = np.empty_like(signal)
        for k, i0 in enumerate(self.first):
            i1 = self.first[k + 1] if k + 1 < len(self.first) else signal.size
            e = math.exp(-self.dt[i0] / tau)
            # Trapezoidal input: unbiased for a signal sampled at the interval's ends.
            out[i0:i1] = lfilter([0.5 * (1 - e), 0.5 * (1 - e)], [1.0, -e], signal[i0:i1])
        return out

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


def observations(condition: Condition, k_m: float, settings: DiscrepancySettings | None = None
                 ) -> Observations:
    """The three blocks of equations of a condition (module docstring)."""
    settings = settings or DiscrepancySettings()
    ids = settings.identification()
    runs = [prepare_run(condition.id, r, ids) for r in condition.runs]
    starts = _start_times(condition.runs)
    first = np.cumsum([0] + [len(r.t) for r in runs[:-1]]).astype(np.int64)
    cat = {name: np.concatenate([getattr(r, name) for r in runs])
           for name in ("omega_l", "omega_u", "theta_l", "u")}
    alpha = np.concatenate([r.alpha for r in runs])
    t = np.concatenate([r.t - r.t[0] + s for r, s in zip(runs, starts, strict=True)])
    dt = np.concatenate([np.full(len(r.t), float(np.median(np.diff(r.t)))) for r in runs])
    run_of = np.concatenate([np.full(len(r.t), k) for k, r in enumerate(runs)])

    def unit(k: int, t: float) -> int:
        return k * 1_000_000 + int(t // settings.unit_s)

    def windows(disc: str) -> _Block:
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
        return _Block(arr["run"], arr["unit"], fixed, y, flat_samples.astype(np.int64),
                      flat_wphi, starts_, s)

    upper, lower = windows("upper"), windows("lower")

    # Break-away events: the last sample of each stick phase followed by slip.
    b_run, b_unit, b_dir, b_alpha, b_wu, b_ts, b_idx, b_u = [], [], [], [], [], [], [], []
    for k, r in enumerate(runs):
        for s0, s1 in intervals(r.rest_l):
            if s0 == 0 or s1 >= len(r.t) - 2 or s1 - s0 < 2:
                continue  # a stick from the run's start (unknown dwell) or to its end
            ib = s1 - 1
            moved = r.theta_l[s1:] - r.theta_l[ib]
            nz = np.flatnonzero(moved != 0)
            if nz.size == 0:
                continue
            b_run.append(k)
            b_unit.append(unit(k, r.t[ib] - r.t[0]))
            b_dir.append(float(np.sign(moved[nz[0]])))
            b_alpha.append(r.alpha[ib])
            b_wu.append(r.omega_u[ib])
            b_ts.append(r.t[ib] - r.t[s0])
            b_idx.append(first[k] + ib)
            b_u.append(r.u[ib])
    s = np.asarray(b_dir, float)
    w_u = np.asarray(b_wu, float)
    # The encoder sees the break-away a delay after it, while the string winds on at omega_u:
    # with the net torque growing at k_theta omega_u, the disc needs a delay ~ omega_u^(-1/3)
    # to move one count, so the torque read overshoots by ~ omega_u^(2/3); the omega_u term
    # takes string damping at rest and what the Stribeck drop changes.
    fixed_b = {"k_theta": s * np.asarray(b_alpha, float),
               "nu": -s * w_u, "nu_delay": -s * np.abs(w_u) ** (2.0 / 3.0),
               "T_static+": (s > 0).astype(float), "T_static-": (s < 0).astype(float),
               "_u": s * np.asarray(b_u, float)}
    breakaway = _Block(np.asarray(b_run, np.int64), np.asarray(b_unit, np.int64), fixed_b,
                       np.zeros(len(s)), direction=s)
    return Observations(
        condition.id, runs, [r.purpose for r in condition.runs], float(k_m), t, run_of,
        cat["omega_l"], cat["omega_u"], cat["theta_l"], alpha, cat["u"], dt, first, upper,
        lower, breakaway, np.asarray(b_ts, float), np.asarray(b_idx, np.int64),
    )


# ---------------------------------------------------------------------------------------------
# Models: columns of each block from the nonlinear parameters
# ---------------------------------------------------------------------------------------------
_NL_START = {"log_omega_sl": None, "log_delta_sl": None, "log_tau_m": [0.03, 0.1, 0.3],
             "log_tau_d": [0.3, 1.0, 3.0], "log_tau_th": [300.0, 3000.0]}
_NL_BOUNDS = {"log_omega_sl": (0.01, 100.0), "log_delta_sl": (0.4, 8.0),
              "log_tau_m": (0.003, 3.0), "log_tau_d": (0.02, 100.0),
              "log_tau_th": (30.0, 1e6)}
_NL_OF = {"frictional_memory": "log_tau_m", "dwell_stiction": "log_tau_d",
          "thermal_drift": "log_tau_th"}
#: The Stribeck shape: paper name -> the fitted logarithm; the grid the nominal fit also starts
#: from (rad/s, -).
_SHAPE = {"omega_sl": "log_omega_sl", "delta_sl": "log_delta_sl"}
_SHAPE_GRID = {"log_omega_sl": (0.1, 0.3, 1.0, 3.0), "log_delta_sl": (1.0, 2.0, 4.0)}

#: The paper's parameters that the diagnosis fits (``k_m`` is known and carries the scale).
PAPER_PARAMETERS: tuple[str, ...] = ("J_u", "k_theta", "T_su", "dT_su", "b_u", "db_u", "J_A",
                                     "T_sl", "T_cl", "omega_sl", "delta_sl", "b_l")
#: Coefficients of the upper disc's equation. The lower disc's and the break-away equations
#: are fitted divided by ``k_theta`` (:class:`Fitter`): every other coefficient is fitted as
#: its ratio to ``k_theta`` (times ``k_ref``), except ``c_theta``, which acts in both.
UPPER_COEFFICIENTS: tuple[str, ...] = ("J_u", "k_theta", "T_su", "dT_su", "b_u", "db_u")
_BOTH_EQUATIONS = ("c_theta",)
#: Nuisance coefficients of the break-away equations, and their units.
NUISANCE_UNITS: dict[str, str] = {"T_static+": "N m", "T_static-": "N m", "nu": "N m s/rad",
                                  "nu_delay": "N m (s/rad)^(2/3)"}
#: Which coefficient an undetermined direction of the design is removed by, first choice first
#: (among those that take part in it): the upper disc's asymmetries (symmetric friction is the
#: default), then the break-away nuisances (0); any other, the one with the largest share.
_HOLD_FIRST = ("dT_su", "db_u", "T_static-", "T_static+", "nu_delay", "nu")
#: A direction of the column-scaled weighted design is undetermined when its singular value is
#: below this fraction of the largest (identical columns give ~1e-16; noise alone never comes
#: near: the smallest of data in both directions are ~1e-2).
SINGULAR_THRESHOLD = 1e-6
#: The Stribeck shape is undetermined when a direction of ``(log omega_sl, log delta_sl)`` has a
#: standard error above this (95 % interval wider than a factor e^(+-1)), or the fit runs to
#: the edge of its range: the case of a nil Stribeck drop, where the shape has nothing to
#: shape.
SHAPE_SE_MAX = 0.5
#: Largest ``|a|`` and ``|b|`` of the ripple ``1 + a cos + b sin``: an amplitude below 0.99, so
#: that the friction stays positive (``stickslip.model.ExtendedStribeck`` needs ``ripple < 1``).
RIPPLE_BOUND = 0.7


def _stribeck(v: FloatArray, omega_sl: float, delta_sl: float) -> FloatArray:
    return np.exp(-(np.abs(v / omega_sl) ** delta_sl))


@dataclass(frozen=True)
class Model:
    """The nominal model plus a set of extensions (candidate names and/or ``"generic"``)."""

    extensions: tuple[str, ...] = ()

    @property
    def nonlinear(self) -> list[str]:
        return ["log_omega_sl", "log_delta_sl"] + [_NL_OF[e] for e in self.extensions
                                                   if e in _NL_OF]

    @property
    def name(self) -> str:
        return "+".join(self.extensions) or "nominal"

    def with_(self, ext: str) -> Model:
        return Model(tuple(sorted(set(self.extensions) | {ext},
                                  key=lambda e: (CANDIDATES + ("generic",)).index(e))))


class _Reference:
    """Friction shape of the nominal fit, for the terms that scale the friction torque
    (ripple, thermal power): fixed, so that those terms stay linear."""

    def __init__(self, obs: Observations, values: Mapping[str, float]):
        v = values
        S = _stribeck(obs.omega_l, v["omega_sl"], v["delta_sl"])
        self.level = v["T_cl"] + (v["T_sl"] - v["T_cl"]) * S  # Coulomb-Stribeck level [N m]
        self.power = self.level * np.abs(obs.omega_l) + v["b_l"] * obs.omega_l**2  # [W]
        self.T_sl = v["T_sl"]
        self.dS_dlog_omega = ((v["T_sl"] - v["T_cl"]) * S * v["delta_sl"]
                              * np.abs(obs.omega_l / v["omega_sl"]) ** v["delta_sl"])


def design(obs: Observations, model: Model, nl: Mapping[str, float], ref: _Reference | None
           ) -> tuple[list[str], dict[str, FloatArray], dict[str, FloatArray]]:
    """Column names and, per block, the design matrix and right-hand side at the nonlinear
    parameters ``nl`` (logarithms), in the paper's parameters (eq. 4 as
    ``T_cl (1 - S) + T_sl S + b_l |omega|``)."""
    om, de = math.exp(nl["log_omega_sl"]), math.exp(nl["log_delta_sl"])
    ext = set(model.extensions)
    cols: dict[str, dict[str, FloatArray]] = {b: dict(obs.blocks()[b].fixed)
                                              for b in ("upper", "lower", "breakaway")}
    lo, bk = obs.lower, obs.breakaway
    v_lag = obs.omega_l
    if "frictional_memory" in ext:
        v_lag = obs.lag(obs.omega_l, math.exp(nl["log_tau_m"]))
    stribeck = lo.direction * lo.integral(_stribeck(v_lag, om, de))
    cols["lower"]["T_sl"] = stribeck
    cols["lower"]["T_cl"] = lo.fixed["T_cl"] - stribeck
    # At break-away the static level is T_cl + (T_sl - T_cl) S(v_lag): T_static carries T_sl
    # itself, so these columns are (S - 1) (0 without memory: the lag has decayed during the
    # stick).
    at_break = _stribeck(v_lag[obs.breakaway_sample], om, de) - 1.0
    cols["breakaway"]["T_sl"] = at_break
    cols["breakaway"]["T_cl"] = -at_break
    if ref is not None and "position_friction" in ext:
        th = obs.theta_l
        for name, f in (("ripple_cos", np.cos), ("ripple_sin", np.sin)):
            cols["lower"][name] = lo.direction * lo.integral(ref.level * f(th))
            cols["breakaway"][name] = ref.T_sl * f(th[obs.breakaway_sample])
    if "dwell_stiction" in ext:
        cols["breakaway"]["dwell_gain"] = 1.0 - np.exp(-obs.stick_time
                                                       / math.exp(nl["log_tau_d"]))
    if ref is not None and "thermal_drift" in ext:
        heat = obs.heat(ref.power, math.exp(nl["log_tau_th"]))
        cols["lower"]["d_b_l"] = lo.integral(heat * obs.omega_l)
        cols["lower"]["d_T_cl"] = lo.direction * lo.integral(heat)
        cols["lower"]["d_log_omega_sl"] = lo.direction * lo.integral(heat * ref.dS_dlog_omega)
        cols["breakaway"]["d_T_static"] = heat[obs.breakaway_sample]
    if "string_damping" in ext:
        # J_u w_u' = ... + c alpha_dot;  J_A w_l' = ... - c alpha_dot
        cols["upper"]["c_theta"] = -obs.upper.fixed["_alpha_dot"]
        cols["lower"]["c_theta"] = obs.lower.fixed["_alpha_dot"]
    if "generic" in ext:
        for b, blk in (("upper", obs.upper), ("lower", obs.lower)):
            own = obs.omega_u if b == "upper" else obs.omega_l
            cols[b][f"g_{b}_u_dot"] = blk.fixed["_u_dot"]
            if b == "lower":  # (in the upper equation k_m u is the right-hand side)
                cols[b][f"g_{b}_u"] = blk.fixed["_u"]
            cols[b][f"g_{b}_omega2"] = blk.direction * blk.integral(own**2)
            cols[b][f"g_{b}_alpha3"] = blk.integral(obs.alpha**3)
            cols[b][f"g_{b}_omega_other"] = blk.integral(obs.omega_l if b == "upper"
                                                         else obs.omega_u)
        cols["breakaway"]["g_b_stick"] = np.log(np.maximum(obs.stick_time, 1e-3))
        cols["breakaway"]["g_b_u"] = bk.fixed["_u"]
        cols["breakaway"]["g_b_theta"] = np.cos(obs.theta_l[obs.breakaway_sample])
    names = sorted({n for c in cols.values() for n in c if not n.startswith("_")})
    A, y = {}, {}
    for b, blk in obs.blocks().items():
        A[b] = np.column_stack([cols[b].get(n, np.zeros(blk.size)) for n in names]
                               ) if blk.size else np.zeros((0, len(names)))
        y[b] = blk.y
    return names, A, y


#: A linear inequality ``sum(coefficient * parameter) >= bound`` on the paper's parameters.
Constraint = tuple[dict[str, float], float]


def constraints(obs: Observations, model: Model, nl: Mapping[str, float],
                ref: _Reference | None) -> list[Constraint]:
    """What makes a fitted model physically valid (what :class:`stickslip.model.Parameters`
    and :class:`stickslip.model.ExtendedStribeck` check), as linear inequalities on the
    coefficients of :func:`design`.

    As :mod:`stickslip.identify` does with the upper disc's forward and backward levels:
    ``T_cu(0+) = T_su + dT_su >= 0`` and ``T_cu(0-) = T_su - dT_su >= 0`` (the static interval
    contains 0), the same for ``b_u +- db_u``; ``T_sl, T_cl, b_l >= 0``; ``c_theta >= 0``,
    ``dwell_gain >= 0``; ripple ``|a|, |b| <= RIPPLE_BOUND``; with thermal drift, ``b_l`` and
    ``T_cl`` non-negative over the range of heat the data saw. Inertias and stiffness are not
    bounded: a fit that wants them <= 0 has no valid model near it, which the stage reports.
    """
    ext = set(model.extensions)
    out: list[Constraint] = [
        ({"T_su": 1.0, "dT_su": 1.0}, 0.0), ({"T_su": 1.0, "dT_su": -1.0}, 0.0),
        ({"b_u": 1.0, "db_u": 1.0}, 0.0), ({"b_u": 1.0, "db_u": -1.0}, 0.0),
        ({"T_sl": 1.0}, 0.0), ({"T_cl": 1.0}, 0.0), ({"b_l": 1.0}, 0.0)]
    if "string_damping" in ext:
        out.append(({"c_theta": 1.0}, 0.0))
    if "dwell_stiction" in ext:
        out.append(({"dwell_gain": 1.0}, 0.0))
    if "position_friction" in ext:
        out += [({n: sign}, -RIPPLE_BOUND) for n in ("ripple_cos", "ripple_sin")
                for sign in (1.0, -1.0)]
    if ref is not None and "thermal_drift" in ext:
        heat = obs.heat(ref.power, math.exp(nl["log_tau_th"]))
        for h in (float(np.min(heat)), float(np.max(heat))) if heat.size else ():
            out += [({"b_l": 1.0, "d_b_l": h}, 0.0), ({"T_cl": 1.0, "d_T_cl": h}, 0.0)]
    return out


# ---------------------------------------------------------------------------------------------
# Fitting and cross-validation
# ---------------------------------------------------------------------------------------------
def lstsq_scaled(A: FloatArray, y: FloatArray) -> FloatArray:
    """Least squares with the columns scaled to unit norm for the solve (torques, angles and
    heat differ by orders of magnitude), by a complete orthogonal factorisation (LAPACK
    ``gelsy``; minimum norm where columns are dependent). Not by SVD (``gelsd``): on these
    right-hand sides (the upper equation's ``k_m u``, thousands of times its residual) its
    solution wanders by 1e-6 relative when an unrelated column changes, which the finite
    differences of the shape fit read as a slope."""
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    if A.shape[0] == 0:
        return np.zeros(A.shape[1])
    cond = np.finfo(float).eps * max(A.shape)  # numpy's rank tolerance
    return scipy_lstsq(A / scale, y, cond=cond, lapack_driver="gelsy", check_finite=False
                       )[0] / scale


#: Relative margin by which an active constraint is kept inside when rounding left the solution
#: a hair outside (so that no model is outside what :class:`stickslip.model.Parameters`
#: accepts).
_CONSTRAINT_MARGIN = 1e-9


def constrained_lstsq(A: FloatArray, y: FloatArray, G: FloatArray | None = None,
                      h: FloatArray | None = None) -> FloatArray:
    """``min |A x - y|`` subject to ``G x >= h``: the unconstrained solution
    (:func:`lstsq_scaled`) when it satisfies the constraints, else the exact solution of the
    inequality-constrained problem (Lawson & Hanson, *Solving Least Squares Problems*, 1974,
    ch. 23: LSI to least distance to NNLS), with the columns scaled to unit norm (and, should
    rounding leave an active constraint a hair outside, solved again a relative 1e-9 inside).
    Columns the rows do not determine (rank-revealing QR) are set to 0. Infeasible
    constraints (only possible among held values) leave the unconstrained solution, which the
    stage then reports as not valid."""
    x = lstsq_scaled(A, y)
    if G is None or not len(G) or np.all(G @ x >= h):
        return x
    from scipy.linalg import qr, solve_triangular
    from scipy.optimize import nnls

    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    Q, R, piv = qr(A / scale, mode="economic", pivoting=True)
    d = np.abs(np.diag(R))
    rank = int(np.sum(d > 1e-10 * d[0])) if d.size and d[0] > 0 else 0
    if rank == 0:
        return x
    cols = piv[:rank]
    R1, f = R[:rank, :rank], Q[:, :rank].T @ y
    # z = R1 xs - f: min |z| subject to E z >= g, E = G_s R1^-1, g = h - E f; each row and the
    # whole problem scaled to order 1 (the NNLS residual's last element is ~1 / (1 + |z|^2)).
    E = solve_triangular(R1, (G[:, cols] / scale[cols]).T, trans="T").T
    row = np.linalg.norm(E, axis=1)
    on = row > 0
    if np.any(h[~on] > 0):  # a violated constraint on columns the rows do not determine
        log.warning("constrained least squares: the constraints are infeasible")
        return x
    out, margin = x, np.zeros_like(h)
    for rel in (_CONSTRAINT_MARGIN, 1e3 * _CONSTRAINT_MARGIN):
        g = (h + margin) - E @ f
        En, gn = E[on] / row[on, None], g[on] / row[on]
        c = float(np.max(np.abs(gn))) if gn.size else 0.0
        if c == 0.0:
            break
        M = np.vstack([En.T, gn[None, :] / c])
        e = np.zeros(rank + 1)
        e[-1] = 1.0
        u, _ = nnls(M, e, maxiter=50 * M.shape[1])
        res = M @ u - e
        if np.linalg.norm(res) < 1e-10:
            log.warning("constrained least squares: the constraints are infeasible")
            return x
        out = np.zeros(A.shape[1])
        out[cols] = solve_triangular(R1, f - c * res[:rank] / res[-1]) / scale[cols]
        if np.all(G @ out >= h):
            break
        # rounding left it a hair outside: again, kept inside by a margin of its own size
        margin = rel * (np.abs(G) @ np.abs(out) + np.abs(h))
    return out


def cluster_covariance(J: FloatArray, r: FloatArray, clusters: npt.NDArray[np.int64]
                       ) -> FloatArray:
    """Cluster-robust (sandwich) covariance of least-squares estimates with Jacobian ``J`` and
    residuals ``r``: residuals within a cluster (a run) may be correlated, clusters not."""
    scale = np.linalg.norm(J, axis=0)
    scale[scale == 0] = 1.0
    Js = J / scale
    bread = np.linalg.pinv(Js.T @ Js)
    meat = np.zeros_like(bread)
    for k in np.unique(clusters):
        g = Js[clusters == k].T @ r[clusters == k]
        meat += np.outer(g, g)
    n = len(np.unique(clusters))
    small_sample = n / max(n - 1, 1)
    return small_sample * (bread @ meat @ bread) / np.outer(scale, scale)


@dataclass
class Fit:
    """A model fitted on some runs: its parameters and residuals on every row.

    ``names``, ``x``: the free coefficients as fitted (those of the lower disc's and the
    break-away equations as ratios to ``k_theta``, see :class:`Fitter`); ``physical``: every
    coefficient in its own units, held ones at their held values; ``covariance``: of the
    physical free coefficients and ``nl``.
    """

    model: Model
    names: list[str]
    x: FloatArray
    nl: dict[str, float]
    residuals: dict[str, FloatArray]  # per block, weighted, every row (fitted or not)
    cost: float  # weighted sum of squares on the fitted rows
    covariance: FloatArray | None = None  # of (physical x, nl), cluster-robust by run
    nl_names: list[str] = field(default_factory=list)  # the fitted nonlinear parameters
    physical: dict[str, float] = field(default_factory=dict)

    def value(self, name: str) -> float:
        if name in self.physical:
            return float(self.physical[name])
        if name in self.nl:
            return math.exp(self.nl[name])
        return 0.0

    def standard_error(self, name: str) -> float:
        if self.covariance is None:
            return float("nan")
        if name in self.names:
            k = self.names.index(name)
            return float(math.sqrt(max(self.covariance[k, k], 0.0)))
        if name in self.nl_names:
            k = len(self.names) + self.nl_names.index(name)
            # The fit is in log tau: d tau = tau d log tau.
            return float(math.exp(self.nl[name]) * math.sqrt(max(self.covariance[k, k], 0.0)))
        return float("nan")


class Fitter:
    """Weighted variable-projection fits of models to an :class:`Observations`.

    **Scale.** The lower disc's and the break-away equations have no input: measured in
    torque, their residual shrinks with the lower disc's whole parameter scale (``k_theta``
    and ``J_A``, ``T_cl``, ... in proportion), which only the upper equation fixes. Where that
    one determines ``k_theta`` weakly (friction without a Stribeck drop: no stick-slip, the
    discs near equilibrium), any freedom in the upper equation (a generic term, string damping)
    would buy a smaller ``k_theta`` and with it an apparent held-out gain in the lower
    equations. So those equations are fitted divided by ``k_theta`` (times the constant
    ``k_ref``, the upper equation's own ``k_theta``, to keep newton metres): a residual in
    twist, which no choice of scale changes. Their coefficients are fitted as ``p k_ref /
    k_theta`` and converted back (:meth:`_physical`); ``c_theta``, which acts in both
    equations, and held coefficients enter the lower ones at ``k_theta = k_ref`` (a model's
    ``k_theta`` moves off ``k_ref`` only where a term of its own enters the upper equation,
    string damping or the generic ones, and then by a fraction of a percent).

    **Held parameters.** ``held`` (paper name -> ``{"value", "reason", "source"}``, e.g. from
    the ``undetermined`` entries of ``params.json``) stay at their values in every fit; so do
    the directions the design does not determine (:data:`SINGULAR_THRESHOLD`, zero columns)
    and a Stribeck shape with nothing to shape (:data:`SHAPE_SE_MAX`), which are added to
    ``held`` with ``source: "design"`` and the reason (:attr:`identifiability`).

    **Validity.** Every linear solve respects :func:`constraints` (:func:`constrained_lstsq`),
    the nonlinear parameters their ranges.
    """

    def __init__(self, obs: Observations, start: Mapping[str, float],
                 held: Mapping[str, Mapping[str, Any]] | None = None):
        self.obs = obs
        self.start = dict(start)
        self.weights = {"upper": 1.0, "lower": 1.0, "breakaway": 1.0}
        self.ref: _Reference | None = None
        self.held: dict[str, dict[str, Any]] = {n: dict(e) for n, e in (held or {}).items()}
        self.identifiability: dict[str, Any] = {
            "singular_value_threshold": SINGULAR_THRESHOLD, "shape_se_max": SHAPE_SE_MAX}
        self.k_ref = self._upper_k_theta()
        # A shape with nothing to shape is held before its (then ill-posed) fit.
        self._hold_shape_if_undetermined(self._shape_check({n: self._default(n)
                                                             for n in _SHAPE.values()}), False)
        nominal = self.fit(Model())
        # Block weights from the nominal fit's RMS residuals (fixed from here on, so every
        # model is scored on the same scale), then what the weighted design does not
        # determine, then the reference friction shape.
        for b, r in nominal.residuals.items():
            rms = float(np.sqrt(np.mean(r**2))) if r.size else 1.0
            self.weights[b] = 1.0 / rms if rms > 0 else 1.0
        self._hold_undetermined_directions(nominal.nl)
        self.nominal = self.fit(Model())
        if self._hold_shape_if_undetermined(self._shape_check(self.nominal.nl), True):
            self.nominal = self.fit(Model())
        self.ref = _Reference(obs, self.values(self.nominal))

    # -- held parameters ---------------------------------------------------------------------
    @property
    def _held_linear(self) -> dict[str, float]:
        return {n: float(e["value"]) for n, e in self.held.items() if n not in _SHAPE}

    @property
    def _held_nl(self) -> dict[str, float]:
        return {_SHAPE[n]: math.log(float(e["value"])) for n, e in self.held.items()
                if n in _SHAPE}

    def _held_value(self, name: str) -> float:
        """The value a coefficient the design does not determine is held at: the identified
        one (``start``); else 0 for the asymmetries and the break-away nuisances, Table 1 for
        the rest."""
        if name in self.start and name in PAPER_PARAMETERS:
            return float(self.start[name])
        if name in ("dT_su", "db_u") or name not in PAPER_PARAMETERS:
            return 0.0
        return float(getattr(NOMINAL, name))

    def _upper_k_theta(self) -> float:
        """``k_ref``: ``k_theta`` held, or from the upper equation alone (nominal terms)."""
        if "k_theta" in self.held:
            return float(self.held["k_theta"]["value"])
        names, A, y = design(self.obs, Model(), {n: self._default(n) for n in _SHAPE.values()},
                             None)
        fixed = self._held_linear
        free = [n for n in UPPER_COEFFICIENTS if n not in fixed]
        Au = A["upper"]
        yu = y["upper"] - sum((Au[:, names.index(n)] * v for n, v in fixed.items()
                               if n in names), np.zeros(len(y["upper"])))
        if Au.shape[0] > len(free):
            x = lstsq_scaled(Au[:, [names.index(n) for n in free]], yu)
            k = float(x[free.index("k_theta")])
            if k > 0:
                return k
        return float(self.start.get("k_theta", NOMINAL.k_theta))

    def _hold(self, name: str, reason: str) -> None:
        value = self._held_value(name) if name not in _SHAPE else float(
            self.start.get(name, getattr(NOMINAL, name)))
        self.held[name] = {"value": value, "reason": reason, "source": "design"}
        log.info("%s: %s held at %.6g (%s)", self.obs.condition, name, value, reason)

    def _hold_undetermined_directions(self, nl: Mapping[str, float]) -> None:
        """Hold the coefficients whose columns are zero or that make the column-scaled
        weighted design of the nominal model (nearly) singular (:data:`SINGULAR_THRESHOLD`)."""
        while True:
            names, Aw, _, _, _, _, _ = self._system(Model(), nl)
            if not names or Aw.shape[0] == 0:
                break
            norms = np.linalg.norm(Aw, axis=0)
            zero = [n for n, s in zip(names, norms, strict=True) if not s > 0]
            for n in zero:
                self._hold(n, "no equation involves it in these data (e.g. no slip or "
                              "break-away in that direction)")
            if zero:
                continue
            _, sv, Vt = np.linalg.svd(Aw / norms, full_matrices=False)
            rel = sv / sv[0]
            self.identifiability["smallest_singular_values"] = [float(s) for s in rel[-3:]]
            if rel[-1] >= SINGULAR_THRESHOLD:
                break
            v = np.abs(Vt[-1])
            part = [n for n, c in zip(names, v, strict=True) if c >= 0.3 * v.max()]
            pick = next((n for n in _HOLD_FIRST if n in part),
                        names[int(np.argmax(v))])
            others = ", ".join(n for n in part if n != pick) or "the others"
            self._hold(pick, f"its column is a combination of those of {others} in these data "
                             f"(singular value {rel[-1]:.1e} of the column-scaled design, "
                             f"threshold {SINGULAR_THRESHOLD:g})")

    def _shape_check(self, nl: Mapping[str, float]) -> dict[str, Any]:
        """Standard errors of the Stribeck shape (logarithms) at ``nl``, cluster-robust, with
        the linear coefficients refitted; the Stribeck drop with its standard error."""
        free = [n for n in _SHAPE.values() if n not in self._held_nl]
        if not free:
            return {}
        model = Model()
        names, Aw, yw, _, _, G, h = self._system(model, nl)
        rows = self._slip_rows()
        x = constrained_lstsq(Aw, yw, G, h)
        r = Aw @ x - yw
        cols = [Aw]
        for n in free:
            nl2 = dict(nl)
            nl2[n] += 1e-4
            _, Aw2, yw2, _, _, _, _ = self._system(model, nl2)
            cols.append(((Aw2 @ x - yw2) - r)[:, None] / 1e-4)
        J = np.hstack(cols)[rows]
        cov = cluster_covariance(J, r[rows], self.row_runs()[rows])
        k = len(names)
        shape_cov = cov[k:, k:]
        phys = self._physical(names, x)
        drop = phys.get("T_sl", 0.0) - phys.get("T_cl", 0.0)
        grad = np.zeros(len(names))  # d drop / d coefficients (at k_theta = k_ref)
        for n, sign in (("T_sl", 1.0), ("T_cl", -1.0)):
            if n in names:
                grad[names.index(n)] = sign
        drop_se = float(math.sqrt(max(grad @ cov[:k, :k] @ grad, 0.0)))
        at_edge = [n for n in free if min(abs(nl[n] - math.log(b)) for b in _NL_BOUNDS[n])
                   < 1e-3]
        return {"free": free, "cov": shape_cov, "drop": drop, "drop_se": drop_se,
                "at_edge": at_edge,
                "se": {n: float(math.sqrt(max(shape_cov[i, i], 0.0)))
                       for i, n in enumerate(free)}}

    def _hold_shape_if_undetermined(self, check: Mapping[str, Any], fitted: bool) -> bool:
        """Hold the Stribeck shape where it is not determined, at the identified values; True
        if anything was held. Before the shape is fitted (``fitted`` False): the whole shape
        when the drop is nil (within 2 standard errors), which would leave its fit ill-posed.
        After: a direction with a standard error above :data:`SHAPE_SE_MAX`, or at the edge
        of its range."""
        if not check:
            return False
        name_of = {v: k for k, v in _SHAPE.items()}
        drop, drop_se = check["drop"], check["drop_se"]
        self.identifiability["stribeck_drop"] = float(drop)
        self.identifiability["stribeck_drop_standard_error"] = drop_se
        free = check["free"]
        why: dict[str, str] = {}
        if not fitted:
            if abs(drop) < 2.0 * drop_se:
                why = {n: f"nil within 2 standard errors ({drop_se:.2g} N m)" for n in free}
        else:
            self.identifiability["shape_standard_error"] = {
                f"log {name_of[n]}": s for n, s in check["se"].items()}
            w, V = np.linalg.eigh(np.asarray(check["cov"]))
            se = np.sqrt(np.maximum(w, 0.0))  # ascending
            why = {n: "the fit ran to the edge of its range" for n in check["at_edge"]}
            if not why and se[-1] > SHAPE_SE_MAX:
                if se[0] > SHAPE_SE_MAX:  # no direction determined: the whole shape
                    pick = free
                else:  # one direction: the parameter that dominates it
                    pick = [free[int(np.argmax(np.abs(V[:, -1])))]]
                why = {n: f"standard error of its logarithm {check['se'][n]:.2g} > "
                          f"{SHAPE_SE_MAX:g}" for n in pick}
        for n, text in why.items():
            self._hold(name_of[n], f"Stribeck drop T_sl - T_cl = {drop:.3g} N m: the shape is "
                                   f"not determined by these data ({text})")
        return bool(why)

    # -- fitting -------------------------------------------------------------------------------
    def values(self, fit: Fit) -> dict[str, float]:
        """The model's parameters in the paper's names (``dT_l = T_sl - T_cl``), held ones at
        their held values."""
        v = {n: fit.value(n) for n in fit.physical}
        v["omega_sl"] = math.exp(fit.nl["log_omega_sl"])
        v["delta_sl"] = math.exp(fit.nl["log_delta_sl"])
        for n, e in self.held.items():
            if n in v:
                v[n] = float(e["value"])
        v["dT_l"] = v["T_sl"] - v["T_cl"]
        return v

    def _physical(self, names: Sequence[str], x: FloatArray) -> dict[str, float]:
        """Every coefficient in its own units (:class:`Fitter`: lower-equation coefficients
        were fitted as ``p k_ref / k_theta``), held ones at their values."""
        v = dict(zip(names, map(float, x), strict=True))
        k = v.get("k_theta", self._held_linear.get("k_theta", self.k_ref))
        f = k / self.k_ref
        out = {n: val if _in_upper(n) else val * f for n, val in v.items()}
        out.update(self._held_linear)
        return out

    def _physical_jacobian(self, names: Sequence[str], x: FloatArray) -> FloatArray:
        """d physical / d fitted, for the free coefficients."""
        n = len(names)
        T = np.eye(n)
        k = float(x[names.index("k_theta")]) if "k_theta" in names else self._held_linear.get(
            "k_theta", self.k_ref)
        for j, name in enumerate(names):
            if not _in_upper(name):
                T[j, j] = k / self.k_ref
                if "k_theta" in names:
                    T[j, names.index("k_theta")] = x[j] / self.k_ref
        return T

    def _system(self, model: Model, nl: Mapping[str, float]):
        """The weighted system of the free coefficients: lower and break-away equations divided
        by ``k_theta`` (times ``k_ref``), held coefficients on the right-hand side, and the
        constraints ``G x >= h``."""
        names, A, y = design(self.obs, model, nl, self.ref)
        held = {n: v for n, v in self._held_linear.items() if n in names}
        k = names.index("k_theta")
        A = {b: a.copy() for b, a in A.items()}
        y = {b: np.asarray(v, float).copy() for b, v in y.items()}
        for b in ("lower", "breakaway"):
            y[b] -= A[b][:, k] * self.k_ref
            A[b][:, k] = 0.0
        for n, v in held.items():
            j = names.index(n)
            for b in A:
                y[b] -= A[b][:, j] * v
        free = [n for n in names if n not in held]
        idx = [names.index(n) for n in free]
        blocks = list(A)
        Aw = np.vstack([A[b][:, idx] * self.weights[b] for b in blocks])
        yw = np.concatenate([y[b] * self.weights[b] for b in blocks])
        sizes = [A[b].shape[0] for b in blocks]
        rows, rhs = [], []
        for coef, bound in constraints(self.obs, model, nl, self.ref):
            row = np.array([coef.get(n, 0.0) for n in free])
            if not np.any(row):
                continue
            rows.append(row)
            rhs.append(bound - sum(c * held[n] for n, c in coef.items() if n in held))
        G = np.array(rows).reshape(len(rows), len(free))
        return free, Aw, yw, blocks, sizes, G, np.array(rhs)

    def row_units(self) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
        """Each row's test unit (index) and each unit's run."""
        codes = np.concatenate([blk.unit for blk in self.obs.blocks().values()])
        uniq, index = np.unique(codes, return_inverse=True)
        return index, uniq // 1_000_000

    def row_runs(self) -> npt.NDArray[np.int64]:
        return np.concatenate([blk.run for blk in self.obs.blocks().values()])

    def _slip_rows(self, model: Model | None = None,
                   keep: npt.NDArray[np.bool_] | None = None) -> npt.NDArray[np.bool_]:
        """The rows the nonlinear parameters are fitted to: the lower disc's slip equations,
        where the physics is clean. The upper equation does not depend on them (its residual
        would only dilute the fit's convergence test); the break-aways (read late by the
        encoder, see observations()) would pull them, and enter only for the dwell time
        constant, which lives there alone."""
        rows = np.ones(self.row_runs().size, bool) if keep is None else keep.copy()
        n_up, n_bk = self.obs.upper.size, self.obs.breakaway.size
        rows[:n_up] = False
        if model is None or "dwell_stiction" not in model.extensions:
            rows[rows.size - n_bk:] = False
        return rows

    def fit(self, model: Model, runs: npt.NDArray[np.bool_] | None = None,
            nl0: Mapping[str, float] | None = None, covariance: bool = False) -> Fit:
        """Fit ``model`` on the rows of ``runs`` (a mask over runs; default all)."""
        rr = self.row_runs()
        keep = np.ones(rr.size, bool) if runs is None else runs[rr]
        fixed_nl = {n: v for n, v in self._held_nl.items() if n in model.nonlinear}
        nl_names = [n for n in model.nonlinear if n not in fixed_nl]

        def solve(z):
            nl = {**fixed_nl, **dict(zip(nl_names, z, strict=True))}
            names, Aw, yw, blocks, sizes, G, h = self._system(model, nl)
            x = constrained_lstsq(Aw[keep], yw[keep], G, h)
            return names, x, Aw @ x - yw, blocks, sizes

        shape_rows = self._slip_rows(model, keep)
        z = np.zeros(0)
        if nl_names:
            if nl0 is None:
                z = self._start(model, nl_names, solve, shape_rows)
            else:
                z = np.array([nl0.get(n, self._default(n)) for n in nl_names])
            lo = np.log([_NL_BOUNDS[n][0] for n in nl_names])
            hi = np.log([_NL_BOUNDS[n][1] for n in nl_names])
            z = np.clip(z, lo + 1e-9, hi - 1e-9)
            z = least_squares(lambda zz: solve(zz)[2][shape_rows], z, bounds=(lo, hi),
                              method="trf", x_scale=1.0, diff_step=1e-4,
                              max_nfev=400 if nl0 is None else 25).x
        names, x, r, blocks, sizes = solve(z)
        nl = {**fixed_nl, **dict(zip(nl_names, map(float, z), strict=True))}
        res, k = {}, 0
        for b, n in zip(blocks, sizes, strict=True):
            res[b] = r[k:k + n]
            k += n
        fit = Fit(model, names, x, nl, res, float(np.sum(r[keep] ** 2)), nl_names=nl_names,
                  physical=self._physical(names, x))
        if covariance:
            fit.covariance = self._covariance(model, fit, keep)
        return fit

    def _default(self, name: str) -> float:
        """Start of a nonlinear parameter: held value; the shape as identified; a time
        constant in the middle of its grid."""
        if name in self._held_nl:
            return self._held_nl[name]
        if name in _SHAPE.values():
            return math.log(self.start[name.removeprefix("log_")])
        return math.log(_NL_START[name][len(_NL_START[name]) // 2])

    def _start(self, model: Model, nl_names: Sequence[str], solve, keep) -> FloatArray:
        """Start of a fit: the nominal model's shape from the best of the identified one and a
        small grid (so that a poor identification, or a rising friction curve, does not leave
        the fit in a local minimum); every other model's from the nominal fit; each extra time
        constant from the best of a few."""
        z = np.array([self._default(n) for n in nl_names])
        shape = [k for k, n in enumerate(nl_names) if n in _SHAPE.values()]
        nominal = getattr(self, "nominal", None)
        if model.extensions and nominal is not None:
            for k in shape:
                z[k] = nominal.nl[nl_names[k]]
        elif shape:
            trials = [z]
            for point in itertools.product(*(_SHAPE_GRID[nl_names[k]] for k in shape)):
                zz = z.copy()
                zz[shape] = np.log(point)
                trials.append(zz)
            costs = [float(np.sum(solve(zz)[2][keep] ** 2)) for zz in trials]
            z = trials[int(np.argmin(costs))]
        for k, n in enumerate(nl_names):
            if _NL_START[n] is None:
                continue
            best = math.inf
            for v in _NL_START[n]:
                zz = z.copy()
                zz[k] = math.log(v)
                cost = float(np.sum(solve(zz)[2][keep] ** 2))
                if cost < best:
                    best, zbest = cost, zz
            z = zbest
        return z

    def _covariance(self, model: Model, fit: Fit, keep) -> FloatArray:
        """Cluster-robust (by run) sandwich covariance of the physical ``(x, nl)``: residuals
        within a run are correlated, runs nearly independent."""
        names, Aw, yw, _, _, _, _ = self._system(model, fit.nl)
        cols = [Aw]
        for n in fit.nl_names:
            nl = dict(fit.nl)
            nl[n] += 1e-4
            _, Aw2, yw2, _, _, _, _ = self._system(model, nl)
            cols.append(((Aw2 @ fit.x - yw2) - (Aw @ fit.x - yw))[:, None] / 1e-4)
        cov = cluster_covariance(np.hstack(cols)[keep], (Aw @ fit.x - yw)[keep],
                                 self.row_runs()[keep])
        T = np.eye(cov.shape[0])
        T[:len(names), :len(names)] = self._physical_jacobian(names, fit.x)
        return T @ cov @ T.T

    def cross_validate(self, model: Model, folds: int, nl: Mapping[str, float]) -> FloatArray:
        """Held-out weighted sums of squares, per test unit (rows: stretches of ``unit_s`` of a
        run, :meth:`row_units`) and block (columns, in :data:`BLOCKS` order): each run predicted
        by the linear parameters fitted on the folds without it. The nonlinear parameters stay
        at ``nl`` (from all runs): two or three numbers fitted on thousands of equations leak
        next to nothing into the held-out rows, and refitting them per fold would multiply the
        cost."""
        _, Aw, yw, blocks, sizes, G, h = self._system(model, nl)
        rr = self.row_runs()
        units, unit_run = self.row_units()
        block_of = np.repeat(np.arange(len(blocks)), sizes)
        n = self.obs.n_runs
        fold_of = np.arange(n) % folds
        out = np.zeros((unit_run.size, len(blocks)))
        for f in range(min(folds, n)):
            train = (fold_of != f)[rr]
            r2 = (Aw @ constrained_lstsq(Aw[train], yw[train], G, h) - yw) ** 2
            held = ~train
            np.add.at(out, (units[held], block_of[held]), r2[held])
        return out


def _in_upper(name: str) -> bool:
    """Whether a coefficient is fitted in its own units (:class:`Fitter`)."""
    return name in UPPER_COEFFICIENTS or name in _BOTH_EQUATIONS or name.startswith("g_upper")


# ---------------------------------------------------------------------------------------------
# Diagnosis
# ---------------------------------------------------------------------------------------------
@dataclass
class Test:
    """One candidate (or the generic terms) tested against a base model."""

    candidate: str
    base: str
    gain: float  # median over runs of the relative drop of the held-out sum of squares
    p_value: float
    signature: bool
    signature_note: str
    significant: bool
    fit: Fit
    held_out: FloatArray

    def to_dict(self, alpha: float, min_gain: float) -> dict[str, Any]:
        return {"candidate": self.candidate, "against": self.base,
                "statistic": {"held_out_gain": self.gain, "wilcoxon_p": self.p_value},
                "threshold": {"held_out_gain": min_gain, "wilcoxon_p": alpha},
                "signature": self.signature, "signature_note": self.signature_note,
                "significant": self.significant}


def _signature(candidate: str, fitter: Fitter, base: Model, fit: Fit) -> tuple[bool, str]:
    """The physics a candidate must show besides a held-out gain (``fit``: base + candidate
    on every run)."""
    if candidate == "string_damping":
        # Fitted in either equation alone, c must be positive (dissipative) and both agree.
        c_u = _c_in_block(fitter, fit, "upper")
        c_l = _c_in_block(fitter, fit, "lower")
        ok = (c_u[0] > 2 * c_u[1] and c_l[0] > 2 * c_l[1]
              and abs(c_u[0] - c_l[0]) < 3 * math.hypot(c_u[1], c_l[1]))
        note = (f"c_theta from the upper equation {c_u[0]:.3g} +- {c_u[1]:.2g}, from the lower "
                f"{c_l[0]:.3g} +- {c_l[1]:.2g} N m s/rad (both > 0 and agreeing: "
                f"{'yes' if ok else 'no'})")
        return ok, note
    if candidate == "dwell_stiction":
        g, s = fit.value("dwell_gain"), fit.standard_error("dwell_gain")
        ok = g > 2 * s
        return ok, (f"static friction grows with stick time by {g:.3g} +- {s:.2g} N m "
                    f"(> 0: {'yes' if ok else 'no'})")
    if candidate == "frictional_memory":
        tau = fit.value("log_tau_m")
        lo_b, hi_b = _NL_BOUNDS["log_tau_m"]
        ok = 1.5 * lo_b < tau < hi_b / 1.5
        return ok, f"lag {tau:.3g} s (inside its search range: {'yes' if ok else 'no'})"
    return True, ""


def _c_in_block(fitter: Fitter, fit: Fit, block: str) -> tuple[float, float]:
    """``c_theta`` and its standard error from one equation alone (the other's c column off)."""
    names, Aw, yw, blocks, sizes, _, _ = fitter._system(fit.model, fit.nl)
    k = names.index("c_theta")
    other = blocks.index("lower" if block == "upper" else "upper")
    first = int(sum(sizes[:other]))
    Aw[first:first + sizes[other], k] = 0.0
    x = lstsq_scaled(Aw, yw)
    cov = cluster_covariance(Aw, Aw @ x - yw, fitter.row_runs())
    return float(x[k]), float(math.sqrt(max(cov[k, k], 0.0)))


def _held_out_test(base_held: FloatArray, held: FloatArray) -> tuple[float, float]:
    """Median relative gain over test units, ``(base - new) / base``, and the one-sided
    Wilcoxon p of the symmetric gains ``(base - new) / (base + new)`` in [-1, 1]: relative, so
    that a run no model predicts from the others (the only run in one direction, say) does not
    swamp the rest, and bounded both ways, so that one unit made much worse counts as one."""
    ok = (base_held + held) > 0
    gain = float(np.median((base_held[ok] - held[ok]) / np.maximum(base_held[ok], 1e-300))
                 ) if ok.any() else 0.0
    sym = (base_held[ok] - held[ok]) / (base_held[ok] + held[ok])
    nz = sym[sym != 0]
    p = float(wilcoxon(nz, alternative="greater").pvalue) if nz.size >= 6 else 1.0
    return gain, p


def _compare(fitter: Fitter, base: Model, base_held: FloatArray, candidate: str,
             settings: DiscrepancySettings) -> Test:
    model = base.with_(candidate)
    fit = fitter.fit(model, covariance=candidate != "generic")
    held = fitter.cross_validate(model, settings.folds, fit.nl)
    if candidate == "generic":
        # Structure anywhere: each block tested on its own, at alpha / 3.
        tests = [_held_out_test(base_held[:, k], held[:, k]) for k in range(len(BLOCKS))]
        k = int(np.argmin([p for _, p in tests]))
        gain, p = tests[k]
        p = min(1.0, p * len(BLOCKS))
        sig_ok, note = True, f"strongest in the {BLOCKS[k]} equations"
    else:
        cols = [BLOCKS.index(b) for b in ACTS_IN[candidate]]
        gain, p = _held_out_test(base_held[:, cols].sum(axis=1), held[:, cols].sum(axis=1))
        sig_ok, note = _signature(candidate, fitter, base, fit)
    significant = p < settings.alpha and gain > settings.min_gain and sig_ok
    log.info("%s vs %s: held-out gain %.4f, Wilcoxon p %.2e, signature %s -> %s", candidate,
             base.name, gain, p, sig_ok, "significant" if significant else "not significant")
    return Test(candidate, base.name, gain, p, sig_ok, note, significant, fit, held)


@dataclass
class Diagnosis:
    """The verdict of one condition and everything it rests on."""

    condition: str
    verdict: list[str]
    residual_structure: bool
    tests: list[Test]  # every test, in the order run
    nominal: Fit
    extended: Fit
    nominal_held_out: FloatArray
    extended_held_out: FloatArray
    fitter: Fitter
    settings: DiscrepancySettings

    @property
    def causes(self) -> list[str]:
        return [v for v in self.verdict if v in CANDIDATES]


def held_entries(held: Mapping[str, float | Mapping[str, Any]] | None,
                 source: str = "caller") -> dict[str, dict[str, Any]]:
    """Parameters to hold, normalised to ``name -> {"value", "reason", "source"}``: each given
    as a number or as a ``params.json`` entry (``value``, ``reason``, ``held_at``)."""
    out: dict[str, dict[str, Any]] = {}
    for name, entry in (held or {}).items():
        if name not in PAPER_PARAMETERS:
            raise ValueError(f"held parameter {name!r}: the diagnosis fits only "
                             f"{', '.join(PAPER_PARAMETERS)}")
        if isinstance(entry, Mapping):
            value, reason = entry.get("value"), entry.get("reason") or "undetermined"
            if entry.get("held_at"):
                reason = f"{reason} (held at {entry['held_at']})"
            src = entry.get("source", source)
        else:
            value, reason, src = entry, "held by the caller", source
        try:
            value = float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise ValueError(f"held parameter {name!r}: value {value!r} is not a number"
                             ) from None
        if not math.isfinite(value) or (name in _SHAPE and value <= 0):
            raise ValueError(f"held parameter {name!r}: value {value!r} is not valid")
        out[name] = {"value": value, "reason": str(reason), "source": src}
    return out


def undetermined_parameters(params_file: str | Path) -> dict[str, dict[str, Any]]:
    """The entries of a ``params.json`` with ``"status": "undetermined"`` (parameters the
    identification found the data do not determine), as :func:`held_entries`."""
    data = json.loads(Path(params_file).read_text())
    body = data.get("parameters", data) if isinstance(data, dict) else {}
    return held_entries({n: e for n, e in body.items() if isinstance(e, Mapping)
                         and e.get("status") == "undetermined" and n in PAPER_PARAMETERS},
                        source="params.json")


def diagnose(obs: Observations, start: Mapping[str, float],
             settings: DiscrepancySettings | None = None, *,
             held: Mapping[str, float | Mapping[str, Any]] | None = None) -> Diagnosis:
    """Forward selection of causes by held-out gain (module docstring).

    ``start``: the identified parameters (``omega_sl``, ``delta_sl`` start the shape fit; the
    others are the values of what the design does not determine); ``held``: parameters kept at
    their values in every fit (:func:`held_entries`).
    """
    settings = settings or DiscrepancySettings()
    fitter = Fitter(obs, start, held_entries(held))
    base = Model()
    base_fit = fitter.nominal
    base_held = fitter.cross_validate(base, settings.folds, base_fit.nl)
    nominal_held = base_held
    tests: list[Test] = []
    selected: list[str] = []
    while len(selected) < settings.max_causes:
        round_tests = [_compare(fitter, base, base_held, c, settings)
                       for c in CANDIDATES if c not in selected]
        tests += round_tests
        winners = [t for t in round_tests if t.significant]
        if not winners:
            break
        # Gains are tested in the blocks a candidate acts in, but compared on all blocks: a
        # look-alike may gain in one block as much as the true cause, not in all.
        best = max(winners, key=lambda t: _held_out_test(base_held.sum(axis=1),
                                                         t.held_out.sum(axis=1))[0])
        selected.append(best.candidate)
        base, base_fit, base_held = best.fit.model, best.fit, best.held_out
    residual = False
    if settings.generic:
        g = _compare(fitter, base, base_held, "generic", settings)
        tests.append(g)
        residual = g.significant
    if selected:
        verdict = [c for c in CANDIDATES if c in selected]
    else:
        verdict = [UNEXPLAINED] if residual else [NONE]
    return Diagnosis(obs.condition, verdict, residual, tests, fitter.nominal, base_fit,
                     nominal_held, base_held, fitter, settings)


# ---------------------------------------------------------------------------------------------
# Extended model: parameters, simulation
# ---------------------------------------------------------------------------------------------
def extension_parameters(fit: Fit) -> dict[str, dict[str, float]]:
    """Per extension of ``fit``: its physical parameters with standard errors."""
    out: dict[str, dict[str, float]] = {}
    for ext in fit.model.extensions:
        if ext == "generic":
            continue
        p: dict[str, float] = {}
        if ext == "position_friction":
            a, b = fit.value("ripple_cos"), fit.value("ripple_sin")
            sa, sb = fit.standard_error("ripple_cos"), fit.standard_error("ripple_sin")
            amp = math.hypot(a, b)
            p = {"ripple": amp, "ripple_se": math.hypot(sa, sb) / math.sqrt(2),
                 "ripple_phase": math.atan2(-b, a)}
        elif ext == "frictional_memory":
            p = {"memory_tau": fit.value("log_tau_m"),
                 "memory_tau_se": fit.standard_error("log_tau_m")}
        elif ext == "dwell_stiction":
            p = {"dwell_gain": fit.value("dwell_gain"),
                 "dwell_gain_se": fit.standard_error("dwell_gain"),
                 "dwell_tau": fit.value("log_tau_d"),
                 "dwell_tau_se": fit.standard_error("log_tau_d")}
        elif ext == "thermal_drift":
            p = {"thermal_tau": fit.value("log_tau_th"),
                 "thermal_tau_se": fit.standard_error("log_tau_th")}
            for n in ("d_b_l", "d_T_cl", "d_log_omega_sl", "d_T_static"):
                p[n], p[n + "_se"] = fit.value(n), fit.standard_error(n)
        elif ext == "string_damping":
            p = {"c_theta": fit.value("c_theta"), "c_theta_se": fit.standard_error("c_theta")}
        out[ext] = {k: float(v) for k, v in p.items()}
    return out


@dataclass(frozen=True)
class SimulationModel:
    """A fitted model ready to simulate: parameters, lower-disc law, and for thermal drift the
    changes per unit heat and each run's mean heat (``run id -> Theta``)."""

    params: Parameters
    lower: StribeckViscous | ExtendedStribeck
    thermal: Mapping[str, float] | None = None  # d_b_l, d_T_cl, d_log_omega_sl
    heat_of_run: Mapping[str, float] = field(default_factory=dict)

    def law_at(self, heat: float) -> StribeckViscous | ExtendedStribeck:
        """The lower law at a heat level (thermal drift: the friction of that oil state)."""
        if not self.thermal:
            return self.lower
        th = self.thermal
        return replace(self.lower, b_l=self.lower.b_l + th["d_b_l"] * heat,
                       T_cl=self.lower.T_cl + th["d_T_cl"] * heat,
                       omega_sl=self.lower.omega_sl * math.exp(th["d_log_omega_sl"] * heat))

    def law_of_run(self, run: str) -> StribeckViscous | ExtendedStribeck:
        return self.law_at(self.heat_of_run.get(run, 1.0))

    def steady_law(self) -> StribeckViscous | ExtendedStribeck:
        """The law at the steady-state runs' mean heat (the diagram's oil state)."""
        return self.law_at(float(np.mean(list(self.heat_of_run.values()) or [1.0])))


def simulation_model(fitter: Fitter, fit: Fit, base: Parameters,
                     steady_runs: Sequence[str] = ()) -> SimulationModel:
    """The fit as a parameter set (mechanics and friction from the fit; ``k_m`` from ``base``)
    and a lower-disc law with the extensions (:class:`stickslip.model.ExtendedStribeck`).

    The fits respect :func:`constraints`, so the model is valid as fitted (nothing is clipped
    here); a fit with no valid model near it (an inertia or the stiffness <= 0, or held values
    that contradict each other) raises ``ValueError`` saying which check fails."""
    v = fitter.values(fit)
    ext = set(fit.model.extensions)
    p = extension_parameters(fit)
    try:
        params = base.replace(
            J_u=v["J_u"], k_theta=v["k_theta"], T_su=v["T_su"], dT_su=v["dT_su"],
            b_u=v["b_u"], db_u=v["db_u"], J_A=v["J_A"], T_sl=v["T_sl"], T_cl=v["T_cl"],
            omega_sl=v["omega_sl"], delta_sl=v["delta_sl"], b_l=v["b_l"],
            c_theta=v.get("c_theta", 0.0) if "string_damping" in ext else 0.0,
            name=f"{base.name} + {fit.model.name}")
        law = params.lower_friction
        kw: dict[str, float] = {}
        if "position_friction" in ext:
            kw.update(ripple=p["position_friction"]["ripple"],
                      ripple_phase=p["position_friction"]["ripple_phase"])
        if "frictional_memory" in ext:
            kw["memory_tau"] = p["frictional_memory"]["memory_tau"]
        if "dwell_stiction" in ext:
            kw.update(dwell_gain=p["dwell_stiction"]["dwell_gain"],
                      dwell_tau=p["dwell_stiction"]["dwell_tau"])
        lower = ExtendedStribeck.from_law(law, **kw) if kw else law
    except ValueError as err:
        raise ValueError(f"the {fit.model.name} fit is not a valid model: {err}") from None
    if "thermal_drift" not in ext or fitter.ref is None:
        return SimulationModel(params, lower)
    obs = fitter.obs
    heat = obs.heat(fitter.ref.power, p["thermal_drift"]["thermal_tau"])
    ids = [r.run for r in obs.runs]
    heat_of_run = {ids[k]: float(np.mean(heat[obs.run_of_sample == k]))
                   for k in range(obs.n_runs) if not steady_runs or ids[k] in steady_runs}
    thermal = {n: p["thermal_drift"][n] for n in ("d_b_l", "d_T_cl", "d_log_omega_sl")}
    model = SimulationModel(params, lower, thermal, heat_of_run)
    for run, h in [*heat_of_run.items(), ("steady mean", None)]:
        law = model.steady_law() if h is None else model.law_at(h)
        try:  # the checks of a parameter set, on the friction of that oil state
            params.replace(T_sl=law.T_sl, T_cl=law.T_cl, omega_sl=law.omega_sl, b_l=law.b_l)
        except ValueError as err:
            raise ValueError(f"the {fit.model.name} fit is not a valid model at the heat of "
                             f"run {run}: {err}") from None
    return model


def _valid_model(fitter: Fitter, fit: Fit, base: Parameters, steady_runs: Sequence[str]
                 ) -> tuple[SimulationModel | None, str | None]:
    """:func:`simulation_model`, or None and the reason it is not valid (logged)."""
    try:
        return simulation_model(fitter, fit, base, steady_runs), None
    except ValueError as err:
        log.warning("%s: not simulated: %s", fitter.obs.condition, err)
        return None, str(err)


def simulate_runs(model: SimulationModel, condition: Condition) -> Condition:
    """The condition's steady-state runs as the model would have recorded them: the logged
    voltage from rest, angles sampled at the log's times and quantised as the encoders were."""
    q_l = angle_step([r.theta_l for r in condition.runs])[0]
    q_u = angle_step([r.theta_u for r in condition.runs])[0]
    runs = []
    for run in condition.steady_state_runs:
        law = model.law_of_run(run.run)
        t = np.asarray(run.t, float) - float(run.t[0])
        schedule = VoltageSchedule.steps(t, np.asarray(run.u, float))
        # A run starts after a pause at rest: no lag left, the dwell grown to its limit.
        z0 = (0.0, float(getattr(law, "dwell_gain", 0.0)), 0.0) if law.n_states else ()
        res = simulate(model.params, schedule, t, lower=law, initial=State(z_l=z0))
        runs.append(replace(run, theta_l=quantise(res.theta_l, q_l, phase=0.5),
                            theta_u=quantise(res.theta_u, q_u, phase=0.5)))
    return Condition(condition.info, tuple(runs))


def simulated_experiment(model: SimulationModel, condition: Condition, settings: Any = None
                         ) -> _experiment.ConditionExperiment:
    """The experiment's own analysis (:mod:`stickslip.experiment`) of :func:`simulate_runs`."""
    return _experiment.analyse_condition(simulate_runs(model, condition), settings)


_VIBRATING = ("stick_slip", "cycle")


def diagram_errors(model: pd.DataFrame, model_summary: Mapping[str, Any],
                   measured: pd.DataFrame, measured_summary: Mapping[str, Any],
                   E_model: float | None = None) -> dict[str, Any]:
    """Errors of a model's (simulated) experiment against the measured one, run by run:
    the vibration-free boundary, the co-existence voltages, the regimes, and the RMS errors
    of ``omega_max``, ``omega_min`` [rad/s] and the period [s] over runs that vibrate in both.
    ``E_model`` [V]: the model's fold E, if known, against the measured bracket."""
    m = measured.set_index("run")
    s = model.set_index("run").reindex(m.index)
    both = m["regime"].isin(_VIBRATING) & s["regime"].isin(_VIBRATING)

    def rms(col: str) -> float | None:
        d = (s.loc[both, col] - m.loc[both, col]).to_numpy(float)
        return float(np.sqrt(np.mean(d**2))) if d.size else None

    def boundary(summary: Mapping[str, Any]) -> float | None:
        v = summary.get("no_vibration_above", {}).get("value")
        return None if v is None else float(v)

    nov_m, nov_s = boundary(measured_summary), boundary(model_summary)
    coex_m = set(measured_summary.get("coexistence", {}).get("voltages") or [])
    coex_s = set(model_summary.get("coexistence", {}).get("voltages") or [])
    out: dict[str, Any] = {
        "no_vibration_above": {"measured": nov_m, "model": nov_s, "unit": "V",
                               "error": None if nov_m is None or nov_s is None
                               else nov_s - nov_m},
        "coexistence_voltages": {"measured": sorted(coex_m), "model": sorted(coex_s),
                                 "mismatched": len(coex_m ^ coex_s), "unit": "V"},
        "regime_agreement": float(np.mean(s["regime"].to_numpy() == m["regime"].to_numpy())),
        "runs_compared": int(both.sum()),
        "rms_omega_max": rms("omega_max"), "rms_omega_min": rms("omega_min"),
        "rms_period": rms("period"), "units": {"omega": "rad/s", "period": "s"},
    }
    if E_model is not None:
        b = measured_summary.get("no_vibration_above", {})
        lo, hi = b.get("lower_bound"), b.get("upper_bound")
        err = None
        if lo is not None and hi is not None:
            err = 0.0 if lo < E_model <= hi else (E_model - hi if E_model > hi else E_model - lo)
        out["E"] = {"model": E_model, "measured_bracket": [lo, hi], "error": err, "unit": "V"}
    return out


# ---------------------------------------------------------------------------------------------
# The extended model's bifurcation diagram, by simulation
# ---------------------------------------------------------------------------------------------
_KIND = {"stuck": "equilibrium_set", "equilibrium": "equilibrium", "stick_slip": "stick_slip",
         "cycle": "slip", "": "unsettled"}


def sweep_diagram(model: SimulationModel, u_max: float, step: float, u_min: float | None = None,
                  refine: int = 6) -> tuple[pd.DataFrame, dict[str, Any]]:
    """The stable steady states of a model in ``u_c`` by quasi-static sweeps (up from rest at
    ``u_min``, down from ``u_max``), in the columns of ``continuation.csv``, and point E: the
    highest voltage of the up-sweep's stick-slip cycle, refined by ``refine`` bisections, each
    trial from the last cycle's state."""
    from .continuation import steady_state

    law = model.steady_law()
    u_min = step if u_min is None else u_min
    grid = np.round(np.arange(u_min, u_max + 0.5 * step, step), 9)
    opts = {"rtol": 1e-8, "atol": 1e-11, "tol": 1e-4, "t_max": 1500.0, "sample_dt": 5e-3,
            "lower": law}
    rows, last_cycle = [], None
    for branch, voltages in (("sweep_up", grid), ("sweep_down", grid[::-1])):
        state = None
        for u in voltages:
            ss = steady_state(model.params, float(u), state, **opts)
            state = ss.final_state
            rows.append(_sweep_row(branch, ss))
            if branch == "sweep_up" and ss.regime == "stick_slip":
                last_cycle = ss
    table = pd.DataFrame(rows)
    E: dict[str, Any] = {"u_c": None, "type": "highest stick-slip cycle of the up-sweep",
                         "method": "quasi-static sweep and bisection"}
    if last_cycle is not None:
        lo, hi, good = last_cycle.u_c, last_cycle.u_c + step, last_cycle
        for _ in range(refine):
            mid = 0.5 * (lo + hi)
            trial = steady_state(model.params, mid, good.final_state, **opts)
            if trial.regime == "stick_slip":
                lo, good = mid, trial
            else:
                hi = mid
        row = _sweep_row("sweep_up", good)
        row["label"] = "E"
        table = pd.concat([table, pd.DataFrame([row])], ignore_index=True)
        E.update(u_c=float(lo), omega_l=float(good.omega_max), bracket=[float(lo), float(hi)])
    return table, {"E": E, "model": model.params.name}


#: Columns of ``extended/continuation.csv`` (those of ``continuation.csv``).
SWEEP_COLUMNS = ("branch", "kind", "u_c", "omega_max", "omega_min", "omega_eq", "period",
                 "stable", "max_abs_multiplier", "stick_fraction", "max_real_eigenvalue", "orbit",
                 "section_omega_u", "section_omega_l", "label")


def _sweep_row(branch: str, ss) -> dict[str, Any]:
    eq = ss.regime in ("stuck", "equilibrium")
    row = dict.fromkeys(SWEEP_COLUMNS, math.nan)
    row.update(branch=branch, kind=_KIND.get(ss.regime, ss.regime), u_c=float(ss.u_c),
               omega_max=float(ss.omega_mean if eq else ss.omega_max),
               omega_min=float(ss.omega_mean if eq else ss.omega_min),
               omega_eq=float(ss.omega_mean) if eq else math.nan, period=float(ss.period),
               stable=True, orbit="", label="")
    return row


# ---------------------------------------------------------------------------------------------
# One condition, end to end: the document of results/conditions/<condition>/discrepancy.json
# ---------------------------------------------------------------------------------------------
@dataclass
class ConditionDiscrepancy:
    """Everything the workflow writes for one condition."""

    document: dict[str, Any]
    diagnosis: Diagnosis
    extended_table: pd.DataFrame | None
    simulated: dict[str, _experiment.ConditionExperiment]  # "before", "after"


def _fitted(fitter: Fitter, fit: Fit) -> dict[str, dict[str, Any]]:
    """The paper's parameters of a fit: value, standard error, ``fitted`` or ``held``."""
    v = fitter.values(fit)
    out: dict[str, dict[str, Any]] = {}
    for n in PAPER_PARAMETERS:
        if n in fitter.held:
            out[n] = {"value": float(v[n]), "standard_error": None, "status": "held"}
            continue
        se = fit.standard_error(_SHAPE.get(n, n)) if (n in fit.names or _SHAPE.get(n)
                                                      in fit.nl_names) else None
        out[n] = {"value": float(v[n]), "standard_error": se, "status": "fitted"}
    return out


def _held_document(fitter: Fitter) -> dict[str, dict[str, Any]]:
    """What every fit of the stage held, with units, source and reason."""
    return {n: {"value": float(e["value"]), "unit": UNITS.get(n, NUISANCE_UNITS.get(n, "")),
                "source": e["source"], "reason": e["reason"]}
            for n, e in fitter.held.items()}


def _percent(x: float | None) -> str:
    if x is None:
        return "n/a"
    return f"{100 * x:.1f} %" if abs(x) < 0.1 else f"{100 * x:.0f} %"


def _sentence(verdict: list[str], d: Diagnosis, ext: Mapping[str, Mapping[str, float]],
              before: Mapping[str, Any] | None, after: Mapping[str, Any] | None) -> str:
    first = {t.candidate: t for t in d.tests if t.base == "nominal"}
    if verdict == [NONE]:
        best = max((t for t in first.values() if t.candidate != "generic"),
                   key=lambda t: t.gain, default=None)
        tail = (f" (largest: {best.candidate}, held-out gain {_percent(best.gain)}, p = "
                f"{best.p_value:.2g})" if best else "")
        text = ("The nominal model is adequate: no candidate cause gives a significant "
                f"held-out gain{tail}, and no structure remains in the residuals.")
        st = d.settings
        for t in first.values():  # real but too small to matter: say so, do not name it
            if t.candidate != "generic" and t.p_value < st.alpha and t.signature \
                    and t.gain <= st.min_gain:
                note = f" ({t.signature_note})" if t.signature_note else ""
                text += (f" The {t.candidate} term is detectable at p < {st.alpha:g}{note}, "
                         f"but its gain of {_percent(t.gain)} is below the "
                         f"{_percent(st.min_gain)} that counts: too small to matter in these "
                         "data.")
        return text
    if verdict == [UNEXPLAINED]:
        g = next(t for t in d.tests if t.candidate == "generic")
        return ("The model misses something that none of the candidate causes explains: "
                f"generic terms cut the held-out error by {_percent(g.gain)} ({g.signature_note}"
                f", p = {g.p_value:.2g}); the nominal model is kept.")
    parts = []
    for name in verdict:
        p = ext.get(name, {})
        detail = ", ".join(f"{k} = {v:.3g} +- {p.get(k + '_se', float('nan')):.2g}"
                           for k, v in p.items() if not k.endswith("_se")
                           and k + "_se" in p)
        parts.append(f"{DESCRIPTIONS[name]} ({detail})" if detail else DESCRIPTIONS[name])
    gains = [t for t in d.tests if t.significant and t.candidate in verdict]
    text = ("The model misses " + "; and ".join(parts) + ". Adding it cuts the held-out "
            "equation error by " + " and ".join(_percent(t.gain) for t in gains)
            + " (median over runs).")
    if before and after:
        clauses = []
        b, a = before.get("no_vibration_above", {}), after.get("no_vibration_above", {})
        if b.get("error") is not None and a.get("error") is not None:
            clauses.append(f"the simulated vibration-free boundary moves from {b['error']:+.2f} V"
                           f" to {a['error']:+.2f} V off the measured one")
        if before.get("rms_omega_max") is not None and after.get("rms_omega_max") is not None:
            clauses.append(f"the RMS error of omega_max falls from {before['rms_omega_max']:.2f}"
                           f" to {after['rms_omega_max']:.2f} rad/s")
        if clauses:
            text += " In the simulated experiment, " + "; ".join(clauses) + "."
    if d.residual_structure:
        text += " Some structure remains that the named causes do not remove."
    return text


def analyse(condition: Condition, identified: Parameters, experiment_table: pd.DataFrame,
            experiment_summary: Mapping[str, Any], E_identified: float | None = None,
            settings: DiscrepancySettings | None = None, *,
            held: Mapping[str, float | Mapping[str, Any]] | None = None
            ) -> ConditionDiscrepancy:
    """Diagnose one condition against its identified model and measure the extension's gain
    (module docstring).

    ``held``: parameters every fit keeps at their values (paper name -> value, or a
    ``params.json`` entry; :func:`undetermined_parameters` reads those a ``params.json``
    marks ``undetermined``). A model that is not valid is not simulated: the document's
    ``simulations`` says which and why."""
    settings = settings or DiscrepancySettings()
    obs = observations(condition, identified.k_m, settings)
    start = {k: float(v) for k, v in identified.to_dict().items() if k != "name"}
    d = diagnose(obs, start, settings, held=held)
    fitter = d.fitter
    ext = extension_parameters(d.extended)
    steady = [r.run for r in condition.steady_state_runs]
    doc: dict[str, Any] = {
        "condition": condition.id,
        "verdict": d.verdict,
        "residual_structure": d.residual_structure,
        "candidates": {},
        "tests": [t.to_dict(settings.alpha, settings.min_gain) for t in d.tests],
        "extension": ext,
        "extension_units": {n: EXTENSION_UNITS[n] for n in ext},
        "held": _held_document(fitter),
        "identifiability": dict(fitter.identifiability),
        "nominal_refit": _fitted(fitter, d.nominal),
        "extended_fit": _fitted(fitter, d.extended),
        "equations": {b: int(getattr(obs, b).size) for b in BLOCKS},
        "runs": obs.n_runs,
        "settings": {k: getattr(settings, k) for k in settings.__dataclass_fields__},
    }
    for t in d.tests:
        if t.base == "nominal" and t.candidate in CANDIDATES:
            doc["candidates"][t.candidate] = {
                **t.to_dict(settings.alpha, settings.min_gain),
                "fitted": extension_parameters(t.fit).get(t.candidate, {})}
    before = after = None
    extended_table = None
    simulated: dict[str, _experiment.ConditionExperiment] = {}
    runs: dict[str, dict[str, Any]] = {}
    if not settings.simulate or not steady:
        why = "simulate is off" if not settings.simulate else "no steady-state runs"
        runs = {k: {"simulated": False, "reason": why} for k in ("before", "after")}
    else:
        sim_before = simulated_experiment(SimulationModel(identified, identified.lower_friction),
                                          condition)
        before = diagram_errors(sim_before.table, sim_before.summary, experiment_table,
                                experiment_summary, E_identified)
        simulated["before"] = sim_before
        runs["before"] = {"simulated": True, "model": "identified (params.json)"}
        extended, why = (_valid_model(fitter, d.extended, identified, steady) if d.causes
                         else (None, "no cause named: the nominal model stands"))
        runs["after"] = {"simulated": extended is not None, "model": d.extended.model.name}
        if extended is None:
            runs["after"]["reason"] = why
        else:
            u_top = float(max(experiment_table["u_c"].max(), 1.0)) + settings.sweep_step
            sim_after = simulated_experiment(extended, condition)
            extended_table, meta = sweep_diagram(extended, u_top, settings.sweep_step)
            after = diagram_errors(sim_after.table, sim_after.summary, experiment_table,
                                   experiment_summary, meta["E"]["u_c"])
            simulated["after"] = sim_after
            doc["extended_diagram"] = meta
        doc["held_out_prediction"] = _held_out_prediction(
            fitter, d, condition, identified, experiment_table, experiment_summary, runs)
    doc["simulations"] = runs
    doc["residuals_by_run"] = _residuals_by_run(d, condition)
    doc["diagram_errors"] = {"before": before, "after": after,
                             "before_model": "identified (params.json)",
                             "after_model": ("extended: " + d.extended.model.name)
                             if after is not None else None}
    doc["summary"] = _sentence(d.verdict, d, ext, before, after)
    skipped = runs.get("after", {})
    if d.causes and settings.simulate and steady and not skipped.get("simulated"):
        doc["summary"] += f" The extended model was not simulated: {skipped.get('reason')}."
    design_held = sorted(n for n, e in fitter.held.items() if n in PAPER_PARAMETERS)
    if design_held:
        doc["summary"] += (" Held at their identified values, as these data do not determine "
                           "them: " + ", ".join(design_held) + ".")
    return ConditionDiscrepancy(doc, d, extended_table, simulated)


def _residuals_by_run(d: Diagnosis, condition: Condition) -> list[dict[str, Any]]:
    """Per run: its equations and their held-out weighted sums of squares per block, nominal
    and extended (the residuals of the equations of motion over all runs)."""
    obs = d.fitter.obs
    unit_run = d.fitter.row_units()[1]
    per_run = {key: np.zeros((obs.n_runs, len(BLOCKS))) for key in ("nominal", "extended")}
    np.add.at(per_run["nominal"], unit_run, d.nominal_held_out)
    np.add.at(per_run["extended"], unit_run, d.extended_held_out)
    rows = []
    for k, run in enumerate(condition.runs):
        row: dict[str, Any] = {"run": run.run, "purpose": run.purpose, "u_c": run.u_c}
        for b_i, b in enumerate(BLOCKS):
            n = int(np.sum(getattr(obs, b).run == k))
            row[f"{b}_equations"] = n
            row[f"{b}_nominal"] = float(per_run["nominal"][k, b_i])
            row[f"{b}_extended"] = float(per_run["extended"][k, b_i])
        rows.append(row)
    return rows


def _held_out_prediction(fitter: Fitter, d: Diagnosis, condition: Condition,
                         identified: Parameters, table: pd.DataFrame,
                         summary: Mapping[str, Any],
                         runs: dict[str, dict[str, Any]] | None = None
                         ) -> dict[str, Any] | None:
    """Both models fitted on the identification runs only, predicting the steady-state runs
    (free-run amplitude, period and regime) through the experiment's analysis. A fit that is
    not a valid model is skipped, with the reason in ``runs`` (``held_out_<model>``)."""
    ident = np.array([p == "identification" for p in fitter.obs.purposes])
    if ident.sum() < 2 or (~ident).sum() < 1:
        return None
    steady = [r.run for r in condition.steady_state_runs]
    out: dict[str, Any] = {"fitted_on": "identification runs",
                           "predicted": "steady-state runs"}
    for key, model in (("nominal", Model()), ("extended", d.extended.model)):
        if key == "extended" and not d.causes:
            break
        fit = fitter.fit(model, ident, nl0=d.extended.nl if key == "extended" else d.nominal.nl)
        sim_model, why = _valid_model(fitter, fit, identified, steady)
        if runs is not None:
            runs[f"held_out_{key}"] = {"simulated": sim_model is not None, "model": model.name}
            if why:
                runs[f"held_out_{key}"]["reason"] = why
        if sim_model is None:
            continue
        sim = simulated_experiment(sim_model, condition)
        out[key] = diagram_errors(sim.table, sim.summary, table, summary)
    return out


def write_outputs(result: ConditionDiscrepancy, document: str, extended_table: str) -> None:
    """``discrepancy.json`` and ``extended/continuation.csv`` (empty but for its header when
    no cause is named: the nominal model stands)."""
    Path(document).write_text(json.dumps(_jsonable(result.document), indent=1) + "\n")
    table = result.extended_table
    if table is None:
        table = pd.DataFrame(columns=SWEEP_COLUMNS)
    Path(extended_table).parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(extended_table, index=False, float_format="%.6g")


# ---------------------------------------------------------------------------------------------
# Figures
# ---------------------------------------------------------------------------------------------
def _window_torque(fitter: Fitter, fit: Fit, block: str) -> tuple[FloatArray, FloatArray]:
    """Per window of ``block``: the residual torque (N m, phi-weighted mean) of ``fit``, and
    the window's phi-weight ``I0``."""
    blk = getattr(fitter.obs, block)
    I0 = blk.fixed["_I0"]
    return fit.residuals[block] / fitter.weights[block] / I0, I0


def plot_evidence(result: ConditionDiscrepancy):
    """The evidence for the verdict, from the nominal model's residuals: (a) the structure the
    named (or, with no name, the strongest) candidate explains in slip, (b) the break-away
    torque against the preceding stick time, measured and as the candidate predicts it."""
    from .report.style import COLORS, new_figure, style
    from .report.style import label as axis_label

    d = result.diagnosis
    f, obs = d.fitter, d.fitter.obs
    first = [t for t in d.tests if t.base == "nominal" and t.candidate in CANDIDATES]
    name = d.causes[0] if d.causes else max(first, key=lambda t: t.gain).candidate
    cand = next(t for t in first if t.candidate == name).fit
    v = f.values(d.nominal)
    lo, up = obs.lower, obs.upper
    I0 = lo.fixed["_I0"]
    omega = lo.fixed["b_l"] / I0  # phi-weighted mean velocity of each window
    mid = lo.sample[lo.starts + np.diff(np.append(lo.starts, lo.sample.size)) // 2]
    r, _ = _window_torque(f, d.nominal, "lower")
    dot = {"linestyle": "none", "marker": ".", "ms": 2}
    with style():
        fig, axes = new_figure(1, 2)
        ax0, ax1 = axes[0]
        ylabel = axis_label("residual torque of the nominal model", "N m")
        if name == "frictional_memory":
            measured = -(v["J_A"] * lo.fixed["J_A"] + v["k_theta"] * lo.fixed["k_theta"]) / I0
            acc = lo.fixed["J_A"] / I0
            for sel, lab, col in ((acc > 0, "accelerating", COLORS["lower"]),
                                  (acc <= 0, "decelerating", COLORS["upper"])):
                ax0.plot(omega[sel], measured[sel], color=col, label=lab, **dot)
            grid = np.linspace(1e-3, max(float(np.max(np.abs(omega))), 0.5), 300)
            law = StribeckViscous(v["T_sl"], v["T_cl"], v["omega_sl"], v["delta_sl"], v["b_l"])
            ax0.plot(grid, law.T_c(grid), color=COLORS["model"], label="nominal fit")
            ax0.plot(-grid, -law.T_c(grid), color=COLORS["model"])
            x_label, ylabel = r"lower-disc velocity $\omega_l$", axis_label(
                "friction torque $T_{fl}$", "N m")
            x_unit, title = "rad/s", "(a) friction-velocity loops"
        elif name == "position_friction":
            ax0.plot(np.mod(obs.theta_l[mid], 2 * np.pi), r, color=COLORS["lower"], **dot)
            x_label, x_unit = r"lower-disc angle $\theta_l$ mod $2\pi$", "rad"
            title = "(a) slip residual against angle"
        elif name == "thermal_drift":
            ax0.plot(obs.t[mid] / 60.0, r, color=COLORS["lower"], **dot)
            x_label, x_unit, title = "time, runs in recorded order", "min", \
                "(a) slip residual against time"
        elif name == "string_damping":
            ru, _ = _window_torque(f, d.nominal, "upper")
            ax0.plot(lo.fixed["_alpha_dot"] / I0, r, color=COLORS["lower"],
                     label="lower equation", **dot)
            ax0.plot(up.fixed["_alpha_dot"] / up.fixed["_I0"], ru, color=COLORS["upper"],
                     label="upper equation", **dot)
            x_label, x_unit = r"string twist rate $\dot\alpha$", "rad/s"
            title = "(a) residuals against twist rate"
        else:
            ax0.plot(omega, r, color=COLORS["lower"], **dot)
            x_label, x_unit = r"lower-disc velocity $\omega_l$", "rad/s"
            title = "(a) slip residual against velocity"
        ax0.set_xlabel(axis_label(x_label, x_unit))
        ax0.set_ylabel(ylabel)
        ax0.set_title(title, loc="left")
        if ax0.get_legend_handles_labels()[0]:
            ax0.legend(loc="best", markerscale=4)
        bk = obs.breakaway
        if bk.size:
            T_b = -bk.fixed["k_theta"] * v["k_theta"] - bk.fixed["nu"] * v["nu"]
            t_s = np.maximum(obs.stick_time, 1e-3)
            ax1.plot(t_s, T_b, "o", ms=3, fillstyle="none", color=COLORS["measured"],
                     label="measured")
            pred = T_b + (cand.residuals["breakaway"] - d.nominal.residuals["breakaway"]
                          ) / f.weights["breakaway"]
            ax1.plot(t_s, T_b + d.nominal.residuals["breakaway"] / f.weights["breakaway"],
                     "+", ms=4, color=COLORS["model"], label="nominal model", linestyle="none")
            ax1.plot(t_s, pred, ".", ms=3, color=COLORS["lower"], label=f"with {name}",
                     linestyle="none")
            ax1.set_xscale("log")
            ax1.legend(loc="best")
        ax1.set_xlabel(axis_label("preceding stick time $t_s$", "s"))
        ax1.set_ylabel(axis_label("break-away torque", "N m"))
        ax1.set_title("(b) break-away torque", loc="left")
        fig.suptitle(f"{obs.condition}: evidence for {name}")
    return fig


def plot_before_after(result: ConditionDiscrepancy, identified_table: pd.DataFrame,
                      identified_points: Mapping[str, Any], experiment_table: pd.DataFrame):
    """The identified model's diagram (path following, lines) and the extended model's (sweep,
    markers) over the experiment's."""
    from .report.diagrams import plot_experiment_overlay

    fig = plot_experiment_overlay(identified_table, identified_points, experiment_table,
                                  title=f"{result.document['condition']}: diagram before "
                                  "(identified model, lines) and after (extended, dots)")
    ext = result.extended_table
    if ext is not None and len(ext):
        ax_d, ax_p = fig.axes[0], fig.axes[1]
        from .report.style import COLORS

        vib = ext[ext.kind.isin(["stick_slip", "slip"])]
        eq = ext[~ext.kind.isin(["stick_slip", "slip"])]
        mk = {"linestyle": "none", "color": COLORS["upper"], "ms": 3}
        handles = ax_d.plot(vib.u_c, vib.omega_max, marker=".",
                            label="extended model: vibration (max, min)", **mk)
        ax_d.plot(vib.u_c, vib.omega_min, marker=".", **mk)
        handles += ax_d.plot(eq.u_c, eq.omega_eq, marker="_",
                             label="extended model: constant velocity", **mk)
        ax_p.plot(vib.u_c, vib.period, marker=".", **mk)
        ax_d.legend(handles=handles, loc="upper left", fontsize="x-small")
    return fig


def plot_timeseries_comparison(result: ConditionDiscrepancy, condition: Condition,
                               count: int = 3):
    """Measured lower-disc velocity of a few vibrating steady-state runs from rest (low, middle,
    high ``u_c``), with the identified (before) and the extended (after) model's simulation of
    the same logged voltage: the last 20 s of each."""
    from .report.style import COLORS, new_figure, style
    from .report.style import label as axis_label

    before = {st.run: st for st in result.simulated["before"].states} \
        if "before" in result.simulated else {}
    after = {st.run: st for st in result.simulated["after"].states} \
        if "after" in result.simulated else {}
    runs = [r for r in condition.steady_state_runs if r.start == "rest"]
    measured = [_experiment.analyse_run(r) for r in runs]
    vib = [m for m in measured if m.regime in _VIBRATING] or measured
    pick = [vib[int(i)] for i in np.unique(np.linspace(0, len(vib) - 1, min(count, len(vib)))
                                            .round())] if vib else []
    with style():
        fig, axes = new_figure(max(len(pick), 1), 1, sharex=False)
        fig.set_size_inches(7.2, 1.8 * max(len(pick), 1) + 0.6)
        for ax, m in zip(axes[:, 0], pick, strict=False):
            for st, lab, col, lw in ((m, "measured", COLORS["measured"], 2.5),
                                     (before.get(m.run), "identified model", COLORS["model"],
                                      0.8),
                                     (after.get(m.run), "extended model", COLORS["lower"], 0.8)):
                if st is None or st.t.size == 0:
                    continue
                keep = st.t >= st.t[-1] - 20.0
                ax.plot(st.t[keep], st.omega_l[keep], color=col, lw=lw, label=lab)
            ax.set_title(f"{m.run}: $u_c$ = {m.u_c:g} V", loc="left", fontsize=8)
            ax.set_ylabel(axis_label(r"$\omega_l$", "rad/s"))
        axes[-1, 0].set_xlabel(axis_label("time in the run", "s"))
        if pick:
            axes[0, 0].legend(loc="upper right", fontsize=7)
        fig.suptitle(f"{condition.id}: time series, measured and simulated", fontsize=10)
    return fig


# ---------------------------------------------------------------------------------------------
# Workflow entry point and report
# ---------------------------------------------------------------------------------------------
def run_condition(folder: str, loader: Mapping[str, Any], params_file: str, experiment_csv: str,
                  experiment_summary: Mapping[str, Any], identified_table: pd.DataFrame,
                  identified_points: Mapping[str, Any], settings: Mapping[str, Any] | None,
                  document: str, extended_table: str, evidence_png: str, diagram_png: str,
                  timeseries_png: str, *,
                  held: Mapping[str, float | Mapping[str, Any]] | None = None
                  ) -> ConditionDiscrepancy:
    """What the ``diagnose_discrepancy`` rule runs: load, :func:`analyse`, write, draw.

    Held in every fit: the parameters ``params_file`` marks ``"status": "undetermined"``
    (:func:`undetermined_parameters`), and ``held`` (which overrides them)."""
    from .logs import load_condition
    from .report.style import save_figure

    condition = load_condition(folder, loader)
    identified = Parameters.load(params_file)
    keep = {**undetermined_parameters(params_file), **held_entries(held)}
    table = _experiment.read_table(experiment_csv)
    E = identified_points.get("E", {}).get("u_c")
    result = analyse(condition, identified, table, experiment_summary, E,
                     DiscrepancySettings.from_mapping(settings), held=keep)
    write_outputs(result, document, extended_table)
    save_figure(plot_evidence(result), evidence_png)
    save_figure(plot_before_after(result, identified_table, identified_points, table),
                diagram_png)
    save_figure(plot_timeseries_comparison(result, condition), timeseries_png)
    return result


def _errors_table(doc: Mapping[str, Any]) -> pd.DataFrame:
    """Before/after (and held-out) errors as rows of a table."""
    cols = {}
    de = doc.get("diagram_errors", {})
    ho = doc.get("held_out_prediction") or {}
    for key, errs in (("identified model", de.get("before")), ("extended model", de.get("after")),
                      ("held out: nominal", ho.get("nominal")),
                      ("held out: extended", ho.get("extended"))):
        if not errs:
            continue
        cols[key] = {
            "E error [V]": (errs.get("E") or {}).get("error"),
            "no-vibration boundary error [V]": errs["no_vibration_above"]["error"],
            "co-existence voltages mismatched": errs["coexistence_voltages"]["mismatched"],
            "regime agreement [-]": errs["regime_agreement"],
            "RMS omega_max [rad/s]": errs["rms_omega_max"],
            "RMS omega_min [rad/s]": errs["rms_omega_min"],
            "RMS period [s]": errs["rms_period"],
        }
    return pd.DataFrame(cols)


def _tests_table(doc: Mapping[str, Any]) -> pd.DataFrame:
    return pd.DataFrame([{
        "candidate": t["candidate"], "against": t["against"],
        "held-out gain [-]": t["statistic"]["held_out_gain"],
        "Wilcoxon p": t["statistic"]["wilcoxon_p"],
        "signature": "yes" if t["signature"] else "no", "note": t["signature_note"],
        "significant": "yes" if t["significant"] else "no"} for t in doc["tests"]])


def report_section(documents: Mapping[str, tuple[Mapping[str, Any], Mapping[str, str]]]):
    """The report's "What the model gets wrong" section: per condition the verdict in a
    sentence, the evidence of the winning candidate, the diagram before and after, the tests
    and the errors."""
    from .report.html import Section, details, figure_html, html_table, paragraph

    blocks = [paragraph(
        "Where the identified model disagrees with the measurements, and why. Each candidate "
        "cause (friction varying with the lower disc's angle, frictional memory, dwell-time "
        "stiction, thermal drift of the oil, string damping) extends the model by the terms "
        "its physics predicts; each extension is scored by how much better it predicts runs "
        "it was not fitted on (cross-validation across runs, Wilcoxon test over the runs, "
        "level alpha per test). Forward selection names a cause only when its held-out gain is "
        "significant and its signature holds; generic terms then test for structure that "
        "remains. The extended model is simulated on the logged voltages and analysed like "
        "the experiment (before: the identified model).")]
    rows = [{"condition": c, "verdict": ", ".join(doc["verdict"]), "summary": doc["summary"]}
            for c, (doc, _) in documents.items()]
    if rows:
        blocks.append(html_table(pd.DataFrame(rows), caption="Verdict per condition"))
    subsections = []
    for c, (doc, figs) in documents.items():
        sub = [paragraph(doc["summary"]),
               figure_html(figs["evidence"], caption="Evidence: the nominal model's residual "
                           "structure that the named (or strongest) candidate explains, and "
                           "the break-away torque against the preceding stick time.",
                           alt=f"evidence, {c}"),
               figure_html(figs["diagram"], caption="Bifurcation diagram before (identified "
                           "model, path following: lines) and after (extended model, simulated "
                           "sweeps: dots) over the experiment (circles, crosses).",
                           alt=f"diagram before and after, {c}"),
               figure_html(figs["timeseries"], caption="Time series: measured lower-disc "
                           "velocity and the models' simulations of the same logged voltage.",
                           alt=f"time series, {c}")]
        errors = _errors_table(doc)
        if not errors.empty:
            sub.append(html_table(errors, index=True, caption="Errors against the experiment "
                                  "(simulated steady-state runs through the experiment's "
                                  "analysis); held out: fitted on the identification runs only"))
        sub.append(details("Tests of the forward selection", html_table(_tests_table(doc))))
        if doc.get("held"):
            held = pd.DataFrame([{"parameter": n, **e} for n, e in doc["held"].items()])
            sub.append(html_table(held, caption="Held in every fit (not determined by these "
                                  "data): value, source and reason"))
        skipped = [f"{k}: {v['reason']}" for k, v in (doc.get("simulations") or {}).items()
                   if not v.get("simulated") and v.get("reason")
                   and v["reason"] != "simulate is off"]
        if skipped:
            sub.append(paragraph("Not simulated: " + "; ".join(skipped) + "."))
        if doc.get("extension"):
            ext = pd.DataFrame([{"cause": n, "parameter": k, "value": v,
                                 "standard error": p.get(k + "_se"),
                                 "unit": doc["extension_units"][n].get(k, "")}
                                for n, p in doc["extension"].items() for k, v in p.items()
                                if not k.endswith("_se")])
            sub.append(html_table(ext, caption="Fitted extension"))
        subsections.append(Section(title=c, blocks=tuple(sub), anchor=f"discrepancy-{c}"))
    return Section(title="What the model gets wrong", blocks=tuple(blocks),
                   subsections=tuple(subsections), anchor="discrepancy")
