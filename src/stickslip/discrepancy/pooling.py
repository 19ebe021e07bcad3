"""The named causes' parameters that should be the same in every condition of one rig
(:attr:`stickslip.effects.Effect.shared`: a friction memory's lag, a dwell time constant, the
string's damping, the oil's heat time constant), tested across the conditions where the cause
is named, and pooled where they agree: ``results/comparison/shared_parameters.json``.

The test is the homogeneity test of independent estimates: with each condition's value
``x_i`` and standard error ``s_i`` (``discrepancy.json``'s ``extension``), the inverse-variance
mean ``x = sum(x_i / s_i^2) / sum(1 / s_i^2)`` and ``chi2 = sum((x_i - x)^2 / s_i^2)`` on
``n - 1`` degrees of freedom. At ``p >= alpha`` (the diagnosis's own level) the conditions
agree, and the pooled value has the standard error ``1 / sqrt(sum(1 / s_i^2))``; below it the
parameter differs between conditions (it depends on the load or the oil's temperature) and no
pooled value is given. The conditions are independent experiments, so their estimates are.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from scipy.stats import chi2

from ..effects import candidates
from ..results import failure_of, to_jsonable
from .candidates import EXTENSION_UNITS


def _estimates(documents: Mapping[str, Mapping[str, Any]], effect: str, name: str
               ) -> tuple[list[tuple[str, float, float]], list[str]]:
    """``(condition, value, standard error)`` of ``name`` in the conditions that name
    ``effect``, and the conditions left out (no finite positive standard error)."""
    usable, left_out = [], []
    for condition, doc in sorted(documents.items()):
        if effect not in doc.get("verdict", []):
            continue
        ext = (doc.get("extension") or {}).get(effect, {})
        if name not in ext:  # (the cause named in another form of its law)
            continue
        value, se = ext.get(name), ext.get(f"{name}_se")
        if value is None or se is None or not (math.isfinite(se) and se > 0.0):
            left_out.append(condition)
        else:
            usable.append((condition, float(value), float(se)))
    return usable, left_out


def homogeneity(values: list[float], errors: list[float], alpha: float) -> dict[str, Any]:
    """The homogeneity test of independent estimates and their pooled value (module
    docstring)."""
    weights = [1.0 / s**2 for s in errors]
    mean = sum(w * x for w, x in zip(weights, values, strict=True)) / sum(weights)
    statistic = sum(w * (x - mean) ** 2 for w, x in zip(weights, values, strict=True))
    dof = len(values) - 1
    p = float(chi2.sf(statistic, dof))
    agree = p >= alpha
    return {"chi2": statistic, "dof": dof, "p_value": p, "consistent": agree,
            "pooled": mean if agree else None,
            "pooled_standard_error": 1.0 / math.sqrt(sum(weights)) if agree else None}


def pool_shared(documents: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """Per named cause with shared parameters and per parameter: the conditions' estimates,
    the test and the pooled value, or why it is not decided (named in fewer than two
    conditions). ``documents``: ``discrepancy.json`` per condition."""
    alphas = {doc["settings"]["alpha"] for doc in documents.values() if "settings" in doc}
    alpha = min(alphas) if alphas else 1e-3
    out: dict[str, Any] = {"alpha": alpha, "method": "homogeneity test of independent "
                           "estimates (inverse-variance weights, chi2 on n - 1 degrees of "
                           "freedom)", "causes": {}}
    for effect in candidates():
        for name in effect.shared:
            usable, left_out = _estimates(documents, effect.name, name)
            if not usable and not left_out:
                continue
            entry: dict[str, Any] = {
                "unit": EXTENSION_UNITS[effect.name][name],
                "conditions": [c for c, _, _ in usable],
                "values": [x for _, x, _ in usable],
                "standard_errors": [s for _, _, s in usable],
                "left_out": left_out}
            if len(usable) < 2:
                entry.update(decided=False, reason="named in fewer than two conditions with a "
                             "standard error: nothing to compare")
            else:
                entry.update(decided=True, **homogeneity(entry["values"],
                                                         entry["standard_errors"], alpha))
                entry["sentence"] = _sentence(effect.name, name, entry)
            out["causes"].setdefault(effect.name, {})[name] = entry
    return out


def _sentence(effect: str, name: str, entry: Mapping[str, Any]) -> str:
    n, unit = len(entry["conditions"]), entry["unit"]
    if entry["consistent"]:
        return (f"{name} of {effect} agrees across the {n} conditions that name it "
                f"(p = {entry['p_value']:.2g}): {entry['pooled']:.6g} +- "
                f"{entry['pooled_standard_error']:.2g} {unit} pooled.")
    lo, hi = min(entry["values"]), max(entry["values"])
    return (f"{name} of {effect} differs between the {n} conditions that name it "
            f"(p = {entry['p_value']:.2g}, from {lo:.6g} to {hi:.6g} {unit}): it depends on "
            "the condition, so no pooled value is given.")


def pool_documents(paths: Iterable[str | Path]) -> dict[str, Any]:
    """What the ``pool_shared_parameters`` rule runs: the ``discrepancy.json`` files of
    ``paths`` pooled (:func:`pool_shared`); the conditions whose file is a failure record are
    listed in ``failed_conditions``."""
    documents: dict[str, Mapping[str, Any]] = {}
    failed = []
    for path in paths:
        if failure_of(path) is not None:
            failed.append(Path(path).parent.name)
            continue
        doc = json.loads(Path(path).read_text())
        documents[doc["condition"]] = doc
    return {**pool_shared(documents), "failed_conditions": sorted(failed)}


def write_shared(result: Mapping[str, Any], path: str | Path) -> None:
    """``shared_parameters.json``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(to_jsonable(result), indent=2, allow_nan=False) + "\n")
