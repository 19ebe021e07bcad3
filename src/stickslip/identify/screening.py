"""Whether a condition can support the fit (:func:`screen_condition`), and which conditions
may share the drive side's parameters (:func:`consistency`): the isolation of one condition's
problems from the others' estimates."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..logs import Condition
from ..model import UNITS
from ..weakform import window_length, window_spans
from .equation_error import EquationErrorFit, fit_equation_error
from .prepare import Prepared
from .settings import UPPER_NAMES, IdentificationSettings

#: Fewest weak-form windows per disc with which a condition can support the fit: several per
#: parameter of each disc's equation (six for the upper disc).
MIN_WINDOWS = 30
#: Fewest encoder counts the angle of a disc must span in some run for the disc to have moved
#: (a quiet encoder dithers by one count; noise on a disconnected one by a few).
MIN_MOTION_COUNTS = 20
#: Smallest share of the variation of the motor torque across the upper disc's windows that a
#: condition's own weak-form fit must explain (a real set-up explains well over 90 %).
MIN_R2_UPPER = 0.5
#: Level of the consistency test of the shared parameters (Bonferroni over the parameters).
CONSISTENCY_ALPHA = 1e-3
#: Smallest relative difference of a shared parameter that the consistency test counts
#: (see :func:`consistency`).
CONSISTENCY_MARGIN = 0.01


@dataclass(frozen=True, slots=True)
class Screening:
    """Can a condition support the fit, and what its own weak-form fit says.

    ``problems``: why the condition cannot be identified at all (empty if it can);
    ``windows_upper``, ``windows_lower``: weak-form windows per disc; ``motion_counts``: per
    disc, the largest span of its angle in any run [encoder counts]; ``solo``: stage 1 fitted
    to this condition alone (every parameter per condition), None when not usable.
    """

    condition: str
    problems: tuple[str, ...]
    windows_upper: int
    windows_lower: int
    motion_counts: dict[str, float]
    solo: EquationErrorFit | None = None

    @property
    def usable(self) -> bool:
        return not self.problems

    def to_dict(self) -> dict[str, object]:
        return {"usable": self.usable, "problems": list(self.problems),
                "weak_form_windows": {"upper": self.windows_upper, "lower": self.windows_lower},
                "motion_counts": self.motion_counts,
                "r2_upper": self.solo.r2_upper[0] if self.solo else None}


def screen_condition(condition: Condition, prepared: Sequence[Prepared],
                     settings: IdentificationSettings,
                     defaults: Mapping[str, float] | None = None) -> Screening:
    """Whether one condition can support the fit (the isolation of its problems): its discs
    move, they slip long enough for the weak form, and its own fit is physical and explains
    the motor torque."""
    known = {k: float(v) for k, v in condition.info.known.items()}
    problems: list[str] = []
    if not set(known) & (set(UNITS) - {"omega_sl", "delta_sl"}):
        problems.append("`known` in condition.yaml fixes no torque/inertia scale (e.g. k_m)")
    motion, windows = {}, {"upper": 0, "lower": 0}

    def too_few(disc: str) -> str:
        return (f"no slip phases of the {disc} disc long enough for the weak form: "
                f"{windows[disc]} windows of {settings.window_s} s, at least {MIN_WINDOWS} "
                "needed")

    for disc in ("upper", "lower"):
        spans = [float(np.ptp(r.theta_u if disc == "upper" else r.theta_l))
                 / (r.quantum_u if disc == "upper" else r.quantum_l) for r in prepared]
        motion[disc] = max(spans, default=0.0)
        if motion[disc] < MIN_MOTION_COUNTS:
            problems.append(
                f"no motion: the {disc} disc's angle never spans more than "
                f"{motion[disc]:.0f} encoder counts in any run ({MIN_MOTION_COUNTS} needed); "
                "the logs hold noise, not rotation (disconnected encoder, motor off?)")
    if not problems:
        windows["lower"] = sum(window_spans(r, "lower", window_length(r, settings.window_s)
                                            )[1].size for r in prepared)
        if windows["lower"] < MIN_WINDOWS:
            problems.append(too_few("lower"))
    if problems:
        return Screening(condition.id, tuple(problems), windows["upper"], windows["lower"],
                         motion)
    alone = dataclasses.replace(settings, shared=())
    try:
        solo = fit_equation_error(prepared, [condition.id], [known], alone, defaults=defaults,
                                  bootstrap=min(settings.bootstrap, 200), upper_only=True)
    except (ValueError, np.linalg.LinAlgError) as err:
        problems.append(f"its own weak-form fit fails: {err}")
        return Screening(condition.id, tuple(problems), windows["upper"], windows["lower"],
                         motion)
    windows["upper"] = solo.n_windows_upper
    if windows["upper"] < MIN_WINDOWS:
        problems.append(too_few("upper"))
    v = solo.values[0]
    bad = [f"{n} = {v[n]:.3g}" for n in ("J_u", "k_theta") if not v[n] > 0]
    if bad:
        problems.append("its own weak-form fit is not physical (" + ", ".join(bad) + "): the "
                        "logs do not follow the model's equations of motion")
    if solo.unresolved[0]:
        problems.append(solo.unresolved[0][0])
    r2 = solo.r2_upper[0]
    if np.isfinite(r2) and r2 < MIN_R2_UPPER:
        problems.append(f"its own fit explains only {max(r2, 0.0):.0%} of the variation of the "
                        f"motor torque across the upper disc's windows ({MIN_R2_UPPER:.0%} "
                        "needed): the angles do not respond to the voltage as a driven disc "
                        "does")
    return Screening(condition.id, tuple(problems), windows["upper"], windows["lower"], motion,
                     None if problems else solo)


def consistency(screenings: Sequence[Screening], shared: Sequence[str],
                alpha: float = CONSISTENCY_ALPHA, margin: float = CONSISTENCY_MARGIN
                ) -> tuple[list[str], dict[str, str]]:
    """Which conditions may share the ``shared`` parameters of the drive side (the upper
    disc and the string: the same hardware in every condition, which changes the brake).

    Each condition's own weak-form estimate of such a parameter is compared with the
    inverse-variance mean of the others' (standard errors from the block bootstrap):
    inconsistent when ``|z|`` exceeds the two-sided level ``alpha`` with Bonferroni over the
    parameters tested *and* the difference exceeds ``margin`` of the parameter (of its level,
    for an asymmetry). The margin keeps the test to what the sharing is about, one set-up:
    the data pin these parameters to 1e-4 relative, finer than the model's own misfit moves
    them between conditions (a hidden friction effect shifts ``k_theta`` by about 1e-3),
    while another set-up or a wrong ``known`` scale moves them by percents. The worst offender
    is removed while three or more conditions remain; two that disagree are both identified
    alone (which one is right cannot be told). The lower disc's parameters (``J_A``) are not
    tested: the friction model's misfit biases them per condition (3 % on the shipped data).

    Returns the names that share and, for the others, why they do not.
    """
    from scipy.stats import norm

    tested = [n for n in shared if n in UPPER_NAMES]
    group = [sc for sc in screenings if sc.solo is not None]
    apart: dict[str, str] = {}
    level_of = {"dT_su": "T_su", "db_u": "b_u"}

    def deviations(sc: Screening, others: Sequence[Screening]) -> dict[str, tuple[float, float]]:
        """name -> (z, relative difference) of ``sc`` against the others."""
        out = {}
        v, se = sc.solo.values[0], sc.solo.standard_errors[0]
        for name in tested:
            if name in sc.solo.held[0] or not (np.isfinite(se[name]) and se[name] > 0):
                continue
            pairs = [(o.solo.values[0][name], o.solo.standard_errors[0][name]) for o in others
                     if name not in o.solo.held[0]]
            pairs = [(x, e) for x, e in pairs if np.isfinite(e) and e > 0]
            if not pairs:
                continue
            w = np.array([1.0 / e**2 for _, e in pairs])
            mean = float(np.sum(w * np.array([x for x, _ in pairs])) / np.sum(w))
            z = (v[name] - mean) / math.sqrt(se[name] ** 2 + 1.0 / float(np.sum(w)))
            scale = abs(v[level_of.get(name, name)]) or 1.0
            out[name] = (z, abs(v[name] - mean) / scale)
        return out

    while len(group) >= 2:
        worst, worst_ratio, worst_name, worst_dev = None, 1.0, "", (0.0, 0.0)
        for sc in group:
            dev = deviations(sc, [o for o in group if o is not sc])
            if not dev:
                continue
            crit = float(norm.isf(alpha / (2 * len(dev))))
            for name, (z, rel) in dev.items():
                ratio = abs(z) / crit
                if rel > margin and ratio > worst_ratio:
                    worst, worst_ratio, worst_name, worst_dev = sc, ratio, name, (z, rel)
        if worst is None:
            break
        text = (f"its estimate of the shared {worst_name} differs from the other conditions' "
                f"by {worst_dev[1]:.1%} (z = {worst_dev[0]:+.1f}: beyond the two-sided {alpha:g} "
                f"level with Bonferroni over {len(tested)} parameters, and beyond the "
                f"{margin:.0%} that one set-up allows)")
        if len(group) == 2:
            for sc in group:
                apart[sc.condition] = ("the two conditions disagree on the shared parameters, "
                                       "and which one is right cannot be told: " + text)
            group = []
            break
        apart[worst.condition] = text
        group = [sc for sc in group if sc is not worst]
    return [sc.condition for sc in group], apart

