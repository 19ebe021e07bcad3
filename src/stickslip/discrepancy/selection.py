"""Forward selection of causes by held-out gain: each candidate tested against a base
model (Wilcoxon over test units), its signature, the verdict (:func:`diagnose`)."""

from __future__ import annotations

import functools
import json
import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.stats import wilcoxon

from ..effects import REGISTRY
from .candidates import ACTS_IN, CANDIDATES, CURVE, NONE, SHAPE, UNEXPLAINED, Model
from .fitting import PAPER_PARAMETERS, Fit, Fitter
from .observations import BLOCKS, Observations
from .settings import DiscrepancySettings

log = logging.getLogger(__name__)
FloatArray = npt.NDArray[np.float64]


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
    order: int = 1  # of the candidate's form (harmonics): the one the held-out gain chose
    per_run: bool = False  # its coefficients fitted once per run (the form it chose)
    form: str = ""  # of its law, where it has several (the one the held-out gain chose)

    def to_dict(self, alpha: float, min_gain: float) -> dict[str, Any]:
        return {"candidate": self.candidate, "against": self.base, "order": self.order,
                "per_run": self.per_run, "form": self.form,
                "statistic": {"held_out_gain": self.gain, "wilcoxon_p": self.p_value},
                "threshold": {"held_out_gain": min_gain, "wilcoxon_p": alpha},
                "signature": self.signature, "signature_note": self.signature_note,
                "significant": self.significant}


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


def _fit_order(fitter: Fitter, base: Model, base_held: FloatArray, candidate: str,
               settings: DiscrepancySettings) -> tuple[int, bool, str, Fit, FloatArray]:
    """The candidate's order, form, fit and held-out sums. In each of its forms (of its law,
    :attr:`stickslip.effects.Effect.forms`, and :meth:`stickslip.effects.Effect.per_run_forms`:
    coefficients once for every run or once per run) the order the held-out gain supports:
    each higher order (:attr:`stickslip.effects.Effect.orders`) only if its held-out gain over
    the order below exceeds ``min_gain``; of the forms, the one of the larger held-out gain
    over the base. Gains are the test's own statistic in the candidate's blocks, a median over
    test units: a sum of squares would be decided by the few units no model predicts (a
    condition's only run in one direction, whose break-aways dwarf the rest)."""
    effect = REGISTRY.get(candidate)
    orders = effect.orders if effect else (1,)
    per_run_forms = effect.per_run_forms(fitter.obs) if effect else (False,)
    law_forms = effect.forms if effect else ("",)
    cols = [BLOCKS.index(b) for b in ACTS_IN[candidate]]

    def attempt(order: int, per_run: bool, form: str) -> tuple[int, bool, str, Fit, FloatArray]:
        model = base.with_(candidate, order, per_run, form)
        fit = fitter.fit(model, covariance=candidate != "generic")
        return order, per_run, form, fit, fitter.cross_validate(model, settings.folds, fit.nl)

    def gain(over: FloatArray, c: tuple[int, bool, str, Fit, FloatArray]) -> float:
        return _held_out_test(over[:, cols].sum(axis=1), c[4][:, cols].sum(axis=1))[0]

    def supported(per_run: bool, form: str) -> tuple[int, bool, str, Fit, FloatArray]:
        chosen = attempt(orders[0], per_run, form)
        for order in orders[1:]:
            higher = attempt(order, per_run, form)
            if not gain(chosen[4], higher) > settings.min_gain:
                break
            chosen = higher
        return chosen

    return max((supported(p, f) for f in law_forms for p in per_run_forms),
               key=functools.partial(gain, base_held))


def _compare(fitter: Fitter, base: Model, base_held: FloatArray, candidate: str,
             settings: DiscrepancySettings) -> Test:
    order, per_run, form, fit, held = _fit_order(fitter, base, base_held, candidate, settings)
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
        if candidate == CURVE:
            terms = sum(n.startswith("curve_") for n in fit.names)
            sig_ok, note = terms > 0, (f"a cubic spline in |omega_l| with {terms} terms"
                                       if terms else "too few distinct slip speeds for a curve")
        else:  # the physics it must show besides a held-out gain (fit: base + candidate)
            sig_ok, note = REGISTRY[candidate].signature(fitter, fit)
    significant = p < settings.alpha and gain > settings.min_gain and sig_ok
    log.info("%s (order %d%s%s) vs %s: held-out gain %.4f, Wilcoxon p %.2e, signature %s -> %s",
             candidate, order, f", {form}" if form else "", ", per run" if per_run else "",
             base.name, gain, p, sig_ok, "significant" if significant else "not significant")
    return Test(candidate, base.name, gain, p, sig_ok, note, significant, fit, held, order,
                per_run, form)


@dataclass
class Diagnosis:
    """The verdict of one condition and everything it rests on."""

    condition: str
    verdict: list[str]
    residual_structure: bool
    tests: list[Test]  # every test, in the order run
    nominal: Fit
    #: The model the causes were first tested against: the nominal one, with the flexible
    #: friction curve when its first test (``curve``) was significant.
    reference: Fit
    extended: Fit
    nominal_held_out: FloatArray
    extended_held_out: FloatArray
    fitter: Fitter
    settings: DiscrepancySettings

    @property
    def causes(self) -> list[str]:
        return [v for v in self.verdict if v in CANDIDATES]

    @property
    def curve_refined(self) -> bool:
        """Whether the final model has the flexible curve (eq. 4's shape misfits)."""
        return CURVE in self.extended.model.extensions

    @property
    def curve_test(self) -> Test | None:
        """The flexible curve tested against the nominal model, before any cause."""
        return next((t for t in self.tests if t.candidate == CURVE), None)

    @property
    def curve_recheck(self) -> Test | None:
        """The curve tested again against the named causes alone (when it was kept first)."""
        tests = [t for t in self.tests if t.candidate == CURVE]
        return tests[1] if len(tests) > 1 else None

    @property
    def first_round(self) -> list[Test]:
        """The candidates' tests against :attr:`reference`."""
        return [t for t in self.tests if t.base == self.reference.model.name
                and t.candidate in CANDIDATES]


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
        if not math.isfinite(value) or (name in SHAPE and value <= 0):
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
    if settings.curve:
        # Shape before physics: a misfit of eq. (4)'s form is the nominal model's own, not a
        # cause; the causes are tested against the curve that fits.
        curve = _compare(fitter, base, base_held, CURVE, settings)
        tests.append(curve)
        if curve.significant:
            base, base_fit, base_held = curve.fit.model, curve.fit, curve.held_out
    reference = base_fit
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
    if selected and CURVE in base.extensions:
        # Physics after shape, too: a cause can bend the apparent curve (a friction lag does
        # where it is steep); once the causes are in, the curve must still gain to stay.
        plain = base.without(CURVE)
        plain_fit = fitter.fit(plain, covariance=True)
        plain_held = fitter.cross_validate(plain, settings.folds, plain_fit.nl)
        recheck = _compare(fitter, plain, plain_held, CURVE, settings)
        tests.append(recheck)
        if not recheck.significant:
            base, base_fit, base_held = plain, plain_fit, plain_held
        else:
            base, base_fit, base_held = recheck.fit.model, recheck.fit, recheck.held_out
    residual = False
    if settings.generic:
        g = _compare(fitter, base, base_held, "generic", settings)
        tests.append(g)
        residual = g.significant
    if selected:
        verdict = [c for c in CANDIDATES if c in selected]
    else:
        verdict = [UNEXPLAINED] if residual else [NONE]
    return Diagnosis(obs.condition, verdict, residual, tests, fitter.nominal, reference,
                     base_fit, nominal_held, base_held, fitter, settings)


#: The held-out test of one block (or sum of blocks), for :mod:`.localization`, which reports
#: the generic terms' test in every block, not only the strongest.
held_out_test = _held_out_test
