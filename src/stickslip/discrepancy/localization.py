"""Where the unexplained lives: when the generic terms find structure that no candidate
explains (verdict ``unexplained``, or ``residual_structure`` after named causes), which
equation, which phase of the stick-slip cycle and which measured signal it follows, and the
part of the rig that could make it (:func:`locate`). A hint for where to look, not a verdict:
an effect outside the candidates (motor dynamics, gear backlash) has no name here.

Everything compares the **base model** of the generic test (the nominal model, or the nominal
model with the named causes: :attr:`Diagnosis.extended`) with the **generic model** (base plus
the generic terms), in the fits' weighted residuals (each block divided by the nominal fit's
RMS residual in it, so that blocks compare). Whether there is anything to locate is held-out
(the selection's tests); where it lives is read from the **in-sample** residuals of both
models fitted on every run: held-out sums of squares are dominated by the runs the others
cannot predict (the only run in one direction leaves a level undetermined in its fold, and
its held-out error is then thousands of times its in-sample one), which says nothing about
where the discrepancy is. The generic terms' own over-fit spreads thinly over every row.

Which equation
--------------
Per block (:data:`~stickslip.discrepancy.observations.BLOCKS`): the generic terms' held-out
gain and Wilcoxon p over the test units, the selection's own test
(:func:`stickslip.discrepancy.selection.held_out_test`, p times 3 for the three blocks, as
there), and the block's **share of the improvement**: the drop of the sum of squares from the
base to the generic model in the block over the drop in all blocks (the part of the base
model's residual that a flexible model removes, its excess). The equation named is the block
of the largest share among those with at least :data:`MIN_ROWS` equations whose own held-out
test is significant (``p < alpha``, gain ``> min_gain``).

Which phase of the cycle
------------------------
Each equation gets one phase (:func:`classify_phases`) from the samples of its window (``m``
samples, first ``i0``, last ``i1``), the lower disc's stick mask, both discs' speeds and the
logged voltage; a window that meets several definitions takes the first in :data:`PHASES`:

``voltage_step``       the logged voltage changes by at least :data:`STEP_MIN_V` inside the
                       window or less than half a window before ``i0`` (a response to a step
                       outlasts its sample); a run's first sample is a step from 0 when its
                       voltage is not 0 (the motor is off between runs)
``reversal``           ``omega_u`` or ``omega_l`` changes sign, from beyond ``+v`` to beyond
                       ``-v`` (``v``: :data:`REVERSAL_FRACTION` of its 95th percentile of
                       ``|omega|`` over the condition, so that noise at rest is no reversal),
                       inside the window or the window before it
``breakaway``          a break-away of the lower disc (the last sample of a stick phase that
                       slip follows) inside the window or less than one window before ``i0``
``approach_to_stick``  a stick phase of the lower disc (not a run's first) starts inside the
                       window or less than one window after ``i1``
``stick``              the lower disc is at rest on more than half of the window's samples
                       (upper equations only: the lower disc's windows lie in slip)
``slip``               any other window

A break-away equation (one sample ``b``) is ``voltage_step`` when the voltage stepped less than
a window before ``b``, else ``breakaway``. Per block and phase (:func:`phase_table`): the number
of equations, the base model's residual RMS in the phase over the block's, the phase's
share of the rows and of the block's improvement (drop of the squares, base to generic;
negative where the generic model fits worse), and their ratio, the **lift**. The
phase named has at least :data:`MIN_PHASE_ROWS` equations, at least :data:`MIN_PHASE_SHARE` of
the improvement and the largest lift, at least :data:`LIFT_MIN`; else the improvement is spread
over the cycle and no phase is named.

Which signal the residual follows
---------------------------------
Per block and signal of :data:`SIGNALS` (:func:`partial_r2`): the fraction of the base model's
**in-sample** residual sum of squares in the block, after the block's own columns of the model,
that one more column would remove: the signal's weak-form integral ``int x phi`` over each
window (``du/dt``, ``alpha_dot`` by parts, as the design has them), or at a break-away its value
at the break-away sample (rates: the change over the window before it). A signal that is
already a column of the block (within rounding) has none (``None``), nor has the signal that
scales the block (:data:`RIGHT_HAND_SIDE`: ``u`` in the upper equation, ``alpha`` in the
lower and the break-away ones). The signal named is the located block's largest, when at least
:data:`R2_MIN`.

Where to look
-------------
:func:`rig_part` maps (equation, phase, signal) to a part of the rig (:data:`RIG_PARTS`), first
rule first: a voltage step or ``u``, ``du/dt`` -> the motor; a reversal -> the encoders,
sampling or backlash in the drive; the time in the run -> a drift; ``alpha``, ``alpha_dot`` ->
the string; the lower disc's or the break-away equations -> the brake and the lower friction;
the upper equation while the lower disc sticks, breaks away or comes to rest -> the string;
the rest of the upper equation -> the motor (with its gearbox and the upper disc's bearing).

Cannot decide
-------------
The location says so, with the reason, and never raises: the generic test was not run or is
not significant (:func:`locate` with ``require_significance``), no block has
:data:`MIN_ROWS` equations or a significant own test; a phase the data do not have (no voltage
step, no break-away, no reversal) is listed under ``absent`` with the reason, and an undecided
phase or signal leaves ``phase`` / ``signal`` ``None`` with ``phase_reason`` /
``signal_reason``.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.linalg import qr

from ..signals import intervals
from ..weakform import window_length
from .candidates import CANDIDATES, UNEXPLAINED
from .observations import BLOCKS, EquationBlock, Observations
from .selection import Diagnosis, Test, held_out_test

log = logging.getLogger(__name__)
FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: The phases of the cycle, first rule first (module docstring).
PHASES: tuple[str, ...] = ("voltage_step", "reversal", "breakaway", "approach_to_stick",
                           "stick", "slip")
#: Each phase in a sentence.
PHASE_TEXT: dict[str, str] = {
    "voltage_step": "at voltage steps", "reversal": "at speed reversals",
    "breakaway": "just after break-aways", "approach_to_stick": "just before the lower disc "
    "sticks", "stick": "while the lower disc sticks", "slip": "in slip"}
#: The measured signals the residual is held against: name -> (unit, meaning).
SIGNALS: dict[str, tuple[str, str]] = {
    "u": ("V", "the logged voltage"),
    "u_dot": ("V/s", "its rate du/dt"),
    "omega_u": ("rad/s", "the upper disc's speed"),
    "omega_l": ("rad/s", "the lower disc's speed"),
    "alpha": ("rad", "the string's twist theta_l - theta_u"),
    "alpha_dot": ("rad/s", "the twist rate"),
    "cos_theta_l": ("-", "cos of the lower disc's angle"),
    "sin_theta_l": ("-", "sin of the lower disc's angle"),
    "omega_u2": ("rad^2/s^2", "omega_u |omega_u|"),
    "omega_l2": ("rad^2/s^2", "omega_l |omega_l|"),
    "t_run": ("s", "the time in the run"),
}
#: Each signal in a sentence.
SIGNAL_TEXT: dict[str, str] = {
    "u": "the voltage u", "u_dot": "du/dt", "omega_u": "omega_u", "omega_l": "omega_l",
    "alpha": "the twist alpha", "alpha_dot": "the twist rate alpha_dot",
    "cos_theta_l": "cos theta_l", "sin_theta_l": "sin theta_l",
    "omega_u2": "omega_u^2", "omega_l2": "omega_l^2", "t_run": "the time in the run"}
#: Each block in a sentence.
BLOCK_TEXT: dict[str, str] = {"upper": "the upper disc's equation",
                              "lower": "the lower disc's equation in slip",
                              "breakaway": "the break-away equations"}
#: Parts of the rig to look at (:func:`rig_part`).
RIG_PARTS: dict[str, str] = {
    "motor": "the motor, amplifier and gearbox",
    "string": "the string (its stiffness, damping and clamps)",
    "lower_friction": "the brake and the lower disc's friction contact",
    "sensing": "the encoders and the sampling, or backlash in the drive",
    "drift": "what drifts during a run (warming of the motor, the oil or the brake)",
}

#: The signal each block's equations are scaled by, left out of its partial R^2: the upper
#: equation's right-hand side is ``k_m u`` (``k_m`` known carries the scale), the lower and
#: break-away equations are fitted divided by ``k_theta`` (a residual in twist), so that a free
#: coefficient of that signal would explain every residual by shrinking every other one.
RIGHT_HAND_SIDE: dict[str, str] = {"upper": "u", "lower": "alpha", "breakaway": "alpha"}
#: Smallest change of the logged voltage between two samples that is a step [V] (smaller
#: ones are noise or the quantisation of a held voltage).
STEP_MIN_V = 0.1
#: A speed reverses when it goes beyond +-this fraction of its 95th percentile of |omega|.
REVERSAL_FRACTION = 0.05
#: Fewest equations of a block that can be located in; of a phase that can be named (windows
#: overlap by half: 10 rows are about 5 independent windows).
MIN_ROWS = 20
MIN_PHASE_ROWS = 10
#: A phase is named with at least this share of the block's improvement ...
MIN_PHASE_SHARE = 0.1
#: ... and this ratio of its share of the improvement to its share of the rows.
LIFT_MIN = 2.0
#: Smallest partial R^2 for which a signal is named.
R2_MIN = 0.1
#: A signal whose column, after the block's own, keeps less than this fraction of its norm is
#: already in the model.
IN_MODEL = 1e-6


# -- phases of the cycle -----------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Events:
    """Per-sample events of a condition (global sample indices, :class:`Observations`):
    ``steps`` (first sample at a new voltage), ``breakaways`` (last sample of a stick phase
    that slip follows), ``stick_starts`` (first sample of a stick phase, not a run's first),
    ``rest`` (the lower disc's stick mask), ``reversal`` (samples where a speed has just
    crossed from beyond one threshold to beyond the other), ``window`` (samples per window of
    each sample's run)."""

    steps: IntArray
    breakaways: IntArray
    stick_starts: IntArray
    rest: npt.NDArray[np.bool_]
    reversal: IntArray
    window: IntArray


def _reversals(omega: FloatArray, first: IntArray) -> list[int]:
    """Samples where ``omega`` reaches beyond ``-+v`` after being beyond ``+-v`` (within a
    run; ``v``: :data:`REVERSAL_FRACTION` of the 95th percentile of ``|omega|``)."""
    scale = float(np.percentile(np.abs(omega), 95)) if omega.size else 0.0
    v = REVERSAL_FRACTION * scale
    if v <= 0:
        return []
    out = []
    bounds = list(first) + [omega.size]
    for i0, i1 in zip(bounds[:-1], bounds[1:], strict=True):
        side = np.where(omega[i0:i1] > v, 1, np.where(omega[i0:i1] < -v, -1, 0))
        k = np.flatnonzero(side)
        flips = k[1:][side[k[1:]] != side[k[:-1]]]
        out += list(i0 + flips)
    return out


def events(obs: Observations, window_s: float) -> Events:
    """The events of :func:`classify_phases` (module docstring), from the observations'
    samples."""
    steps, breaks, starts, window = [], [], [], []
    for k, r in enumerate(obs.runs):
        i0 = int(obs.first[k])
        du = np.abs(np.diff(r.u))
        steps += list(i0 + 1 + np.flatnonzero(du >= STEP_MIN_V))
        if r.u.size and abs(r.u[0]) >= STEP_MIN_V:
            steps.append(i0)  # from 0: the motor is off between runs
        for s0, s1 in intervals(r.rest_l):
            if s1 < len(r.t):
                breaks.append(i0 + s1 - 1)
            if s0 > 0:
                starts.append(i0 + s0)
        window.append(np.full(len(r.t), window_length(r, window_s), np.int64))
    rest = (np.concatenate([r.rest_l for r in obs.runs]) if obs.runs
            else np.zeros(0, bool))
    rev = sorted(_reversals(obs.omega_u, obs.first) + _reversals(obs.omega_l, obs.first))

    def arr(x: Sequence[int]) -> IntArray:
        return np.unique(np.asarray(x, np.int64))

    return Events(arr(steps), arr(breaks), arr(starts), rest.astype(bool), arr(rev),
                  np.concatenate(window) if window else np.zeros(0, np.int64))


def _any_in(points: IntArray, lo: IntArray, hi: IntArray) -> npt.NDArray[np.bool_]:
    """Per interval ``[lo, hi]``: whether any of the sorted ``points`` lies in it."""
    return np.searchsorted(points, hi, side="right") > np.searchsorted(points, lo, side="left")


def window_spans(block: EquationBlock) -> tuple[IntArray, IntArray]:
    """First and last sample (global indices) of each window of a block of windows."""
    if block.size == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    sizes = np.diff(np.append(block.starts, block.sample.size))
    return block.sample[block.starts], block.sample[block.starts + sizes - 1]


def classify_windows(i0: IntArray, i1: IntArray, ev: Events) -> npt.NDArray[np.str_]:
    """The phase of each window ``[i0, i1]`` (module docstring; first rule of :data:`PHASES`
    first)."""
    m = i1 - i0 + 1
    cum = np.concatenate([[0], np.cumsum(ev.rest)])
    rest_share = (cum[i1 + 1] - cum[i0]) / np.maximum(m, 1)
    rules = [
        ("voltage_step", _any_in(ev.steps, i0 - m // 2, i1)),
        ("reversal", _any_in(ev.reversal, i0 - m, i1)),
        ("breakaway", _any_in(ev.breakaways, i0 - m, i1)),
        ("approach_to_stick", _any_in(ev.stick_starts, i0, i1 + m)),
        ("stick", rest_share > 0.5),
    ]
    out = np.full(i0.size, "slip", dtype=object)
    for name, hit in reversed(rules):  # the first rule written last wins
        out[hit] = name
    return out.astype(str)


def classify_breakaways(samples: IntArray, ev: Events) -> npt.NDArray[np.str_]:
    """The phase of each break-away equation at ``samples``: ``voltage_step`` when the voltage
    stepped less than a window before it, else ``breakaway``."""
    m = ev.window[samples] if samples.size else np.zeros(0, np.int64)
    hit = _any_in(ev.steps, samples - m + 1, samples)
    return np.where(hit, "voltage_step", "breakaway").astype(str)


def classify_phases(obs: Observations, window_s: float) -> dict[str, npt.NDArray[np.str_]]:
    """Per block, the phase of each equation (module docstring)."""
    ev = events(obs, window_s)
    out = {b: classify_windows(*window_spans(getattr(obs, b)), ev) for b in ("upper", "lower")}
    out["breakaway"] = classify_breakaways(obs.breakaway_sample, ev)
    return out


def absent_phases(obs: Observations, window_s: float) -> dict[str, str]:
    """The phases these data cannot show, with the reason."""
    ev = events(obs, window_s)
    out = {}
    if ev.steps.size == 0:
        out["voltage_step"] = "no step of the logged voltage in any run"
    if ev.breakaways.size == 0:
        out["breakaway"] = "no break-away of the lower disc in any run"
    if ev.stick_starts.size == 0:
        out["approach_to_stick"] = "the lower disc never comes to rest after moving"
    if ev.reversal.size == 0:
        out["reversal"] = "neither disc's speed reverses within a run"
    if not ev.rest.any():
        out["stick"] = "the lower disc never sticks"
    return out


# -- which signal ------------------------------------------------------------------------------
def signal_columns(obs: Observations, window_s: float) -> dict[str, dict[str, FloatArray]]:
    """Per block and signal of :data:`SIGNALS`, its column (module docstring)."""
    t_run = obs.t - obs.t[obs.first[obs.run_of_sample]] if obs.t.size else obs.t
    per_sample = {
        "u": obs.u, "omega_u": obs.omega_u, "omega_l": obs.omega_l, "alpha": obs.alpha,
        "cos_theta_l": np.cos(obs.theta_l), "sin_theta_l": np.sin(obs.theta_l),
        "omega_u2": obs.omega_u * np.abs(obs.omega_u),
        "omega_l2": obs.omega_l * np.abs(obs.omega_l), "t_run": t_run}
    out: dict[str, dict[str, FloatArray]] = {}
    for b in ("upper", "lower"):
        blk = getattr(obs, b)
        cols = {n: blk.integral(x) for n, x in per_sample.items()}
        cols["u_dot"], cols["alpha_dot"] = blk.fixed["_u_dot"], blk.fixed["_alpha_dot"]
        out[b] = {n: cols[n] for n in SIGNALS}
    idx = obs.breakaway_sample
    ev_window = events(obs, window_s).window
    back = np.zeros(0, np.int64)
    if idx.size:  # the sample a window before, within the run
        run_first = obs.first[obs.run_of_sample[idx]]
        back = np.maximum(idx - ev_window[idx] + 1, run_first)
    span = np.maximum(obs.t[idx] - obs.t[back], 1e-12) if idx.size else np.zeros(0)
    cols = {n: x[idx] for n, x in per_sample.items()}
    cols["u_dot"] = (obs.u[idx] - obs.u[back]) / span
    cols["alpha_dot"] = (obs.alpha[idx] - obs.alpha[back]) / span
    out["breakaway"] = {n: np.asarray(cols[n], float) for n in SIGNALS}
    return out


def partial_r2(residual: FloatArray, model_columns: FloatArray,
               signals: Mapping[str, FloatArray]) -> dict[str, float | None]:
    """Per signal, the fraction of ``residual``'s sum of squares (after ``model_columns``) that
    one more column, the signal, removes; ``None`` for a signal already among the columns (or
    a residual with nothing left)."""
    X = model_columns[:, np.linalg.norm(model_columns, axis=0) > 0]
    scale = np.linalg.norm(X, axis=0)
    if X.shape[1] and X.shape[0] > X.shape[1]:
        Q, R, _ = qr(X / scale, mode="economic", pivoting=True)
        d = np.abs(np.diag(R))
        Q = Q[:, :int(np.sum(d > 1e-10 * d[0]))]
    else:
        Q = np.zeros((residual.size, 0))

    def after(v: FloatArray) -> FloatArray:
        return v - Q @ (Q.T @ v)

    r = after(residual)
    rr = float(r @ r)
    out: dict[str, float | None] = {}
    for name, s in signals.items():
        s_perp = after(np.asarray(s, float))
        ns = float(np.linalg.norm(s_perp))
        if rr <= 0 or ns <= IN_MODEL * float(np.linalg.norm(s)) or residual.size < 3:
            out[name] = None
            continue
        out[name] = float((r @ s_perp) ** 2 / (rr * ns**2))
    return out


# -- the location ------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Location:
    """Where the unexplained discrepancy of a :class:`Diagnosis` lives (module docstring).

    ``decided``: whether an equation was located (``reason`` says why not); ``equation``,
    ``phase``, ``signal`` (with ``signal_r2``): what was named, each ``None`` when it cannot be
    decided (``phase_reason``, ``signal_reason``); ``rig_part``: a key of :data:`RIG_PARTS`;
    ``sentence``: all of it in plain language. ``blocks`` (per block), ``phases`` (per block and
    phase), ``signals`` (per block and signal) hold the numbers; ``absent`` the phases these
    data cannot show; ``row_phases`` the phase of every equation (not in the document: the
    evidence table has it)."""

    decided: bool
    reason: str
    against: str = ""
    generic: dict[str, Any] = field(default_factory=dict)
    equation: str | None = None
    phase: str | None = None
    phase_reason: str = ""
    signal: str | None = None
    signal_r2: float | None = None
    signal_reason: str = ""
    rig_part: str | None = None
    sentence: str = ""
    blocks: dict[str, dict[str, Any]] = field(default_factory=dict)
    phases: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)
    signals: dict[str, dict[str, float | None]] = field(default_factory=dict)
    absent: dict[str, str] = field(default_factory=dict)
    row_phases: dict[str, npt.NDArray[np.str_]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The ``location`` entry of ``discrepancy.json`` (``config/README.md``)."""
        out = {n: getattr(self, n) for n in self.__slots__ if n != "row_phases"}
        out["look_at"] = RIG_PARTS.get(self.rig_part or "", None)
        out["residuals"] = {"tests": "held-out", "shares": "in-sample", "phases": "in-sample",
                            "signals": "in-sample, after the block's model columns"}
        return out


def phase_table(phases: npt.NDArray[np.str_], base: FloatArray, generic: FloatArray
                ) -> dict[str, dict[str, Any]]:
    """Per phase present among ``phases`` (one per row), from the base and generic models'
    held-out residuals of the rows: ``equations``, ``rms_ratio`` (base residual RMS in the
    phase over the block's), ``row_share``, ``improvement_share`` (of the block's drop of the
    squares, ``None`` when the block's drop is not positive) and ``lift`` (their ratio)."""
    n = phases.size
    ms = float(np.mean(base**2)) if n else 0.0
    drop = base**2 - generic**2
    total = float(np.sum(drop))
    out: dict[str, dict[str, Any]] = {}
    for p in PHASES:
        sel = phases == p
        k = int(sel.sum())
        if not k:
            continue
        share = float(np.sum(drop[sel])) / total if total > 0 else None
        row_share = k / n
        out[p] = {"equations": k,
                  "rms_ratio": float(np.sqrt(np.mean(base[sel] ** 2) / ms)) if ms > 0 else None,
                  "row_share": row_share, "improvement_share": share,
                  "lift": share / row_share if share is not None else None}
    return out


def name_phase(table: Mapping[str, Mapping[str, Any]]) -> tuple[str | None, str]:
    """The phase of a block's :func:`phase_table` that holds the improvement (module
    docstring), or ``None`` and why."""
    if not table:
        return None, "the block has no equations"
    if all(e["improvement_share"] is None for e in table.values()):
        return None, "the generic terms do not improve the block's held-out prediction"
    ok = {p: e for p, e in table.items() if e["equations"] >= MIN_PHASE_ROWS
          and e["improvement_share"] is not None and e["improvement_share"] >= MIN_PHASE_SHARE}
    if not ok:
        return None, (f"no phase with at least {MIN_PHASE_ROWS} equations holds "
                      f"{MIN_PHASE_SHARE:.0%} of the improvement")
    best = max(ok, key=lambda p: ok[p]["lift"])
    e = ok[best]
    if e["lift"] < LIFT_MIN:
        return None, (f"no phase holds a share of the improvement {LIFT_MIN:g} times its share "
                      f"of the equations; largest: {best}, {e['improvement_share']:.0%} of the "
                      f"improvement on {e['row_share']:.0%} of the equations")
    return best, ""


def rig_part(equation: str | None, phase: str | None, signal: str | None) -> str | None:
    """The part of the rig to look at for a discrepancy in ``equation`` during ``phase``
    following ``signal`` (module docstring; a key of :data:`RIG_PARTS`), ``None`` without an
    equation."""
    if equation is None:
        return None
    if signal in ("u", "u_dot") or phase == "voltage_step":
        return "motor"
    if phase == "reversal":
        return "sensing"
    if signal == "t_run":
        return "drift"
    if signal in ("alpha", "alpha_dot"):
        return "string"
    if equation in ("lower", "breakaway"):
        return "lower_friction"
    if phase in ("stick", "breakaway", "approach_to_stick"):
        return "string"
    return "motor"


def _undecided(reason: str, **kw: Any) -> Location:
    return Location(False, reason, sentence="Where the unexplained discrepancy lives cannot be "
                    f"decided: {reason}.", **kw)


def _generic_test(d: Diagnosis) -> Test | None:
    return next((t for t in reversed(d.tests) if t.candidate == "generic"), None)


def locate(d: Diagnosis, *, require_significance: bool = True) -> Location:
    """Where the structure the generic terms find in ``d`` lives (module docstring).

    With ``require_significance`` (the default, as :func:`~stickslip.discrepancy.analyse`
    calls it) only a significant generic test is located, and only in a block whose own test
    is significant; without, any :class:`Diagnosis` with a generic test is (the block of the
    largest share of the improvement), and ``reason`` says the test was not significant."""
    st, fitter, obs = d.settings, d.fitter, d.fitter.obs
    row_phases = classify_phases(obs, st.window_s)
    absent = absent_phases(obs, st.window_s)
    g = _generic_test(d)
    if g is None:
        return _undecided("the generic test was not run (discrepancy.generic is off)",
                          absent=absent, row_phases=row_phases)
    generic = {"held_out_gain": g.gain, "wilcoxon_p": g.p_value, "significant": g.significant}
    if require_significance and not g.significant:
        return _undecided(f"the generic terms are not significant (held-out gain "
                          f"{g.gain:.1%}, p = {g.p_value:.2g}): there is nothing unexplained "
                          "to locate", against=g.base, generic=generic, absent=absent,
                          row_phases=row_phases)
    base_rows, gen_rows = d.extended.residuals, g.fit.residuals  # in-sample: docstring
    drops = {b: float(np.sum(base_rows[b] ** 2 - gen_rows[b] ** 2)) for b in BLOCKS}
    total = sum(drops.values())
    blocks: dict[str, dict[str, Any]] = {}
    for k, b in enumerate(BLOCKS):
        n = getattr(obs, b).size
        gain, p = held_out_test(d.extended_held_out[:, k], g.held_out[:, k]) if n else (0.0, 1.0)
        p = min(1.0, p * len(BLOCKS))
        blocks[b] = {"equations": n, "held_out_gain": gain, "wilcoxon_p": p,
                     "significant": bool(p < st.alpha and gain > st.min_gain),
                     "improvement_share": drops[b] / total if total > 0 else None}
    phases = {b: phase_table(row_phases[b], base_rows[b], gen_rows[b]) for b in BLOCKS}
    _, Aw, _, _, sizes, _, _ = fitter.system(d.extended.model, d.extended.nl)
    edges = np.concatenate([[0], np.cumsum(sizes)])
    columns = signal_columns(obs, st.window_s)
    signals = {b: partial_r2(base_rows[b], Aw[edges[k]:edges[k + 1]],
                             {n: c for n, c in columns[b].items() if n != RIGHT_HAND_SIDE[b]})
               for k, b in enumerate(BLOCKS)}
    for b in BLOCKS:  # (in the order of SIGNALS)
        signals[b] = {n: signals[b].get(n) for n in SIGNALS}
    common = {"against": g.base, "generic": generic, "blocks": blocks, "phases": phases,
              "signals": signals, "absent": absent, "row_phases": row_phases}
    eligible = {b: e for b, e in blocks.items() if e["equations"] >= MIN_ROWS
                and e["improvement_share"] is not None and e["improvement_share"] > 0
                and (e["significant"] or not require_significance)}
    if not eligible:
        few = [b for b, e in blocks.items() if e["equations"] < MIN_ROWS]
        why = ("the generic terms gain significantly in no block with at least "
               f"{MIN_ROWS} equations" if total > 0 else
               "the generic terms do not improve the held-out prediction")
        if few:
            why += f" (fewer than {MIN_ROWS} equations: {', '.join(few)})"
        return _undecided(why, **common)
    equation = max(eligible, key=lambda b: eligible[b]["improvement_share"])
    phase, phase_reason = name_phase(phases[equation])
    scores = {s: v for s, v in signals[equation].items() if v is not None}
    signal, r2, signal_reason = None, None, ""
    if not scores:
        signal_reason = "no signal is left outside the block's model columns"
    else:
        best = max(scores, key=scores.get)
        r2 = scores[best]
        if r2 >= R2_MIN:
            signal = best
        else:
            signal_reason = (f"no signal explains {R2_MIN:.0%} of the residual; largest: "
                             f"{best}, partial R^2 {r2:.2f}")
    part = rig_part(equation, phase, signal)
    reason = "" if g.significant else (f"the generic terms are not significant (p = "
                                       f"{g.p_value:.2g}): located anyway")
    loc = Location(True, reason, equation=equation, phase=phase, phase_reason=phase_reason,
                   signal=signal, signal_r2=r2 if signal else None,
                   signal_reason=signal_reason, rig_part=part, **common)
    sentence = location_sentence(loc, d.verdict)
    log.info("%s: %s", d.condition, sentence)
    return replace(loc, sentence=sentence)


def location_sentence(loc: Location, verdict: Sequence[str]) -> str:
    """The location in plain language: where, when, following what, and where to look."""
    if not loc.decided or loc.equation is None:
        return loc.sentence
    causes = [v for v in verdict if v in CANDIDATES]
    if not loc.generic.get("significant"):
        subject = "The structure the generic terms find (not significant)"
    elif causes or list(verdict) != [UNEXPLAINED]:
        subject = "The structure that remains after " + " and ".join(causes or ["the model"])
    else:
        subject = "The unexplained discrepancy"
    e = loc.blocks[loc.equation]
    text = (f"{subject} lives in {BLOCK_TEXT[loc.equation]} ({e['improvement_share']:.0%} of "
            f"what the generic terms remove; their held-out gain there "
            f"{e['held_out_gain']:.0%})")
    if loc.phase is not None:
        p = loc.phases[loc.equation][loc.phase]
        text += (f", {PHASE_TEXT[loc.phase]} ({p['equations']} of {e['equations']} equations; "
                 f"residual RMS {p['rms_ratio']:.1f}x the block's; "
                 f"{p['improvement_share']:.0%} of its improvement)")
    else:
        text += f", not in one phase of the cycle ({loc.phase_reason})"
    if loc.signal is not None:
        text += f", following {SIGNAL_TEXT[loc.signal]} (partial R^2 {loc.signal_r2:.2f})"
    else:
        text += f", following no single signal ({loc.signal_reason})"
    text += f": look at {RIG_PARTS[loc.rig_part]}" if loc.rig_part else ""
    return text + " (a hint from where the residual lives, not a verdict)."
