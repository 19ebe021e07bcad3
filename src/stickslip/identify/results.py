"""The identification's results: per group of conditions fitted together
(:class:`IdentificationResult`), for every condition (:class:`Identification`), and the result
files: ``params.json`` documents, ``joint.json`` (:func:`result_document`) and
``friction_samples.csv`` (:func:`friction_fit_table`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..model import NOMINAL, UNITS, Parameters
from .equation_error import EquationErrorFit
from .identifiability import Undetermined
from .screening import Screening
from .settings import MISFIT_COUNTS, IdentificationSettings


@dataclass(frozen=True, slots=True)
class IdentificationResult:
    """Identified parameters of a group of conditions fitted together, with uncertainty and
    fit statistics (index ``c`` over :attr:`conditions`).

    ``held``: per condition, the parameters the data do not determine, held at a documented
    value (never reported with a standard error); ``undetermined``: directions that the
    output-error fit's Jacobian did not determine (empty for a usable fit).
    """

    conditions: tuple[str, ...]
    values: list[dict[str, float]]
    standard_errors: list[dict[str, dict[str, float]]]  # name -> {jacobian, bootstrap}
    correlations: list[pd.DataFrame]
    statistics: list[dict[str, float]]
    shared: tuple[str, ...]
    known: list[dict[str, float]]
    equation_error: EquationErrorFit
    warnings: list[list[str]] = field(default_factory=list)
    held: list[dict[str, Undetermined]] = field(default_factory=list)
    undetermined: list = field(default_factory=list)

    def parameters(self, c: int) -> Parameters:
        v = {**self.values[c], **self.known[c]}
        full = {name: v.get(name, getattr(NOMINAL, name)) for name in UNITS}
        return Parameters(**full, name=self.conditions[c])

    def to_dict(self, c: int) -> dict[str, object]:
        """The ``results/conditions/<condition>/params.json`` document of condition ``c``."""
        params = {}
        v = {**self.values[c], **self.known[c]}
        held = self.held[c] if self.held else {}
        for name in UNITS:
            value = v.get(name, 0.0 if name == "c_theta" else getattr(NOMINAL, name))
            entry: dict[str, object] = {"value": float(value), "unit": UNITS[name]}
            if name in self.known[c]:
                entry["status"] = "known"
            elif name in held:
                h = held[name]
                entry.update(value=h.value, status="undetermined", reason=h.reason,
                             held_at=h.held_at, standard_error=None, ci95=None)
            elif name in self.values[c]:
                se = self.standard_errors[c][name]
                s = _larger(se)
                entry.update(
                    status="shared" if name in self.shared else "per condition",
                    standard_error=s, ci95=[value - 1.96 * s, value + 1.96 * s],
                    standard_error_jacobian=_finite_or_none(se["jacobian"]),
                    standard_error_bootstrap=_finite_or_none(se["bootstrap"]),
                    relative_standard_error=s / abs(value) if value else float("inf"),
                )
            else:
                entry["status"] = "fixed (not in the model fitted)"
            params[name] = entry
        corr = self.correlations[c]
        return {
            "name": self.conditions[c],
            "parameters": params,
            "undetermined": {n: h.reason for n, h in held.items()},
            "statistics": self.statistics[c],
            "correlations": {a: {b: float(corr.loc[a, b]) for b in corr.columns}
                             for a in corr.index},
            "warnings": self.warnings[c],
        }


def _larger(se: Mapping[str, float]) -> float:
    """The larger of the Jacobian and bootstrap standard errors (ignoring a missing one)."""
    return max([x for x in (se["jacobian"], se["bootstrap"]) if np.isfinite(x)] or [np.nan])


def _finite_or_none(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None



def flagged_result(names: Sequence[str], values, ses, corrs, stats,
                   settings: IdentificationSettings, known, ee: EquationErrorFit,
                   undetermined=()) -> IdentificationResult:
    """The :class:`IdentificationResult` of a group, with its warnings: parameters poorly
    determined (relative standard error above ``settings.poorly_determined``), a misfit of the
    measured motion (:data:`MISFIT_COUNTS`), strongly correlated pairs (above 0.95), a stage 2
    that stopped before converging."""
    warnings = []
    for c in range(len(names)):
        w = []
        for n, se in ses[c].items():
            s = _larger(se)
            if values[c][n] != 0 and s / abs(values[c][n]) > settings.poorly_determined:
                w.append(f"{n} is poorly determined by the data: relative standard error "
                         f"{s / abs(values[c][n]):.0%}")
        if stats[c].get("converged") is False:
            w.append(f"the output-error fit stopped before converging ({stats[c]['stopping']}): "
                     f"{stats[c]['optimizer']}; the estimates are where it stopped")
        for disc in ("u", "l"):
            rms = stats[c].get(f"rms_theta_{disc}_counts", 0.0)
            if rms > MISFIT_COUNTS:
                w.append(f"the model does not reproduce the measured motion of the "
                         f"{'upper' if disc == 'u' else 'lower'} disc: residual RMS {rms:.3g} "
                         "encoder counts, where quantisation alone gives about 0.3: the "
                         "estimates are a compromise, and the data hold structure the model "
                         "lacks")
        corr = corrs[c]
        for i, a in enumerate(corr.index):
            for b in corr.columns[i + 1:]:
                if abs(corr.loc[a, b]) > 0.95:
                    w.append(f"{a} and {b} are strongly correlated ({corr.loc[a, b]:+.3f}): "
                             "the data determine a combination of them better than each")
        warnings.append(w)
    return IdentificationResult(tuple(names), values, ses, corrs, stats, settings.shared,
                                [dict(k) for k in known], ee, warnings,
                                [dict(h) for h in ee.held], list(undetermined))



@dataclass(frozen=True)
class Identification:
    """Every condition's identification: screened, grouped, fitted.

    ``status[name]`` is ``"joint"`` (fitted with the other conditions, sharing
    ``settings.shared``), ``"alone"`` (quarantined from the joint estimate and fitted on its
    own; ``notes`` says why) or ``"failed"`` (cannot be identified; ``notes`` says why).
    Conditions are indexed ``c`` in the order given.
    """

    conditions: tuple[str, ...]
    screening: dict[str, Screening]
    status: dict[str, str]
    notes: dict[str, str]
    groups: tuple[IdentificationResult, ...]
    settings: IdentificationSettings

    def _where(self, c: int) -> tuple[IdentificationResult, int] | None:
        name = self.conditions[c]
        for g in self.groups:
            if name in g.conditions:
                return g, g.conditions.index(name)
        return None

    def identified(self, c: int) -> bool:
        return self._where(c) is not None

    @property
    def values(self) -> list[dict[str, float] | None]:
        out = []
        for c in range(len(self.conditions)):
            where = self._where(c)
            out.append(where[0].values[where[1]] if where else None)
        return out

    @property
    def warnings(self) -> list[list[str]]:
        out = []
        for c in range(len(self.conditions)):
            where = self._where(c)
            out.append(where[0].warnings[where[1]] if where else [])
        return out

    def parameters(self, c: int) -> Parameters:
        where = self._where(c)
        if where is None:
            raise ValueError(f"condition {self.conditions[c]!r} was not identified: "
                             f"{self.notes.get(self.conditions[c], '')}")
        return where[0].parameters(where[1])

    def to_dict(self, c: int) -> dict[str, object]:
        """The ``params.json`` document of condition ``c``; a condition that could not be
        identified has ``status: failed``, the ``message`` why and no ``parameters``
        (:func:`stickslip.workflow.failure_of` recognises it)."""
        name = self.conditions[c]
        screening = self.screening[name].to_dict()
        where = self._where(c)
        if where is None:
            return {"name": name, "status": "failed", "stage": "identification",
                    "message": f"{name} cannot be identified: {self.notes.get(name, '')}",
                    "screening": screening}
        doc = where[0].to_dict(where[1])
        estimated = {"joint": "jointly with " + (", ".join(
            n for n in where[0].conditions if n != name) or "no other condition"),
            "alone": "on its own, quarantined from the joint estimate"}[self.status[name]]
        return {"name": name, "status": "identified", "estimated": estimated,
                "quarantine_reason": self.notes.get(name), **{
                    k: v for k, v in doc.items() if k != "name"}, "screening": screening}



def result_document(result: Identification, settings: IdentificationSettings
                    ) -> dict[str, object]:
    """``results/identification/joint.json``: every condition's ``params.json`` document and
    the settings used."""
    return {"settings": dataclasses.asdict(settings),
            "conditions": {name: result.to_dict(c) for c, name in enumerate(result.conditions)}}


#: Columns of ``friction_samples.csv`` / ``friction_fit.csv``.
FRICTION_SAMPLE_COLUMNS = ("condition", "run", "t", "omega_l", "T_fl_measured", "T_fl_model")


def friction_fit_table(result: Identification) -> pd.DataFrame:
    """Measured lower-disc friction samples with the identified model's value (all identified
    conditions).

    Columns: ``condition``, ``run``, ``t`` [s] (window centre), ``omega_l`` [rad/s]
    (phi-weighted mean velocity of the window), ``T_fl_measured`` [N m] (phi-weighted mean
    friction torque from the equation of motion in weak form, with the identified ``J_A`` and
    ``k_theta``), ``T_fl_model`` [N m] (the identified friction law over the same window).
    """
    tables = []
    for group in result.groups:
        samples = group.equation_error.friction_samples.copy()
        if samples.empty:
            continue
        # Re-evaluate with the final (stage-2) parameters.
        for c, name in enumerate(group.conditions):
            sel = samples.condition == name
            law = group.parameters(c).lower_friction
            w = samples.loc[sel, "omega_l"].to_numpy()
            samples.loc[sel, "T_fl_model"] = law.T_c(w) * np.sign(w)
        tables.append(samples)
    if not tables:
        return pd.DataFrame(columns=list(FRICTION_SAMPLE_COLUMNS))
    order = {name: i for i, name in enumerate(result.conditions)}
    table = pd.concat(tables, ignore_index=True)
    return table.sort_values("condition", key=lambda col: col.map(order), kind="stable"
                             ).reset_index(drop=True)
